//! The jobs the CLI and the batch runner share: load the inputs, evaluate a surface with the
//! run's [`Evaluator`], write a surface folder. The binary only parses flags and prints.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::eval::{BackendInfo, Evaluator, Surface};
use crate::model::{grid, GridAxes, Gripper, Part};
use crate::output;

/// The margin of every default x range beyond the part's reach.
pub const X_MARGIN: f64 = 1.05;

/// The grid of `surface`, `analyze`, `demo` and design's chosen placements.
pub const DEFAULT_GRID: (usize, usize) = (512, 720);

/// The coarser grid of the jobs that evaluate many surfaces (each step of `adjust`, each
/// batch job unless the manifest says otherwise).
pub const COARSE_GRID: (usize, usize) = (256, 360);

/// The grid of each placement a `design` search evaluates (coarser still: a search
/// evaluates many; the chosen placement is analysed on [`DEFAULT_GRID`]).
pub const DESIGN_GRID: (usize, usize) = (160, 240);

/// The x range over which fingers at `fingers` miss a part of reach `reach` (its radius
/// plus the finger radius) at every angle, widened by [`X_MARGIN`]: the one rule for the
/// default range of every job (a single gripper, a design search's union of placements,
/// the benchmark's grids).
pub fn x_range_for(fingers: impl IntoIterator<Item = f64>, reach: f64) -> (f64, f64) {
    let (lo, hi) = fingers
        .into_iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| {
            (lo.min(f), hi.max(f))
        });
    (lo - X_MARGIN * reach, hi + X_MARGIN * reach)
}

/// The default x range: wide enough that the first and last columns are escape (every
/// finger line misses the part at any angle), with the 5 % margin.
pub fn default_x_range(part: &Part, gripper: &Gripper) -> (f64, f64) {
    x_range_for(gripper.fingers(), part.radius() + gripper.finger_radius())
}

/// What a job holds per grid cell, for the memory check before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// A surface evaluated (and written).
    Surface,
    /// A surface evaluated and analysed.
    Analysis,
    /// The analysis of a surface held already (read back, evaluated before).
    AnalysisOfHeldSurface,
}

impl Need {
    pub fn bytes_per_cell(self) -> u64 {
        match self {
            Need::Surface => grid::SURFACE_BYTES_PER_CELL,
            Need::Analysis => grid::ANALYZE_BYTES_PER_CELL,
            Need::AnalysisOfHeldSurface => {
                grid::ANALYZE_BYTES_PER_CELL - grid::SURFACE_BYTES_PER_CELL + 4
            }
        }
    }

    /// Whether the machine holds what this need asks of `axes`.
    pub fn check(self, axes: &GridAxes) -> Result<()> {
        axes.check_memory(self.bytes_per_cell())
    }
}

/// Evaluates a surface with the run's evaluator; returns it, what computed it, and the
/// seconds the evaluation took (the evaluator's setup is not in them: it is
/// `backend.setup_s`, paid once when the evaluator was opened).
pub fn evaluate_timed(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
) -> Result<(Surface, BackendInfo, f64)> {
    let t0 = Instant::now();
    let (surface, info) = ev.evaluate(part, gripper, axes)?;
    Ok((surface, info, t0.elapsed().as_secs_f64()))
}

/// A surface computed and written: what the CLI reports.
#[derive(Debug)]
pub struct SurfaceRun {
    pub surface: Surface,
    pub backend: BackendInfo,
    pub evaluate_s: f64,
    pub files: Vec<PathBuf>,
}

/// Evaluates and writes a surface folder with the files `outputs` asks for. The folder is
/// opened (locked, checked writable) before the evaluation, so an unusable destination
/// costs nothing.
pub fn surface_job(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    out: &Path,
    outputs: output::Outputs,
) -> Result<SurfaceRun> {
    Need::Surface.check(axes)?;
    let mut set = output::AtomicDir::new(out)?;
    let (surface, backend, evaluate_s) = evaluate_timed(ev, part, gripper, axes)?;
    output::stage_surface(
        &mut set, "", &surface, part, gripper, &backend, evaluate_s, outputs,
    )?;
    let files = set.commit()?;
    Ok(SurfaceRun {
        surface,
        backend,
        evaluate_s,
        files,
    })
}

/// The bundled example parts and grippers (compiled in, so `demo` runs from anywhere).
pub mod bundled {
    pub const PARTS: &[(&str, &str, &str)] = &[
        (
            "triangle",
            include_str!("../assets/parts/triangle.json"),
            include_str!("../assets/grippers/triangle.toml"),
        ),
        (
            "five_edge",
            include_str!("../assets/parts/five_edge.json"),
            include_str!("../assets/grippers/five_edge.toml"),
        ),
        (
            "convex39",
            include_str!("../assets/parts/convex39.json"),
            include_str!("../assets/grippers/convex39.toml"),
        ),
        (
            "concave",
            include_str!("../assets/parts/concave.json"),
            include_str!("../assets/grippers/concave.toml"),
        ),
        (
            "rectangle",
            include_str!("../assets/parts/rectangle.json"),
            include_str!("../assets/grippers/rectangle.toml"),
        ),
    ];
}

/// A bundled part and its gripper by name.
pub fn bundled_part(name: &str, origin: crate::Origin) -> Result<(Part, Gripper)> {
    let (_, pj, gt) = bundled::PARTS
        .iter()
        .find(|p| p.0 == name)
        .ok_or_else(|| Error::Invalid(format!("no bundled part named '{name}'")))?;
    let part = Part::parse(pj, Path::new(&format!("assets/parts/{name}.json")), origin)?;
    let gripper = Gripper::parse_toml(gt, Path::new(&format!("assets/grippers/{name}.toml")))?;
    Ok((part, gripper))
}

