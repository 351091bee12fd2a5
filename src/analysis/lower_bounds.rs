//! Proofs that G stays at or above a level all over an annulus of poses about a point u
//! ([`proven_radius`], [`proven_between`]): what lets a stuck descent and an empty ring
//! skip samples whose answer is already known.
//!
//! **Invariant.** A proof answers only "no pose there is below the level", which each
//! sample would have answered too, so every descent takes the same path to the same bits
//! (`ExactEvaluator::without_proofs`, which the tests compare with). The bound: each edge
//! that surely crosses a finger's line bounds that finger's top from below by an affine
//! function of d = q - u (less the second-order remainder and every rounding of the
//! evaluator's formulas), valid on two half-planes; the square |d| <= r2 is cut into cells
//! on which each bound is valid or not throughout, and the annulus is proven when, on every
//! cell, where some pair's bound on G - level may be negative lies inside the disc of
//! radius r1. Radii from 1e-12 rho up are handled as shells of ratio [`SHELL`]. Point
//! fingers only; the candidate edges come from the tree's windows (`EdgeTree::window`).
//! The derivation: docs/architecture.md ("`analysis/lower_bounds.rs` proves ...").

use std::cell::RefCell;

use super::edge_tree::{Candidates, Cost};
use super::exact::ExactEvaluator;

const EPS: f64 = f64::EPSILON;
/// The ratio of a shell's outer radius to its inner one.
const SHELL: f64 = 32.0;
/// Candidates per finger beyond which a shell is not tried.
const CAP: usize = 24;
/// Vertices of a cell (a square cut by at most `MAX_LINES` lines and clipped by pairs).
const MAXV: usize = 16;
const MAX_LINES: usize = 24;
const MAX_CELLS: usize = 96;
/// Bounds of each plate tried on a cell.
const PER_PLATE: usize = 6;

/// The half-plane k0 + k . d <= 0.
#[derive(Debug, Clone, Copy)]
struct Half {
    k0: f64,
    k: [f64; 2],
}

impl Half {
    #[inline]
    fn at(&self, d: [f64; 2]) -> f64 {
        self.k0 + self.k[0] * d[0] + self.k[1] * d[1]
    }
}

/// An affine lower bound c + w . d of one finger's top (mirrored for the lower plate),
/// valid where both half-planes hold.
#[derive(Debug, Clone, Copy)]
struct Piece {
    c: f64,
    w: [f64; 2],
    valid: [Half; 2],
    /// Which plate (0 upper, 1 lower).
    plate: usize,
}

/// A convex polygon (up to rounding) of at most [`MAXV`] vertices.
#[derive(Clone, Copy)]
struct Poly {
    n: usize,
    v: [[f64; 2]; MAXV],
}

