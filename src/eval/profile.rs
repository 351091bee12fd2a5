//! Row profiles, the host stage shared by the CPU evaluator (cpu.rs) and the GPU one
//! (gpu/evaluator.rs, shaders/eval.wgsl).
//!
//! For one theta row the part is rotated once; `top(u)` (the height at which a finger on
//! the line x = u first touches it from above, object at x = 0) is a piecewise function of
//! u with breakpoints at the vertices (r = 0) or at the ends of the disc-swept arcs and
//! offset edges (r > 0). A finger at f sees, at cell i, u_i = f - x_i, so each finger's profile becomes a
//! list of slabs in cell-index space, each with its primitives anchored at the slab so that
//! an f32 evaluation keeps the accuracy of these f64 values (a steep edge changes by at
//! most its own height inside a slab; an arc near its vertical tangent is written as a
//! product of two non-negative terms that are each exact near zero).
//!
//! The profiles are built in a frame local to the part ([`Frame`]), so that their f32
//! values do not depend on where the part was drawn or how large it is:
//!
//! - *Centre.* A pose maps p to R(theta) p + (x, 0) = R(theta) (p - c) + R(theta) c + (x, 0).
//!   The y component of R(theta) c moves both plates' touch heights alike and leaves G
//!   unchanged (docs/model.md section 2); its x component only shifts the pose. So a row is
//!   built from the small vectors R(theta) (p - c), and its finger lines are
//!   u_i = f - (R(theta) c).x - x_i, all in f64 before anything becomes f32. Without it a
//!   part drawn 1e9 from its origin (`--origin file`) has f32 heights of 1e9 and G in steps
//!   of 64.
//! - *Unit.* Outside sizes of 2^-30 .. 2^30 every length is divided by a power of two near
//!   the part's size (exact in binary floating point), so the f32 squares of the disc
//!   primitives neither overflow nor underflow; the evaluators multiply G back.
//!
//! *Point fingers, pocket by pocket.* Nothing of the part lies above its convex hull, so
//! between two vertices that follow each other along the upper hull a vertical line meets
//! the part first on the boundary between them (the pocket's chain under that hull edge,
//! its lid); the lids cover the part's width. A row's point-finger envelope is therefore
//! the concatenation of its pockets' envelopes, each cut to its lid's span, and the
//! boundary along the lower hull takes no part ([`UProfile::build_top_hull`]; the hull is
//! found once per part, [`RowSetup`], as turning and mirroring keep its vertices). Runs of
//! one-edge pockets (a convex stretch) and two-edge pockets (a zig-zag outline's teeth) are
//! written out directly, longer chains (a spiral's turns, a comb's caves) enveloped on their
//! own as below. A zig-zag 10,000-gon's row thus costs about what a regular one's does,
//! where the envelope of the whole boundary cost 4 times as much: O(N log N), its upper
//! levels merging envelopes that lie side by side, copied whole.
//!
//! The envelope is built by divide and conquer: the pieces are cut into leaves, leaves are
//! merged pairwise, level by level, in the order of the boundary (so that merged envelopes
//! lie near each other), each merge a linear walk over both lists of breakpoints. For point
//! fingers a level's merges write by index into room made once (`LineWriter`), and two
//! single-edge envelopes, most of a zig-zag outline's first level, take a walk of their own
//! with fewer branches: on a jagged outline a row's thousands of tiny merges cost far
//! more per merge (setup, pushes, branches) than per interval merged.
//!
//! - *Point fingers* (r = 0): the pieces are the edges, and a leaf is a maximal x-monotone
//!   chain of them (its envelope is the chain itself). Edges of a simple polygon do not
//!   cross, so where two envelopes overlap the piece higher at the middle of a sub-interval
//!   is higher across it: every slab holds one member.
//!
//! *Disc fingers* (r > 0) start from the point-finger top. A disc coming down on x = u
//! first touches the part at the highest p.y + sqrt(r^2 - (p.x - u)^2) over the boundary's
//! points p within r of the line, and for each p.x the highest such point lies on the point
//! top: the disc's top is the point top swept by the disc ([`UProfile::dilate`]). Each
//! stretch of the point top (a part of one edge between two breaks) sweeps a capsule: the
//! arc about its left end, its segment offset by r, the arc about its right end. Two discs
//! of one radius (their upper halves) cross at most once, the one centred further left
//! higher before, so along u the capsules take their turns in the order of their
//! stretches, and one pass with a stack finds where each begins (where the next overtakes
//! it, in closed form) and drops those overtaken wherever they had been the top: O(S) for
//! S stretches. Every slab holds one member, an arc or an offset line. On a zig-zag
//! outline the disc's tip arcs overlap dozens of teeth; enveloping every edge's offset
//! and every vertex's arc by divide and conquer would cost its rows several times a
//! regular outline's (BENCHMARKS.md has the figures).
//!
//! Cost per row, N vertices: O(N log L) for the envelope, L the number of leaves (x-monotone
//! chains: one or two for a convex part, which costs O(N) and no sorting; about N for a
//! jagged one), whatever the number k of pieces a vertical line meets; on the hull,
//! O(h + sum of c log c) over the upper hull's h pockets of c edges each; for discs, O(S)
//! more for the point top's S stretches. The result has O(N) slabs. Emitting a finger's slabs walks the
//! cells, finding each run's breakpoint by a galloping search: O(min(slabs, n_x log
//! slabs)) per finger. The cells are then swept through the slabs in O(n_x) by the
//! evaluators. (Before the envelope the sweep kept every piece spanning each slab: O(N k)
//! per row, 40x slower on a jagged 10,000-gon than on a regular one.)

use crate::model::{GridAxes, Gripper, Part};

use super::params::{Prim, Slab, PRIM_ARC_DOWN, PRIM_ARC_UP, PRIM_LINE};

/// The frame a part's row profiles are built in (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The point c of the part's frame the rows are built about: the centre of the part's
    /// bounding box when the origin lies farther from it than the part's size, else the
    /// origin itself (a centred part has nothing to gain, and keeps its arithmetic bit for
    /// bit).
    pub centre: [f64; 2],
    /// The length unit of the profiles, of `EvalParams` and of G inside the evaluators: 1
    /// for parts of size 2^-30 .. 2^30 (f32 holds their squares), else the power of two
    /// nearest the size.
    pub unit: f64,
}

impl Frame {
    /// The frame for `part`.
    pub fn of(part: &Part) -> Frame {
        let size = super::part_size(part);
        let (lo, hi) = part.vertices().iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        let mid = [0.5 * lo[0] + 0.5 * hi[0], 0.5 * lo[1] + 0.5 * hi[1]];
        let centre = if mid[0].hypot(mid[1]) > size {
            mid
        } else {
            [0.0, 0.0]
        };
        let k = size.log2().round();
        let unit = if k.abs() <= 30.0 { 1.0 } else { k.exp2() };
        Frame { centre, unit }
    }

    /// (R(theta) c).x: how far the local frame's rows are shifted in x at angle theta.
    pub fn x_shift(&self, sin: f64, cos: f64) -> f64 {
        cos * self.centre[0] - sin * self.centre[1]
    }
}

/// A finger's line x = f seen from a row built in a [`Frame`]: cell i lies at
/// u_i = (f - shift - x_i) / unit in the profile's coordinates.
#[derive(Debug, Clone, Copy)]
pub struct FingerLine {
    /// The finger's abscissa.
    pub f: f64,
    /// The row's [`Frame::x_shift`].
    pub shift: f64,
    /// The frame's unit.
    pub unit: f64,
}

/// What every row of a part shares: its [`Frame`] and its convex hull (turning and
/// mirroring keep the hull's vertices, so it is found once: the point-finger rows build
/// their envelopes pocket by pocket on it, [`UProfile::build_top_hull`]).
#[derive(Debug, Clone)]
pub struct RowSetup {
    /// The frame the rows are built in.
    pub frame: Frame,
    /// The hull's vertices, indices into the part's vertices, increasing.
    hull: Vec<u32>,
}