/// A surface analysed and written.
#[derive(Debug)]
pub struct AnalyzeRun {
    pub surface: Surface,
    pub backend: Option<BackendInfo>,
    pub evaluate_s: f64,
    pub analyze_s: f64,
    pub report: crate::analysis::Report,
    pub files: Vec<PathBuf>,
}

/// Where the surface of an analysis comes from.
pub enum SurfaceSource<'a> {
    /// Computed here with the run's evaluator (and written with the analysis).
    Evaluate(&'a Evaluator),
    /// Computed before (a surface folder read back, an adjustment's evaluation), with the
    /// folder it was read from, if any: an analysis written to another folder removes the
    /// surface files of an earlier run there, which would not be this report's surface.
    Reuse(Surface, Option<&'a Path>),
}

/// Analyses the surface of `source` and writes the analysis folder `out`: the surface
/// files (when computed here), report.json, surface_cages.png, a pose picture per deepest
/// basin and the figures. The folder is opened first (locked against other runs, checked
/// writable), every file is staged, and all appear together (see [`output::AtomicDir`]).
pub fn analyze_job(
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    source: SurfaceSource,
    opts: &crate::analysis::AnalyzeOptions,
    out: &Path,
) -> Result<AnalyzeRun> {
    analyze_verify_job(part, gripper, axes, source, opts, None, &|_, _| {}, out).map(|(run, _)| run)
}

/// [`analyze_job`], and when `verify` is given the rigid-body check of the report
/// (`analyze --verify N`, `verify`, the batch's `verify` job): its summary goes into
/// report.json, and verify.json, verify.png and the squeeze animation into the same
/// folder. `tick` is called after each squeeze.
#[allow(clippy::too_many_arguments)]
pub fn analyze_verify_job(
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    source: SurfaceSource,
    opts: &crate::analysis::AnalyzeOptions,
    verify: Option<&crate::verify::VerifyOptions>,
    tick: &(dyn Fn(usize, usize) + Sync),
    out: &Path,
) -> Result<(AnalyzeRun, Option<crate::verify::VerifyRun>)> {
    output::figures::check_grid(axes.nx(), axes.ntheta())?;
    match source {
        SurfaceSource::Evaluate(_) => Need::Analysis,
        // The surface is held already (and its files are not written again).
        SurfaceSource::Reuse(..) => Need::AnalysisOfHeldSurface,
    }
    .check(axes)?;
    let mut set = output::AtomicDir::new(out)?;
    let (surface, backend, evaluate_s) = match source {
        SurfaceSource::Reuse(s, from) => {
            // Analysed in place, the folder's surface is this report's; elsewhere an old
            // surface there is not.
            let canon = |a: &Path| std::fs::canonicalize(a).ok();
            let in_place = from.and_then(canon).is_some_and(|d| Some(d) == canon(out));
            if !in_place {
                set.replaces("", output::names::is_surface_file);
            }
            (s, None, 0.0)
        }
        SurfaceSource::Evaluate(ev) => {
            let (s, b, t) = evaluate_timed(ev, part, gripper, axes)?;
            (s, Some(b), t)
        }
    };
    let t0 = Instant::now();
    let mut report = crate::analysis::analyze(&surface, part, gripper, opts)?;
    let analyze_s = t0.elapsed().as_secs_f64();
    if let Some(v) = verify {
        v.check_memory(&report)?;
    }
    let checked = verify
        .map(|v| -> Result<_> {
            let run = crate::verify::verify(&report, &surface, v, tick)?;
            report.verification = Some(run.report.summary.clone());
            Ok(run)
        })
        .transpose()?;
    if let (Some(run), Some(v)) = (&checked, verify) {
        crate::verify::stage(&mut set, "", &surface, &report, run, v)?;
    }
    output::stage_analysis(
        &mut set,
        "",
        &surface,
        part,
        gripper,
        backend.as_ref().map(|b| (b, evaluate_s)),
        &report,
    )?;
    let files = set.commit()?;
    Ok((
        AnalyzeRun {
            surface,
            backend,
            evaluate_s,
            analyze_s,
            report,
            files,
        },
        checked,
    ))
}

/// `verify --report DIR`: checks the report.json of an analysis folder. The surface comes
/// from the folder when it holds one (surface.json and surface.npy), else it is evaluated
/// again on the report's grid with `ev`. verify.json and the pictures go to `out` (which
/// may be DIR itself); the report is read, not rewritten.
pub fn verify_report_job(
    ev: &Evaluator,
    dir: &Path,
    verify: &crate::verify::VerifyOptions,
    tick: &(dyn Fn(usize, usize) + Sync),
    out: &Path,
) -> Result<(
    crate::analysis::Report,
    crate::verify::VerifyRun,
    Vec<PathBuf>,
)> {
    let report = crate::verify::read_report(dir)?;
    let surface = if dir.join(output::names::SURFACE_JSON).is_file() {
        output::read_surface_dir(dir)?.0
    } else {
        ev.evaluate(&report.part, &report.gripper, &report.grid)?.0
    };
    if surface.axes != report.grid {
        return Err(Error::Invalid(format!(
            "{}: the surface's grid is not the report's",
            dir.display()
        )));
    }
    verify.check_memory(&report)?;
    let mut set = output::AtomicDir::new(out)?;
    let run = crate::verify::verify(&report, &surface, verify, tick)?;
    crate::verify::stage(&mut set, "", &surface, &report, &run, verify)?;
    let files = set.commit()?;
    Ok((report, run, files))
}
