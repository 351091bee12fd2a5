//! What CAD programs merge before they join a drawing's lines: an entity drawn twice (the
//! same curve, either direction, within the tolerance) is kept once, and straight lines
//! lying along one line and overlapping each other become the one line they cover. Both
//! are counted in a warning naming the first few. Overlaps are found among LINE-like
//! pieces (one straight segment); a line lying over one edge of a polyline is left to
//! the join, which names it.

use std::collections::HashMap;

use super::flatten::{Piece, Seg};
use super::nesting;
use crate::geometry::dist;

/// Drops duplicates and merges collinear overlaps in place; returns the warning, if any.
pub(crate) fn clean(pieces: &mut Vec<Piece>, tol: f64) -> Option<String> {
    let dups = drop_duplicates(pieces, tol);
    let overlaps = merge_overlaps(pieces, tol);
    let mut parts = Vec::new();
    if !dups.is_empty() {
        parts.push(format!(
            "{} duplicate entit{} dropped ({})",
            nesting::thousands(dups.len()),
            if dups.len() == 1 { "y" } else { "ies" },
            examples(&dups)
        ));
    }
    if !overlaps.is_empty() {
        let (s, it) = if overlaps.len() == 1 {
            ("", "the line it overlaps")
        } else {
            ("s", "the lines they overlap")
        };
        parts.push(format!(
            "{} overlapping collinear line{s} merged into {it} ({})",
            nesting::thousands(overlaps.len()),
            examples(&overlaps)
        ));
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

fn examples(pairs: &[(String, String)]) -> String {
    let mut s: Vec<String> = pairs
        .iter()
        .take(3)
        .map(|(a, b)| format!("{a} on {b}"))
        .collect();
    if pairs.len() > 3 {
        s.push(format!("{} more", pairs.len() - 3));
    }
    s.join(", ")
}

/// The points of a piece for comparing: its polygon within `tol` (two copies of a curve
/// give the same polygon, point for point or reversed).
fn outline(p: &Piece, tol: f64) -> Option<Vec<[f64; 2]>> {
    p.flatten(tol, 1 << 20).ok()
}

fn same(a: &[[f64; 2]], b: &[[f64; 2]], tol: f64) -> bool {
    a.len() == b.len()
        && (a.iter().zip(b).all(|(p, q)| dist(*p, *q) <= tol)
            || a.iter()
                .zip(b.iter().rev())
                .all(|(p, q)| dist(*p, *q) <= tol))
}

/// Cells of side `tol` holding piece indices by their end points.
fn cell(p: [f64; 2], lo: [f64; 2], tol: f64) -> (i64, i64) {
    let k = |d: usize| ((p[d] - lo[d]) / tol).floor() as i64;
    (k(0), k(1))
}

/// Removes every piece that repeats an earlier one; returns (dropped, kept) names.
fn drop_duplicates(pieces: &mut Vec<Piece>, tol: f64) -> Vec<(String, String)> {
    if pieces.len() < 2 || !(tol > 0.0) {
        return Vec::new();
    }
    let mut lo = [f64::INFINITY; 2];
    for p in pieces.iter() {
        for q in [p.start(), p.end()] {
            lo = [lo[0].min(q[0]), lo[1].min(q[1])];
        }
    }
    let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut shapes: Vec<Option<Vec<[f64; 2]>>> = vec![None; pieces.len()];
    let mut drop = vec![false; pieces.len()];
    let mut found = Vec::new();
    for i in 0..pieces.len() {
        let (s, e) = (pieces[i].start(), pieces[i].end());
        let mut candidates = Vec::new();
        for q in [s, e] {
            let (cx, cy) = cell(q, lo, tol);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(v) = cells.get(&(cx + dx, cy + dy)) {
                        candidates.extend(v.iter().copied());
                    }
                }
            }
        }
        candidates.sort_unstable();
        candidates.dedup();
        for j in candidates {
            let (js, je) = (pieces[j].start(), pieces[j].end());
            let ends_match = (dist(s, js) <= tol && dist(e, je) <= tol)
                || (dist(s, je) <= tol && dist(e, js) <= tol);
            if !ends_match || pieces[i].segs.len() != pieces[j].segs.len() {
                continue;
            }
            if shapes[i].is_none() {
                shapes[i] = outline(&pieces[i], tol);
            }
            if shapes[j].is_none() {
                shapes[j] = outline(&pieces[j], tol);
            }
            if let (Some(a), Some(b)) = (&shapes[i], &shapes[j]) {
                if same(a, b, tol) {
                    drop[i] = true;
                    found.push((pieces[i].entity.clone(), pieces[j].entity.clone()));
                    break;
                }
            }
        }
        if !drop[i] {
            for q in [s, e] {
                cells.entry(cell(q, lo, tol)).or_default().push(i);
            }
        }
    }
    let mut k = 0;
    pieces.retain(|_| {
        k += 1;
        !drop[k - 1]
    });
    found
}

