//! `formcage plan` (issue 31) on a 1-megapixel image (1000 x 1000): the bundled 39-vertex
//! part rendered dark on light at 12 px per mm with noise. `segment_contour` is
//! segmentation, marching squares and simplification (`plan::trace`; target: under
//! 50 ms); `plan` the whole library call (trace, surface at the default 512 x 720 grid,
//! analysis, grasp choice); `run` the command's work (decode the PNG, plan, write the
//! output folder; target: under 1 s).

use criterion::{criterion_group, criterion_main, Criterion};
use formcage::plan::{self, PlanOptions, PlanRequest, Scale};
use formcage::{pipeline, Evaluator, Origin};

/// The image, its scale and the gripper.
fn scene() -> (plan::Luma, Scale, formcage::Gripper) {
    let (part, gripper) = pipeline::bundled_part("convex39", Origin::Centroid).unwrap();
    let scale = Scale::px_mm(1.0 / 12.0).unwrap();
    let o = scale.to_world([500.0, 500.0]);
    let px = plan::synth::part_in_image(&part, [o[0], o[1], 0.4], &scale);
    let mut img = plan::synth::render(&px, 1000, 1000, 40.0, 210.0);
    // Deterministic noise of +-4 grey levels.
    let mut s = 0x2545_f491_4f6c_dd1du64;
    for v in &mut img.data {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        *v = (*v + 8.0 * ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5)).clamp(0.0, 255.0);
    }
    (img, scale, gripper)
}

fn bench(c: &mut Criterion) {
    let (img, scale, gripper) = scene();
    let opts = PlanOptions::default();
    let ev = Evaluator::cpu();
    let mut g = c.benchmark_group("plan_1mp");
    g.sample_size(10);
    g.bench_function("segment_contour", |b| {
        b.iter(|| plan::trace(&img, &scale, &opts).unwrap())
    });
    g.bench_function("plan", |b| {
        b.iter(|| plan::plan(&img, "bench", &scale, &gripper, None, &opts, &ev).unwrap())
    });
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("convex39_1mp.png");
    let grey = image::GrayImage::from_fn(1000, 1000, |u, v| {
        image::Luma([img.at(u as usize, v as usize).round() as u8])
    });
    grey.save(&path).unwrap();
    let req = PlanRequest {
        image: path,
        px_mm: Some(1.0 / 12.0),
        homography: None,
        gripper: gripper.clone(),
        part: None,
        drawing: Default::default(),
        options: opts.clone(),
    };
    g.bench_function("run", |b| {
        b.iter(|| plan::run(&req, &ev, &dir.path().join("out")).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
