//! The descents of a refinement round: pattern descent (sliding and crawling where it
//! travels), the contact equations of a four-contact V-bottom, descent along a valley
//! floor's ridge, and their hand-overs to the corner solve of [`corner_solve`].

use super::add;
use super::snap_to_cliffs;
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::{closure, corner_solve, lower_bounds};

/// Pattern descent: from u, steps of length h in `dirs` rotated directions (the set turns
/// by the golden angle between tries, so a narrow descent cone along a ridge is found),
/// moving to the lowest strictly lower sample; on failure after `tries` rotations h halves,
/// down to `h_min`. G never increases. Returns the end point, G there and the step count.
pub fn pattern_descent(
    ex: &ExactEvaluator,
    u0: [f64; 2],
    h0: f64,
    h_min: f64,
    max_steps: usize,
) -> ([f64; 2], f64, usize) {
    let (u, g, steps, _) = pattern_descent_or_crawl(ex, u0, h0, h_min, max_steps, None);
    (u, g, steps)
}

/// Directions per try of the pattern search, and tries per step before the step halves.
const DIRS: usize = 16;
const TRIES: usize = 4;

/// Tries whose directions [`pattern_directions`] holds.
const TABLED_TRIES: usize = 1024;

/// Direction `k` of the try whose phase is `phase`: the search's directions are these
/// bits, tabled or not.
fn direction(phase: f64, k: usize) -> [f64; 2] {
    let a = phase + k as f64 * std::f64::consts::TAU / DIRS as f64;
    [a.cos(), a.sin()]
}

/// The directions of the first [`TABLED_TRIES`] tries of a search, each try's phase the
/// golden angle past the one before, summed as the search sums it: the same bits as
/// [`direction`] computes, without two calls of libm per sample (a fifth of a long
/// refinement's time).
fn pattern_directions() -> &'static [[[f64; 2]; DIRS]] {
    static TABLE: std::sync::OnceLock<Vec<[[f64; 2]; DIRS]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut phase = 0.0f64;
        (0..TABLED_TRIES)
            .map(|_| {
                let row = std::array::from_fn(|k| direction(phase, k));
                phase += golden;
                row
            })
            .collect()
    })
}

/// [`pattern_descent`] for a descent that may slide far or crawl ([`descend_or_solve`]),
/// with `Some(spacing)`: after [`SLIDE`] steps in a row at its longest step, that step
/// doubles, up to `spacing` (a slide towards another basin or the escape goes at a grid
/// spacing a step, as a refinement's first search does, not at the sixteenth of one the
/// corner solve hands on); after [`CRAWL`] steps below [`CRAWL_STEP`] of its first step,
/// it returns with the step it had then (Some). A search that neither slides nor crawls
/// takes the same path to the same bits as `pattern_descent`.
fn pattern_descent_or_crawl(
    ex: &ExactEvaluator,
    u0: [f64; 2],
    h0: f64,
    h_min: f64,
    max_steps: usize,
    slide: Option<f64>,
) -> ([f64; 2], f64, usize, Option<f64>) {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let table = pattern_directions();
    let mut tries = 0usize;
    let mut u = u0;
    let mut g = ex.g(u);
    let mut h = h0;
    let mut phase = 0.0f64;
    let mut steps = 0;
    // The radius up to which G >= g is proven about u (`lower_bounds`), once asked.
    let mut proven: Option<f64> = None;
    let mut stuck = 0usize;
    // Steps below CRAWL_STEP of the first; the longest step, and the steps in a row at it.
    let mut crawled = 0usize;
    let mut cap = h0;
    let mut run = 0usize;
    while h >= h_min && steps < max_steps {
        let mut moved = false;
        for _ in 0..TRIES {
            ex.focus(u, h);
            let mut lower: [(f64, [f64; 2]); DIRS] = [(f64::INFINITY, u); DIRS];
            for (k, slot) in lower.iter_mut().enumerate() {
                let d = match table.get(tries) {
                    Some(row) => row[k],
                    None => direction(phase, k),
                };
                let p = add(u, d, h);
                if let Some(gp) = ex.g_below(p, g) {
                    *slot = (gp, p);
                }
            }
            phase += golden;
            tries += 1;
            // The lowest sample that is not behind a wall: a step whose midpoint is higher
            // than its start crosses a ridge or a cliff of G (into another basin, or
            // through a finger's shaft), which the squeezed part cannot do.
            lower.sort_by(|a, b| a.0.total_cmp(&b.0));
            let best = lower.iter().take_while(|c| c.0 < g).find(|c| {
                let mid = [0.5 * (u[0] + c.1[0]), 0.5 * (u[1] + c.1[1])];
                ex.g(mid) <= g
            });
            if let Some(&(gb, ub)) = best {
                g = gb;
                u = ub;
                moved = true;
                steps += 1;
                break;
            }
        }
        if moved {
            if let Some(spacing) = slide {
                if h < CRAWL_STEP * h0 {
                    crawled += 1;
                    if crawled >= CRAWL {
                        return (u, g, steps, Some(h));
                    }
                }
                run = if h == cap { run + 1 } else { 0 };
                if run >= SLIDE && cap < spacing {
                    cap = (2.0 * cap).min(spacing);
                    run = 0;
                }
            }
            // Grow back a little after a success, so long slides stay cheap.
            h = (h * 1.5).min(cap);
            proven = None;
            stuck = 0;
        } else {
            h *= 0.5;
            // Stuck at u: if G is proven at least g at every sample the smaller steps
            // would take, none of them can move the descent, and it ends here as it would
            // after all of them (the same u, g and step count). Asked only after a few
            // failed steps: a descent crawling along a narrow valley is stuck for one to
            // three halvings at a time, where no proof can hold.
            stuck += 1;
            if ex.switches.proofs() && h >= h_min && stuck >= PROVE_AFTER {
                let r =
                    *proven.get_or_insert_with(|| lower_bounds::proven_radius(ex, u, g, h_min, h));
                if h <= r {
                    break;
                }
            }
        }
    }
    (u, g, steps, None)
}