impl Poly {
    fn square(r: f64) -> Poly {
        let mut p = Poly {
            n: 4,
            v: [[0.0; 2]; MAXV],
        };
        p.v[..4].copy_from_slice(&[[-r, -r], [r, -r], [r, r], [-r, r]]);
        p
    }
    /// This polygon cut to where `f(d) <= 0` (Sutherland-Hodgman for one half-plane).
    fn clip(&self, f: impl Fn([f64; 2]) -> f64) -> Clip {
        let mut out = Poly {
            n: 0,
            v: [[0.0; 2]; MAXV],
        };
        let mut vals = [0.0; MAXV];
        for (v, &d) in vals.iter_mut().zip(self.verts()) {
            *v = f(d);
        }
        for k in 0..self.n {
            let (p, q) = (self.v[k], self.v[(k + 1) % self.n]);
            let (fp, fq) = (vals[k], vals[(k + 1) % self.n]);
            if fp <= 0.0 {
                if out.n == MAXV {
                    return Clip::Overflow;
                }
                out.v[out.n] = p;
                out.n += 1;
            }
            if (fp <= 0.0) != (fq <= 0.0) {
                if out.n == MAXV {
                    return Clip::Overflow;
                }
                let t = fp / (fp - fq);
                out.v[out.n] = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                out.n += 1;
            }
        }
        if out.n >= 3 {
            Clip::Poly(out)
        } else {
            Clip::Empty
        }
    }
    fn verts(&self) -> &[[f64; 2]] {
        &self.v[..self.n]
    }
    /// Whether the polygon lies wholly inside the disc |d| < `inner` (every vertex does:
    /// the disc is convex) or wholly beyond the circle |d| = `outer` (a line across the
    /// direction of its centroid separates them: every vertex is farther than `outer` along
    /// that direction). Only a sufficient test for the second; both radii carry the
    /// caller's room for rounding.
    fn off_annulus(&self, inner: f64, outer: f64) -> bool {
        let vs = self.verts();
        if vs.iter().all(|d| d[0].hypot(d[1]) < inner) {
            return true;
        }
        let n = vs.len() as f64;
        let m = vs
            .iter()
            .fold([0.0, 0.0], |m, d| [m[0] + d[0] / n, m[1] + d[1] / n]);
        let l = m[0].hypot(m[1]);
        l > outer && vs.iter().all(|d| (m[0] * d[0] + m[1] * d[1]) / l > outer)
    }
    /// The least and the greatest value of `h` at the vertices (over the polygon: `h` is
    /// affine).
    fn range(&self, h: &Half) -> (f64, f64) {
        self.verts()
            .iter()
            .map(|&d| h.at(d))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    }
}

/// What a clip leaves (returned by value: a cell is small and lives on the stack).
#[allow(clippy::large_enum_variant)]
enum Clip {
    Empty,
    Poly(Poly),
    /// More vertices than a [`Poly`] holds (the caller gives up).
    Overflow,
}

/// The pose u and what every bound there shares.
struct Frame {
    x0: f64,
    s0: f64,
    c0: f64,
    rho: f64,
    /// The largest |p| over the part's vertices.
    big_r: f64,
    /// Bounds |theta - theta0| over the square of half-width r (rounding of theta
    /// included).
    delta: f64,
    /// Bounds how far the evaluator's placement of a vertex (and the linear model's
    /// reference point at u) can lie from the exact placement at the same pose.
    eps_pt: f64,
    /// Half-width of the square and the radius of the disc about it (the remainders are
    /// bounded over the disc).
    rs: f64,
}

impl Frame {
    fn new(ex: &ExactEvaluator, u: [f64; 2], r: f64) -> Frame {
        Frame::at(u[0], u[1] / ex.rho, ex.rho, ex.tree.radius(), r)
    }
    /// The frame at pose (x0, th0) for a part of radius `big_r` and the square of
    /// half-width `r`.
    fn at(x0: f64, th0: f64, rho: f64, big_r: f64, r: f64) -> Frame {
        let (s0, c0) = th0.sin_cos();
        let rs = r * std::f64::consts::SQRT_2 * (1.0 + 1e-9);
        let delta = rs / rho * (1.0 + 1e-9) + 4.0 * EPS * (th0.abs() + 1.0);
        let eps_pt =
            8.0 * EPS * (big_r + x0.abs() + rs) + 2.0 * EPS * big_r * (th0.abs() + delta + 2.0);
        Frame {
            x0,
            s0,
            c0,
            rho,
            big_r,
            delta,
            eps_pt,
            rs,
        }
    }
}

/// One candidate edge on a finger's line: what its bound and its half-planes need.
#[derive(Debug, Clone, Copy)]
struct EdgeLine {
    /// Body-frame ends, left and right (by x at u).
    bl: [f64; 2],
    br: [f64; 2],
    /// Rotated, mirrored ends at u, left and right.
    l: [f64; 2],
    r: [f64; 2],
    m0: f64,
    /// Bounds the slope's change over the region.
    dm: f64,
    y0: f64,
    w: [f64; 2],
    /// Remainder plus every rounding: the bound is y0 + w . d - err.
    err: f64,
}

