//! CAD outlines: a part read from a DXF or SVG drawing instead of a vertex list.
//!
//! The two readers (`dxf.rs`, `svg.rs`) turn a drawing into [`Piece`]s: curves made of
//! lines, circular arcs, Beziers, ellipse arcs and B-splines, each named after the entity
//! it came from (a DXF handle, an SVG element id). This module joins open pieces into
//! closed loops by their end points (whatever their order and direction), finds the outer
//! loop (the part; holes are listed and ignored: the fingers touch only the outside),
//! refuses what is not one outline (open chains, branches, crossing loops, several outer
//! loops, islands in holes), and flattens the outer loop into a counter-clockwise polygon
//! within the chord tolerance ([`flatten`]). [`super::Part::load`] dispatches here by the
//! file's extension or content ([`Format::detect`]), so every command reading a part reads
//! drawings too.

use std::path::Path;

use crate::error::{Error, Result};

mod cleanup;
mod dxf;
mod dxf_entities;
mod dxf_raw;
mod dxf_walk;
mod faults;
pub mod flatten;
mod join;
mod nesting;
mod outer;
mod outline;
mod svg;

pub use dxf_walk::MAX_EXPANDED;
pub use faults::describe as describe_fault;
pub use flatten::{Affine, Piece, Seg, MAX_VERTICES};
pub use nesting::comparisons;
pub use outline::{short, LoopChoice, Outline, DEFAULT_CHORD_TOL, JOIN_TOL};

/// How a drawing is read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportOptions {
    /// The largest distance between a curve and its polygon, in the drawing's units (as
    /// the part's `units` reports them); `None`: [`DEFAULT_CHORD_TOL`] of the outer loop's
    /// diameter.
    pub chord_tol: Option<f64>,
    /// Only entities on this DXF layer (for SVG: inside the group, or the element, with
    /// this id, as an Inkscape layer's id).
    pub layer: Option<String>,
    /// Which outer loop is the part when the drawing has several (a sheet of parts);
    /// `None`: the drawing must have one.
    pub loop_choice: Option<LoopChoice>,
    /// The unit of a drawing that has none (a DXF with `$INSUNITS` 0, an SVG whose width
    /// has no length unit: one user unit is one of these); a drawing with units of its
    /// own must agree.
    pub units: Option<String>,
}

/// Checks a units label given for a unitless drawing.
fn check_units(u: &str) -> std::result::Result<(), String> {
    if !u.is_empty() && u.len() <= 16 && u.chars().all(|c| c.is_ascii_alphanumeric()) {
        Ok(())
    } else {
        Err(format!(
            "the units '{u}' must be a short name of letters and digits (mm, in, cm, m, ...)"
        ))
    }
}

/// A file's format, from its extension or, failing that, its first bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// A part file (`{"vertices": ...}`).
    Json,
    Dxf,
    Svg,
}

impl Format {
    /// `.dxf` and `.svg` (any case) by name; otherwise the content decides: `<` opens an
    /// SVG, a DXF starts with its group code 0 (or the binary sentinel), anything else is
    /// read as JSON (whose errors then say what is wrong).
    pub fn detect(path: &Path, bytes: &[u8]) -> Format {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("dxf") => return Format::Dxf,
            Some("svg") => return Format::Svg,
            Some("json") => return Format::Json,
            _ => {}
        }
        if bytes.starts_with(b"AutoCAD Binary DXF") {
            return Format::Dxf;
        }
        let head: Vec<u8> = bytes
            .iter()
            .copied()
            .skip_while(|b| b.is_ascii_whitespace() || *b == 0xEF || *b == 0xBB || *b == 0xBF)
            .take(64)
            .collect();
        if head.starts_with(b"<") {
            return Format::Svg;
        }
        // "0\nSECTION": group code 0, then the section marker.
        let text = String::from_utf8_lossy(&head);
        let mut lines = text.lines().map(str::trim);
        if lines.next() == Some("0") && lines.next() == Some("SECTION") {
            return Format::Dxf;
        }
        Format::Json
    }
}

