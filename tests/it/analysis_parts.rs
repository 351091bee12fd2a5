//! The analysis on real parts: a triangle with a known V-bottom, the rectangle squeezed
//! on its long sides (never form closure), random convex parts (the two form-closure
//! methods agree), squeezes from inside cages.

use crate::common::{axes_for, random_case, Rng, V_TRIANGLE};
use formcage::analysis::{analyze, AnalyzeOptions, Bottom};
use formcage::eval::cpu;
use formcage::{GridAxes, Gripper, Origin, Part, Stroke};

fn part(v: &[[f64; 2]]) -> Part {
    Part::from_vertices("t", "mm", v, Origin::Centroid).unwrap()
}

#[test]
fn triangle_has_a_v_bottom_in_form_closure() {
    let tri = part(&V_TRIANGLE);
    let l = 0.3;
    let g = Gripper::new([-l, l, -l, l], 0.0, Stroke::default()).unwrap();
    let axes = GridAxes::new(-1.6, 1.6, 241, 240).unwrap();
    let s = cpu::evaluate(&tri, &g, &axes);
    let r = analyze(&s, &tri, &g, &AnalyzeOptions::default()).unwrap();
    eprintln!("{}", r.summary());
    let b = &r.basins[0];
    assert_eq!(b.bottom, Bottom::V, "{}", r.summary());
    assert!(b.form_closure.closed, "{:?}", b.form_closure);
    assert_eq!(b.form_closure.contacts.len(), 4);
    assert!(!b.disagreement);
    assert!(b.min_slope > 1e-2);
    // The refined minimum is no higher than the grid's and within a cell of it.
    assert!(b.min.g <= b.grid_min.g as f64 + 1e-6);
    assert!((b.min.x - axes.x(b.grid_min.i)).abs() <= 2.0 * axes.dx());
    for run in &b.squeeze {
        assert!(run.end.g <= run.start.g);
    }
}

#[test]
fn rectangle_on_its_long_sides_is_never_form_closure() {
    let rect = part(&[[-2.0, -0.5], [2.0, -0.5], [2.0, 0.5], [-2.0, 0.5]]);
    let mut rng = Rng(7);
    for _ in 0..4 {
        let a = rng.range(0.2, 1.5);
        let b = rng.range(0.2, 1.5);
        let g = Gripper::new(
            [-a, rng.range(-0.1, 1.5), -b, rng.range(-0.1, 1.5)],
            0.0,
            Stroke::default(),
        )
        .unwrap();
        let axes = axes_for(&rect, &g, 161, 180);
        let s = cpu::evaluate(&rect, &g, &axes);
        let r = analyze(&s, &rect, &g, &AnalyzeOptions::default()).unwrap();
        eprintln!("{:?}\n{}", g.fingers(), r.summary());
        for b in &r.basins {
            // Long sides horizontal: theta near 0 or pi.
            let t = b.min.theta.rem_euclid(std::f64::consts::PI);
            if t.min(std::f64::consts::PI - t) < 0.05 {
                assert!(!b.form_closure.closed, "{:?}", b.form_closure);
                assert_ne!(b.bottom, Bottom::V);
            }
        }
    }
}

/// Over many random convex parts, every basin gets the same answer from the bottom class
/// and the analytic check (shaft contacts and cliffs included); the counts say how many
/// basins had four single-normal contacts and how many were other configurations.
fn agreement(seed: u64, radius: f64, parts: usize) -> (usize, usize, usize) {
    let mut rng = Rng(seed);
    let (mut four, mut v, mut other) = (0, 0, 0);
    for t in 0..parts {
        let (p, g) = random_case(&mut rng, 5 + (t % 9), 1.0, 1.0, radius);
        let axes = axes_for(&p, &g, 121, 144);
        let s = cpu::evaluate(&p, &g, &axes);
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            max_basins: 12,
            ..Default::default()
        };
        let r = analyze(&s, &p, &g, &opts).unwrap();
        for b in &r.basins {
            let fc = &b.form_closure;
            let n: usize = fc.contacts.iter().map(|c| c.normals.len().min(1)).sum();
            assert_eq!(
                b.bottom == Bottom::V,
                fc.closed,
                "part {t} {:?} fingers {:?} r {radius}: bottom {:?} (slope {}) closure {:?} at {:?}",
                p.vertices(),
                g.fingers(),
                b.bottom,
                b.min_slope,
                fc,
                b.min
            );
            v += (b.bottom == Bottom::V) as usize;
            if n == 4 && fc.grazing.is_empty() {
                four += 1;
            } else {
                other += 1;
            }
        }
    }
    (four, v, other)
}

#[test]
fn v_bottom_and_form_closure_agree_on_random_convex_parts() {
    let (four, v, other) = agreement(11, 0.0, 60);
    eprintln!("point fingers: {four} four-contact basins ({v} v), {other} others");
    assert!(four >= 20 && v >= 5, "too few cases: {four} {v}");
}

#[test]
fn v_bottom_and_form_closure_agree_with_disc_fingers() {
    let (four, v, other) = agreement(12, 0.08, 40);
    eprintln!("disc fingers: {four} four-contact basins ({v} v), {other} others");
    assert!(four >= 10 && v >= 3, "too few cases: {four} {v}");
}

/// A 290 x 72 bar between fingers at +-100 has no basin (it slides out along x at every
/// angle), and the report says so in its notes instead of an empty list alone.
#[test]
fn no_basin_says_why() {
    let part = formcage::Part::from_vertices(
        "bar",
        "mm",
        &[[0.0, 0.0], [290.0, 0.0], [290.0, 72.0], [0.0, 72.0]],
        formcage::Origin::Centroid,
    )
    .unwrap();
    let gripper =
        formcage::Gripper::new([-100.0, 100.0, -100.0, 100.0], 0.0, Default::default()).unwrap();
    let (lo, hi) = formcage::pipeline::default_x_range(&part, &gripper);
    let axes = formcage::GridAxes::new(lo, hi, 256, 360).unwrap();
    let s = formcage::eval::cpu::evaluate(&part, &gripper, &axes);
    let r = formcage::analysis::analyze(&s, &part, &gripper, &Default::default()).unwrap();
    assert!(r.basins.is_empty(), "{} basins", r.basins.len());
    let note = r
        .notes
        .iter()
        .find(|n| n.starts_with("no basin"))
        .expect("a note");
    assert!(
        note.contains("slides") || note.contains("pushes the part out"),
        "{note}"
    );
}
