//! Polygon algorithms on plain vertex lists, apart from [`super::Part`]: the diameter
//! (rotating calipers past 1024 hull vertices), the convex hull, area and centroid, and
//! the simplicity check with its sweep-line certificate and the faults it locates on the
//! input's vertex and edge indices (on `geometry`'s orientation predicates).

use crate::error::PartFault;
use crate::geometry::{in_segment_box, orient_exact};

/// The largest distance between two of the points `p`. Up to 64 points, every pair; else
/// the pairs of the convex hull's vertices (the farthest pair is one), and past 1024 of
/// those the antipodal pairs by rotating calipers, each with its neighbours on either side
/// (a regular 100,000-gon's pairs differ by far more than rounding except across the
/// hull, where the calipers stand). The distances are computed as between every pair, so
/// the value is the one over every pair (timings in BENCHMARKS.md).
pub fn diameter(p: &[[f64; 2]]) -> f64 {
    let d2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    let all_pairs = |q: &[[f64; 2]]| {
        let mut m: f64 = 0.0;
        for i in 0..q.len() {
            for j in i + 1..q.len() {
                m = m.max(d2(q[i], q[j]));
            }
        }
        m
    };
    if p.len() <= 64 {
        return all_pairs(p).sqrt();
    }
    let h: Vec<[f64; 2]> = hull_indices(p).into_iter().map(|k| p[k]).collect();
    let m = h.len();
    if m <= 1024 {
        return all_pairs(&h).sqrt();
    }
    let at = |k: usize| h[k % m];
    // Twice the area of (a, b, c): how far c lies from the line through a and b.
    let area = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut best: f64 = 0.0;
    let mut j = 1;
    for i in 0..m {
        let (a, b) = (at(i), at(i + 1));
        // The vertex farthest from edge (a, b), walked to as i turns (at most 2m steps
        // in all).
        let mut steps = 0;
        while steps < m && area(a, b, at(j + 1)) > area(a, b, at(j)) {
            j += 1;
            steps += 1;
        }
        for k in [j + m - 1, j, j + 1] {
            best = best.max(d2(a, at(k))).max(d2(b, at(k)));
        }
    }
    best.sqrt()
}

/// The vertices of the convex hull of the points `p`, as indices into `p`:
/// counter-clockwise, without points that lie on a hull edge (exact orientation tests),
/// starting from the smallest index. Of equal points only the first index can appear. For
/// a simple counter-clockwise polygon the indices increase (its hull vertices lie on its
/// boundary in the hull's order). Andrew's monotone chain, O(N log N).
pub fn hull_indices(p: &[[f64; 2]]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    // (A stable sort: of equal points, the first index comes first and is the one kept.)
    idx.sort_by(|&a, &b| {
        p[a][0]
            .total_cmp(&p[b][0])
            .then(p[a][1].total_cmp(&p[b][1]))
    });
    idx.dedup_by(|b, a| p[*a] == p[*b]);
    if idx.len() < 3 {
        idx.sort_unstable();
        return idx;
    }
    let mut h: Vec<usize> = Vec::with_capacity(idx.len() + 1);
    // The lower hull left to right, then the upper hull right to left.
    for pass in 0..2 {
        let start = h.len();
        let mut add = |q: usize| {
            while h.len() >= start + 2
                && orient_exact(p[h[h.len() - 2]], p[h[h.len() - 1]], p[q]) <= 0.0
            {
                h.pop();
            }
            h.push(q);
        };
        if pass == 0 {
            idx.iter().for_each(|&q| add(q));
        } else {
            idx.iter().rev().for_each(|&q| add(q));
        }
        // Each pass ends where the other begins.
        h.pop();
    }
    let first = (0..h.len()).min_by_key(|&k| h[k]).unwrap_or(0);
    h.rotate_left(first);
    h
}

