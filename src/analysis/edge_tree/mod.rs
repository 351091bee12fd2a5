//! The index that makes the analysis's exact evaluator cheap for parts with many edges: a
//! tree of bounding capsules over runs of [`LEAF`] consecutive edges, in the part's own
//! frame, queried for the highest capsule top on a finger's line. A rotation moves a
//! capsule and keeps its shape, so one tree serves every pose (nothing to rebuild, nothing
//! shared between threads). A query descends from the root, skipping nodes whose capsule
//! (grown by the disc radius and a rounding margin) misses the line or whose highest
//! possible top is below the best found so far, more promising child first: O(log N) node
//! tests for a convex part, at most O(k log N) for an outline a line meets k times. Built
//! once per [`ExactEvaluator`](super::exact::ExactEvaluator) in O(N log N), about 2N / LEAF nodes.
//!
//! **Invariant: bit for bit the reference.** The surviving edges are evaluated with
//! `reference::place`'s formula and `reference::capsule_top`, f64 `max` is exact, and a
//! skipped edge is strictly below a value already found, so the maximum is the
//! reference's; a +0/-0 tie between two edges (the one case where the order of `max`
//! shows) makes the query recompute the top in the reference's order over every edge
//! ([`Cost::fallbacks`]). Every bound carries a rounding margin of 1e-9 of the
//! coordinates' scale: bounds need only be safe, not tight.
//!
//! **Windows** ([`EdgeTree::window`]): for a box of poses, each finger's candidate edges
//! (every edge that can reach the least top guaranteed over the box), from which
//! [`EdgeTree::top_among`] answers a query inside the box with the leaves' very arithmetic,
//! so with the tree's bits; a window of more than `cap` candidates is refused. Disc
//! fingers bound nodes by their capsules' own tops and try first the edge that held the
//! top last (the lead). The reasoning and the figures: docs/architecture.md section 4.
//!
//! Layout: this file holds the tree, its build and the queries at one pose; `windows.rs`
//! the window of poses and the queries answered from its candidates; `tests.rs` the
//! checks against `reference::top`.

use crate::eval::reference;
use crate::geometry::seg_dist;

#[cfg(test)]
mod tests;
mod windows;

/// Edges per leaf: small enough that a leaf the line meets costs a few capsule tops,
/// large enough that the tree stays shallow.
pub const LEAF: usize = 8;

/// Work done by queries, for tests and measurements: tree nodes tested, edges evaluated
/// (capsule tops computed, or in a fallback every edge of the part) and fallbacks to the
/// reference's order.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Cost {
    pub nodes: usize,
    pub edges: usize,
    pub fallbacks: usize,
    /// Queries answered from a window's candidates ([`EdgeTree::top_among`]), and the
    /// candidates they placed.
    pub windowed: usize,
    pub placed: usize,
    /// Window candidates looked at (a few comparisons each, no placement).
    pub scanned: usize,
}

impl Cost {
    /// Adds `o`'s counts to these.
    pub fn add(&mut self, o: &Cost) {
        self.nodes += o.nodes;
        self.edges += o.edges;
        self.fallbacks += o.fallbacks;
        self.windowed += o.windowed;
        self.placed += o.placed;
        self.scanned += o.scanned;
    }
}

/// One finger's candidates over a window of poses ([`EdgeTree::window`]), highest
/// bound first; none (`tree`) when there were too many to hold, and the finger's
/// queries go to the tree.
#[derive(Debug, Clone, Default)]
pub struct Candidates {
    list: Vec<Candidate>,
    tree: bool,
    /// The candidate that held the top at the last query ([`EdgeTree::top_among`]), tried
    /// first at the next: a hint, which only decides how soon a scan ends.
    lead: std::cell::Cell<u32>,
}

impl Candidates {
    /// The index of the candidate a query with disc radius r tries first (its lead; none,
    /// past the list, for point fingers: their first candidate mostly holds the top).
    #[inline]
    fn lead_for(&self, r: f64) -> usize {
        if r > 0.0 {
            self.lead.get() as usize
        } else {
            usize::MAX
        }
    }
    pub fn len(&self) -> usize {
        self.list.len()
    }
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }
    /// The candidate edges' ends in the part's frame, in the order of the list (an edge
    /// runs from vertex k to vertex k + 1, so two candidates that share a vertex share
    /// its bits).
    pub fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        self.list.iter().map(|c| (c.a, c.b))
    }
}

