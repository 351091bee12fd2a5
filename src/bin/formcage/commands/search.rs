//! `adjust` and `design`: searches for a finger placement; status NOT_FOUND when there is
//! none.

use std::process::ExitCode;

use anyhow::{bail, Result};

use super::{default_out, open_evaluator};
use crate::args::{parse_bounds, AdjustArgs, DesignArgs};
use crate::print::print_warnings;
use crate::NOT_FOUND;
use formcage::{jobs, GpuOptions, GridAxes, Origin, Stroke};

pub fn adjust(a: AdjustArgs) -> Result<ExitCode> {
    use formcage::design::adjust;
    let (part, gripper) = a.part.load()?;
    let limits = a.limits.limits()?;
    if let Some(d) = a.dl {
        if !(d.is_finite() && d > 0.0) {
            bail!("--dl {d} must be a positive number");
        }
    }
    GridAxes::new(0.0, 1.0, a.grid.nx, a.grid.ntheta)?;
    formcage::output::figures::check_grid(a.grid.nx, a.grid.ntheta)?;
    let opts = adjust::AdjustOptions {
        dl: a.dl,
        max_steps: a.max_steps,
        limits,
        nx: a.grid.nx,
        ntheta: a.grid.ntheta,
    };
    let out = a.out.unwrap_or_else(|| default_out(part.name(), "-adjust"));
    // One evaluator for every step.
    let ev = open_evaluator(a.backend.backend, &GpuOptions::default())?;
    let (rep, written) = adjust::run(&ev, &part, &gripper, &opts, &out)?;
    print_warnings(&ev);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&rep)?)?;
    }
    let brief = |b: &Option<adjust::BasinBrief>| match b {
        Some(b) => format!(
            "{} bottom, form closure {}, depth {:.4}",
            b.bottom.name(),
            if b.form_closure { "yes" } else { "no" },
            b.depth
        ),
        None => "no basin".into(),
    };
    let mut msg = format!(
        "adjust {}: start fingers {:?}: {}\n",
        part.name(),
        gripper.fingers(),
        brief(&rep.initial)
    );
    for s in &rep.steps {
        msg += &format!(
            "  step {}: opening {:.4}, plate distance {:.4}, fingers [{:.4}, {:.4}, {:.4}, {:.4}]: {}\n",
            s.step, s.opening, s.plate_distance, s.fingers[0], s.fingers[1], s.fingers[2], s.fingers[3], brief(&s.deepest)
        );
    }
    msg += &format!("outcome: {}\n", rep.outcome);
    let last = rep.steps.last().and_then(|s| s.deepest.as_ref());
    if let Some(t) = last
        .or(rep.initial.as_ref())
        .and_then(|b| b.finger_tolerance.as_ref())
    {
        msg += &format!("the grasp it ends with: {}\n", t.summary());
    }
    if a.json {
        eprint!("{msg}");
    } else {
        out!("{msg}")?;
    }
    eprintln!("wrote {}/ ({} files)", out.display(), written.len());
    Ok(if rep.result.is_some() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(NOT_FOUND)
    })
}

pub fn design(a: DesignArgs) -> Result<ExitCode> {
    use formcage::design::run::{self, DesignRequest};
    let read = a.read.options()?;
    let mut parts = Vec::with_capacity(a.objects.len());
    for p in &a.objects {
        let (part, warnings) = jobs::load_part(p, Origin::Centroid, &read)?;
        for w in warnings {
            eprintln!("warning: {w}");
        }
        parts.push(part);
    }
    let req = DesignRequest {
        spacing: a
            .spacing
            .as_deref()
            .map(|s| parse_bounds(s, "--spacing"))
            .transpose()?,
        offset: a
            .offset
            .as_deref()
            .map(|s| parse_bounds(s, "--offset"))
            .transpose()?,
        step: a.step,
        independent_plates: a.independent_plates,
        finger_radius: a.finger_radius,
        stroke: a
            .stroke
            .as_deref()
            .map(Stroke::parse)
            .transpose()?
            .unwrap_or_default(),
        limits: a.limits.limits()?,
        nx: a.grid.nx,
        ntheta: a.grid.ntheta,
        finger_tolerance: a.finger_tolerance,
    };
    // Refuse a bad request before opening a device.
    run::options(&parts, &req)?;
    // One evaluator for the search and the chosen placement's analyses.
    let ev = open_evaluator(a.backend.backend, &GpuOptions::default())?;
    let done = run::run(&ev, &parts, &req, &a.out)?;
    print_warnings(&ev);
    let rep = &done.report;
    let mut msg = format!(
        "design: {} part(s), {} placements evaluated on {:?} in {:.2} s\n{}\n",
        parts.len(),
        rep.evaluated,
        rep.backend.backend,
        done.seconds,
        rep.message
    );
    if rep.best().is_some() {
        msg += &rep.table(10);
        for c in &done.chosen {
            msg += &chosen_line(c);
        }
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(rep)?)?;
        eprint!("{msg}");
    } else {
        out!("{msg}")?;
    }
    eprintln!("wrote {}/ ({} files)", a.out.display(), done.files.len());
    Ok(if rep.found {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(NOT_FOUND)
    })
}

/// One line per part of the chosen placement: its grasp on the finer grid (or the
/// deepest basin where it has none) and the grasp's finger tolerance.
fn chosen_line(c: &formcage::design::run::ChosenPart) -> String {
    let (what, b) = match (&c.grasp, &c.deepest) {
        (Some(g), _) => ("grasp", Some(g)),
        (None, d) => ("deepest basin", d.as_ref()),
    };
    let tolerance = b
        .and_then(|b| b.finger_tolerance.as_ref())
        .map(|t| format!("; {}", t.summary()))
        .unwrap_or_default();
    format!(
        "  {}: {what} {} (form closure {}), depth {:.5}{tolerance}; pictures in {}/\n",
        c.part,
        b.map(|b| b.bottom.name()).unwrap_or("none"),
        b.map(|b| if b.form_closure { "yes" } else { "no" })
            .unwrap_or("-"),
        b.map(|b| b.depth).unwrap_or(0.0),
        c.dir.display()
    )
}
