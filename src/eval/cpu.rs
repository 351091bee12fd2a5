//! The fast CPU evaluator: rows in parallel (rayon); per row, the host stage of
//! profile.rs builds each finger's slabs, and the cells are swept through them in one
//! pass. The CPU twin of shaders/eval.wgsl: `prim_value`, `finger_height` and `combine`
//! are the same steps under the same names, in f32 with the same anchored formulas.

use rayon::prelude::*;

use crate::model::{GridAxes, Gripper, Part};

use super::params::{
    EvalParams, Prim, Slab, FLAG_HAS_D_MAX, PRIM_ARC_DOWN, PRIM_ARC_UP, PRIM_LINE,
};
use super::profile::{FingerLine, RowProfiles, RowScratch, RowSetup, UProfile};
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

/// The larger of two heights: `a > b ? a : b`, one `maxps` on x86 (`f32::max` also
/// tests for NaN, three instructions). Heights are never NaN (a missing finger is -inf
/// or +inf, a line's value is finite), so the two agree except on the sign of a zero
/// tie; every CPU path uses this one, so the vectorised sweep and its scalar twin agree
/// bit for bit (WGSL leaves that sign to the implementation).
#[inline(always)]
pub fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// The smaller of two heights: `a < b ? a : b` (see [`fmax`]).
#[inline(always)]
pub fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// Height seen by finger k (0, 1: upper plate, max of its primitives; 2, 3: lower plate,
/// min) at cell i of `slab`; -inf / +inf where the finger misses.
#[inline(always)]
pub fn finger_height(k: usize, slab: &Slab, prims: &[Prim], i: u32, dx: f32) -> f32 {
    let ps = &prims[slab.prim_start as usize..(slab.prim_start + slab.prim_count) as usize];
    if k < 2 {
        ps.iter().fold(f32::NEG_INFINITY, |m, p| {
            fmax(m, prim_value(p, slab, i, dx))
        })
    } else {
        ps.iter()
            .fold(f32::INFINITY, |m, p| fmin(m, prim_value(p, slab, i, dx)))
    }
}

/// G from the four heights (docs/model.md section 2).
#[inline(always)]
pub fn combine(t1: f32, t2: f32, b3: f32, b4: f32, params: &EvalParams) -> f32 {
    let upper = fmax(t1, t2);
    let lower = fmin(b3, b4);
    let g = upper - lower;
    let escape = upper == f32::NEG_INFINITY
        || lower == f32::INFINITY
        || (params.flags & FLAG_HAS_D_MAX != 0 && g > params.d_max);
    if escape {
        f32::INFINITY
    } else {
        fmax(g, params.d_min)
    }
}

/// Cells per step of the portable sweep's main loop (four SSE registers of f32 on
/// baseline x86-64; the AVX2 sweep takes 8 a register).
const LANES: usize = 16;
/// Cells per step of the portable sweep's remainder: a run's last cells go through steps
/// of this many, the very last through one step into a scratch buffer (runs are short:
/// about 50 cells for a 39-vertex part at 4096 columns, so the remainder is a third of
/// the work).
const TAIL_LANES: usize = 8;

/// One step of the point-finger sweep: G at the `N` cells `base .. base + N` of the run,
/// where finger k's height at cell n of the run is `a[k] + b[k] (s0[k] + n)` (one line per
/// finger; an empty slab has a = -inf or +inf and b = 0). The same arithmetic as
/// `prim_value` and `combine`, cell for cell and bit for bit (s0[k] + n is an exact
/// integer, as `(i - start) as f32` is), written lane-wise so that the compiler evaluates
/// the cells in vector registers.
#[inline(always)]
fn sweep_step<const N: usize>(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    d_min: f32,
    d_max: f32,
    base: f32,
    chunk: &mut [f32; N],
) {
    let ([a0, a1, a2, a3], [b0, b1, b2, b3], [s00, s01, s02, s03]) = (*a, *b, *s0);
    let lane: [f32; N] = std::array::from_fn(|l| l as f32);
    // One cell per lane, all four fingers in registers (no array of heights in memory).
    for l in 0..N {
        let n = base + lane[l];
        let upper = fmax(a0 + b0 * (s00 + n), a1 + b1 * (s01 + n));
        let lower = fmin(a2 + b2 * (s02 + n), a3 + b3 * (s03 + n));
        let g = upper - lower;
        let escape = (upper == f32::NEG_INFINITY) | (lower == f32::INFINITY) | (g > d_max);
        chunk[l] = if escape {
            f32::INFINITY
        } else {
            fmax(g, d_min)
        };
    }
}

