//! Every file name formcage writes, in one place: the library, the binary, the batch
//! summaries and the tests refer to these constants, never to string literals.

/// surface.npy: G as float32, shape (ntheta, nx), +inf for escape.
pub const SURFACE_NPY: &str = "surface.npy";
/// surface.json: the axes, the gripper, the part as used, the backend, the timings.
pub const SURFACE_JSON: &str = "surface.json";
/// The 16-bit grayscale heightmap (0 = escape).
pub const SURFACE_GRAY_PNG: &str = "surface_gray16.png";
/// The colour heightmap for people (viridis, escape transparent).
pub const SURFACE_PNG: &str = "surface.png";
/// The analysis: basins, bottoms, form closure, cages.
pub const REPORT_JSON: &str = "report.json";
/// The heightmap with every cage and minimum drawn on it.
pub const CAGES_PNG: &str = "surface_cages.png";
/// The surface with axes, colour bar, cages and minima.
pub const FIGURE_PNG: &str = "figure_surface.png";
/// The 3-D render of the whole surface (PNG and SVG).
pub const FIGURE_3D_PNG: &str = "figure_3d.png";
pub const FIGURE_3D_SVG: &str = "figure_3d.svg";
/// The close-up of the deepest basin's bowl.
pub const FIGURE_BOWL_PNG: &str = "figure_bowl.png";
/// adjust's record of its steps.
pub const ADJUST_JSON: &str = "adjust.json";
/// design's ranking of placements and its objective map.
pub const DESIGN_JSON: &str = "design.json";
pub const OBJECTIVE_PNG: &str = "objective.png";
/// verify's record of every squeeze in the rigid-body engine and its verdict.
pub const VERIFY_JSON: &str = "verify.json";
/// The surface with each squeeze's start joined to its end.
pub const VERIFY_PNG: &str = "verify.png";
/// The animated PNG of one squeeze per basin.
pub const VERIFY_ANIMATION_PNG: &str = "verify_squeezes.png";
/// A batch job's record of completion (written last).
pub const DONE_JSON: &str = "done.json";
/// A batch job's record of failure.
pub const FAILED_JSON: &str = "failed.json";

/// How many of the deepest basins get a pose picture.
pub const POSE_PICTURES: usize = 3;

/// The pose picture of the k-th deepest basin (k from 1).
pub fn pose_png(k: usize) -> String {
    format!("pose_{k}.png")
}

/// True for a pose picture's name (an earlier run's extra poses are removed on commit).
pub fn is_pose_png(name: &str) -> bool {
    name.strip_prefix("pose_")
        .and_then(|n| n.strip_suffix(".png"))
        .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
}

/// True for a surface folder's file (surface.npy, surface.json, the heightmaps).
pub fn is_surface_file(name: &str) -> bool {
    [SURFACE_NPY, SURFACE_JSON, SURFACE_GRAY_PNG, SURFACE_PNG].contains(&name)
}

/// True for a file of verify's (verify.json and its pictures): they describe squeezes
/// against one report, so a new report without them removes them.
pub fn is_verify_file(name: &str) -> bool {
    [VERIFY_JSON, VERIFY_PNG, VERIFY_ANIMATION_PNG].contains(&name)
}

/// True for a file an analysis writes beside its surface (report.json, the cages picture,
/// the figures, the pose pictures, verify's files): all of them describe one surface, so
/// a new surface written into the folder removes them.
pub fn is_analysis_file(name: &str) -> bool {
    [
        REPORT_JSON,
        CAGES_PNG,
        FIGURE_PNG,
        FIGURE_3D_PNG,
        FIGURE_3D_SVG,
        FIGURE_BOWL_PNG,
    ]
    .contains(&name)
        || is_pose_png(name)
        || is_verify_file(name)
}

/// A part's name as one safe path component: letters, digits, '_', '-' and '.' are kept,
/// anything else (a '/', a space, "..") becomes '_', a leading '.' becomes '_' (no hidden
/// or parent folders), and an empty name becomes "part": `../../etc/evil` becomes
/// `_._.._etc_evil`, which has no '/' and does not start with '.'.
pub fn safe_component(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.starts_with('.') {
        s.replace_range(..1, "_");
    }
    if s.is_empty() {
        s.push_str("part");
    }
    // Long names stay within what every file system takes for one component.
    s.truncate(200);
    s
}

/// Safe, distinct path components for a list of names: repeats get "-2", "-3"... in order.
pub fn unique_components<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    names
        .into_iter()
        .map(|n| {
            let base = safe_component(n);
            let mut c = base.clone();
            let mut k = 2;
            while !seen.insert(c.clone()) {
                c = format!("{base}-{k}");
                k += 1;
            }
            c
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_safe_unique_components() {
        for bad in ["../../etc/evil", "/etc/evil", "..", ".hidden", "a b/c", ""] {
            let c = safe_component(bad);
            assert!(
                !c.contains('/') && !c.starts_with('.') && !c.is_empty(),
                "{bad} -> {c}"
            );
        }
        assert_eq!(safe_component("five_edge-2.v1"), "five_edge-2.v1");
        assert_eq!(
            unique_components(["a", "a", "b", "a"]),
            ["a", "a-2", "b", "a-3"]
        );
        assert!(
            is_pose_png("pose_12.png") && !is_pose_png("pose_.png") && !is_pose_png("pose_1.svg")
        );
    }
}
