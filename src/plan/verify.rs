//! A plan checked in the rigid-body engine (`formcage verify --plan DIR`, `plan --verify
//! N`): the part is squeezed from the planned start, and from `around` poses near it
//! within the margin, and each end is judged as `formcage verify` judges a funnel start
//! ([`check::judge`]: at rest at the grasp basin's minimum within its bottom class's
//! tolerance, a V's for a planned grasp).
//!
//! The squeezes go to verify.json ([`VerifyReport`], the schema of `formcage verify`:
//! the first record is the planned start, the others the poses around it, all of kind
//! `funnel` for the grasp basin) and their summary to plan.json's `verify` field
//! ([`PlanCheck`]).
//!
//! [`read_dir`] reads a plan folder and refuses one whose files disagree, naming the
//! field: a grasp that is not its report.json basin's minimum (`grasp`), a part.json
//! that does not lie on report.json's part at `part.pose` (`part.pose`), a `start` that is
//! not where `gripper` puts the part.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::types::{Plan, PLAN_SCHEMA_VERSION};
use super::{Scale, PART_JSON, PLAN_JSON};
use crate::analysis::Report;
use crate::error::{Error, Result};
use crate::model::{Gripper, Origin, Part};
use crate::verify::check::{self, XTheta};
use crate::verify::sample::{Rng, StartKind};
use crate::verify::{EngineOptions, RigidSqueezer, VerifyReport};

/// The options of a plan's verification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanVerifyOptions {
    /// Squeezes from poses around the start, besides the start's own.
    pub around: usize,
    /// The seed of those poses (one seed gives one verify.json).
    pub seed: u64,
    pub engine: EngineOptions,
}

impl Default for PlanVerifyOptions {
    fn default() -> Self {
        PlanVerifyOptions {
            around: 0,
            seed: 1,
            engine: EngineOptions::default(),
        }
    }
}

/// plan.json's `verify` field: the summary of the squeezes in verify.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanCheck {
    /// Whether the squeeze from the planned start ended at the grasp.
    pub start_ok: bool,
    /// Poses drawn around the start (within the margin) and their seed.
    pub around: usize,
    pub seed: u64,
    /// Every squeeze, the start's included (1 + around).
    pub squeezes: usize,
    pub ok: usize,
    pub misses: usize,
    pub engine_faults: usize,
    /// The largest distance of an end from the grasp over the squeezes that did not
    /// escape: x (mm), theta (degrees), plate distance (mm).
    pub worst_dx: f64,
    pub worst_dtheta_deg: f64,
    pub worst_dg: f64,
}

impl PlanCheck {
    /// Whether every squeeze ended at the grasp.
    pub fn all_ok(&self) -> bool {
        self.ok == self.squeezes
    }

    /// One line for people.
    pub fn text(&self) -> String {
        format!(
            "verify: the squeeze from the start {} the grasp; {} of {} squeezes ok ({} around \
             the start, seed {}), {} missed, {} engine fault(s); worst dx {:.3e} mm, dtheta \
             {:.3e} deg",
            if self.start_ok {
                "ended at"
            } else {
                "did NOT end at"
            },
            self.ok,
            self.squeezes,
            self.around,
            self.seed,
            self.misses,
            self.engine_faults,
            self.worst_dx,
            self.worst_dtheta_deg
        )
    }
}

/// The poses around `start` (x, theta) within `margin` (x part units, theta radians):
/// alternately along x at the start's theta and along theta at its x, uniform over
/// [-margin, margin], as the margin's definition reads (docs/model.md section 6).
/// Deterministic for one seed.
pub fn poses_around(start: [f64; 2], margin: [f64; 2], n: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|k| {
            let a = 2.0 * rng.unit() - 1.0;
            if k % 2 == 0 {
                [start[0] + a * margin[0], start[1]]
            } else {
                [start[0], start[1] + a * margin[1]]
            }
        })
        .collect()
}

