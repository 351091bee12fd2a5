//! Row profiles, the host stage shared by the CPU evaluator (cpu.rs) and the GPU one
//! (gpu/evaluator.rs, shaders/eval.wgsl).
//!
//! For one theta row the part is rotated once; `top(u)` (the height at which a finger on
//! the line x = u first touches it from above, object at x = 0) is a piecewise function of
//! u with breakpoints at the vertices (r = 0) or at the ends of the disc-swept pieces
//! (r > 0). A finger at f sees, at cell i, u_i = f - x_i, so each finger's profile becomes a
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
//! Cost per row: O(N log N) to sort the breakpoints, O(N k) for the sweep (k = the most
//! pieces one vertical line meets: 2 for a convex part with point fingers), O(N) slabs per
//! finger. The cells are then swept through the slabs in O(n_x) by the evaluators.

use crate::model::{GridAxes, Gripper, Part};

use super::params::{Prim, Slab, PRIM_ARC_DOWN, PRIM_ARC_UP, PRIM_LINE};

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

/// A piece of the upper envelope in u-space (f64), in the "top" sense.
#[derive(Debug, Clone, Copy)]
enum Piece {
    /// The segment from (u0, y0) to (u1, y0 + slope (u1 - u0)), u0 < u1.
    Line {
        u0: f64,
        y0: f64,
        u1: f64,
        slope: f64,
    },
    /// The upper half of the circle of radius r about (cx, cy).
    Arc { cx: f64, cy: f64 },
}

impl Piece {
    fn range(&self, r: f64) -> (f64, f64) {
        match *self {
            Piece::Line { u0, u1, .. } => (u0, u1),
            Piece::Arc { cx, .. } => (cx - r, cx + r),
        }
    }

    fn at(&self, u: f64, r: f64) -> f64 {
        match *self {
            Piece::Line { u0, y0, slope, .. } => y0 + (u - u0) * slope,
            Piece::Arc { cx, cy } => {
                let w = u - cx;
                cy + (r * r - w * w).max(0.0).sqrt()
            }
        }
    }
}

/// The upper envelope of one side of a rotated part: slab s spans
/// [breaks[s], breaks[s+1]] and holds pieces members[starts[s]..starts[s+1]].
#[derive(Debug, Default, Clone)]
pub struct UProfile {
    pieces: Vec<Piece>,
    breaks: Vec<f64>,
    starts: Vec<u32>,
    members: Vec<u32>,
    r: f64,
    // Sweep scratch, kept to avoid allocating per row.
    order: Vec<u32>,
    ranges: Vec<(f64, f64)>,
    active: Vec<u32>,
    tmp: std::cell::RefCell<Vec<Prim>>,
}

