//! The curves of a drawing and their polygons within a chord tolerance: every vertex lies
//! on the curve, and no point of the curve is farther than the tolerance from the polygon.
//! Each kind of curve gets as few vertices as its bound allows: arcs by their sagitta,
//! Beziers by the bound on their second derivative, ellipse arcs and B-splines by an
//! adaptive split whose pieces are sized from the measured error (chord error grows as the
//! square of the parameter step).

use crate::geometry::{norm, seg_dist};

/// The most vertices one outline may be flattened into (a part file of this size is
/// ~50 MiB; the evaluators' cost grows with the vertex count).
pub const MAX_VERTICES: usize = 1_000_000;

/// The fault of a chord tolerance that makes more than [`MAX_VERTICES`] vertices.
pub(super) fn too_many(tol: f64) -> String {
    format!(
        "the chord tolerance {tol:e} makes more than {MAX_VERTICES} vertices; give a larger --chord-tol"
    )
}

/// One curve, in the drawing's units, y up.
#[derive(Debug, Clone, PartialEq)]
pub enum Seg {
    Line([f64; 2], [f64; 2]),
    /// A circular arc about `c` of radius `r` from angle `a0` through the signed `sweep`
    /// (radians, positive counter-clockwise), starting at `from` and ending at `to` (the
    /// exact end points, so joints between pieces do not drift).
    Arc {
        c: [f64; 2],
        r: f64,
        a0: f64,
        sweep: f64,
        from: [f64; 2],
        to: [f64; 2],
    },
    Quad([[f64; 2]; 3]),
    Cubic([[f64; 2]; 4]),
    /// `c + cos(t) major + sin(t) minor` for t from `t0` through `sweep`.
    Ellipse {
        c: [f64; 2],
        major: [f64; 2],
        minor: [f64; 2],
        t0: f64,
        sweep: f64,
    },
    Spline(BSpline),
}

/// A (possibly rational) B-spline, checked by [`BSpline::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    degree: usize,
    knots: Vec<f64>,
    ctrl: Vec<[f64; 2]>,
    weights: Vec<f64>,
}

impl BSpline {
    /// `knots` must have `ctrl.len() + degree + 1` non-decreasing values, `weights` be
    /// empty or one positive value per control point.
    pub fn new(
        degree: usize,
        knots: Vec<f64>,
        ctrl: Vec<[f64; 2]>,
        weights: Vec<f64>,
    ) -> Result<BSpline, String> {
        if degree == 0 || degree > 16 {
            return Err(format!(
                "has degree {degree}; formcage reads degrees 1 to 16"
            ));
        }
        if ctrl.len() <= degree {
            return Err(format!(
                "has {} control points; degree {degree} needs at least {}",
                ctrl.len(),
                degree + 1
            ));
        }
        if knots.len() != ctrl.len() + degree + 1 {
            return Err(format!(
                "has {} knots; {} control points of degree {degree} need {}",
                knots.len(),
                ctrl.len(),
                ctrl.len() + degree + 1
            ));
        }
        if knots.windows(2).any(|w| !(w[0] <= w[1])) || knots.iter().any(|k| !k.is_finite()) {
            return Err("has knots that are not finite and non-decreasing".into());
        }
        let weights = if weights.is_empty() {
            vec![1.0; ctrl.len()]
        } else {
            weights
        };
        if weights.len() != ctrl.len() || weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(format!(
                "has {} weights for {} control points, or a weight that is not positive",
                weights.len(),
                ctrl.len()
            ));
        }
        if ctrl.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err("has a control point that is not finite".into());
        }
        let s = BSpline {
            degree,
            knots,
            ctrl,
            weights,
        };
        let (a, b) = s.domain();
        if !(a < b) {
            return Err("has an empty parameter range (all knots equal)".into());
        }
        Ok(s)
    }

    fn domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.ctrl.len()])
    }

    /// de Boor's algorithm in homogeneous coordinates.
    fn point(&self, t: f64) -> [f64; 2] {
        let p = self.degree;
        let n = self.ctrl.len();
        // The span k with knots[k] <= t < knots[k + 1], k in p..n (the last non-empty one
        // at the end of the range).
        let mut k = p;
        while k + 1 < n && self.knots[k + 1] <= t {
            k += 1;
        }
        let mut d: Vec<[f64; 3]> = (0..=p)
            .map(|j| {
                let i = j + k - p;
                let w = self.weights[i];
                [self.ctrl[i][0] * w, self.ctrl[i][1] * w, w]
            })
            .collect();
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = j + k - p;
                let den = self.knots[i + p + 1 - r] - self.knots[i];
                let alpha = if den > 0.0 {
                    (t - self.knots[i]) / den
                } else {
                    0.0
                };
                let prev = d[j - 1];
                for (v, q) in d[j].iter_mut().zip(prev) {
                    *v = (1.0 - alpha) * q + alpha * *v;
                }
            }
        }
        [d[p][0] / d[p][2], d[p][1] / d[p][2]]
    }
}

