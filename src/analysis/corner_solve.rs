//! The corner solve ([`solve`]): the minimum of G where its smooth pieces meet, found
//! directly instead of by halving a pattern's step. Near a pose each finger's top is the
//! highest of the few edges crossing its line (for a disc: the capsules' pieces, an end's
//! disc or the edge moved out by r), so G is a sum of two maxima of smooth pieces and a
//! V-shaped minimum is where three or four are equal. Each round linearises the pieces,
//! minimises the model over a trust region (vertices of the pieces' arrangement), and
//! moves there when the exact G is lower there and not higher halfway. A cliff (a vertex
//! the part would push into a shaft) is a wall: a half-plane 1e-13 rho clear of the line.
//!
//! **Invariant.** The model only proposes: every accepted point is lower by the exact
//! evaluator, so G never increases. Where the model does not describe G the rounds stall
//! and the caller's descent goes on from the lowest point found; whether the end is a
//! minimum is the caller's rings' decision. A disc's solve is stationary only where the
//! model's least point lies well inside the region (its pieces are curved). More, and the
//! figures: docs/architecture.md ("`analysis/corner_solve.rs`"), BENCHMARKS.md.

use super::edge_tree::{Candidates, Cost};
use super::exact::ExactEvaluator;
use super::lower_bounds;

/// One smooth piece of a plate's height near u: its value there and its gradient in
/// d = q - u (lengths: x and rho theta).
#[derive(Debug, Clone, Copy)]
struct Lin {
    v: f64,
    w: [f64; 2],
}

impl Lin {
    #[inline]
    fn at(&self, d: [f64; 2]) -> f64 {
        self.v + self.w[0] * d[0] + self.w[1] * d[1]
    }
}

/// Candidates per finger beyond which the solve gives up (the pieces would not be few).
const CAP: usize = 256;
/// Pieces of each plate the model keeps (the highest at u).
const PER_PLATE: usize = 6;
/// Rounds before the solve gives up.
const ROUNDS: usize = 96;

/// How a [`solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solved {
    /// The lowest point reached and G there (G(u) <= the start's G).
    pub u: [f64; 2],
    pub g: f64,
    /// The model was stationary at `u`: no point of the trust region is lower by it (a
    /// corner of the pieces, to rounding), rather than the trust region shrinking below
    /// the least step.
    pub converged: bool,
    /// Calls of G made.
    pub calls: usize,
}

