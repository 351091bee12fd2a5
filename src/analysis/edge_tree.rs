//! The index that makes the analysis's exact evaluator cheap for parts with many edges: a
//! tree of bounding capsules over the part's edges, queried for the highest capsule top
//! on a finger's line in O(log N) node tests for a convex part (instead of every edge).
//!
//! `reference::top` is the maximum of `reference::capsule_top` over every edge of the
//! placed polygon: O(N) per finger per call. The refinement of minima calls G hundreds of
//! thousands of times, so on a 10,000-gon that was nearly all of `analyze`'s time. Here
//! the edges, in boundary order, are cut into runs of [`LEAF`] edges; each run, and each
//! node above (the union of two consecutive runs), keeps a capsule (a segment along its
//! vertices' principal axis and a radius) holding all its vertices, in the part's own
//! frame. A rotation moves a capsule and keeps its shape, so one tree serves every pose
//! (no window to leave or rebuild, nothing shared between threads): at pose (x, theta) a
//! node's vertices lie within `rad` of its segment placed at that pose, which bounds both
//! where its edges can meet a vertical line and how high any capsule top of theirs can be
//! there. A query descends from the root, skipping nodes whose capsule (grown by the disc
//! radius and a rounding margin) misses the line or whose highest possible top is below
//! the best value found so far, and visiting the more promising child first.
//!
//! **Bit for bit the reference.** The surviving edges are evaluated with the very same
//! arithmetic (`reference::place`'s formula for each vertex, then
//! `reference::capsule_top`), and f64 `max` is exact, so the maximum over a subset of
//! edges that contains every edge attaining it is the reference's value. A skipped edge
//! is strictly below a value already found, so it cannot attain the maximum. The one way
//! evaluation order could show is a tie of +0 and -0 from two edges (equal values,
//! different bits, where `max` returns whichever the reference's index order gives);
//! when a query meets such a tie it recomputes the top in the reference's order over all
//! edges ([`Cost::fallbacks`] counts these).
//!
//! Costs: building is O(N log N) (each level computes its capsules from the vertices),
//! once per [`Exact`](super::exact::Exact); memory about 2N / LEAF nodes. A query is
//! O(log N) node tests plus the leaves the line meets near the top; a jagged outline that
//! a line meets k times costs at most O(k log N), and the height test prunes most of
//! those (only crossings near the highest can hold the maximum).
//!
//! **Windows.** Even so, a query is a hundred-odd node tests on a jagged 10,000-gon
//! (about 3 us for four fingers), and a refinement makes some 12,000 of them, nearly all
//! within a small box of poses (a pattern's circle of samples, a ring). For such a box W
//! of half-widths (wx, wt) about a centre pose, every point p of the part is within
//! m = wx + |p|max wt of where it is at the centre, at every pose of W (a rotation by
//! dtheta moves p by at most |p| |dtheta|). [`EdgeTree::window`] descends the tree once
//! at the centre with every capsule grown by m and collects one finger's candidates:
//! - the least top over W, `lb`: an edge whose ends lie beyond the line by more than m on
//!   either side crosses it at every pose of W, no lower than its lowest point within m
//!   of the line at the centre, less m;
//! - every edge whose grown capsule can reach `lb` (an upper bound `ub` over W). Any other
//!   edge is strictly below `lb` at every pose of W, so strictly below the edge that gave
//!   it (itself a candidate): it cannot attain the maximum.
//!
//! [`EdgeTree::top_among`] answers a query inside W from the candidates alone, highest
//! `ub` first (stopping at the first below what is found), with the leaves' very
//! arithmetic (`place`'s formula, `reference::capsule_top`, the same reach test, the same
//! +0/-0 tie detection and fallback), so its bits are the tree's. Before placing a
//! candidate it rejects it by two bounds from its placement at the centre and the query's
//! own distance mq from the centre: its x range grown by mq misses the line, or its
//! highest end (or its line's height at the centre, by its slope) plus mq is below what
//! is found. Every bound carries a rounding margin of 1e-9 of the coordinates' scale, far
//! above the few ulps of error of any placement; the bounds need only be safe, not tight.
//! A window with more than `cap` candidates for a finger is refused (the caller uses the
//! tree). Which windows to build, and when, is the evaluator's business
//! ([`Exact`](super::exact::Exact)'s per-thread windows).
//!
//! **Disc fingers on fine outlines.** A disc of radius r resting on a finely tessellated
//! outline has hundreds of edges within r of its contact whose capsule tops lie close
//! below the top. These keep a call to a few of them, and none changes a bit:
//! - a node's (and a window candidate's) bound on a disc's line is its capsule's own top
//!   (`round_capsule_bound`: the box bound, the axis's highest point within the radius
//!   plus the radius, rises r tan(slope) too high over every node within r of a sloped
//!   contact), with a margin for the square roots' rounding;
//! - each finger's query first tries the edge that held its top at the last query
//!   ([`Candidates`]' lead in a window, a per-thread lead for the tree: `top_led`): the
//!   window's bounds, over the whole window, ranked the candidates nearly backwards at
//!   most poses, so the scan had found them one higher than the other; from the lead's
//!   height the rest fall under the bounds. The maximum is the same in any order, and a
//!   +0/-0 tie is caught at whichever of the two comes second;
//! - the bound of `top_among_first` (is G surely at least a level?) starts from the lead,
//!   the best lower bound there is; on a regular 10,000-gon with r = 1 it decides 94 % of
//!   a squeeze's samples, where it had decided none;
//! - an edge that crosses the line at every pose of a window raises its least top by r
//!   (a disc about its crossing point reaches r higher), less the same margin;
//! - where no window holds a call (on a 100,000-gon no edge crosses a finger's line at
//!   every pose of a window, and thousands stay candidates), the evaluator bounds G from
//!   the tops of the tree's leads alone ([`EdgeTree::edge_top`]) before walking the tree.
//!
//! Point fingers keep the plain order (their windows' first candidate is mostly the top
//! already; the lead measured a few per cent slower on the zig-zag 10,000-gon).

