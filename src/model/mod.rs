//! The model: the part (a validated simple polygon, from a part file or a CAD drawing's
//! outline: `cad`; its polygon algorithms in `polygon`), the gripper (four fingers on two
//! plates, disc radius, stroke) and the grid axes, each valid by construction. Imports
//! nothing else of the crate but its error types and `input` (reading files with limits).

pub mod cad;
pub mod grid;
pub mod gripper;
pub mod part;
pub mod polygon;
pub mod shapes;

pub use grid::GridAxes;
pub use gripper::{Gripper, Stroke};
pub use part::{Origin, Part};
