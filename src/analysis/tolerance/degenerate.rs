//! Degenerate contact sets (docs/model.md section 4, "Finger tolerance"): a minimum whose
//! contact equations number more than the pose's 4 unknowns, such as an edge of the part
//! along the lines of an upper and a lower finger, each finger's shaft touching it. Its
//! equations agree only while the fingers do (the two lines coincide); a displacement
//! that parts them breaks them at once, and the grasp that survives keeps some of the
//! minimum's contacts: the edge tilts onto one shaft's vertex and the other's tip. So a
//! degenerate minimum is continued by each way of choosing 4 of its equation rows, and a
//! displacement holds where one of them has a solution that rests on the part with every
//! contact among the minimum's features, in form closure, below the funnel level.

use super::equations::{edge_at, vertex_at, Eq, System};
use crate::analysis::closure::{Contact, ContactKind};

/// A place of the part a finger touches and how: (finger 1..=4, [`Touch`], vertex or edge
/// index).
pub(super) type Feature = (usize, Touch, usize);

/// How a finger touches a place: a point tip on an edge (also a tip inside an edge along
/// the finger's line), a tip on a vertex, a shaft against a vertex, a disc on an edge or
/// on a vertex. A shaft vertex coming down to the tip is a change of touch at one place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Touch {
    TipOnEdge,
    TipOnVertex,
    ShaftOnVertex,
    DiscOnEdge,
    DiscOnVertex,
}

/// The most equations a degenerate minimum may have: the subsets tried grow as their
/// binomial, and a real minimum has at most two contacts per finger.
const MOST_EQUATIONS: usize = 12;

/// The places of the part that `contacts` touch (placed as `poly`), and how, sorted,
/// each once.
pub(super) fn features_of(poly: &[[f64; 2]], contacts: &[Contact], tol: f64) -> Vec<Feature> {
    // A touched point's vertex, else the edge it lies on (`edge` where that one does).
    let place = |q: [f64; 2], edge: usize| match vertex_at(poly, q, tol) {
        Some(v) => Ok(v),
        None => Err(edge_at(poly, q, tol, Some(edge)).unwrap_or(edge)),
    };
    let mut out: Vec<Feature> = Vec::new();
    for c in contacts {
        let (on_vertex, on_edge) = match c.kind {
            ContactKind::Edge => {
                out.push((c.finger, Touch::TipOnEdge, c.feature));
                continue;
            }
            ContactKind::ConvexVertex | ContactKind::ReflexVertex => {
                out.push((c.finger, Touch::TipOnVertex, c.feature));
                continue;
            }
            ContactKind::Shaft => (Touch::ShaftOnVertex, Touch::TipOnEdge),
            ContactKind::Disc | ContactKind::DiscPatch => (Touch::DiscOnVertex, Touch::DiscOnEdge),
        };
        out.extend(c.points.iter().map(|&q| match place(q, c.feature) {
            Ok(v) => (c.finger, on_vertex, v),
            Err(e) => (c.finger, on_edge, e),
        }));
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