/// Failed steps in a row after which a stuck pattern descent asks for a proof that it
/// is at a minimum (on the jagged 10,000-gon, 88 % of the stops that end in a move again
/// last at most three halvings).
const PROVE_AFTER: usize = 3;

/// Newton on the contact equations t1 = t2, b3 = b4 (the four-contact V-bottom), with a
/// finite-difference Jacobian. None when it does not converge.
pub fn solve_contacts(ex: &ExactEvaluator, u0: [f64; 2]) -> Option<[f64; 2]> {
    let f = |u: [f64; 2]| {
        let h = ex.heights(u);
        [h[0] - h[1], h[2] - h[3]]
    };
    let mut u = u0;
    let e = closure::CONTACT_TOL * ex.rho;
    for _ in 0..50 {
        let fu = f(u);
        if !(fu[0].is_finite() && fu[1].is_finite()) {
            return None;
        }
        if fu[0].abs().max(fu[1].abs()) <= 1e-14 * ex.rho {
            return Some(u);
        }
        let fx1 = f([u[0] + e, u[1]]);
        let fx0 = f([u[0] - e, u[1]]);
        let ft1 = f([u[0], u[1] + e]);
        let ft0 = f([u[0], u[1] - e]);
        let j = [
            [(fx1[0] - fx0[0]) / (2.0 * e), (ft1[0] - ft0[0]) / (2.0 * e)],
            [(fx1[1] - fx0[1]) / (2.0 * e), (ft1[1] - ft0[1]) / (2.0 * e)],
        ];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !det.is_finite() || det.abs() < 1e-14 {
            return None;
        }
        let du = [
            (j[1][1] * fu[0] - j[0][1] * fu[1]) / det,
            (-j[1][0] * fu[0] + j[0][0] * fu[1]) / det,
        ];
        u = [u[0] - du[0], u[1] - du[1]];
    }
    let fu = f(u);
    (fu[0].abs().max(fu[1].abs()) <= 1e-11 * ex.rho).then_some(u)
}