/// A curve made of segments end to end, named after the entity it came from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Piece {
    /// "LWPOLYLINE (handle 2F)", "element id=\"slot\""...
    pub entity: String,
    pub segs: Vec<Seg>,
    /// What `--loop` may name it by: the entity's DXF handle or SVG id, then the
    /// handles of the INSERTs it was expanded from, innermost first (empty: no name).
    pub ids: Vec<String>,
    /// The DXF layer it lies on (after a block's layer-0 entities inherit their INSERT's
    /// layer); empty for SVG.
    pub layer: String,
}

/// An affine map of the plane, `p -> m p + t` (`m` row-major).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    pub m: [[f64; 2]; 2],
    pub t: [f64; 2],
}

impl Affine {
    pub const IDENTITY: Affine = Affine {
        m: [[1.0, 0.0], [0.0, 1.0]],
        t: [0.0, 0.0],
    };

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.m[0][0] * p[0] + self.m[0][1] * p[1] + self.t[0],
            self.m[1][0] * p[0] + self.m[1][1] * p[1] + self.t[1],
        ]
    }

    fn linear(&self, v: [f64; 2]) -> [f64; 2] {
        [
            self.m[0][0] * v[0] + self.m[0][1] * v[1],
            self.m[1][0] * v[0] + self.m[1][1] * v[1],
        ]
    }

    /// `self` after `inner`: p -> self(inner(p)).
    pub fn then_inner(&self, inner: &Affine) -> Affine {
        let a = &self.m;
        let b = &inner.m;
        Affine {
            m: [
                [
                    a[0][0] * b[0][0] + a[0][1] * b[1][0],
                    a[0][0] * b[0][1] + a[0][1] * b[1][1],
                ],
                [
                    a[1][0] * b[0][0] + a[1][1] * b[1][0],
                    a[1][0] * b[0][1] + a[1][1] * b[1][1],
                ],
            ],
            t: self.apply(inner.t),
        }
    }

    pub fn det(&self) -> f64 {
        self.m[0][0] * self.m[1][1] - self.m[0][1] * self.m[1][0]
    }

    /// Whether the map is a rotation, reflection or uniform scale (circles stay circles),
    /// to 1e-12 relative.
    fn is_similarity(&self) -> bool {
        let c0 = [self.m[0][0], self.m[1][0]];
        let c1 = [self.m[0][1], self.m[1][1]];
        let (n0, n1) = (c0[0].hypot(c0[1]), c1[0].hypot(c1[1]));
        let dot = c0[0] * c1[0] + c0[1] * c1[1];
        (n0 - n1).abs() <= 1e-12 * n0.max(n1) && dot.abs() <= 1e-12 * n0 * n1
    }
}

