//! The proofs of `analysis::lower_bounds` (G at least a level all over an annulus about a pose):
//! every claim checked by sampling G where it was made, at refined minima, just below
//! and just above their level, and at poses that are not minima, on jagged, star-shaped,
//! regular and bundled parts; they are made where they should be (most minima of a
//! jagged part); and a refinement that skips the samples they answer ends bit for bit
//! where one that takes them all ends, with fewer calls.

use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::refine::{self, BottomOptions};
use formcage::analysis::{basins, lower_bounds};
use formcage::eval::cpu;
use formcage::model::shapes;
use formcage::{Gripper, Part, Stroke};

use crate::common::{axes_for, bundled_surface, star, Rng};

/// Refined ends (u, G) of up to `count` grid minima of `part`'s surface on a 128 x 180 grid.
fn refined_ends(
    part: &Part,
    g: &Gripper,
    count: usize,
    ex: &ExactEvaluator,
) -> Vec<([f64; 2], f64)> {
    refined_ends_on(part, g, count, ex, 128, 180)
}

/// [`refined_ends`] on an nx x nt grid.
fn refined_ends_on(
    part: &Part,
    g: &Gripper,
    count: usize,
    ex: &ExactEvaluator,
    nx: usize,
    nt: usize,
) -> Vec<([f64; 2], f64)> {
    let ax = axes_for(part, g, nx, nt);
    let s = cpu::evaluate(part, g, &ax);
    let sw = basins::sweep(&s, 1e-4 * part.diameter() / 16.0);
    let spacing = ax.dx().max(ex.rho * ax.dtheta());
    let stride = (sw.basins.len() / count).max(1);
    sw.basins
        .iter()
        .step_by(stride)
        .take(count)
        .map(|b| {
            let u0 = ex.from_pose(ax.x(b.i), ax.theta(b.j));
            let (u, gu, _, _) = refine::refine_counted(ex, u0, spacing, &BottomOptions::default());
            (u, gu)
        })
        .collect()
}

fn point_gripper() -> Gripper {
    Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap()
}

/// Checks a claim of `proven_radius` by sampling: G >= level at `n` poses u + h e with h
/// from h_lo to the proven radius (both ends included), as the descents form them.
fn check_claim(
    ex: &ExactEvaluator,
    u: [f64; 2],
    level: f64,
    h_lo: f64,
    r: f64,
    rng: &mut Rng,
    what: &str,
) {
    for k in 0..600 {
        let h = match k {
            0 => h_lo,
            1 => r,
            _ => h_lo * (r / h_lo).powf(rng.f64()),
        };
        let a = rng.range(0.0, std::f64::consts::TAU);
        let p = [u[0] + h * a.cos(), u[1] + h * a.sin()];
        let gp = ex.g(p);
        assert!(
            gp >= level,
            "{what}: proven G >= {level} up to {r:e} about {u:?}, but G = {gp} at h = {h:e}, angle {a}"
        );
    }
}

/// Every claim holds where it is made; returns (claims, ends asked).
fn claims_hold(part: &Part, g: &Gripper, count: usize, what: &str) -> (usize, usize) {
    let ex = ExactEvaluator::new(part, g);
    let mut rng = Rng(0xf100_7e57);
    let mut claims = 0;
    let ends = refined_ends(part, g, count, &ex);
    let h_lo = 1e-12 * ex.rho;
    for &(u, gu) in &ends {
        // At the level of the minimum, a hair below (as the rings ask) and a hair above
        // (where G near u is lower than the level: a claim there would be false unless
        // G jumps).
        for level in [gu, gu - 1e-10 * ex.rho, gu + 1e-11 * ex.rho] {
            let r = lower_bounds::proven_radius(&ex, u, level, h_lo, 1e-3 * ex.rho);
            if r > 0.0 {
                claims += 1;
                check_claim(&ex, u, level, h_lo, r, &mut rng, what);
            }
        }
        // Poses that are not minima: beside the minimum, along the way down to it.
        for _ in 0..3 {
            let d = rng.range(1e-6, 1e-2) * ex.rho;
            let a = rng.range(0.0, std::f64::consts::TAU);
            let q = [u[0] + d * a.cos(), u[1] + d * a.sin()];
            let gq = ex.g(q);
            if !gq.is_finite() {
                continue;
            }
            let r = lower_bounds::proven_radius(&ex, q, gq, h_lo, 1e-3 * ex.rho);
            if r > 0.0 {
                claims += 1;
                check_claim(&ex, q, gq, h_lo, r, &mut rng, what);
            }
        }
    }
    (claims, ends.len())
}

