//! CAD outlines: DXF fixtures written by ezdxf (scripts/make_cad_fixtures.py) and
//! hand-written SVGs in tests/fixtures/cad/, read through `Part::load` and `formcage import`:
//! the same slot in every entity style, units, transforms, holes, every refusal, and G of an
//! imported part against G of the exact outline.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use crate::common::formcage_bin;
use formcage::eval::reference;
use formcage::model::cad::{self, ImportOptions};
use formcage::{Gripper, Origin, Part, Stroke};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/cad")
        .join(name)
}

fn load(name: &str) -> Part {
    Part::load(&fixture(name), Origin::Centroid).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn load_with(name: &str, chord_tol: Option<f64>, layer: Option<&str>) -> formcage::Result<Part> {
    let opts = ImportOptions {
        chord_tol,
        layer: layer.map(String::from),
        ..Default::default()
    };
    Part::load_with(&fixture(name), Origin::Centroid, &opts)
}

fn load_err(name: &str) -> String {
    let e = Part::load(&fixture(name), Origin::File)
        .map(|p| format!("{name} was read: {} vertices", p.vertices().len()))
        .unwrap_or_else(|e| e.to_string());
    assert!(e.contains(name), "the error names the file: {e}");
    e
}

/// The slot of the fixtures: semicircles of radius R about (+-C, 0), in mm.
const R: f64 = 10.0;
const C: f64 = 20.0;
const MM_PER_IN: f64 = 25.4;

/// Signed distance from the slot's boundary (negative inside), for the slot scaled by s.
fn slot_sdf(p: [f64; 2], s: f64) -> f64 {
    let x = p[0].abs() - C * s;
    let d = if x > 0.0 { x.hypot(p[1]) } else { p[1].abs() };
    d - R * s
}

/// The exact slot scaled by s, sampled so finely (chord error 5.5e-6 mm) that it stands
/// for the curve; counter-clockwise from (C, -R), turned by `turn`.
fn exact_slot(s: f64, turn: f64) -> Vec<[f64; 2]> {
    exact_slot_r(s, R, turn)
}

/// The same with semicircles of radius `r` about the same centres.
fn exact_slot_r(s: f64, r: f64, turn: f64) -> Vec<[f64; 2]> {
    let n = 1_500;
    let mut v = Vec::with_capacity(2 * n + 2);
    for (cx, a0) in [(C, -PI / 2.0), (-C, PI / 2.0)] {
        for k in 0..=n {
            let a = a0 + PI * k as f64 / n as f64;
            v.push([s * (cx + r * a.cos()), s * r * a.sin()]);
        }
    }
    let (sn, cs) = turn.sin_cos();
    v.iter()
        .map(|p| [cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]])
        .collect()
}

/// The largest distance from a point of one closed polygon to the other, both ways
/// (the Hausdorff distance, vertices against edges).
fn hausdorff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    fn to_edges(p: [f64; 2], poly: &[[f64; 2]]) -> f64 {
        let n = poly.len();
        (0..n)
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let l2 = d[0] * d[0] + d[1] * d[1];
                let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
                (p[0] - a[0] - t * d[0]).hypot(p[1] - a[1] - t * d[1])
            })
            .fold(f64::INFINITY, f64::min)
    }
    let one =
        |a: &[[f64; 2]], b: &[[f64; 2]]| a.iter().map(|&p| to_edges(p, b)).fold(0.0, f64::max);
    one(a, b).max(one(b, a))
}

/// usvg turns each SVG arc into cubics, at least four per turn: a quarter-circle cubic
/// misses the circle by up to 2.7e-4 of its radius, on top of the chord tolerance.
const SVG_ARC_ERROR: f64 = 2.8e-4;

