//! The `design` job as the binary runs it: the search's defaults from the parts, the size
//! check, the search with the run's evaluator, and the design folder written at once:
//! design.json, objective.png and, for the chosen placement, an analysis folder per part
//! under chosen/ (part names made safe and unique). The folder is opened before the search.

use std::path::{Path, PathBuf};

use super::adjust::BasinBrief;
use super::search::{self, DesignOptions, DesignReport, Sweep};
use super::FingerLimits;
use crate::analysis::AnalyzeOptions;
use crate::error::{Error, Result};
use crate::eval::Evaluator;
use crate::model::{GridAxes, Gripper, Part, Stroke};
use crate::output::{self, names, AtomicDir};
use crate::pipeline;

/// The most placements one search evaluates.
pub const MAX_PLACEMENTS: f64 = 20000.0;

/// The grid of the chosen placement's analyses (finer than the search's).
pub const CHOSEN_GRID: (usize, usize) = pipeline::DEFAULT_GRID;

/// What the user asks of a design search; `None` takes the default.
#[derive(Debug, Clone)]
pub struct DesignRequest {
    /// Finger spacing range on a plate (default: 0.1 to 1.6 of the largest part radius).
    pub spacing: Option<(f64, f64)>,
    /// Plate offset range (default: 0, centred).
    pub offset: Option<(f64, f64)>,
    /// Step of both sweeps (default: 1/20 of the spacing range).
    pub step: Option<f64>,
    pub independent_plates: bool,
    pub finger_radius: f64,
    pub stroke: Stroke,
    pub limits: FingerLimits,
    pub nx: usize,
    pub ntheta: usize,
    /// The finger tolerance (mm) every part's grasp must certify, if any.
    pub finger_tolerance: Option<f64>,
}

/// The chosen placement's analysis of one part.
#[derive(Debug)]
pub struct ChosenPart {
    pub part: String,
    pub dir: PathBuf,
    pub deepest: Option<BasinBrief>,
    /// The grasp at the chosen placement on the finer grid, as the search picks it
    /// ([`search::grasp_of`]).
    pub grasp: Option<BasinBrief>,
}

/// A search run and written.
#[derive(Debug)]
pub struct DesignRun {
    pub report: DesignReport,
    pub chosen: Vec<ChosenPart>,
    pub files: Vec<PathBuf>,
    pub seconds: f64,
}

/// The search options a request resolves to for these parts.
pub fn options(parts: &[Part], req: &DesignRequest) -> Result<DesignOptions> {
    let bad = |m: String| Error::Invalid(m);
    let rho = parts.iter().map(|p| p.radius()).fold(0.0, f64::max);
    let (s0, s1) = req.spacing.unwrap_or((0.1 * rho, 1.6 * rho));
    if s0 < 0.0 {
        return Err(bad(format!("the spacing range starts below 0 ({s0})")));
    }
    let (o0, o1) = req.offset.unwrap_or((0.0, 0.0));
    for (lo, hi, what) in [(s0, s1, "spacing"), (o0, o1, "offset")] {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(bad(format!(
                "the {what} range {lo}:{hi} must be finite with MIN <= MAX"
            )));
        }
    }
    let step = match req.step {
        Some(s) => s,
        None if s1 > s0 => (s1 - s0) / 20.0,
        // One spacing: the step only matters for the offset range.
        None => ((o1 - o0) / 20.0).max(rho * 1e-3),
    };
    if !(step.is_finite() && step > 0.0) {
        return Err(bad(format!("the step {step} must be a positive number")));
    }
    if let Some(t) = req.finger_tolerance {
        if !(t.is_finite() && t >= 0.0) {
            return Err(bad(format!(
                "the finger tolerance {t} must be a number >= 0 (mm)"
            )));
        }
    }
    let n = (((s1 - s0) / step).floor() + 1.0) * (((o1 - o0) / step).floor() + 1.0);
    let n = if req.independent_plates { n * n } else { n };
    if n > MAX_PLACEMENTS {
        return Err(bad(format!(
            "the search space has {n} placements (at most {MAX_PLACEMENTS}); take a larger step or narrower ranges"
        )));
    }
    // The radius and stroke are checked once here, not per candidate.
    Gripper::new([0.0; 4], req.finger_radius, req.stroke)?;
    GridAxes::new(0.0, 1.0, req.nx, req.ntheta)?;
    Ok(DesignOptions {
        spacing: Sweep {
            min: s0,
            max: s1,
            step,
        },
        offset: Sweep {
            min: o0,
            max: o1,
            step,
        },
        independent_plates: req.independent_plates,
        finger_radius: req.finger_radius,
        stroke: req.stroke,
        limits: req.limits,
        nx: req.nx,
        ntheta: req.ntheta,
        batch: 64,
        finger_tolerance: req.finger_tolerance,
    })
}

/// Runs the search and writes the design folder `out`.
pub fn run(ev: &Evaluator, parts: &[Part], req: &DesignRequest, out: &Path) -> Result<DesignRun> {
    let opts = options(parts, req)?;
    let mut set = AtomicDir::new(out)?;
    let t0 = std::time::Instant::now();
    let report = search::design(ev, parts, &opts)?;
    let mut chosen = Vec::new();
    if let Some(best) = report.best() {
        let dirs = names::unique_components(parts.iter().map(|p| p.name()));
        for (p, d) in parts.iter().zip(dirs) {
            let g = Gripper::new(best.fingers, req.finger_radius, req.stroke)?;
            let (lo, hi) = pipeline::default_x_range(p, &g);
            let axes = GridAxes::new(lo, hi, CHOSEN_GRID.0, CHOSEN_GRID.1)?;
            let (surface, backend, evaluate_s) = pipeline::evaluate_timed(ev, p, &g, &axes)?;
            let rep = crate::analysis::analyze(&surface, p, &g, &AnalyzeOptions::default())?;
            let prefix = format!("chosen/{d}/");
            output::stage_analysis(
                &mut set,
                &prefix,
                &surface,
                p,
                &g,
                Some((&backend, evaluate_s)),
                &rep,
            )?;
            chosen.push(ChosenPart {
                part: p.name().to_string(),
                dir: out.join("chosen").join(&d),
                deepest: rep.basins.first().map(BasinBrief::of),
                grasp: search::grasp_of(&rep.basins, req.finger_tolerance).map(BasinBrief::of),
            });
        }
    }
    search::write_objective_plot(
        &report,
        output::figures::Dest::Staged(&mut set, names::OBJECTIVE_PNG),
    )?;
    set.stage_index(names::DESIGN_JSON, |w| {
        serde_json::to_writer_pretty(&mut *w, &report).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?;
    let files = set.commit()?;
    // An earlier run's chosen/ folders for other parts or another placement would read as
    // this run's: only this run's remain.
    if let Ok(rd) = std::fs::read_dir(out.join("chosen")) {
        for e in rd.flatten() {
            if !chosen.iter().any(|c| c.dir == e.path()) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    Ok(DesignRun {
        report,
        chosen,
        files,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