/// Per-thread buffers.
#[derive(Default)]
struct Scratch {
    cands: [Candidates; 4],
    /// The box the candidates were built for: centre (x, theta) and half-width (a
    /// length, x and rho theta).
    built: Option<(f64, f64, f64)>,
    plates: [Vec<Lin>; 2],
    walls: Vec<(f64, [f64; 2])>,
    edges: [Vec<Edge>; 4],
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// One candidate edge of a finger at the current pose (`lower_bounds::placed`, the geometry the
/// proofs bound) and whether it crosses the finger's line there.
#[derive(Debug, Clone, Copy)]
struct Edge {
    at: lower_bounds::Placed,
    spans: bool,
}

impl Edge {
    /// Its height on the finger's line, as a piece.
    fn lin(&self) -> Lin {
        Lin {
            v: self.at.y0,
            w: self.at.w,
        }
    }
}

/// The candidate edges of one finger at pose (x, theta), less those upright on its line.
/// An edge spans when it crosses the finger's line, or for a disc of radius `rad` reaches
/// into its strip |x - f| <= rad (else it lies wholly on one side of it).
#[allow(clippy::too_many_arguments)]
fn edges_at(
    ex: &ExactEvaluator,
    cands: &Candidates,
    k: usize,
    x: f64,
    s: f64,
    c: f64,
    rad: f64,
    out: &mut Vec<Edge>,
) {
    out.clear();
    let f = ex.gripper.fingers()[k];
    let ys = if k >= 2 { -1.0 } else { 1.0 };
    let tiny = 1e-12 * ex.tree.radius().max(1.0);
    for (a, b) in cands.edges() {
        let at = lower_bounds::placed(s, c, x, ex.rho, a, b, f, ys);
        // Upright on the line: a wall or a cliff, not a piece (a disc's arcs about its
        // ends come from the edges beside it, which hold the same ends).
        if at.dxe > tiny {
            out.push(Edge {
                at,
                spans: (-rad..=at.dxe + rad).contains(&at.lam),
            });
        }
    }
}

/// The pieces of a disc finger's height near the pose at x (radius `rad`, its line at
/// f): the centre of a disc resting on the part is as high as the highest of the
/// capsules (the edges swept by the disc) on its line, and a capsule's top there is the
/// disc about one of its ends (where that end lies within `rad` of the line) or the
/// edge's line moved out by `rad` (where the disc's foot on it falls within the edge).
/// Each is a smooth function of the pose, as the point fingers' edge heights are; each
/// end's disc is given once, though two edges hold it.
fn disc_pieces(edges: &[Edge], f: f64, x: f64, rad: f64, rho: f64, ys: f64, out: &mut Vec<Lin>) {
    let start = out.len();
    for e in edges.iter().filter(|e| e.spans).map(|e| &e.at) {
        // The edge's line moved out by rad: the foot of the disc resting on it lies
        // rad m / q right of the disc's line (q the secant of the slope). Within the edge?
        let q = e.m.hypot(1.0);
        if (0.0..=e.dxe).contains(&(e.lam + rad * e.m / q)) {
            out.push(Lin {
                v: e.y0 + rad * q,
                w: [-e.m, e.w[1] + ys * rad * e.m * q / rho],
            });
        }
        // The discs about its ends: y + sqrt(rad^2 - dd^2), dd = f - the end's x (from
        // the end itself, so that both edges at an end give the same bits).
        for p in [e.l, e.r] {
            let dd = f - (p[0] + x);
            if dd.abs() < rad {
                let root = ((rad - dd) * (rad + dd)).sqrt();
                let t = dd / root;
                out.push(Lin {
                    v: p[1] + root,
                    w: [t, ys * (p[0] - p[1] * t) / rho],
                });
            }
        }
    }
    // An end held by two edges gives the same bits twice.
    out[start..].sort_by(|a, b| {
        (b.v.total_cmp(&a.v))
            .then(a.w[0].total_cmp(&b.w[0]))
            .then(a.w[1].total_cmp(&b.w[1]))
    });
    let mut kept = start;
    for i in start..out.len() {
        let l = out[i];
        if kept == start || out[kept - 1].v != l.v || out[kept - 1].w != l.w {
            out[kept] = l;
            kept += 1;
        }
    }
    out.truncate(kept);
}

/// The pieces of finger k's top near the pose: every candidate that crosses its line
/// there, and beside each the neighbour across a reflex corner (a notch seen from the
/// finger: the line of either edge stays below the other beyond the corner, so near the
/// corner the top is the higher of the two lines).
fn pieces(edges: &[Edge], out: &mut Vec<Lin>) {
    for e in edges.iter().filter(|e| e.spans) {
        out.push(e.lin());
        let (e, o) = (&e.at, edges.iter().filter(|o| !o.spans));
        out.extend(
            o.filter(|o| (o.at.br == e.bl && o.at.m < e.m) || (o.at.bl == e.br && o.at.m > e.m))
                .map(Edge::lin),
        );
    }
}

/// The walls of finger k's line (`f`) near the pose: a candidate that does not cross the
/// line, whose end nearest the line has no other candidate edge going on across it (so
/// the line reaching that end is no corner of the outline but a vertex the part pokes
/// into the finger with: a cliff of G, the finger's shaft inside the part beyond it), and
/// that stands above its plate's top (`plate`, the plate's pieces) where the line meets
/// it, or may (both known to within how far that is). Each becomes the constraint that
/// the end stays on its side, `eta` clear of the line (the foot of the cliff, where the
/// finger misses the vertex), as a half-plane k0 + k . d <= 0. A finger whose line misses
/// the part has walls too: where it meets the part, its top jumps from nothing to above
/// its plate's. A vertex below the top is no wall (the top goes on from the plate's other
/// edges), and is not made one: a wall that is not there would stop the descent short of
/// the minimum, at a point it takes for one.
#[allow(clippy::too_many_arguments)]
fn walls(
    edges: &[Edge],
    f: f64,
    rad: f64,
    x: f64,
    ys: f64,
    rho: f64,
    delta: f64,
    eta: f64,
    plate: &[Lin],
    out: &mut Vec<(f64, [f64; 2])>,
) {
    for e in edges.iter().filter(|e| !e.spans).map(|e| &e.at) {
        // The end nearest the line, and which side the edge lies on (a disc's strip
        // reaches rad to either side of its line: the cliff is where an end enters it).
        let left_of = e.r[0] + x < f;
        let (b, p) = if left_of { (e.br, e.r) } else { (e.bl, e.l) };
        // The boundary goes on across the end's x (its other edge on the far side): the
        // line reaching it is a corner of the outline, G stays continuous.
        if edges
            .iter()
            .any(|o| if left_of { o.at.bl == b } else { o.at.br == b })
        {
            continue;
        }
        // x of the end at d: p.x + x + dx - ys p.y dw / rho.
        let k = [1.0, -ys * p[1] / rho];
        let gap = p[0] + x - if left_of { f - rad } else { f + rad };
        let wall = if left_of {
            (gap + eta, k)
        } else {
            (-gap + eta, [-k[0], -k[1]])
        };
        // Out of reach of the region (within 1.02 delta of u), or met already (both
        // edges of a cliff's vertex give it).
        let reach = wall.1[0].abs() + wall.1[1].abs();
        if wall.0 + 1.02 * delta * reach < 0.0 || out.contains(&wall) {
            continue;
        }
        // Where the line meets the end, at least `dist` (max norm) from here: the end
        // stands at most p.y + dist (1 + |p| / rho) there, the plate's top at least its
        // highest piece less each piece's rise over dist.
        let dist = (-wall.0).max(0.0) / reach;
        let top = plate
            .iter()
            .map(|l| l.v - dist * (l.w[0].abs() + l.w[1].abs()))
            .fold(f64::NEG_INFINITY, f64::max);
        if p[1] + dist * (1.0 + p[0].hypot(p[1]) / rho) < top {
            continue;
        }
        out.push(wall);
    }
}

/// The sides' normals of the trust region: a 16-gon about the circle |d| = delta. Round
/// rather than square: where the pieces are one plane, the least point of the model is a
/// vertex of the region, and a square's corners would turn every such step up to 45
/// degrees off the way down (a descent led off sideways, down another valley than the
/// pattern search's, whose 16 directions this matches).
const SIDES: [[f64; 2]; 16] = {
    // cos and sin of k pi / 8 (const fns have no trigonometry).
    const C: [f64; 5] = [
        1.0,
        0.923_879_532_511_286_7,
        std::f64::consts::FRAC_1_SQRT_2,
        0.382_683_432_365_089_8,
        0.0,
    ];
    let mut n = [[0.0; 2]; 16];
    let mut k = 0;
    while k < 16 {
        // Quadrant q, step i within it: angle (4 q + i) pi / 8.
        let (q, i) = (k / 4, k % 4);
        let (c, s) = (C[i], C[4 - i]);
        n[k] = match q {
            0 => [c, s],
            1 => [-s, c],
            2 => [-c, -s],
            _ => [s, -c],
        };
        k += 1;
    }
    n
};

/// The least of max(a) + max(b) over the 16-gon of inradius `delta` about 0 ([`SIDES`])
/// and the walls' half-planes, and where (the point nearest 0 among equals). A convex
/// piecewise-affine function on a convex polygon is least at a vertex of its pieces'
/// arrangement: where two of the lines on which two pieces of one plate are equal, the
/// walls and the region's sides, cross.
fn model_min(a: &[Lin], b: &[Lin], walls: &[(f64, [f64; 2])], delta: f64) -> ([f64; 2], f64) {
    let m = |d: [f64; 2]| {
        a.iter().map(|p| p.at(d)).fold(f64::NEG_INFINITY, f64::max)
            + b.iter().map(|p| p.at(d)).fold(f64::NEG_INFINITY, f64::max)
    };
    // Lines k0 + k . d = 0.
    let mut lines: Vec<(f64, [f64; 2])> = Vec::with_capacity(40);
    for pl in [a, b] {
        for i in 0..pl.len() {
            for j in i + 1..pl.len() {
                lines.push((
                    pl[i].v - pl[j].v,
                    [pl[i].w[0] - pl[j].w[0], pl[i].w[1] - pl[j].w[1]],
                ));
            }
        }
    }
    lines.extend_from_slice(walls);
    lines.extend(SIDES.iter().map(|n| (-delta, *n)));
    let lim = delta * (1.0 + 1e-12);
    let mut best = ([0.0, 0.0], m([0.0, 0.0]));
    let n2 = |d: [f64; 2]| d[0] * d[0] + d[1] * d[1];
    for i in 0..lines.len() {
        for j in i + 1..lines.len() {
            let (p0, p) = lines[i];
            let (q0, q) = lines[j];
            let det = p[0] * q[1] - p[1] * q[0];
            let scale = (p[0].abs() + p[1].abs()) * (q[0].abs() + q[1].abs());
            if !(det.abs() > 1e-14 * scale) {
                continue;
            }
            let d = [
                (-p0 * q[1] + q0 * p[1]) / det,
                (-p[0] * q0 + q[0] * p0) / det,
            ];
            if !SIDES.iter().all(|n| n[0] * d[0] + n[1] * d[1] <= lim) {
                continue;
            }
            if walls
                .iter()
                .any(|w| w.0 + w.1[0] * d[0] + w.1[1] * d[1] > 1e-12 * (w.0.abs() + delta))
            {
                continue;
            }
            let v = m(d);
            if v < best.1 || (v == best.1 && n2(d) < n2(best.0)) {
                best = (d, v);
            }
        }
    }
    best
}

/// Keeps the `PER_PLATE` highest pieces at u (the others are lower than those by more
/// than they can rise over the trust region, or few enough to matter less than the cap).
fn trim(p: &mut Vec<Lin>, delta: f64) {
    // The region lies within 1.02 delta of u.
    let delta = 1.02 * delta;
    let top = p.iter().map(|l| l.v).fold(f64::NEG_INFINITY, f64::max);
    let floor = p
        .iter()
        .map(|l| l.v - delta * (l.w[0].abs() + l.w[1].abs()))
        .fold(f64::NEG_INFINITY, f64::max);
    // A piece that stays below another piece's least value over the region is never the
    // plate's maximum there.
    p.retain(|l| l.v + delta * (l.w[0].abs() + l.w[1].abs()) >= floor.min(top));
    if p.len() > PER_PLATE {
        p.sort_by(|x, y| y.v.total_cmp(&x.v));
        p.truncate(PER_PLATE);
    }
}

/// Builds the candidate edges of the four fingers for the box of half-width `w` about
/// (x, theta) into `sc.cands`; false where a finger has more than [`CAP`] of them.
fn candidates_fit(ex: &ExactEvaluator, sc: &mut Scratch, x: f64, theta: f64, w: f64) -> bool {
    let rad = ex.gripper.finger_radius();
    let big_r = ex.tree.radius();
    let (s0, c0) = theta.sin_cos();
    let m = w + big_r * w / ex.rho;
    let mut cost = Cost::default();
    (0..4).all(|k| {
        ex.tree.window(
            s0,
            c0,
            x,
            m,
            ex.gripper.fingers()[k],
            rad,
            k >= 2,
            CAP,
            &mut sc.cands[k],
            &mut cost,
        )
    })
}

/// The model at (x, theta) for a trust region of radius `delta`: each plate's pieces
/// (trimmed) and the walls, into `sc`. False where a plate has no piece.
fn build_model(ex: &ExactEvaluator, sc: &mut Scratch, x: f64, theta: f64, delta: f64) -> bool {
    let rad = ex.gripper.finger_radius();
    let (s, c) = theta.sin_cos();
    for p in &mut sc.plates {
        p.clear();
    }
    sc.walls.clear();
    let eta = (1e-13 * ex.rho).max(64.0 * f64::EPSILON * (x.abs() + 1.0 + ex.rho));
    for k in 0..4 {
        edges_at(ex, &sc.cands[k], k, x, s, c, rad, &mut sc.edges[k]);
        if rad > 0.0 {
            let ys = if k >= 2 { -1.0 } else { 1.0 };
            let f = ex.gripper.fingers()[k];
            let plate = &mut sc.plates[k / 2];
            disc_pieces(&sc.edges[k], f, x, rad, ex.rho, ys, plate);
        } else {
            pieces(&sc.edges[k], &mut sc.plates[k / 2]);
        }
    }
    for k in 0..4 {
        let ys = if k >= 2 { -1.0 } else { 1.0 };
        walls(
            &sc.edges[k],
            ex.gripper.fingers()[k],
            rad,
            x,
            ys,
            ex.rho,
            delta,
            eta,
            &sc.plates[k / 2],
            &mut sc.walls,
        );
    }
    if sc.plates.iter().any(|p| p.is_empty()) {
        return false;
    }
    for p in &mut sc.plates {
        trim(p, delta);
    }
    true
}

/// The trial step d from u (G there g, the model's predicted decrease `pred`): taken where
/// G is lower at its end and halfway (the region grown where the model was nearly right,
/// so that a slide along a valley stays cheap), else the region shrunk to a quarter of the
/// step. Returns the new (u, g, delta); `calls` counts the evaluations of G.
fn try_step(
    ex: &ExactEvaluator,
    (u, g): ([f64; 2], f64),
    d: [f64; 2],
    pred: f64,
    (delta, delta_max): (f64, f64),
    calls: &mut usize,
) -> ([f64; 2], f64, f64) {
    let step = d[0].hypot(d[1]);
    let q = [u[0] + d[0], u[1] + d[1]];
    *calls += 1;
    let lower = ex.g_below(q, g).filter(|_| {
        *calls += 1;
        ex.g([u[0] + 0.5 * d[0], u[1] + 0.5 * d[1]]) <= g
    });
    match lower {
        Some(gq) => {
            let delta = if g - gq >= 0.5 * pred {
                delta.max(2.0 * step).min(delta_max.max(delta))
            } else {
                delta
            };
            (q, gq, delta)
        }
        None => (u, g, 0.25 * step),
    }
}

/// From u0 (G(u0) = g0), the corner of G's pieces that the model leads to, with trust
/// regions (16-gons about circles) starting at radius `delta`, grown to at most
/// `delta_max` while the model predicts well (a slide along a valley or a cliff's foot:
/// the refinement gives a grid spacing, so that a slide's steps stay within one, as a
/// pattern search's do) and ending below `h_min` (lengths). None where the model cannot
/// be built at u0 (G at the stroke's least value, a plate with no piece, a finger with
/// too many candidates): the caller's descent goes on without it. Where that happens after
/// a step, the lowest point reached is returned, not converged.
pub fn solve(
    ex: &ExactEvaluator,
    u0: [f64; 2],
    g0: f64,
    delta: f64,
    delta_max: f64,
    h_min: f64,
) -> Option<Solved> {
    let rad = ex.gripper.finger_radius();
    if !g0.is_finite() || g0 <= ex.gripper.stroke().min() || !(delta > 0.0) {
        return None;
    }
    SCRATCH.with(|sc| {
        let mut sc = sc.borrow_mut();
        let sc = &mut *sc;
        sc.built = None;
        let (mut u, mut g, mut delta) = (u0, g0, delta);
        let mut calls = 0;
        // Giving up: nothing where no step was taken, else the lowest point reached.
        let stop = |u: [f64; 2], g: f64, calls: usize| {
            (u != u0).then_some(Solved {
                u,
                g,
                converged: false,
                calls,
            })
        };
        for _ in 0..ROUNDS {
            let (x, theta) = (u[0], u[1] / ex.rho);
            // Candidates for a box of half-width 2 delta about the first pose, rebuilt when
            // the trust region leaves it.
            // The 16-gon lies within 1.02 delta of its centre.
            let reach = 1.02 * delta;
            let inside = sc.built.is_some_and(|(bx, bt, bw)| {
                (x - bx).abs() + reach <= bw && ex.rho * (theta - bt).abs() + reach <= bw
            });
            if !inside {
                let w = 2.0 * delta;
                if !candidates_fit(ex, sc, x, theta, w) {
                    // A disc on a finely faceted round outline rests within reach of
                    // many facets: a smaller region holds fewer.
                    if rad > 0.0 && delta > 64.0 * h_min {
                        delta *= 0.25;
                        sc.built = None;
                        continue;
                    }
                    return stop(u, g, calls);
                }
                sc.built = Some((x, theta, w));
            }
            if !build_model(ex, sc, x, theta, delta) {
                return stop(u, g, calls);
            }
            let (d, mv) = model_min(&sc.plates[0], &sc.plates[1], &sc.walls, delta);
            let m0: f64 = sc
                .plates
                .iter()
                .map(|p| p.iter().map(|l| l.v).fold(f64::NEG_INFINITY, f64::max))
                .sum();
            let pred = m0 - mv;
            let step = d[0].hypot(d[1]);
            // Stationary: the model's least point is u, or within the least step of it
            // (the pieces' values carry rounding of their gradients times the ulps of u,
            // far above G's own).
            let stationary = !(pred > 4.0 * f64::EPSILON * (g.abs() + 1.0)) || step <= h_min;
            // A disc's pieces are curved (its arcs, and the tilt of the moved-out
            // edges), so a model that is right to first order can still be rejected at
            // every step; its regions then shrink until any decrease it predicts is
            // below rounding, though its least point stays on the region's rim (a slope
            // too shallow to follow by that many halvings). Only a least point well
            // inside the region is a corner.
            if stationary && (rad == 0.0 || step <= 0.5 * delta) {
                return Some(Solved {
                    u,
                    g,
                    converged: true,
                    calls,
                });
            }
            (u, g, delta) = try_step(ex, (u, g), d, pred, (delta, delta_max), &mut calls);
            if delta < h_min {
                break;
            }
        }
        Some(Solved {
            u,
            g,
            converged: false,
            calls,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lin(v: f64, w: [f64; 2]) -> Lin {
        Lin { v, w }
    }

    /// |dx - 0.1| + |dw + 0.2| as max + max: least at (0.1, -0.2), where it is 0.
    #[test]
    fn model_min_finds_the_corner_and_stays_in_the_region() {
        let a = [lin(-0.1, [1.0, 0.0]), lin(0.1, [-1.0, 0.0])];
        let b = [lin(0.2, [0.0, 1.0]), lin(-0.2, [0.0, -1.0])];
        let (d, v) = model_min(&a, &b, &[], 1.0);
        assert!(
            (d[0] - 0.1).abs() < 1e-15 && (d[1] + 0.2).abs() < 1e-15,
            "{d:?}"
        );
        assert!(v.abs() < 1e-15, "{v}");
        // A region too small to reach it: the way down, along (1, -1), as far as the
        // 16-gon goes (its side with that normal, at 0.05).
        let (d, v) = model_min(&a, &b, &[], 0.05);
        let want = 0.3 - 0.05 * std::f64::consts::SQRT_2;
        assert!((v - want).abs() < 1e-15, "{v} {want}");
        assert!(
            d[0].hypot(d[1]) <= 0.05 * 1.02 && d[0] > 0.0 && d[1] < 0.0,
            "{d:?}"
        );
    }

    /// A wall (dx <= 0.04 here) holds the least point at its foot.
    #[test]
    fn model_min_stops_at_a_wall() {
        let a = [lin(-0.1, [1.0, 0.0]), lin(0.1, [-1.0, 0.0])];
        let b = [lin(0.2, [0.0, 1.0]), lin(-0.2, [0.0, -1.0])];
        let (d, v) = model_min(&a, &b, &[(-0.04, [1.0, 0.0])], 1.0);
        assert!(
            (d[0] - 0.04).abs() < 1e-15 && (d[1] + 0.2).abs() < 1e-15,
            "{d:?}"
        );
        assert!((v - 0.06).abs() < 1e-15, "{v}");
    }

    /// A plate of parallel pieces (a valley along dw) and a sloped one: the least point
    /// nearest 0 of the segment where both are least.
    #[test]
    fn model_min_prefers_the_nearest_of_equal_points() {
        let a = [lin(0.0, [1.0, 0.0]), lin(0.0, [-1.0, 0.0])];
        let b = [lin(0.0, [0.0, 0.0])];
        let (d, v) = model_min(&a, &b, &[], 1.0);
        assert_eq!((d, v), ([0.0, 0.0], 0.0));
    }

    /// Pieces no higher than another's least over the region are dropped, the rest kept.
    #[test]
    fn trim_drops_pieces_that_cannot_be_the_top() {
        let mut p = vec![
            lin(1.0, [0.1, 0.0]),
            lin(0.5, [0.1, 0.0]),
            lin(0.95, [1.0, 0.0]),
        ];
        trim(&mut p, 0.1);
        assert_eq!(p.len(), 2);
        assert!(p.iter().all(|l| l.v > 0.9));
    }
}
