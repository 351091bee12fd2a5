//! Figures people read: the surface G(x, theta) as a 2-D heatmap with labelled axes, a
//! colour bar, cage outlines and minima ([`surface_figure`]), and as a 3-D perspective
//! render of the bowl with the cage curves drawn on it ([`surface_3d`]), like the paper's
//! Figs. 5 and 9-15. Both draw headless through plotters with the embedded font
//! ([`super::font`]) and write PNG or SVG by the path's extension, atomically.
//!
//! Conventions: x in the part's units, theta shown in degrees over [-180, 180], G in the
//! part's units; escape cells (+inf) are a neutral light grey. The overlay is plain data
//! in grid coordinates (theta in radians), so this module does not depend on the
//! analysis code that finds the cages.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

use super::atomic::write_atomic;
use super::colormap::viridis;
use super::font::{self, FAMILY};
use crate::error::{Error, Result};
use crate::eval::Surface;

/// What is drawn over a surface: cage outlines and minima, in grid coordinates (x in the
/// part's units, theta in radians; theta is periodic, and a polyline that crosses
/// theta = +-pi may jump by 2 pi between two points, which is drawn as a wrap, not as a
/// line across the figure).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overlay {
    /// (x, theta) polylines, e.g. each basin's cage boundary; drawn in red.
    pub curves: Vec<Vec<(f64, f64)>>,
    /// G level of each curve (the cage's capture level), used by the 3-D render to lift
    /// curve k to height `levels[k]`; where absent (or non-finite) the surface value under
    /// each point is used.
    pub levels: Vec<f64>,
    /// (x, theta) of minima; drawn as red markers with a white edge.
    pub minima: Vec<(f64, f64)>,
    /// Label of minimum k, drawn beside it (e.g. "1", "2"); may be shorter than `minima`.
    pub labels: Vec<String>,
}

impl Overlay {
    /// Nothing drawn over the surface.
    pub fn none() -> Overlay {
        Overlay::default()
    }

    fn is_empty(&self) -> bool {
        self.curves.iter().all(|c| c.len() < 2) && self.minima.is_empty()
    }
}

/// Pixel size of the 2-D figure.
pub const FIGURE_SIZE: (u32, u32) = (1200, 860);
/// Pixel size of the 3-D figure.
pub const FIGURE_3D_SIZE: (u32, u32) = (1200, 920);
/// Colour of escape cells (G = +inf).
pub const ESCAPE_GREY: RGBColor = RGBColor(212, 212, 212);
/// Colour of cage outlines.
pub const CAGE_RED: RGBColor = RGBColor(230, 0, 0);

/// Quads per side of the 3-D render at most.
const MESH_3D: usize = 80;
/// Cells per side of the SVG heatmap at most (each is a rectangle element).
const SVG_CELLS: usize = 320;

const TITLE_PT: u32 = 30;
const DESC_PT: u32 = 24;
const TICK_PT: u32 = 19;
const LEGEND_PT: u32 = 19;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

fn format_of(path: &Path) -> Result<Format> {
    match path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .as_deref()
    {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        _ => Err(Error::Invalid(format!(
            "figure {}: the file name must end in .png or .svg",
            path.display()
        ))),
    }
}

/// A figure drawn the same way on either backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, vector: bool) -> DrawResult;
}

type DrawResult = std::result::Result<(), String>;

fn de<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Renders `fig` in memory and writes it to `path` under a temporary name, renamed into
/// place once complete.
fn render(fig: &impl Figure, size: (u32, u32), path: &Path) -> Result<()> {
    font::ensure_registered();
    let fail = |e: String| Error::Invalid(format!("figure {}: {e}", path.display()));
    match format_of(path)? {
        Format::Png => {
            let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
                fig.draw(&root, false).map_err(fail)?;
                root.present().map_err(|e| fail(de(e)))?;
            }
            let img = image::RgbImage::from_raw(size.0, size.1, buf)
                .ok_or_else(|| fail("bitmap buffer size".into()))?;
            write_atomic(path, |w| super::png::encode_png(&img, w))
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                fig.draw(&root, true).map_err(fail)?;
                root.present().map_err(|e| fail(de(e)))?;
            }
            write_atomic(path, |w| w.write_all(svg.as_bytes()))
        }
    }
}

