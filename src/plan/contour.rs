//! The part's outline with sub-pixel accuracy: marching squares on the segmentation's
//! signed field (luma minus threshold) between pixel centres, with linear interpolation
//! on each crossed edge, then Douglas-Peucker simplification.
//!
//! Pixel (u, v) has its centre at (u + 0.5, v + 0.5). Saddle cells join the two corners
//! inside the part (the part is 8-connected), so the zero set of the field, whose holes
//! are filled and whose other components are negative, is one closed loop.

use super::segment::Segmented;
use crate::error::{Error, Result};
use crate::geometry::seg_dist;

/// The contour of the segmented part, in pixel coordinates (u right, v down), not
/// simplified, no vertex repeated.
pub fn trace(seg: &Segmented, width: usize) -> Result<Vec<[f64; 2]>> {
    let (u0, v0, u1, v1) = seg.bbox;
    // Nodes of the box: pixels u0-1 ..= u1+1, v0-1 ..= v1+1 (inside the image: the part
    // does not touch its border).
    let (ou, ov) = (u0 - 1, v0 - 1);
    let (bw, bh) = (u1 - u0 + 3, v1 - v0 + 3);
    let val = |a: usize, b: usize| seg.field[(ov + b) * width + ou + a];
    let node_pos = |a: usize, b: usize| [(ou + a) as f64 + 0.5, (ov + b) as f64 + 0.5];
    // Edge ids: 2 (b bw + a) for the edge from node (a, b) to (a + 1, b), + 1 for the
    // edge from (a, b) to (a, b + 1).
    let h_edge = |a: usize, b: usize| 2 * (b * bw + a);
    let v_edge = |a: usize, b: usize| 2 * (b * bw + a) + 1;
    let mut next = vec![u32::MAX; 2 * bw * bh];
    for b in 0..bh - 1 {
        for a in 0..bw - 1 {
            let s = [val(a, b), val(a + 1, b), val(a + 1, b + 1), val(a, b + 1)];
            let inside = s.map(|x| x > 0.0);
            let case = inside
                .iter()
                .enumerate()
                .fold(0u8, |m, (k, &i)| m | (u8::from(i) << k));
            if case == 0 || case == 15 {
                continue;
            }
            // Cell edge k joins corner k to corner k + 1 (cyclically).
            let edges = [
                h_edge(a, b),
                v_edge(a + 1, b),
                h_edge(a, b + 1),
                v_edge(a, b),
            ];
            let is_entry = |k: usize| !inside[k] && inside[(k + 1) % 4];
            let is_exit = |k: usize| inside[k] && !inside[(k + 1) % 4];
            if case == 0b0101 || case == 0b1010 {
                // A saddle: each outside corner is cut off alone.
                for e in (0..4).filter(|&k| is_entry(k)) {
                    next[edges[e]] = edges[(e + 3) % 4] as u32;
                }
            } else {
                let entry = (0..4).find(|&k| is_entry(k)).unwrap_or(0);
                let exit = (0..4).find(|&k| is_exit(k)).unwrap_or(0);
                next[edges[entry]] = edges[exit] as u32;
            }
        }
    }
    let point = |e: usize| {
        let (k, vertical) = (e / 2, e % 2 == 1);
        let (a, b) = (k % bw, k / bw);
        let (a2, b2) = if vertical { (a, b + 1) } else { (a + 1, b) };
        let (sa, sb) = (val(a, b) as f64, val(a2, b2) as f64);
        let t = sa / (sa - sb);
        let (p, q) = (node_pos(a, b), node_pos(a2, b2));
        [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
    };
    let mut best: Vec<[f64; 2]> = Vec::new();
    let mut best_area = 0.0;
    let mut seen = vec![false; next.len()];
    for start in 0..next.len() {
        if next[start] == u32::MAX || seen[start] {
            continue;
        }
        let mut ring = Vec::new();
        let mut e = start;
        while !seen[e] {
            seen[e] = true;
            ring.push(point(e));
            e = next[e] as usize;
            if e == u32::MAX as usize {
                return Err(Error::Invalid("the part's contour does not close".into()));
            }
        }
        let a = signed_area(&ring).abs();
        if a > best_area {
            best_area = a;
            best = ring;
        }
    }
    best.dedup_by(|p, q| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-9);
    if best.len() > 1
        && (best[0][0] - best[best.len() - 1][0]).hypot(best[0][1] - best[best.len() - 1][1]) < 1e-9
    {
        best.pop();
    }
    if best.len() < 3 {
        return Err(Error::Invalid(
            "the part's contour has fewer than 3 points".into(),
        ));
    }
    Ok(best)
}

/// The signed area of a ring by the shoelace formula (positive when
/// counter-clockwise in a y-up frame).
pub fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|k| {
            let (a, b) = (p[k], p[(k + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

/// Douglas-Peucker simplification of a closed ring: every dropped point lies within
/// `eps` of the kept ring. The ring is split at its first point and the point farthest
/// from it; each chain keeps its farthest point from its chord while that exceeds `eps`.
///
/// Written here rather than taken from `geo`: the algorithm is 30 lines, and geo would
/// bring its geometry types, rstar and its boolean-op crates into a build on 2 cores.
pub fn simplify(ring: &[[f64; 2]], eps: f64) -> Vec<[f64; 2]> {
    let n = ring.len();
    if n <= 3 {
        return ring.to_vec();
    }
    let d0 = |k: usize| (ring[k][0] - ring[0][0]).hypot(ring[k][1] - ring[0][1]);
    let far = (1..n)
        .max_by(|&a, &b| d0(a).total_cmp(&d0(b)))
        .unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    // Chains as (first, last) indices into the ring extended by its first point.
    let at = |k: usize| ring[k % n];
    let mut stack = vec![(0usize, far), (far, n)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (at(a), at(b));
        let (mut worst, mut dmax) = (a, -1.0);
        for k in a + 1..b {
            let d = seg_dist(at(k), pa, pb);
            if d > dmax {
                dmax = d;
                worst = k;
            }
        }
        if dmax > eps {
            keep[worst % n] = true;
            stack.push((a, worst));
            stack.push((worst, b));
        }
    }
    ring.iter()
        .zip(&keep)
        .filter(|p| *p.1)
        .map(|p| *p.0)
        .collect()
}
