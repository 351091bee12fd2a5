//! The random cases and the comparison rule, shared by the `it` binary (through
//! `common`) and by tests/gpu.rs (which includes this file alone, so every item here is
//! used by both): a seeded generator, random star-shaped parts and grippers, the fixed-seed
//! case families of the fast-path comparisons, a named tolerance for comparing an f32
//! surface with the f64 reference, and the escape-agreement rule.

use formcage::eval::reference;
use formcage::{GridAxes, Gripper, Origin, Part, Stroke, Surface};

/// A small deterministic generator (tests must be reproducible without a seed file).
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
}

/// A star-shaped polygon with n vertices: sorted random angles, radii in [rmin, 1] times
/// `scale`. rmin = 1 gives a convex polygon inscribed in a circle; smaller rmin gives
/// concave parts.
pub fn star(rng: &mut Rng, n: usize, rmin: f64, scale: f64) -> Part {
    loop {
        let mut ang: Vec<f64> = (0..n)
            .map(|_| rng.range(0.0, std::f64::consts::TAU))
            .collect();
        ang.sort_by(f64::total_cmp);
        let off = [rng.range(-0.5, 0.5), rng.range(-0.5, 0.5)];
        let v: Vec<[f64; 2]> = ang
            .iter()
            .map(|&a| {
                let r = scale * rng.range(rmin, 1.0);
                [off[0] + r * a.cos(), off[1] + r * a.sin()]
            })
            .collect();
        if let Ok(p) = Part::from_vertices("star", "mm", &v, Origin::Centroid) {
            return p;
        }
    }
}

/// Fingers spread over the part, upper and lower plates independent.
pub fn random_gripper(rng: &mut Rng, scale: f64, radius: f64) -> Gripper {
    let mut f: [f64; 4] = std::array::from_fn(|_| rng.range(-0.8, 0.8) * scale);
    if f[0] > f[1] {
        f.swap(0, 1);
    }
    if f[2] > f[3] {
        f.swap(2, 3);
    }
    Gripper::new(f, radius, Stroke::default()).unwrap()
}

/// A random star-shaped part (`star`) and then a random gripper for it
/// (`random_gripper`), drawn in that order from `rng`.
pub fn random_case(rng: &mut Rng, n: usize, rmin: f64, scale: f64, radius: f64) -> (Part, Gripper) {
    let part = star(rng, n, rmin, scale);
    let g = random_gripper(rng, scale, radius);
    (part, g)
}

/// The case of one seed in the fast-path comparisons (CPU and GPU against the reference):
/// a scale in [0.5, 50], then a part of n vertices and a gripper at that scale, the finger
/// radius `radius` times the scale.
pub fn seeded_case(seed: u64, n: usize, rmin: f64, radius: f64) -> (Part, Gripper) {
    let mut rng = Rng(seed);
    let scale = rng.range(0.5, 50.0);
    random_case(&mut rng, n, rmin, scale, radius * scale)
}

/// One family of fixed-seed comparison cases: its first seed, and for each seed the vertex
/// count, `rmin` of the star and the finger radius as a fraction of the scale (the
/// arguments of `seeded_case` after the seed).
pub struct Family {
    pub first_seed: u64,
    pub shape: fn(u64) -> (usize, f64, f64),
}

impl Family {
    /// The first `count` seeds of the family with their shapes: (seed, n, rmin, radius).
    pub fn cases(&self, count: u64) -> impl Iterator<Item = (u64, usize, f64, f64)> {
        let shape = self.shape;
        (self.first_seed..self.first_seed + count).map(move |seed| {
            let (n, rmin, radius) = shape(seed);
            (seed, n, rmin, radius)
        })
    }
}

/// Convex parts (rmin 1), point fingers.
pub const CONVEX_POINT: Family = Family {
    first_seed: 0,
    shape: |seed| (3 + (seed as usize % 20), 1.0, 0.0),
};

/// Concave parts (rmin 0.3), point fingers.
pub const CONCAVE_POINT: Family = Family {
    first_seed: 100,
    shape: |seed| (5 + (seed as usize % 30), 0.3, 0.0),
};

/// Convex parts, disc fingers of 0.05 to 0.14 of the scale.
pub const CONVEX_DISC: Family = Family {
    first_seed: 200,
    shape: |seed| {
        (
            3 + (seed as usize % 15),
            1.0,
            0.05 + 0.01 * (seed % 10) as f64,
        )
    },
};

/// Concave parts, disc fingers of 0.02 to 0.2 of the scale.
pub const CONCAVE_DISC: Family = Family {
    first_seed: 300,
    shape: |seed| {
        (
            5 + (seed as usize % 25),
            0.3,
            0.02 + 0.02 * (seed % 10) as f64,
        )
    },
};

pub fn axes_for(part: &Part, g: &Gripper, nx: usize, ntheta: usize) -> GridAxes {
    let rho = part.radius() + g.finger_radius();
    let lo = g.fingers().iter().cloned().fold(f64::INFINITY, f64::min) - rho * 1.1;
    let hi = g
        .fingers()
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max)
        + rho * 1.1;
    GridAxes::new(lo, hi, nx, ntheta).unwrap()
}

/// Absolute tolerance on finite cells, as a fraction of the part's diameter (the issue's
/// contract: 1e-5 of the diameter).
pub const TOL_FRACTION_OF_DIAMETER: f64 = 1e-5;

/// Where an escape disagreement is allowed: some finger line within this fraction of the
/// diameter of the rotated part's leftmost or rightmost point (or the disc's reach), or G
/// within the value tolerance of d_max. Both are places where rounding decides.
pub const ESCAPE_SLACK_FRACTION: f64 = 1e-9;

/// Compares a fast surface against the reference; returns a list of the first mismatches
/// (empty: agreement).
pub fn compare(part: &Part, g: &Gripper, fast: &Surface) -> Vec<String> {
    let axes = fast.axes;
    let d = part.diameter();
    let tol = TOL_FRACTION_OF_DIAMETER * d;
    let mut bad = Vec::new();
    for j in 0..axes.ntheta() {
        let th = axes.theta(j);
        let (s, c) = th.sin_cos();
        let xs: Vec<f64> = part
            .vertices()
            .iter()
            .map(|p| c * p[0] - s * p[1])
            .collect();
        let umin = xs.iter().cloned().fold(f64::INFINITY, f64::min) - g.finger_radius();
        let umax = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + g.finger_radius();
        for i in 0..axes.nx() {
            let x = axes.x(i);
            let want = reference::g(part, g, x, th);
            let got = fast.get(i, j) as f64;
            let ok = if want.is_finite() && got.is_finite() {
                (want - got).abs() <= tol
            } else if want.is_finite() != got.is_finite() {
                let near_edge = g.fingers().iter().any(|&f| {
                    let u = f - x;
                    (u - umin).abs() <= ESCAPE_SLACK_FRACTION * d
                        || (u - umax).abs() <= ESCAPE_SLACK_FRACTION * d
                });
                let near_max = want.is_finite() && (want - g.stroke().max()).abs() <= tol
                    || got.is_finite() && (got - g.stroke().max()).abs() <= tol;
                near_edge || near_max
            } else {
                true
            };
            if !ok && bad.len() < 8 {
                bad.push(format!(
                    "cell (i={i}, j={j}) x={x} theta={th}: reference {want}, fast {got}"
                ));
            }
        }
    }
    bad
}
