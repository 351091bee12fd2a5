//! The distinct exact minima of `analyze`: each group's members and representatives, the
//! groups kept (deepest first, up to the cap) and omitted, and the screening record of the
//! grid minima merged or dropped.

use super::minima::GridMinima;
use crate::analysis::basins::Sweep;
use crate::analysis::minima_groups;
use crate::analysis::schema::{GridCell, OmittedBasin};

/// One distinct exact minimum: its grid basins, the lowest exact minimum, the grid basin
/// whose cage is the group's, the lowest grid cell.
pub(super) struct Group {
    pub members: Vec<usize>,
    pub best: usize,
    pub cage_of: usize,
    pub grid: usize,
}

/// The groups of `group_of` (the group of each grid basin, None: screened out).
pub(super) fn collect_groups(
    group_of: &[Option<usize>],
    n_groups: usize,
    sw: &Sweep,
    grid: &GridMinima,
) -> Vec<Group> {
    let mut groups: Vec<Group> = (0..n_groups)
        .map(|_| Group {
            members: Vec::new(),
            best: usize::MAX,
            cage_of: usize::MAX,
            grid: usize::MAX,
        })
        .collect();
    for (k, g) in group_of.iter().enumerate() {
        let Some(g) = *g else { continue };
        let gr = &mut groups[g];
        gr.members.push(k);
        if gr.best == usize::MAX || grid.minima[k].g < grid.minima[gr.best].g {
            gr.best = k;
        }
        // The cage is that of the member with the lowest capture level (of those whose
        // grid cage holds the exact minimum, on a tie). Every member's exact descent
        // reaches the minimum without climbing, and its own region escapes at its capture
        // level, so each member's capture level bounds the minimum's from above: the
        // lowest is the one to report (a higher one overstates the cage: a grid copy in a
        // two-cell pocket beside the minimum, rimmed at 71.190, while the copy two cells
        // away lies in a region that escapes at 71.151; convex39, 512 x 720).
        let better = match gr.cage_of {
            usize::MAX => true,
            c => {
                let key = |m: usize| (sw.basins[m].capture, !grid.cands[m].in_cage);
                key(k) < key(c)
            }
        };
        if better {
            gr.cage_of = k;
        }
        if gr.grid == usize::MAX || sw.basins[k].min < sw.basins[gr.grid].min {
            gr.grid = k;
        }
    }
    groups
}

/// The groups deeper than the persistence tolerance, deepest first, cut at the cap.
pub(super) struct Ranked {
    /// The groups reported, deepest first.
    pub kept: Vec<usize>,
    /// The groups past the cap, as report.json lists them.
    pub omitted: Vec<OmittedBasin>,
    /// How many groups are no deeper than the tolerance.
    pub shallow: usize,
}

/// A group's depth: its cage's capture level less its exact minimum.
pub(super) fn depth_of(g: &Group, sw: &Sweep, grid: &GridMinima) -> f64 {
    sw.basins[g.cage_of].capture as f64 - grid.minima[g.best].g
}

/// Distinct minima, deepest first; the cap applies to them.
pub(super) fn rank_groups(
    groups: &[Group],
    sw: &Sweep,
    grid: &GridMinima,
    tol: f64,
    max_basins: usize,
) -> Ranked {
    let depth = |g: usize| depth_of(&groups[g], sw, grid);
    let mut order: Vec<usize> = (0..groups.len()).filter(|&g| depth(g) > tol).collect();
    let shallow = groups.len() - order.len();
    order.sort_by(|&a, &b| depth(b).total_cmp(&depth(a)).then(a.cmp(&b)));
    let kept: Vec<usize> = order.iter().take(max_basins).copied().collect();
    let omitted: Vec<OmittedBasin> = order
        .iter()
        .skip(max_basins)
        .map(|&g| OmittedBasin {
            min: grid.minima[groups[g].best],
            depth: depth(g),
        })
        .collect();
    Ranked {
        kept,
        omitted,
        shallow,
    }
}

/// The record of the grid minima that are not a group's own: copies merged into a kept
/// or omitted group, and those dropped as sampling artifacts.
pub(super) fn screening_record(
    group_of: &[Option<usize>],
    groups: &[Group],
    kept: &[usize],
    sw: &Sweep,
    grid: &GridMinima,
) -> minima_groups::Screened {
    // Report position of each kept group.
    let mut pos_of_group = vec![None; groups.len()];
    for (pos, &g) in kept.iter().enumerate() {
        pos_of_group[g] = Some(pos);
    }
    let mut screened = minima_groups::Screened::default();
    for (k, g) in group_of.iter().enumerate() {
        screened.left_cage += !grid.cands[k].in_cage as usize;
        let grid_min = GridCell {
            i: sw.basins[k].i,
            j: sw.basins[k].j,
            g: sw.basins[k].min as f64,
        };
        let Some(g) = *g else {
            screened.dropped += 1;
            screened.minima.push(minima_groups::ScreenedMinimum {
                grid_min,
                exact: grid.minima[k],
                reason: minima_groups::ScreenReason::LeftCage,
                left_cage: true,
                same_as: None,
            });
            continue;
        };
        if groups[g].cage_of == k {
            continue;
        }
        screened.duplicates += 1;
        screened.minima.push(minima_groups::ScreenedMinimum {
            grid_min,
            exact: grid.minima[k],
            reason: minima_groups::ScreenReason::Copy,
            left_cage: !grid.cands[k].in_cage,
            same_as: pos_of_group[g],
        });
    }
    screened
}
