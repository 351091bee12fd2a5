//! The WGSL path (shaders/eval.wgsl through wgpu) against the f64 reference and the CPU
//! twin, tiling and batching equality, and the backend choice with its fallbacks.
//!
//! Without an adapter these tests print "skipping: no GPU adapter" and pass, unless
//! FORMCAGE_REQUIRE_GPU=1 (CI sets it, with lavapipe installed), where they fail.

// The random cases and the comparison rule of the `it` binary's tests (tests/it/common),
// without the rest of that module: this binary stays separate for the device check.
#[path = "it/common/cases.rs"]
mod common;

use common::*;
use formcage::eval::gpu::{self, GpuEvaluator, GpuOptions};
use formcage::eval::{cpu, reference, Backend, BackendChoice, Evaluator};
use formcage::{Gripper, Part, Stroke};

fn require_gpu() -> bool {
    std::env::var("FORMCAGE_REQUIRE_GPU")
        .map(|v| v == "1")
        .unwrap_or(false)
}

fn opts(max_tile_cells: Option<usize>) -> GpuOptions {
    GpuOptions {
        adapter: None,
        allow_software: true,
        max_tile_cells,
    }
}

/// The evaluator on any adapter (software included), or None (skip) when there is none.
fn evaluator(max_tile_cells: Option<usize>) -> Option<GpuEvaluator> {
    if gpu::list_adapters().is_empty() {
        assert!(
            !require_gpu(),
            "FORMCAGE_REQUIRE_GPU=1 but wgpu found no GPU adapter (install mesa-vulkan-drivers for lavapipe, or check WGPU_BACKEND)"
        );
        eprintln!("skipping: no GPU adapter");
        return None;
    }
    Some(
        GpuEvaluator::new(&opts(max_tile_cells))
            .expect("an adapter is present but the GPU evaluator failed"),
    )
}

fn check(ev: &GpuEvaluator, seed: u64, n: usize, rmin: f64, radius: f64) {
    let (part, g) = seeded_case(seed, n, rmin, radius);
    let axes = axes_for(&part, &g, 61, 47);
    let (s, _) = ev.evaluate(&part, &g, &axes).unwrap();
    let bad = compare(&part, &g, &s);
    assert!(
        bad.is_empty(),
        "seed {seed}: {} mismatches:\n{}",
        bad.len(),
        bad.join("\n")
    );
    assert!(s.escape_cells() < s.data.len(), "seed {seed}: all escape");
    assert!(s.escape_cells() > 0, "seed {seed}: no escape");
    // The CPU twin: same escapes, values within float rounding (FMA contraction on the
    // GPU may change the last bit).
    let c = cpu::evaluate(&part, &g, &axes);
    let tol = 1e-6 * part.diameter();
    for (k, (a, b)) in s.data.iter().zip(&c.data).enumerate() {
        assert_eq!(
            a.is_finite(),
            b.is_finite(),
            "seed {seed} cell {k}: gpu {a} vs cpu {b}"
        );
        if a.is_finite() {
            assert!(
                ((a - b) as f64).abs() <= tol,
                "seed {seed} cell {k}: gpu {a} vs cpu {b}"
            );
        }
    }
}

#[test]
fn convex_point_fingers() {
    let Some(ev) = evaluator(None) else { return };
    for (seed, n, rmin, radius) in CONVEX_POINT.cases(25) {
        check(&ev, seed, n, rmin, radius);
    }
}

#[test]
fn concave_point_fingers() {
    let Some(ev) = evaluator(None) else { return };
    for (seed, n, rmin, radius) in CONCAVE_POINT.cases(25) {
        check(&ev, seed, n, rmin, radius);
    }
}

#[test]
fn convex_disc_fingers() {
    let Some(ev) = evaluator(None) else { return };
    for (seed, n, rmin, radius) in CONVEX_DISC.cases(20) {
        check(&ev, seed, n, rmin, radius);
    }
}

#[test]
fn concave_disc_fingers() {
    let Some(ev) = evaluator(None) else { return };
    for (seed, n, rmin, radius) in CONCAVE_DISC.cases(20) {
        check(&ev, seed, n, rmin, radius);
    }
}

