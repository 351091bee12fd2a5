//! The jobs the CLI and the batch runner share: load the inputs, evaluate a surface on the
//! chosen backend, write a surface folder. The binary only parses flags and prints.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::eval::{self, gpu, BackendInfo, Surface};
use crate::model::{GridAxes, Gripper, Part};
use crate::output;

/// Which backend the user asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A hardware GPU when there is one, else the CPU.
    #[default]
    Auto,
    Cpu,
    Gpu,
    /// The f64 reference (slow; for checking).
    Reference,
}

impl std::str::FromStr for BackendChoice {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(BackendChoice::Auto),
            "cpu" => Ok(BackendChoice::Cpu),
            "gpu" => Ok(BackendChoice::Gpu),
            "reference" => Ok(BackendChoice::Reference),
            _ => Err(Error::Invalid(format!(
                "unknown backend '{s}' (auto, cpu, gpu or reference)"
            ))),
        }
    }
}

/// GPU settings that travel with a job.
#[derive(Debug, Clone, Default)]
pub struct GpuSettings {
    pub adapter: Option<String>,
    pub max_tile_cells: Option<usize>,
}

/// The wgpu options of a job's GPU settings (auto and gpu choose the software adapter
/// policy themselves).
pub fn gpu_options(s: &GpuSettings) -> gpu::GpuOptions {
    gpu::GpuOptions {
        adapter: s.adapter.clone(),
        allow_software: false,
        max_tile_cells: s.max_tile_cells,
    }
}

/// The default x range: wide enough that the first and last columns are escape (every
/// finger line misses the part at any angle), with a 5 % margin.
pub fn default_x_range(part: &Part, gripper: &Gripper) -> (f64, f64) {
    let reach = (part.radius() + gripper.finger_radius) * 1.05;
    let lo = gripper
        .fingers
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let hi = gripper
        .fingers
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    (lo - reach, hi + reach)
}

/// Evaluates a surface with the chosen backend; returns it, what computed it, and the
/// seconds it took.
pub fn evaluate(
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    choice: BackendChoice,
    gpu_settings: &GpuSettings,
) -> Result<(Surface, BackendInfo, f64)> {
    axes.validate()?;
    gripper.validate()?;
    axes.check_memory(4)?;
    let t0 = Instant::now();
    let (surface, info) = match choice {
        BackendChoice::Reference => (
            eval::reference::evaluate(part, gripper, axes),
            BackendInfo {
                backend: eval::Backend::Reference,
                adapter: None,
                driver: None,
                note: None,
            },
        ),
        BackendChoice::Cpu | BackendChoice::Auto | BackendChoice::Gpu => {
            let c = match choice {
                BackendChoice::Cpu => gpu::BackendChoice::Cpu,
                BackendChoice::Gpu => gpu::BackendChoice::Gpu,
                _ => gpu::BackendChoice::Auto,
            };
            gpu::evaluate_with_choice(part, gripper, axes, c, &gpu_options(gpu_settings))?
        }
    };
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
    part: &Part,
    gripper: &Gripper,
    axes: &GridAxes,
    choice: BackendChoice,
    gpu: &GpuSettings,
    out: &Path,
) -> Result<SurfaceRun> {
    let (surface, backend, evaluate_s) = evaluate(part, gripper, axes, choice, gpu)?;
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
