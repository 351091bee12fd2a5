//! The exact minimum of a basin and the shape of its bottom, on the exact evaluator
//! [`Exact`] (in [`exact`](super::exact), re-exported here). Distances are measured in
//! (x, rho * theta), rho the part's radius about its origin, so both coordinates are
//! lengths.
//!
//! **The descent.** With point fingers a refinement descends by the corner solve of
//! [`kink`](super::kink): G near a pose is a sum of two maxima of the edges' smooth
//! heights, so its V-shaped minima are solved for directly (a handful of calls of G) rather
//! than closed in on by a pattern search halving its step some thirty times (some 12,800
//! calls per minimum on a zig-zag 10,000-gon). Its first trust region is a sixteenth of a
//! grid spacing, and it keeps to the basin it starts in, where the pattern search (steps
//! up to a spacing long, along the lowest of 16 directions) took some grid minima of
//! convex39's round basins at 256 x 360 to a V-bottom 16 spacings away. Disc fingers
//! descend by the pattern search down to 1e-4 of its first step (it travels well, and a
//! disc's solve travels slowly on a finely faceted round outline) and then by the corner
//! solve. Where it does not converge (a round bottom, a stroke's clamp), the pattern
//! search, the contact equations, the valley floors and the cliffs' feet go on as before
//! ([`Exact::without_kinks`] refines that way throughout, the baseline of the tests).

use serde::{Deserialize, Serialize};

pub use super::exact::{Exact, WindowStats};
use super::floor;
use crate::eval::reference;
use crate::model::Gripper;

/// The shape of a basin's bottom (docs/model.md section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Bottom {
    /// G grows at least linearly in every direction: first-order form closure.
    V,
    /// A strict minimum, flat to first order in some direction.
    Round,
    /// G stays at its minimum along some direction over a finite stretch.
    Flat,
}

impl std::fmt::Display for Bottom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Bottom {
    pub fn name(self) -> &'static str {
        match self {
            Bottom::V => "v",
            Bottom::Round => "round",
            Bottom::Flat => "flat",
        }
    }
}

/// Knobs of the refinement and the classification.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BottomOptions {
    /// Least directional slope (dimensionless: G per unit of (x, rho theta)) of a `v`.
    pub v_slope: f64,
    /// Directions sampled around the minimum.
    pub directions: usize,
    /// Radii (fractions of rho) at which the slopes are sampled.
    pub radii: [f64; 2],
    /// G within this fraction of rho of the minimum counts as "not higher" (flat test).
    pub flat_tol: f64,
    /// The refinement stops below this step (fraction of rho).
    pub min_step: f64,
}

impl Default for BottomOptions {
    fn default() -> Self {
        BottomOptions {
            v_slope: 1e-4,
            directions: 360,
            radii: [1e-6, 1e-4],
            flat_tol: 1e-9,
            min_step: 1e-12,
        }
    }
}

#[inline]
fn add(u: [f64; 2], d: [f64; 2], h: f64) -> [f64; 2] {
    [u[0] + h * d[0], u[1] + h * d[1]]
}

/// Pattern descent: from u, steps of length h in `dirs` rotated directions (the set turns
/// by the golden angle between tries, so a narrow descent cone along a ridge is found),
/// moving to the lowest strictly lower sample; on failure after `tries` rotations h halves,
/// down to `h_min`. G never increases. Returns the end point, G there and the step count.
pub fn pattern_descent(
    ex: &Exact,
    u0: [f64; 2],
    h0: f64,
    h_min: f64,
    max_steps: usize,
) -> ([f64; 2], f64, usize) {
    let (u, g, steps, _) = pattern_descent_or_crawl(ex, u0, h0, h_min, max_steps, None);
    (u, g, steps)
}

