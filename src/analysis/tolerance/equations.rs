//! The contact equations of a V-bottom (docs/model.md section 4, "Finger tolerance"): each
//! contact of the minimum is a gap that is zero, a smooth function of the pose
//! `z = (x, theta, hu, hl)` (part at y = 0, plates' tip lines at heights hu and hl) and of
//! the finger abscissas `f`. [`System::solve`] continues the solution to displaced
//! fingers by Gauss-Newton; [`System::slacks`] measures how far each way of breaking the
//! grasp is.

use super::degenerate::{features_of, Feature};
use crate::analysis::closure::{self, Contact, ContactKind};
use crate::analysis::refine::MARGINAL_BAND;
use crate::eval::reference;
use crate::geometry::{closest_on_segment, cross, dist, norm};
use crate::model::{Gripper, Part};

/// One scalar (or, for a tip on a vertex, two) gap equation(s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Eq {
    /// A point tip (or the tip's point on an edge along the finger's line) on edge `e`'s
    /// line: the signed distance of the tip from the line is 0.
    TipEdge { finger: usize, edge: usize },
    /// A point finger's line along edge `e`, its tip inside the edge (a shaft contact at
    /// the tip): the tip is [`FOOT`] outside the edge's line, as a shaft vertex is kept
    /// off the line, so that the edge lies along the shaft and not under the tip.
    TipAlongEdge { finger: usize, edge: usize },
    /// A point tip on vertex `v`: the vertex is the tip (two equations).
    TipVertex { finger: usize, vertex: usize },
    /// A disc on edge `e`: the centre's distance from the edge's line is r.
    DiscEdge { finger: usize, edge: usize },
    /// A disc on vertex `v`: the centre is r from the vertex.
    DiscVertex { finger: usize, vertex: usize },
    /// Vertex `v` against the shaft (or a disc's strip edge `side` = -1, +1; 0 for a point
    /// finger), beyond the tip, the part on side `dir` of the line: the vertex's x is
    /// `f + side r`, kept [`FOOT`] to the part's side (the foot of the cliff: exactly on
    /// the line the finger would rest on the vertex instead, docs/model.md section 4).
    Shaft {
        finger: usize,
        vertex: usize,
        side: f64,
        dir: f64,
    },
}

impl Eq {
    pub(super) fn rows(&self) -> usize {
        match self {
            Eq::TipVertex { .. } => 2,
            _ => 1,
        }
    }

    pub(super) fn finger(&self) -> usize {
        match *self {
            Eq::TipEdge { finger, .. }
            | Eq::TipAlongEdge { finger, .. }
            | Eq::TipVertex { finger, .. }
            | Eq::DiscEdge { finger, .. }
            | Eq::DiscVertex { finger, .. }
            | Eq::Shaft { finger, .. } => finger,
        }
    }
}

/// How far a shaft vertex is kept off the finger's line, to the part's side, as a fraction
/// of rho (the refinement's foot of a cliff is 1e-13 rho short of the wall).
pub(super) const FOOT: f64 = 1e-12;

/// A way the grasp breaks, and how far it is (a length, or the margin's excess).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Slack {
    pub what: String,
    pub value: f64,
}

/// What the contacts found at a continued pose must be: the minimum's, contact for
/// contact, or (a degenerate minimum, continued by a choice of its equations) places
/// among the minimum's.
pub(super) enum Expect {
    Same(Vec<Key>),
    Among(Vec<Feature>),
}

/// The contact equations of one minimum.
#[derive(Clone)]
pub(super) struct System<'a> {
    pub part: &'a Part,
    pub base: &'a Gripper,
    pub eqs: Vec<Eq>,
    /// Fingers (0-based) with no contact at the minimum.
    pub free: Vec<usize>,
    pub min_margin: f64,
    pub tol: f64,
    pub funnel_level: f64,
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// The vertex of the part (placed as `poly`) within `tol` of a touched point `q`.
pub(super) fn vertex_at(poly: &[[f64; 2]], q: [f64; 2], tol: f64) -> Option<usize> {
    (0..poly.len()).find(|&v| dist(poly[v], q) <= tol)
}

/// The edge within `tol` of a touched point `q`: `hint` where it is one, else the first.
pub(super) fn edge_at(
    poly: &[[f64; 2]],
    q: [f64; 2],
    tol: f64,
    hint: Option<usize>,
) -> Option<usize> {
    let n = poly.len();
    let on = |e: usize| dist(closest_on_segment(q, poly[e], poly[(e + 1) % n]), q) <= tol;
    hint.filter(|&e| on(e)).or_else(|| (0..n).find(|&e| on(e)))
}

