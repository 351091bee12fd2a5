//! Plane geometry on `[f64; 2]` points, written once for every module: distances, the
//! closest point of a segment, bounding boxes and orientation. Each function's arithmetic
//! is in a fixed order, and callers rely on its bits (the analysis's results are compared
//! bit for bit), so a change of operation order here is a change of behaviour.

/// The distance between two points (`hypot`).
#[inline]
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The squared distance between two points.
#[inline]
pub fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// The length of a vector (`hypot`).
#[inline]
pub fn norm(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

/// The cross product a x b of two vectors.
#[inline]
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// (b - a) x (c - a) in plain f64: positive when a, b, c turn counter-clockwise, as far as
/// rounding allows. A magnitude (a collinearity tolerance, a convexity test on clean
/// input); where a decision needs the exact sign, [`orient_exact`].
#[inline]
pub fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The same determinant with its sign exact (Shewchuk's adaptive predicate): positive when
/// a, b, c turn counter-clockwise, zero only when they are exactly collinear. Plain f64
/// rounds a vertex 1e-17 off an edge onto it, or onto the wrong side.
pub fn orient_exact(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let p = |q: [f64; 2]| robust::Coord { x: q[0], y: q[1] };
    robust::orient2d(p(a), p(b), p(c))
}

/// Whether `p` lies in the bounding box of segment a-b (closed): for a point collinear
/// with the segment, whether it lies on it.
#[inline]
pub fn in_segment_box(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// The parameter t in [0, 1] of the point a + t (b - a) of segment a-b closest to `p`
/// (0 for a segment of no length).
#[inline]
pub fn segment_param(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The distance from `p` to segment a-b: `hypot` of p - a - t (b - a), t from
/// [`segment_param`].
#[inline]
pub fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let t = segment_param(p, a, b);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// The point a + t (b - a) of segment a-b closest to `p`, t from [`segment_param`]. (Its
/// [`dist`] to `p` rounds differently from [`seg_dist`]; each caller keeps the one its
/// results follow.)
#[inline]
pub fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let t = segment_param(p, a, b);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    [a[0] + t * dx, a[1] + t * dy]
}

/// The bounding box (lower-left, upper-right corners) of points `p`; for no points, the
/// empty box (+inf, -inf).
pub fn bbox(p: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for q in p {
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distances_and_closest_points() {
        let (a, b) = ([0.0, 0.0], [4.0, 0.0]);
        assert_eq!(seg_dist([2.0, 3.0], a, b), 3.0);
        assert_eq!(seg_dist([7.0, 4.0], a, b), 5.0);
        assert_eq!(closest_on_segment([-1.0, 1.0], a, b), a);
        assert_eq!(closest_on_segment([1.0, 1.0], a, b), [1.0, 0.0]);
        assert_eq!(seg_dist([3.0, 4.0], a, a), 5.0);
        assert_eq!(orient(a, b, [1.0, 1.0]), 4.0);
        assert!(orient_exact(a, b, [1.0, -1e-300]) < 0.0);
        assert_eq!(bbox(&[[1.0, 5.0], [-2.0, 3.0]]), ([-2.0, 3.0], [1.0, 5.0]));
    }
}
