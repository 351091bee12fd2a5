//! The 2-D heatmap of G(x, theta): cells reduced to the plot's pixels, a colour bar, the
//! overlay's cage outlines (split where they wrap across theta = +-180) and its minima.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::FAMILY;
use super::{
    check, colour_bar, colour_of, colour_range, de, deg, legend, marker, render, tick_formatter,
    DegreeAxis, Dest, DrawResult, Figure, Overlay, Reduced, CAGE_RED, DESC_PT, ESCAPE_GREY,
    FIGURE_SIZE, LEGEND_PT, TICK_PT, TITLE_PT,
};
use crate::error::Result;
use crate::eval::Surface;

/// Cells per side of the SVG heatmap at most (each is a rectangle element).
const SVG_CELLS: usize = 320;

/// Writes the surface as a 2-D heatmap figure: x [units] across, theta [deg] up, a
/// viridis colour bar of G [units], escape cells light grey (noted in the legend), the
/// overlay's cage outlines in red and its minima as white-edged red markers. `.png` or
/// `.svg` by the extension of `path`. Grids larger than the plot are reduced by taking
/// the least G over each block of cells, so narrow minima stay visible.
pub fn surface_figure<'a>(
    surface: &Surface,
    units: &str,
    title: &str,
    overlay: &Overlay,
    dest: impl Into<Dest<'a>>,
) -> Result<()> {
    let dest = dest.into();
    check(surface, &dest.path())?;
    render(
        &Heatmap {
            s: surface,
            units,
            title,
            overlay,
        },
        FIGURE_SIZE,
        dest,
    )
}

/// x range of the figure: the sample points with half a cell either side.
fn x_span(s: &Surface) -> Range<f64> {
    let h = 0.5 * s.axes.dx();
    s.axes.x_min() - h..s.axes.x_max() + h
}

/// theta in degrees wrapped into [-180, 180).
fn wrap_deg(theta: f64) -> f64 {
    (deg(theta) + 180.0).rem_euclid(360.0) - 180.0
}

/// A polyline in (x, theta [deg]) split where it wraps across theta = +-180: each jump
/// of more than 180 degrees between neighbours ends one piece at the border and starts
/// the next at the opposite border.
fn wrapped_pieces(curve: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64, f64)> = None; // x, wrapped deg, unwrapped deg
    for &(x, t) in curve {
        if !(x.is_finite() && t.is_finite()) {
            continue;
        }
        let w = wrap_deg(t);
        if let Some((px, pw, pu)) = prev {
            // The step taken the short way round.
            let mut d = w - pw;
            if d > 180.0 {
                d -= 360.0;
            } else if d < -180.0 {
                d += 360.0;
            }
            let u = pu + d;
            let crosses = (pu + 180.0).div_euclid(360.0) != (u + 180.0).div_euclid(360.0);
            if crosses {
                // The border crossed, in unwrapped degrees, and where on the segment.
                let border = if d > 0.0 {
                    ((pu + 180.0).div_euclid(360.0) + 1.0) * 360.0 - 180.0
                } else {
                    (pu + 180.0).div_euclid(360.0) * 360.0 - 180.0
                };
                let f = if d != 0.0 { (border - pu) / d } else { 0.0 };
                let xb = px + f * (x - px);
                let (end, start) = if d > 0.0 {
                    (180.0, -180.0)
                } else {
                    (-180.0, 180.0)
                };
                cur.push((xb, end));
                out.push(std::mem::take(&mut cur));
                cur.push((xb, start));
            }
            cur.push((x, w));
            prev = Some((x, w, u));
        } else {
            cur.push((x, w));
            prev = Some((x, w, w));
        }
    }
    out.push(cur);
    out.retain(|p| p.len() >= 2);
    out
}

struct Heatmap<'a> {
    s: &'a Surface,
    units: &'a str,
    title: &'a str,
    overlay: &'a Overlay,
}

impl Figure for Heatmap<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, vector: bool) -> DrawResult {
        let s = self.s;
        root.fill(&WHITE).map_err(de)?;
        let body = root.titled(self.title, (FAMILY, TITLE_PT)).map_err(de)?;
        let (w, _) = body.dim_in_pixel();
        let (main, side) = body.split_horizontally(w.saturating_sub(250));
        let range = colour_range(s);

        let xs = x_span(s);
        let mut chart = ChartBuilder::on(&main)
            .margin_left(16)
            .margin_right(20)
            .margin_top(14)
            .margin_bottom(10)
            .x_label_area_size(66)
            .y_label_area_size(92)
            .build_cartesian_2d(xs.clone(), DegreeAxis::new(-180.0..180.0))
            .map_err(de)?;

        // The cells, reduced to the plot's pixels (or fewer, for SVG), as rectangles in
        // data coordinates, equal neighbours in a row merged.
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let (mx, mt) = if vector {
            (SVG_CELLS.min(pw as usize), SVG_CELLS.min(ph as usize))
        } else {
            (pw as usize, ph as usize)
        };
        let rects = cell_rects(&Reduced::new(s, mx, mt), s, range);
        chart
            .draw_series(
                rects
                    .into_iter()
                    .map(|(x0, x1, t0, t1, c)| Rectangle::new([(x0, t0), (x1, t1)], c.filled())),
            )
            .map_err(de)?;

