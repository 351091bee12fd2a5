//! `verify` on concave parts with spikes, notches and vertices on finger lines (stars of 5
//! to 8 points, a notched arrow head, a comb): every funnel squeeze ends at its basin's
//! minimum and no end state is an engine fault; a deliberately broken engine (a needle
//! thin shaft, no CCD) is caught by the end-state check; a shallow V is squeezed all the
//! way down.

use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::model::shapes;
use formcage::verify::{self, Ending, EngineOptions, StartKind, VerifyOptions};
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Stroke};

const GRID: (usize, usize) = pipeline::COARSE_GRID;

/// The constructed parts, each with point fingers at +-`f` on both plates.
fn parts() -> Vec<(Part, f64)> {
    let mut v: Vec<(Part, f64)> = (5..=8).map(|p| (shapes::star(p, 20.0), 6.0)).collect();
    v.push((shapes::notched_arrow(), 6.0));
    v.push((shapes::comb(6), 15.0));
    v
}

fn gripper(f: f64) -> Gripper {
    Gripper::new([-f, f, -f, f], 0.0, Stroke::default()).unwrap()
}

fn verified(part: &Part, g: &Gripper, opts: &VerifyOptions) -> verify::VerifyRun {
    let (lo, hi) = pipeline::default_x_range(part, g);
    let axes = GridAxes::new(lo, hi, GRID.0, GRID.1).unwrap();
    let surface = cpu::evaluate(part, g, &axes);
    let report = analyze(&surface, part, g, &AnalyzeOptions::default()).unwrap();
    assert!(!report.basins.is_empty(), "{}: no basin", part.name());
    verify::verify(&report, &surface, opts, &|_, _| {}).unwrap()
}

#[test]
fn funnel_squeezes_end_at_their_minimum_on_concave_parts() {
    let opts = VerifyOptions {
        starts: 2,
        basins: Some(8),
        ..Default::default()
    };
    for (part, f) in parts() {
        let run = verified(&part, &gripper(f), &opts);
        let s = &run.report.summary;
        assert_eq!(s.engine_faults, 0, "{}: {s:?}", part.name());
        for q in &run.report.squeezes {
            if q.start_kind == StartKind::Funnel {
                assert!(q.ok, "{}: {q:?}", part.name());
            }
        }
        assert!(
            s.worst_penetration <= 1e-4 * part.diameter(),
            "{}: {s:?}",
            part.name()
        );
    }
}

/// A needle-thin shaft without CCD lets the star's arms through the pegs (the engine
/// as it was): the end-state check calls those ends engine faults, and none is ok.
#[test]
fn a_thin_shaft_without_ccd_is_caught_as_an_engine_fault() {
    let part = shapes::star(6, 20.0);
    let g = gripper(6.0);
    let opts = VerifyOptions {
        starts: 4,
        basins: Some(12),
        engine: EngineOptions {
            point_radius: 1e-6,
            ccd: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let run = verified(&part, &g, &opts);
    let faults: Vec<_> = run
        .report
        .squeezes
        .iter()
        .filter(|q| q.ended == Ending::EngineFault)
        .collect();
    assert!(!faults.is_empty(), "{:?}", run.report.summary);
    for q in faults {
        assert!(!q.ok, "{q:?}");
        assert!(
            q.penetration > 1e-4 * part.diameter()
                || q.plate_minus_g.abs() > 1e-4 * part.diameter(),
            "{q:?}"
        );
    }
}

/// A 100 x 30 block whose top is a V notch of slope 0.005, between point fingers at +-20:
/// G(x) = const + 0.005 (20 + |x|) near theta = 0. From 0.2 D off the minimum the
/// squeeze ends at it (the engine slows on the slope; the rest check shakes it on).
#[test]
fn a_shallow_v_is_squeezed_to_its_minimum() {
    let s = 0.005;
    let v = [
        [-50.0, 0.0],
        [50.0, 0.0],
        [50.0, 30.0 + 50.0 * s],
        [0.0, 30.0],
        [-50.0, 30.0 + 50.0 * s],
    ];
    let part = Part::from_vertices("shallow-v", "mm", &v, Origin::Centroid).unwrap();
    let g = gripper(20.0);
    let d = part.diameter();
    let x0 = 0.2 * d;
    let end = verify::rigid_squeeze::squeeze(&part, &g, x0, 0.0, &EngineOptions::default(), 0);
    assert!(end.at_rest, "{end:?}");
    // The minimum: x = 0 less the centroid's offset (the notch is symmetric: 0), theta 0.
    assert!(end.x.abs() <= 1e-3 * d, "{end:?}");
    assert!(end.theta.abs() <= 0.1f64.to_radians(), "{end:?}");
    assert!(end.penetration <= 1e-4 * d, "{end:?}");
}