/// Writes the surface as a 2-D heatmap figure: x [units] across, theta [deg] up, a
/// viridis colour bar of G [units], escape cells light grey (noted in the legend), the
/// overlay's cage outlines in red and its minima as white-edged red markers. `.png` or
/// `.svg` by the extension of `path`. Grids larger than the plot are reduced by taking
/// the least G over each block of cells, so narrow minima stay visible.
pub fn surface_figure(
    surface: &Surface,
    units: &str,
    title: &str,
    overlay: &Overlay,
    path: &Path,
) -> Result<()> {
    check(surface, path)?;
    render(
        &Heatmap {
            s: surface,
            units,
            title,
            overlay,
        },
        FIGURE_SIZE,
        path,
    )
}

/// Writes a 3-D perspective render of the surface (the bowl): x [units], theta [deg] and
/// G [units] axes, the surface reduced to at most 80 x 80 quads (least G over each block),
/// coloured by viridis, escape quads left out, and the overlay's cage curves drawn in red
/// on the surface at their G level (`overlay.levels`, else the surface under each point)
/// with the minima marked. `.png` or `.svg` by the extension of `path`.
pub fn surface_3d(
    surface: &Surface,
    units: &str,
    title: &str,
    overlay: &Overlay,
    path: &Path,
) -> Result<()> {
    surface_3d_view(surface, units, title, overlay, &View3d::default(), path)
}

/// The part of the surface a 3-D render shows: the whole grid by default, or a window
/// round a basin for a close-up of its bowl.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct View3d {
    /// x window (lo, hi) in the part's units; None: the whole x range.
    pub x: Option<(f64, f64)>,
    /// theta window (lo, hi) in degrees, lo < hi <= lo + 360; it may run past +-180
    /// (theta wraps, so (150, 210) is a window across 180); None: (-180, 180).
    pub theta_deg: Option<(f64, f64)>,
}

/// [`surface_3d`] over a window of the surface (`view`), with the colours and the G axis
/// spanning the window's values: the close-up of one basin's bowl.
pub fn surface_3d_view(
    surface: &Surface,
    units: &str,
    title: &str,
    overlay: &Overlay,
    view: &View3d,
    path: &Path,
) -> Result<()> {
    check(surface, path)?;
    let window = Window::new(surface, view).ok_or_else(|| {
        Error::Invalid(format!(
            "figure {}: the view {view:?} holds fewer than 2 x 2 grid points",
            path.display()
        ))
    })?;
    render(
        &Bowl {
            s: surface,
            units,
            title,
            overlay,
            window,
        },
        FIGURE_3D_SIZE,
        path,
    )
}

/// A 3-D view resolved on the grid.
struct Window {
    whole: bool,
    cols: Range<usize>,
    /// theta indices in display order, with their angle in degrees unwrapped into the
    /// window.
    rows: Vec<(usize, f64)>,
    t_lo: f64,
    t_hi: f64,
}