impl RowSetup {
    /// The setup for `part`: O(N log N), once per grid (or tile).
    pub fn of(part: &Part) -> RowSetup {
        let mut hull: Vec<u32> = crate::model::part::hull_indices(part.vertices())
            .into_iter()
            .map(|k| k as u32)
            .collect();
        // A stored part is simple and counter-clockwise, so its hull's vertices come in the
        // boundary's order; were they not, the rows would keep the whole-boundary envelope.
        if !hull.windows(2).all(|w| w[0] < w[1]) {
            hull.clear();
        }
        RowSetup {
            frame: Frame::of(part),
            hull,
        }
    }
}

/// A piece of the upper envelope in u-space (f64), in the "top" sense.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// The line through (u0, y0) with this slope (a segment: its span is its leaf's, or
    /// the slab's that holds it).
    Line { u0: f64, y0: f64, slope: f64 },
    /// The upper half of the circle of radius r about (cx, cy).
    Arc { cx: f64, cy: f64 },
}

impl Piece {
    #[inline]
    fn at(&self, u: f64, r: f64) -> f64 {
        match *self {
            Piece::Line { u0, y0, slope, .. } => y0 + (u - u0) * slope,
            Piece::Arc { cx, cy } => {
                let w = u - cx;
                cy + (r * r - w * w).max(0.0).sqrt()
            }
        }
    }

    /// The value for the dominance tests: arcs as sqrt((r - w)(r + w)), which keeps its
    /// precision near the vertical tangents where r^2 - w^2 cancels.
    #[inline]
    fn at_precise(&self, u: f64, r: f64) -> f64 {
        match *self {
            Piece::Line { .. } => self.at(u, r),
            Piece::Arc { cx, cy } => {
                let w = u - cx;
                cy + ((r - w) * (r + w)).max(0.0).sqrt()
            }
        }
    }
}

/// Disc fingers: one stretch of the point-finger top (a part of one edge, from `a` to `b`,
/// a.x < b.x) swept by the disc: its capsule's top, the arc about `a` up to `t0`, the
/// segment offset by r along its upward normal from `t0` to `t1`, the arc about `b` after.
/// Over [a.x - r, b.x + r] it is the highest of the discs centred on the stretch.
#[derive(Debug, Clone, Copy)]
struct Capsule {
    a: [f64; 2],
    b: [f64; 2],
    /// The offset segment's line.
    line: Piece,
    t0: f64,
    t1: f64,
}

impl Capsule {
    /// The capsule of the stretch from `lo` to `hi` (its ends, points of the line
    /// (u0, y0, slope) or the vertices they stand for) swept by the disc of radius r.
    fn new(lo: [f64; 2], hi: [f64; 2], [u0, y0, slope]: [f64; 3], r: f64) -> Capsule {
        // The upward unit normal is (-slope, 1) / sqrt(1 + slope^2) (hypot only where the
        // square would overflow: it is several times slower than sqrt).
        let h = if slope.abs() < 1e150 {
            (1.0 + slope * slope).sqrt()
        } else {
            slope.hypot(1.0)
        };
        let (nx, ny) = (-slope / h * r, r / h);
        Capsule {
            a: lo,
            b: hi,
            line: Piece::Line {
                u0: u0 + nx,
                y0: y0 + ny,
                slope,
            },
            t0: lo[0] + nx,
            t1: hi[0] + nx,
        }
    }

    /// The primitive that is the capsule's top at u.
    #[inline]
    fn part(&self, u: f64) -> Piece {
        if u < self.t0 {
            Piece::Arc {
                cx: self.a[0],
                cy: self.a[1],
            }
        } else if u <= self.t1 {
            self.line
        } else {
            Piece::Arc {
                cx: self.b[0],
                cy: self.b[1],
            }
        }
    }

    #[inline]
    fn at(&self, u: f64, r: f64) -> f64 {
        self.part(u).at_precise(u, r)
    }
}

/// Calls `at` with the abscissae where primitives p and q (of one radius r) may meet: the
/// full circles' and lines' meetings in closed form, a line's nearest approach to a
/// circle where rounding leaves them just apart (a tangent).
fn meetings(p: &Piece, q: &Piece, r: f64, at: &mut impl FnMut(f64)) {
    match (*p, *q) {
        (
            Piece::Line { u0, y0, slope: s },
            Piece::Line {
                u0: v0,
                y0: z0,
                slope: t,
            },
        ) => {
            if s != t {
                at(((z0 - t * v0) - (y0 - s * u0)) / (s - t));
            }
        }
        (Piece::Arc { cx, cy }, Piece::Arc { cx: dx, cy: dy }) => {
            // The circles meet on the perpendicular bisector of their centres.
            let (ex, ey) = (dx - cx, dy - cy);
            let d2 = ex * ex + ey * ey;
            if d2 > 0.0 {
                let h = ((r * r - 0.25 * d2) / d2).max(0.0).sqrt();
                let mx = cx + 0.5 * ex;
                at(mx - h * ey);
                at(mx + h * ey);
            }
        }
        (Piece::Line { u0, y0, slope }, Piece::Arc { cx, cy })
        | (Piece::Arc { cx, cy }, Piece::Line { u0, y0, slope }) => {
            // w = u - cx on the circle w^2 + (e + slope w)^2 = r^2, e the line's height
            // above cy at u = cx.
            let e = y0 + (cx - u0) * slope - cy;
            let k = 1.0 + slope * slope;
            let sq = (k * r * r - e * e).max(0.0).sqrt();
            at(cx + (-slope * e - sq) / k);
            at(cx + (-slope * e + sq) / k);
        }
    }
}

/// Where capsule q, whose stretch lies right of p's, begins to be higher than p on
/// [lo, hi] (both defined there): the least u with q(u) > p(u), or hi where q never is.
///
/// Discs of one radius centred at c and at d with c.x <= d.x (their upper halves) cross at
/// most once, the one about c higher before and the one about d after; so of two capsules
/// whose stretches follow each other along the top, the later one is higher on a suffix of
/// their common span, and this is where it begins (see [`UProfile::dilate`]). Both capsules
/// are single primitives between their own joints (t0, t1), so the crossing is found in
/// closed form ([`meetings`]) in the first such stretch where q ends higher, and checked
/// there; bisection settles what rounding leaves in doubt.
fn overtake(p: &Capsule, q: &Capsule, lo: f64, hi: f64, r: f64) -> f64 {
    let d = |u: f64| q.at(u, r) - p.at(u, r);
    // "Higher" is higher by more than rounding (2^-44 of the magnitudes, far below the
    // f32 primitives' 2^-24): where the two agree to that, either is the top, and a
    // rounding must not make q overtake p at the start of p's turn and drop p for good.
    let scale = r + p.a[1].abs() + q.b[1].abs() + lo.abs() + hi.abs();
    let tol = scale * (-44.0f64).exp2();
    if d(lo) > tol {
        return lo;
    }
    if q.a == p.b && q.t0 >= p.t1 {
        // A convex joint (most of a convex outline's): p's last arc is q's first, one
        // circle, and q's offset line leaves it at its tangent t0, above it from there on.
        return q.t0.clamp(lo, hi);
    }
    let mut pts = [p.t0, p.t1, q.t0, q.t1, hi];
    pts.sort_unstable_by(f64::total_cmp);
    let mut prev = lo;
    for &u in &pts {
        if !(u > prev && u <= hi) {
            continue;
        }
        if d(u) > tol {
            let mid = 0.5 * (prev + u);
            let (pp, qq) = (p.part(mid), q.part(mid));
            // The crossing of the two primitives in [prev, u] (closed forms give the full
            // circles' and lines' meetings, the lower halves' too: keep the one where the
            // two tops agree best).
            let mut best: Option<(f64, f64)> = None;
            meetings(&pp, &qq, r, &mut |c| {
                if c >= prev && c <= u {
                    let e = d(c).abs();
                    if best.is_none_or(|(_, b)| e < b) {
                        best = Some((c, e));
                    }
                }
            });
            if let Some((c, _)) = best.filter(|&(_, e)| e <= tol) {
                return c;
            }
            // Bisection: d(a) <= tol < d(b), until the two agree to rounding.
            let (mut a, mut b) = (prev, u);
            for _ in 0..64 {
                let m = 0.5 * (a + b);
                if !(m > a && m < b) {
                    break;
                }
                let dm = d(m);
                if dm.abs() <= tol {
                    return m;
                }
                if dm > tol {
                    b = m;
                } else {
                    a = m;
                }
            }
            return b;
        }
        prev = u;
    }
    hi
}

