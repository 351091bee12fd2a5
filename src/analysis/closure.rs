//! Analytic form closure at a pose, independent of the grid (docs/model.md section 4): the
//! fingers that touch, each contact's point and the object's outward normal(s), the
//! pushing wrenches (-n, (p - c) x (-n) / rho), and an exact test that they positively
//! span R^3.

use serde::{Deserialize, Serialize};

use crate::eval::reference;
use crate::geometry::{cross, dist};
// Re-exported for `tolerance`, which names it `closure::closest_on_segment`.
pub(crate) use crate::geometry::closest_on_segment;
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
    /// touched point, all acting together: a disc in a notch touches both its sides).
    Disc,
    /// A disc finger on a convex stretch of the outline that two or more places touch
    /// equally, to the pose's precision (a disc on a vertex of a finely tessellated
    /// arc): a strictly convex disc touches a convex outline at one point, so these are
    /// alternatives, one normal each, and closure must hold for every choice.
    DiscPatch,
    /// The part leaning on a finger's shaft from the side: a vertex exactly on the
    /// finger's line (or a disc's strip edge) beyond the tip with both edges on one side,
    /// or an edge along the line past the tip. Horizontal normals, all acting together.
    Shaft,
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
    /// Choices of normals tested (the product of the alternatives: 2 per convex-vertex
    /// contact, one per place of a disc patch).
    pub choices: usize,
    /// The least spanning margin over the choices ([`spanning_margin`]): how firmly the
    /// worst-resisted motion is resisted, per unit of motion in (x, y, rho theta).
    #[serde(default)]
    pub margin: f64,
    /// Fingers (1..=4) whose line passes within the contact tolerance of the part's
    /// leftmost or rightmost point: G jumps there (the finger slipping off the tip).
    pub grazing: Vec<usize>,
}

fn outward(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    // The polygon is counter-clockwise: the outward normal of edge a -> b is (dy, -dx).
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    [dy / l, -dx / l]
}

/// Whether segment (a, b) lies surely farther than `tol` from c (`tol` is r + the
/// contact tolerance for a disc's centre): c is outside its bounding box grown by twice
/// `tol` and the rounding of a point of it (the closest point and its distance, as
/// [`closest_on_segment`] and [`dist`] compute them, are then beyond `tol`).
/// A pre-test that leaves every answer as the full computation gives it: a part of
/// 100,000 edges has 100,000 distances per finger, almost all far.
#[inline]
fn far(a: [f64; 2], b: [f64; 2], c: [f64; 2], tol: f64) -> bool {
    let m = 2.0 * tol
        + 1e-12 * (c[0].abs() + c[1].abs() + a[0].abs() + a[1].abs() + b[0].abs() + b[1].abs());
    c[0] < a[0].min(b[0]) - m
        || c[0] > a[0].max(b[0]) + m
        || c[1] < a[1].min(b[1]) - m
        || c[1] > a[1].max(b[1]) + m
}

/// The edges into and out of vertex v (as vectors): their cross product is positive at a
/// convex vertex of the counter-clockwise outline, negative at a reflex one.
fn edges_at(poly: &[[f64; 2]], v: usize) -> ([f64; 2], [f64; 2]) {
    let n = poly.len();
    let (prev, p, next) = (poly[(v + n - 1) % n], poly[v], poly[(v + 1) % n]);
    (
        [p[0] - prev[0], p[1] - prev[1]],
        [next[0] - p[0], next[1] - p[1]],
    )
}

/// Of the places a disc's tip touches within the contact tolerance, how much closer than
/// the nearest another must be to count as touching too, as a fraction of that tolerance
/// (1e-9 rho: about a thousand times the refined minimum's precision).
const DISC_TIE: f64 = 1e-2;

