//! The command line: every subcommand's flags, the flag groups they share (each declared
//! once and flattened: part, gripper, grid size, backend, grid), and the parsing of flag
//! values that clap leaves as text. A usage error is one line and [`USAGE`].

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};

use formcage::eval::{Backend, BackendChoice, GpuOptions};
use formcage::{jobs, pipeline, Gripper, Part, Stroke};

/// Exit status of a command line that does not parse (an unknown flag or command, a value
/// that does not parse, no command): EX_USAGE of sysexits.h, apart from 1 (an error) and
/// NOT_FOUND, so that a script can tell a mistyped call from "nothing found".
pub const USAGE: u8 = 64;

#[derive(Parser)]
#[command(
    name = "formcage",
    version,
    args_override_self = true,
    about = "Form-closure caging grasps of polygons with a four-finger parallel-jaw gripper"
)]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Run the whole job on a bundled example part (no arguments needed).
    Demo(DemoArgs),
    /// Evaluate G(x, theta) over a grid and write surface.npy, surface.json and heightmaps.
    Surface(SurfaceArgs),
    /// Find the basins, their bottoms, form closure and cages; write report.json and pictures.
    Analyze(AnalyzeArgs),
    /// Squeeze the part in a rigid-body engine from starts in every basin's funnel and cage,
    /// and check where it comes to rest against the report; write verify.json and pictures.
    Verify(VerifyArgs),
    /// The paper's Algorithm 1: adjust the fingers until the part has a V-bottom.
    Adjust(AdjustArgs),
    /// One finger placement for a set of parts: every part gets a V-bottom in form closure.
    Design(DesignArgs),
    /// List the bundled example parts.
    Parts,
    /// List the GPU adapters with their type, driver and the limits that matter.
    GpuInfo,
    /// The grid-resolution benchmark: grid points per second per backend and grid size.
    Bench(BenchArgs),
    /// Run a batch manifest: parts x grippers x jobs, resumable, shardable.
    Batch(BatchArgs),
    /// Read the outline of a DXF or SVG drawing and write it as a part file.
    Import(ImportArgs),
    /// From a top-down image of the part to where the gripper goes: its centre, angle and
    /// opening for a form-closure grasp; write plan.json, plan.png and the analysis.
    Plan(PlanArgs),
}

#[derive(Args)]
pub struct ImportArgs {
    /// The drawing: PART.dxf or PART.svg.
    pub drawing: PathBuf,
    #[command(flatten)]
    pub read: DrawingArgs,
    /// Every outer loop as its own part file, written together into the folder --out
    /// (default: the drawing's name), named by layer, handle or number.
    #[arg(long, conflicts_with = "loop_choice")]
    pub all: bool,
    /// The part file to write (default: the drawing's name with .json); with --all, the
    /// folder.
    #[arg(long, value_name = "PART.json")]
    pub out: Option<PathBuf>,
}

/// How a drawing (DXF, SVG) is read: every command that takes a part takes these; a part
/// file ignores them.
#[derive(Args, Clone, Default)]
pub struct DrawingArgs {
    /// Largest distance between a curve and its polygon, in the drawing's units
    /// (default: 1e-4 of the outline's diameter).
    #[arg(long, value_name = "T")]
    pub chord_tol: Option<f64>,
    /// Only the entities on this DXF layer (SVG: inside the group or path with this id).
    #[arg(long, value_name = "NAME")]
    pub layer: Option<String>,
    /// The outer loop that is the part, on a drawing of several: largest, its number N
    /// (from 1, in drawing order), or a DXF handle or SVG id of one of its entities
    /// (id:TEXT for one made of digits).
    #[arg(long = "loop", value_name = "largest|N|HANDLE")]
    pub loop_choice: Option<String>,
    /// The units of a drawing that has none (DXF $INSUNITS 0; SVG width without a unit:
    /// one user unit is one of these).
    #[arg(long, value_name = "mm|in|...")]
    pub units: Option<String>,
}

