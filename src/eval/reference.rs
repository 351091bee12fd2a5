//! The reference evaluator: f64, every finger against every edge and vertex, written to be
//! plainly right rather than fast. It is the oracle of every test and the exact evaluator
//! the analysis refines minima with.

use crate::model::{GridAxes, Gripper, Part};

use super::Surface;

/// The part placed at pose (x, 0, theta): vertex p goes to R(theta) p + (x, 0).
pub fn place(part: &Part, x: f64, theta: f64) -> Vec<[f64; 2]> {
    let (s, c) = theta.sin_cos();
    part.vertices()
        .iter()
        .map(|p| [c * p[0] - s * p[1] + x, s * p[0] + c * p[1]])
        .collect()
}

/// Height at which a disc of radius `r` coming down along x = f first touches the placed
/// polygon `poly` (its boundary suffices: the highest point of B + disc on a line lies on
/// the boundary's sum). `-inf` when the line misses.
pub fn top(poly: &[[f64; 2]], f: f64, r: f64) -> f64 {
    let n = poly.len();
    let mut best = f64::NEG_INFINITY;
    for k in 0..n {
        let a = poly[k];
        let b = poly[(k + 1) % n];
        best = best.max(capsule_top(a, b, f, r));
    }
    best
}

/// Height at which a disc coming up along x = f first touches: `+inf` when it misses.
pub fn bot(poly: &[[f64; 2]], f: f64, r: f64) -> f64 {
    let flipped: Vec<[f64; 2]> = poly.iter().map(|p| [p[0], -p[1]]).collect();
    -top(&flipped, f, r)
}

/// The top of segment (a, b) swept by a disc of radius r, on the line x = f: the capsule's
/// boundary is the two end arcs and the segment offset by +-r along its normal. Public so
/// the analysis's allocation-free evaluator computes the very same bits. (Always inlined:
/// the exact evaluator's hot loops call it from several places.)
#[inline(always)]
pub fn capsule_top(a: [f64; 2], b: [f64; 2], f: f64, r: f64) -> f64 {
    let mut best = segment_at(a, b, f);
    if r > 0.0 {
        for p in [a, b] {
            let w = p[0] - f;
            if w.abs() <= r {
                best = best.max(p[1] + (r * r - w * w).max(0.0).sqrt());
            }
        }
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        let (nx, ny) = (-dy / len, dx / len);
        for s in [1.0, -1.0] {
            let (ox, oy) = (s * r * nx, s * r * ny);
            best = best.max(segment_at(
                [a[0] + ox, a[1] + oy],
                [b[0] + ox, b[1] + oy],
                f,
            ));
        }
    }
    best
}

/// Highest point of segment (a, b) on the line x = f, or -inf.
#[inline]
fn segment_at(a: [f64; 2], b: [f64; 2], f: f64) -> f64 {
    let (lo, hi) = (a[0].min(b[0]), a[0].max(b[0]));
    if f < lo || f > hi {
        return f64::NEG_INFINITY;
    }
    if a[0] == b[0] {
        return a[1].max(b[1]);
    }
    let t = (f - a[0]) / (b[0] - a[0]);
    a[1] + t * (b[1] - a[1])
}

/// Every finger's touch height at one pose: `[top(f1), top(f2), bot(f3), bot(f4)]`.
pub fn finger_heights(part: &Part, gripper: &Gripper, x: f64, theta: f64) -> [f64; 4] {
    let poly = place(part, x, theta);
    let f = gripper.fingers();
    let r = gripper.finger_radius();
    [
        top(&poly, f[0], r),
        top(&poly, f[1], r),
        bot(&poly, f[2], r),
        bot(&poly, f[3], r),
    ]
}

/// G from the four finger heights, per docs/model.md section 2: +inf where a plate misses or G
/// exceeds the stroke, never below the stroke's minimum.
pub fn combine(h: [f64; 4], gripper: &Gripper) -> f64 {
    let upper = h[0].max(h[1]);
    let lower = h[2].min(h[3]);
    if upper == f64::NEG_INFINITY || lower == f64::INFINITY {
        return f64::INFINITY;
    }
    let g = upper - lower;
    if g > gripper.stroke().max() {
        return f64::INFINITY;
    }
    g.max(gripper.stroke().min())
}

/// The attractive function G(x, theta).
pub fn g(part: &Part, gripper: &Gripper, x: f64, theta: f64) -> f64 {
    combine(finger_heights(part, gripper, x, theta), gripper)
}

/// The whole grid, cell by cell (single-threaded: it is the oracle, not a fast path).
pub fn evaluate(part: &Part, gripper: &Gripper, axes: &GridAxes) -> Surface {
    let mut s = Surface {
        axes: *axes,
        data: Vec::with_capacity(axes.cells()),
    };
    evaluate_into(part, gripper, axes, &mut s);
    s
}

/// [`evaluate`] into `out` (any earlier surface), reusing its buffer. Under a stop asked
/// for ([`crate::cancel`]) the rows not yet begun are NaN; the caller reports the
/// interruption.
pub fn evaluate_into(part: &Part, gripper: &Gripper, axes: &GridAxes, out: &mut Surface) {
    out.axes = *axes;
    out.data.clear();
    let stop = crate::cancel::current();
    for j in 0..axes.ntheta() {
        if stop.stopped() {
            out.data.resize(axes.cells(), f32::NAN);
            return;
        }
        let th = axes.theta(j);
        for i in 0..axes.nx() {
            out.data.push(g(part, gripper, axes.x(i), th) as f32);
        }
    }
}