#[test]
fn stroke_limits() {
    let Some(ev) = evaluator(None) else { return };
    for seed in 400..410 {
        let (part, g) = seeded_case(seed, 8, 0.5, 0.0);
        let d = part.diameter();
        let g = Gripper::new(
            g.fingers(),
            0.02 * d,
            Stroke::new(0.3 * d, 0.8 * d).unwrap(),
        )
        .unwrap();
        let axes = axes_for(&part, &g, 53, 41);
        let (s, _) = ev.evaluate(&part, &g, &axes).unwrap();
        let bad = compare(&part, &g, &s);
        assert!(
            bad.is_empty(),
            "seed {seed}: {} mismatches:\n{}",
            bad.len(),
            bad.join("\n")
        );
    }
}

#[test]
fn tiled_equals_untiled_bit_for_bit() {
    let Some(whole) = evaluator(None) else { return };
    for (seed, radius, nx, ntheta) in [
        (7u64, 0.0, 97usize, 83usize),
        (8, 0.07, 64, 50),
        (9, 0.0, 300, 7),
    ] {
        let (part, g) = seeded_case(seed, 12, 0.4, radius);
        let axes = axes_for(&part, &g, nx, ntheta);
        let (a, _) = whole.evaluate(&part, &g, &axes).unwrap();
        // Tiles of 1 row, 3 rows (odd sizes leave a short last tile) and 10 rows.
        for cells in [1, 3 * nx, 10 * nx + 5] {
            let tiled = GpuEvaluator::new(&opts(Some(cells))).unwrap();
            let (b, _) = tiled.evaluate(&part, &g, &axes).unwrap();
            let same = a
                .data
                .iter()
                .zip(&b.data)
                .all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(
                same,
                "seed {seed}: tiles of {cells} cells differ from the untiled grid"
            );
        }
    }
}

#[test]
fn batch_equals_individual() {
    let Some(ev) = evaluator(None) else { return };
    let jobs: Vec<(Part, Gripper)> = (0..9u64)
        .map(|s| {
            seeded_case(
                500 + s,
                4 + s as usize,
                if s % 2 == 0 { 1.0 } else { 0.35 },
                if s % 3 == 0 { 0.05 } else { 0.0 },
            )
        })
        .collect();
    // One grid shape for every pair, wide enough for all of them.
    let axes = formcage::GridAxes::new(-120.0, 120.0, 73, 59).unwrap();
    let batch = ev.evaluate_batch(&jobs, &axes).unwrap();
    assert_eq!(batch.len(), jobs.len());
    for (k, (p, g)) in jobs.iter().enumerate() {
        let (one, _) = ev.evaluate(p, g, &axes).unwrap();
        let same = one
            .data
            .iter()
            .zip(&batch[k].data)
            .all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same, "batch job {k} differs from its individual evaluation");
    }
    // A batch with small tiles is still the same.
    let tiled = GpuEvaluator::new(&opts(Some(5 * 73))).unwrap();
    let tb = tiled.evaluate_batch(&jobs, &axes).unwrap();
    for k in 0..jobs.len() {
        assert!(tb[k]
            .data
            .iter()
            .zip(&batch[k].data)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

#[test]
fn auto_with_unknown_adapter_falls_back_to_cpu() {
    let (part, g) = seeded_case(600, 9, 0.5, 0.0);
    let axes = axes_for(&part, &g, 40, 30);
    let o = GpuOptions {
        adapter: Some("no-such-adapter-xyz".into()),
        ..Default::default()
    };
    let ev = Evaluator::open(BackendChoice::Auto, &o).unwrap();
    // A named adapter that is missing is a fault: a warning for the binary to print.
    let w = ev.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("no-such-adapter-xyz"), "{w:?}");
    let (s, info) = ev.evaluate(&part, &g, &axes).unwrap();
    assert_eq!(info.backend, Backend::Cpu);
    let note = info.note.expect("a fallback records why");
    assert!(note.contains("no-such-adapter-xyz"), "note: {note}");
    assert_eq!(s.data, cpu::evaluate(&part, &g, &axes).data);
    assert_eq!(ev.info().note.as_deref(), Some(note.as_str()));
}

#[test]
fn gpu_with_unknown_adapter_is_an_error() {
    let o = GpuOptions {
        adapter: Some("no-such-adapter-xyz".into()),
        ..Default::default()
    };
    let e = Evaluator::open(BackendChoice::Gpu, &o).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, formcage::Error::Gpu(_)), "{msg}");
    assert!(msg.contains("no-such-adapter-xyz"), "{msg}");
}

