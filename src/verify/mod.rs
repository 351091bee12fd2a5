//! `formcage verify`: squeezes the part in a rigid-body engine (rapier2d) from sampled
//! starts in every basin's funnel and cage, and checks where it comes to rest against the
//! report's predictions.
//!
//! - [`engine`]: the world (part, plates, pegs) and the squeeze loop;
//! - [`sample`]: the starts, deterministic for one seed;
//! - [`check`]: the tolerances per bottom class, the verdicts and verify.json's schema;
//! - [`pictures`]: verify.png and the animated squeezes.

pub mod check;
pub mod engine;
pub mod pictures;
pub mod sample;

use rayon::prelude::*;

pub use check::{Summary, SqueezeRecord, VerifyReport};
pub use engine::{EngineOptions, SqueezeEnd};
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
    pub ends: Vec<SqueezeEnd>,
}

/// Squeezes from every start (in parallel) and judges each end. `tick` is called once per
/// finished squeeze (the binary's progress bar). The records come in the order of the
/// starts whatever the thread count, so one seed gives one verify.json.
pub fn verify(
    report: &Report,
    surface: &Surface,
    opts: &VerifyOptions,
    tick: &(dyn Fn() + Sync),
) -> VerifyRun {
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
    let ends: Vec<SqueezeEnd> = starts
        .par_iter()
        .map(|s| {
            let end = engine::squeeze(part, gripper, s.x, s.theta, &opts.engine, 0);
            tick();
            end
        })
        .collect();
    let squeezes = judge_all(report, part, gripper, &starts, &ends);
    VerifyRun {
        report: VerifyReport {
            schema_version: check::SCHEMA_VERSION,
            engine: engine::ENGINE.to_string(),
            summary: check::summarize(&squeezes),
            squeezes,
        },
        starts,
        ends,
    }
}

/// Judges every end against `report` (the checker alone: a report with a wrong minimum
/// fed here turns the squeezes that reach the true one into misses).
pub fn judge_all(
    report: &Report,
    part: &Part,
    gripper: &Gripper,
    starts: &[Start],
    ends: &[SqueezeEnd],
) -> Vec<SqueezeRecord> {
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