/// The contacts of the disc centred at `c` (radius r, finger `finger`), from the edges
/// whose closest point to the centre lies within `tol` of the circle. A disc is strictly
/// convex, so it touches a convex stretch of the outline at one point: of such edges that
/// follow each other across convex or straight vertices (on a finely tessellated arc the
/// edges next to the true contact lie within the tolerance too: a disc of radius r is
/// within tol of a convex outline for about sqrt(2 r tol) either side) only the nearest
/// touches, and places as near as it (to [`DISC_TIE`]) are alternatives
/// ([`ContactKind::DiscPatch`]). Stretches separated by a reflex vertex (a notch's two
/// sides) or by edges that do not touch act together where they are as near as the
/// nearest place of all (to [`DISC_TIE`]; the others are near misses, as inside a
/// concave fillet wider than the disc): one `disc` contact with a point each where no
/// stretch is in doubt, else one contact per stretch.
///
/// (Counting every edge within the tolerance as a contact gave a 100,000-gon of radius
/// 40 between four discs of r = 1 a fan of three normals per finger, a spanning margin of
/// 1.7e-3, and form closure on a bottom whose least slope is 7.7e-6.)
fn disc_contacts(poly: &[[f64; 2]], c: [f64; 2], r: f64, tol: f64, finger: usize) -> Vec<Contact> {
    let n = poly.len();
    // Each touching edge's closest point and its gap to the circle.
    let touching: Vec<(usize, [f64; 2], f64)> = (0..n)
        .filter_map(|e| {
            let (a, b) = (poly[e], poly[(e + 1) % n]);
            // Farther than r + tol: no gap within the tolerance (the same answer).
            if far(a, b, c, r + tol) {
                return None;
            }
            let q = closest_on_segment(c, a, b);
            let gap = dist(q, c) - r;
            (gap.abs() <= tol).then_some((e, q, gap))
        })
        .collect();
    if touching.is_empty() {
        return Vec::new();
    }
    // Stretches: runs of touching edges that follow each other across convex (or
    // straight: a side cut into several edges) vertices (cyclically: the run through
    // vertex 0 joins the last edge's).
    let not_reflex_at = |v: usize| {
        let (d1, d2) = edges_at(poly, v);
        cross(d1, d2) >= -1e-12 * d1[0].hypot(d1[1]) * d2[0].hypot(d2[1])
    };
    let joined = |a: usize, b: usize| (a + 1) % n == b && not_reflex_at(b);
    let mut stretches: Vec<Vec<(usize, [f64; 2], f64)>> = Vec::new();
    for &t in &touching {
        match stretches.last_mut() {
            Some(s) if joined(s[s.len() - 1].0, t.0) => s.push(t),
            _ => stretches.push(vec![t]),
        }
    }
    if stretches.len() > 1 {
        let (first, last) = (&stretches[0], &stretches[stretches.len() - 1]);
        if joined(last[last.len() - 1].0, first[0].0) {
            let tail = stretches.pop().unwrap();
            stretches[0].splice(0..0, tail);
        }
    }
    let normal = |q: [f64; 2]| {
        let d = dist(c, q);
        [(c[0] - q[0]) / d, (c[1] - q[1]) / d]
    };
    // The nearest place, and those as near, in each stretch (one point once: a disc on a
    // vertex is the closest point of both its edges). As near as the nearest of all: a
    // disc in a notch touches both sides at once, but inside a finely tessellated concave
    // fillet wider than the disc it touches one place and the edges beside it lie within
    // the tolerance, across reflex vertices.
    let least = touching.iter().map(|t| t.2).fold(f64::INFINITY, f64::min);
    let mut picks: Vec<(usize, Vec<[f64; 2]>)> = Vec::new();
    for s in &stretches {
        let mut points: Vec<[f64; 2]> = Vec::new();
        for t in s {
            if t.2 <= least + DISC_TIE * tol && !points.iter().any(|p| dist(*p, t.1) <= tol) {
                points.push(t.1);
            }
        }
        if !points.is_empty() {
            picks.push((s[0].0, points));
        }
    }
    if picks.iter().all(|(_, p)| p.len() == 1) {
        let points: Vec<[f64; 2]> = picks.iter().map(|(_, p)| p[0]).collect();
        return vec![Contact {
            finger,
            kind: ContactKind::Disc,
            normals: points.iter().map(|&q| normal(q)).collect(),
            points,
            feature: picks[0].0,
        }];
    }
    picks
        .into_iter()
        .map(|(feature, points)| Contact {
            finger,
            kind: if points.len() == 1 {
                ContactKind::Disc
            } else {
                ContactKind::DiscPatch
            },
            normals: points.iter().map(|&q| normal(q)).collect(),
            points,
            feature,
        })
        .collect()
}