impl Window {
    fn new(s: &Surface, v: &View3d) -> Option<Window> {
        let ax = &s.axes;
        let cols = match v.x {
            None => 0..ax.nx(),
            Some((a, b)) => {
                if !(a.is_finite() && b.is_finite() && a < b) {
                    return None;
                }
                let lo = ((a - ax.x_min()) / ax.dx()).ceil().max(0.0) as usize;
                let hi = (((b - ax.x_min()) / ax.dx()).floor() + 1.0).clamp(0.0, ax.nx() as f64)
                    as usize;
                lo..hi.max(lo)
            }
        };
        let (t_lo, t_hi) = v.theta_deg.unwrap_or((-180.0, 180.0));
        if !(t_lo.is_finite() && t_hi.is_finite() && t_lo < t_hi && t_hi <= t_lo + 360.0) {
            return None;
        }
        let mut rows: Vec<(usize, f64)> = (0..ax.ntheta())
            .map(|j| (j, unwrap_deg(ax.theta(j), t_lo)))
            .filter(|&(_, u)| u <= t_hi)
            .collect();
        rows.sort_by(|a, b| a.1.total_cmp(&b.1));
        (cols.len() >= 2 && rows.len() >= 2).then_some(Window {
            whole: v.x.is_none() && v.theta_deg.is_none(),
            cols,
            rows,
            t_lo,
            t_hi,
        })
    }
}

/// theta (radians) in degrees, in [lo, lo + 360).
fn unwrap_deg(theta: f64, lo: f64) -> f64 {
    lo + (deg(theta) - lo).rem_euclid(360.0)
}

fn check(s: &Surface, path: &Path) -> Result<()> {
    format_of(path)?;
    if s.data.len() != s.axes.cells() {
        return Err(Error::Invalid(format!(
            "figure {}: surface holds {} values for a {} x {} grid",
            path.display(),
            s.data.len(),
            s.axes.nx(),
            s.axes.ntheta()
        )));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Shared pieces.

/// The colour range of a surface: (G_min, G_max) of its finite cells, widened when flat.
fn colour_range(s: &Surface) -> (f64, f64) {
    match s.finite_range() {
        Some((lo, hi)) if hi > lo => (lo as f64, hi as f64),
        Some((lo, _)) => (lo as f64 - 0.5, lo as f64 + 0.5),
        None => (0.0, 1.0),
    }
}

fn colour_of(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    let [r, g, b] = viridis(((v - lo) / (hi - lo)) as f32);
    RGBColor(r, g, b)
}

/// Splits `n` items into `m` contiguous blocks as evenly as possible: block k is
/// `starts[k]..starts[k + 1]`.
fn blocks(n: usize, m: usize) -> Vec<usize> {
    let m = m.clamp(1, n.max(1));
    (0..=m).map(|k| k * n / m).collect()
}

/// The surface reduced to blocks: value = least finite G over the block (+inf when every
/// cell of it is escape). Columns are `cols` (a range of x indices), rows are `rows` (theta
/// indices in display order, which may wrap); `xb` and `tb` are block boundaries as
/// positions in those lists.
struct Reduced {
    cols: Range<usize>,
    xb: Vec<usize>,
    tb: Vec<usize>,
    v: Vec<f64>,
}

impl Reduced {
    fn new(s: &Surface, mx: usize, mt: usize) -> Reduced {
        Reduced::window(s, 0..s.axes.nx(), (0..s.axes.ntheta()).collect(), mx, mt)
    }
    fn window(s: &Surface, cols: Range<usize>, rows: Vec<usize>, mx: usize, mt: usize) -> Reduced {
        let xb = blocks(cols.len(), mx);
        let tb = blocks(rows.len(), mt);
        let (cx, ct) = (xb.len() - 1, tb.len() - 1);
        let mut v = vec![f64::INFINITY; cx * ct];
        for b in 0..ct {
            for &j in &rows[tb[b]..tb[b + 1]] {
                let row = &s.row(j)[cols.clone()];
                for a in 0..cx {
                    let m = row[xb[a]..xb[a + 1]]
                        .iter()
                        .fold(f32::INFINITY, |m, &g| m.min(g));
                    let slot = &mut v[b * cx + a];
                    *slot = slot.min(m as f64);
                }
            }
        }
        Reduced { cols, xb, tb, v }
    }
    fn cols(&self) -> usize {
        self.xb.len() - 1
    }
    fn rows(&self) -> usize {
        self.tb.len() - 1
    }
    fn get(&self, a: usize, b: usize) -> f64 {
        self.v[b * self.cols() + a]
    }
    /// First and last x index of column block a.
    fn col_cells(&self, a: usize) -> (usize, usize) {
        (
            self.cols.start + self.xb[a],
            self.cols.start + self.xb[a + 1] - 1,
        )
    }
    /// First and last list position of row block b.
    fn row_pos(&self, b: usize) -> (usize, usize) {
        (self.tb[b], self.tb[b + 1] - 1)
    }
    fn finite_range(&self) -> Option<(f64, f64)> {
        let f = self.v.iter().filter(|v| v.is_finite());
        let lo = f.clone().fold(f64::INFINITY, |a, &b| a.min(b));
        let hi = f.fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        (lo <= hi).then_some((lo, hi))
    }
}

/// x range of the figure: the sample points with half a cell either side.
fn x_span(s: &Surface) -> Range<f64> {
    let h = 0.5 * s.axes.dx();
    s.axes.x_min() - h..s.axes.x_max() + h
}

fn deg(theta: f64) -> f64 {
    theta.to_degrees()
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

/// The vertical colour bar of G with its units, in `area`.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    range: (f64, f64),
    units: &str,
    top: i32,
    bottom: i32,
) -> DrawResult {
    let (lo, hi) = range;
    let mut chart = ChartBuilder::on(area)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_left(8)
        .margin_right(6)
        .right_y_label_area_size(74)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(de)?;
    let steps = 256;
    chart
        .draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            let c = colour_of(0.5 * (a + b), range);
            Rectangle::new([(0.0, a), (1.0, b)], c.filled())
        }))
        .map_err(de)?;
    let fmt = tick_formatter(hi - lo);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&fmt)
        .label_style((FAMILY, TICK_PT))
        .axis_desc_style((FAMILY, DESC_PT))
        .y_desc(format!("G [{units}]"))
        .draw()
        .map_err(de)?;
    // A frame round the bar.
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            BLACK.stroke_width(1),
        )))
        .map_err(de)?;
    Ok(())
}

