//! The analysis of a surface: the union-find sweep alone and the whole `analyze` (sweep,
//! cages and outlines, refinement, closure, squeezes) at 1024^2, 2048^2 and 4096^2, on the
//! bundled 39-vertex part `convex39` over the pipeline's default x range. Target: 4096 x
//! 4096 analysed in under 1 s.
//!
//! `FORMCAGE_BENCH_SIZES=1024,4096` picks the grid sizes (default: 1024, 2048, 4096).

use criterion::{criterion_group, criterion_main, Criterion};
use formcage::analysis::{analyze, basins, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::{pipeline, GridAxes, Origin};

fn sizes() -> Vec<usize> {
    match std::env::var("FORMCAGE_BENCH_SIZES") {
        Ok(s) if !s.trim().is_empty() => s
            .split(',')
            .map(|t| {
                t.trim()
                    .parse()
                    .expect("FORMCAGE_BENCH_SIZES: comma-separated grid sizes")
            })
            .collect(),
        _ => vec![1024, 2048, 4096],
    }
}

fn bench(c: &mut Criterion) {
    let (p, g) = pipeline::bundled_part("convex39", Origin::Centroid).unwrap();
    let (lo, hi) = pipeline::default_x_range(&p, &g);
    let mut group = c.benchmark_group("analysis");
    group.sample_size(10);
    for n in sizes() {
        let axes = GridAxes::new(lo, hi, n, n).unwrap();
        let s = cpu::evaluate(&p, &g, &axes);
        let opts = AnalyzeOptions::default();
        let tol = opts.persistence_fraction * p.diameter();
        group.bench_function(format!("sweep_{n}x{n}"), |b| {
            b.iter(|| basins::sweep(&s, tol))
        });
        let r = analyze(&s, &p, &g, &opts).unwrap();
        eprintln!(
            "{n}x{n}: {} basin(s), {} dropped minima",
            r.basins.len(),
            r.dropped_minima
        );
        group.bench_function(format!("analyze_{n}x{n}"), |b| {
            b.iter(|| analyze(&s, &p, &g, &opts).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
