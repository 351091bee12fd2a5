//! Batch runs: many parts x grippers x jobs from one manifest, with progress, resume
//! (a job whose `done.json` matches its inputs is skipped), disjoint shards for cluster
//! array jobs, and a summary (CSV, JSON, an HTML gallery of every picture).
//!
//! Layout of the output folder: `<out>/<part>/<gripper>/<job>/` holds the job's files and,
//! written last and atomically, `done.json` (or `failed.json`). A job is complete when its
//! `done.json` exists and records the same input hash.

pub mod manifest;
pub mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::eval::Evaluator;
use crate::model::{GridAxes, Gripper, Part};
use crate::output::write_atomic;
use crate::pipeline::{self, SurfaceSource};

pub use manifest::{JobKind, Manifest};

/// One unit of work.
#[derive(Debug, Clone)]
pub struct Job {
    pub part_name: String,
    pub gripper_name: String,
    pub kind: JobKind,
    /// The loaded part, gripper and grid, or why they could not be loaded (the job then
    /// fails on its own; the others go on).
    pub inputs: std::result::Result<(Part, Gripper, GridAxes), String>,
    pub dir: PathBuf,
    /// FNV-1a of everything the result depends on.
    pub input_hash: String,
    /// The files a surface job writes (the manifest's `outputs`).
    pub outputs: crate::output::Outputs,
}

impl Job {
    pub fn key(&self) -> String {
        format!(
            "{}/{}/{}",
            self.part_name,
            self.gripper_name,
            self.kind.name()
        )
    }
}

/// What a finished job records in done.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JobRecord {
    pub key: String,
    pub part: String,
    pub gripper: String,
    pub job: String,
    pub input_hash: String,
    pub status: String,
    pub seconds: f64,
    /// Key numbers for the summary (e.g. g_min, basins, deepest depth, bottom).
    pub numbers: serde_json::Map<String, serde_json::Value>,
    /// Pictures relative to the job folder.
    pub pictures: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

pub const DONE: &str = crate::output::names::DONE_JSON;
pub const FAILED: &str = crate::output::names::FAILED_JSON;

/// A shard I of N (0 <= I < N): job k belongs to it when k mod N == I.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `I/N`.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || Error::Invalid(format!("shard '{s}' must be I/N with 0 <= I < N"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// What just happened to a job of a run, for the caller's progress display.
#[derive(Debug, Clone, Copy)]
pub struct JobEvent<'a> {
    /// The job's place in this shard's jobs (0-based) and how many there are.
    pub index: usize,
    pub total: usize,
    pub key: &'a str,
    pub status: JobStatus<'a>,
}

#[derive(Debug, Clone, Copy)]
pub enum JobStatus<'a> {
    /// Not complete: it runs now.
    Started,
    /// Complete already (its done.json matches): skipped.
    Skipped,
    Done {
        seconds: f64,
    },
    Failed {
        error: &'a str,
    },
}

/// The outcome of a run.
#[derive(Debug, Default)]
pub struct RunReport {
    pub done: Vec<String>,
    pub skipped: Vec<String>,
    pub failed: Vec<(String, String)>,
}

/// Whether a job's done.json exists and matches its inputs.
pub fn is_complete(job: &Job) -> bool {
    std::fs::read_to_string(job.dir.join(DONE))
        .ok()
        .and_then(|t| serde_json::from_str::<JobRecord>(&t).ok())
        .is_some_and(|r| r.input_hash == job.input_hash && r.status == "done")
}

/// Runs one job into its folder; returns the record to write as done.json.
fn run_job(ev: &Evaluator, job: &Job) -> Result<JobRecord> {
    let t0 = Instant::now();
    let (part, gripper, axes) = job.inputs.as_ref().map_err(|e| Error::Invalid(e.clone()))?;
    let mut numbers = serde_json::Map::new();
    let mut pictures = Vec::new();
    match job.kind {
        JobKind::Surface => {
            surface_job(ev, job, (part, gripper, axes), &mut numbers, &mut pictures)?
        }
        JobKind::Analyze => {
            analyze_job(ev, job, (part, gripper, axes), &mut numbers, &mut pictures)?
        }
        JobKind::Verify => verify_job(ev, job, (part, gripper, axes), &mut numbers, &mut pictures)?,
        JobKind::Adjust => adjust_job(ev, job, (part, gripper, axes), &mut numbers, &mut pictures)?,
    }
    Ok(JobRecord {
        key: job.key(),
        part: job.part_name.clone(),
        gripper: job.gripper_name.clone(),
        job: job.kind.name().into(),
        input_hash: job.input_hash.clone(),
        status: "done".into(),
        seconds: t0.elapsed().as_secs_f64(),
        numbers,
        pictures,
        error: None,
    })
}

