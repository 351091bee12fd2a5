//! Algorithm 1 (adjust) on the bundled flat-bottom example and its stopping rules.

use formcage::design::adjust::{adjust, AdjustOptions};
use formcage::design::FingerLimits;
use formcage::pipeline::{self, BackendChoice};
use formcage::Origin;

fn opts() -> AdjustOptions {
    AdjustOptions {
        nx: 160,
        ntheta: 240,
        backend: BackendChoice::Cpu,
        ..Default::default()
    }
}

#[test]
fn adjust_turns_the_flat_bottom_rectangle_into_a_v_bottom() {
    let (part, gripper) = pipeline::bundled_part("rectangle", Origin::Centroid).unwrap();
    let (rep, before, after) = adjust(&part, &gripper, &opts(), None).unwrap();
    let init = rep.initial.as_ref().expect("the rectangle has a basin");
    assert!(
        !init.is_v_closed(),
        "the bundled rectangle should start without form closure: {init:?}"
    );
    assert_ne!(init.bottom, "v");
    assert!(rep.outcome.starts_with("V-bottom"), "{}", rep.outcome);
    let last = rep.steps.last().unwrap();
    assert!(last.v_bottom && last.deepest.as_ref().unwrap().is_v_closed());
    let result = rep.result.as_ref().unwrap();
    assert_eq!(result.fingers, last.fingers);
    // Every step brings the fingers of a plate closer (or keeps them) and opens the plates.
    let spread = |f: &[f64; 4]| ((f[1] - f[0]).abs(), (f[3] - f[2]).abs());
    let mut prev = spread(&gripper.fingers);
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
    assert_eq!(after.gripper.fingers, result.fingers);
    assert_eq!(before.gripper.fingers, gripper.fingers);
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
    let (rep, _, _) = adjust(&part, &gripper, &o, None).unwrap();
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
    let (rep, _, after) = adjust(&part, &gripper, &opts(), None).unwrap();
    assert!(rep.outcome.starts_with("already"), "{}", rep.outcome);
    assert!(rep.steps.is_empty() && after.is_none());
    assert_eq!(rep.result.unwrap().fingers, gripper.fingers);
}