/// Whether every run of a row of `nx` cells over `prims` may take [`sweep_tame_avx2`]
/// (given a line on each plate, which `eval_row_with` sees per run): every line stays far
/// inside f32's range over the row (|a| + |b| 2 nx <= 2^100, false for NaN; s0 + n < 2
/// nx), and 2 nx <= 2^24, so every s0 + n is an exact integer, the same whether summed as
/// s0 + (base + lane) or stepped by 8. Then no height on a line is infinite, so with a
/// line on each plate no upper height is -inf, no lower one +inf and G is finite at every
/// cell: `combine`'s escape test reduces to `g > d_max`.
fn tame_row(prims: &[Prim], nx: u32) -> bool {
    let end = 2.0 * nx as f32;
    end <= 16_777_216.0
        && prims
            .iter()
            .all(|p| p.kind != PRIM_LINE || p.a.abs() + p.b.abs() * end <= 1.267_650_6e30_f32)
}

/// The same sweep on the portable lane code alone (what a CPU without AVX2 runs).
fn sweep_lines_portable(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    params: &EvalParams,
    seg: &mut [f32],
) {
    sweep_lines_lanes(a, b, s0, params, seg);
}

/// `combine`'s escape test with the flag folded in, for the sweeps: G above this is
/// escape (+inf without a stroke maximum, and g > +inf never holds).
#[inline(always)]
fn escape_above(params: &EvalParams) -> f32 {
    if params.flags & FLAG_HAS_D_MAX != 0 {
        params.d_max
    } else {
        f32::INFINITY
    }
}

/// [`sweep_step`] in AVX2 intrinsics, eight cells a register: the same operations in the
/// same order (`_mm256_max_ps(a, b)` is `a > b ? a : b`, [`fmax`] exactly; no FMA, which
/// would round differently), so it equals the scalar twin bit for bit. Written out rather
/// than left to the vectoriser, which compiled the lane loop to scalar code in some
/// inlining contexts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sweep_lines_avx2(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    params: &EvalParams,
    seg: &mut [f32],
) {
    use std::arch::x86_64::*;
    let d_max = escape_above(params);
    let [a0, a1, a2, a3] = a.map(|v| _mm256_set1_ps(v));
    let [b0, b1, b2, b3] = b.map(|v| _mm256_set1_ps(v));
    let [c0, c1, c2, c3] = s0.map(|v| _mm256_set1_ps(v));
    let (dmin, dmax) = (_mm256_set1_ps(params.d_min), _mm256_set1_ps(d_max));
    let (inf, ninf) = (
        _mm256_set1_ps(f32::INFINITY),
        _mm256_set1_ps(f32::NEG_INFINITY),
    );
    let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let step = |base: f32| -> __m256 {
        let n = _mm256_add_ps(_mm256_set1_ps(base), lane);
        let h = |a: __m256, b: __m256, c: __m256| {
            _mm256_add_ps(a, _mm256_mul_ps(b, _mm256_add_ps(c, n)))
        };
        let upper = _mm256_max_ps(h(a0, b0, c0), h(a1, b1, c1));
        let lower = _mm256_min_ps(h(a2, b2, c2), h(a3, b3, c3));
        let g = _mm256_sub_ps(upper, lower);
        let escape = _mm256_or_ps(
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(upper, ninf),
                _mm256_cmp_ps::<_CMP_EQ_OQ>(lower, inf),
            ),
            _mm256_cmp_ps::<_CMP_GT_OQ>(g, dmax),
        );
        _mm256_blendv_ps(_mm256_max_ps(g, dmin), inf, escape)
    };
    let mut chunks = seg.chunks_exact_mut(8);
    let mut base = 0f32;
    for chunk in &mut chunks {
        // SAFETY: `chunk` is 8 f32s; storeu takes any alignment.
        unsafe { _mm256_storeu_ps(chunk.as_mut_ptr(), step(base)) };
        base += 8.0;
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        // The last 1..7 cells: one more step, stored through a mask of its first k lanes.
        let k = _mm256_set1_epi32(rest.len() as i32);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mask = _mm256_cmpgt_epi32(k, lanes);
        // SAFETY: the mask enables only lanes 0..rest.len(), all inside `rest`.
        unsafe { _mm256_maskstore_ps(rest.as_mut_ptr(), mask, step(base)) };
    }
}

