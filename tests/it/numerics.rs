//! Numerical hardening: the representable range (what is refused, and that the fast paths
//! match the f64 reference at its extremes), accuracy far from the origin with
//! `Origin::File`, and exact orientation predicates in the part's validation.
//!
//! Self-contained on purpose (no `mod common`): the tolerance below is the contract of
//! tests/common's `TOL_FRACTION_OF_DIAMETER`, restated. The GPU cases skip without an
//! adapter unless FORMCAGE_REQUIRE_GPU=1.

use std::f64::consts::PI;
use std::path::Path;

use formcage::eval::gpu::{self, GpuEvaluator, GpuOptions};
use formcage::eval::{check_representable, cpu, part_size, reference, Evaluator};
use formcage::model::part::{MAX_COORDINATE, MAX_OFFSET_RATIO, MIN_PART_SIZE};
use formcage::{Error, GridAxes, Gripper, Origin, Part, PartFault, Stroke, Surface};

/// Finite cells agree to this fraction of the part's diameter (tests/common's contract)...
const TOL_FRACTION_OF_DIAMETER: f64 = 1e-5;
/// ...or to f32's own resolution of the value G, whichever is larger: a few units in the
/// last place (2^-20 |G|). It only matters where G is many part sizes (huge discs).
const TOL_FRACTION_OF_G: f64 = 1.0 / (1u64 << 20) as f64;

