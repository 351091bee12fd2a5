//! The plain-old-data structs the CPU evaluator and `shaders/eval.wgsl` share. Keep in
//! sync with shaders/eval.wgsl (struct EvalParams, Slab, Prim and the PRIM_* constants):
//! the field order, the types and the meaning of each field must match.

use bytemuck::{Pod, Zeroable};

/// A primitive that is a line in cell-index space: `a + b * (i - slab.start)`.
pub const PRIM_LINE: u32 = 0;
/// A circular arc above its centre (top of a disc finger touching a vertex):
/// `a + sqrt((b + (i - start) dx) (c + (end - 1 - i) dx))`.
pub const PRIM_ARC_UP: u32 = 1;
/// The same arc below its centre (bottom plate): `a - sqrt(...)`.
pub const PRIM_ARC_DOWN: u32 = 2;

/// Bit of [`EvalParams::flags`]: the stroke has a finite maximum.
pub const FLAG_HAS_D_MAX: u32 = 1;

/// Per-dispatch parameters. Keep in sync with shaders/eval.wgsl `EvalParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct EvalParams {
    /// Cells per row.
    pub nx: u32,
    /// Rows in this dispatch (a tile holds a band of whole rows).
    pub rows: u32,
    /// The grid row of the tile's first row: row r of the tile reads the slab offsets of
    /// grid row row0 + r.
    pub row0: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// The x spacing, f32.
    pub dx: f32,
    /// The stroke: G is never below `d_min`; above `d_max` is escape (when flagged).
    pub d_min: f32,
    pub d_max: f32,
    pub _pad: u32,
}

/// A run of consecutive cells of one row in which a finger sees a fixed set of
/// primitives. Keep in sync with shaders/eval.wgsl `Slab`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Slab {
    /// First cell index (grid column) of the run.
    pub start: u32,
    /// One past its last cell.
    pub end: u32,
    /// Range of its primitives in the prim buffer; 0 primitives: the finger misses.
    pub prim_start: u32,
    pub prim_count: u32,
}

/// One piece of a finger's height profile, anchored at its slab so f32 keeps the
/// precision of the f64 host values (see eval::profile). Keep in sync with
/// shaders/eval.wgsl `Prim`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Prim {
    pub kind: u32,
    pub a: f32,
    pub b: f32,
    pub c: f32,
}