/// No member (a gap in an envelope of some of the pieces).
const NONE: u32 = u32::MAX;

/// The sign of an edge's dx: 1, -1, or 0 (vertical, or NaN).
#[inline]
fn dx_sign(d: f64) -> i8 {
    (d > 0.0) as i8 - (d < 0.0) as i8
}

/// Edge k of `poly` (from poly[k] to the next vertex) as a point finger's piece: its line
/// (u0, y0, slope) from its left end.
#[inline]
fn edge_line(poly: &[[f64; 2]], k: usize) -> [f64; 3] {
    let (a, b) = (poly[k], poly[if k + 1 == poly.len() { 0 } else { k + 1 }]);
    let (a, b) = if a[0] < b[0] { (a, b) } else { (b, a) };
    [a[0], a[1], (b[1] - a[1]) / (b[0] - a[0])]
}

/// The line a gap is read as in the merges (`UProfile::higher`): minus infinity.
const GAP_LINE: [f64; 3] = [0.0, f64::NEG_INFINITY, 0.0];

/// The divide and conquer's two levels, used in turn: level `cur` (the source of the next
/// merges) and the other (their destination).
fn source_and_next(lv: &mut [Level; 2], cur: usize) -> (&Level, &mut Level) {
    let (a, b) = lv.split_at_mut(1);
    if cur == 0 {
        (&a[0], &mut b[0])
    } else {
        (&b[0], &mut a[0])
    }
}

/// One envelope in a [`Level`]: boundaries xs[x0 ..= x0 + n] (strictly increasing) and the
/// member of each of its n intervals from s0 on.
#[derive(Debug, Clone, Copy)]
struct Node {
    x0: u32,
    s0: u32,
    n: u32,
}

/// The envelopes of one level of the divide and conquer, in flat buffers reused per row.
#[derive(Debug, Default, Clone)]
struct Level {
    nodes: Vec<Node>,
    xs: Vec<f64>,
    /// The one piece highest on each interval ([`NONE`] in a gap).
    ms: Vec<u32>,
}

/// Point fingers: writes one level's envelopes into its `xs` and `ms` by index, into room
/// made before the level. With a `Vec::push` per interval (its length and capacity kept
/// up each time), a zig-zag 10,000-gon's profile, a leaf per edge and thousands of tiny
/// merges, took 707 us against 543 us with this writer and `higher`'s lines
/// (BENCHMARKS.md, "Row profiles of many-vertex parts").
struct LineWriter<'a> {
    xs: &'a mut [f64],
    ms: &'a mut [u32],
    kx: usize,
    km: usize,
}

impl LineWriter<'_> {
    /// Starts a node at boundary x.
    #[inline]
    fn open(&mut self, x: f64) -> Node {
        self.xs[self.kx] = x;
        self.kx += 1;
        Node {
            x0: self.kx as u32 - 1,
            s0: self.km as u32,
            n: 0,
        }
    }

    /// Appends the interval (last boundary, hi) with member m to `node`, merged into the
    /// previous interval when that has the same member.
    #[inline]
    fn push(&mut self, node: &mut Node, hi: f64, m: u32) {
        if node.n > 0 && self.ms[self.km - 1] == m {
            self.xs[self.kx - 1] = hi;
        } else {
            self.xs[self.kx] = hi;
            self.ms[self.km] = m;
            self.kx += 1;
            self.km += 1;
            node.n += 1;
        }
    }

    /// Appends intervals with right boundaries `his` and members `ms`, consecutive
    /// intervals of one envelope (so only the first can repeat the node's last member):
    /// the same as a [`LineWriter::push`] per interval.
    #[inline]
    fn extend(&mut self, node: &mut Node, his: &[f64], ms: &[u32]) {
        let Some((&m, rest)) = ms.split_first() else {
            return;
        };
        self.push(node, his[0], m);
        let k = rest.len();
        if k <= 8 {
            // A call of memcpy costs more than a few moves (most merges of a zig-zag
            // outline's first levels copy one to three intervals).
            for (&h, &m) in his[1..].iter().zip(rest) {
                self.xs[self.kx] = h;
                self.ms[self.km] = m;
                self.kx += 1;
                self.km += 1;
            }
        } else {
            self.xs[self.kx..self.kx + k].copy_from_slice(&his[1..]);
            self.ms[self.km..self.km + k].copy_from_slice(rest);
            self.kx += k;
            self.km += k;
        }
        node.n += k as u32;
    }
}

impl Level {
    /// Empties the level and returns its writer, with room for `room_x`
    /// boundaries and `room_m` members, and the level's node list.
    fn lines(&mut self, room_x: usize, room_m: usize) -> (LineWriter<'_>, &mut Vec<Node>) {
        // Grown, never shrunk: a level's room is made (and zeroed) once, not per row.
        if self.xs.len() < room_x {
            self.xs.resize(room_x, 0.0);
        }
        if self.ms.len() < room_m {
            self.ms.resize(room_m, 0);
        }
        self.nodes.clear();
        let w = LineWriter {
            xs: &mut self.xs,
            ms: &mut self.ms,
            kx: 0,
            km: 0,
        };
        (w, &mut self.nodes)
    }

    fn xs_of(&self, n: Node) -> &[f64] {
        &self.xs[n.x0 as usize..(n.x0 + n.n + 1) as usize]
    }

    /// Point fingers: how much of xs and ms the level's nodes use (the two vectors only
    /// grow, see [`LineWriter`]; past these lengths lies what earlier rows left).
    fn lines_in_use(&self) -> (usize, usize) {
        self.nodes.last().map_or((0, 0), |n| {
            ((n.x0 + n.n + 1) as usize, (n.s0 + n.n) as usize)
        })
    }

    /// Nodes a and b, the one that starts further left first (a when they start together):
    /// the order every merge walks them in.
    fn ordered(&self, a: Node, b: Node) -> (Node, Node) {
        if self.xs[b.x0 as usize] < self.xs[a.x0 as usize] {
            (b, a)
        } else {
            (a, b)
        }
    }

    /// The members of node n's intervals (point fingers).
    fn ms_of(&self, n: Node) -> &[u32] {
        &self.ms[n.s0 as usize..(n.s0 + n.n) as usize]
    }
}

/// Which way an outline turns (the sign of its signed area).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turning {
    /// Counter-clockwise (positive area): a stored part, and each of its rows.
    Ccw,
    /// Clockwise: the part mirrored in y, whose top is the part's bottom profile.
    Cw,
}

impl Turning {
    /// The sign of dx of the edges along which an outline of this turning lies below (the
    /// only ones that can be its top, see `UProfile::build_top_turning`): -1 for
    /// counter-clockwise, 1 for clockwise.
    fn kept_dx(self) -> i8 {
        match self {
            Turning::Ccw => -1,
            Turning::Cw => 1,
        }
    }
}

/// The envelope as [`UProfile::build_top_hull`] writes it, left to right: its breaks, the
/// members of the intervals that have one (not gaps), and where each interval's members
/// start; `last` is the last interval's member.
struct Envelope<'a> {
    breaks: &'a mut Vec<f64>,
    members: &'a mut Vec<u32>,
    starts: &'a mut Vec<u32>,
    last: u32,
}