impl UProfile {
    /// Rebuilds the profile as the top of `poly` (already rotated, object at x = 0) swept
    /// by a disc of radius r.
    pub fn build_top(&mut self, poly: &[[f64; 2]], r: f64) {
        self.pieces.clear();
        self.breaks.clear();
        self.starts.clear();
        self.members.clear();
        self.r = r;
        let n = poly.len();
        for k in 0..n {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            if a[0] == b[0] {
                // A vertical edge adds nothing between breakpoints, and at its own x the
                // point value is taken as the max of the neighbouring slabs (see emit).
                continue;
            }
            let (a, b) = if a[0] < b[0] { (a, b) } else { (b, a) };
            if r == 0.0 {
                self.pieces.push(Piece::Line {
                    u0: a[0],
                    y0: a[1],
                    u1: b[0],
                    slope: (b[1] - a[1]) / (b[0] - a[0]),
                });
            } else {
                // The segment offset by r along its upward normal; the arcs at the vertices
                // cover the rest of the capsule's top.
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len = dx.hypot(dy);
                let (nx, ny) = (-dy / len * r, dx / len * r);
                let (u0, u1) = (a[0] + nx, b[0] + nx);
                if u0 < u1 {
                    self.pieces.push(Piece::Line {
                        u0,
                        y0: a[1] + ny,
                        u1,
                        slope: (b[1] - a[1]) / (b[0] - a[0]),
                    });
                }
            }
        }
        if r > 0.0 {
            for p in poly {
                self.pieces.push(Piece::Arc { cx: p[0], cy: p[1] });
            }
        }
        if r == 0.0 {
            // Every piece starts and ends at a vertex, and the vertices of vertical edges
            // are breakpoints too (the part's extent may end on one).
            self.breaks.extend(poly.iter().map(|p| p[0]));
        } else {
            for p in &self.pieces {
                let (lo, hi) = p.range(r);
                self.breaks.push(lo);
                self.breaks.push(hi);
            }
        }
        self.breaks.sort_unstable_by(f64::total_cmp);
        self.breaks.dedup();

        // Sweep the slabs left to right with the set of pieces spanning each.
        self.order.clear();
        self.order.extend(0..self.pieces.len() as u32);
        let pieces = &self.pieces;
        self.ranges.clear();
        self.ranges.extend(pieces.iter().map(|p| p.range(r)));
        let ranges = &self.ranges;
        self.order
            .sort_unstable_by(|&a, &b| ranges[a as usize].0.total_cmp(&ranges[b as usize].0));
        self.active.clear();
        let mut next = 0;
        self.starts.push(0);
        for s in 0..self.breaks.len().saturating_sub(1) {
            let (lo, hi) = (self.breaks[s], self.breaks[s + 1]);
            while next < self.order.len() && ranges[self.order[next] as usize].0 <= lo {
                self.active.push(self.order[next]);
                next += 1;
            }
            self.active.retain(|&p| ranges[p as usize].1 > lo);
            if r == 0.0 {
                // Edges of a simple polygon do not cross, so the edge highest at the
                // slab's middle is highest across the slab.
                let mid = 0.5 * (lo + hi);
                if let Some(&best) = self.active.iter().max_by(|&&a, &&b| {
                    pieces[a as usize]
                        .at(mid, r)
                        .total_cmp(&pieces[b as usize].at(mid, r))
                }) {
                    self.members.push(best);
                }
            } else {
                // Disc-swept pieces of different edges may cross: keep them all.
                self.members.extend_from_slice(&self.active);
            }
            self.starts.push(self.members.len() as u32);
        }
    }

