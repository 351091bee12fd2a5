//! The report of each kept basin: its bottom class, form closure, stepped level and
//! whether the grid resolves it, then its [`BasinReport`] (squeezes and finger tolerance
//! still empty).

use rayon::prelude::*;

use super::groups::Group;
use super::minima::GridMinima;
use super::AnalyzeOptions;
use crate::analysis::basins::{self, GridCage, Sweep};
use crate::analysis::closure::{self, FormClosure};
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::quasi_static::PoseG;
use crate::analysis::refine::{self, marginal, Bottom};
use crate::analysis::schema::{BasinReport, GridCell, Stepped};
use crate::eval::Surface;
use crate::model::{Gripper, Part};

/// What `analyze` knows of the job while it reports its basins.
pub(super) struct Job<'a> {
    pub surface: &'a Surface,
    pub part: &'a Part,
    pub gripper: &'a Gripper,
    pub opts: &'a AnalyzeOptions,
    pub ex: &'a ExactEvaluator<'a>,
    /// The grid's spacing in lengths (x and rho theta).
    pub spacing: f64,
}

/// A kept basin's bottom class and least slope, form closure, stepped level, and whether
/// the grid resolves its minimum.
struct Details {
    class: Bottom,
    slope: f64,
    fc: FormClosure,
    stepped: Option<Stepped>,
    resolved: bool,
}

/// The kept groups' basin reports, in the order of `kept`, each with the grid cage it
/// reports (the second value).
pub(super) fn basin_reports(
    job: &Job,
    sw: &Sweep,
    grid: &GridMinima,
    groups: &[Group],
    kept: &[usize],
    funnels: &[Option<f32>],
) -> crate::Result<(Vec<BasinReport>, Vec<usize>)> {
    // Bottom, closure and the stepped level of each kept basin, in parallel.
    let stop = crate::cancel::current();
    let details: Vec<Details> = kept
        .par_iter()
        .map(|&g| {
            stop.check()?;
            Ok(details(job, sw, grid, &groups[g]))
        })
        .collect::<crate::Result<_>>()?;
    let which: Vec<usize> = kept
        .iter()
        .map(|&g| grid.cage_of[groups[g].cage_of])
        .collect();
    let holds = cages_hold(
        job.surface,
        &grid.cages,
        &which,
        &kept
            .iter()
            .map(|&g| grid.minima[groups[g].best])
            .collect::<Vec<_>>(),
    );
    let opts = job.opts;
    let out = kept
        .iter()
        .zip(details)
        .zip(&which)
        .enumerate()
        .map(|(pos, ((&g, d), &ci))| {
            let gr = &groups[g];
            let min = grid.minima[gr.best];
            let cb = &sw.basins[gr.cage_of];
            let gb = &sw.basins[gr.grid];
            let capture = cb.capture as f64;
            let at_edge = marginal(d.class, d.slope, d.fc.margin, &opts.bottom, opts.min_margin);
            BasinReport {
                min,
                grid_min: GridCell {
                    i: gb.i,
                    j: gb.j,
                    g: gb.min as f64,
                },
                grid_copies: gr.members.len(),
                narrow: !d.resolved
                    || !holds[pos]
                    || gr.members.iter().all(|&k| !grid.cands[k].in_cage),
                depth: capture - min.g,
                capture_level: capture,
                funnel_level: funnels[g].map_or(capture, |v| (v as f64).min(capture)),
                bottom: d.class,
                min_slope: d.slope,
                disagreement: (d.class == Bottom::V) != d.fc.closed && !at_edge,
                marginal: (d.class == Bottom::V) != d.fc.closed && at_edge,
                form_closure: d.fc,
                border_escape: cb.border_escape,
                cage: grid.cage_reports[ci].clone(),
                squeeze: Vec::new(),
                stepped: d.stepped,
                finger_tolerance: None,
            }
        })
        .collect();
    Ok((out, which))
}

fn details(job: &Job, sw: &Sweep, grid: &GridMinima, gr: &Group) -> Details {
    let (ex, opts, spacing) = (job.ex, job.opts, job.spacing);
    let min = grid.minima[gr.best];
    let u = ex.from_pose(min.x, min.theta);
    let (class, slope) = refine::classify(ex, u, min.g, &opts.bottom);
    // Resolved by the grid: nothing lower within two grid spacings. Lower by less than the
    // refinement's own settling tolerance (1e-10 rho) is not lower: on a flat floor the
    // points along it are the minimum's level give or take an ulp, and the flag must not
    // follow that rounding (two mirror-image flat basins of the concave part with discs
    // get the same flag).
    let resolved = (0..64).all(|k| {
        let a = k as f64 * std::f64::consts::TAU / 64.0;
        ex.g([
            u[0] + 2.0 * spacing * a.cos(),
            u[1] + 2.0 * spacing * a.sin(),
        ]) > min.g - 1e-10 * ex.rho
    });
    let fc = closure::form_closure(
        job.part,
        job.gripper,
        min.x,
        min.theta,
        opts.contact_tol * ex.rho,
        opts.min_margin,
    );
    let b = &sw.basins[gr.grid];
    let stepped = opts.dv.map(|dv| {
        let (level, cells, steps) = basins::stepped_capture(job.surface, b.i, b.j, dv);
        Stepped {
            dv,
            level,
            steps,
            cells,
        }
    });
    Details {
        class,
        slope,
        fc,
        stepped,
        resolved,
    }
}

/// Whether each grid cage `cages[which[k]]` holds the exact minimum `mins[k]`: one of the
/// four grid nodes around it (theta wrapping) is a cell of the cage. A minimum outside its
/// cage is not resolved by the grid: its cage is a region it drains from, not the
/// component of {G < capture} around it. Cages are disjoint, so the work is one pass over
/// the cells of the cages asked about.
fn cages_hold(surface: &Surface, cages: &[GridCage], which: &[usize], mins: &[PoseG]) -> Vec<bool> {
    let ax = &surface.axes;
    let (nx, nt) = (ax.nx(), ax.ntheta());
    // The nodes around each minimum, and who asks about them.
    let mut asked: std::collections::HashMap<u32, Vec<usize>> = Default::default();
    for (k, m) in mins.iter().enumerate() {
        let fi = (m.x - ax.x_min()) / ax.dx();
        if !(fi >= 0.0 && fi <= (nx - 1) as f64) {
            continue;
        }
        let fj = ((m.theta - ax.theta_0()) / ax.dtheta()).rem_euclid(nt as f64);
        let (i0, j0) = (fi.floor() as usize, fj.floor() as usize % nt);
        for j in [j0, (j0 + 1) % nt] {
            for i in [i0, (i0 + 1).min(nx - 1)] {
                let v = asked.entry((j * nx + i) as u32).or_default();
                if !v.contains(&k) {
                    v.push(k);
                }
            }
        }
    }
    let mut holds = vec![false; mins.len()];
    let mut done = vec![false; cages.len()];
    for &c in which {
        if std::mem::replace(&mut done[c], true) {
            continue;
        }
        for cell in &cages[c].cells {
            if let Some(ks) = asked.get(cell) {
                for &k in ks {
                    holds[k] |= which[k] == c;
                }
            }
        }
    }
    holds
}
