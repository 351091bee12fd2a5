//! `analyze`: everything of a surface's basins in one serialisable report (report.json,
//! whose types are in [`super::schema`]), computed in named phases: `minima` (grid minima
//! refined and grouped), `groups` (distinct minima ranked, the screening record),
//! `basin_report` (each kept basin), `squeezes` (squeezes, order, finger tolerances) and
//! `notes`.

use serde::{Deserialize, Serialize};

use super::basins;
use super::closure;
use super::exact::ExactEvaluator;
use super::refine::BottomOptions;
use crate::error::{Error, Result};
use crate::eval::Surface;
use crate::model::{Gripper, Part};

mod basin_report;
mod groups;
mod minima;
mod notes;
mod squeezes;

// The report.json types are described in `schema`, and reachable here too
// (`analysis::report::Report`, ...).
pub use super::minima_groups::within;
pub use super::refine::{marginal, MARGINAL_BAND};
pub use super::schema::{BBox, BasinReport, Cage, GridCell, OmittedBasin, Report, Stepped};

/// Options of [`analyze`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeOptions {
    /// Persistence tolerance in units of G; None: `persistence_fraction` of the diameter.
    pub persistence_tolerance: Option<f64>,
    pub persistence_fraction: f64,
    /// Step of the paper's stepped Algorithm 2, when wanted.
    pub dv: Option<f64>,
    pub bottom: BottomOptions,
    /// Contact tolerance as a fraction of rho.
    pub contact_tol: f64,
    /// The least spanning margin of the contact wrenches that counts as form closure.
    #[serde(default = "default_min_margin")]
    pub min_margin: f64,
    /// Squeeze starts sampled per cage.
    pub squeeze_samples: usize,
    /// At most this many distinct basins (the deepest) are reported; the cap applies after
    /// grid copies of one exact minimum are merged.
    pub max_basins: usize,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            persistence_tolerance: None,
            persistence_fraction: 1e-4,
            dv: None,
            bottom: BottomOptions::default(),
            contact_tol: super::closure::CONTACT_TOL,
            min_margin: closure::DEFAULT_MIN_MARGIN,
            squeeze_samples: 8,
            max_basins: 100,
        }
    }
}

fn default_min_margin() -> f64 {
    closure::DEFAULT_MIN_MARGIN
}

/// Reads the basins of `surface` (computed for `part` and `gripper`) into a report, phase
/// by phase: the grid's merge tree, its minima refined and grouped into distinct exact
/// minima, the deepest kept, each kept basin's report, the squeezes, the funnel check, the
/// order and the finger tolerances, the notes.
pub fn analyze(
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    opts: &AnalyzeOptions,
) -> Result<Report> {
    let tol = checked_tolerance(surface, part, opts)?;
    // The grid's merge tree is read with a finer tolerance than the report's: a minimum
    // cut off from a deeper one by a wall thinner than a cell shows a small grid
    // persistence at one resolution and a large one at another. Candidates down to
    // tol / 16 are refined, and the persistence test proper is on the exact depth
    // (capture level - exact minimum), after merging.
    // A stop asked for ([`crate::cancel`]) is seen between phases and per basin, cage
    // squeeze and refinement.
    let stop = crate::cancel::current();
    stop.check()?;
    let sw = basins::sweep(surface, tol / 16.0);
    stop.check()?;
    let ex = ExactEvaluator::new(part, gripper);
    let ax = surface.axes;
    let spacing = ax.dx().max(ex.rho * ax.dtheta());
    let grid = minima::refine_grid_minima(surface, &sw, &ex, spacing, opts)?;
    stop.check()?;
    let (group_of, n_groups) = minima::group_copies(&grid.cands, &ex, gripper);
    let groups = groups::collect_groups(&group_of, n_groups, &sw, &grid);
    stop.check()?;
    let funnels = basins::funnel_levels(&sw.events, &group_of, n_groups);
    let ranked = groups::rank_groups(&groups, &sw, &grid, tol, opts.max_basins);
    let screened = groups::screening_record(&group_of, &groups, &ranked.kept, &sw, &grid);
    let job = basin_report::Job {
        surface,
        part,
        gripper,
        opts,
        ex: &ex,
        spacing,
    };
    let (mut out, which) =
        basin_report::basin_reports(&job, &sw, &grid, &groups, &ranked.kept, &funnels)?;
    squeezes::add_squeezes(&job, &grid, &mut out, &which, &ranked.omitted, tol)?;
    let funnel_cx = super::funnel_check::Context {
        surface,
        part,
        gripper,
        ex: &ex,
        bottom: &opts.bottom,
        contact_tol: opts.contact_tol,
        min_margin: opts.min_margin,
        dv: opts.dv,
        tol,
    };
    let funnel_notes =
        super::funnel_check::check(&funnel_cx, &mut out, &ranked.omitted, opts.max_basins);
    stop.check()?;
    let mut out = squeezes::deepest_first(out);
    squeezes::add_tolerances(&job, &mut out);
    let tally = notes::Tally {
        sw: &sw,
        screened: &screened,
        shallow: ranked.shallow,
        omitted: ranked.omitted.len(),
        tol,
    };
    let mut notes = notes::notes(surface, &out, opts, &tally);
    notes.extend(funnel_notes);
    let cages = super::schema::cage_outlines(&out);
    Ok(Report {
        schema_version: super::schema::SCHEMA_VERSION,
        part: part.clone(),
        gripper: gripper.clone(),
        grid: ax,
        persistence_tolerance: tol,
        dropped_minima: sw.dropped + ranked.shallow,
        omitted_basins: ranked.omitted.len(),
        omitted: ranked.omitted,
        screened,
        border_escape: out.iter().any(|b| b.border_escape),
        notes,
        basins: out,
        cages,
        verification: None,
    })
}

