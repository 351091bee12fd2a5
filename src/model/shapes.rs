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

/// The vertices of a star with `points` points (>= 3): tips on a circle of `radius`,
/// notches on one of `inner * radius`, counter-clockwise, the first tip on the y axis (so
/// at theta = 0 a tip stands on the vertical line through the origin).
pub fn star_vertices(points: usize, radius: f64, inner: f64) -> Vec<[f64; 2]> {
    (0..2 * points)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / points as f64;
            let r = if k % 2 == 0 { radius } else { inner * radius };
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

/// A star part ("star-P"): `points` >= 3 tips of `radius`, notches at 0.45 of it.
pub fn star(points: usize, radius: f64) -> Part {
    Part::from_vertices(
        format!("star-{points}"),
        "mm",
        &star_vertices(points, radius, 0.45),
        Origin::Centroid,
    )
    .expect("a star polygon is simple")
}

/// A notched arrow head pointing up, 40 mm long: a triangular head with two barbs that
/// overhang the shaft, a V notch cut into the shaft's foot (listed counter-clockwise from
/// the point). The barbs
/// make overhangs a finger coming up from below cannot reach, the notch a V between two
/// facets.
pub fn notched_arrow() -> Part {
    let v = [
        [0.0, 40.0],
        [-14.0, 18.0],
        [-5.0, 21.0],
        [-5.0, 0.0],
        [0.0, 6.0],
        [5.0, 0.0],
        [5.0, 21.0],
        [14.0, 18.0],
    ];
    Part::from_vertices("notched-arrow", "mm", &v, Origin::Centroid)
        .expect("the arrow head is simple")
}

/// A comb: a 60 x 8 mm back with `teeth` teeth 2 mm wide and 14 mm long hanging from it,
/// evenly spaced, counter-clockwise. Thin spikes for the pegs to slide between.
pub fn comb(teeth: usize) -> Part {
    let (width, back, tooth, len) = (60.0, 8.0, 2.0, 14.0);
    let teeth = teeth.max(2);
    let pitch = (width - tooth) / (teeth - 1) as f64;
    // Along the bottom from left to right, each tooth down and up, then the back's top.
    let mut v = Vec::with_capacity(4 * teeth + 2);
    for k in 0..teeth {
        let x0 = k as f64 * pitch;
        v.push([x0, 0.0]);
        v.push([x0, -len]);
        v.push([x0 + tooth, -len]);
        v.push([x0 + tooth, 0.0]);
    }
    // The first tooth's left side and the last's right side lie on the back's sides.
    v[0] = [0.0, back];
    v.pop();
    v.push([width, back]);
    Part::from_vertices(format!("comb-{teeth}"), "mm", &v, Origin::Centroid)
        .expect("the comb is simple")
}