/// An edge that may hold a finger's top over a window of poses: its ends in the part's
/// frame and the highest its capsule top can be at any pose of the window.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    a: [f64; 2],
    b: [f64; 2],
    ub: f64,
    /// At the window's centre (mirrored when the finger is below): the x range of the
    /// placed edge, its highest end plus r, its line's height on the finger's line and
    /// 1 + |slope| (+inf when steep). A query moved by at most mq from the centre finds
    /// the edge's top below min(top + mq, line + grade (mq + r) + r), and the edge
    /// missing the line when the range grown by mq does.
    xlo: f64,
    xhi: f64,
    top: f64,
    line: f64,
    grade: f64,
}

impl Candidate {
    fn new(va: [f64; 2], vb: [f64; 2], a: [f64; 2], b: [f64; 2], f: f64, r: f64, ub: f64) -> Self {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let (line, grade) = if dx.abs() * 1e4 > dy.abs() {
            let k = dy / dx;
            (a[1] + (f - a[0]) * k, 1.0 + k.abs())
        } else {
            (0.0, f64::INFINITY)
        };
        Candidate {
            a: va,
            b: vb,
            ub,
            xlo: a[0].min(b[0]),
            xhi: a[0].max(b[0]),
            top: a[1].max(b[1]) + r,
            line,
            grade,
        }
    }
}

impl Candidate {
    /// Whether the edge misses the line x = f at every pose within `mq` of the window's
    /// centre (`mq` including the rounding margin), whatever the rounding.
    #[inline(always)]
    fn misses(&self, f: f64, mq: f64, reach: f64) -> bool {
        f < self.xlo - mq - reach || f > self.xhi + mq + reach
    }

    /// The edge's capsule top on the line x = f at pose (s, c, x) (mirrored by `ys`), with
    /// the reference's bits; -inf where it misses the line (a query moved by at most `mq`
    /// from the window's centre).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn top_at(
        &self,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        r: f64,
        mq: f64,
        reach: f64,
        ys: f64,
        cost: &mut Cost,
    ) -> f64 {
        if self.misses(f, mq, reach) {
            return f64::NEG_INFINITY;
        }
        cost.placed += 1;
        let Some((a, b)) = self.place_on(s, c, x, f, reach, ys) else {
            return f64::NEG_INFINITY;
        };
        cost.edges += 1;
        reference::capsule_top(a, b, f, r)
    }

    /// The edge placed at pose (s, c, x) and mirrored by `ys`, with the reference's bits;
    /// None when its ends leave the line x = f beyond `reach` (the capsule gives -inf).
    #[inline(always)]
    fn place_on(
        &self,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        reach: f64,
        ys: f64,
    ) -> Option<([f64; 2], [f64; 2])> {
        let a = place(self.a, s, c, x);
        let b = place(self.b, s, c, x);
        if f < a[0].min(b[0]) - reach || f > a[0].max(b[0]) + reach {
            return None;
        }
        Some(([a[0], ys * a[1]], [b[0], ys * b[1]]))
    }
}

#[derive(Debug, Clone, Copy)]
struct Node {
    /// The axis of the node's capsule, in the part's frame: every vertex of the node's
    /// edges (so every point of them) lies within `rad` of the segment p q (the query's
    /// margin covers the rounding of this and of the placements). A capsule rather than a
    /// circle: a run of edges is long and thin (a stretch of outline, a spike), and the
    /// capsule's height on a line is close to the run's own.
    p: [f64; 2],
    q: [f64; 2],
    rad: f64,
    /// The node's edges are `lo..hi` (edge k runs from vertex k to vertex k + 1 mod n).
    lo: usize,
    hi: usize,
    /// Children (inner nodes only; a leaf has `left == NONE`).
    left: usize,
    right: usize,
}

const NONE: usize = usize::MAX;

/// The bounding-capsule tree over a polygon's edges (see the module docs).
#[derive(Debug, Clone)]
pub struct EdgeTree<'a> {
    verts: &'a [[f64; 2]],
    nodes: Vec<Node>,
    /// The largest |p| over the vertices: the scale of the rounding margin.
    radius: f64,
}

/// The vertex `p` placed at pose (x, theta) with (s, c) = theta.sin_cos(): the very
/// expression of `reference::place`, so every coordinate has the same bits.
#[inline(always)]
fn place(p: [f64; 2], s: f64, c: f64, x: f64) -> [f64; 2] {
    [c * p[0] - s * p[1] + x, s * p[0] + c * p[1]]
}

