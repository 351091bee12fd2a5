//! What the commands print: summaries on stdout (or stderr with `--json`, whose record goes
//! to stdout), warnings and file lists on stderr.

use std::path::Path;

use anyhow::Result;

use formcage::pipeline;
use formcage::{Evaluator, Part};

/// Prints the evaluator's warnings not printed yet (the library prints nothing).
pub fn print_warnings(ev: &Evaluator) {
    for w in ev.take_warnings() {
        eprintln!("warning: {w}");
    }
}

/// `surface`'s summary (stderr) and the files written (stdout).
pub fn print_surface_summary(part: &Part, run: &pipeline::SurfaceRun, out: &Path) -> Result<()> {
    let s = &run.surface;
    let (range, escapes) = s.range_and_escapes();
    let range = range
        .map(|(a, b)| format!("G from {a:.4} to {b:.4} {}", part.units()))
        .unwrap_or_else(|| "every cell is escape".into());
    let pts = s.axes.cells() as f64;
    eprintln!(
        "{}: {} x {} grid (x {:.3}..{:.3} {}, theta over one turn) on {:?}{} in {:.3} s ({:.1} M points/s); {}; {} escape cells",
        part.name(),
        s.axes.nx(),
        s.axes.ntheta(),
        s.axes.x_min(),
        s.axes.x_max(),
        part.units(),
        run.backend.backend,
        run.backend.adapter.as_deref().map(|a| format!(" ({a})")).unwrap_or_default(),
        run.evaluate_s,
        pts / run.evaluate_s.max(1e-9) / 1e6,
        range,
        escapes,
    );
    if let Some(n) = &run.backend.note {
        eprintln!("note: {n}");
    }
    outln!("wrote {}/", out.display())?;
    for f in &run.files {
        outln!("  {}", f.file_name().unwrap().to_string_lossy())?;
    }
    Ok(())
}

/// An analysis's summary and the files written.
pub fn print_analysis(run: &pipeline::AnalyzeRun, out: &Path, json: bool) -> Result<()> {
    let summary = run.report.summary();
    if json {
        outln!("{}", serde_json::to_string_pretty(&run.report)?)?;
        eprint!("{summary}");
    } else {
        out!("{summary}")?;
    }
    eprintln!(
        "analysis took {:.3} s; wrote {}/",
        run.analyze_s,
        out.display()
    );
    for f in &run.files {
        eprintln!("  {}", f.file_name().unwrap().to_string_lossy());
    }
    Ok(())
}

/// A verification's summary and the files written.
pub fn print_verify(
    run: &formcage::verify::VerifyRun,
    report: &formcage::analysis::Report,
    out: &Path,
    json: bool,
) -> Result<()> {
    let text = run.report.summary_text(report);
    if json {
        outln!("{}", serde_json::to_string_pretty(&run.report)?)?;
        eprint!("{text}");
    } else {
        out!("{text}")?;
    }
    eprintln!(
        "{} squeezes in {:.2} s on {} threads; wrote {}/",
        run.starts.len(),
        run.squeeze_s,
        rayon::current_num_threads(),
        out.display()
    );
    use formcage::output::names;
    for n in [
        names::VERIFY_JSON,
        names::VERIFY_PNG,
        names::VERIFY_ANIMATION_PNG,
    ] {
        eprintln!("  {n}");
    }
    Ok(())
}
