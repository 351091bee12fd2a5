//! The benchmark's vertex-count axis (`formcage::bench::run_vertices`): the CPU evaluator
//! on convex39 and on regular and jagged n-gons, beside the store floor and the
//! edge-scatter peer measured in the same run, as a Markdown table (BENCHMARKS.md).
//!
//! `cargo run --release --example vertex_bench -- [--large] [--json PATH]`: 1,000 and
//! 10,000 vertices at 512 x 720 and 2048^2; `--large` adds 100,000 vertices and 4096^2
//! (minutes on a 2-core machine).
use formcage::bench::{run_vertices, vertex_table, VertexOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let large = args.iter().any(|a| a == "--large");
    let json = args
        .iter()
        .position(|a| a == "--json")
        .map(|k| args[k + 1].clone());
    let mut opts = VertexOptions {
        counts: vec![1000, 10_000],
        grids: vec![(512, 720), (2048, 2048)],
        reps: 3,
        peer_budget_s: 20.0,
    };
    if large {
        opts.counts.push(100_000);
        opts.grids.push((4096, 4096));
    }
    let results = run_vertices(&opts).unwrap();
    print!("{}", vertex_table(&results));
    if let Some(path) = json {
        std::fs::write(path, serde_json::to_string_pretty(&results).unwrap()).unwrap();
    }
}