/// [`pattern_descent`] for a descent that may slide far or crawl ([`descend_or_solve`]),
/// with `Some(spacing)`: after [`SLIDE`] steps in a row at its longest step, that step
/// doubles, up to `spacing` (a slide towards another basin or the escape goes at a grid
/// spacing a step, as a refinement's first search does, not at the sixteenth of one the
/// corner solve hands on); after [`CRAWL`] steps below [`CRAWL_STEP`] of its first step,
/// it returns with the step it had then (Some). A search that neither slides nor crawls
/// takes the same path to the same bits as `pattern_descent`.
fn pattern_descent_or_crawl(
    ex: &Exact,
    u0: [f64; 2],
    h0: f64,
    h_min: f64,
    max_steps: usize,
    travel: Option<f64>,
) -> ([f64; 2], f64, usize, Option<f64>) {
    const DIRS: usize = 16;
    const TRIES: usize = 4;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut u = u0;
    let mut g = ex.g(u);
    let mut h = h0;
    let mut phase = 0.0f64;
    let mut steps = 0;
    // The radius up to which G >= g is proven about u (`floor`), once asked.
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
                let a = phase + k as f64 * std::f64::consts::TAU / DIRS as f64;
                let p = add(u, [a.cos(), a.sin()], h);
                if let Some(gp) = ex.g_below(p, g) {
                    *slot = (gp, p);
                }
            }
            phase += golden;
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
            if let Some(spacing) = travel {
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
            if ex.proofs && h >= h_min && stuck >= PROVE_AFTER {
                let r = *proven.get_or_insert_with(|| floor::proven_radius(ex, u, g, h_min, h));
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
pub fn solve_contacts(ex: &Exact, u0: [f64; 2]) -> Option<[f64; 2]> {
    let f = |u: [f64; 2]| {
        let h = ex.heights(u);
        [h[0] - h[1], h[2] - h[3]]
    };
    let mut u = u0;
    let e = super::closure::CONTACT_TOL * ex.rho;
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
pub fn ridge_descent(ex: &Exact, u0: [f64; 2], h0: f64, h_min: f64) -> ([f64; 2], f64) {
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
pub fn descend(ex: &Exact, u0: [f64; 2], h0: f64, h_min: f64) -> ([f64; 2], f64, usize) {
    let (u, g, steps, ..) = descend_or_solve(ex, u0, h0, h_min, None, usize::MAX);
    (u, g, steps)
}

/// [`descend`]; with `travel` (the grid spacing), the first pattern search slides
/// and crawls ([`pattern_descent_or_crawl`]), and one that crawls ([`CRAWL`] steps below
/// [`CRAWL_STEP`] of its first step) hands over to the corner solve (`kink::solve`, first
/// region [`KSTART`] of the first step), whose converged corner is the end (true). The
/// crawl is a search zigzagging down a valley whose floor is a crease far narrower than
/// its directions' spacing: on a finely faceted round part (a regular 100,000-gon's flat
/// bottom) it took 8,000 steps of 1e-7 to 1e-9 of a spacing, where the solve follows the
/// crease to its corner in one; the slide there, from the far side of the cage, took
/// 1,400 steps of a sixteenth of a spacing. A search that neither slides nor crawls goes
/// as in `descend`, to the same bits; one whose solve does not converge goes on from the
/// solve's lowest point with the step it had.
///
/// It returns once its pattern searches have taken `budget` steps (a descent that would
/// take fewer goes to the same bits as with no budget; [`FOOT_CRAWL`]), and, where the
/// refinement slides ([`Exact::without_slides`]), after a crawl the solve did not end
/// beside the foot of a cliff that [`snap_to_cliffs`] would move to (the last true: the
/// refinement slides along it at once). There the search crept on along the foot: on a
/// scroll's spiral, 50,000 steps at 1e-8 of a spacing and then 21,000 more, 28 spacings
/// in all, where the slide follows the foot in a few hundred calls of G.
fn descend_or_solve(
    ex: &Exact,
    u0: [f64; 2],
    h0: f64,
    h_min: f64,
    travel: Option<f64>,
    budget: usize,
) -> ([f64; 2], f64, usize, bool, bool) {
    let (mut u, mut g, mut steps, crawling) =
        pattern_descent_or_crawl(ex, u0, h0, h_min, budget.min(50_000), travel);
    if let (Some(h), Some(spacing)) = (crawling, travel) {
        match super::kink::solve(ex, u, g, KSTART * h0, spacing, h_min) {
            Some(s) if s.converged => return (s.u, s.g, steps + 1, true, false),
            Some(s) => {
                u = s.u;
                steps += 1;
            }
            None => {}
        }
        if ex.slides {
            let gu = ex.g(u);
            if snap_to_cliffs(ex, u, gu + 1e-10 * ex.rho, 1e-4 * ex.rho).is_some() {
                return (u, gu, steps, false, true);
            }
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

/// The descent of a refinement round: the corner solve (`kink::solve`) from u0, its
/// trust region starting at h0 / [`KDIV`] and growing to at most a grid spacing; where it
/// converges, that corner is the descent's end (true: the round's cliff and vertex-line
/// searches are not needed), else [`descend`] goes on from the lowest point it reached
/// (and from u0 with h0 where it could not be built). G never increases.
///
/// Disc fingers: a disc on a finely faceted round outline rests within reach of hundreds
/// of facets, so the solve's trust regions (their candidate edges capped) stay far below
/// a spacing and it travels slowly. The pattern search travels there first, until its
/// step is [`TRAVEL`] of the first, and the solve goes on from there, its first region
/// [`KSTART`] of that step. There G has a crease (each plate's two fingers touching
/// alike) rippled by the facets: the pattern search stalls against it (its descent cone
/// along the crease is far narrower than its 16 directions' spacing) and crawled along it
/// in thousands of steps, where the solve follows the crease to the ripple's corner in a
/// few (`tests/it/kink.rs`).
///
/// `budget` caps the pattern steps after the solve, and the last true says the descent
/// crawled to a cliff's foot ([`descend_or_solve`]).
fn descend_quick(
    ex: &Exact,
    u0: [f64; 2],
    h0: f64,
    spacing: f64,
    h_min: f64,
    budget: usize,
) -> ([f64; 2], f64, usize, bool, bool) {
    // Where the solve starts, after how many pattern steps, its first region, and the
    // pattern search's first step where it cannot be built.
    let (u1, g1, n1, delta, h_back) = if ex.gripper.finger_radius() > 0.0 {
        let h_travel = (TRAVEL * h0).max(h_min);
        let (u1, g1, n1) = pattern_descent(ex, u0, h0, h_travel, 50_000);
        (u1, g1, n1, KSTART * h0, h_travel)
    } else {
        (u0, ex.g(u0), 0, h0 / KDIV, h0)
    };
    // Point fingers: the descent after an unconverged solve slides and hands a crawl over
    // to the solve again (discs have travelled first, above).
    let travel = (ex.travel && ex.gripper.finger_radius() == 0.0).then_some(spacing);
    match super::kink::solve(ex, u1, g1, delta, spacing, h_min) {
        Some(s) if s.converged => (s.u, s.g, n1 + 1, true, false),
        Some(s) => {
            let (u, g, n, kinked, foot) = descend_or_solve(ex, s.u, delta, h_min, travel, budget);
            (u, g, n1 + n + 1, kinked, foot)
        }
        None => {
            let (u, g, n, kinked, foot) = descend_or_solve(ex, u1, h_back, h_min, travel, budget);
            (u, g, n1 + n, kinked, foot)
        }
    }
}

/// Where a disc's pattern search hands over to the corner solve: its step, as a share of
/// the first step.
const TRAVEL: f64 = 1e-4;
/// The disc corner solve's first trust region, as a share of the first step.
const KSTART: f64 = 1e-2;

/// The vertical lines along which G has cliffs and kinks: each finger's line for point
/// fingers, the two edges of each disc's strip.
fn cliff_lines(gripper: &Gripper) -> Vec<f64> {
    let r = gripper.finger_radius();
    let mut lines = Vec::with_capacity(8);
    for &f in &gripper.fingers() {
        if r > 0.0 {
            lines.extend([f - r, f + r]);
        } else {
            lines.push(f);
        }
    }
    lines
}

/// The side of a vertical line the part lies on at a vertex on it, from its neighbours'
/// offsets `a`, `b` past the line: +1 (both at or right of it), -1 (both at or left), 0
/// (one on each side: the line crosses the boundary there, no cliff).
fn part_side(a: f64, b: f64) -> f64 {
    if a >= 0.0 && b >= 0.0 {
        1.0
    } else if a <= 0.0 && b <= 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Minima on cliffs. Where a finger's line (a disc's strip edge) passes exactly through a
/// vertex of the part whose edges stay on one side, or along an edge, G jumps: the part
/// would cut the finger's shaft. A minimum often sits at the foot of such a cliff, and in
/// the corner where two of them meet (an edge upright on the line) it is the end of a
/// valley so narrow and flat that no descent resolves it. This proposes the poses exactly
/// at the foot of every cliff within `reach` of u (the vertex or the edge put on the line,
/// offset by about 1e-13 rho to the side where the finger misses) and returns the lowest if it
/// is lower than `g`.
pub fn snap_to_cliffs(ex: &Exact, u: [f64; 2], g: f64, reach: f64) -> Option<([f64; 2], f64)> {
    let (x, theta) = ex.to_pose(u);
    let verts = ex.part.vertices();
    let n = verts.len();
    let poly = reference::place(ex.part, x, theta);
    let lines = cliff_lines(ex.gripper);
    let mut best: Option<([f64; 2], f64)> = None;
    let mut consider = |uc: [f64; 2]| {
        let gc = ex.g(uc);
        if gc < best.map_or(g, |b| b.1) {
            best = Some((uc, gc));
        }
    };
    for &s in &lines {
        // Far enough past the line that the finger misses in f64, and no farther.
        let eta = (1e-13 * ex.rho).max(64.0 * f64::EPSILON * (x.abs() + s.abs() + ex.rho));
        for v in 0..n {
            let p = poly[v];
            if (p[0] - s).abs() > reach {
                continue;
            }
            let (a, b) = (poly[(v + n - 1) % n][0] - p[0], poly[(v + 1) % n][0] - p[0]);
            // The part's side of the vertex (both neighbours there).
            let dir = part_side(a, b);
            if dir != 0.0 {
                consider([x + (s + dir * eta - p[0]), u[1]]);
            }
            // An edge from v nearly along the line: stand it upright on the line.
            let w = (v + 1) % n;
            if (poly[w][0] - s).abs() <= reach {
                let d = [verts[w][0] - verts[v][0], verts[w][1] - verts[v][1]];
                // (R(t) d).x = cos t d.x - sin t d.y = 0: t = atan2(d.x, d.y) + k pi.
                let t0 = d[0].atan2(d[1]);
                let k = ((theta - t0) / std::f64::consts::PI).round();
                let t = t0 + k * std::f64::consts::PI;
                let q = reference::place(ex.part, x, t);
                // The edge's outward normal (dy, -dx) points away from the part.
                let side = if q[w][1] - q[v][1] > 0.0 { -1.0 } else { 1.0 };
                consider([x + (s + side * eta - q[v][0]), t * ex.rho]);
            }
        }
    }
    best
}

/// Descent along the curves where a vertex of the part lies exactly on a finger's line
/// (or a disc's strip edge). G has a kink across each: a valley where the finger sits in
/// a reflex corner (a notch), a cliff where the vertex's edges stay on one side (the
/// finger slipping off; the curve is then followed at its foot, 1e-13 rho to the side
/// where the finger misses). Minima often lie on these curves, at the end of a valley far
/// too narrow for a pattern search, so G is minimised along each curve within `reach` of
/// u by a one-dimensional search in theta. Returns the lowest point found if it is lower
/// than `g`.
pub fn along_vertex_lines(
    ex: &Exact,
    u: [f64; 2],
    g: f64,
    reach: f64,
    h0: f64,
) -> Option<([f64; 2], f64)> {
    along_vertex_lines_within(ex, u, g, reach, h0, 1e3 * reach.max(h0), f64::INFINITY)
}

/// [`along_vertex_lines`], each search ending once it is more than `travel` (in rho theta)
/// from u and taking steps of at most `max_step` (in rho theta; infinity: unbounded, as
/// `along_vertex_lines`, whose searches stop 1e3 `reach.max(h0)` from u).
fn along_vertex_lines_within(
    ex: &Exact,
    u: [f64; 2],
    g: f64,
    reach: f64,
    h0: f64,
    travel: f64,
    max_step: f64,
) -> Option<([f64; 2], f64)> {
    let (x, theta) = ex.to_pose(u);
    let verts = ex.part.vertices();
    let n = verts.len();
    let (s0, c0) = theta.sin_cos();
    let placed_x = |p: [f64; 2], s: f64, c: f64| c * p[0] - s * p[1];
    let lines = cliff_lines(ex.gripper);
    let mut best: Option<([f64; 2], f64)> = None;
    for &line in &lines {
        let eta = (1e-13 * ex.rho).max(64.0 * f64::EPSILON * (x.abs() + line.abs() + ex.rho));
        for v in 0..n {
            let pv = verts[v];
            let xv = x + placed_x(pv, s0, c0);
            if (xv - line).abs() > reach {
                continue;
            }
            let a = placed_x(verts[(v + n - 1) % n], s0, c0) - placed_x(pv, s0, c0);
            let b = placed_x(verts[(v + 1) % n], s0, c0) - placed_x(pv, s0, c0);
            // On a cliff, follow its foot on the side where the finger misses.
            let off = part_side(a, b) * eta;
            let pose = |t: f64| -> [f64; 2] {
                let (s, c) = t.sin_cos();
                [line + off - placed_x(pv, s, c), t * ex.rho]
            };
            let at = |t: f64| -> ([f64; 2], f64) {
                let uc = pose(t);
                (uc, ex.g(uc))
            };
            let (mut ub, mut gb) = at(theta);
            let mut step = (h0 / ex.rho).max(1e-9);
            let step_cap = max_step / ex.rho;
            let t_min = 1e-13;
            let mut t = theta;
            let mut evals = 0;
            while step >= t_min && evals < 400 {
                let mut moved = false;
                for sgn in [1.0, -1.0] {
                    let uc = pose(t + sgn * step);
                    evals += 1;
                    // Lower, and not across a wall: the midpoint on the curve must not be
                    // higher.
                    let Some(gc) = ex.g_below(uc, gb) else {
                        continue;
                    };
                    if at(t + 0.5 * sgn * step).1 <= gb {
                        t += sgn * step;
                        ub = uc;
                        gb = gc;
                        moved = true;
                        break;
                    }
                }
                step = if moved {
                    (step * 2.0).min(step_cap)
                } else {
                    step * 0.5
                };
                // Stay near where the search started (this is a local refinement).
                if (t - theta).abs() * ex.rho > travel {
                    break;
                }
            }
            if gb < best.map_or(g, |q| q.1) {
                best = Some((ub, gb));
            }
        }
    }
    best
}

/// Whether the escape set (G = +inf: a plate no longer touches the part) lies within 1e-4
/// rho of u. A refinement that ends there found no minimum: G falls all the way to the
/// place where the part slips out between the fingers, so the grid minimum it started
/// from holds nothing.
pub fn touches_escape(ex: &Exact, u: [f64; 2]) -> bool {
    if ex.proofs && escape_free(ex, u, 1e-4 * ex.rho) {
        return false;
    }
    [1e-9, 1e-6, 1e-4].iter().any(|&r| {
        // One window about u serves the circle's 64 calls (speed only).
        ex.focus(u, r * ex.rho);
        (0..64).any(|k| {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            ex.g(add(u, [a.cos(), a.sin()], r * ex.rho)) == f64::INFINITY
        })
    })
}

/// Whether G is finite at every pose the evaluator can form within `r` of u (rounding
/// included): no plate misses the part there, and the stroke has no maximum. A polygon's
/// boundary is a closed loop, so a vertical line x = f between its leftmost and its
/// rightmost vertex meets one of its edges, and the evaluator counts an edge whose ends
/// lie on either side of f or on it (`reference::segment_at`): that finger's height is
/// finite. So where the placed hull's extent at u, narrowed by how far any vertex can
/// move within r (r in x, |p| r / rho by the turn) and by a bound on the rounding, holds
/// a finger of each plate (the lower plate's mirror keeps x), none of
/// [`touches_escape`]'s samples is escape, and its answer is known without them.
fn escape_free(ex: &Exact, u: [f64; 2], r: f64) -> bool {
    if ex.gripper.stroke().max() < f64::INFINITY {
        return false;
    }
    let (hull, big) = ex.hull.get_or_init(|| {
        let v = ex.part.vertices();
        let hull: Vec<[f64; 2]> = crate::model::part::hull_indices(v)
            .into_iter()
            .map(|k| v[k])
            .collect();
        let big = hull
            .iter()
            .fold(0.0f64, |m, p| m.max(p[0].abs() + p[1].abs()));
        (hull, big)
    });
    let big = *big;
    let theta = u[1] / ex.rho;
    let (s, c) = theta.sin_cos();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in hull {
        let x = c * p[0] - s * p[1];
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let f = ex.gripper.fingers();
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // The turn moves a vertex by at most |p| dtheta, and r bounds both dx and rho dtheta
    // (with room for the circle's own rounding); the slop bounds the rounding of both
    // placements (theta itself, sin and cos, the products, the shift by x) many times over.
    let reach = r * (1.0 + 1e-6) * (1.0 + big / ex.rho);
    let slop = 1e-12 * (big + u[0].abs() + fmax) + 64.0 * f64::EPSILON * big * (theta.abs() + 2.0);
    let (lo, hi) = (lo + u[0] + reach + slop, hi + u[0] - reach - slop);
    let inside = |v: f64| lo <= v && v <= hi;
    (inside(f[0]) || inside(f[1])) && (inside(f[2]) || inside(f[3]))
}

/// Samples of a ring that one window serves: a window about an arc of 20 samples (of the
/// refinement's 360 directions) holds far fewer candidates than one about the whole
/// circle, whose scans grow with the teeth it spans (a ring of 1e-3 rho on the jagged
/// 100,000-gon spans some 8 teeth: its analysis took 2.3 s with one window, 1.4 s so;
/// arcs of 10 and 40 samples 1.47 and 1.43 s).
const RING_ARC: usize = 20;

/// Samples G on a circle of radius r around u: the least slope (G(u + r d) - G(u)) / r
/// and the point where it is least. The best of `n` sampled directions is sharpened by a
/// golden-section search on the angle (the least slope of a V sits at a kink, narrower
/// than any fixed sampling).
fn ring(ex: &Exact, u: [f64; 2], g0: f64, r: f64, n: usize) -> (f64, [f64; 2]) {
    let slope = |a: f64| {
        let p = add(u, [a.cos(), a.sin()], r);
        ((ex.g(p) - g0) / r, p)
    };
    let step = std::f64::consts::TAU / n as f64;
    // The calls to come lie on the arc of `w` radians centred at angle a, within the half
    // chord 2 r sin(w / 4) of its middle: one window there serves them (speed only).
    let arc_focus = |a: f64, w: f64| {
        ex.focus(
            add(u, [a.cos(), a.sin()], r),
            2.0 * r * (0.25 * w).sin() * (1.0 + 1e-6),
        );
    };
    let samples: Vec<(f64, [f64; 2])> = (0..n)
        .map(|k| {
            if k % RING_ARC == 0 {
                let m = RING_ARC.min(n - k);
                arc_focus((k as f64 + 0.5 * (m - 1) as f64) * step, m as f64 * step);
            }
            slope(k as f64 * step)
        })
        .collect();
    let mut best = (f64::INFINITY, u);
    for s in &samples {
        if s.0 < best.0 {
            best = *s;
        }
    }
    if !best.0.is_finite() {
        return best;
    }
    // Sharpen the lowest few local minima of the sampled slopes (a V's least slope sits
    // at a kink, and next to a cliff it sits at the cliff's edge: the slope is least just
    // on the feasible side, so the best value seen is kept, not the bracket's middle).
    let mut local: Vec<usize> = (0..n)
        .filter(|&k| {
            let (l, r2) = (samples[(k + n - 1) % n].0, samples[(k + 1) % n].0);
            samples[k].0 <= l && samples[k].0 <= r2
        })
        .collect();
    local.sort_by(|&a, &b| samples[a].0.total_cmp(&samples[b].0));
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for &k in local.iter().take(4) {
        let a0 = k as f64 * step;
        arc_focus(a0, 2.0 * step);
        let (mut lo, mut hi) = (a0 - step, a0 + step);
        let mut m1 = hi - gr * (hi - lo);
        let mut m2 = lo + gr * (hi - lo);
        let (mut e1, mut e2) = (slope(m1), slope(m2));
        for _ in 0..60 {
            for e in [e1, e2] {
                if e.0 < best.0 {
                    best = e;
                }
            }
            if e1.0 <= e2.0 {
                hi = m2;
                m2 = m1;
                e2 = e1;
                m1 = hi - gr * (hi - lo);
                e1 = slope(m1);
            } else {
                lo = m1;
                m1 = m2;
                e1 = e2;
                m2 = lo + gr * (hi - lo);
                e2 = slope(m2);
            }
        }
        for e in [e1, e2] {
            if e.0 < best.0 {
                best = e;
            }
        }
    }
    best
}

/// The refined minimum near u0 = (x, rho theta) (a grid minimum, with `spacing` its grid
/// spacing): the corner solve of `kink` (for disc fingers after a pattern search's
/// travel; where it does not converge, pattern descent, the contact equations where they
/// hold, descent along vertex-on-line curves and the foot of any
/// cliff within reach, [`snap_to_cliffs`]), and a check on rings around the result that
/// nothing nearby is lower (if something is, the descent follows it). Returns the end, G
/// there, the descent steps taken and whether it converged (it ended where no ring around
/// the end is lower, rather than running out of rounds while G kept falling). The squeeze
/// uses it too: a squeeze ends where this refinement ends, at a minimum that no ring
/// around it can lower.
pub fn refine_counted(
    ex: &Exact,
    u0: [f64; 2],
    spacing: f64,
    opts: &BottomOptions,
) -> ([f64; 2], f64, usize, bool) {
    let r = refine(ex, u0, spacing, opts);
    (r.u, r.g, r.steps, r.converged)
}

/// What [`refine`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// The end (x, rho theta) and G there.
    pub u: [f64; 2],
    pub g: f64,
    /// Descent steps taken.
    pub steps: usize,
    /// It ended where no ring around the end is lower (rather than running out of rounds
    /// while G kept falling).
    pub converged: bool,
    /// G is proven above g + 3 `flat_tol` rho at every pose between 1e-8 rho and
    /// `radii[0]` rho of the end: a strict minimum, which no flat bottom runs through.
    pub sharp: bool,
}

/// [`refine_counted`], with whether the end is a sharp minimum.
pub fn refine(ex: &Exact, u0: [f64; 2], spacing: f64, opts: &BottomOptions) -> Refined {
    let h_min = opts.min_step * ex.rho;
    let mut u = u0;
    let mut h0 = spacing;
    let mut g = ex.g(u);
    let mut steps = 0;
    // G within this of a lower value counts as no lower: a refinement this close in G is
    // far below anything the report resolves, and it keeps a minimum found at the foot of
    // a cliff there instead of drifting 1e-13 lower along a valley that never reaches it.
    let settle = 1e-10 * ex.rho;
    // The last foot of a cliff moved to, and G there.
    let mut anchor: Option<([f64; 2], f64)> = None;
    let mut converged = false;
    let mut sharp = false;
    // Rounds in a row that ended in a snap to a cliff's foot ([`SLIDE_SNAPS`]).
    let mut snapped = 0usize;
    for _round in 0..120 {
        // A round from a cliff's foot may creep along it ([`FOOT_CRAWL`]).
        let budget = if ex.slides && snapped > 0 {
            FOOT_CRAWL
        } else {
            usize::MAX
        };
        let (uc, gc, n, kinked, foot) = if ex.kinks {
            descend_quick(ex, u, h0, spacing, h_min, budget)
        } else {
            let (a, b, c) = descend(ex, u, h0, h_min);
            (a, b, c, false, false)
        };
        steps += n;
        let crawled = foot || n >= budget;
        match anchor {
            Some((ua, ga)) if gc >= ga - settle => {
                u = ua;
                g = ga;
            }
            _ => {
                u = uc;
                g = gc;
            }
        }
        // At the foot of a cliff within reach? Descend on from there with small steps
        // (the minimum may lie further along the cliff). Not after a corner solve that
        // converged: its walls hold the descent at a cliff's foot already, and its pieces
        // follow a notch's valley to its end, so these two searches (each a scan of the
        // whole outline) would find nothing lower.
        if !kinked && anchor.is_none_or(|(ua, _)| ua != u) {
            if let Some((p, gp)) = snap_to_cliffs(ex, u, g + settle, 1e-4 * ex.rho) {
                u = p;
                g = gp;
                anchor = Some((p, gp));
                steps += 1;
                h0 = (1e-6 * ex.rho).max(h_min * 4.0);
                snapped += 1;
                if ex.slides && (snapped >= SLIDE_SNAPS || crawled) {
                    if let Some((q, gq)) = slide_along_cliff(ex, u, g - settle, h0, spacing, settle)
                    {
                        u = q;
                        g = gq;
                        anchor = None;
                        steps += 1;
                        h0 = (spacing * 0.25).max(h_min * 4.0);
                        snapped = 0;
                    }
                }
                continue;
            }
        }
        snapped = 0;
        // Along a valley or a cliff foot where a vertex sits on a finger's line?
        let along = (!kinked)
            .then(|| along_vertex_lines(ex, u, g - settle, 1e-6 * ex.rho, h0))
            .flatten();
        if let Some((p, gp)) = along {
            u = p;
            g = gp;
            anchor = None;
            steps += 1;
            h0 = (spacing * 0.25).max(h_min * 4.0);
            continue;
        }
        // Anything lower nearby? First whether G rises by more than the flat tolerance all
        // round from 1e-8 rho out to the first radius: that answers the two inner rings
        // (G is above g - settle there), and says the end is a strict minimum.
        let mut lower = None;
        sharp = ex.proofs
            && floor::proven_between(
                ex,
                u,
                g + 3.0 * opts.flat_tol * ex.rho,
                1e-8 * ex.rho,
                opts.radii[0] * ex.rho,
            );
        for &r in &[1e-8, opts.radii[0], opts.radii[1], 1e-3] {
            if sharp && r <= opts.radii[0] {
                continue;
            }
            // A ring finds something lower only at a point below g - settle: where G is
            // proven at least that all round, the ring would come back empty.
            let rr = r * ex.rho;
            if ex.proofs && floor::proven_between(ex, u, g - settle, rr, rr) {
                continue;
            }
            let (s, p) = ring(ex, u, g, rr, opts.directions);
            if s < 0.0 && ex.g(p) < g - settle {
                lower = Some(p);
                break;
            }
        }
        match lower {
            Some(p) => {
                // The ring found the way down a valley too narrow for the pattern: follow
                // that direction with doubling steps while G keeps falling.
                let d = [p[0] - u[0], p[1] - u[1]];
                let mut best = (ex.g(p), p);
                let mut t = 2.0;
                while t < 1e9 {
                    let q = add(u, d, t);
                    let gq = ex.g(q);
                    let mid = add(u, d, 0.5 * (t + t / 2.0));
                    if gq < best.0 && ex.g(mid) <= best.0 {
                        best = (gq, q);
                        t *= 2.0;
                    } else {
                        break;
                    }
                }
                u = best.1;
                g = best.0;
                anchor = None;
                steps += 1;
                h0 = (spacing * 0.25).max(h_min * 4.0);
            }
            None => {
                converged = true;
                break;
            }
        }
    }
    Refined {
        u,
        g,
        steps,
        converged,
        sharp: sharp && converged,
    }
}

/// Rounds in a row ending in a snap to a cliff's foot after which [`refine`] slides along
/// the cliff ([`slide_along_cliff`]). Where G falls along the foot of a curved cliff (a
/// vertex on a finger's line as the part turns), each round's descent gains a few
/// hundredths of a spacing before the wall stops it (the corner solve's linear wall cuts
/// the curve, its steps are refused past ~1e-3 mm; the pattern search's cone along the
/// foot is too narrow for its 16 directions), so rounds alone would crawl down the foot
/// a few hundredths of a spacing at a time (BENCHMARKS.md has the measurements). A
/// refinement that never snaps this often takes the same path as without the slide.
const SLIDE_SNAPS: usize = 4;

/// Pattern steps after which the descent of a round that starts at a cliff's foot (a
/// snap, [`snap_to_cliffs`]) stops, so that the refinement snaps back to the foot and
/// slides along it at once ([`slide_along_cliff`]) rather than after [`SLIDE_SNAPS`]
/// rounds. On a curved foot G falls along, the pattern search's cone along the foot is
/// far narrower than its 16 directions' spacing and its steps stay near the first (which
/// after a snap is 1e-6 rho, so [`CRAWL`] never fires), so such a round would run its
/// searches to their step caps (BENCHMARKS.md). A descent that takes fewer steps goes to
/// the same bits as without the cap.
const FOOT_CRAWL: usize = 256;

/// Follows the cliff feet through u ([`along_vertex_lines`]: the curves where a vertex
/// within 1e-6 rho of a finger's line stays on it) up to a grid spacing from u, in steps
/// of at most a sixteenth of one (the pattern search's longest, so the test against
/// crossing a wall, the midpoint not higher, looks as closely as a descent's does).
/// Where a leg ends a spacing away (still falling at its reach), the next goes on from
/// its end, lower than it by more than `settle`, up to [`SLIDE_LEGS`] legs.
/// Returns the lowest point if it is lower than `g`.
fn slide_along_cliff(
    ex: &Exact,
    u: [f64; 2],
    g: f64,
    h0: f64,
    spacing: f64,
    settle: f64,
) -> Option<([f64; 2], f64)> {
    let leg = |from: [f64; 2], below: f64| {
        along_vertex_lines_within(ex, from, below, 1e-6 * ex.rho, h0, spacing, spacing / 16.0)
    };
    let (mut from, mut best) = (u, leg(u, g)?);
    for _ in 1..SLIDE_LEGS {
        if (best.0[1] - from[1]).abs() <= spacing {
            break;
        }
        from = best.0;
        match leg(from, best.1 - settle) {
            Some(b) => best = b,
            None => break,
        }
    }
    Some(best)
}

/// The most legs of a grid spacing a slide along a cliff's foot takes
/// ([`slide_along_cliff`]). On a spiral's outline (a scroll of 1,210 vertices) G falls along
/// feet some 30 spacings long, and a slide of one spacing a round (each round's descent
/// creeping a few hundred steps along the foot before the next snap) took 120 rounds and
/// 50,000 steps without reaching the foot's lowest point.
const SLIDE_LEGS: usize = 64;

/// Classifies the bottom at the refined minimum u; returns the class and the least
/// directional slope measured.
pub fn classify(ex: &Exact, u: [f64; 2], g0: f64, opts: &BottomOptions) -> (Bottom, f64) {
    let mut min_slope = f64::INFINITY;
    for &r in &opts.radii {
        let (s, _) = ring(ex, u, g0, r * ex.rho, opts.directions);
        min_slope = min_slope.min(s);
    }
    if min_slope > opts.v_slope {
        return (Bottom::V, min_slope);
    }
    // Flat: the lowest direction at a finite radius, sharpened by golden-section search
    // on the angle, still at the minimum's level at two radii.
    let big = 1e-2 * ex.rho;
    let n = opts.directions;
    let at = |a: f64, r: f64| ex.g(add(u, [a.cos(), a.sin()], r)) - g0;
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..n {
        let a = k as f64 * std::f64::consts::TAU / n as f64;
        let v = at(a, big);
        if v < best.0 {
            best = (v, a);
        }
    }
    let step = std::f64::consts::TAU / n as f64;
    let (mut lo, mut hi) = (best.1 - step, best.1 + step);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let m1 = hi - gr * (hi - lo);
        let m2 = lo + gr * (hi - lo);
        if at(m1, big) <= at(m2, big) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let a = 0.5 * (lo + hi);
    let tol = opts.flat_tol * ex.rho;
    let a = if at(a, big) <= at(best.1, big) {
        a
    } else {
        best.1
    };
    if at(a, big) <= tol && at(a, big * 0.1) <= tol && at(a, big * 0.5) <= tol {
        return (Bottom::Flat, min_slope);
    }
    (Bottom::Round, min_slope)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Part, Stroke};
    use crate::Origin;

    /// `escape_free` against the evaluator: random star-shaped parts (convex and notched,
    /// 5 to 400 vertices, so the tree and the windows serve the larger ones), poses that
    /// put one finger of a plate just inside or just outside the placed part's extent (by
    /// 1e-9 to 1e-2 rho), discs and points. Wherever it says free, G is finite at 600
    /// samples within r of u (on the circle the refinement samples, and inside it), and
    /// `touches_escape` answers as it does without the shortcut. Both answers occur often,
    /// it says free wherever a finger of each plate lies more than twice the reach inside
    /// (it is not vacuous), and some poses it refuses really touch escape. Fails when the
    /// turn's reach (|p| r / rho) is dropped from the bound.
    #[test]
    fn escape_free_holds_where_it_says() {
        let mut rng = crate::verify::sample::Rng::new(0x0bad_cafe_f00d_1234);
        let mut rnd = || rng.unit();
        let (mut free, mut refused, mut escaping, mut deep, mut deep_free) = (0, 0, 0, 0, 0);
        for case in 0..30 {
            let nv = [5, 12, 40, 90, 400][case % 5];
            let notch = case % 2 == 1;
            let v: Vec<[f64; 2]> = (0..nv)
                .map(|k| {
                    let a = std::f64::consts::TAU * (k as f64 + 0.3 * rnd()) / nv as f64;
                    let r = if notch && k % 2 == 1 { 0.6 } else { 1.0 } * (0.8 + 0.4 * rnd());
                    [20.0 * r * a.cos(), 20.0 * r * a.sin()]
                })
                .collect();
            let part = Part::from_vertices("t", "mm", &v, Origin::Centroid).unwrap();
            let radius = [0.0, 0.0, 0.5][case % 3];
            let f = [
                -8.0 - 6.0 * rnd(),
                3.0 + 9.0 * rnd(),
                -5.0 - 9.0 * rnd(),
                6.0 + 6.0 * rnd(),
            ];
            let g = Gripper::new(f, radius, Stroke::default()).unwrap();
            let ex = Exact::new(&part, &g);
            let no = Exact::new(&part, &g).without_proofs();
            let rho = ex.rho;
            let r = 1e-4 * rho;
            for _ in 0..40 {
                let th = 6.0 * rnd() - 3.0 + 40.0 * (rnd() - 0.5).round();
                let (s, c) = th.sin_cos();
                let xs = part.vertices().iter().map(|p| c * p[0] - s * p[1]);
                let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
                // Finger k at the left or the right end of the extent, `gap` inside it
                // (negative: outside).
                let k = (rnd() * 4.0) as usize;
                let left = rnd() < 0.5;
                let mag = 10f64.powf(-9.0 + 7.0 * rnd()) * rho;
                let gap = if rnd() < 0.8 { mag } else { -mag };
                let x = if left {
                    f[k] - gap - lo
                } else {
                    f[k] + gap - hi
                };
                let u = ex.from_pose(x, th);
                let said = escape_free(&ex, u, r);
                // A finger of each plate more than twice the reach inside the extent.
                let m = 4.0 * r * (1.0 + 30.0 / rho);
                let ins = |v: f64| lo + x + m < v && v < hi + x - m;
                if (ins(f[0]) || ins(f[1])) && (ins(f[2]) || ins(f[3])) {
                    deep += 1;
                    deep_free += said as usize;
                }
                assert_eq!(
                    touches_escape(&ex, u),
                    touches_escape(&no, u),
                    "case {case}: the shortcut changed the answer at {u:?}"
                );
                if !said {
                    refused += 1;
                    escaping += touches_escape(&no, u) as usize;
                    continue;
                }
                free += 1;
                for j in 0..600 {
                    let a = rnd() * std::f64::consts::TAU;
                    let h = if j % 2 == 0 { r } else { r * rnd().sqrt() };
                    let q = add(u, [a.cos(), a.sin()], h);
                    assert!(
                        ex.g(q).is_finite(),
                        "case {case}: said free at {u:?}, but G escapes at {q:?}"
                    );
                }
            }
        }
        assert!(
            free >= 200 && refused >= 100,
            "free {free}, refused {refused}"
        );
        assert!(escaping >= 30, "only {escaping} refused poses touch escape");
        assert!(
            deep >= 200 && deep_free == deep,
            "free at {deep_free} of {deep} deep poses"
        );
    }
}
