//! The shape of a refined minimum's bottom: [`Bottom`] and [`classify`].

use serde::{Deserialize, Serialize};

use super::{add, ring, BottomOptions};
use crate::analysis::exact::ExactEvaluator;

/// The shape of a basin's bottom (docs/model.md section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Bottom {
    /// G grows at least linearly in every direction: first-order form closure.
    V,
    /// A strict minimum, flat to first order in some direction.
    Round,
    /// G stays at its minimum along some direction over a finite stretch.
    Flat,
}

impl std::fmt::Display for Bottom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Bottom {
    pub fn name(self) -> &'static str {
        match self {
            Bottom::V => "v",
            Bottom::Round => "round",
            Bottom::Flat => "flat",
        }
    }
}

/// Classifies the bottom at the refined minimum u; returns the class and the least
/// directional slope measured.
pub fn classify(ex: &ExactEvaluator, u: [f64; 2], g0: f64, opts: &BottomOptions) -> (Bottom, f64) {
    let mut min_slope = f64::INFINITY;
    for &r in &opts.radii {
        let (s, _) = ring(ex, u, g0, r * ex.rho, opts.directions);
        min_slope = min_slope.min(s);
    }
    if min_slope > opts.v_slope {
        return (Bottom::V, min_slope);
    }
    // Flat: the lowest direction at a finite radius, sharpened by golden-section search
    // on the angle, still at the minimum's level at two radii.
    let big = 1e-2 * ex.rho;
    let n = opts.directions;
    let at = |a: f64, r: f64| ex.g(add(u, [a.cos(), a.sin()], r)) - g0;
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..n {
        let a = k as f64 * std::f64::consts::TAU / n as f64;
        let v = at(a, big);
        if v < best.0 {
            best = (v, a);
        }
    }
    let step = std::f64::consts::TAU / n as f64;
    let (mut lo, mut hi) = (best.1 - step, best.1 + step);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let m1 = hi - gr * (hi - lo);
        let m2 = lo + gr * (hi - lo);
        if at(m1, big) <= at(m2, big) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let a = 0.5 * (lo + hi);
    let tol = opts.flat_tol * ex.rho;
    let a = if at(a, big) <= at(best.1, big) {
        a
    } else {
        best.1
    };
    if at(a, big) <= tol && at(a, big * 0.1) <= tol && at(a, big * 0.5) <= tol {
        return (Bottom::Flat, min_slope);
    }
    (Bottom::Round, min_slope)
}

/// How far inside its threshold a test that disagrees with the other may lie and still
/// count as at the edge of both ([`marginal`]).
pub const MARGINAL_BAND: f64 = 4.0;

/// Whether a bottom class and a closure margin that disagree (a `v` that does not close,
/// or a closed grasp whose bottom is no `v`) are both at the edge of their tests rather
/// than in conflict. Both say one thing, a first-order V, once their thresholds are set
/// aside (G's least slope at the minimum is one to a few times the margin), and the
/// thresholds cannot match for every geometry: a disc on a finely faceted round part sits
/// in a V one facet wide, its least slope 2.6e-5 and its margin 3.4e-5 (both within a
/// factor 4 of theirs, 1e-4 and 2.5e-5). Such a basin is `marginal`: a grasp too shallow
/// to call secure, not a bug. Outside the band (a margin of 1.7e-3 on a bottom with a
/// least slope of 7.7e-6, or a flat bottom that closes) they conflict: `disagreement`.
pub fn marginal(
    class: Bottom,
    slope: f64,
    margin: f64,
    opts: &BottomOptions,
    min_margin: f64,
) -> bool {
    match class {
        // Shallower than a V, and closed only just.
        Bottom::Round => slope > 0.0 && margin >= min_margin && margin < MARGINAL_BAND * min_margin,
        // A V only just, and short of closing only just.
        Bottom::V => {
            slope < MARGINAL_BAND * opts.v_slope
                && margin < min_margin
                && margin > min_margin / MARGINAL_BAND
        }
        // G constant along a direction: no closure, however small its margin.
        Bottom::Flat => false,
    }
}