impl<'a> EdgeTree<'a> {
    /// Builds the tree over the closed polygon `verts` (at least 1 vertex).
    pub fn new(verts: &'a [[f64; 2]]) -> Self {
        let n = verts.len();
        let radius = verts.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
        let mut nodes = Vec::with_capacity(2 * n.div_ceil(LEAF) + 1);
        if n > 0 {
            build(verts, 0, n, &mut nodes);
        }
        EdgeTree {
            verts,
            nodes,
            radius,
        }
    }

    /// The tree's depth-first descent, shared by [`top`](Self::top) and
    /// [`window`](Self::window): from the root, every node whose capsule placed at pose
    /// (s, c, x) (mirrored in y by `ys`), grown by its radius plus `grow`, meets the line
    /// x = f with a highest possible top (plus `slop`) of at least `*floor`, the more
    /// promising child first. `leaf` gets each leaf reached and may raise `*floor`; it
    /// returns false to stop the walk, and then so does this. With `disc` (r > 0) a
    /// node's bound is also its capsule's own top (`round_capsule_bound`); point fingers
    /// keep the box bound alone (their capsules are thin, the box is nearly as tight, and
    /// the capsule's square roots cost more than they prune: BENCHMARKS.md).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn walk(
        &self,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        ys: f64,
        grow: f64,
        slop: f64,
        disc: bool,
        cost: &mut Cost,
        floor: &mut f64,
        mut leaf: impl FnMut(&Node, &mut f64, &mut Cost) -> bool,
    ) -> bool {
        // Depth-first, each node at most once; the stack holds at most one pending sibling
        // per level, and the depth is below 64 for any polygon that fits in memory.
        let mut stack = [(0usize, 0.0f64); 128];
        let mut top_of_stack = 0;
        // (node, the highest top any of its edges can reach), or None when it misses.
        let bound = |k: usize, cost: &mut Cost| -> Option<f64> {
            cost.nodes += 1;
            let nd = &self.nodes[k];
            let (p, q) = (place(nd.p, s, c, x), place(nd.q, s, c, x));
            let (p, q) = ([p[0], ys * p[1]], [q[0], ys * q[1]]);
            let rho = nd.rad + grow;
            let ub = capsule_bound(p, q, f, rho)?;
            if !disc {
                return Some(ub + slop);
            }
            Some(round_capsule_bound(p, q, f, rho).map_or(ub, |v| v.min(ub)) + slop)
        };
        if let Some(ub) = bound(0, cost) {
            stack[0] = (0, ub);
            top_of_stack = 1;
        }
        while top_of_stack > 0 {
            top_of_stack -= 1;
            let (k, ub) = stack[top_of_stack];
            // Strictly below the floor: none of its edges can attain the maximum.
            if ub < *floor {
                continue;
            }
            let nd = self.nodes[k];
            if nd.left != NONE {
                let a = bound(nd.left, cost).map(|ub| (nd.left, ub));
                let b = bound(nd.right, cost).map(|ub| (nd.right, ub));
                // The more promising child last, so it is taken first.
                let (first, second) = match (a, b) {
                    (Some(a), Some(b)) if a.1 > b.1 => (Some(b), Some(a)),
                    other => other,
                };
                for e in [first, second].into_iter().flatten() {
                    if e.1 >= *floor {
                        stack[top_of_stack] = e;
                        top_of_stack += 1;
                    }
                }
                continue;
            }
            if !leaf(&nd, floor, cost) {
                return false;
            }
        }
        true
    }

    /// The highest capsule top of radius `r` on the line x = f over the polygon placed at
    /// (x, theta), (s, c) = theta.sin_cos(), mirrored in y when `flip`: bit for bit
    /// `reference::top(&reference::place(..), f, r)` (with `flip`, that of the mirrored
    /// polygon, i.e. `-reference::bot`). `-inf` when the line misses.
    #[allow(clippy::too_many_arguments)]
    pub fn top(&self, s: f64, c: f64, x: f64, f: f64, r: f64, flip: bool, cost: &mut Cost) -> f64 {
        self.top_led(s, c, x, f, r, flip, None, cost)
    }

    /// [`top`](Self::top), for disc fingers (r > 0) with the edge that held the top at the
    /// last query (`lead`, updated here) tried first: the same bits, the maximum being the
    /// same in any order (a +0/-0 tie is caught at whichever of the two comes second).
    /// Where a disc rests on a finely tessellated outline, hundreds of edges lie within the
    /// nodes' bounds of the top and the walk, finding them one higher than the other, went
    /// through most of them; from the lead's height it prunes them.
    #[allow(clippy::too_many_arguments)]
    pub fn top_led(
        &self,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        r: f64,
        flip: bool,
        lead: Option<&std::cell::Cell<u32>>,
        cost: &mut Cost,
    ) -> f64 {
        let n = self.verts.len();
        if n == 0 {
            return f64::NEG_INFINITY;
        }
        let ys = if flip { -1.0 } else { 1.0 };
        let (slop, reach) = self.margins(x, f, r);
        let grow = r + slop;
        let mut best = f64::NEG_INFINITY;
        let mut tie = false;
        let lead = lead.filter(|_| r > 0.0);
        let mut won = None;
        if let Some(l) = lead {
            best = self.edge_top(l.get() as usize, s, c, x, f, r, flip, cost);
        }
        self.walk(
            s,
            c,
            x,
            f,
            ys,
            grow,
            slop,
            r > 0.0,
            cost,
            &mut best,
            |nd, best, cost| {
                let mut a = place(self.verts[nd.lo], s, c, x);
                for e in nd.lo..nd.hi {
                    let b = place(self.verts[(e + 1) % n], s, c, x);
                    let (lo, hi) = (a[0].min(b[0]), a[0].max(b[0]));
                    if !(f < lo - reach || f > hi + reach) {
                        cost.edges += 1;
                        let v = reference::capsule_top([a[0], ys * a[1]], [b[0], ys * b[1]], f, r);
                        if v > *best {
                            *best = v;
                            won = Some(e);
                        } else if v == *best && v.to_bits() != best.to_bits() {
                            tie = true;
                        }
                    }
                    a = b;
                }
                true
            },
        );
        if let (Some(l), Some(e)) = (lead, won) {
            l.set(e as u32);
        }
        if tie {
            cost.fallbacks += 1;
            return self.top_linear(s, c, x, f, r, flip, cost);
        }
        best
    }

    /// The capsule top of edge e alone (e < N; -inf for any other e) at pose (s, c, x) on
    /// the line x = f, mirrored when `flip`, with a leaf's very arithmetic and reach test:
    /// one of the terms [`top`](Self::top) takes the maximum of, so never above it.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn edge_top(
        &self,
        e: usize,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        r: f64,
        flip: bool,
        cost: &mut Cost,
    ) -> f64 {
        let n = self.verts.len();
        if e >= n {
            return f64::NEG_INFINITY;
        }
        let ys = if flip { -1.0 } else { 1.0 };
        let (_, reach) = self.margins(x, f, r);
        let a = place(self.verts[e], s, c, x);
        let b = place(self.verts[(e + 1) % n], s, c, x);
        if f < a[0].min(b[0]) - reach || f > a[0].max(b[0]) + reach {
            return f64::NEG_INFINITY;
        }
        cost.edges += 1;
        reference::capsule_top([a[0], ys * a[1]], [b[0], ys * b[1]], f, r)
    }

    /// The same top by the plain loop over every edge in the reference's order (the
    /// fallback for a +0/-0 tie, and the baseline the tests compare the tree's cost with).
    #[allow(clippy::too_many_arguments)]
    pub fn top_linear(
        &self,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        r: f64,
        flip: bool,
        cost: &mut Cost,
    ) -> f64 {
        let n = self.verts.len();
        let ys = if flip { -1.0 } else { 1.0 };
        let mut best = f64::NEG_INFINITY;
        for e in 0..n {
            let a = place(self.verts[e], s, c, x);
            let b = place(self.verts[(e + 1) % n], s, c, x);
            cost.edges += 1;
            best = best.max(reference::capsule_top(
                [a[0], ys * a[1]],
                [b[0], ys * b[1]],
                f,
                r,
            ));
        }
        best
    }

    /// A query's rounding margin at pose x on the line x = f (every computed coordinate is
    /// within a few ulps of its exact value at this scale; 1e-9 of it is millions of ulps
    /// and far below any edge), and the per-edge reach of the plain loop (beyond it the
    /// capsule gives -inf).
    #[inline(always)]
    fn margins(&self, x: f64, f: f64, r: f64) -> (f64, f64) {
        let slop = 1e-9 * (x.abs() + self.radius + f.abs() + r);
        let reach = if r > 0.0 {
            2.0 * r + 1e-9 * (f.abs() + 1.0)
        } else {
            0.0
        };
        (slop, reach)
    }

    /// The largest |p| over the vertices.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Nodes in the tree.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// An upper bound of the heights of the capsule of radius `rho` about segment (p, q) on
