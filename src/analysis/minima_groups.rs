//! From grid minima to distinct exact minima. A grid surface samples a piecewise smooth G:
//! a narrow V valley running across the grid, or the cliff where a finger slips off the
//! part, leaves several grid cells lower than their 8 neighbours around one exact minimum
//! (grid copies), and sometimes a cell whose exact G descends out of its own grid cage (a
//! valley narrower than a cell crossing the grid). Every grid minimum is refined first;
//! grid minima that reach one exact minimum are merged into one basin *before* anything is
//! counted or capped. A grid minimum is never dropped for leaving its grid cage: the
//! exact minimum it reaches lies in its true cage (the descent never climbs), so where no
//! other grid minimum reaches that minimum it is a basin of its own, flagged `narrow` (the
//! grid does not resolve it; a finer grid does). Only a grid minimum whose refinement
//! leaves its cage and never settles (G falling on towards the escape) is dropped as an
//! artifact. Each merged or dropped grid minimum is recorded with where it was and why,
//! so nothing disappears silently. A merged basin takes the capture level and cage of the
//! member that escapes lowest (report.rs: each member's capture bounds the minimum's).

use super::exact::ExactEvaluator;
use super::quasi_static::PoseG;
use super::schema::BBox;
use crate::model::GridAxes;

// What the screening records is part of report.json, so its types live in `schema`;
// re-exported here too (`analysis::minima_groups::Screened`, ...).
pub use super::schema::{ScreenReason, Screened, ScreenedMinimum};

/// One grid minimum, refined, as the grouping sees it.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    pub exact: PoseG,
    /// Cage index of its grid basin.
    pub cage: usize,
    /// Whether the exact minimum lies in its cage's box (grown by 1.5 cells).
    pub in_cage: bool,
    /// Whether its refinement ended at a minimum (no ring around the end lower).
    pub converged: bool,
    /// Whether that minimum is strict (`refine::Refined::sharp`): no flat bottom runs
    /// through it.
    pub sharp: bool,
}

/// Whether the exact minimum (x, theta) lies in the box, grown by `margin` cells (theta
/// compared on the circle).
pub fn in_box(min: &PoseG, bb: &BBox, axes: &GridAxes, margin: f64) -> bool {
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
/// one flat bottom). In-cage candidates found the groups first (their grid cages hold
/// their minima); then a candidate whose refinement left its cage joins the group of the
/// minimum it reached, or founds a group of its own where its refinement converged (else
/// it is an artifact: None). Returns each candidate's group and the number of groups;
/// group numbers follow the order of their first member.
///
/// A candidate joins the first group (by number) whose founder is `same` as it. Only the
/// founders filed under one of the keys `keys(c, true, ..)` probes are asked, each group
/// being filed under its founder's `keys(founder, false, ..)`: the caller's keys must be
/// such that `same(r, c)` implies a shared key (buckets of poses, the cage), so a
/// candidate asks a few founders, not all (the jagged 10,000-gon has 4,760 grid minima in
/// some 3,000 groups).
pub fn group<K: std::hash::Hash + Eq>(
    cands: &[Candidate],
    keys: impl Fn(&Candidate, bool, &mut Vec<K>),
    same: impl Fn(&Candidate, &Candidate) -> bool + Sync,
) -> (Vec<Option<usize>>, usize) {
    let mut of: Vec<Option<usize>> = vec![None; cands.len()];
    // Founder (first member) of each group, and the groups filed under each key.
    let mut reps: Vec<usize> = Vec::new();
    let mut filed: std::collections::HashMap<K, Vec<usize>> = std::collections::HashMap::new();
    let mut ks: Vec<K> = Vec::new();
    let mut asked: Vec<usize> = Vec::new();
    let mut find = |c: &Candidate,
                    reps: &[usize],
                    filed: &std::collections::HashMap<K, Vec<usize>>,
                    ks: &mut Vec<K>| {
        ks.clear();
        keys(c, true, ks);
        asked.clear();
        for k in ks.iter() {
            if let Some(gs) = filed.get(k) {
                asked.extend_from_slice(gs);
            }
        }
        asked.sort_unstable();
        asked.dedup();
        // The first match, by group number; many founders to ask (a part whose minima
        // share their cage and level: the flat test evaluates G between each pair) are
        // asked on every thread.
        if asked.len() > 16 {
            use rayon::prelude::*;
            asked
                .par_iter()
                .copied()
                .find_first(|&g| same(&cands[reps[g]], c))
        } else {
            asked.iter().copied().find(|&g| same(&cands[reps[g]], c))
        }
    };
    let found = |k: usize,
                 reps: &mut Vec<usize>,
                 filed: &mut std::collections::HashMap<K, Vec<usize>>,
                 ks: &mut Vec<K>| {
        let g = reps.len();
        reps.push(k);
        ks.clear();
        keys(&cands[k], false, ks);
        for key in ks.drain(..) {
            filed.entry(key).or_default().push(g);
        }
        g
    };
    for (k, c) in cands.iter().enumerate() {
        if !c.in_cage {
            continue;
        }
        of[k] = Some(match find(c, &reps, &filed, &mut ks) {
            Some(g) => g,
            None => found(k, &mut reps, &mut filed, &mut ks),
        });
    }
    for (k, c) in cands.iter().enumerate() {
        if !c.in_cage {
            match find(c, &reps, &filed, &mut ks) {
                Some(g) => of[k] = Some(g),
                None if c.converged => of[k] = Some(found(k, &mut reps, &mut filed, &mut ks)),
                None => {}
            }
        }
    }
    (of, reps.len())
}

/// Whether two poses are within 1e-4 rho in (x, rho theta), theta taken modulo 2 pi.
pub fn within(ex: &ExactEvaluator, m: &PoseG, e: &PoseG) -> bool {
    pose_dist(m, e, ex.rho) <= 1e-4 * ex.rho
}