/// The straight line of a one-segment piece.
fn line_of(p: &Piece) -> Option<([f64; 2], [f64; 2])> {
    match p.segs.as_slice() {
        [Seg::Line(a, b)] => Some((*a, *b)),
        _ => None,
    }
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Merges groups of overlapping collinear lines into the line each group covers (kept
/// in the place and under the name of its first line); returns (merged, kept) names.
fn merge_overlaps(pieces: &mut Vec<Piece>, tol: f64) -> Vec<(String, String)> {
    let lines: Vec<(usize, [f64; 2], [f64; 2])> = pieces
        .iter()
        .enumerate()
        .filter_map(|(i, p)| line_of(p).map(|(a, b)| (i, a, b)))
        .collect();
    if lines.len() < 2 || !(tol > 0.0) {
        return Vec::new();
    }
    let size = lines
        .iter()
        .map(|l| dist(l.1, l.2))
        .fold(0.0, f64::max)
        .max(tol);
    // Direction in [0, pi) in steps that move a line's far end by about `tol`, and the
    // offset of the line from the origin in steps of `tol`.
    let step = tol / size;
    let key = |a: [f64; 2], b: [f64; 2]| -> (i64, i64) {
        let mut th = (b[1] - a[1])
            .atan2(b[0] - a[0])
            .rem_euclid(std::f64::consts::PI);
        if std::f64::consts::PI - th < step {
            th -= std::f64::consts::PI;
        }
        let off = -th.sin() * a[0] + th.cos() * a[1];
        ((th / step).round() as i64, (off / tol).round() as i64)
    };
    let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, l) in lines.iter().enumerate() {
        buckets.entry(key(l.1, l.2)).or_default().push(k);
    }
    let mut parent: Vec<usize> = (0..lines.len()).collect();
    for (k, l) in lines.iter().enumerate() {
        let (ka, kb) = key(l.1, l.2);
        for da in -1..=1 {
            for db in -1..=1 {
                let Some(v) = buckets.get(&(ka + da, kb + db)) else {
                    continue;
                };
                for &m in v {
                    if m > k && overlap(l.1, l.2, lines[m].1, lines[m].2, tol) {
                        let (x, y) = (find(&mut parent, k), find(&mut parent, m));
                        parent[x.max(y)] = x.min(y);
                    }
                }
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for k in 0..lines.len() {
        let r = find(&mut parent, k);
        groups.entry(r).or_default().push(k);
    }
    let mut drop = vec![false; pieces.len()];
    let mut found = Vec::new();
    let mut roots: Vec<usize> = groups
        .keys()
        .copied()
        .filter(|r| groups[r].len() > 1)
        .collect();
    roots.sort_unstable();
    for r in roots {
        let g = &groups[&r];
        let (first, a, b) = lines[g[0]];
        let d = [b[0] - a[0], b[1] - a[1]];
        let along = |p: [f64; 2]| (p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1];
        let (mut lo, mut hi) = (a, b);
        for &k in g {
            for p in [lines[k].1, lines[k].2] {
                if along(p) < along(lo) {
                    lo = p;
                }
                if along(p) > along(hi) {
                    hi = p;
                }
            }
        }
        pieces[first].segs = vec![Seg::Line(lo, hi)];
        for &k in &g[1..] {
            let i = lines[k].0;
            drop[i] = true;
            found.push((pieces[i].entity.clone(), pieces[first].entity.clone()));
        }
    }
    let mut k = 0;
    pieces.retain(|_| {
        k += 1;
        !drop[k - 1]
    });
    found
}

/// Whether segments a-b and c-d lie on one line (each end within `tol` of the other's
/// line) and share more than `tol` of it.
fn overlap(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2], tol: f64) -> bool {
    let off = |p: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        let e = [v[0] - u[0], v[1] - u[1]];
        let len = e[0].hypot(e[1]);
        ((p[0] - u[0]) * e[1] - (p[1] - u[1]) * e[0]).abs() / len
    };
    if [off(c, a, b), off(d, a, b), off(a, c, d), off(b, c, d)]
        .iter()
        .any(|&x| !(x <= tol))
    {
        return false;
    }
    let e = [b[0] - a[0], b[1] - a[1]];
    let len = e[0].hypot(e[1]);
    let t = |p: [f64; 2]| ((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / len;
    let (c0, c1) = (t(c).min(t(d)), t(c).max(t(d)));
    c1.min(len) - c0.max(0.0) > tol
}