/// An edge (ends `a`, `b` in the part's frame) on the line x = f at the pose (x0, theta0),
/// (s0, c0) = theta0.sin_cos(), mirrored in y by `ys` (the lower plate): its ends left and
/// right by placed x, in the part's frame (`bl`, `br`) and rotated, not shifted (`l`,
/// `r`), their x distance `dxe`, the slope `m`, the line's offset `lam` past the left end,
/// the height `y0` of the edge's line on the finger's line, and that height's gradient `w`
/// in (x, rho theta): d/dx = -m, d/dtheta = ys (l.x + l.y m + lam (1 + m^2)). The bounds
/// here and the corner solve's pieces (`corner_solve`) are both made from it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Placed {
    pub bl: [f64; 2],
    pub br: [f64; 2],
    pub l: [f64; 2],
    pub r: [f64; 2],
    pub dxe: f64,
    pub m: f64,
    pub lam: f64,
    pub y0: f64,
    pub w: [f64; 2],
}

#[allow(clippy::too_many_arguments)]
pub(super) fn placed(
    s0: f64,
    c0: f64,
    x0: f64,
    rho: f64,
    a: [f64; 2],
    b: [f64; 2],
    f: f64,
    ys: f64,
) -> Placed {
    let rot = |p: [f64; 2]| [c0 * p[0] - s0 * p[1], ys * (s0 * p[0] + c0 * p[1])];
    let (pa, pb) = (rot(a), rot(b));
    let (bl, br, l, r) = if pa[0] <= pb[0] {
        (a, b, pa, pb)
    } else {
        (b, a, pb, pa)
    };
    let dxe = r[0] - l[0];
    let m = (r[1] - l[1]) / dxe;
    let lam = f - (l[0] + x0);
    Placed {
        bl,
        br,
        l,
        r,
        dxe,
        m,
        lam,
        y0: l[1] + lam * m,
        w: [-m, ys * (l[0] + l[1] * m + lam * (1.0 + m * m)) / rho],
    }
}

fn edge_line(fr: &Frame, a: [f64; 2], b: [f64; 2], f: f64, ys: f64) -> Option<EdgeLine> {
    let Placed {
        bl,
        br,
        l,
        r,
        dxe,
        m: m0,
        lam: lam0,
        y0,
        w,
    } = placed(fr.s0, fr.c0, fr.x0, fr.rho, a, b, f, ys);
    // A steep or short edge: its height on the line is ill-conditioned; no bound.
    if !(dxe > 1e4 * fr.eps_pt) {
        return None;
    }
    // Steep edges are kept (a notch's walls, where the bounds are as steep as G): the
    // errors below grow with the slope as G's rise does.
    let phi = m0.abs().atan();
    if !(phi + fr.delta < std::f64::consts::FRAC_PI_2 - 1e-7) {
        return None;
    }
    let big_m = (phi + fr.delta).tan();
    let m1 = 1.0 + big_m * big_m;
    let ra = a[0].hypot(a[1]).max(b[0].hypot(b[1]));
    let lam_max = lam0.abs() + fr.rs + ra * fr.delta;
    // Second derivatives over the region: d2/ddx2 = 0, |d2/ddx dtheta| <= 1 + M^2,
    // |d2/dtheta2| <= |a| (1 + M) + 2 |a| (1 + M^2) + 2 Lambda M (1 + M^2).
    let h_dd = ra * (1.0 + big_m) + 2.0 * ra * m1 + 2.0 * lam_max * big_m * m1;
    let rem = 0.5 * fr.rs * fr.rs * (m1 / fr.rho + h_dd / (fr.rho * fr.rho));
    // The slope's rounding (from the rounded ends) and its change over the region.
    let dm_round = 2.0 * fr.eps_pt * (1.0 + big_m) / dxe + 4.0 * EPS * big_m;
    let dm = m1 * fr.delta + dm_round;
    let g_err = dm_round * (1.0 + (ra + lam_max * (1.0 + 2.0 * big_m)) / fr.rho)
        + 4.0 * EPS * (w[0].abs() + w[1].abs());
    // The evaluator's value at q against the exact height there, and the model's value
    // at u against the exact one: the ends' errors through the slope, and segment_at's
    // own rounding.
    let e_val = fr.eps_pt * (1.0 + 2.0 * big_m)
        + 8.0 * EPS * (fr.big_r + fr.x0.abs() + f.abs() + lam_max * (1.0 + big_m));
    let err = rem + 2.0 * e_val + g_err * fr.rs;
    Some(EdgeLine {
        bl,
        br,
        l,
        r,
        m0,
        dm,
        y0,
        w,
        err,
    })
}

