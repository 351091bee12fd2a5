//! `plan`: from a top-down image of a part to the gripper placement (docs/model.md
//! section 6), over `formcage::plan::run`.

use std::process::ExitCode;

use anyhow::{anyhow, Result};

use super::{default_out, open_evaluator};
use crate::args::PlanArgs;
use crate::print::print_warnings;
use crate::NOT_FOUND;
use formcage::plan::{self, PlanOptions, PlanRequest, Polarity};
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
                .ok()
                .filter(|v| (0.0..=255.0).contains(v))
                .ok_or_else(|| anyhow!("--threshold {t}: expected auto or a number in 0-255"))?,
        ),
    };
    let polarity = match a.polarity.as_str() {
        "auto" => None,
        p => Some(p.parse::<Polarity>()?),
    };
    let options = PlanOptions {
        threshold,
        polarity,
        simplify_px: a.simplify_px,
        fit_px: a.fit_px,
        nx: a.size.nx,
        ntheta: a.size.ntheta,
        ..Default::default()
    };
    let req = PlanRequest {
        image: a.image.clone(),
        px_mm: a.px_mm,
        homography: a.homography.clone(),
        gripper,
        part: a.part.clone(),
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