/// [`sweep_lines_avx2`] for a run of a [`tame_row`] with a line on each plate: the
/// escape test is `g > d_max` alone, and none at all without a stroke maximum (`BOUNDED`
/// false: d_max is +inf, and `g > +inf` never holds). Each finger's cell index s0 + n is
/// a vector stepped by 8, exact below 2^24 as the sum is. Every value is the one
/// `sweep_step` computes, bit for bit; the vector registers then suffice for the loop
/// without spills (the general sweep keeps four of its constants on the stack).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sweep_tame_avx2<const BOUNDED: bool>(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    params: &EvalParams,
    seg: &mut [f32],
) {
    use std::arch::x86_64::*;
    let [a0, a1, a2, a3] = a.map(|v| _mm256_set1_ps(v));
    let [b0, b1, b2, b3] = b.map(|v| _mm256_set1_ps(v));
    let lane = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let [mut t0, mut t1, mut t2, mut t3] = s0.map(|v| _mm256_add_ps(_mm256_set1_ps(v), lane));
    let eight = _mm256_set1_ps(8.0);
    let dmin = _mm256_set1_ps(params.d_min);
    let dmax = _mm256_set1_ps(escape_above(params));
    let inf = _mm256_set1_ps(f32::INFINITY);
    let step = |t0: __m256, t1: __m256, t2: __m256, t3: __m256| -> __m256 {
        let h = |a: __m256, b: __m256, t: __m256| _mm256_add_ps(a, _mm256_mul_ps(b, t));
        let upper = _mm256_max_ps(h(a0, b0, t0), h(a1, b1, t1));
        let lower = _mm256_min_ps(h(a2, b2, t2), h(a3, b3, t3));
        let g = _mm256_sub_ps(upper, lower);
        let v = _mm256_max_ps(g, dmin);
        if BOUNDED {
            _mm256_blendv_ps(v, inf, _mm256_cmp_ps::<_CMP_GT_OQ>(g, dmax))
        } else {
            v
        }
    };
    let mut chunks = seg.chunks_exact_mut(8);
    for chunk in &mut chunks {
        // SAFETY: `chunk` is 8 f32s; storeu takes any alignment.
        unsafe { _mm256_storeu_ps(chunk.as_mut_ptr(), step(t0, t1, t2, t3)) };
        t0 = _mm256_add_ps(t0, eight);
        t1 = _mm256_add_ps(t1, eight);
        t2 = _mm256_add_ps(t2, eight);
        t3 = _mm256_add_ps(t3, eight);
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let k = _mm256_set1_epi32(rest.len() as i32);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mask = _mm256_cmpgt_epi32(k, lanes);
        // SAFETY: the mask enables only lanes 0..rest.len(), all inside `rest`.
        unsafe { _mm256_maskstore_ps(rest.as_mut_ptr(), mask, step(t0, t1, t2, t3)) };
    }
}