/// The contacts at pose (x, theta): every place where the part touches a peg
/// (docs/model.md section 4), found geometrically within `tol` (absolute):
///
/// - the tip of each finger, at (f, plate height) for a point finger (a disc centred
///   there): on an edge (one normal), on a convex vertex (the alternatives below), in a
///   reflex corner (both edge normals); a disc at its nearest places ([`disc_contacts`]);
/// - the shaft of each finger, the ray (or strip) from the tip back to its plate: a convex
///   vertex of the part exactly on the finger's line (or strip edge) above an upper tip /
///   below a lower one, with both its edges on one side, pushes horizontally (`shaft`); an
///   edge lying along the line touches at its end points (such vertices) and, where it runs
///   past the tip, at the tip's point (`shaft`, horizontal).
///
/// A tip on a convex vertex is a vertex-against-corner contact: the part may slip past
/// either side, so each boundary ray of the cone spanned by the vertex's two edges and the
/// peg's inward direction gives one alternative normal (the two edge normals when the
/// vertex points at the peg; an edge normal and the horizontal shaft normal when the finger
/// sits on its slip-off line), and closure must hold for every choice.
pub fn contacts(part: &Part, gripper: &Gripper, x: f64, theta: f64, tol: f64) -> Vec<Contact> {
    let poly = reference::place(part, x, theta);
    let h = reference::finger_heights(part, gripper, x, theta);
    let upper = h[0].max(h[1]);
    let lower = h[2].min(h[3]);
    let r = gripper.finger_radius();
    let mut out = Vec::new();
    if !(upper.is_finite() && lower.is_finite()) {
        return out;
    }
    for k in 0..4 {
        let is_upper = k < 2;
        let f = gripper.fingers()[k];
        let plate = if is_upper { upper } else { lower };
        let c = [f, plate];
        // Direction from the tip back along the shaft: +y for the upper plate.
        let up = if is_upper { 1.0 } else { -1.0 };
        if r > 0.0 {
            out.extend(disc_contacts(&poly, c, r, tol, k + 1));
        } else {
            out.extend(point_tip(&poly, c, up, tol, k + 1));
        }
        out.extend(shaft_contact(&poly, c, r, up, tol, k + 1));
    }
    out
}

/// The contact of a point finger's tip at `c` (its direction back along the shaft `up`:
/// +1 for the upper plate): on a vertex within `tol` (convex: the alternatives of
/// [`vertex_alternatives`]; reflex: both edge normals), else on the nearest edge within
/// `tol` (a shaft contact where the edge runs along the finger's line).
fn point_tip(poly: &[[f64; 2]], c: [f64; 2], up: f64, tol: f64, finger: usize) -> Option<Contact> {
    let n = poly.len();
    if let Some(v) = (0..n).find(|&v| !far(poly[v], poly[v], c, tol) && dist(poly[v], c) <= tol) {
        let prev = poly[(v + n - 1) % n];
        let next = poly[(v + 1) % n];
        let (d1, d2) = edges_at(poly, v);
        let convex = cross(d1, d2) > 0.0;
        let (kind, normals) = if convex {
            vertex_alternatives(prev, poly[v], next, [0.0, -up])
        } else {
            (
                ContactKind::ReflexVertex,
                vec![outward(prev, poly[v]), outward(poly[v], next)],
            )
        };
        return Some(Contact {
            finger,
            kind,
            points: vec![poly[v]],
            normals,
            feature: v,
        });
    }
    let mut best = (f64::INFINITY, 0);
    for e in 0..n {
        let (a, b) = (poly[e], poly[(e + 1) % n]);
        // An edge farther than the tolerance cannot hold the contact (nor come
        // nearest when one is within it): skipped without its distance.
        if far(a, b, c, tol) {
            continue;
        }
        let d = dist(closest_on_segment(c, a, b), c);
        if d < best.0 {
            best = (d, e);
        }
    }
    if best.0 <= tol {
        let e = best.1;
        let nrm = outward(poly[e], poly[(e + 1) % n]);
        // An edge along the finger's line passing the tip: the part leans on the
        // peg from the side there.
        let kind = if nrm[1].abs() <= 1e-9 {
            ContactKind::Shaft
        } else {
            ContactKind::Edge
        };
        return Some(Contact {
            finger,
            kind,
            points: vec![c],
            normals: vec![if kind == ContactKind::Shaft {
                [nrm[0].signum(), 0.0]
            } else {
                nrm
            }],
            feature: e,
        });
    }
    None
}

