//! `verify`: the rigid-body engine against G (the static check), the squeezes from every
//! bundled part's funnels, the checker's verdict on a wrong prediction, and determinism.
//! Few starts per basin on the coarse grid keep this cheap on CI's two cores.

use crate::common::bundled_surface;
use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::{analyze, AnalyzeOptions, Report};
use formcage::eval::Surface;
use formcage::verify::{self, engine, StartKind, VerifyOptions};

const GRID: (usize, usize) = formcage::pipeline::COARSE_GRID;

fn names() -> impl Iterator<Item = &'static str> {
    formcage::pipeline::bundled::PARTS.iter().map(|p| p.0)
}

fn analysed(name: &str) -> (Report, Surface) {
    let (part, gripper, surface) = bundled_surface(name, GRID.0, GRID.1);
    let r = analyze(&surface, &part, &gripper, &AnalyzeOptions::default()).unwrap();
    (r, surface)
}

/// With the part held fixed, the plates close to G within 1e-4 of the diameter, and the
/// prismatic plates do not leave their line.
#[test]
fn static_plates_close_to_g_on_every_bundled_part() {
    let opts = engine::EngineOptions::default();
    for name in names() {
        let (part, gripper) =
            formcage::pipeline::bundled_part(name, formcage::Origin::Centroid).unwrap();
        let ex = ExactEvaluator::new(&part, &gripper);
        let d = part.diameter();
        let mut checked = 0;
        for k in 0..12 {
            let theta = -3.1 + k as f64 * 0.53;
            let x = (k as f64 * 1.7).sin() * 0.1 * d;
            let g = ex.g(ex.from_pose(x, theta));
            if !g.is_finite() {
                continue;
            }
            let (end, drift) =
                verify::rigid_squeeze::static_check(&part, &gripper, x, theta, &opts);
            assert!(
                end.at_rest && !end.escaped,
                "{name} at ({x}, {theta}): {end:?}"
            );
            // Against the simulated geometry (point fingers as balls of 1e-4 D) within the
            // engine-fault threshold, and against the point fingers' G within the
            // checker's plate tolerance.
            assert!(
                end.plate_minus_g.abs() <= 1e-4 * d && end.penetration <= 1e-4 * d,
                "{name} at ({x}, {theta}): {end:?}"
            );
            assert!(
                (end.g - g).abs() <= 1e-3 * d,
                "{name} at ({x}, {theta}): plates at {} for G = {g} ({:.2e} D)",
                end.g,
                (end.g - g) / d
            );
            assert!(
                drift <= 1e-9 * d,
                "{name}: a plate left its line by {drift}"
            );
            checked += 1;
        }
        assert!(checked >= 8, "{name}: only {checked} poses hold the part");
    }
}

/// Every funnel start of every bundled part ends at its basin's minimum.
#[test]
fn funnel_starts_end_at_their_minimum_on_every_bundled_part() {
    let opts = VerifyOptions {
        starts: 2,
        ..Default::default()
    };
    for name in names() {
        let (r, s) = analysed(name);
        let run = verify::verify(&r, &s, &opts, &|_, _| {}).unwrap();
        let funnel: Vec<_> = run
            .report
            .squeezes
            .iter()
            .filter(|q| q.start_kind == StartKind::Funnel)
            .collect();
        assert!(!funnel.is_empty(), "{name}: no funnel start");
        for q in funnel {
            assert!(q.ok && !q.escaped, "{name}: {q:?}");
        }
        eprintln!("{name}: {}", run.report.summary_text(&r));
    }
}

/// The checker calls a squeeze that reaches the true minimum a miss when the report's
/// minimum is moved away from it (10 times the V tolerance), and only those squeezes.
#[test]
fn a_shifted_prediction_is_a_miss() {
    let (r, s) = analysed("convex39");
    let opts = VerifyOptions {
        starts: 2,
        basins: Some(3),
        ..Default::default()
    };
    let run = verify::verify(&r, &s, &opts, &|_, _| {}).unwrap();
    assert!(run.report.squeezes.iter().all(|q| q.ok), "{:?}", run.report);
    let mut wrong = r.clone();
    let b = 0;
    assert_eq!(wrong.basins[b].bottom, formcage::analysis::Bottom::V);
    wrong.basins[b].min.x += 1e-2 * r.part.diameter();
    let judged = verify::judge_all(&wrong, &r.part, &r.gripper, &run.starts, &run.ends);
    let mut misses = 0;
    for (q, s) in judged.iter().zip(&run.starts) {
        if s.basin == b && s.kind == StartKind::Funnel {
            assert!(!q.ok, "{q:?}");
            misses += 1;
        } else if s.kind == StartKind::Funnel {
            assert!(q.ok, "{q:?}");
        }
    }
    assert!(misses > 0);
    assert!(verify::check::summarize(&judged).ok < run.report.summary.ok);
}