/// Tick labels with as many decimals as the span needs.
fn tick_formatter(span: f64) -> impl Fn(&f64) -> String {
    let decimals = if span >= 50.0 {
        0
    } else if span >= 5.0 {
        1
    } else if span >= 0.5 {
        2
    } else {
        3
    };
    move |v: &f64| format!("{:.*}", decimals, v)
}

/// A theta axis in degrees whose ticks fall on multiples of 45 (or 90, 180 when fewer
/// fit) rather than plotters' decimal steps.
struct DegreeAxis(plotters::coord::types::RangedCoordf64);

impl DegreeAxis {
    fn new(r: Range<f64>) -> DegreeAxis {
        DegreeAxis(r.into())
    }
}

impl Ranged for DegreeAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.0.map(v, limit)
    }
    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        let r = self.0.range();
        let n = hint.max_num_points();
        let step = [15.0, 30.0, 45.0, 90.0, 180.0, 360.0]
            .into_iter()
            .find(|st| (((r.end - r.start) / st).floor() as usize) < n.max(1))
            .unwrap_or(360.0);
        let mut v = (r.start / step).ceil() * step;
        let mut out = Vec::new();
        while v <= r.end + 1e-9 {
            out.push(v);
            v += step;
        }
        out
    }
    fn range(&self) -> Range<f64> {
        self.0.range()
    }
}