#[test]
fn gpu_choice_uses_the_gpu() {
    if evaluator(None).is_none() {
        return;
    }
    let (part, g) = seeded_case(602, 9, 0.5, 0.0);
    let axes = axes_for(&part, &g, 40, 30);
    let ev = Evaluator::open(BackendChoice::Gpu, &GpuOptions::default()).unwrap();
    let (s, info) = ev.evaluate(&part, &g, &axes).unwrap();
    assert_eq!(info.backend, Backend::Gpu);
    assert!(info.adapter.is_some());
    assert!(info.note.is_none() && ev.warnings().is_empty());
    assert!(compare(&part, &g, &s).is_empty());
    assert!(ev.gpu().is_some());
}

#[test]
fn evaluating_into_an_earlier_surface_equals_a_new_one() {
    let Some(raw) = evaluator(Some(5 * 61)) else {
        return;
    };
    let ev = Evaluator::open(BackendChoice::Gpu, &opts(Some(5 * 61))).unwrap();
    let jobs: Vec<(Part, Gripper)> = (0..3u64)
        .map(|s| seeded_case(730 + s, 6 + s as usize, 0.4, if s == 1 { 0.3 } else { 0.0 }))
        .collect();
    // Grids larger, smaller and equal in turn; small tiles, so several chunks write into
    // the reused buffer.
    let grids = [(61, 43), (29, 71), (61, 43)];
    let mut reused = ev
        .evaluate(
            &jobs[0].0,
            &jobs[0].1,
            &formcage::GridAxes::new(-90.0, 90.0, 83, 97).unwrap(),
        )
        .unwrap()
        .0;
    let mut direct = reused.clone();
    for ((p, g), &(nx, nt)) in jobs.iter().zip(&grids) {
        let axes = formcage::GridAxes::new(-120.0, 120.0, nx, nt).unwrap();
        let (fresh, info) = ev.evaluate(p, g, &axes).unwrap();
        assert!(fresh.escape_cells() > 0 && fresh.escape_cells() < fresh.data.len());
        assert_eq!(
            ev.evaluate_into(p, g, &axes, &mut reused).unwrap().backend,
            info.backend
        );
        assert_eq!(reused.axes, axes);
        let same = |s: &formcage::Surface| {
            s.data
                .iter()
                .zip(&fresh.data)
                .all(|(x, y)| x.to_bits() == y.to_bits())
                && s.data.len() == fresh.data.len()
        };
        assert!(same(&reused), "{nx} x {nt}");
        raw.evaluate_into(p, g, &axes, &mut direct).unwrap();
        assert!(same(&direct), "{nx} x {nt}, GpuEvaluator::evaluate_into");
    }
}