#[test]
fn every_proof_holds_where_it_is_made() {
    let mut rng = Rng(0x5eed);
    let mut total = 0;
    let cases: Vec<(Part, Gripper, &str)> = vec![
        (shapes::jagged(4000, 40.0), point_gripper(), "jagged 4000"),
        (shapes::regular(2000, 40.0), point_gripper(), "regular 2000"),
        (star(&mut rng, 40, 0.4, 30.0), point_gripper(), "star 40"),
        (star(&mut rng, 300, 0.7, 30.0), point_gripper(), "star 300"),
    ];
    for (part, g, what) in &cases {
        total += claims_hold(part, g, 16, what).0;
    }
    for name in ["convex39", "concave", "five_edge", "rectangle", "triangle"] {
        let (part, g, _) = bundled_surface(name, 8, 8);
        total += claims_hold(&part, &g, 12, name).0;
    }
    // The check above must have had claims to check.
    assert!(total >= 60, "only {total} claims made");
}

/// Most minima of a jagged part are proven (V-shaped notches and the feet of cliffs): the
/// proofs do the work they are there for.
#[test]
fn jagged_minima_are_proven() {
    let part = shapes::jagged(4000, 40.0);
    let g = point_gripper();
    let ex = ExactEvaluator::new(&part, &g);
    let ends = refined_ends(&part, &g, 40, &ex);
    let proven = ends
        .iter()
        .filter(|(u, gu)| {
            lower_bounds::proven_radius(&ex, *u, *gu, 1e-12 * ex.rho, 1e-3 * ex.rho)
                >= 1e-7 * ex.rho
        })
        .count();
    assert!(
        2 * proven >= ends.len(),
        "{proven} of {} minima proven to 1e-7 rho",
        ends.len()
    );
}

/// Disc fingers get no proofs (their arcs are not bounded), so nothing is skipped.
#[test]
fn disc_fingers_get_no_proofs() {
    let part = shapes::jagged(2000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 1.0, Stroke::default()).unwrap();
    let ex = ExactEvaluator::new(&part, &g);
    let u = ex.from_pose(-15.05, -3.1);
    let gu = ex.g(u);
    assert_eq!(
        lower_bounds::proven_radius(&ex, u, gu - 1.0, 1e-12 * ex.rho, 1e-3 * ex.rho),
        0.0
    );
}

/// With the proofs a refinement ends bit for bit where it ends without them (the same G,
/// the same steps), and makes fewer calls of G.
#[cfg(feature = "baselines")]
#[test]
fn refinement_with_proofs_equals_refinement_without() {
    let mut rng = Rng(0x9e0f);
    let cases: Vec<(Part, &str)> = vec![
        (shapes::jagged(4000, 40.0), "jagged 4000"),
        (star(&mut rng, 200, 0.6, 30.0), "star 200"),
        (bundled_surface("convex39", 8, 8).0, "convex39"),
    ];
    let g = point_gripper();
    let opts = BottomOptions::default();
    let calls = |ex: &ExactEvaluator| ex.stats().calls();
    for (part, what) in &cases {
        let with = ExactEvaluator::new(part, &g);
        let without = ExactEvaluator::new(part, &g).without_proofs();
        let ax = axes_for(part, &g, 128, 180);
        let s = cpu::evaluate(part, &g, &ax);
        let sw = basins::sweep(&s, 1e-4 * part.diameter() / 16.0);
        let spacing = ax.dx().max(with.rho * ax.dtheta());
        let stride = (sw.basins.len() / 10).max(1);
        for b in sw.basins.iter().step_by(stride).take(10) {
            let u0 = with.from_pose(ax.x(b.i), ax.theta(b.j));
            let a = refine::refine_counted(&with, u0, spacing, &opts);
            let b = refine::refine_counted(&without, u0, spacing, &opts);
            assert_eq!(
                (a.0[0].to_bits(), a.0[1].to_bits(), a.1.to_bits(), a.2, a.3),
                (b.0[0].to_bits(), b.0[1].to_bits(), b.1.to_bits(), b.2, b.3),
                "{what}: from {u0:?}"
            );
        }
        if part.vertices().len() > 64 {
            // Small parts are evaluated by the plain loop, which keeps no count.
            assert!(
                5 * calls(&with) < 4 * calls(&without),
                "{what}: proofs saved too few calls: {} with, {} without",
                calls(&with),
                calls(&without)
            );
        }
    }
}