impl DrawingArgs {
    /// Whether any of the four is given (a run that reads no drawing says it ignores them).
    pub fn given(&self) -> bool {
        self.layer.is_some()
            || self.loop_choice.is_some()
            || self.chord_tol.is_some()
            || self.units.is_some()
    }

    /// The flags as the job layer's drawing options.
    pub fn options(&self) -> Result<formcage::model::cad::ImportOptions> {
        jobs::drawing_options(
            self.layer.clone(),
            self.loop_choice.as_deref(),
            self.chord_tol,
            self.units.clone(),
        )
        .context("--loop")
    }
}

#[derive(Args)]
pub struct BenchArgs {
    /// Backends to time, comma-separated: reference, cpu, gpu.
    #[arg(long, value_delimiter = ',', default_value = "reference,cpu,gpu", value_parser = parse_backend::<Backend>)]
    pub backend: Vec<Backend>,
    /// Square grid sizes n (n x n), comma-separated (default: 256 doubling to the largest
    /// that fits in memory, capped at 4096 on the CPU and 16384 on a GPU).
    #[arg(long, value_name = "N,N,...")]
    pub sizes: Option<String>,
    /// Small sizes, one repetition: under a minute on a laptop.
    #[arg(long)]
    pub quick: bool,
    /// Print {"results": [...], "store_floor": [...]} on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Where to write the log-log plot of points/s against grid points.
    #[arg(long, value_name = "PNG", default_value = "out/bench/bench.png")]
    pub plot: PathBuf,
    /// Bundled part to time (see `formcage parts`).
    #[arg(long, default_value = "convex39")]
    pub part: String,
    /// Use the GPU adapter whose name contains this text.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Run the vertex-count axis instead: the CPU evaluator on convex39 and on regular and
    /// jagged n-gons of these vertex counts, beside the store floor and an edge-scatter
    /// peer (--backend, --sizes, --part and --plot do not apply).
    #[arg(long, value_name = "N,N,...", value_delimiter = ',')]
    pub vertices: Option<Vec<usize>>,
    /// The vertex axis's grids, NXxNTHETA comma-separated.
    #[arg(long, value_name = "NXxNT,...", default_value = "512x720,2048x2048")]
    pub grids: String,
}

