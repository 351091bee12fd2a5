//! The corner solve (`analysis::corner_solve`) against the refinement without it: where its ends
//! are minima (checked independently, on dense rings), how often they are the same
//! minimum, and that it is what the refinement uses.

use crate::common::axes_for;
#[cfg(feature = "baselines")]
use crate::common::{random_case, Rng};
use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::{basins, corner_solve, refine, BottomOptions};
use formcage::eval::cpu;
use formcage::model::shapes;
use formcage::{Gripper, Stroke};

/// The radii of the independent check of a refinement's end (those of its own rings).
const WIDE: [f64; 4] = [1e-7, 1e-5, 1e-4, 1e-3];

/// The least of G - g over dense rings about u (720 directions at each radius, in units
/// of rho): an independent check that nothing nearby is lower.
fn ring_dip(ex: &ExactEvaluator, u: [f64; 2], g: f64, radii: &[f64]) -> f64 {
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

/// How the refinements with and without the corner solve compared over random parts.
#[cfg(feature = "baselines")]
#[derive(Debug, Default)]
struct Tally {
    total: usize,
    same: usize,
    flat: usize,
    ridge: usize,
    other: usize,
    unsettled: usize,
    old_unsettled: usize,
    checked: usize,
}

/// Every grid minimum of 24 random convex and concave parts at 96 x 144 (fingers of
/// radius `radius`), refined with the corner solve and without it (the pattern search to
/// 1e-12 rho). Asserts that every converged end of the new refinement is a minimum by the
/// dense rings (nothing lower than 1e-10 rho below it), and sorts the pairs: the same end
/// (within 1e-6 rho, G within 1e-9 rho), ends apart on one flat bottom (G at their level
/// all along the segment between them), on either side of a ridge (G higher somewhere on
/// that segment than at both ends: the old descent, its steps up to a grid spacing long,
/// stepped over it to a farther minimum; the corner solve, whose trust region starts at a
/// sixteenth of a spacing, stays with the nearer one), apart otherwise, and the new
/// unsettled where the old settled (grid minima where the old refinement ran out of rounds
/// are not compared).
#[cfg(feature = "baselines")]
fn compare_refinements(seed: u64, radius: f64) -> Tally {
    let mut rng = Rng(seed);
    let opts = BottomOptions::default();
    let mut n = Tally::default();
    for t in 0..24 {
        let k = 5 + t % 9;
        let rmin = if t % 2 == 0 { 1.0 } else { 0.45 };
        let (p, g) = random_case(&mut rng, k, rmin, 10.0, radius);
        let axes = axes_for(&p, &g, 96, 144);
        let s = cpu::evaluate(&p, &g, &axes);
        let sw = basins::sweep(&s, 1e-6 * p.diameter());
        let new = ExactEvaluator::new(&p, &g);
        let old = ExactEvaluator::new(&p, &g).without_corner_solve();
        let spacing = axes.dx().max(new.rho * axes.dtheta());
        let tol = 1e-9 * new.rho;
        for b in &sw.basins {
            let u0 = new.from_pose(axes.x(b.i), axes.theta(b.j));
            let a = refine::refine(&new, u0, spacing, &opts);
            let o = refine::refine(&old, u0, spacing, &opts);
            n.total += 1;
            if a.converged && a.g.is_finite() {
                let dip = ring_dip(&new, a.u, a.g, &WIDE);
                assert!(
                    dip >= -1e-10 * new.rho,
                    "part {t}: the end {:?} (G {}) has G {dip:e} lower nearby",
                    a.u,
                    a.g
                );
                n.checked += 1;
            }
            if o.converged && !a.converged {
                n.unsettled += 1;
                continue;
            }
            let d = (a.u[0] - o.u[0]).hypot(a.u[1] - o.u[1]);
            if d <= 1e-6 * new.rho && (a.g - o.g).abs() <= tol {
                n.same += 1;
                continue;
            }
            if !o.converged {
                // The old refinement ran out of rounds with G still falling.
                n.old_unsettled += 1;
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
                n.flat += 1;
            } else if top > a.g.max(o.g) + tol {
                n.ridge += 1;
            } else {
                n.other += 1;
            }
        }
    }
    eprintln!("radius {radius}: {n:?}");
    assert!(n.total > 150 && n.checked > 100, "{n:?}");
    n
}

/// Point fingers: the allowance, stated: at least 85 % of the grid minima end where they
/// did, at most 1 % apart otherwise than across a ridge or along a flat bottom, and at
/// most 1 % unsettled where the old refinement settled.
#[cfg(feature = "baselines")]
#[test]
fn corner_solve_ends_at_minima_and_apart_only_across_ridges() {
    let n = compare_refinements(0x6b1e, 0.0);
    assert!(n.same * 100 >= 85 * n.total, "{n:?}");
    assert!(n.other * 100 <= n.total, "{n:?}");
    assert!(n.unsettled * 100 <= n.total, "{n:?}");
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
    let ex = ExactEvaluator::new(&part, &g);
    let spacing = axes.dx().max(ex.rho * axes.dtheta());
    let h_min = 1e-12 * ex.rho;
    let (mut tried, mut converged, mut calls) = (0, 0, 0);
    for b in sw.basins.iter().step_by(7) {
        let u0 = ex.from_pose(axes.x(b.i), axes.theta(b.j));
        let g0 = ex.g(u0);
        let Some(sol) = corner_solve::solve(&ex, u0, g0, spacing / 16.0, spacing, h_min) else {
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
            let r = refine::refine(&ex, u0, spacing, &BottomOptions::default());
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

/// Disc fingers (the pattern search travels, the corner solve finishes: its pieces are
/// the discs about the ends and the edges moved out by the radius), on the same kind of
/// parts with discs of radius 0.4. A disc resting on an edge slides along it at one
/// level, so flat bottoms are common (a tenth of the grid minima here) and either descent
/// may stop anywhere on one. The allowance, stated: at least 90 % end where they did or
/// elsewhere on the same flat bottom (measured: 230 and 26 of 273), at most 1 % apart
/// otherwise than across a ridge or along a flat bottom (2) and at most 1 % unsettled
/// where the old settled (0).
#[cfg(feature = "baselines")]
#[test]
fn disc_corner_solve_ends_at_minima_and_apart_only_across_ridges() {
    let n = compare_refinements(0xd15c, 0.4);
    assert!((n.same + n.flat) * 100 >= 90 * n.total, "{n:?}");
    assert!(n.other * 100 <= n.total, "{n:?}");
    assert!(n.unsettled * 100 <= n.total, "{n:?}");
}

/// Refines from u0 (a first step of 0.11, the round parts' squeezes') with each
/// evaluator, and the calls of G each took.
#[cfg(feature = "baselines")]
fn refine_both(
    new: &ExactEvaluator,
    old: &ExactEvaluator,
    u0: [f64; 2],
    opts: &BottomOptions,
) -> ((refine::Refined, usize), (refine::Refined, usize)) {
    let calls = |ex: &ExactEvaluator| ex.stats().calls();
    // Each thread's window statistics follow the evaluator it last served.
    let a = refine::refine(new, u0, 0.11, opts);
    let ca = calls(new);
    let o = refine::refine(old, u0, 0.11, opts);
    ((a, ca), (o, calls(old)))
}

/// Squeezes with discs on a finely faceted round part (a regular 20,000-gon, discs of
/// radius 1): G there has a crease in x (where each plate's two fingers touch alike) and
/// ripples of 1e-7 along it, one per facet, so the pattern search alone crawls along the
/// crease to the ripple's bottom in thousands of steps. With the corner solve after the
/// pattern search's travel, each squeeze ends at the same minimum (within 1e-6 rho, G
/// within 1e-9 rho), a minimum by the dense rings, in at most a tenth of the calls of G
/// (measured: 4,300 to 5,500 calls against 131,000 to 170,000).
#[cfg(feature = "baselines")]
#[test]
fn disc_refinement_on_a_fine_round_part_is_quick() {
    let part = shapes::regular(20_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 1.0, Stroke::default()).unwrap();
    let opts = BottomOptions::default();
    for (x, theta) in [(-5.8, 1.08), (5.8, 1.79), (-14.88, 2.57), (9.1, -0.4)] {
        let new = ExactEvaluator::new(&part, &g);
        let old = ExactEvaluator::new(&part, &g).without_corner_solve();
        let u0 = new.from_pose(x, theta);
        let ((a, ca), (o, co)) = refine_both(&new, &old, u0, &opts);
        eprintln!("from ({x}, {theta}): {ca} calls, {co} without the corner solve");
        assert!(a.converged && o.converged, "{a:?} {o:?}");
        let d = (a.u[0] - o.u[0]).hypot(a.u[1] - o.u[1]);
        assert!(
            d <= 1e-6 * new.rho && (a.g - o.g).abs() <= 1e-9 * new.rho,
            "from ({x}, {theta}): {a:?} against {o:?}"
        );
        let dip = ring_dip(&new, a.u, a.g, &WIDE);
        assert!(dip >= -1e-10 * new.rho, "{:?}: {dip:e} lower nearby", a.u);
        assert!(10 * ca <= co, "{ca} calls against {co}");
    }
}

/// Squeezes with point fingers on a finely faceted round part (a regular 20,000-gon): the
/// part comes to rest on a flat bottom whose floor, along theta, is a crease rippled by
/// the facets, far narrower than the spacing of the pattern search's 16 directions, so
/// the search zigzags down it in thousands of steps of 1e-4 to 1e-9 of a spacing, after a
/// slide from the cage's far side at a sixteenth of a spacing a step. The travelling
/// descent slides at up to a spacing and hands the crawl over to the corner solve, which
/// follows the crease to the ripple's corner: each squeeze ends at the level of the
/// crawl's end (G within 1e-9 rho) on the same bottom (x within 1e-6 rho), at that
/// minimum or at a copy of it a whole number of facets along, at most 64 (measured: 0 to
/// 20; the report's squeezes count such copies as reaching the basin), a minimum by the
/// dense rings, in a tenth of the calls of G or fewer (measured: 27 to 56 times fewer).
/// A squeeze that neither slides nor crawls (the first start) takes the same path to the
/// same bits.
#[cfg(feature = "baselines")]
#[test]
fn point_refinement_on_a_fine_round_part_is_quick() {
    let n = 20_000;
    let part = shapes::regular(n, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap();
    let opts = BottomOptions::default();
    let starts = [
        (-5.7, 1.08),
        (-14.8, 2.548),
        (14.0, -2.2),
        (-14.8, 0.19),
        (-12.0, 0.3),
    ];
    for (k, (x, theta)) in starts.into_iter().enumerate() {
        let new = ExactEvaluator::new(&part, &g);
        let old = ExactEvaluator::new(&part, &g).without_slide();
        let u0 = new.from_pose(x, theta);
        let ((a, ca), (o, co)) = refine_both(&new, &old, u0, &opts);
        let facets = (a.u[1] - o.u[1]) / (new.rho * std::f64::consts::TAU / n as f64);
        eprintln!(
            "from ({x}, {theta}): {ca} calls ({} steps), {co} ({} steps) without travel; \
             {facets:.3} facets apart",
            a.steps, o.steps
        );
        if k == 0 {
            assert_eq!(
                (a, ca),
                (o, co),
                "from ({x}, {theta}): no slide, no crawl, the same refinement"
            );
            continue;
        }
        assert!(a.converged && o.converged, "{a:?} {o:?}");
        assert!(
            (a.g - o.g).abs() <= 1e-9 * new.rho
                && (a.u[0] - o.u[0]).abs() <= 1e-6 * new.rho
                && (facets - facets.round()).abs() <= 1e-3
                && facets.abs() <= 64.0,
            "from ({x}, {theta}): {a:?} against {o:?}"
        );
        let dip = ring_dip(&new, a.u, a.g, &WIDE);
        assert!(dip >= -1e-10 * new.rho, "{:?}: {dip:e} lower nearby", a.u);
        assert!(10 * ca <= co, "{ca} calls against {co}");
    }
}
