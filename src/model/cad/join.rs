//! Joining pieces into closed loops by their end points, whatever their order and
//! direction. Ends within the join tolerance meet; an end left alone meets the nearest
//! other lone end within the gap tolerance (the chord tolerance: a gap the polygon
//! could not show anyway), counted for a warning. Three ends at one point (a branch)
//! and an end on another entity's middle (a T-junction) are refused, naming the
//! entities.

use super::flatten::Piece;
use super::flatten::{too_many, MAX_VERTICES};
use super::nesting;
use super::outline::fmt_pt;
use crate::geometry::{dist, seg_dist};

/// A loop: pieces in order, each possibly reversed.
pub(crate) struct Loop {
    pub parts: Vec<(usize, bool)>,
}

impl Loop {
    pub fn name(&self, pieces: &[Piece]) -> String {
        let first = &pieces[self.parts[0].0].entity;
        match self.parts.len() {
            1 => first.clone(),
            n => format!("the chain of {n} entities from {first}"),
        }
    }

    /// The loop as a closed polygon (no repeated closing vertex) within `tol`, with the
    /// index in `parts` of the piece each edge (vertex k to k + 1) was flattened from.
    pub fn flatten(
        &self,
        pieces: &[Piece],
        tol: f64,
    ) -> std::result::Result<(Vec<[f64; 2]>, Vec<u32>), String> {
        // Each segment ends at a vertex whatever the tolerance: too many of them is no
        // matter of the tolerance, so the message does not ask for a larger one.
        let segments: usize = self.parts.iter().map(|&(i, _)| pieces[i].segs.len()).sum();
        if segments > MAX_VERTICES {
            return Err(format!(
                "{} has {} segments, more than the {} vertices an outline may have whatever the chord tolerance",
                self.name(pieces),
                nesting::thousands(segments),
                nesting::thousands(MAX_VERTICES)
            ));
        }
        // (point, the part whose edge ends at it)
        let mut out: Vec<([f64; 2], u32)> = Vec::new();
        for (k, &(i, rev)) in self.parts.iter().enumerate() {
            let mut pts = pieces[i].flatten(tol, MAX_VERTICES.saturating_sub(out.len()))?;
            if rev {
                pts.reverse();
            }
            // The piece's first point is the previous piece's last (within the join
            // tolerance, or a closed gap): keep one.
            let skip = usize::from(!out.is_empty());
            out.extend(pts[skip..].iter().map(|&p| (p, k as u32)));
            if out.len() > MAX_VERTICES {
                return Err(too_many(tol));
            }
        }
        // The last point closes onto the first: the closing edge is the last part's.
        if let Some((_, k)) = out.pop() {
            if let Some(first) = out.first_mut() {
                first.1 = k;
            }
        }
        out.dedup_by(|b, a| a.0 == b.0);
        while out.len() > 1 && out[0].0 == out[out.len() - 1].0 {
            let (_, k) = out.pop().expect("two or more points");
            out[0].1 = k;
        }
        let n = out.len();
        // The edge from vertex j to j + 1 is the part that produced vertex j + 1.
        let edges = (0..n).map(|j| out[(j + 1) % n].1).collect();
        Ok((out.into_iter().map(|(p, _)| p).collect(), edges))
    }
}

/// Joins open pieces end to end; closed pieces are loops by themselves. Each end point
/// must meet exactly one other.
pub(crate) fn join_loops(
    pieces: &[Piece],
    tol: f64,
    gap_tol: f64,
) -> std::result::Result<(Vec<Loop>, Gaps), String> {
    let mut loops = Vec::new();
    // Ends of open pieces: (point, piece, is_end).
    let mut ends: Vec<End> = Vec::new();
    for (i, p) in pieces.iter().enumerate() {
        let (a, b) = (p.start(), p.end());
        if dist(a, b) <= tol {
            loops.push(Loop {
                parts: vec![(i, false)],
            });
        } else {
            ends.push((a, i, false));
            ends.push((b, i, true));
        }
    }
    let mut mate = mate_ends(pieces, &ends, tol)?;
    let gaps = close_gaps(&ends, &mut mate, gap_tol);
    if let Some(x) = (0..ends.len()).find(|&x| mate[x].is_none()) {
        return Err(lone_end(pieces, ends[x], tol));
    }
    loops.extend(chains(pieces, &ends, &mate)?);
    Ok((loops, gaps))
}

