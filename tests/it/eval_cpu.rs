//! The fast CPU evaluator against the f64 reference on random parts.

use crate::common::*;
use formcage::eval::cpu;

/// The fast path against the reference on one seeded case; returns the surface.
fn compared(seed: u64, n: usize, rmin: f64, radius: f64) -> formcage::Surface {
    let (part, g) = seeded_case(seed, n, rmin, radius);
    let axes = axes_for(&part, &g, 61, 47);
    let s = cpu::evaluate(&part, &g, &axes);
    let bad = compare(&part, &g, &s);
    assert!(
        bad.is_empty(),
        "seed {seed}: {} mismatches:\n{}",
        bad.len(),
        bad.join("\n")
    );
    s
}

/// [`compared`], on a case known to hold both escape and finite cells (the fixed
/// families are chosen so; a test on an all-escape surface would check little).
fn check(seed: u64, n: usize, rmin: f64, radius: f64) {
    let s = compared(seed, n, rmin, radius);
    assert!(s.escape_cells() < s.data.len(), "seed {seed}: all escape");
    assert!(s.escape_cells() > 0, "seed {seed}: no escape");
}

#[test]
fn convex_point_fingers() {
    for (seed, n, rmin, radius) in CONVEX_POINT.cases(40) {
        check(seed, n, rmin, radius);
    }
}

#[test]
fn concave_point_fingers() {
    for (seed, n, rmin, radius) in CONCAVE_POINT.cases(40) {
        check(seed, n, rmin, radius);
    }
}

#[test]
fn convex_disc_fingers() {
    for (seed, n, rmin, radius) in CONVEX_DISC.cases(30) {
        check(seed, n, rmin, radius);
    }
}

