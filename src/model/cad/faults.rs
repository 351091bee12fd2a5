//! The fault of an imported outline's polygon said in the drawing's terms: the entities
//! whose edges cross, touch or overlap, and where, instead of the polygon's edge numbers.

use super::outline::{short, Outline};
use crate::error::PartFault;

/// One sentence: what is wrong with the outer loop of `outline`, naming its entities.
pub fn describe(outline: &Outline, fault: &PartFault) -> String {
    let what = format!(
        "the outer loop ({}, flattened within {} {})",
        outline.entity,
        short(outline.chord_tol),
        outline.units
    );
    let pair = |a: usize, b: usize, verb: &str, x: f64, y: f64| {
        let (ea, eb) = (
            outline.edge_entity(a).unwrap_or("an entity"),
            outline.edge_entity(b).unwrap_or("an entity"),
        );
        let at = format!("({}, {})", short(x), short(y));
        if ea == eb {
            format!("{what} is not a simple polygon: {ea} {verb} itself at {at}")
        } else {
            format!("{what} is not a simple polygon: {ea} and {eb} {verb} at {at}")
        }
    };
    match *fault {
        PartFault::EdgesCross { a, b, x, y } => pair(a, b, "cross", x, y),
        PartFault::EdgesTouch { a, b, x, y } => pair(a, b, "touch", x, y),
        PartFault::EdgesOverlap { a, b, x, y } => pair(a, b, "overlap along a segment from", x, y)
            .replacen(
                "overlap along a segment from itself at",
                "overlaps itself along a segment from",
                1,
            ),
        _ => format!("{what} is not a valid polygon: {fault}"),
    }
}
