//! The analysis of a surface: the union-find sweep alone and the whole `analyze` (sweep,
//! cages and outlines, refinement, closure, squeezes) at 1024^2 to 4096^2, on a convex
//! 39-vertex part. Target: 4096 x 4096 analysed in under 1 s.

use std::f64::consts::TAU;

use criterion::{criterion_group, criterion_main, Criterion};
use formcage::analysis::{analyze, basins, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::{GridAxes, Gripper, Origin, Part, Stroke};

fn part39() -> Part {
    // A deterministic convex 39-gon with uneven angles and radii about 1.
    let v: Vec<[f64; 2]> = (0..39)
        .map(|k| {
            let a = TAU * (k as f64 + 0.35 * (k as f64 * 1.7).sin()) / 39.0;
            let r = 1.0 + 0.04 * (k as f64 * 2.3).cos();
            [1.3 * r * a.cos(), r * a.sin()]
        })
        .collect();
    Part::from_vertices("p39", "mm", &v, Origin::Centroid).unwrap()
}

fn bench(c: &mut Criterion) {
    let p = part39();
    let g = Gripper::new([-0.45, 0.35, -0.3, 0.5], 0.0, Stroke::default()).unwrap();
    let mut group = c.benchmark_group("analysis");
    group.sample_size(10);
    for n in [1024usize, 4096] {
        let axes = GridAxes::new(-2.2, 2.2, n, n).unwrap();
        let s = cpu::evaluate(&p, &g, &axes);
        let tol = 1e-4 * p.diameter();
        group.bench_function(format!("sweep_{n}x{n}"), |b| {
            b.iter(|| basins::sweep(&s, tol))
        });
        let opts = AnalyzeOptions::default();
        let r = analyze(&s, &p, &g, &opts).unwrap();
        eprintln!("{n}x{n}: {}", r.summary());
        group.bench_function(format!("analyze_{n}x{n}"), |b| {
            b.iter(|| analyze(&s, &p, &g, &opts).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