#[test]
fn the_same_slot_in_every_entity_style() {
    let diameter = 2.0 * (C + R);
    for (name, units, scale, extra) in [
        ("slot_lwpolyline.dxf", "mm", 1.0, 0.0),
        ("slot_polyline.dxf", "mm", 1.0, 0.0),
        ("slot_mirrored.dxf", "mm", 1.0, 0.0),
        ("slot_lines_arcs.dxf", "mm", 1.0, 0.0),
        ("slot_spline.dxf", "mm", 1.0, 0.0),
        ("slot_inch.dxf", "in", 1.0 / MM_PER_IN, 0.0),
        ("slot_mm.svg", "mm", 1.0, SVG_ARC_ERROR * R),
        ("slot_px.svg", "mm", 1.0, SVG_ARC_ERROR * R),
        (
            "slot_in.svg",
            "in",
            1.0 / MM_PER_IN,
            SVG_ARC_ERROR * R / MM_PER_IN,
        ),
    ] {
        let p = load(name);
        assert_eq!(p.units(), units, "{name}");
        assert!(
            !p.reversed(),
            "{name}: the outline is handed over counter-clockwise"
        );
        assert!(p.area() > 0.0);
        let tol = cad::DEFAULT_CHORD_TOL * diameter * scale;
        // Every vertex on the curve (f32 for SVG: ~1e-6 mm here).
        let on = p
            .vertices()
            .iter()
            .map(|v| slot_sdf(*v, scale).abs())
            .fold(0.0, f64::max);
        let vertex_slack = if extra > 0.0 {
            extra + 1e-5 * scale
        } else {
            1e-9 * scale
        };
        assert!(on <= vertex_slack, "{name}: a vertex {on} off the slot");
        // The polygon within the chord tolerance of the curve, both ways.
        let h = hausdorff(p.vertices(), &exact_slot(scale, 0.0));
        assert!(
            h <= tol * (1.0 + 1e-6) + extra + 1e-5 * scale,
            "{name}: {h} > {tol} + {extra}"
        );
        // Not over-tessellated: no more than twice the fewest chords the tolerance allows
        // on the two semicircles (plus the corners).
        let fewest = 2.0 * (PI / (4.0 * (tol / (2.0 * R * scale)).sqrt().asin())).ceil();
        let n = p.vertices().len() as f64;
        assert!(n <= 2.0 * fewest + 4.0, "{name}: {n} vertices for {fewest}");
        assert!(n >= fewest * 0.9, "{name}: {n} vertices for {fewest}");
    }
}

/// The centred slot grown or shrunk to semicircles of radius r (a part in the file's frame).
fn slot_part(r: f64) -> Part {
    Part::from_vertices("slot", "mm", &exact_slot_r(1.0, r, 0.0), Origin::File).unwrap()
}

#[test]
fn g_of_an_imported_slot_lies_between_g_of_the_exact_slot_grown_and_shrunk_by_the_tolerance() {
    // The polygon lies inside the slot (its vertices are on the arcs, its chords inside)
    // and contains the slot shrunk by the chord tolerance; G grows with the part (higher
    // tops, lower bottoms, at every finger line), so at every pose G of the shrunk slot <=
    // G of the polygon <= G of the slot (where they are finite). SVG adds usvg's arc cubics, which bulge out by up
    // to 2.7e-4 R. Both bounds are padded beyond their own sampling error (5.5e-6 mm).
    let tol = cad::DEFAULT_CHORD_TOL * 2.0 * (C + R);
    let pad = 1e-5;
    let gripper = Gripper::new(
        [-14.0, 9.0, -9.0, 14.0],
        1.5,
        Stroke::new(0.0, f64::INFINITY).unwrap(),
    )
    .unwrap();
    for (name, bulge) in [
        ("slot_lwpolyline.dxf", 0.0),
        ("slot_lines_arcs.dxf", 0.0),
        ("slot_spline.dxf", 0.0),
        ("slot_mm.svg", SVG_ARC_ERROR * R),
    ] {
        let p = load(name);
        // Centred by its centroid: the slot's centre, the polygon being symmetric (to
        // rounding, which the padding covers).
        let c = p.origin_shift();
        let p = Part::from_vertices(name, "mm", p.vertices(), Origin::File).unwrap();
        let inner = slot_part(R - tol - pad);
        let outer = slot_part(R + bulge + pad);
        let (mut worst, mut n, mut sum) = (0.0f64, 0usize, 0.0);
        let exact = slot_part(R);
        for i in 0..=20 {
            let x = -45.0 + 4.5 * i as f64;
            for j in 0..36 {
                let th = 2.0 * PI * j as f64 / 36.0;
                let (lo, g, hi) = (
                    reference::g(&inner, &gripper, x, th),
                    reference::g(&p, &gripper, x, th),
                    reference::g(&outer, &gripper, x, th),
                );
                // Escape (+inf) where a finger's line misses the part: a larger part
                // escapes at fewer poses, so the order holds among the finite values
                // and finite-ness goes up with the part.
                let shift = 1e-9 * (1.0 + g.abs());
                let ordered = |a: f64, b: f64| !a.is_finite() || (b.is_finite() && a <= b + shift);
                assert!(
                    ordered(lo, g) && (!g.is_finite() || ordered(g, hi)),
                    "{name} (centre {c:?}) at x {x}, theta {th}: {lo} <= {g} <= {hi} fails"
                );
                let e = reference::g(&exact, &gripper, x, th);
                if g.is_finite() && e.is_finite() {
                    worst = worst.max((g - e).abs());
                    sum += (g - e).abs();
                    n += 1;
                }
            }
        }
        // On most poses the difference is the tolerance's order; where a finger grazes
        // the arcs a chord's sagitta tol becomes a larger height difference.
        assert!(n > 300, "{name}: {n} finite poses");
        let mean = sum / n as f64;
        assert!(
            mean <= 2.0 * tol + bulge,
            "{name}: mean |dG| {mean} (worst {worst})"
        );
    }
}

