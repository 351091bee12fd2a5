//! The consistency check of a report.json that `verify --report` reads: a report edited by
//! hand or by another tool (the part swapped, a level or an index changed) would make
//! verify judge squeezes against predictions its analysis never made. Each refusal names
//! the basin and the field.
//!
//! Checked: the schema version is one this build writes or reads; every basin's grid cell
//! lies on the report's grid; its minimum, levels and cage box are finite, with the
//! minimum's G <= funnel level <= capture level and the box not inverted; its cage id is
//! one of the stored outlines' (version 2); and the exact G of the report's part and gripper at the
//! minimum is the minimum's G, which a swapped part, gripper or minimum breaks.

use crate::analysis::exact::ExactEvaluator;
use crate::analysis::{BasinReport, Report};

/// The oldest report.json version `verify` reads.
const OLDEST_SCHEMA: u32 = 1;

/// Why `report` is not one formcage's analysis wrote, or Ok.
pub fn check(report: &Report) -> Result<(), String> {
    let newest = crate::analysis::schema::SCHEMA_VERSION;
    if !(OLDEST_SCHEMA..=newest).contains(&report.schema_version) {
        return Err(format!(
            "schema_version {} is not one this formcage reads ({OLDEST_SCHEMA} to {newest})",
            report.schema_version
        ));
    }
    let tol = report.persistence_tolerance;
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(format!("persistence_tolerance {tol} is not a length"));
    }
    let ex = ExactEvaluator::new(&report.part, &report.gripper);
    let d = report.part.diameter();
    for (k, b) in report.basins.iter().enumerate() {
        check_basin(report, &ex, d, b).map_err(|m| format!("basin {k}: {m}"))?;
    }
    Ok(())
}

fn check_basin(
    report: &Report,
    ex: &ExactEvaluator,
    d: f64,
    b: &BasinReport,
) -> Result<(), String> {
    let (nx, nt) = (report.grid.nx(), report.grid.ntheta());
    if b.grid_min.i >= nx || b.grid_min.j >= nt {
        return Err(format!(
            "grid_min ({}, {}) is off the {nx} x {nt} grid",
            b.grid_min.i, b.grid_min.j
        ));
    }
    let m = &b.min;
    if !(m.x.is_finite() && m.theta.is_finite() && m.g.is_finite()) {
        return Err(format!("min ({}, {}, {}) is not finite", m.x, m.theta, m.g));
    }
    // Levels are grid values (f32), the minimum exact: the grid lies above it, to within
    // the grid's rounding.
    let slack = 1e-6 * (m.g.abs() + d);
    if !(b.funnel_level >= m.g - slack) {
        return Err(format!(
            "funnel_level {} is below the minimum's G {}",
            b.funnel_level, m.g
        ));
    }
    if !(b.capture_level >= b.funnel_level - slack) {
        return Err(format!(
            "funnel_level {} is above capture_level {}",
            b.funnel_level, b.capture_level
        ));
    }
    if !b.capture_level.is_finite() {
        return Err(format!("capture_level {} is not finite", b.capture_level));
    }
    let bb = &b.cage.bbox;
    let finite = [bb.x_min, bb.x_max, bb.theta_min, bb.theta_max]
        .iter()
        .all(|v| v.is_finite());
    if !finite || bb.x_min > bb.x_max || (!bb.full_turn && bb.theta_min > bb.theta_max) {
        return Err(format!(
            "cage bbox x [{}, {}], theta [{}, {}] is inverted or not finite",
            bb.x_min, bb.x_max, bb.theta_min, bb.theta_max
        ));
    }
    if report.schema_version >= 2 && !report.cages.iter().any(|c| c.id == b.cage.id) {
        return Err(format!(
            "cage id {} names no stored outline ({} cages)",
            b.cage.id,
            report.cages.len()
        ));
    }
    // G at the stored pose, or a hair from it (theta went through the file as theta,
    // not as rho theta: the last bit may differ, and a minimum at a cliff's foot is G's
    // value on one side of the jump).
    let u = ex.from_pose(m.x, m.theta);
    let h = 1e-9 * ex.rho;
    let near = [[0.0, 0.0], [h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]]
        .iter()
        .map(|o| ex.g([u[0] + o[0], u[1] + o[1]]))
        .fold(f64::INFINITY, |best, g| {
            if (g - m.g).abs() < (best - m.g).abs() {
                g
            } else {
                best
            }
        });
    if !((near - m.g).abs() <= 1e-6 * d) {
        return Err(format!(
            "min.g {} is not G of the report's part and gripper there ({near}): the part, \
             the gripper or the minimum was changed",
            m.g
        ));
    }
    Ok(())
}
