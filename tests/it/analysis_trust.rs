//! Answers a user can trust (the peg model, docs/model.md section 4):
//!
//! - on every basin of every bundled part and of random convex and concave parts with
//!   point and disc fingers, the bottom is `v` exactly when the analytic form-closure check
//!   closes, cliffs included (a disagreement fails the test);
//! - the basin list is stable across grids: every basin deeper than 1e-3 rho that the grid
//!   resolves (not flagged `narrow`) at n_x x n_theta is found again at 2x and 4x the
//!   resolution, with the same bottom class and closure;
//! - the basin cap applies to distinct exact minima;
//! - every squeeze ends at a reported minimum or says why;
//! - pose pictures mark shaft contacts.
//!
//! The contact model itself is tested in `analysis_contacts.rs`.

use crate::common::{
    axes_for, bundled_surface, random_case, star, Rng, BUNDLED_PARTS, BUNDLED_WITHOUT_RECTANGLE,
};
use formcage::analysis::{analyze, AnalyzeOptions, BasinReport, Bottom, ContactKind, Report};
use formcage::eval::cpu;
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Stroke};

const TAU: f64 = std::f64::consts::TAU;

/// Two basins are the same when their exact minima are within 1e-4 rho in (x, rho theta);
/// or when both are flat at one level (a flat bottom refines to different points of it);
/// or when both are round within 1e-2 rho and 1e-5 rho in G (a round bottom is flat to
/// first order in one direction, so its minimum is located only to the square root of
/// the refinement's precision in G along it).
fn same_place(a: &BasinReport, b: &BasinReport, rho: f64) -> bool {
    let dt = (a.min.theta - b.min.theta).rem_euclid(TAU);
    let d = (a.min.x - b.min.x).hypot(rho * dt.min(TAU - dt));
    let dg = (a.min.g - b.min.g).abs();
    d <= 1e-4 * rho
        || (a.bottom == Bottom::Flat && b.bottom == Bottom::Flat && dg <= 1e-6 * rho)
        || (a.bottom == Bottom::Round
            && b.bottom == Bottom::Round
            && d <= 1e-2 * rho
            && dg <= 1e-5 * rho)
}

/// Whether `r` reports the basin `b` (another grid's): one at its place (`same_place`) with
/// the same bottom and closure.
fn reports(r: &Report, b: &BasinReport) -> bool {
    let rho = r.part.radius();
    r.basins.iter().any(|q| {
        same_place(b, q, rho)
            && q.bottom == b.bottom
            && q.form_closure.closed == b.form_closure.closed
    })
}

/// Whether some finger touches the basin's minimum through its shaft.
fn on_shaft(b: &BasinReport) -> bool {
    b.form_closure
        .contacts
        .iter()
        .any(|c| c.kind == ContactKind::Shaft)
}

fn assert_agree(r: &Report, what: &str) {
    for (k, b) in r.basins.iter().enumerate() {
        assert_eq!(
            b.bottom == Bottom::V,
            b.form_closure.closed,
            "{what} basin {k}: bottom {:?} (least slope {:.3e}) but closure {} (margin {:.3e}); min {:?}; contacts {:?}; part {:?} fingers {:?} r {}",
            b.bottom,
            b.min_slope,
            b.form_closure.closed,
            b.form_closure.margin,
            b.min,
            b.form_closure.contacts,
            r.part.vertices(),
            r.gripper.fingers(),
            r.gripper.finger_radius()
        );
        assert!(!b.disagreement, "{what} basin {k}");
    }
}

/// Every resolved basin deeper than 1e-3 rho in `coarse` is in `fine` with the same class
/// and closure.
fn assert_found_again(coarse: &Report, fine: &Report, what: &str) -> usize {
    let rho = coarse.part.radius();
    let mut checked = 0;
    for b in &coarse.basins {
        if b.depth <= 1e-3 * rho || b.narrow {
            continue;
        }
        checked += 1;
        let hit = reports(fine, b);
        assert!(
            hit,
            "{what}: basin at {:?} ({:?}, closed {}, depth {:.3e}) on {} x {} is missing on {} x {}; there: {:?}",
            b.min,
            b.bottom,
            b.form_closure.closed,
            b.depth,
            coarse.grid.nx(),
            coarse.grid.ntheta(),
            fine.grid.nx(),
            fine.grid.ntheta(),
            fine.basins
                .iter()
                .map(|q| (q.min, q.bottom, q.form_closure.closed))
                .collect::<Vec<_>>()
        );
    }
    checked
}

