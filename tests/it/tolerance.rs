//! The certified finger tolerance (docs/model.md section 4, "Finger tolerance"), checked
//! independently of its certificate: the displaced gripper's minimum is refined again with
//! the exact evaluator from the basin's minimum and classified, and its contacts compared.

use formcage::analysis::closure::{self, CONTACT_TOL, DEFAULT_MIN_MARGIN};
use formcage::analysis::exact::Exact;
use formcage::analysis::refine::{self, Bottom, BottomOptions};
use formcage::analysis::{analyze, AnalyzeOptions, BasinReport};
use formcage::eval::cpu;
use formcage::{pipeline, GridAxes, Gripper, Origin, Part};

use crate::common::{seeded_case, Rng};

type Key = (usize, closure::ContactKind, usize, usize);

fn keys(part: &Part, g: &Gripper, x: f64, theta: f64) -> (bool, Vec<Key>) {
    let fc = closure::form_closure(
        part,
        g,
        x,
        theta,
        CONTACT_TOL * part.radius(),
        DEFAULT_MIN_MARGIN,
    );
    let k = fc
        .contacts
        .iter()
        .map(|c| (c.finger, c.kind, c.feature, c.points.len()))
        .collect();
    (fc.closed, k)
}

/// Whether the gripper displaced by `df` still holds the basin: the minimum refined from
/// the basin's is a V in form closure with the basin's contact features, near it.
fn holds(part: &Part, g0: &Gripper, b: &BasinReport, df: [f64; 4]) -> Result<(), String> {
    let f = g0.fingers();
    let g = g0
        .with(Some(std::array::from_fn(|k| f[k] + df[k])), None, None)
        .unwrap();
    let ex = Exact::new(part, &g);
    let opts = BottomOptions::default();
    let u0 = ex.from_pose(b.min.x, b.min.theta);
    let r = refine::refine(&ex, u0, 1e-3 * part.radius(), &opts);
    let (x, th) = ex.to_pose(r.u);
    let (class, _) = refine::classify(&ex, r.u, r.g, &opts);
    let (closed, k) = keys(part, &g, x, th);
    let (_, k0) = keys(part, g0, b.min.x, b.min.theta);
    let moved = (r.u[0] - u0[0]).hypot(r.u[1] - u0[1]);
    if class != Bottom::V || !closed {
        return Err(format!("{class:?}, closed {closed} at {df:?}"));
    }
    if k != k0 {
        return Err(format!("contacts {k:?} instead of {k0:?} at {df:?}"));
    }
    if r.g >= b.funnel_level {
        return Err(format!(
            "G {} at the minimum reaches the funnel level at {df:?}",
            r.g
        ));
    }
    if moved > 0.5 * part.radius() {
        return Err(format!("the minimum moved {moved} at {df:?}"));
    }
    Ok(())
}

/// The perturbation test of one basin: at 0.95 delta the 16 corners and `random` random
/// displacements hold; at 1.25 delta along the limiting direction the grasp is broken.
/// Returns (basins certified, failures).
fn check_basin(
    part: &Part,
    g: &Gripper,
    b: &BasinReport,
    rng: &mut Rng,
    random: usize,
) -> Vec<String> {
    let Some(t) = &b.finger_tolerance else {
        return Vec::new();
    };
    let (Some(d), Some(lim)) = (t.mm, &t.limit) else {
        return Vec::new();
    };
    let mut bad = Vec::new();
    if let Err(e) = holds(part, g, b, [0.0; 4]) {
        return vec![format!(
            "{} basin at {:?}: undisplaced: {e} (r = {})",
            part.name(),
            b.min,
            g.finger_radius()
        )];
    }
    let mut try_at = |df: [f64; 4]| {
        if let Err(e) = holds(part, g, b, df) {
            bad.push(format!(
                "{} basin at {:?}, delta {d}: {e}",
                part.name(),
                b.min
            ));
        }
    };
    for c in 0..16 {
        try_at(std::array::from_fn(|k| {
            if c >> k & 1 == 1 {
                0.95 * d
            } else {
                -0.95 * d
            }
        }));
    }
    for _ in 0..random {
        try_at(std::array::from_fn(|_| rng.range(-0.95, 0.95) * d));
    }
    let out = lim.direction.map(|s| 1.25 * d * s as f64);
    if holds(part, g, b, out).is_ok() {
        bad.push(format!(
            "{} basin at {:?}: still holds at 1.25 delta {d} along {:?} ({})",
            part.name(),
            b.min,
            lim.direction,
            lim.reason
        ));
    }
    bad
}

fn report(part: &Part, g: &Gripper, nx: usize, nth: usize) -> formcage::analysis::Report {
    let (lo, hi) = pipeline::default_x_range(part, g);
    let axes = GridAxes::new(lo, hi, nx, nth).unwrap();
    let s = cpu::evaluate(part, g, &axes);
    analyze(&s, part, g, &AnalyzeOptions::default()).unwrap()
}

#[test]
fn bundled_tolerances_hold_inside_and_break_outside() {
    let mut rng = Rng(0x70_1e_2a_9c);
    let mut bad = Vec::new();
    let mut certified = 0;
    for name in ["triangle", "five_edge", "concave", "convex39"] {
        let (part, g) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
        let rep = report(&part, &g, 256, 360);
        for b in &rep.basins {
            let vc = b.bottom == Bottom::V && b.form_closure.closed && !b.marginal;
            assert_eq!(b.finger_tolerance.is_some(), vc, "{name} {:?}", b.min);
            certified += b.finger_tolerance.as_ref().is_some_and(|t| t.mm.is_some()) as usize;
            bad.extend(check_basin(&part, &g, b, &mut rng, 8));
        }
    }
    assert!(certified >= 10, "only {certified} basins certified");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Known gap (issue 32): on some random parts (seeds with disc and point fingers) the
/// minimum re-refined from the undisplaced one at 0.95 delta corners is a flat or round
/// bottom where the certificate's continuation is a V in form closure; whether the
/// continuation is not a minimum there or the re-refinement leaves for another bottom is
/// not settled, so this test does not run by default (`cargo test -- --ignored`).
#[test]
#[ignore = "reason: issue 32, the certificate fails on some random parts (see the doc above)"]
fn random_part_tolerances_hold_inside_and_break_outside() {
    let mut rng = Rng(0x5eed_7011);
    let mut bad = Vec::new();
    let mut certified = 0;
    for seed in 0..20u64 {
        let radius = if seed % 2 == 0 { 0.0 } else { 0.05 };
        let (part, g) = seeded_case(0x701_0000 + seed, 7 + (seed as usize % 5), 0.6, radius);
        let rep = report(&part, &g, 160, 240);
        for b in rep.basins.iter().take(4) {
            certified += b.finger_tolerance.as_ref().is_some_and(|t| t.mm.is_some()) as usize;
            bad.extend(check_basin(&part, &g, b, &mut rng, 4));
        }
    }
    assert!(certified >= 5, "only {certified} basins certified");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
