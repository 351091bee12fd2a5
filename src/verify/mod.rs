//! `formcage verify`: squeezes the part in a rigid-body engine (rapier2d) from sampled
//! starts in every basin's funnel and cage, and checks where it comes to rest against the
//! report's predictions.
//!
//! - [`engine`]: the world (part, plates, pegs) and the squeeze loop;
//! - [`rigid_squeeze`]: the squeezes of one part in one gripper, each end checked;
//! - [`end_state`]: the exact check of every end (penetration, plates against G), which
//!   tells an engine fault from a verdict;
//! - [`rest_check`]: when a stop is a rest (no descent on the exact G beyond the
//!   persistence tolerance);
//! - [`sample`]: the starts, deterministic for one seed;
//! - [`check`]: the tolerances per bottom class, the verdicts and verify.json's schema;
//! - [`pictures`]: verify.png and the animated squeezes.

pub mod check;
pub mod end_state;
pub mod engine;
pub mod pictures;
pub mod report_check;
pub mod rest_check;
pub mod rigid_squeeze;
pub mod sample;

use rayon::prelude::*;

pub use check::{RigidSqueezeRecord, Summary, VerifyReport};
pub use engine::{Ending, EngineOptions, RigidSqueezeEnd};
pub use rigid_squeeze::RigidSqueezer;
pub use sample::{Start, StartKind};

use crate::analysis::Report;
use crate::eval::Surface;
use crate::model::{Gripper, Part};

/// Options of [`verify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyOptions {
    /// Starts per basin (half in the funnel, half in the cage outside it).
    pub starts: usize,
    pub seed: u64,
    /// Only the first (deepest) K basins; None: all.
    pub basins: Option<usize>,
    pub engine: EngineOptions,
}

/// Memory one squeeze takes while a run holds every start, end and record (and its share
/// of verify.json), rounded up.
pub const BYTES_PER_SQUEEZE: u64 = 2048;

impl VerifyOptions {
    /// Refuses a run whose starts (`starts` for each of the report's basins verified) do
    /// not fit in the memory available now, before anything is drawn: a count from the
    /// user is bounded by memory, not by an allocation that fails.
    pub fn check_memory(&self, report: &Report) -> crate::Result<()> {
        let basins = self
            .basins
            .unwrap_or(report.basins.len())
            .min(report.basins.len()) as u64;
        let needed = (self.starts as u64)
            .checked_mul(basins)
            .and_then(|n| n.checked_mul(BYTES_PER_SQUEEZE))
            .unwrap_or(u64::MAX);
        let usable = crate::model::grid::available_memory() / 4 * 3;
        if needed > usable {
            return Err(crate::Error::Invalid(format!(
                "{} starts for each of {basins} basins need {} MiB, {} MiB are available",
                self.starts,
                needed.div_ceil(1 << 20),
                usable >> 20
            )));
        }
        Ok(())
    }
}

impl Default for VerifyOptions {
    fn default() -> Self {
        VerifyOptions {
            starts: 10,
            seed: 1,
            basins: None,
            engine: EngineOptions::default(),
        }
    }
}

/// A verification: verify.json and, per squeeze, its start and where the engine left it.
#[derive(Debug, Clone)]
pub struct VerifyRun {
    pub report: VerifyReport,
    pub starts: Vec<Start>,
    pub ends: Vec<RigidSqueezeEnd>,
    /// Wall-clock seconds of the squeezes (all threads together).
    pub squeeze_s: f64,
}

