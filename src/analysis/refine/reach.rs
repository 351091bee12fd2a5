//! Reachability on the exact G under a ceiling: the best-first lattice search shared by
//! the analysis's funnel check and `verify`'s rest check. From a pose u, the search walks
//! a lattice about u in u = (x, rho theta) through points with G no higher than the
//! ceiling, lowest first, within a budget of calls of G; a coarse lattice first, then a
//! ten times finer one that follows valleys narrower than the coarse spacing.

use super::descend;
use crate::analysis::exact::ExactEvaluator;

/// Calls of G one search may make (each lattice search, and the rest check's descent).
pub const MAX_CALLS: usize = 4000;

/// The lattices searched in turn, each while the one before found nothing: spacing (in
/// rho) and calls of G. The fine one follows a valley narrower than the coarse one's
/// spacing, whose lattice points off the valley's floor all lie above the ceiling (a
/// spider's leg between two finger lines: 0.05 mm wide, G rising 5 mm across it).
pub const LATTICES: [(f64, usize); 2] = [(1e-3, MAX_CALLS), (1e-4, 4 * MAX_CALLS)];

/// Whether the pose `to` is within `near` of a pose reachable from `from` without G
/// exceeding `ceiling`: the two lie in one basin at that level. Reachable is the
/// analysis's descent from `from` ([`descend`]: pattern steps, the contact
/// equations and ridge descent; G only falls on it, and it follows a V-shaped valley
/// narrower than the lattice), or a lattice point of the search ([`lattice_search`]), lowest
/// first, through lattice points with G <= `ceiling` (it crosses a dip's rim).
pub fn connected(
    ex: &ExactEvaluator,
    from: [f64; 2],
    to: [f64; 2],
    ceiling: f64,
    near: f64,
) -> bool {
    let close = |p: [f64; 2]| (p[0] - to[0]).hypot(p[1] - to[1]) <= near;
    let h = 1e-3 * ex.rho;
    if close(from) || close(descend(ex, from, h, 1e-9 * ex.rho).0) {
        return true;
    }
    let reached = |p: [f64; 2], gp: f64| gp <= ceiling && close(p);
    LATTICES
        .iter()
        .any(|&(h, calls)| lattice_search(ex, from, ceiling, h * ex.rho, calls, reached).is_some())
}

/// Best-first search from u through lattice points with G <= `ceiling`, lowest first,
/// until one for which `found(point, G)` holds (returned) or [`MAX_CALLS`] calls.
pub fn lattice_search(
    ex: &ExactEvaluator,
    u: [f64; 2],
    ceiling: f64,
    h: f64,
    max_calls: usize,
    found: impl Fn([f64; 2], f64) -> bool,
) -> Option<[f64; 2]> {
    use std::cmp::Reverse;
    use std::collections::{BinaryHeap, HashSet};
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
            if found(p, gp) {
                return Some(p);
            }
            if gp <= ceiling {
                heap.push(Reverse((gp.max(0.0).to_bits(), n)));
            }
            if calls >= max_calls {
                return None;
            }
        }
    }
    None
}