    fn slab_value(&self, s: usize, u: f64) -> f64 {
        let (a, b) = (self.starts[s] as usize, self.starts[s + 1] as usize);
        self.members[a..b]
            .iter()
            .map(|&p| self.pieces[p as usize].at(u, self.r))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The value at a breakpoint: the max of the slabs on either side (top is upper
    /// semicontinuous: a line through a vertex touches it).
    fn point_value(&self, s: usize) -> f64 {
        let u = self.breaks[s];
        let mut v = f64::NEG_INFINITY;
        if s > 0 {
            v = v.max(self.slab_value(s - 1, u));
        }
        if s + 1 < self.breaks.len() {
            v = v.max(self.slab_value(s, u));
        }
        v
    }

    /// The profile's value at u in f64 (a test hook: it must equal reference::top).
    pub fn value(&self, u: f64) -> f64 {
        let b = &self.breaks;
        if b.is_empty() || u < b[0] || u > b[b.len() - 1] {
            return f64::NEG_INFINITY;
        }
        match b.binary_search_by(|x| x.total_cmp(&u)) {
            Ok(s) => self.point_value(s),
            Err(s) => self.slab_value(s - 1, u),
        }
    }

    /// Appends the slabs and primitives a finger on `line` sees along a row of `axes` (the
    /// profile built in the line's frame and unit).
    /// `sign` is +1 for an upper-plate finger (profile = top) and -1 for a lower-plate one
    /// (the profile was built from the part mirrored in y, and its values are negated).
    /// Slabs are in increasing cell index and cover 0..nx exactly.
    pub fn emit(
        &self,
        axes: &GridAxes,
        line: FingerLine,
        sign: f64,
        slabs: &mut Vec<Slab>,
        prims: &mut Vec<Prim>,
    ) {
        let nx = axes.nx();
        let dx = axes.dx();
        let inv_dx = 1.0 / dx;
        // The finger line relative to the local frame's origin, in f64 (a shift of 0 and a
        // unit of 1 leave every bit as it was).
        let f = line.f - line.shift;
        let (unit, inv_unit) = (line.unit, 1.0 / line.unit);
        // The same arithmetic as GridAxes::x, so the samples match the reference's; then
        // the exact change of unit.
        let u = |i: usize| (f - (axes.x_min() + i as f64 * dx)) * inv_unit;
        // Smallest i >= from with u(i) <= b (or < b when strict); u decreases with i.
        let first = |from: usize, b: f64, strict: bool| -> usize {
            let pass = |i: usize| if strict { u(i) < b } else { u(i) <= b };
            // A truncating cast (saturating, NaN to 0) is within one of the answer; the
            // loops below settle it.
            let est = ((f - b * unit - axes.x_min()) * inv_dx) as i64;
            let mut i = est.clamp(from as i64, nx as i64) as usize;
            // One loop with both steps: it runs a step or two, and (unlike two `while`
            // loops) the compiler does not turn it into a 16-wide search that costs more
            // than the whole answer.
            loop {
                if i > from && pass(i - 1) {
                    i -= 1;
                } else if i < nx && !pass(i) {
                    i += 1;
                } else {
                    break i;
                }
            }
        };
        let r = self.r;
        let mut push = |slabs: &mut Vec<Slab>, start: usize, end: usize, ps: &[Prim]| {
            if end > start {
                slabs.push(Slab {
                    start: start as u32,
                    end: end as u32,
                    prim_start: prims.len() as u32,
                    prim_count: ps.len() as u32,
                });
                prims.extend_from_slice(ps);
            }
        };
        let mut tmp = std::mem::take(&mut *self.tmp.borrow_mut());
        let b = &self.breaks;
        let mut cur = 0;
        if !b.is_empty() {
            let m = b.len() - 1;
            let end = first(cur, b[m], false);
            push(slabs, cur, end, &[]);
            cur = end;
            for s in (0..=m).rev() {
                let end = first(cur, b[s], true);
                if end > cur {
                    let v = sign * self.point_value(s);
                    push(
                        slabs,
                        cur,
                        end,
                        &[Prim {
                            kind: PRIM_LINE,
                            a: v as f32,
                            b: 0.0,
                            c: 0.0,
                        }],
                    );
                }
                cur = end;
                if s == 0 {
                    break;
                }
                let end = first(cur, b[s - 1], false);
                if end > cur {
                    tmp.clear();
                    let (ia, ib) = (cur, end - 1);
                    let (ua, ub) = (u(ia), u(ib));
                    let (p0, p1) = (self.starts[s - 1] as usize, self.starts[s] as usize);
                    for &pi in &self.members[p0..p1] {
                        let piece = self.pieces[pi as usize];
                        tmp.push(match piece {
                            Piece::Line { slope, .. } => Prim {
                                kind: PRIM_LINE,
                                a: (sign * piece.at(ua, r)) as f32,
                                b: (-sign * slope * dx * inv_unit) as f32,
                                c: 0.0,
                            },
                            Piece::Arc { cx, cy } => Prim {
                                kind: if sign > 0.0 {
                                    PRIM_ARC_UP
                                } else {
                                    PRIM_ARC_DOWN
                                },
                                a: (sign * cy) as f32,
                                b: (r - (ua - cx)).max(0.0) as f32,
                                c: (r + (ub - cx)).max(0.0) as f32,
                            },
                        });
                    }
                    push(slabs, cur, end, &tmp);
                }
                cur = end;
            }
        }
        push(slabs, cur, nx, &[]);
        tmp.clear();
        *self.tmp.borrow_mut() = tmp;
    }
}

/// The four fingers' slab lists for a band of rows, flattened for upload: row r of the
/// band, finger k, owns slabs[offsets[4 r + k] .. offsets[4 r + k + 1]].
/// All rows of one `RowProfiles` come from one part, so they share its [`Frame`]'s unit.
#[derive(Debug, Clone)]
pub struct RowProfiles {
    pub offsets: Vec<u32>,
    pub slabs: Vec<Slab>,
    pub prims: Vec<Prim>,
    /// The unit of the primitives' values (`Frame::unit`): the evaluators take `EvalParams`
    /// in it (`cpu::params_in`) and multiply their G by it.
    unit: f64,
}

impl Default for RowProfiles {
    fn default() -> Self {
        RowProfiles {
            offsets: Vec::new(),
            slabs: Vec::new(),
            prims: Vec::new(),
            unit: 1.0,
        }
    }
}

/// Reusable per-thread scratch for building rows.
#[derive(Debug, Default)]
pub struct RowScratch {
    rotated: Vec<[f64; 2]>,
    mirrored: Vec<[f64; 2]>,
    top: UProfile,
    bot: UProfile,
}

impl RowProfiles {
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.slabs.clear();
        self.prims.clear();
    }

    /// The unit of the primitives' values (see [`Frame::unit`]).
    pub fn unit(&self) -> f64 {
        self.unit
    }

    /// Appends grid row j (all four fingers).
    pub fn push_row(
        &mut self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        j: usize,
        scratch: &mut RowScratch,
    ) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        let frame = Frame::of(part);
        self.unit = frame.unit;
        let inv_unit = 1.0 / frame.unit;
        let c0 = frame.centre;
        let (s, c) = axes.theta(j).sin_cos();
        scratch.rotated.clear();
        scratch.mirrored.clear();
        for p in part.vertices() {
            // R(theta) (p - c), in the frame's unit.
            let d = [p[0] - c0[0], p[1] - c0[1]];
            let q = [
                (c * d[0] - s * d[1]) * inv_unit,
                (s * d[0] + c * d[1]) * inv_unit,
            ];
            scratch.rotated.push(q);
            scratch.mirrored.push([q[0], -q[1]]);
        }
        let r = gripper.finger_radius() * inv_unit;
        scratch.top.build_top(&scratch.rotated, r);
        scratch.bot.build_top(&scratch.mirrored, r);
        let shift = frame.x_shift(s, c);
        for (k, &f) in gripper.fingers().iter().enumerate() {
            let line = FingerLine {
                f,
                shift,
                unit: frame.unit,
            };
            if k < 2 {
                scratch
                    .top
                    .emit(axes, line, 1.0, &mut self.slabs, &mut self.prims);
            } else {
                scratch
                    .bot
                    .emit(axes, line, -1.0, &mut self.slabs, &mut self.prims);
            }
            self.offsets.push(self.slabs.len() as u32);
        }
    }

