//! The exact minimum of a basin and the shape of its bottom, on the exact evaluator
//! [`ExactEvaluator`]. Distances are measured in (x, rho * theta), rho the part's radius about its
//! origin, so both coordinates are lengths. [`refine`] (here) drives the descents
//! (`descent.rs`: pattern descent, the contact equations, ridge descent, the corner solve's
//! hand-overs), the cliffs' feet and the vertex-on-line curves (`cliffs.rs`) and the rings
//! that check nothing nearby is lower (here); `escape.rs` says whether a refined end touches
//! the escape set, `classify.rs` classifies a bottom (`v`, `round`, `flat`).
//!
//! **The descent.** With point fingers a refinement descends by the corner solve of
//! [`corner_solve`](super::corner_solve): G near a pose is a sum of two maxima of the edges' smooth
//! heights, so its V-shaped minima are solved for directly (a handful of calls of G). Its
//! first trust region is a sixteenth of a grid spacing, so it keeps to the basin it
//! starts in (a pattern search's steps of up to a spacing can leave it). Disc fingers
//! descend by the pattern search down to 1e-4 of its first step (it travels well, and a
//! disc's solve travels slowly on a finely faceted round outline) and then by the corner
//! solve. Where it does not converge (a round bottom, a stroke's clamp), the pattern
//! search, the contact equations, the valley floors and the cliffs' feet take over; with
//! the `baselines` feature, `ExactEvaluator::without_corner_solve` refines that way throughout (the
//! tests' baseline). Figures: BENCHMARKS.md.

use serde::{Deserialize, Serialize};

use super::exact::ExactEvaluator;
use super::lower_bounds;

mod classify;
mod cliffs;
mod descent;
mod escape;
pub mod reach;

pub use classify::{classify, marginal, Bottom, MARGINAL_BAND};
pub use cliffs::{along_vertex_lines, snap_to_cliffs};
pub use descent::{descend, pattern_descent, ridge_descent, solve_contacts};
pub use escape::touches_escape;

use cliffs::slide_along_cliff;
use descent::descend_quick;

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

/// Samples of a ring that one window serves: a window about an arc of 20 samples (of the
/// refinement's 360 directions) holds far fewer candidates than one about the whole
/// circle, whose scans grow with the teeth it spans (a ring of 1e-3 rho on the jagged
/// 100,000-gon spans some 8 teeth; the arc lengths compared: BENCHMARKS.md).
const RING_ARC: usize = 20;

/// Samples G on a circle of radius r around u: the least slope (G(u + r d) - G(u)) / r
/// and the point where it is least. The best of `n` sampled directions is sharpened by a
/// golden-section search on the angle (the least slope of a V sits at a kink, narrower
/// than any fixed sampling).
fn ring(ex: &ExactEvaluator, u: [f64; 2], g0: f64, r: f64, n: usize) -> (f64, [f64; 2]) {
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
/// spacing): the corner solve of `corner_solve` (for disc fingers after a pattern search's
/// travel; where it does not converge, pattern descent, the contact equations where they
/// hold, descent along vertex-on-line curves and the foot of any
/// cliff within reach, [`snap_to_cliffs`]), and a check on rings around the result that
/// nothing nearby is lower (if something is, the descent follows it). Returns the end, G
/// there, the descent steps taken and whether it converged (it ended where no ring around
/// the end is lower, rather than running out of rounds while G kept falling). The squeeze
/// uses it too: a squeeze ends where this refinement ends, at a minimum that no ring
/// around it can lower.
pub fn refine_counted(
    ex: &ExactEvaluator,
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
pub fn refine(ex: &ExactEvaluator, u0: [f64; 2], spacing: f64, opts: &BottomOptions) -> Refined {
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
        let budget = if snapped > 0 { FOOT_CRAWL } else { usize::MAX };
        let (uc, gc, n, kinked, foot) = if ex.switches.corner_solve() {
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
                if snapped >= SLIDE_SNAPS || crawled {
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
        let lower;
        (lower, sharp) = lower_nearby(ex, u, g, settle, opts);
        match lower {
            Some(p) => {
                let best = follow_ring(ex, u, p);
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

/// Anything lower nearby? First whether G rises by more than the flat tolerance all
/// round from 1e-8 rho out to the first radius: that answers the two inner rings (G is
/// above g - settle there), and says the end is a strict minimum (the second value). Then
/// the rings of [`BottomOptions::radii`] and 1e-3 rho; the first point of one below
/// g - settle is the first value.
fn lower_nearby(
    ex: &ExactEvaluator,
    u: [f64; 2],
    g: f64,
    settle: f64,
    opts: &BottomOptions,
) -> (Option<[f64; 2]>, bool) {
    let mut lower = None;
    let sharp = ex.switches.proofs()
        && lower_bounds::proven_between(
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
        if ex.switches.proofs() && lower_bounds::proven_between(ex, u, g - settle, rr, rr) {
            continue;
        }
        let (s, p) = ring(ex, u, g, rr, opts.directions);
        if s < 0.0 && ex.g(p) < g - settle && !walled_off(ex, u, p, g, rr) {
            lower = Some(p);
            break;
        }
    }
    (lower, sharp)
}

/// The ring found the way down a valley too narrow for the pattern (towards p from u):
/// follows that direction with doubling steps while G keeps falling. Returns G at the
/// end and the end.
fn follow_ring(ex: &ExactEvaluator, u: [f64; 2], p: [f64; 2]) -> (f64, [f64; 2]) {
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
    best
}

/// Whether a wall stands between u (G = g) and the lower ring point p at distance r: G
/// somewhere on the segment between them above g + [`WALL_SLOPE`] r, or infinite (the part
/// slips out there). A squeeze cannot cross such a wall (the plates would have to open by
/// its height), so u stays a minimum: p lies in another valley, and the ring's hop, meant
/// for a valley too narrow for the pattern, must not take it.
fn walled_off(ex: &ExactEvaluator, u: [f64; 2], p: [f64; 2], g: f64, r: f64) -> bool {
    let d = [p[0] - u[0], p[1] - u[1]];
    let top = g + WALL_SLOPE * r;
    (1..WALL_SAMPLES).any(|k| {
        let gk = ex.g(add(u, d, k as f64 / WALL_SAMPLES as f64));
        gk.is_nan() || gk > top
    })
}

/// The rise over the ring's radius above which G between a minimum and a lower ring
/// point counts as a wall ([`walled_off`]): a slope of 20 held across the whole radius,
/// far above the slopes of the smooth pieces a narrow valley's side is made of at the
/// rings' radii, and far below a cliff (a peg beside a spike: G jumps by a fraction of
/// the part's size).
const WALL_SLOPE: f64 = 20.0;

/// Samples of the segment in [`walled_off`] (the wall's thickness is at least the
/// segment over this: a thinner one is not seen).
const WALL_SAMPLES: usize = 32;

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
/// after a snap is 1e-6 rho, so [`CRAWL`](descent::CRAWL) never fires), so such a round
/// would run its searches to their step caps (BENCHMARKS.md). A descent that takes fewer steps goes to
/// the same bits as without the cap.
const FOOT_CRAWL: usize = 256;
