//! Row profiles, the host stage shared by the CPU evaluator (cpu.rs) and the GPU one
//! (gpu/evaluator.rs, shaders/eval.wgsl).
//!
//! For one theta row the part is rotated once; `top(u)` (the height at which a finger on
//! the line x = u first touches it from above, object at x = 0) is a piecewise function of
//! u with breakpoints at the vertices (r = 0) or at the ends of the disc-swept arcs and
//! offset edges (r > 0). A finger at f sees, at cell i, u_i = f - x_i, so each finger's profile becomes a
//! list of slabs in cell-index space, each with its primitives anchored at the slab so that
//! an f32 evaluation keeps the accuracy of these f64 values (a steep edge changes by at
//! most its own height inside a slab; an arc near its vertical tangent is written as a
//! product of two non-negative terms that are each exact near zero).
//!
//! The profiles are built in a frame local to the part ([`Frame`]), so that their f32
//! values do not depend on where the part was drawn or how large it is:
//!
//! - *Centre.* A pose maps p to R(theta) p + (x, 0) = R(theta) (p - c) + R(theta) c + (x, 0).
//!   The y component of R(theta) c moves both plates' touch heights alike and leaves G
//!   unchanged (docs/model.md section 2); its x component only shifts the pose. So a row is
//!   built from the small vectors R(theta) (p - c), and its finger lines are
//!   u_i = f - (R(theta) c).x - x_i, all in f64 before anything becomes f32. Without it a
//!   part drawn 1e9 from its origin (`--origin file`) has f32 heights of 1e9 and G in steps
//!   of 64.
//! - *Unit.* Outside sizes of 2^-30 .. 2^30 every length is divided by a power of two near
//!   the part's size (exact in binary floating point), so the f32 squares of the disc
//!   primitives neither overflow nor underflow; the evaluators multiply G back.
//!
//! *The envelope.* A row's point-finger top is the concatenation of its pockets' envelopes
//! on the upper convex hull, each cut to its lid's span ([`UProfile::build_top_hull`]);
//! disc fingers sweep that top by the disc ([`UProfile::dilate`]). Every slab holds one
//! member. The reasoning and the costs: docs/architecture.md section 4 (`eval/cpu.rs`);
//! the figures: BENCHMARKS.md.

mod dilate;
mod emit;
mod envelope;
mod levels;
mod rows;

pub use envelope::Turning;
pub use rows::{RowProfiles, RowScratch};

use crate::model::Part;

use super::params::Prim;
use dilate::Capsule;
use levels::Level;

/// The frame a part's row profiles are built in (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The point c of the part's frame the rows are built about: the centre of the part's
    /// bounding box when the origin lies farther from it than the part's size, else the
    /// origin itself (a centred part has nothing to gain, and keeps its arithmetic bit for
    /// bit).
    pub centre: [f64; 2],
    /// The length unit of the profiles, of `EvalParams` and of G inside the evaluators: 1
    /// for parts of size 2^-30 .. 2^30 (f32 holds their squares), else the power of two
    /// nearest the size.
    pub unit: f64,
}

impl Frame {
    /// The frame for `part`.
    pub fn of(part: &Part) -> Frame {
        let size = super::part_size(part);
        let (lo, hi) = part.vertices().iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        let mid = [0.5 * lo[0] + 0.5 * hi[0], 0.5 * lo[1] + 0.5 * hi[1]];
        let centre = if mid[0].hypot(mid[1]) > size {
            mid
        } else {
            [0.0, 0.0]
        };
        let k = size.log2().round();
        let unit = if k.abs() <= 30.0 { 1.0 } else { k.exp2() };
        Frame { centre, unit }
    }

    /// (R(theta) c).x: how far the local frame's rows are shifted in x at angle theta.
    pub fn x_shift(&self, sin: f64, cos: f64) -> f64 {
        cos * self.centre[0] - sin * self.centre[1]
    }
}

