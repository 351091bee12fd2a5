//! The starts of `verify`: for each reported basin, poses inside its funnel (the component
//! of G below the funnel level around its grid minimum: a squeeze from there must end at
//! this basin's minimum) and inside its cage outside the funnel (it must end at some
//! minimum of that cage). Regions are read on the report's grid; every start is a grid
//! cell of the region jittered within the cell, kept only where the exact G is below the
//! region's level, so no start lies on a rim the grid blurs. Deterministic for one seed.

use std::collections::HashSet;

use serde::{Deserialize, Serialize};

use crate::analysis::basins::component;
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::Report;
use crate::eval::Surface;
use crate::model::{Gripper, Part};

/// Where a start was drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartKind {
    Funnel,
    Cage,
}

/// One start pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Index of the basin in the report.
    pub basin: usize,
    pub kind: StartKind,
    pub x: f64,
    pub theta: f64,
    /// The exact G there.
    pub g: f64,
}

pub use crate::rng::Rng;

/// The cells of `cells` whose 8 neighbours all belong to it as well: a start jittered
/// within such a cell lies inside the region, not on its rim (a region narrower than three
/// cells has none, and gets no starts).
fn interior(surface: &Surface, cells: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let (nx, nt) = (surface.axes.nx(), surface.axes.ntheta());
    let set: HashSet<(usize, usize)> = cells.iter().copied().collect();
    cells
        .iter()
        .copied()
        .filter(|&(i, j)| {
            i > 0
                && i + 1 < nx
                && [nt - 1, 0, 1]
                    .iter()
                    .all(|&dj| (i - 1..=i + 1).all(|ii| set.contains(&(ii, (j + dj) % nt))))
        })
        .collect()
}

/// Keeps the cells inside a cage's bounding box (the report's own cage: where the grid's
/// capture level and its cage disagree, the box is the cage's).
fn in_bbox(
    surface: &Surface,
    cells: Vec<(usize, usize)>,
    bb: &crate::analysis::report::BBox,
) -> Vec<(usize, usize)> {
    let ax = &surface.axes;
    let tau = std::f64::consts::TAU;
    let eps = 1e-9 * ax.dtheta();
    cells
        .into_iter()
        .filter(|&(i, j)| {
            let x = ax.x(i);
            let t = ax.theta(j);
            x >= bb.x_min - eps
                && x <= bb.x_max + eps
                && (bb.full_turn
                    || (t - bb.theta_min).rem_euclid(tau) <= bb.theta_max - bb.theta_min + eps)
        })
        .collect()
}

/// Draws up to `n` starts from `cells` (jittered within the cell, exact G below `level`).
#[allow(clippy::too_many_arguments)]
fn draw(
    rng: &mut Rng,
    ex: &ExactEvaluator,
    surface: &Surface,
    cells: &[(usize, usize)],
    level: f64,
    n: usize,
    basin: usize,
    kind: StartKind,
) -> Vec<Start> {
    let ax = &surface.axes;
    // Bounded: `n` is the user's count (checked against memory by the callers).
    let mut out = Vec::with_capacity(n.min(1 << 12));
    if cells.is_empty() {
        return out;
    }
    let member: HashSet<(usize, usize)> = cells.iter().copied().collect();
    let nt = ax.ntheta();
    // A region whose every cell sits at its rim in exact terms gives nothing: bounded.
    let mut tries = 0;
    while out.len() < n && tries < n.saturating_mul(50) {
        tries += 1;
        let (i, j) = cells[rng.below(cells.len())];
        let x = ax.x(i) + (rng.unit() - 0.5) * ax.dx();
        let theta = ax.theta(j) + (rng.unit() - 0.5) * ax.dtheta();
        let x = x.clamp(ax.x_min(), ax.x_max());
        // The jitter must not carry the start into a neighbouring cell of another region
        // (across a wall thinner than a cell).
        let ci = (((x - ax.x_min()) / ax.dx()).round() as usize).min(ax.nx() - 1);
        let cj = (((theta - ax.theta_0()) / ax.dtheta()).round() as i64).rem_euclid(nt as i64);
        if !member.contains(&(ci, cj as usize)) {
            continue;
        }
        let g = ex.g(ex.from_pose(x, theta));
        if g.is_finite() && g < level {
            out.push(Start {
                basin,
                kind,
                x,
                theta,
                g,
            });
        }
    }
    out
}

/// The starts for the first `basins` basins of `report` (all when None), `n` per basin:
/// half (rounded up) in the funnel, the rest in the cage outside it; when one of the two
/// regions is empty the other gets them all.
pub fn starts(
    report: &Report,
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    n: usize,
    basins: Option<usize>,
    seed: u64,
) -> Vec<Start> {
    let ex = ExactEvaluator::new(part, gripper);
    let k = basins
        .unwrap_or(report.basins.len())
        .min(report.basins.len());
    let mut out = vec![];
    for (bi, b) in report.basins.iter().enumerate().take(k) {
        // One stream per basin: the starts of basin 3 do not change with --basins.
        let mut rng = Rng::new(seed ^ (bi as u64 + 1).wrapping_mul(0xA24B_AED4_963E_E407));
        let seed_cell = (b.grid_min.i, b.grid_min.j);
        let bb = &b.cage.bbox;
        let funnel = in_bbox(surface, component(surface, seed_cell, b.funnel_level), bb);
        let cage = in_bbox(surface, component(surface, seed_cell, b.capture_level), bb);
        let in_funnel: HashSet<(usize, usize)> = funnel.iter().copied().collect();
        // Inside the cage (not on its rim) and outside the funnel: any minimum of the
        // cage is a right end, so the funnel's rim is no concern here.
        let outside: Vec<(usize, usize)> = interior(surface, &cage)
            .into_iter()
            .filter(|c| !in_funnel.contains(c))
            .collect();
        let funnel = interior(surface, &funnel);
        let (nf, nc) = match (funnel.is_empty(), outside.is_empty()) {
            (false, false) => (n.div_ceil(2), n / 2),
            (false, true) => (n, 0),
            (true, false) => (0, n),
            (true, true) => (0, 0),
        };
        out.extend(draw(
            &mut rng,
            &ex,
            surface,
            &funnel,
            b.funnel_level,
            nf,
            bi,
            StartKind::Funnel,
        ));
        out.extend(draw(
            &mut rng,
            &ex,
            surface,
            &outside,
            b.capture_level,
            nc,
            bi,
            StartKind::Cage,
        ));
    }
    out
}