fn bundled(name: &str, nx: usize, nt: usize) -> Report {
    let (part, gripper, s) = bundled_surface(name, nx, nt);
    let opts = AnalyzeOptions {
        squeeze_samples: 2,
        ..Default::default()
    };
    analyze(&s, &part, &gripper, &opts).unwrap()
}

/// convex39 at 256 x 360 reports every basin the 512 x 720 grid does, with the same bottom
/// and closure. The refinement without the corner solve took the grid minima of three of its
/// round basins to a V-bottom 16 grid spacings away (their `screened` reason was "copy"),
/// so 256 x 360 showed 7 of the 10; the corner solve, starting at a sixteenth of a
/// spacing, keeps to the basin it starts in.
#[test]
fn convex39_keeps_its_round_basins_on_the_coarse_grid() {
    let coarse = bundled("convex39", 256, 360);
    let fine = bundled("convex39", 512, 720);
    assert_agree(&coarse, "convex39 256x360");
    assert_eq!(
        coarse.basins.len(),
        fine.basins.len(),
        "{}",
        coarse.summary()
    );
    for b in &fine.basins {
        assert!(
            reports(&coarse, b),
            "basin at {:?} ({:?}) missing on 256 x 360:\n{}",
            b.min,
            b.bottom,
            coarse.summary()
        );
    }
}

/// The acceptance: at 512 x 720 every bundled part reports at least every basin
/// that 128 x 180 reports, and on both grids every basin's `v` equals its closure.
#[test]
fn bundled_parts_agree_and_keep_their_basins_on_finer_grids() {
    for name in BUNDLED_PARTS {
        let coarse = bundled(name, 128, 180);
        let fine = bundled(name, 512, 720);
        assert_agree(&coarse, &format!("{name} 128x180"));
        assert_agree(&fine, &format!("{name} 512x720"));
        for b in &coarse.basins {
            assert!(
                reports(&fine, b),
                "{name}: basin at {:?} lost at 512 x 720",
                b.min
            );
        }
        assert_eq!(fine.omitted_basins, 0, "{name}");
    }
}

/// The bundled parts' cliff cases: the triangle's V-bottoms with a finger on its slip-off
/// line and the concave part's edge upright on a finger's line hold through shaft
/// contacts; the concave part's upright-edge corner is round (the part can turn about the
/// notch contact, the top corner ducking under the finger's tip) and not closed.
#[test]
fn cliff_minima_on_the_bundled_parts() {
    let tri = bundled("triangle", 256, 360);
    let with_shaft = tri
        .basins
        .iter()
        .filter(|b| b.bottom == Bottom::V && on_shaft(b))
        .count();
    assert!(with_shaft >= 4, "{}", tri.summary());
    let con = bundled("concave", 256, 360);
    let corner = con
        .basins
        .iter()
        .find(|b| {
            (b.min.theta.abs() - std::f64::consts::PI).abs() < 1e-9 || b.min.theta.abs() < 1e-9
        })
        .expect("a basin with an edge upright on a finger line");
    assert!(corner
        .form_closure
        .contacts
        .iter()
        .any(|c| c.kind == ContactKind::Shaft));
    assert_eq!(corner.bottom, Bottom::Round, "{}", con.summary());
    assert!(!corner.form_closure.closed);
}

/// Random case `t` of the trust tests: odd t concave (rmin 0.45), t % 4 in 2..4 disc
/// fingers (radius 0.06), 5 + t % n_mod vertices, unit scale.
fn mixed_case(rng: &mut Rng, t: usize, n_mod: usize) -> (Part, Gripper) {
    let concave = t % 2 == 1;
    let radius = if t % 4 >= 2 { 0.06 } else { 0.0 };
    random_case(
        rng,
        5 + (t % n_mod),
        if concave { 0.45 } else { 1.0 },
        1.0,
        radius,
    )
}