/// Signed area and area centroid of a closed polygon (shoelace).
pub fn area_centroid(p: &[[f64; 2]]) -> (f64, [f64; 2]) {
    // Shift by the first vertex to keep the cross products well conditioned.
    let o = p[0];
    let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        let a = [p[i][0] - o[0], p[i][1] - o[1]];
        let b = p[(i + 1) % p.len()];
        let b = [b[0] - o[0], b[1] - o[1]];
        let c = a[0] * b[1] - b[0] * a[1];
        a2 += c;
        cx += (a[0] + b[0]) * c;
        cy += (a[1] + b[1]) * c;
    }
    if a2 == 0.0 {
        return (0.0, o);
    }
    (a2 / 2.0, [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)])
}

/// Checks that no two edges meet except neighbours at their shared vertex. Edge k runs
/// from vertex k to vertex k+1; `idx` maps kept vertices back to the file's indices.
///
/// A simple polygon is certified by a Shamos-Hoey sweep (`certify_simple`, O(n log n)
/// exact orientation tests plus Vec shifts, whatever the number of edges a vertical line
/// meets). Only when that finds a fault or any doubt does the exhaustive sweep run, so
/// the fault reported is always the exhaustive sweep's: the lowest-numbered faulty pair,
/// found by the exact predicates.
pub(crate) fn check_simple(p: &[[f64; 2]], idx: &[usize]) -> std::result::Result<(), PartFault> {
    check_simple_with(p, idx, true)
}

/// `check_simple`, with the fast certificate (`fast`) or the exhaustive sweep only.
fn check_simple_with(
    p: &[[f64; 2]],
    idx: &[usize],
    fast: bool,
) -> std::result::Result<(), PartFault> {
    let n = p.len();
    let edge = |k: usize| (p[k], p[(k + 1) % n]);
    let name = |k: usize| idx[k];
    // Neighbours may only share their vertex: folding back along the same line overlaps.
    for k in 0..n {
        let (a, b) = edge(k);
        let c = p[(k + 2) % n];
        if orient_exact(a, b, c) == 0.0 {
            let d1 = [b[0] - a[0], b[1] - a[1]];
            let d2 = [c[0] - b[0], c[1] - b[1]];
            if d1[0] * d2[0] + d1[1] * d2[1] < 0.0 {
                return Err(PartFault::EdgesOverlap {
                    a: name(k),
                    b: name((k + 1) % n),
                    x: b[0],
                    y: b[1],
                });
            }
        }
    }
    // A Shamos-Hoey sweep certifies a simple polygon in O(n log n) orientation tests; it
    // cannot name the lowest faulty pair, so any doubt falls back to the exhaustive sweep.
    if fast && certify_simple(p, &mut 0) {
        return Ok(());
    }
    exhaustive_simple(p, idx, &mut 0)
}

/// The exhaustive check of every pair of non-adjacent edges whose x-ranges overlap (a
/// bounding-box sweep over edges sorted by min x): O(n k) segment tests, k the edges a
/// vertical line meets, which is O(n^2) for a jagged star. It reports the lowest-numbered
/// faulty pair, independent of sweep order; `tests` counts the segment tests.
fn exhaustive_simple(
    p: &[[f64; 2]],
    idx: &[usize],
    tests: &mut usize,
) -> std::result::Result<(), PartFault> {
    let n = p.len();
    let edge = |k: usize| (p[k], p[(k + 1) % n]);
    let name = |k: usize| idx[k];
    let mut order: Vec<usize> = (0..n).collect();
    let minx = |k: usize| edge(k).0[0].min(edge(k).1[0]);
    let maxx = |k: usize| edge(k).0[0].max(edge(k).1[0]);
    order.sort_by(|&a, &b| minx(a).total_cmp(&minx(b)));
    let mut active: Vec<usize> = Vec::new();
    let mut first: Option<(usize, usize, PartFault)> = None;
    for &k in &order {
        active.retain(|&m| maxx(m) >= minx(k));
        for &m in &active {
            let (i, j) = (k.min(m), k.max(m));
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            *tests += 1;
            if let Some(f) = segment_fault(edge(i), edge(j), name(i), name(j)) {
                // Report the lowest-numbered pair, independent of sweep order.
                if first.as_ref().is_none_or(|(a, b, _)| (i, j) < (*a, *b)) {
                    first = Some((i, j, f));
                }
            }
        }
        active.push(k);
    }
    match first {
        Some((_, _, f)) => Err(f),
        None => Ok(()),
    }
}