        let xfmt = tick_formatter(xs.end - xs.start);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(8)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style((FAMILY, TICK_PT))
            .axis_desc_style((FAMILY, DESC_PT))
            .x_desc(format!("x [{}]", self.units))
            .y_desc("theta [deg]")
            .draw()
            .map_err(de)?;

        // Cage outlines.
        for curve in &self.overlay.curves {
            for piece in wrapped_pieces(curve) {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        piece,
                        CAGE_RED.stroke_width(3),
                    )))
                    .map_err(de)?;
            }
        }
        // Minima with their labels (drawn on the root in absolute pixels).
        self.minima(root, chart.plotting_area())?;

        // The colour bar and the legend beside the plot.
        let (_, sh) = side.dim_in_pixel();
        let (bar, key) = side.split_vertically(sh * 66 / 100);
        colour_bar(&bar, range, self.units, 14, 0)?;
        let key = key.margin(24, 0, 0, 0);
        legend(
            &key,
            s.escape_cells() > 0,
            self.overlay.curves.iter().any(|c| c.len() >= 2),
            !self.overlay.minima.is_empty(),
        )?;
        Ok(())
    }
}

/// The cells of `red` as rectangles in data coordinates (x0, x1, theta0, theta1 in
/// degrees, colour), equal neighbours in a row merged, split at the theta wrap.
fn cell_rects(
    red: &Reduced,
    s: &Surface,
    range: (f64, f64),
) -> Vec<(f64, f64, f64, f64, RGBColor)> {
    let (dx, dt) = (s.axes.dx(), deg(s.axes.dtheta()));
    let mut rects: Vec<(f64, f64, f64, f64, RGBColor)> = Vec::new();
    for b in 0..red.rows() {
        let (j0, j1) = red.row_pos(b);
        let t0 = deg(s.axes.theta(j0)) - 0.5 * dt;
        let t1 = deg(s.axes.theta(j1)) + 0.5 * dt;
        let mut a = 0;
        while a < red.cols() {
            let c = cell_colour(red.get(a, b), range);
            let mut e = a + 1;
            while e < red.cols() && cell_colour(red.get(e, b), range) == c {
                e += 1;
            }
            let x0 = s.axes.x(red.col_cells(a).0) - 0.5 * dx;
            let x1 = s.axes.x(red.col_cells(e - 1).1) + 0.5 * dx;
            // theta is periodic: what hangs below -180 is drawn at the top.
            if t0 < -180.0 {
                rects.push((x0, x1, -180.0, t1.min(180.0), c));
                rects.push((x0, x1, t0 + 360.0, 180.0, c));
            } else if t1 > 180.0 {
                rects.push((x0, x1, t0, 180.0, c));
                rects.push((x0, x1, -180.0, t1 - 360.0, c));
            } else {
                rects.push((x0, x1, t0, t1, c));
            }
            a = e;
        }
    }
    rects
}

impl Heatmap<'_> {
    /// The minima's markers and labels, drawn on the root in absolute pixels; a label
    /// goes on the side of its marker that has room in the plot.
    fn minima<DB: DrawingBackend, CT: CoordTranslate<From = (f64, f64)>>(
        &self,
        root: &DrawingArea<DB, Shift>,
        area: &DrawingArea<DB, CT>,
    ) -> DrawResult {
        let (rx, ry) = area.get_pixel_range();
        let label_style = TextStyle::from((FAMILY, LEGEND_PT).into_font()).color(&BLACK);
        for (k, &(x, t)) in self.overlay.minima.iter().enumerate() {
            if !(x.is_finite() && t.is_finite()) {
                continue;
            }
            let p = area.map_coordinate(&(x, wrap_deg(t)));
            marker(root, p)?;
            if let Some(label) = self.overlay.labels.get(k).filter(|l| !l.is_empty()) {
                let (tw, th) = root.estimate_text_size(label, &label_style).map_err(de)?;
                let (tw, th) = (tw as i32, th as i32);
                let lx = if p.0 + 14 + tw + 4 <= rx.end {
                    p.0 + 14
                } else {
                    p.0 - 14 - tw
                };
                let ly = if p.1 - 12 - th - 4 >= ry.start {
                    p.1 - 12 - th
                } else {
                    p.1 + 12
                };
                root.draw(&Rectangle::new(
                    [(lx - 3, ly - 3), (lx + tw + 3, ly + th + 5)],
                    WHITE.mix(0.85).filled(),
                ))
                .map_err(de)?;
                root.draw(&Text::new(label.clone(), (lx, ly), label_style.clone()))
                    .map_err(de)?;
            }
        }

        Ok(())
    }
}

fn cell_colour(v: f64, range: (f64, f64)) -> RGBColor {
    if v.is_finite() {
        colour_of(v, range)
    } else {
        ESCAPE_GREY
    }
}
