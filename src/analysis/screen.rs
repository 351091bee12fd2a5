//! From grid minima to distinct exact minima. A grid surface samples a piecewise smooth G:
//! a narrow V valley running across the grid, or the cliff where a finger slips off the
//! part, leaves several grid cells lower than their 8 neighbours around one exact minimum
//! (grid copies), and sometimes a cell whose exact G descends out of its own cage (a sharp
//! valley crossing the grid). Every grid minimum is refined first; copies of one exact
//! minimum are merged into one basin *before* anything is counted or capped, and the
//! artifacts are dropped. Each merged or dropped grid minimum is recorded with where it
//! was and why, so nothing disappears silently.

use serde::{Deserialize, Serialize};

use super::report::GridCell;
use super::squeeze::PoseG;
use crate::model::GridAxes;

/// Why a grid minimum is not a basin of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScreenReason {
    /// It refines to the exact minimum of another grid minimum: one basin, sampled twice.
    Copy,
    /// Its exact minimum lies outside its own cage and is no other basin's minimum: G
    /// descends out of the grid component, so the grid minimum holds nothing.
    LeftCage,
}

/// A grid minimum merged into a basin or dropped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScreenedMinimum {
    pub grid_min: GridCell,
    /// Where its refinement ended (exact evaluator).
    pub exact: PoseG,
    pub reason: ScreenReason,
    /// For a copy: the reported basin (index in `basins`) it belongs to; null when that
    /// basin is one of those left out by the cap.
    pub same_as: Option<usize>,
}

/// What the screening merged and removed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Screened {
    /// Grid minima whose exact minimum lies outside their own cage.
    pub left_cage: usize,
    /// Grid minima merged into another grid minimum's basin.
    pub duplicates: usize,
    /// Each of them, with where it was and why.
    #[serde(default)]
    pub minima: Vec<ScreenedMinimum>,
}

/// One grid minimum, refined, as the grouping sees it.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    pub exact: PoseG,
    /// Cage index of its grid basin.
    pub cage: usize,
    /// Whether the exact minimum lies in its cage's box (grown by 1.5 cells).
    pub in_cage: bool,
}

/// Whether the exact minimum (x, theta) lies in the box, grown by `margin` cells (theta
/// compared on the circle).
pub fn in_box(min: &PoseG, bb: &super::report::BBox, axes: &GridAxes, margin: f64) -> bool {
    let (mx, mt) = (margin * axes.dx(), margin * axes.dtheta());
    if min.x < bb.x_min - mx || min.x > bb.x_max + mx {
        return false;
    }
    if bb.full_turn {
        return true;
    }
    let tau = std::f64::consts::TAU;
    // Offset of theta past the box's start, on [0, 2 pi).
    let t = (min.theta - (bb.theta_min - mt)).rem_euclid(tau);
    t <= (bb.theta_max - bb.theta_min) + 2.0 * mt
}

/// Distance of two poses in (x, rho theta), theta on the circle.
pub fn pose_dist(a: &PoseG, b: &PoseG, rho: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let dt = (a.theta - b.theta).rem_euclid(tau);
    (a.x - b.x).hypot(rho * dt.min(tau - dt))
}

/// Groups candidates (in the sweep's order, deepest grid basin first) into distinct exact
/// minima. `same(a, b)` says whether two refined minima are one (within a distance, or on
/// one flat bottom). In-cage candidates found the groups; a candidate whose refinement
/// left its cage joins the group of the minimum it reached, or is dropped. Returns each
/// candidate's group (None: dropped) and the number of groups; group numbers follow the
/// order of their first member.
pub fn group(
    cands: &[Candidate],
    same: impl Fn(&Candidate, &Candidate) -> bool,
) -> (Vec<Option<usize>>, usize) {
    let mut of: Vec<Option<usize>> = vec![None; cands.len()];
    // Representative (first member) of each group.
    let mut reps: Vec<usize> = Vec::new();
    for (k, c) in cands.iter().enumerate() {
        if !c.in_cage {
            continue;
        }
        match reps.iter().position(|&r| same(&cands[r], c)) {
            Some(g) => of[k] = Some(g),
            None => {
                of[k] = Some(reps.len());
                reps.push(k);
            }
        }
    }
    for (k, c) in cands.iter().enumerate() {
        if !c.in_cage {
            of[k] = reps.iter().position(|&r| same(&cands[r], c));
        }
    }
    (of, reps.len())
}