#[test]
fn svg_transforms_are_applied_and_y_points_up() {
    // rotate(30) turns clockwise on the screen: as drawn (y up), by -30 degrees.
    let p = load("slot_rotated.svg");
    let back = |v: [f64; 2]| {
        let (s, c) = (PI / 6.0).sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1]]
    };
    let off = p
        .vertices()
        .iter()
        .map(|v| slot_sdf(back(*v), 1.0).abs())
        .fold(0.0, f64::max);
    assert!(off <= SVG_ARC_ERROR * R + 1e-5, "{off}");
    // The far end of the slot (30 mm from the centre) is to the lower right.
    let far = p
        .vertices()
        .iter()
        .copied()
        .max_by(|a, b| a[0].total_cmp(&b[0]))
        .unwrap();
    assert!(far[0] > 27.0 && far[1] < -5.0, "{far:?}");
    // slot_mm.svg is drawn in a group translated to (40, 15) of an 80 x 40 mm page: from
    // the page's lower-left corner, y up, its centre is at (40, 25).
    let c = load("slot_mm.svg").origin_shift();
    assert!(
        (c[0] - 40.0).abs() < 1e-4 && (c[1] - 25.0).abs() < 1e-4,
        "{c:?}"
    );
}

#[test]
fn beziers_are_flattened_within_the_tolerance() {
    // M 0 0 L 40 0 C 55 10 55 30 40 40 Q 20 60 0 40 Z, y flipped.
    let n = 20_000;
    let mut exact = vec![[0.0, 0.0]];
    let cub = [[40.0, 0.0], [55.0, 10.0], [55.0, 30.0], [40.0, 40.0]];
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let u = 1.0 - t;
        let b = [u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t];
        exact.push([
            (0..4).map(|j| b[j] * cub[j][0]).sum(),
            (0..4).map(|j| b[j] * cub[j][1]).sum(),
        ]);
    }
    let quad = [[40.0, 40.0], [20.0, 60.0], [0.0, 40.0]];
    for k in 1..=n {
        let t = k as f64 / n as f64;
        let u = 1.0 - t;
        let b = [u * u, 2.0 * u * t, t * t];
        exact.push([
            (0..3).map(|j| b[j] * quad[j][0]).sum(),
            (0..3).map(|j| b[j] * quad[j][1]).sum(),
        ]);
    }
    // y up from the bottom of the 60 mm page.
    let exact: Vec<[f64; 2]> = exact.iter().map(|p| [p[0], 60.0 - p[1]]).collect();
    for tol in [None, Some(0.05), Some(1e-3)] {
        let p = load_with("bezier.svg", tol, None).unwrap();
        let o = p.origin_shift();
        let v: Vec<[f64; 2]> = p
            .vertices()
            .iter()
            .map(|q| [q[0] + o[0], q[1] + o[1]])
            .collect();
        let h = hausdorff(&v, &exact);
        let t = tol.unwrap_or_else(|| {
            // 1e-4 of the diameter (the farthest pair of points, here from (0, 0)).
            let d = exact.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
            1e-4 * d
        });
        assert!(h <= t * 1.02 + 1e-5, "{tol:?}: {h} > {t}");
        // Not over-tessellated: chords of sagitta t on a curve of curvature k are
        // sqrt(8 t / k) long, so the fewest vertices are ~ the integral of sqrt(k / 8 t) ds
        // (summed over the fine samples: turning angle da over length ds, k = da / ds).
        let fewest: f64 = exact
            .windows(3)
            .map(|w| {
                let (a, b) = (
                    [w[1][0] - w[0][0], w[1][1] - w[0][1]],
                    [w[2][0] - w[1][0], w[2][1] - w[1][1]],
                );
                let da = (a[0] * b[1] - a[1] * b[0])
                    .atan2(a[0] * b[0] + a[1] * b[1])
                    .abs();
                let ds = a[0].hypot(a[1]);
                (da * ds / (8.0 * t)).sqrt()
            })
            .sum();
        assert!(
            (v.len() as f64) <= 2.0 * fewest + 6.0,
            "{tol:?}: {} vertices, the fewest ~{fewest}",
            v.len()
        );
    }
}

