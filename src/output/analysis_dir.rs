//! The analysis folder: report.json, the heightmap with cages, a pose picture per deepest
//! basin, the figures, and (when the surface was computed with the analysis) the surface
//! files, all staged into one [`AtomicDir`] and committed by the caller once. Nothing here
//! computes: the report and the surface are given.

use std::path::PathBuf;

use super::names::{self, POSE_PICTURES};
use super::{figures, pictures, png, AtomicDir};
use crate::analysis::{BasinReport, Report};
use crate::error::Result;
use crate::eval::{BackendInfo, Surface};
use crate::model::{Gripper, Part};

/// The pose on a basin's cage boundary used for its picture: the outline point farthest
/// (in x, rho theta) from the minimum, i.e. the most generous start the cage allows.
pub fn boundary_pose(b: &BasinReport, rho: f64) -> Option<(f64, f64)> {
    b.cage
        .outline
        .iter()
        .flatten()
        .max_by(|p, q| {
            let d = |p: &[f64; 2]| (p[0] - b.min.x).powi(2) + (rho * (p[1] - b.min.theta)).powi(2);
            d(p).total_cmp(&d(q))
        })
        .map(|p| (p[0], p[1]))
}

/// The report's cages and minima as a figure overlay.
pub fn overlay_of(report: &Report) -> figures::Overlay {
    let mut o = figures::Overlay::default();
    let mut seen = std::collections::HashSet::new();
    for (k, b) in report.basins.iter().enumerate() {
        if seen.insert(b.cage.id) {
            for l in &b.cage.outline {
                o.curves.push(l.iter().map(|p| (p[0], p[1])).collect());
                o.levels.push(b.capture_level);
            }
        }
        o.minima.push((b.min.x, b.min.theta));
        o.labels.push(format!("{}", k + 1));
    }
    o
}

/// The 3-D window around the deepest basin's cage: its bounding box widened by its own
/// size (at least 8 cells) either way. A cage that wraps theta keeps its unwrapped range
/// (the figure draws across the seam); one that takes the whole turn shows every angle.
pub fn bowl_view(surface: &Surface, b: &BasinReport) -> figures::View3d {
    let bb = &b.cage.bbox;
    let wx = (bb.x_max - bb.x_min).max(surface.axes.dx() * 8.0);
    let wt = (bb.theta_max - bb.theta_min).max(surface.axes.dtheta() * 8.0);
    let theta_deg =
        if bb.full_turn || bb.theta_max - bb.theta_min + 2.0 * wt >= std::f64::consts::TAU {
            None
        } else {
            Some((
                (bb.theta_min - wt).to_degrees(),
                (bb.theta_max + wt).to_degrees(),
            ))
        };
    figures::View3d {
        x: Some((bb.x_min - wx, bb.x_max + wx)),
        theta_deg,
    }
}

/// Stages the figures people read into `set` under `prefix` ("" or "before/"): the
/// surface with axes, colour bar, cages and minima; the 3-D render; the deepest bowl.
pub fn stage_figures(
    set: &mut AtomicDir,
    prefix: &str,
    surface: &Surface,
    part: &Part,
    report: &Report,
) -> Result<()> {
    let o = overlay_of(report);
    let title = format!("{}: G(x, theta)", part.name());
    let name = |n: &str| format!("{prefix}{n}");
    figures::surface_figure(
        surface,
        part.units(),
        &title,
        &o,
        figures::Dest::Staged(set, &name(names::FIGURE_PNG)),
    )?;
    for n in [names::FIGURE_3D_PNG, names::FIGURE_3D_SVG] {
        figures::surface_3d(
            surface,
            part.units(),
            &title,
            &o,
            figures::Dest::Staged(set, &name(n)),
        )?;
    }
    if let Some(b) = report.basins.first() {
        let t = format!("{}: the deepest basin's bowl and cage", part.name());
        figures::surface_3d_view(
            surface,
            part.units(),
            &t,
            &o,
            &bowl_view(surface, b),
            figures::Dest::Staged(set, &name(names::FIGURE_BOWL_PNG)),
        )?;
    }
    Ok(())
}

/// Stages a whole analysis folder under `prefix`: the surface files when `computed` gives
/// the backend and the evaluation time (a surface computed with the analysis), report.json,
/// the cages picture, the pose pictures and the figures. Pose pictures, figures and
/// verify's files of an earlier run that this one does not write are removed when the
/// set is committed.
pub fn stage_analysis(
    set: &mut AtomicDir,
    prefix: &str,
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    computed: Option<(&BackendInfo, f64)>,
    report: &Report,
) -> Result<Vec<PathBuf>> {
    let name = |n: &str| format!("{prefix}{n}");
    // verify's files of an earlier report go too, unless this run stages its own.
    set.replaces(prefix, |n| {
        names::is_pose_png(n) || n == names::FIGURE_BOWL_PNG || names::is_verify_file(n)
    });
    let mut files = Vec::new();
    if let Some((backend, evaluate_s)) = computed {
        files.extend(super::stage_surface(
            set,
            prefix,
            surface,
            part,
            gripper,
            backend,
            evaluate_s,
            super::Outputs::ALL,
        )?);
    }
    let cages = pictures::surface_with_cages(&png::colour_image(surface), surface, report);
    files.push(set.stage(&name(names::CAGES_PNG), |w| png::encode_png(&cages, w))?);
    let rho = part.radius();
    for (k, b) in report.basins.iter().take(POSE_PICTURES).enumerate() {
        let img = pictures::pose_picture(
            part,
            gripper,
            (b.min.x, b.min.theta),
            boundary_pose(b, rho),
            b.finger_tolerance.as_ref().and_then(|t| t.mm),
            360,
        );
        files.push(set.stage(&name(&names::pose_png(k + 1)), |w| png::encode_png(&img, w))?);
    }
    stage_figures(set, prefix, surface, part, report)?;
    for n in [
        names::FIGURE_PNG,
        names::FIGURE_3D_PNG,
        names::FIGURE_3D_SVG,
        names::FIGURE_BOWL_PNG,
    ] {
        if report.basins.is_empty() && n == names::FIGURE_BOWL_PNG {
            continue;
        }
        files.push(set.path_of(&name(n)));
    }
    // The index last: a reader that finds report.json finds everything it names.
    files.push(set.stage_index(&name(names::REPORT_JSON), |w| {
        serde_json::to_writer_pretty(&mut *w, report).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?);
    Ok(files)
}