    /// Builds rows [j0, j1) in parallel and concatenates them.
    pub fn build(
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        j0: usize,
        j1: usize,
    ) -> RowProfiles {
        use rayon::prelude::*;
        let chunk = ((j1 - j0) / (4 * rayon::current_num_threads()).max(1)).max(1);
        let parts: Vec<RowProfiles> = (j0..j1)
            .collect::<Vec<_>>()
            .par_chunks(chunk)
            .map_init(RowScratch::default, |scratch, rows| {
                let mut rp = RowProfiles::default();
                for &j in rows {
                    rp.push_row(part, gripper, axes, j, scratch);
                }
                rp
            })
            .collect();
        let mut out = RowProfiles {
            unit: Frame::of(part).unit,
            ..RowProfiles::default()
        };
        out.offsets.push(0);
        for p in parts {
            let (sb, pb) = (out.slabs.len() as u32, out.prims.len() as u32);
            out.offsets.extend(p.offsets[1..].iter().map(|o| o + sb));
            out.slabs.extend(p.slabs.iter().map(|s| Slab {
                prim_start: s.prim_start + pb,
                ..*s
            }));
            out.prims.extend_from_slice(&p.prims);
        }
        out
    }

    /// The slabs of band row r, finger k.
    pub fn finger(&self, r: usize, k: usize) -> &[Slab] {
        &self.slabs[self.offsets[4 * r + k] as usize..self.offsets[4 * r + k + 1] as usize]
    }
}