/// The numbers a job reports (summary.csv's columns).
type Numbers = serde_json::Map<String, serde_json::Value>;

/// A surface job: its range of G, escape cells, evaluation time and backend.
fn surface_job(
    ev: &Evaluator,
    job: &Job,
    (part, gripper, axes): (&Part, &Gripper, &GridAxes),
    numbers: &mut Numbers,
    pictures: &mut Vec<String>,
) -> Result<()> {
    let run = pipeline::surface_job(ev, part, gripper, axes, &job.dir, job.outputs)?;
    let (range, escapes) = run.surface.range_and_escapes();
    if let Some((lo, hi)) = range {
        numbers.insert("g_min".into(), lo.into());
        numbers.insert("g_max".into(), hi.into());
    }
    numbers.insert("escape_cells".into(), escapes.into());
    numbers.insert("evaluate_s".into(), run.evaluate_s.into());
    numbers.insert(
        "backend".into(),
        serde_json::to_value(run.backend.backend).unwrap_or_default(),
    );
    if job.outputs.png {
        pictures.push(crate::output::names::SURFACE_PNG.to_string());
    }
    Ok(())
}

/// An analysis job: its basin count, the deepest basin and the V-bottoms.
fn analyze_job(
    ev: &Evaluator,
    job: &Job,
    (part, gripper, axes): (&Part, &Gripper, &GridAxes),
    numbers: &mut Numbers,
    pictures: &mut Vec<String>,
) -> Result<()> {
    let opts = crate::analysis::AnalyzeOptions::default();
    let run = pipeline::analyze_job(
        part,
        gripper,
        axes,
        SurfaceSource::Evaluate(ev),
        &opts,
        &job.dir,
    )?;
    let r = &run.report;
    numbers.insert("basins".into(), r.basins.len().into());
    if let Some(b) = r.basins.first() {
        numbers.insert("min_x".into(), b.min.x.into());
        numbers.insert("min_theta_deg".into(), b.min.theta.to_degrees().into());
        numbers.insert("min_g".into(), b.min.g.into());
        numbers.insert("depth".into(), b.depth.into());
        numbers.insert("bottom".into(), b.bottom.name().into());
        numbers.insert("form_closure".into(), b.form_closure.closed.into());
        numbers.insert("cage_area".into(), b.cage.area.into());
    }
    numbers.insert(
        "v_basins".into(),
        r.basins
            .iter()
            .filter(|b| b.bottom == crate::analysis::Bottom::V)
            .count()
            .into(),
    );
    numbers.insert("analyze_s".into(), run.analyze_s.into());
    pictures.push(crate::output::names::CAGES_PNG.to_string());
    if !r.basins.is_empty() {
        pictures.push(crate::output::names::pose_png(1));
    }
    Ok(())
}

/// An analysis with verification: the basin count and the squeezes' summary.
fn verify_job(
    ev: &Evaluator,
    job: &Job,
    (part, gripper, axes): (&Part, &Gripper, &GridAxes),
    numbers: &mut Numbers,
    pictures: &mut Vec<String>,
) -> Result<()> {
    let opts = crate::analysis::AnalyzeOptions::default();
    let vopts = crate::verify::VerifyOptions::default();
    let (run, checked) = pipeline::analyze_verify_job(
        part,
        gripper,
        axes,
        SurfaceSource::Evaluate(ev),
        &opts,
        Some(&vopts),
        &|_, _| {},
        &job.dir,
    )?;
    numbers.insert("basins".into(), run.report.basins.len().into());
    if let Some(c) = checked {
        let s = &c.report.summary;
        numbers.insert("squeezes".into(), s.squeezes.into());
        numbers.insert("ok".into(), s.ok.into());
        numbers.insert("escaped".into(), s.escaped.into());
        numbers.insert("worst_dx".into(), s.worst_dx.into());
        numbers.insert("worst_dtheta_deg".into(), s.worst_dtheta_deg.into());
        numbers.insert("worst_dg".into(), s.worst_dg.into());
    }
    pictures.push(crate::output::names::VERIFY_PNG.to_string());
    Ok(())
}