fn require_gpu() -> bool {
    std::env::var("FORMCAGE_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

fn gpu_evaluator() -> Option<GpuEvaluator> {
    if gpu::list_adapters().is_empty() {
        assert!(!require_gpu(), "FORMCAGE_REQUIRE_GPU=1 but no GPU adapter");
        eprintln!("skipping the GPU half: no GPU adapter");
        return None;
    }
    let opts = GpuOptions {
        adapter: None,
        allow_software: true,
        max_tile_cells: None,
    };
    Some(GpuEvaluator::new(&opts).expect("an adapter is present but the evaluator failed"))
}

/// A concave part (an arrow-like notch, a slanted side) of size about 1, drawn about
/// `offset` and scaled by `s`.
fn notched(s: f64, offset: [f64; 2], origin: Origin) -> Part {
    let v = [
        [-0.5, -0.4],
        [0.45, -0.5],
        [0.5, 0.1],
        [0.1, 0.05],
        [0.3, 0.45],
        [-0.35, 0.5],
        [-0.2, 0.0],
    ];
    let v: Vec<[f64; 2]> = v
        .iter()
        .map(|p| [offset[0] + s * p[0], offset[1] + s * p[1]])
        .collect();
    Part::from_vertices("notched", "mm", &v, origin).unwrap()
}

fn gripper(f: [f64; 4], r: f64) -> Gripper {
    Gripper::new(f, r, Stroke::default()).unwrap()
}

/// The grid that shows the whole escape: the fingers' span widened by the reach.
fn wide_axes(part: &Part, g: &Gripper, nx: usize, ntheta: usize) -> GridAxes {
    let reach = 1.1 * (part.radius() + g.finger_radius());
    let lo = g.fingers().iter().copied().fold(f64::INFINITY, f64::min) - reach;
    let hi = g
        .fingers()
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        + reach;
    GridAxes::new(lo, hi, nx, ntheta).unwrap()
}

/// Cells where `fast` and the f64 reference disagree (at most 8 listed), with the count of
/// finite cells (so a test can insist that there is something to compare).
fn mismatches(part: &Part, g: &Gripper, fast: &Surface) -> (Vec<String>, usize) {
    mismatches_shifted(part, g, fast, |_| 0.0, 0.0)
}

/// The same against the reference on `part` at x + shift(theta) (the origin-shift
/// identity); `far` is the largest position magnitude behind `fast` besides those of
/// `part`, the gripper and the grid. An escape disagreement is allowed only where a finger
/// line passes within rounding of the rotated part's extreme point (the disc's reach
/// included): 1e-9 of the diameter, or the f64 rounding of the positions involved when
/// they are far larger.
fn mismatches_shifted(
    part: &Part,
    g: &Gripper,
    fast: &Surface,
    shift: impl Fn(f64) -> f64,
    far: f64,
) -> (Vec<String>, usize) {
    let axes = fast.axes;
    let d = part.diameter();
    let far = part
        .vertices()
        .iter()
        .flat_map(|p| p.iter())
        .chain(g.fingers().iter())
        .chain([axes.x_min(), axes.x_max(), far].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let slack = 1e-9 * d + 16.0 * f64::EPSILON * far;
    let (mut bad, mut finite) = (Vec::new(), 0);
    for j in 0..axes.ntheta() {
        let th = axes.theta(j);
        let poly = reference::place(part, 0.0, th);
        let umin = poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - g.finger_radius();
        let umax = poly.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + g.finger_radius();
        for i in 0..axes.nx() {
            let x = axes.x(i) + shift(th);
            let want = reference::g(part, g, x, th);
            let got = fast.get(i, j) as f64;
            let ok = match (want.is_finite(), got.is_finite()) {
                (true, true) => {
                    finite += 1;
                    (want - got).abs() <= TOL_FRACTION_OF_DIAMETER * d + TOL_FRACTION_OF_G * want
                }
                (false, false) => true,
                _ => g.fingers().iter().any(|&f| {
                    let u = f - x;
                    (u - umin).abs() <= slack || (u - umax).abs() <= slack
                }),
            };
            if !ok && bad.len() < 8 {
                bad.push(format!(
                    "cell (i={i}, j={j}) x={x:e} theta={th}: reference {want:e}, fast {got:e}"
                ));
            }
        }
    }
    (bad, finite)
}

/// The CPU path, and the GPU path when there is one, against the reference on `axes`.
fn check_fast_paths(what: &str, part: &Part, g: &Gripper, axes: &GridAxes) {
    check_representable(part, g, Some(axes)).unwrap();
    let mut surfaces = vec![("cpu", cpu::evaluate(part, g, axes))];
    if let Some(ev) = gpu_evaluator() {
        surfaces.push(("gpu", ev.evaluate(part, g, axes).unwrap().0));
    }
    for (path, s) in surfaces {
        let (bad, finite) = mismatches(part, g, &s);
        assert!(
            bad.is_empty(),
            "{what}, {path}: {} mismatches:\n{}",
            bad.len(),
            bad.join("\n")
        );
        assert!(
            finite > axes.cells() / 10,
            "{what}, {path}: only {finite} finite cells"
        );
    }
}

// ---- Item 10: the representable range -------------------------------------------------

#[test]
fn parts_beyond_the_range_are_refused_naming_the_value() {
    // Every scale the issue lists: f32 cannot hold these, f64's squares overflow or
    // underflow; each is refused by name, not read as G = 0, all escape, an x-range error
    // or "zero area".
    for s in [1e-45, 1e-100, 1e-150, 1e-300] {
        let v: Vec<[f64; 2]> = [[0.0, 0.0], [s, 0.0], [0.0, s]].to_vec();
        let e = Part::from_vertices("t", "mm", &v, Origin::Centroid).unwrap_err();
        assert!(
            matches!(e, PartFault::TooSmall { size, limit } if size == s && limit == MIN_PART_SIZE),
            "{s}: {e}"
        );
        assert!(e.to_string().contains(&format!("{s:e}")), "{e}");
    }
    for s in [1e31, 1e39, 1e100, 1e150, 1e200, 1e300] {
        let v: Vec<[f64; 2]> = [[0.0, 0.0], [s, 0.0], [0.0, s]].to_vec();
        let e = Part::from_vertices("t", "mm", &v, Origin::Centroid).unwrap_err();
        assert!(
            matches!(e, PartFault::CoordinateTooLarge { index: 1, limit, .. } if limit == MAX_COORDINATE),
            "{s}: {e}"
        );
        assert!(e.to_string().contains(&format!("{s:e}")), "{e}");
    }
    // The extremes themselves are accepted.
    for s in [MIN_PART_SIZE, MAX_COORDINATE] {
        let v: Vec<[f64; 2]> = [[0.0, 0.0], [s, 0.0], [0.0, s]].to_vec();
        assert!(
            Part::from_vertices("t", "mm", &v, Origin::File).is_ok(),
            "{s}"
        );
    }

    // The binary's path: the file is named with the value.
    let text = r#"{"vertices": [[0, 0], [1e35, 0], [0, 1e35]]}"#;
    let e = Part::parse(text, Path::new("huge.json"), Origin::Centroid).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("huge.json: ") && msg.contains("1e35") && msg.contains("1e30"),
        "{msg}"
    );

    // Drawn far from its origin and kept there (`--origin file`): at most 1e9 sizes.
    let ok = [[1e9, 0.0], [1e9 + 60.0, 0.0], [1e9, 60.0]];
    assert!(Part::from_vertices("t", "mm", &ok, Origin::File).is_ok());
    let far = [[7e10, 0.0], [7e10 + 60.0, 0.0], [7e10, 60.0]];
    let e = Part::from_vertices("t", "mm", &far, Origin::File).unwrap_err();
    assert!(
        matches!(e, PartFault::TooFarFromOrigin { limit, .. } if limit == MAX_OFFSET_RATIO),
        "{e}"
    );
    // With the default origin the same file is fine: the part is moved to its centroid.
    assert!(Part::from_vertices("t", "mm", &far, Origin::Centroid).is_ok());
}

#[test]
fn grippers_and_grids_beyond_the_range_are_refused_naming_the_value() {
    let part = notched(60.0, [0.0, 0.0], Origin::Centroid);
    let size = part_size(&part);
    let f = [-15.0, 15.0, -15.0, 15.0];
    // The radii of the issue: 1e20 (180 finite cells for 5400), 1e30 (all escape), 1e100
    // (G = 42-60 for all escape).
    for r in [1e20, 1e30, 1e100, 1.01e6 * size] {
        let g = gripper(f, r);
        let e = check_representable(&part, &g, None).unwrap_err();
        assert!(matches!(e, Error::InvalidGripper(_)), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("finger radius") && msg.contains(&format!("{r:e}")),
            "{msg}"
        );
        // The evaluators refuse it too, before any work (the reference included).
        let axes = GridAxes::new(-100.0, 100.0, 16, 8).unwrap();
        for ev in [Evaluator::cpu(), Evaluator::reference()] {
            assert!(matches!(
                ev.evaluate(&part, &g, &axes),
                Err(Error::InvalidGripper(_))
            ));
        }
    }
    assert!(check_representable(&part, &gripper(f, 1e6 * size), None).is_ok());
    // Fingers at +-1e308 must not overflow the cell spacing.
    let g = gripper([-1e308, 1e308, -1e308, 1e308], 0.0);
    let msg = check_representable(&part, &g, None)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("F1") && msg.contains("-1e308"), "{msg}");
    // A stroke minimum beyond the range.
    let g = Gripper::new(f, 0.0, Stroke::new(1e9 * size, f64::INFINITY).unwrap()).unwrap();
    let msg = check_representable(&part, &g, None)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("stroke minimum"), "{msg}");
    // The grid's x range.
    let g = gripper(f, 0.0);
    let axes = GridAxes::new(-2e9 * size, 100.0, 16, 8).unwrap();
    let e = check_representable(&part, &g, Some(&axes)).unwrap_err();
    assert!(matches!(e, Error::InvalidGrid(_)), "{e}");
    assert!(e.to_string().contains("x range MIN"), "{e}");
}

