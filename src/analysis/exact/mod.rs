//! The exact evaluator: [`ExactEvaluator`], G bit for bit the f64 reference evaluator, on the
//! part's [`EdgeTree`] and per-thread windows of candidate edges and a memo
//! ([`windows`]). Distances are measured in (x, rho * theta), rho the part's radius about
//! its origin, so both coordinates are lengths. The refinement of minima
//! ([`refine`](super::refine)), the lower-bound proofs ([`lower_bounds`](super::lower_bounds)) and the corner
//! solve ([`corner_solve`](super::corner_solve)) evaluate G through it; it imports none of them.
//!
//! **Invariant.** Nothing here changes a value: a window answers only the poses inside it,
//! with the tree's bits, a memo answers by the exact bits of the pose, and a bound
//! ([`ExactEvaluator::g_below`]) answers only "not below", when that is certain; so G, every
//! refinement path and report.json are those of the tree alone (`ExactEvaluator::without_windows`
//! with the `baselines` feature, which the tests compare with). Which windows are built
//! and when: [`windows`]; why it pays: docs/architecture.md section 4, BENCHMARKS.md.

use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering as AtomicOrdering};

use super::edge_tree::{Cost, EdgeTree};
use crate::eval::reference;
use crate::model::{Gripper, Part};

mod baselines;
mod windows;

pub(crate) use baselines::Switches;
use windows::LOCAL;

/// G at a point u = (x, rho theta), bit for bit the reference evaluator, in O(log N) per
/// call for a part of N edges: the finger heights come from an [`EdgeTree`] built once
/// here (see `edge_tree`'s docs for why the bits are the reference's), or from a window
/// of candidates and a memo this thread keeps (see the module docs).
pub struct ExactEvaluator<'a> {
    pub part: &'a Part,
    pub gripper: &'a Gripper,
    pub rho: f64,
    pub(crate) tree: EdgeTree<'a>,
    /// Names this evaluator's windows in each thread's [`Local`](windows::Local) (never reused).
    id: u64,
    /// Which of its algorithms this evaluator runs (all of them, but in the baselines the
    /// tests compare with: [`baselines`]).
    pub(crate) switches: Switches,
    /// The part's convex hull (counter-clockwise) and the largest |x| + |y| of its
    /// vertices, built on first use: where a finger of each plate lies inside its extent,
    /// no nearby pose escapes ([`touches_escape`](crate::analysis::refine::touches_escape)).
    pub(crate) hull: std::sync::OnceLock<(Vec<[f64; 2]>, f64)>,
}

/// Hands out [`ExactEvaluator::id`]s.
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