impl Seg {
    /// The curve under `a` (an arc stays an arc under a similarity, and becomes an
    /// ellipse arc under any other map; B-splines and Beziers map by their control
    /// points, which is exact for affine maps).
    pub fn mapped(&self, a: &Affine) -> Seg {
        match self {
            Seg::Line(p, q) => Seg::Line(a.apply(*p), a.apply(*q)),
            Seg::Arc {
                c,
                r,
                a0,
                sweep,
                from,
                to,
            } => {
                if a.is_similarity() {
                    let s = a.det().signum();
                    let d = a.linear([a0.cos(), a0.sin()]);
                    let r2 = r * a.linear([1.0, 0.0])[0].hypot(a.linear([1.0, 0.0])[1]);
                    Seg::Arc {
                        c: a.apply(*c),
                        r: r2,
                        a0: d[1].atan2(d[0]),
                        sweep: s * sweep,
                        from: a.apply(*from),
                        to: a.apply(*to),
                    }
                } else {
                    Seg::Ellipse {
                        c: a.apply(*c),
                        major: a.linear([*r, 0.0]),
                        minor: a.linear([0.0, *r]),
                        t0: *a0,
                        sweep: *sweep,
                    }
                }
            }
            Seg::Quad(p) => Seg::Quad(p.map(|q| a.apply(q))),
            Seg::Cubic(p) => Seg::Cubic(p.map(|q| a.apply(q))),
            Seg::Ellipse {
                c,
                major,
                minor,
                t0,
                sweep,
            } => Seg::Ellipse {
                c: a.apply(*c),
                major: a.linear(*major),
                minor: a.linear(*minor),
                t0: *t0,
                sweep: *sweep,
            },
            Seg::Spline(s) => {
                let mut s = s.clone();
                for q in &mut s.ctrl {
                    *q = a.apply(*q);
                }
                Seg::Spline(s)
            }
        }
    }
}

impl Seg {
    pub fn start(&self) -> [f64; 2] {
        match self {
            Seg::Line(a, _) => *a,
            Seg::Arc { from, .. } => *from,
            Seg::Quad(p) => p[0],
            Seg::Cubic(p) => p[0],
            Seg::Ellipse {
                c,
                major,
                minor,
                t0,
                ..
            } => ellipse_point(*c, *major, *minor, *t0),
            Seg::Spline(s) => s.point(s.domain().0),
        }
    }

    pub fn end(&self) -> [f64; 2] {
        match self {
            Seg::Line(_, b) => *b,
            Seg::Arc { to, .. } => *to,
            Seg::Quad(p) => p[2],
            Seg::Cubic(p) => p[3],
            Seg::Ellipse {
                c,
                major,
                minor,
                t0,
                sweep,
            } => ellipse_point(*c, *major, *minor, t0 + sweep),
            Seg::Spline(s) => s.point(s.domain().1),
        }
    }

    /// Points whose bounding box holds the curve.
    fn for_each_control_point(&self, f: &mut impl FnMut([f64; 2])) {
        match self {
            Seg::Line(a, b) => {
                f(*a);
                f(*b);
            }
            Seg::Arc {
                c,
                r,
                sweep,
                from,
                to,
                ..
            } => {
                f(*from);
                f(*to);
                if sweep.abs() <= std::f64::consts::PI {
                    // At most a half turn: the arc lies in the rectangle over its chord
                    // as deep as its sagitta r (1 - cos(sweep / 2)) = 2 r sin^2(sweep / 4)
                    // (on the right of the chord for a counter-clockwise arc). The whole
                    // circle's box made a nearly straight arc (a bulge of 1e-16: a radius
                    // 1e16 times its chord) as large as its circle.
                    let d = [to[0] - from[0], to[1] - from[1]];
                    let len = d[0].hypot(d[1]);
                    if len > 0.0 {
                        let sag = 2.0 * r * (sweep / 4.0).sin().powi(2);
                        let k = sweep.signum() * sag / len;
                        let off = [k * d[1], -k * d[0]];
                        f([from[0] + off[0], from[1] + off[1]]);
                        f([to[0] + off[0], to[1] + off[1]]);
                        return;
                    }
                }
                // The whole circle's box: enough for an extent.
                f([c[0] - r, c[1] - r]);
                f([c[0] + r, c[1] + r]);
            }
            Seg::Quad(p) => p.iter().for_each(|q| f(*q)),
            Seg::Cubic(p) => p.iter().for_each(|q| f(*q)),
            Seg::Ellipse {
                c, major, minor, ..
            } => {
                let e = [
                    major[0].abs() + minor[0].abs(),
                    major[1].abs() + minor[1].abs(),
                ];
                f([c[0] - e[0], c[1] - e[1]]);
                f([c[0] + e[0], c[1] + e[1]]);
            }
            Seg::Spline(s) => s.ctrl.iter().for_each(|q| f(*q)),
        }
    }

