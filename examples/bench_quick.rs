//! Runs the grid-resolution benchmark (src/bench.rs) until `formcage bench` is wired.
//!
//!     cargo run --release --example bench_quick -- [--full] [--part P.json --gripper G.toml]
//!         [--sizes 256,1024] [--backends cpu,gpu] [--json] [--plot out.png]
//!
//! Without --part it uses a synthetic convex 39-gon with symmetric point fingers.

use std::path::PathBuf;

use formcage::bench::{self, BenchOptions};
use formcage::eval::gpu::GpuOptions;
use formcage::{Gripper, Origin, Part, Stroke};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (mut part, mut gripper, mut plot) = (None, None, None::<PathBuf>);
    let (mut quick, mut json) = (true, false);
    let (mut sizes, mut backends) = (Vec::new(), Vec::new());
    while let Some(a) = args.next() {
        match a.as_str() {
            "--full" => quick = false,
            "--json" => json = true,
            "--part" => part = args.next(),
            "--gripper" => gripper = args.next(),
            "--plot" => plot = args.next().map(PathBuf::from),
            "--sizes" => {
                sizes = args
                    .next()
                    .unwrap_or_default()
                    .split(',')
                    .filter_map(|s| s.parse().ok())
                    .collect()
            }
            "--backends" => {
                backends = args
                    .next()
                    .unwrap_or_default()
                    .split(',')
                    .map(|b| b.parse())
                    .collect::<Result<_, _>>()?
            }
            _ => anyhow::bail!("unknown argument {a}"),
        }
    }
    let part = match part {
        Some(p) => Part::load(p.as_ref(), Origin::Centroid)?,
        None => {
            let v: Vec<[f64; 2]> = (0..39)
                .map(|k| {
                    let a = k as f64 / 39.0 * std::f64::consts::TAU;
                    [40.0 * a.cos(), 25.0 * a.sin()]
                })
                .collect();
            Part::from_vertices("ellipse39", "mm", &v, Origin::Centroid)?
        }
    };
    let gripper = match gripper {
        Some(g) => Gripper::load(g.as_ref())?,
        None => Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default())?,
    };
    let opts = BenchOptions {
        sizes,
        backends,
        quick,
        part,
        gripper,
        gpu: GpuOptions::default(),
    };
    let report = bench::run(&opts)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        eprint!("{}", report.table());
    } else {
        print!("{}", report.table());
    }
    if let Some(p) = plot {
        report.write_plot(&p)?;
        eprintln!("plot: {}", p.display());
    }
    Ok(())
}
