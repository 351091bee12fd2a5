//! Row profiles against the part's vertex count: regular and jagged (zig-zag) n-gons of
//! 10 .. 100,000 vertices (model::shapes, radius 40 mm) with the bundled convex39 gripper,
//! on 8 rows of the default 512 x 720 grid. The profile build is what grows with N (the
//! cell sweep does not), so each bench times `RowProfiles::build` of those rows plus their
//! evaluation; criterion's throughput is rows per second. Point fingers (the gripper's own)
//! and disc fingers of r = 1 mm (the `-disc` kinds: the point top swept by the disc).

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

criterion_group!(benches, bench);
criterion_main!(benches);
