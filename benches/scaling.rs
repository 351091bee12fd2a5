//! Row profiles against the part's vertex count: regular and jagged (zig-zag) n-gons of
//! 10 .. 100,000 vertices (model::shapes, radius 40 mm) with the bundled convex39 gripper,
//! on 8 rows of the default 512 x 720 grid. The profile build is what grows with N (the
//! cell sweep does not), so each bench times `RowProfiles::build` of those rows plus their
//! evaluation; criterion's throughput is rows per second. Point fingers (the gripper's own)
//! and disc fingers of r = 1 mm (the `-disc` kinds: the point top swept by the disc).
//!
//! `surfaces_vs_vertices`: whole surfaces (`cpu::evaluate`, both threads, a new surface
//! each time) of convex39 and of the regular and jagged n-gons at 512 x 720 and 2048^2;
//! throughput in cells. `FORMCAGE_BENCH_GRIDS=4096` adds 4096^2. The table beside the store
//! floor and the edge-scatter peer is `formcage bench --vertices` (BENCHMARKS.md).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use formcage::eval::{cpu, profile::RowProfiles};
use formcage::model::shapes;
use formcage::{pipeline, GridAxes, Gripper, Origin};
use std::time::Duration;

const ROWS: usize = 8;

fn bench(c: &mut Criterion) {
    let (_, gripper) = pipeline::bundled_part("convex39", Origin::Centroid).unwrap();
    let only = std::env::var("FORMCAGE_BENCH_VERTICES").ok();
    let counts: Vec<usize> = match &only {
        Some(s) => s.split(',').map(|t| t.parse().unwrap()).collect(),
        None => vec![10, 100, 1000, 10_000, 100_000],
    };
    let mut g = c.benchmark_group("rows_vs_vertices");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(2));
    g.throughput(Throughput::Elements(ROWS as u64));
    let disc = Gripper::new(gripper.fingers(), 1.0, gripper.stroke()).unwrap();
    for &n in &counts {
        let (regular, jagged) = (
            shapes::regular(n, 40.0),
            shapes::jagged(n.max(4) & !1, 40.0),
        );
        for (kind, part, gripper) in [
            ("regular", &regular, &gripper),
            ("jagged", &jagged, &gripper),
            ("regular-disc", &regular, &disc),
            ("jagged-disc", &jagged, &disc),
        ] {
            let (lo, hi) = pipeline::default_x_range(part, gripper);
            let axes = GridAxes::new(lo, hi, 512, 720).unwrap();
            // Rows spread over the turn (theta 0, 45, 90 ... degrees), not 8 neighbours.
            let rows: Vec<usize> = (0..ROWS).map(|k| k * 720 / ROWS).collect();
            g.bench_with_input(BenchmarkId::new(kind, n), &axes, |b, a| {
                let mut out = vec![0f32; a.nx()];
                b.iter(|| {
                    for &j in &rows {
                        let rp = RowProfiles::build(part, gripper, a, j, j + 1);
                        let params = cpu::params_in(gripper, a, j, 1, rp.unit());
                        cpu::eval_row(&rp, 0, &params, &mut out);
                    }
                })
            });
        }
    }
    g.finish();
}

fn surfaces(c: &mut Criterion) {
    let (c39, gripper) = pipeline::bundled_part("convex39", Origin::Centroid).unwrap();
    let counts: Vec<usize> = match std::env::var("FORMCAGE_BENCH_VERTICES") {
        Ok(s) => s.split(',').map(|t| t.parse().unwrap()).collect(),
        Err(_) => vec![1000, 10_000],
    };
    let mut grids = vec![(512, 720), (2048, 2048)];
    if std::env::var("FORMCAGE_BENCH_GRIDS").is_ok_and(|s| s.contains("4096")) {
        grids.push((4096, 4096));
    }
    let mut parts = vec![c39];
    for &n in &counts {
        parts.push(shapes::regular(n, 40.0));
        parts.push(shapes::jagged(n.max(4) & !1, 40.0));
    }
    let mut g = c.benchmark_group("surfaces_vs_vertices");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(3));
    for &(nx, nt) in &grids {
        g.throughput(Throughput::Elements((nx * nt) as u64));
        for part in &parts {
            let (lo, hi) = pipeline::default_x_range(part, &gripper);
            let axes = GridAxes::new(lo, hi, nx, nt).unwrap();
            let id = BenchmarkId::new(part.name(), format!("{nx}x{nt}"));
            g.bench_with_input(id, &axes, |b, a| {
                b.iter(|| cpu::evaluate(part, &gripper, a))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, surfaces);
criterion_main!(benches);
