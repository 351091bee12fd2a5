//! The kept basins' squeezes (from sampled cells of their cages), the order of the final
//! report (deepest first) and the finger tolerances of the V-bottoms in form closure.

use rayon::prelude::*;

use super::basin_report::Job;
use super::minima::GridMinima;
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::funnel_check;
use crate::analysis::minima_groups::within;
use crate::analysis::quasi_static::{PoseG, SqueezeRun};
use crate::analysis::refine::Bottom;
use crate::analysis::schema::{BasinReport, OmittedBasin};

/// Squeezes from sampled cage cells into each report's `squeeze`; an end counts as
/// reaching a basin of the same cage when it lies within 1e-4 rho of that basin's refined
/// minimum (or, for a flat bottom, at its level within 1e-8 rho). Basins that share a cage
/// share its samples and so their runs: each cage's squeezes run once, all of them in
/// parallel. `which[k]` is the grid cage of `out[k]`.
pub(super) fn add_squeezes(
    job: &Job,
    grid: &GridMinima,
    out: &mut [BasinReport],
    which: &[usize],
    omitted: &[OmittedBasin],
    tol: f64,
) -> crate::Result<()> {
    let (ax, ex, opts) = (job.surface.axes, job.ex, job.opts);
    let stop = crate::cancel::current();
    let cages = &grid.cages;
    let live: std::collections::BTreeSet<usize> = which.iter().copied().collect();
    let jobs: Vec<(usize, usize)> = live
        .into_iter()
        .flat_map(|ci| {
            let m = opts.squeeze_samples.min(cages[ci].cells.len());
            (0..m).map(move |s| (ci, s))
        })
        .collect();
    let reports: &[BasinReport] = out;
    let runs: Vec<SqueezeRun> = jobs
        .par_iter()
        .map(|&(ci, s)| {
            stop.check()?;
            let cage = &cages[ci];
            let n = cage.cells.len();
            let m = opts.squeeze_samples.min(n);
            let c = cage.cells[(s * n + n / 2) / m.max(1)] as usize;
            let (i, j) = (c % ax.nx(), c / ax.nx());
            let from = (ax.x(i), ax.theta(j));
            let h0 = 0.5 * job.spacing;
            Ok(funnel_check::squeeze_run(
                ex,
                reports,
                ci,
                from,
                ax.theta_0(),
                h0,
                &opts.bottom,
                |end| unreached_reason(ex, end, omitted, tol),
            ))
        })
        .collect::<crate::Result<_>>()?;
    let mut per_cage: Vec<Vec<SqueezeRun>> = vec![Vec::new(); cages.len()];
    for (&(ci, _), r) in jobs.iter().zip(runs) {
        per_cage[ci].push(r);
    }
    for k in 0..out.len() {
        out[k].squeeze = per_cage[which[k]].clone();
    }
    Ok(())
}

/// Why a squeeze that reached no reported basin ended where it did.
fn unreached_reason(
    ex: &ExactEvaluator,
    end: &PoseG,
    omitted: &[OmittedBasin],
    tol: f64,
) -> String {
    if !end.g.is_finite() {
        return "the part escaped".into();
    }
    if let Some(k) = omitted.iter().position(|o| within(ex, &o.min, end)) {
        return format!(
            "ended at a basin left out by the cap (omitted[{k}], depth {:.3e})",
            omitted[k].depth
        );
    }
    format!(
        "ended at a local minimum of G that holds no basin: shallower than the persistence \
         tolerance ({tol:.3e}) or narrower than a grid cell"
    )
}

/// The reports deepest first (ties in their order); each squeeze's `reached` names report
/// indices, so it is re-pointed to the new order.
pub(super) fn deepest_first(out: Vec<BasinReport>) -> Vec<BasinReport> {
    let mut perm: Vec<usize> = (0..out.len()).collect();
    perm.sort_by(|&a, &b| out[b].depth.total_cmp(&out[a].depth).then(a.cmp(&b)));
    let mut new_pos = vec![0; out.len()];
    for (pos, &old) in perm.iter().enumerate() {
        new_pos[old] = pos;
    }
    let mut slots: Vec<Option<BasinReport>> = out.into_iter().map(Some).collect();
    let mut out: Vec<BasinReport> = perm.iter().map(|&old| slots[old].take().unwrap()).collect();
    for b in &mut out {
        for r in &mut b.squeeze {
            r.reached = r.reached.map(|q| new_pos[q]);
        }
    }
    out
}

/// The finger tolerance of every `v` basin in form closure (not marginal), in parallel,
/// after the funnel levels are final.
pub(super) fn add_tolerances(job: &Job, out: &mut [BasinReport]) {
    let (opts, rho) = (job.opts, job.ex.rho);
    let tols: Vec<_> = out
        .par_iter()
        .map(|b| {
            (b.bottom == Bottom::V && b.form_closure.closed && !b.marginal).then(|| {
                let at = crate::analysis::tolerance::Basin {
                    x: b.min.x,
                    theta: b.min.theta,
                    funnel_level: b.funnel_level,
                };
                crate::analysis::tolerance::finger_tolerance(
                    job.part,
                    job.gripper,
                    at,
                    opts.contact_tol * rho,
                    opts.min_margin,
                )
            })
        })
        .collect();
    for (b, t) in out.iter_mut().zip(tols) {
        b.finger_tolerance = t;
    }
}
