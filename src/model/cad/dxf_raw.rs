//! What the `dxf` crate does not read, from a text DXF's group codes: every entity of
//! model space and of each block counted by type, so that the entities the crate skips
//! without a trace (HATCH, MPOLYGON, MULTILEADER, TABLE, ..., or any it fails to read)
//! are named in the ignored-entity warning, and the boundary paths of HATCH entities,
//! which are outlines when a drawing holds nothing else (a filled region exported
//! without its lines). A binary DXF gives nothing here: the crate's own entities are all
//! it holds.

use std::collections::{BTreeMap, HashMap};
use std::f64::consts::PI;

use super::dxf_entities::{arc, facing, vertices_to_segs};
use super::flatten::{BSpline, Seg};

/// Records that belong to the entity before them (a POLYLINE's vertices, an INSERT's
/// attributes) or mark a block: not entities of their own.
const SUB_RECORDS: [&str; 5] = ["VERTEX", "SEQEND", "ATTRIB", "BLOCK", "ENDBLK"];

/// One HATCH: its name for messages, layer, and boundary paths (each a list of edges in
/// the hatch's object coordinates, seen from +Z).
#[derive(Debug, Clone)]
pub(crate) struct Hatch {
    pub handle: String,
    pub layer: String,
    pub paths: Vec<Vec<Seg>>,
    /// A path that could not be read, with the reason (reported if the hatch is used).
    pub fault: Option<String>,
}

/// The findings of the scan, by container: `None` is model space, `Some(name)` a block.
#[derive(Debug, Default)]
pub(crate) struct Raw {
    /// The entities by type and their counts (paper space left out).
    pub counts: HashMap<Option<String>, BTreeMap<String, usize>>,
    pub hatches: HashMap<Option<String>, Vec<Hatch>>,
}

/// One entity's group codes: (code, value) in file order, from its type record on.
type Record<'a> = Vec<(i32, &'a str)>;

/// Scans the ENTITIES and BLOCKS sections of a text DXF, one record at a time (only a
/// HATCH's group codes are kept, until it is read).
pub(crate) fn scan(bytes: &[u8]) -> Raw {
    let mut raw = Raw::default();
    // A DXF in a legacy code page is not UTF-8; its group codes and numbers are ASCII.
    let text = String::from_utf8_lossy(bytes);
    let mut lines = text.lines();
    let mut section: Option<String> = None;
    let mut block: Option<String> = None;
    // The record being read: its type and, for some, its pairs.
    let mut kind = String::new();
    let mut rec: Record = Vec::new();
    let mut awaiting_name = false;
    loop {
        let pair = match (lines.next(), lines.next()) {
            (Some(c), Some(v)) => match c.trim().parse::<i32>() {
                Ok(code) => Some((code, v.trim())),
                // Not a text DXF the crate read either: nothing to add.
                Err(_) => return Raw::default(),
            },
            _ => None,
        };
        let at_end = pair.is_none_or(|(c, _)| c == 0);
        if at_end && !kind.is_empty() {
            finish(&mut raw, &kind, &rec, section.as_deref(), &block);
            kind.clear();
            rec.clear();
        }
        let Some((code, value)) = pair else {
            return raw;
        };
        if code == 0 {
            awaiting_name = false;
            match value {
                "SECTION" => {
                    section = None;
                    awaiting_name = true;
                }
                "ENDSEC" => section = None,
                "BLOCK" if section.as_deref() == Some("BLOCKS") => {
                    block = None;
                    awaiting_name = true;
                }
                "ENDBLK" => block = None,
                v if matches!(section.as_deref(), Some("ENTITIES") | Some("BLOCKS")) => {
                    kind = v.to_string();
                    rec.push((0, ""));
                }
                _ => {}
            }
            continue;
        }
        if awaiting_name && code == 2 {
            if section.is_none() {
                section = Some(value.to_string());
            } else {
                block = Some(value.to_string());
            }
            awaiting_name = false;
        } else if !kind.is_empty() && (kind == "HATCH" || code == 67) {
            rec.push((code, value));
        }
    }
}

