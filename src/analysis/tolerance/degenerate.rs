//! Degenerate contact sets (docs/model.md section 4, "Finger tolerance"): a minimum whose
//! contact equations number more than the pose's 4 unknowns, such as an edge of the part
//! along the lines of an upper and a lower finger, each finger's shaft touching it. Its
//! equations agree only while the fingers do (the two lines coincide); a displacement
//! that parts them breaks them at once, and the grasp that survives keeps some of the
//! minimum's contacts: the edge tilts onto one shaft's vertex and the other's tip. So a
//! degenerate minimum is continued by each way of choosing 4 of its equation rows, and a
//! displacement holds where one of them has a solution that rests on the part with every
//! contact among the minimum's features, in form closure, below the funnel level.

use super::equations::{Eq, System};
use crate::analysis::closure::{self, Contact, ContactKind};

/// A place of the part a finger touches: (finger 1..=4, on a vertex, vertex or edge index).
pub(super) type Feature = (usize, bool, usize);

/// The most equations a degenerate minimum may have: the subsets tried grow as their
/// binomial, and a real minimum has at most two contacts per finger.
const MOST_EQUATIONS: usize = 12;

/// The places of the part that `contacts` touch (placed as `poly`), sorted, each once.
pub(super) fn features_of(poly: &[[f64; 2]], contacts: &[Contact], tol: f64) -> Vec<Feature> {
    let n = poly.len();
    let norm = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let place = |q: [f64; 2], edge: usize| match (0..n).find(|&v| norm(poly[v], q) <= tol) {
        Some(v) => (true, v),
        None => {
            let on = |e: usize| {
                let (a, b) = (poly[e], poly[(e + 1) % n]);
                norm(closure::closest_on_segment(q, a, b), q) <= tol
            };
            (
                false,
                if on(edge) {
                    edge
                } else {
                    (0..n).find(|&e| on(e)).unwrap_or(edge)
                },
            )
        }
    };
    let mut out: Vec<Feature> = Vec::new();
    for c in contacts {
        match c.kind {
            ContactKind::Edge => out.push((c.finger, false, c.feature)),
            ContactKind::ConvexVertex | ContactKind::ReflexVertex => {
                out.push((c.finger, true, c.feature))
            }
            _ => out.extend(c.points.iter().map(|&q| {
                let (v, i) = place(q, c.feature);
                (c.finger, v, i)
            })),
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The systems that continue a degenerate minimum: every choice of its equations with 4
/// rows in all, where a tip along an edge (a shaft contact at the tip) may also act as
/// the tip resting on that edge (once the edge tilts off the finger's line). Each
/// system's free fingers are those without an equation in it.
pub(super) fn subsystems<'a>(sys: &System<'a>) -> Result<Vec<System<'a>>, String> {
    let eqs = &sys.eqs;
    if eqs.len() > MOST_EQUATIONS {
        return Err(format!(
            "{} contact equations, more than the {MOST_EQUATIONS} a degenerate minimum's \
             continuation is searched over",
            eqs.len()
        ));
    }
    let mut out = Vec::new();
    for mask in 1u32..(1 << eqs.len()) {
        let chosen: Vec<Eq> = (0..eqs.len())
            .filter(|&i| mask >> i & 1 == 1)
            .map(|i| eqs[i])
            .collect();
        if chosen.iter().map(|e| e.rows()).sum::<usize>() != 4 {
            continue;
        }
        for variant in variants(&chosen) {
            let touching: Vec<usize> = variant.iter().map(|e| e.finger()).collect();
            out.push(System {
                eqs: variant,
                free: (0..4).filter(|k| !touching.contains(k)).collect(),
                ..sys.clone()
            });
        }
    }
    Ok(out)
}

/// `chosen` with each tip along an edge as it is and as the tip resting on the edge.
fn variants(chosen: &[Eq]) -> Vec<Vec<Eq>> {
    let mut out = vec![Vec::new()];
    for &e in chosen {
        let alts: Vec<Eq> = match e {
            Eq::TipAlongEdge { finger, edge } => vec![e, Eq::TipEdge { finger, edge }],
            _ => vec![e],
        };
        out = out
            .into_iter()
            .flat_map(|v| {
                alts.iter().map(move |&a| {
                    let mut w = v.clone();
                    w.push(a);
                    w
                })
            })
            .collect();
    }
    out
}