/// The half-plane where the end `p` (body frame; `pr` rotated, mirrored at u) lies left of
/// the line x = f by more than every error (`left`), or right of it.
fn end_half(fr: &Frame, p: [f64; 2], pr: [f64; 2], f: f64, ys: f64, left: bool) -> Half {
    // x(d) = pr.x + x0 + dx - ys pr.y dw / rho, within |p| (D^2 / 2 + D^3 / 6) plus the
    // placement errors.
    let pn = p[0].hypot(p[1]);
    let kappa = 2.0 * fr.eps_pt
        + pn * fr.delta * fr.delta * (0.5 + fr.delta / 6.0)
        + 4.0 * EPS * ((pr[0] + fr.x0).abs() + f.abs() + fr.rs * (1.0 + fr.big_r / fr.rho));
    let x = pr[0] + fr.x0 - f;
    let kw = -ys * pr[1] / fr.rho;
    if left {
        Half {
            k0: x + kappa,
            k: [1.0, kw],
        }
    } else {
        Half {
            k0: -x + kappa,
            k: [-1.0, -kw],
        }
    }
}

/// Finger `k`'s pieces over the square of `fr` (none when its window was refused: the
/// finger then bounds nothing, which leaves every other bound valid).
fn finger_pieces(
    ex: &ExactEvaluator,
    fr: &Frame,
    k: usize,
    cands: &mut Candidates,
    lines: &mut Vec<EdgeLine>,
    out: &mut Vec<Piece>,
) {
    let f = ex.gripper.fingers()[k];
    let ys = if k >= 2 { -1.0 } else { 1.0 };
    let mut cost = Cost::default();
    // Every point of the part moves by at most this between u and a pose of the square.
    let m = fr.rs + fr.big_r * fr.delta;
    if !ex.tree.window(
        fr.s0,
        fr.c0,
        fr.x0,
        m,
        f,
        0.0,
        k >= 2,
        CAP,
        cands,
        &mut cost,
    ) {
        return;
    }
    lines.clear();
    lines.extend(
        cands
            .edges()
            .filter_map(|(a, b)| edge_line(fr, a, b, f, ys)),
    );
    for e in lines.iter() {
        // Beyond a corner the neighbour's height stands in for this edge's: its errors
        // count too.
        let mut err = e.err;
        let mut left_end = (e.bl, e.l);
        let mut right_end = (e.br, e.r);
        // A reflex corner at either end (seen from the finger's side: the edge beyond it
        // rises more steeply): this edge's line stays below that edge over its span, so
        // the bound holds there too. An edge whose right end is this one's left end lies
        // left of it (every edge here runs left to right by more than the errors).
        for o in lines.iter() {
            if o.br == e.bl && o.m0 + o.dm < e.m0 - e.dm {
                left_end = (o.bl, o.l);
                err += o.err;
            }
            if o.bl == e.br && o.m0 - o.dm > e.m0 + e.dm {
                right_end = (o.br, o.r);
                err += o.err;
            }
        }
        out.push(Piece {
            c: e.y0 - err,
            w: e.w,
            valid: [
                end_half(fr, left_end.0, left_end.1, f, ys, true),
                end_half(fr, right_end.0, right_end.1, f, ys, false),
            ],
            plate: k / 2,
        });
    }
}