impl Envelope<'_> {
    /// Appends the interval (last break, hi) with member m (NONE: a gap), merged into the
    /// previous interval when that has the same member.
    #[inline]
    fn put(&mut self, hi: f64, m: u32) {
        if self.starts.len() > 1 && self.last == m {
            *self.breaks.last_mut().unwrap() = hi;
            return;
        }
        self.breaks.push(hi);
        if m != NONE {
            self.members.push(m);
        }
        self.starts.push(self.members.len() as u32);
        self.last = m;
    }
}

/// The upper envelope of one side of a rotated part: slab s spans
/// [breaks[s], breaks[s+1]] and holds pieces members[starts[s]..starts[s+1]].
#[derive(Debug, Default, Clone)]
pub struct UProfile {
    /// r > 0: the pieces.
    pieces: Vec<Piece>,
    /// r = 0: the pieces, each edge's line as (u0, y0, slope) (all that a point finger's
    /// piece needs: [`UProfile::piece`]), and after them one more at minus infinity that
    /// a gap is read as in the merges (`higher`).
    lines: Vec<[f64; 3]>,
    /// r = 0: scratch, the sign of each edge's dx.
    signs: Vec<i8>,
    breaks: Vec<f64>,
    starts: Vec<u32>,
    members: Vec<u32>,
    r: f64,
    // Divide-and-conquer scratch (two levels, used in turn), kept to avoid allocating
    // per row.
    levels: [Level; 2],
    /// Disc fingers: the capsules of the point-finger top's stretches and the envelope's
    /// stack of (capsule, where it begins) (`dilate`).
    caps: Vec<Capsule>,
    stack: Vec<(u32, f64)>,
    /// The leaves of the last divide and conquer (`build_top_turning`), for tests and
    /// measurements; 0 after `build_top_hull`.
    leaves: usize,
    tmp: std::cell::RefCell<Vec<Prim>>,
}

