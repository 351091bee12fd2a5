//! Reading a profile: its values (a test hook) and the slabs a finger sees along a row.

use crate::model::GridAxes;

use super::super::params::{Prim, Slab, PRIM_ARC_DOWN, PRIM_ARC_UP, PRIM_LINE};
use super::{FingerLine, Piece, UProfile};

/// No slab (the run before the first, or after a point value).
const NONE_SLAB: usize = usize::MAX;

impl UProfile {
    /// The leaves the last [`build_top`](Self::build_top) or
    /// [`build_top_turning`](Self::build_top_turning) merged (0 after
    /// [`build_top_hull`](Self::build_top_hull), whose pockets are enveloped on their own):
    /// the point top's x-monotone chains (for discs too: the disc's top is swept from it).
    pub fn leaf_count(&self) -> usize {
        self.leaves
    }

    /// The number of slabs (intervals between breakpoints).
    pub fn slab_count(&self) -> usize {
        self.breaks.len().saturating_sub(1)
    }

    /// The most members any slab holds (what each cell of that slab evaluates).
    pub fn max_members(&self) -> usize {
        self.starts
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }

    fn slab_value(&self, s: usize, u: f64) -> f64 {
        let (a, b) = (self.starts[s] as usize, self.starts[s + 1] as usize);
        self.members[a..b]
            .iter()
            .map(|&p| self.piece(p).at(u, self.r))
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
    /// profile built in the line's frame and unit): the runs of [`runs`](Self::runs), one
    /// slab each. Slabs are in increasing cell index and cover 0..nx exactly.
    pub fn emit(
        &self,
        axes: &GridAxes,
        line: FingerLine,
        sign: f64,
        slabs: &mut Vec<Slab>,
        prims: &mut Vec<Prim>,
    ) {
        self.runs(axes, line, sign, |start, end, ps| {
            slabs.push(Slab {
                start: start as u32,
                end: end as u32,
                prim_start: prims.len() as u32,
                prim_count: ps.len() as u32,
            });
            // (A push per primitive: runs hold one or two, and `extend_from_slice` called
            // memcpy for each, a tenth of a many-vertex row's time.)
            for &p in ps {
                prims.push(p);
            }
        });
    }

    /// Calls `run(start, end, prims)` for each run of cells start..end (start < end, in
    /// increasing order, covering 0..nx exactly) in which a finger on `line` sees one
    /// slab of the profile, with the primitives anchored at the run (what a [`Slab`] of
    /// [`emit`](Self::emit) holds; none where the finger misses).
    /// `sign` is +1 for an upper-plate finger (profile = top) and -1 for a lower-plate one
    /// (the profile was built from the part mirrored in y, and its values are negated).
    pub fn runs(
        &self,
        axes: &GridAxes,
        line: FingerLine,
        sign: f64,
        mut run: impl FnMut(usize, usize, &[Prim]),
    ) {
        let cells = Cells::new(axes, line);
        let (nx, dx, inv_unit) = (cells.nx, cells.dx, cells.inv_unit);
        let u = |i: usize| cells.u(i);
        let first = |from: usize, b: f64, strict: bool| cells.first(from, b, strict);
        let mut push = |start: usize, end: usize, ps: &[Prim]| {
            if end > start {
                run(start, end, ps);
            }
        };
        let mut tmp = std::mem::take(&mut *self.tmp.borrow_mut());
        let b = &self.breaks;
        let mut cur = 0;
        if !b.is_empty() {
            // Cells before the profile's right end: the finger misses.
            let end = first(cur, b[b.len() - 1], false);
            push(cur, end, &[]);
            cur = end;
            // Walk the cells (u decreasing) rather than the breakpoints: from the slab of
            // one run of cells, the next run's breakpoint is found by a galloping search,
            // so a profile with far more breakpoints than cells costs O(n_x log) per finger,
            // and one with few costs O(breakpoints).
            // Invariant: u(cur) <= b[s].
            let mut s = b.len() - 1;
            while cur < nx {
                let uc = u(cur);
                // The smallest t <= s with b[t] >= uc.
                let t = gallop_down(b, s, uc);
                s = t;
                if b[t] == uc {
                    // Cells exactly on a breakpoint: its point value.
                    let end = first(cur, b[t], true);
                    let v = sign * self.point_value(t);
                    push(
                        cur,
                        end,
                        &[Prim {
                            kind: PRIM_LINE,
                            a: v as f32,
                            b: 0.0,
                            c: 0.0,
                        }],
                    );
                    cur = end;
                    continue;
                }
                if t == 0 {
                    // Past the profile's left end.
                    break;
                }
                // Cells inside slab t - 1, up to its left breakpoint.
                let end = first(cur, b[t - 1], false);
                self.slab_prims(t - 1, (u(cur), u(end - 1)), sign, (dx, inv_unit), &mut tmp);
                push(cur, end, &tmp);
                cur = end;
                s = t - 1;
            }
        }
        push(cur, nx, &[]);
        tmp.clear();
        *self.tmp.borrow_mut() = tmp;
    }

    /// The primitives of slab `slab` for a run of cells whose first and last cells are at
    /// u = ua and ub, anchored at the first (`inv_unit`: one over the unit of the slope),
    /// into `tmp`.
    fn slab_prims(
        &self,
        slab: usize,
        (ua, ub): (f64, f64),
        sign: f64,
        (dx, inv_unit): (f64, f64),
        tmp: &mut Vec<Prim>,
    ) {
        tmp.clear();
        let r = self.r;
        let (p0, p1) = (self.starts[slab] as usize, self.starts[slab + 1] as usize);
        for &pi in &self.members[p0..p1] {
            let piece = self.piece(pi);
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
    }

    /// Point fingers (a profile built with r = 0, whose slabs hold at most one line
    /// each): the height a finger on `line` sees at each cell of a row (`out`, nx cells),
    /// equal bit for bit to `cpu::finger_height` in the slab [`emit`](Self::emit) puts the
    /// cell in (a + b s in f32, a and b anchored at the run's first cell as emit anchors
    /// them; `sign` as for [`runs`](Self::runs)). Returns false, writing nothing, for a
    /// disc profile (its arcs need the slabs' ends).
    ///
    /// One pass over the cells with the break index t stepping down alongside: where a
    /// many-vertex part gives runs of one or two cells, finding each run's end by a
    /// search and building its primitives cost several times the cell.
    pub fn line_heights(
        &self,
        axes: &GridAxes,
        line: FingerLine,
        sign: f64,
        out: &mut [f32],
    ) -> bool {
        if self.r != 0.0 {
            return false;
        }
        let cells = Cells::new(axes, line);
        let nx = cells.nx;
        let miss = if sign > 0.0 {
            f32::NEG_INFINITY
        } else {
            f32::INFINITY
        };
        let b = &self.breaks;
        let Some(&last) = b.last() else {
            out[..nx].fill(miss);
            return true;
        };
        // Cells before the profile's right end: the finger misses.
        let mut i = cells.first(0, last, false);
        out[..i].fill(miss);
        let mut t = b.len() - 1;
        // The slab of the current run (NONE after a point value) and its primitive.
        let (mut slab, mut start, mut pa, mut pb) = (NONE_SLAB, 0usize, 0f32, 0f32);
        while i < nx {
            let u = cells.u(i);
            // Invariant: u <= b[t]; step to the smallest such t.
            while t > 0 && b[t - 1] >= u {
                t -= 1;
            }
            if b[t] == u {
                // A cell exactly on a breakpoint: its point value (a run of its own, as
                // emit writes it: a line of slope 0 anchored there).
                let v = (sign * self.point_value(t)) as f32;
                out[i] = v + 0.0;
                slab = NONE_SLAB;
                i += 1;
                continue;
            }
            if t == 0 {
                // Past the profile's left end.
                break;
            }
            // The slab's primitive anchored at this cell, made at every cell and kept where
            // a run starts (a branch on that mispredicts at every other cell of a
            // many-vertex part). A gap reads the last line, at minus infinity, as `higher`
            // does: it gives the miss heights, as emit's empty slab does.
            let (m0, m1) = (self.starts[t - 1] as usize, self.starts[t] as usize);
            let li = if m1 > m0 {
                self.members[m0] as usize
            } else {
                self.lines.len() - 1
            };
            let [u0, y0, slope] = self.lines[li];
            let na = (sign * (y0 + (u - u0) * slope)) as f32;
            let nb = (-sign * slope * cells.dx * cells.inv_unit) as f32;
            let fresh = slab != t - 1;
            slab = t - 1;
            start = if fresh { i } else { start };
            pa = if fresh { na } else { pa };
            pb = if fresh { nb } else { pb };
            out[i] = pa + pb * ((i - start) as f32);
            i += 1;
        }
        out[i..nx].fill(miss);
        true
    }
}

/// A finger's line seen along a row's cells: cell i at u_i in the profile's coordinates.
struct Cells {
    nx: usize,
    dx: f64,
    inv_dx: f64,
    x_min: f64,
    /// The finger line relative to the local frame's origin, in f64 (a shift of 0 and a
    /// unit of 1 leave every bit as it was).
    f: f64,
    unit: f64,
    inv_unit: f64,
}

impl Cells {
    fn new(axes: &GridAxes, line: FingerLine) -> Cells {
        let dx = axes.dx();
        Cells {
            nx: axes.nx(),
            dx,
            inv_dx: 1.0 / dx,
            x_min: axes.x_min(),
            f: line.f - line.shift,
            unit: line.unit,
            inv_unit: 1.0 / line.unit,
        }
    }

    /// u_i: the same arithmetic as GridAxes::x, so the samples match the reference's; then
    /// the exact change of unit. It does not increase with i.
    #[inline(always)]
    fn u(&self, i: usize) -> f64 {
        (self.f - (self.x_min + i as f64 * self.dx)) * self.inv_unit
    }

    /// The smallest i >= from with u_i <= b (or < b when strict), nx if none.
    #[inline(always)]
    fn first(&self, from: usize, b: f64, strict: bool) -> usize {
        let pass = |i: usize| {
            if strict {
                self.u(i) < b
            } else {
                self.u(i) <= b
            }
        };
        // A truncating cast (saturating, NaN to 0) is within one of the answer; the
        // loop below settles it.
        let est = ((self.f - b * self.unit - self.x_min) * self.inv_dx) as i64;
        let mut i = est.clamp(from as i64, self.nx as i64) as usize;
        // One loop with both steps: it runs a step or two, and (unlike two `while`
        // loops) the compiler does not turn it into a 16-wide search that costs more
        // than the whole answer.
        loop {
            if i > from && pass(i - 1) {
                i -= 1;
            } else if i < self.nx && !pass(i) {
                i += 1;
            } else {
                break i;
            }
        }
    }
}

/// The smallest t <= s with b[t] >= uc, b increasing and b[s] >= uc: a galloping search
/// down from s, then bisection (0 where b[0] >= uc).
fn gallop_down(b: &[f64], s: usize, uc: f64) -> usize {
    let mut hi = s; // b[hi] >= uc
    let mut step = 1;
    let mut lo = loop {
        if hi < step {
            break 0;
        }
        let probe = hi - step;
        if b[probe] < uc {
            break probe;
        }
        hi = probe;
        step *= 2;
    };
    // b[lo] < uc <= b[hi], or lo = 0 (b[0] may be >= uc).
    if lo == 0 && b[0] >= uc {
        0
    } else {
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if b[mid] < uc {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }
}
