//! formcage: form-closure caging grasps of polygons with a four-finger parallel-jaw gripper.
//!
//! Data flows one way: [`model`] (part, gripper, grid) -> [`eval`] (the attractive function
//! G(x, theta) over a grid, on the CPU or the GPU) -> outputs. See `SPEC.md` in the
//! repository for the model and the conventions.

pub mod analysis;
pub mod batch;
pub mod bench;
pub mod design;
pub mod error;
pub mod eval;
pub mod model;
pub mod output;
pub mod pipeline;

pub use error::{Error, PartFault, Result};
pub use eval::{Backend, BackendChoice, Surface};
pub use model::{GridAxes, Gripper, Origin, Part, Stroke};
