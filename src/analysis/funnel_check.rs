//! The funnels checked against the analysis's own squeezes. A basin's funnel level is read
//! on the grid (docs/model.md section 4): every squeeze from the component of G below it
//! around the basin's grid minimum must end at this basin's minimum. A minimum narrower
//! than the grid (a dip between two rows, deeper than the persistence tolerance) can lie
//! inside that component unseen. Where one of the report's squeezes starts in the funnel
//! and ends at such a minimum (or at another basin's, or escapes), the funnel is lowered
//! to that end's G: no squeeze from a pose lower than the end can reach it, since G only
//! falls along a squeeze. An end connected to the basin's minimum without G rising by more
//! than the persistence tolerance ([`reach::connected`]) is the basin's own (a dip the
//! analysis merges into it) and lowers nothing.
//!
//! A minimum found so that no reported basin holds it, and no basin the cap left out, is
//! then reported as a basin of its own, flagged `narrow`: its cage and capture level are
//! those of the cage its squeeze ran in, its grid cell the node nearest to it, and its
//! funnel level its own G (the grid resolves no funnel around it). The squeezes of that
//! cage that end there name it.

use std::collections::HashSet;

use super::basins::{component, stepped_capture};
use super::closure;
use super::exact::ExactEvaluator;
use super::minima_groups::within;
use super::quasi_static::{squeeze_with, PoseG, SqueezeRun};
use super::refine::{self, marginal, reach, Bottom, BottomOptions};
use super::schema::{BasinReport, GridCell, OmittedBasin, Stepped};
use crate::eval::Surface;
use crate::model::{Gripper, Part};

/// What the funnel check works on: the analysis's inputs and its exact evaluator.
pub struct Context<'a> {
    pub surface: &'a Surface,
    pub part: &'a Part,
    pub gripper: &'a Gripper,
    pub ex: &'a ExactEvaluator<'a>,
    pub bottom: &'a BottomOptions,
    /// The contact tolerance (in rho) and least spanning margin of form closure.
    pub contact_tol: f64,
    pub min_margin: f64,
    /// The stepped capture's level step, when asked for.
    pub dv: Option<f64>,
    /// The persistence tolerance (units of G).
    pub tol: f64,
}

/// Checks every funnel of `out` (indices as the squeezes' `reached`) against its
/// squeezes, lowers the ones they contradict and appends the minima found (module doc),
/// up to `max_basins` basins in all; returns one note per basin lowered or added.
pub fn check(
    cx: &Context,
    out: &mut Vec<BasinReport>,
    omitted: &[OmittedBasin],
    max_basins: usize,
) -> Vec<String> {
    let mut notes = vec![];
    // Under a stop asked for ([`crate::cancel`]) the check ends early; the caller reports
    // the interruption.
    let stop = crate::cancel::current();
    for round in 0..=EXTRA_ROUNDS {
        if stop.stopped() {
            break;
        }
        let found = lower_funnels(cx, out, omitted, &mut notes);
        let mut cages = vec![];
        for (m, k) in found {
            if out.len() >= max_basins {
                break;
            }
            cages.push(out[k].cage.id);
            add_basin(cx, out, m, k, &mut notes);
        }
        if cages.is_empty() || round == EXTRA_ROUNDS {
            break;
        }
        cages.sort_unstable();
        cages.dedup();
        extra_squeezes(cx, out, &cages, round);
    }
    notes
}

/// Rounds of extra squeezes in a cage where a squeeze found a minimum the grid missed:
/// where the grid hides one, it may hide its mirror image or another like it.
const EXTRA_ROUNDS: usize = 2;

/// Extra squeezes per round in such a cage.
const EXTRA_SQUEEZES: usize = 32;