    /// Appends the polygon of this curve after its start point (the end point last).
    fn flatten(&self, tol: f64, out: &mut Vec<[f64; 2]>, budget: usize) -> Result<(), String> {
        let room = |n: usize| {
            if n > budget {
                Err(too_many(tol))
            } else {
                Ok(n)
            }
        };
        match self {
            Seg::Line(_, b) => out.push(*b),
            Seg::Arc {
                c,
                r,
                a0,
                sweep,
                to,
                ..
            } => {
                // A chord of angle d sits r (1 - cos(d / 2)) = 2 r sin^2(d / 4) inside the
                // arc; at most a third of a turn per chord keeps a circle a triangle.
                let d = if tol >= *r {
                    f64::INFINITY
                } else {
                    4.0 * (tol / (2.0 * r)).sqrt().min(1.0).asin()
                };
                let d = d.min(2.0 * std::f64::consts::PI / 3.0);
                let n = room(((sweep.abs() / d).ceil() as usize).max(1))?;
                for k in 1..n {
                    let a = a0 + sweep * k as f64 / n as f64;
                    out.push([c[0] + r * a.cos(), c[1] + r * a.sin()]);
                }
                out.push(*to);
            }
            Seg::Quad(p) => {
                // |B - chord| <= h^2 / 8 max|B''|, B'' = 2 (p0 - 2 p1 + p2).
                let dd = norm(second_diff(p[0], p[1], p[2]));
                let n = room(steps(2.0 * dd, tol))?;
                for k in 1..n {
                    let t = k as f64 / n as f64;
                    let u = 1.0 - t;
                    out.push(lin3([u * u, 2.0 * u * t, t * t], [p[0], p[1], p[2]]));
                }
                out.push(p[2]);
            }
            Seg::Cubic(p) => {
                // max|B''| <= 6 max(|p0 - 2 p1 + p2|, |p1 - 2 p2 + p3|).
                let dd =
                    norm(second_diff(p[0], p[1], p[2])).max(norm(second_diff(p[1], p[2], p[3])));
                let n = room(steps(6.0 * dd, tol))?;
                for k in 1..n {
                    let t = k as f64 / n as f64;
                    let u = 1.0 - t;
                    let b = [u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t];
                    out.push([
                        b[0] * p[0][0] + b[1] * p[1][0] + b[2] * p[2][0] + b[3] * p[3][0],
                        b[0] * p[0][1] + b[1] * p[1][1] + b[2] * p[2][1] + b[3] * p[3][1],
                    ]);
                }
                out.push(p[3]);
            }
            Seg::Ellipse {
                c,
                major,
                minor,
                t0,
                sweep,
            } => {
                let f = |t: f64| ellipse_point(*c, *major, *minor, t);
                // Quarter turns at most, so no piece's chord misses a bulge in between.
                let m = ((sweep.abs() / (std::f64::consts::PI / 2.0)).ceil() as usize).max(1);
                let ts: Vec<f64> = (0..=m).map(|k| t0 + sweep * k as f64 / m as f64).collect();
                adaptive(&f, &ts, tol, out, budget)?;
            }
            Seg::Spline(s) => flatten_spline(s, tol, out, budget)?,
        }
        Ok(())
    }
}

