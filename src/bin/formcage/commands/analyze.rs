//! `surface`, `analyze`, `verify` and `demo`: a surface and its analysis, checked in the
//! rigid-body engine when asked.

use anyhow::{bail, Context, Result};

use super::{default_out, open_evaluator};
use crate::args::{AnalyzeArgs, DemoArgs, SurfaceArgs, VerifyArgs};
use crate::print::{print_analysis, print_surface_summary, print_verify, print_warnings};
use crate::progress::Bar;
use formcage::jobs::{self, Style};
use formcage::pipeline::{self, SurfaceSource};
use formcage::verify::VerifyOptions;
use formcage::{Evaluator, GpuOptions, Origin};

pub fn surface(a: SurfaceArgs) -> Result<()> {
    // Parsed here, not by clap, so a bad list is one line and exit 1 like any bad input.
    let outputs = formcage::output::Outputs::parse(&a.outputs)
        .with_context(|| format!("--outputs {}", a.outputs))?;
    let (job, choice, gpu) = a.grid.job(a.part.load()?)?;
    let out = a.out.unwrap_or_else(|| default_out(job.part.name(), ""));
    let ev = open_evaluator(choice, &gpu)?;
    let run = pipeline::surface_job(&ev, &job.part, &job.gripper, &job.axes, &out, outputs)?;
    print_warnings(&ev);
    print_surface_summary(&job.part, &run, &out)
}

pub fn analyze(a: AnalyzeArgs) -> Result<()> {
    let plan = match a.verify {
        None => None,
        Some(n) => Some(VerifyPlan {
            opts: VerifyOptions {
                starts: jobs::at_least_one(n, "verify", Style::Flags)?,
                ..Default::default()
            },
            command: false,
        }),
    };
    analyze_and_verify(a, plan)
}

/// What `verify` adds to an analysis run.
struct VerifyPlan {
    opts: VerifyOptions,
    /// The `verify` command (its output is verify.json), not `analyze --verify`.
    command: bool,
}

/// `analyze`, and `verify` from analyze's flags.
fn analyze_and_verify(a: AnalyzeArgs, verify: Option<VerifyPlan>) -> Result<()> {
    let opts = jobs::analyze_options(a.dv, a.persistence, a.max_basins, Style::Flags)?;
    // Only a surface computed here needs an evaluator.
    let opened: Evaluator;
    let (job, source, ev) = match &a.surface {
        Some(dir) => {
            let (s, meta) = formcage::output::read_surface_dir(dir)?;
            let g = &a.part.gripper;
            if a.part.object.is_some()
                || a.part.read.given()
                || g.fingers.is_some()
                || g.gripper.is_some()
            {
                eprintln!("warning: --surface given: the part, gripper and grid come from {}/surface.json", dir.display());
            }
            let job = jobs::Job {
                part: meta.object,
                gripper: meta.gripper,
                axes: meta.axes,
            };
            (job, SurfaceSource::Reuse(s, Some(dir)), None)
        }
        None => {
            let (job, choice, gpu) = a.grid.job(a.part.load()?)?;
            opened = open_evaluator(choice, &gpu)?;
            (job, SurfaceSource::Evaluate(&opened), Some(&opened))
        }
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| default_out(job.part.name(), ""));
    let bar = Bar::new(a.json, "squeezes", false);
    let (run, checked) = pipeline::analyze_verify_job(
        &job.part,
        &job.gripper,
        &job.axes,
        source,
        &opts,
        verify.as_ref().map(|v| &v.opts),
        &|n, total| bar.set(n, total),
        &out,
    )?;
    bar.finish();
    if let Some(ev) = ev {
        print_warnings(ev);
    }
    match (checked, verify) {
        (Some(c), Some(v)) if v.command => print_verify(&c, &run.report, &out, a.json),
        (Some(c), _) => {
            print_analysis(&run, &out, a.json)?;
            eprint!("verify: {}", c.report.summary_text(&run.report));
            Ok(())
        }
        _ => print_analysis(&run, &out, a.json),
    }
}

pub fn verify(a: VerifyArgs) -> Result<()> {
    if a.analyze.verify.is_some() {
        bail!("--verify belongs to analyze; verify takes --starts N");
    }
    if let Some(dir) = &a.plan {
        return super::plan::verify_plan(dir, a.analyze.out.as_deref(), a.analyze.json);
    }
    let opts = jobs::verify_options(a.starts, a.seed, a.basins, Style::Flags)?;
    let plan = VerifyPlan {
        opts,
        command: true,
    };
    let Some(dir) = &a.report else {
        return analyze_and_verify(a.analyze, Some(plan));
    };
    let out = a.analyze.out.clone().unwrap_or_else(|| dir.clone());
    // Only a folder without its surface needs an evaluator (the report's grid, again).
    let ev = Evaluator::cpu();
    let bar = Bar::new(a.analyze.json, "squeezes", false);
    let (report, run, _) =
        pipeline::verify_report_job(&ev, dir, &plan.opts, &|n, t| bar.set(n, t), &out)?;
    bar.finish();
    print_verify(&run, &report, &out, a.analyze.json)
}

pub fn demo(a: DemoArgs) -> Result<()> {
    let (part, gripper) = pipeline::bundled_part(&a.part, Origin::Centroid)?;
    let (nx, nt) = pipeline::DEFAULT_GRID;
    let job = jobs::Inputs::new(part, gripper)?.on_grid(None, nx, nt)?;
    let (part, gripper, axes) = (&job.part, &job.gripper, &job.axes);
    let ev = open_evaluator(a.backend.backend, &GpuOptions::default())?;
    eprintln!(
        "demo: bundled part '{}' ({} vertices), fingers {:?}",
        part.name(),
        part.vertices().len(),
        gripper.fingers()
    );
    let opts = formcage::analysis::AnalyzeOptions::default();
    // The demo checks its own report in the rigid-body engine too.
    let vopts = formcage::verify::VerifyOptions::default();
    let bar = Bar::new(false, "squeezes", false);
    let (run, checked) = pipeline::analyze_verify_job(
        part,
        gripper,
        axes,
        SurfaceSource::Evaluate(&ev),
        &opts,
        Some(&vopts),
        &|n, t| bar.set(n, t),
        &a.out,
    )?;
    bar.finish();
    print_warnings(&ev);
    if let Some(b) = &run.backend {
        eprintln!(
            "surface: {} x {} on {:?}{} in {:.3} s",
            axes.nx(),
            axes.ntheta(),
            b.backend,
            b.adapter
                .as_deref()
                .map(|a| format!(" ({a})"))
                .unwrap_or_default(),
            run.evaluate_s
        );
        if let Some(n) = &b.note {
            eprintln!("note: {n}");
        }
    }
    print_analysis(&run, &a.out, false)?;
    if let Some(c) = checked {
        out!(
            "verify (rigid-body squeezes):\n{}",
            c.report.summary_text(&run.report)
        )?;
    }
    outln!(
        "files in {}/ (open surface_cages.png, pose_1.png and verify.png first)",
        a.out.display()
    )?;
    Ok(())
}
