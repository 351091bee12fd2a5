//! The report's notes: one sentence for each thing a reader of report.json must know that
//! the numbers do not say at a glance (border escapes, marginal and disagreeing basins,
//! merged, dropped, narrow and omitted minima, unreached squeezes, no basin at all).

use super::AnalyzeOptions;
use crate::analysis::basins::Sweep;
use crate::analysis::minima_groups::Screened;
use crate::analysis::refine::MARGINAL_BAND;
use crate::analysis::schema::BasinReport;
use crate::eval::Surface;

/// Counts the notes need beside the basins.
pub(super) struct Tally<'a> {
    pub sw: &'a Sweep,
    pub screened: &'a Screened,
    /// Groups no deeper than the persistence tolerance.
    pub shallow: usize,
    /// Groups left out by the cap.
    pub omitted: usize,
    pub tol: f64,
}

/// The notes of the final basins `out`, in report order.
pub(super) fn notes(
    surface: &Surface,
    out: &[BasinReport],
    opts: &AnalyzeOptions,
    t: &Tally,
) -> Vec<String> {
    let mut notes = Vec::new();
    if out.iter().any(|b| b.border_escape) {
        notes.push(
            "the first and last x columns were treated as escape and some cage reached them: \
             the grid's x range is too narrow to show the real escape, so those capture levels \
             are lower bounds (widen --x-range)"
                .to_string(),
        );
    }
    let marg = out.iter().filter(|b| b.marginal).count();
    if marg > 0 {
        notes.push(format!(
            "{marg} basin(s) marginal: the bottom class and the form-closure check disagree, \
             each within a factor {MARGINAL_BAND} of its threshold (least slope {:.1e}, \
             margin {:.1e}): a first-order V too shallow to call; treat the grasp as not \
             secure",
            opts.bottom.v_slope, opts.min_margin
        ));
    }
    let dis = out.iter().filter(|b| b.disagreement).count();
    if dis > 0 {
        notes.push(format!(
            "{dis} basin(s) where the bottom class (v or not) and the analytic form-closure check \
             disagree: the two are equivalent in the peg model, so this is a bug (please report \
             it with this report.json)"
        ));
    }
    if t.screened.duplicates > 0 {
        notes.push(format!(
            "{} grid minimum(s) merged into the basin whose exact minimum they refine to \
             (several grid cells around one minimum; listed in screened.minima)",
            t.screened.duplicates
        ));
    }
    if t.screened.dropped > 0 {
        notes.push(format!(
            "{} grid minimum(s) dropped as sampling artifacts: G descends from them out of their \
             grid cage and keeps falling without reaching any basin's minimum (listed in \
             screened.minima)",
            t.screened.dropped
        ));
    }
    let narrow = out.iter().filter(|b| b.narrow).count();
    if narrow > 0 {
        notes.push(format!(
            "{narrow} basin(s) narrower than the grid (flagged narrow): G is lower within two grid \
             spacings of their minimum, or the minimum lies outside the grid cage it was reached \
             from, so their cage and levels are the grid's estimate and another grid may miss them"
        ));
    }
    if t.omitted > 0 {
        notes.push(format!(
            "{} shallower distinct basin(s) left out by the cap of {} (listed in omitted)",
            t.omitted, opts.max_basins
        ));
    }
    let unreached = out
        .iter()
        .flat_map(|b| &b.squeeze)
        .filter(|r| r.reached.is_none())
        .count();
    if unreached > 0 {
        notes.push(format!(
            "{unreached} squeeze(s) ended at no reported basin; each says why in its reason"
        ));
    }
    if out.is_empty() {
        let counts = crate::analysis::no_basin::Counts {
            grid_minima: t.sw.basins.len() + t.sw.dropped,
            dropped_by_grid: t.sw.dropped,
            shallow: t.shallow,
            screened_out: t.screened.dropped,
            persistence_tolerance: t.tol,
        };
        notes.push(crate::analysis::no_basin::reason(surface, &counts));
    }
    notes
}
