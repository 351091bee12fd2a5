//! The fast CPU evaluator: rows in parallel (rayon); per row, the host stage of
//! profile.rs builds each finger's slabs, and the cells are swept through them in one
//! pass. The CPU twin of shaders/eval.wgsl: `prim_value`, `finger_height` and `combine`
//! are the same steps under the same names, in f32 with the same anchored formulas.

use rayon::prelude::*;

use crate::model::{GridAxes, Gripper, Part};

use super::params::{
    EvalParams, Prim, Slab, FLAG_HAS_D_MAX, PRIM_ARC_DOWN, PRIM_ARC_UP, PRIM_LINE,
};
use super::profile::{Frame, RowProfiles, RowScratch};
use super::Surface;

/// The parameters of a dispatch over rows [row0, row0 + rows) of `axes`, in the part's own
/// units: right for profiles whose `RowProfiles::unit` is 1 (every part of size 2^-30 ..
/// 2^30); [`params_in`] takes any unit.
pub fn params_for(gripper: &Gripper, axes: &GridAxes, row0: usize, rows: usize) -> EvalParams {
    params_in(gripper, axes, row0, rows, 1.0)
}

/// The parameters in `unit` (a power of two: `RowProfiles::unit`), divided in f64 before
/// they become f32, so they stay normal f32 numbers for any part formcage accepts.
pub fn params_in(
    gripper: &Gripper,
    axes: &GridAxes,
    row0: usize,
    rows: usize,
    unit: f64,
) -> EvalParams {
    let has_max = gripper.stroke().max().is_finite();
    EvalParams {
        nx: axes.nx() as u32,
        rows: rows as u32,
        row0: row0 as u32,
        flags: if has_max { FLAG_HAS_D_MAX } else { 0 },
        dx: (axes.dx() / unit) as f32,
        d_min: (gripper.stroke().min() / unit) as f32,
        d_max: if has_max {
            (gripper.stroke().max() / unit) as f32
        } else {
            f32::MAX
        },
        _pad: 0,
    }
}

/// G computed in `unit` back in the part's units: a multiplication by a power of two,
/// exact for every value f32 holds (escape stays +inf).
pub fn to_part_units(cells: &mut [f32], unit: f64) {
    if unit != 1.0 {
        let u = unit as f32;
        for c in cells {
            *c *= u;
        }
    }
}

/// Value of one primitive at cell i of a slab.
#[inline(always)]
pub fn prim_value(p: &Prim, slab: &Slab, i: u32, dx: f32) -> f32 {
    let s = (i - slab.start) as f32;
    match p.kind {
        PRIM_LINE => p.a + p.b * s,
        PRIM_ARC_UP | PRIM_ARC_DOWN => {
            let t = (slab.end - 1 - i) as f32;
            let h = ((p.b + s * dx) * (p.c + t * dx)).max(0.0).sqrt();
            if p.kind == PRIM_ARC_UP {
                p.a + h
            } else {
                p.a - h
            }
        }
        _ => f32::NAN,
    }
}

/// Height seen by finger k (0, 1: upper plate, max of its primitives; 2, 3: lower plate,
/// min) at cell i of `slab`; -inf / +inf where the finger misses.
#[inline(always)]
pub fn finger_height(k: usize, slab: &Slab, prims: &[Prim], i: u32, dx: f32) -> f32 {
    let ps = &prims[slab.prim_start as usize..(slab.prim_start + slab.prim_count) as usize];
    if k < 2 {
        ps.iter()
            .fold(f32::NEG_INFINITY, |m, p| m.max(prim_value(p, slab, i, dx)))
    } else {
        ps.iter()
            .fold(f32::INFINITY, |m, p| m.min(prim_value(p, slab, i, dx)))
    }
}

/// G from the four heights (docs/model.md section 2).
#[inline(always)]
pub fn combine(t1: f32, t2: f32, b3: f32, b4: f32, params: &EvalParams) -> f32 {
    let upper = t1.max(t2);
    let lower = b3.min(b4);
    let g = upper - lower;
    let escape = upper == f32::NEG_INFINITY
        || lower == f32::INFINITY
        || (params.flags & FLAG_HAS_D_MAX != 0 && g > params.d_max);
    if escape {
        f32::INFINITY
    } else {
        g.max(params.d_min)
    }
}

/// Cells per step of the vectorised sweep: two SSE registers of f32 on baseline x86-64,
/// one AVX register where the CPU has AVX2.
const LANES: usize = 16;

/// The point-finger sweep: G at every cell of `seg`, where finger k's height at cell n of
/// the run is `a[k] + b[k] (s0[k] + n)` (one line per finger; an empty slab has a = -inf or
/// +inf and b = 0). The same arithmetic as `prim_value` and `combine`, cell for cell and bit
/// for bit (s0[k] + n is an exact integer, as `(i - start) as f32` is), written lane-wise so
/// that the compiler evaluates [`LANES`] cells per instruction; AVX2 is used where the CPU
/// has it (chosen at run time: the binary targets baseline x86-64).
fn sweep_lines(a: &[f32; 4], b: &[f32; 4], s0: &[f32; 4], params: &EvalParams, seg: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { sweep_lines_avx2(a, b, s0, params, seg) };
            return;
        }
    }
    sweep_lines_lanes(a, b, s0, params, seg);
}

/// [`sweep_lines_lanes`] compiled for AVX2 (no FMA: a fused multiply-add would round
/// differently from the scalar twin).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sweep_lines_avx2(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    params: &EvalParams,
    seg: &mut [f32],
) {
    sweep_lines_lanes(a, b, s0, params, seg);
}