/// the line x = f, or None when the line misses it: the highest end of the part of the
/// axis within `rho` of the line in x, plus `rho`. Rounding: within a few ulps of the
/// coordinates' scale, which the caller's margin covers (a steep axis is taken whole, so
/// no division by a tiny dx magnifies the error).
#[inline]
fn capsule_bound(p: [f64; 2], q: [f64; 2], f: f64, rho: f64) -> Option<f64> {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    if dx.abs() * 1e6 <= dy.abs() {
        if p[0].min(q[0]) - rho > f || p[0].max(q[0]) + rho < f {
            return None;
        }
        return Some(p[1].max(q[1]) + rho);
    }
    let ta = (f - rho - p[0]) / dx;
    let tb = (f + rho - p[0]) / dx;
    let lo = ta.min(tb).max(0.0);
    let hi = ta.max(tb).min(1.0);
    if lo > hi {
        return None;
    }
    Some((p[1] + lo * dy).max(p[1] + hi * dy) + rho)
}

/// For a wide capsule (disc fingers, or a window's reach): the capsule's own top on the
/// line x = f, a tighter bound than [`capsule_bound`]'s (which adds the radius to the axis's
/// highest point within the radius of the line, as if the capsule were a box). Where a disc
/// rests on a finely tessellated outline that box reaches up to r tan(slope) too high over
/// every node within r of the contact, and the walk went through hundreds of edges a
/// finger; the capsule's top is too high only by the node's radius.
///
/// Rounding: `reference::capsule_top` near a vertical tangent of an end arc or of an
/// offset segment loses up to sqrt(12 eps) rho + sqrt(4 eps rho |x|) < 7e-8 (rho + |x|)
/// to the square root's cancellation; 1e-7 (rho + |f| + |x|) is added. None where the
/// computed top is not finite (the line grazes the capsule): the box bound stands there.
#[inline]
fn round_capsule_bound(p: [f64; 2], q: [f64; 2], f: f64, rho: f64) -> Option<f64> {
    let v = reference::capsule_top(p, q, f, rho);
    v.is_finite()
        .then(|| v + 1e-7 * (rho + f.abs() + p[0].abs().max(q[0].abs())))
}

