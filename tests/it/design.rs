//! Algorithm 1 (adjust) on the bundled flat-bottom example and its stopping rules.

use formcage::design::adjust::{adjust, AdjustOptions};
use formcage::design::FingerLimits;
use formcage::pipeline;
use formcage::{Evaluator, Origin};

fn opts() -> AdjustOptions {
    AdjustOptions {
        nx: 160,
        ntheta: 240,
        ..Default::default()
    }
}

#[test]
fn adjust_turns_the_flat_bottom_rectangle_into_a_v_bottom() {
    let (part, gripper) = pipeline::bundled_part("rectangle", Origin::Centroid).unwrap();
    let (rep, before, after) = adjust(&Evaluator::cpu(), &part, &gripper, &opts(), None).unwrap();
    let init = rep.initial.as_ref().expect("the rectangle has a basin");
    assert!(
        !init.is_v_closed(),
        "the bundled rectangle should start without form closure: {init:?}"
    );
    assert_ne!(init.bottom, formcage::analysis::Bottom::V);
    assert!(rep.outcome.starts_with("V-bottom"), "{}", rep.outcome);
    let last = rep.steps.last().unwrap();
    assert!(last.v_bottom && last.deepest.as_ref().unwrap().is_v_closed());
    let result = rep.result.as_ref().unwrap();
    assert_eq!(result.fingers(), last.fingers);
    // Every step brings the fingers of a plate closer (or keeps them) and opens the plates.
    let spread = |f: &[f64; 4]| ((f[1] - f[0]).abs(), (f[3] - f[2]).abs());
    let mut prev = spread(&gripper.fingers());
    let mut open = -1.0;
    for s in &rep.steps {
        let now = spread(&s.fingers);
        assert!(
            now.0 <= prev.0 + 1e-9 && now.1 <= prev.1 + 1e-9,
            "fingers moved apart at step {}",
            s.step
        );
        assert!(s.opening > open);
        prev = now;
        open = s.opening;
    }
    // The after-analysis is of the gripper found.
    let after = after.unwrap();
    assert_eq!(after.gripper.fingers(), result.fingers());
    assert_eq!(before.gripper.fingers(), gripper.fingers());
}

#[test]
fn adjust_stops_plainly_when_no_placement_is_left() {
    let (part, gripper) = pipeline::bundled_part("rectangle", Origin::Centroid).unwrap();
    let o = AdjustOptions {
        limits: FingerLimits {
            min_spacing: 16.9,
            ..Default::default()
        },
        ..opts()
    };
    let (rep, _, _) = adjust(&Evaluator::cpu(), &part, &gripper, &o, None).unwrap();
    assert!(rep.result.is_none());
    assert!(
        rep.outcome.starts_with("no placement left"),
        "{}",
        rep.outcome
    );
    assert!(rep.outcome.contains("minimum spacing"), "{}", rep.outcome);
}

#[test]
fn adjust_leaves_a_v_bottom_alone() {
    let (part, gripper) = pipeline::bundled_part("triangle", Origin::Centroid).unwrap();
    let (rep, _, after) = adjust(&Evaluator::cpu(), &part, &gripper, &opts(), None).unwrap();
    assert!(rep.outcome.starts_with("already"), "{}", rep.outcome);
    assert!(rep.steps.is_empty() && after.is_none());
    assert_eq!(rep.result.unwrap().fingers(), gripper.fingers());
}

mod search {
    use formcage::design::search::{design, DesignOptions, Sweep};
    use formcage::design::FingerLimits;
    use formcage::pipeline;
    use formcage::{Evaluator, Origin, Stroke};

    fn opts(spacing: Sweep) -> DesignOptions {
        DesignOptions {
            spacing,
            offset: Sweep {
                min: -2.0,
                max: 2.0,
                step: 2.0,
            },
            independent_plates: false,
            finger_radius: 0.0,
            stroke: Stroke::default(),
            limits: FingerLimits::default(),
            nx: 128,
            ntheta: 180,
            batch: 16,
            finger_tolerance: None,
        }
    }

