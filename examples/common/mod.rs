//! What the development examples share: a part named on their command line.

use formcage::model::shapes;
use formcage::{pipeline, Gripper, Origin, Part};

/// The part `name` names and its gripper: `regular-N` / `jagged-N` (model::shapes, radius
/// 40) or a part file (a name ending in .json, .dxf or .svg) with convex39's gripper, else
/// a bundled part with its own.
pub fn part_named(name: &str) -> (Part, Gripper) {
    let shape = |prefix: &str| {
        name.strip_prefix(prefix)
            .and_then(|k| k.parse::<usize>().ok())
    };
    let g39 = || {
        pipeline::bundled_part("convex39", Origin::Centroid)
            .unwrap()
            .1
    };
    if [".json", ".dxf", ".svg"].iter().any(|e| name.ends_with(e)) {
        return (
            Part::load(std::path::Path::new(name), Origin::Centroid).unwrap(),
            g39(),
        );
    }
    match (shape("regular-"), shape("jagged-")) {
        (Some(k), _) => (shapes::regular(k, 40.0), g39()),
        (_, Some(k)) => (shapes::jagged(k, 40.0), g39()),
        _ => pipeline::bundled_part(name, Origin::Centroid).unwrap(),
    }
}