#[test]
fn tiny_and_huge_parts_match_the_reference() {
    for s in [1e-30, 1e30] {
        // The bounding box is s x s (a hair more at the small end, against rounding).
        let part = notched(s * (1.0 + 1e-9), [0.0, 0.0], Origin::Centroid);
        let size = part_size(&part);
        assert!(size >= MIN_PART_SIZE);
        for r in [0.0, 0.07 * size] {
            let f = [-0.2 * size, 0.25 * size, -0.3 * size, 0.15 * size];
            let g = gripper(f, r);
            let axes = wide_axes(&part, &g, 97, 61);
            check_fast_paths(&format!("scale {s:e}, r {r:e}"), &part, &g, &axes);
        }
    }
}

#[test]
fn huge_discs_match_the_reference() {
    // r = 1e6 part sizes, the largest accepted: G is ~2e6 sizes, held to f32's ~7 digits.
    let part = notched(60.0, [0.0, 0.0], Origin::Centroid);
    let size = part_size(&part);
    let r = 1e6 * size;
    let g = gripper([-15.0, 15.0, -10.0, 20.0], r);
    // The whole escape (the part is a speck under the discs here)...
    check_fast_paths(
        "r = 1e6 sizes, wide",
        &part,
        &g,
        &wide_axes(&part, &g, 101, 37),
    );
    // ...and the part itself.
    let axes = GridAxes::new(-60.0, 60.0, 121, 37).unwrap();
    check_fast_paths("r = 1e6 sizes, near", &part, &g, &axes);
}