#[derive(Args)]
pub struct BatchArgs {
    /// The manifest (TOML); see the README and assets/batch.toml.
    pub manifest: PathBuf,
    /// Run only the I-th of N disjoint slices of the jobs (0 <= I < N).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// The part (`--object`, `--origin`) with its gripper.
#[derive(Args, Clone)]
pub struct PartArgs {
    /// Part file {"name": ..., "units": "mm", "vertices": [[x, y], ...]}, or a DXF or SVG
    /// drawing of its outline (see `formcage import`).
    #[arg(long, value_name = "PART.json|dxf|svg")]
    pub object: Option<PathBuf>,
    #[command(flatten)]
    pub read: DrawingArgs,
    #[command(flatten)]
    pub gripper: GripperArgs,
    /// Object frame origin: the area centroid, or the file's own origin.
    #[arg(long, default_value = "centroid", value_parser = ["centroid", "file"])]
    pub origin: String,
}

/// The gripper: a file, flags, or a file whose values the flags override.
#[derive(Args, Clone)]
pub struct GripperArgs {
    /// Gripper file (TOML or JSON): fingers = [F1, F2, F3, F4], finger_radius, stroke.
    #[arg(long, value_name = "FILE")]
    pub gripper: Option<PathBuf>,
    /// Finger positions F1,F2 (upper plate),F3,F4 (lower plate); overrides the file.
    #[arg(long, value_name = "F1,F2,F3,F4", allow_hyphen_values = true)]
    pub fingers: Option<String>,
    /// Finger disc radius (0: point fingers); overrides the file.
    #[arg(long, value_name = "R", allow_hyphen_values = true)]
    pub finger_radius: Option<f64>,
    /// The plates' stroke MIN:MAX (G never below MIN; above MAX is escape).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub stroke: Option<String>,
}

/// `--nx`, `--ntheta` with a command's default grid size.
#[derive(Args, Clone)]
pub struct GridSize<const NX: usize, const NT: usize> {
    /// Samples along x (inclusive of both ends).
    #[arg(long, default_value = NX.to_string())]
    pub nx: usize,
    /// Samples along theta over one turn (periodic).
    #[arg(long, default_value = NT.to_string())]
    pub ntheta: usize,
}

/// `--backend`: the backend of the run's evaluator.
#[derive(Args, Clone)]
pub struct BackendArgs {
    /// auto (a hardware GPU if there is one, else CPU), cpu, gpu, or reference (slow f64).
    #[arg(long, default_value = "auto", value_parser = parse_backend::<BackendChoice>)]
    pub backend: BackendChoice,
}

/// The grid and the evaluator of `surface`, `analyze` and `verify`.
#[derive(Args, Clone)]
pub struct GridArgs {
    /// x range MIN:MAX (default: wide enough to reach escape on both sides).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub x_range: Option<String>,
    #[command(flatten)]
    pub size: GridSize<{ pipeline::DEFAULT_GRID.0 }, { pipeline::DEFAULT_GRID.1 }>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Use the GPU adapter whose name contains this text.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Force GPU tiles of at most this many cells (testing, debugging).
    #[arg(long, value_name = "N")]
    pub max_tile_cells: Option<usize>,
}

#[derive(Args)]
pub struct SurfaceArgs {
    #[command(flatten)]
    pub part: PartArgs,
    #[command(flatten)]
    pub grid: GridArgs,
    /// Files to write, comma-separated: npy, json, png (the two heightmaps). npy and json
    /// are required (the surface and the folder's index); `npy,json` skips the PNGs.
    #[arg(long, value_name = "LIST", default_value = "npy,json,png")]
    pub outputs: String,
    /// Output folder (default: out/<part name>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

#[derive(Args)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    pub part: PartArgs,
    #[command(flatten)]
    pub grid: GridArgs,
    /// Reuse the surface folder DIR (its surface.json gives the part, gripper and grid).
    #[arg(long, value_name = "DIR")]
    pub surface: Option<PathBuf>,
    /// Output folder (default: out/<part name>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print report.json on stdout (the summary goes to stderr).
    #[arg(long)]
    pub json: bool,
    /// Also run the paper's stepped Algorithm 2 with this level step.
    #[arg(long, value_name = "STEP")]
    pub dv: Option<f64>,
    /// Drop minima shallower than this (units of G; default 1e-4 of the part's diameter).
    #[arg(long, value_name = "G")]
    pub persistence: Option<f64>,
    /// Report at most N distinct basins, the deepest (the rest are counted and listed in
    /// report.json's `omitted`).
    #[arg(long, value_name = "N", default_value_t = formcage::analysis::AnalyzeOptions::default().max_basins)]
    pub max_basins: usize,
    /// Also squeeze the part in the rigid-body engine from N starts per basin (see
    /// `verify`): the summary goes into report.json, every squeeze into verify.json.
    #[arg(long, value_name = "N")]
    pub verify: Option<usize>,
}

#[derive(Args)]
pub struct VerifyArgs {
    /// The part, gripper and grid, as for `analyze` (analysed here first).
    #[command(flatten)]
    pub analyze: AnalyzeArgs,
    /// Check the analysis folder DIR instead (its report.json, and its surface when it
    /// holds one); verify.json and the pictures go to --out (default: DIR).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["object", "gripper", "fingers", "surface", "layer", "loop_choice", "chord_tol", "units"])]
    pub report: Option<PathBuf>,
    /// Check the plan folder DIR (`formcage plan`'s plan.json, report.json, part.json):
    /// squeeze the part from the planned start (and from the poses around it that
    /// `plan --verify` drew) and report whether it ends at the planned grasp; verify.json
    /// goes to --out (default: DIR).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["object", "gripper", "fingers", "surface", "report", "basins", "layer", "loop_choice", "chord_tol", "units"])]
    pub plan: Option<PathBuf>,
    /// Starts per basin: half in its funnel, half in its cage outside the funnel.
    #[arg(long, value_name = "N", default_value_t = formcage::verify::VerifyOptions::default().starts)]
    pub starts: usize,
    /// Seed of the starts (the same seed gives the same verify.json).
    #[arg(long, value_name = "S", default_value_t = formcage::verify::VerifyOptions::default().seed)]
    pub seed: u64,
    /// Only the K deepest basins.
    #[arg(long, value_name = "K")]
    pub basins: Option<usize>,
}

/// Where the fingers may go (adjust and design).
#[derive(Args)]
pub struct LimitArgs {
    /// Every finger must stay in MIN:MAX (the plates' slides).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub finger_range: Option<String>,
    /// F1, F2 must stay in MIN:MAX (the upper plate's slide; overrides --finger-range).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub upper_range: Option<String>,
    /// F3, F4 must stay in MIN:MAX (the lower plate's slide; overrides --finger-range).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub lower_range: Option<String>,
    /// The two fingers of a plate stay at least this far apart.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub min_spacing: f64,
}

impl LimitArgs {
    pub fn limits(&self) -> Result<formcage::design::FingerLimits> {
        if !(self.min_spacing.is_finite() && self.min_spacing >= 0.0) {
            bail!(
                "--min-spacing {} must be a non-negative number",
                self.min_spacing
            );
        }
        let mut l = formcage::design::FingerLimits {
            min_spacing: self.min_spacing,
            ..Default::default()
        };
        if let Some(r) = &self.finger_range {
            let r = parse_range(r, "--finger-range")?;
            (l.upper, l.lower) = (r, r);
        }
        if let Some(r) = &self.upper_range {
            l.upper = parse_range(r, "--upper-range")?;
        }
        if let Some(r) = &self.lower_range {
            l.lower = parse_range(r, "--lower-range")?;
        }
        Ok(l)
    }
}

#[derive(Args)]
pub struct AdjustArgs {
    #[command(flatten)]
    pub part: PartArgs,
    /// Opening per step of each plate (default: 1 % of the part's diameter).
    #[arg(long, value_name = "DL")]
    pub dl: Option<f64>,
    /// At most this many openings.
    #[arg(long, default_value_t = 60)]
    pub max_steps: usize,
    #[command(flatten)]
    pub limits: LimitArgs,
    // The grid of each re-evaluation.
    #[command(flatten)]
    pub grid: GridSize<{ pipeline::COARSE_GRID.0 }, { pipeline::COARSE_GRID.1 }>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Output folder (default: out/<part name>-adjust).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print adjust.json on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct DesignArgs {
    /// The parts (part files, or DXF or SVG drawings).
    #[arg(long, num_args = 1.., required = true, value_name = "PART.json|dxf|svg")]
    pub objects: Vec<PathBuf>,
    /// How the drawings among them are read (the same for each).
    #[command(flatten)]
    pub read: DrawingArgs,
    /// Finger spacing range on a plate, MIN:MAX (default: 0.1 to 1.6 of the largest part radius).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub spacing: Option<String>,
    /// Plate offset range (the pair's centre), MIN:MAX (default: 0:0, centred).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub offset: Option<String>,
    /// Step of both sweeps (default: 1/20 of the spacing range).
    #[arg(long, value_name = "STEP")]
    pub step: Option<f64>,
    /// Search the lower plate's spacing and offset independently of the upper one's.
    #[arg(long)]
    pub independent_plates: bool,
    /// Finger disc radius.
    #[arg(long, default_value_t = 0.0)]
    pub finger_radius: f64,
    /// Count only placements where every part has a V-bottom in form closure whose certified
    /// finger tolerance is at least T (mm: each finger may be off by up to T), and rank
    /// them by the worst part's tolerance first.
    #[arg(long, value_name = "T")]
    pub finger_tolerance: Option<f64>,
    /// The plates' stroke MIN:MAX.
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub stroke: Option<String>,
    #[command(flatten)]
    pub limits: LimitArgs,
    // The grid of each evaluation (coarse: the search evaluates many).
    #[command(flatten)]
    pub grid: GridSize<{ pipeline::DESIGN_GRID.0 }, { pipeline::DESIGN_GRID.1 }>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/design")]
    pub out: PathBuf,
    /// Print design.json on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct DemoArgs {
    /// Which bundled part (see `formcage parts`).
    #[arg(long, default_value = "convex39")]
    pub part: String,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/demo")]
    pub out: PathBuf,
    #[command(flatten)]
    pub backend: BackendArgs,
}

impl PartArgs {
    /// The part and gripper as the job layer loads them; the part's warnings are printed.
    pub fn load(&self) -> Result<(Part, Gripper)> {
        let origin = jobs::parse_origin(&self.origin)?;
        let object = self
            .object
            .as_ref()
            .context("give the part with --object PART.json")?;
        let (part, warnings) = jobs::load_part(object, origin, &self.read.options()?)?;
        for w in warnings {
            eprintln!("warning: {w}");
        }
        let gripper = self
            .gripper
            .spec()?
            .resolve("give the fingers with --fingers F1,F2,F3,F4 or a --gripper file")?;
        Ok((part, gripper))
    }
}

impl GripperArgs {
    /// The flags as the job layer's gripper request (flags override the file).
    pub fn spec(&self) -> Result<jobs::GripperSpec> {
        let fingers = self
            .fingers
            .as_deref()
            .map(Gripper::parse_fingers)
            .transpose()
            .context("--fingers")?;
        let stroke = self
            .stroke
            .as_deref()
            .map(Stroke::parse)
            .transpose()
            .context("--stroke")?;
        Ok(jobs::GripperSpec {
            file: self.gripper.clone(),
            fingers,
            finger_radius: self.finger_radius,
            stroke,
        })
    }
}

impl GridArgs {
    /// The checked job on this grid, with the evaluator's backend and GPU options.
    pub fn job(
        &self,
        (part, gripper): (Part, Gripper),
    ) -> Result<(jobs::Job, BackendChoice, GpuOptions)> {
        let inputs = jobs::Inputs::new(part, gripper)?;
        let x_range = match &self.x_range {
            Some(s) => Some(parse_range(s, "--x-range")?),
            None => None,
        };
        let job = inputs.on_grid(x_range, self.size.nx, self.size.ntheta)?;
        let gpu = jobs::gpu_options(self.adapter.clone(), self.max_tile_cells)?;
        Ok((job, self.backend.backend, gpu))
    }
}

/// Ends a run whose command line did not parse: `--help` and `--version` print as clap
/// prints them (status 0); anything else is one line on stderr and status USAGE.
pub fn usage_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
            // A closed stdout (`formcage --help | head -1`) is not an error either.
            let _ = e.print();
            ExitCode::SUCCESS
        }
        kind => {
            let msg = if kind == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                // `formcage` alone: clap would print the whole help; name the commands.
                let names: Vec<String> = <Cli as clap::CommandFactory>::command()
                    .get_subcommands()
                    .map(|c| c.get_name().to_string())
                    .collect();
                format!(
                    "no command given; one of {} (formcage --help describes them)",
                    names.join(", ")
                )
            } else {
                usage_line(&e.render().to_string())
            };
            eprintln!("formcage: error: {msg}");
            ExitCode::from(USAGE)
        }
    }
}