/// A finger's line x = f seen from a row built in a [`Frame`]: cell i lies at
/// u_i = (f - shift - x_i) / unit in the profile's coordinates.
#[derive(Debug, Clone, Copy)]
pub struct FingerLine {
    /// The finger's abscissa.
    pub f: f64,
    /// The row's [`Frame::x_shift`].
    pub shift: f64,
    /// The frame's unit.
    pub unit: f64,
}

/// What every row of a part shares: its [`Frame`] and its convex hull (turning and
/// mirroring keep the hull's vertices, so it is found once: the point-finger rows build
/// their envelopes pocket by pocket on it, [`UProfile::build_top_hull`]).
#[derive(Debug, Clone)]
pub struct RowSetup {
    /// The frame the rows are built in.
    pub frame: Frame,
    /// The hull's vertices, indices into the part's vertices, increasing.
    hull: Vec<u32>,
}

impl RowSetup {
    /// The setup for `part`: O(N log N), once per grid (or tile).
    pub fn of(part: &Part) -> RowSetup {
        let mut hull: Vec<u32> = crate::model::polygon::hull_indices(part.vertices())
            .into_iter()
            .map(|k| k as u32)
            .collect();
        // A stored part is simple and counter-clockwise, so its hull's vertices come in the
        // boundary's order; were they not, the rows would keep the whole-boundary envelope.
        if !hull.windows(2).all(|w| w[0] < w[1]) {
            hull.clear();
        }
        RowSetup {
            frame: Frame::of(part),
            hull,
        }
    }
}

/// A piece of the upper envelope in u-space (f64), in the "top" sense.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    /// The line through (u0, y0) with this slope (a segment: its span is its leaf's, or
    /// the slab's that holds it).
    Line { u0: f64, y0: f64, slope: f64 },
    /// The upper half of the circle of radius r about (cx, cy).
    Arc { cx: f64, cy: f64 },
}

impl Piece {
    #[inline]
    fn at(&self, u: f64, r: f64) -> f64 {
        match *self {
            Piece::Line { u0, y0, slope, .. } => y0 + (u - u0) * slope,
            Piece::Arc { cx, cy } => {
                let w = u - cx;
                cy + (r * r - w * w).max(0.0).sqrt()
            }
        }
    }

    /// The value for the dominance tests: arcs as sqrt((r - w)(r + w)), which keeps its
    /// precision near the vertical tangents where r^2 - w^2 cancels.
    #[inline]
    fn at_precise(&self, u: f64, r: f64) -> f64 {
        match *self {
            Piece::Line { .. } => self.at(u, r),
            Piece::Arc { cx, cy } => {
                let w = u - cx;
                cy + ((r - w) * (r + w)).max(0.0).sqrt()
            }
        }
    }
}

/// The upper envelope of one side of a rotated part: slab s spans
/// [breaks[s], breaks[s+1]] and holds pieces members[starts[s]..starts[s+1]].
#[derive(Debug, Default, Clone)]
pub struct UProfile {
    /// r > 0: the pieces.
    pieces: Vec<Piece>,
    /// r = 0: the pieces, each edge's line as (u0, y0, slope) (all that a point finger's
    /// piece needs: [`UProfile::piece`]), and after them one more at minus infinity that
    /// a gap is read as in the merges (`higher`).
    lines: Vec<[f64; 3]>,
    /// r = 0: scratch, the sign of each edge's dx.
    signs: Vec<i8>,
    breaks: Vec<f64>,
    starts: Vec<u32>,
    members: Vec<u32>,
    r: f64,
    // Divide-and-conquer scratch (two levels, used in turn), kept to avoid allocating
    // per row.
    levels: [Level; 2],
    /// Disc fingers: the capsules of the point-finger top's stretches and the envelope's
    /// stack of (capsule, where it begins) (`dilate`).
    caps: Vec<Capsule>,
    stack: Vec<(u32, f64)>,
    /// The leaves of the last divide and conquer (`build_top_turning`), for tests and
    /// measurements; 0 after `build_top_hull`.
    leaves: usize,
    tmp: std::cell::RefCell<Vec<Prim>>,
}
