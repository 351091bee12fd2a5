//! Reading the surface (docs/model.md sections 4 and 5): basins in one sweep over the cells in
//! order of G ([`basins`]), the exact minimum and its bottom ([`refine`], evaluating G by
//! the exact evaluator [`exact`] on the edge index of [`edge_tree`]), analytic form
//! closure ([`closure`]), squeeze checks ([`squeeze`]), the screening of grid minima
//! ([`screen`]) and the report ([`report`]), whose report.json types are in [`schema`].

pub mod basins;
pub mod closure;
pub mod edge_tree;
pub mod exact;
pub mod floor;
pub mod funnel_check;
pub mod kink;
pub mod no_basin;
pub mod refine;
pub mod report;
pub mod schema;
pub mod screen;
pub mod squeeze;
mod summary;
pub mod tolerance;

pub use closure::{Contact, ContactKind, FormClosure};
pub use refine::{Bottom, BottomOptions};
pub use report::{analyze, AnalyzeOptions, BasinReport, Report};
pub use squeeze::{squeeze, PoseG, SqueezeRun};