    #[test]
    fn design_finds_a_placement_for_a_set_where_one_exists() {
        let parts: Vec<_> = ["triangle", "five_edge"]
            .iter()
            .map(|n| pipeline::bundled_part(n, Origin::Centroid).unwrap().0)
            .collect();
        let rep = design(
            &Evaluator::cpu(),
            &parts,
            &opts(Sweep {
                min: 10.0,
                max: 30.0,
                step: 5.0,
            }),
        )
        .unwrap();
        assert_eq!(rep.evaluated, 15);
        assert!(rep.found, "{}", rep.message);
        let best = rep.best().unwrap();
        assert!(best.feasible && best.parts.iter().all(|p| p.v_depth.is_some()));
        // The ranking is by the worst part's depth, best first.
        let d: Vec<f64> = rep
            .ranking
            .iter()
            .map(|&k| rep.candidates[k].worst_depth.unwrap())
            .collect();
        assert!(d.windows(2).all(|w| w[0] >= w[1]), "{d:?}");
        // Every candidate's worst depth is the least of its parts' depths.
        for &k in &rep.ranking {
            let c = &rep.candidates[k];
            let least = c
                .parts
                .iter()
                .filter_map(|p| p.v_depth)
                .fold(f64::INFINITY, f64::min);
            assert_eq!(c.worst_depth.unwrap(), least);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("objective.png");
        formcage::design::search::write_objective_plot(&rep, &p).unwrap();
        let img = image::open(&p).unwrap();
        assert_eq!((img.width(), img.height()), (900, 700));
    }

    #[test]
    fn design_says_plainly_when_no_placement_exists() {
        let parts: Vec<_> = ["triangle", "rectangle"]
            .iter()
            .map(|n| pipeline::bundled_part(n, Origin::Centroid).unwrap().0)
            .collect();
        // Fingers of a plate almost on one line cannot close anything.
        let rep = design(
            &Evaluator::cpu(),
            &parts,
            &opts(Sweep {
                min: 0.01,
                max: 0.05,
                step: 0.02,
            }),
        )
        .unwrap();
        assert!(!rep.found);
        assert!(rep.ranking.is_empty() && rep.best().is_none());
        assert!(rep.message.starts_with("no placement"), "{}", rep.message);
    }
}

#[test]
fn adjust_respects_each_plates_slide() {
    let (part, gripper) = pipeline::bundled_part("rectangle", Origin::Centroid).unwrap();
    // The lower plate's fingers may not move inside [-8.6, 8.6]: the first slide fails.
    let o = AdjustOptions {
        limits: FingerLimits {
            lower: (-8.6, -8.4),
            ..Default::default()
        },
        ..opts()
    };
    let (rep, _, _) = adjust(&Evaluator::cpu(), &part, &gripper, &o, None).unwrap();
    assert!(rep.result.is_none(), "{}", rep.outcome);
    assert!(
        rep.outcome.contains("lower plate's range"),
        "{}",
        rep.outcome
    );
    assert!(FingerLimits::default()
        .check(&[-1e300, 1e300, 0.0, 0.0])
        .is_ok());
    let l = FingerLimits {
        upper: (-1.0, 1.0),
        ..Default::default()
    };
    assert!(l.check(&[-0.5, 0.5, -5.0, 5.0]).is_ok());
    assert!(l.check(&[-1.5, 0.5, 0.0, 0.0]).unwrap_err().contains("F1"));
}

/// The regression of issue 32: a 2.5 x 1 rectangle between fingers at -0.5, 0.5, -0.5, 0.5
/// (its deepest basins flat). Held at an end of its flat segment (where the refined
/// minimum of a flat bottom lies), the free fingers slid onto either side of one corner and
/// met after one opening; held at the segment's middle, two steps give a V-bottom in form
/// closure, and adjust reports its finger tolerance.
#[test]
fn adjust_holds_a_flat_bottom_at_its_middle() {
    let part = formcage::Part::from_vertices(
        "rect25",
        "mm",
        &[[-1.25, -0.5], [1.25, -0.5], [1.25, 0.5], [-1.25, 0.5]],
        Origin::Centroid,
    )
    .unwrap();
    let g = formcage::Gripper::new([-0.5, 0.5, -0.5, 0.5], 0.0, Default::default()).unwrap();
    let (rep, _, after) = adjust(
        &Evaluator::cpu(),
        &part,
        &g,
        &AdjustOptions::default(),
        None,
    )
    .unwrap();
    let init = rep.initial.as_ref().unwrap();
    assert_eq!(init.bottom, formcage::analysis::Bottom::Flat);
    assert!(rep.outcome.starts_with("V-bottom"), "{}", rep.outcome);
    assert!(after.is_some());
    let last = rep.steps.last().unwrap().deepest.as_ref().unwrap();
    let t = last.finger_tolerance.as_ref().expect("a tolerance");
    assert!(t.mm.is_some_and(|mm| mm > 0.0), "{t:?}");
}