impl UProfile {
    /// Rebuilds the profile as the top of `poly` (already rotated, object at x = 0) swept
    /// by a disc of radius r: the upper envelope of its edges by divide and conquer, then
    /// for r > 0 swept by the disc ([`dilate`](Self::dilate); see the module docs).
    pub fn build_top(&mut self, poly: &[[f64; 2]], r: f64) {
        let twice_area: f64 = (0..poly.len())
            .map(|k| {
                let (a, b) = (poly[k], poly[if k + 1 == poly.len() { 0 } else { k + 1 }]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        let turning = if twice_area > 0.0 {
            Some(Turning::Ccw)
        } else if twice_area < 0.0 {
            Some(Turning::Cw)
        } else {
            None
        };
        self.build_top_turning(poly, r, turning);
    }

    /// [`build_top`](Self::build_top) for an outline whose turning is known (`None`: not
    /// known): a part's rows are its outline turned (counter-clockwise, as stored) and
    /// mirrored (clockwise), and summing the signed area of every row cost a fifth of a
    /// regular 10,000-gon's profile.
    pub fn build_top_turning(&mut self, poly: &[[f64; 2]], r: f64, turning: Option<Turning>) {
        if r > 0.0 {
            self.build_top_turning(poly, 0.0, turning);
            return self.dilate(r);
        }
        self.pieces.clear();
        self.lines.clear();
        self.breaks.clear();
        self.starts.clear();
        self.members.clear();
        self.r = 0.0;
        let mut lv = std::mem::take(&mut self.levels);
        // Only the edges along which the part lies below can be its top: an edge with the
        // interior above it (dx > 0 on a counter-clockwise outline, dx < 0 on a clockwise
        // one, such as the mirrored part whose top is the bottom profile) has part above it
        // at every x inside its span. Leaving them out halves the leaves (a zig-zag outline
        // has one chain per edge) and changes nothing: the envelope is the same function,
        // and its breakpoints are where its member changes.
        let want = turning.map_or(0, Turning::kept_dx);
        // Each kept edge is one interval and each chain one node with one boundary more
        // than it has edges.
        let n = poly.len();
        let (mut w, nodes) = lv[0].lines(2 * n + 1, n);
        self.line_leaves(poly, (0, n), want, &mut w, nodes);
        // The line a gap is read as in the merges (`higher`); no slab holds it.
        self.lines.push(GAP_LINE);
        self.leaves = lv[0].nodes.len();
        // Merge neighbours (in the order of the boundary, so that they lie near each other)
        // level by level until one envelope is left.
        let cur = self.merge_all_lines(&mut lv);
        let top = &lv[cur];
        if let Some(&node) = top.nodes.first() {
            // The slabs' members are the envelope's, gaps left out.
            self.breaks.extend_from_slice(top.xs_of(node));
            let ms = top.ms_of(node);
            self.members.resize(ms.len(), 0);
            self.starts.resize(ms.len() + 1, 0);
            let mut c = 0;
            for (k, &m) in ms.iter().enumerate() {
                self.members[c] = m;
                c += (m != NONE) as usize;
                self.starts[k + 1] = c as u32;
            }
            self.members.truncate(c);
        }
        self.levels = lv;
    }

    /// Point fingers (r = 0): [`build_top_turning`](Self::build_top_turning) for an outline
    /// whose convex hull is known (`hull`: the hull's vertices as indices into `poly`,
    /// increasing, as [`hull_indices`](crate::model::part::hull_indices) gives them for a
    /// counter-clockwise part; turning and mirroring the part keeps them). The same
    /// envelope, built pocket by pocket:
    ///
    /// Between two hull vertices that follow each other along the upper hull, nothing of
    /// the part lies above the hull edge (the lid), so a vertical line through the lid
    /// first meets the part on the boundary between the two vertices (the pocket's chain),
    /// and only there. The upper hull's lids cover the part's whole width, so the envelope
    /// is the concatenation, left to right, of each pocket chain's own envelope on its
    /// lid's span, and the boundary below (the lower hull's pockets) takes no part. A chain
    /// of one or two edges (a convex part, a zig-zag outline's teeth) is written out
    /// directly; a longer one is enveloped by divide and conquer on its own. Cost per row:
    /// O(h + sum of c log c) over the chains c of the upper hull's pockets, O(N) for a
    /// jagged outline whose teeth each fill a pocket, where the divide and conquer over the
    /// whole boundary was O(N log N) (its upper levels merged envelopes that lie side by
    /// side, copying them whole).
    pub fn build_top_hull(&mut self, poly: &[[f64; 2]], hull: &[u32], turning: Turning) {
        if hull.len() < 3 {
            return self.build_top_turning(poly, 0.0, Some(turning));
        }
        self.pieces.clear();
        self.lines.clear();
        self.breaks.clear();
        self.starts.clear();
        self.members.clear();
        self.r = 0.0;
        self.leaves = 0;
        let mut lv = std::mem::take(&mut self.levels);
        let (n, m) = (poly.len(), hull.len());
        let next = |k: usize| if k + 1 == n { 0 } else { k + 1 };
        let hu = |p: usize| poly[hull[p] as usize][0];
        // The hull's leftmost and rightmost vertices (the first of equals).
        let (mut il, mut ir) = (0, 0);
        for p in 1..m {
            let u = hu(p);
            if u < hu(il) {
                il = p;
            }
            if u > hu(ir) {
                ir = p;
            }
        }
        // Only edges with the part below them (see build_top_turning) can be the top.
        let want = turning.kept_dx();
        // The envelope, left to right: breaks, and each interval's member (NONE: a gap,
        // which only rounding can leave between lids).
        // (Taken out of self for the walk, which builds and merges the longer chains' leaves
        // in self.)
        let mut cur = hu(il);
        let mut breaks = std::mem::take(&mut self.breaks);
        let mut members = std::mem::take(&mut self.members);
        let mut starts = std::mem::take(&mut self.starts);
        breaks.push(cur);
        starts.push(0);
        let mut out = Envelope {
            breaks: &mut breaks,
            members: &mut members,
            starts: &mut starts,
            last: NONE,
        };
        // Along the upper hull from its left end: a counter-clockwise outline's upper hull
        // runs right to left in the boundary's order, a clockwise one's left to right.
        let step = |p: usize| match turning {
            Turning::Ccw => {
                if p == 0 {
                    m - 1
                } else {
                    p - 1
                }
            }
            Turning::Cw => {
                if p + 1 == m {
                    0
                } else {
                    p + 1
                }
            }
        };
        let mut p = il;
        while p != ir {
            // A run of one-edge pockets (a convex stretch of the outline; all of a regular
            // polygon) is one chain: its lines, breaks and members are written in a pass
            // each, as the whole-boundary envelope writes a chain.
            let (mut run, mut pp, mut u_end) = (0usize, p, cur);
            while pp != ir {
                let qq = step(pp);
                let (a, b) = (hull[pp] as usize, hull[qq] as usize);
                let single = match turning {
                    Turning::Ccw => next(b) == a,
                    Turning::Cw => next(a) == b,
                };
                let ub = poly[b][0];
                if !(single && ub > u_end) {
                    break;
                }
                (run, pp, u_end) = (run + 1, qq, ub);
            }
            if run > 1 {
                let a0 = hull[p] as usize;
                // Edge t of the run and the vertex at its right end.
                let at = |t: usize| match turning {
                    Turning::Ccw => {
                        let e = if a0 > t { a0 - 1 - t } else { a0 + n - 1 - t };
                        (e, e)
                    }
                    Turning::Cw => {
                        let e = if a0 + t >= n { a0 + t - n } else { a0 + t };
                        (e, next(e))
                    }
                };
                let first = self.lines.len() as u32;
                self.lines
                    .extend((0..run).map(|t| edge_line(poly, at(t).0)));
                out.breaks.extend((0..run).map(|t| poly[at(t).1][0]));
                let c0 = out.members.len() as u32;
                out.members.extend(first..first + run as u32);
                out.starts.extend((1..=run as u32).map(|t| c0 + t));
                out.last = first + run as u32 - 1;
                (p, cur) = (pp, u_end);
                continue;
            }
            let q = step(p);
            let (a, b) = (hull[p] as usize, hull[q] as usize);
            p = q;
            // The pocket's chain, edges first..first + count of the boundary.
            let (first, end) = match turning {
                Turning::Ccw => (b, a),
                Turning::Cw => (a, b),
            };
            let count = if end > first {
                end - first
            } else {
                end + n - first
            };
            // The lid's span, kept from going back where rounding turned a steep lid.
            let (lo, hi) = (poly[a][0].max(cur), poly[b][0]);
            if !(hi > lo) {
                continue;
            }
            cur = hi;
            let kept = |e: usize| dx_sign(poly[next(e)][0] - poly[e][0]) == want;
            let mut line = |e: usize| {
                self.lines.push(edge_line(poly, e));
                self.lines.len() as u32 - 1
            };
            if count == 1 {
                let mm = if kept(first) { line(first) } else { NONE };
                out.put(hi, mm);
                continue;
            }
            if count == 2 {
                let (e1, e2) = (first, next(first));
                match (kept(e1), kept(e2)) {
                    (true, true) => {
                        // One chain, monotone in x: left to right, e2 then e1 when it runs
                        // leftwards (counter-clockwise), e1 then e2 otherwise.
                        let (l1, l2) = (line(e1), line(e2));
                        let (left, right) = match turning {
                            Turning::Ccw => (l2, l1),
                            Turning::Cw => (l1, l2),
                        };
                        let uv = poly[e2][0];
                        if uv > lo {
                            out.put(uv.min(hi), left);
                        }
                        if uv < hi {
                            out.put(hi, right);
                        }
                    }
                    // The other edge turns back under the lid's neighbour: this one spans
                    // the whole lid.
                    (true, false) => out.put(hi, line(e1)),
                    (false, true) => out.put(hi, line(e2)),
                    (false, false) => out.put(hi, NONE),
                }
                continue;
            }
            let (mut w, nodes) = lv[0].lines(2 * count + 1, count);
            self.line_leaves(poly, (first, count), want, &mut w, nodes);
            self.lines.push(GAP_LINE);
            let c = self.merge_all_lines(&mut lv);
            self.lines.pop();
            let Some(&node) = lv[c].nodes.first() else {
                out.put(hi, NONE);
                continue;
            };
            // The chain's envelope on the lid's span (the chain may reach past it, under
            // the neighbouring lids, where other chains are higher).
            let (xs, ms) = (lv[c].xs_of(node), lv[c].ms_of(node));
            if xs[0] > lo {
                out.put(xs[0].min(hi), NONE);
            }
            for (k, &mm) in ms.iter().enumerate() {
                if xs[k + 1] <= lo {
                    continue;
                }
                if xs[k] >= hi {
                    break;
                }
                out.put(xs[k + 1].min(hi), mm);
            }
            if xs[xs.len() - 1] < hi {
                out.put(hi, NONE);
            }
        }
        self.lines.push(GAP_LINE);
        self.levels = lv;
        (self.breaks, self.members, self.starts) = (breaks, members, starts);
    }

    /// Point fingers: merges the leaves in `lv[0]` (neighbours first, level by level) into
    /// one envelope; returns the level that holds it. The last of `lines` must be
    /// [`GAP_LINE`].
    fn merge_all_lines(&self, lv: &mut [Level; 2]) -> usize {
        let mut cur = 0;
        while lv[cur].nodes.len() > 1 {
            let (src, dst) = source_and_next(lv, cur);
            // A merge of a and b has at most a's and b's boundaries (its own first one and
            // a gap's end stand for the two firsts), and one member more than the two: the
            // level needs no more room than its source had.
            let (lx, lm) = src.lines_in_use();
            let (mut w, nodes) = dst.lines(lx, lm + src.nodes.len());
            for pair in src.nodes.chunks(2) {
                nodes.push(match *pair {
                    [x, y] if x.n == 1 && y.n == 1 => self.merge_two(src, x, y, &mut w),
                    [x, y] => self.merge_lines(src, x, y, &mut w),
                    [x] => {
                        let xs = src.xs_of(x);
                        let mut node = w.open(xs[0]);
                        w.extend(&mut node, &xs[1..], src.ms_of(x));
                        node
                    }
                    _ => unreachable!(),
                });
            }
            cur = 1 - cur;
        }
        cur
    }

    /// Point fingers: the pieces are the non-vertical edges among the `count` edges from
    /// edge `start` on (cyclically; edge k runs from poly[k] to poly[k + 1]), those whose
    /// dx has the sign `want` (any, where it is 0: see build_top_turning), and the leaves
    /// are the maximal x-monotone chains among them (a chain's envelope is the chain
    /// itself: a convex part has one or two, and needs no sorting at all).
    fn line_leaves(
        &mut self,
        poly: &[[f64; 2]],
        (start, count): (usize, usize),
        want: i8,
        out: &mut LineWriter<'_>,
        nodes: &mut Vec<Node>,
    ) {
        let n = poly.len();
        // A chain is a run of consecutive edges with the same sign of dx (vertical edges
        // end chains: they add no piece, and at their own x the point value is the max of
        // the neighbouring slabs, see emit).
        // (No `% n` in these loops: an integer division per edge cost a tenth of the row.)
        let next = |k: usize| if k + 1 == n { 0 } else { k + 1 };
        let edge = |t: usize| {
            if start + t >= n {
                start + t - n
            } else {
                start + t
            }
        };
        // The sign of each edge's dx (0 for a vertical edge, or NaN), in a pass of its own,
        // rather than an `Option<Ordering>` made and compared per edge, twice.
        let mut signs = std::mem::take(&mut self.signs);
        signs.clear();
        if start == 0 && count == n {
            signs.extend(poly.windows(2).map(|w| dx_sign(w[1][0] - w[0][0])));
            if n > 0 {
                signs.push(dx_sign(poly[0][0] - poly[n - 1][0]));
            }
        } else {
            signs.extend((0..count).map(|t| {
                let e = edge(t);
                dx_sign(poly[next(e)][0] - poly[e][0])
            }));
        }
        self.lines.reserve(count + 1);
        let mut k = 0;
        while k < count {
            let d = signs[k];
            if d == 0 {
                k += 1;
                continue;
            }
            let mut l = k + 1;
            while l < count && signs[l] == d {
                l += 1;
            }
            if want != 0 && d != want {
                k = l;
                continue;
            }
            // Edges k..l of the range, as pieces first..first + (l - k).
            let first = self.lines.len() as u32;
            // (`extend` over a range: one length update for the chain, not one per edge.)
            self.lines.extend((k..l).map(|t| edge_line(poly, edge(t))));
            let rightwards = d > 0;
            let mut node = out.open(if rightwards {
                poly[edge(k)][0]
            } else {
                poly[next(edge(l - 1))][0]
            });
            for t in 0..(l - k) {
                let (e, v) = if rightwards {
                    (k + t, next(edge(k + t)))
                } else {
                    (l - 1 - t, edge(l - 1 - t))
                };
                out.push(&mut node, poly[v][0], first + (e - k) as u32);
            }
            nodes.push(node);
            k = l;
        }
        self.signs = signs;
    }

    /// Piece p (from `lines` for point fingers).
    #[inline]
    fn piece(&self, p: u32) -> Piece {
        if self.r == 0.0 {
            let [u0, y0, slope] = self.lines[p as usize];
            Piece::Line { u0, y0, slope }
        } else {
            self.pieces[p as usize]
        }
    }

    /// Of two members of an interval (point fingers; either may be [`NONE`], a gap), the
    /// one higher at its middle `mid` (a on a tie): edges do not cross, so it is higher
    /// across the interval. A gap is read as the last of `lines`, at minus infinity: so a
    /// member beats a gap, and a gap over a gap stays one, without a branch on either
    /// (where one of two envelopes has a gap is as good as random).
    #[inline]
    fn higher(&self, pa: u32, pb: u32, mid: f64) -> u32 {
        let gap = self.lines.len() - 1;
        let at = |p: u32| {
            let [u0, y0, slope] = self.lines[(p as usize).min(gap)];
            y0 + (mid - u0) * slope
        };
        if at(pa) >= at(pb) {
            pa
        } else {
            pb
        }
    }

    /// Merges envelopes a and b of `src` (point fingers: one member per interval; edges of
    /// a simple polygon do not cross, so where both have a member the one higher at the
    /// interval's middle is higher across it).
    fn merge_lines(&self, src: &Level, a: Node, b: Node, w: &mut LineWriter<'_>) -> Node {
        let (a, b) = src.ordered(a, b);
        let (ax, bx) = (src.xs_of(a), src.xs_of(b));
        let (am, bm) = (src.ms_of(a), src.ms_of(b));
        let (na, nb) = (am.len(), bm.len());
        let mut node = w.open(ax[0]);
        // A's intervals wholly before B begins.
        let mut i = 0;
        while i < na && ax[i + 1] <= bx[0] {
            i += 1;
        }
        w.extend(&mut node, &ax[1..=i], &am[..i]);
        if i < na && ax[i] < bx[0] {
            w.push(&mut node, bx[0], am[i]);
        } else if i == na && ax[na] < bx[0] {
            w.push(&mut node, bx[0], NONE);
        }
        // Both overlap from x on.
        let mut x = bx[0];
        let mut j = 0;
        while i < na && j < nb {
            let (ha, hb) = (ax[i + 1], bx[j + 1]);
            let hi = if hb < ha { hb } else { ha };
            let (pa, pb) = (am[i], bm[j]);
            w.push(&mut node, hi, self.higher(pa, pb, 0.5 * (x + hi)));
            x = hi;
            i += (ha == hi) as usize;
            j += (hb == hi) as usize;
        }
        w.extend(&mut node, &ax[i + 1..], &am[i..]);
        w.extend(&mut node, &bx[j + 1..], &bm[j..]);
        node
    }

    /// [`UProfile::merge_lines`] for two envelopes of one interval each (on a zig-zag
    /// outline, most leaves are single edges): the same intervals and members, with fewer
    /// branches and no loops to set up.
    #[inline]
    fn merge_two(&self, src: &Level, a: Node, b: Node, w: &mut LineWriter<'_>) -> Node {
        let (a, b) = src.ordered(a, b);
        let (a0, a1, pa) = (
            src.xs[a.x0 as usize],
            src.xs[a.x0 as usize + 1],
            src.ms[a.s0 as usize],
        );
        let (b0, b1, pb) = (
            src.xs[b.x0 as usize],
            src.xs[b.x0 as usize + 1],
            src.ms[b.s0 as usize],
        );
        let mut node = w.open(a0);
        if a1 <= b0 {
            w.push(&mut node, a1, pa);
            if a1 < b0 {
                w.push(&mut node, b0, NONE);
            }
            w.push(&mut node, b1, pb);
            return node;
        }
        if a0 < b0 {
            w.push(&mut node, b0, pa);
        }
        let hi = if b1 < a1 { b1 } else { a1 };
        w.push(&mut node, hi, self.higher(pa, pb, 0.5 * (b0 + hi)));
        let (end, last) = if b1 < a1 { (a1, pa) } else { (b1, pb) };
        if hi < end {
            w.push(&mut node, end, last);
        }
        node
    }

    /// Disc fingers (r > 0): turns the point-finger envelope just built (`breaks`,
    /// `members` and `lines`, r = 0, by [`build_top_turning`](Self::build_top_turning) or
    /// [`build_top_hull`](Self::build_top_hull)) into the disc's. A disc coming down on the line x = u
    /// first touches the part at the highest of the points p of the boundary with
    /// |p.x - u| <= r, at p.y + sqrt(r^2 - (p.x - u)^2), and for each p.x the highest such
    /// point is on the point-finger top: the disc's top is the point top swept by the disc.
    /// Each stretch of the point top (a part of one edge between two breaks) is swept into
    /// its capsule ([`Capsule`]); of two discs of one radius the one centred further left is
    /// higher before their one crossing and the other after, so along u the capsules take
    /// their turns as their stretches do along the top: each is higher than all before it
    /// on a suffix of its span, or nowhere. One pass with a stack keeps the envelope
    /// ([`overtake`] finds where the next capsule begins; capsules it beats from where they
    /// begin are dropped), so a row costs O(S) for the point top's S stretches. A zig-zag
    /// outline's flanks and tips overlap dozens of others within r, where pairwise merges
    /// would cost several times a regular outline's disc rows (BENCHMARKS.md).
    ///
    /// The ends of each stretch are the vertices' own coordinates where the stretch starts
    /// at its edge's left vertex or the next one starts at its right one (so two
    /// neighbouring capsules share one circle there, which `overtake` relies on), else the
    /// edge's line at the break: a stretch cut short by a higher part (the top jumps there)
    /// ends on its edge, and the arc about that end lies below the higher part's.
    ///
    /// Each slab of the result holds one member (none in a gap): an arc, or an offset line.
    pub fn dilate(&mut self, r: f64) {
        let mut caps = std::mem::take(&mut self.caps);
        caps.clear();
        let ns = self.breaks.len().saturating_sub(1);
        let line_of = |s: usize| -> Option<[f64; 3]> {
            let (a, b) = (self.starts[s], self.starts[s + 1]);
            (b > a).then(|| self.lines[self.members[a as usize] as usize])
        };
        for s in 0..ns {
            let Some(l) = line_of(s) else {
                continue;
            };
            let [u0, y0, slope] = l;
            let (lo, hi) = (self.breaks[s], self.breaks[s + 1]);
            // A stretch that begins at its edge's left vertex takes the vertex itself.
            let at = |u: f64| if u == u0 { y0 } else { y0 + (u - u0) * slope };
            let ya = at(lo);
            let mut yb = at(hi);
            // Where the next stretch begins at the vertex this one ends at, both take its
            // coordinates, so that the two capsules' arcs there are one circle.
            if let Some([v0, z0, _]) = (s + 1 < ns).then(|| line_of(s + 1)).flatten() {
                if v0 == hi && (z0 - yb).abs() <= 1e-12 * (z0.abs() + yb.abs()) {
                    yb = z0;
                }
            }
            caps.push(Capsule::new([lo, ya], [hi, yb], l, r));
        }
        let mut stack = std::mem::take(&mut self.stack);
        stack.clear();
        for (j, q) in caps.iter().enumerate() {
            let (qlo, qhi) = (q.a[0] - r, q.b[0] + r);
            // Where q begins: its own left end unless an earlier capsule is higher there.
            let mut start = qlo;
            // The end of the stack's top (where the capsule popped last began).
            let mut limit = f64::INFINITY;
            while let Some(&(pi, sp)) = stack.last() {
                let p = &caps[pi as usize];
                let pend = (p.b[0] + r).min(limit);
                if qlo >= pend {
                    break;
                }
                let x = overtake(p, q, qlo.max(sp), pend, r);
                if x <= sp {
                    // Higher than p wherever p was the top.
                    stack.pop();
                    limit = sp;
                    continue;
                }
                start = x;
                break;
            }
            if start < qhi {
                stack.push((j as u32, start));
            }
        }
        self.r = r;
        self.pieces.clear();
        self.breaks.clear();
        self.starts.clear();
        self.members.clear();
        let mut last: Option<Piece> = None;
        for (k, &(ci, s)) in stack.iter().enumerate() {
            let c = &caps[ci as usize];
            let hi = c.b[0] + r;
            let e = stack.get(k + 1).map_or(hi, |&(_, next)| hi.min(next));
            match self.breaks.last() {
                None => {
                    self.breaks.push(s);
                    self.starts.push(0);
                }
                Some(&b) if b < s => {
                    // A gap: no capsule reaches here.
                    self.breaks.push(s);
                    self.starts.push(self.members.len() as u32);
                    last = None;
                }
                _ => {}
            }
            let arc = |p: [f64; 2]| Piece::Arc { cx: p[0], cy: p[1] };
            for (piece, lo, hi) in [
                (arc(c.a), s, e.min(c.t0)),
                (c.line, s.max(c.t0), e.min(c.t1)),
                (arc(c.b), s.max(c.t1), e),
            ] {
                if !(hi > lo) {
                    continue;
                }
                // Two neighbouring capsules' shared arc is one piece.
                if matches!(piece, Piece::Arc { .. }) && last == Some(piece) {
                    *self.breaks.last_mut().unwrap() = hi;
                    continue;
                }
                self.members.push(self.pieces.len() as u32);
                self.pieces.push(piece);
                self.breaks.push(hi);
                self.starts.push(self.members.len() as u32);
                last = Some(piece);
            }
        }
        self.caps = caps;
        self.stack = stack;
    }

    /// The leaves the last [`build_top`](Self::build_top) or
    /// [`build_top_turning`](Self::build_top_turning) merged (0 after
    /// [`build_top_hull`](Self::build_top_hull), whose pockets are enveloped on their own):
    /// the point top's x-monotone chains (for discs too: the disc's top is swept from it).
    pub fn leaf_count(&self) -> usize {
        self.leaves
    }

    /// The number of slabs (intervals between breakpoints).
    pub fn slab_count(&self) -> usize {
        self.breaks.len().saturating_sub(1)
    }

    /// The most members any slab holds (what each cell of that slab evaluates).
    pub fn max_members(&self) -> usize {
        self.starts
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }

    fn slab_value(&self, s: usize, u: f64) -> f64 {
        let (a, b) = (self.starts[s] as usize, self.starts[s + 1] as usize);
        self.members[a..b]
            .iter()
            .map(|&p| self.piece(p).at(u, self.r))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The value at a breakpoint: the max of the slabs on either side (top is upper
    /// semicontinuous: a line through a vertex touches it).
    fn point_value(&self, s: usize) -> f64 {
        let u = self.breaks[s];
        let mut v = f64::NEG_INFINITY;
        if s > 0 {
            v = v.max(self.slab_value(s - 1, u));
        }
        if s + 1 < self.breaks.len() {
            v = v.max(self.slab_value(s, u));
        }
        v
    }

    /// The profile's value at u in f64 (a test hook: it must equal reference::top).
    pub fn value(&self, u: f64) -> f64 {
        let b = &self.breaks;
        if b.is_empty() || u < b[0] || u > b[b.len() - 1] {
            return f64::NEG_INFINITY;
        }
        match b.binary_search_by(|x| x.total_cmp(&u)) {
            Ok(s) => self.point_value(s),
            Err(s) => self.slab_value(s - 1, u),
        }
    }

    /// Appends the slabs and primitives a finger on `line` sees along a row of `axes` (the
    /// profile built in the line's frame and unit).
    /// `sign` is +1 for an upper-plate finger (profile = top) and -1 for a lower-plate one
    /// (the profile was built from the part mirrored in y, and its values are negated).
    /// Slabs are in increasing cell index and cover 0..nx exactly.
    pub fn emit(
        &self,
        axes: &GridAxes,
        line: FingerLine,
        sign: f64,
        slabs: &mut Vec<Slab>,
        prims: &mut Vec<Prim>,
    ) {
        let nx = axes.nx();
        let dx = axes.dx();
        let inv_dx = 1.0 / dx;
        // The finger line relative to the local frame's origin, in f64 (a shift of 0 and a
        // unit of 1 leave every bit as it was).
        let f = line.f - line.shift;
        let (unit, inv_unit) = (line.unit, 1.0 / line.unit);
        // The same arithmetic as GridAxes::x, so the samples match the reference's; then
        // the exact change of unit.
        let u = |i: usize| (f - (axes.x_min() + i as f64 * dx)) * inv_unit;
        // Smallest i >= from with u(i) <= b (or < b when strict); u decreases with i.
        let first = |from: usize, b: f64, strict: bool| -> usize {
            let pass = |i: usize| if strict { u(i) < b } else { u(i) <= b };
            // A truncating cast (saturating, NaN to 0) is within one of the answer; the
            // loops below settle it.
            let est = ((f - b * unit - axes.x_min()) * inv_dx) as i64;
            let mut i = est.clamp(from as i64, nx as i64) as usize;
            // One loop with both steps: it runs a step or two, and (unlike two `while`
            // loops) the compiler does not turn it into a 16-wide search that costs more
            // than the whole answer.
            loop {
                if i > from && pass(i - 1) {
                    i -= 1;
                } else if i < nx && !pass(i) {
                    i += 1;
                } else {
                    break i;
                }
            }
        };
        let r = self.r;
        let mut push = |slabs: &mut Vec<Slab>, start: usize, end: usize, ps: &[Prim]| {
            if end > start {
                slabs.push(Slab {
                    start: start as u32,
                    end: end as u32,
                    prim_start: prims.len() as u32,
                    prim_count: ps.len() as u32,
                });
                prims.extend_from_slice(ps);
            }
        };
        let mut tmp = std::mem::take(&mut *self.tmp.borrow_mut());
        let b = &self.breaks;
        let mut cur = 0;
        if !b.is_empty() {
            // Cells before the profile's right end: the finger misses.
            let end = first(cur, b[b.len() - 1], false);
            push(slabs, cur, end, &[]);
            cur = end;
            // Walk the cells (u decreasing) rather than the breakpoints: from the slab of
            // one run of cells, the next run's breakpoint is found by a galloping search,
            // so a profile with far more breakpoints than cells costs O(n_x log) per finger,
            // and one with few costs O(breakpoints).
            // Invariant: u(cur) <= b[s].
            let mut s = b.len() - 1;
            while cur < nx {
                let uc = u(cur);
                // The smallest t <= s with b[t] >= uc.
                let t = {
                    let mut hi = s; // b[hi] >= uc
                    let mut step = 1;
                    let mut lo = loop {
                        if hi < step {
                            break 0;
                        }
                        let probe = hi - step;
                        if b[probe] < uc {
                            break probe;
                        }
                        hi = probe;
                        step *= 2;
                    };
                    // b[lo] < uc <= b[hi], or lo = 0 (b[0] may be >= uc).
                    if lo == 0 && b[0] >= uc {
                        0
                    } else {
                        while hi - lo > 1 {
                            let mid = lo + (hi - lo) / 2;
                            if b[mid] < uc {
                                lo = mid;
                            } else {
                                hi = mid;
                            }
                        }
                        hi
                    }
                };
                s = t;
                if b[t] == uc {
                    // Cells exactly on a breakpoint: its point value.
                    let end = first(cur, b[t], true);
                    let v = sign * self.point_value(t);
                    push(
                        slabs,
                        cur,
                        end,
                        &[Prim {
                            kind: PRIM_LINE,
                            a: v as f32,
                            b: 0.0,
                            c: 0.0,
                        }],
                    );
                    cur = end;
                    continue;
                }
                if t == 0 {
                    // Past the profile's left end.
                    break;
                }
                // Cells inside slab t - 1, up to its left breakpoint.
                let end = first(cur, b[t - 1], false);
                tmp.clear();
                let (ia, ib) = (cur, end - 1);
                let (ua, ub) = (u(ia), u(ib));
                let (p0, p1) = (self.starts[t - 1] as usize, self.starts[t] as usize);
                for &pi in &self.members[p0..p1] {
                    let piece = self.piece(pi);
                    tmp.push(match piece {
                        Piece::Line { slope, .. } => Prim {
                            kind: PRIM_LINE,
                            a: (sign * piece.at(ua, r)) as f32,
                            b: (-sign * slope * dx * inv_unit) as f32,
                            c: 0.0,
                        },
                        Piece::Arc { cx, cy } => Prim {
                            kind: if sign > 0.0 {
                                PRIM_ARC_UP
                            } else {
                                PRIM_ARC_DOWN
                            },
                            a: (sign * cy) as f32,
                            b: (r - (ua - cx)).max(0.0) as f32,
                            c: (r + (ub - cx)).max(0.0) as f32,
                        },
                    });
                }
                push(slabs, cur, end, &tmp);
                cur = end;
                s = t - 1;
            }
        }
        push(slabs, cur, nx, &[]);
        tmp.clear();
        *self.tmp.borrow_mut() = tmp;
    }
}

/// The four fingers' slab lists for a band of rows, flattened for upload: row r of the
/// band, finger k, owns slabs[offsets[4 r + k] .. offsets[4 r + k + 1]].
/// All rows of one `RowProfiles` come from one part, so they share its [`Frame`]'s unit.
#[derive(Debug, Clone)]
pub struct RowProfiles {
    pub offsets: Vec<u32>,
    pub slabs: Vec<Slab>,
    pub prims: Vec<Prim>,
    /// The unit of the primitives' values (`Frame::unit`): the evaluators take `EvalParams`
    /// in it (`cpu::params_in`) and multiply their G by it.
    unit: f64,
}

impl Default for RowProfiles {
    fn default() -> Self {
        RowProfiles {
            offsets: Vec::new(),
            slabs: Vec::new(),
            prims: Vec::new(),
            unit: 1.0,
        }
    }
}

/// Reusable per-thread scratch for building rows.
#[derive(Debug, Default)]
pub struct RowScratch {
    rotated: Vec<[f64; 2]>,
    mirrored: Vec<[f64; 2]>,
    top: UProfile,
    bot: UProfile,
}

impl RowProfiles {
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.slabs.clear();
        self.prims.clear();
    }

    /// The unit of the primitives' values (see [`Frame::unit`]).
    pub fn unit(&self) -> f64 {
        self.unit
    }

    /// Appends grid row j (all four fingers).
    pub fn push_row(
        &mut self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        j: usize,
        scratch: &mut RowScratch,
    ) {
        self.push_row_in(part, &RowSetup::of(part), gripper, axes, j, scratch);
    }

    /// [`push_row`](Self::push_row) with the part's [`RowSetup`] made once by the caller
    /// (it is O(N log N); a grid of many rows should not pay it per row).
    pub fn push_row_in(
        &mut self,
        part: &Part,
        setup: &RowSetup,
        gripper: &Gripper,
        axes: &GridAxes,
        j: usize,
        scratch: &mut RowScratch,
    ) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        let frame = setup.frame;
        self.unit = frame.unit;
        let inv_unit = 1.0 / frame.unit;
        let c0 = frame.centre;
        let (s, c) = axes.theta(j).sin_cos();
        scratch.rotated.clear();
        scratch.mirrored.clear();
        // (`extend` over the vertices' iterator: one length update, not one per vertex.)
        scratch.rotated.extend(part.vertices().iter().map(|p| {
            // R(theta) (p - c), in the frame's unit.
            let d = [p[0] - c0[0], p[1] - c0[1]];
            [
                (c * d[0] - s * d[1]) * inv_unit,
                (s * d[0] + c * d[1]) * inv_unit,
            ]
        }));
        scratch
            .mirrored
            .extend(scratch.rotated.iter().map(|q| [q[0], -q[1]]));
        let r = gripper.finger_radius() * inv_unit;
        // A part is stored counter-clockwise; turning keeps that, and mirroring reverses it.
        if !setup.hull.is_empty() {
            scratch
                .top
                .build_top_hull(&scratch.rotated, &setup.hull, Turning::Ccw);
            scratch
                .bot
                .build_top_hull(&scratch.mirrored, &setup.hull, Turning::Cw);
            if r > 0.0 {
                scratch.top.dilate(r);
                scratch.bot.dilate(r);
            }
        } else {
            scratch
                .top
                .build_top_turning(&scratch.rotated, r, Some(Turning::Ccw));
            scratch
                .bot
                .build_top_turning(&scratch.mirrored, r, Some(Turning::Cw));
        }
        let shift = frame.x_shift(s, c);
        for (k, &f) in gripper.fingers().iter().enumerate() {
            let line = FingerLine {
                f,
                shift,
                unit: frame.unit,
            };
            if k < 2 {
                scratch
                    .top
                    .emit(axes, line, 1.0, &mut self.slabs, &mut self.prims);
            } else {
                scratch
                    .bot
                    .emit(axes, line, -1.0, &mut self.slabs, &mut self.prims);
            }
            self.offsets.push(self.slabs.len() as u32);
        }
    }

    /// Builds rows [j0, j1) in parallel and concatenates them.
    pub fn build(
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        j0: usize,
        j1: usize,
    ) -> RowProfiles {
        Self::build_in(part, &RowSetup::of(part), gripper, axes, j0, j1)
    }

    /// [`build`](Self::build) with the part's [`RowSetup`] made once by the caller (the
    /// GPU path builds a part's rows tile by tile).
    pub fn build_in(
        part: &Part,
        setup: &RowSetup,
        gripper: &Gripper,
        axes: &GridAxes,
        j0: usize,
        j1: usize,
    ) -> RowProfiles {
        use rayon::prelude::*;
        let chunk = ((j1 - j0) / (4 * rayon::current_num_threads()).max(1)).max(1);
        let parts: Vec<RowProfiles> = (j0..j1)
            .collect::<Vec<_>>()
            .par_chunks(chunk)
            .map_init(RowScratch::default, |scratch, rows| {
                let mut rp = RowProfiles::default();
                for &j in rows {
                    rp.push_row_in(part, setup, gripper, axes, j, scratch);
                }
                rp
            })
            .collect();
        let mut out = RowProfiles {
            unit: setup.frame.unit,
            ..RowProfiles::default()
        };
        out.offsets.push(0);
        for p in parts {
            let (sb, pb) = (out.slabs.len() as u32, out.prims.len() as u32);
            out.offsets.extend(p.offsets[1..].iter().map(|o| o + sb));
            out.slabs.extend(p.slabs.iter().map(|s| Slab {
                prim_start: s.prim_start + pb,
                ..*s
            }));
            out.prims.extend_from_slice(&p.prims);
        }
        out
    }

    /// The slabs of band row r, finger k.
    pub fn finger(&self, r: usize, k: usize) -> &[Slab] {
        &self.slabs[self.offsets[4 * r + k] as usize..self.offsets[4 * r + k + 1] as usize]
    }
}