/// The plate of plate_holes.dxf and .svg, counter-clockwise from (-30, -20).
const PLATE: [[f64; 2]; 8] = [
    [-30.0, -20.0],
    [30.0, -20.0],
    [30.0, 20.0],
    [5.0, 20.0],
    [5.0, 5.0],
    [-5.0, 5.0],
    [-5.0, 20.0],
    [-30.0, 20.0],
];

/// The vertices in the drawing's frame, moved by `page`.
fn file_frame(p: &Part, page: [f64; 2]) -> Vec<[f64; 2]> {
    let o = p.origin_shift();
    let mut v: Vec<[f64; 2]> = p
        .vertices()
        .iter()
        .map(|q| [q[0] + o[0] + page[0], q[1] + o[1] + page[1]])
        .collect();
    // From the vertex nearest (-30, -20), as PLATE lists them.
    let k = (0..v.len())
        .min_by(|&a, &b| {
            let d = |i: usize| (v[i][0] + 30.0).hypot(v[i][1] + 20.0);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    v.rotate_left(k);
    v
}

#[test]
fn the_outer_loop_is_the_part_and_holes_are_listed_and_ignored() {
    // The SVG's coordinates are from the page's lower-left corner, the viewBox's (-30, 20)
    // (y down): (-30, -20) in the DXF's frame.
    for (name, holes, page, tol) in [
        (
            "plate_holes.dxf",
            vec!["CIRCLE (handle", "LWPOLYLINE (handle", "ELLIPSE (handle"],
            [0.0, 0.0],
            1e-12,
        ),
        (
            "plate_holes.svg",
            vec!["id=\"hole_left\"", "id=\"hole_right\"", "id=\"hole_rect\""],
            [-30.0, -20.0],
            1e-5,
        ),
    ] {
        let p = load(name);
        let v = file_frame(&p, page);
        assert_eq!(v.len(), 8, "{name}: {v:?}");
        for (a, b) in v.iter().zip(PLATE) {
            assert!(
                (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol,
                "{name}: {v:?}"
            );
        }
        let w = p.warnings().join("\n");
        let n = if name.ends_with("dxf") { 4 } else { 3 };
        assert!(
            w.contains(&format!("{n} inner loops ignored")),
            "{name}: {w}"
        );
        for h in holes {
            assert!(w.contains(h), "{name}: {h} not in {w}");
        }
        if name.ends_with("dxf") {
            assert!(w.contains("ignored: 1 TEXT"), "{w}");
        }
    }
}

#[test]
fn layers_pick_the_entities() {
    let p = load_with("plate_holes.dxf", None, Some("OUTLINE")).unwrap();
    assert_eq!(p.vertices().len(), 8);
    assert!(p.warnings().is_empty(), "{:?}", p.warnings());
    let e = load_with("plate_holes.dxf", None, Some("HOLES"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("4 disjoint outer loops"), "{e}");
    let e = load_with("plate_holes.dxf", None, Some("NOPE"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no entity on layer 'NOPE'") && e.contains("HOLES, OUTLINE"),
        "{e}"
    );
    let p = load_with("plate_holes.svg", None, Some("outline")).unwrap();
    assert_eq!(p.vertices().len(), 8);
    assert!(p.warnings().is_empty(), "{:?}", p.warnings());
    let p = load_with("plate_holes.svg", None, Some("plate")).unwrap();
    assert_eq!(p.vertices().len(), 8);
    let e = load_with("plate_holes.svg", None, Some("nope"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no group or path with id 'nope'"), "{e}");
}

#[test]
fn units_come_from_the_drawing() {
    // Inches: the same vertices as the mm slot, / 25.4.
    let (mm, inch) = (load("slot_lines_arcs.dxf"), load("slot_inch.dxf"));
    assert_eq!((mm.units(), inch.units()), ("mm", "in"));
    assert_eq!(mm.vertices().len(), inch.vertices().len());
    assert!((inch.diameter() * MM_PER_IN - mm.diameter()).abs() < 1e-9);
    let p = load("slot_unitless.dxf");
    assert_eq!(p.units(), "unitless");
    assert!(
        p.warnings().iter().any(|w| w.contains("no units")),
        "{:?}",
        p.warnings()
    );
    // px (CSS, 96 per inch) are given in mm, with a warning when the width has no unit.
    let p = load("slot_px.svg");
    assert!((p.diameter() - 60.0).abs() < 1e-3, "{}", p.diameter());
    assert!(
        p.warnings().iter().any(|w| w.contains("no length unit")),
        "{:?}",
        p.warnings()
    );
    let p = load("slot_in.svg");
    assert!(
        (p.diameter() - 60.0 / MM_PER_IN).abs() < 1e-4,
        "{}",
        p.diameter()
    );
    assert!(p.warnings().is_empty(), "{:?}", p.warnings());
}

#[test]
fn what_is_not_one_outline_is_refused_naming_the_entity() {
    for (name, want) in [
        ("err_open.dxf", vec!["ARC (handle", "the outline is open"]),
        ("err_open.svg", vec!["element id=\"hook\"", "the outline is open"]),
        ("err_two_outers.dxf", vec!["2 disjoint outer loops", "LWPOLYLINE (handle", "CIRCLE (handle"]),
        ("err_two_outers.svg", vec!["2 disjoint outer loops", "id=\"left\"", "id=\"right\""]),
        ("err_island.dxf", vec!["lies inside the hole CIRCLE (handle", "island"]),
        ("err_island.svg", vec!["element id=\"island\" lies inside the hole element id=\"hole\" of the outer loop element id=\"plate\""]),
        ("err_empty.dxf", vec!["no outline in the drawing"]),
        ("err_empty.svg", vec!["no outline in the drawing"]),
        ("err_crossing.dxf", vec!["LWPOLYLINE (handle", "CIRCLE (handle", "cross or overlap"]),
        ("err_branch.dxf", vec!["three or more entities meet at (10, 0)", "LINE (handle"]),
        ("err_fit_spline.dxf", vec!["SPLINE (handle", "no control points"]),
    ] {
        let e = load_err(name);
        assert!(!e.contains('\n'), "one line: {e}");
        for w in want {
            assert!(e.contains(w), "{name}: '{w}' not in: {e}");
        }
    }
}

#[test]
fn an_outer_loop_that_crosses_itself_is_refused_naming_it() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("bowtie.svg");
    std::fs::write(
        &p,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="20mm" height="20mm" viewBox="0 0 20 20">
  <path id="bowtie" d="M 0 0 L 20 20 L 20 0 L 0 20 Z"/></svg>"#,
    )
    .unwrap();
    let e = Part::load(&p, Origin::Centroid).unwrap_err().to_string();
    assert!(
        e.contains("bowtie.svg") && e.contains("element id=\"bowtie\"") && e.contains("cross"),
        "{e}"
    );
}

#[test]
fn the_chord_tolerance_is_checked_and_bounds_the_vertex_count() {
    let coarse = load_with("slot_lwpolyline.dxf", Some(0.05), None).unwrap();
    let fine = load_with("slot_lwpolyline.dxf", Some(1e-4), None).unwrap();
    assert!(fine.vertices().len() > 10 * coarse.vertices().len());
    assert!(hausdorff(fine.vertices(), &exact_slot(1.0, 0.0)) <= 1e-4 * (1.0 + 1e-6) + 1e-5);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = load_with("slot_lwpolyline.dxf", Some(bad), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("chord tolerance") && e.contains("slot_lwpolyline.dxf"),
            "{e}"
        );
    }
    let e = load_with("slot_lwpolyline.dxf", Some(1e-12), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than 1000000 vertices"), "{e}");
}

#[test]
fn the_format_is_sniffed_when_the_extension_does_not_say() {
    let d = tempfile::tempdir().unwrap();
    for (from, to) in [("slot_lwpolyline.dxf", "a.txt"), ("slot_mm.svg", "b")] {
        let p = d.path().join(to);
        std::fs::copy(fixture(from), &p).unwrap();
        let a = Part::load(&p, Origin::Centroid).unwrap();
        assert_eq!(a.vertices(), load(from).vertices(), "{from} as {to}");
    }
}

#[test]
fn import_writes_the_part_file_the_drawing_reads_as() {
    let d = tempfile::tempdir().unwrap();
    for name in ["plate_holes.dxf", "slot_spline.dxf", "bezier.svg"] {
        let src = d.path().join(name);
        std::fs::copy(fixture(name), &src).unwrap();
        let o = formcage_bin().arg("import").arg(&src).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let json = src.with_extension("json");
        let line = String::from_utf8_lossy(&o.stdout);
        assert_eq!(line.lines().count(), 1, "{line}");
        let p = Part::load(&json, Origin::Centroid).unwrap();
        assert!(
            line.contains(&format!("{} vertices", p.vertices().len()))
                && line.contains("units mm")
                && line.contains(&json.display().to_string()),
            "{line}"
        );
        // The same f64s as reading the drawing itself, and only the part file was added.
        let q = Part::load(&src, Origin::Centroid).unwrap();
        assert_eq!(p.vertices(), q.vertices(), "{name}");
        assert_eq!(p.name(), q.name());
        let mut names: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(name.split('.').next().unwrap()))
            .collect();
        names.sort();
        assert_eq!(names.len(), 2, "{names:?}");
        if name == "plate_holes.dxf" {
            assert!(line.contains("4 holes ignored"), "{line}");
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(
                err.contains("warning:") && err.contains("inner loops ignored"),
                "{err}"
            );
        }
    }
    // --out, --chord-tol, --layer; a refusal is one line and writes nothing.
    let out = d.path().join("x.json");
    let o = formcage_bin()
        .args([
            "import",
            "--chord-tol",
            "0.5",
            "--layer",
            "OUTLINE",
            "--out",
        ])
        .arg(&out)
        .arg(fixture("plate_holes.dxf"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 holes ignored"));
    let o = formcage_bin()
        .args(["import", "--out"])
        .arg(d.path().join("e.json"))
        .arg(fixture("err_open.svg"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("err_open.svg") && err.contains("open"),
        "{err}"
    );
    assert!(!d.path().join("e.json").exists());
}

#[test]
fn surface_and_analyze_read_drawings_directly() {
    let d = tempfile::tempdir().unwrap();
    for (cmd, name) in [
        ("surface", "slot_lines_arcs.dxf"),
        ("analyze", "plate_holes.svg"),
    ] {
        let out = d.path().join(cmd);
        let o = formcage_bin()
            .args([cmd, "--object"])
            .arg(fixture(name))
            .args([
                "--fingers",
                "-14,9,-9,14",
                "--finger-radius",
                "1.5",
                "--nx",
                "64",
            ])
            .args(["--ntheta", "90", "--backend", "cpu", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{cmd} {name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let file = if cmd == "surface" {
            "surface.json"
        } else {
            "report.json"
        };
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(file)).unwrap()).unwrap();
        let part = if cmd == "surface" {
            &v["object"]
        } else {
            &v["part"]
        };
        assert_eq!(part["units"], "mm", "{v}");
        let n = part["vertices"].as_array().map(Vec::len).unwrap_or(0);
        assert!(n >= 8, "{cmd} {name}: {n} vertices");
    }
}