/// Squeezes `report`'s part from `start` and from `opts.around` poses around it within
/// `margin`, in parallel, and judges each end against basin `basin`'s minimum.
pub fn squeeze(
    report: &Report,
    basin: usize,
    start: [f64; 2],
    margin: [f64; 2],
    opts: &PlanVerifyOptions,
) -> VerifyReport {
    let (part, gripper): (&Part, &Gripper) = (&report.part, &report.gripper);
    let mut starts = vec![start];
    starts.extend(poses_around(start, margin, opts.around, opts.seed));
    let rigid = RigidSqueezer::new(part, gripper, report.persistence_tolerance, &opts.engine);
    let ends: Vec<_> = starts
        .par_iter()
        .map(|s| rigid.squeeze(s[0], s[1], 0))
        .collect();
    let squeezes: Vec<_> = starts
        .iter()
        .zip(&ends)
        .map(|(s, e)| {
            let at = XTheta {
                x: s[0],
                theta: s[1],
            };
            check::judge(report, part, gripper, basin, StartKind::Funnel, at, e)
        })
        .collect();
    VerifyReport {
        schema_version: check::SCHEMA_VERSION,
        engine: crate::verify::engine::ENGINE.to_string(),
        summary: check::summarize(&squeezes),
        squeezes,
    }
}

/// The summary of [`squeeze`]'s verify.json for plan.json.
pub fn summarize(v: &VerifyReport, opts: &PlanVerifyOptions) -> PlanCheck {
    let s = &v.summary;
    PlanCheck {
        start_ok: v.squeezes.first().is_some_and(|r| r.ok),
        around: opts.around,
        seed: opts.seed,
        squeezes: s.squeezes,
        ok: s.ok,
        misses: s.misses,
        engine_faults: s.engine_faults,
        worst_dx: s.worst_dx,
        worst_dtheta_deg: s.worst_dtheta_deg,
        worst_dg: s.worst_dg,
    }
}

/// A plan folder as `plan` writes it, read and cross-checked.
#[derive(Debug, Clone)]
pub struct PlanDir {
    pub plan: Plan,
    pub report: Report,
    /// part.json: the contour in table mm.
    pub contour: Part,
    /// The basin of the grasp, and plan.json's start and margin (x part units, theta
    /// radians); the start is where the gripper placement puts the part (checked).
    pub basin: usize,
    pub start: [f64; 2],
    pub margin: [f64; 2],
}

fn field_err(path: &Path, message: String) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        message,
    }
}

/// Reads plan.json (schema version 1).
pub fn read_plan(path: &Path) -> Result<Plan> {
    let bytes = crate::input::read_bytes(path, crate::input::MAX_TEXT_BYTES)?;
    let plan: Plan = serde_json::from_slice(&bytes)
        .map_err(|e| field_err(path, format!("not a formcage plan: {e}")))?;
    if plan.schema_version != PLAN_SCHEMA_VERSION {
        return Err(field_err(
            path,
            format!(
                "has schema_version {}; this formcage reads {PLAN_SCHEMA_VERSION}",
                plan.schema_version
            ),
        ));
    }
    Ok(plan)
}