/// The contact equations of `contacts` (found at the pose, part placed as `poly`), or why
/// they cannot be written (a disc patch: places that tie are alternatives, no one
/// continuation).
pub(super) fn equations(
    poly: &[[f64; 2]],
    gripper: &Gripper,
    contacts: &[Contact],
    tol: f64,
) -> Result<Vec<Eq>, String> {
    let r = gripper.finger_radius();
    let vertex_at = |p: [f64; 2]| vertex_at(poly, p, tol);
    let mut eqs = Vec::new();
    for c in contacts {
        let finger = c.finger - 1;
        let f = gripper.fingers()[finger];
        match c.kind {
            ContactKind::Edge => eqs.push(Eq::TipEdge {
                finger,
                edge: c.feature,
            }),
            ContactKind::ConvexVertex | ContactKind::ReflexVertex => eqs.push(Eq::TipVertex {
                finger,
                vertex: c.feature,
            }),
            ContactKind::DiscPatch => {
                return Err(format!(
                    "finger {} touches places that tie (a disc patch): no single continuation",
                    c.finger
                ))
            }
            ContactKind::Disc => {
                for &q in &c.points {
                    if let Some(v) = vertex_at(q) {
                        eqs.push(Eq::DiscVertex { finger, vertex: v });
                        continue;
                    }
                    let e = edge_at(poly, q, tol, None)
                        .ok_or_else(|| format!("finger {}: touched point on no edge", c.finger))?;
                    eqs.push(Eq::DiscEdge { finger, edge: e });
                }
            }
            ContactKind::Shaft => {
                let is_tip = c.points.len() == 1
                    && vertex_at(c.points[0]).is_none()
                    && r == 0.0
                    && (c.points[0][0] - f).abs() <= tol;
                if is_tip {
                    // The tip's point inside an edge along the line.
                    eqs.push(Eq::TipAlongEdge {
                        finger,
                        edge: c.feature,
                    });
                    continue;
                }
                for &p in &c.points {
                    let v = vertex_at(p)
                        .ok_or_else(|| format!("finger {}: shaft point on no vertex", c.finger))?;
                    let side = if r == 0.0 { 0.0 } else { (p[0] - f).signum() };
                    // The part lies on the side its outward normal there points away from.
                    let dir = -c.normals[c.points.iter().position(|q| *q == p).unwrap_or(0)][0];
                    eqs.push(Eq::Shaft {
                        finger,
                        vertex: v,
                        side,
                        dir: dir.signum(),
                    });
                }
            }
        }
    }
    Ok(eqs)
}

