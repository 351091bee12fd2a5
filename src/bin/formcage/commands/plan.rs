//! `plan`: from a top-down image of a part to the gripper placement (docs/model.md
//! section 6), over `formcage::plan::run`.

use std::process::ExitCode;

use anyhow::{anyhow, Result};

use super::{default_out, open_evaluator};
use crate::args::PlanArgs;
use crate::print::print_warnings;
use crate::NOT_FOUND;
use formcage::jobs::{self, Style};
use formcage::plan::{self, PlanRequest};
use formcage::GpuOptions;

pub fn plan(a: PlanArgs) -> Result<ExitCode> {
    let gripper = a
        .gripper
        .spec()?
        .resolve("give the fingers with --fingers F1,F2,F3,F4 or a --gripper file")?;
    let threshold = match a.threshold.as_str() {
        "auto" => None,
        t => Some(
            t.parse::<f64>()
                .map_err(|_| anyhow!("--threshold {t}: expected auto or a number in 0-255"))?,
        ),
    };
    let options = jobs::plan_options(
        threshold,
        Some(a.polarity.as_str()),
        a.simplify_px,
        a.fit_px,
        a.size.nx,
        a.size.ntheta,
        a.verify,
        a.seed,
        Style::Flags,
    )?;
    let req = PlanRequest {
        image: a.image.clone(),
        px_mm: a.px_mm,
        homography: a.homography.clone(),
        gripper,
        part: a.part.clone(),
        drawing: a.read.options()?,
        options,
    };
    let stem = a
        .image
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    let out = a.out.clone().unwrap_or_else(|| default_out(&stem, "_plan"));
    let ev = open_evaluator(a.backend.backend, &GpuOptions::default())?;
    let o = plan::run(&req, &ev, &out)?;
    print_warnings(&ev);
    for w in &o.warnings {
        eprintln!("warning: {w}");
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&o.plan)?)?;
    }
    if let Some(v) = &o.plan.verify {
        eprintln!("{}", v.text());
    }
    match &o.plan.gripper {
        Some(g) => {
            eprintln!(
                "gripper at ({:.3}, {:.3}) mm, {:.2} deg (pixel {:.1}, {:.1}), opening {:.3} to \
                 {:.3} mm; wrote {}/",
                g.x_mm,
                g.y_mm,
                g.angle_deg,
                g.u_px,
                g.v_px,
                g.min_opening_mm,
                g.opening_mm,
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        None => {
            eprintln!(
                "no V-bottom in form closure for this gripper; try `formcage adjust` or \
                 `formcage design` (wrote {}/)",
                out.display()
            );
            Ok(ExitCode::from(NOT_FOUND))
        }
    }
}

/// `verify --plan DIR`: the plan folder's squeezes, verify.json into `out` (default DIR).
/// Exits 0 when the squeezes ran, as `verify` does; misses are reported, not failed.
pub fn verify_plan(dir: &std::path::Path, out: Option<&std::path::Path>, json: bool) -> Result<()> {
    let out = out.unwrap_or(dir);
    let mut set = formcage::output::AtomicDir::new(out)?;
    let t0 = std::time::Instant::now();
    let (_, report, check) =
        plan::verify::verify_dir(dir, None, &formcage::verify::EngineOptions::default())?;
    let text = serde_json::to_string_pretty(&report)?;
    set.stage(formcage::output::names::VERIFY_JSON, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })?;
    set.commit()?;
    if json {
        outln!("{text}")?;
    }
    eprintln!("{}", check.text());
    eprintln!(
        "{} squeeze(s) in {:.2} s; wrote {}/verify.json",
        check.squeezes,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
