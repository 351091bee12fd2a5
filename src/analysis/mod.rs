//! Reading the surface (docs/model.md sections 4 and 5): basins in one sweep over the cells in
//! order of G ([`basins`]), the exact minimum and its bottom ([`refine`], evaluating G by
//! the exact evaluator [`exact`] on the edge index of [`edge_tree`], with the proofs of
//! [`lower_bounds`] and the corner solve of [`corner_solve`]), analytic form closure
//! ([`closure`]), quasi-static squeezes ([`quasi_static`]; verify's rigid-body squeezes are
//! [`crate::verify::rigid_squeeze`]), the grouping of grid minima ([`minima_groups`]) and the
//! report ([`report`]), whose report.json types are in [`schema`].

pub mod basins;
pub mod closure;
pub mod corner_solve;
pub mod edge_tree;
pub mod exact;
pub mod funnel_check;
pub mod lower_bounds;
pub mod minima_groups;
pub mod no_basin;
pub mod quasi_static;
pub mod refine;
pub mod report;
pub mod schema;
mod summary;
pub mod tolerance;

pub use closure::{Contact, ContactKind, FormClosure};
pub use quasi_static::{squeeze, PoseG, SqueezeRun};
pub use refine::{Bottom, BottomOptions};
pub use report::{analyze, AnalyzeOptions, BasinReport, Report};