/// 200 random parts (convex and concave, point and disc fingers): no basin where the bottom
/// class and the analytic check disagree.
#[test]
fn random_parts_v_equals_form_closure() {
    let mut rng = Rng(2026);
    let (mut basins, mut v, mut shaft) = (0, 0, 0);
    for t in 0..200 {
        let (p, g) = mixed_case(&mut rng, t, 9);
        let axes = axes_for(&p, &g, 64, 96);
        let s = cpu::evaluate(&p, &g, &axes);
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            ..Default::default()
        };
        let r = analyze(&s, &p, &g, &opts).unwrap();
        assert_agree(&r, &format!("random part {t}"));
        basins += r.basins.len();
        v += r.basins.iter().filter(|b| b.bottom == Bottom::V).count();
        shaft += r.basins.iter().filter(|b| on_shaft(b)).count();
    }
    eprintln!("{basins} basins, {v} v-bottoms, {shaft} with shaft contacts");
    // Not a vacuous pass: many basins, many of each kind, cliffs among them.
    assert!(
        basins > 800 && v > 200 && shaft > 50,
        "{basins} {v} {shaft}"
    );
}

/// Random parts at n, 2n and 4n: every resolved basin deeper than 1e-3 rho comes back.
#[test]
fn basins_are_found_again_on_finer_grids() {
    let mut rng = Rng(77);
    let mut checked = 0;
    for t in 0..16 {
        let (p, g) = mixed_case(&mut rng, t, 7);
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            ..Default::default()
        };
        let reps: Vec<Report> = [1usize, 2, 4]
            .iter()
            .map(|&m| {
                let axes = axes_for(&p, &g, 64 * m, 96 * m);
                analyze(&cpu::evaluate(&p, &g, &axes), &p, &g, &opts).unwrap()
            })
            .collect();
        for r in &reps {
            assert_agree(r, &format!("part {t}"));
        }
        checked += assert_found_again(&reps[0], &reps[1], &format!("part {t} x2"));
        checked += assert_found_again(&reps[0], &reps[2], &format!("part {t} x4"));
    }
    assert!(checked > 60, "only {checked} basins checked");
}

/// The case: a random convex 6-gon with fingers at +-0.45 of its radius. At
/// 128 x 180 and at 512 x 720 (where a cap on grid copies would lose them all) the
/// V-bottoms in form closure are reported.
#[test]
fn hexagon_keeps_its_form_closure_grasps_at_the_default_grid() {
    let mut rng = Rng(6);
    let p = star(&mut rng, 6, 1.0, 1.0);
    let l = 0.45 * p.radius();
    let g = Gripper::new([-l, l, -l, l], 0.0, Stroke::default()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&p, &g);
    let run = |nx, nt| {
        let axes = GridAxes::new(lo, hi, nx, nt).unwrap();
        analyze(
            &cpu::evaluate(&p, &g, &axes),
            &p,
            &g,
            &AnalyzeOptions::default(),
        )
        .unwrap()
    };
    let coarse = run(128, 180);
    let fine = run(512, 720);
    assert_agree(&coarse, "hexagon 128");
    assert_agree(&fine, "hexagon 512");
    let closed = |r: &Report| r.basins.iter().filter(|b| b.form_closure.closed).count();
    assert!(closed(&coarse) > 0, "{}", coarse.summary());
    assert!(
        closed(&fine) >= closed(&coarse),
        "{}\n{}",
        coarse.summary(),
        fine.summary()
    );
    assert_found_again(&coarse, &fine, "hexagon");
}