impl<'a> ExactEvaluator<'a> {
    pub fn new(part: &'a Part, gripper: &'a Gripper) -> Self {
        let rho = part.radius().max(f64::MIN_POSITIVE);
        ExactEvaluator {
            part,
            gripper,
            rho,
            tree: EdgeTree::new(part.vertices()),
            id: NEXT_ID.fetch_add(1, AtomicOrdering::Relaxed),
            switches: Switches::all(),
            hull: std::sync::OnceLock::new(),
        }
    }
    /// Names this evaluator in per-thread state (never reused).
    pub(crate) fn id(&self) -> u64 {
        self.id
    }
    /// G at u, bit for bit the reference evaluator's `g` (see [`heights`](Self::heights)).
    #[inline]
    pub fn g(&self, u: [f64; 2]) -> f64 {
        reference::combine(self.heights(u), self.gripper)
    }
    /// `Some(G(u))` when G(u) < `level`, else None: the same answer as comparing
    /// [`g`](Self::g), often from far less work. Where a window answers u, each finger's
    /// first candidate that meets its line gives a bound on its height (the top of one
    /// edge the reference's maximum runs over: no higher than the upper fingers' heights,
    /// no lower than the lower fingers'), and G computed from those bounds is no higher
    /// than G (rounding is monotone): when that is already at least `level`, u is not
    /// below it and nothing else is evaluated. The descents ask this of most of their
    /// samples, and most are higher.
    pub fn g_below(&self, u: [f64; 2], level: f64) -> Option<f64> {
        if !self.switches.windows() || self.part.vertices().len() <= SMALL {
            let g = self.g(u);
            return (g < level).then_some(g);
        }
        LOCAL.with(|l| {
            let mut l = l.borrow_mut();
            if l.owner != self.id {
                l.reset(self.id, self.rho);
            }
            let mut own = Cost::default();
            let g = l.g_below(self, u, level, &mut own);
            l.stats.cost.add(&own);
            g
        })
    }
    /// The four finger heights at u, bit for bit `reference::finger_heights`.
    pub fn heights(&self, u: [f64; 2]) -> [f64; 4] {
        self.heights_counted(u, &mut Cost::default())
    }
    /// [`heights`](Self::heights), adding the work done to `cost` (tests and
    /// measurements: nodes tested and edges evaluated per call).
    pub fn heights_counted(&self, u: [f64; 2], cost: &mut Cost) -> [f64; 4] {
        let verts = self.part.vertices();
        if verts.len() <= SMALL {
            let (x, theta) = (u[0], u[1] / self.rho);
            let (s, c) = theta.sin_cos();
            let f = self.gripper.fingers();
            let r = self.gripper.finger_radius();
            // A small part: place it once and loop over its edges (cheaper than the
            // tree's node tests at this size).
            let mut poly = [[0.0f64; 2]; SMALL];
            let poly = &mut poly[..verts.len()];
            for (q, p) in poly.iter_mut().zip(verts) {
                *q = [c * p[0] - s * p[1] + x, s * p[0] + c * p[1]];
            }
            cost.edges += 4 * verts.len();
            return [
                small_top(poly, f[0], r, false),
                small_top(poly, f[1], r, false),
                -small_top(poly, f[2], r, true),
                -small_top(poly, f[3], r, true),
            ];
        }
        if !self.switches.windows() {
            return self.heights_tree(u, cost);
        }
        LOCAL.with(|l| {
            let mut l = l.borrow_mut();
            if l.owner != self.id {
                l.reset(self.id, self.rho);
            }
            let mut own = Cost::default();
            let h = l.heights(self, u, &mut own);
            l.stats.cost.add(&own);
            cost.add(&own);
            h
        })
    }
    /// Tells this thread's evaluator that the calls to come lie within `r` (in lengths, x
    /// and rho theta) of u: a window about u, built on the first of them, serves them
    /// all. Speed only: G is the same wherever the calls are.
    pub fn focus(&self, u: [f64; 2], r: f64) {
        if !self.switches.windows() || self.part.vertices().len() <= SMALL {
            return;
        }
        LOCAL.with(|l| {
            let mut l = l.borrow_mut();
            if l.owner != self.id {
                l.reset(self.id, self.rho);
            }
            // A hair wider than r, so that rounding keeps every point at distance r in.
            let f = (u[0], u[1] / self.rho, r * (1.0 + 1e-9) + 1e-12 * self.rho);
            if l.focus != Some(f) {
                l.focus = Some(f);
                l.focus_refused = false;
            }
        })
    }
    /// [`heights_counted`](Self::heights_counted) by the tree alone (no window, no memo).
    pub fn heights_tree(&self, u: [f64; 2], cost: &mut Cost) -> [f64; 4] {
        let (x, theta) = (u[0], u[1] / self.rho);
        let (s, c) = theta.sin_cos();
        self.tree_heights(s, c, x, None, cost)
    }
    /// The heights by the tree's walk; with `leads`, each finger's walk tries the edge
    /// that held its top last first (`EdgeTree::top_led`: the same bits).
    fn tree_heights(
        &self,
        s: f64,
        c: f64,
        x: f64,
        leads: Option<&[Cell<u32>; 4]>,
        cost: &mut Cost,
    ) -> [f64; 4] {
        let f = self.gripper.fingers();
        let r = self.gripper.finger_radius();
        let t = &self.tree;
        let l = |k: usize| leads.map(|l| &l[k]);
        [
            t.top_led(s, c, x, f[0], r, false, l(0), cost),
            t.top_led(s, c, x, f[1], r, false, l(1), cost),
            -t.top_led(s, c, x, f[2], r, true, l(2), cost),
            -t.top_led(s, c, x, f[3], r, true, l(3), cost),
        ]
    }
    /// The same heights by the plain loop over every edge (O(N) per call): the baseline
    /// the index is measured against.
    pub fn heights_linear(&self, u: [f64; 2], cost: &mut Cost) -> [f64; 4] {
        let (x, theta) = (u[0], u[1] / self.rho);
        let (s, c) = theta.sin_cos();
        let f = self.gripper.fingers();
        let r = self.gripper.finger_radius();
        let t = &self.tree;
        [
            t.top_linear(s, c, x, f[0], r, false, cost),
            t.top_linear(s, c, x, f[1], r, false, cost),
            -t.top_linear(s, c, x, f[2], r, true, cost),
            -t.top_linear(s, c, x, f[3], r, true, cost),
        ]
    }
    /// This thread's window statistics for this evaluator since its first call here.
    pub fn stats(&self) -> WindowStats {
        LOCAL.with(|l| {
            let l = l.borrow();
            if l.owner == self.id {
                l.stats
            } else {
                WindowStats::default()
            }
        })
    }
    pub fn to_pose(&self, u: [f64; 2]) -> (f64, f64) {
        (u[0], u[1] / self.rho)
    }
    pub fn from_pose(&self, x: f64, theta: f64) -> [f64; 2] {
        [x, theta * self.rho]
    }
}

