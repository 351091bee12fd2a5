//! What the readers and the loop finding share: the [`Drawing`] a reader hands over, the
//! [`Outline`] read from it, the loop choice of a sheet of parts, the join and chord
//! tolerances, and the small helpers of their messages and areas.

use super::flatten::Piece;
use crate::error::{Error, Result};

/// The default chord tolerance, as a fraction of the outer loop's diameter.
pub const DEFAULT_CHORD_TOL: f64 = 1e-4;

/// End points of two entities closer than this fraction of the drawing's extent (the
/// diagonal of its bounding box) are one point: CAD programs write chains whose ends
/// agree to ~1e-9 of the drawing, and a real gap is far wider.
pub const JOIN_TOL: f64 = 1e-6;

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

/// An outline read from a drawing: the polygon as used, before [`crate::model::Part`]'s checks.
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

/// The diagonal of the bounding box of every piece's control points (curves lie within
/// the hull of theirs).
pub(super) fn extent(pieces: &[Piece]) -> f64 {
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

/// A point for messages: its coordinates by [`short`].
pub(super) fn fmt_pt(p: [f64; 2]) -> String {
    format!("({}, {})", short(p[0]), short(p[1]))
}

/// The signed area of a polygon (positive counter-clockwise).
pub(super) fn signed_area(p: &[[f64; 2]]) -> f64 {
    let o = p[0];
    let mut a2 = 0.0;
    for i in 0..p.len() {
        let a = p[i];
        let b = p[(i + 1) % p.len()];
        a2 += (a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1]);
    }
    a2 / 2.0
}
