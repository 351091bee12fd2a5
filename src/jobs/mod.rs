//! The job layer: every front end (the `formcage` binary, batch manifests, the Python
//! extension) resolves its request here into a checked job, so that each check, default and
//! message is written once.
//!
//! - [`inputs`]: the part (a part file or drawing, with its warnings), the gripper (a file,
//!   inline values, or a file overridden by them), and the grid axes with the default x range,
//!   after the representable check ([`Inputs`], [`Job`]).
//! - [`options`]: the analysis and verification options and their checks, the GPU options,
//!   and (re-exported from the pipeline) the memory a job needs, [`Need`].
//!
//! Messages name an option the way the front end spells it ([`Style`]): `--max-basins` on
//! the command line, `max_basins = 0` in Python. The jobs that evaluate and write folders are
//! [`crate::pipeline`]'s, below this layer.

pub mod inputs;
pub mod options;

pub use crate::pipeline::Need;
pub use inputs::{
    drawing_options, load_part, load_parts_all, parse_origin, GripperSpec, Inputs, Job,
};
pub use options::{analyze_options, at_least_one, gpu_options, plan_options, verify_options};

/// How a front end names its options in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Command-line flags: `max_basins` is `--max-basins`; a count is named without its
    /// value (`--max-basins must be at least 1`), a number with it (`--dv -1 must be ...`).
    Flags,
    /// Keyword arguments: `max_basins = 0`, always with the value.
    Keywords,
}

impl Style {
    /// The option `name` (snake_case) holding `value`, as the front end names it; `count`:
    /// the value is a count, which flags name without it.
    pub fn name(self, name: &str, value: &dyn std::fmt::Display, count: bool) -> String {
        match self {
            Style::Flags if count => format!("--{}", name.replace('_', "-")),
            Style::Flags => format!("--{} {value}", name.replace('_', "-")),
            Style::Keywords => format!("{name} = {value}"),
        }
    }
}
