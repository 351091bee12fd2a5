//! The identities of docs/model.md section 2 as property tests, on the reference (pointwise, to
//! 1e-9 relative) and on the fast CPU path (whole grids, to the 1e-5-of-diameter rule).

use crate::common::*;
use formcage::eval::{cpu, profile::UProfile, reference};
use formcage::{Gripper, Origin, Part, Stroke};
use proptest::prelude::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a.is_infinite() && b.is_infinite() && a.signum() == b.signum()) || (a - b).abs() <= tol
}

fn case(seed: u64, concave: bool, disc: bool) -> (Part, Gripper) {
    let mut rng = Rng(seed);
    let scale = rng.range(1.0, 30.0);
    let part = star(
        &mut rng,
        3 + (seed % 17) as usize,
        if concave { 0.35 } else { 1.0 },
        scale,
    );
    let r = if disc {
        rng.range(0.01, 0.2) * scale
    } else {
        0.0
    };
    (part.clone(), random_gripper(&mut rng, scale, r))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn scaling_scales_g(seed in 0u64..1_000_000, concave: bool, disc: bool, s in 0.05f64..20.0, x in -1.0f64..1.0, th in -4.0f64..4.0) {
        let (part, g) = case(seed, concave, disc);
        let x = x * part.radius();
        let a = reference::g(&part, &g, x, th);
        let b = reference::g(&part.scaled(s), &g.scaled(s), s * x, th);
        prop_assert!(close(s * a, b, 1e-9 * s * part.diameter()), "{} vs {}", s * a, b);
    }

    #[test]
    fn symmetric_fingers_half_turn(seed in 0u64..1_000_000, concave: bool, disc: bool, l in 0.05f64..0.9, x in -1.0f64..1.0, th in -4.0f64..4.0) {
        let (part, g0) = case(seed, concave, disc);
        let l = l * part.radius();
        let g = Gripper::new([-l, l, -l, l], g0.finger_radius(), Stroke::default()).unwrap();
        let x = x * part.radius();
        let a = reference::g(&part, &g, x, th + std::f64::consts::PI);
        let b = reference::g(&part, &g, -x, th);
        prop_assert!(close(a, b, 1e-9 * part.diameter()), "{a} vs {b}");
    }

    #[test]
    fn origin_shift_moves_x_only(seed in 0u64..1_000_000, concave: bool, disc: bool, x in -1.0f64..1.0, th in -4.0f64..4.0) {
        let (centred, g) = case(seed, concave, disc);
        // The same polygon with the file's origin kept: vertices p, versus p - c.
        let c = centred.origin_shift();
        let raw: Vec<[f64; 2]> = centred.vertices().iter().map(|p| [p[0] + c[0], p[1] + c[1]]).collect();
        let file = Part::from_vertices("f", "mm", &raw, Origin::File).unwrap();
        let x = x * centred.radius();
        let (s, co) = th.sin_cos();
        let rcx = co * c[0] - s * c[1];
        let a = reference::g(&centred, &g, x, th);
        let b = reference::g(&file, &g, x - rcx, th);
        prop_assert!(close(a, b, 1e-9 * centred.diameter()), "{a} vs {b}");
    }

    #[test]
    fn mirror_reverses_x_and_theta(seed in 0u64..1_000_000, concave: bool, disc: bool, x in -1.0f64..1.0, th in -4.0f64..4.0) {
        let (part, g) = case(seed, concave, disc);
        let raw: Vec<[f64; 2]> = part.vertices().iter().map(|p| [-p[0], p[1]]).collect();
        let mirrored = Part::from_vertices("m", "mm", &raw, Origin::File).unwrap();
        let f = g.fingers();
        let gm = Gripper::new([-f[0], -f[1], -f[2], -f[3]], g.finger_radius(), g.stroke()).unwrap();
        let x = x * part.radius();
        let a = reference::g(&part, &g, x, th);
        let b = reference::g(&mirrored, &gm, -x, -th);
        prop_assert!(close(a, b, 1e-9 * part.diameter()), "{a} vs {b}");
    }

    /// The row profile (the fast path's host stage) equals the reference's top and bot at
    /// any u, breakpoints included.
    #[test]
    fn profile_matches_reference_top(seed in 0u64..1_000_000, concave: bool, disc: bool, th in -4.0f64..4.0, t in 0.0f64..1.0) {
        let (part, g) = case(seed, concave, disc);
        let poly = reference::place(&part, 0.0, th);
        let r = g.finger_radius();
        let mut prof = UProfile::default();
        prof.build_top(&poly, r);
        let lo = poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - r;
        let hi = poly.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + r;
        // Random u, and every vertex's own x (where pieces meet).
        let mut us = vec![lo - 0.1 * (hi - lo) + t * 1.2 * (hi - lo)];
        us.extend(poly.iter().map(|p| p[0]));
        for u in us {
            let want = reference::top(&poly, u, r);
            let got = prof.value(u);
            prop_assert!(close(want, got, 1e-9 * part.diameter()), "u = {u}: reference {want}, profile {got}");
        }
    }

    /// The fast path on a whole grid obeys the scaling identity too.
    #[test]
    fn fast_path_scaling(seed in 0u64..1_000_000, concave: bool, disc: bool, s in 0.1f64..10.0) {
        let (part, g) = case(seed, concave, disc);
        let axes = axes_for(&part, &g, 33, 24);
        let sa = axes.with_x_range(axes.x_min() * s, axes.x_max() * s).unwrap();
        let a = cpu::evaluate(&part, &g, &axes);
        let b = cpu::evaluate(&part.scaled(s), &g.scaled(s), &sa);
        let tol = 2.0 * TOL_FRACTION_OF_DIAMETER * part.diameter() * s;
        let mut escape_mismatch = 0;
        for (p, q) in a.data.iter().zip(&b.data) {
            let (p, q) = (*p as f64 * s, *q as f64);
            if p.is_finite() != q.is_finite() {
                escape_mismatch += 1;
            } else if p.is_finite() {
                prop_assert!((p - q).abs() <= tol, "{p} vs {q}");
            }
        }
        // Scaling moves the cells relative to the vertices by rounding only; allow a
        // couple of cells where a finger line grazes the part's extreme point.
        prop_assert!(escape_mismatch <= 2, "{escape_mismatch} escape mismatches");
    }
}
