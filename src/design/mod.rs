//! Finger design: the paper's Algorithm 1 (adjust the fingers of one gripper until the part
//! has a V-bottom) and the search for one finger placement that serves a set of parts.

pub mod adjust;
pub mod run;
pub mod search;

use serde::{Deserialize, Serialize};

/// What a finger placement must respect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerLimits {
    /// F1 and F2 must lie in [min, max] (the upper plate's slide); default unbounded.
    pub upper: (f64, f64),
    /// F3 and F4 must lie in [min, max] (the lower plate's slide).
    pub lower: (f64, f64),
    /// The two fingers of a plate stay at least this far apart (their bodies' width).
    pub min_spacing: f64,
}

impl Default for FingerLimits {
    fn default() -> Self {
        FingerLimits {
            upper: (f64::NEG_INFINITY, f64::INFINITY),
            lower: (f64::NEG_INFINITY, f64::INFINITY),
            min_spacing: 0.0,
        }
    }
}

impl FingerLimits {
    /// Whether a placement respects the limits; the reason when not.
    pub fn check(&self, f: &[f64; 4]) -> Result<(), String> {
        for (k, x) in f.iter().enumerate() {
            let (range, plate) = if k < 2 {
                (self.upper, "upper")
            } else {
                (self.lower, "lower")
            };
            if *x < range.0 || *x > range.1 {
                return Err(format!(
                    "finger F{} at {x:.6} is outside the {plate} plate's range [{}, {}]",
                    k + 1,
                    range.0,
                    range.1
                ));
            }
        }
        for (a, b, plate) in [(0, 1, "upper"), (2, 3, "lower")] {
            if (f[b] - f[a]).abs() < self.min_spacing {
                return Err(format!(
                    "the {plate} plate's fingers are {:.6} apart, less than the minimum spacing {}",
                    (f[b] - f[a]).abs(),
                    self.min_spacing
                ));
            }
        }
        Ok(())
    }
}