impl System<'_> {
    fn gripper(&self, df: [f64; 4]) -> Option<Gripper> {
        let f0 = self.base.fingers();
        let f = [f0[0] + df[0], f0[1] + df[1], f0[2] + df[2], f0[3] + df[3]];
        self.base.with(Some(f), None, None).ok()
    }

    fn tip(&self, g: &Gripper, z: [f64; 4], k: usize) -> [f64; 2] {
        [g.fingers()[k], if k < 2 { z[2] } else { z[3] }]
    }

    /// The gaps of every equation at pose z with gripper g.
    fn residual(&self, g: &Gripper, z: [f64; 4], out: &mut Vec<f64>) {
        out.clear();
        let poly = reference::place(self.part, z[0], z[1]);
        let n = poly.len();
        let r = g.finger_radius();
        let rho = self.part.radius();
        let line_dist = |e: usize, p: [f64; 2]| {
            let (a, b) = (poly[e], poly[(e + 1) % n]);
            let d = sub(b, a);
            // Outward positive (counter-clockwise outline: outward is to the right).
            -cross(d, sub(p, a)) / norm(d)
        };
        for eq in &self.eqs {
            match *eq {
                Eq::TipEdge { finger, edge } => out.push(line_dist(edge, self.tip(g, z, finger))),
                Eq::TipAlongEdge { finger, edge } => {
                    out.push(line_dist(edge, self.tip(g, z, finger)) - FOOT * rho)
                }
                Eq::TipVertex { finger, vertex } => {
                    let d = sub(poly[vertex], self.tip(g, z, finger));
                    out.extend([d[0], d[1]]);
                }
                Eq::DiscEdge { finger, edge } => {
                    out.push(line_dist(edge, self.tip(g, z, finger)) - r)
                }
                Eq::DiscVertex { finger, vertex } => {
                    out.push(dist(poly[vertex], self.tip(g, z, finger)) - r)
                }
                Eq::Shaft {
                    finger,
                    vertex,
                    side,
                    dir,
                } => {
                    out.push(poly[vertex][0] - (g.fingers()[finger] + side * r + dir * FOOT * rho))
                }
            }
        }
    }

    pub(super) fn rows(&self) -> usize {
        self.eqs.iter().map(Eq::rows).sum()
    }

    /// The pose solving every equation with the fingers displaced by `df`, from `z0`, by
    /// Gauss-Newton (finite-difference Jacobian); None where it does not converge to
    /// gaps below 1e-11 rho (the continuation is gone, or the equations are inconsistent).
    pub(super) fn solve(&self, z0: [f64; 4], df: [f64; 4]) -> Option<(Gripper, [f64; 4])> {
        let g = self.gripper(df)?;
        let rho = self.part.radius();
        let mut z = z0;
        let (mut r0, mut r1) = (Vec::new(), Vec::new());
        let steps = [1e-7 * rho, 1e-7, 1e-7 * rho, 1e-7 * rho];
        for _ in 0..40 {
            self.residual(&g, z, &mut r0);
            let worst = r0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !worst.is_finite() {
                return None;
            }
            if worst <= 1e-13 * rho {
                return Some((g, z));
            }
            let m = r0.len();
            let mut jac = vec![[0.0; 4]; m];
            for (c, &h) in steps.iter().enumerate() {
                let mut zp = z;
                zp[c] += h;
                self.residual(&g, zp, &mut r1);
                for i in 0..m {
                    jac[i][c] = (r1[i] - r0[i]) / h;
                }
            }
            let dz = least_squares(&jac, &r0)?;
            for c in 0..4 {
                z[c] -= dz[c];
            }
            if dz[0].abs() + dz[2].abs() + dz[3].abs() > 10.0 * rho || dz[1].abs() > 1.0 {
                return None;
            }
        }
        self.residual(&g, z, &mut r0);
        let worst = r0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (worst <= 1e-11 * rho).then_some((g, z))
    }

    /// Every way the continued grasp at `z` (gripper `g`) can break, with how far it is:
    /// each contact's distance from the ends of its edge (or, for a disc on a vertex,
    /// from the ends of the vertex's normal cone, along the disc), each shaft vertex's
    /// height beyond the tip, each free finger's gap, the spanning margin's excess over
    /// the threshold, and the funnel level's excess over G. Ok also says whether the
    /// contacts found geometrically at z are those `expect`ed.
    pub(super) fn slacks(
        &self,
        g: &Gripper,
        z: [f64; 4],
        expect: &Expect,
    ) -> (Vec<Slack>, Result<(), String>) {
        let poly = reference::place(self.part, z[0], z[1]);
        let n = poly.len();
        let r = g.finger_radius();
        let mut out = Vec::new();
        let mut edge_ends = |what: String, e: usize, p: [f64; 2]| {
            let (a, b) = (poly[e], poly[(e + 1) % n]);
            let d = sub(b, a);
            let l = norm(d);
            let t = (sub(p, a)[0] * d[0] + sub(p, a)[1] * d[1]) / l;
            out.push(Slack {
                what,
                value: t.min(l - t),
            });
        };
        for eq in &self.eqs {
            match *eq {
                Eq::TipEdge { finger, edge }
                | Eq::TipAlongEdge { finger, edge }
                | Eq::DiscEdge { finger, edge } => {
                    let c = self.tip(g, z, finger);
                    edge_ends(
                        format!("F{} contact reaches an end of edge {edge}", finger + 1),
                        edge,
                        c,
                    );
                }
                _ => {}
            }
        }
        for eq in &self.eqs {
            match *eq {
                Eq::DiscVertex { finger, vertex } => {
                    let c = self.tip(g, z, finger);
                    let u = sub(c, poly[vertex]);
                    let (prev, next) = (poly[(vertex + n - 1) % n], poly[(vertex + 1) % n]);
                    // The disc stays on the vertex while the direction from the vertex
                    // to its centre lies between the two edges' outward normals: the
                    // angle left to the nearer normal, as an arc length along the disc.
                    let e1 = sub(poly[vertex], prev);
                    let e2 = sub(next, poly[vertex]);
                    let ang_to_n1 = angle_between(u, [e1[1], -e1[0]]);
                    let ang_to_n2 = angle_between(u, [e2[1], -e2[0]]);
                    let span = angle_between([e1[1], -e1[0]], [e2[1], -e2[0]]);
                    let left = ang_to_n1.min(ang_to_n2);
                    let inside = (ang_to_n1 + ang_to_n2 - span).abs() <= 1e-9;
                    out.push(Slack {
                        what: format!("F{} disc leaves vertex {vertex}", finger + 1),
                        value: if inside { r * left } else { -r * left },
                    });
                }
                Eq::Shaft { finger, vertex, .. } => {
                    let up = if finger < 2 { 1.0 } else { -1.0 };
                    let h = if finger < 2 { z[2] } else { z[3] };
                    out.push(Slack {
                        what: format!(
                            "F{} shaft contact reaches the tip (vertex {vertex})",
                            finger + 1
                        ),
                        value: up * (poly[vertex][1] - h),
                    });
                }
                _ => {}
            }
        }
        let f = g.fingers();
        for &k in &self.free {
            let (gap, plate) = if k < 2 {
                (z[2] - reference::top(&poly, f[k], r), "upper")
            } else {
                (reference::bot(&poly, f[k], r) - z[3], "lower")
            };
            out.push(Slack {
                what: format!("F{} joins the {plate} plate's contacts", k + 1),
                value: if gap.is_nan() { f64::INFINITY } else { gap },
            });
        }
        let fc = closure::form_closure(self.part, g, z[0], z[1], self.tol, self.min_margin);
        out.push(Slack {
            what: "the form-closure margin falls into the marginal band".into(),
            value: fc.margin - MARGINAL_BAND * self.min_margin,
        });
        out.push(Slack {
            what: "the bottom rises to the funnel level".into(),
            value: self.funnel_level - (z[2] - z[3]),
        });
        // The plates rest on the part at z: no other place of it is beyond a tip.
        let h = reference::finger_heights(self.part, g, z[0], z[1]);
        let rho = self.part.radius();
        let rests = (h[0].max(h[1]) - z[2]).abs() <= 1e-9 * rho
            && (h[2].min(h[3]) - z[3]).abs() <= 1e-9 * rho;
        let same = if !rests {
            Err(
                "a plate rests on another place of the part (the continuation passes through it)"
                    .into(),
            )
        } else {
            match expect {
                Expect::Same(keys) => {
                    let found = keys_of(&fc.contacts);
                    if found != *keys {
                        Err(describe(keys, &found))
                    } else {
                        Ok(())
                    }
                }
                Expect::Among(places) => {
                    let found = features_of(&poly, &fc.contacts, self.tol);
                    match found.iter().find(|f| !places.contains(f)) {
                        Some(f) => Err(format!("a contact appears (f{} {:?} {})", f.0, f.1, f.2)),
                        None => Ok(()),
                    }
                }
            }
        };
        (out, same)
    }
}

