//! Splits the CPU evaluator's time into its two stages on one thread (a development aid):
//! `cargo run --release --example timing -- PART [NX [NTHETA]]`, PART a bundled part, a part file or
//! `regular-N` / `jagged-N` (model::shapes, radius 40, with convex39's gripper).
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
    let params = cpu::params_for(&gripper, &axes, 0, nt);
    let mut scratch = RowScratch::default();
    let mut rp = RowProfiles::default();
    let mut row = vec![0f32; n];
    // The setup once, as `RowProfiles::build` does (`push_row` makes it per row).
    let setup = RowSetup::of(&part);
    let (mut tb, mut te) = (0.0, 0.0);
    for j in 0..nt {
        let t0 = Instant::now();
        rp.clear();
        rp.push_row_in(&part, &setup, &gripper, &axes, j, &mut scratch);
        let t1 = Instant::now();
        cpu::eval_row(&rp, 0, &params, &mut row);
        te += t1.elapsed().as_secs_f64();
        tb += (t1 - t0).as_secs_f64();
    }
    println!("{name} {n} x {nt} one thread: build {:.1} ms ({:.2} us/row), eval {:.1} ms ({:.2} ns/cell); slabs/row {}", tb * 1e3, tb * 1e6 / nt as f64, te * 1e3, te * 1e9 / (n * nt) as f64, rp.slabs.len());
}
