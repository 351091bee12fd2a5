//! `formcage plan`: from a top-down image of a part to the gripper placement (issue 31,
//! the paper's section 5). The image is segmented ([`segment`]), its outline traced with
//! sub-pixel accuracy ([`contour`]) and mapped to the table ([`frames`]); the part (the
//! contour, or a CAD outline registered to it: [`register`]) is analysed as `analyze`
//! does, and [`grasp`] picks the V-bottom in form closure whose funnel leaves the widest
//! margin around its safest start; the gripper's centre, angle and opening follow
//! ([`place`]). [`run`] writes the output folder atomically: plan.json, part.json,
//! report.json with the analysis pictures, plan.png ([`picture`]).
//!
//! Frames and plan.json: docs/model.md section 6.

pub mod contour;
pub mod frames;
pub mod grasp;
pub mod picture;
pub mod raster;
pub mod register;
pub mod segment;
pub mod synth;
mod types;
pub mod verify;

use std::path::{Path, PathBuf};
use std::time::Instant;

pub use frames::Scale;
pub use raster::Luma;
pub use segment::Polarity;
pub use types::*;

use crate::analysis::{AnalyzeOptions, Report};
use crate::error::{Error, Result};
use crate::eval::{reference, Evaluator, Surface};
use crate::model::cad::ImportOptions;
use crate::model::{GridAxes, Gripper, Origin, Part};
use crate::output::{self, AtomicDir};

/// plan.json's name in the output folder.
pub const PLAN_JSON: &str = "plan.json";
/// The contour as a part file.
pub const PART_JSON: &str = "part.json";
/// The image with the plan drawn on it.
pub const PLAN_PNG: &str = "plan.png";

/// The default simplification tolerance of the contour (px).
pub const DEFAULT_SIMPLIFY_PX: f64 = 0.25;
/// The default largest registration distance (px).
pub const DEFAULT_FIT_PX: f64 = 2.0;

/// Everything `formcage plan` takes, as plain fields (the CLI parses its flags into it).
#[derive(Debug, Clone)]
pub struct PlanRequest {
    pub image: PathBuf,
    /// mm per pixel; exactly one of this and `homography`.
    pub px_mm: Option<f64>,
    /// A JSON file with the 3 x 3 row-major matrix (u, v, 1) -> table mm.
    pub homography: Option<PathBuf>,
    pub gripper: Gripper,
    /// The CAD outline to register to the contour (part file, DXF or SVG).
    pub part: Option<PathBuf>,
    /// How `part`, when a drawing, is read (layer, loop, chord tolerance, units).
    pub drawing: ImportOptions,
    pub options: PlanOptions,
}

/// The options of a plan.
#[derive(Debug, Clone)]
pub struct PlanOptions {
    /// The threshold on the 0-255 luma scale; None: Otsu's.
    pub threshold: Option<f64>,
    /// Which side of the threshold the part is; None: the border decides.
    pub polarity: Option<Polarity>,
    pub simplify_px: f64,
    pub fit_px: f64,
    /// The analysis grid.
    pub nx: usize,
    pub ntheta: usize,
    pub analyze: AnalyzeOptions,
    /// Squeeze the part in the rigid-body engine from the planned start and poses around
    /// it ([`verify`]); None: no squeeze.
    pub verify: Option<verify::PlanVerifyOptions>,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            threshold: None,
            polarity: None,
            simplify_px: DEFAULT_SIMPLIFY_PX,
            fit_px: DEFAULT_FIT_PX,
            nx: crate::pipeline::DEFAULT_GRID.0,
            ntheta: crate::pipeline::DEFAULT_GRID.1,
            analyze: AnalyzeOptions::default(),
            verify: None,
        }
    }
}

impl PlanOptions {
    fn check(&self) -> Result<()> {
        if let Some(t) = self.threshold {
            if !(0.0..=255.0).contains(&t) {
                return Err(Error::Invalid(format!(
                    "--threshold {t} must lie in 0..255"
                )));
            }
        }
        if !(self.simplify_px.is_finite() && self.simplify_px >= 0.0) {
            return Err(Error::Invalid(format!(
                "--simplify-px {} must be a non-negative number",
                self.simplify_px
            )));
        }
        if !(self.fit_px.is_finite() && self.fit_px > 0.0) {
            return Err(Error::Invalid(format!(
                "--fit-px {} must be a positive number",
                self.fit_px
            )));
        }
        Ok(())
    }
}