/// Records one entity of the scan (paper-space ones are not in the drawing's outline).
fn finish(raw: &mut Raw, kind: &str, rec: &Record, section: Option<&str>, block: &Option<String>) {
    let container = if section == Some("ENTITIES") {
        None
    } else {
        block.clone()
    };
    let paper = rec.iter().any(|p| p.0 == 67 && p.1 == "1");
    if paper || SUB_RECORDS.contains(&kind) {
        return;
    }
    // The crate reads both spellings of a line as LINE, the name the walk counts it by.
    let kind = if kind == "3DLINE" { "LINE" } else { kind };
    *raw.counts
        .entry(container.clone())
        .or_default()
        .entry(kind.to_string())
        .or_default() += 1;
    if kind == "HATCH" {
        raw.hatches.entry(container).or_default().push(hatch(rec));
    }
}

fn hatch(rec: &Record) -> Hatch {
    let get = |c: i32| rec.iter().find(|p| p.0 == c).map(|p| p.1);
    let handle = get(5).unwrap_or("").to_string();
    let layer = get(8).unwrap_or("0").to_string();
    let name = if handle.is_empty() {
        "HATCH (no handle)".to_string()
    } else {
        format!("HATCH (handle {handle})")
    };
    let mut h = Hatch {
        handle,
        layer,
        paths: Vec::new(),
        fault: None,
    };
    match boundary(rec, &name) {
        Ok(paths) => h.paths = paths,
        Err(m) => h.fault = Some(m),
    }
    h
}

/// Reads values in order from a record, from a position.
struct Cursor<'a, 'b> {
    rec: &'b Record<'a>,
    at: usize,
    name: &'b str,
}

impl Cursor<'_, '_> {
    /// The value of the next pair with `code` (skipping others; failing at the end).
    fn next(&mut self, code: i32) -> Result<f64, String> {
        while self.at < self.rec.len() {
            let (c, v) = self.rec[self.at];
            self.at += 1;
            if c == code {
                return v.parse::<f64>().map_err(|_| {
                    format!("{} has group code {code} = '{v}', not a number", self.name)
                });
            }
        }
        Err(format!(
            "{} ends before its boundary paths do (group code {code} missing)",
            self.name
        ))
    }

    fn count(&mut self, code: i32) -> Result<usize, String> {
        let n = self.next(code)?;
        if (0.0..=1e7).contains(&n) && n.fract() == 0.0 {
            Ok(n as usize)
        } else {
            Err(format!("{} has a count {n} (group code {code})", self.name))
        }
    }

    /// The value of `code` if the next pair has it.
    fn optional(&mut self, code: i32) -> Option<f64> {
        let (c, v) = *self.rec.get(self.at)?;
        if c == code {
            self.at += 1;
            v.parse().ok()
        } else {
            None
        }
    }

    fn point(&mut self, x: i32) -> Result<[f64; 2], String> {
        let a = self.next(x)?;
        let b = self.next(x + 10)?;
        if a.is_finite() && b.is_finite() {
            Ok([a, b])
        } else {
            Err(format!("{} has a non-finite coordinate", self.name))
        }
    }
}

/// The boundary paths of a HATCH record (group code 91 on), in world coordinates seen
/// from +Z (an extrusion of -Z mirrors x, as for the other entities).
fn boundary(rec: &Record, name: &str) -> Result<Vec<Vec<Seg>>, String> {
    let normal = {
        let v = |c: i32| {
            rec.iter()
                .find(|p| p.0 == c)
                .and_then(|p| p.1.parse::<f64>().ok())
        };
        ::dxf::Vector::new(
            v(210).unwrap_or(0.0),
            v(220).unwrap_or(0.0),
            v(230).unwrap_or(1.0),
        )
    };
    let s = facing(&normal, name)?;
    let Some(start) = rec.iter().position(|p| p.0 == 91) else {
        return Ok(Vec::new());
    };
    let mut cur = Cursor {
        rec,
        at: start,
        name,
    };
    let n = cur.count(91)?;
    let mut paths = Vec::with_capacity(n.min(1024));
    for _ in 0..n {
        let flags = cur.count(92)?;
        let mut segs = if flags & 2 != 0 {
            let has_bulge = cur.next(72)? != 0.0;
            let closed = cur.next(73)? != 0.0;
            let nv = cur.count(93)?;
            let mut v = Vec::with_capacity(nv.min(1 << 16));
            for _ in 0..nv {
                let p = cur.point(10)?;
                let b = if has_bulge {
                    cur.optional(42).unwrap_or(0.0)
                } else {
                    0.0
                };
                v.push((p, b));
            }
            // A boundary polyline is closed whatever its flag says.
            let _ = closed;
            vertices_to_segs(&v, true, s, name)?
        } else {
            let ne = cur.count(93)?;
            let mut segs = Vec::with_capacity(ne.min(1 << 16));
            for _ in 0..ne {
                segs.extend(edge(&mut cur, s)?);
            }
            segs
        };
        segs.retain(|g| !matches!(g, Seg::Line(a, b) if a == b));
        if !segs.is_empty() {
            paths.push(segs);
        }
    }
    Ok(paths)
}