/// Reads DIR/plan.json, DIR/report.json and DIR/part.json and checks that they are one
/// plan's (the module doc); errors name the field of plan.json that disagrees.
pub fn read_dir(dir: &Path) -> Result<PlanDir> {
    let path: PathBuf = dir.join(PLAN_JSON);
    let plan = read_plan(&path)?;
    let (Some(grasp), Some(start), Some(margin), Some(gp)) =
        (plan.grasp, plan.start, plan.margin, plan.gripper)
    else {
        return Err(field_err(
            &path,
            "has no grasp (the plan found no V-bottom in form closure): nothing to verify".into(),
        ));
    };
    let report = crate::verify::read_report(dir)?;
    let contour = Part::load(&dir.join(PART_JSON), Origin::File)?;
    let d = report.part.diameter();
    let b = report.basins.get(grasp.basin).ok_or_else(|| {
        field_err(
            &path,
            format!(
                "grasp.basin {} is not a basin of report.json (it has {})",
                grasp.basin,
                report.basins.len()
            ),
        )
    })?;
    let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol;
    let tol = 1e-9 * d.max(1e-300);
    if !(close(grasp.x, b.min.x, tol)
        && check::dtheta(grasp.theta, b.min.theta).abs() <= 1e-9
        && close(grasp.g, b.min.g, tol))
    {
        return Err(field_err(
            &path,
            format!(
                "grasp (x {}, theta {}, g {}) is not the minimum of report.json's basin {} \
                 (x {}, theta {}, g {})",
                grasp.x, grasp.theta, grasp.g, grasp.basin, b.min.x, b.min.theta, b.min.g
            ),
        ));
    }
    let pose = [
        plan.part.pose.x_mm,
        plan.part.pose.y_mm,
        plan.part.pose.angle_deg.to_radians(),
    ];
    check_contour(&path, &plan, &report.part, &contour, pose)?;
    // Where the gripper placement puts the part: start.theta = alpha - phi, start.x =
    // (o - P) . e_x(phi).
    let phi = gp.angle_deg.to_radians();
    let (s, c) = phi.sin_cos();
    let x = (pose[0] - gp.x_mm) * c + (pose[1] - gp.y_mm) * s;
    let theta = pose[2] - phi;
    if !(close(x, start.x, 1e-6 * d) && check::dtheta(theta, start.theta).abs() <= 1e-6) {
        return Err(field_err(
            &path,
            format!(
                "start (x {}, theta {}) is not where gripper (x_mm, y_mm, angle_deg) puts \
                 the part at part.pose (x {x}, theta {theta})",
                start.x, start.theta
            ),
        ));
    }
    Ok(PlanDir {
        basin: grasp.basin,
        start: [start.x, start.theta],
        margin: [margin.x_mm, margin.theta_deg.to_radians()],
        plan,
        report,
        contour,
    })
}

/// Refuses a part.json that does not lie on `part` placed at `pose`: within 1e-6 of the
/// diameter for a part that is the contour, within the fit's worst distance (and a
/// pixel's 1e-3) for a registered CAD outline.
fn check_contour(
    path: &Path,
    plan: &Plan,
    part: &Part,
    contour: &Part,
    pose: [f64; 3],
) -> Result<()> {
    let (s, c) = pose[2].sin_cos();
    let placed: Vec<[f64; 2]> = part
        .vertices()
        .iter()
        .map(|p| [c * p[0] - s * p[1] + pose[0], s * p[0] + c * p[1] + pose[1]])
        .collect();
    let scale = match (plan.image.px_mm, plan.image.homography) {
        (Some(s), _) => Scale::px_mm(s)?,
        (None, Some(h)) => Scale::homography(h)?,
        (None, None) => {
            return Err(field_err(
                path,
                "image has neither px_mm nor homography".into(),
            ))
        }
    };
    let n = placed.len();
    let mut worst = 0.0f64;
    let mut allowed = 1e-6 * part.diameter();
    for &q in contour.vertices() {
        let d = (0..n)
            .map(|k| crate::geometry::seg_dist(q, placed[k], placed[(k + 1) % n]))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
        if let Some(fit) = plan.part.fit {
            let mm = scale.mm_per_px(scale.to_px(q));
            allowed = allowed.max((fit.max_px * (1.0 + 1e-6) + 1e-3) * mm);
        }
    }
    if worst > allowed {
        return Err(field_err(
            path,
            format!(
                "part.pose ({}, {}, {} deg) does not put report.json's part on part.json's \
                 contour (worst distance {worst:.3e} mm, at most {allowed:.3e})",
                plan.part.pose.x_mm, plan.part.pose.y_mm, plan.part.pose.angle_deg
            ),
        ));
    }
    Ok(())
}

/// Verifies the plan folder `dir`: the squeeze from the planned start and, when plan.json
/// holds a `verify` field, from as many poses around it with its seed (`around`
/// overrides the count). Writes nothing.
pub fn verify_dir(
    dir: &Path,
    around: Option<usize>,
    engine: &EngineOptions,
) -> Result<(PlanDir, VerifyReport, PlanCheck)> {
    let pd = read_dir(dir)?;
    let opts = PlanVerifyOptions {
        around: around.unwrap_or(pd.plan.verify.as_ref().map_or(0, |v| v.around)),
        seed: pd.plan.verify.as_ref().map_or(1, |v| v.seed),
        engine: *engine,
    };
    let v = squeeze(&pd.report, pd.basin, pd.start, pd.margin, &opts);
    let summary = summarize(&v, &opts);
    Ok((pd, v, summary))
}
