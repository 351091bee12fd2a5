//! surface.json: everything needed to read surface.npy back without this program: the
//! axes, the gripper, the part as used, the backend that computed it and the time taken,
//! and the heightmap PNGs beside it (their names are null when the folder was written
//! without them, `--outputs npy,json`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::eval::BackendInfo;
use crate::model::{GridAxes, Gripper, Part};

use super::names;

/// The most bytes surface.json takes per vertex of its part: written pretty, a vertex is
/// two numbers of at most 24 characters on lines of their own, indented, in brackets on
/// lines of their own: about 90 bytes.
pub const SURFACE_JSON_BYTES_PER_VERTEX: u64 = 96;

/// The largest surface.json read back: the rest of it (well within [`MAX_TEXT_BYTES`])
/// and the largest part it can hold ([`crate::model::part::MAX_PART_VERTICES`]): every
/// surface.json formcage writes is read back (a 10^6-vertex part's takes 69 MiB, beyond
/// the 64 MiB limit of the inputs people write).
pub const MAX_SURFACE_JSON_BYTES: u64 = crate::input::MAX_TEXT_BYTES
    + crate::model::part::MAX_PART_VERTICES as u64 * SURFACE_JSON_BYTES_PER_VERTEX;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Timing {
    pub evaluate_s: f64,
    pub write_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Heightmap {
    /// 16-bit grayscale PNG: 0 = escape, 1..=65535 linear from g_min to g_max (null: not
    /// written).
    pub gray16: Option<String>,
    /// Colour PNG for people: viridis, escape transparent (null: not written).
    pub colour: Option<String>,
    /// G of code 1 and of code 65535 (null when every cell is escape).
    pub g_min: Option<f32>,
    pub g_max: Option<f32>,
    /// Image row 0 is the largest theta; x runs right.
    pub row0: String,
}

/// The contents of surface.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SurfaceMeta {
    pub schema_version: u32,
    pub formcage_version: String,
    /// surface.npy: float32, shape (n_theta, n_x), row j = theta_j, column i = x_i,
    /// +inf = escape.
    pub npy: String,
    pub shape: [usize; 2],
    pub axes: GridAxes,
    pub dx: f64,
    pub dtheta: f64,
    pub gripper: Gripper,
    pub object: Part,
    pub backend: serde_json::Value,
    pub timing: Timing,
    pub cells: usize,
    pub escape_cells: usize,
    pub heightmap: Heightmap,
}

impl SurfaceMeta {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        axes: &GridAxes,
        gripper: &Gripper,
        part: &Part,
        backend: &BackendInfo,
        timing: Timing,
        escape_cells: usize,
        range: Option<(f32, f32)>,
        outputs: super::Outputs,
    ) -> SurfaceMeta {
        let png = |n: &str| outputs.png.then(|| n.to_string());
        SurfaceMeta {
            schema_version: 1,
            formcage_version: env!("CARGO_PKG_VERSION").into(),
            npy: names::SURFACE_NPY.into(),
            shape: [axes.ntheta(), axes.nx()],
            axes: *axes,
            dx: axes.dx(),
            dtheta: axes.dtheta(),
            gripper: gripper.clone(),
            object: part.clone(),
            backend: serde_json::to_value(backend).unwrap_or_default(),
            timing,
            cells: axes.cells(),
            escape_cells,
            heightmap: Heightmap {
                gray16: png(names::SURFACE_GRAY_PNG),
                colour: png(names::SURFACE_PNG),
                g_min: range.map(|r| r.0),
                g_max: range.map(|r| r.1),
                row0: "largest theta".into(),
            },
        }
    }

    pub fn load(path: &Path) -> Result<SurfaceMeta> {
        let text = crate::input::read_text_within(path, MAX_SURFACE_JSON_BYTES)?;
        serde_json::from_str(&text).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            message: format!("not a surface.json: {e}"),
        })
    }
}
