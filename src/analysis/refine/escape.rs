//! Whether a refined end touches the escape set, with the shortcut by the part's hull that
//! answers it without samples where a finger of each plate lies well inside its extent.

use super::add;
use crate::analysis::exact::ExactEvaluator;

/// Whether the escape set (G = +inf: no finger of a plate touches the part) lies within 1e-4
/// rho of u. A refinement that ends there found no minimum: G falls all the way to the
/// place where the part slips out between the fingers, so the grid minimum it started
/// from holds nothing.
pub fn touches_escape(ex: &ExactEvaluator, u: [f64; 2]) -> bool {
    if ex.switches.proofs() && escape_free(ex, u, 1e-4 * ex.rho) {
        return false;
    }
    [1e-9, 1e-6, 1e-4].iter().any(|&r| {
        // One window about u serves the circle's 64 calls (speed only).
        ex.focus(u, r * ex.rho);
        (0..64).any(|k| {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            ex.g(add(u, [a.cos(), a.sin()], r * ex.rho)) == f64::INFINITY
        })
    })
}

/// Whether G is finite at every pose the evaluator can form within `r` of u (rounding
/// included): no plate misses the part there, and the stroke has no maximum. A polygon's
/// boundary is a closed loop, so a vertical line x = f between its leftmost and its
/// rightmost vertex meets one of its edges, and the evaluator counts an edge whose ends
/// lie on either side of f or on it (`reference::segment_at`): that finger's height is
/// finite. So where the placed hull's extent at u, narrowed by how far any vertex can
/// move within r (r in x, |p| r / rho by the turn) and by a bound on the rounding, holds
/// a finger of each plate (the lower plate's mirror keeps x), none of
/// [`touches_escape`]'s samples is escape, and its answer is known without them.
fn escape_free(ex: &ExactEvaluator, u: [f64; 2], r: f64) -> bool {
    if ex.gripper.stroke().max() < f64::INFINITY {
        return false;
    }
    let (hull, big) = ex.hull.get_or_init(|| {
        let v = ex.part.vertices();
        let hull: Vec<[f64; 2]> = crate::model::polygon::hull_indices(v)
            .into_iter()
            .map(|k| v[k])
            .collect();
        let big = hull
            .iter()
            .fold(0.0f64, |m, p| m.max(p[0].abs() + p[1].abs()));
        (hull, big)
    });
    let big = *big;
    let theta = u[1] / ex.rho;
    let (s, c) = theta.sin_cos();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in hull {
        let x = c * p[0] - s * p[1];
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let f = ex.gripper.fingers();
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // The turn moves a vertex by at most |p| dtheta, and r bounds both dx and rho dtheta
    // (with room for the circle's own rounding); the slop bounds the rounding of both
    // placements (theta itself, sin and cos, the products, the shift by x) many times over.
    let reach = r * (1.0 + 1e-6) * (1.0 + big / ex.rho);
    let slop = 1e-12 * (big + u[0].abs() + fmax) + 64.0 * f64::EPSILON * big * (theta.abs() + 2.0);
    let (lo, hi) = (lo + u[0] + reach + slop, hi + u[0] - reach - slop);
    let inside = |v: f64| lo <= v && v <= hi;
    (inside(f[0]) || inside(f[1])) && (inside(f[2]) || inside(f[3]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Gripper, Part, Stroke};
    use crate::Origin;

    /// `escape_free` against the evaluator: random star-shaped parts (convex and notched,
    /// 5 to 400 vertices, so the tree and the windows serve the larger ones), poses that
    /// put one finger of a plate just inside or just outside the placed part's extent (by
    /// 1e-9 to 1e-2 rho), discs and points. Wherever it says free, G is finite at 600
    /// samples within r of u (on the circle the refinement samples, and inside it), and
    /// `touches_escape` answers as it does without the shortcut. Both answers occur often,
    /// it says free wherever a finger of each plate lies more than twice the reach inside
    /// (it is not vacuous), and some poses it refuses really touch escape. Fails when the
    /// turn's reach (|p| r / rho) is dropped from the bound.
    #[test]
    fn escape_free_holds_where_it_says() {
        let mut rng = crate::rng::Rng::new(0x0bad_cafe_f00d_1234);
        let mut rnd = || rng.unit();
        let (mut free, mut refused, mut escaping, mut deep, mut deep_free) = (0, 0, 0, 0, 0);
        for case in 0..30 {
            let nv = [5, 12, 40, 90, 400][case % 5];
            let notch = case % 2 == 1;
            let v: Vec<[f64; 2]> = (0..nv)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k as f64 + 0.3 * rnd()) / nv as f64;
                    let r = if notch && k % 2 == 1 { 0.6 } else { 1.0 } * (0.8 + 0.4 * rnd());
                    [20.0 * r * a.cos(), 20.0 * r * a.sin()]
                })
                .collect();
            let part = Part::from_vertices("t", "mm", &v, Origin::Centroid).unwrap();
            let radius = [0.0, 0.0, 0.5][case % 3];
            let f = [
                -8.0 - 6.0 * rnd(),
                3.0 + 9.0 * rnd(),
                -5.0 - 9.0 * rnd(),
                6.0 + 6.0 * rnd(),
            ];
            let g = Gripper::new(f, radius, Stroke::default()).unwrap();
            let ex = ExactEvaluator::new(&part, &g);
            let no = ExactEvaluator::new(&part, &g).without_proofs();
            let rho = ex.rho;
            let r = 1e-4 * rho;
            for _ in 0..40 {
                let th = 6.0 * rnd() - 3.0 + 40.0 * (rnd() - 0.5).round();
                let (s, c) = th.sin_cos();
                let xs = part.vertices().iter().map(|p| c * p[0] - s * p[1]);
                let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
                // Finger k at the left or the right end of the extent, `gap` inside it
                // (negative: outside).
                let k = (rnd() * 4.0) as usize;
                let left = rnd() < 0.5;
                let mag = 10f64.powf(-9.0 + 7.0 * rnd()) * rho;
                let gap = if rnd() < 0.8 { mag } else { -mag };
                let x = if left {
                    f[k] - gap - lo
                } else {
                    f[k] + gap - hi
                };
                let u = ex.from_pose(x, th);
                let said = escape_free(&ex, u, r);
                // A finger of each plate more than twice the reach inside the extent.
                let m = 4.0 * r * (1.0 + 30.0 / rho);
                let ins = |v: f64| lo + x + m < v && v < hi + x - m;
                if (ins(f[0]) || ins(f[1])) && (ins(f[2]) || ins(f[3])) {
                    deep += 1;
                    deep_free += said as usize;
                }
                assert_eq!(
                    touches_escape(&ex, u),
                    touches_escape(&no, u),
                    "case {case}: the shortcut changed the answer at {u:?}"
                );
                if !said {
                    refused += 1;
                    escaping += touches_escape(&no, u) as usize;
                    continue;
                }
                free += 1;
                for j in 0..600 {
                    let a = rnd() * std::f64::consts::TAU;
                    let h = if j % 2 == 0 { r } else { r * rnd().sqrt() };
                    let q = add(u, [a.cos(), a.sin()], h);
                    assert!(
                        ex.g(q).is_finite(),
                        "case {case}: said free at {u:?}, but G escapes at {q:?}"
                    );
                }
            }
        }
        assert!(
            free >= 200 && refused >= 100,
            "free {free}, refused {refused}"
        );
        assert!(escaping >= 30, "only {escaping} refused poses touch escape");
        assert!(
            deep >= 200 && deep_free == deep,
            "free at {deep_free} of {deep} deep poses"
        );
    }
}
