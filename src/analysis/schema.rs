//! The report.json schema (version 1): the serialisable types [`super::report::analyze`]
//! fills in, and the screening record it carries. Kept apart from the code that computes
//! them so that `report` and `minima_groups` both read these types without importing each other,
//! and so that a change to the file format is a change to this one file.

use serde::{Deserialize, Serialize};

use super::closure::FormClosure;
use super::quasi_static::{PoseG, SqueezeRun};
use super::refine::Bottom;
use crate::model::{GridAxes, Gripper, Part};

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
    /// Boundary polylines, (x, theta) points, simplified to within half a grid cell
    /// (`basins::simplified`). In memory on every basin; in report.json (version 2) once
    /// per cage, in the report's `cages` (version 1 wrote it on every basin, and is read
    /// either way: [`Report::restore_outlines`]).
    #[serde(default, skip_serializing)]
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
    /// Grid minima merged into this basin (1: the grid saw it once).
    #[serde(default = "one")]
    pub grid_copies: usize,
    /// The basin is narrower than the grid: G is lower (by more than 1e-10 rho) within two
    /// grid spacings of its minimum, or the minimum lies outside the grid cage of every
    /// grid minimum
    /// that reaches it, or outside the reported cage (none of the four grid nodes around
    /// it is a cell of the cage). Its cage and levels are those of the grid basin it was
    /// reached from, and a finer or shifted grid may miss it (or resolve it).
    #[serde(default)]
    pub narrow: bool,
    /// capture_level - min.g.
    pub depth: f64,
    pub capture_level: f64,
    pub funnel_level: f64,
    pub bottom: Bottom,
    pub min_slope: f64,
    pub form_closure: FormClosure,
    /// `bottom == v` and `form_closure.closed` disagree, and not both at the edge of their
    /// tests (a bug: the two are one property in the model).
    pub disagreement: bool,
    /// They disagree, each within a factor 4 of its threshold (`report::marginal`): a
    /// first-order V too shallow to call, not counted as a secure grasp.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub marginal: bool,
    /// This basin reached the escape set only through the border columns (the grid is too
    /// narrow: the capture level is a lower bound).
    pub border_escape: bool,
    pub cage: Cage,
    pub squeeze: Vec<SqueezeRun>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stepped: Option<Stepped>,
    /// The certified finger tolerance (docs/model.md section 4) of a `v` bottom in form
    /// closure (not marginal); null for every other basin.
    #[serde(default)]
    pub finger_tolerance: Option<super::tolerance::FingerTolerance>,
}

fn one() -> usize {
    1
}

/// A distinct basin beyond the cap: its exact minimum and depth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OmittedBasin {
    pub min: PoseG,
    pub depth: f64,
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
    /// Distinct basins found beyond `max_basins` and left out.
    pub omitted_basins: usize,
    /// Where they are (the shallowest are left out).
    #[serde(default)]
    pub omitted: Vec<OmittedBasin>,
    /// Grid minima dropped as sampling artifacts (see `notes`).
    #[serde(default)]
    pub screened: Screened,
    /// Some basin escaped only through the border columns.
    pub border_escape: bool,
    pub notes: Vec<String>,
    pub basins: Vec<BasinReport>,
    /// Each cage's outline once (version 2), in the order of the cages' ids.
    #[serde(default)]
    pub cages: Vec<CageOutline>,
    /// The rigid-body check of these predictions (`analyze --verify N`, `verify`): its
    /// summary; verify.json beside the report has every squeeze. Absent when not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verification: Option<Summary>,
}

/// report.json's version (2: cage outlines stored once per cage in `cages` and
/// simplified to within half a grid cell, instead of on every basin).
pub const SCHEMA_VERSION: u32 = 2;

/// One cage's outline in report.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CageOutline {
    pub id: usize,
    pub outline: Vec<Vec<[f64; 2]>>,
}

/// The outline of every cage the basins name, once each, by id.
pub fn cage_outlines(basins: &[BasinReport]) -> Vec<CageOutline> {
    let mut by_id = std::collections::BTreeMap::new();
    for b in basins {
        by_id
            .entry(b.cage.id)
            .or_insert_with(|| b.cage.outline.clone());
    }
    by_id
        .into_iter()
        .map(|(id, outline)| CageOutline { id, outline })
        .collect()
}

impl Report {
    /// After reading report.json: every basin's `cage.outline` from the report's `cages`
    /// (version 2), or the report's `cages` from the basins' outlines (version 1), so
    /// that both versions read into the same report.
    pub fn restore_outlines(&mut self) {
        if self.cages.is_empty() {
            self.cages = cage_outlines(&self.basins);
            return;
        }
        let by_id: std::collections::HashMap<usize, &CageOutline> =
            self.cages.iter().map(|c| (c.id, c)).collect();
        for b in &mut self.basins {
            if let Some(c) = by_id.get(&b.cage.id) {
                b.cage.outline = c.outline.clone();
            }
        }
    }
}

/// Why a grid minimum is not a basin of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScreenReason {
    /// It refines to the exact minimum of another grid minimum: one basin, sampled twice.
    Copy,
    /// G descends from it out of its grid cage and keeps falling (to the escape, where
    /// the part slips out between the fingers, or along a valley no refinement ends in)
    /// without reaching any basin's minimum: a sampling artifact that holds nothing.
    LeftCage,
}

/// A grid minimum merged into a basin or dropped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScreenedMinimum {
    pub grid_min: GridCell,
    /// Where its refinement ended (exact evaluator).
    pub exact: PoseG,
    pub reason: ScreenReason,
    /// Its refinement left its own grid cage (G descends from the cell into a valley the
    /// grid does not resolve).
    #[serde(default)]
    pub left_cage: bool,
    /// The reported basin (index in `basins`) it belongs to; null when that basin is one
    /// of those left out by the cap.
    pub same_as: Option<usize>,
}

/// What the screening merged and removed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Screened {
    /// Grid minima whose exact minimum lies outside their own grid cage (merged into the
    /// basin of the minimum they reach, or founding a `narrow` basin).
    pub left_cage: usize,
    /// Grid minima merged into another grid minimum's basin.
    pub duplicates: usize,
    /// Grid minima dropped as artifacts (reason `left_cage`).
    #[serde(default)]
    pub dropped: usize,
    /// Each of them, with where it was and why.
    #[serde(default)]
    pub minima: Vec<ScreenedMinimum>,
}

/// The summary of a `verify` run: verify.json's `summary`, and report.json's
/// `verification` when `analyze --verify` ran it (statuses as `verify::check` gives them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub squeezes: usize,
    pub ok: usize,
    pub misses: usize,
    pub engine_faults: usize,
    pub escaped: usize,
    /// Squeezes per ending (`rest`, `shaken`, `step_cap`, `escaped`, `engine_fault`).
    pub endings: std::collections::BTreeMap<String, usize>,
    /// The largest penetration and |plate distance - G| over every end (part units).
    pub worst_penetration: f64,
    pub worst_plate_minus_g: f64,
    /// Largest |dx| (part units), |dtheta| (degrees) and |dg| (part units) over the
    /// squeezes that did not escape (0 when every one escaped or there are none).
    pub worst_dx: f64,
    pub worst_dtheta_deg: f64,
    pub worst_dg: f64,
}
