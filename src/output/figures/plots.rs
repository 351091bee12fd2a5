//! The plots of `formcage bench` (grid points per second, log-log) and `formcage design`
//! (the objective over the placement grid). Like the overlay of the surface figures, their
//! inputs are plain data ([`Series`], [`ObjectiveMap`]) that `bench` and `design` build
//! from their reports, so `output` imports nothing above it (docs/architecture.md
//! section 2). Both are PNG whatever the extension, drawn in memory and written
//! atomically.

use std::collections::HashMap;
use std::path::Path;

use plotters::prelude::*;

use super::font::{self, FAMILY};
use super::{write_png, Dest};
use crate::error::{Error, Result};

/// Pixel size of the bench plot.
const BENCH_SIZE: (u32, u32) = (900, 600);
/// Pixel size of the design objective plot.
const OBJECTIVE_SIZE: (u32, u32) = (900, 700);

/// One line of the bench plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend name (e.g. "cpu", "gpu kernel").
    pub name: String,
    /// (grid points, points per second), in the order drawn.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (the GPU kernel alone) rather than solid.
    pub dashed: bool,
}

/// Writes the bench plot: a log-log PNG of points/s against grid points, one line per
/// series, each point marked.
pub fn bench_plot(series: &[Series], path: &Path) -> Result<()> {
    font::ensure_registered();
    let io = |e: String| Error::Invalid(format!("writing the plot {}: {e}", path.display()));
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let ys = series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
    let (x0, x1) = xs.fold((f64::INFINITY, 0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (y0, y1) = ys.fold((f64::INFINITY, 0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (x0, x1, y0, y1) = if x0.is_finite() && y0.is_finite() {
        (x0 / 2.0, x1 * 2.0, y0 / 3.0, y1 * 3.0)
    } else {
        (1e4, 1e9, 1e5, 1e10)
    };
    let size = BENCH_SIZE;
    let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| io(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption("formcage: grid points per second", (FAMILY, 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| io(e.to_string()))?;
        chart
            .configure_mesh()
            .x_labels(8)
            .y_labels(8)
            .x_desc("grid points (n x n)")
            .y_desc("points / s")
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .label_style((FAMILY, 14))
            .draw()
            .map_err(|e| io(e.to_string()))?;
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(255, 127, 14),
            RGBColor(44, 160, 44),
            RGBColor(214, 39, 40),
        ];
        for (k, s) in series.iter().enumerate() {
            let c = colors[k % colors.len()];
            let style = ShapeStyle::from(&c).stroke_width(2);
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(s.points.iter().cloned(), 8, 5, style))
                    .map_err(|e| io(e.to_string()))?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            } else {
                chart
                    .draw_series(LineSeries::new(s.points.iter().cloned(), style))
                    .map_err(|e| io(e.to_string()))?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
            chart
                .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(|e| io(e.to_string()))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
            .map_err(|e| io(e.to_string()))?;
        root.present().map_err(|e| io(e.to_string()))?;
    }
    write_png(buf, size, Dest::File(path), io)
}

/// The SI prefix for `v` ("G", "M", "k" or none) and its divisor.
pub fn si_prefix(v: f64) -> (f64, &'static str) {
    if v >= 1e9 {
        (1e9, "G")
    } else if v >= 1e6 {
        (1e6, "M")
    } else if v >= 1e3 {
        (1e3, "k")
    } else {
        (1.0, "")
    }
}

/// An axis label: 1 significant figure and an SI prefix ("300k", "2G").
fn short(v: f64) -> String {
    let (d, s) = si_prefix(v);
    format!("{}{s}", (v / d * 10.0).round() / 10.0)
}

/// The design objective over the upper plate's placement grid.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectiveMap {
    /// Finger spacings (the x cells' centres), evenly stepped.
    pub spacing: Vec<f64>,
    /// Plate offsets (the y cells' centres), evenly stepped.
    pub offset: Vec<f64>,
    /// Per (spacing index, offset index) of an evaluated placement: the worst part's
    /// capture depth, None where no placement there is feasible (grey). Cells absent were
    /// skipped (white).
    pub cells: HashMap<(usize, usize), Option<f64>>,
    /// The chosen placement (spacing, offset), ringed.
    pub chosen: Option<(f64, f64)>,
}

/// Writes the design objective plot: a PNG map of the worst part's capture depth over
/// the placements (viridis, with a colour bar), infeasible placements grey, skipped ones
/// white, the chosen one ringed.
pub fn objective_plot<'a>(map: &ObjectiveMap, dest: impl Into<Dest<'a>>) -> Result<()> {
    font::ensure_registered();
    let dest = dest.into();
    let path = dest.path();
    let (sp, of) = (&map.spacing, &map.offset);
    if sp.is_empty() || of.is_empty() {
        return Err(Error::Invalid(format!(
            "figure {}: no placements to plot",
            path.display()
        )));
    }
    let dmax = map
        .cells
        .values()
        .flatten()
        .cloned()
        .fold(0.0, f64::max)
        .max(1e-12);
    let err = |e: String| Error::Invalid(format!("figure {}: {e}", path.display()));
    let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
    let (ds, dof) = (step(sp), step(of));
    let size = OBJECTIVE_SIZE;
    let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (main, bar) = root.split_horizontally(760);
        let mut chart = ChartBuilder::on(&main)
            .caption(
                "worst part's capture depth over the placements",
                (FAMILY, 22),
            )
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (sp[0] - ds / 2.0)..(sp[sp.len() - 1] + ds / 2.0),
                (of[0] - dof / 2.0)..(of[of.len() - 1] + dof / 2.0),
            )
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("finger spacing (upper plate)")
            .y_desc("plate offset (upper plate)")
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17))
            .disable_mesh()
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let cells: Vec<_> = (0..sp.len())
            .flat_map(|a| (0..of.len()).map(move |b| (a, b)))
            .map(|(a, b)| {
                let c = match map.cells.get(&(a, b)) {
                    None => RGBColor(255, 255, 255),
                    Some(None) => RGBColor(205, 205, 205),
                    Some(Some(d)) => {
                        let [r, g, bl] = super::viridis((*d / dmax) as f32);
                        RGBColor(r, g, bl)
                    }
                };
                Rectangle::new(
                    [
                        (sp[a] - ds / 2.0, of[b] - dof / 2.0),
                        (sp[a] + ds / 2.0, of[b] + dof / 2.0),
                    ],
                    c.filled(),
                )
            })
            .collect();
        chart.draw_series(cells).map_err(|e| err(e.to_string()))?;
        if let Some(b) = map.chosen {
            chart
                .draw_series(std::iter::once(Circle::new(b, 9, RED.stroke_width(3))))
                .map_err(|e| err(e.to_string()))?;
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(50)
            .margin_bottom(62)
            .y_label_area_size(0)
            .right_y_label_area_size(50)
            .build_cartesian_2d(0.0..1.0, 0.0..dmax)
            .map_err(|e| err(e.to_string()))?;
        cb.configure_mesh()
            .disable_x_axis()
            .disable_mesh()
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        cb.draw_series((0..100).map(|k| {
            let t = k as f64 / 100.0;
            let [r, g, b] = super::viridis(t as f32);
            Rectangle::new(
                [(0.0, t * dmax), (1.0, (t + 0.01) * dmax)],
                RGBColor(r, g, b).filled(),
            )
        }))
        .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    write_png(buf, size, dest, err)
}
