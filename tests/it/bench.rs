//! The benchmark library: JSON field names, the table, the plot (written atomically); the
//! vertex axis and its edge-scatter peer against the reference.

use crate::common::*;
use formcage::bench::{self, BenchOptions};
use formcage::model::shapes;
use formcage::{Backend, GpuOptions};

#[test]
fn small_bench_reports_and_plots() {
    let mut rng = Rng(11);
    let (part, g) = random_case(&mut rng, 12, 1.0, 10.0, 0.0);
    let opts = BenchOptions {
        sizes: vec![64, 128],
        backends: vec![Backend::Reference, Backend::Cpu, Backend::Gpu],
        quick: true,
        part,
        gripper: g,
        gpu: GpuOptions::default(),
    };
    let r = bench::run(&opts).unwrap();
    assert!(
        r.results
            .iter()
            .filter(|x| x.backend == Backend::Cpu)
            .count()
            == 2
    );
    assert!(
        r.results
            .iter()
            .filter(|x| x.backend == Backend::Reference)
            .count()
            == 2
    );
    let v: serde_json::Value = serde_json::to_value(&r).unwrap();
    let obj = v.as_object().unwrap();
    assert_eq!(obj.keys().collect::<Vec<_>>(), ["results", "store_floor"]);
    // One store floor per grid size, measured in the run, named in the table.
    let floors: Vec<usize> = r.store_floor.iter().map(|f| f.nx).collect();
    assert_eq!(floors, [64, 128]);
    let floor = v["store_floor"][1].as_object().unwrap();
    let mut keys: Vec<&str> = floor.keys().map(|k| k.as_str()).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "ntheta",
            "nx",
            "reused_secs",
            "reused_values_per_s",
            "secs",
            "values_per_s"
        ]
    );
    for f in &r.store_floor {
        assert!(f.values_per_s > 0.0 && f.secs > 0.0, "{f:?}");
        assert!(f.reused_values_per_s > 0.0 && f.reused_secs > 0.0, "{f:?}");
    }
    let first = v["results"][0].as_object().unwrap();
    let mut keys: Vec<&str> = first.keys().map(|k| k.as_str()).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "adapter",
            "backend",
            "kernel_s",
            "ntheta",
            "nx",
            "points_per_s",
            "reused_points_per_s",
            "reused_s",
            "total_s",
            "transfer_s"
        ]
    );
    for x in &r.results {
        assert!(x.points_per_s > 0.0 && x.total_s > 0.0, "{x:?}");
        // Every backend but the reference is also timed into a reused buffer.
        match x.backend {
            Backend::Reference => assert!(x.reused_s.is_none(), "{x:?}"),
            _ => assert!(
                x.reused_s.is_some_and(|t| t > 0.0)
                    && x.reused_points_per_s == x.reused_s.map(|t| (x.nx * x.ntheta) as f64 / t),
                "{x:?}"
            ),
        }
    }
    let table = r.table();
    assert!(
        table.contains("cpu") && table.contains("128x128"),
        "{table}"
    );
    assert!(
        table.contains("store floor      128x128") && table.contains("of it"),
        "{table}"
    );
    assert!(
        table.contains("reused pts/s") && table.contains("cpu into a reused buffer = "),
        "{table}"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.png");
    r.write_plot(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    // Nothing but the plot is left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn backend_names_parse_and_unknown_ones_are_refused() {
    // The JSON name of a result's backend is its command-line name.
    for b in [Backend::Reference, Backend::Cpu, Backend::Gpu] {
        let name = serde_json::to_value(b).unwrap();
        assert_eq!(name.as_str().unwrap(), b.to_string());
        assert_eq!(b.to_string().parse::<Backend>().unwrap(), b);
    }
    assert_eq!("GPU".parse::<Backend>().unwrap(), Backend::Gpu);
    let e = "tpu".parse::<Backend>().unwrap_err().to_string();
    assert!(
        e.contains("unknown backend 'tpu'") && e.contains("reference, cpu or gpu"),
        "{e}"
    );
}

#[test]
fn a_backend_listed_twice_runs_once() {
    let mut rng = Rng(13);
    let (part, g) = random_case(&mut rng, 6, 1.0, 1.0, 0.0);
    let opts = BenchOptions {
        sizes: vec![32],
        backends: vec![Backend::Cpu, Backend::Cpu],
        quick: true,
        part,
        gripper: g,
        gpu: GpuOptions::default(),
    };
    let r = bench::run(&opts).unwrap();
    assert_eq!(r.results.len(), 1);
    assert_eq!(r.results[0].backend, Backend::Cpu);
}

/// The edge-scatter peer of the vertex axis computes G: against the f64 reference on
/// random convex and concave parts and on regular and jagged 1,000-gons (point fingers),
/// with the tolerance of the evaluators' comparisons.
#[test]
fn edge_scatter_matches_the_reference() {
    let g39 = formcage::pipeline::bundled_part("convex39", formcage::Origin::Centroid)
        .unwrap()
        .1;
    let mut cases = Vec::new();
    let mut rng = Rng(17);
    for k in 0..6 {
        cases.push(random_case(
            &mut rng,
            5 + 7 * k,
            0.2 + 0.15 * k as f64,
            10.0,
            0.0,
        ));
    }
    for part in [shapes::regular(1000, 40.0), shapes::jagged(1000, 40.0)] {
        cases.push((part, g39.clone()));
    }
    for (part, g) in &cases {
        let (lo, hi) = formcage::pipeline::default_x_range(part, g);
        let axes = formcage::GridAxes::new(lo, hi, 64, 24).unwrap();
        let s = formcage::Surface {
            axes,
            data: bench::edge_scatter(part, g, &axes),
        };
        let bad = compare(part, g, &s);
        assert!(bad.is_empty(), "{}: {}", part.name(), bad.join("\n"));
        assert!(s.escape_cells() > 0 && s.escape_cells() < s.data.len());
    }
}

/// The vertex axis: one result per (part, grid), convex39 first, the table naming each.
#[test]
fn vertex_axis_reports_every_part() {
    let opts = bench::VertexOptions {
        counts: vec![100],
        grids: vec![(48, 16)],
        reps: 1,
        peer_budget_s: 10.0,
    };
    let r = bench::run_vertices(&opts).unwrap();
    let vertices: Vec<usize> = r.iter().map(|x| x.vertices).collect();
    assert_eq!(vertices, [39, 100, 100]);
    for x in &r {
        assert!(x.eval_s > 0.0 && x.floor_s > 0.0, "{x:?}");
        assert!(x.scatter_s.is_some() && x.escape_mismatches == 0, "{x:?}");
        assert!(x.max_diff < 1e-5, "{x:?}");
    }
    let table = bench::vertex_table(&r);
    assert_eq!(table.lines().count(), 2 + r.len(), "{table}");
    assert!(table.contains("48x16"), "{table}");
}

/// `formcage bench --vertices`: the results as JSON on stdout, the table on stderr; a
/// malformed `--grids` is one line naming it.
#[test]
fn bench_vertices_through_the_binary() {
    let o = formcage_bin()
        .args([
            "bench",
            "--vertices",
            "60",
            "--grids",
            "40x8",
            "--quick",
            "--json",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let parts: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["part"].as_str().unwrap())
        .collect();
    assert_eq!(parts.len(), 3, "{parts:?}");
    assert!(err.contains("| 40x8 |"), "{err}");
    let o = formcage_bin()
        .args(["bench", "--vertices", "60", "--grids", "40"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.lines().count() == 1, "{err}");
    assert!(err.contains("--grids: '40'"), "{err}");
}