/// Legend rows in pixel coordinates: escape swatch, cage line, minimum marker.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    escape: bool,
    cage: bool,
    minima: bool,
) -> DrawResult {
    let style =
        TextStyle::from((FAMILY, LEGEND_PT).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = 16;
    let x0 = 14;
    let row = 34;
    if escape {
        area.draw(&Rectangle::new(
            [(x0, y - 9), (x0 + 30, y + 9)],
            ESCAPE_GREY.filled(),
        ))
        .map_err(de)?;
        area.draw(&Rectangle::new(
            [(x0, y - 9), (x0 + 30, y + 9)],
            RGBColor(150, 150, 150).stroke_width(1),
        ))
        .map_err(de)?;
        area.draw(&Text::new("escape (G = ∞)", (x0 + 40, y), style.clone()))
            .map_err(de)?;
        y += row;
    }
    if cage {
        area.draw(&PathElement::new(
            vec![(x0, y), (x0 + 30, y)],
            CAGE_RED.stroke_width(3),
        ))
        .map_err(de)?;
        area.draw(&Text::new("cage outline", (x0 + 40, y), style.clone()))
            .map_err(de)?;
        y += row;
    }
    if minima {
        marker(area, (x0 + 15, y))?;
        area.draw(&Text::new("minimum", (x0 + 40, y), style))
            .map_err(de)?;
    }
    Ok(())
}

/// A white-edged red disc at a pixel position.
fn marker<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, at: (i32, i32)) -> DrawResult {
    area.draw(&Circle::new(at, 8, WHITE.filled())).map_err(de)?;
    area.draw(&Circle::new(at, 5, CAGE_RED.filled()))
        .map_err(de)?;
    area.draw(&Circle::new(at, 8, BLACK.mix(0.6).stroke_width(1)))
        .map_err(de)?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// The 2-D heatmap.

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
        let red = Reduced::new(s, mx, mt);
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
        // Minima with their labels (drawn on the root in absolute pixels; a label goes
        // on the side of its marker that has room in the plot).
        let area = chart.plotting_area();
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

fn cell_colour(v: f64, range: (f64, f64)) -> RGBColor {
    if v.is_finite() {
        colour_of(v, range)
    } else {
        ESCAPE_GREY
    }
}

// ---------------------------------------------------------------------------------------
// The 3-D bowl.

struct Bowl<'a> {
    s: &'a Surface,
    units: &'a str,
    title: &'a str,
    overlay: &'a Overlay,
    window: Window,
}

type P3 = (f64, f64, f64);

/// Something drawn in the 3-D plot, painted back to front.
enum Prim {
    /// A quad, or a triangle at the escape rim.
    Patch(Vec<P3>, RGBColor),
    Segment(P3, P3),
    Dot(P3),
}

impl Bowl<'_> {
    /// G under (x, theta), nearest cell; +inf outside the grid or at escape.
    fn g_at(&self, x: f64, theta: f64) -> f64 {
        let ax = &self.s.axes;
        let i = ((x - ax.x_min()) / ax.dx()).round();
        if !(i >= 0.0 && i < ax.nx() as f64) {
            return f64::INFINITY;
        }
        let j = ((theta - ax.theta_0()) / ax.dtheta()).round();
        let j = (j as i64).rem_euclid(ax.ntheta() as i64) as usize;
        self.s.get(i as usize, j) as f64
    }
}

impl Figure for Bowl<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, _vector: bool) -> DrawResult {
        let s = self.s;
        root.fill(&WHITE).map_err(de)?;
        let body = root.titled(self.title, (FAMILY, TITLE_PT)).map_err(de)?;
        let (w, h) = body.dim_in_pixel();
        let (main, side) = body.split_horizontally(w.saturating_sub(180));
        let win = &self.window;
        // The surface, reduced to at most MESH_3D x MESH_3D nodes (least G per block,
        // placed at the block's centre).
        let red = Reduced::window(
            s,
            win.cols.clone(),
            win.rows.iter().map(|r| r.0).collect(),
            MESH_3D + 1,
            MESH_3D + 1,
        );
        let range = if win.whole {
            colour_range(s)
        } else {
            match red.finite_range() {
                Some((lo, hi)) if hi > lo => (lo, hi),
                Some((lo, _)) => (lo - 0.5, lo + 0.5),
                None => (0.0, 1.0),
            }
        };
        let (glo, ghi) = range;
        let xs = s.axes.x(win.cols.start)..s.axes.x(win.cols.end - 1);
        let (tlo, thi) = (win.t_lo, win.t_hi);

