//! Disc fingers: the point-finger top swept by the disc, capsule by capsule, one pass
//! with a stack (see the module docs of `profile`).

use super::{Piece, UProfile};

/// Disc fingers: one stretch of the point-finger top (a part of one edge, from `a` to `b`,
/// a.x < b.x) swept by the disc: its capsule's top, the arc about `a` up to `t0`, the
/// segment offset by r along its upward normal from `t0` to `t1`, the arc about `b` after.
/// Over [a.x - r, b.x + r] it is the highest of the discs centred on the stretch.
#[derive(Debug, Clone, Copy)]
pub(super) struct Capsule {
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

impl UProfile {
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
}
