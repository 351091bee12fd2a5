//! `analyze`: everything of a surface's basins in one serialisable report (report.json,
//! schema version 1), and a short human summary.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::basins::{self, GridBasin, GridCage};
use super::bottom::{self, Bottom, BottomOptions, Exact};
use super::closure::{self, FormClosure};
use super::screen;
use super::squeeze::{self, PoseG, SqueezeRun};
use crate::error::{Error, Result};
use crate::eval::Surface;
use crate::model::{GridAxes, Gripper, Part};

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
    /// Squeeze starts sampled per cage.
    pub squeeze_samples: usize,
    /// At most this many basins (the deepest) are refined and reported.
    pub max_basins: usize,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            persistence_tolerance: None,
            persistence_fraction: 1e-4,
            dv: None,
            bottom: BottomOptions::default(),
            contact_tol: 1e-7,
            squeeze_samples: 8,
            max_basins: 32,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridCell {
    pub i: usize,
    pub j: usize,
    pub g: f64,
}

/// Bounding box of a cage. theta_max may pass theta_0 + 2 pi when the cage crosses the
/// wrap (`wraps`); `full_turn` when every row holds cage cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BBox {
    pub x_min: f64,
    pub x_max: f64,
    pub theta_min: f64,
    pub theta_max: f64,
    pub wraps: bool,
    pub full_turn: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cage {
    /// Cage index: basins with the same index share one cage region.
    pub id: usize,
    pub cells: usize,
    /// cells * dx * dtheta.
    pub area: f64,
    pub bbox: BBox,
    /// Boundary polylines, (x, theta) points.
    pub outline: Vec<Vec<[f64; 2]>>,
}

/// The paper's stepped Algorithm 2 result for a basin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stepped {
    pub dv: f64,
    /// The largest closed level v0 + k dv (v0 when the first step already opens).
    pub level: f64,
    pub steps: usize,
    /// Cells of {G <= level} around the minimum.
    pub cells: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BasinReport {
    /// The refined minimum (exact evaluator).
    pub min: PoseG,
    pub grid_min: GridCell,
    /// capture_level - min.g.
    pub depth: f64,
    pub capture_level: f64,
    pub funnel_level: f64,
    pub bottom: Bottom,
    pub min_slope: f64,
    pub form_closure: FormClosure,
    /// `bottom == v` and `form_closure.closed` disagree.
    pub disagreement: bool,
    /// This basin reached the escape set only through the border columns (the grid is too
    /// narrow: the capture level is a lower bound).
    pub border_escape: bool,
    pub cage: Cage,
    pub squeeze: Vec<SqueezeRun>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stepped: Option<Stepped>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub schema_version: u32,
    pub part: Part,
    pub gripper: Gripper,
    pub grid: GridAxes,
    pub persistence_tolerance: f64,
    /// Grid local minima dropped or absorbed by the tolerance.
    pub dropped_minima: usize,
    /// Basins found beyond `max_basins` and left out.
    pub omitted_basins: usize,
    /// Grid minima dropped as sampling artifacts (see `notes`).
    #[serde(default)]
    pub screened: screen::Screened,
    /// Some basin escaped only through the border columns.
    pub border_escape: bool,
    pub notes: Vec<String>,
    pub basins: Vec<BasinReport>,
}

fn cage_report(surface: &Surface, id: usize, cage: &GridCage) -> Cage {
    let ax = &surface.axes;
    let nt = ax.ntheta;
    Cage {
        id,
        cells: cage.cells.len(),
        area: cage.cells.len() as f64 * ax.dx() * ax.dtheta(),
        bbox: BBox {
            x_min: ax.x(cage.i_range.0),
            x_max: ax.x(cage.i_range.1),
            theta_min: ax.theta(cage.j_start),
            theta_max: ax.theta_0 + (cage.j_start + cage.j_len - 1) as f64 * ax.dtheta(),
            wraps: cage.j_start + cage.j_len > nt,
            full_turn: cage.j_len == nt,
        },
        outline: basins::outline(surface, cage),
    }
}

