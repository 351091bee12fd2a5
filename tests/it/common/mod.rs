//! What the tests of the `it` binary share: the random cases and the comparison rule
//! (`cases`, also included by tests/gpu.rs), the bundled parts the analysis tests walk, the
//! repository's assets and binary, and the report.json keys the library and CLI tests check.

mod cases;

pub use cases::*;

use std::path::{Path, PathBuf};
use std::process::Command;

use formcage::eval::cpu;
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Surface};

/// Every bundled example part (`pipeline::bundled::PARTS`), in the order the tests walk
/// them.
pub const BUNDLED_PARTS: [&str; 5] = ["triangle", "five_edge", "concave", "convex39", "rectangle"];

/// The bundled parts less the rectangle, for the checks that walk every reported basin
/// (screening, squeezes).
pub const BUNDLED_WITHOUT_RECTANGLE: [&str; 4] = ["triangle", "five_edge", "concave", "convex39"];

/// A bundled part with its gripper (centred), and its CPU surface on an nx x ntheta grid
/// over the default x range.
pub fn bundled_surface(name: &str, nx: usize, ntheta: usize) -> (Part, Gripper, Surface) {
    let (part, gripper) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, nx, ntheta).unwrap();
    let s = cpu::evaluate(&part, &gripper, &axes);
    (part, gripper, s)
}

/// The triangle with a V-bottom in form closure between fingers at +-0.3 (its vertices).
pub const V_TRIANGLE: [[f64; 2]; 3] = [[-1.0, -0.6], [1.0, -0.6], [0.1, 1.0]];

/// A part file whose edges 0 and 2 cross at (1, 1): refused wherever a part is read.
pub const BOWTIE_JSON: &str = r#"{"vertices": [[0, 0], [2, 2], [2, 0], [0, 2]]}"#;

/// The repository's assets/ folder (parts/*.json, grippers/*.toml).
pub fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

/// The `formcage` binary built for these tests.
pub fn formcage_bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_formcage"))
}

/// The top-level keys of report.json besides `schema_version` (which is 2).
pub const REPORT_KEYS: [&str; 7] = [
    "part",
    "gripper",
    "grid",
    "persistence_tolerance",
    "basins",
    "cages",
    "border_escape",
];

/// The keys of every basin in report.json.
pub const REPORT_BASIN_KEYS: [&str; 11] = [
    "min",
    "grid_min",
    "depth",
    "capture_level",
    "funnel_level",
    "bottom",
    "min_slope",
    "form_closure",
    "cage",
    "squeeze",
    "stepped",
];

/// The list above names every bundled part, so a part added to the library is walked too.
#[test]
fn bundled_parts_lists_every_bundled_part() {
    let mut listed = BUNDLED_PARTS.to_vec();
    let mut bundled: Vec<&str> = pipeline::bundled::PARTS.iter().map(|p| p.0).collect();
    listed.sort_unstable();
    bundled.sort_unstable();
    assert_eq!(listed, bundled);
    assert!(BUNDLED_WITHOUT_RECTANGLE
        .iter()
        .all(|n| *n != "rectangle" && BUNDLED_PARTS.contains(n)));
}