/// Descent along a valley floor where both fingers of one plate touch (t1 = t2 or
/// b3 = b4) and the other plate has one contact: the floor is a sharp ridge whose descent
/// cone is too narrow for a pattern, so G is minimised along the curve itself (steps
/// along its tangent, projected back onto it by Newton). G never increases.
pub fn ridge_descent(ex: &ExactEvaluator, u0: [f64; 2], h0: f64, h_min: f64) -> ([f64; 2], f64) {
    let act = 1e-6 * ex.rho;
    let h = ex.heights(u0);
    let upper_pair = (h[0] - h[1]).abs() <= act && h[0].is_finite();
    let lower_pair = (h[2] - h[3]).abs() <= act && h[2].is_finite();
    if upper_pair == lower_pair {
        return (u0, ex.g(u0));
    }
    let pair = if upper_pair { (0, 1) } else { (2, 3) };
    let f = |u: [f64; 2]| {
        let h = ex.heights(u);
        h[pair.0] - h[pair.1]
    };
    let e = 1e-8 * ex.rho;
    let grad = |u: [f64; 2]| {
        [
            (f([u[0] + e, u[1]]) - f([u[0] - e, u[1]])) / (2.0 * e),
            (f([u[0], u[1] + e]) - f([u[0], u[1] - e])) / (2.0 * e),
        ]
    };
    let project = |mut u: [f64; 2]| -> Option<[f64; 2]> {
        for _ in 0..30 {
            let fu = f(u);
            if !fu.is_finite() {
                return None;
            }
            if fu.abs() <= 1e-14 * ex.rho {
                return Some(u);
            }
            let g = grad(u);
            let n2 = g[0] * g[0] + g[1] * g[1];
            if n2.partial_cmp(&1e-20) != Some(std::cmp::Ordering::Greater) {
                return None;
            }
            u = [u[0] - fu * g[0] / n2, u[1] - fu * g[1] / n2];
        }
        (f(u).abs() <= 1e-11 * ex.rho).then_some(u)
    };
    let Some(mut u) = project(u0) else {
        return (u0, ex.g(u0));
    };
    let mut g = ex.g(u);
    if g > ex.g(u0) {
        return (u0, ex.g(u0));
    }
    let mut step = h0;
    while step >= h_min {
        let gr = grad(u);
        let l = gr[0].hypot(gr[1]);
        if l.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            break;
        }
        let tau = [-gr[1] / l, gr[0] / l];
        let mut moved = false;
        for sgn in [1.0, -1.0] {
            if let Some(p) = project(add(u, tau, sgn * step)) {
                let gp = ex.g(p);
                if gp < g && (p[0] - u[0]).hypot(p[1] - u[1]) <= 2.0 * step {
                    u = p;
                    g = gp;
                    moved = true;
                    break;
                }
            }
        }
        if moved {
            step = (step * 1.5).min(h0);
        } else {
            step *= 0.5;
        }
    }
    (u, g)
}

/// Pattern descent, the contact equations and ridge descent in turn until none of them
/// lowers G further. G never increases. Returns the end, G there and the pattern steps.
pub fn descend(ex: &ExactEvaluator, u0: [f64; 2], h0: f64, h_min: f64) -> ([f64; 2], f64, usize) {
    let (u, g, steps, ..) = descend_or_solve(ex, u0, h0, h_min, None, usize::MAX);
    (u, g, steps)
}

/// [`descend`]; with `slide` (the grid spacing), the first pattern search slides
/// and crawls ([`pattern_descent_or_crawl`]), and one that crawls ([`CRAWL`] steps below
/// [`CRAWL_STEP`] of its first step) hands over to the corner solve (`corner_solve::solve`, first
/// region [`KSTART`] of the first step), whose converged corner is the end (true). The
/// crawl is a search zigzagging down a valley whose floor is a crease far narrower than
/// its directions' spacing (a finely faceted round part's flat bottom), which the solve
/// follows to its corner in one step (figures: BENCHMARKS.md). A search that neither slides nor crawls goes
/// as in `descend`, to the same bits; one whose solve does not converge goes on from the
/// solve's lowest point with the step it had.
///
/// It returns once its pattern searches have taken `budget` steps (a descent that would
/// take fewer goes to the same bits as with no budget; [`FOOT_CRAWL`](super::FOOT_CRAWL)),
/// and after a crawl the solve did not end beside the foot of a cliff that
/// [`snap_to_cliffs`] would move to (the last true: the refinement slides along the foot at
/// once, in a few hundred calls of G, where a search creeping along it takes tens of
/// thousands of steps; BENCHMARKS.md).
fn descend_or_solve(
    ex: &ExactEvaluator,
    u0: [f64; 2],
    h0: f64,
    h_min: f64,
    slide: Option<f64>,
    budget: usize,
) -> ([f64; 2], f64, usize, bool, bool) {
    let (mut u, mut g, mut steps, crawling) =
        pattern_descent_or_crawl(ex, u0, h0, h_min, budget.min(50_000), slide);
    if let (Some(h), Some(spacing)) = (crawling, slide) {
        match corner_solve::solve(ex, u, g, KSTART * h0, spacing, h_min) {
            Some(s) if s.converged => return (s.u, s.g, steps + 1, true, false),
            Some(s) => {
                u = s.u;
                steps += 1;
            }
            None => {}
        }
        let gu = ex.g(u);
        if snap_to_cliffs(ex, u, gu + 1e-10 * ex.rho, 1e-4 * ex.rho).is_some() {
            return (u, gu, steps, false, true);
        }
        // From the solve's lowest point (G there is the search's first sample).
        let left = budget.min(50_000).saturating_sub(steps);
        let (up, gp, n) = pattern_descent(ex, u, h, h_min, left);
        (u, g) = (up, gp);
        steps += n;
    }
    for _ in 0..8 {
        if steps >= budget {
            break;
        }
        let before = g;
        if let Some(us) = solve_contacts(ex, u) {
            let gs = ex.g(us);
            if gs <= g && (us[0] - u[0]).hypot(us[1] - u[1]) <= h0 {
                u = us;
                g = gs;
            }
        }
        let (ur, gr) = ridge_descent(ex, u, h0, h_min);
        if gr < g {
            u = ur;
            g = gr;
        }
        let left = budget.saturating_sub(steps).min(50_000);
        let (up, gp, n) = pattern_descent(ex, u, (h0 * 0.01).max(h_min * 4.0), h_min, left);
        steps += n;
        if gp < g {
            u = up;
            g = gp;
        }
        if g.partial_cmp(&before) != Some(std::cmp::Ordering::Less) {
            break;
        }
    }
    (u, g, steps, false, false)
}