        let mut chart = ChartBuilder::on(&main)
            .margin(20)
            .build_cartesian_3d(xs.clone(), glo..ghi, DegreeAxis::new(tlo..thi))
            .map_err(de)?;
        // One fixed view: the axis titles below assume the tick edges it gives (a steeper
        // pitch moves plotters' tick labels to the back edges).
        chart.with_projection(|mut p| {
            p.yaw = 0.62;
            p.pitch = 0.42;
            p.scale = 0.78;
            p.into_matrix()
        });
        let xfmt = tick_formatter(xs.end - xs.start);
        let gfmt = tick_formatter(ghi - glo);
        chart
            .configure_axes()
            .label_style((FAMILY, TICK_PT - 2))
            .light_grid_style(BLACK.mix(0.08))
            .bold_grid_style(BLACK.mix(0.25))
            .max_light_lines(2)
            .x_labels(6)
            .y_labels(6)
            .z_labels(9)
            .x_formatter(&xfmt)
            .y_formatter(&gfmt)
            .z_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(de)?;

        // One quad per four finite neighbouring nodes.
        let node_x = |a: usize| {
            let (i0, i1) = red.col_cells(a);
            0.5 * (s.axes.x(i0) + s.axes.x(i1))
        };
        let node_t = |b: usize| {
            let (p0, p1) = red.row_pos(b);
            0.5 * (win.rows[p0].1 + win.rows[p1].1)
        };
        let coord = chart.as_coord_spec();
        let depth = |p: &P3| coord.projected_depth(&p.0, &p.1, &p.2) as f64;
        let mut prims: Vec<(f64, Prim)> = Vec::new();
        for b in 0..red.rows().saturating_sub(1) {
            for a in 0..red.cols().saturating_sub(1) {
                let g = [
                    red.get(a, b),
                    red.get(a + 1, b),
                    red.get(a + 1, b + 1),
                    red.get(a, b + 1),
                ];
                let (x0, x1, t0, t1) = (node_x(a), node_x(a + 1), node_t(b), node_t(b + 1));
                let corners = [(x0, t0), (x1, t0), (x1, t1), (x0, t1)];
                // The finite corners: a quad, or at the escape rim a triangle.
                let q: Vec<P3> = (0..4)
                    .filter(|&k| g[k].is_finite())
                    .map(|k| (corners[k].0, g[k], corners[k].1))
                    .collect();
                if q.len() < 3 {
                    continue;
                }
                let mean = q.iter().map(|p| p.1).sum::<f64>() / q.len() as f64;
                let c = colour_of(mean, range);
                let d = q.iter().map(depth).sum::<f64>() / q.len() as f64;
                prims.push((d, Prim::Patch(q, c)));
            }
        }
        // Cage curves and minima ride a little in front of the quads they lie on.
        let (_, ph) = chart.plotting_area().dim_in_pixel();
        let bias = 0.012 * ph as f64;
        for (k, curve) in self.overlay.curves.iter().enumerate() {
            let level = self
                .overlay
                .levels
                .get(k)
                .copied()
                .filter(|l| l.is_finite());
            let pts: Vec<Option<P3>> = curve
                .iter()
                .map(|&(x, t)| {
                    let u = unwrap_deg(t, tlo);
                    let g = level.unwrap_or_else(|| self.g_at(x, t));
                    (g.is_finite() && xs.contains(&x) && u <= thi).then_some((
                        x,
                        g.clamp(glo, ghi),
                        u,
                    ))
                })
                .collect();
            for w in pts.windows(2) {
                // Both ends in the window, and not a wrap across it.
                if let (Some(p), Some(q)) = (w[0], w[1]) {
                    if (p.2 - q.2).abs() <= 180.0 {
                        let d = 0.5 * (depth(&p) + depth(&q)) - bias;
                        prims.push((d, Prim::Segment(p, q)));
                    }
                }
            }
        }
        for &(x, t) in &self.overlay.minima {
            let g = self.g_at(x, t);
            let u = unwrap_deg(t, tlo);
            if g.is_finite() && xs.contains(&x) && u <= thi {
                let p = (x, g.clamp(glo, ghi), u);
                prims.push((depth(&p) - 2.0 * bias, Prim::Dot(p)));
            }
        }
        // Back to front: larger projected depth is farther from the viewer.
        prims.sort_by(|a, b| b.0.total_cmp(&a.0));
        let area = chart.plotting_area();
        for (_, p) in prims {
            match p {
                Prim::Patch(q, c) => {
                    // Filled, and outlined in its own colour so no seams show.
                    let mut ring = q.clone();
                    ring.push(q[0]);
                    area.draw(&Polygon::new(q, c.filled())).map_err(de)?;
                    area.draw(&PathElement::new(ring, c.stroke_width(1)))
                        .map_err(de)?;
                }
                Prim::Segment(p, q) => {
                    area.draw(&PathElement::new(vec![p, q], CAGE_RED.stroke_width(3)))
                        .map_err(de)?;
                }
                Prim::Dot(p) => {
                    area.draw(&Circle::new(p, 8, WHITE.filled())).map_err(de)?;
                    area.draw(&Circle::new(p, 5, CAGE_RED.filled()))
                        .map_err(de)?;
                }
            }
        }