/// A plan computed: plan.json's content and what it was made from.
#[derive(Debug, Clone)]
pub struct Planned {
    pub plan: Plan,
    /// The part analysed (the contour, or the registered CAD outline), object frame at
    /// `plan.part.pose`.
    pub part: Part,
    /// The contour in table mm (counter-clockwise), as part.json holds it.
    pub contour_mm: Vec<[f64; 2]>,
    pub surface: Surface,
    pub report: Report,
    /// verify.json of `plan --verify` (None without it, or without a grasp).
    pub verification: Option<crate::verify::VerifyReport>,
    pub warnings: Vec<String>,
    pub timing: Timing,
}

/// Seconds each stage took.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    pub decode_s: f64,
    pub segment_contour_s: f64,
    pub register_s: f64,
    pub evaluate_s: f64,
    pub analyze_s: f64,
    /// The squeezes of `plan --verify`.
    pub verify_s: f64,
    pub write_s: f64,
}

/// What [`run`] returns: the plan, the files written, the warnings.
#[derive(Debug, Clone)]
pub struct PlanOutcome {
    pub plan: Plan,
    pub files: Vec<PathBuf>,
    pub warnings: Vec<String>,
    pub timing: Timing,
}

impl PlanOutcome {
    /// Whether a grasp was planned (else the CLI exits 2: no V-bottom in form closure).
    pub fn planned(&self) -> bool {
        self.plan.grasp.is_some()
    }
}

/// The traced outline of an image.
#[derive(Debug, Clone)]
pub struct Traced {
    pub seg: segment::Segmented,
    /// Simplified, counter-clockwise in the world frame, in pixels.
    pub vertices_px: Vec<[f64; 2]>,
    /// The same in table mm.
    pub vertices_mm: Vec<[f64; 2]>,
    /// The simplification tolerance that gave a simple polygon (the one asked for, or a
    /// smaller one when that made edges cross).
    pub simplify_px: f64,
}

/// Segments `img`, traces and simplifies the part's outline and maps it to the table.
pub fn trace(img: &Luma, scale: &Scale, opts: &PlanOptions) -> Result<Traced> {
    scale.check_image(img.width, img.height)?;
    let seg = segment::segment(img, opts.threshold, opts.polarity)?;
    let raw = contour::trace(&seg, img.width)?;
    let mut eps = opts.simplify_px;
    loop {
        let mut px = contour::simplify(&raw, eps);
        let mut mm: Vec<[f64; 2]> = px.iter().map(|&p| scale.to_world(p)).collect();
        if contour::signed_area(&mm) < 0.0 {
            px.reverse();
            mm.reverse();
        }
        match Part::from_vertices("contour", "mm", &mm, Origin::Centroid) {
            Ok(_) => {
                return Ok(Traced {
                    seg,
                    vertices_px: px,
                    vertices_mm: mm,
                    simplify_px: eps,
                })
            }
            Err(_) if eps > 1e-3 => eps /= 4.0,
            Err(fault) => {
                return Err(Error::Invalid(format!(
                    "the traced contour is not a simple polygon: {fault}"
                )))
            }
        }
    }
}

/// The warnings of a trace: other components and holes ignored, a coarser
/// simplification than asked for.
fn trace_warnings(traced: &Traced, opts: &PlanOptions) -> Vec<String> {
    let mut warnings = Vec::new();
    if traced.seg.ignored_components > 0 {
        warnings.push(format!(
            "{} other component(s) of part pixels ignored (the part is the largest)",
            traced.seg.ignored_components
        ));
    }
    if traced.seg.holes_ignored > 0 {
        warnings.push(format!(
            "{} hole(s) in the part ignored (the fingers touch only the outside)",
            traced.seg.holes_ignored
        ));
    }
    if traced.simplify_px < opts.simplify_px {
        warnings.push(format!(
            "the contour simplified within {} px crossed itself; simplified within {} px",
            opts.simplify_px, traced.simplify_px
        ));
    }
    warnings
}

