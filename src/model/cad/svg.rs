//! SVG drawings (through `usvg`): every path, rect, circle, ellipse, polygon and line,
//! with its transforms, its `use` copies and the viewBox applied by usvg, becomes pieces
//! (one per subpath) in mm or inches, y up from the page's lower-left corner. usvg hands over lines and Beziers: it turns an
//! elliptical arc into cubics within 0.1 user unit or 2.7e-4 of its radius (four per turn
//! at least), and keeps coordinates in f32 (~6e-8 of their magnitude).

use std::collections::BTreeMap;

use usvg::tiny_skia_path::PathSegment;
use usvg::{Node, Transform};

use super::flatten::{Piece, Seg};
use super::outline::Drawing;

/// CSS pixels per inch, as usvg resolves lengths.
const PX_PER_IN: f64 = 96.0;

/// The output unit and its size in CSS px, from the root's `width` (its unit: mm, cm or
/// Q read as mm; in, pt or pc as inches; px or none as mm at 96 px per inch).
fn units(
    doc: &usvg::roxmltree::Document,
    units_override: Option<&str>,
) -> Result<(String, f64, Option<String>), String> {
    let root = doc.root_element();
    if root.tag_name().name() != "svg" {
        return Err(format!(
            "not an SVG drawing: the root element is <{}>",
            root.tag_name().name()
        ));
    }
    check_view_box(root.attribute("viewBox"))?;
    check_finite(doc)?;
    let width = root.attribute("width").unwrap_or("").trim();
    let unit: String = width
        .trim_start_matches(|c: char| c.is_ascii_digit() || "+-.eE".contains(c))
        .trim()
        .to_ascii_lowercase();
    let mm = ("mm".to_string(), PX_PER_IN / 25.4, None);
    Ok(match unit.as_str() {
        "mm" | "cm" | "q" => mm,
        "in" | "pt" | "pc" => ("in".to_string(), PX_PER_IN, None),
        "px" => mm,
        // No length unit: one user unit is one of the override's units.
        _ if units_override.is_some() => (units_override.unwrap_or("mm").to_string(), 1.0, None),
        _ => (
            mm.0,
            mm.1,
            Some(format!(
                "the SVG's width {:?} has no length unit: its user units are read as px (96 per inch) and given in mm; write width and height in mm or in to have the drawing's own units, or give the unit of one user unit with --units",
                width
            )),
        ),
    })
}

/// Refuses a viewBox that is not four finite numbers with a positive width and height
/// (SVG disables the rendering of an element whose viewBox has a zero size; usvg drew the
/// drawing without it).
fn check_view_box(v: Option<&str>) -> Result<(), String> {
    let Some(v) = v else {
        return Ok(());
    };
    let nums: Vec<Option<f64>> = v
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| t.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    match nums[..] {
        [Some(_), Some(_), Some(w), Some(h)] if w > 0.0 && h > 0.0 => Ok(()),
        _ => Err(format!(
            "the viewBox \"{v}\" is not four finite numbers with a positive width and height"
        )),
    }
}

/// The attributes that hold an element's geometry.
const GEOMETRY: [&str; 13] = [
    "d", "points", "x", "y", "x1", "y1", "x2", "y2", "cx", "cy", "r", "rx", "ry",
];

