//! The checker of `verify`: where a squeeze came to rest against where the report says it
//! must, with a tolerance per bottom class, and verify.json's schema (version 2).
//!
//! Every squeeze gets one status: `ok` (at rest where the report says), `miss` (anywhere
//! else, escapes and step caps included) or `engine_fault` (the end state contradicts the
//! geometry, [`end_state`](super::end_state): no verdict on the analysis, counted apart).
//!
//! | bottom | position | turn | plate distance |
//! | --- | --- | --- | --- |
//! | `v` | 1e-3 D | 0.1 deg | 1e-3 D |
//! | `round` | 1e-2 D | 1 deg | 1e-3 D |
//! | `flat` | anywhere in the basin's cage box | any | 1e-3 D (and the exact G there too) |
//!
//! A V-bottom pins the part: the engine must put it there. A round bottom holds it with a
//! restoring force that vanishes at the minimum, so a damped engine stops a little short.
//! A flat bottom lets it rest anywhere along the level stretch. A basin whose minimum has
//! copies (the report's squeezes reached some: other minima of its cage at its level,
//! such as a regular polygon's one facet apart) lets it rest at any of them: the turn is
//! not checked there, and the exact G at the rest pose must be the minimum's and the pose
//! in the cage's box, as for a flat bottom.
//!
//! The level is matched when the plate distance at rest, or the exact G of the real
//! gripper at the rest pose, is within the tolerance of the minimum's G. The two differ
//! only where the engine's pegs (1e-4 D wide for point fingers) stand elsewhere than a
//! point finger would at the same pose: on a vertex just past a finger line (a minimum at
//! a cliff's foot), or higher in a notch that narrows to less than a peg's width. The
//! plate distance itself is held to the simulated geometry by the end-state check.
//!
//! A rest at the minimum's level but outside the position or turn tolerance still
//! matches when it is connected to the minimum through poses no higher than its own G
//! plus the persistence tolerance ([`rest_check::connected`]): in a dip of the basin
//! shallower than the tolerance, which the analysis merges into it, or on a floor so
//! nearly level that the engine stops short.

use serde::{Deserialize, Serialize};

use super::engine::{Ending, RigidSqueezeEnd};
use super::rest_check;
use super::sample::StartKind;
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::refine::Bottom;
use crate::analysis::{BasinReport, Report};
use crate::model::{Gripper, Part};

/// verify.json's version (2: `status`, `ended`, `shakes`, `penetration`, `plate_minus_g`
/// per squeeze; `misses`, `engine_faults`, `endings` and the worst end-state residuals in
/// the summary).
pub const SCHEMA_VERSION: u32 = 2;

/// A squeeze's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Ok,
    Miss,
    EngineFault,
}

/// The tolerances of one bottom class, as fractions of the part's diameter D and degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Position (x) in D; None: not checked (flat bottoms).
    pub dx: Option<f64>,
    /// Turn in degrees; None: not checked.
    pub dtheta_deg: Option<f64>,
    /// Plate distance in D.
    pub dg: f64,
}