/// Appends the polygon of a B-spline after its start point. Intervals may span many
/// knot spans, so the vertex count follows the tolerance rather than the knot count (a
/// fitted spline has hundreds of spans); each interval's error is measured at the
/// quarter points of every span it covers, where a span of a cubic can curve back within
/// itself.
fn flatten_spline(
    s: &BSpline,
    tol: f64,
    out: &mut Vec<[f64; 2]>,
    budget: usize,
) -> Result<(), String> {
    let (a, b) = s.domain();
    let mut knots: Vec<f64> = s.knots[s.degree..=s.ctrl.len()].to_vec();
    knots.dedup();
    debug_assert!(knots[0] == a && knots[knots.len() - 1] == b);
    let ts: Vec<f64> = (0..=4).map(|k| a + (b - a) * k as f64 / 4.0).collect();
    let probe = |t0: f64, t1: f64, ps: &mut Vec<f64>| {
        let i = knots.partition_point(|&k| k <= t0).saturating_sub(1);
        for w in knots[i..].windows(2) {
            if w[0] >= t1 {
                break;
            }
            for q in 0..4 {
                let t = w[0] + (w[1] - w[0]) * q as f64 / 4.0;
                if t > t0 && t < t1 {
                    ps.push(t);
                }
            }
        }
    };
    adaptive_probed(&|t| s.point(t), &ts, tol, out, budget, &probe)
}

impl Piece {
    pub fn start(&self) -> [f64; 2] {
        self.segs[0].start()
    }

    pub fn end(&self) -> [f64; 2] {
        self.segs[self.segs.len() - 1].end()
    }

    pub(crate) fn for_each_control_point(&self, mut f: impl FnMut([f64; 2])) {
        for s in &self.segs {
            s.for_each_control_point(&mut f);
        }
    }

    /// The polygon of the piece from its start to its end point, within `tol`, of at most
    /// `budget` vertices.
    pub fn flatten(&self, tol: f64, budget: usize) -> Result<Vec<[f64; 2]>, String> {
        let mut out = vec![self.start()];
        for s in &self.segs {
            let left = budget.saturating_sub(out.len());
            s.flatten(tol, &mut out, left)?;
            if out.len() > budget {
                return Err(too_many(tol));
            }
        }
        out.dedup();
        Ok(out)
    }
}

fn ellipse_point(c: [f64; 2], major: [f64; 2], minor: [f64; 2], t: f64) -> [f64; 2] {
    let (s, co) = t.sin_cos();
    [
        c[0] + co * major[0] + s * minor[0],
        c[1] + co * major[1] + s * minor[1],
    ]
}