#[test]
fn fingers_at_the_position_limit_match_the_reference() {
    let part = notched(60.0, [0.0, 0.0], Origin::Centroid);
    let size = part_size(&part);
    // The fingers and the x range's far end just inside 1e9 sizes from the origin.
    let p = 0.999_999 * MAX_OFFSET_RATIO * size - 2.0 * size;
    for r in [0.0, 2.0] {
        let g = gripper([p - 18.0, p + 20.0, p - 12.0, p + 15.0], r);
        let axes = GridAxes::new(p - 1.5 * size, p + 1.5 * size, 151, 45).unwrap();
        check_fast_paths(&format!("fingers at {p:e}, r {r}"), &part, &g, &axes);
    }
}

// ---- Item 11: accuracy far from the origin ---------------------------------------------

/// One-row grids (ntheta = 1 at `theta`) centred on where a part drawn at `offset` (kept
/// there: `Origin::File`) sits under the fingers at that angle.
fn row_axes(offset: [f64; 2], theta: f64, half_width: f64, nx: usize) -> GridAxes {
    let (s, c) = theta.sin_cos();
    let shift = c * offset[0] - s * offset[1];
    GridAxes::with_theta_0(-shift - half_width, -shift + half_width, nx, 1, theta).unwrap()
}

#[test]
fn parts_far_from_their_origin_match_the_reference() {
    let g = gripper([-15.0, 15.0, -10.0, 20.0], 0.0);
    let gd = gripper([-15.0, 15.0, -10.0, 20.0], 1.5);
    let near = notched(60.0, [0.0, 0.0], Origin::File);
    for off in [1e4, 1e6, 1e9] {
        let offset = [off, -0.37 * off];
        let part = notched(60.0, offset, Origin::File);
        for k in 0..12 {
            let theta = -PI + k as f64 * (2.0 * PI / 12.0) + 0.1;
            let axes = row_axes(offset, theta, 75.0, 301);
            for g in [&g, &gd] {
                let what = format!("offset {off:e}, theta {theta:.3}, r {}", g.finger_radius());
                check_fast_paths(&what, &part, g, &axes);
                // The same G as the part drawn at the origin, after the known shift
                // (docs/model.md section 2, identity 3): G_off(x) = G_0(x + (R c).x).
                let (s, c) = theta.sin_cos();
                let shift = c * offset[0] - s * offset[1];
                let fast = cpu::evaluate(&part, g, &axes);
                let (bad, _) = mismatches_shifted(&near, g, &fast, |_| shift, off);
                assert!(
                    bad.is_empty(),
                    "{what}, against the part at the origin:\n{}",
                    bad.join("\n")
                );
            }
        }
    }
}

#[test]
fn far_parts_on_a_full_grid_match_the_reference() {
    // The default kind of grid (every angle; the part is seen in a few cells per row).
    let g = gripper([-15.0, 15.0, -10.0, 20.0], 0.5);
    for off in [1e4, 1e6, 1e9] {
        let part = notched(60.0, [-0.6 * off, off], Origin::File);
        let axes = wide_axes(&part, &g, 257, 90);
        let s = cpu::evaluate(&part, &g, &axes);
        let (bad, _) = mismatches(&part, &g, &s);
        assert!(bad.is_empty(), "offset {off:e}:\n{}", bad.join("\n"));
    }
}

// ---- Item 12: exact orientation in the validation --------------------------------------

/// Plain f64 (b - a) x (c - a): the naive test the exact predicates must not agree with.
fn naive_orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// A quadrilateral-ish part whose bottom edge runs from `a` to `b`, with a notch coming
/// down from the top to the tip `t` (edges 3 and 4 meet at it; edge 0 is a -> b).
fn notch_to(a: [f64; 2], b: [f64; 2], t: [f64; 2]) -> Vec<[f64; 2]> {
    vec![a, b, [b[0], 1.7], [0.9, 1.6], t, [0.2, 1.5], [a[0], 1.3]]
}

