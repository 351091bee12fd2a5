//! The jobs the CLI and the batch runner share: load the inputs, evaluate a surface with the
//! run's [`Evaluator`], write a surface folder. The binary only parses flags and prints.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::eval::{BackendInfo, Evaluator, Surface};
use crate::model::{GridAxes, Gripper, Part};
use crate::output;

/// The default x range: wide enough that the first and last columns are escape (every
/// finger line misses the part at any angle), with a 5 % margin.
pub fn default_x_range(part: &Part, gripper: &Gripper) -> (f64, f64) {
    let reach = (part.radius() + gripper.finger_radius()) * 1.05;
    let lo = gripper
        .fingers()
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let hi = gripper
        .fingers()
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    (lo - reach, hi + reach)
}

/// Evaluates a surface with the run's evaluator; returns it, what computed it, and the
/// seconds the evaluation took (the evaluator's setup is not in them: it is
/// `backend.setup_s`, paid once when the evaluator was opened).
pub fn evaluate_timed(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
) -> Result<(Surface, BackendInfo, f64)> {
    let t0 = Instant::now();
    let (surface, info) = ev.evaluate(part, gripper, axes)?;
    Ok((surface, info, t0.elapsed().as_secs_f64()))
}

/// A surface computed and written: what the CLI reports.
#[derive(Debug)]
pub struct SurfaceRun {
    pub surface: Surface,
    pub backend: BackendInfo,
    pub evaluate_s: f64,
    pub files: Vec<PathBuf>,
}

/// Evaluates and writes a surface folder.
pub fn surface_job(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    out: &Path,
) -> Result<SurfaceRun> {
    let (surface, backend, evaluate_s) = evaluate_timed(ev, part, gripper, axes)?;
    let files = output::write_surface_dir(out, &surface, part, gripper, &backend, evaluate_s)?;
    Ok(SurfaceRun {
        surface,
        backend,
        evaluate_s,
        files,
    })
}

/// The bundled example parts and grippers (compiled in, so `demo` runs from anywhere).
pub mod bundled {
    pub const PARTS: &[(&str, &str, &str)] = &[
        (
            "triangle",
            include_str!("../assets/parts/triangle.json"),
            include_str!("../assets/grippers/triangle.toml"),
        ),
        (
            "five_edge",
            include_str!("../assets/parts/five_edge.json"),
            include_str!("../assets/grippers/five_edge.toml"),
        ),
        (
            "convex39",
            include_str!("../assets/parts/convex39.json"),
            include_str!("../assets/grippers/convex39.toml"),
        ),
        (
            "concave",
            include_str!("../assets/parts/concave.json"),
            include_str!("../assets/grippers/concave.toml"),
        ),
        (
            "rectangle",
            include_str!("../assets/parts/rectangle.json"),
            include_str!("../assets/grippers/rectangle.toml"),
        ),
    ];
}

/// A bundled part and its gripper by name.
pub fn bundled_part(name: &str, origin: crate::Origin) -> Result<(Part, Gripper)> {
    let (_, pj, gt) = bundled::PARTS
        .iter()
        .find(|p| p.0 == name)
        .ok_or_else(|| Error::Invalid(format!("no bundled part named '{name}'")))?;
    let part = Part::parse(pj, Path::new(&format!("assets/parts/{name}.json")), origin)?;
    let gripper = Gripper::parse_toml(gt, Path::new(&format!("assets/grippers/{name}.toml")))?;
    Ok((part, gripper))
}

/// The files of an analysis folder beside the surface files.
pub const REPORT_JSON: &str = "report.json";
pub const CAGES_PNG: &str = "surface_cages.png";

/// How many of the deepest basins get a pose picture.
pub const POSE_PICTURES: usize = 3;

/// A surface analysed and written.
#[derive(Debug)]
pub struct AnalyzeRun {
    pub surface: Surface,
    pub backend: Option<BackendInfo>,
    pub evaluate_s: f64,
    pub analyze_s: f64,
    pub report: crate::analysis::Report,
    pub files: Vec<PathBuf>,
}