/// The shaft of a finger at `c` (tip point; a disc's strip of radius r about it): the
/// convex vertices on the line (the strip's edges for a disc) beyond the tip with the part
/// on one side, pushing horizontally; None where there are none.
fn shaft_contact(
    poly: &[[f64; 2]],
    c: [f64; 2],
    r: f64,
    up: f64,
    tol: f64,
    finger: usize,
) -> Option<Contact> {
    let n = poly.len();
    let (f, plate) = (c[0], c[1]);
    // The shaft: vertices on the line (the strip's edges for a disc) beyond the tip.
    let mut shaft_points: Vec<[f64; 2]> = Vec::new();
    let mut shaft_normals: Vec<[f64; 2]> = Vec::new();
    let mut shaft_feature = 0;
    let sides: &[f64] = if r > 0.0 { &[-1.0, 1.0] } else { &[0.0] };
    for &side in sides {
        let s = f + side * r;
        for v in 0..n {
            let p = poly[v];
            if (p[0] - s).abs() > tol || up * (p[1] - plate) <= tol {
                continue;
            }
            let prev = poly[(v + n - 1) % n];
            let next = poly[(v + 1) % n];
            let (d1, d2) = edges_at(poly, v);
            let convex = cross(d1, d2) > 0.0;
            if !convex {
                continue;
            }
            // Which side of the line the part lies on: both neighbours there (one may
            // lie on the line: an edge along it).
            let (a, b) = (prev[0] - s, next[0] - s);
            let dir = if a >= -tol && b >= -tol && (a > tol || b > tol) {
                1.0
            } else if a <= tol && b <= tol && (a < -tol || b < -tol) {
                -1.0
            } else {
                continue;
            };
            // A disc's strip: the part must lie outside it.
            if r > 0.0 && dir != side {
                continue;
            }
            if shaft_points.is_empty() {
                shaft_feature = v;
            }
            shaft_points.push(p);
            // The part's outward normal there points at the shaft.
            shaft_normals.push([-dir, 0.0]);
        }
    }
    (!shaft_points.is_empty()).then_some(Contact {
        finger,
        kind: ContactKind::Shaft,
        points: shaft_points,
        normals: shaft_normals,
        feature: shaft_feature,
    })
}

