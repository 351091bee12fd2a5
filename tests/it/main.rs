//! The integration tests, one binary (one link instead of thirteen): each module was a test
//! binary of its own; run one with `cargo test --test it cli::` (a name filter). The GPU
//! and naga tests stay separate binaries (tests/gpu.rs, tests/naga_validate.rs) so the device
//! check can build and run them alone.

mod common;

mod analysis_basins;
mod analysis_contacts;
mod analysis_exact;
mod analysis_minima_groups;
mod analysis_parts;
mod analysis_report;
mod analysis_sweep_fast;
mod analysis_trust;
mod batch;
mod bench;
mod cad_public;
mod cancel;
mod cli;
mod cliffs;
mod corner_solve;
mod corpus;
mod design;
mod envelope;
mod eval_cpu;
mod eval_heights;
mod figures;
mod hardening;
mod identities;
mod import;
mod import_limits;
mod lower_bounds;
mod module_graph;
mod numerics;
mod outputs;
mod plan;
mod plan_cli;
mod plan_verify;
mod scaling;
mod tolerance;
mod verify;
mod verify_concave;
