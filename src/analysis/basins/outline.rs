//! Cage outlines: the boundary of a grid cage as (x, theta) polylines, for report.json and
//! the figures.

use std::collections::HashMap;

use super::GridCage;
use crate::eval::Surface;
use crate::geometry::{closest_on_segment, dist2};

/// The cage outline: marching squares on the cage mask at `level` (corners inside the
/// cage count as inside; 8-connected insides stay connected at saddles), as (x, theta)
/// polylines. theta runs up to theta_0 + 2 pi inside the last row's squares; a curve that
/// crosses the wrap is split there, so no polyline jumps across the picture.
pub fn outline(surface: &Surface, cage: &GridCage) -> Vec<Vec<[f64; 2]>> {
    chain(&segments(surface, cage))
}

/// One segment of the outline, in one grid square: its two ends, each on a grid edge
/// (`e`: the edge's id, 2 x its first corner's cell + 1 for a vertical edge).
struct Seg {
    e: [u64; 2],
    p: [[f64; 2]; 2],
}

/// Marching squares over the cage's squares (its cells and a ring around them).
fn segments(surface: &Surface, cage: &GridCage) -> Vec<Seg> {
    let ax = surface.axes;
    let (nx, nt) = (ax.nx(), ax.ntheta());
    let data = &surface.data;
    // The cage as a bitmap over the grid.
    let mut inside = vec![0u64; (nx * nt).div_ceil(64)];
    for &c in &cage.cells {
        inside[c as usize / 64] |= 1 << (c % 64);
    }
    let is_in = |i: usize, j: usize| {
        let c = j * nx + i;
        inside[c / 64] >> (c % 64) & 1 != 0
    };
    let level = cage.level as f64;
    // Point on the grid edge from corner a (inside) to corner b (outside).
    let cross = |ia: usize, ja: f64, ib: usize, jb: f64, va: f32, vb: f32, b_border: bool| {
        let t = if vb.is_finite() && !b_border && (vb as f64) > (va as f64) {
            ((level - va as f64) / (vb as f64 - va as f64)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let xa = ax.x(ia);
        let xb = ax.x(ib);
        let ta = ax.theta_0() + ja * ax.dtheta();
        let tb = ax.theta_0() + jb * ax.dtheta();
        [xa + t * (xb - xa), ta + t * (tb - ta)]
    };
    let mut segs: Vec<Seg> = Vec::new();
    let i_lo = cage.i_range.0.saturating_sub(1);
    let i_hi = cage.i_range.1.min(nx - 2);
    let rows: Vec<usize> = if cage.j_len >= nt {
        (0..nt).collect()
    } else {
        (0..=cage.j_len)
            .map(|k| (cage.j_start + nt - 1 + k) % nt)
            .collect()
    };
    for &j in &rows {
        if nt == 1 {
            break;
        }
        let j1 = (j + 1) % nt;
        for i in i_lo..=i_hi {
            let b = [is_in(i, j), is_in(i + 1, j), is_in(i + 1, j1), is_in(i, j1)];
            let case = b[0] as u8 | (b[1] as u8) << 1 | (b[2] as u8) << 2 | (b[3] as u8) << 3;
            if case == 0 || case == 15 {
                continue;
            }
            // Corners: (i, j, row coordinate) with the upper row unwrapped.
            let cs = [
                (i, j, j as f64),
                (i + 1, j, j as f64),
                (i + 1, j1, j as f64 + 1.0),
                (i, j1, j as f64 + 1.0),
            ];
            // Edges: 0 bottom (c0-c1), 1 right (c1-c2), 2 top (c3-c2), 3 left (c0-c3).
            let ends = [(0usize, 1usize), (1, 2), (3, 2), (0, 3)];
            let eid = [
                2 * (j * nx + i) as u64,
                2 * (j * nx + i + 1) as u64 + 1,
                2 * (j1 * nx + i) as u64,
                2 * (j * nx + i) as u64 + 1,
            ];
            let point = |e: usize| {
                let (a, bb) = ends[e];
                let (ia, ib) = if b[a] { (a, bb) } else { (bb, a) };
                let (ci, cj, cr) = cs[ia];
                let (di, dj, dr) = cs[ib];
                cross(
                    ci,
                    cr,
                    di,
                    dr,
                    data[cj * nx + ci],
                    data[dj * nx + di],
                    di == 0 || di == nx - 1,
                )
            };
            let pairs: &[(usize, usize)] = match case {
                5 => &[(0, 1), (2, 3)],  // c0, c2 inside: cut off c1 and c3
                10 => &[(3, 0), (1, 2)], // c1, c3 inside: cut off c0 and c2
                _ => {
                    let crossing: Vec<usize> =
                        (0..4).filter(|&e| b[ends[e].0] != b[ends[e].1]).collect();
                    segs.push(Seg {
                        e: [eid[crossing[0]], eid[crossing[1]]],
                        p: [point(crossing[0]), point(crossing[1])],
                    });
                    continue;
                }
            };
            for &(e0, e1) in pairs {
                segs.push(Seg {
                    e: [eid[e0], eid[e1]],
                    p: [point(e0), point(e1)],
                });
            }
        }
    }
    segs
}

/// The segments chained through their shared grid edges into polylines, split at the
/// theta wrap.
fn chain(segs: &[Seg]) -> Vec<Vec<[f64; 2]>> {
    let mut at: HashMap<u64, Vec<(usize, usize)>> = HashMap::new();
    for (k, s) in segs.iter().enumerate() {
        at.entry(s.e[0]).or_default().push((k, 0));
        at.entry(s.e[1]).or_default().push((k, 1));
    }
    let mut used = vec![false; segs.len()];
    let mut lines = Vec::new();
    let free = |k: usize, end: usize| at[&segs[k].e[end]].len() < 2;
    // Chains with a free end first (none in a proper cage, but be safe), then loops.
    let mut start_order: Vec<usize> = (0..segs.len()).collect();
    start_order.sort_by_key(|&k| !(free(k, 0) || free(k, 1)));
    for &s0 in &start_order {
        if used[s0] {
            continue;
        }
        let open_chain = free(s0, 0) || free(s0, 1);
        let mut entry_end = if free(s0, 1) && !free(s0, 0) { 1 } else { 0 };
        let mut k = s0;
        let mut steps: Vec<([f64; 2], [f64; 2])> = Vec::new();
        loop {
            used[k] = true;
            let exit_end = 1 - entry_end;
            steps.push((segs[k].p[entry_end], segs[k].p[exit_end]));
            let e = segs[k].e[exit_end];
            match at[&e].iter().find(|&&(kk, _)| !used[kk]).copied() {
                Some((kk, ee)) => {
                    k = kk;
                    entry_end = ee;
                }
                None => break,
            }
        }
        split_at_wrap(&steps, open_chain, &mut lines);
    }
    lines
}

/// Appends the polylines of one chain of `steps` (open or a loop) to `lines`, split where
/// consecutive steps do not meet (the theta wrap).
fn split_at_wrap(steps: &[([f64; 2], [f64; 2])], open_chain: bool, lines: &mut Vec<Vec<[f64; 2]>>) {
    let jump =
        |a: [f64; 2], b: [f64; 2]| (a[1] - b[1]).abs() > 1e-12 || (a[0] - b[0]).abs() > 1e-12;
    let n = steps.len();
    let breaks: Vec<usize> = (1..n)
        .filter(|&q| jump(steps[q - 1].1, steps[q].0))
        .collect();
    let loop_jump = !open_chain && jump(steps[n - 1].1, steps[0].0);
    // Rotate a loop that crosses the wrap so it starts at a break.
    let rot = if open_chain || loop_jump || breaks.is_empty() {
        0
    } else {
        breaks[0]
    };
    let seq: Vec<([f64; 2], [f64; 2])> = (0..n).map(|q| steps[(q + rot) % n]).collect();
    let mut line = vec![seq[0].0];
    for q in 0..n {
        if q > 0 && jump(seq[q - 1].1, seq[q].0) {
            lines.push(std::mem::take(&mut line));
            line.push(seq[q].0);
        }
        line.push(seq[q].1);
    }
    lines.push(line);
}

/// Simplifies each polyline of an outline to within half a grid cell (Douglas-Peucker,
/// distances measured in cells: x / dx and theta / dtheta), keeping its end points. The
/// marching-squares outline has a point on every grid edge it crosses; the simplified one
/// stays within half a cell of it, the resolution the grid resolves the cage at, with a
/// point only where the boundary turns (a staircase along a straight stretch of the
/// boundary becomes one segment).
pub fn simplified(lines: Vec<Vec<[f64; 2]>>, dx: f64, dtheta: f64) -> Vec<Vec<[f64; 2]>> {
    let (sx, st) = (1.0 / dx, 1.0 / dtheta);
    lines
        .into_iter()
        .map(|l| {
            let cells: Vec<[f64; 2]> = l.iter().map(|p| [p[0] * sx, p[1] * st]).collect();
            douglas_peucker(&cells, 0.5)
                .into_iter()
                .map(|k| l[k])
                .collect()
        })
        .collect()
}

/// The indices Douglas-Peucker keeps of `p` within `tol` (iterative; the ends always). A
/// closed polyline (first point equal to the last) is split at the point farthest from
/// its start first, so that both halves have distinct ends.
fn douglas_peucker(p: &[[f64; 2]], tol: f64) -> Vec<usize> {
    let n = p.len();
    if n <= 2 {
        return (0..n).collect();
    }
    // The distance to a segment as the square root of dist2 (not `geometry::seg_dist`'s
    // hypot): the outlines' bits follow this rounding.
    let seg_dist =
        |q: [f64; 2], a: [f64; 2], b: [f64; 2]| dist2(q, closest_on_segment(q, a, b)).sqrt();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    if dist2(p[0], p[n - 1]) == 0.0 {
        let far = (1..n - 1)
            .max_by(|&a, &b| dist2(p[0], p[a]).total_cmp(&dist2(p[0], p[b])))
            .unwrap_or(0);
        keep[far] = true;
        stack = vec![(0, far), (far, n - 1)];
    }
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (k, d) = (a + 1..b)
            .map(|k| (k, seg_dist(p[k], p[a], p[b])))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or((a, 0.0));
        if d > tol {
            keep[k] = true;
            stack.push((a, k));
            stack.push((k, b));
        }
    }
    (0..n).filter(|&k| keep[k]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zig_zag_becomes_its_diagonal_within_half_a_cell() {
        // A zig-zag along the diagonal, 0.3 cells either side of it, in cells of 0.1 x
        // 0.01 (marching squares' points wander so about a straight boundary).
        let l: Vec<[f64; 2]> = (0..40)
            .map(|k| {
                let off = if k % 2 == 0 { 0.3 } else { -0.3 };
                [0.1 * (k as f64 + off), 0.01 * k as f64]
            })
            .collect();
        let s = simplified(vec![l.clone()], 0.1, 0.01);
        assert!(s[0].len() <= 4, "{:?}", s[0]);
        assert_eq!((s[0][0], s[0][s[0].len() - 1]), (l[0], l[l.len() - 1]));
        // Every point of the zig-zag within half a cell of the simplified line.
        let cell = |p: [f64; 2]| [p[0] / 0.1, p[1] / 0.01];
        for q in &l {
            let d = s[0]
                .windows(2)
                .map(|w| {
                    let (a, b, q) = (cell(w[0]), cell(w[1]), cell(*q));
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let t = (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / (dx * dx + dy * dy))
                        .clamp(0.0, 1.0);
                    (q[0] - a[0] - t * dx).hypot(q[1] - a[1] - t * dy)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(d <= 0.5 + 1e-9, "{q:?} is {d} cells off");
        }
        // A unit staircase is not straight to half a cell: its corners stay.
        let stairs: Vec<[f64; 2]> = (0..8)
            .flat_map(|k| {
                [
                    [0.1 * k as f64, 0.01 * k as f64],
                    [0.1 * (k + 1) as f64, 0.01 * k as f64],
                ]
            })
            .collect();
        let kept = simplified(vec![stairs.clone()], 0.1, 0.01)[0].len();
        assert!(kept > 2 && kept < stairs.len(), "{kept}");
        // A square loop keeps its four corners.
        let sq: Vec<[f64; 2]> = vec![
            [0.0, 0.0],
            [0.5, 0.0],
            [1.0, 0.0],
            [1.0, 0.1],
            [1.0, 0.2],
            [0.5, 0.2],
            [0.0, 0.2],
            [0.0, 0.1],
            [0.0, 0.0],
        ];
        let s = simplified(vec![sq], 0.1, 0.01);
        assert_eq!(
            s[0],
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 0.2], [0.0, 0.2], [0.0, 0.0]]
        );
    }
}
