//! The corner solve (`analysis::kink`) against the refinement without it: where its ends
//! are minima (checked independently, on dense rings), how often they are the same
//! minimum, and that it is what the refinement uses.

use crate::common::{axes_for, random_case, Rng};
use formcage::analysis::{basins, bottom, kink, BottomOptions};
use formcage::eval::cpu;
use formcage::model::shapes;
use formcage::{Gripper, Stroke};

/// The radii of the independent check of a refinement's end (those of its own rings).
const WIDE: [f64; 4] = [1e-7, 1e-5, 1e-4, 1e-3];

/// The least of G - g over dense rings about u (720 directions at each radius, in units
/// of rho): an independent check that nothing nearby is lower.
fn ring_dip(ex: &bottom::Exact, u: [f64; 2], g: f64, radii: &[f64]) -> f64 {
    let mut least = f64::INFINITY;
    for &r in radii {
        let rr = r * ex.rho;
        for k in 0..720 {
            let a = k as f64 * std::f64::consts::TAU / 720.0;
            least = least.min(ex.g([u[0] + rr * a.cos(), u[1] + rr * a.sin()]) - g);
        }
    }
    least
}

/// Random convex and concave parts with point fingers, every grid minimum at 96 x 144,
/// refined with the corner solve and without it (the pattern search to 1e-12 rho). The
/// allowance, stated: every converged end of the new refinement is a minimum by the dense
/// rings (nothing lower than 1e-10 rho below it); where the two end apart (more than
/// 1e-6 rho, or G more than 1e-9 rho apart), they lie on one flat bottom (G at their level
/// all along the segment between them) or on either side of a ridge (G higher somewhere
/// on that segment than at both ends: the old descent, its steps up to a grid spacing
/// long, stepped over it to a farther minimum; the corner solve, whose trust region starts
/// at a sixteenth of a spacing, stays with the nearer one), bar at most 1 % of the grid minima
/// (grid minima where the old refinement ran out of rounds are not compared); and the new
/// refinement settles wherever the old one did, bar at most 1 %.
#[test]
fn corner_solve_ends_at_minima_and_apart_only_across_ridges() {
    let mut rng = Rng(0x6b1e);
    let opts = BottomOptions::default();
    let (mut total, mut same, mut flat, mut ridge) = (0, 0, 0, 0);
    let (mut other, mut unsettled, mut old_unsettled) = (0, 0, 0);
    let mut checked = 0;
    for t in 0..24 {
        let n = 5 + t % 9;
        let rmin = if t % 2 == 0 { 1.0 } else { 0.45 };
        let (p, g) = random_case(&mut rng, n, rmin, 10.0, 0.0);
        let axes = axes_for(&p, &g, 96, 144);
        let s = cpu::evaluate(&p, &g, &axes);
        let sw = basins::sweep(&s, 1e-6 * p.diameter());
        let new = bottom::Exact::new(&p, &g);
        let old = bottom::Exact::new(&p, &g).without_kinks();
        let spacing = axes.dx().max(new.rho * axes.dtheta());
        let tol = 1e-9 * new.rho;
        for b in &sw.basins {
            let u0 = new.from_pose(axes.x(b.i), axes.theta(b.j));
            let a = bottom::refine(&new, u0, spacing, &opts);
            let o = bottom::refine(&old, u0, spacing, &opts);
            total += 1;
            if a.converged && a.g.is_finite() {
                let dip = ring_dip(&new, a.u, a.g, &WIDE);
                assert!(
                    dip >= -1e-10 * new.rho,
                    "part {t}: the end {:?} (G {}) has G {dip:e} lower nearby",
                    a.u,
                    a.g
                );
                checked += 1;
            }
            if o.converged && !a.converged {
                unsettled += 1;
                continue;
            }
            let d = (a.u[0] - o.u[0]).hypot(a.u[1] - o.u[1]);
            if d <= 1e-6 * new.rho && (a.g - o.g).abs() <= tol {
                same += 1;
                continue;
            }
            if !o.converged {
                // The old refinement ran out of rounds with G still falling.
                old_unsettled += 1;
                continue;
            }
            // G along the segment between the two ends.
            let top = (0..=64)
                .map(|k| {
                    let s = k as f64 / 64.0;
                    new.g([
                        a.u[0] + s * (o.u[0] - a.u[0]),
                        a.u[1] + s * (o.u[1] - a.u[1]),
                    ])
                })
                .fold(f64::NEG_INFINITY, f64::max);
            if (a.g - o.g).abs() <= tol && top <= a.g.max(o.g) + tol {
                flat += 1;
            } else if top > a.g.max(o.g) + tol {
                ridge += 1;
            } else {
                other += 1;
            }
        }
    }
    eprintln!(
        "{total} grid minima: {same} end where they did, {flat} elsewhere on one flat \
         bottom, {ridge} across a ridge, {other} otherwise, {unsettled} unsettled where \
         the old settled, {old_unsettled} where the old did not; {checked} ends checked"
    );
    assert!(total > 150 && checked > 100, "{total} {checked}");
    assert!(same * 100 >= 85 * total, "only {same} of {total} the same");
    assert!(other * 100 <= total, "{other} of {total} apart otherwise");
    assert!(unsettled * 100 <= total, "{unsettled} of {total} unsettled");
}