/// Builds the node for edges `lo..hi` and its subtree; returns its index.
fn build(verts: &[[f64; 2]], lo: usize, hi: usize, nodes: &mut Vec<Node>) -> usize {
    let n = verts.len();
    let at = nodes.len();
    // The capsule along the principal axis of the node's vertices lo..=hi.
    let ring = || (lo..=hi).map(|k| verts[k % n]);
    let count = (hi - lo + 1) as f64;
    let mut m = [0.0, 0.0];
    for p in ring() {
        m[0] += p[0] / count;
        m[1] += p[1] / count;
    }
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in ring() {
        let (a, b) = (p[0] - m[0], p[1] - m[1]);
        sxx += a * a;
        sxy += a * b;
        syy += b * b;
    }
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let d = [phi.cos(), phi.sin()];
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in ring() {
        let t = (p[0] - m[0]) * d[0] + (p[1] - m[1]) * d[1];
        t0 = t0.min(t);
        t1 = t1.max(t);
    }
    let p = [m[0] + t0 * d[0], m[1] + t0 * d[1]];
    let q = [m[0] + t1 * d[0], m[1] + t1 * d[1]];
    // The radius from the actual distances to the segment (not the perpendicular
    // offsets), so it holds whatever the rounding of the axis.
    let rad = ring().map(|v| seg_dist(v, p, q)).fold(0.0, f64::max);
    nodes.push(Node {
        p,
        q,
        rad,
        lo,
        hi,
        left: NONE,
        right: NONE,
    });
    if hi - lo > LEAF {
        let mid = lo + (hi - lo) / 2;
        let left = build(verts, lo, mid, nodes);
        let right = build(verts, mid, hi, nodes);
        nodes[at].left = left;
        nodes[at].right = right;
    }
    at
}
