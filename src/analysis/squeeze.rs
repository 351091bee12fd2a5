//! The quasi-static squeeze: from a start pose the closing plates push the part downhill
//! on G (the plate distance never grows), simulated as a descent of G with the exact
//! evaluator in (x, rho theta) with shrinking steps. G never increases along the way.

use serde::{Deserialize, Serialize};

use super::bottom::{pattern_descent, solve_contacts, Exact};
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
}

/// Squeezes from (x, theta). `h0` is the first step in (x, rho theta) units (a grid
/// spacing is a good choice). Ends where no step of at least 1e-12 rho lowers G; a last
/// jump onto the solution of the contact equations is taken only when G does not rise
/// anywhere along the straight way there.
pub fn squeeze(
    part: &Part,
    gripper: &Gripper,
    x: f64,
    theta: f64,
    h0: f64,
) -> (PoseG, PoseG, usize) {
    let ex = Exact::new(part, gripper);
    let u0 = ex.from_pose(x, theta);
    let g0 = ex.g(u0);
    let (mut u, mut g, steps) = pattern_descent(&ex, u0, h0, 1e-12 * ex.rho, 200_000);
    if let Some(us) = solve_contacts(&ex, u) {
        let gs = ex.g(us);
        let d = (us[0] - u[0]).hypot(us[1] - u[1]);
        if gs <= g && d <= h0 {
            let mut prev = g;
            let monotone = (1..=32).all(|k| {
                let t = k as f64 / 32.0;
                let gt = ex.g([u[0] + t * (us[0] - u[0]), u[1] + t * (us[1] - u[1])]);
                let ok = gt <= prev + 1e-13 * ex.rho;
                prev = gt;
                ok
            });
            if monotone {
                u = us;
                g = gs;
            }
        }
    }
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
