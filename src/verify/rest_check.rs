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
//! as down slopes. Where it finds a point lower than the level less the drop threshold,
//! a pattern search (16 directions, the step doubled after each success and halved after
//! each failure) takes it on down to the lowest pose it reaches.

use crate::analysis::bottom::Exact;

/// Calls of G one rest check may make (the lattice search and the descent each).
pub const MAX_CALLS: usize = 4000;

const DIRECTIONS: usize = 16;

/// The lowest pose (in u) reachable from `u`, where the plates stand at level `g`
/// (module doc), when it is lower than `g - drop`; None when the stop is a rest. `rise`:
/// how far G may rise on the way (the persistence tolerance).
pub fn lower_pose(ex: &Exact, u: [f64; 2], g: f64, rise: f64, drop: f64) -> Option<[f64; 2]> {
    if !g.is_finite() {
        return None;
    }
    let found = lattice_search(ex, u, g + rise, g - drop)?;
    let (best, g_best) = descend(ex, found, ex.g(found));
    (g_best < g - drop).then_some(best)
}

/// Best-first search from u through lattice points with G <= `ceiling`, until one with G
/// < `target` (returned) or [`MAX_CALLS`] calls.
fn lattice_search(ex: &Exact, u: [f64; 2], ceiling: f64, target: f64) -> Option<[f64; 2]> {
    use std::cmp::Reverse;
    use std::collections::{BinaryHeap, HashSet};
    let h = 1e-3 * ex.rho;
    let at = |k: (i64, i64)| [u[0] + h * k.0 as f64, u[1] + h * k.1 as f64];
    // G's bits order like the values for G >= 0 (it always is), so the heap keys on them.
    let mut heap = BinaryHeap::new();
    let mut seen = HashSet::new();
    heap.push(Reverse((0u64, (0i64, 0i64))));
    seen.insert((0i64, 0i64));
    let mut calls = 0;
    while let Some(Reverse((_, k))) = heap.pop() {
        for dk in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let n = (k.0 + dk.0, k.1 + dk.1);
            if !seen.insert(n) {
                continue;
            }
            let p = at(n);
            let gp = ex.g(p);
            calls += 1;
            if gp < target {
                return Some(p);
            }
            if gp <= ceiling {
                heap.push(Reverse((gp.max(0.0).to_bits(), n)));
            }
            if calls >= MAX_CALLS {
                return None;
            }
        }
    }
    None
}

/// The pattern search of the module doc: where it ends and G there.
pub fn descend(ex: &Exact, u: [f64; 2], g: f64) -> ([f64; 2], f64) {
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
        let ex = Exact::new(&part, &gripper);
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