/// One edge of an edge-type boundary path.
fn edge(cur: &mut Cursor, s: f64) -> Result<Option<Seg>, String> {
    let kind = cur.count(72)?;
    let m = |p: [f64; 2]| [s * p[0], p[1]];
    Ok(Some(match kind {
        1 => Seg::Line(m(cur.point(10)?), m(cur.point(11)?)),
        2 => {
            let c = cur.point(10)?;
            let r = cur.next(40)?;
            let (a0, a1) = (cur.next(50)?, cur.next(51)?);
            let ccw = cur.next(73)? != 0.0;
            if !(r.is_finite() && r > 0.0 && a0.is_finite() && a1.is_finite()) {
                return Err(format!(
                    "{} has an arc edge of radius {r}, angles {a0}, {a1}",
                    cur.name
                ));
            }
            // Clockwise edges store 360 - angle: the arc runs counter-clockwise from
            // 360 - a1 to 360 - a0 (its direction does not matter to the outline).
            let (from, to) = if ccw { (a0, a1) } else { (-a1, -a0) };
            let mut sweep = (to - from).rem_euclid(360.0);
            if sweep == 0.0 {
                sweep = 360.0;
            }
            arc(c, r, from.to_radians(), sweep.to_radians(), s)
        }
        3 => {
            let c = cur.point(10)?;
            let major = cur.point(11)?;
            let ratio = cur.next(40)?;
            let (a0, a1) = (cur.next(50)?, cur.next(51)?);
            let ccw = cur.next(73)? != 0.0;
            if !(ratio.is_finite() && ratio > 0.0 && a0.is_finite() && a1.is_finite()) {
                return Err(format!("{} has a degenerate ellipse edge", cur.name));
            }
            let (from, to) = if ccw { (a0, a1) } else { (-a1, -a0) };
            let mut sweep = (to - from).rem_euclid(360.0);
            if sweep == 0.0 {
                sweep = 360.0;
            }
            let minor = [-ratio * major[1], ratio * major[0]];
            let e = Seg::Ellipse {
                c,
                major,
                minor,
                t0: from.to_radians(),
                sweep: sweep.to_radians().min(2.0 * PI),
            };
            if s < 0.0 {
                e.mapped(&super::flatten::Affine {
                    m: [[-1.0, 0.0], [0.0, 1.0]],
                    t: [0.0, 0.0],
                })
            } else {
                e
            }
        }
        4 => {
            let degree = cur.count(94)?;
            let rational = cur.next(73)? != 0.0;
            let _periodic = cur.next(74)?;
            let nk = cur.count(95)?;
            let nc = cur.count(96)?;
            let knots = (0..nk)
                .map(|_| cur.next(40))
                .collect::<Result<Vec<_>, _>>()?;
            let mut ctrl = Vec::with_capacity(nc.min(1 << 16));
            let mut weights = Vec::new();
            for _ in 0..nc {
                ctrl.push(m(cur.point(10)?));
                if rational {
                    weights.push(cur.optional(42).unwrap_or(1.0));
                }
            }
            let b = BSpline::new(degree, knots, ctrl, weights)
                .map_err(|e| format!("{} has a spline edge that {e}", cur.name))?;
            Seg::Spline(b)
        }
        k => return Err(format!("{} has an edge of unknown type {k}", cur.name)),
    }))
}