/// Whether G >= `level` at every pose with r1 <= |q - u| <= r2 (see the module docs).
/// Point fingers and 0 < r1 <= r2 (see [`proven_radius`]).
fn shell(ex: &ExactEvaluator, u: [f64; 2], level: f64, r1: f64, r2: f64, sc: &mut Scratch) -> bool {
    let fr = Frame::new(ex, u, r2);
    sc.pieces.clear();
    for k in 0..4 {
        finger_pieces(ex, &fr, k, &mut sc.cands, &mut sc.lines, &mut sc.pieces);
    }
    let sq = Poly::square(r2);
    let Some((cuts, kept)) = kept_pieces(&sc.pieces, &sq) else {
        return false;
    };
    if !kept.iter().any(|p| p.0.plate == 0) || !kept.iter().any(|p| p.0.plate == 1) {
        return false;
    }
    let inner = r1 * (1.0 - 1e-9);
    let outer = r2 * (1.0 + 1e-9);
    let Some(cells) = cells_of(sq, &cuts, fr.rs, inner, outer) else {
        return false;
    };
    let mut up: Vec<&Piece> = Vec::new();
    let mut low: Vec<&Piece> = Vec::new();
    for (c, holds) in &cells {
        up.clear();
        low.clear();
        for (p, need) in &kept {
            if holds & need == *need {
                if p.plate == 0 {
                    up.push(p);
                } else {
                    low.push(p);
                }
            }
        }
        if !cell_proven(c, &mut up, &mut low, level, fr.rs, inner) {
            return false;
        }
    }
    true
}

/// The half-planes that cut the square, and the pieces kept with the bits of their cuts.
type Cuts = (Vec<Half>, Vec<(Piece, u32)>);

/// Drops the pieces never valid on the square `sq` and collects the half-planes that cut
/// it, each kept piece noting (a bit per cut) the cuts on whose holding side it is valid.
/// None where there are more than [`MAX_LINES`] cuts.
fn kept_pieces(pieces: &[Piece], sq: &Poly) -> Option<Cuts> {
    let mut cuts: Vec<Half> = Vec::new();
    let mut kept: Vec<(Piece, u32)> = Vec::with_capacity(pieces.len());
    for p in pieces {
        let ranges = [sq.range(&p.valid[0]), sq.range(&p.valid[1])];
        if ranges.iter().any(|r| r.0 > 0.0) {
            continue;
        }
        let mut need = 0u32;
        for (h, r) in p.valid.iter().zip(ranges) {
            if r.1 > 0.0 {
                if cuts.len() == MAX_LINES {
                    return None;
                }
                need |= 1 << cuts.len();
                cuts.push(*h);
            }
        }
        kept.push((*p, need));
    }
    Some((cuts, kept))
}

/// The cells: each cut splits the cells it crosses into the side where it holds (with a
/// margin, so the bound is valid all over) and the rest (overlapping the first); each
/// cell carries the cuts on whose holding side it lies, so a piece is valid on it when
/// its cuts are among them (a test of bits, not of every vertex against every piece).
/// A cell wholly inside the inner disc or wholly beyond the outer circle holds no pose
/// to prove and is dropped as soon as it appears: for a ring (r1 close to r2) only the
/// cells along the circle are kept, a few of the square's arrangement's many. None where
/// a clip overflows or the cells exceed [`MAX_CELLS`].
fn cells_of(sq: Poly, cuts: &[Half], rs: f64, inner: f64, outer: f64) -> Option<Vec<(Poly, u32)>> {
    let mut cells = vec![(sq, 0u32)];
    for (k, h) in cuts.iter().enumerate() {
        let bit = 1u32 << k;
        let eta = 64.0 * EPS * (h.k0.abs() + (h.k[0].abs() + h.k[1].abs()) * rs) + 1e-300;
        let mut next = Vec::with_capacity(cells.len() * 2);
        for &(c, holds) in &cells {
            let (lo, hi) = c.range(h);
            if hi <= -eta {
                next.push((c, holds | bit));
                continue;
            }
            if lo >= -2.0 * eta {
                next.push((c, holds));
                continue;
            }
            for (side, m) in [
                (c.clip(|d| h.at(d) + eta), holds | bit),
                (c.clip(|d| -h.at(d) - 2.0 * eta), holds),
            ] {
                match side {
                    Clip::Poly(p) if p.off_annulus(inner, outer) => {}
                    Clip::Poly(p) => next.push((p, m)),
                    Clip::Empty => {}
                    Clip::Overflow => return None,
                }
            }
        }
        cells = next;
        if cells.len() > MAX_CELLS {
            return None;
        }
    }
    Some(cells)
}

