//! formcage: form-closure caging grasps of polygons with a four-finger parallel-jaw gripper.
//!
//! Data flows one way: [`input`] (files read with limits) -> [`model`] (part, gripper,
//! grid, valid by construction) -> [`eval`] (the attractive function
//! G(x, theta) over a grid, on the CPU or the GPU) -> [`analysis`] (basins, bottoms, form
//! closure, cages) -> [`output`] -> [`pipeline`] -> [`jobs`] (a request resolved into a
//! checked job) -> [`design`] -> [`batch`]. The model and
//! the conventions are in `docs/model.md`, the layout of the code in
//! `docs/architecture.md`.
//!
//! A run opens one [`Evaluator`] from a [`BackendChoice`] and evaluates every surface
//! through it. The library prints nothing: warnings come back in results
//! ([`Evaluator::warnings`], [`Part::warnings`](model::Part::warnings)) for the binary to print.

// Only the binary (src/bin/formcage/) writes to stdout and stderr.
#![warn(clippy::print_stderr, clippy::print_stdout)]

pub mod analysis;
pub mod batch;
pub mod bench;
pub mod cancel;
pub mod design;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod input;
pub mod jobs;
pub(crate) mod memory;
pub mod model;
pub mod output;
pub mod pipeline;
pub mod plan;
pub mod rng;
pub mod verify;

pub use error::{Error, PartFault, Result};
pub use eval::{Backend, BackendChoice, BackendInfo, Evaluator, GpuOptions, Surface};
pub use model::{GridAxes, Gripper, Origin, Part, Stroke};

/// The README's Rust examples, compiled by `cargo test --doc` so they cannot drift from
/// the library.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