fn second_diff(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> [f64; 2] {
    [a[0] - 2.0 * b[0] + c[0], a[1] - 2.0 * b[1] + c[1]]
}

fn lin3(w: [f64; 3], p: [[f64; 2]; 3]) -> [f64; 2] {
    [
        w[0] * p[0][0] + w[1] * p[1][0] + w[2] * p[2][0],
        w[0] * p[0][1] + w[1] * p[1][1] + w[2] * p[2][1],
    ]
}

/// Uniform steps that keep h^2 / 8 * `max_second` (h = 1 / n) within `tol`.
fn steps(max_second: f64, tol: f64) -> usize {
    let n = (max_second / (8.0 * tol)).sqrt().ceil();
    if n.is_finite() && n >= 1.0 {
        n.min(usize::MAX as f64) as usize
    } else {
        1
    }
}

/// Flattens the parametric curve `f` through the parameters `ts` (increasing or
/// decreasing), appending the points after `f(ts[0])`. An interval whose chord misses the
/// curve by e > tol (sampled at its quarter points) is cut into ceil(sqrt(e / tol)) equal
/// parts, since the chord error scales as the square of the step.
fn adaptive(
    f: &dyn Fn(f64) -> [f64; 2],
    ts: &[f64],
    tol: f64,
    out: &mut Vec<[f64; 2]>,
    budget: usize,
) -> Result<(), String> {
    adaptive_probed(f, ts, tol, out, budget, &|_, _, _| {})
}

/// [`adaptive`] measuring each interval's error also at the parameters `probe` adds
/// (those strictly inside the interval).
fn adaptive_probed(
    f: &dyn Fn(f64) -> [f64; 2],
    ts: &[f64],
    tol: f64,
    out: &mut Vec<[f64; 2]>,
    budget: usize,
    probe: &dyn Fn(f64, f64, &mut Vec<f64>),
) -> Result<(), String> {
    let start = out.len();
    let mut ps = Vec::new();
    // (t0, t1, depth), processed in order.
    let mut stack: Vec<(f64, f64, u32)> = ts.windows(2).rev().map(|w| (w[0], w[1], 0)).collect();
    while let Some((t0, t1, depth)) = stack.pop() {
        let (p0, p1) = (f(t0), f(t1));
        ps.clear();
        ps.extend([0.25, 0.5, 0.75].iter().map(|&s| t0 + (t1 - t0) * s));
        probe(t0.min(t1), t0.max(t1), &mut ps);
        let e = ps
            .iter()
            .map(|&t| seg_dist(f(t), p0, p1))
            .fold(0.0, f64::max);
        if e <= tol || depth >= 40 {
            out.push(p1);
            if out.len() - start > budget {
                return Err(too_many(tol));
            }
            continue;
        }
        let m = ((e / tol).sqrt().ceil() as usize).clamp(2, 64);
        for k in (0..m).rev() {
            let a = t0 + (t1 - t0) * k as f64 / m as f64;
            let b = t0 + (t1 - t0) * (k + 1) as f64 / m as f64;
            stack.push((a, b, depth + 1));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn max_radial_error(pts: &[[f64; 2]], r: f64) -> f64 {
        // Between consecutive vertices on a circle about 0, the chord's midpoint is the
        // farthest point from the circle.
        pts.windows(2)
            .map(|w| r - (0.5 * (w[0][0] + w[1][0])).hypot(0.5 * (w[0][1] + w[1][1])))
            .fold(0.0, f64::max)
    }

    #[test]
    fn arc_vertex_count_is_the_fewest_within_the_sagitta() {
        let (r, tol) = (10.0, 1e-3);
        let seg = Seg::Arc {
            c: [0.0, 0.0],
            r,
            a0: 0.0,
            sweep: PI,
            from: [r, 0.0],
            to: [-r, 0.0],
        };
        let mut out = vec![seg.start()];
        seg.flatten(tol, &mut out, usize::MAX).unwrap();
        let err = max_radial_error(&out, r);
        assert!(err <= tol && err > 0.7 * tol, "{err}");
        // One chord fewer would exceed the tolerance.
        let n = out.len() - 1;
        let sag = r * (1.0 - (PI / (n - 1) as f64 / 2.0).cos());
        assert!(sag > tol, "{n} chords, {sag}");
    }

    #[test]
    fn cubic_quarter_circle_is_within_tolerance() {
        // The classic quarter-circle cubic (radial error 2.7e-4 r): flatten at a looser
        // tolerance than that and compare with the cubic itself, densely sampled.
        let k = 0.552_284_749_831;
        let p = [[1.0, 0.0], [1.0, k], [k, 1.0], [0.0, 1.0]];
        let tol = 1e-3;
        let seg = Seg::Cubic(p);
        let mut out = vec![seg.start()];
        seg.flatten(tol, &mut out, usize::MAX).unwrap();
        for i in 0..=1000 {
            let t = i as f64 / 1000.0;
            let u = 1.0 - t;
            let b = [u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t];
            let q = [
                (0..4).map(|j| b[j] * p[j][0]).sum::<f64>(),
                (0..4).map(|j| b[j] * p[j][1]).sum::<f64>(),
            ];
            let d = out
                .windows(2)
                .map(|w| seg_dist(q, w[0], w[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol, "{t}: {d}");
        }
        // Near the fewest chords of sagitta tol on a unit quarter circle (18).
        let fewest = (PI / 2.0 / (4.0 * (tol / 2.0).sqrt().asin())).ceil() as usize;
        assert!(
            out.len() - 1 <= fewest * 5 / 4,
            "{} chords, {fewest}",
            out.len() - 1
        );
    }

    #[test]
    fn ellipse_arcs_are_within_tolerance() {
        // Semi-axes 5 and 2, turned by 30 degrees, from t = 0.3 through 4 radians.
        let (s, c) = (PI / 6.0).sin_cos();
        let major = [5.0 * c, 5.0 * s];
        let minor = [-2.0 * s, 2.0 * c];
        let (t0, sweep) = (0.3, 4.0);
        let seg = Seg::Ellipse {
            c: [1.0, -1.0],
            major,
            minor,
            t0,
            sweep,
        };
        let tol = 1e-4;
        let mut out = vec![seg.start()];
        seg.flatten(tol, &mut out, usize::MAX).unwrap();
        let f = |t: f64| ellipse_point([1.0, -1.0], major, minor, t);
        assert_eq!(out[out.len() - 1], f(t0 + sweep));
        let mut worst: f64 = 0.0;
        for i in 0..=20_000 {
            let q = f(t0 + sweep * i as f64 / 20_000.0);
            let d = out
                .windows(2)
                .map(|w| seg_dist(q, w[0], w[1]))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
        assert!(worst <= tol && worst > 0.3 * tol, "{worst}");
    }

    #[test]
    fn many_span_splines_follow_the_tolerance_and_stay_within_it() {
        // A clamped cubic through 200 control points on a gentle wave: its 197 knot
        // spans must not get 4 vertices each whatever the tolerance.
        let n = 200;
        let ctrl: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let x = i as f64 / (n - 1) as f64 * 100.0;
                [x, 5.0 * (x / 30.0).sin()]
            })
            .collect();
        let mut knots = vec![0.0; 4];
        knots.extend((1..n - 3).map(|k| k as f64));
        knots.extend([(n - 3) as f64; 4]);
        let s = BSpline::new(3, knots, ctrl, vec![]).unwrap();
        let (a, b) = s.domain();
        let mut counts = Vec::new();
        for tol in [1e-1, 1e-2, 1e-3] {
            let seg = Seg::Spline(s.clone());
            let mut out = vec![seg.start()];
            seg.flatten(tol, &mut out, usize::MAX).unwrap();
            let worst = (0..=20_000)
                .map(|i| {
                    let q = s.point(a + (b - a) * i as f64 / 20_000.0);
                    out.windows(2)
                        .map(|w| seg_dist(q, w[0], w[1]))
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max);
            assert!(worst <= tol, "{tol}: {worst}");
            counts.push(out.len());
        }
        assert!(
            counts[0] < 100 && counts[0] < counts[1] && counts[1] < counts[2],
            "{counts:?}"
        );
    }

    #[test]
    fn rational_quadratic_spline_is_a_circle() {
        // A full circle as 4 rational quadratic spans (weights sqrt(2)/2 on the corners).
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let ctrl = vec![
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [-1.0, 1.0],
            [-1.0, 0.0],
            [-1.0, -1.0],
            [0.0, -1.0],
            [1.0, -1.0],
            [1.0, 0.0],
        ];
        let weights = vec![1.0, w, 1.0, w, 1.0, w, 1.0, w, 1.0];
        let knots = vec![0., 0., 0., 1., 1., 2., 2., 3., 3., 4., 4., 4.];
        let s = BSpline::new(2, knots, ctrl, weights).unwrap();
        for i in 0..=100 {
            let q = s.point(4.0 * i as f64 / 100.0);
            assert!((q[0].hypot(q[1]) - 1.0).abs() < 1e-12, "{q:?}");
        }
        let seg = Seg::Spline(s);
        let mut out = vec![seg.start()];
        seg.flatten(1e-4, &mut out, usize::MAX).unwrap();
        let err = max_radial_error(&out, 1.0);
        assert!(err <= 1e-4, "{err}");
        // The optimum is ~2 pi / (4 asin(sqrt(5e-5))) = 222 chords.
        assert!(out.len() < 2 * 222, "{}", out.len());
        assert!(BSpline::new(2, vec![0.0; 5], vec![[0.0; 2]; 3], vec![]).is_err());
    }
}
