//! Point fingers: the divide and conquer over x-monotone chains (leaves), merged level by
//! level into one envelope, written by index into room made once.

use super::{Piece, UProfile};

/// No member (a gap in an envelope of some of the pieces).
pub(super) const NONE: u32 = u32::MAX;

/// The sign of an edge's dx: 1, -1, or 0 (vertical, or NaN).
#[inline]
pub(super) fn dx_sign(d: f64) -> i8 {
    (d > 0.0) as i8 - (d < 0.0) as i8
}

/// Edge k of `poly` (from poly[k] to the next vertex) as a point finger's piece: its line
/// (u0, y0, slope) from its left end.
#[inline]
pub(super) fn edge_line(poly: &[[f64; 2]], k: usize) -> [f64; 3] {
    let (a, b) = (poly[k], poly[if k + 1 == poly.len() { 0 } else { k + 1 }]);
    let (a, b) = if a[0] < b[0] { (a, b) } else { (b, a) };
    [a[0], a[1], (b[1] - a[1]) / (b[0] - a[0])]
}

/// The line a gap is read as in the merges (`UProfile::higher`): minus infinity.
pub(super) const GAP_LINE: [f64; 3] = [0.0, f64::NEG_INFINITY, 0.0];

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
pub(super) struct Node {
    x0: u32,
    s0: u32,
    n: u32,
}

/// The envelopes of one level of the divide and conquer, in flat buffers reused per row.
#[derive(Debug, Default, Clone)]
pub(super) struct Level {
    pub(super) nodes: Vec<Node>,
    xs: Vec<f64>,
    /// The one piece highest on each interval ([`NONE`] in a gap).
    ms: Vec<u32>,
}

/// Point fingers: writes one level's envelopes into its `xs` and `ms` by index, into room
/// made once for the level (no `Vec::push` per interval: a zig-zag outline's thousands of
/// tiny merges; BENCHMARKS.md, "Row profiles of many-vertex parts").
pub(super) struct LineWriter<'a> {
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
    pub(super) fn lines(
        &mut self,
        room_x: usize,
        room_m: usize,
    ) -> (LineWriter<'_>, &mut Vec<Node>) {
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

    pub(super) fn xs_of(&self, n: Node) -> &[f64] {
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
    pub(super) fn ms_of(&self, n: Node) -> &[u32] {
        &self.ms[n.s0 as usize..(n.s0 + n.n) as usize]
    }
}

impl UProfile {
    /// Point fingers: merges the leaves in `lv[0]` (neighbours first, level by level) into
    /// one envelope; returns the level that holds it. The last of `lines` must be
    /// [`GAP_LINE`].
    pub(super) fn merge_all_lines(&self, lv: &mut [Level; 2]) -> usize {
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
    pub(super) fn line_leaves(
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
    pub(super) fn piece(&self, p: u32) -> Piece {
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
}
