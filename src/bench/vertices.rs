//! The benchmark's vertex-count axis: the CPU evaluator on parts of 39 to 100,000
//! vertices (the bundled convex39, then regular and jagged n-gons of `model::shapes`,
//! radius 40 mm, with convex39's gripper) beside two yardsticks measured in the same run:
//! the store floor of the grid ([`super::store_floor_of`]: one thread filling a fresh f32
//! array of that size) and a plain edge-scatter kernel ([`edge_scatter`]), the peer of
//! issue 36 (per theta row, each edge writes the run of cells whose finger line crosses
//! it; rows on the rayon pool, two threads on the development VM).

use rayon::prelude::*;
use serde::Serialize;

use super::{best_of, store_floor_of};
use crate::error::Result;
use crate::eval::cpu;
use crate::model::{shapes, GridAxes, Gripper, Part};
use crate::Origin;

/// What to run: every part at every grid.
#[derive(Debug, Clone)]
pub struct VertexOptions {
    /// Vertex counts of the regular and jagged n-gons (convex39 always runs first).
    pub counts: Vec<usize>,
    /// Grids, (nx, ntheta).
    pub grids: Vec<(usize, usize)>,
    /// Runs per timing; the least is kept (one for a peer run projected over a second).
    pub reps: usize,
    /// The peer is skipped where a row of it projects the grid over this many seconds (on
    /// two threads): on a jagged outline its runs span whole teeth.
    pub peer_budget_s: f64,
}

/// One (part, grid) measurement: the best wall times of the evaluator (`cpu::evaluate`,
/// a new surface each time), of the edge-scatter peer (a new array each time) and of the
/// store floor, and how far the two surfaces agree.
#[derive(Debug, Clone, Serialize)]
pub struct VertexResult {
    pub part: String,
    pub vertices: usize,
    pub nx: usize,
    pub ntheta: usize,
    pub eval_s: f64,
    /// None where the peer was skipped ([`VertexOptions::peer_budget_s`]).
    pub scatter_s: Option<f64>,
    pub floor_s: f64,
    /// The largest |G_eval - G_scatter| over cells finite in both, over the part's
    /// diameter (0 where the peer was skipped).
    pub max_diff: f64,
    /// Cells finite in one surface and escape in the other.
    pub escape_mismatches: usize,
}

impl VertexResult {
    fn cells(&self) -> f64 {
        (self.nx * self.ntheta) as f64
    }

    /// The evaluator's wall time per cell, in ns.
    pub fn eval_ns_per_cell(&self) -> f64 {
        self.eval_s * 1e9 / self.cells()
    }

    /// The peer's wall time per cell, in ns.
    pub fn scatter_ns_per_cell(&self) -> Option<f64> {
        self.scatter_s.map(|t| t * 1e9 / self.cells())
    }
}

/// The parts of the axis: convex39 with its gripper, then for each count the regular and
/// the jagged n-gon (n rounded down to even) with convex39's gripper.
fn parts(counts: &[usize]) -> Result<Vec<(Part, Gripper)>> {
    let (c39, g) = crate::pipeline::bundled_part("convex39", Origin::Centroid)?;
    let mut out = vec![(c39, g.clone())];
    for &n in counts {
        out.push((shapes::regular(n.max(3), 40.0), g.clone()));
        out.push((shapes::jagged(n.max(4) & !1, 40.0), g.clone()));
    }
    Ok(out)
}

/// Runs the axis: per grid its store floor, then every part.
pub fn run_vertices(opts: &VertexOptions) -> Result<Vec<VertexResult>> {
    let parts = parts(&opts.counts)?;
    let mut out = Vec::new();
    for &(nx, nt) in &opts.grids {
        let floor = store_floor_of(nx, nt, opts.reps.max(3));
        for (part, gripper) in &parts {
            let (lo, hi) = crate::pipeline::default_x_range(part, gripper);
            let axes = GridAxes::new(lo, hi, nx, nt)?;
            let eval_s = best_of(opts.reps, || {
                std::hint::black_box(cpu::evaluate(part, gripper, &axes));
            });
            let a = cpu::evaluate(part, gripper, &axes);
            // The peer's cost grows with the crossings of a finger line and the part (its
            // runs are whole edges' spans): a row of it, timed, says whether the grid is
            // worth its time.
            let probe = GridAxes::new(lo, hi, nx, 1)?;
            let t = std::time::Instant::now();
            edge_scatter(part, gripper, &probe);
            let projected = t.elapsed().as_secs_f64() * nt as f64 / 2.0;
            let mut peer = None;
            let scatter_s = (projected <= opts.peer_budget_s).then(|| {
                best_of(if projected > 1.0 { 1 } else { opts.reps }, || {
                    peer = Some(edge_scatter(part, gripper, &axes));
                })
            });
            let d = part.diameter();
            let (mut max_diff, mut escape_mismatches) = (0f64, 0);
            for (&x, &y) in a.data.iter().zip(peer.iter().flatten()) {
                match (x.is_finite(), y.is_finite()) {
                    (true, true) => max_diff = max_diff.max((x as f64 - y as f64).abs() / d),
                    (false, false) => {}
                    _ => escape_mismatches += 1,
                }
            }
            out.push(VertexResult {
                part: part.name().to_string(),
                vertices: part.vertices().len(),
                nx,
                ntheta: nt,
                eval_s,
                scatter_s,
                floor_s: floor.secs,
                max_diff,
                escape_mismatches,
            });
        }
    }
    Ok(out)
}

