//! The GPU path left out: `formcage::eval::gpu` in a build without the `gpu` feature (the
//! Python extension's, which saves the wgpu stack's compile time: BENCHMARKS.md). The
//! same types and entry points as `gpu/`, so every caller compiles unchanged; none of them
//! finds an adapter. `auto` computes on the CPU path with a note saying why (no warning:
//! nothing faulted), `gpu` is an error naming the missing feature ([`NO_GPU`]).

use super::Surface;
use crate::error::{Error, Result};
use crate::model::{GridAxes, Gripper, Part};

#[path = "gpu/types.rs"]
mod types;

pub use types::{AdapterSummary, GpuOptions, GpuTiming};

/// Why no GPU backend exists in this build, and how to get one.
pub const NO_GPU: &str = "this build has no GPU backend (formcage was compiled without its \
    `gpu` feature; the CPU backends compute the same surfaces, see the README for a build \
    with it)";

/// Why no adapter was chosen: here always that none can be present.
pub(crate) enum SelectError {
    /// No adapter of the wanted kind is present.
    Absent(String),
    /// Never made here; the `gpu` build's faults.
    #[allow(dead_code)]
    Fault(String),
}

/// No `WGPU_BACKEND` is read without wgpu.
pub fn backend_env_warning() -> Option<String> {
    None
}

/// No adapter is listed without wgpu.
pub fn list_adapters() -> Vec<AdapterSummary> {
    Vec::new()
}

/// What `formcage gpu-info` says in this build.
pub fn gpu_info_text() -> String {
    format!("{NO_GPU}: the auto backend uses the CPU path, the gpu backend fails.\n")
}

/// A GPU evaluator, of which this build has none: `new` and `build` always fail, so no
/// value exists and the methods below are never reached.
pub struct GpuEvaluator {
    _none: (),
}

const NEVER: &str = "no GpuEvaluator exists without the gpu feature";

impl GpuEvaluator {
    /// Always `Error::Gpu` with [`NO_GPU`].
    pub fn new(_opts: &GpuOptions) -> Result<GpuEvaluator> {
        Err(Error::Gpu(NO_GPU.into()))
    }

    /// Always `Absent`: `auto` falls back quietly.
    pub(crate) fn build(_opts: &GpuOptions) -> std::result::Result<GpuEvaluator, SelectError> {
        Err(SelectError::Absent(NO_GPU.into()))
    }

    pub fn info(&self) -> &AdapterSummary {
        unreachable!("{NEVER}")
    }

    pub fn evaluate(
        &self,
        _part: &Part,
        _gripper: &Gripper,
        _axes: &GridAxes,
    ) -> Result<(Surface, GpuTiming)> {
        unreachable!("{NEVER}")
    }

    pub fn evaluate_batch(
        &self,
        _jobs: &[(Part, Gripper)],
        _axes: &GridAxes,
    ) -> Result<Vec<Surface>> {
        unreachable!("{NEVER}")
    }

    pub fn evaluate_batch_timed(
        &self,
        _jobs: &[(&Part, &Gripper)],
        _axes: &GridAxes,
    ) -> Result<(Vec<Surface>, GpuTiming)> {
        unreachable!("{NEVER}")
    }

    pub fn evaluate_into(
        &self,
        _part: &Part,
        _gripper: &Gripper,
        _axes: &GridAxes,
        _out: &mut Surface,
    ) -> Result<GpuTiming> {
        unreachable!("{NEVER}")
    }

    pub(crate) fn evaluate_batch_into(
        &self,
        _jobs: &[(&Part, &Gripper)],
        _axes: &GridAxes,
        _out: &mut [Surface],
    ) -> Result<GpuTiming> {
        unreachable!("{NEVER}")
    }
}