/// The analysis grid for the part in the gripper: the default x range, checked for the
/// pictures and for memory.
fn plan_grid(analysed: &Part, gripper: &Gripper, opts: &PlanOptions) -> Result<GridAxes> {
    crate::eval::check_representable(analysed, gripper, None)?;
    let (lo, hi) = crate::pipeline::default_x_range(analysed, gripper);
    let axes = GridAxes::new(lo, hi, opts.nx, opts.ntheta)?;
    output::figures::check_grid(axes.nx(), axes.ntheta())?;
    axes.check_memory(crate::model::grid::ANALYZE_BYTES_PER_CELL)?;
    Ok(axes)
}

/// Plans from an image in memory: `part` is the CAD outline to register (None: the
/// contour is the part). Writes nothing.
pub fn plan(
    img: &Luma,
    image_name: &str,
    scale: &Scale,
    gripper: &Gripper,
    part: Option<(&Part, &str)>,
    opts: &PlanOptions,
    ev: &Evaluator,
) -> Result<Planned> {
    opts.check()?;
    let mut timing = Timing::default();
    let t0 = Instant::now();
    let traced = trace(img, scale, opts)?;
    timing.segment_contour_s = t0.elapsed().as_secs_f64();
    let warnings = trace_warnings(&traced, opts);
    let stem = Path::new(image_name)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into());
    let t1 = Instant::now();
    let (analysed, pose, fit, source) = match part {
        None => {
            let p = Part::from_vertices(stem.clone(), "mm", &traced.vertices_mm, Origin::Centroid)
                .map_err(|fault| Error::Invalid(format!("the traced contour: {fault}")))?;
            let o = p.origin_shift();
            (p, [o[0], o[1], 0.0], None, "image".to_string())
        }
        Some((cad, name)) => {
            let r = register::register(cad, &traced, scale, opts.fit_px)?;
            (cad.clone(), r.pose, Some(r.fit), name.to_string())
        }
    };
    timing.register_s = t1.elapsed().as_secs_f64();
    let axes = plan_grid(&analysed, gripper, opts)?;
    let (surface, _backend, evaluate_s) =
        crate::pipeline::evaluate_timed(ev, &analysed, gripper, &axes)?;
    timing.evaluate_s = evaluate_s;
    let t2 = Instant::now();
    let report = crate::analysis::analyze(&surface, &analysed, gripper, &opts.analyze)?;
    let choice = grasp::choose(&surface, &report);
    timing.analyze_s = t2.elapsed().as_secs_f64();
    let mut plan = types::assemble(&types::Parts {
        image_name,
        img,
        scale,
        traced: &traced,
        part: &analysed,
        gripper,
        pose,
        fit,
        source,
        report: &report,
        choice: choice.as_ref(),
    });
    let t3 = Instant::now();
    // From the start and margin as plan.json holds them, so that `verify --plan` on the
    // folder squeezes from the very same poses.
    let verification =
        opts.verify
            .as_ref()
            .zip(plan.start)
            .zip(plan.margin)
            .map(|((vo, st), m)| {
                let basin = plan.grasp.map_or(0, |g| g.basin);
                let v = verify::squeeze(
                    &report,
                    basin,
                    [st.x, st.theta],
                    [m.x_mm, m.theta_deg.to_radians()],
                    vo,
                );
                plan.verify = Some(verify::summarize(&v, vo));
                v
            });
    timing.verify_s = t3.elapsed().as_secs_f64();
    Ok(Planned {
        plan,
        part: analysed,
        contour_mm: traced.vertices_mm,
        surface,
        report,
        verification,
        warnings,
        timing,
    })
}

/// The gripper placement for a start: angle phi, centre P (table mm), such that the part
/// at `pose` (table: origin and angle) is at `start` in the gripper frame, centred
/// between the plates along the closing direction. Returns (P, phi).
pub fn place(
    part: &Part,
    gripper: &Gripper,
    pose: [f64; 3],
    x: f64,
    theta: f64,
) -> ([f64; 2], f64) {
    let phi = pose[2] - theta;
    let h = reference::finger_heights(part, gripper, x, theta);
    let ystar = -(h[0].max(h[1]) + h[2].min(h[3])) / 2.0;
    let (s, c) = phi.sin_cos();
    let p = [pose[0] - x * c + ystar * s, pose[1] - x * s - ystar * c];
    (p, phi)
}