/// Refuses an element whose geometry holds a number that is not finite in usvg's f32
/// (NaN, inf, or beyond 3.4e38): usvg drops such a path silently, which would leave the
/// drawing with "no outline" or an open one. Path data has no command letter that spells "nan" or
/// "inf", so those are found as text; numbers with an exponent are parsed.
fn check_finite(doc: &usvg::roxmltree::Document) -> Result<(), String> {
    for node in doc.descendants().filter(|n| n.is_element()) {
        for attr in GEOMETRY {
            let Some(v) = node.attribute(attr) else {
                continue;
            };
            let lower = v.to_ascii_lowercase();
            let bad = lower.contains("nan")
                || lower.contains("inf")
                || lower
                    .split(|c: char| !(c.is_ascii_digit() || ".eE+-".contains(c)))
                    .filter(|t| t.contains(['e', 'E']))
                    .filter_map(|t| t.parse::<f64>().ok())
                    .any(|x| !(x.abs() <= f32::MAX as f64));
            if bad {
                let id = node
                    .attribute("id")
                    .map_or_else(String::new, |i| format!(" id=\"{i}\""));
                let shown: String = v.chars().take(60).collect();
                return Err(format!(
                    "<{}{id}> has a non-finite coordinate in {attr}=\"{shown}\"",
                    node.tag_name().name()
                ));
            }
        }
    }
    Ok(())
}

/// A point of the path in the page's frame: from its lower-left corner, y up, in the
/// output unit. SVG's y points down from the top: flipped, the part reads as drawn.
fn map(t: &Transform, p: usvg::tiny_skia_path::Point, page: &Page) -> [f64; 2] {
    let (x, y) = (p.x as f64, p.y as f64);
    let gx = t.sx as f64 * x + t.kx as f64 * y + t.tx as f64;
    let gy = t.ky as f64 * x + t.sy as f64 * y + t.ty as f64;
    // (+ 0.0 turns -0 into 0 for the messages.)
    [gx / page.scale + 0.0, (page.height - gy) / page.scale + 0.0]
}

/// The page: px per output unit, and its height in px.
struct Page {
    scale: f64,
    height: f64,
}

struct Walk<'a> {
    layer: Option<&'a str>,
    page: Page,
    count: usize,
    found_layer: bool,
    pieces: Vec<Piece>,
    invalid: Option<String>,
    /// The names of the shapes that had no id, by the index in their given id.
    anonymous: Vec<String>,
}

impl Walk<'_> {
    fn group(&mut self, g: &usvg::Group, in_layer: bool) {
        for node in g.children() {
            match node {
                Node::Group(c) => {
                    let hit = self.layer.is_some_and(|l| l == c.id());
                    self.found_layer |= hit;
                    self.group(c, in_layer || hit);
                }
                Node::Path(p) => {
                    self.count += 1;
                    let hit = self.layer.is_some_and(|l| l == p.id());
                    self.found_layer |= hit;
                    if p.is_visible() && (self.layer.is_none() || in_layer || hit) {
                        self.path(p);
                    }
                }
                Node::Image(_) | Node::Text(_) => {}
            }
        }
    }

    fn path(&mut self, p: &usvg::Path) {
        // usvg has made every shape a path; the id is the element's own.
        let anon = p
            .id()
            .strip_prefix(ANON)
            .and_then(|k| k.parse::<usize>().ok())
            .and_then(|k| self.anonymous.get(k));
        let (name, id) = match anon {
            Some(a) => (a.clone(), String::new()),
            None if p.id().is_empty() => (format!("shape {} (no id)", self.count), String::new()),
            None => (format!("element id=\"{}\"", p.id()), p.id().to_string()),
        };
        let t = p.abs_transform();
        let s = &self.page;
        // Subpaths, closed or not: joining decides (an open one may meet another's end).
        let mut subpaths: Vec<Vec<Seg>> = Vec::new();
        let mut cur: Vec<Seg> = Vec::new();
        let mut start = [0.0; 2];
        let mut at = [0.0; 2];
        let flush = |cur: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>| {
            if !cur.is_empty() {
                out.push(std::mem::take(cur));
            }
        };
        for seg in p.data().segments() {
            match seg {
                PathSegment::MoveTo(q) => {
                    flush(&mut cur, &mut subpaths);
                    start = map(&t, q, s);
                    at = start;
                }
                PathSegment::LineTo(q) => {
                    let q = map(&t, q, s);
                    if q != at {
                        cur.push(Seg::Line(at, q));
                    }
                    at = q;
                }
                PathSegment::QuadTo(a, q) => {
                    let q = map(&t, q, s);
                    cur.push(Seg::Quad([at, map(&t, a, s), q]));
                    at = q;
                }
                PathSegment::CubicTo(a, b, q) => {
                    let q = map(&t, q, s);
                    cur.push(Seg::Cubic([at, map(&t, a, s), map(&t, b, s), q]));
                    at = q;
                }
                PathSegment::Close => {
                    if at != start {
                        cur.push(Seg::Line(at, start));
                    }
                    at = start;
                }
            }
        }
        flush(&mut cur, &mut subpaths);
        let many = subpaths.len() > 1;
        for (k, segs) in subpaths.into_iter().enumerate() {
            if segs.iter().any(|s| !finite(s)) {
                self.invalid = Some(format!("{name} has a non-finite coordinate"));
                return;
            }
            let entity = if many {
                format!("{name} subpath {}", k + 1)
            } else {
                name.clone()
            };
            self.pieces.push(Piece {
                entity,
                segs,
                ids: if id.is_empty() {
                    Vec::new()
                } else {
                    vec![id.clone()]
                },
                layer: String::new(),
            });
        }
    }
}