/// How the contacts found differ from the minimum's.
fn describe(want: &[Key], found: &[Key]) -> String {
    let name = |k: &Key| format!("F{} {:?} at feature {}", k.0, k.1, k.2).to_lowercase();
    let new: Vec<String> = found
        .iter()
        .filter(|k| !want.contains(k))
        .map(name)
        .collect();
    let gone: Vec<String> = want
        .iter()
        .filter(|k| !found.contains(k))
        .map(name)
        .collect();
    match (new.is_empty(), gone.is_empty()) {
        (false, true) => format!("a contact appears ({})", new.join(", ")),
        (true, false) => format!("a contact is lost ({})", gone.join(", ")),
        _ => format!(
            "the contacts change ({} becomes {})",
            gone.join(", "),
            new.join(", ")
        ),
    }
}

fn angle_between(a: [f64; 2], b: [f64; 2]) -> f64 {
    cross(a, b).atan2(a[0] * b[0] + a[1] * b[1]).abs()
}

/// What identifies a contact: finger, kind, feature and number of points.
pub(super) type Key = (usize, ContactKind, usize, usize);

pub(super) fn keys_of(cs: &[Contact]) -> Vec<Key> {
    cs.iter()
        .map(|c| (c.finger, c.kind, c.feature, c.points.len()))
        .collect()
}

/// The least-squares step: solves (J^T J) dz = J^T r (4 x 4, by Gaussian elimination with
/// partial pivoting); None when J has rank below 4.
fn least_squares(jac: &[[f64; 4]], r: &[f64]) -> Option<[f64; 4]> {
    let mut a = [[0.0; 5]; 4];
    for (row, &ri) in jac.iter().zip(r) {
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] += row[i] * row[j];
            }
            a[i][4] += row[i] * ri;
        }
    }
    let scale = (0..4).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    for col in 0..4 {
        let p = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-13 * scale.max(f64::MIN_POSITIVE) {
            return None;
        }
        a.swap(col, p);
        for i in 0..4 {
            if i != col {
                let m = a[i][col] / a[col][col];
                let pivot = a[col];
                for (x, &y) in a[i].iter_mut().zip(&pivot).skip(col) {
                    *x -= m * y;
                }
            }
        }
    }
    Some([
        a[0][4] / a[0][0],
        a[1][4] / a[1][1],
        a[2][4] / a[2][2],
        a[3][4] / a[3][3],
    ])
}