#[inline(always)]
fn sweep_lines_lanes(
    a: &[f32; 4],
    b: &[f32; 4],
    s0: &[f32; 4],
    params: &EvalParams,
    seg: &mut [f32],
) {
    let d_max = escape_above(params);
    let d_min = params.d_min;
    let mut chunks = seg.chunks_exact_mut(LANES);
    let mut base = 0f32;
    for chunk in &mut chunks {
        sweep_step::<LANES>(a, b, s0, d_min, d_max, base, chunk.try_into().unwrap());
        base += LANES as f32;
    }
    let mut tails = chunks.into_remainder().chunks_exact_mut(TAIL_LANES);
    for chunk in &mut tails {
        sweep_step::<TAIL_LANES>(a, b, s0, d_min, d_max, base, chunk.try_into().unwrap());
        base += TAIL_LANES as f32;
    }
    // The last few cells through one more full step (a scalar tail would cost as much as
    // the vector part).
    let rest = tails.into_remainder();
    if !rest.is_empty() {
        let mut tail = [0f32; TAIL_LANES];
        sweep_step::<TAIL_LANES>(a, b, s0, d_min, d_max, base, &mut tail);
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
/// must be in it too (`params_in`), and [`to_part_units`] turns the row into G. The
/// point-finger runs go through AVX2 where the CPU has it (chosen at run time: the binary
/// targets baseline x86-64), through [`sweep_tame_avx2`] on a [`tame_row`], else through
/// the portable lane code.
pub fn eval_row(rp: &RowProfiles, r: usize, params: &EvalParams, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            let tame = tame_row(&rp.prims, params.nx);
            // SAFETY (each arm): the CPU has AVX2 (checked just above).
            unsafe {
                match (tame, escape_above(params).is_finite()) {
                    (true, false) => eval_row_tame_avx2::<false>(rp, r, params, out),
                    (true, true) => eval_row_tame_avx2::<true>(rp, r, params, out),
                    (false, _) => eval_row_avx2(rp, r, params, out),
                }
            }
            return;
        }
    }
    eval_row_with(rp, r, params, out, sweep_lines_lanes);
}

/// [`eval_row`] on a [`tame_row`] with AVX2: the row's loop and [`sweep_tame_avx2`]
/// compiled together, so the sweep is inlined into each run (no call, its constants set
/// up once per row).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn eval_row_tame_avx2<const BOUNDED: bool>(
    rp: &RowProfiles,
    r: usize,
    params: &EvalParams,
    out: &mut [f32],
) {
    eval_row_with(rp, r, params, out, |a, b, s0, p, seg| {
        sweep_tame_avx2::<BOUNDED>(a, b, s0, p, seg)
    });
}

/// [`eval_row`] with AVX2 on any other row: [`sweep_lines_avx2`] in the row's loop.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn eval_row_avx2(rp: &RowProfiles, r: usize, params: &EvalParams, out: &mut [f32]) {
    eval_row_with(rp, r, params, out, |a, b, s0, p, seg| {
        sweep_lines_avx2(a, b, s0, p, seg)
    });
}

/// [`eval_row`] on the portable sweep, never the AVX2 one: for the test that holds both
/// equal to the scalar twin on a machine that has AVX2.
#[doc(hidden)]
pub fn eval_row_portable(rp: &RowProfiles, r: usize, params: &EvalParams, out: &mut [f32]) {
    eval_row_with(rp, r, params, out, sweep_lines_portable);
}