fn finite(s: &Seg) -> bool {
    let ok = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    match s {
        Seg::Line(a, b) => ok(a) && ok(b),
        Seg::Quad(p) => p.iter().all(ok),
        Seg::Cubic(p) => p.iter().all(ok),
        _ => true,
    }
}

/// The prefix of the ids given to shapes that have none, so that usvg's paths can be
/// traced back to their element.
const ANON: &str = "formcage-shape-";

/// What the document holds besides what usvg hands over: the shape elements without an
/// id (named by their element and place), and the text and image elements (ignored).
struct Annotated {
    text: String,
    anonymous: Vec<String>,
    ignored: Vec<(String, usize)>,
}

const SHAPES: [&str; 7] = [
    "path", "rect", "circle", "ellipse", "line", "polyline", "polygon",
];

/// Line and column (1-based, columns in characters, as roxmltree counts them) of byte
/// offsets asked in increasing order, in one pass over the text: `text_pos_at` scans
/// from the start of the document at every call.
struct TextCursor<'a> {
    text: &'a str,
    pos: usize,
    row: u32,
    col: u32,
}

impl<'a> TextCursor<'a> {
    fn new(text: &'a str) -> Self {
        TextCursor {
            text,
            pos: 0,
            row: 1,
            col: 1,
        }
    }

    /// The position of byte offset `at`, not before the last one asked.
    fn at(&mut self, at: usize) -> (u32, u32) {
        debug_assert!(at >= self.pos, "offsets must increase");
        for c in self.text[self.pos..at].chars() {
            if c == '\n' {
                self.row += 1;
                self.col = 1;
            } else {
                self.col += 1;
            }
        }
        self.pos = at;
        (self.row, self.col)
    }
}

/// Gives every shape element without an id the id `ANON` + k (k its index in
/// `anonymous`, which names it as `<rect> at line 12, column 5`), and counts the
/// `<text>` and `<image>` elements outside `<defs>` (within the `layer` group or element,
/// when one is given).
fn annotate(text: &str, doc: &usvg::roxmltree::Document, layer: Option<&str>) -> Annotated {
    let mut inserts: Vec<usize> = Vec::new();
    let mut anonymous = Vec::new();
    let mut ignored: BTreeMap<&str, usize> = BTreeMap::new();
    let mut cursor = TextCursor::new(text);
    for node in doc.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        let in_defs = node
            .ancestors()
            .any(|a| a.is_element() && a.tag_name().name() == "defs");
        let in_layer = layer.is_none_or(|l| {
            node.ancestors()
                .any(|a| a.is_element() && a.attribute("id") == Some(l))
        });
        if matches!(tag, "text" | "image") && !in_defs && in_layer {
            *ignored.entry(tag).or_default() += 1;
        }
        if !SHAPES.contains(&tag) || node.attribute("id").is_some() {
            continue;
        }
        let start = node.range().start;
        // After "<" and the (possibly prefixed) name.
        let name_len = text[start + 1..]
            .find(|c: char| c.is_whitespace() || c == '/' || c == '>')
            .unwrap_or(0);
        let (row, col) = cursor.at(start);
        anonymous.push(format!("<{tag}> at line {row}, column {col} (no id)"));
        inserts.push(start + 1 + name_len);
    }
    // One pass over the text: inserting in place would move the rest of the text once
    // per anonymous shape.
    let mut out = String::with_capacity(text.len() + 16 * inserts.len());
    let mut from = 0;
    for (k, &at) in inserts.iter().enumerate() {
        out.push_str(&text[from..at]);
        out.push_str(&format!(" id=\"{ANON}{k}\""));
        from = at;
    }
    out.push_str(&text[from..]);
    Annotated {
        text: out,
        anonymous,
        ignored: ignored
            .into_iter()
            .map(|(k, n)| (format!("<{k}>"), n))
            .collect(),
    }
}