/// Shamos-Hoey detection: true only when no two non-adjacent edges meet (neighbours
/// folding back are checked before). Vertices are swept in lexicographic (x, y) order,
/// which is a sweep line turned infinitesimally, so vertical edges and several vertices
/// on one vertical need no special case. The status holds the active edges bottom to top
/// in a sorted Vec; a vertex is placed by the exact sign of its orientation against them.
/// Up to the first bad point (lexicographically) the order is consistent, and that point
/// is found: a vertex on another edge shows as a zero sign when the vertex is placed, and
/// a crossing of two edges' interiors makes them status neighbours first, tested when they
/// became so. Anything unexpected (coincident vertices, a zero sign, a fault) returns
/// false; the caller then runs the exhaustive sweep. O(n log n) orientation tests plus the
/// Vec shifts; `tests` counts the segment tests (at most 2 per vertex).
fn certify_simple(p: &[[f64; 2]], tests: &mut usize) -> bool {
    let n = p.len();
    if n < 3 || p.iter().any(|q| !q[0].is_finite() || !q[1].is_finite()) {
        return false;
    }
    // partial_cmp: -0.0 and 0.0 are one coordinate here.
    let cmp = |a: [f64; 2], b: [f64; 2]| {
        a[0].partial_cmp(&b[0])
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a[1].partial_cmp(&b[1]).unwrap_or(std::cmp::Ordering::Equal))
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by(|&a, &b| cmp(p[a], p[b]));
    if order.windows(2).any(|w| p[w[0]] == p[w[1]]) {
        return false;
    }
    let mut rank = vec![0usize; n];
    for (r, &v) in order.iter().enumerate() {
        rank[v] = r;
    }
    // Edge k as (left, right) vertex in sweep order.
    let ends = |k: usize| {
        let (a, b) = (k, (k + 1) % n);
        if rank[a] < rank[b] {
            (a, b)
        } else {
            (b, a)
        }
    };
    let edge = |k: usize| (p[k], p[(k + 1) % n]);
    // Positive: vertex v above edge k; zero: on its line.
    let side = |k: usize, v: usize| {
        let (l, r) = ends(k);
        orient_exact(p[l], p[r], p[v])
    };
    let adjacent = |i: usize, j: usize| {
        let d = i.abs_diff(j);
        d == 1 || d == n - 1
    };
    let mut status: Vec<usize> = Vec::new();
    for &v in &order {
        let inc = [(v + n - 1) % n, v];
        let ending = inc.iter().filter(|&&k| ends(k).1 == v).count();
        let pos = status.partition_point(|&k| side(k, v) > 0.0);
        let mut end = pos;
        while end < status.len() && side(status[end], v) == 0.0 {
            // Only the edges ending at v may pass through it.
            if !inc.contains(&status[end]) || ends(status[end]).1 != v {
                return false;
            }
            end += 1;
        }
        if end - pos != ending || (end < status.len() && side(status[end], v) > 0.0) {
            return false;
        }
        status.drain(pos..end);
        let mut new = [usize::MAX; 2];
        let mut m = 0;
        for &k in &inc {
            if ends(k).0 == v {
                new[m] = k;
                m += 1;
            }
        }
        if m == 2 {
            let o = orient_exact(p[v], p[ends(new[0]).1], p[ends(new[1]).1]);
            if o == 0.0 {
                return false;
            }
            if o < 0.0 {
                new.swap(0, 1);
            }
        }
        status.splice(pos..pos, new[..m].iter().copied());
        let mut pair = |i: usize, j: usize| {
            *tests += 1;
            adjacent(i, j) || segment_fault(edge(i), edge(j), i, j).is_none()
        };
        if pos > 0 && pos < status.len() && !pair(status[pos - 1], status[pos]) {
            return false;
        }
        if m > 0 && pos + m < status.len() && !pair(status[pos + m - 1], status[pos + m]) {
            return false;
        }
    }
    true
}

