//! The WGSL path: `shaders/eval.wgsl` through wgpu, headless (no window, no surface).
//!
//! The host stage is the CPU path's (profile.rs, f64): per row and finger a list of slabs
//! with anchored primitives. Those lists are uploaded, and the shader evaluates one cell
//! per invocation with the same steps and f32 formulas as cpu.rs.
//!
//! This module holds the public face of the path and the host side of the shader's
//! interface: the source ([`EVAL_WGSL`]), its entry point, its workgroup size and its
//! bindings ([`BINDINGS`]), each written once here so the pipeline, the dispatch and
//! tests/naga_validate.rs (which checks them against naga's reading of the shader) agree.
//! The work is in two submodules:
//!
//! - `adapter`: the instance and the adapter choice (`select_adapter`): the instance
//!   honours `WGPU_BACKEND` (default: the primary backends), an adapter named by
//!   [`GpuOptions::adapter`] is found by case-insensitive substring of its name, otherwise
//!   the best hardware GPU (discrete, then integrated, then virtual/other), software
//!   rasterisers (llvmpipe/lavapipe) only when `allow_software`; `formcage gpu-info`.
//! - `evaluator`: [`GpuEvaluator`], the device and pipeline, and the evaluation:
//!   - Tiling: a grid is cut into bands of whole rows ("tiles") whose output fits the
//!     device's storage-binding, buffer and dispatch limits (and `max_tile_cells`); tiles
//!     are grouped into chunks evaluated in one submission each and streamed back into the
//!     host surface. Each cell's value does not depend on the tile it is in, so a tiled
//!     grid equals the untiled one bit for bit.
//!   - Batching: many (part, gripper) pairs over one grid shape are tiles of the same
//!     chunks: one submission evaluates as many pairs as fit, with no round trip per pair.
//!   - Faults (validation, out of memory, device lost) are caught with error scopes, the
//!     uncaptured-error handler and the device-lost callback, and become `Error::Gpu`
//!     naming the adapter; [`super::Evaluator`] falls back to the CPU path in `auto` mode.

mod adapter;
mod evaluator;
mod types;

pub(crate) use adapter::SelectError;
pub use adapter::{backend_env_warning, gpu_info_text, list_adapters};
pub use evaluator::GpuEvaluator;
pub use types::{AdapterSummary, GpuOptions, GpuTiming};

/// The WGSL source, validated by tests/naga_validate.rs.
pub const EVAL_WGSL: &str = include_str!("../../../shaders/eval.wgsl");

/// The compute entry point of [`EVAL_WGSL`].
pub const ENTRY_POINT: &str = "main";

/// Invocations per workgroup: the shader's `@workgroup_size(256)` (and its `WORKGROUP`
/// constant, which its index arithmetic uses). The dispatch sizes its workgroup counts
/// with this value, so a mismatch would leave cells unevaluated or evaluate them twice;
/// tests/naga_validate.rs compares it with the shader's.
pub const WORKGROUP_SIZE: u32 = 256;

/// The bind group every binding of [`BINDINGS`] lives in (`@group(0)`).
pub const BIND_GROUP: u32 = 0;

/// How the shader sees a buffer binding: its address space and access.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BindingKind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    ReadOnlyStorage,
    /// `var<storage, read_write>`.
    Storage,
}

/// One `@group(BIND_GROUP) @binding(binding) var<...> name` of the shader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Binding {
    pub binding: u32,
    pub kind: BindingKind,
    /// The shader's name of the variable (checked by tests/naga_validate.rs).
    pub name: &'static str,
}

/// The per-tile [`super::params::EvalParams`].
pub const PARAMS: Binding = Binding {
    binding: 0,
    kind: BindingKind::Uniform,
    name: "params",
};
/// Per profile row and finger, the range of its slabs (u32, 4 per row plus one).
pub const OFFSETS: Binding = Binding {
    binding: 1,
    kind: BindingKind::ReadOnlyStorage,
    name: "offsets",
};
/// The slabs ([`super::params::Slab`]) of every row and finger of the chunk.
pub const SLABS: Binding = Binding {
    binding: 2,
    kind: BindingKind::ReadOnlyStorage,
    name: "slabs",
};
/// The primitives ([`super::params::Prim`]) the slabs index.
pub const PRIMS: Binding = Binding {
    binding: 3,
    kind: BindingKind::ReadOnlyStorage,
    name: "prims",
};
/// The tile's cells, row-major, as f32 bit patterns (u32 in the shader).
pub const OUT_BITS: Binding = Binding {
    binding: 4,
    kind: BindingKind::Storage,
    name: "out_bits",
};

/// Every binding of the shader, in binding order: the one table the bind group layout and
/// each tile's bind group are built from, and that tests/naga_validate.rs checks against
/// the shader's global variables (binding numbers, address spaces and access, names).
pub const BINDINGS: &[Binding] = &[PARAMS, OFFSETS, SLABS, PRIMS, OUT_BITS];