/// The pose on a basin's cage boundary used for its picture: the outline point farthest
/// (in x, rho theta) from the minimum, i.e. the most generous start the cage allows.
pub fn boundary_pose(b: &crate::analysis::BasinReport, rho: f64) -> Option<(f64, f64)> {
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

/// The figure files of an analysis folder.
pub const FIGURE_PNG: &str = "figure_surface.png";
pub const FIGURE_3D_PNG: &str = "figure_3d.png";
pub const FIGURE_BOWL_PNG: &str = "figure_bowl.png";
pub const FIGURE_3D_SVG: &str = "figure_3d.svg";

/// The report's cages and minima as a figure overlay.
pub fn overlay_of(report: &crate::analysis::Report) -> output::figures::Overlay {
    let mut o = output::figures::Overlay::default();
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

/// Writes the figures people read: the surface with axes, colour bar, cages and minima;
/// the 3-D render of the whole surface; and a close-up of the deepest basin's bowl.
pub fn write_figures(
    out: &Path,
    surface: &Surface,
    part: &Part,
    report: &crate::analysis::Report,
) -> Result<Vec<PathBuf>> {
    use output::figures;
    let o = overlay_of(report);
    let title = format!("{}: G(x, theta)", part.name());
    let mut files = Vec::new();
    let p = out.join(FIGURE_PNG);
    figures::surface_figure(surface, part.units(), &title, &o, &p)?;
    files.push(p);
    for name in [FIGURE_3D_PNG, FIGURE_3D_SVG] {
        let p = out.join(name);
        figures::surface_3d(surface, part.units(), &title, &o, &p)?;
        files.push(p);
    }
    if let Some(b) = report.basins.first() {
        let bb = &b.cage.bbox;
        if !bb.full_turn && !bb.wraps {
            let (wx, wt) = (
                (bb.x_max - bb.x_min).max(surface.axes.dx() * 8.0),
                (bb.theta_max - bb.theta_min).max(surface.axes.dtheta() * 8.0),
            );
            let view = figures::View3d {
                x: Some((bb.x_min - wx, bb.x_max + wx)),
                theta_deg: Some((
                    (bb.theta_min - wt).to_degrees(),
                    (bb.theta_max + wt).to_degrees(),
                )),
            };
            let p = out.join(FIGURE_BOWL_PNG);
            let t = format!("{}: the deepest basin's bowl and cage", part.name());
            if figures::surface_3d_view(surface, part.units(), &t, &o, &view, &p).is_ok() {
                files.push(p);
            }
        }
    }
    Ok(files)
}

/// Where the surface of an analysis comes from.
pub enum SurfaceSource<'a> {
    /// Computed here with the run's evaluator (and written with the analysis).
    Evaluate(&'a Evaluator),
    /// Computed before (a surface folder read back, an adjustment's evaluation).
    Reuse(Surface),
}

/// Analyses the surface of `source` and writes into `out`: the surface files (when
/// computed here), report.json, surface_cages.png and a pose picture per deepest basin
/// (pose_1.png...). All files appear together or not at all.
pub fn analyze_job(
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    source: SurfaceSource,
    opts: &crate::analysis::AnalyzeOptions,
    out: &Path,
) -> Result<AnalyzeRun> {
    let (surface, backend, evaluate_s) = match source {
        SurfaceSource::Reuse(s) => (s, None, 0.0),
        SurfaceSource::Evaluate(ev) => {
            let (s, b, t) = evaluate_timed(ev, part, gripper, axes)?;
            (s, Some(b), t)
        }
    };
    let t0 = Instant::now();
    let report = crate::analysis::analyze(&surface, part, gripper, opts)?;
    let analyze_s = t0.elapsed().as_secs_f64();
    let mut set = output::AtomicDir::new(out)?;
    if let Some(b) = &backend {
        // The surface files are staged with the rest so a failure leaves none of them.
        output::stage_surface(&mut set, &surface, part, gripper, b, evaluate_s)?;
    }
    set.stage(REPORT_JSON, |w| {
        serde_json::to_writer_pretty(&mut *w, &report).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?;
    let cages = output::pictures::surface_with_cages(
        &output::png::colour_image(&surface),
        &surface,
        &report,
    );
    set.stage(CAGES_PNG, |w| output::png::encode_png(&cages, w))?;
    let rho = part.radius();
    for (k, b) in report.basins.iter().take(POSE_PICTURES).enumerate() {
        let img = output::pictures::pose_picture(
            part,
            gripper,
            (b.min.x, b.min.theta),
            boundary_pose(b, rho),
            360,
        );
        set.stage(&format!("pose_{}.png", k + 1), |w| {
            output::png::encode_png(&img, w)
        })?;
    }
    let figures = write_figures(out, &surface, part, &report)?;
    let mut files = match set.commit() {
        Ok(f) => f,
        Err(e) => {
            for f in &figures {
                let _ = std::fs::remove_file(f);
            }
            return Err(e);
        }
    };
    files.extend(figures);
    Ok(AnalyzeRun {
        surface,
        backend,
        evaluate_s,
        analyze_s,
        report,
        files,
    })
}