/// The tolerance for a basin of this bottom class (the table in the module doc).
pub fn tolerance(bottom: Bottom) -> Tolerance {
    match bottom {
        Bottom::V => Tolerance {
            dx: Some(1e-3),
            dtheta_deg: Some(0.1),
            dg: 1e-3,
        },
        Bottom::Round => Tolerance {
            dx: Some(1e-2),
            dtheta_deg: Some(1.0),
            dg: 1e-3,
        },
        Bottom::Flat => Tolerance {
            dx: None,
            dtheta_deg: None,
            dg: 1e-3,
        },
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XTheta {
    pub x: f64,
    pub theta: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XThetaG {
    pub x: f64,
    pub theta: f64,
    pub g: f64,
}

/// One squeeze in verify.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidSqueezeRecord {
    /// The basin (index in report.json's `basins`) the start was drawn for.
    pub basin: usize,
    pub start_kind: StartKind,
    pub start: XTheta,
    /// Where the part came to rest; `g` is the plate distance there.
    pub end: XThetaG,
    /// The report's exact minimum it must reach: the basin's own for a funnel start, the
    /// nearest minimum of the same cage for a cage start.
    pub predicted: XThetaG,
    pub ok: bool,
    pub status: Status,
    /// How the squeeze ended.
    pub ended: Ending,
    pub shakes: usize,
    pub escaped: bool,
    /// The largest penetration of a peg into the part at the end (part units).
    pub penetration: f64,
    /// The plate distance at rest less the exact G of the simulated geometry there.
    pub plate_minus_g: f64,
    pub contacts: usize,
    pub steps: usize,
}

/// The summary of the squeezes (the report schema owns it: report.json stores it too).
pub use crate::analysis::schema::Summary;

/// verify.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerifyReport {
    pub schema_version: u32,
    pub engine: String,
    pub squeezes: Vec<RigidSqueezeRecord>,
    pub summary: Summary,
}

/// theta difference the short way round, in (-pi, pi].
pub fn dtheta(a: f64, b: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let d = (a - b).rem_euclid(tau);
    if d > std::f64::consts::PI {
        d - tau
    } else {
        d
    }
}

/// Whether a rest pose matches a basin's minimum within its class's tolerance.
pub fn matches(
    ex: &ExactEvaluator,
    basin: &BasinReport,
    end: &RigidSqueezeEnd,
    predicted: &XThetaG,
    diameter: f64,
    persistence: f64,
) -> bool {
    let tol = tolerance(basin.bottom);
    if end.escaped || !end.at_rest {
        return false;
    }
    // The report's own squeezes ended at copies of this minimum (the module docs).
    let copies = basin.squeeze.iter().any(|r| r.copy);
    let dx = (end.x - predicted.x).abs();
    let dt = dtheta(end.theta, predicted.theta).abs().to_degrees();
    let u_rest = ex.from_pose(end.x, end.theta);
    let g_at_rest = ex.g(u_rest);
    let dg = (end.g - predicted.g)
        .abs()
        .min((g_at_rest - predicted.g).abs());
    if !(dg <= tol.dg * diameter) {
        return false;
    }
    let x_ok = tol.dx.is_none_or(|t| dx <= t * diameter);
    let theta_ok = copies || tol.dtheta_deg.is_none_or(|t| dt <= t);
    if !(x_ok && theta_ok) {
        // A rest in a dip of this basin shallower than the persistence tolerance (which
        // the analysis merges into it), or short of the minimum by less than the engine
        // resolves, at the minimum's level: connected to the minimum through poses no
        // higher than the rest's G plus the tolerance.
        let ceiling = g_at_rest.max(end.g) + persistence;
        let to = ex.from_pose(predicted.x, predicted.theta);
        let near = tol.dx.unwrap_or(1e-3) * diameter;
        if !rest_check::connected(ex, u_rest, to, ceiling, near) {
            return false;
        }
    }
    if basin.bottom == Bottom::Flat || copies {
        // Anywhere along the flat bottom (or at any copy): G there is the minimum's, and
        // the part is still in this basin's cage.
        let g = ex.g(ex.from_pose(end.x, end.theta));
        let bb = &basin.cage.bbox;
        let span = bb.theta_max - bb.theta_min;
        let t_in = bb.full_turn
            || (end.theta - bb.theta_min).rem_euclid(std::f64::consts::TAU) <= span + 1e-12;
        let x_in = end.x >= bb.x_min && end.x <= bb.x_max;
        if !(g <= predicted.g + tol.dg * diameter && t_in && x_in) {
            return false;
        }
    }
    true
}

fn pose(b: &BasinReport) -> XThetaG {
    XThetaG {
        x: b.min.x,
        theta: b.min.theta,
        g: b.min.g,
    }
}

/// Judges one squeeze from a start drawn for `basin` of `kind`.
pub fn judge(
    report: &Report,
    part: &Part,
    gripper: &Gripper,
    basin: usize,
    kind: StartKind,
    start: XTheta,
    end: &RigidSqueezeEnd,
) -> RigidSqueezeRecord {
    let ex = ExactEvaluator::new(part, gripper);
    let d = part.diameter();
    let rho = ex.rho;
    let own = &report.basins[basin];
    let (predicted, ok) = match kind {
        StartKind::Funnel => {
            let p = pose(own);
            (
                p,
                matches(&ex, own, end, &p, d, report.persistence_tolerance),
            )
        }
        StartKind::Cage => {
            // The minima of the cage, nearest to the rest pose first; ok when the part
            // rests at any of them.
            let mut cands: Vec<&BasinReport> = report
                .basins
                .iter()
                .filter(|b| b.cage.id == own.cage.id)
                .collect();
            let dist =
                |b: &BasinReport| (end.x - b.min.x).hypot(rho * dtheta(end.theta, b.min.theta));
            cands.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
            let hit = cands
                .iter()
                .find(|b| matches(&ex, b, end, &pose(b), d, report.persistence_tolerance));
            match hit {
                Some(b) => (pose(b), true),
                None => (pose(cands.first().copied().unwrap_or(own)), false),
            }
        }
    };
    RigidSqueezeRecord {
        basin,
        start_kind: kind,
        start,
        end: XThetaG {
            x: end.x,
            theta: end.theta,
            g: end.g,
        },
        predicted,
        ok,
        status: if end.ending == Ending::EngineFault {
            Status::EngineFault
        } else if ok {
            Status::Ok
        } else {
            Status::Miss
        },
        ended: end.ending,
        shakes: end.shakes,
        escaped: end.escaped,
        penetration: end.penetration,
        plate_minus_g: end.plate_minus_g,
        contacts: end.contacts,
        steps: end.steps,
    }
}

/// The summary of a list of squeezes.
pub fn summarize(squeezes: &[RigidSqueezeRecord]) -> Summary {
    let held: Vec<&RigidSqueezeRecord> = squeezes
        .iter()
        .filter(|s| !s.escaped && s.status != Status::EngineFault)
        .collect();
    let worst =
        |f: &dyn Fn(&RigidSqueezeRecord) -> f64| held.iter().map(|s| f(s)).fold(0.0, f64::max);
    let count = |st: Status| squeezes.iter().filter(|s| s.status == st).count();
    let mut endings = std::collections::BTreeMap::new();
    for s in squeezes {
        *endings.entry(s.ended.name().to_string()).or_insert(0) += 1;
    }
    let worst_all =
        |f: &dyn Fn(&RigidSqueezeRecord) -> f64| squeezes.iter().map(f).fold(0.0, f64::max);
    Summary {
        squeezes: squeezes.len(),
        ok: count(Status::Ok),
        misses: count(Status::Miss),
        engine_faults: count(Status::EngineFault),
        escaped: squeezes.iter().filter(|s| s.escaped).count(),
        endings,
        worst_penetration: worst_all(&|s| s.penetration),
        worst_plate_minus_g: worst_all(&|s| s.plate_minus_g.abs()),
        worst_dx: worst(&|s| (s.end.x - s.predicted.x).abs()),
        worst_dtheta_deg: worst(&|s| dtheta(s.end.theta, s.predicted.theta).abs().to_degrees()),
        worst_dg: worst(&|s| (s.end.g - s.predicted.g).abs()),
    }
}

impl VerifyReport {
    /// A few lines for people: per basin, how many squeezes of each kind ended where the
    /// report says, then the totals.
    pub fn summary_text(&self, report: &Report) -> String {
        let mut out = String::new();
        for (k, b) in report.basins.iter().enumerate() {
            let of = |kind: StartKind| {
                let all: Vec<&RigidSqueezeRecord> = self
                    .squeezes
                    .iter()
                    .filter(|s| s.basin == k && s.start_kind == kind)
                    .collect();
                (all.iter().filter(|s| s.ok).count(), all.len())
            };
            let (fo, fn_) = of(StartKind::Funnel);
            let (co, cn) = of(StartKind::Cage);
            if fn_ + cn == 0 {
                continue;
            }
            out.push_str(&format!(
                "basin {k} ({}, G {:.4}): funnel {fo}/{fn_} ok, cage {co}/{cn} ok\n",
                b.bottom, b.min.g
            ));
        }
        let s = &self.summary;
        out.push_str(&format!(
            "{} of {} squeezes ok, {} missed ({} escaped), {} engine fault(s); worst dx {:.3e}, \
             dtheta {:.3e} deg, dg {:.3e}\n",
            s.ok,
            s.squeezes,
            s.misses,
            s.escaped,
            s.engine_faults,
            s.worst_dx,
            s.worst_dtheta_deg,
            s.worst_dg
        ));
        let endings: Vec<String> = s.endings.iter().map(|(k, v)| format!("{k} {v}")).collect();
        out.push_str(&format!(
            "ended: {}; worst penetration {:.3e}, worst |plates - G| {:.3e}\n",
            endings.join(", "),
            s.worst_penetration,
            s.worst_plate_minus_g
        ));
        out
    }
}