/// Whether G >= `level` on cell `c` outside the inner disc, by the pieces of each plate
/// valid on it (`up`, `low`; the best few kept): the part of the cell where some pair's
/// bound may be negative lies inside the inner disc or is empty.
fn cell_proven<'a>(
    c: &Poly,
    up: &mut Vec<&'a Piece>,
    low: &mut Vec<&'a Piece>,
    level: f64,
    rs: f64,
    inner: f64,
) -> bool {
    let inside = |p: &Poly| p.verts().iter().all(|d| d[0].hypot(d[1]) < inner);
    // The best few bounds of each plate on this cell (any subset gives a valid bound;
    // the highest at the cell's centre decide it).
    let n = c.n as f64;
    let mid = c
        .verts()
        .iter()
        .fold([0.0, 0.0], |m, d| [m[0] + d[0] / n, m[1] + d[1] / n]);
    let at_mid = |p: &&Piece| p.c + p.w[0] * mid[0] + p.w[1] * mid[1];
    for v in [&mut *up, &mut *low] {
        v.sort_by(|p, q| at_mid(q).total_cmp(&at_mid(p)));
        v.truncate(PER_PLATE);
    }
    let mut bad = *c;
    'pairs: for a in up.iter() {
        for b in low.iter() {
            let c0 = a.c + b.c - level;
            let w = [a.w[0] + b.w[0], a.w[1] + b.w[1]];
            let tau = 4.0 * EPS * (a.c.abs() + b.c.abs() + level.abs())
                + 16.0 * EPS * rs * (w[0].abs() + w[1].abs())
                + 1e-300;
            // Where this pair's bound on G - level may be negative.
            match bad.clip(|d| c0 + w[0] * d[0] + w[1] * d[1] - tau) {
                Clip::Poly(p) => bad = p,
                Clip::Empty => {
                    bad.n = 0;
                    break 'pairs;
                }
                Clip::Overflow => return false,
            }
        }
    }
    bad.n == 0 || inside(&bad)
}

