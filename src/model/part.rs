//! A part: a simple polygon in its own frame, validated per docs/model.md section 1, with faults
//! located on the input's vertex and edge indices.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::cad::{self, Format, ImportOptions, Outline};
use super::polygon::{area_centroid, check_simple, diameter};
use crate::error::{Error, PartFault, Result};
use crate::geometry::{bbox, dist2, orient};

/// Where the object frame's origin sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// The polygon's area centroid (the paper's C_B): the default.
    #[default]
    Centroid,
    /// Keep the file's own origin.
    File,
}

/// A validated simple polygon, counter-clockwise, in the object frame. Valid by
/// construction: the fields are private, and every constructor and every deserialised
/// record (surface.json, report.json) goes through [`Part::from_vertices`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PartRecord")]
pub struct Part {
    name: String,
    units: String,
    /// Vertices as used: counter-clockwise, repeated consecutive vertices dropped, the
    /// origin shift applied (vertex = file vertex - origin_shift).
    vertices: Vec<[f64; 2]>,
    /// The point of the file's frame that became the origin.
    origin_shift: [f64; 2],
    /// True when the file listed the vertices clockwise and they were reversed.
    reversed: bool,
    /// Notes about the input that did not stop it (dropped duplicates...).
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    warnings: Vec<String>,
}

/// A part as surface.json and report.json hold it, before it is checked again.
#[derive(Deserialize)]
struct PartRecord {
    name: String,
    units: String,
    vertices: Vec<[f64; 2]>,
    origin_shift: [f64; 2],
    reversed: bool,
    #[serde(default)]
    warnings: Vec<String>,
}

impl TryFrom<PartRecord> for Part {
    type Error = Error;
    fn try_from(r: PartRecord) -> Result<Part> {
        let fault = |fault| Error::InvalidPart { path: None, fault };
        let checked =
            Part::from_vertices(r.name, r.units, &r.vertices, Origin::File).map_err(fault)?;
        // A stored part is already normalised: counter-clockwise, no repeated vertices.
        if checked.reversed || checked.vertices.len() != r.vertices.len() {
            return Err(Error::Invalid(
                "the stored part's vertices are not counter-clockwise without repeats".into(),
            ));
        }
        if !r.origin_shift.iter().all(|v| v.is_finite()) {
            return Err(Error::Invalid(format!(
                "the stored part's origin_shift {:?} is not finite",
                r.origin_shift
            )));
        }
        Ok(Part {
            origin_shift: r.origin_shift,
            reversed: r.reversed,
            warnings: r.warnings,
            ..checked
        })
    }
}

/// The largest coordinate magnitude a part may have, in the file and after the origin
/// shift. With [`MIN_PART_SIZE`] it bounds what the f32 surfaces hold: G of a part this
/// large, with fingers up to 1e6 sizes away (`eval::MAX_LENGTH_RATIO`), stays below
/// f32::MAX (2e36 < 3.4e38), and the squares the validation takes stay far from f64's
/// overflow.
pub const MAX_COORDINATE: f64 = 1e30;

/// The most vertices a part may have: twice the most a drawing is flattened into
/// (`cad::MAX_VERTICES`), about what a part file of `input::MAX_TEXT_BYTES` holds. The
/// files formcage writes that hold the part (surface.json, report.json) are read back
/// with limits that follow from it (`output::surface_json::MAX_SURFACE_JSON_BYTES`).
pub const MAX_PART_VERTICES: usize = 2_000_000;

/// The smallest part size (the larger side of the bounding box, within sqrt 2 of the
/// diameter): 1e-5 of it, the accuracy the evaluators promise, is still a normal f32
/// (1e-35 > 1.2e-38), and its squares (area, orientation) are normal f64.
pub const MIN_PART_SIZE: f64 = 1e-30;

/// How far from its origin, in sizes, a vertex may lie (after the origin shift; only
/// `Origin::File` can place a part away from it). Poses and finger lines are f64
/// differences of numbers this large: 2^-53 x 1e9 sizes is ~1e-7 of the size, well
/// inside the evaluators' 1e-5.
pub const MAX_OFFSET_RATIO: f64 = 1e9;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartFile {
    name: Option<String>,
    units: Option<String>,
    /// Free text, ignored.
    #[allow(dead_code)]
    description: Option<String>,
    vertices: Vec<[f64; 2]>,
}