/// The wide rings of a refinement (1e-3 rho about its end, asked whether anything there
/// is below the end's G less 1e-10 rho; and 1e-4 rho, checked but not counted), about
/// 200 ends of grid minima at 512 x 720: where a proof says no, 1,000 samples on the
/// circle agree, and on the jagged 10,000-gon three rings in four or more are proven
/// (the shell keeps only its cells along the circle; with every cell of the square kept,
/// 143 of its 200 were, against 161 now). Fails when a cell that holds samples is dropped
/// as off the circle.
#[test]
fn ring_proofs_hold_and_are_made() {
    let mut rng = Rng(0x0a11_e1e5);
    let cases: Vec<(Part, &str)> = vec![
        (shapes::jagged(10000, 40.0), "jagged 10000"),
        (star(&mut rng, 300, 0.7, 30.0), "star 300"),
        (bundled_surface("convex39", 8, 8).0, "convex39"),
    ];
    let g = point_gripper();
    for (part, what) in &cases {
        let ex = ExactEvaluator::new(part, &g);
        let ends = refined_ends_on(part, &g, 200, &ex, 512, 720);
        let (mut asked, mut proven) = (0, 0);
        for &(u, gu) in &ends {
            let level = gu - 1e-10 * ex.rho;
            for r in [1e-4, 1e-3] {
                let h = r * ex.rho;
                let wide = r == 1e-3;
                asked += wide as usize;
                if !lower_bounds::proven_between(&ex, u, level, h, h) {
                    continue;
                }
                proven += wide as usize;
                for k in 0..1000 {
                    let a = k as f64 * std::f64::consts::TAU / 1000.0 + 1e-3 * rng.f64();
                    let p = [u[0] + h * a.cos(), u[1] + h * a.sin()];
                    let gp = ex.g(p);
                    assert!(
                        gp >= level,
                        "{what}: ring {h:e} about {u:?} proven above {level}, but G = {gp} at angle {a}"
                    );
                }
            }
        }
        if *what == "jagged 10000" {
            assert!(
                4 * proven >= 3 * asked && asked >= 150,
                "{what}: {proven} of {asked} rings of 1e-3 rho proven"
            );
        }
    }
}

/// No proof is made where a sample is below the level: on circles about refined minima
/// and about poses that put a vertex on a finger's line (notches, ridges, the feet of
/// cliffs), at one ulp above the lowest of 720 samples, a claim would be refuted by that
/// sample. This is where a bound missing any of its error terms, or bounding a ridge as if
/// it were a notch, claims too much.
#[test]
fn no_proof_where_a_sample_is_lower() {
    let mut rng = Rng(0xc0ffee);
    let cases: Vec<(Part, Gripper, &str)> = vec![
        (shapes::jagged(4000, 40.0), point_gripper(), "jagged 4000"),
        (star(&mut rng, 40, 0.4, 30.0), point_gripper(), "star 40"),
        (star(&mut rng, 300, 0.7, 30.0), point_gripper(), "star 300"),
        (
            bundled_surface("convex39", 8, 8).0,
            point_gripper(),
            "convex39",
        ),
    ];
    let mut asked = 0;
    let mut refused_by_sample = 0;
    for (part, g, what) in &cases {
        let ex = ExactEvaluator::new(part, g);
        let mut centres: Vec<[f64; 2]> =
            refined_ends(part, g, 12, &ex).iter().map(|e| e.0).collect();
        let verts = part.vertices();
        let fingers = g.fingers();
        for _ in 0..24 {
            let v = verts[rng.next_u64() as usize % verts.len()];
            let f = fingers[rng.next_u64() as usize % 4];
            let th = rng.range(-3.1, 3.1);
            let (s, c) = th.sin_cos();
            let off = [0.0, 1e-13, -1e-11, 1e-9][rng.next_u64() as usize % 4] * ex.rho;
            centres.push(ex.from_pose(f - (c * v[0] - s * v[1]) + off, th));
        }
        for u in centres {
            for r in [1e-11, 1e-9, 1e-7, 1e-5, 1e-4, 1e-3] {
                let h = r * ex.rho;
                let low = (0..720)
                    .map(|k| {
                        let a = k as f64 * std::f64::consts::TAU / 720.0;
                        ex.g([u[0] + h * a.cos(), u[1] + h * a.sin()])
                    })
                    .fold(f64::INFINITY, f64::min);
                if !low.is_finite() {
                    continue;
                }
                let level = low.next_up();
                asked += 1;
                let claimed = lower_bounds::proven_between(&ex, u, level, h, h);
                assert!(
                    !claimed,
                    "{what}: proven G >= {level} at radius {h:e} about {u:?}, but a sample there is {low}"
                );
                refused_by_sample += 1;
                // One step lower the same circle is often provable: the check is sharp,
                // not vacuous (counted, not asserted: a V at the inner radii is steep).
                let _ = lower_bounds::proven_between(&ex, u, low - 1e-9 * ex.rho, h, h);
            }
        }
    }
    assert!(
        asked >= 300 && refused_by_sample == asked,
        "{asked} circles asked"
    );
}