use crate::eval::reference;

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

/// One edge's part of a window build: the edge (va, vb in the part's frame; a, b placed at
/// the window's centre and mirrored for a lower finger) becomes a candidate when its
/// highest possible top over the window reaches the least top `lb` found so far, and
/// raises `lb` when it crosses the line at every pose of the window. `mm` bounds how far
/// any point moves between the centre and a pose of the window (rounding included).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn window_edge(
    va: [f64; 2],
    vb: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
    f: f64,
    r: f64,
    mm: f64,
    slop: f64,
    lb: &mut f64,
    out: &mut Vec<Candidate>,
) {
    // The edge's highest possible top over the window: its segment grown by the finger's
    // radius and the movement (for disc fingers the capsule's own top, see
    // `round_capsule_bound`).
    let rho = r + mm + slop;
    let Some(mut ub) = capsule_bound(a, b, f, rho) else {
        return;
    };
    if r > 0.0 {
        if let Some(v) = round_capsule_bound(a, b, f, rho) {
            ub = ub.min(v);
        }
    }
    let ub = ub + slop;
    if ub < *lb {
        return;
    }
    let (l, h) = if a[0] <= b[0] { (a, b) } else { (b, a) };
    // Both ends clear of the line by more than any movement: the edge crosses it at every
    // pose of the window, no lower than its lowest point within mm of the line at the
    // centre, less mm; and a disc about that point reaches r higher on the line (less
    // the square roots' rounding, as in `round_capsule_bound`).
    if l[0] < f - mm && h[0] > f + mm {
        let at = |x: f64| l[1] + (x - l[0]) / (h[0] - l[0]) * (h[1] - l[1]);
        let mut low = at(f - mm).min(at(f + mm)) - mm - slop;
        if r > 0.0 {
            low += r - 1e-7 * (r + f.abs() + l[0].abs().max(h[0].abs()));
        }
        if low > *lb {
            *lb = low;
        }
    }
    // A disc finger: every point of the edge at a pose of the window is within mm of
    // where it is at the centre, so the capsule there holds the centre's capsule of
    // radius r - mm, and its top on the line is no lower than that one's (less the
    // square roots' rounding of both, as in `round_capsule_bound`). The edge the disc
    // rests on seldom crosses the disc's own line (on a round outline the contact lies
    // r sin(slope) beside it), so the bound above alone left every edge within r tan
    // of the slope's excess (hundreds on a finely faceted arc) as candidates.
    if r > mm {
        let v = reference::capsule_top(a, b, f, r - mm);
        if v.is_finite() {
            let low = v - 2e-7 * (r + f.abs() + a[0].abs().max(b[0].abs())) - slop;
            if low > *lb {
                *lb = low;
            }
        }
    }
    out.push(Candidate::new(va, vb, a, b, f, r, ub));
}