/// Every coordinate finite and within [`MAX_COORDINATE`] (beyond it the checks after
/// would overflow (area, span^2) and name the wrong fault, "zero area").
fn check_coordinates(raw: &[[f64; 2]]) -> std::result::Result<(), PartFault> {
    for (index, p) in raw.iter().enumerate() {
        if !p[0].is_finite() || !p[1].is_finite() {
            return Err(PartFault::NonFinite {
                index,
                x: p[0],
                y: p[1],
            });
        }
    }
    // The magnitude is refused after finiteness, before the other checks.
    for (index, p) in raw.iter().enumerate() {
        if p[0].abs() > MAX_COORDINATE || p[1].abs() > MAX_COORDINATE {
            return Err(PartFault::CoordinateTooLarge {
                index,
                x: p[0],
                y: p[1],
                limit: MAX_COORDINATE,
            });
        }
    }
    Ok(())
}

/// The vertices without repeated consecutive ones (and a closing vertex equal to the
/// first), each with its index in the file so faults name the file's own indices, and a
/// warning per vertex dropped. At least three remain.
#[allow(clippy::type_complexity)]
fn without_repeats(
    raw: &[[f64; 2]],
) -> std::result::Result<(Vec<([f64; 2], usize)>, Vec<String>), PartFault> {
    let mut warnings = Vec::new();
    let mut kept: Vec<([f64; 2], usize)> = Vec::with_capacity(raw.len());
    for (i, &p) in raw.iter().enumerate() {
        if kept.last().is_some_and(|&(q, _)| q == p) {
            warnings.push(format!(
                "vertex {i} repeats vertex {} and was dropped",
                i - 1
            ));
            continue;
        }
        kept.push((p, i));
    }
    while kept.len() > 1 && kept[0].0 == kept[kept.len() - 1].0 {
        let (_, i) = kept.pop().unwrap();
        warnings.push(format!("vertex {i} repeats vertex 0 and was dropped"));
    }
    if kept.len() < 3 {
        return Err(PartFault::TooFewVertices { count: kept.len() });
    }
    Ok((kept, warnings))
}

/// Whether the points leave a line: the largest distance of one from the line through
/// the first and the one farthest from it is above 1e-12 of the span.
fn off_a_line(pts: &[[f64; 2]], span: f64) -> bool {
    let far = pts
        .iter()
        .copied()
        .max_by(|a, b| dist2(pts[0], *a).total_cmp(&dist2(pts[0], *b)))
        .unwrap();
    let off_line = pts
        .iter()
        .map(|&q| orient(pts[0], far, q).abs())
        .fold(0.0, f64::max)
        / dist2(pts[0], far).sqrt().max(f64::MIN_POSITIVE);
    !(off_line.is_nan() || off_line <= 1e-12 * span)
}