#[inline(always)]
fn sweep_lines_lanes(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    params: &EvalParams,
    seg: &mut [f32],
) {
    // `combine`'s escape test with the flag folded in: g > +inf never holds.
    let d_max = if params.flags & FLAG_HAS_D_MAX != 0 {
        params.d_max
    } else {
        f32::INFINITY
    };
    let d_min = params.d_min;
    let lane: [f32; LANES] = std::array::from_fn(|l| l as f32);
    let ([a0, a1, a2, a3], [b0, b1, b2, b3], [s00, s01, s02, s03]) = (*a, *b, *s0);
    // One cell per lane, all four fingers in registers (no array of heights in memory).
    let step = |base: f32, chunk: &mut [f32; LANES]| {
        for l in 0..LANES {
            let n = base + lane[l];
            let upper = (a0 + b0 * (s00 + n)).max(a1 + b1 * (s01 + n));
            let lower = (a2 + b2 * (s02 + n)).min(a3 + b3 * (s03 + n));
            let g = upper - lower;
            let escape = (upper == f32::NEG_INFINITY) | (lower == f32::INFINITY) | (g > d_max);
            chunk[l] = if escape { f32::INFINITY } else { g.max(d_min) };
        }
    };
    let mut chunks = seg.chunks_exact_mut(LANES);
    let mut base = 0f32;
    for chunk in &mut chunks {
        step(base, chunk.try_into().unwrap());
        base += LANES as f32;
    }
    // The last few cells through one more full step (runs are often short: a whole
    // scalar tail would cost as much as the vector part).
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let mut tail = [0f32; LANES];
        step(base, &mut tail);
        let k = rest.len();
        rest.copy_from_slice(&tail[..k]);
    }
}

/// Band row r of `rp` cell by cell through `finger_height` and `combine` alone: the plain
/// twin of the shader, which [`eval_row`] must equal bit for bit (tests/it/eval_cpu.rs).
pub fn eval_row_scalar(rp: &RowProfiles, r: usize, params: &EvalParams, out: &mut [f32]) {
    let fingers: [&[Slab]; 4] = std::array::from_fn(|k| rp.finger(r, k));
    let mut at = [0usize; 4];
    for (i, o) in out.iter_mut().enumerate().take(params.nx as usize) {
        let i = i as u32;
        let h: [f32; 4] = std::array::from_fn(|k| {
            while fingers[k][at[k]].end <= i {
                at[k] += 1;
            }
            finger_height(k, &fingers[k][at[k]], &rp.prims, i, params.dx)
        });
        *o = combine(h[0], h[1], h[2], h[3], params);
    }
}

/// Evaluates band row r of `rp` into `out` (one row of nx cells), in `rp`'s unit: `params`
/// must be in it too (`params_in`), and [`to_part_units`] turns the row into G.
pub fn eval_row(rp: &RowProfiles, r: usize, params: &EvalParams, out: &mut [f32]) {
    let nx = params.nx;
    let dx = params.dx;
    let fingers: [&[Slab]; 4] = std::array::from_fn(|k| rp.finger(r, k));
    let mut at = [0usize; 4];
    let mut i = 0u32;
    while i < nx {
        let slab: [&Slab; 4] = std::array::from_fn(|k| &fingers[k][at[k]]);
        let end = slab.iter().map(|s| s.end).min().unwrap();
        let simple = slab.iter().all(|s| {
            s.prim_count == 0
                || (s.prim_count == 1 && rp.prims[s.prim_start as usize].kind == PRIM_LINE)
        });
        if simple {
            // The common case (point fingers): every finger on at most one line.
            let mut a = [0f32; 4];
            let mut b = [0f32; 4];
            let mut s0 = [0f32; 4];
            for k in 0..4 {
                let s = slab[k];
                if s.prim_count == 0 {
                    a[k] = if k < 2 {
                        f32::NEG_INFINITY
                    } else {
                        f32::INFINITY
                    };
                    b[k] = 0.0;
                } else {
                    let p = &rp.prims[s.prim_start as usize];
                    a[k] = p.a;
                    b[k] = p.b;
                }
                s0[k] = (i - s.start) as f32;
            }
            sweep_lines(&a, &b, &s0, params, &mut out[i as usize..end as usize]);
        } else {
            for c in i..end {
                let h: [f32; 4] =
                    std::array::from_fn(|k| finger_height(k, slab[k], &rp.prims, c, dx));
                out[c as usize] = combine(h[0], h[1], h[2], h[3], params);
            }
        }
        for k in 0..4 {
            if slab[k].end == end {
                at[k] += 1;
            }
        }
        i = end;
    }
}

/// The whole grid, rows in parallel; memory beyond the output is one row's profiles per
/// thread.
pub fn evaluate(part: &Part, gripper: &Gripper, axes: &GridAxes) -> Surface {
    let mut data = vec![0f32; axes.cells()];
    let frame = Frame::of(part);
    let unit = frame.unit;
    let params = params_in(gripper, axes, 0, axes.ntheta(), unit);
    data.par_chunks_mut(axes.nx()).enumerate().for_each_init(
        || (RowScratch::default(), RowProfiles::default()),
        |(scratch, rp), (j, row)| {
            rp.clear();
            rp.push_row_in(part, frame, gripper, axes, j, scratch);
            eval_row(rp, 0, &params, row);
            to_part_units(row, unit);
        },
    );
    Surface { axes: *axes, data }
}