/// The alternative outward normals of a convex vertex `v` (neighbours `prev`, `next`,
/// counter-clockwise) against a peg's tip whose shaft leaves the tip in direction `-w`
/// (`w` points from the shaft into the tip: (0, -1) for the upper plate). The peg's ray
/// enters the moved part exactly when the motion's opposite lies inside the cone spanned
/// by the two edge directions and `w`; each boundary ray of that cone gives one
/// alternative (the part may slip past either). A cone wider than a half-turn leaves no
/// way to slip: both normals act together (like a reflex corner).
fn vertex_alternatives(
    prev: [f64; 2],
    v: [f64; 2],
    next: [f64; 2],
    w: [f64; 2],
) -> (ContactKind, Vec<[f64; 2]>) {
    let unit = |d: [f64; 2]| {
        let l = d[0].hypot(d[1]);
        [d[0] / l, d[1] / l]
    };
    // Interior wedge: from the next edge's direction counter-clockwise to the previous one.
    let a = unit([next[0] - v[0], next[1] - v[1]]);
    let b = unit([prev[0] - v[0], prev[1] - v[1]]);
    let tau = std::f64::consts::TAU;
    let ang = |d: [f64; 2]| d[1].atan2(d[0]);
    let ccw = |from: [f64; 2], to: [f64; 2]| (ang(to) - ang(from)).rem_euclid(tau);
    let alpha = ccw(a, b);
    let (mut lo, mut hi, mut width) = (a, b, alpha);
    let t = ccw(a, w);
    if t > alpha + 1e-12 {
        // w lies outside the wedge: widen the cone by the shorter way round.
        let past_b = t - alpha;
        let before_a = tau - t;
        if past_b <= before_a {
            hi = w;
            width = alpha + past_b;
        } else {
            lo = w;
            width = alpha + before_a;
        }
    }
    // Outward normals of the cone's boundary rays: the lower ray turned clockwise, the
    // upper one counter-clockwise.
    let n_lo = [lo[1], -lo[0]];
    let n_hi = [-hi[1], hi[0]];
    let kind = if width > std::f64::consts::PI + 1e-9 {
        ContactKind::ReflexVertex
    } else {
        ContactKind::ConvexVertex
    };
    (kind, vec![n_lo, n_hi])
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

/// How far the wrenches are from failing to span R^3 positively: the signed distance from
/// the origin to the boundary of their convex hull (positive inside). By duality it is
/// the least, over unit twists z in (x, y, rho theta), of the largest w . z: the rate at
/// which the most resisting contact is pushed into, per unit of motion, along the motion
/// the grasp resists worst. Positive exactly when the wrenches positively span; 0 or less
/// otherwise (fewer than 4 wrenches, or all on one side of a plane through the origin).
pub fn spanning_margin(ws: &[[f64; 3]]) -> f64 {
    let n = ws.len();
    if n < 4 {
        return 0.0;
    }
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let c3 = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let scale = ws.iter().map(|w| dot(*w, *w).sqrt()).fold(0.0, f64::max);
    let eps = 1e-12 * scale.max(1.0);
    let mut margin = f64::INFINITY;
    let mut facets = 0;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let nrm = c3(sub(ws[j], ws[i]), sub(ws[k], ws[i]));
                let l = dot(nrm, nrm).sqrt();
                if l <= eps * scale.max(1.0) {
                    continue;
                }
                let nrm = [nrm[0] / l, nrm[1] / l, nrm[2] / l];
                let c = dot(nrm, ws[i]);
                let (mut above, mut below) = (false, false);
                for w in ws {
                    let d = dot(nrm, *w) - c;
                    above |= d > eps;
                    below |= d < -eps;
                }
                // A facet plane: every wrench on one side. The origin's distance to it,
                // positive when the origin is on the hull's side.
                let dist = match (above, below) {
                    (false, _) => c,
                    (true, false) => -c,
                    (true, true) => continue,
                };
                facets += 1;
                margin = margin.min(dist);
            }
        }
    }
    if facets == 0 {
        // Every wrench in one plane: the hull has no interior.
        return 0.0;
    }
    margin
}

/// The least spanning margin that counts as form closure, by default: a quarter of the
/// least slope of a V-bottom (`BottomOptions::v_slope`). G's least slope at a minimum is
/// one to a few times the margin (the plates approach vertically, the contact normals are
/// tilted), so a grasp is closed and a V together, and a pose at the edge of both (a
/// margin of 1e-6: three wrenches nearly in a plane) is neither.
pub const DEFAULT_MIN_MARGIN: f64 = 2.5e-5;

/// The one contact tolerance, as a fraction of the part's radius rho: a finger touches the
/// part where the gap is at most this (the analysis, adjust, the pictures and the contact
/// solver all use it).
pub const CONTACT_TOL: f64 = 1e-7;

