//! The window of poses ([`EdgeTree::window`], [`EdgeTree::window_from`]) and the queries
//! answered from its candidates alone ([`EdgeTree::top_among`],
//! [`EdgeTree::top_among_first`]); see the module docs of [`super`].

use super::*;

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

impl EdgeTree<'_> {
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
        // scan of a disc on a finely tessellated outline goes through dozens of edges, each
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

    /// A window build's rounding margin (a query's kind, at the scale of the window too)
    /// and `mm`: every point of the part at a pose of the window lies within it of where
    /// it is at the centre (rounding of both placements included).
    #[inline(always)]
    fn window_margins(&self, x0: f64, m: f64, f: f64, r: f64) -> (f64, f64) {
        let slop = 1e-9 * (x0.abs() + m + self.radius + f.abs() + r);
        (slop, m + slop)
    }
}
