//! The exact check of a squeeze's end state, independent of the engine's own contacts:
//! how deep any peg lies in the part, and the plate distance against the exact G of the
//! geometry the engine simulated. A rigid-body engine resolves contacts only to within
//! its tolerances and can let a thin shape through another (tunnelling, a seam between
//! two convex pieces of the part); such an end is an *engine fault*, never a verdict on
//! the analysis.
//!
//! A peg is the finger's tip disc (radius r; 0 for a point finger) swept along its shaft
//! to the plate: the Minkowski sum of the ray from the tip centre away from the other
//! plate with the disc. Its penetration into the part is
//! `max over the ray of (r - sd(p))`, where sd is the signed distance to the part's
//! boundary (negative inside), clamped at 0: the depth of the deepest point of the peg
//! inside the part. It is found exactly where the ray stays outside the part (r minus
//! the segment-to-polygon distance) and by a Lipschitz branch and bound to 1e-9 D where
//! it crosses into it (sd is 1-Lipschitz along the ray).

use crate::analysis::exact::ExactEvaluator;
use crate::geometry::{closest_on_segment, dist, in_segment_box, orient_exact};
use crate::model::Gripper;

/// A peg in the world frame: its tip centre, the direction of its shaft (+1: up, the
/// upper plate's; -1: down), its radius and the shaft's length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peg {
    pub tip: [f64; 2],
    pub up: f64,
    pub radius: f64,
    pub length: f64,
}

/// The part's vertices placed at pose (x, y, theta): rotated by theta about the part
/// frame's origin, then moved by (x, y) (the engine's and G's convention).
pub fn placed(vertices: &[[f64; 2]], pose: [f64; 3]) -> Vec<[f64; 2]> {
    let (s, c) = pose[2].sin_cos();
    vertices
        .iter()
        .map(|v| [c * v[0] - s * v[1] + pose[0], s * v[0] + c * v[1] + pose[1]])
        .collect()
}

/// The four pegs with the plates' tip lines at `upper` and `lower` (F1, F2 up; F3, F4
/// down).
pub fn pegs(gripper: &Gripper, radius: f64, upper: f64, lower: f64, length: f64) -> [Peg; 4] {
    let f = gripper.fingers();
    let peg = |x: f64, y: f64, up: f64| Peg {
        tip: [x, y],
        up,
        radius,
        length,
    };
    [
        peg(f[0], upper, 1.0),
        peg(f[1], upper, 1.0),
        peg(f[2], lower, -1.0),
        peg(f[3], lower, -1.0),
    ]
}

fn seg_point_dist(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    dist(p, closest_on_segment(p, a, b))
}

/// Distance from p to the polygon's boundary.
fn boundary_dist(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| seg_point_dist(poly[i], poly[(i + 1) % n], p))
        .fold(f64::INFINITY, f64::min)
}

/// Whether two closed segments intersect (exact orientation signs).
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let o = orient_exact;
    let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
    let on = in_segment_box;
    let straddles = |p: f64, q: f64| (p > 0.0 && q < 0.0) || (p < 0.0 && q > 0.0);
    (straddles(d1, d2) && straddles(d3, d4))
        || (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// Distance between two segments (0 where they meet).
fn seg_seg_dist(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    if segments_meet(a, b, c, d) {
        return 0.0;
    }
    seg_point_dist(c, d, a)
        .min(seg_point_dist(c, d, b))
        .min(seg_point_dist(a, b, c))
        .min(seg_point_dist(a, b, d))
}

/// Whether p lies strictly inside the polygon (crossing number; points on the boundary
/// may go either way, where the depth is 0 anyway).
fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = poly.len();
    let mut c = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let xc = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < xc {
                c = !c;
            }
        }
    }
    c
}

/// The most evaluations the branch and bound spends on one peg. A peg deep inside a long
/// straight arm (where the depth is constant along a stretch) is cut off there with the
/// best depth found so far, which is then far beyond any fault threshold anyway.
const MAX_EVALS: usize = 4000;