/// What [`span_contacts`] finds.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spanned {
    closed: bool,
    margin: f64,
    /// Wrenches of the first choice.
    wrenches: usize,
    choices: usize,
}

/// Whether the pushing wrenches of contacts `cs` (the part's origin at `c`, radius `rho`)
/// positively span R^3 with a margin above `min_margin`, for every choice of one
/// alternative per contact that has them ([`FormClosure`]'s `closed`, `margin`,
/// `wrenches` and `choices`).
fn span_contacts(cs: &[Contact], c: [f64; 2], rho: f64, min_margin: f64) -> Spanned {
    let wrench = |p: [f64; 2], nrm: [f64; 2]| {
        let f = [-nrm[0], -nrm[1]];
        [f[0], f[1], cross([p[0] - c[0], p[1] - c[1]], f) / rho]
    };
    // Every choice of one alternative per contact that has them: a normal of a
    // convex-vertex contact, a place of a disc patch.
    let alternatives = |ct: &Contact| match ct.kind {
        ContactKind::ConvexVertex => ct.normals.len(),
        ContactKind::DiscPatch => ct.points.len(),
        _ => 1,
    };
    let choices: usize = cs.iter().map(alternatives).product();
    let mut closed = true;
    let mut margin = f64::INFINITY;
    let mut first_count = 0;
    for choice in 0..choices {
        let mut ws = Vec::new();
        // The choice as mixed-radix digits, one per contact.
        let mut rest = choice;
        for ct in cs {
            let m = alternatives(ct);
            let pick = rest % m;
            rest /= m;
            match ct.kind {
                ContactKind::ConvexVertex => {
                    ws.push(wrench(ct.points[0], ct.normals[pick]));
                }
                ContactKind::DiscPatch => {
                    ws.push(wrench(ct.points[pick], ct.normals[pick]));
                }
                ContactKind::ReflexVertex => {
                    for nrm in &ct.normals {
                        ws.push(wrench(ct.points[0], *nrm));
                    }
                }
                ContactKind::Edge | ContactKind::Disc | ContactKind::Shaft => {
                    for (p, nrm) in ct.points.iter().zip(&ct.normals) {
                        ws.push(wrench(*p, *nrm));
                    }
                }
            }
        }
        if choice == 0 {
            first_count = ws.len();
        }
        margin = margin.min(spanning_margin(&ws));
        if !positively_spans(&ws, 1e-9) {
            closed = false;
        }
    }
    closed &= margin > min_margin;
    if cs.is_empty() {
        margin = 0.0;
    }
    Spanned {
        closed,
        margin,
        wrenches: first_count,
        choices,
    }
}

