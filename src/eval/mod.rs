//! The evaluators of G(x, theta) behind one seam, [`Backend`]: the f64 reference (the
//! oracle), the fast multi-threaded CPU path and the WGSL path through wgpu. All of them
//! fill a [`Surface`] with the same layout and the same conventions.

pub mod cpu;
pub mod gpu;
pub mod params;
pub mod profile;
pub mod reference;

use serde::Serialize;

use crate::error::Result;
use crate::model::{GridAxes, Gripper, Part};

/// G over a grid: row-major (n_theta, n_x), row j = theta_j, column i = x_i, +inf = escape.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    pub axes: GridAxes,
    pub data: Vec<f32>,
}

impl Surface {
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.data[j * self.axes.nx + i]
    }

    pub fn row(&self, j: usize) -> &[f32] {
        &self.data[j * self.axes.nx..(j + 1) * self.axes.nx]
    }

    /// Least and greatest finite values, or None when every cell is escape.
    pub fn finite_range(&self) -> Option<(f32, f32)> {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for &v in &self.data {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    pub fn escape_cells(&self) -> usize {
        self.data.iter().filter(|v| !v.is_finite()).count()
    }
}

/// Which evaluator computes a surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// f64, every finger against every edge: slow, plainly right.
    Reference,
    /// The fast CPU path.
    Cpu,
    /// WGSL compute shaders through wgpu.
    Gpu,
}

/// Which backend the user asked for (`--backend auto|cpu|gpu|reference`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A hardware GPU when there is one, else the CPU path; GPU faults fall back to the
    /// CPU path with a warning.
    #[default]
    Auto,
    Cpu,
    /// Any adapter, software included; no adapter or a fault is an error.
    Gpu,
    /// The f64 reference (slow; for checking).
    Reference,
}

impl std::str::FromStr for BackendChoice {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(BackendChoice::Auto),
            "cpu" => Ok(BackendChoice::Cpu),
            "gpu" => Ok(BackendChoice::Gpu),
            "reference" => Ok(BackendChoice::Reference),
            _ => Err(crate::Error::Invalid(format!(
                "unknown backend '{s}' (auto, cpu, gpu or reference)"
            ))),
        }
    }
}

/// What computed a surface, for surface.json.
#[derive(Debug, Clone, Serialize)]
pub struct BackendInfo {
    pub backend: Backend,
    /// The adapter's name and driver (GPU only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapter: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// Why this backend and not the one asked for (a fallback), if so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Seconds spent choosing the backend (probing adapters, creating the device), not
    /// counted in the evaluation time.
    #[serde(default)]
    pub setup_s: f64,
}

impl BackendInfo {
    pub fn cpu() -> Self {
        BackendInfo {
            backend: Backend::Cpu,
            adapter: None,
            driver: None,
            note: None,
            setup_s: 0.0,
        }
    }
}

/// Evaluates on the CPU paths (the reference or the fast one); the GPU path has its own
/// entry in `gpu` with its adapter choice and fallbacks.
pub fn evaluate_cpu(
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    reference: bool,
) -> Result<Surface> {
    axes.validate()?;
    gripper.validate()?;
    axes.check_memory(4)?;
    Ok(if reference {
        reference::evaluate(part, gripper, axes)
    } else {
        cpu::evaluate(part, gripper, axes)
    })
}