#[test]
fn a_notch_tip_within_1e_17_of_an_edge_is_valid() {
    let (a, b) = ([0.1, 0.3], [1.3, 0.7]);
    // Tips above the edge a -> b (inside the part) by 1e-18 .. 1e-17: plain f64 computes
    // their orientation as exactly 0 and called them touching.
    let tips = [
        [0.37032855130240755, 0.3901095171008025],
        [0.3650427936861362, 0.3883475978953787],
        [0.43462297186406446, 0.4115409906213548],
        [0.4692444377989769, 0.4230814792663256],
        [0.599752975181469, 0.46658432506048964],
        [0.481627513325919, 0.42720917110863965],
    ];
    for t in tips {
        assert_eq!(naive_orient(a, b, t), 0.0, "{t:?} no longer fools f64");
        let p = Part::from_vertices("notch", "mm", &notch_to(a, b, t), Origin::File);
        assert!(p.is_ok(), "{t:?}: {}", p.unwrap_err());
    }
    // Exactly on the edge (the midpoint of binary fractions) it does touch.
    let (a, b) = ([0.125, 0.25], [1.375, 0.75]);
    let on = [0.75, 0.5];
    let e = Part::from_vertices("notch", "mm", &notch_to(a, b, on), Origin::File).unwrap_err();
    assert!(matches!(e, PartFault::EdgesTouch { a: 0, b: 3, .. }), "{e}");
}

#[test]
fn a_crossing_of_2e_18_of_the_span_is_refused() {
    let a = [0.14276340403483986, 0.24222499673511966];
    let b = [1.3663215860546707, 0.7147064704702569];
    // 2.4e-18 below the edge (outside): plain f64 gets the sign wrong (2.8e-17 > 0), so
    // the notch's edges 3 and 4 seemed to stay inside.
    let t = [0.6492956722971196, 0.43782428749208746];
    assert!(naive_orient(a, b, t) > 0.0);
    let v = notch_to(a, b, t);
    let e = Part::from_vertices("cross", "mm", &v, Origin::File).unwrap_err();
    assert!(matches!(e, PartFault::EdgesCross { a: 0, b: 3, .. }), "{e}");
    // The file's indices, whatever the orientation and repeats: the same polygon listed
    // clockwise from another vertex, with a repeated vertex.
    // File order: 0 and 1 the same vertex (1 is dropped), 2 = (0.2, 1.5), 3 = t,
    // 4 = (0.9, 1.6), 5, 6 = b, 7 = a; edge k starts at file vertex k.
    let mut w: Vec<[f64; 2]> = v.iter().rev().copied().collect();
    w.insert(0, w[0]);
    let e = Part::from_vertices("cross", "mm", &w, Origin::File).unwrap_err();
    // The first crossing pair: the notch's edge 2 (to t) and the bottom edge 6 (b -> a).
    assert!(matches!(e, PartFault::EdgesCross { a: 2, b: 6, .. }), "{e}");
}

#[test]
fn collinear_edges_touch_at_a_point_and_overlap_along_a_segment() {
    // Edges 0 ((1,0) -> (2,0)) and 4 ((0,0) -> (1,0)) lie on one line and share only the
    // point (1, 0): a touch (this was reported as an overlap).
    let touch = [
        [1.0, 0.0],
        [2.0, 0.0],
        [2.0, 2.0],
        [0.0, 2.0],
        [0.0, 0.0],
        [1.0, 0.0],
        [0.5, -1.0],
        [1.5, -1.0],
    ];
    let e = Part::from_vertices("t", "mm", &touch, Origin::File).unwrap_err();
    assert_eq!(
        e,
        PartFault::EdgesTouch {
            a: 0,
            b: 4,
            x: 1.0,
            y: 0.0
        }
    );
    // Edges 0 ((2,0) -> (1,0)) and 4 ((0,0) -> (3,0)) share the segment from x = 1 to 2.
    let overlap = [
        [2.0, 0.0],
        [1.0, 0.0],
        [1.0, 1.0],
        [0.0, 1.0],
        [0.0, 0.0],
        [3.0, 0.0],
        [3.0, 1.0],
        [2.0, 1.0],
    ];
    let e = Part::from_vertices("t", "mm", &overlap, Origin::File).unwrap_err();
    assert_eq!(
        e,
        PartFault::EdgesOverlap {
            a: 0,
            b: 4,
            x: 2.0,
            y: 0.0
        }
    );
}
