//! Figures people read: the surface G(x, theta) as a 2-D heatmap with labelled axes, a
//! colour bar, cage outlines and minima ([`surface_figure`]), and as a 3-D perspective
//! render of the bowl with the cage curves drawn on it ([`surface_3d`]), like the paper's
//! Figs. 5 and 9-15; and the line and map plots of `bench` and `design` ([`bench_plot`],
//! [`objective_plot`]). All draw headless through plotters with the embedded font
//! ([`super::font`]) into memory and are written atomically: the surface figures as PNG
//! or SVG by the path's extension, the two plots as PNG.
//!
//! Conventions: x in the part's units, theta shown in degrees over [-180, 180], G in the
//! part's units; escape cells (+inf) are a neutral light grey. The overlay is plain data
//! in grid coordinates (theta in radians), so this module does not depend on the
//! analysis code that finds the cages.
//!
//! Layout: this module holds what the figures share (the overlay, sizes, colours, fonts,
//! the rendering into memory and the atomic write, the reduced grid, the axes helpers,
//! the colour bar and the legend); the heatmap is in `heatmap.rs`, the 3-D render in
//! `surface3d.rs`, the bench and design plots in `plots.rs`.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::atomic::{write_atomic, AtomicDir};
use super::colormap::viridis;
use super::font::{self, FAMILY};
use crate::error::{Error, Result};
use crate::eval::Surface;

mod heatmap;
pub mod plots;
mod surface3d;

pub use heatmap::surface_figure;
pub use plots::{bench_plot, objective_plot, ObjectiveMap, Series};
pub use surface3d::{surface_3d, surface_3d_view, View3d};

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

const TITLE_PT: u32 = 30;
const DESC_PT: u32 = 24;
const TICK_PT: u32 = 19;
const LEGEND_PT: u32 = 19;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Png,
    Svg,
}

/// Where a figure goes: its own file (written under a temporary name and renamed), or a
/// file staged in a folder's [`AtomicDir`] that appears with the rest of the folder.
pub enum Dest<'a> {
    File(&'a Path),
    Staged(&'a mut AtomicDir, &'a str),
}

impl<'a> From<&'a Path> for Dest<'a> {
    fn from(p: &'a Path) -> Dest<'a> {
        Dest::File(p)
    }
}

impl<'a> From<&'a std::path::PathBuf> for Dest<'a> {
    fn from(p: &'a std::path::PathBuf) -> Dest<'a> {
        Dest::File(p)
    }
}

impl Dest<'_> {
    /// The file name (with its folder for a plain file), for formats and messages.
    fn path(&self) -> std::path::PathBuf {
        match self {
            Dest::File(p) => p.to_path_buf(),
            Dest::Staged(set, name) => set.path_of(name),
        }
    }

    /// Writes the bytes `fill` produces: atomically to the file, or staged in the set.
    fn write(
        self,
        fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
    ) -> Result<()> {
        match self {
            Dest::File(p) => write_atomic(p, fill),
            Dest::Staged(set, name) => set.stage(name, fill).map(|_| ()),
        }
    }
}

/// The fewest samples per axis the figures draw (a surface needs 2 x 2 to have a face).
pub const MIN_GRID: usize = 2;

/// Refuses, before any work, a grid too small for the figures of an analysis folder.
pub fn check_grid(nx: usize, ntheta: usize) -> Result<()> {
    if nx < MIN_GRID || ntheta < MIN_GRID {
        return Err(Error::InvalidGrid(format!(
            "{nx} x {ntheta}: the analysis figures need at least {MIN_GRID} samples along x and theta"
        )));
    }
    Ok(())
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

/// Renders `fig` in memory and writes it to `dest` (a file renamed into place once
/// complete, or a staged file of a folder).
fn render(fig: &impl Figure, size: (u32, u32), dest: Dest) -> Result<()> {
    font::ensure_registered();
    let path = dest.path();
    let fail = |e: String| Error::Invalid(format!("figure {}: {e}", path.display()));
    match format_of(&path)? {
        Format::Png => {
            let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
                fig.draw(&root, false).map_err(fail)?;
                root.present().map_err(|e| fail(de(e)))?;
            }
            write_png(buf, size, dest, fail)
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                fig.draw(&root, true).map_err(fail)?;
                root.present().map_err(|e| fail(de(e)))?;
            }
            dest.write(|w| w.write_all(svg.as_bytes()))
        }
    }
}

/// Writes an RGB buffer that plotters drew into (`BitMapBackend::with_buffer`) as a PNG,
/// atomically. The encoding is ours (image 0.25 through `png::encode_png`), not plotters'
/// `bitmap_encoder`, which would build a second `image` version.
fn write_png(
    buf: Vec<u8>,
    size: (u32, u32),
    dest: Dest,
    fail: impl Fn(String) -> Error,
) -> Result<()> {
    let img = image::RgbImage::from_raw(size.0, size.1, buf)
        .ok_or_else(|| fail("bitmap buffer size".into()))?;
    dest.write(|w| super::png::encode_png(&img, w))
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

fn deg(theta: f64) -> f64 {
    theta.to_degrees()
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
