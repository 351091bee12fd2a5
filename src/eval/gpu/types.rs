//! The GPU path's plain types: its options, an evaluation's timing and an adapter's
//! summary. They hold no wgpu type, so that a build without the `gpu` feature
//! (`gpu_off.rs`) has the same ones.

use serde::Serialize;

/// Options for the GPU path.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// Case-insensitive substring of the adapter's name; None: the best adapter.
    pub adapter: Option<String>,
    /// Whether an unnamed choice may take a software adapter (llvmpipe, lavapipe). An
    /// adapter picked by name is taken whatever its type.
    pub allow_software: bool,
    /// Upper bound on the cells of one tile (forces small tiles for tests and
    /// debugging); a tile always holds at least one whole row. It also caps a submission
    /// at four such tiles.
    pub max_tile_cells: Option<usize>,
}

/// Time spent in one GPU evaluation, seconds.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct GpuTiming {
    /// The compute passes: from GPU timestamps when `kernel_from_timestamps`, otherwise the
    /// wall time from submit to completion (which then includes the upload's transfer).
    pub kernel_s: f64,
    /// Writing the profiles into device buffers (host side of the upload).
    pub upload_s: f64,
    /// Copying the results to mappable memory, mapping and copying into the surface.
    pub readback_s: f64,
    /// Building the row profiles on the host (f64).
    pub host_s: f64,
    /// Everything, from the call to the surface in host memory.
    pub total_s: f64,
    pub kernel_from_timestamps: bool,
}

/// What `formcage gpu-info` shows of an adapter, and what surface.json records.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub driver: String,
    pub driver_info: String,
    pub backend: String,
    pub device_type: String,
    /// A CPU rasteriser (llvmpipe, lavapipe, SwiftShader...).
    pub software: bool,
    /// Whether kernel times come from GPU timestamp queries.
    pub timestamp_query: bool,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
    pub min_storage_buffer_offset_alignment: u32,
    pub min_uniform_buffer_offset_alignment: u32,
}

impl AdapterSummary {
    /// "name (driver driver_info, backend)" for messages.
    pub fn label(&self) -> String {
        let drv = format!("{} {}", self.driver, self.driver_info)
            .trim()
            .to_string();
        if drv.is_empty() {
            format!("{} ({})", self.name, self.backend)
        } else {
            format!("{} ({}, {})", self.name, drv, self.backend)
        }
    }
}