/// The cap counts distinct exact minima: the kept ones are the deepest of the full list
/// and `omitted` lists the rest.
#[test]
fn basin_cap_applies_to_distinct_minima() {
    let full = bundled("five_edge", 512, 720);
    assert!(full.basins.len() > 4);
    let (part, gripper) = pipeline::bundled_part("five_edge", Origin::Centroid).unwrap();
    let axes = full.grid;
    let s = cpu::evaluate(&part, &gripper, &axes);
    let opts = AnalyzeOptions {
        squeeze_samples: 2,
        max_basins: 3,
        ..Default::default()
    };
    let capped = analyze(&s, &part, &gripper, &opts).unwrap();
    assert_eq!(capped.basins.len(), 3);
    assert_eq!(capped.omitted_basins, full.basins.len() - 3);
    assert_eq!(capped.omitted.len(), capped.omitted_basins);
    let rho = part.radius();
    for (a, b) in capped.basins.iter().zip(&full.basins) {
        assert!(same_place(a, b, rho));
    }
    for o in &capped.omitted {
        assert!(o.depth <= capped.basins[2].depth + 1e-12);
    }
}

/// Every squeeze ends at a reported minimum or gives a reason.
#[test]
fn every_squeeze_ends_at_a_basin_or_says_why() {
    for name in BUNDLED_WITHOUT_RECTANGLE {
        let r = bundled(name, 256, 360);
        for b in &r.basins {
            for run in &b.squeeze {
                assert!(run.end.g <= run.start.g);
                assert!(
                    run.reached.is_some() != run.reason.is_some(),
                    "{name}: {run:?}"
                );
            }
        }
    }
}

/// A regular 10,000-gon held by discs: G's minima lie one facet apart all along its
/// crease, their G equal to the last bits, and the grid's basins merge them (the barrier
/// between two is about 1e-7, far below the persistence tolerance). Each squeeze settles
/// at the one nearest its start: the report counts it as reaching the basin, at a copy
/// of its minimum (same cage, the same level within 1e-8 rho), not as a miss (before,
/// every squeeze of this part was reported as ending at no basin).
#[test]
fn squeezes_on_a_regular_polygon_reach_copies_of_its_minimum() {
    let part = formcage::model::shapes::regular(10_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 1.0, Stroke::default()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &g);
    let s = cpu::evaluate(&part, &g, &GridAxes::new(lo, hi, 256, 360).unwrap());
    let r = analyze(&s, &part, &g, &AnalyzeOptions::default()).unwrap();
    assert_eq!(r.basins.len(), 1, "{}", r.summary());
    let b = &r.basins[0];
    let rho = part.radius();
    assert!(b.squeeze.len() >= 4);
    let mut copies = 0;
    for run in &b.squeeze {
        assert_eq!(run.reached, Some(0), "{run:?}");
        assert!(run.reason.is_none(), "{run:?}");
        assert!((run.end.g - b.min.g).abs() <= 1e-8 * rho, "{run:?}");
        copies += run.copy as usize;
    }
    assert!(copies >= 1, "no squeeze ended at a copy: {:?}", b.squeeze);
    assert!(
        r.summary().contains("at a copy at its level"),
        "{}",
        r.summary()
    );
}

/// Funnel levels of merged basins come from the sweep's events: two grid copies of one
/// minimum do not end each other's funnel.
#[test]
fn funnel_levels_ignore_merges_between_copies() {
    use formcage::analysis::basins::{funnel_levels, SweepEvent};
    let events = vec![
        SweepEvent::Merge {
            level: 1.0,
            a: 0,
            b: 1,
        },
        SweepEvent::Merge {
            level: 2.0,
            a: 0,
            b: 2,
        },
        SweepEvent::Merge {
            level: 2.5,
            a: 3,
            b: 0,
        },
        SweepEvent::Escape { level: 3.0, a: 3 },
    ];
    // Basins 0 and 1 are copies of group 0; basin 2 is group 1; basin 3 an artifact.
    let f = funnel_levels(&events, &[Some(0), Some(0), Some(1), None], 2);
    assert_eq!(f, vec![Some(2.0), Some(2.0)]);
    // Alone, a group's funnel ends at the escape.
    let f = funnel_levels(&events, &[Some(0), Some(0), Some(0), None], 1);
    assert_eq!(f, vec![Some(3.0)]);
}

