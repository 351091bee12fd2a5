//! `analyze`: everything of a surface's basins in one serialisable report (report.json,
//! schema version 1, whose types are in [`super::schema`]), and a short human summary.
//! This module computes the report; `schema` describes it.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::basins::{self, GridCage};
use super::closure;
use super::edge_tree::Cost;
use super::exact::Exact;
use super::funnel_check::wrap_theta;
use super::refine::{self, Bottom, BottomOptions};
use super::screen;
use super::squeeze::{PoseG, SqueezeRun};
use crate::error::{Error, Result};
use crate::eval::{reference, Surface};
use crate::model::{Gripper, Part};

// The report.json types are described in `schema`; re-exported here, where they have
// always been reachable (`analysis::report::Report`, ...).
pub use super::refine::{marginal, MARGINAL_BAND};
pub use super::schema::{BBox, BasinReport, Cage, GridCell, OmittedBasin, Report, Stepped};
pub use super::screen::within;

/// Options of [`analyze`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeOptions {
    /// Persistence tolerance in units of G; None: `persistence_fraction` of the diameter.
    pub persistence_tolerance: Option<f64>,
    pub persistence_fraction: f64,
    /// Step of the paper's stepped Algorithm 2, when wanted.
    pub dv: Option<f64>,
    pub bottom: BottomOptions,
    /// Contact tolerance as a fraction of rho.
    pub contact_tol: f64,
    /// The least spanning margin of the contact wrenches that counts as form closure.
    #[serde(default = "default_min_margin")]
    pub min_margin: f64,
    /// Squeeze starts sampled per cage.
    pub squeeze_samples: usize,
    /// At most this many distinct basins (the deepest) are reported; the cap applies after
    /// grid copies of one exact minimum are merged.
    pub max_basins: usize,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            persistence_tolerance: None,
            persistence_fraction: 1e-4,
            dv: None,
            bottom: BottomOptions::default(),
            contact_tol: super::closure::CONTACT_TOL,
            min_margin: closure::DEFAULT_MIN_MARGIN,
            squeeze_samples: 8,
            max_basins: 100,
        }
    }
}

