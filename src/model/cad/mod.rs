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
mod dxf_raw;
mod dxf_walk;
mod faults;
pub mod flatten;
mod join;
mod nesting;
mod outer;
mod svg;

pub use dxf_walk::MAX_EXPANDED;
pub use faults::describe as describe_fault;
pub use flatten::{Affine, Piece, Seg};
pub use nesting::comparisons;

/// The default chord tolerance, as a fraction of the outer loop's diameter.
pub const DEFAULT_CHORD_TOL: f64 = 1e-4;

/// End points of two entities closer than this fraction of the drawing's extent (the
/// diagonal of its bounding box) are one point: CAD programs write chains whose ends
/// agree to ~1e-9 of the drawing, and a real gap is far wider.
pub const JOIN_TOL: f64 = 1e-6;

/// The most vertices one outline may be flattened into (a part file of this size is
/// ~50 MiB; the evaluators' cost grows with the vertex count).
pub const MAX_VERTICES: usize = 1_000_000;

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

/// `--loop`: an outer loop of a sheet of parts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LoopChoice {
    /// The one of the largest area.
    Largest,
    /// The N-th (from 1) in the order of the drawing's entities.
    Index(usize),
    /// The one with an entity of this DXF handle (or INSERT handle) or SVG id.
    Named(String),
}

impl LoopChoice {
    /// `largest`, a number N >= 1, `id:TEXT` (a handle or id, even one made of digits),
    /// or any other text as a handle or id.
    pub fn parse(s: &str) -> Result<LoopChoice> {
        let s = s.trim();
        if s.is_empty() {
            return Err(Error::Invalid(
                "the loop choice is empty: give largest, a number from 1, or a DXF handle or SVG id".into(),
            ));
        }
        if s.eq_ignore_ascii_case("largest") {
            return Ok(LoopChoice::Largest);
        }
        if let Some(id) = s.strip_prefix("id:") {
            return Ok(LoopChoice::Named(id.to_string()));
        }
        if s.bytes().all(|b| b.is_ascii_digit()) {
            return match s.parse::<usize>() {
                Ok(n) if n >= 1 => Ok(LoopChoice::Index(n)),
                _ => Err(Error::Invalid(format!(
                    "loop {s}: loops are numbered from 1 (write id:{s} for the handle {s})"
                ))),
            };
        }
        Ok(LoopChoice::Named(s.to_string()))
    }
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

/// An outline read from a drawing: the polygon as used, before [`super::Part`]'s checks.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// The file's stem.
    pub name: String,
    /// The drawing's length unit ("mm", "in", ...; "unitless" when the drawing has none).
    pub units: String,
    /// The outer loop, counter-clockwise, in the drawing's frame (SVG: y up).
    pub vertices: Vec<[f64; 2]>,
    /// The entity (or the first of the chain) the outer loop was made of.
    pub entity: String,
    /// The chord tolerance used.
    pub chord_tol: f64,
    /// The loops ignored (holes), by their entity.
    pub ignored: Vec<String>,
    /// Notes about the drawing (ignored loops and entities, missing units).
    pub warnings: Vec<String>,
    /// The entities of the outer loop, in its order.
    pub sources: Vec<String>,
    /// For each edge (vertex k to k + 1) of `vertices`, its entity in `sources`.
    pub edge_source: Vec<u32>,
}

impl Outline {
    /// The entity edge `k` of the polygon was flattened from.
    pub fn edge_entity(&self, k: usize) -> Option<&str> {
        let i = *self.edge_source.get(k)? as usize;
        self.sources.get(i).map(String::as_str)
    }
}

/// What a reader hands over: the pieces, the units, notes.
pub(crate) struct Drawing {
    pub pieces: Vec<Piece>,
    pub units: String,
    pub warnings: Vec<String>,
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

/// A length for messages: 6 significant digits, no trailing zeros, no exponent between
/// 1e-4 and 1e6.
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-4..1e6).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        format!("{x:.5e}")
    }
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

pub(crate) fn too_many(tol: f64) -> String {
    format!(
        "the chord tolerance {tol:e} makes more than {MAX_VERTICES} vertices; give a larger --chord-tol"
    )
}

/// The diagonal of the bounding box of every piece's control points (curves lie within
/// the hull of theirs).
fn extent(pieces: &[Piece]) -> f64 {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in pieces {
        p.for_each_control_point(|q| {
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        });
    }
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2)).sqrt()
}

fn fmt_pt(p: [f64; 2]) -> String {
    format!("({}, {})", short(p[0]), short(p[1]))
}

fn signed_area(p: &[[f64; 2]]) -> f64 {
    let o = p[0];
    let mut a2 = 0.0;
    for i in 0..p.len() {
        let a = p[i];
        let b = p[(i + 1) % p.len()];
        a2 += (a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1]);
    }
    a2 / 2.0
}