/// Reads the basins of `surface` (computed for `part` and `gripper`) into a report.
pub fn analyze(
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    opts: &AnalyzeOptions,
) -> Result<Report> {
    let ax = surface.axes;
    ax.validate()?;
    if surface.data.len() != ax.cells() {
        return Err(Error::Invalid(format!(
            "surface holds {} values but its axes say {} x {}",
            surface.data.len(),
            ax.ntheta,
            ax.nx
        )));
    }
    if let Some(dv) = opts.dv {
        if !(dv.is_finite() && dv > 0.0) {
            return Err(Error::Invalid(format!(
                "--dv {dv} must be a positive number"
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
    let sw = basins::sweep(surface, tol);
    let omitted = sw.basins.len().saturating_sub(opts.max_basins);
    let kept: Vec<GridBasin> = sw.basins.iter().take(opts.max_basins).cloned().collect();
    let ex = Exact::new(part, gripper);
    let spacing = ax.dx().max(ex.rho * ax.dtheta());
    // The cages (and their outlines) and the basins' bottoms are independent: both at
    // once, each basin refined, classified and checked in parallel (in order).
    let ((cages, which, cage_reports), bottoms) = rayon::join(
        || {
            let (cages, which) = basins::cages(surface, &kept);
            let reports: Vec<Cage> = cages
                .par_iter()
                .enumerate()
                .map(|(k, c)| cage_report(surface, k, c))
                .collect();
            (cages, which, reports)
        },
        || {
            kept.par_iter()
                .map(|b| {
                    let (u, g) =
                        bottom::refine(&ex, ax.x(b.i), ax.theta(b.j), spacing, &opts.bottom);
                    let (class, slope) = bottom::classify(&ex, u, g, &opts.bottom);
                    let (x, theta) = ex.to_pose(u);
                    let fc =
                        closure::form_closure(part, gripper, x, theta, opts.contact_tol * ex.rho);
                    let stepped = opts.dv.map(|dv| {
                        let (level, cells, steps) = basins::stepped_capture(surface, b.i, b.j, dv);
                        Stepped {
                            dv,
                            level,
                            steps,
                            cells,
                        }
                    });
                    (PoseG { x, theta, g }, class, slope, fc, stepped)
                })
                .collect::<Vec<_>>()
        },
    );
    let out: Vec<BasinReport> = kept
        .iter()
        .zip(&which)
        .zip(bottoms)
        .map(|((b, &ci), (min, class, slope, fc, stepped))| {
            let capture = b.capture as f64;
            BasinReport {
                min,
                grid_min: GridCell {
                    i: b.i,
                    j: b.j,
                    g: b.min as f64,
                },
                depth: capture - min.g,
                capture_level: capture,
                funnel_level: b.funnel as f64,
                bottom: class,
                min_slope: slope,
                disagreement: (class == Bottom::V) != fc.closed,
                form_closure: fc,
                border_escape: b.border_escape,
                cage: cage_reports[ci].clone(),
                squeeze: Vec::new(),
                stepped,
            }
        })
        .collect();
    // Grid artifacts out (see screen.rs): refinements that left their cage, and several
    // grid basins refined to one exact minimum.
    let (keep, screened) = screen::screen(&out, &ax, ex.rho, 1e-6 * ex.rho);
    let which: Vec<usize> = keep.iter().map(|&k| which[k]).collect();
    let mut slots: Vec<Option<BasinReport>> = out.into_iter().map(Some).collect();
    let mut out: Vec<BasinReport> = keep.iter().map(|&k| slots[k].take().unwrap()).collect();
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
            let cage = &cages[ci];
            let n = cage.cells.len();
            let m = opts.squeeze_samples.min(n);
            let c = cage.cells[(s * n + n / 2) / m.max(1)] as usize;
            let (i, j) = (c % ax.nx, c / ax.nx);
            let (start, end, steps) =
                squeeze::squeeze(part, gripper, ax.x(i), ax.theta(j), 0.5 * spacing);
            let reached = reached_basin(&ex, &out, &which, ci, &end);
            SqueezeRun {
                start,
                end,
                steps,
                reached,
            }
        })
        .collect();
    let mut per_cage: Vec<Vec<SqueezeRun>> = vec![Vec::new(); cages.len()];
    for (&(ci, _), r) in jobs.iter().zip(runs) {
        per_cage[ci].push(r);
    }
    for k in 0..out.len() {
        out[k].squeeze = per_cage[which[k]].clone();
    }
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
    let dis = out.iter().filter(|b| b.disagreement).count();
    if dis > 0 {
        let grazing = out
            .iter()
            .filter(|b| b.disagreement && !b.form_closure.grazing.is_empty())
            .count();
        notes.push(format!(
            "{dis} basin(s) where the bottom class (v or not) and the analytic form-closure check disagree; \
             {grazing} of them sit on a jump of G where a finger grazes the part's extreme point (the \
             finger slipping off it: G is discontinuous there and the check sees only the touching fingers)"
        ));
    }
    if screened.left_cage + screened.duplicates > 0 {
        notes.push(format!(
            "{} grid minimum(s) dropped as sampling artifacts: {} whose exact minimum lies outside their own cage (G descends from them; a sharp valley or a finger's slip-off cliff crossing the grid), {} refined to an exact minimum another basin reports",
            screened.left_cage + screened.duplicates,
            screened.left_cage,
            screened.duplicates
        ));
    }
    if omitted > 0 {
        notes.push(format!(
            "{omitted} shallower basin(s) left out (max_basins = {})",
            opts.max_basins
        ));
    }
    Ok(Report {
        schema_version: 1,
        part: part.clone(),
        gripper: gripper.clone(),
        grid: ax,
        persistence_tolerance: tol,
        dropped_minima: sw.dropped,
        omitted_basins: omitted,
        screened,
        border_escape: border,
        notes,
        basins: out,
    })
}

/// Whether two poses are within 1e-4 rho in (x, rho theta), theta taken modulo 2 pi.
pub fn within(ex: &Exact, m: &PoseG, e: &PoseG) -> bool {
    let tau = std::f64::consts::TAU;
    let dt = (m.theta - e.theta).rem_euclid(tau);
    let dt = dt.min(tau - dt);
    (m.x - e.x).hypot(ex.rho * dt) <= 1e-4 * ex.rho
}

fn reached_basin(
    ex: &Exact,
    out: &[BasinReport],
    which: &[usize],
    cage: usize,
    end: &PoseG,
) -> Option<usize> {
    (0..out.len()).find(|&q| {
        which[q] == cage
            && (within(ex, &out[q].min, end)
                || (out[q].bottom == Bottom::Flat && (out[q].min.g - end.g).abs() <= 1e-8 * ex.rho))
    })
}

impl Report {
    /// A short human summary.
    pub fn summary(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} basin(s) on a {} x {} grid (persistence tolerance {:.3e}; {} grid minima dropped)",
            self.basins.len(),
            self.grid.nx,
            self.grid.ntheta,
            self.persistence_tolerance,
            self.dropped_minima
        );
        for (k, b) in self.basins.iter().enumerate() {
            let reached = b.squeeze.iter().filter(|r| r.reached.is_some()).count();
            let _ = writeln!(
                s,
                "  #{k}: min x = {:.6}, theta = {:.4} deg, G = {:.6}; depth {:.6} (capture {:.6}, funnel {:.6}); \
                 bottom {} (least slope {:.3e}); form closure {} ({} contacts){}; cage {} cells; squeeze {}/{} reached a minimum{}",
                b.min.x,
                b.min.theta.to_degrees(),
                b.min.g,
                b.depth,
                b.capture_level,
                b.funnel_level,
                b.bottom.name(),
                b.min_slope,
                if b.form_closure.closed { "yes" } else { "no" },
                b.form_closure.contacts.len(),
                if b.disagreement { " [DISAGREES with the bottom class]" } else { "" },
                b.cage.cells,
                reached,
                b.squeeze.len(),
                if b.border_escape { "; escapes only through the grid border" } else { "" },
            );
            if let Some(st) = &b.stepped {
                let _ = writeln!(
                    s,
                    "      stepped Algorithm 2 (dv = {}): level {:.6} after {} steps",
                    st.dv, st.level, st.steps
                );
            }
        }
        for n in &self.notes {
            let _ = writeln!(s, "note: {n}");
        }
        s
    }
}