impl Part {
    /// Validates raw vertices (in file order) and builds the part.
    pub fn from_vertices(
        name: impl Into<String>,
        units: impl Into<String>,
        raw: &[[f64; 2]],
        origin: Origin,
    ) -> std::result::Result<Part, PartFault> {
        if raw.len() > MAX_PART_VERTICES {
            return Err(PartFault::TooManyVertices {
                count: raw.len(),
                limit: MAX_PART_VERTICES,
            });
        }
        check_coordinates(raw)?;
        let (kept, warnings) = without_repeats(raw)?;
        let pts: Vec<[f64; 2]> = kept.iter().map(|k| k.0).collect();
        let idx: Vec<usize> = kept.iter().map(|k| k.1).collect();

        // All-collinear first (its folds are not the useful message), then simplicity (a
        // bow-tie has zero signed area, but the useful message is the crossing), then area.
        let (lo, hi) = bbox(&pts);
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if span < MIN_PART_SIZE {
            return Err(PartFault::TooSmall {
                size: span,
                limit: MIN_PART_SIZE,
            });
        }
        if !off_a_line(&pts, span) {
            return Err(PartFault::ZeroArea);
        }
        check_simple(&pts, &idx)?;
        let (area, centroid) = area_centroid(&pts);
        if area.is_nan() || area.abs() <= 1e-12 * span * span {
            return Err(PartFault::ZeroArea);
        }
        let reversed = area < 0.0;
        let mut pts = pts;
        if reversed {
            pts.reverse();
        }
        let shift = match origin {
            Origin::Centroid => centroid,
            Origin::File => [0.0, 0.0],
        };
        let vertices: Vec<[f64; 2]> = pts
            .iter()
            .map(|p| [p[0] - shift[0], p[1] - shift[1]])
            .collect();
        // The stored vertices are reversed when the file was clockwise; name the file's
        // index (the kept vertex k of the stored order is kept vertex n - 1 - k).
        let n = vertices.len();
        for (k, v) in vertices.iter().enumerate() {
            if v[0].abs().max(v[1].abs()) > MAX_OFFSET_RATIO * span {
                let file = if reversed { idx[n - 1 - k] } else { idx[k] };
                return Err(PartFault::TooFarFromOrigin {
                    index: file,
                    x: raw[file][0],
                    y: raw[file][1],
                    size: span,
                    limit: MAX_OFFSET_RATIO,
                });
            }
        }
        Ok(Part {
            name: name.into(),
            units: units.into(),
            vertices,
            origin_shift: shift,
            reversed,
            warnings,
        })
    }

    /// Reads and validates a part: a part file `{"name": ..., "units": ..., "vertices":
    /// [[x, y], ...]}`, or the outline of a DXF or SVG drawing (by the extension, else by
    /// the content: [`Format::detect`]) read with the default [`ImportOptions`].
    pub fn load(path: &Path, origin: Origin) -> Result<Part> {
        Self::load_with(path, origin, &ImportOptions::default())
    }

    /// [`Part::load`] with the options of reading a drawing (a part file ignores them).
    pub fn load_with(path: &Path, origin: Origin, opts: &ImportOptions) -> Result<Part> {
        let bytes = crate::input::read_bytes(path, crate::input::MAX_TEXT_BYTES)?;
        match Format::detect(path, &bytes) {
            Format::Json => {
                let text = String::from_utf8(bytes).map_err(|e| Error::Format {
                    path: path.to_path_buf(),
                    message: format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
                })?;
                Self::parse(&text, path, origin)
            }
            format => {
                let outline = cad::read_outline(path, &bytes, format, opts)?;
                Self::from_outline(&outline, path, origin)
            }
        }
    }

    /// The part of an outline read from a drawing, with the drawing's warnings.
    pub fn from_outline(outline: &Outline, path: &Path, origin: Origin) -> Result<Part> {
        let mut part = Part::from_vertices(
            outline.name.clone(),
            outline.units.clone(),
            &outline.vertices,
            origin,
        )
        .map_err(|fault| Error::Format {
            path: path.to_path_buf(),
            message: cad::describe_fault(outline, &fault),
        })?;
        part.warnings.splice(0..0, outline.warnings.iter().cloned());
        Ok(part)
    }

