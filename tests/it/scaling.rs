//! Inputs that were quadratic (or worse) in their size, each counted, not timed: the
//! operations at a modest size and at twice it must grow by well under the factor of 4
//! a quadratic algorithm gives. The issue's sizes are benches (benches/hardening.rs).

use std::f64::consts::FRAC_PI_2;

use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::refine::{along_vertex_lines, snap_to_cliffs};
use formcage::{Gripper, Origin, Part, Stroke};

/// A 100 mm square with each side drawn as `k` collinear points (4k vertices).
pub fn split_square(k: usize) -> Part {
    let corners = [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]];
    let mut v = Vec::with_capacity(4 * k);
    for i in 0..4 {
        let (a, b): ([f64; 2], [f64; 2]) = (corners[i], corners[(i + 1) % 4]);
        for j in 0..k {
            let t = j as f64 / k as f64;
            v.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
        }
    }
    Part::from_vertices(format!("square{k}"), "mm", &v, Origin::Centroid).unwrap()
}

/// Tree nodes tested by the cliff searches of one refinement round at the pose where a
/// side of the split square lies along a finger's line, a rounding error beside it (the
/// pose `analyze` hung at: every vertex of that side lies on the line).
fn cliff_search_nodes(k: usize) -> usize {
    let part = split_square(k);
    let gripper = Gripper::new([-10.0, 10.0, -10.0, 10.0], 0.0, Stroke::default()).unwrap();
    let ex = ExactEvaluator::new(&part, &gripper);
    let u = ex.from_pose(40.000000000000875, -FRAC_PI_2);
    let g = ex.g(u);
    let before = ex.stats().cost.nodes;
    let _ = snap_to_cliffs(&ex, u, g, 1e-4 * ex.rho);
    let _ = along_vertex_lines(&ex, u, g, 1e-6 * ex.rho, 1e-6 * ex.rho);
    ex.stats().cost.nodes - before
}

/// A side of 8,000 collinear points (32,000 vertices) did not finish `analyze` in 600 s:
/// each of the side's vertices on the finger's line was searched along, each search
/// evaluating G where every edge of the side is near the line. Straight-through vertices
/// have no cliff or kink of their own and are skipped, so the work grows as the cost of
/// one evaluation there, linearly.
#[test]
fn collinear_points_on_a_side_keep_the_cliff_searches_linear() {
    let (a, b) = (cliff_search_nodes(500), cliff_search_nodes(1000));
    assert!(a > 0, "no nodes tested");
    assert!(
        b < 3 * a,
        "doubling the points took {a} -> {b} node tests (quadratic: 4x)"
    );
}

/// A 10^6-vertex part gave a 69 MiB surface.json that `analyze --surface` refused (the
/// 64 MiB limit of the files people write): surface.json is read back within a limit
/// that follows the largest part it can hold, and a file beyond that is still refused.
#[test]
fn a_million_vertex_surface_json_is_read_back() {
    let d = tempfile::tempdir().unwrap();
    let n = 1_000_000;
    let mut s = String::from(r#"{"name": "big", "units": "mm", "vertices": ["#);
    for k in 0..n {
        let t = std::f64::consts::TAU * k as f64 / n as f64;
        let sep = if k + 1 < n { "," } else { "" };
        s += &format!("[{},{}]{sep}", 50.0 * t.cos(), 50.0 * t.sin());
    }
    s += "]}";
    let part = d.path().join("big.json");
    std::fs::write(&part, s).unwrap();
    let (surf, ana) = (d.path().join("s"), d.path().join("a"));
    let run = |args: &[&str]| {
        let o = crate::common::formcage_bin().args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[
        "surface",
        "--object",
        part.to_str().unwrap(),
        "--fingers=-10,10,-10,10",
        "--nx",
        "4",
        "--ntheta",
        "4",
        "--backend",
        "cpu",
        "--outputs",
        "npy,json",
        "--out",
        surf.to_str().unwrap(),
    ]);
    let json = surf.join("surface.json");
    assert!(std::fs::metadata(&json).unwrap().len() > formcage::input::MAX_TEXT_BYTES);
    run(&[
        "analyze",
        "--surface",
        surf.to_str().unwrap(),
        "--out",
        ana.to_str().unwrap(),
    ]);
    // Beyond the limit (a sparse file): refused before it is read.
    let f = std::fs::File::create(&json).unwrap();
    f.set_len(formcage::output::surface_json::MAX_SURFACE_JSON_BYTES + 1)
        .unwrap();
    let e = formcage::output::surface_json::SurfaceMeta::load(&json)
        .unwrap_err()
        .to_string();
    assert!(e.contains("limited to"), "{e}");
}