/// The analytic form-closure check at pose (x, theta). `tol` is the contact tolerance
/// (absolute, in the part's units); `min_margin` the least [`spanning_margin`] that counts
/// as closed (see [`DEFAULT_MIN_MARGIN`]).
pub fn form_closure(
    part: &Part,
    gripper: &Gripper,
    x: f64,
    theta: f64,
    tol: f64,
    min_margin: f64,
) -> FormClosure {
    let cs = contacts(part, gripper, x, theta, tol);
    let rho = part.radius().max(f64::MIN_POSITIVE);
    let Spanned {
        closed,
        margin,
        wrenches,
        choices,
    } = span_contacts(&cs, [x, 0.0], rho, min_margin);
    let poly = reference::place(part, x, theta);
    let lo = poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - gripper.finger_radius();
    let hi = poly.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + gripper.finger_radius();
    let grazing = (0..4)
        .filter(|&k| {
            let f = gripper.fingers()[k];
            (f - lo).abs() <= tol || (f - hi).abs() <= tol
        })
        .map(|k| k + 1)
        .collect();
    FormClosure {
        closed,
        contacts: cs,
        wrenches,
        choices,
        margin,
        grazing,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A contact at `p` pushing along `-n` (n the part's outward normal there).
    fn disc(finger: usize, kind: ContactKind, pts: &[([f64; 2], [f64; 2])]) -> Contact {
        Contact {
            finger,
            kind,
            points: pts.iter().map(|q| q.0).collect(),
            normals: pts.iter().map(|q| q.1).collect(),
            feature: 0,
        }
    }

    /// The square [-1, 1]^2 held on each side: the right side at its middle, the bottom
    /// and the left side at their middles and off them (at 0.9), the top at `top`. The
    /// off-middle places push with torques -0.9 (left) and +0.9 (bottom).
    fn square_with_top(top: Contact) -> Spanned {
        let cs = [
            top,
            disc(2, ContactKind::Disc, &[([1.0, 0.0], [1.0, 0.0])]),
            disc(
                3,
                ContactKind::Disc,
                &[([0.0, -1.0], [0.0, -1.0]), ([0.9, -1.0], [0.0, -1.0])],
            ),
            disc(
                4,
                ContactKind::Disc,
                &[([-1.0, 0.0], [-1.0, 0.0]), ([-1.0, 0.9], [-1.0, 0.0])],
            ),
        ];
        span_contacts(&cs, [0.0, 0.0], 1.0, DEFAULT_MIN_MARGIN)
    }

    /// With the top pushed at its middle and at 0.9 off it, both acting (`disc`), the
    /// grasp closes. As alternatives (`disc_patch`) it must close for each: with the
    /// middle alone it does, but with the off-middle place alone the top's push down
    /// comes with a torque of -0.9 that only the bottom's +0.9 (which pushes up) undoes,
    /// so no combination pushes the square straight down: not closed, two choices.
    /// `far` says "farther than tol" only where the distance, as `contacts` computes it,
    /// is beyond tol: random segments (points, short, long, axis-parallel) at scales from
    /// 1e-3 to 1e6, points around them at distances near tol; and it does skip most
    /// points well away (it is not vacuous).
    #[test]
    fn far_only_where_the_distance_is_beyond_the_tolerance() {
        let mut rng = crate::rng::Rng::new(0x5eed_f00d);
        let mut rnd = || rng.unit();
        let (mut skipped, mut away) = (0, 0);
        for k in 0..20_000 {
            let scale = 10f64.powf(-3.0 + 9.0 * rnd());
            let off = if k % 3 == 0 { 1e3 * scale } else { 0.0 };
            let a = [off + scale * rnd(), scale * rnd()];
            let b = match k % 4 {
                0 => a,
                1 => [a[0], a[1] + scale * rnd()],
                _ => [a[0] + scale * (rnd() - 0.5), a[1] + scale * (rnd() - 0.5)],
            };
            let tol = scale * 10f64.powf(-9.0 + 6.0 * rnd());
            let t = rnd();
            let base = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            let ang = rnd() * std::f64::consts::TAU;
            let d = tol * [0.5, 0.999, 1.001, 1.5, 3.0, 100.0][k % 6];
            let c = [base[0] + d * ang.cos(), base[1] + d * ang.sin()];
            let dd = dist(closest_on_segment(c, a, b), c);
            if far(a, b, c, tol) {
                skipped += 1;
                assert!(dd > tol, "far at {dd} <= {tol}: {a:?} {b:?} {c:?}");
            }
            away += (dd > 4.0 * tol) as usize;
        }
        assert!(
            skipped * 3 >= away,
            "skipped {skipped} of {away} far points"
        );
    }

    #[test]
    fn disc_patch_places_are_alternatives() {
        let (middle, off) = (([0.0, 1.0], [0.0, 1.0]), ([0.9, 1.0], [0.0, 1.0]));
        let both = square_with_top(disc(1, ContactKind::Disc, &[middle, off]));
        assert!(both.closed, "{both:?}");
        assert_eq!((both.choices, both.wrenches), (1, 7));
        assert!(square_with_top(disc(1, ContactKind::Disc, &[middle])).closed);
        assert!(!square_with_top(disc(1, ContactKind::Disc, &[off])).closed);
        let patch = square_with_top(disc(1, ContactKind::DiscPatch, &[middle, off]));
        assert_eq!((patch.choices, patch.wrenches), (2, 6));
        assert!(!patch.closed, "{patch:?}");
    }
}