/// Lowers every funnel its squeezes contradict (module doc), with a note for each, and
/// returns the minima no basin holds, each with the basin whose squeeze found it.
fn lower_funnels(
    cx: &Context,
    out: &mut [BasinReport],
    omitted: &[OmittedBasin],
    notes: &mut Vec<String>,
) -> Vec<(PoseG, usize)> {
    let (surface, ex, tol) = (cx.surface, cx.ex, cx.tol);
    let mut found: Vec<(PoseG, usize)> = vec![];
    let mut lowered = vec![];
    let stop = crate::cancel::current();
    for (k, b) in out.iter().enumerate() {
        if b.squeeze.is_empty() || stop.stopped() {
            continue;
        }
        let seed = (b.grid_min.i, b.grid_min.j);
        let funnel: HashSet<(usize, usize)> = component(surface, seed, b.funnel_level)
            .into_iter()
            .collect();
        let to = ex.from_pose(b.min.x, b.min.theta);
        let mut level = b.funnel_level;
        for run in &b.squeeze {
            if run.reached == Some(k) || !funnel.contains(&start_cell(surface, run)) {
                continue;
            }
            // At a copy of this minimum (verify accepts those as this basin's).
            if (run.end.g - b.min.g).abs() <= 1e-8 * ex.rho {
                continue;
            }
            // An escape from the funnel: below the start's G it is not one.
            let end_level = if run.end.g.is_finite() {
                run.end.g
            } else {
                run.start.g
            };
            if end_level >= level {
                continue;
            }
            let from = ex.from_pose(run.end.x, run.end.theta);
            let own = run.end.g.is_finite()
                && reach::connected(ex, from, to, run.end.g + tol, 1e-3 * ex.rho);
            if !own {
                level = end_level;
                let known = omitted.iter().any(|o| within(ex, &o.min, &run.end))
                    || found.iter().any(|(m, _)| within(ex, m, &run.end));
                if run.reached.is_none() && run.end.g.is_finite() && !known {
                    found.push((run.end, k));
                }
            }
        }
        if level < b.funnel_level {
            let (was, new) = (b.funnel_level, level.max(b.min.g));
            let (x, theta) = (b.min.x, b.min.theta.to_degrees());
            lowered.push((k, new));
            notes.push(format!(
                "the funnel of the basin at x = {x:.6}, theta = {theta:.4} deg lowered from \
                 {was:.6} to {new:.6}: a squeeze from it ended at a minimum the grid does not \
                 resolve (narrower than a cell), another basin's, or an escape"
            ));
        }
    }
    for (k, new) in lowered {
        out[k].funnel_level = new;
    }
    found
}

/// Appends the minimum `m`, found by a squeeze of basin `k`, as a basin of its cage and
/// points the cage's squeezes that ended there at it.
fn add_basin(
    cx: &Context,
    out: &mut Vec<BasinReport>,
    m: PoseG,
    k: usize,
    notes: &mut Vec<String>,
) {
    let b = found_basin(cx, &out[k], m);
    notes.push(format!(
        "a basin narrower than the grid added at x = {:.6}, theta = {:.4} deg, G = {:.6} \
         (a squeeze from the funnel of the basin at x = {:.6}, theta = {:.4} deg ended \
         there; flagged narrow)",
        m.x,
        m.theta.to_degrees(),
        m.g,
        out[k].min.x,
        out[k].min.theta.to_degrees()
    ));
    let id = out.len();
    let cage = b.cage.id;
    out.push(b);
    for basin in out.iter_mut().filter(|o| o.cage.id == cage) {
        for run in basin.squeeze.iter_mut() {
            if run.reached.is_none() && within(cx.ex, &m, &run.end) {
                run.reached = Some(id);
                run.reason = None;
            }
        }
    }
}

/// Squeezes from [`EXTRA_SQUEEZES`] more cells of each cage of `cages` (spread over the
/// cage's cells, differently each round), recorded with the cage's other squeezes.
fn extra_squeezes(cx: &Context, out: &mut [BasinReport], cages: &[usize], round: usize) {
    use rayon::prelude::*;
    let ax = &cx.surface.axes;
    let spacing = ax.dx().max(cx.ex.rho * ax.dtheta());
    for &cage in cages {
        let Some(b) = out.iter().find(|b| b.cage.id == cage) else {
            continue;
        };
        let cells = component(cx.surface, (b.grid_min.i, b.grid_min.j), b.capture_level);
        if cells.is_empty() {
            continue;
        }
        let n = cells.len();
        // An odd count that differs per round puts the starts on other cells.
        let m = (EXTRA_SQUEEZES + 2 * round + 1).min(n);
        let runs: Vec<SqueezeRun> = (0..m)
            .into_par_iter()
            .map(|s| {
                let (i, j) = cells[(s * n + n / 2) / m];
                let (x, theta) = (ax.x(i), ax.theta(j));
                squeeze_run(
                    cx.ex,
                    out,
                    cage,
                    (x, theta),
                    ax.theta_0(),
                    0.5 * spacing,
                    cx.bottom,
                    |_| {
                        "ended at a local minimum of G that holds no basin (an extra squeeze of a \
                     cage whose grid missed a minimum)"
                            .to_string()
                    },
                )
            })
            .collect();
        for basin in out.iter_mut().filter(|o| o.cage.id == cage) {
            basin.squeeze.extend(runs.iter().cloned());
        }
    }
}

/// One squeeze in cage `cage` from the grid node `from` = (x, theta), first step `h0`: its
/// end's theta put on the grid's turn (from `theta_0`) and judged against `out`
/// ([`reached`]); `reason` says where it ended when that is no basin.
#[allow(clippy::too_many_arguments)]
pub fn squeeze_run(
    ex: &ExactEvaluator,
    out: &[BasinReport],
    cage: usize,
    from: (f64, f64),
    theta_0: f64,
    h0: f64,
    bottom: &BottomOptions,
    reason: impl FnOnce(&PoseG) -> String,
) -> SqueezeRun {
    let (start, mut end, steps) = squeeze_with(ex, from.0, from.1, h0, bottom);
    end.theta = wrap_theta(end.theta, theta_0);
    let (reached, copy) = reached(ex, out, cage, &end);
    let reason = reached.is_none().then(|| reason(&end));
    SqueezeRun {
        start,
        end,
        steps,
        reached,
        copy,
        reason,
    }
}