/// The end of a window build whose candidates are in `cands.list` and whose least top is
/// `lb`: the candidates that can reach it (the edge that gave `lb` is kept: its bound is at
/// least its least top), highest bound first; false when more than `cap` are left.
fn finish_window(cands: &mut Candidates, lb: f64, cap: usize) -> bool {
    let out = &mut cands.list;
    out.retain(|c| c.ub >= lb);
    if out.len() > cap {
        return false;
    }
    out.sort_by(|p, q| q.ub.total_cmp(&p.ub));
    cands.tree = false;
    cands.lead.set(0);
    true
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

    /// The candidates of one finger over a window of poses: every edge that can hold the
    /// finger's top at some pose within `m` of the centre (x0, theta0), (s0, c0) =
    /// theta0.sin_cos(), written to `out` highest bound first (see the module docs: the
    /// window). `m` bounds how far any point of the part moves between the centre and a
    /// pose of the window (|dx| + |p| |dtheta| for a vertex p). False, with `out` cut
    /// short, when more than `cap` edges would be candidates.
    #[allow(clippy::too_many_arguments)]
    pub fn window(
        &self,
        s0: f64,
        c0: f64,
        x0: f64,
        m: f64,
        f: f64,
        r: f64,
        flip: bool,
        cap: usize,
        cands: &mut Candidates,
        cost: &mut Cost,
    ) -> bool {
        let out = &mut cands.list;
        out.clear();
        cands.tree = true;
        let n = self.verts.len();
        if n == 0 || !(m >= 0.0 && m.is_finite()) {
            return false;
        }
        let ys = if flip { -1.0 } else { 1.0 };
        let (slop, mm) = self.window_margins(x0, m, f, r);
        let grow = r + mm + slop;
        // The least top over the window found so far: an edge that crosses the line at
        // every pose of the window, at no less than this height.
        let mut lb = f64::NEG_INFINITY;
        let disc = r > 0.0;
        let complete = self.walk(
            s0,
            c0,
            x0,
            f,
            ys,
            grow,
            slop,
            disc,
            cost,
            &mut lb,
            |nd, lb, _| {
                let mut a = place(self.verts[nd.lo], s0, c0, x0);
                a[1] *= ys;
                for e in nd.lo..nd.hi {
                    let (va, vb) = (self.verts[e], self.verts[(e + 1) % n]);
                    let mut b = place(vb, s0, c0, x0);
                    b[1] *= ys;
                    window_edge(va, vb, a, b, f, r, mm, slop, lb, out);
                    a = b;
                }
                if out.len() > 4 * cap {
                    out.retain(|c| c.ub >= *lb);
                    if out.len() > cap {
                        return false;
                    }
                }
                true
            },
        );
        if !complete {
            return false;
        }
        finish_window(cands, lb, cap)
    }

    /// [`window`](Self::window) for a box of poses inside the box `parent` was made for
    /// (same `f`, `r`, `flip`), from `parent`'s candidates instead of the tree: every
    /// other edge is below the top at every pose of the parent's box, so of this one
    /// too, and a window that leaves it out gives the same top. Cheaper than the walk
    /// when a descent's steps shrink inside the window it started.
    #[allow(clippy::too_many_arguments)]
    pub fn window_from(
        &self,
        parent: &Candidates,
        s0: f64,
        c0: f64,
        x0: f64,
        m: f64,
        f: f64,
        r: f64,
        flip: bool,
        cap: usize,
        cands: &mut Candidates,
        cost: &mut Cost,
    ) -> bool {
        if parent.tree {
            return self.window(s0, c0, x0, m, f, r, flip, cap, cands, cost);
        }
        let out = &mut cands.list;
        out.clear();
        cands.tree = true;
        if !(m >= 0.0 && m.is_finite()) {
            return false;
        }
        let ys = if flip { -1.0 } else { 1.0 };
        let (slop, mm) = self.window_margins(x0, m, f, r);
        let mut lb = f64::NEG_INFINITY;
        for cd in &parent.list {
            cost.edges += 1;
            let mut a = place(cd.a, s0, c0, x0);
            let mut b = place(cd.b, s0, c0, x0);
            a[1] *= ys;
            b[1] *= ys;
            window_edge(cd.a, cd.b, a, b, f, r, mm, slop, &mut lb, out);
        }
        finish_window(cands, lb, cap)
    }

    /// [`top`](Self::top) at a pose of the window `cands` was made for (by
    /// [`window`](Self::window), for the same `f`, `r` and `flip`): the same bits from the
    /// candidates alone.
    #[allow(clippy::too_many_arguments)]
    pub fn top_among(
        &self,
        cands: &Candidates,
        mq: f64,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        r: f64,
        flip: bool,
        cost: &mut Cost,
    ) -> f64 {
        if cands.tree {
            return self.top(s, c, x, f, r, flip, cost);
        }
        let ys = if flip { -1.0 } else { 1.0 };
        let (slop, reach) = self.margins(x, f, r);
        // How far any point may be from where it is at the window's centre.
        let mq = mq + 2.0 * slop;
        let mut best = f64::NEG_INFINITY;
        let mut tie = false;
        cost.windowed += 1;
        // The edge that held the top at the last query first. A descent's queries lie near
        // each other, so it mostly holds it again, and the scan below, in the order of the
        // window's bounds, then ends at the first bound under it. (In that order alone the
        // scan of a disc on a finely tessellated outline went through dozens of edges, each
        // higher than the one before: the bounds, over the whole window, rank them nearly
        // backwards at most poses.) The maximum is the same in any order; a +0/-0 tie is
        // caught at whichever of the two comes second.
        let lead = cands.lead_for(r);
        let mut won = lead;
        if let Some(cd) = cands.list.get(lead) {
            cost.scanned += 1;
            best = cd.top_at(s, c, x, f, r, mq, reach, ys, cost);
        }
        for (k, cd) in cands.list.iter().enumerate() {
            // Highest bound first: the rest are strictly below what is found.
            if cd.ub < best {
                break;
            }
            if k == lead {
                continue;
            }
            cost.scanned += 1;
            // Misses the line (so the leaf's test below would skip it too), or is strictly
            // below what is found, whatever the rounding.
            if cd.misses(f, mq, reach) {
                continue;
            }
            let high = (cd.top + mq).min(cd.line + cd.grade * (mq + r));
            if high + slop < best {
                continue;
            }
            cost.placed += 1;
            let Some((a, b)) = cd.place_on(s, c, x, f, reach, ys) else {
                continue;
            };
            // No point of the capsule is higher than its highest end plus r.
            if a[1].max(b[1]) + r + slop < best {
                continue;
            }
            cost.edges += 1;
            let v = reference::capsule_top(a, b, f, r);
            if v > best {
                best = v;
                won = k;
            } else if v == best && v.to_bits() != best.to_bits() {
                tie = true;
            }
        }
        if r > 0.0 {
            cands.lead.set(won as u32);
        }
        if tie {
            cost.fallbacks += 1;
            return self.top_linear(s, c, x, f, r, flip, cost);
        }
        best
    }

    /// A lower bound of [`top_among`](Self::top_among) at the same pose, for a caller that
    /// only needs to know whether G is below a level: the top of the first candidate, in
    /// `top_among`'s order, whose placed edge meets the line. It is one of the terms whose
    /// maximum the reference takes, computed from the same bits, so it is never above the
    /// exact top. -inf when none meets the line, or when `cands` defers to the tree.
    #[allow(clippy::too_many_arguments)]
    pub fn top_among_first(
        &self,
        cands: &Candidates,
        mq: f64,
        s: f64,
        c: f64,
        x: f64,
        f: f64,
        r: f64,
        flip: bool,
        cost: &mut Cost,
    ) -> f64 {
        if cands.tree {
            return f64::NEG_INFINITY;
        }
        let ys = if flip { -1.0 } else { 1.0 };
        let (slop, reach) = self.margins(x, f, r);
        let mq = mq + 2.0 * slop;
        // The edge that held the top at the last full query first (`top_among`'s lead):
        // near it, it mostly holds the top again, the best bound there is.
        let lead = cands.list.get(cands.lead_for(r));
        for cd in lead.into_iter().chain(&cands.list) {
            let v = cd.top_at(s, c, x, f, r, mq, reach, ys, cost);
            if v > f64::NEG_INFINITY {
                return v;
            }
        }
        f64::NEG_INFINITY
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

    /// A window build's rounding margin (a query's kind, at the scale of the window too)
    /// and `mm`: every point of the part at a pose of the window lies within it of where
    /// it is at the centre (rounding of both placements included).
    #[inline(always)]
    fn window_margins(&self, x0: f64, m: f64, f: f64, r: f64) -> (f64, f64) {
        let slop = 1e-9 * (x0.abs() + m + self.radius + f.abs() + r);
        (slop, m + slop)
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

/// Distance from v to the segment (p, q).
fn seg_dist(v: [f64; 2], p: [f64; 2], q: [f64; 2]) -> f64 {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((v[0] - p[0]) * dx + (v[1] - p[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (v[0] - p[0] - t * dx).hypot(v[1] - p[1] - t * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A +0 / -0 tie between two edges is resolved in the reference's order: the query
    /// falls back and gives the reference's bits, whichever zero that is.
    #[test]
    fn signed_zero_ties_follow_the_reference() {
        let vals = [-1.0, -0.0, 0.0, 1.0];
        let mut fallbacks = 0;
        let mut checked = 0;
        // Triangles and quadrilaterals with coordinates in {-1, -0, 0, 1}, at poses and
        // finger lines through their vertices, where two edges meet the line at height 0.
        for code in 0..4usize.pow(8) {
            let p: Vec<[f64; 2]> = (0..4)
                .map(|k| [vals[(code >> (4 * k)) & 3], vals[(code >> (4 * k + 2)) & 3]])
                .collect();
            for n in [3, 4] {
                let v = &p[..n];
                let tree = EdgeTree::new(v);
                for theta in [0.0f64, -0.0] {
                    let (s, c) = theta.sin_cos();
                    for x in [0.0, -0.0] {
                        for f in [-1.0, -0.0, 0.0, 1.0] {
                            for flip in [false, true] {
                                let mut cost = Cost::default();
                                let got = tree.top(s, c, x, f, 0.0, flip, &mut cost);
                                let poly: Vec<[f64; 2]> = reference_place(v, x, theta)
                                    .into_iter()
                                    .map(|q| if flip { [q[0], -q[1]] } else { q })
                                    .collect();
                                let want = reference::top(&poly, f, 0.0);
                                assert_eq!(got.to_bits(), want.to_bits(), "{v:?} {x} {theta} {f}");
                                fallbacks += cost.fallbacks;
                                checked += 1;
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 0);
        assert!(fallbacks > 0, "no +0/-0 tie met: the fallback is untested");
    }

    /// The same ties met through a window's candidates: the same fallback, the same bits.
    #[test]
    fn signed_zero_ties_follow_the_reference_in_windows() {
        let vals = [-1.0, -0.0, 0.0, 1.0];
        let mut fallbacks = 0;
        let mut windowed = 0;
        for code in 0..4usize.pow(8) {
            let p: Vec<[f64; 2]> = (0..4)
                .map(|k| [vals[(code >> (4 * k)) & 3], vals[(code >> (4 * k + 2)) & 3]])
                .collect();
            for n in [3, 4] {
                let v = &p[..n];
                let tree = EdgeTree::new(v);
                for f in [-1.0, -0.0, 0.0, 1.0] {
                    for flip in [false, true] {
                        // A window about pose (0, 0) reaching 1e-3 in x and theta.
                        let mut cands = Candidates::default();
                        let mut cost = Cost::default();
                        let m = 1e-3 + tree.radius() * 1e-3;
                        if !tree.window(0.0, 1.0, 0.0, m, f, 0.0, flip, 64, &mut cands, &mut cost) {
                            continue;
                        }
                        for theta in [0.0f64, -0.0, 1e-3, -1e-3] {
                            let (s, c) = theta.sin_cos();
                            for x in [0.0f64, -0.0, 1e-3, -1e-3] {
                                let mq = x.abs() + tree.radius() * theta.abs();
                                let mut cost = Cost::default();
                                let got =
                                    tree.top_among(&cands, mq, s, c, x, f, 0.0, flip, &mut cost);
                                let poly: Vec<[f64; 2]> = reference_place(v, x, theta)
                                    .into_iter()
                                    .map(|q| if flip { [q[0], -q[1]] } else { q })
                                    .collect();
                                let want = reference::top(&poly, f, 0.0);
                                assert_eq!(got.to_bits(), want.to_bits(), "{v:?} {x} {theta} {f}");
                                fallbacks += cost.fallbacks;
                                windowed += cost.windowed;
                            }
                        }
                    }
                }
            }
        }
        assert!(windowed > 0);
        assert!(
            fallbacks > 0,
            "no +0/-0 tie met in a window: the fallback is untested"
        );
    }

    fn reference_place(v: &[[f64; 2]], x: f64, theta: f64) -> Vec<[f64; 2]> {
        let (s, c) = theta.sin_cos();
        v.iter()
            .map(|p| [c * p[0] - s * p[1] + x, s * p[0] + c * p[1]])
            .collect()
    }
}
