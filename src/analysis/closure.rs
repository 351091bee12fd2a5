//! Analytic form closure at a pose, independent of the grid (SPEC.md section 4): the
//! fingers that touch, each contact's point and the object's outward normal(s), the
//! pushing wrenches (-n, (p - c) x (-n) / rho), and an exact test that they positively
//! span R^3.

use serde::{Deserialize, Serialize};

use crate::eval::reference;
use crate::model::{Gripper, Part};

/// How a finger touches the part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// A point finger inside an edge: one normal.
    Edge,
    /// A point finger on a convex vertex: either adjacent edge's normal may act, and
    /// closure must hold for every choice.
    ConvexVertex,
    /// A point finger in a reflex corner: both edge normals act.
    ReflexVertex,
    /// A disc finger: the normal from the touched point toward the disc centre (one per
    /// touched point).
    Disc,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// 1..=4 (F1, F2 upper plate; F3, F4 lower).
    pub finger: usize,
    pub kind: ContactKind,
    /// Touched point(s) on the part, in the gripper frame (one per normal for discs).
    pub points: Vec<[f64; 2]>,
    /// The part's outward normal(s) there.
    pub normals: Vec<[f64; 2]>,
    /// Edge or vertex index on the part.
    pub feature: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormClosure {
    pub closed: bool,
    pub contacts: Vec<Contact>,
    /// Wrenches of the (first) choice of normals.
    pub wrenches: usize,
    /// Choices of normals tested (2 per convex-vertex contact).
    pub choices: usize,
    /// Fingers (1..=4) whose line passes within the contact tolerance of the part's
    /// leftmost or rightmost point: G jumps there (the finger slipping off the tip).
    pub grazing: Vec<usize>,
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn outward(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    // The polygon is counter-clockwise: the outward normal of edge a -> b is (dy, -dx).
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    [dy / l, -dx / l]
}

fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * dx, a[1] + t * dy]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The contacts at pose (x, theta): fingers whose height is within `tol` (absolute) of
/// their plate's height.
pub fn contacts(part: &Part, gripper: &Gripper, x: f64, theta: f64, tol: f64) -> Vec<Contact> {
    let poly = reference::place(part, x, theta);
    let n = poly.len();
    let h = reference::finger_heights(part, gripper, x, theta);
    let upper = h[0].max(h[1]);
    let lower = h[2].min(h[3]);
    let r = gripper.finger_radius;
    let mut out = Vec::new();
    for (k, &hk) in h.iter().enumerate() {
        let touching = if k < 2 {
            hk.is_finite() && hk >= upper - tol
        } else {
            hk.is_finite() && hk <= lower + tol
        };
        if !touching {
            continue;
        }
        let c = [gripper.fingers[k], hk];
        if r > 0.0 {
            let mut points: Vec<[f64; 2]> = Vec::new();
            let mut feature = 0;
            for e in 0..n {
                let q = closest_on_segment(c, poly[e], poly[(e + 1) % n]);
                if (dist(q, c) - r).abs() <= tol && !points.iter().any(|p| dist(*p, q) <= tol) {
                    if points.is_empty() {
                        feature = e;
                    }
                    points.push(q);
                }
            }
            let normals = points
                .iter()
                .map(|q| {
                    let d = dist(c, *q);
                    [(c[0] - q[0]) / d, (c[1] - q[1]) / d]
                })
                .collect();
            out.push(Contact {
                finger: k + 1,
                kind: ContactKind::Disc,
                points,
                normals,
                feature,
            });
            continue;
        }
        if let Some(v) = (0..n).find(|&v| dist(poly[v], c) <= tol) {
            let prev = poly[(v + n - 1) % n];
            let next = poly[(v + 1) % n];
            let convex = cross(
                [poly[v][0] - prev[0], poly[v][1] - prev[1]],
                [next[0] - poly[v][0], next[1] - poly[v][1]],
            ) > 0.0;
            out.push(Contact {
                finger: k + 1,
                kind: if convex {
                    ContactKind::ConvexVertex
                } else {
                    ContactKind::ReflexVertex
                },
                points: vec![poly[v]],
                normals: vec![outward(prev, poly[v]), outward(poly[v], next)],
                feature: v,
            });
            continue;
        }
        let mut best = (f64::INFINITY, 0);
        for e in 0..n {
            let d = dist(closest_on_segment(c, poly[e], poly[(e + 1) % n]), c);
            if d < best.0 {
                best = (d, e);
            }
        }
        let e = best.1;
        out.push(Contact {
            finger: k + 1,
            kind: ContactKind::Edge,
            points: vec![c],
            normals: vec![outward(poly[e], poly[(e + 1) % n])],
            feature: e,
        });
    }
    out
}

