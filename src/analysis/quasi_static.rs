//! The quasi-static squeeze: from a start pose the closing plates push the part downhill
//! on G (the plate distance never grows), simulated as a descent of G with the exact
//! evaluator in (x, rho theta) with shrinking steps. G never increases along the way.

use serde::{Deserialize, Serialize};

use super::exact::ExactEvaluator;
use super::refine::{refine_counted, BottomOptions};
use crate::model::{Gripper, Part};

/// A pose with its G.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseG {
    pub x: f64,
    pub theta: f64,
    pub g: f64,
}

/// Where one squeeze went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqueezeRun {
    pub start: PoseG,
    pub end: PoseG,
    /// Descent steps taken.
    pub steps: usize,
    /// Index (in the report's basin list) of the basin whose minimum the squeeze reached,
    /// or null when it ended elsewhere.
    pub reached: Option<usize>,
    /// It reached that basin at a copy of its minimum: another minimum in the same cage
    /// at the same level (within 1e-8 rho), such as a part's symmetry makes (a regular
    /// polygon's minima one facet apart), rather than at the reported pose.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub copy: bool,
    /// Where it ended when that is no reported basin, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Squeezes from (x, theta). `h0` is the first step in (x, rho theta) units (a grid
/// spacing is a good choice). Ends where no step of at least 1e-12 rho lowers G (pattern
/// steps, the contact equations within one step, steps along a valley floor) and no point
/// on small rings around the end is lower: the refinement of a basin's minimum, so a
/// squeeze that reaches a basin ends exactly at its reported minimum.
pub fn squeeze(
    part: &Part,
    gripper: &Gripper,
    x: f64,
    theta: f64,
    h0: f64,
    opts: &BottomOptions,
) -> (PoseG, PoseG, usize) {
    squeeze_with(&ExactEvaluator::new(part, gripper), x, theta, h0, opts)
}

/// [`squeeze`] with an exact evaluator already built (its edge index is built once per
/// analysis, not once per squeeze).
pub fn squeeze_with(
    ex: &ExactEvaluator,
    x: f64,
    theta: f64,
    h0: f64,
    opts: &BottomOptions,
) -> (PoseG, PoseG, usize) {
    let u0 = ex.from_pose(x, theta);
    let g0 = ex.g(u0);
    let (u, g, steps, _) = refine_counted(ex, u0, h0, opts);
    let (xe, te) = ex.to_pose(u);
    (
        PoseG { x, theta, g: g0 },
        PoseG {
            x: xe,
            theta: te,
            g,
        },
        steps,
    )
}
