//! The benchmark library: JSON field names, the table, the plot (written atomically).

mod common;

use common::*;
use formcage::bench::{self, BenchOptions};
use formcage::eval::gpu::GpuOptions;

#[test]
fn small_bench_reports_and_plots() {
    let mut rng = Rng(11);
    let part = star(&mut rng, 12, 1.0, 10.0);
    let g = random_gripper(&mut rng, 10.0, 0.0);
    let opts = BenchOptions {
        sizes: vec![64, 128],
        backends: vec!["reference".into(), "cpu".into(), "gpu".into()],
        quick: true,
        part,
        gripper: g,
        gpu: GpuOptions::default(),
    };
    let r = bench::run(&opts).unwrap();
    assert!(r.results.iter().filter(|x| x.backend == "cpu").count() == 2);
    assert!(
        r.results
            .iter()
            .filter(|x| x.backend == "reference")
            .count()
            == 2
    );
    let v: serde_json::Value = serde_json::to_value(&r).unwrap();
    let obj = v.as_object().unwrap();
    assert_eq!(obj.keys().collect::<Vec<_>>(), ["results"]);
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
            "total_s",
            "transfer_s"
        ]
    );
    for x in &r.results {
        assert!(x.points_per_s > 0.0 && x.total_s > 0.0, "{x:?}");
    }
    let table = r.table();
    assert!(
        table.contains("cpu") && table.contains("128x128"),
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
fn unknown_backend_is_an_error() {
    let mut rng = Rng(12);
    let part = star(&mut rng, 6, 1.0, 1.0);
    let g = random_gripper(&mut rng, 1.0, 0.0);
    let opts = BenchOptions {
        sizes: vec![32],
        backends: vec!["tpu".into()],
        quick: true,
        part,
        gripper: g,
        gpu: GpuOptions::default(),
    };
    assert!(bench::run(&opts).is_err());
}
