//! A job's inputs: the part, the gripper and the grid, checked and with their defaults.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::model::cad::{self, ImportOptions};
use crate::model::{GridAxes, Gripper, Origin, Part, Stroke};
use crate::pipeline;

/// `"centroid"` or `"file"`: where the object frame's origin goes.
pub fn parse_origin(origin: &str) -> Result<Origin> {
    match origin {
        "centroid" => Ok(Origin::Centroid),
        "file" => Ok(Origin::File),
        _ => Err(Error::Invalid(format!(
            "origin '{origin}' must be 'centroid' or 'file'"
        ))),
    }
}

/// Reads and validates a part file or a DXF or SVG drawing of its outline (read with
/// `drawing`: layer, loop, chord tolerance, units; a part file ignores them); returns the
/// part and its warnings, each prefixed with the path, for the front end to issue.
pub fn load_part(
    path: &Path,
    origin: Origin,
    drawing: &ImportOptions,
) -> Result<(Part, Vec<String>)> {
    let part = Part::load_with(path, origin, drawing)?;
    let warnings = prefixed(path, part.warnings());
    Ok((part, warnings))
}

/// How a request reads a drawing: the options of every front end (flags, manifest keys,
/// Python keywords) as one [`ImportOptions`], the loop choice parsed
/// ([`cad::LoopChoice::parse`]).
pub fn drawing_options(
    layer: Option<String>,
    loop_choice: Option<&str>,
    chord_tol: Option<f64>,
    units: Option<String>,
) -> Result<ImportOptions> {
    Ok(ImportOptions {
        chord_tol,
        layer,
        loop_choice: loop_choice.map(cad::LoopChoice::parse).transpose()?,
        units,
    })
}

fn prefixed(path: &Path, warnings: &[String]) -> Vec<String> {
    warnings
        .iter()
        .map(|w| format!("{}: {w}", path.display()))
        .collect()
}

/// Every outer loop of a drawing as its own part (a sheet of parts: [`cad::read_outlines`],
/// named `STEM-LABEL`), each with its warnings; a part file is its one part.
pub fn load_parts_all(
    path: &Path,
    origin: Origin,
    drawing: &ImportOptions,
) -> Result<Vec<(Part, Vec<String>)>> {
    let bytes = crate::input::read_bytes(path, crate::input::MAX_TEXT_BYTES)?;
    if cad::Format::detect(path, &bytes) == cad::Format::Json {
        return load_part(path, origin, drawing).map(|p| vec![p]);
    }
    let format = cad::Format::detect(path, &bytes);
    cad::read_outlines(path, &bytes, format, drawing)?
        .iter()
        .map(|o| {
            let part = Part::from_outline(o, path, origin)?;
            let warnings = prefixed(path, part.warnings());
            Ok((part, warnings))
        })
        .collect()
}

/// A gripper as a request gives it: a file, inline values, or a file whose values the
/// inline ones override.
#[derive(Debug, Clone, Default)]
pub struct GripperSpec {
    pub file: Option<PathBuf>,
    pub fingers: Option<[f64; 4]>,
    /// Default 0 (point fingers) without a file.
    pub finger_radius: Option<f64>,
    /// Default unbounded without a file.
    pub stroke: Option<Stroke>,
}

impl GripperSpec {
    /// The gripper; `missing` is the message when the spec gives neither a file nor
    /// fingers (each front end says how to give them).
    pub fn resolve(&self, missing: &str) -> Result<Gripper> {
        match (&self.file, self.fingers) {
            (Some(p), _) => Gripper::load(p)?.with(self.fingers, self.finger_radius, self.stroke),
            (None, Some(f)) => Gripper::new(
                f,
                self.finger_radius.unwrap_or(0.0),
                self.stroke.unwrap_or_default(),
            ),
            (None, None) => Err(Error::Invalid(missing.to_string())),
        }
    }
}

/// A part and gripper within the range f32 and f64 hold, so that a grid can be built from
/// them (fingers at 1e308 would overflow the default x range).
#[derive(Debug, Clone)]
pub struct Inputs {
    pub part: Part,
    pub gripper: Gripper,
}

impl Inputs {
    pub fn new(part: Part, gripper: Gripper) -> Result<Inputs> {
        crate::eval::check_representable(&part, &gripper, None)?;
        Ok(Inputs { part, gripper })
    }

    /// The job on an `nx` x `ntheta` grid over `x_range`, by default
    /// [`pipeline::default_x_range`].
    pub fn on_grid(self, x_range: Option<(f64, f64)>, nx: usize, ntheta: usize) -> Result<Job> {
        let (lo, hi) =
            x_range.unwrap_or_else(|| pipeline::default_x_range(&self.part, &self.gripper));
        let axes = GridAxes::new(lo, hi, nx, ntheta)?;
        Ok(Job {
            part: self.part,
            gripper: self.gripper,
            axes,
        })
    }
}

/// A checked job: a representable part and gripper and a valid grid for them.
#[derive(Debug, Clone)]
pub struct Job {
    pub part: Part,
    pub gripper: Gripper,
    pub axes: GridAxes,
}

impl Job {
    /// Whether the machine holds what `need` asks of this job's grid.
    pub fn check_memory(&self, need: super::Need) -> Result<()> {
        need.check(&self.axes)
    }
}