/// pose pictures draw every finger's shaft and mark each shaft contact in orange.
#[test]
fn pose_pictures_mark_shaft_contacts() {
    use formcage::output::pictures::pose_picture;
    let tri = bundled("triangle", 256, 360);
    let b = tri
        .basins
        .iter()
        .find(|b| on_shaft(b))
        .expect("a basin on a shaft");
    let img = pose_picture(
        &tri.part,
        &tri.gripper,
        (b.min.x, b.min.theta),
        None,
        None,
        300,
    );
    let orange = img.pixels().filter(|p| p.0 == [245, 140, 0, 255]).count();
    let shaft = img.pixels().filter(|p| p.0 == [90, 90, 90, 255]).count();
    assert!(orange > 20, "orange {orange}");
    assert!(shaft > 100, "shaft {shaft}");
    // The deepest basin (four tips) has no shaft contact: no orange.
    let d = &tri.basins[0];
    if !on_shaft(d) {
        let img = pose_picture(
            &tri.part,
            &tri.gripper,
            (d.min.x, d.min.theta),
            None,
            None,
            300,
        );
        assert_eq!(
            img.pixels().filter(|p| p.0 == [245, 140, 0, 255]).count(),
            0
        );
    }
}

/// Parts built to sit on cliffs: a trapezoid whose upright side can stand on a finger's
/// line, a diamond whose side vertices can lie on them, and a kite with fingers on its
/// slip-off lines. Whatever basins they have, `v` equals the closure on each, and the
/// cases between them have minima on shafts.
#[test]
fn parts_built_on_cliffs_agree() {
    let cases: Vec<(Vec<[f64; 2]>, [f64; 4])> = vec![
        (
            vec![[-1.0, -1.0], [1.0, -1.0], [1.0, 0.0], [-1.0, 1.0]],
            [-1.0, 0.5, -0.5, 0.5],
        ),
        (
            vec![[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]],
            [-1.0, 0.3, -0.3, 1.0],
        ),
        (
            vec![[0.0, -1.2], [0.7, 0.0], [0.0, 0.6], [-0.7, 0.0]],
            [-0.7, 0.2, -0.2, 0.7],
        ),
    ];
    let mut on_shafts = 0;
    for (k, (v, f)) in cases.into_iter().enumerate() {
        let p = Part::from_vertices("cliff", "mm", &v, Origin::File).unwrap();
        let g = Gripper::new(f, 0.0, Stroke::default()).unwrap();
        let (lo, hi) = pipeline::default_x_range(&p, &g);
        let axes = GridAxes::new(lo, hi, 160, 240).unwrap();
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            ..Default::default()
        };
        let r = analyze(&cpu::evaluate(&p, &g, &axes), &p, &g, &opts).unwrap();
        assert!(!r.basins.is_empty(), "case {k}");
        assert_agree(&r, &format!("cliff case {k}"));
        eprintln!("case {k}:\n{}", r.summary());
        on_shafts += r.basins.iter().filter(|b| on_shaft(b)).count();
    }
    assert!(on_shafts >= 2, "{on_shafts} basins on shafts");
}

/// Reported angles lie on the grid's own turn, even where a refinement or a squeeze
/// crossed the periodic seam (the demo part's lying basins sit next to theta = -pi).
#[test]
fn reported_angles_lie_on_the_grid_turn() {
    for name in ["convex39", "concave", "triangle"] {
        let r = bundled(name, 256, 360);
        let (lo, hi) = (r.grid.theta_0(), r.grid.theta_0() + TAU);
        for b in &r.basins {
            assert!(b.min.theta >= lo && b.min.theta < hi, "{name}: {:?}", b.min);
            for run in &b.squeeze {
                assert!(run.end.theta >= lo && run.end.theta < hi, "{name}: {run:?}");
            }
        }
        for m in &r.screened.minima {
            assert!(m.exact.theta >= lo && m.exact.theta < hi, "{name}: {m:?}");
        }
    }
}