/// Runs the whole command: reads the inputs, plans, and writes the output folder `out`
/// (opened first, so an unusable folder costs nothing; every file staged and committed
/// together). A plan without a grasp is still written (plan.json's `grasp` is null).
pub fn run(req: &PlanRequest, ev: &Evaluator, out: &Path) -> Result<PlanOutcome> {
    req.options.check()?;
    let scale = match (req.px_mm, &req.homography) {
        (Some(s), None) => Scale::px_mm(s)?,
        (None, Some(h)) => Scale::load_homography(h)?,
        _ => {
            return Err(Error::Invalid(
                "give the image's scale with exactly one of --px-mm S and --homography H.json"
                    .into(),
            ))
        }
    };
    let cad = req
        .part
        .as_ref()
        .map(|p| Part::load_with(p, Origin::Centroid, &req.drawing))
        .transpose()?;
    let t0 = Instant::now();
    let bytes = crate::input::read_bytes(&req.image, raster::MAX_IMAGE_BYTES)?;
    let mut set = AtomicDir::new(out)?;
    let img = raster::decode(&bytes, &req.image)?;
    drop(bytes);
    let decode_s = t0.elapsed().as_secs_f64();
    let image_name = req.image.display().to_string();
    let part_name = req.part.as_ref().map(|p| p.display().to_string());
    let cad_ref = cad.as_ref().zip(part_name.as_deref());
    let mut planned = plan(
        &img,
        &image_name,
        &scale,
        &req.gripper,
        cad_ref,
        &req.options,
        ev,
    )?;
    planned.timing.decode_s = decode_s;
    if let Some(c) = &cad {
        planned.warnings.extend(c.warnings().iter().cloned());
    }
    let t1 = Instant::now();
    stage(&mut set, &img, &scale, &req.gripper, &req.image, &planned)?;
    let files = set.commit()?;
    planned.timing.write_s = t1.elapsed().as_secs_f64();
    Ok(PlanOutcome {
        plan: planned.plan,
        files,
        warnings: planned.warnings,
        timing: planned.timing,
    })
}

/// Stages a plan's folder: the analysis as `analyze` writes it, part.json, plan.png, and
/// plan.json last.
pub fn stage(
    set: &mut AtomicDir,
    img: &Luma,
    scale: &Scale,
    gripper: &Gripper,
    image_path: &Path,
    planned: &Planned,
) -> Result<Vec<PathBuf>> {
    let mut files = output::stage_analysis(
        set,
        "",
        &planned.surface,
        &planned.part,
        gripper,
        None,
        &planned.report,
    )?;
    let outline = crate::model::cad::Outline {
        name: planned.part.name().to_string(),
        units: "mm".into(),
        vertices: planned.contour_mm.clone(),
        entity: "the image's contour".into(),
        chord_tol: planned.plan.contour.simplify_px * scale.mm_per_px([0.0, 0.0]),
        ignored: vec![],
        warnings: vec![],
        sources: vec!["the image's contour".into()],
        edge_source: vec![0; planned.contour_mm.len()],
    };
    let text = crate::model::cad::part_json(&outline, image_path);
    files.push(set.stage(PART_JSON, |w| w.write_all(text.as_bytes()))?);
    if let Some(v) = &planned.verification {
        let text = serde_json::to_string_pretty(v).map_err(|e| Error::Invalid(e.to_string()))?;
        files.push(set.stage(output::names::VERIFY_JSON, |w| {
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })?);
    }
    let pic = picture::plan_png(img, scale, &planned.part, gripper, &planned.plan);
    files.push(set.stage(PLAN_PNG, |w| output::png::encode_png(&pic, w))?);
    let json =
        serde_json::to_string_pretty(&planned.plan).map_err(|e| Error::Invalid(e.to_string()))?;
    files.push(set.stage_index(PLAN_JSON, |w| {
        w.write_all(json.as_bytes())?;
        w.write_all(b"\n")
    })?);
    Ok(files)
}
