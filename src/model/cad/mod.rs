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

mod dxf;
pub mod flatten;
mod nesting;
mod svg;

pub use flatten::{Piece, Seg};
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
}

/// What a reader hands over: the pieces, the units, notes.
pub(crate) struct Drawing {
    pub pieces: Vec<Piece>,
    pub units: String,
    pub warnings: Vec<String>,
}

/// Reads the outline of the DXF or SVG drawing `path` (from its `bytes`).
pub fn read_outline(
    path: &Path,
    bytes: &[u8],
    format: Format,
    opts: &ImportOptions,
) -> Result<Outline> {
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
    let drawing = match format {
        Format::Dxf => dxf::read(bytes, opts.layer.as_deref()).map_err(fail)?,
        Format::Svg => svg::read(bytes, opts.layer.as_deref()).map_err(fail)?,
        Format::Json => {
            return Err(fail("is a part file, not a drawing".into()));
        }
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "part".into());
    assemble(drawing, name, opts.chord_tol).map_err(fail)
}

/// Reads the file and its outline: the entry for `formcage import`.
pub fn load_outline(path: &Path, opts: &ImportOptions) -> Result<Outline> {
    let bytes = crate::input::read_bytes(path, crate::input::MAX_TEXT_BYTES)?;
    let format = Format::detect(path, &bytes);
    read_outline(path, &bytes, format, opts)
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

/// A loop: pieces in order, each possibly reversed.
struct Loop {
    parts: Vec<(usize, bool)>,
}

impl Loop {
    fn name(&self, pieces: &[Piece]) -> String {
        let first = &pieces[self.parts[0].0].entity;
        match self.parts.len() {
            1 => first.clone(),
            n => format!("the chain of {n} entities from {first}"),
        }
    }

    /// The loop as a closed polygon (no repeated closing vertex) within `tol`.
    fn flatten(&self, pieces: &[Piece], tol: f64) -> std::result::Result<Vec<[f64; 2]>, String> {
        // Each segment ends at a vertex whatever the tolerance: too many of them is no
        // matter of the tolerance (the message had asked for a larger one on a drawing
        // of straight lines).
        let segments: usize = self.parts.iter().map(|&(i, _)| pieces[i].segs.len()).sum();
        if segments > MAX_VERTICES {
            return Err(format!(
                "{} has {} segments, more than the {} vertices an outline may have whatever the chord tolerance",
                self.name(pieces),
                nesting::thousands(segments),
                nesting::thousands(MAX_VERTICES)
            ));
        }
        let mut out: Vec<[f64; 2]> = Vec::new();
        for &(i, rev) in &self.parts {
            let mut pts = pieces[i].flatten(tol, MAX_VERTICES.saturating_sub(out.len()))?;
            if rev {
                pts.reverse();
            }
            // The piece's first point is the previous piece's last (within the join
            // tolerance): keep one.
            let skip = usize::from(!out.is_empty());
            out.extend_from_slice(&pts[skip..]);
            if out.len() > MAX_VERTICES {
                return Err(too_many(tol));
            }
        }
        // The last point closes onto the first.
        out.pop();
        out.dedup();
        while out.len() > 1 && out[0] == out[out.len() - 1] {
            out.pop();
        }
        Ok(out)
    }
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
    format!("({:.6}, {:.6})", p[0], p[1])
}

/// Joins the pieces into loops, picks the outer one and flattens it.
fn assemble(
    drawing: Drawing,
    name: String,
    chord_tol: Option<f64>,
) -> std::result::Result<Outline, String> {
    let Drawing {
        pieces,
        units,
        mut warnings,
    } = drawing;
    if pieces.is_empty() {
        return Err(
            "no outline in the drawing (no line, arc, circle, polyline, spline or path)".into(),
        );
    }
    // A reader hands over finite points (each names its own fault); a curve computed
    // from finite numbers that is not (an overflowing radius) is named here rather than
    // failing to join its neighbours.
    if let Some(p) = pieces.iter().find(|p| {
        let mut ok = true;
        p.for_each_control_point(|q| ok &= q[0].is_finite() && q[1].is_finite());
        !ok
    }) {
        return Err(format!(
            "{} has a non-finite point (a coordinate, angle or radius out of range)",
            p.entity
        ));
    }
    let size = extent(&pieces);
    if !(size.is_finite() && size > 0.0) {
        return Err(format!(
            "the drawing's extent {size:e} is not a positive finite length"
        ));
    }
    let join = JOIN_TOL * size;
    let loops = join_loops(&pieces, join)?;

    // Classify on polygons flattened at the default tolerance of the whole drawing: fine
    // enough that loops a tolerance apart are told apart.
    let coarse_tol = chord_tol
        .unwrap_or(DEFAULT_CHORD_TOL * size)
        .max(1e-6 * size);
    let polys = loops
        .iter()
        .map(|l| l.flatten(&pieces, coarse_tol))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    for (l, p) in loops.iter().zip(&polys) {
        if p.len() < 3 {
            return Err(format!(
                "{} closes on itself with zero area",
                l.name(&pieces)
            ));
        }
    }
    let n = loops.len();
    let boxes: Vec<_> = polys.iter().map(|p| bbox(p)).collect();
    let pairs = nesting::meeting_pairs(&boxes).map_err(|big| {
        format!(
            "{} loops of {} have bounding boxes across much of the drawing: more than a drawing of one part holds (one outer loop, its holes inside it)",
            nesting::thousands(big),
            nesting::thousands(n)
        )
    })?;
    // inside[a] = the loops that contain loop a.
    let mut inside: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut slabs: Vec<Option<Slabs>> = (0..n).map(|_| None).collect();
    for (a, b) in pairs {
        let sb = slabs[b].get_or_insert_with(|| Slabs::new(&polys[b]));
        match relation(&polys[a], &polys[b], sb) {
            Relation::Inside if box_within(&boxes[a], &boxes[b]) => inside[a].push(b),
            Relation::Inside | Relation::Crossing => {
                let (a, b) = (a.min(b), a.max(b));
                return Err(format!(
                    "{} and {} cross or overlap: the loops of a drawing must be disjoint or nested",
                    loops[a].name(&pieces),
                    loops[b].name(&pieces)
                ));
            }
            Relation::Outside => {}
        }
    }
    let named = |ks: &[usize]| -> String {
        let items: Vec<(String, f64)> = ks
            .iter()
            .map(|&k| (loops[k].name(&pieces), signed_area(&polys[k]).abs()))
            .collect();
        nesting::summary(&items)
    };
    let outer: Vec<usize> = (0..n).filter(|&a| inside[a].is_empty()).collect();
    if outer.len() > 1 {
        return Err(format!(
            "{} disjoint outer loops ({}); a part is one outline: draw one part per file or pick one with --layer",
            nesting::thousands(outer.len()),
            named(&outer)
        ));
    }
    let Some(&o) = outer.first() else {
        return Err("no outer loop (every loop lies inside another)".into());
    };
    let mut ignored = Vec::new();
    let mut holes = Vec::new();
    for a in 0..n {
        match inside[a].len() {
            0 => {}
            1 => {
                ignored.push(loops[a].name(&pieces));
                holes.push(a);
            }
            _ => {
                let hole = inside[a]
                    .iter()
                    .copied()
                    .find(|&b| b != o)
                    .unwrap_or(inside[a][0]);
                return Err(format!(
                    "{} lies inside the hole {} of the outer loop {}: an island in a hole is not part of one outline",
                    loops[a].name(&pieces),
                    loops[hole].name(&pieces),
                    loops[o].name(&pieces)
                ));
            }
        }
    }
    let tol = match chord_tol {
        Some(t) => t,
        None => DEFAULT_CHORD_TOL * crate::model::part::diameter(&polys[o]),
    };
    let mut vertices = loops[o].flatten(&pieces, tol)?;
    if vertices.len() < 3 {
        return Err(format!("{} has zero area", loops[o].name(&pieces)));
    }
    if signed_area(&vertices) < 0.0 {
        vertices.reverse();
        // Keep the loop's first point first.
        vertices.rotate_right(1);
    }
    if !ignored.is_empty() {
        warnings.push(format!(
            "{} inner loop{} ignored (holes; the fingers touch only the outside): {}",
            nesting::thousands(ignored.len()),
            if ignored.len() == 1 { "" } else { "s" },
            named(&holes)
        ));
    }
    Ok(Outline {
        name,
        units,
        vertices,
        entity: loops[o].name(&pieces),
        chord_tol: tol,
        ignored,
        warnings,
    })
}

/// Joins open pieces end to end; closed pieces are loops by themselves. Each end point
/// must meet exactly one other.
fn join_loops(pieces: &[Piece], tol: f64) -> std::result::Result<Vec<Loop>, String> {
    let mut loops = Vec::new();
    // Ends of open pieces: (point, piece, is_end).
    let mut ends: Vec<([f64; 2], usize, bool)> = Vec::new();
    for (i, p) in pieces.iter().enumerate() {
        let (a, b) = (p.start(), p.end());
        if dist(a, b) <= tol {
            loops.push(Loop {
                parts: vec![(i, false)],
            });
        } else {
            ends.push((a, i, false));
            ends.push((b, i, true));
        }
    }
    // For each end the other ends within tol, in the order of a sweep over x (which
    // decides which three entities a message about a branch names), found in a hash of
    // cells of side tol: the ends in the 3 x 3 cells about an end (a sweep alone met every
    // end of a column of vertical lines, which made joining them quadratic).
    let mut order: Vec<usize> = (0..ends.len()).collect();
    order.sort_by(|&a, &b| ends[a].0[0].total_cmp(&ends[b].0[0]));
    let mut rank = vec![0; ends.len()];
    for (k, &a) in order.iter().enumerate() {
        rank[a] = k;
    }
    let cells = EndCells::new(&ends, tol);
    let mut mate: Vec<Option<usize>> = vec![None; ends.len()];
    let mut near = Vec::new();
    for &a in &order {
        near.clear();
        cells.near(ends[a].0, |b| {
            nesting::count(1);
            if rank[b] > rank[a] && dist(ends[a].0, ends[b].0) <= tol {
                near.push(b);
            }
        });
        near.sort_unstable_by_key(|&b| rank[b]);
        for &b in &near {
            for (x, y) in [(a, b), (b, a)] {
                if let Some(other) = mate[x] {
                    if other != y {
                        let e = |i: usize| pieces[ends[i].1].entity.as_str();
                        return Err(format!(
                            "three or more entities meet at {}: {}, {} and {}; an outline is one closed chain",
                            fmt_pt(ends[x].0),
                            e(x),
                            e(other),
                            e(y)
                        ));
                    }
                }
                mate[x] = Some(y);
            }
        }
    }
    if let Some(x) = (0..ends.len()).find(|&x| mate[x].is_none()) {
        return Err(format!(
            "{} {} at {}, where no other entity meets it: the outline is open",
            pieces[ends[x].1].entity,
            if ends[x].2 { "ends" } else { "starts" },
            fmt_pt(ends[x].0)
        ));
    }
    // End index of piece i: 2k is its start, 2k + 1 its end, in `ends` order.
    let mut slot = vec![usize::MAX; pieces.len()];
    for (k, e) in ends.iter().enumerate() {
        if !e.2 {
            slot[e.1] = k;
        }
    }
    let mut used = vec![false; pieces.len()];
    for k in (0..ends.len()).step_by(2) {
        let first = ends[k].1;
        if used[first] {
            continue;
        }
        let mut parts = vec![(first, false)];
        used[first] = true;
        // Walk from the first piece's end.
        let mut at = k + 1;
        loop {
            let m = mate[at].expect("every end has a mate");
            let (piece, is_end) = (ends[m].1, ends[m].2);
            if piece == first {
                break;
            }
            if used[piece] {
                // A piece whose both ends meet pieces of this chain elsewhere: only a
                // branch can do that, and branches were refused above.
                return Err(format!(
                    "{} is joined twice into one chain",
                    pieces[piece].entity
                ));
            }
            used[piece] = true;
            // Entered at its end: walk it backwards and leave from its start.
            parts.push((piece, is_end));
            at = if is_end { slot[piece] } else { slot[piece] + 1 };
        }
        loops.push(Loop { parts });
    }
    Ok(loops)
}

/// The open pieces' ends in cells of side `tol` (from the ends' lower-left corner, so the
/// cell indices stay below 2^21 for a `tol` of 1e-6 of the drawing's extent): every end
/// within `tol` of a point lies in the 3 x 3 cells about the point's cell. Ends more than
/// `tol` apart share a cell at most 4 at a time unless three or more meet at one point
/// (refused at the third), so each lookup is a few comparisons.
struct EndCells {
    lo: [f64; 2],
    tol: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl EndCells {
    fn new(ends: &[([f64; 2], usize, bool)], tol: f64) -> EndCells {
        let mut lo = [f64::INFINITY; 2];
        for e in ends {
            lo = [lo[0].min(e.0[0]), lo[1].min(e.0[1])];
        }
        let mut c = EndCells {
            lo,
            tol,
            cells: std::collections::HashMap::with_capacity(ends.len()),
        };
        for (i, e) in ends.iter().enumerate() {
            let k = c.cell(e.0);
            c.cells.entry(k).or_default().push(i);
        }
        c
    }

    fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        // `as` saturates: a far point only shares an edge cell, never wraps round.
        let k = |d: usize| ((p[d] - self.lo[d]) / self.tol).floor() as i64;
        (k(0), k(1))
    }

    /// Calls `f` with every end in the 3 x 3 cells about p's cell.
    fn near(&self, p: [f64; 2], mut f: impl FnMut(usize)) {
        let (i, j) = self.cell(p);
        for di in -1..=1 {
            for dj in -1..=1 {
                let key = (i.saturating_add(di), j.saturating_add(dj));
                if let Some(v) = self.cells.get(&key) {
                    v.iter().copied().for_each(&mut f);
                }
            }
        }
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

use super::part::bbox;
use nesting::{box_within, relation, Relation, Slabs};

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