/// The drawing's loops, classified (the part of reading shared by one outline and all),
/// and the note on the entities that are not outlines: a failure after this carries it
/// too, since it may say why (an outline drawn as text, a region left as a HATCH).
fn read_sheet(
    path: &Path,
    bytes: &[u8],
    format: Format,
    opts: &ImportOptions,
) -> Result<(outer::Sheet, Option<String>)> {
    let fail = |message: String| Error::Format {
        path: path.to_path_buf(),
        message,
    };
    if let Some(t) = opts.chord_tol {
        if !(t.is_finite() && t > 0.0) {
            return Err(fail(format!(
                "the chord tolerance {t} must be finite and > 0"
            )));
        }
    }
    if let Some(u) = &opts.units {
        check_units(u).map_err(fail)?;
    }
    let (layer, units) = (opts.layer.as_deref(), opts.units.as_deref());
    let drawing = match format {
        Format::Dxf => dxf::read(bytes, layer, units).map_err(fail)?,
        Format::Svg => svg::read(bytes, layer, units).map_err(fail)?,
        Format::Json => {
            return Err(fail("is a part file, not a drawing".into()));
        }
    };
    let ignored: Vec<&str> = drawing
        .warnings
        .iter()
        .filter(|w| w.contains("that are not outlines were ignored"))
        .map(String::as_str)
        .collect();
    let note = (!ignored.is_empty()).then(|| ignored.join("; "));
    match outer::Sheet::new(drawing, opts.chord_tol) {
        Ok(sheet) => Ok((sheet, note)),
        Err(m) => Err(with_note(path, m, &note)),
    }
}

/// A failure of reading `path`, with the note on ignored entities after it.
fn with_note(path: &Path, message: String, note: &Option<String>) -> Error {
    let message = match note {
        Some(n) => format!("{message} ({n})"),
        None => message,
    };
    Error::Format {
        path: path.to_path_buf(),
        message,
    }
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "part".into())
}

/// Reads the outline of the DXF or SVG drawing `path` (from its `bytes`).
pub fn read_outline(
    path: &Path,
    bytes: &[u8],
    format: Format,
    opts: &ImportOptions,
) -> Result<Outline> {
    let (sheet, note) = read_sheet(path, bytes, format, opts)?;
    let fail = |m: String| with_note(path, m, &note);
    let o = sheet.choose(opts.loop_choice.as_ref()).map_err(fail)?;
    sheet.outline(o, stem(path), opts.chord_tol).map_err(fail)
}

/// Every outer loop of the drawing as its own outline (a sheet of parts), in drawing
/// order, named `STEM-LABEL` (LABEL: the loop's layer, its entity's handle or id, or its
/// number: [`outer::Sheet::labels`]); `opts.loop_choice` is not used.
pub fn read_outlines(
    path: &Path,
    bytes: &[u8],
    format: Format,
    opts: &ImportOptions,
) -> Result<Vec<Outline>> {
    let (sheet, note) = read_sheet(path, bytes, format, opts)?;
    let fail = |m: String| with_note(path, m, &note);
    let labels = sheet.labels();
    let base = stem(path);
    sheet
        .outer
        .iter()
        .zip(&labels)
        .map(|(&o, label)| {
            let name = if sheet.outer.len() == 1 {
                base.clone()
            } else {
                format!("{base}-{label}")
            };
            let mut outline = sheet.outline(o, name, opts.chord_tol).map_err(fail)?;
            // One part of many: the others are not "unused".
            outline
                .warnings
                .retain(|w| !w.ends_with("of the drawing not used"));
            Ok(outline)
        })
        .collect()
}

/// Reads the file and its outline: the entry for `formcage import`.
pub fn load_outline(path: &Path, opts: &ImportOptions) -> Result<Outline> {
    let bytes = crate::input::read_bytes(path, crate::input::MAX_TEXT_BYTES)?;
    let format = Format::detect(path, &bytes);
    read_outline(path, &bytes, format, opts)
}

/// Reads the file and every outer loop of it: `formcage import --all`.
pub fn load_outlines(path: &Path, opts: &ImportOptions) -> Result<Vec<Outline>> {
    let bytes = crate::input::read_bytes(path, crate::input::MAX_TEXT_BYTES)?;
    let format = Format::detect(path, &bytes);
    read_outlines(path, &bytes, format, opts)
}

/// The outline as a part file: name, units, a description naming the drawing, the entity
/// and the tolerance, and the vertices (shortest round-trip decimals: reading the file
/// back gives the same f64s, so the part file and the drawing give the same part).
pub fn part_json(outline: &Outline, source: &Path) -> String {
    let q = |s: &str| serde_json::to_string(s).expect("a string serialises");
    let num = |v: f64| serde_json::to_string(&v).expect("a finite number serialises");
    let file = source
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let description = format!(
        "imported from {file} ({}), chord tolerance {:e} {}",
        outline.entity, outline.chord_tol, outline.units
    );
    let mut s = format!(
        "{{\n  \"name\": {},\n  \"units\": {},\n  \"description\": {},\n  \"vertices\": [\n",
        q(&outline.name),
        q(&outline.units),
        q(&description)
    );
    for (i, v) in outline.vertices.iter().enumerate() {
        let sep = if i + 1 < outline.vertices.len() {
            ","
        } else {
            ""
        };
        s += &format!("    [{}, {}]{sep}\n", num(v[0]), num(v[1]));
    }
    s += "  ]\n}\n";
    s
}