/// theta moved onto [theta_0, theta_0 + 2 pi); a theta already there keeps its bits (a
/// minimum on a crease of G narrower than an ulp of theta, as a vertex exactly on a
/// finger's line makes, is G's value there only at those bits).
pub fn wrap_theta(theta: f64, theta_0: f64) -> f64 {
    if theta >= theta_0 && theta < theta_0 + std::f64::consts::TAU {
        return theta;
    }
    let t = theta_0 + (theta - theta_0).rem_euclid(std::f64::consts::TAU);
    // rem_euclid may round up to exactly 2 pi.
    if t >= theta_0 + std::f64::consts::TAU {
        theta_0
    } else {
        t
    }
}

/// The report of a minimum `m` found by a squeeze in the cage of `from` (module doc).
fn found_basin(cx: &Context, from: &BasinReport, m: PoseG) -> BasinReport {
    let ex = cx.ex;
    let u = ex.from_pose(m.x, m.theta);
    let (class, slope) = refine::classify(ex, u, m.g, cx.bottom);
    let fc = closure::form_closure(
        cx.part,
        cx.gripper,
        m.x,
        m.theta,
        cx.contact_tol * ex.rho,
        cx.min_margin,
    );
    let (i, j) = nearest_cell(cx.surface, m.x, m.theta);
    let at_edge = marginal(class, slope, fc.margin, cx.bottom, cx.min_margin);
    let stepped = cx.dv.map(|dv| {
        let (level, cells, steps) = stepped_capture(cx.surface, i, j, dv);
        Stepped {
            dv,
            level,
            steps,
            cells,
        }
    });
    BasinReport {
        min: m,
        grid_min: GridCell {
            i,
            j,
            g: cx.surface.get(i, j) as f64,
        },
        grid_copies: 1,
        narrow: true,
        depth: from.capture_level - m.g,
        capture_level: from.capture_level,
        funnel_level: m.g,
        bottom: class,
        min_slope: slope,
        disagreement: (class == Bottom::V) != fc.closed && !at_edge,
        marginal: (class == Bottom::V) != fc.closed && at_edge,
        form_closure: fc,
        border_escape: from.border_escape,
        cage: from.cage.clone(),
        squeeze: from.squeeze.clone(),
        stepped,
        finger_tolerance: None,
    }
}

/// The grid cell a squeeze started from (the report's squeezes start at grid nodes).
fn start_cell(surface: &Surface, run: &SqueezeRun) -> (usize, usize) {
    nearest_cell(surface, run.start.x, run.start.theta)
}

/// The grid node nearest to (x, theta).
fn nearest_cell(surface: &Surface, x: f64, theta: f64) -> (usize, usize) {
    let ax = &surface.axes;
    let i = ((x - ax.x_min()) / ax.dx()).round();
    let turn = (theta - ax.theta_0()).rem_euclid(std::f64::consts::TAU);
    let j = (turn / ax.dtheta()).round() as usize % ax.ntheta();
    (i.clamp(0.0, (ax.nx() - 1) as f64) as usize, j)
}

/// Which basin of `out` a squeeze in cage `cage` that ended at `end` reached, and whether
/// at a copy of its minimum: a basin of the cage whose minimum is within 1e-4 rho of the
/// end (or a flat bottom at the end's level to within 1e-8 rho), then any basin's minimum
/// within 1e-4 rho, then a copy: a basin of the cage at the end's level to within 1e-8
/// rho (the end is a minimum, where no ring around it is lower, at another pose: on a
/// regular 10,000-gon the basin's minima lie one facet apart all along the crease of G,
/// equal to the last bits, and a squeeze settles in the one nearest its start).
pub fn reached(
    ex: &ExactEvaluator,
    out: &[BasinReport],
    cage: usize,
    end: &PoseG,
) -> (Option<usize>, bool) {
    let level = |q: usize| (out[q].min.g - end.g).abs() <= 1e-8 * ex.rho;
    let at = (0..out.len())
        .find(|&q| {
            out[q].cage.id == cage
                && (within(ex, &out[q].min, end) || (out[q].bottom == Bottom::Flat && level(q)))
        })
        .or_else(|| (0..out.len()).find(|&q| within(ex, &out[q].min, end)));
    if at.is_some() {
        return (at, false);
    }
    let copy = (0..out.len())
        .filter(|&q| out[q].cage.id == cage && level(q))
        .min_by(|&a, &b| {
            let d = |q: usize| (out[q].min.g - end.g).abs();
            d(a).total_cmp(&d(b)).then(a.cmp(&b))
        });
    (copy, copy.is_some())
}
