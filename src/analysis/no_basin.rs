//! Why an analysis found no basin: the note report.json and the terminal give instead of
//! an empty list. The causes are told apart from the surface and the counts the analysis
//! already has, most basic first:
//!
//! - the fingers hold the part at no pose of the grid (every cell is escape: at every
//!   angle a plate's two fingers both miss the part, or G exceeds the stroke);
//! - G has no local minimum at all, or at every angle the row's lowest cell lies next to
//!   the escape: the part slides out along x (G falls all the way to where a plate's
//!   fingers leave it), so no pose holds it when squeezed;
//! - there are grid minima, but every one is shallower than the persistence tolerance,
//!   merges into another, or drains to the escape on refinement.

use crate::eval::Surface;

/// What the analysis counted on its way to an empty basin list.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counts {
    /// Grid local minima the sweep found (kept and dropped).
    pub grid_minima: usize,
    /// Of those, dropped by the grid's persistence test.
    pub dropped_by_grid: usize,
    /// Exact minima whose depth was at most the tolerance.
    pub shallow: usize,
    /// Grid minima the screening dropped (they drain to the escape or out of their cage).
    pub screened_out: usize,
    pub persistence_tolerance: f64,
}

/// The note for an analysis with no basin.
pub fn reason(surface: &Surface, c: &Counts) -> String {
    let finite = surface.data.iter().filter(|g| g.is_finite()).count();
    let cells = surface.data.len();
    let ax = &surface.axes;
    if finite == 0 {
        return format!(
            "no basin: the gripper holds the part at no pose of the grid ({} x {} cells, all \
             escape): at every angle the two fingers of one plate both miss the part, or the \
             plates would close beyond the stroke; move the fingers inside the part's extent",
            ax.nx(),
            ax.ntheta()
        );
    }
    let rows_sliding = (0..ax.ntheta())
        .filter(|&j| row_slides_out(&surface.data[j * ax.nx()..(j + 1) * ax.nx()]))
        .count();
    if c.grid_minima == 0 {
        return format!(
            "no basin: G has no local minimum on the grid ({finite} of {cells} cells hold the \
             part): in {rows_sliding} of {} rows its lowest cell lies next to the escape, so a \
             squeeze pushes the part out along x",
            ax.ntheta()
        );
    }
    if rows_sliding == ax.ntheta() {
        return format!(
            "no basin: at every angle a squeeze pushes the part out along x (in each of the \
             grid's {} rows G falls all the way to where a plate's fingers leave the part); \
             its {} local minimum(s) are shallower than the persistence tolerance {:.3e}",
            ax.ntheta(),
            c.grid_minima,
            c.persistence_tolerance
        );
    }
    format!(
        "no basin: the grid's {} local minimum(s) hold nothing deeper than the persistence \
         tolerance {:.3e}: {} dropped as shallower on the grid, {} shallower once refined, {} \
         draining to the escape or out of their cage when refined (in {rows_sliding} of {} rows \
         the lowest cell lies next to the escape: the part slides out along x there)",
        c.grid_minima,
        c.persistence_tolerance,
        c.dropped_by_grid,
        c.shallow,
        c.screened_out,
        ax.ntheta()
    )
}

/// Whether the row's lowest finite cell lies next to an escape cell (or the grid's end):
/// G falls along x all the way to where the part leaves the fingers, so a part squeezed
/// at that angle slides out.
fn row_slides_out(row: &[f32]) -> bool {
    let Some((lo, _)) = row
        .iter()
        .enumerate()
        .filter(|(_, g)| g.is_finite())
        .min_by(|a, b| a.1.total_cmp(b.1))
    else {
        return false;
    };
    let escape = |k: Option<usize>| k.and_then(|k| row.get(k)).is_none_or(|g| !g.is_finite());
    escape(lo.checked_sub(1)) || escape(Some(lo + 1))
}