/// Steps below [`CRAWL_STEP`] of its first step after which a pattern search crawls
/// ([`descend_or_solve`]). The jagged parts' and the bundled parts' grid minima refine in
/// at most some tens of steps in all.
const CRAWL: usize = 64;
/// The step, as a share of the first, below which a pattern search that keeps moving
/// crawls ([`CRAWL`]): on the regular 20,000-gon it zigzags down the crease at 1e-4 to
/// 5e-4 of it, on the 100,000-gon at 1e-5 to 1e-7.
const CRAWL_STEP: f64 = 1e-3;

/// Steps in a row at its longest step after which a pattern search slides
/// ([`pattern_descent_or_crawl`]): a sixteenth of a spacing each, a spacing in all.
const SLIDE: usize = 16;

/// The corner solve's first trust region is h0 / KDIV: a grid minimum lies within a
/// spacing of its exact minimum, a wider region holds many more candidate edges on a
/// jagged outline, and a step that long may leave a basin narrower than a spacing.
const KDIV: f64 = 16.0;

/// The descent of a refinement round: the corner solve (`corner_solve::solve`) from u0, its
/// trust region starting at h0 / [`KDIV`] and growing to at most a grid spacing; where it
/// converges, that corner is the descent's end (true: the round's cliff and vertex-line
/// searches are not needed), else [`descend`] goes on from the lowest point it reached
/// (and from u0 with h0 where it could not be built). G never increases.
///
/// Disc fingers: a disc on a finely faceted round outline rests within reach of hundreds
/// of facets, so the solve's trust regions (their candidate edges capped) stay far below
/// a spacing and it travels slowly. The pattern search travels there first, until its
/// step is [`DISC_HANDOVER`] of the first, and the solve goes on from there, its first region
/// [`KSTART`] of that step. There G has a crease (each plate's two fingers touching
/// alike) rippled by the facets: the pattern search stalls against it (its descent cone
/// along the crease is far narrower than its 16 directions' spacing) and crawled along it
/// in thousands of steps, where the solve follows the crease to the ripple's corner in a
/// few (`tests/it/corner_solve.rs`).
///
/// `budget` caps the pattern steps after the solve, and the last true says the descent
/// crawled to a cliff's foot ([`descend_or_solve`]).
pub(super) fn descend_quick(
    ex: &ExactEvaluator,
    u0: [f64; 2],
    h0: f64,
    spacing: f64,
    h_min: f64,
    budget: usize,
) -> ([f64; 2], f64, usize, bool, bool) {
    // Where the solve starts, after how many pattern steps, its first region, and the
    // pattern search's first step where it cannot be built.
    let (u1, g1, n1, delta, h_back) = if ex.gripper.finger_radius() > 0.0 {
        let h_handover = (DISC_HANDOVER * h0).max(h_min);
        let (u1, g1, n1) = pattern_descent(ex, u0, h0, h_handover, 50_000);
        (u1, g1, n1, KSTART * h0, h_handover)
    } else {
        (u0, ex.g(u0), 0, h0 / KDIV, h0)
    };
    // Point fingers: the descent after an unconverged solve slides and hands a crawl over
    // to the solve again (discs have travelled first, above).
    let slide = (ex.switches.slide() && ex.gripper.finger_radius() == 0.0).then_some(spacing);
    match corner_solve::solve(ex, u1, g1, delta, spacing, h_min) {
        Some(s) if s.converged => (s.u, s.g, n1 + 1, true, false),
        Some(s) => {
            let (u, g, n, kinked, foot) = descend_or_solve(ex, s.u, delta, h_min, slide, budget);
            (u, g, n1 + n + 1, kinked, foot)
        }
        None => {
            let (u, g, n, kinked, foot) = descend_or_solve(ex, u1, h_back, h_min, slide, budget);
            (u, g, n1 + n, kinked, foot)
        }
    }
}

/// Where a disc's pattern search hands over to the corner solve: its step, as a share of
/// the first step.
const DISC_HANDOVER: f64 = 1e-4;
/// The disc corner solve's first trust region, as a share of the first step.
const KSTART: f64 = 1e-2;