fn default_min_margin() -> f64 {
    closure::DEFAULT_MIN_MARGIN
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

/// Reads the basins of `surface` (computed for `part` and `gripper`) into a report.
pub fn analyze(
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    opts: &AnalyzeOptions,
) -> Result<Report> {
    let ax = surface.axes;
    if surface.data.len() != ax.cells() {
        return Err(Error::Invalid(format!(
            "surface holds {} values but its axes say {} x {}",
            surface.data.len(),
            ax.ntheta(),
            ax.nx()
        )));
    }
    if let Some(dv) = opts.dv {
        if !(dv.is_finite() && dv > 0.0) {
            return Err(Error::Invalid(format!(
                "the stepped Algorithm 2's step dv = {dv} must be a positive number"
            )));
        }
    }
    let tol = opts
        .persistence_tolerance
        .unwrap_or(opts.persistence_fraction * part.diameter());
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(Error::Invalid(format!(
            "persistence tolerance {tol} must be >= 0"
        )));
    }
    if opts.max_basins == 0 {
        return Err(Error::Invalid("the basin cap must be at least 1".into()));
    }
    // The grid's merge tree is read with a finer tolerance than the report's: a minimum
    // cut off from a deeper one by a wall thinner than a cell shows a small grid
    // persistence at one resolution and a large one at another. Candidates down to
    // tol / 16 are refined, and the persistence test proper is on the exact depth
    // (capture level - exact minimum), after merging.
    // A stop asked for ([`crate::cancel`]) is seen between phases and per basin, cage
    // squeeze and refinement.
    let stop = crate::cancel::current();
    stop.check()?;
    let sw = basins::sweep(surface, tol / 16.0);
    stop.check()?;
    let ex = Exact::new(part, gripper);
    let spacing = ax.dx().max(ex.rho * ax.dtheta());
    // Every grid minimum is refined before anything is counted or capped (grid copies of
    // one exact minimum must not push a distinct minimum out). The cages (and their
    // outlines) are independent of the refinement: both at once.
    let ((cages, which, cage_reports), refined) = rayon::join(
        || {
            let (cages, which) = basins::cages(surface, &sw.basins);
            let reports: Vec<Cage> = cages
                .par_iter()
                .enumerate()
                .map(|(k, c)| cage_report(surface, k, c))
                .collect();
            (cages, which, reports)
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
                        &ex,
                        ex.from_pose(ax.x(b.i), ax.theta(b.j)),
                        spacing,
                        &opts.bottom,
                    );
                    let (x, theta) = ex.to_pose(u);
                    // The descent may cross the periodic seam: report theta on the grid's
                    // own turn [theta_0, theta_0 + 2 pi).
                    let theta = wrap_theta(theta, ax.theta_0());
                    let escapes = refine::touches_escape(&ex, u);
                    Ok((PoseG { x, theta, g }, converged && !escapes, escapes, sharp))
                })
                .collect::<Result<Vec<_>>>()
        },
    );
    let refined = refined?;
    stop.check()?;
    let cands: Vec<screen::Candidate> = refined
        .iter()
        .zip(&which)
        .map(|((m, converged, escapes, sharp), &ci)| screen::Candidate {
            exact: *m,
            cage: ci,
            in_cage: !escapes && screen::in_box(m, &cage_reports[ci].bbox, &ax, 1.5),
            converged: *converged,
            sharp: *sharp && *converged,
        })
        .collect();
    let refined: Vec<PoseG> = refined.into_iter().map(|(m, ..)| m).collect();
    let same_dist = 1e-6 * ex.rho;
    // A sharp minimum (`refine::Refined::sharp`) rises by 3 `BottomOptions::flat_tol` (by
    // default 3 of this tolerance) all round it, so no segment from it stays within this
    // tolerance of its level: it is on no flat bottom.
    let flat_tol = 1e-9 * ex.rho;
    // Every pair `same` accepts shares a key: poses within same_dist lie in one or two
    // neighbouring buckets of (x, rho theta) (at least same_dist wide, theta's turn cut
    // into whole buckets: some six million, same_dist being 1e-6 rho), and a flat
    // bottom's two ends lie in one cage at levels within flat_tol.
    let tau = std::f64::consts::TAU;
    let n_turn = (tau * ex.rho / same_dist).floor() as i64;
    let keys = |c: &screen::Candidate, probe: bool, out: &mut Vec<(i64, i64, usize)>| {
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
    let (group_of, n_groups) = screen::group(&cands, keys, |a, b| {
        if screen::pose_dist(&a.exact, &b.exact, ex.rho) <= same_dist {
            return true;
        }
        // One flat bottom seen at two places: the same level, in one cage, and G stays at
        // that level on the segment between them. Not where either is a strict minimum:
        // G rises by more than the tolerance all round it, so no segment from it stays
        // at the level (the samples below could only miss that rise).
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
        // (they lie far apart: a window about each would not be reused). The same
        // points and the same bits as in order, so the same answer.
        const ORDER: [u32; 31] = [
            16, 8, 24, 4, 12, 20, 28, 2, 6, 10, 14, 18, 22, 26, 30, 1, 3, 5, 7, 9, 11, 13, 15, 17,
            19, 21, 23, 25, 27, 29, 31,
        ];
        ORDER.iter().all(|&k| {
            let t = k as f64 / 32.0;
            let p = [ua[0] + t * (ub[0] - ua[0]), ua[1] + t * dt];
            reference::combine(ex.heights_tree(p, &mut Cost::default()), gripper) <= top
        })
    });
    // Per group: its members, the lowest exact minimum, the grid basin with the highest
    // capture level (its cage is the group's), the lowest grid cell.
    struct Group {
        members: Vec<usize>,
        best: usize,
        cage_of: usize,
        grid: usize,
    }
    let mut groups: Vec<Group> = (0..n_groups)
        .map(|_| Group {
            members: Vec::new(),
            best: usize::MAX,
            cage_of: usize::MAX,
            grid: usize::MAX,
        })
        .collect();
    for (k, g) in group_of.iter().enumerate() {
        let Some(g) = *g else { continue };
        let gr = &mut groups[g];
        gr.members.push(k);
        if gr.best == usize::MAX || refined[k].g < refined[gr.best].g {
            gr.best = k;
        }
        // The cage is that of the member with the lowest capture level (of those whose
        // grid cage holds the exact minimum, on a tie). Every member's exact descent
        // reaches the minimum without climbing, and its own region escapes at its capture
        // level, so each member's capture level bounds the minimum's from above: the
        // lowest is the one to report. (The highest overstated the cage: a grid copy in a
        // two-cell pocket beside the minimum, rimmed at 71.190, while the copy two cells
        // away lies in a region that escapes at 71.151; convex39, 512 x 720.)
        let better = match gr.cage_of {
            usize::MAX => true,
            c => {
                let key = |m: usize| (sw.basins[m].capture, !cands[m].in_cage);
                key(k) < key(c)
            }
        };
        if better {
            gr.cage_of = k;
        }
        if gr.grid == usize::MAX || sw.basins[k].min < sw.basins[gr.grid].min {
            gr.grid = k;
        }
    }
    stop.check()?;
    let funnels = basins::funnel_levels(&sw.events, &group_of, n_groups);
    // Distinct minima, deepest first; the cap applies to them.
    let depth_of = |g: &Group| sw.basins[g.cage_of].capture as f64 - refined[g.best].g;
    let mut order: Vec<usize> = (0..n_groups)
        .filter(|&g| depth_of(&groups[g]) > tol)
        .collect();
    let shallow = n_groups - order.len();
    order.sort_by(|&a, &b| {
        depth_of(&groups[b])
            .total_cmp(&depth_of(&groups[a]))
            .then(a.cmp(&b))
    });
    let omitted = order.len().saturating_sub(opts.max_basins);
    let kept: Vec<usize> = order.iter().take(opts.max_basins).copied().collect();
    let omitted_minima: Vec<OmittedBasin> = order
        .iter()
        .skip(opts.max_basins)
        .map(|&g| OmittedBasin {
            min: refined[groups[g].best],
            depth: depth_of(&groups[g]),
        })
        .collect();
    // Report position of each kept group.
    let mut pos_of_group = vec![None; n_groups];
    for (pos, &g) in kept.iter().enumerate() {
        pos_of_group[g] = Some(pos);
    }
    let mut screened = screen::Screened::default();
    for (k, g) in group_of.iter().enumerate() {
        screened.left_cage += !cands[k].in_cage as usize;
        let grid_min = GridCell {
            i: sw.basins[k].i,
            j: sw.basins[k].j,
            g: sw.basins[k].min as f64,
        };
        let Some(g) = *g else {
            screened.dropped += 1;
            screened.minima.push(screen::ScreenedMinimum {
                grid_min,
                exact: refined[k],
                reason: screen::ScreenReason::LeftCage,
                left_cage: true,
                same_as: None,
            });
            continue;
        };
        if groups[g].cage_of == k {
            continue;
        }
        screened.duplicates += 1;
        screened.minima.push(screen::ScreenedMinimum {
            grid_min,
            exact: refined[k],
            reason: screen::ScreenReason::Copy,
            left_cage: !cands[k].in_cage,
            same_as: pos_of_group[g],
        });
    }
    // Bottom, closure and the stepped level of each kept basin, in parallel.
    let details: Vec<_> = kept
        .par_iter()
        .map(|&g| {
            stop.check()?;
            let gr = &groups[g];
            let min = refined[gr.best];
            let u = ex.from_pose(min.x, min.theta);
            let (class, slope) = refine::classify(&ex, u, min.g, &opts.bottom);
            // Resolved by the grid: nothing lower within two grid spacings. Lower by less
            // than the refinement's own settling tolerance (1e-10 rho) is not lower: on a
            // flat floor the points along it are the minimum's level give or take an ulp,
            // which had made the flag follow the rounding (of two mirror-image flat
            // basins of the concave part with discs, one narrow and one not).
            let resolved = (0..64).all(|k| {
                let a = k as f64 * std::f64::consts::TAU / 64.0;
                ex.g([
                    u[0] + 2.0 * spacing * a.cos(),
                    u[1] + 2.0 * spacing * a.sin(),
                ]) > min.g - 1e-10 * ex.rho
            });
            let fc = closure::form_closure(
                part,
                gripper,
                min.x,
                min.theta,
                opts.contact_tol * ex.rho,
                opts.min_margin,
            );
            let b = &sw.basins[gr.grid];
            let stepped = opts.dv.map(|dv| {
                let (level, cells, steps) = basins::stepped_capture(surface, b.i, b.j, dv);
                Stepped {
                    dv,
                    level,
                    steps,
                    cells,
                }
            });
            Ok((class, slope, fc, stepped, resolved))
        })
        .collect::<Result<_>>()?;
    let which: Vec<usize> = kept.iter().map(|&g| which[groups[g].cage_of]).collect();
    let holds = cages_hold(
        surface,
        &cages,
        &which,
        &kept
            .iter()
            .map(|&g| refined[groups[g].best])
            .collect::<Vec<_>>(),
    );
    let mut out: Vec<BasinReport> = kept
        .iter()
        .zip(details)
        .zip(&which)
        .enumerate()
        .map(
            |(pos, ((&g, (class, slope, fc, stepped, resolved)), &ci))| {
                let gr = &groups[g];
                let min = refined[gr.best];
                let cb = &sw.basins[gr.cage_of];
                let gb = &sw.basins[gr.grid];
                let capture = cb.capture as f64;
                let at_edge = marginal(class, slope, fc.margin, &opts.bottom, opts.min_margin);
                BasinReport {
                    min,
                    grid_min: GridCell {
                        i: gb.i,
                        j: gb.j,
                        g: gb.min as f64,
                    },
                    grid_copies: gr.members.len(),
                    narrow: !resolved
                        || !holds[pos]
                        || gr.members.iter().all(|&k| !cands[k].in_cage),
                    depth: capture - min.g,
                    capture_level: capture,
                    funnel_level: funnels[g].map_or(capture, |v| (v as f64).min(capture)),
                    bottom: class,
                    min_slope: slope,
                    disagreement: (class == Bottom::V) != fc.closed && !at_edge,
                    marginal: (class == Bottom::V) != fc.closed && at_edge,
                    form_closure: fc,
                    border_escape: cb.border_escape,
                    cage: cage_reports[ci].clone(),
                    squeeze: Vec::new(),
                    stepped,
                    finger_tolerance: None,
                }
            },
        )
        .collect();
    // Squeezes from sampled cage cells; an end counts as reaching a basin of the same cage
    // when it lies within 1e-4 rho of that basin's refined minimum (or, for a flat bottom,
    // at its level within 1e-8 rho).
    // Basins that share a cage share its samples and so their runs: each cage's
    // squeezes run once, all of them in parallel.
    let live: std::collections::BTreeSet<usize> = which.iter().copied().collect();
    let jobs: Vec<(usize, usize)> = live
        .into_iter()
        .flat_map(|ci| {
            let m = opts.squeeze_samples.min(cages[ci].cells.len());
            (0..m).map(move |s| (ci, s))
        })
        .collect();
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
            let h0 = 0.5 * spacing;
            Ok(super::funnel_check::squeeze_run(
                &ex,
                &out,
                ci,
                from,
                ax.theta_0(),
                h0,
                &opts.bottom,
                |end| unreached_reason(&ex, end, &omitted_minima, tol),
            ))
        })
        .collect::<Result<_>>()?;
    let mut per_cage: Vec<Vec<SqueezeRun>> = vec![Vec::new(); cages.len()];
    for (&(ci, _), r) in jobs.iter().zip(runs) {
        per_cage[ci].push(r);
    }
    for k in 0..out.len() {
        out[k].squeeze = per_cage[which[k]].clone();
    }
    let funnel_cx = super::funnel_check::Context {
        surface,
        part,
        gripper,
        ex: &ex,
        bottom: &opts.bottom,
        contact_tol: opts.contact_tol,
        min_margin: opts.min_margin,
        dv: opts.dv,
        tol,
    };
    let funnel_notes =
        super::funnel_check::check(&funnel_cx, &mut out, &omitted_minima, opts.max_basins);
    stop.check()?;
    // Deepest first; `reached` names report indices, so re-point it after the sort.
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
    add_tolerances(&mut out, part, gripper, opts, ex.rho);
    let border = out.iter().any(|b| b.border_escape);
    let mut notes = Vec::new();
    if border {
        notes.push(
            "the first and last x columns were treated as escape and some cage reached them: \
             the grid's x range is too narrow to show the real escape, so those capture levels \
             are lower bounds (widen --x-range)"
                .to_string(),
        );
    }
    let marg = out.iter().filter(|b| b.marginal).count();
    if marg > 0 {
        notes.push(format!(
            "{marg} basin(s) marginal: the bottom class and the form-closure check disagree, \
             each within a factor {MARGINAL_BAND} of its threshold (least slope {:.1e}, \
             margin {:.1e}): a first-order V too shallow to call; treat the grasp as not \
             secure",
            opts.bottom.v_slope, opts.min_margin
        ));
    }
    let dis = out.iter().filter(|b| b.disagreement).count();
    if dis > 0 {
        notes.push(format!(
            "{dis} basin(s) where the bottom class (v or not) and the analytic form-closure check \
             disagree: the two are equivalent in the peg model, so this is a bug (please report \
             it with this report.json)"
        ));
    }
    if screened.duplicates > 0 {
        notes.push(format!(
            "{} grid minimum(s) merged into the basin whose exact minimum they refine to \
             (several grid cells around one minimum; listed in screened.minima)",
            screened.duplicates
        ));
    }
    if screened.dropped > 0 {
        notes.push(format!(
            "{} grid minimum(s) dropped as sampling artifacts: G descends from them out of their \
             grid cage and keeps falling without reaching any basin's minimum (listed in \
             screened.minima)",
            screened.dropped
        ));
    }
    let narrow = out.iter().filter(|b| b.narrow).count();
    if narrow > 0 {
        notes.push(format!(
            "{narrow} basin(s) narrower than the grid (flagged narrow): G is lower within two grid \
             spacings of their minimum, or the minimum lies outside the grid cage it was reached \
             from, so their cage and levels are the grid's estimate and another grid may miss them"
        ));
    }
    if omitted > 0 {
        notes.push(format!(
            "{omitted} shallower distinct basin(s) left out by the cap of {} (listed in omitted)",
            opts.max_basins
        ));
    }
    let unreached = out
        .iter()
        .flat_map(|b| &b.squeeze)
        .filter(|r| r.reached.is_none())
        .count();
    if unreached > 0 {
        notes.push(format!(
            "{unreached} squeeze(s) ended at no reported basin; each says why in its reason"
        ));
    }
    if out.is_empty() {
        let counts = super::no_basin::Counts {
            grid_minima: sw.basins.len() + sw.dropped,
            dropped_by_grid: sw.dropped,
            shallow,
            screened_out: screened.dropped,
            persistence_tolerance: tol,
        };
        notes.push(super::no_basin::reason(surface, &counts));
    }
    notes.extend(funnel_notes);
    let cages = super::schema::cage_outlines(&out);
    Ok(Report {
        schema_version: super::schema::SCHEMA_VERSION,
        part: part.clone(),
        gripper: gripper.clone(),
        grid: ax,
        persistence_tolerance: tol,
        dropped_minima: sw.dropped + shallow,
        omitted_basins: omitted,
        omitted: omitted_minima,
        screened,
        border_escape: border,
        notes,
        basins: out,
        cages,
        verification: None,
    })
}