/// The row loop shared by every sweep: `sweep` evaluates one run of point-finger cells
/// (see [`sweep_step`]); generic, so that each caller's sweep is inlined into it.
#[inline(always)]
fn eval_row_with(
    rp: &RowProfiles,
    r: usize,
    params: &EvalParams,
    out: &mut [f32],
    sweep: impl Fn(&[f32; 4], &[f32; 4], &[f32; 4], &EvalParams, &mut [f32]),
) {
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
        let no_line = |k: usize| slab[k].prim_count == 0;
        if simple && ((no_line(0) && no_line(1)) || (no_line(2) && no_line(3))) {
            // A plate with no finger on the part: escape at every cell, as the sweep
            // would find (its heights there are -inf + 0 * s = -inf, or +inf).
            out[i as usize..end as usize].fill(f32::INFINITY);
        } else if simple {
            // The common case (point fingers): every finger on at most one line, and one
            // on each plate (what the tame sweep needs besides `tame_row`).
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
            sweep(&a, &b, &s0, params, &mut out[i as usize..end as usize]);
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

/// Finger k's height at each cell of a row (`out`, nx cells) seen on `line` through
/// `profile` (built in `line`'s frame, with `dx` in its unit: `EvalParams::dx`): at each
/// cell what [`finger_height`] gives in the slab [`UProfile::emit`] puts the cell in, bit
/// for bit, without the slabs. Point fingers take [`UProfile::line_heights`], one pass over
/// the cells; disc fingers the runs of [`UProfile::runs`], the walk `emit` makes its slabs
/// from, a run with one line filled by its anchored formula a + b s, eight cells a step, s
/// an exact integer as `(i - start) as f32` is.
pub fn finger_heights(
    profile: &UProfile,
    axes: &GridAxes,
    line: FingerLine,
    k: usize,
    dx: f32,
    out: &mut [f32],
) {
    let upper = k < 2;
    let sign = if upper { 1.0 } else { -1.0 };
    if profile.line_heights(axes, line, sign, out) {
        return;
    }
    profile.runs(axes, line, sign, |start, end, ps| {
        let seg = &mut out[start..end];
        match ps {
            [] => seg.fill(if upper {
                f32::NEG_INFINITY
            } else {
                f32::INFINITY
            }),
            [p] if p.kind == PRIM_LINE => fill_line(p.a, p.b, seg),
            _ => {
                let slab = Slab {
                    start: start as u32,
                    end: end as u32,
                    prim_start: 0,
                    prim_count: ps.len() as u32,
                };
                for (i, o) in (start..end).zip(seg) {
                    *o = finger_height(k, &slab, ps, i as u32, dx);
                }
            }
        }
    });
}

/// `seg[n] = a + b n` in f32, as [`prim_value`] computes a line at cell n of its slab.
#[inline(always)]
fn fill_line(a: f32, b: f32, seg: &mut [f32]) {
    if let [o] = seg {
        // The common run of a many-vertex part: one cell.
        *o = a + b * 0.0;
        return;
    }
    let lane: [f32; 8] = std::array::from_fn(|l| l as f32);
    let mut base = 0f32;
    let mut chunks = seg.chunks_exact_mut(8);
    for c in &mut chunks {
        for l in 0..8 {
            c[l] = a + b * (base + lane[l]);
        }
        base += 8.0;
    }
    for (o, l) in chunks.into_remainder().iter_mut().zip(lane) {
        *o = a + b * (base + l);
    }
}

/// G at each cell of a row from its four fingers' heights ([`finger_heights`]): what
/// [`combine`] gives, cell by cell and bit for bit (the escape test with the stroke's flag
/// folded in, as the sweeps write it).
pub fn combine_heights(h: &[Vec<f32>; 4], params: &EvalParams, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { combine_heights_avx2(h, params, out) };
            return;
        }
    }
    combine_heights_lanes(h, params, out);
}

/// [`combine_heights_lanes`] compiled for AVX2 (eight cells a register).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn combine_heights_avx2(h: &[Vec<f32>; 4], params: &EvalParams, out: &mut [f32]) {
    combine_heights_lanes(h, params, out);
}

#[inline(always)]
fn combine_heights_lanes(h: &[Vec<f32>; 4], params: &EvalParams, out: &mut [f32]) {
    let (d_min, d_max) = (params.d_min, escape_above(params));
    let n = out.len();
    let (h0, h1, h2, h3) = (&h[0][..n], &h[1][..n], &h[2][..n], &h[3][..n]);
    for i in 0..n {
        let upper = fmax(h0[i], h1[i]);
        let lower = fmin(h2[i], h3[i]);
        let g = upper - lower;
        let escape = (upper == f32::NEG_INFINITY) | (lower == f32::INFINITY) | (g > d_max);
        out[i] = if escape {
            f32::INFINITY
        } else {
            fmax(g, d_min)
        };
    }
}

/// Whether a row is cheaper through [`finger_heights`] than through slabs: when its
/// profiles have so many breaks that a finger's runs are a few cells long, a slab (and a
/// sweep's set-up) per run costs more than writing each finger's heights and combining
/// them in one more pass. Both give the same bits. The threshold (a profile break per 8
/// cells) is where the two cost about the same on the 2-core VM of BENCHMARKS.md (regular
/// 60- to 1,000-gons at 512 and 4096 columns).
pub fn prefers_heights(scratch: &RowScratch, nx: usize) -> bool {
    let slabs = scratch.profile(0).slab_count() + scratch.profile(2).slab_count();
    8 * slabs >= nx
}