/// An adjustment (Algorithm 1): its outcome, steps and the fingers found.
fn adjust_job(
    ev: &Evaluator,
    job: &Job,
    (part, gripper, axes): (&Part, &Gripper, &GridAxes),
    numbers: &mut Numbers,
    pictures: &mut Vec<String>,
) -> Result<()> {
    use crate::design::adjust;
    let opts = adjust::AdjustOptions {
        nx: axes.nx(),
        ntheta: axes.ntheta(),
        ..Default::default()
    };
    let (rep, files) = adjust::run(ev, part, gripper, &opts, &job.dir)?;
    numbers.insert("outcome".into(), rep.outcome.clone().into());
    numbers.insert("steps".into(), rep.steps.len().into());
    numbers.insert("v_bottom".into(), rep.result.is_some().into());
    if let Some(g) = &rep.result {
        numbers.insert("fingers".into(), format!("{:?}", g.fingers()).into());
    }
    pictures.push(format!("before/{}", crate::output::names::CAGES_PNG));
    if files.iter().any(|f| f.starts_with(job.dir.join("after"))) {
        pictures.push(format!("after/{}", crate::output::names::CAGES_PNG));
    }
    Ok(())
}

fn write_record(path: &Path, rec: &JobRecord) -> Result<()> {
    write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, rec).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })
}

/// Runs the manifest's jobs of one shard with `ev`, skipping complete ones; a failed job
/// is recorded and the others go on. `on_event` hears of every job as it starts and ends.
/// Writes the summary of every complete job at the end.
pub fn run(
    ev: &Evaluator,
    manifest: &Manifest,
    shard: Shard,
    on_event: &mut dyn FnMut(&JobEvent),
) -> Result<RunReport> {
    let jobs = manifest.jobs()?;
    let mine: Vec<&Job> = jobs
        .iter()
        .enumerate()
        .filter(|(k, _)| shard.owns(*k))
        .map(|(_, j)| j)
        .collect();
    let total = mine.len();
    let mut report = RunReport::default();
    for (index, job) in mine.iter().enumerate() {
        let key = job.key();
        let mut tell = |status| {
            on_event(&JobEvent {
                index,
                total,
                key: &key,
                status,
            })
        };
        if is_complete(job) {
            tell(JobStatus::Skipped);
            report.skipped.push(key);
            continue;
        }
        tell(JobStatus::Started);
        let t0 = Instant::now();
        // Another run at this job now: its failure here, with no record written (the
        // records are the other run's to write).
        let _lock = match lock_job(&job.dir) {
            Ok(lock) => lock,
            Err(e) => {
                let msg = e.to_string();
                tell(JobStatus::Failed { error: &msg });
                report.failed.push((key, msg));
                continue;
            }
        };
        // The job's own folder set removes the temporaries of killed runs (formcage's
        // `.NAME.PID.tmp` names only) once it holds the folder's lock.
        match run_job(ev, job) {
            Ok(rec) => {
                write_record(&job.dir.join(DONE), &rec)?;
                remove_if_there(&job.dir.join(FAILED))?;
                tell(JobStatus::Done {
                    seconds: rec.seconds,
                });
                report.done.push(key);
            }
            Err(e) => {
                let msg = e.to_string();
                let rec = JobRecord {
                    key: key.clone(),
                    part: job.part_name.clone(),
                    gripper: job.gripper_name.clone(),
                    job: job.kind.name().into(),
                    input_hash: job.input_hash.clone(),
                    status: "failed".into(),
                    seconds: t0.elapsed().as_secs_f64(),
                    numbers: Default::default(),
                    pictures: vec![],
                    error: Some(msg.clone()),
                };
                let _ = std::fs::create_dir_all(&job.dir);
                // A done.json of other inputs must not stand beside the failure.
                if write_record(&job.dir.join(FAILED), &rec).is_ok() {
                    remove_if_there(&job.dir.join(DONE))?;
                }
                tell(JobStatus::Failed { error: &msg });
                report.failed.push((key, msg));
            }
        }
    }
    summary::write(manifest, &jobs)?;
    Ok(report)
}

/// The lock file batch holds in a job folder while it runs the job and writes its record.
pub const JOB_LOCK: &str = ".formcage-batch.lock";

/// Creates the job folder if needed and locks its [`JOB_LOCK`] (flock, released when the
/// file is dropped or the process ends; the file stays, [`crate::output::atomic::lock_in`]
/// says why); an error saying it is in use where another run holds it.
fn lock_job(dir: &Path) -> Result<std::fs::File> {
    std::fs::create_dir_all(dir).map_err(|error| Error::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    crate::output::atomic::lock_in(dir, JOB_LOCK)
}

/// Removes `path` if it exists.
fn remove_if_there(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(error) => Err(Error::Io {
            path: path.to_path_buf(),
            error,
        }),
    }
}
