//! Point fingers: a row's upper envelope, over the whole boundary or pocket by pocket on
//! the part's convex hull.

use super::levels::{dx_sign, edge_line, Level, GAP_LINE, NONE};
use super::UProfile;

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
    /// increasing, as [`hull_indices`](crate::model::polygon::hull_indices) gives them for a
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
    /// jagged outline whose teeth each fill a pocket (the divide and conquer over the whole
    /// boundary is O(N log N): its upper levels merge envelopes that lie side by side,
    /// copying them whole).
    pub fn build_top_hull(&mut self, poly: &[[f64; 2]], hull: &[u32], turning: Turning) {
        if hull.len() < 3 {
            return self.build_top_turning(poly, 0.0, Some(turning));
        }
        self.build_top_hull_from(poly, hull, turning, hull_extremes(poly, hull));
    }

    /// [`build_top_hull`](Self::build_top_hull) given `hull_extremes(poly, hull)` (a
    /// hull of 3 or more vertices): a row's part and its mirror image share them, as
    /// mirroring in y keeps every x.
    pub(super) fn build_top_hull_from(
        &mut self,
        poly: &[[f64; 2]],
        hull: &[u32],
        turning: Turning,
        (il, ir): (usize, usize),
    ) {
        self.pieces.clear();
        self.lines.clear();
        self.breaks.clear();
        self.starts.clear();
        self.members.clear();
        self.r = 0.0;
        self.leaves = 0;
        let mut lv = std::mem::take(&mut self.levels);
        let m = hull.len();
        let hu = |p: usize| poly[hull[p] as usize][0];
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
        let step = |p: usize| hull_step(turning, m, p);
        let mut p = il;
        while p != ir {
            if let Some(run) = self.convex_run(poly, hull, turning, (p, ir), cur, &mut out) {
                (p, cur) = run;
                continue;
            }
            let q = step(p);
            let (a, b) = (hull[p] as usize, hull[q] as usize);
            p = q;
            // The lid's span, kept from going back where rounding turned a steep lid.
            let (lo, hi) = (poly[a][0].max(cur), poly[b][0]);
            if !(hi > lo) {
                continue;
            }
            cur = hi;
            self.pocket(poly, turning, (a, b), (lo, hi), &mut lv, &mut out);
        }
        self.lines.push(GAP_LINE);
        self.levels = lv;
        (self.breaks, self.members, self.starts) = (breaks, members, starts);
    }

    /// A run of one-edge pockets from hull position `p` towards `ir` (a convex stretch of
    /// the outline; all of a regular polygon) is one chain: its lines, breaks and members
    /// are written in a pass each, as the whole-boundary envelope writes a chain. Returns
    /// the hull position and x at the run's end; None (nothing written) for a run of one
    /// or none.
    fn convex_run(
        &mut self,
        poly: &[[f64; 2]],
        hull: &[u32],
        turning: Turning,
        (p, ir): (usize, usize),
        cur: f64,
        out: &mut Envelope,
    ) -> Option<(usize, f64)> {
        let n = poly.len();
        let next = |k: usize| if k + 1 == n { 0 } else { k + 1 };
        let (mut run, mut pp, mut u_end) = (0usize, p, cur);
        while pp != ir {
            let qq = hull_step(turning, hull.len(), pp);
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
        if run <= 1 {
            return None;
        }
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
        Some((pp, u_end))
    }

    /// The pocket under the hull edge from vertex `a` to `b` (the chain of the boundary
    /// between them), on the lid's span (lo, hi): its envelope written to `out`, one edge
    /// and two directly, a longer chain by merging its leaves (`lv`).
    fn pocket(
        &mut self,
        poly: &[[f64; 2]],
        turning: Turning,
        (a, b): (usize, usize),
        (lo, hi): (f64, f64),
        lv: &mut [Level; 2],
        out: &mut Envelope,
    ) {
        let n = poly.len();
        let next = |k: usize| if k + 1 == n { 0 } else { k + 1 };
        // Only edges with the part below them (see build_top_turning) can be the top.
        let want = turning.kept_dx();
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
        let kept = |e: usize| dx_sign(poly[next(e)][0] - poly[e][0]) == want;
        let mut line = |e: usize| {
            self.lines.push(edge_line(poly, e));
            self.lines.len() as u32 - 1
        };
        if count == 1 {
            let mm = if kept(first) { line(first) } else { NONE };
            out.put(hi, mm);
            return;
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
            return;
        }
        let (mut w, nodes) = lv[0].lines(2 * count + 1, count);
        self.line_leaves(poly, (first, count), want, &mut w, nodes);
        self.lines.push(GAP_LINE);
        let c = self.merge_all_lines(lv);
        self.lines.pop();
        let Some(&node) = lv[c].nodes.first() else {
            out.put(hi, NONE);
            return;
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
}

/// The next position along the upper hull (of `m` vertices) from its left end: a
/// counter-clockwise outline's upper hull runs right to left in the boundary's order, a
/// clockwise one's left to right.
fn hull_step(turning: Turning, m: usize, p: usize) -> usize {
    match turning {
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
    }
}

/// The positions in `hull` (indices into `poly`) of its leftmost and rightmost vertices,
/// the first of equals.
pub(super) fn hull_extremes(poly: &[[f64; 2]], hull: &[u32]) -> (usize, usize) {
    let (mut il, mut ir) = (0, 0);
    let first = poly[hull[0] as usize][0];
    let (mut lo, mut hi) = (first, first);
    for (p, &k) in hull.iter().enumerate().skip(1) {
        let u = poly[k as usize][0];
        if u < lo {
            (il, lo) = (p, u);
        }
        if u > hi {
            (ir, hi) = (p, u);
        }
    }
    (il, ir)
}