fn segment_fault(
    (a, b): ([f64; 2], [f64; 2]),
    (c, d): ([f64; 2], [f64; 2]),
    ea: usize,
    eb: usize,
) -> Option<PartFault> {
    let o1 = orient_exact(a, b, c);
    let o2 = orient_exact(a, b, d);
    let o3 = orient_exact(c, d, a);
    let o4 = orient_exact(c, d, b);
    if o1 == 0.0 && o2 == 0.0 {
        return collinear_fault((a, b), (c, d), ea, eb);
    }
    let touch = |p: [f64; 2]| PartFault::EdgesTouch {
        a: ea,
        b: eb,
        x: p[0],
        y: p[1],
    };
    if o1 == 0.0 && in_segment_box(a, b, c) {
        return Some(touch(c));
    }
    if o2 == 0.0 && in_segment_box(a, b, d) {
        return Some(touch(d));
    }
    if o3 == 0.0 && in_segment_box(c, d, a) {
        return Some(touch(a));
    }
    if o4 == 0.0 && in_segment_box(c, d, b) {
        return Some(touch(b));
    }
    if (o1 > 0.0) != (o2 > 0.0) && (o3 > 0.0) != (o4 > 0.0) {
        let t = o3 / (o3 - o4);
        return Some(PartFault::EdgesCross {
            a: ea,
            b: eb,
            x: a[0] + t * (b[0] - a[0]),
            y: a[1] + t * (b[1] - a[1]),
        });
    }
    None
}

/// Two edges on one line (exactly: the orientations are exact zeros): they overlap when
/// their common part has positive length, touch when it is one point, and are apart
/// otherwise. The point named is the common part's end nearest edge `ea`'s first vertex.
fn collinear_fault(
    (a, b): ([f64; 2], [f64; 2]),
    (c, d): ([f64; 2], [f64; 2]),
    ea: usize,
    eb: usize,
) -> Option<PartFault> {
    // Along the line, the coordinate in which (a, b) extends further orders the points
    // exactly (a line that is not vertical is a graph over x, and vice versa).
    let k = if (b[0] - a[0]).abs() >= (b[1] - a[1]).abs() {
        0
    } else {
        1
    };
    let (a0, a1) = (a[k].min(b[k]), a[k].max(b[k]));
    let (c0, c1) = (c[k].min(d[k]), c[k].max(d[k]));
    let (lo, hi) = (a0.max(c0), a1.min(c1));
    if lo > hi {
        return None;
    }
    // The end of [lo, hi] nearest a, as one of the four vertices (exact coordinates).
    let end = if a[k] <= b[k] { lo } else { hi };
    let p = [a, b, c, d].into_iter().find(|q| q[k] == end).unwrap_or(a);
    Some(if lo == hi {
        PartFault::EdgesTouch {
            a: ea,
            b: eb,
            x: p[0],
            y: p[1],
        }
    } else {
        PartFault::EdgesOverlap {
            a: ea,
            b: eb,
            x: p[0],
            y: p[1],
        }
    })
}

#[cfg(test)]
mod simple_sweep_tests {
    use super::*;
    use proptest::prelude::*;