/// An end of an open piece: (point, piece, is_end).
type End = ([f64; 2], usize, bool);

/// Each end's mate: the other end within `tol` of it (None: none); a third end there is
/// a branch, refused naming the three entities.
fn mate_ends(
    pieces: &[Piece],
    ends: &[End],
    tol: f64,
) -> std::result::Result<Vec<Option<usize>>, String> {
    // For each end the other ends within tol, in the order of a sweep over x (which
    // decides which three entities a message about a branch names), found in a hash of
    // cells of side tol: the ends in the 3 x 3 cells about an end (a sweep alone met every
    // end of a column of vertical lines, which made joining them quadratic).
    let mut order: Vec<usize> = (0..ends.len()).collect();
    order.sort_by(|&a, &b| ends[a].0[0].total_cmp(&ends[b].0[0]));
    let mut rank = vec![0; ends.len()];
    for (k, &a) in order.iter().enumerate() {
        rank[a] = k;
    }
    let cells = EndCells::new(ends, tol);
    let mut mate: Vec<Option<usize>> = vec![None; ends.len()];
    let mut near = Vec::new();
    for &a in &order {
        near.clear();
        cells.near(ends[a].0, |b| {
            nesting::count(1);
            if rank[b] > rank[a] && dist(ends[a].0, ends[b].0) <= tol {
                near.push(b);
            }
        });
        near.sort_unstable_by_key(|&b| rank[b]);
        for &b in &near {
            for (x, y) in [(a, b), (b, a)] {
                if let Some(other) = mate[x] {
                    if other != y {
                        let e = |i: usize| pieces[ends[i].1].entity.as_str();
                        return Err(format!(
                            "three or more entities meet at {}: {}, {} and {}; an outline is one closed chain",
                            fmt_pt(ends[x].0),
                            e(x),
                            e(other),
                            e(y)
                        ));
                    }
                }
                mate[x] = Some(y);
            }
        }
    }
    Ok(mate)
}

/// The message for an end that meets no other: on another piece's middle (a
/// T-junction), or alone (an open outline).
fn lone_end(pieces: &[Piece], end: End, tol: f64) -> String {
    let (p, i) = (end.0, end.1);
    let verb = if end.2 { "ends" } else { "starts" };
    if let Some(j) = (0..pieces.len()).find(|&j| j != i && lies_on(&pieces[j], p, tol)) {
        return format!(
            "{} {verb} at {} on {}, not at one of its ends (a T-junction): an outline is one closed chain",
            pieces[i].entity,
            fmt_pt(p),
            pieces[j].entity
        );
    }
    format!(
        "{} {verb} at {}, where no other entity meets it: the outline is open",
        pieces[i].entity,
        fmt_pt(p)
    )
}

/// The closed chains of open pieces, every end having its mate.
fn chains(
    pieces: &[Piece],
    ends: &[End],
    mate: &[Option<usize>],
) -> std::result::Result<Vec<Loop>, String> {
    let mut loops = Vec::new();
    // End index of piece i: 2k is its start, 2k + 1 its end, in `ends` order.
    let mut slot = vec![usize::MAX; pieces.len()];
    for (k, e) in ends.iter().enumerate() {
        if !e.2 {
            slot[e.1] = k;
        }
    }
    let mut used = vec![false; pieces.len()];
    for k in (0..ends.len()).step_by(2) {
        let first = ends[k].1;
        if used[first] {
            continue;
        }
        let mut parts = vec![(first, false)];
        used[first] = true;
        // Walk from the first piece's end.
        let mut at = k + 1;
        loop {
            let m = mate[at].expect("every end has a mate");
            let (piece, is_end) = (ends[m].1, ends[m].2);
            if piece == first {
                break;
            }
            if used[piece] {
                // A piece whose both ends meet pieces of this chain elsewhere: only a
                // branch can do that, and branches were refused above.
                return Err(format!(
                    "{} is joined twice into one chain",
                    pieces[piece].entity
                ));
            }
            used[piece] = true;
            // Entered at its end: walk it backwards and leave from its start.
            parts.push((piece, is_end));
            at = if is_end { slot[piece] } else { slot[piece] + 1 };
        }
        loops.push(Loop { parts });
    }
    Ok(loops)
}

