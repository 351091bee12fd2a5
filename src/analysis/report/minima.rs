//! The grid minima of `analyze`: each refined to its exact minimum beside the grid cages,
//! then grouped into distinct exact minima (grid copies of one minimum, and the two ends
//! of one flat bottom, share a group).

use rayon::prelude::*;

use super::AnalyzeOptions;
use crate::analysis::basins::{self, GridCage, Sweep};
use crate::analysis::edge_tree::Cost;
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::funnel_check::wrap_theta;
use crate::analysis::minima_groups;
use crate::analysis::quasi_static::PoseG;
use crate::analysis::refine;
use crate::analysis::schema::{BBox, Cage};
use crate::eval::{reference, Surface};
use crate::model::Gripper;

/// The sweep's grid basins refined, with the grid cages.
pub(super) struct GridMinima {
    /// The grid cages, and the cage each grid basin drains into.
    pub cages: Vec<GridCage>,
    pub cage_of: Vec<usize>,
    /// The report's record of each grid cage.
    pub cage_reports: Vec<Cage>,
    /// Per grid basin: its exact minimum and what the screening reads of it.
    pub cands: Vec<minima_groups::Candidate>,
    pub minima: Vec<PoseG>,
}

/// Every grid minimum refined before anything is counted or capped (grid copies of one
/// exact minimum must not push a distinct minimum out). The cages (and their outlines)
/// are independent of the refinement: both at once.
pub(super) fn refine_grid_minima(
    surface: &Surface,
    sw: &Sweep,
    ex: &ExactEvaluator,
    spacing: f64,
    opts: &AnalyzeOptions,
) -> crate::Result<GridMinima> {
    let ax = surface.axes;
    let stop = crate::cancel::current();
    let ((cages, cage_of, cage_reports), refined) = rayon::join(
        || {
            let (cages, cage_of) = basins::cages(surface, &sw.basins);
            let reports: Vec<Cage> = cages
                .par_iter()
                .enumerate()
                .map(|(k, c)| cage_report(surface, k, c))
                .collect();
            (cages, cage_of, reports)
        },
        || {
            sw.basins
                .par_iter()
                .map(|b| {
                    stop.check()?;
                    let refine::Refined {
                        u,
                        g,
                        converged,
                        sharp,
                        ..
                    } = refine::refine(
                        ex,
                        ex.from_pose(ax.x(b.i), ax.theta(b.j)),
                        spacing,
                        &opts.bottom,
                    );
                    let (x, theta) = ex.to_pose(u);
                    // The descent may cross the periodic seam: report theta on the grid's
                    // own turn [theta_0, theta_0 + 2 pi).
                    let theta = wrap_theta(theta, ax.theta_0());
                    let escapes = refine::touches_escape(ex, u);
                    Ok((PoseG { x, theta, g }, converged && !escapes, escapes, sharp))
                })
                .collect::<crate::Result<Vec<_>>>()
        },
    );
    let refined = refined?;
    let cands: Vec<minima_groups::Candidate> = refined
        .iter()
        .zip(&cage_of)
        .map(
            |((m, converged, escapes, sharp), &ci)| minima_groups::Candidate {
                exact: *m,
                cage: ci,
                in_cage: !escapes && minima_groups::in_box(m, &cage_reports[ci].bbox, &ax, 1.5),
                converged: *converged,
                sharp: *sharp && *converged,
            },
        )
        .collect();
    let minima: Vec<PoseG> = refined.into_iter().map(|(m, ..)| m).collect();
    Ok(GridMinima {
        cages,
        cage_of,
        cage_reports,
        cands,
        minima,
    })
}

fn cage_report(surface: &Surface, id: usize, cage: &GridCage) -> Cage {
    let ax = &surface.axes;
    let nt = ax.ntheta();
    Cage {
        id,
        cells: cage.cells.len(),
        area: cage.cells.len() as f64 * ax.dx() * ax.dtheta(),
        bbox: BBox {
            x_min: ax.x(cage.i_range.0),
            x_max: ax.x(cage.i_range.1),
            theta_min: ax.theta(cage.j_start),
            theta_max: ax.theta_0() + (cage.j_start + cage.j_len - 1) as f64 * ax.dtheta(),
            wraps: cage.j_start + cage.j_len > nt,
            full_turn: cage.j_len == nt,
        },
        outline: basins::simplified(basins::outline(surface, cage), ax.dx(), ax.dtheta()),
    }
}