/// clap's message on one line: its reason and tips without the `error: ` prefix, the usage
/// block and the "For more information" line, the remaining lines joined by spaces (tips
/// in parentheses).
fn usage_line(rendered: &str) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut in_usage = false;
    for line in rendered.lines() {
        let t = line.trim();
        if t.is_empty() {
            in_usage = false;
            continue;
        }
        if t.starts_with("Usage:") {
            in_usage = true;
        }
        if in_usage || t.starts_with("For more information") {
            continue;
        }
        parts.push(match (t.strip_prefix("error:"), t.starts_with("tip:")) {
            (Some(reason), _) => reason.trim_start().to_string(),
            (None, true) => format!("({t})"),
            (None, false) => t.to_string(),
        });
    }
    parts.join(" ")
}

/// `--backend` (a choice, or for `bench` each backend of the list): one line when wrong,
/// naming the values.
fn parse_backend<T: std::str::FromStr<Err = formcage::Error>>(s: &str) -> Result<T, String> {
    s.parse().map_err(|e: formcage::Error| e.to_string())
}

/// `MIN:MAX` with MIN < MAX.
pub fn parse_range(s: &str, what: &str) -> Result<(f64, f64)> {
    let (a, b) = parse_pair(s, what)?;
    if a >= b {
        bail!("{what} '{s}' must be finite with MIN < MAX");
    }
    Ok((a, b))
}

