//! When a stopped squeeze is a rest. A damped engine slows down as the slope of G flattens
//! and can stop on a shallow slope (its motion per window falls under the rest tolerance)
//! well short of the minimum; that is not where the gripper leaves the part. A stop is a
//! rest only when no pose reachable downhill on the exact G is lower by more than the
//! persistence tolerance, the same depth below which the analysis does not count a basin.
//!
//! "Reachable" is what the part can get to from the stop without G rising by more than
//! the persistence tolerance: a best-first search over a lattice of spacing 1e-3 of the
//! part's radius about the stop, in u = (x, rho theta), through lattice points with G no
//! higher than the stop's level plus the tolerance, lowest first, up to [`MAX_CALLS`]
//! calls of G. It walks along flat valleys (where every finger touches a vertex, G does
//! not change with x, and a frictionless engine has no force to move the part) as well
//! as down slopes; where that lattice finds nothing, a ten times finer one follows
//! valleys narrower than its spacing. Where it finds a point lower than the level less
//! the drop threshold, a pattern search (16 directions, the step doubled after each
//! success and halved after each failure) and then the analysis's descent (which follows
//! V-shaped valleys) take it on down to the lowest pose they reach.

use crate::analysis::exact::ExactEvaluator;
use crate::analysis::refine;
use crate::analysis::refine::reach::{lattice_search, LATTICES, MAX_CALLS};

pub use crate::analysis::refine::reach::connected;

const DIRECTIONS: usize = 16;

/// The lowest pose (in u) reachable from `u`, where the plates stand at level `g`
/// (module doc), when it is lower than `g - drop`; None when the stop is a rest. `rise`:
/// how far G may rise on the way (the persistence tolerance) above the stop's level.
/// Where a descent ends in a dip, the search goes on from there under the same ceiling,
/// up to [`ROUNDS`] times.
pub fn lower_pose(
    ex: &ExactEvaluator,
    u: [f64; 2],
    g: f64,
    rise: f64,
    drop: f64,
) -> Option<[f64; 2]> {
    if !g.is_finite() {
        return None;
    }
    let (mut cur, mut level) = (u, g);
    let mut best = None;
    for _ in 0..ROUNDS {
        let target = level - drop;
        let below = |_: [f64; 2], gp: f64| gp < target;
        let Some(found) = LATTICES
            .iter()
            .find_map(|&(h, calls)| lattice_search(ex, cur, g + rise, h * ex.rho, calls, below))
        else {
            break;
        };
        // The pattern search strides down open slopes; the analysis's descent goes on
        // along a V-shaped valley, where no pattern direction is lower.
        let (p, _) = descend(ex, found, ex.g(found));
        let (end, g_end, _) = refine::descend(ex, p, 1e-3 * ex.rho, 1e-9 * ex.rho);
        best = Some(end);
        (cur, level) = (end, g_end);
    }
    best
}

/// Rounds of search and descent one rest check makes ([`lower_pose`]).
const ROUNDS: usize = 4;

/// The pattern search of the module doc: where it ends and G there.
pub fn descend(ex: &ExactEvaluator, u: [f64; 2], g: f64) -> ([f64; 2], f64) {
    let rho = ex.rho;
    let (mut cur, mut g_cur) = (u, g);
    let mut step = 1e-3 * rho;
    let max_step = 0.05 * rho;
    let mut calls = 0;
    while step >= 1e-7 * rho && calls < MAX_CALLS {
        let mut found: Option<([f64; 2], f64)> = None;
        for k in 0..DIRECTIONS {
            let a = std::f64::consts::TAU * k as f64 / DIRECTIONS as f64;
            let p = [cur[0] + step * a.cos(), cur[1] + step * a.sin()];
            let gp = ex.g(p);
            calls += 1;
            if gp < found.map_or(g_cur, |f| f.1) {
                found = Some((p, gp));
            }
        }
        match found {
            Some((p, gp)) => {
                cur = p;
                g_cur = gp;
                step = (2.0 * step).min(max_step);
            }
            None => step *= 0.5,
        }
    }
    (cur, g_cur)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Gripper, Origin, Part, Stroke};

    /// A triangle in a V-bottom between fingers at +-0.3 (tests/it's V_TRIANGLE).
    fn v_triangle() -> (Part, Gripper) {
        let part = Part::from_vertices(
            "v",
            "mm",
            &[[-1.0, -0.6], [1.0, -0.6], [0.1, 1.0]],
            Origin::Centroid,
        )
        .unwrap();
        let g = Gripper::new([-0.3, 0.3, -0.3, 0.3], 0.0, Stroke::default()).unwrap();
        (part, g)
    }

    #[test]
    fn a_stop_on_a_slope_is_no_rest_and_the_minimum_is() {
        let (part, gripper) = v_triangle();
        let ex = ExactEvaluator::new(&part, &gripper);
        // Somewhere on the bowl's side: the descent finds a lower pose.
        let u = ex.from_pose(0.05, 0.1);
        let g = ex.g(u);
        let tol = 1e-4 * part.diameter();
        let lower = lower_pose(&ex, u, g, tol, tol).expect("a slope");
        assert!(ex.g(lower) < g - tol);
        // From its end, no further descent beats the tolerance: that is a rest.
        let (end, g_end) = descend(&ex, lower, ex.g(lower));
        assert_eq!(lower_pose(&ex, end, g_end, tol, tol), None);
    }
}
