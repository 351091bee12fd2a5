//! Screening of grid basins after refinement. A grid surface samples a piecewise smooth G:
//! a narrow V valley running across the grid, or the cliff where a finger slips off the
//! part's tip, leaves grid cells that are lower than their 8 neighbours although the exact
//! G descends from them. Their refinement then runs out of the grid basin's cage (to the
//! true minimum), or several grid basins refine to one exact minimum. Both are artifacts of
//! sampling, not poses that hold the part, so they are dropped (and counted).

use super::report::BasinReport;
use crate::model::GridAxes;

/// What the screening removed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Screened {
    /// Grid basins whose exact minimum lies outside their own cage.
    pub left_cage: usize,
    /// Grid basins whose exact minimum another (deeper or equal) basin already reports.
    pub duplicates: usize,
}

/// Whether the exact minimum (x, theta) lies in the basin's cage box, grown by `margin`
/// cells (theta compared on the circle).
fn in_own_cage(b: &BasinReport, axes: &GridAxes, margin: f64) -> bool {
    let bb = &b.cage.bbox;
    let (mx, mt) = (margin * axes.dx(), margin * axes.dtheta());
    if b.min.x < bb.x_min - mx || b.min.x > bb.x_max + mx {
        return false;
    }
    if bb.full_turn {
        return true;
    }
    let tau = std::f64::consts::TAU;
    // Offset of theta past the box's start, on [0, 2 pi).
    let t = (b.min.theta - (bb.theta_min - mt)).rem_euclid(tau);
    t <= (bb.theta_max - bb.theta_min) + 2.0 * mt
}

/// Which basins hold the part: drops those whose refinement left their cage, and merges
/// basins refined to the same exact minimum (within `same` in (x, rho theta)) keeping the
/// one with the highest capture level. Returns the indices kept, in order.
pub fn screen(
    basins: &[BasinReport],
    axes: &GridAxes,
    rho: f64,
    same: f64,
) -> (Vec<usize>, Screened) {
    let mut s = Screened::default();
    let mut kept: Vec<usize> = Vec::with_capacity(basins.len());
    let tau = std::f64::consts::TAU;
    let dist = |a: &BasinReport, b: &BasinReport| {
        let dt = (a.min.theta - b.min.theta).rem_euclid(tau);
        let dt = dt.min(tau - dt);
        (a.min.x - b.min.x).hypot(rho * dt)
    };
    for (k, b) in basins.iter().enumerate() {
        if !in_own_cage(b, axes, 1.5) {
            s.left_cage += 1;
            continue;
        }
        match kept.iter().position(|&q| dist(&basins[q], b) <= same) {
            Some(p) => {
                s.duplicates += 1;
                if b.capture_level > basins[kept[p]].capture_level {
                    kept[p] = k;
                }
            }
            None => kept.push(k),
        }
    }
    (kept, s)
}