/// The persistence tolerance of the job, after checking that the surface and the options
/// can be analysed.
fn checked_tolerance(surface: &Surface, part: &Part, opts: &AnalyzeOptions) -> Result<f64> {
    let ax = surface.axes;
    if surface.data.len() != ax.cells() {
        return Err(Error::Invalid(format!(
            "surface holds {} values but its axes say {} x {}",
            surface.data.len(),
            ax.ntheta(),
            ax.nx()
        )));
    }
    if let Some(dv) = opts.dv {
        if !(dv.is_finite() && dv > 0.0) {
            return Err(Error::Invalid(format!(
                "the stepped Algorithm 2's step dv = {dv} must be a positive number"
            )));
        }
    }
    let tol = opts
        .persistence_tolerance
        .unwrap_or(opts.persistence_fraction * part.diameter());
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(Error::Invalid(format!(
            "persistence tolerance {tol} must be >= 0"
        )));
    }
    if opts.max_basins == 0 {
        return Err(Error::Invalid("the basin cap must be at least 1".into()));
    }
    Ok(tol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::refine::Bottom;

    /// The band, case by case: the finely faceted round part's V (round, least slope
    /// 2.6e-5, margin 3.4e-5) is marginal; the fault of the disc fan (a margin of 1.7e-3
    /// on a bottom whose least slope is 7.7e-6) and a flat bottom that closes stay
    /// disagreements; a V that misses closing by far, or whose slope is far above the
    /// threshold, too.
    #[test]
    fn marginal_is_both_tests_at_their_edge() {
        let o = BottomOptions::default();
        let m = closure::DEFAULT_MIN_MARGIN;
        assert!(marginal(Bottom::Round, 2.6e-5, 3.4e-5, &o, m));
        assert!(!marginal(Bottom::Round, 7.7e-6, 1.7e-3, &o, m));
        assert!(!marginal(Bottom::Round, 0.0, 3.4e-5, &o, m));
        assert!(!marginal(Bottom::Flat, 2.6e-5, 3.4e-5, &o, m));
        assert!(marginal(Bottom::V, 1.5e-4, 1.5e-5, &o, m));
        assert!(!marginal(Bottom::V, 1.5e-4, 1e-6, &o, m));
        assert!(!marginal(Bottom::V, 5e-3, 1.5e-5, &o, m));
        // Agreeing tests are not marginal whatever their values: the caller asks only
        // where they disagree, and the function says nothing of agreement.
        assert!(!marginal(Bottom::Round, 2.6e-5, 1e-6, &o, m));
    }
}