#[test]
fn concave_disc_fingers() {
    for (seed, n, rmin, radius) in CONCAVE_DISC.cases(30) {
        check(seed, n, rmin, radius);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

    /// The same comparison with proptest choosing the part (seed, vertex count, how
    /// concave) and the finger radius, so a failure shrinks to a small case.
    #[test]
    fn random_parts_match_the_reference(seed in 0u64..1_000_000_000, n in 3usize..40, rmin in 0.2f64..1.0, disc in proptest::bool::ANY, r in 0.0f64..0.2) {
        let s = compared(seed, n, rmin, if disc { r } else { 0.0 });
        // A random gripper may let a random part slip through everywhere (seed 870904151:
        // the upper fingers wider than the part): such a case is compared but not counted.
        proptest::prop_assume!(s.escape_cells() < s.data.len());
    }
}

/// The vectorised sweep of `eval_row` (AVX2 intrinsics where the CPU has it) and the
/// portable lane code (what runs without AVX2) each equal their scalar twin
/// (`finger_height` and `combine` per cell, as the shader computes) bit for bit, on random
/// parts with point and disc fingers and on a 100-spike jagged part, with rows whose
/// lengths cover every remainder of the 8- and 16-cell steps.
#[test]
fn vectorised_row_equals_the_scalar_twin_bit_for_bit() {
    use formcage::eval::profile::RowProfiles;
    let mut cases: Vec<(formcage::Part, formcage::Gripper)> = (0..24)
        .map(|s| {
            seeded_case(
                5000 + s,
                3 + (s as usize % 30),
                if s % 2 == 0 { 0.3 } else { 1.0 },
                if s % 3 == 0 { 0.05 } else { 0.0 },
            )
        })
        .collect();
    let (_, g) = seeded_case(1, 8, 0.5, 0.0);
    let jag = formcage::model::shapes::jagged(200, 1.0);
    cases.push((jag, g));
    // With a stroke (G clamped below, escape above a maximum inside the surface's range),
    // which the AVX2 sweep tests apart from the unbounded case.
    let stroked: Vec<_> = cases
        .iter()
        .step_by(3)
        .map(|(p, g)| {
            let d = 2.0 * p.radius();
            let stroke = formcage::Stroke::new(0.3 * d, 0.8 * d).unwrap();
            (p.clone(), g.with(None, None, Some(stroke)).unwrap())
        })
        .collect();
    cases.extend(stroked);
    let (mut clamped, mut escaped) = (0, 0);
    for (n, (part, g)) in cases.iter().enumerate() {
        for nx in [2, 7, 8, 9, 15, 16, 17, 23, 24, 25, 333] {
            let axes = axes_for(part, g, nx, 9);
            let rp = RowProfiles::build(part, g, &axes, 0, axes.ntheta());
            let params = cpu::params_in(g, &axes, 0, axes.ntheta(), rp.unit());
            for r in 0..axes.ntheta() {
                let mut fast = vec![0f32; nx];
                let mut portable = vec![2f32; nx];
                let mut plain = vec![1f32; nx];
                cpu::eval_row(&rp, r, &params, &mut fast);
                cpu::eval_row_portable(&rp, r, &params, &mut portable);
                cpu::eval_row_scalar(&rp, r, &params, &mut plain);
                // The same row without the stroke's maximum, to count the cells it makes
                // escape.
                let mut unbounded = vec![1f32; nx];
                let mut open = params;
                open.flags &= !formcage::eval::params::FLAG_HAS_D_MAX;
                cpu::eval_row_scalar(&rp, r, &open, &mut unbounded);
                for i in 0..nx {
                    clamped += usize::from(params.d_min > 0.0 && plain[i] == params.d_min);
                    escaped += usize::from(plain[i].is_infinite() && unbounded[i].is_finite());
                    for (what, v) in [("vectorised", fast[i]), ("portable", portable[i])] {
                        assert_eq!(
                            v.to_bits(),
                            plain[i].to_bits(),
                            "{what}: case {n}, nx {nx}, row {r}, cell {i}: {v} vs {}",
                            plain[i]
                        );
                    }
                }
            }
        }
    }
    // Both ends of the stroke were reached: cells clamped to its minimum, and cells that
    // escape only because of its maximum.
    assert!(
        clamped > 0 && escaped > 0,
        "clamped {clamped}, escaped {escaped}"
    );
}

/// Bits of a surface, for exact comparison (+inf and -0 included).
fn bits(s: &formcage::Surface) -> Vec<u32> {
    s.data.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn evaluating_into_an_earlier_surface_equals_a_new_one_bit_for_bit() {
    use formcage::eval::Evaluator;
    // Point and disc fingers, convex and concave: each case evaluated into the surface of
    // the case before, whose grid is larger, smaller or the same and whose values differ.
    let cases: Vec<_> = [
        (31u64, 9, 1.0, 0.0),
        (32, 14, 0.35, 0.0),
        (33, 7, 1.0, 0.4),
        (34, 11, 0.4, 0.25),
    ]
    .iter()
    .map(|&(seed, n, rmin, r)| seeded_case(seed, n, rmin, r))
    .collect();
    let grids = [(61, 47), (23, 90), (61, 47), (80, 12)];
    for ev in [Evaluator::cpu(), Evaluator::reference()] {
        let (p0, g0) = &cases[0];
        let mut reused = ev.evaluate(p0, g0, &axes_for(p0, g0, 97, 53)).unwrap().0;
        for ((p, g), &(nx, nt)) in cases.iter().zip(&grids) {
            let axes = axes_for(p, g, nx, nt);
            let (fresh, info) = ev.evaluate(p, g, &axes).unwrap();
            assert!(fresh.escape_cells() > 0 && fresh.escape_cells() < fresh.data.len());
            let cap = reused.data.capacity();
            let ptr = reused.data.as_ptr();
            let into = ev.evaluate_into(p, g, &axes, &mut reused).unwrap();
            assert_eq!((into.backend, into.note), (info.backend, info.note));
            assert_eq!(reused.axes, axes);
            assert_eq!(
                bits(&reused),
                bits(&fresh),
                "{:?} at {nx} x {nt}",
                info.backend
            );
            if axes.cells() <= cap {
                // The buffer was large enough: no new allocation.
                assert_eq!(reused.data.as_ptr(), ptr);
            }
        }
    }
}