/// Per-thread buffers and the last proofs (keyed by u, the level and the inner radius).
#[derive(Default)]
struct Scratch {
    cands: Candidates,
    lines: Vec<EdgeLine>,
    pieces: Vec<Piece>,
    memo: Vec<(u64, [u64; 4], f64, bool)>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// How far the evaluator's sample u + h e (e a unit direction, both rounded) can lie from
/// distance h of u.
fn slack(u: [f64; 2], h: f64) -> f64 {
    4.0 * EPS * (u[0].abs() + u[1].abs() + h)
}

/// The largest h <= `h_hi` such that G >= `level` at every sample u + h' e the evaluator
/// can form with `h_lo` <= h' <= h (a direction e, rounding included), or 0 when not even
/// h = `h_lo` is proven. Shells are proven from the inside out up to the first that fails.
pub fn proven_radius(ex: &ExactEvaluator, u: [f64; 2], level: f64, h_lo: f64, h_hi: f64) -> f64 {
    if ex.gripper.finger_radius() > 0.0 || !(h_lo > 0.0 && h_hi >= h_lo && level.is_finite()) {
        return 0.0;
    }
    // G is never below the stroke's least value (or it is +inf).
    if level <= ex.gripper.stroke().min() {
        return h_hi;
    }
    let key = [
        u[0].to_bits(),
        u[1].to_bits(),
        level.to_bits(),
        h_lo.to_bits(),
    ];
    SCRATCH.with(|sc| {
        let mut sc = sc.borrow_mut();
        // A proof already made here: up to where it stopped (a failed shell), or as far
        // as asked then, when that covers this question.
        if let Some(&(_, _, r, complete)) = sc.memo.iter().find(|e| e.0 == ex.id() && e.1 == key) {
            if !complete || h_hi <= r {
                return r.min(h_hi);
            }
        }
        let lo = h_lo * (1.0 - 4.0 * EPS) - slack(u, h_lo);
        let hi = h_hi * (1.0 + 4.0 * EPS) + slack(u, h_hi);
        let mut r1 = lo;
        let mut proven = 0.0;
        let mut complete = false;
        if !(lo > 0.0) {
            return 0.0;
        }
        loop {
            let r2 = (r1 * SHELL).min(hi);
            if !shell(ex, u, level, r1, r2, &mut sc) {
                break;
            }
            if r2 >= hi {
                proven = h_hi;
                complete = true;
                break;
            }
            // Samples at h are within slack of h: proven up to h with h + slack <= r2.
            proven = ((r2 - slack(u, r2)) / (1.0 + 4.0 * EPS)).min(h_hi);
            r1 = r2;
        }
        if sc.memo.len() == 4 {
            sc.memo.remove(0);
        }
        sc.memo.push((ex.id(), key, proven, complete));
        proven
    })
}

/// Whether G >= `level` at every sample at distance h of u with `h_lo` <= h <= `h_hi`.
pub fn proven_between(ex: &ExactEvaluator, u: [f64; 2], level: f64, h_lo: f64, h_hi: f64) -> bool {
    proven_radius(ex, u, level, h_lo, h_hi) >= h_hi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::reference;

    struct Rng(u64);
    impl Rng {
        fn f(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.f()
        }
    }

    /// The evaluator's placement of `p` at pose q = (x, w) (w = rho theta), mirrored.
    fn placed(p: [f64; 2], q: [f64; 2], rho: f64, ys: f64) -> [f64; 2] {
        let (s, c) = (q[1] / rho).sin_cos();
        [c * p[0] - s * p[1] + q[0], ys * (s * p[0] + c * p[1])]
    }

    /// A cell is off the annulus only when it is: squares inside the inner disc, beyond
    /// the outer circle (also diagonally, where the centroid's direction separates them),
    /// across either circle, and one corner-on that straddles the outer circle.
    #[test]
    fn off_annulus_only_where_no_pose_of_the_annulus_is() {
        let sq = |cx: f64, cy: f64, h: f64| {
            let mut p = Poly::square(h);
            for v in p.v[..4].iter_mut() {
                *v = [v[0] + cx, v[1] + cy];
            }
            p
        };
        let (inner, outer) = (1.0, 1.1);
        assert!(sq(0.0, 0.0, 0.5).off_annulus(inner, outer));
        assert!(sq(0.3, -0.2, 0.2).off_annulus(inner, outer));
        assert!(sq(1.5, 0.0, 0.2).off_annulus(inner, outer));
        assert!(sq(1.2, 1.2, 0.3).off_annulus(inner, outer));
        assert!(!sq(0.0, 0.0, 0.8).off_annulus(inner, outer));
        assert!(!sq(1.05, 0.0, 0.01).off_annulus(inner, outer));
        assert!(!sq(1.2, 0.0, 0.15).off_annulus(inner, outer));
        assert!(!sq(0.85, 0.85, 0.1).off_annulus(inner, outer));
        assert!(!sq(0.0, 0.0, 5.0).off_annulus(inner, outer));
        // No inner disc (r1 = 0): a square about a point of the circle is kept.
        assert!(!sq(0.0, 1.05, 0.2).off_annulus(0.0, outer));
    }

    /// The building blocks, against the evaluator's own arithmetic at poses all over the
    /// square: where an end's half-plane holds, the placed end is on its side of the
    /// line; where both hold, the edge's height there (`reference::capsule_top`, the
    /// leaves' arithmetic) is at least the affine bound. Edges of every slope up to
    /// nearly upright, short and long, squares from 1e-10 to 1e-2 of rho, poses many
    /// turns away. Fails when an error term or the remainder is dropped.
    #[test]
    fn edge_bounds_hold_at_the_evaluators_bits() {
        let mut rng = Rng(0x0123_4567_89ab_cdef);
        let rho = 40.0;
        let big_r = 40.0;
        let mut checked = 0;
        let mut tight = 0.0f64;
        for trial in 0..4000 {
            let x0 = rng.range(-30.0, 30.0);
            let th0 = rng.range(-7.0, 7.0);
            let r = [1e-10, 1e-8, 1e-6, 1e-4, 1e-2][trial % 5] * rho;
            let fr = Frame::at(x0, th0, rho, big_r, r);
            let ys = if trial % 2 == 0 { 1.0 } else { -1.0 };
            let a = [rng.range(-28.0, 28.0), rng.range(-28.0, 28.0)];
            let len = [1e-3, 0.05, 2.0, 20.0][trial % 4];
            let ang = rng.range(0.0, std::f64::consts::TAU);
            // Some nearly upright at u (a notch's walls).
            let ang = if trial % 3 == 0 {
                std::f64::consts::FRAC_PI_2 - th0 + rng.range(-1e-3, 1e-3)
            } else {
                ang
            };
            let b = [a[0] + len * ang.cos(), a[1] + len * ang.sin()];
            let rot = |p: [f64; 2]| {
                [
                    fr.c0 * p[0] - fr.s0 * p[1],
                    ys * (fr.s0 * p[0] + fr.c0 * p[1]),
                ]
            };
            let (pa, pb) = (rot(a), rot(b));
            let f = x0 + pa[0] + rng.range(0.0, 1.0) * (pb[0] - pa[0]);
            let Some(e) = edge_line(&fr, a, b, f, ys) else {
                continue;
            };
            let hl = end_half(&fr, e.bl, e.l, f, ys, true);
            let hr = end_half(&fr, e.br, e.r, f, ys, false);
            let u = [x0, th0 * rho];
            for k in 0..40 {
                let d = match k {
                    0 => [0.0, 0.0],
                    1 => [r, r],
                    2 => [-r, r],
                    _ => [rng.range(-r, r), rng.range(-r, r)],
                };
                let q = [u[0] + d[0], u[1] + d[1]];
                let (ql, qr) = (placed(e.bl, q, rho, ys), placed(e.br, q, rho, ys));
                let (dl, dr) = ([q[0] - u[0], q[1] - u[1]], [q[0] - u[0], q[1] - u[1]]);
                let (okl, okr) = (hl.at(dl) <= 0.0, hr.at(dr) <= 0.0);
                if okl {
                    assert!(ql[0] < f, "left end at {} not left of {f}", ql[0]);
                }
                if okr {
                    assert!(qr[0] > f, "right end at {} not right of {f}", qr[0]);
                }
                if okl && okr {
                    let y = reference::capsule_top(ql, qr, f, 0.0);
                    let bound = e.y0 + e.w[0] * dl[0] + e.w[1] * dl[1] - e.err;
                    assert!(
                        y >= bound,
                        "trial {trial}: height {y} below the bound {bound} (err {:e}) at d {d:?}, r {r:e}",
                        e.err
                    );
                    checked += 1;
                    tight = tight.max((bound + e.err - y).abs() / e.err);
                }
            }
        }
        assert!(checked > 50_000, "{checked} bounds checked");
        // The error terms are not so loose that nothing could be dropped from them.
        assert!(
            tight > 1e-3,
            "the model never came within 1000x of its error bound"
        );
    }
}
