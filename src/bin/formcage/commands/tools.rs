//! `bench`, `batch`, `import` and `parts`.

use anyhow::{bail, Context, Result};

use super::open_evaluator;
use crate::args::{BatchArgs, BenchArgs, ImportArgs};
use crate::print::print_warnings;
use crate::progress::JobProgress;
use formcage::pipeline;
use formcage::{GpuOptions, Origin, Part};

pub fn parts() -> Result<()> {
    for (name, pj, _) in pipeline::bundled::PARTS {
        let desc = serde_json::from_str::<serde_json::Value>(pj)
            .ok()
            .and_then(|v| v["description"].as_str().map(String::from))
            .unwrap_or_default();
        outln!("{name:<10} {desc}")?;
    }
    Ok(())
}

pub fn bench(a: BenchArgs) -> Result<()> {
    if let Some(counts) = &a.vertices {
        return bench_vertices(counts, &a);
    }
    let (part, gripper) = pipeline::bundled_part(&a.part, Origin::Centroid)?;
    let sizes = match &a.sizes {
        Some(s) => s
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&n| n >= 2)
                    .with_context(|| format!("--sizes: '{t}' is not a grid size >= 2"))
            })
            .collect::<Result<Vec<_>>>()?,
        None => vec![],
    };
    let opts = formcage::bench::BenchOptions {
        sizes,
        backends: a.backend,
        quick: a.quick,
        part,
        gripper,
        gpu: GpuOptions {
            adapter: a.adapter.clone(),
            // The bench opens `gpu` as exactly that: any adapter, software included.
            allow_software: true,
            max_tile_cells: None,
        },
    };
    let report = formcage::bench::run(&opts)?;
    if let Some(dir) = a.plot.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    report.write_plot(&a.plot)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
        eprint!("{}", report.table());
    } else {
        out!("{}", report.table())?;
    }
    eprintln!("plot: {}", a.plot.display());
    Ok(())
}

/// The vertex-count axis: the table, or its results as JSON with `--json`.
fn bench_vertices(counts: &[usize], a: &BenchArgs) -> Result<()> {
    let grids = a
        .grids
        .split(',')
        .map(|t| {
            t.trim()
                .split_once('x')
                .and_then(|(x, y)| Some((x.parse::<usize>().ok()?, y.parse::<usize>().ok()?)))
                .filter(|&(x, y)| x >= 2 && y >= 1)
                .with_context(|| format!("--grids: '{t}' is not NXxNTHETA"))
        })
        .collect::<Result<Vec<_>>>()?;
    let opts = formcage::bench::VertexOptions {
        counts: counts.to_vec(),
        grids,
        reps: if a.quick { 1 } else { 3 },
        peer_budget_s: if a.quick { 2.0 } else { 20.0 },
    };
    let results = formcage::bench::run_vertices(&opts)?;
    let table = formcage::bench::vertex_table(&results);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&results)?)?;
        eprint!("{table}");
    } else {
        out!("{table}")?;
    }
    Ok(())
}

pub fn batch(a: BatchArgs) -> Result<()> {
    let manifest = formcage::batch::Manifest::load(&a.manifest)?;
    let shard = match &a.shard {
        Some(s) => formcage::batch::Shard::parse(s).context("--shard")?,
        None => formcage::batch::Shard::ALL,
    };
    // One evaluator for every job of the run.
    let ev = open_evaluator(manifest.backend(), &GpuOptions::default())?;
    let mut progress = JobProgress::new(a.quiet);
    let report = formcage::batch::run(&ev, &manifest, shard, &mut |e| progress.event(e));
    progress.finish();
    print_warnings(&ev);
    let report = report?;
    eprintln!(
        "batch: {} done, {} already complete, {} failed; summary in {}",
        report.done.len(),
        report.skipped.len(),
        report.failed.len(),
        manifest.out.join("index.html").display()
    );
    if !report.failed.is_empty() {
        for (k, e) in &report.failed {
            eprintln!("  failed: {k}: {e}");
        }
        bail!(
            "{} of {} jobs failed",
            report.failed.len(),
            report.done.len() + report.skipped.len() + report.failed.len()
        );
    }
    Ok(())
}

pub fn import(a: ImportArgs) -> Result<()> {
    use formcage::model::cad;
    let opts = a.read.options()?;
    if a.all {
        return import_all(&a, &opts);
    }
    let out = match a.out {
        Some(o) => o,
        None => {
            let o = a.drawing.with_extension("json");
            if o == a.drawing {
                bail!(
                    "{} already ends in .json; give the drawing (.dxf, .svg) or --out",
                    a.drawing.display()
                );
            }
            o
        }
    };
    let outline = cad::load_outline(&a.drawing, &opts)?;
    // The polygon written is one the other commands accept.
    let part = Part::from_outline(&outline, &a.drawing, Origin::File)?;
    for w in part.warnings() {
        eprintln!("warning: {}: {w}", a.drawing.display());
    }
    let text = cad::part_json(&outline, &a.drawing);
    formcage::output::write_atomic(&out, |w| w.write_all(text.as_bytes()))?;
    outln!(
        "{}: {}, {} vertices, units {}, chord tolerance {:.3e}, {} hole{} ignored -> {}",
        a.drawing.display(),
        outline.entity,
        part.vertices().len(),
        outline.units,
        outline.chord_tol,
        outline.ignored.len(),
        if outline.ignored.len() == 1 { "" } else { "s" },
        out.display()
    )
}

/// `import --all`: one part file per outer loop, all checked first and then written
/// together into one folder (all or none of them appear).
fn import_all(a: &ImportArgs, opts: &formcage::model::cad::ImportOptions) -> Result<()> {
    use formcage::model::cad;
    use formcage::output::names::unique_components;
    let dir = match &a.out {
        Some(o) => o.clone(),
        None => {
            let o = a.drawing.with_extension("");
            if o == a.drawing {
                bail!(
                    "{} has no extension to drop for the folder; give --out DIR",
                    a.drawing.display()
                );
            }
            o
        }
    };
    let outlines = cad::load_outlines(&a.drawing, opts)?;
    let mut parts = Vec::with_capacity(outlines.len());
    for o in &outlines {
        let part = Part::from_outline(o, &a.drawing, Origin::File)?;
        for w in part.warnings() {
            eprintln!("warning: {}: {}: {w}", a.drawing.display(), o.name);
        }
        parts.push(part);
    }
    let names = unique_components(outlines.iter().map(|o| o.name.as_str()));
    let mut set = formcage::output::AtomicDir::new(&dir)?;
    for (o, name) in outlines.iter().zip(&names) {
        let text = cad::part_json(o, &a.drawing);
        set.stage(&format!("{name}.json"), |w| w.write_all(text.as_bytes()))?;
    }
    set.commit()?;
    for ((o, name), part) in outlines.iter().zip(&names).zip(&parts) {
        outln!(
            "{}: {}, {} vertices, units {} -> {}",
            a.drawing.display(),
            o.entity,
            part.vertices().len(),
            o.units,
            dir.join(format!("{name}.json")).display()
        )?;
    }
    outln!(
        "{}: {} part{} -> {}/",
        a.drawing.display(),
        outlines.len(),
        if outlines.len() == 1 { "" } else { "s" },
        dir.display()
    )
}
