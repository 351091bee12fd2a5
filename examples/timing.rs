//! Splits the CPU evaluator's time into its stages on one thread (a development aid):
//! `cargo run --release --example timing -- PART [NX [NTHETA]]`, PART a bundled part, a part file or
//! `regular-N` / `jagged-N` (model::shapes, radius 40, with convex39's gripper).
//!
//! Per row: `build` (the part turned and mirrored, both profiles: `RowScratch::build_row`),
//! then each of the two ways to the row's G from them, timed apart: `slabs` (each finger's
//! slabs, `RowProfiles::push_built`, then `cpu::eval_row`'s sweep) and `heights` (each
//! finger's heights, `cpu::finger_heights`, then `cpu::combine_heights`). The evaluator
//! takes the cheaper one per row (`cpu::prefers_heights`); the two give the same bits,
//! which this checks.
use formcage::eval::{
    cpu,
    profile::{RowProfiles, RowScratch, RowSetup},
};
use formcage::{pipeline, GridAxes};
use std::time::Instant;

mod common;

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "convex39".into());
    let n: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(4096);
    let nt: usize = std::env::args()
        .nth(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(n);
    let (part, gripper) = common::part_named(&name);
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, n, nt).unwrap();
    // The setup once, as the evaluator does.
    let setup = RowSetup::of(&part);
    let unit = setup.frame.unit;
    let params = cpu::params_in(&gripper, &axes, 0, nt, unit);
    let mut scratch = RowScratch::default();
    let mut rp = RowProfiles::default();
    let mut heights: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0f32; n]);
    let (mut row, mut other) = (vec![0f32; n], vec![0f32; n]);
    let (mut t_build, mut t_emit, mut t_sweep, mut t_heights, mut t_combine) =
        (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut slabs, mut chosen) = (0usize, 0usize);
    for j in 0..nt {
        let t0 = Instant::now();
        let lines = scratch.build_row(&part, &setup, &gripper, &axes, j);
        let t1 = Instant::now();
        rp.clear();
        rp.push_built(&axes, unit, &lines, &scratch);
        let t2 = Instant::now();
        cpu::eval_row(&rp, 0, &params, &mut row);
        let t3 = Instant::now();
        for (k, h) in heights.iter_mut().enumerate() {
            cpu::finger_heights(scratch.profile(k), &axes, lines[k], k, params.dx, h);
        }
        let t4 = Instant::now();
        cpu::combine_heights(&heights, &params, &mut other);
        let t5 = Instant::now();
        assert!(
            row.iter()
                .zip(&other)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "row {j}: the two ways differ"
        );
        t_build += (t1 - t0).as_secs_f64();
        t_emit += (t2 - t1).as_secs_f64();
        t_sweep += (t3 - t2).as_secs_f64();
        t_heights += (t4 - t3).as_secs_f64();
        t_combine += (t5 - t4).as_secs_f64();
        slabs += rp.slabs.len();
        chosen += usize::from(cpu::prefers_heights(&scratch, n));
    }
    let (per_row, per_cell) = (1e6 / nt as f64, 1e9 / (n * nt) as f64);
    println!(
        "{name} {n} x {nt} one thread, per row (us) and per cell (ns): build {:.2} us; \
         slabs: emit {:.2} us + sweep {:.2} us = {:.2} ns/cell; \
         heights: fill {:.2} us + combine {:.2} us = {:.2} ns/cell; \
         slabs/row {}; rows taking heights {chosen}",
        t_build * per_row,
        t_emit * per_row,
        t_sweep * per_row,
        (t_build + t_emit + t_sweep) * per_cell,
        t_heights * per_row,
        t_combine * per_row,
        (t_build + t_heights + t_combine) * per_cell,
        slabs / nt,
    );
}