/// The gaps closed: how many, and the widest.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Gaps {
    pub count: usize,
    pub widest: f64,
}

/// Pairs the ends left without a mate that are each other's nearest lone end within
/// `gap_tol` (an end with two lone ends equally near stays alone: which one it meets
/// would be a guess).
fn close_gaps(ends: &[End], mate: &mut [Option<usize>], gap_tol: f64) -> Gaps {
    let lone: Vec<usize> = (0..ends.len()).filter(|&x| mate[x].is_none()).collect();
    let mut gaps = Gaps::default();
    if lone.len() < 2 || !(gap_tol > 0.0) {
        return gaps;
    }
    let sub: Vec<([f64; 2], usize, bool)> = lone.iter().map(|&x| ends[x]).collect();
    let cells = EndCells::new(&sub, gap_tol);
    let nearest = |a: usize| -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        let mut tie = false;
        cells.near(sub[a].0, |b| {
            // (The other end of the same piece may be the nearest: a polyline drawn
            // not quite closed closes on itself.)
            if b == a {
                return;
            }
            let d = dist(sub[a].0, sub[b].0);
            if d > gap_tol {
                return;
            }
            match best {
                Some((bd, _)) if d > bd => {}
                Some((bd, _)) if d == bd => tie = true,
                _ => {
                    best = Some((d, b));
                    tie = false;
                }
            }
        });
        best.filter(|_| !tie).map(|(_, b)| b)
    };
    for a in 0..sub.len() {
        if mate[lone[a]].is_some() {
            continue;
        }
        if let Some(b) = nearest(a) {
            if nearest(b) == Some(a) && mate[lone[b]].is_none() {
                mate[lone[a]] = Some(lone[b]);
                mate[lone[b]] = Some(lone[a]);
                gaps.count += 1;
                gaps.widest = gaps.widest.max(dist(sub[a].0, sub[b].0));
            }
        }
    }
    gaps
}

/// Whether `p` lies within `tol` of the piece (of its polygon within `tol`).
fn lies_on(piece: &Piece, p: [f64; 2], tol: f64) -> bool {
    let Ok(pts) = piece.flatten(tol.max(f64::MIN_POSITIVE), 1 << 16) else {
        return false;
    };
    pts.windows(2).any(|w| seg_dist(p, w[0], w[1]) <= 2.0 * tol)
}

/// The open pieces' ends in cells of side `tol` (from the ends' lower-left corner, so the
/// cell indices stay below 2^21 for a `tol` of 1e-6 of the drawing's extent): every end
/// within `tol` of a point lies in the 3 x 3 cells about the point's cell. Ends more than
/// `tol` apart share a cell at most 4 at a time unless three or more meet at one point
/// (refused at the third), so each lookup is a few comparisons.
struct EndCells {
    lo: [f64; 2],
    tol: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl EndCells {
    fn new(ends: &[End], tol: f64) -> EndCells {
        let mut lo = [f64::INFINITY; 2];
        for e in ends {
            lo = [lo[0].min(e.0[0]), lo[1].min(e.0[1])];
        }
        let mut c = EndCells {
            lo,
            tol,
            cells: std::collections::HashMap::with_capacity(ends.len()),
        };
        for (i, e) in ends.iter().enumerate() {
            let k = c.cell(e.0);
            c.cells.entry(k).or_default().push(i);
        }
        c
    }

    fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        // `as` saturates: a far point only shares an edge cell, never wraps round.
        let k = |d: usize| ((p[d] - self.lo[d]) / self.tol).floor() as i64;
        (k(0), k(1))
    }

    /// Calls `f` with every end in the 3 x 3 cells about p's cell.
    fn near(&self, p: [f64; 2], mut f: impl FnMut(usize)) {
        let (i, j) = self.cell(p);
        for di in -1..=1 {
            for dj in -1..=1 {
                let key = (i.saturating_add(di), j.saturating_add(dj));
                if let Some(v) = self.cells.get(&key) {
                    v.iter().copied().for_each(&mut f);
                }
            }
        }
    }
}