/// The human table: per (part, grid) the store floor, the evaluator and the peer (ms and
/// ns per cell), the evaluator against the floor and the peer, its cost per cell against
/// convex39's on the same grid, and the agreement of the two surfaces.
pub fn vertex_table(results: &[VertexResult]) -> String {
    let mut s = String::from(
        "| part | grid | store floor ms | formcage ms | ns/cell | / floor | / convex39 per cell | edge-scatter ms | ns/cell | scatter / formcage | max diff / D | escape mismatches |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in results {
        let base = results
            .iter()
            .find(|b| b.vertices == 39 && b.nx == r.nx && b.ntheta == r.ntheta);
        let peer =
            |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
        s.push_str(&format!(
            "| {} | {}x{} | {:.2} | {:.1} | {:.2} | {:.1} | {} | {} | {} | {} | {} | {} |\n",
            r.part,
            r.nx,
            r.ntheta,
            r.floor_s * 1e3,
            r.eval_s * 1e3,
            r.eval_ns_per_cell(),
            r.eval_s / r.floor_s,
            base.map_or("-".into(), |b| format!("{:.1}", r.eval_s / b.eval_s)),
            peer(r.scatter_s.map(|t| t * 1e3), 1),
            peer(r.scatter_ns_per_cell(), 2),
            peer(r.scatter_s.map(|t| t / r.eval_s), 2),
            peer(r.scatter_s.map(|_| r.max_diff), 8).replace("0.00000000", "0"),
            if r.scatter_s.is_some() {
                r.escape_mismatches.to_string()
            } else {
                "-".into()
            }
        ));
    }
    s
}

/// The edge-scatter peer: G on `axes` for point fingers (the finger radius is not used),
/// in f64 per cell, written as f32. Per theta row the part is turned; each edge that is not
/// vertical writes, for each finger, the cells whose finger line meets it: the upper
/// plate's fingers keep the highest point met, the lower plate's the lowest; then G is the
/// plates' distance, escape where a plate meets nothing or G exceeds the stroke's maximum,
/// at least the stroke's minimum. O(N + cells) per row, whatever the part's shape; the
/// ends of an edge's run are rounded, so a cell whose line passes through a vertex may see
/// either edge (the same height).
pub fn edge_scatter(part: &Part, gripper: &Gripper, axes: &GridAxes) -> Vec<f32> {
    let (nx, nt) = (axes.nx(), axes.ntheta());
    let (x_min, dx) = (axes.x_min(), axes.dx());
    let inv_dx = 1.0 / dx;
    let fingers = gripper.fingers();
    let (d_min, d_max) = (gripper.stroke().min(), gripper.stroke().max());
    let v = part.vertices();
    let mut out = crate::memory::zeroed_f32(nx * nt);
    out.par_chunks_mut(nx).enumerate().for_each_init(
        || (Vec::<[f64; 2]>::new(), vec![0f64; 4 * nx]),
        |(turned, h), (j, row)| {
            let (s, c) = axes.theta(j).sin_cos();
            turned.clear();
            turned.extend(v.iter().map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]]));
            let (up, down) = h.split_at_mut(2 * nx);
            up.fill(f64::NEG_INFINITY);
            down.fill(f64::INFINITY);
            let n = turned.len();
            for e in 0..n {
                let (p, q) = (turned[e], turned[if e + 1 == n { 0 } else { e + 1 }]);
                let (a, b) = if p[0] < q[0] { (p, q) } else { (q, p) };
                if !(b[0] > a[0]) {
                    continue;
                }
                let slope = (b[1] - a[1]) / (b[0] - a[0]);
                for (k, &f) in fingers.iter().enumerate() {
                    // u_i = f - x_i in [a.x, b.x]: i from ceil((f - b.x - x_min) / dx) to
                    // floor((f - a.x - x_min) / dx) (truncations: `ceil` and `floor` are
                    // library calls on baseline x86-64).
                    let lo = (f - b[0] - x_min) * inv_dx;
                    let hi = (f - a[0] - x_min) * inv_dx;
                    let i0 = (lo as i64 + i64::from((lo as i64 as f64) < lo)).max(0);
                    let i1 = (hi as i64 - i64::from((hi as i64 as f64) > hi)).min(nx as i64 - 1);
                    if i1 < i0 {
                        continue;
                    }
                    let (i0, i1) = (i0 as usize, i1 as usize);
                    let cells = if k < 2 {
                        &mut up[(k * nx)..(k + 1) * nx]
                    } else {
                        &mut down[((k - 2) * nx)..(k - 1) * nx]
                    };
                    for (i, cell) in cells.iter_mut().enumerate().take(i1 + 1).skip(i0) {
                        let u = f - (x_min + i as f64 * dx);
                        let y = a[1] + (u - a[0]) * slope;
                        *cell = if k < 2 { cell.max(y) } else { cell.min(y) };
                    }
                }
            }
            for (i, o) in row.iter_mut().enumerate() {
                let upper = up[i].max(up[nx + i]);
                let lower = down[i].min(down[nx + i]);
                let g = upper - lower;
                *o = if upper == f64::NEG_INFINITY || lower == f64::INFINITY || g > d_max {
                    f32::INFINITY
                } else {
                    g.max(d_min) as f32
                };
            }
        },
    );
    out
}
