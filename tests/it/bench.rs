//! The benchmark library: JSON field names, the table, the plot (written atomically).

use crate::common::*;
use formcage::bench::{self, BenchOptions};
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