/// The penetration depth of `peg` into the polygon `poly` (world frame, either
/// orientation), 0 when they are apart or touch.
pub fn penetration(poly: &[[f64; 2]], peg: &Peg) -> f64 {
    let a = peg.tip;
    let b = [peg.tip[0], peg.tip[1] + peg.up * peg.length];
    let n = poly.len();
    let crosses =
        (0..n).any(|i| segments_meet(a, b, poly[i], poly[(i + 1) % n])) || inside(poly, a);
    if !crosses {
        let d = (0..n)
            .map(|i| seg_seg_dist(a, b, poly[i], poly[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min);
        return (peg.radius - d).max(0.0);
    }
    // depth(t) = -sd(p(t)) on [0, length]; 1-Lipschitz in t.
    let at = |t: f64| {
        let p = [a[0], a[1] + peg.up * t];
        let d = boundary_dist(poly, p);
        if inside(poly, p) {
            d
        } else {
            -d
        }
    };
    let tol = 1e-9 * peg.length.max(f64::MIN_POSITIVE);
    let (f0, f1) = (at(0.0), at(peg.length));
    let mut best = f0.max(f1);
    let mut stack = vec![(0.0, peg.length, f0, f1)];
    let mut evals = 2;
    while let Some((lo, hi, flo, fhi)) = stack.pop() {
        // The most depth(t) can reach on [lo, hi] given its ends and slope <= 1.
        let bound = (flo + fhi + (hi - lo)) / 2.0;
        if bound <= best + tol || evals >= MAX_EVALS {
            continue;
        }
        let mid = 0.5 * (lo + hi);
        let fm = at(mid);
        evals += 1;
        best = best.max(fm);
        stack.push((lo, mid, flo, fm));
        stack.push((mid, hi, fm, fhi));
    }
    (peg.radius + best).max(0.0)
}

/// The largest penetration of any of `pegs` into the part placed at `pose`.
pub fn max_penetration(vertices: &[[f64; 2]], pose: [f64; 3], pegs: &[Peg]) -> f64 {
    let poly = placed(vertices, pose);
    pegs.iter()
        .map(|p| penetration(&poly, p))
        .fold(0.0, f64::max)
}

/// The plate distance `plates` against the exact G near the end pose `u` (in (x, rho
/// theta)), over the evaluators `exacts` (one per peg radius the end may stand for): 0
/// when some pose within `reach` of u (sampled: u itself and 32 directions at 1/8, 1/4,
/// 1/2, 3/4 and all of reach) has G of one of them on either side of it, else the signed
/// gap to the nearest sampled G (negative: the plates are closer than any of those poses
/// allows). G jumps at a cliff (a vertex or an edge of the part crossing a finger line),
/// where an end within the engine's resolution of the edge is no fault; an end beyond
/// `reach` of any consistent pose is. The caller's reach is the fault threshold plus
/// twice the end's penetration: a peg pressed into the side of the part by p is p from
/// a pose where it only touches, and there G may be on the cliff's other side.
pub fn plates_against_g(exacts: &[&ExactEvaluator], u: [f64; 2], plates: f64, reach: f64) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    // `at_u`: G at the end pose itself counts even where it is infinite (the fingers
    // miss there: the plates are below it); around it only finite levels count.
    let mut take = |g: f64, at_u: bool| {
        if g.is_finite() || (at_u && !g.is_nan()) {
            lo = lo.min(g);
            hi = hi.max(g);
        }
    };
    for ex in exacts {
        take(ex.g(u), true);
        for k in 0..32 {
            let a = std::f64::consts::TAU * k as f64 / 32.0;
            for r in [
                0.125 * reach,
                0.25 * reach,
                0.5 * reach,
                0.75 * reach,
                reach,
            ] {
                take(ex.g([u[0] + r * a.cos(), u[1] + r * a.sin()]), false);
            }
        }
    }
    if !lo.is_finite() {
        return f64::NAN;
    }
    if plates < lo {
        plates - lo
    } else if plates > hi {
        plates - hi
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: [[f64; 2]; 4] = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];

    fn peg(x: f64, y: f64, up: f64, radius: f64) -> Peg {
        Peg {
            tip: [x, y],
            up,
            radius,
            length: 10.0,
        }
    }

    #[test]
    fn a_peg_above_the_part_does_not_penetrate() {
        assert_eq!(penetration(&SQUARE, &peg(1.0, 2.5, 1.0, 0.0)), 0.0);
        // A disc 0.3 above the top with radius 0.4 overlaps it by 0.1.
        let d = penetration(&SQUARE, &peg(1.0, 2.3, 1.0, 0.4));
        assert!((d - 0.1).abs() < 1e-12, "{d}");
    }

    #[test]
    fn a_point_peg_through_the_part_is_as_deep_as_the_part_is_half_wide() {
        // The shaft runs up from y = 0.5 through the square at x = 0.7: its deepest
        // point is 0.7 from the left side.
        let d = penetration(&SQUARE, &peg(0.7, 0.5, 1.0, 0.0));
        assert!((d - 0.7).abs() < 1e-8, "{d}");
        // A lower plate's peg reaching up into the bottom by 0.25.
        let d = penetration(&SQUARE, &peg(1.0, 0.25, -1.0, 0.0));
        assert!((d - 0.25).abs() < 1e-8, "{d}");
    }

    /// A square with a slit from the top down to its middle, 0.9 r wide, under the upper
    /// plate's only finger that meets the part.
    fn slit_square(r: f64) -> crate::model::Part {
        let h = 0.45 * r;
        let v = [
            [-5.0, -5.0],
            [5.0, -5.0],
            [5.0, 5.0],
            [h, 5.0],
            [h, 0.0],
            [-h, 0.0],
            [-h, 5.0],
            [-5.0, 5.0],
        ];
        crate::model::Part::from_vertices("slit", "mm", &v, crate::model::Origin::Centroid).unwrap()
    }

    #[test]
    fn a_peg_pressed_into_a_gap_narrower_than_it_stands_for_the_shrunk_peg() {
        use crate::model::{Gripper, Stroke};
        let r = 1e-3;
        let part = slit_square(r);
        let fingers = [0.0, 20.0, -3.0, 3.0];
        let full = Gripper::new(fingers, r, Stroke::default()).unwrap();
        // Pressed 0.6 r into both sides of the slit: a peg of 0.4 r fits.
        let shrunk = Gripper::new(fingers, 0.4 * r, Stroke::default()).unwrap();
        let (ex_full, ex_shrunk) = (
            ExactEvaluator::new(&part, &full),
            ExactEvaluator::new(&part, &shrunk),
        );
        let u = ex_full.from_pose(0.0, 0.0);
        let (g_full, g_shrunk) = (ex_full.g(u), ex_shrunk.g(u));
        // The full peg stands on the slit's edges, the shrunk one at its bottom (G is
        // between the tip lines, the discs' radii included).
        assert!(
            (g_full - g_shrunk - 5.0).abs() < 2.0 * r,
            "{g_full} {g_shrunk}"
        );
        let alone = plates_against_g(&[&ex_full], u, g_shrunk, 0.0);
        assert_eq!(alone, g_shrunk - g_full);
        assert_eq!(
            plates_against_g(&[&ex_full, &ex_shrunk], u, g_shrunk, 0.0),
            0.0
        );
        // Plates below both are still caught.
        let below = plates_against_g(&[&ex_full, &ex_shrunk], u, g_shrunk - 0.01, 0.0);
        assert!((below + 0.01).abs() < 1e-9, "{below}");
    }

    #[test]
    fn a_shaft_through_a_thin_arm_is_caught() {
        // An L whose arm (0.1 thick) passes over the tip: the tip is outside, below the
        // arm, and the shaft goes up through it.
        let l = [
            [0.0, 0.0],
            [0.2, 0.0],
            [0.2, 1.0],
            [3.0, 1.0],
            [3.0, 1.1],
            [0.0, 1.1],
        ];
        let d = penetration(&l, &peg(2.0, 0.5, 1.0, 0.0));
        assert!((d - 0.05).abs() < 1e-8, "{d}");
    }
}