/// Whether the vectors positively span R^3, decided exactly up to `eps` (on unit
/// vectors): they do iff they have rank 3 and no nonzero z has z . w <= 0 for all w. If
/// such a z exists with rank 3, the cone of them is pointed and has an extreme ray with two
/// independent tight constraints, i.e. z is +-(w_i x w_j) for some pair: only those
/// candidates need checking.
pub fn positively_spans(ws: &[[f64; 3]], eps: f64) -> bool {
    if ws.len() < 4 {
        return false;
    }
    let unit: Vec<[f64; 3]> = ws
        .iter()
        .filter_map(|w| {
            let l = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            (l > 0.0).then(|| [w[0] / l, w[1] / l, w[2] / l])
        })
        .collect();
    let c3 = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let n = unit.len();
    let mut rank3 = false;
    'outer: for i in 0..n {
        for j in i + 1..n {
            let z = c3(unit[i], unit[j]);
            for w in &unit[j + 1..] {
                if dot(z, *w).abs() > eps {
                    rank3 = true;
                    break 'outer;
                }
            }
        }
    }
    if !rank3 {
        return false;
    }
    for i in 0..n {
        for j in i + 1..n {
            let z = c3(unit[i], unit[j]);
            let l = dot(z, z).sqrt();
            if l <= eps {
                continue;
            }
            for s in [1.0, -1.0] {
                let zz = [s * z[0] / l, s * z[1] / l, s * z[2] / l];
                if unit.iter().all(|w| dot(zz, *w) <= eps) {
                    return false;
                }
            }
        }
    }
    true
}

/// The analytic form-closure check at pose (x, theta). `tol` is the contact tolerance
/// (absolute, in the part's units).
pub fn form_closure(part: &Part, gripper: &Gripper, x: f64, theta: f64, tol: f64) -> FormClosure {
    let cs = contacts(part, gripper, x, theta, tol);
    let rho = part.radius().max(f64::MIN_POSITIVE);
    let c = [x, 0.0];
    let wrench = |p: [f64; 2], nrm: [f64; 2]| {
        let f = [-nrm[0], -nrm[1]];
        [f[0], f[1], cross([p[0] - c[0], p[1] - c[1]], f) / rho]
    };
    // Every choice of one normal per convex-vertex contact.
    let choosers: Vec<usize> = (0..cs.len())
        .filter(|&k| cs[k].kind == ContactKind::ConvexVertex)
        .collect();
    let choices = 1usize << choosers.len();
    let mut closed = true;
    let mut first_count = 0;
    for mask in 0..choices {
        let mut ws = Vec::new();
        for (k, ct) in cs.iter().enumerate() {
            match ct.kind {
                ContactKind::ConvexVertex => {
                    let bit = choosers.iter().position(|&q| q == k).unwrap();
                    let pick = (mask >> bit) & 1;
                    ws.push(wrench(ct.points[0], ct.normals[pick]));
                }
                ContactKind::ReflexVertex => {
                    for nrm in &ct.normals {
                        ws.push(wrench(ct.points[0], *nrm));
                    }
                }
                ContactKind::Edge | ContactKind::Disc => {
                    for (p, nrm) in ct.points.iter().zip(&ct.normals) {
                        ws.push(wrench(*p, *nrm));
                    }
                }
            }
        }
        if mask == 0 {
            first_count = ws.len();
        }
        if !positively_spans(&ws, 1e-9) {
            closed = false;
            break;
        }
    }
    let poly = reference::place(part, x, theta);
    let lo = poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - gripper.finger_radius;
    let hi = poly.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + gripper.finger_radius;
    let grazing = (0..4)
        .filter(|&k| {
            let f = gripper.fingers[k];
            (f - lo).abs() <= tol || (f - hi).abs() <= tol
        })
        .map(|k| k + 1)
        .collect();
    FormClosure {
        closed,
        contacts: cs,
        wrenches: first_count,
        choices,
        grazing,
    }
}
