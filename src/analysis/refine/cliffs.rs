//! Minima on cliffs and along the curves where a vertex of the part lies on a finger's
//! line: the snap to a cliff's foot, the one-dimensional searches along those curves, and
//! the slide along a cliff's foot.

use crate::analysis::exact::ExactEvaluator;
use crate::eval::reference;
use crate::model::Gripper;

/// The vertical lines along which G has cliffs and kinks: each finger's line for point
/// fingers, the two edges of each disc's strip.
fn cliff_lines(gripper: &Gripper) -> Vec<f64> {
    let r = gripper.finger_radius();
    let mut lines = Vec::with_capacity(8);
    for &f in &gripper.fingers() {
        if r > 0.0 {
            lines.extend([f - r, f + r]);
        } else {
            lines.push(f);
        }
    }
    lines
}

/// The side of a vertical line the part lies on at a vertex on it, from its neighbours'
/// offsets `a`, `b` past the line: +1 (both at or right of it), -1 (both at or left), 0
/// (one on each side: the line crosses the boundary there, no cliff).
fn part_side(a: f64, b: f64) -> f64 {
    if a >= 0.0 && b >= 0.0 {
        1.0
    } else if a <= 0.0 && b <= 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The most a vertex's edges may turn, as the sine of the angle between them, for the
/// vertex to count as straight through: its edges' lines coincide to within the rounding
/// of the vertices, so G has no kink or cliff of its own along the curve where it lies on
/// a finger's line (the contact stays on one line across it), and the searches below
/// skip it. A side drawn as thousands of collinear points has as many such vertices, each
/// of which lies on a finger's line wherever the side does: searched one by one, each
/// search evaluating G where the line runs along the side (every edge of it near the line),
/// they made the refinement quadratic in the number of points.
const STRAIGHT: f64 = 1e-10;

/// Whether vertex v of the closed polygon `verts` is straight through ([`STRAIGHT`]): its
/// edges go on in the same direction and turn by less than that.
fn straight_through(verts: &[[f64; 2]], v: usize) -> bool {
    let n = verts.len();
    let (p, q, w) = (verts[(v + n - 1) % n], verts[v], verts[(v + 1) % n]);
    let d1 = [q[0] - p[0], q[1] - p[1]];
    let d2 = [w[0] - q[0], w[1] - q[1]];
    let cross = d1[0] * d2[1] - d1[1] * d2[0];
    let dot = d1[0] * d2[0] + d1[1] * d2[1];
    dot > 0.0 && cross.abs() <= STRAIGHT * d1[0].hypot(d1[1]) * d2[0].hypot(d2[1])
}

/// Minima on cliffs. Where a finger's line (a disc's strip edge) passes exactly through a
/// vertex of the part whose edges stay on one side, or along an edge, G jumps: the part
/// would cut the finger's shaft. A minimum often sits at the foot of such a cliff, and in
/// the corner where two of them meet (an edge upright on the line) it is the end of a
/// valley so narrow and flat that no descent resolves it. This proposes the poses exactly
/// at the foot of every cliff within `reach` of u (the vertex or the edge put on the line,
/// offset by about 1e-13 rho to the side where the finger misses) and returns the lowest if it
/// is lower than `g`. Straight-through vertices ([`straight_through`]) are skipped, and of
/// a run of collinear edges within `reach` only the first is stood upright (the others
/// give the same pose, to within rounding).
pub fn snap_to_cliffs(
    ex: &ExactEvaluator,
    u: [f64; 2],
    g: f64,
    reach: f64,
) -> Option<([f64; 2], f64)> {
    let (x, theta) = ex.to_pose(u);
    let verts = ex.part.vertices();
    let n = verts.len();
    let poly = reference::place(ex.part, x, theta);
    let lines = cliff_lines(ex.gripper);
    let mut best: Option<([f64; 2], f64)> = None;
    let mut consider = |uc: [f64; 2]| {
        let gc = ex.g(uc);
        if gc < best.map_or(g, |b| b.1) {
            best = Some((uc, gc));
        }
    };
    for &s in &lines {
        // Far enough past the line that the finger misses in f64, and no farther.
        let eta = (1e-13 * ex.rho).max(64.0 * f64::EPSILON * (x.abs() + s.abs() + ex.rho));
        for v in 0..n {
            let p = poly[v];
            if (p[0] - s).abs() > reach {
                continue;
            }
            let straight = straight_through(verts, v);
            let prev = poly[(v + n - 1) % n];
            if straight && (prev[0] - s).abs() <= reach {
                // The edge into v, collinear with the one out of it, was tried already.
                continue;
            }
            let (a, b) = (poly[(v + n - 1) % n][0] - p[0], poly[(v + 1) % n][0] - p[0]);
            // The part's side of the vertex (both neighbours there).
            let dir = part_side(a, b);
            if dir != 0.0 && !straight {
                consider([x + (s + dir * eta - p[0]), u[1]]);
            }
            // An edge from v nearly along the line: stand it upright on the line.
            let w = (v + 1) % n;
            if (poly[w][0] - s).abs() <= reach {
                let d = [verts[w][0] - verts[v][0], verts[w][1] - verts[v][1]];
                // (R(t) d).x = cos t d.x - sin t d.y = 0: t = atan2(d.x, d.y) + k pi.
                let t0 = d[0].atan2(d[1]);
                let k = ((theta - t0) / std::f64::consts::PI).round();
                let t = t0 + k * std::f64::consts::PI;
                let q = reference::place(ex.part, x, t);
                // The edge's outward normal (dy, -dx) points away from the part.
                let side = if q[w][1] - q[v][1] > 0.0 { -1.0 } else { 1.0 };
                consider([x + (s + side * eta - q[v][0]), t * ex.rho]);
            }
        }
    }
    best
}

/// Descent along the curves where a vertex of the part lies exactly on a finger's line
/// (or a disc's strip edge). G has a kink across each: a valley where the finger sits in
/// a reflex corner (a notch), a cliff where the vertex's edges stay on one side (the
/// finger slipping off; the curve is then followed at its foot, 1e-13 rho to the side
/// where the finger misses). Minima often lie on these curves, at the end of a valley far
/// too narrow for a pattern search, so G is minimised along each curve within `reach` of
/// u by a one-dimensional search in theta. Returns the lowest point found if it is lower
/// than `g`. Straight-through vertices ([`straight_through`]) have no such kink or cliff
/// and are skipped.
pub fn along_vertex_lines(
    ex: &ExactEvaluator,
    u: [f64; 2],
    g: f64,
    reach: f64,
    h0: f64,
) -> Option<([f64; 2], f64)> {
    along_vertex_lines_within(ex, u, g, reach, h0, 1e3 * reach.max(h0), f64::INFINITY)
}

/// [`along_vertex_lines`], each search ending once it is more than `travel` (in rho theta)
/// from u and taking steps of at most `max_step` (in rho theta; infinity: unbounded, as
/// `along_vertex_lines`, whose searches stop 1e3 `reach.max(h0)` from u).
fn along_vertex_lines_within(
    ex: &ExactEvaluator,
    u: [f64; 2],
    g: f64,
    reach: f64,
    h0: f64,
    travel: f64,
    max_step: f64,
) -> Option<([f64; 2], f64)> {
    let (x, theta) = ex.to_pose(u);
    let verts = ex.part.vertices();
    let n = verts.len();
    let (s0, c0) = theta.sin_cos();
    let placed_x = |p: [f64; 2], s: f64, c: f64| c * p[0] - s * p[1];
    let lines = cliff_lines(ex.gripper);
    let mut best: Option<([f64; 2], f64)> = None;
    for &line in &lines {
        let eta = (1e-13 * ex.rho).max(64.0 * f64::EPSILON * (x.abs() + line.abs() + ex.rho));
        for v in 0..n {
            let pv = verts[v];
            let xv = x + placed_x(pv, s0, c0);
            if (xv - line).abs() > reach || straight_through(verts, v) {
                continue;
            }
            let a = placed_x(verts[(v + n - 1) % n], s0, c0) - placed_x(pv, s0, c0);
            let b = placed_x(verts[(v + 1) % n], s0, c0) - placed_x(pv, s0, c0);
            // On a cliff, follow its foot on the side where the finger misses.
            let off = part_side(a, b) * eta;
            let pose = |t: f64| -> [f64; 2] {
                let (s, c) = t.sin_cos();
                [line + off - placed_x(pv, s, c), t * ex.rho]
            };
            let at = |t: f64| -> ([f64; 2], f64) {
                let uc = pose(t);
                (uc, ex.g(uc))
            };
            let (mut ub, mut gb) = at(theta);
            let mut step = (h0 / ex.rho).max(1e-9);
            let step_cap = max_step / ex.rho;
            let t_min = 1e-13;
            let mut t = theta;
            let mut evals = 0;
            while step >= t_min && evals < 400 {
                let mut moved = false;
                for sgn in [1.0, -1.0] {
                    let uc = pose(t + sgn * step);
                    evals += 1;
                    // Lower, and not across a wall: the midpoint on the curve must not be
                    // higher.
                    let Some(gc) = ex.g_below(uc, gb) else {
                        continue;
                    };
                    if at(t + 0.5 * sgn * step).1 <= gb {
                        t += sgn * step;
                        ub = uc;
                        gb = gc;
                        moved = true;
                        break;
                    }
                }
                step = if moved {
                    (step * 2.0).min(step_cap)
                } else {
                    step * 0.5
                };
                // Stay near where the search started (this is a local refinement).
                if (t - theta).abs() * ex.rho > travel {
                    break;
                }
            }
            if gb < best.map_or(g, |q| q.1) {
                best = Some((ub, gb));
            }
        }
    }
    best
}

/// Follows the cliff feet through u ([`along_vertex_lines`]: the curves where a vertex
/// within 1e-6 rho of a finger's line stays on it) up to a grid spacing from u, in steps
/// of at most a sixteenth of one (the pattern search's longest, so the test against
/// crossing a wall, the midpoint not higher, looks as closely as a descent's does).
/// Where a leg ends a spacing away (still falling at its reach), the next goes on from
/// its end, lower than it by more than `settle`, up to [`SLIDE_LEGS`] legs.
/// Returns the lowest point if it is lower than `g`.
pub(super) fn slide_along_cliff(
    ex: &ExactEvaluator,
    u: [f64; 2],
    g: f64,
    h0: f64,
    spacing: f64,
    settle: f64,
) -> Option<([f64; 2], f64)> {
    let leg = |from: [f64; 2], below: f64| {
        along_vertex_lines_within(ex, from, below, 1e-6 * ex.rho, h0, spacing, spacing / 16.0)
    };
    let (mut from, mut best) = (u, leg(u, g)?);
    for _ in 1..SLIDE_LEGS {
        if (best.0[1] - from[1]).abs() <= spacing {
            break;
        }
        from = best.0;
        match leg(from, best.1 - settle) {
            Some(b) => best = b,
            None => break,
        }
    }
    Some(best)
}

/// The most legs of a grid spacing a slide along a cliff's foot takes
/// ([`slide_along_cliff`]): enough for feet some 30 spacings long (a spiral's outline, a
/// scroll of 1,069 vertices), along which a slide of one spacing a round would not reach
/// the foot's lowest point within the refinement's rounds.
const SLIDE_LEGS: usize = 64;