/// `MIN:MAX` with MIN <= MAX (a sweep may be a single value, as `--offset 0:0`).
pub fn parse_bounds(s: &str, what: &str) -> Result<(f64, f64)> {
    let (a, b) = parse_pair(s, what)?;
    if a > b {
        bail!("{what} '{s}' must be finite with MIN <= MAX");
    }
    Ok((a, b))
}

/// Two finite numbers `A:B`.
fn parse_pair(s: &str, what: &str) -> Result<(f64, f64)> {
    let (a, b) = s
        .split_once(':')
        .with_context(|| format!("{what} '{s}' is not MIN:MAX"))?;
    let a: f64 = a
        .trim()
        .parse()
        .with_context(|| format!("{what} '{s}': '{a}' is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .with_context(|| format!("{what} '{s}': '{b}' is not a number"))?;
    if !(a.is_finite() && b.is_finite()) {
        bail!("{what} '{s}' must be two finite numbers MIN:MAX");
    }
    Ok((a, b))
}

#[derive(Args)]
pub struct PlanArgs {
    /// Top-down image of the part (PNG, JPEG, GIF, BMP, TIFF).
    #[arg(long, value_name = "IMAGE")]
    pub image: PathBuf,
    /// Millimetres per pixel: the world is X = u S, Y = -v S (y up).
    #[arg(long, value_name = "S", required_unless_present = "homography")]
    pub px_mm: Option<f64>,
    /// A JSON file with the 3 x 3 row-major matrix mapping (u, v, 1) to table mm.
    #[arg(long, value_name = "H.json", conflicts_with = "px_mm")]
    pub homography: Option<PathBuf>,
    #[command(flatten)]
    pub gripper: GripperArgs,
    /// The part's CAD outline, registered to the contour: the part analysed is this
    /// outline, and only its pose comes from the image.
    #[arg(long, value_name = "PART.json|dxf|svg")]
    pub part: Option<PathBuf>,
    // How --part, when a drawing, is read.
    #[command(flatten)]
    pub read: DrawingArgs,
    /// The grey threshold on the 0-255 scale (auto: Otsu's).
    #[arg(long, value_name = "auto|0-255", default_value = "auto")]
    pub threshold: String,
    /// Which side of the threshold the part is (auto: the class that covers less of the
    /// image's border).
    #[arg(long, default_value = "auto", value_parser = ["auto", "dark", "light"])]
    pub polarity: String,
    /// Largest distance between the traced contour and its polygon, in pixels.
    #[arg(long, value_name = "E", default_value_t = formcage::plan::DEFAULT_SIMPLIFY_PX)]
    pub simplify_px: f64,
    /// Largest registration distance with --part, in pixels.
    #[arg(long, value_name = "PX", default_value_t = formcage::plan::DEFAULT_FIT_PX)]
    pub fit_px: f64,
    #[command(flatten)]
    pub size: GridSize<{ pipeline::DEFAULT_GRID.0 }, { pipeline::DEFAULT_GRID.1 }>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Output folder (default: out/<image name>_plan).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print plan.json on stdout.
    #[arg(long)]
    pub json: bool,
    /// Squeeze the part in the rigid-body engine from the planned start and from N poses
    /// around it within the margin; the summary goes into plan.json's `verify`, every
    /// squeeze into verify.json.
    #[arg(long, value_name = "N")]
    pub verify: Option<usize>,
    /// Seed of the poses around the start (the same seed gives the same verify.json).
    #[arg(long, value_name = "S", default_value_t = 1, requires = "verify")]
    pub seed: u64,
}
