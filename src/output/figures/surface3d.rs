//! The 3-D perspective render of the bowl G(x, theta) ([`surface_3d`], and a window round a
//! basin with [`surface_3d_view`]): a reduced mesh painted back to front, the overlay's
//! cage curves lifted to their levels, the minima marked, and the axis titles placed by
//! hand along the edges that carry the ticks.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontTransform;

use super::font::FAMILY;
use super::{
    check, colour_bar, colour_of, colour_range, de, deg, legend, render, tick_formatter,
    DegreeAxis, Dest, DrawResult, Figure, Overlay, Reduced, CAGE_RED, DESC_PT, FIGURE_3D_SIZE,
    TICK_PT, TITLE_PT,
};
use crate::error::{Error, Result};
use crate::eval::Surface;

/// Quads per side of the 3-D render at most.
const MESH_3D: usize = 80;

/// Writes a 3-D perspective render of the surface (the bowl): x [units], theta [deg] and
/// G [units] axes, the surface reduced to at most 80 x 80 quads (least G over each block),
/// coloured by viridis, escape quads left out, and the overlay's cage curves drawn in red
/// on the surface at their G level (`overlay.levels`, else the surface under each point)
/// with the minima marked. `.png` or `.svg` by the extension of `path`.
pub fn surface_3d<'a>(
    surface: &Surface,
    units: &str,
    title: &str,
    overlay: &Overlay,
    dest: impl Into<Dest<'a>>,
) -> Result<()> {
    surface_3d_view(surface, units, title, overlay, &View3d::default(), dest)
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
pub fn surface_3d_view<'a>(
    surface: &Surface,
    units: &str,
    title: &str,
    overlay: &Overlay,
    view: &View3d,
    dest: impl Into<Dest<'a>>,
) -> Result<()> {
    let dest = dest.into();
    let path = dest.path();
    check(surface, &path)?;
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
        dest,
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

/// The window drawn: x range, first and last theta (degrees), G range.
type View = (Range<f64>, f64, f64, f64, f64);

/// Paints `prims` back to front onto the chart's plotting area.
fn paint<DB: DrawingBackend, CT: CoordTranslate<From = P3>>(
    area: &DrawingArea<DB, CT>,
    mut prims: Vec<(f64, Prim)>,
) -> DrawResult {
    // Back to front: larger projected depth is farther from the viewer.
    prims.sort_by(|a, b| b.0.total_cmp(&a.0));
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
    Ok(())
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

    /// The colour range: the whole surface's, or in a zoomed window the range of its
    /// reduced nodes.
    fn g_range(&self, red: &Reduced) -> (f64, f64) {
        if self.window.whole {
            colour_range(self.s)
        } else {
            match red.finite_range() {
                Some((lo, hi)) if hi > lo => (lo, hi),
                Some((lo, _)) => (lo - 0.5, lo + 0.5),
                None => (0.0, 1.0),
            }
        }
    }

    /// One quad per four finite neighbouring nodes of `red` (a triangle at the escape
    /// rim), with its projected depth.
    fn patches(
        &self,
        red: &Reduced,
        range: (f64, f64),
        depth: &dyn Fn(&P3) -> f64,
    ) -> Vec<(f64, Prim)> {
        let s = self.s;
        let win = &self.window;
        let node_x = |a: usize| {
            let (i0, i1) = red.col_cells(a);
            0.5 * (s.axes.x(i0) + s.axes.x(i1))
        };
        let node_t = |b: usize| {
            let (p0, p1) = red.row_pos(b);
            0.5 * (win.rows[p0].1 + win.rows[p1].1)
        };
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
        prims
    }

    /// The overlay's cage curves (segments) and minima (dots) inside the window `view`
    /// (x range, theta range, G range), `bias` in front of the quads they lie on.
    fn overlay_prims(
        &self,
        view: &View,
        depth: &dyn Fn(&P3) -> f64,
        bias: f64,
        prims: &mut Vec<(f64, Prim)>,
    ) {
        let (xs, tlo, thi, glo, ghi) = (&view.0, view.1, view.2, view.3, view.4);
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
    }

    /// The axis titles, set off outward from the middle of the edge that carries each
    /// axis's ticks (with this projection: x along the largest theta and theta along
    /// x_max, both at the floor G_min; G up the (x_min, largest theta) corner).
    fn axis_titles<DB: DrawingBackend, CT: CoordTranslate<From = P3>>(
        &self,
        root: &DrawingArea<DB, Shift>,
        area: &DrawingArea<DB, CT>,
        view: &View,
    ) -> DrawResult {
        let (xs, tlo, thi, glo, ghi) = (&view.0, view.1, view.2, view.3, view.4);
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
        Ok(())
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
        let range = self.g_range(&red);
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

        let coord = chart.as_coord_spec();
        let depth = |p: &P3| coord.projected_depth(&p.0, &p.1, &p.2) as f64;
        let mut prims = self.patches(&red, range, &depth);
        // Cage curves and minima ride a little in front of the quads they lie on.
        let (_, ph) = chart.plotting_area().dim_in_pixel();
        let bias = 0.012 * ph as f64;
        let view = (xs.clone(), tlo, thi, glo, ghi);
        self.overlay_prims(&view, &depth, bias, &mut prims);
        let area = chart.plotting_area();
        paint(area, prims)?;

        self.axis_titles(root, area, &view)?;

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