/// The finger tolerance of every `v` basin in form closure (not marginal), in parallel,
/// after the funnel levels are final.
fn add_tolerances(
    out: &mut [BasinReport],
    part: &Part,
    gripper: &Gripper,
    opts: &AnalyzeOptions,
    rho: f64,
) {
    let tols: Vec<_> = out
        .par_iter()
        .map(|b| {
            (b.bottom == Bottom::V && b.form_closure.closed && !b.marginal).then(|| {
                let at = super::tolerance::Basin {
                    x: b.min.x,
                    theta: b.min.theta,
                    funnel_level: b.funnel_level,
                };
                super::tolerance::finger_tolerance(
                    part,
                    gripper,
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

/// Why a squeeze that reached no reported basin ended where it did.
fn unreached_reason(ex: &Exact, end: &PoseG, omitted: &[OmittedBasin], tol: f64) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The band, case by case: the finely faceted round part's V (round, least slope
    /// 2.6e-5, margin 3.4e-5) is marginal; the fault of the disc fan (a margin of 1.7e-3
    /// on a bottom whose least slope is 7.7e-6) and a flat bottom that closes stay
    /// disagreements; a V that misses closing by far, or whose slope is far above the
    /// threshold, too.
    #[test]
    fn marginal_is_both_tests_at_their_edge() {
        let o = BottomOptions::default();
        let m = closure::DEFAULT_MIN_MARGIN;
        assert!(marginal(Bottom::Round, 2.6e-5, 3.4e-5, &o, m));
        assert!(!marginal(Bottom::Round, 7.7e-6, 1.7e-3, &o, m));
        assert!(!marginal(Bottom::Round, 0.0, 3.4e-5, &o, m));
        assert!(!marginal(Bottom::Flat, 2.6e-5, 3.4e-5, &o, m));
        assert!(marginal(Bottom::V, 1.5e-4, 1.5e-5, &o, m));
        assert!(!marginal(Bottom::V, 1.5e-4, 1e-6, &o, m));
        assert!(!marginal(Bottom::V, 5e-3, 1.5e-5, &o, m));
        // Agreeing tests are not marginal whatever their values: the caller asks only
        // where they disagree, and the function says nothing of agreement.
        assert!(!marginal(Bottom::Round, 2.6e-5, 1e-6, &o, m));
    }
}