        // Axis titles, set off outward from the middle of the edge that carries each
        // axis's ticks (with this projection: x along the largest theta and theta along
        // x_max, both at the floor G_min; G up the (x_min, largest theta) corner).
        let desc = TextStyle::from((FAMILY, DESC_PT).into_font()).color(&BLACK);
        let xmid = 0.5 * (xs.start + xs.end);
        let gmid = 0.5 * (glo + ghi);
        let px = |p: P3| {
            let (a, b) = area.map_coordinate(&p);
            (a as f64, b as f64)
        };
        // (edge start, edge end, a point inside the box, offset in pixels, vertical?)
        let titles = [
            (
                format!("x [{}]", self.units),
                (xs.start, glo, thi),
                (xs.end, glo, thi),
                (xmid, glo, 0.5 * (tlo + thi)),
                70.0,
                false,
            ),
            (
                "theta [deg]".to_string(),
                (xs.end, glo, tlo),
                (xs.end, glo, thi),
                (xmid, glo, 0.5 * (tlo + thi)),
                96.0,
                false,
            ),
            (
                format!("G [{}]", self.units),
                (xs.start, glo, thi),
                (xs.start, ghi, thi),
                (xmid, gmid, 0.5 * (tlo + thi)),
                66.0,
                true,
            ),
        ];
        for (text, e0, e1, inside, off, vertical) in titles {
            // Out from the edge's middle, perpendicular to it on the screen, away from
            // the box.
            let (a, b, c) = (px(e0), px(e1), px(inside));
            let m = (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1));
            let (tx, ty) = (b.0 - a.0, b.1 - a.1);
            let n = (tx * tx + ty * ty).sqrt().max(1e-9);
            let (mut nx, mut ny) = (-ty / n, tx / n);
            if nx * (m.0 - c.0) + ny * (m.1 - c.1) < 0.0 {
                (nx, ny) = (-nx, -ny);
            }
            let at = ((m.0 + off * nx) as i32, (m.1 + off * ny) as i32);
            let mut st = desc.clone().pos(Pos::new(HPos::Center, VPos::Center));
            if vertical {
                st = st.transform(FontTransform::Rotate270);
            }
            root.draw(&Text::new(text, at, st)).map_err(de)?;
        }

        let (bar, key) = side.split_vertically(h * 62 / 100);
        colour_bar(&bar, range, self.units, 60, 0)?;
        let key = key.margin(24, 0, 0, 0);
        legend(
            &key,
            false,
            !self.overlay.is_empty() && self.overlay.curves.iter().any(|c| c.len() >= 2),
            !self.overlay.minima.is_empty(),
        )?;
        Ok(())
    }
}
