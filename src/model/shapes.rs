//! Generated test and benchmark parts: a regular n-gon and a jagged (zig-zag) n-gon of the
//! same size. A tessellated CAD outline has thousands of vertices; these two bracket what
//! such a part costs: the regular one meets every vertical line twice, the jagged one (a
//! star whose tips alternate between two radii) meets a line near its sides hundreds of
//! times, which is the worst case for the row profiles.

use super::part::{Origin, Part};

/// The vertices of a regular n-gon of circumradius `radius` about the origin,
/// counter-clockwise, its first vertex turned by half a step off the x axis (so no edge is
/// vertical at theta = 0).
pub fn regular_vertices(n: usize, radius: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
            [radius * a.cos(), radius * a.sin()]
        })
        .collect()
}

/// The vertices of a jagged n-gon (n even): a star whose vertices alternate between
/// `radius` and 0.7 `radius`, counter-clockwise.
pub fn jagged_vertices(n: usize, radius: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
            let r = if k % 2 == 0 { radius } else { 0.7 * radius };
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

/// A regular n-gon part ("regular-N"), n >= 3.
pub fn regular(n: usize, radius: f64) -> Part {
    Part::from_vertices(
        format!("regular-{n}"),
        "mm",
        &regular_vertices(n, radius),
        Origin::File,
    )
    .expect("a regular polygon is simple")
}

/// A jagged n-gon part ("jagged-N"), n even and >= 4.
pub fn jagged(n: usize, radius: f64) -> Part {
    Part::from_vertices(
        format!("jagged-{n}"),
        "mm",
        &jagged_vertices(n, radius),
        Origin::File,
    )
    .expect("a star polygon is simple")
}
