//! A small manual check of the GPU path until the CLI is wired: lists the adapters and
//! evaluates one random-ish part on the GPU and the CPU.
//!
//!     cargo run --release --example gpu_smoke [-- NX NTHETA]

use formcage::eval::cpu;
use formcage::eval::gpu::{self, GpuEvaluator, GpuOptions};
use formcage::{GridAxes, Gripper, Origin, Part, Stroke};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    print!("{}", gpu::gpu_info_text());
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let (nx, nt) = (
        args.first().copied().unwrap_or(1024),
        args.get(1).copied().unwrap_or(1024),
    );
    let v: Vec<[f64; 2]> = (0..39)
        .map(|k| {
            let a = k as f64 / 39.0 * std::f64::consts::TAU;
            let r = 1.0 + 0.15 * (3.0 * a).cos();
            [r * a.cos(), 0.8 * r * a.sin()]
        })
        .collect();
    let part = Part::from_vertices("smoke", "mm", &v, Origin::Centroid)?;
    let g = Gripper::new([-0.4, 0.5, -0.6, 0.3], 0.0, Stroke::default())?;
    let axes = GridAxes::new(-2.0, 2.0, nx, nt)?;
    let ev = GpuEvaluator::new(&GpuOptions {
        allow_software: true,
        ..Default::default()
    })?;
    println!("adapter: {}", ev.info().label());
    let (s, t) = ev.evaluate(&part, &g, &axes)?;
    println!("{nx} x {nt}: {t:?}");
    let c = cpu::evaluate(&part, &g, &axes);
    let maxdiff = s
        .data
        .iter()
        .zip(&c.data)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    let esc = s
        .data
        .iter()
        .zip(&c.data)
        .filter(|(a, b)| a.is_finite() != b.is_finite())
        .count();
    println!("max |gpu - cpu| = {maxdiff:e}, escape disagreements: {esc}");
    Ok(())
}