/// A basin whose report squeezes reached copies of its minimum lets the part rest at any
/// of them: with the report's minimum turned 10 degrees away (x and G kept), the funnel
/// squeezes that reach the true minimum are misses, unless the basin is marked as having
/// copies (a squeeze at a copy), when the turn is not checked but the rest pose's exact G
/// still is; moved in x as well, they are misses again.
#[test]
fn a_basin_with_copies_accepts_a_rest_at_another_turn() {
    let (r, s) = analysed("convex39");
    let opts = VerifyOptions {
        starts: 2,
        basins: Some(1),
        ..Default::default()
    };
    let run = verify::verify(&r, &s, &opts, &|_, _| {}).unwrap();
    assert!(run.report.squeezes.iter().all(|q| q.ok), "{:?}", run.report);
    let b = 0;
    let funnel = |rep: &Report| {
        let judged = verify::judge_all(rep, &r.part, &r.gripper, &run.starts, &run.ends);
        judged
            .iter()
            .zip(&run.starts)
            .filter(|(_, st)| st.basin == b && st.kind == StartKind::Funnel)
            .map(|(q, _)| q.ok)
            .collect::<Vec<_>>()
    };
    let mut turned = r.clone();
    turned.basins[b].min.theta += 10f64.to_radians();
    let oks = funnel(&turned);
    assert!(!oks.is_empty() && oks.iter().all(|ok| !ok), "{oks:?}");
    assert!(!turned.basins[b].squeeze.is_empty());
    turned.basins[b].squeeze[0].copy = true;
    let oks = funnel(&turned);
    assert!(oks.iter().all(|&ok| ok), "{oks:?}");
    turned.basins[b].min.x += 1e-2 * r.part.diameter();
    let oks = funnel(&turned);
    assert!(oks.iter().all(|ok| !ok), "{oks:?}");
}

/// One seed gives one verify.json, through `verify --report` on an analysis folder; another
/// seed other starts.
#[test]
fn same_seed_same_verify_json() {
    let tmp = tempfile::tempdir().unwrap();
    let (part, gripper, surface) = bundled_surface("five_edge", GRID.0, GRID.1);
    let dir = tmp.path().join("a");
    formcage::pipeline::analyze_job(
        &part,
        &gripper,
        &surface.axes,
        formcage::pipeline::SurfaceSource::Reuse(surface.clone(), None),
        &AnalyzeOptions::default(),
        &dir,
    )
    .unwrap();
    let ev = formcage::eval::Evaluator::cpu();
    let opts = VerifyOptions {
        starts: 2,
        seed: 7,
        basins: Some(3),
        ..Default::default()
    };
    let read = |out: &std::path::Path| {
        std::fs::read(out.join(formcage::output::names::VERIFY_JSON)).unwrap()
    };
    let mut files = vec![];
    for (k, seed) in [7, 7, 8].into_iter().enumerate() {
        let out = tmp.path().join(format!("v{k}"));
        let o = VerifyOptions { seed, ..opts };
        let (_, run, _) =
            formcage::pipeline::verify_report_job(&ev, &dir, &o, &|_, _| {}, &out).unwrap();
        assert_eq!(run.report.schema_version, 2);
        files.push(read(&out));
    }
    assert_eq!(files[0], files[1]);
    assert_ne!(files[0], files[2]);
    let v: serde_json::Value = serde_json::from_slice(&files[0]).unwrap();
    for key in ["schema_version", "engine", "squeezes", "summary"] {
        assert!(v.get(key).is_some(), "verify.json lacks {key}");
    }
    let q = &v["squeezes"][0];
    for key in [
        "basin",
        "start_kind",
        "start",
        "end",
        "predicted",
        "ok",
        "escaped",
        "contacts",
        "steps",
    ] {
        assert!(q.get(key).is_some(), "a squeeze lacks {key}");
    }
}

/// `verify --report` refuses a report.json edited out of agreement with itself, naming the
/// basin and the field; the report as analyze wrote it is read back unchanged.
#[test]
fn a_tampered_report_is_refused_naming_the_field() {
    let (r, _) = analysed("concave");
    let d = tempfile::tempdir().unwrap();
    let write = |rep: &Report| {
        let f = std::fs::File::create(d.path().join("report.json")).unwrap();
        serde_json::to_writer(f, rep).unwrap();
        verify::read_report(d.path())
    };
    assert_eq!(write(&r).unwrap().basins.len(), r.basins.len());
    let refused = |edit: &dyn Fn(&mut Report), needle: &str| {
        let mut t = r.clone();
        edit(&mut t);
        let e = write(&t).unwrap_err().to_string();
        assert!(e.contains(needle), "{needle}: {e}");
    };
    refused(
        &|t| t.basins[0].capture_level = -5.0,
        "basin 0: funnel_level",
    );
    refused(
        &|t| t.basins[0].funnel_level = t.basins[0].capture_level + 1.0,
        "above capture_level",
    );
    refused(
        &|t| t.basins[1].grid_min.i = 99_999,
        "basin 1: grid_min (99999",
    );
    refused(&|t| t.schema_version = 7, "schema_version 7");
    refused(
        &|t| {
            let b = &mut t.basins[0].cage.bbox;
            std::mem::swap(&mut b.x_min, &mut b.x_max);
        },
        "inverted",
    );
    refused(&|t| t.basins[0].cage.id = 1_000, "names no stored outline");
    let (other, _) = analysed("triangle");
    refused(
        &|t| t.part = other.part.clone(),
        "the part, the gripper or the minimum",
    );
}
