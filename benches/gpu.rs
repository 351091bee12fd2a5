//! Criterion bench of the GPU path (shaders/eval.wgsl through wgpu) on a convex 39-gon at
//! 256^2 to 2048^2; end to end (profiles, upload, kernel, readback). Skips with a message
//! when wgpu finds no adapter.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use formcage::eval::gpu::{self, GpuEvaluator, GpuOptions};
use formcage::{GridAxes, Gripper, Origin, Part, Stroke};

fn part39() -> Part {
    let v: Vec<[f64; 2]> = (0..39)
        .map(|k| {
            let a = k as f64 / 39.0 * std::f64::consts::TAU;
            [40.0 * a.cos(), 25.0 * a.sin()]
        })
        .collect();
    Part::from_vertices("ellipse39", "mm", &v, Origin::Centroid).unwrap()
}

fn bench_gpu(c: &mut Criterion) {
    if gpu::list_adapters().is_empty() {
        eprintln!("skipping the gpu bench: no GPU adapter");
        return;
    }
    let ev = match GpuEvaluator::new(&GpuOptions {
        allow_software: true,
        ..Default::default()
    }) {
        Ok(ev) => ev,
        Err(e) => {
            eprintln!("skipping the gpu bench: {e}");
            return;
        }
    };
    let part = part39();
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap();
    let mut group = c.benchmark_group(format!("gpu ({})", ev.info().name));
    group.sample_size(10);
    let max_n = if ev.info().software { 1024 } else { 4096 };
    let mut n = 256;
    while n <= max_n {
        let axes = GridAxes::new(-60.0, 60.0, n, n).unwrap();
        group.throughput(Throughput::Elements((n * n) as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &axes, |b, axes| {
            b.iter(|| ev.evaluate(&part, &g, axes).unwrap())
        });
        n *= 2;
    }
    group.finish();
}

criterion_group!(benches, bench_gpu);
criterion_main!(benches);