    fn same(p: &[[f64; 2]]) {
        let idx: Vec<usize> = (0..p.len()).collect();
        let fast = check_simple_with(p, &idx, true);
        let slow = check_simple_with(p, &idx, false);
        assert_eq!(format!("{fast:?}"), format!("{slow:?}"), "{p:?}");
        if slow.is_ok() {
            assert!(
                certify_simple(p, &mut 0),
                "a simple polygon fell back: {p:?}"
            );
        }
    }

    fn grid(v: Vec<(i32, i32)>, scale: f64) -> Vec<[f64; 2]> {
        v.into_iter()
            .map(|(x, y)| [x as f64 * scale, y as f64 * scale])
            .collect()
    }

    /// Grid points ordered by angle about a centre: star polygons, often simple, with
    /// ties making collinear, touching and vertical edges.
    fn star(v: Vec<(i32, i32)>, c: (f64, f64)) -> Vec<[f64; 2]> {
        let mut p = grid(v, 1.0);
        p.sort_by(|a, b| {
            let ta = (a[1] - c.1).atan2(a[0] - c.0);
            let tb = (b[1] - c.1).atan2(b[0] - c.0);
            ta.total_cmp(&tb)
        });
        p.dedup();
        p
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        #[test]
        fn random_grid_polygons_agree(v in prop::collection::vec((0i32..6, 0i32..6), 3..12)) {
            let mut p = grid(v, 1.0);
            p.dedup();
            if p.len() >= 3 {
                same(&p);
            }
        }

        #[test]
        fn random_star_polygons_agree(
            v in prop::collection::vec((-5i32..6, -5i32..6), 3..24),
            cx in -1.0f64..1.0,
            cy in -1.0f64..1.0,
        ) {
            let p = star(v, (cx, cy));
            if p.len() >= 3 {
                same(&p);
            }
        }

        #[test]
        fn random_float_polygons_agree(
            v in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 3..16),
            cx in -0.2f64..0.2,
        ) {
            let mut p: Vec<[f64; 2]> = v.into_iter().map(|(x, y)| [x, y]).collect();
            same(&p);
            let c = [cx, 0.0];
            p.sort_by(|a, b| {
                (a[1] - c[1]).atan2(a[0] - c[0]).total_cmp(&(b[1] - c[1]).atan2(b[0] - c[0]))
            });
            same(&p);
        }
    }

    #[test]
    fn degenerate_cases_agree() {
        // Vertical edges, a vertex on a vertical edge, several vertices on one vertical.
        same(&grid(vec![(0, 0), (2, 0), (2, 2), (0, 2)], 1.0));
        same(&grid(
            vec![(0, 0), (2, 0), (2, 4), (1, 2), (2, 2), (0, 4)],
            1.0,
        ));
        same(&grid(vec![(0, 0), (4, 0), (4, 4), (2, 0), (0, 4)], 1.0));
        same(&grid(
            vec![(0, 0), (1, 0), (1, 1), (1, 2), (1, 3), (0, 3)],
            1.0,
        ));
        same(&grid(
            vec![(0, 0), (2, 0), (2, 2), (0, 2), (1, 0), (1, 2)],
            1.0,
        ));
        same(&[[-0.0, 1.0], [0.0, 0.0], [1.0, 0.0]]);
    }

    #[test]
    fn jagged_star_is_certified_in_linear_tests() {
        let p = crate::model::shapes::jagged_vertices(100_000, 40.0);
        let n = p.len();
        let mut tests = 0;
        assert!(certify_simple(&p, &mut tests));
        assert!(tests < 20 * n, "{tests} segment tests for {n} vertices");
        // The exhaustive sweep needs far more on a smaller star.
        let q = crate::model::shapes::jagged_vertices(2_000, 40.0);
        let idx: Vec<usize> = (0..q.len()).collect();
        let (mut fast, mut slow) = (0, 0);
        assert!(certify_simple(&q, &mut fast));
        assert!(exhaustive_simple(&q, &idx, &mut slow).is_ok());
        assert!(slow > 10 * fast, "{slow} vs {fast}");
    }
}