/// Squeezes from every start (in parallel) and judges each end. `tick(done, total)` is
/// called once per finished squeeze (the binary's progress bar). The records come in the order of the
/// starts whatever the thread count, so one seed gives one verify.json. The one error is
/// `Error::Interrupted`, a stop asked for through [`crate::cancel`] (seen per squeeze).
pub fn verify(
    report: &Report,
    surface: &Surface,
    opts: &VerifyOptions,
    tick: &(dyn Fn(usize, usize) + Sync),
) -> crate::Result<VerifyRun> {
    let (part, gripper) = (&report.part, &report.gripper);
    let starts = sample::starts(
        report,
        surface,
        part,
        gripper,
        opts.starts,
        opts.basins,
        opts.seed,
    );
    let t0 = std::time::Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = starts.len();
    let rigid = RigidSqueezer::new(part, gripper, report.persistence_tolerance, &opts.engine);
    let stop = crate::cancel::current();
    let ends: Vec<RigidSqueezeEnd> = starts
        .par_iter()
        .map(|s| {
            stop.check()?;
            let end = rigid.squeeze(s.x, s.theta, 0);
            tick(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            );
            Ok(end)
        })
        .collect::<crate::Result<_>>()?;
    // (The starts' sampling stops early too, and there may be no squeeze left to see it.)
    stop.check()?;
    let squeeze_s = t0.elapsed().as_secs_f64();
    let squeezes = judge_all(report, part, gripper, &starts, &ends);
    Ok(VerifyRun {
        report: VerifyReport {
            schema_version: check::SCHEMA_VERSION,
            engine: engine::ENGINE.to_string(),
            summary: check::summarize(&squeezes),
            squeezes,
        },
        starts,
        ends,
        squeeze_s,
    })
}

/// Judges every end against `report` (the checker alone: a report with a wrong minimum
/// fed here turns the squeezes that reach the true one into misses).
pub fn judge_all(
    report: &Report,
    part: &Part,
    gripper: &Gripper,
    starts: &[Start],
    ends: &[RigidSqueezeEnd],
) -> Vec<RigidSqueezeRecord> {
    starts
        .iter()
        .zip(ends)
        .map(|(s, e)| {
            check::judge(
                report,
                part,
                gripper,
                s.basin,
                s.kind,
                check::XTheta {
                    x: s.x,
                    theta: s.theta,
                },
                e,
            )
        })
        .collect()
}

/// Panels (basins) in the animation and their size in pixels.
const ANIMATION_PANELS: usize = 4;
const ANIMATION_PANEL_PX: u32 = 240;

/// Stages verify.json, verify.png and the animation of one squeeze per basin under
/// `prefix` in `set`.
pub fn stage(
    set: &mut crate::output::AtomicDir,
    prefix: &str,
    surface: &Surface,
    report: &Report,
    run: &VerifyRun,
    opts: &VerifyOptions,
) -> crate::Result<Vec<std::path::PathBuf>> {
    use crate::output::{names, png};
    let name = |n: &str| format!("{prefix}{n}");
    let mut files = vec![];
    let img = pictures::verify_png(surface, report, run);
    files.push(set.stage(&name(names::VERIFY_PNG), |w| png::encode_png(&img, w))?);
    files.push(set.stage(&name(names::VERIFY_ANIMATION_PNG), |w| {
        pictures::squeeze_animation(
            report,
            run,
            &opts.engine,
            ANIMATION_PANELS,
            ANIMATION_PANEL_PX,
            w,
        )
    })?);
    files.push(set.stage(&name(names::VERIFY_JSON), |w| {
        serde_json::to_writer_pretty(&mut *w, &run.report).map_err(std::io::Error::other)?;
        std::io::Write::write_all(w, b"\n")
    })?);
    Ok(files)
}

/// Reads the report.json of an analysis folder.
pub fn read_report(dir: &std::path::Path) -> crate::Result<Report> {
    let path = dir.join(crate::output::names::REPORT_JSON);
    // The parsed report takes a few times its text in memory.
    let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let usable = crate::model::grid::available_memory() / 4 * 3;
    if len.saturating_mul(4) > usable {
        return Err(crate::Error::Format {
            path,
            message: format!(
                "is {} MiB; reading it needs about {} MiB of memory, {} MiB are available",
                len >> 20,
                (len * 4) >> 20,
                usable >> 20
            ),
        });
    }
    let bytes = crate::input::read_bytes(&path, crate::input::MAX_REPORT_BYTES)?;
    let mut report: Report = serde_json::from_slice(&bytes).map_err(|e| crate::Error::Format {
        path: path.clone(),
        message: format!("not a formcage report: {e}"),
    })?;
    report.restore_outlines();
    report_check::check(&report).map_err(|message| crate::Error::Format { path, message })?;
    Ok(report)
}