pub(crate) fn read(
    bytes: &[u8],
    layer: Option<&str>,
    units_override: Option<&str>,
) -> Result<Drawing, String> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| format!("is not UTF-8 text (byte {})", e.valid_up_to()))?;
    let opt = usvg::roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = usvg::roxmltree::Document::parse_with_options(text, opt)
        .map_err(|e| format!("not an SVG drawing: {e}"))?;
    let (unit, px_per_unit, note) = units(&doc, units_override)?;
    if let Some(o) = units_override {
        if note.is_none() && o != unit {
            return Err(format!(
                "the drawing's units are {unit} (its width); the units override ({o}) applies only to drawings without a length unit"
            ));
        }
    }
    let annotated = annotate(text, &doc, layer);
    drop(doc);
    let tree = usvg::Tree::from_str(&annotated.text, &usvg::Options::default())
        .map_err(|e| format!("not an SVG drawing: {e}"))?;
    let mut walk = Walk {
        layer,
        page: Page {
            scale: px_per_unit,
            height: tree.size().height() as f64,
        },
        count: 0,
        found_layer: false,
        pieces: Vec::new(),
        invalid: None,
        anonymous: Vec::new(),
    };
    walk.anonymous = annotated.anonymous;
    walk.group(tree.root(), false);
    if let Some(m) = walk.invalid {
        return Err(m);
    }
    let mut warnings: Vec<String> = note.into_iter().collect();
    if !annotated.ignored.is_empty() {
        let list: Vec<String> = annotated
            .ignored
            .iter()
            .map(|(k, n)| format!("{n} {k}"))
            .collect();
        warnings.push(format!(
            "elements that are not outlines were ignored: {} (convert text to paths to use it)",
            list.join(", ")
        ));
    }
    if let Some(l) = layer {
        if !walk.found_layer {
            return Err(format!("no group or path with id '{l}' (--layer)"));
        }
    }
    Ok(Drawing {
        pieces: walk.pieces,
        units: unit,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-pass cursor gives roxmltree's own positions, multi-byte characters and
    /// several lines included.
    #[test]
    fn text_cursor_agrees_with_roxmltree() {
        let text = "<svg xmlns=\"http://www.w3.org/2000/svg\">\n  <rect/><!-- é ü -->  <circle r=\"1\"/>\n\n\t<path d=\"M0 0\"/><g><line/></g>\n</svg>";
        let doc = usvg::roxmltree::Document::parse(text).unwrap();
        let mut cursor = TextCursor::new(text);
        let mut seen = 0;
        for node in doc.descendants().filter(|n| n.is_element()) {
            let start = node.range().start;
            let want = doc.text_pos_at(start);
            assert_eq!(
                cursor.at(start),
                (want.row, want.col),
                "{:?}",
                node.tag_name()
            );
            seen += 1;
        }
        assert_eq!(seen, 6);
    }
}