/// How the windows of one thread did for one evaluator ([`ExactEvaluator::stats`]), for tests and
/// measurements.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct WindowStats {
    /// Calls answered from the memo of repeated points.
    pub memo_hits: usize,
    /// Calls answered from a window's candidates.
    pub in_window: usize,
    /// Calls answered by the tree (no window held them, and none was worth building).
    pub by_tree: usize,
    /// Calls of [`ExactEvaluator::g_below`] answered "not below" from the bounds alone.
    pub bounded: usize,
    /// Of those, the calls no window held (counted in `by_tree` too), answered from the
    /// tops of the fingers' lead edges (disc fingers, `lead_not_below`).
    pub tree_bounded: usize,
    /// Window builds from a held window's candidates (inside its box) rather than the tree.
    pub derived: usize,
    /// Windows built, and builds given up (too many candidates).
    pub built: usize,
    pub refused: usize,
    /// The work of every call (tree nodes tested and window candidates looked at
    /// included).
    pub cost: Cost,
}

impl WindowStats {
    /// Calls of G answered, however: from the memo, a window or the tree.
    pub fn calls(&self) -> usize {
        self.memo_hits + self.in_window + self.by_tree
    }
}

/// Parts of at most this many vertices are evaluated by the plain loop.
const SMALL: usize = 64;

/// `reference::top` of the placed polygon (mirrored in y when `flip`, as
/// `reference::bot` does), skipping edges whose capsule misses the line x = f (they give
/// -inf there).
fn small_top(poly: &[[f64; 2]], f: f64, r: f64, flip: bool) -> f64 {
    let n = poly.len();
    // Half-width of an edge's capsule beyond its x range, with room for rounding.
    let reach = if r > 0.0 {
        2.0 * r + 1e-9 * (f.abs() + 1.0)
    } else {
        0.0
    };
    let mut best = f64::NEG_INFINITY;
    for k in 0..n {
        let a = poly[k];
        let b = poly[(k + 1) % n];
        let (lo, hi) = (a[0].min(b[0]), a[0].max(b[0]));
        if f < lo - reach || f > hi + reach {
            continue;
        }
        let (a, b) = if flip {
            ([a[0], -a[1]], [b[0], -b[1]])
        } else {
            (a, b)
        };
        best = best.max(reference::capsule_top(a, b, f, r));
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Stroke;
    use crate::Origin;

    /// The allocation-free heights and G agree with the reference evaluator bit for bit.
    #[test]
    fn exact_matches_reference_bitwise() {
        let mut seed = 0x1234_5678_9abc_def0u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..24 {
            let nv = 3 + case * 3;
            let v: Vec<[f64; 2]> = (0..nv)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k as f64 + 0.4 * rnd()) / nv as f64;
                    let r = 0.5 + rnd();
                    [r * a.cos(), r * a.sin()]
                })
                .collect();
            let part = Part::from_vertices("t", "mm", &v, Origin::Centroid).unwrap();
            let radius = [0.0, 0.05, 0.3][case % 3];
            let mut f: [f64; 4] = std::array::from_fn(|_| 1.6 * rnd() - 0.8);
            if f[0] > f[1] {
                f.swap(0, 1);
            }
            if f[2] > f[3] {
                f.swap(2, 3);
            }
            let g = Gripper::new(f, radius, Stroke::default()).unwrap();
            let ex = ExactEvaluator::new(&part, &g);
            for _ in 0..400 {
                let x = 3.0 * rnd() - 1.5;
                let th = 8.0 * rnd() - 4.0;
                let u = ex.from_pose(x, th);
                let want = reference::finger_heights(&part, &g, u[0], u[1] / ex.rho);
                let got = ex.heights(u);
                for k in 0..4 {
                    assert_eq!(
                        got[k].to_bits(),
                        want[k].to_bits(),
                        "case {case} finger {k}"
                    );
                }
                let gw = reference::g(&part, &g, u[0], u[1] / ex.rho);
                assert_eq!(ex.g(u).to_bits(), gw.to_bits(), "case {case}");
            }
        }
    }
}