/// Poses this close (in lengths, x and rho theta, as a share of rho) are one minimum.
const SAME_DIST: f64 = 1e-6;
/// Two minima at levels this close (a share of rho) with G at that level between them are
/// one flat bottom. A sharp minimum (`refine::Refined::sharp`) rises by 3
/// `BottomOptions::flat_tol` (by default 3 of this tolerance) all round it, so no segment
/// from it stays within this tolerance of its level: it is on no flat bottom.
const FLAT_TOL: f64 = 1e-9;

/// The group of each candidate (None: screened out) and the number of groups: one group a
/// distinct exact minimum.
pub(super) fn group_copies(
    cands: &[minima_groups::Candidate],
    ex: &ExactEvaluator,
    gripper: &Gripper,
) -> (Vec<Option<usize>>, usize) {
    let same_dist = SAME_DIST * ex.rho;
    let flat_tol = FLAT_TOL * ex.rho;
    // Every pair `same` accepts shares a key: poses within same_dist lie in one or two
    // neighbouring buckets of (x, rho theta) (at least same_dist wide, theta's turn cut
    // into whole buckets: some six million, same_dist being 1e-6 rho), and a flat
    // bottom's two ends lie in one cage at levels within flat_tol.
    let tau = std::f64::consts::TAU;
    let n_turn = (tau * ex.rho / same_dist).floor() as i64;
    let keys = |c: &minima_groups::Candidate, probe: bool, out: &mut Vec<(i64, i64, usize)>| {
        let m = &c.exact;
        let bg = (m.g / flat_tol).floor() as i64;
        let bx = (m.x / same_dist).floor() as i64;
        let bt =
            ((m.theta.rem_euclid(tau) / tau * n_turn as f64).floor() as i64).clamp(0, n_turn - 1);
        // A sharp minimum is one of no flat bottom: no level key.
        if !probe {
            if !c.sharp {
                out.push((i64::MIN, bg, c.cage));
            }
            out.push((bx, bt, usize::MAX));
            return;
        }
        for d in -1..=1 {
            if !c.sharp {
                out.push((i64::MIN, bg.saturating_add(d), c.cage));
            }
            for e in -1..=1 {
                out.push((bx + d, (bt + e).rem_euclid(n_turn), usize::MAX));
            }
        }
    };
    minima_groups::group(cands, keys, |a, b| {
        minima_groups::pose_dist(&a.exact, &b.exact, ex.rho) <= same_dist
            || one_flat_bottom(a, b, ex, gripper, flat_tol)
    })
}

/// One flat bottom seen at two places: the same level, in one cage, and G stays at that
/// level on the segment between them. Not where either is a strict minimum: G rises by
/// more than the tolerance all round it, so no segment from it stays at the level (the
/// samples below could only miss that rise).
fn one_flat_bottom(
    a: &minima_groups::Candidate,
    b: &minima_groups::Candidate,
    ex: &ExactEvaluator,
    gripper: &Gripper,
    flat_tol: f64,
) -> bool {
    if a.sharp || b.sharp || a.cage != b.cage || (a.exact.g - b.exact.g).abs() > flat_tol {
        return false;
    }
    let top = a.exact.g.max(b.exact.g) + flat_tol;
    let (ua, ub) = (
        ex.from_pose(a.exact.x, a.exact.theta),
        ex.from_pose(b.exact.x, b.exact.theta),
    );
    // theta the short way round.
    let tau_r = std::f64::consts::TAU * ex.rho;
    let mut dt = (ub[1] - ua[1]).rem_euclid(tau_r);
    if dt > 0.5 * tau_r {
        dt -= tau_r;
    }
    // The 31 points in bisection order (the middle, farthest from both minima, first:
    // where the segment leaves the level it mostly does so there), each by the tree
    // (they lie far apart: a window about each would not be reused). The same points and
    // the same bits as in order, so the same answer.
    const ORDER: [u32; 31] = [
        16, 8, 24, 4, 12, 20, 28, 2, 6, 10, 14, 18, 22, 26, 30, 1, 3, 5, 7, 9, 11, 13, 15, 17, 19,
        21, 23, 25, 27, 29, 31,
    ];
    ORDER.iter().all(|&k| {
        let t = k as f64 / 32.0;
        let p = [ua[0] + t * (ub[0] - ua[0]), ua[1] + t * dt];
        reference::combine(ex.heights_tree(p, &mut Cost::default()), gripper) <= top
    })
}