#[test]
fn one_gpu_evaluator_evaluates_many_jobs() {
    if evaluator(None).is_none() {
        return;
    }
    // Opened once: the setup is paid once and every surface reports the same setup_s.
    let ev = Evaluator::open(BackendChoice::Gpu, &opts(Some(7 * 61))).unwrap();
    let setup = ev.setup_s();
    assert!(setup > 0.0);
    let jobs: Vec<(Part, Gripper)> = (0..5u64)
        .map(|s| seeded_case(700 + s, 5 + s as usize, 0.5, 0.0))
        .collect();
    let axes = formcage::GridAxes::new(-120.0, 120.0, 61, 43).unwrap();
    let many = ev.evaluate_many(&jobs, &axes).unwrap();
    assert_eq!(many.len(), jobs.len());
    // Borrowed pairs work the same.
    let refs: Vec<(&Part, &Gripper)> = jobs.iter().map(|(p, g)| (p, g)).collect();
    let again = ev.evaluate_many(&refs, &axes).unwrap();
    let raw = ev.gpu().unwrap().evaluate_batch(&jobs, &axes).unwrap();
    for (k, ((p, g), (s, info))) in jobs.iter().zip(&many).enumerate() {
        assert_eq!(info.backend, Backend::Gpu);
        assert_eq!(info.setup_s, setup);
        assert!(compare(p, g, s).is_empty(), "job {k}");
        assert_eq!(s.data, again[k].0.data, "job {k}");
        assert_eq!(s.data, raw[k].data, "job {k}");
        let (one, _) = ev.evaluate(p, g, &axes).unwrap();
        assert_eq!(one.data, s.data, "job {k}");
    }
    assert_eq!(ev.setup_s(), setup);
}

#[test]
fn auto_without_hardware_gpu_uses_cpu_quietly() {
    // On a machine with only a software adapter (CI's lavapipe), auto takes the CPU path
    // and says why (a note, no warning); with a hardware GPU it takes the GPU.
    let (part, g) = seeded_case(603, 9, 0.5, 0.0);
    let axes = axes_for(&part, &g, 40, 30);
    let ev = Evaluator::open(BackendChoice::Auto, &GpuOptions::default()).unwrap();
    let (_, info) = ev.evaluate(&part, &g, &axes).unwrap();
    let hardware = gpu::list_adapters().iter().any(|a| !a.software);
    if hardware {
        assert_eq!(info.backend, Backend::Gpu);
    } else {
        assert_eq!(info.backend, Backend::Cpu);
        assert!(info.note.is_some());
        assert!(ev.warnings().is_empty(), "{:?}", ev.warnings());
    }
}

#[test]
fn reference_choice_uses_the_reference() {
    let (part, g) = seeded_case(605, 9, 0.5, 0.03);
    let axes = axes_for(&part, &g, 40, 30);
    let ev = Evaluator::open(BackendChoice::Reference, &GpuOptions::default()).unwrap();
    let jobs = [(part.clone(), g.clone()), seeded_case(606, 7, 1.0, 0.0)];
    for (k, (s, info)) in ev.evaluate_many(&jobs, &axes).unwrap().iter().enumerate() {
        assert_eq!(info.backend, Backend::Reference);
        assert_eq!(
            s.data,
            reference::evaluate(&jobs[k].0, &jobs[k].1, &axes).data
        );
    }
    assert!(ev.gpu().is_none());
}

#[test]
fn bad_input_is_an_input_error_not_a_fallback() {
    // Parts, grippers and grids are valid by construction; what is left to refuse is a set
    // of surfaces too large for memory, and that is an input error on every backend.
    let (part, g) = seeded_case(604, 9, 0.5, 0.0);
    let big = formcage::GridAxes::new(-1.0, 1.0, 1 << 14, 1 << 14).unwrap();
    let jobs = vec![(&part, &g); 1 << 10];
    for choice in [
        BackendChoice::Auto,
        BackendChoice::Cpu,
        BackendChoice::Reference,
    ] {
        let ev = Evaluator::open(choice, &GpuOptions::default()).unwrap();
        let (before, warned) = (ev.info(), ev.warnings().len());
        let e = ev.evaluate_many(&jobs, &big).unwrap_err();
        assert!(!matches!(e, formcage::Error::Gpu(_)), "{e}");
        // No fallback happened: the same backend, no new warning.
        assert_eq!(ev.info().backend, before.backend);
        assert_eq!(ev.info().note, before.note);
        assert_eq!(ev.warnings().len(), warned);
    }
}

#[test]
fn gpu_info_lists_adapters() {
    let text = gpu::gpu_info_text();
    assert!(text.starts_with("backends:"), "{text}");
    for a in gpu::list_adapters() {
        assert!(text.contains(&a.name));
        assert!(serde_json::to_string(&a)
            .unwrap()
            .contains("max_storage_buffer_binding_size"));
    }
}
