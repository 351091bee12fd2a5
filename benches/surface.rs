//! Surface evaluation per backend and grid size on the bundled 39-vertex part, reported
//! as grid points per second (criterion's element throughput).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use formcage::eval::{cpu, profile::RowProfiles, reference};
use formcage::{pipeline, GridAxes, Origin};

fn bench(c: &mut Criterion) {
    let (part, gripper) = pipeline::bundled_part("convex39", Origin::Centroid).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let only = std::env::var("FORMCAGE_BENCH_SIZES").ok();
    let sizes: Vec<usize> = match &only {
        Some(s) => s.split(',').map(|t| t.parse().unwrap()).collect(),
        None => vec![256, 512, 1024, 2048, 4096],
    };
    let mut g = c.benchmark_group("surface");
    g.sample_size(10);
    for &n in &sizes {
        let axes = GridAxes::new(lo, hi, n, n).unwrap();
        g.throughput(Throughput::Elements((n * n) as u64));
        g.bench_with_input(BenchmarkId::new("cpu", n), &axes, |b, a| {
            b.iter(|| cpu::evaluate(&part, &gripper, a))
        });
        // Into one surface's buffer, again and again (`Evaluator::evaluate_into`'s CPU
        // path): no fresh output pages.
        let mut reused = cpu::evaluate(&part, &gripper, &axes);
        g.bench_with_input(BenchmarkId::new("cpu_reused_buffer", n), &axes, |b, a| {
            b.iter(|| cpu::evaluate_into(&part, &gripper, a, &mut reused))
        });
        g.bench_with_input(BenchmarkId::new("cpu_profiles_only", n), &axes, |b, a| {
            b.iter(|| RowProfiles::build(&part, &gripper, a, 0, a.ntheta()))
        });
        // The reference is O(N n_x n_theta): measured on a band of rows and scaled by
        // criterion's per-element throughput (the cost per point does not depend on n).
        if n <= 1024 {
            let band = axes.with_ntheta(8.min(n)).unwrap();
            g.throughput(Throughput::Elements((band.cells()) as u64));
            g.bench_with_input(BenchmarkId::new("reference", n), &band, |b, a| {
                b.iter(|| reference::evaluate(&part, &gripper, a))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