/// The refinement takes the corner solve: from grid minima of the jagged 10,000-gon it
/// converges nearly always, in a few calls of G, and its ends are minima by the dense
/// rings. (The refinement as a whole is much cheaper for it: BENCHMARKS.md.)
#[test]
fn corner_solve_converges_on_the_jagged_part() {
    let part = shapes::jagged(10_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap();
    let axes = axes_for(&part, &g, 256, 360);
    let s = cpu::evaluate(&part, &g, &axes);
    let sw = basins::sweep(&s, 1e-6 * part.diameter());
    let ex = bottom::Exact::new(&part, &g);
    let spacing = axes.dx().max(ex.rho * axes.dtheta());
    let h_min = 1e-12 * ex.rho;
    let (mut tried, mut converged, mut calls) = (0, 0, 0);
    for b in sw.basins.iter().step_by(7) {
        let u0 = ex.from_pose(axes.x(b.i), axes.theta(b.j));
        let g0 = ex.g(u0);
        let Some(sol) = kink::solve(&ex, u0, g0, spacing / 16.0, spacing, h_min) else {
            continue;
        };
        tried += 1;
        assert!(sol.g <= g0, "G rose from {g0} to {}", sol.g);
        if sol.converged {
            converged += 1;
            calls += sol.calls;
            // The solve's own claim: a corner of the pieces, nothing lower close by (the
            // refinement's rings look farther).
            let dip = ring_dip(&ex, sol.u, sol.g, &[1e-9, 1e-7]);
            assert!(dip >= -1e-10 * ex.rho, "{:?}: {dip:e} lower nearby", sol.u);
            let r = bottom::refine(&ex, u0, spacing, &BottomOptions::default());
            if r.converged {
                let dip = ring_dip(&ex, r.u, r.g, &WIDE);
                assert!(dip >= -1e-10 * ex.rho, "{:?}: {dip:e} lower nearby", r.u);
            }
        }
    }
    eprintln!(
        "{converged} of {tried} solves converged, {:.1} calls of G each",
        calls as f64 / converged.max(1) as f64
    );
    assert!(tried >= 40, "{tried}");
    assert!(converged * 10 >= 9 * tried, "{converged} of {tried}");
    assert!(calls <= 40 * converged, "{calls} calls for {converged}");
}

/// Disc fingers: no corner solve (their arcs are not pieces of it), and the refinement is
/// the pattern search's, bit for bit.
#[test]
fn disc_fingers_refine_as_before() {
    let mut rng = Rng(0xd15c);
    let opts = BottomOptions::default();
    for t in 0..6 {
        let (p, g) = random_case(&mut rng, 7, 0.5, 10.0, 0.4);
        let axes = axes_for(&p, &g, 64, 96);
        let s = cpu::evaluate(&p, &g, &axes);
        let new = bottom::Exact::new(&p, &g);
        let old = bottom::Exact::new(&p, &g).without_kinks();
        let spacing = axes.dx().max(new.rho * axes.dtheta());
        for b in basins::sweep(&s, 0.0).basins.iter().take(6) {
            let u0 = new.from_pose(axes.x(b.i), axes.theta(b.j));
            assert!(kink::solve(&new, u0, new.g(u0), spacing, spacing, 1e-12).is_none());
            let a = bottom::refine(&new, u0, spacing, &opts);
            let o = bottom::refine(&old, u0, spacing, &opts);
            assert_eq!(
                (a.u[0].to_bits(), a.u[1].to_bits(), a.g.to_bits(), a.steps),
                (o.u[0].to_bits(), o.u[1].to_bits(), o.g.to_bits(), o.steps),
                "part {t}"
            );
        }
    }
}