/// Per-thread scratch of [`fill`]: the row's profiles, its slabs, its fingers' heights.
#[derive(Default)]
struct RowWork {
    scratch: RowScratch,
    slabs: RowProfiles,
    heights: [Vec<f32>; 4],
}

impl RowWork {
    /// G on grid row j of `axes` into `row`, in the frame's unit.
    fn row(
        &mut self,
        (part, setup, gripper): (&Part, &RowSetup, &Gripper),
        axes: &GridAxes,
        j: usize,
        params: &EvalParams,
        row: &mut [f32],
    ) {
        let lines = self.scratch.build_row(part, setup, gripper, axes, j);
        let nx = axes.nx();
        if prefers_heights(&self.scratch, nx) {
            for (k, h) in self.heights.iter_mut().enumerate() {
                h.resize(nx, 0.0);
                finger_heights(self.scratch.profile(k), axes, lines[k], k, params.dx, h);
            }
            combine_heights(&self.heights, params, row);
        } else {
            self.slabs.clear();
            self.slabs
                .push_built(axes, setup.frame.unit, &lines, &self.scratch);
            eval_row(&self.slabs, 0, params, row);
        }
    }
}

/// The whole grid, rows in parallel; memory beyond the output is one row's profiles per
/// thread.
pub fn evaluate(part: &Part, gripper: &Gripper, axes: &GridAxes) -> Surface {
    let mut s = Surface::zeroed(axes);
    fill(part, gripper, &mut s);
    s
}

/// [`evaluate`] into `out`, whose buffer is reused when it holds enough cells (its old
/// values are all overwritten): a caller evaluating many surfaces of one size saves the
/// kernel's zeroing and mapping of a fresh output's pages, which at 4096^2 costs more
/// than the evaluation (BENCHMARKS.md).
pub fn evaluate_into(part: &Part, gripper: &Gripper, axes: &GridAxes, out: &mut Surface) {
    out.reshape(axes);
    fill(part, gripper, out);
}

/// Every cell of `out` (of its own axes). Under a stop asked for ([`crate::cancel`]) the
/// rows not yet begun are left as they were; the caller reports the interruption.
fn fill(part: &Part, gripper: &Gripper, out: &mut Surface) {
    let axes = &out.axes;
    let setup = RowSetup::of(part);
    let unit = setup.frame.unit;
    let params = params_in(gripper, axes, 0, axes.ntheta(), unit);
    let stop = crate::cancel::current();
    out.data
        .par_chunks_mut(axes.nx())
        .enumerate()
        .for_each_init(RowWork::default, |work, (j, row)| {
            if stop.stopped() {
                return;
            }
            work.row((part, &setup, gripper), axes, j, &params, row);
            to_part_units(row, unit);
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(a: f32, b: f32) -> Prim {
        Prim {
            kind: PRIM_LINE,
            a,
            b,
            c: 0.0,
        }
    }

    #[test]
    fn tame_rows_are_those_whose_lines_stay_finite() {
        let arc = Prim {
            kind: PRIM_ARC_UP,
            a: 1.0,
            b: f32::MAX,
            c: 0.0,
        };
        assert!(tame_row(&[line(3.0, -0.25), line(-1e6, 1e3), arc], 4096));
        assert!(tame_row(&[], 4096));
        // A steep line that would overflow to infinity within two rows' length, NaN, and
        // a row too long for exact cell indices in f32.
        assert!(!tame_row(&[line(0.0, 1e27)], 4096));
        assert!(!tame_row(&[line(0.0, 1.0), line(f32::NAN, 0.0)], 4096));
        assert!(!tame_row(&[line(0.0, f32::NAN)], 4096));
        assert!(!tame_row(&[line(0.0, 1.0)], (1 << 23) + 1));
        assert!(tame_row(&[line(0.0, 1.0)], 1 << 23));
    }
}