    /// Parses part JSON; `path` names the source in errors.
    pub fn parse(text: &str, path: &Path, origin: Origin) -> Result<Part> {
        if text.trim().is_empty() {
            return Err(Error::Format {
                path: path.to_path_buf(),
                message: "the file is empty".into(),
            });
        }
        let file: PartFile = serde_json::from_str(text).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            message: format!("not a part file: {e}"),
        })?;
        let default_name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "part".into());
        Part::from_vertices(
            file.name.unwrap_or(default_name),
            file.units.unwrap_or_else(|| "mm".into()),
            &file.vertices,
            origin,
        )
        .map_err(|fault| Error::InvalidPart {
            path: Some(PathBuf::from(path)),
            fault,
        })
    }

    /// The part's name (the file's stem when the file gives none).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The length unit of the coordinates (free text, "mm" by default).
    pub fn units(&self) -> &str {
        &self.units
    }

    /// Vertices as used: counter-clockwise, repeated consecutive vertices dropped, the
    /// origin shift applied (vertex = file vertex - origin_shift).
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// The point of the file's frame that became the origin.
    pub fn origin_shift(&self) -> [f64; 2] {
        self.origin_shift
    }

    /// True when the file listed the vertices clockwise and they were reversed.
    pub fn reversed(&self) -> bool {
        self.reversed
    }

    /// Notes about the input that did not stop it (dropped duplicates...).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The same part under another name (design and batch make names unique).
    pub fn renamed(&self, name: impl Into<String>) -> Part {
        Part {
            name: name.into(),
            ..self.clone()
        }
    }

    /// Signed area (positive: the vertices are counter-clockwise, as stored).
    pub fn area(&self) -> f64 {
        area_centroid(&self.vertices).0
    }

    /// Largest distance between two vertices.
    pub fn diameter(&self) -> f64 {
        diameter(&self.vertices)
    }

    /// The object's radius about its origin (rho of docs/model.md section 4): max |p|.
    pub fn radius(&self) -> f64 {
        self.vertices
            .iter()
            .map(|p| p[0].hypot(p[1]))
            .fold(0.0, f64::max)
    }

    /// The part scaled by `s` > 0 about its origin (a test and design helper).
    pub fn scaled(&self, s: f64) -> Part {
        assert!(s > 0.0 && s.is_finite(), "scale {s} must be finite and > 0");
        let mut p = self.clone();
        for v in &mut p.vertices {
            v[0] *= s;
            v[1] *= s;
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mk(v: &[[f64; 2]]) -> std::result::Result<Part, PartFault> {
        Part::from_vertices("t", "mm", v, Origin::Centroid)
    }

    #[test]
    fn square_is_normalised_and_centred() {
        let p = mk(&[[0.0, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]]).unwrap();
        assert!(p.reversed);
        assert!(p.area() > 0.0);
        assert_eq!(p.origin_shift, [1.0, 1.0]);
        assert!((p.radius() - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bow_tie_names_the_crossing() {
        let e = mk(&[[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]).unwrap_err();
        assert_eq!(
            e,
            PartFault::EdgesCross {
                a: 0,
                b: 2,
                x: 0.5,
                y: 0.5
            }
        );
    }

    #[test]
    fn duplicates_are_dropped_with_a_warning() {
        let p = mk(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]).unwrap();
        assert_eq!(p.vertices.len(), 3);
        assert_eq!(p.warnings.len(), 2);
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(
            mk(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).unwrap_err(),
            PartFault::ZeroArea
        );
        assert_eq!(
            mk(&[[0.0, 0.0], [1.0, 1.0]]).unwrap_err(),
            PartFault::TooFewVertices { count: 2 }
        );
        assert!(matches!(
            mk(&[[0.0, 0.0], [f64::NAN, 1.0], [1.0, 0.0]]).unwrap_err(),
            PartFault::NonFinite { index: 1, .. }
        ));
        // A vertex touching a non-adjacent edge.
        assert!(matches!(
            mk(&[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 0.0], [0.0, 4.0]]).unwrap_err(),
            PartFault::EdgesTouch { .. }
        ));
    }
}

#[cfg(test)]
mod record_tests {
    use super::*;

    #[test]
    fn deserialised_parts_are_checked() {
        let p = Part::from_vertices(
            "t",
            "mm",
            &[[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]],
            Origin::Centroid,
        )
        .unwrap();
        let text = serde_json::to_string(&p).unwrap();
        let back: Part = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["vertices"] = serde_json::json!([[0, 0], [1, 1], [1, 0], [0, 1]]);
        let e = serde_json::from_value::<Part>(v.clone()).unwrap_err();
        assert!(e.to_string().contains("cross"), "{e}");
        v["vertices"] = serde_json::json!([[0, 0], [0, 1], [1, 0]]);
        let e = serde_json::from_value::<Part>(v.clone()).unwrap_err();
        assert!(e.to_string().contains("counter-clockwise"), "{e}");
        v["vertices"] = serde_json::json!([[0, 0], [1, 0], [0, 1]]);
        assert!(serde_json::from_value::<Part>(v).is_ok());
    }
}
