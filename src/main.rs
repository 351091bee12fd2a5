//! The `formcage` command line: parses flags, calls the library, prints, and turns errors
//! into one line on stderr and a non-zero exit.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};

use formcage::eval::{Backend, BackendChoice, Evaluator, GpuOptions};
use formcage::pipeline::{self, SurfaceSource};
use formcage::{GridAxes, Gripper, Origin, Part, Stroke};

/// Writes to stdout, returning an error instead of panicking when stdout is closed or
/// full: a closed pipe (`formcage analyze --json | head`) ends the run quietly (see
/// `main`), any other write error is a one-line error.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($t)*).context("writing to stdout")
    }};
}

macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($t)*).context("writing to stdout")
    }};
}

/// Exit status of a run that worked but found nothing to recommend: `adjust` without a
/// V-bottom in form closure, `design` without a placement (1 is an error, 0 success).
const NOT_FOUND: u8 = 2;

/// Exit status of a command line that does not parse (an unknown flag or command, a value
/// that does not parse, no command): EX_USAGE of sysexits.h, apart from 1 (an error) and
/// NOT_FOUND, so that a script can tell a mistyped call from "nothing found".
const USAGE: u8 = 64;

#[derive(Parser)]
#[command(
    name = "formcage",
    version,
    args_override_self = true,
    about = "Form-closure caging grasps of polygons with a four-finger parallel-jaw gripper"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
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
}

#[derive(Args)]
struct ImportArgs {
    /// The drawing: PART.dxf or PART.svg.
    drawing: PathBuf,
    /// Largest distance between a curve and its polygon, in the drawing's units
    /// (default: 1e-4 of the outline's diameter).
    #[arg(long, value_name = "T")]
    chord_tol: Option<f64>,
    /// Only the entities on this DXF layer (SVG: inside the group or path with this id).
    #[arg(long, value_name = "NAME")]
    layer: Option<String>,
    /// The part file to write (default: the drawing's name with .json).
    #[arg(long, value_name = "PART.json")]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct BenchArgs {
    /// Backends to time, comma-separated: reference, cpu, gpu.
    #[arg(long, value_delimiter = ',', default_value = "reference,cpu,gpu", value_parser = parse_backend::<Backend>)]
    backend: Vec<Backend>,
    /// Square grid sizes n (n x n), comma-separated (default: 256 doubling to the largest
    /// that fits in memory, capped at 4096 on the CPU and 16384 on a GPU).
    #[arg(long, value_name = "N,N,...")]
    sizes: Option<String>,
    /// Small sizes, one repetition: under a minute on a laptop.
    #[arg(long)]
    quick: bool,
    /// Print {"results": [...], "store_floor": [...]} on stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Where to write the log-log plot of points/s against grid points.
    #[arg(long, value_name = "PNG", default_value = "out/bench/bench.png")]
    plot: PathBuf,
    /// Bundled part to time (see `formcage parts`).
    #[arg(long, default_value = "convex39")]
    part: String,
    /// Use the GPU adapter whose name contains this text.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
}

#[derive(Args)]
struct BatchArgs {
    /// The manifest (TOML); see the README and assets/batch.toml.
    manifest: PathBuf,
    /// Run only the I-th of N disjoint slices of the jobs (0 <= I < N).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// No progress output.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Clone)]
struct PartArgs {
    /// Part file {"name": ..., "units": "mm", "vertices": [[x, y], ...]}, or a DXF or SVG
    /// drawing of its outline (see `formcage import`).
    #[arg(long, value_name = "PART.json|dxf|svg")]
    object: Option<PathBuf>,
    /// Gripper file (TOML or JSON): fingers = [F1, F2, F3, F4], finger_radius, stroke.
    #[arg(long, value_name = "FILE")]
    gripper: Option<PathBuf>,
    /// Finger positions F1,F2 (upper plate),F3,F4 (lower plate); overrides the file.
    #[arg(long, value_name = "F1,F2,F3,F4", allow_hyphen_values = true)]
    fingers: Option<String>,
    /// Finger disc radius (0: point fingers); overrides the file.
    #[arg(long, value_name = "R", allow_hyphen_values = true)]
    finger_radius: Option<f64>,
    /// The plates' stroke MIN:MAX (G never below MIN; above MAX is escape).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    stroke: Option<String>,
    /// Object frame origin: the area centroid, or the file's own origin.
    #[arg(long, default_value = "centroid", value_parser = ["centroid", "file"])]
    origin: String,
}

#[derive(Args, Clone)]
struct GridArgs {
    /// x range MIN:MAX (default: wide enough to reach escape on both sides).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    x_range: Option<String>,
    /// Samples along x (inclusive of both ends).
    #[arg(long, default_value_t = pipeline::DEFAULT_GRID.0)]
    nx: usize,
    /// Samples along theta over one turn (periodic).
    #[arg(long, default_value_t = pipeline::DEFAULT_GRID.1)]
    ntheta: usize,
    /// auto (a hardware GPU if there is one, else CPU), cpu, gpu, or reference (slow f64).
    #[arg(long, default_value = "auto", value_parser = parse_backend::<BackendChoice>)]
    backend: BackendChoice,
    /// Use the GPU adapter whose name contains this text.
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
    /// Force GPU tiles of at most this many cells (testing, debugging).
    #[arg(long, value_name = "N")]
    max_tile_cells: Option<usize>,
}

#[derive(Args)]
struct SurfaceArgs {
    #[command(flatten)]
    part: PartArgs,
    #[command(flatten)]
    grid: GridArgs,
    /// Files to write, comma-separated: npy, json, png (the two heightmaps). npy and json
    /// are required (the surface and the folder's index); `npy,json` skips the PNGs.
    #[arg(long, value_name = "LIST", default_value = "npy,json,png")]
    outputs: String,
    /// Output folder (default: out/<part name>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct AnalyzeArgs {
    #[command(flatten)]
    part: PartArgs,
    #[command(flatten)]
    grid: GridArgs,
    /// Reuse the surface folder DIR (its surface.json gives the part, gripper and grid).
    #[arg(long, value_name = "DIR")]
    surface: Option<PathBuf>,
    /// Output folder (default: out/<part name>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print report.json on stdout (the summary goes to stderr).
    #[arg(long)]
    json: bool,
    /// Also run the paper's stepped Algorithm 2 with this level step.
    #[arg(long, value_name = "STEP")]
    dv: Option<f64>,
    /// Drop minima shallower than this (units of G; default 1e-4 of the part's diameter).
    #[arg(long, value_name = "G")]
    persistence: Option<f64>,
    /// Report at most N distinct basins, the deepest (the rest are counted and listed in
    /// report.json's `omitted`).
    #[arg(long, value_name = "N", default_value_t = formcage::analysis::AnalyzeOptions::default().max_basins)]
    max_basins: usize,
    /// Also squeeze the part in the rigid-body engine from N starts per basin (see
    /// `verify`): the summary goes into report.json, every squeeze into verify.json.
    #[arg(long, value_name = "N")]
    verify: Option<usize>,
}

#[derive(Args)]
struct VerifyArgs {
    /// The part, gripper and grid, as for `analyze` (analysed here first).
    #[command(flatten)]
    analyze: AnalyzeArgs,
    /// Check the analysis folder DIR instead (its report.json, and its surface when it
    /// holds one); verify.json and the pictures go to --out (default: DIR).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["object", "gripper", "fingers", "surface"])]
    report: Option<PathBuf>,
    /// Starts per basin: half in its funnel, half in its cage outside the funnel.
    #[arg(long, value_name = "N", default_value_t = formcage::verify::VerifyOptions::default().starts)]
    starts: usize,
    /// Seed of the starts (the same seed gives the same verify.json).
    #[arg(long, value_name = "S", default_value_t = formcage::verify::VerifyOptions::default().seed)]
    seed: u64,
    /// Only the K deepest basins.
    #[arg(long, value_name = "K")]
    basins: Option<usize>,
}

/// Where the fingers may go (adjust and design).
#[derive(Args)]
struct LimitArgs {
    /// Every finger must stay in MIN:MAX (the plates' slides).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    finger_range: Option<String>,
    /// F1, F2 must stay in MIN:MAX (the upper plate's slide; overrides --finger-range).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    upper_range: Option<String>,
    /// F3, F4 must stay in MIN:MAX (the lower plate's slide; overrides --finger-range).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    lower_range: Option<String>,
    /// The two fingers of a plate stay at least this far apart.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    min_spacing: f64,
}

impl LimitArgs {
    fn limits(&self) -> Result<formcage::design::FingerLimits> {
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
struct AdjustArgs {
    #[command(flatten)]
    part: PartArgs,
    /// Opening per step of each plate (default: 1 % of the part's diameter).
    #[arg(long, value_name = "DL")]
    dl: Option<f64>,
    /// At most this many openings.
    #[arg(long, default_value_t = 60)]
    max_steps: usize,
    #[command(flatten)]
    limits: LimitArgs,
    /// Grid of each re-evaluation.
    #[arg(long, default_value_t = pipeline::COARSE_GRID.0)]
    nx: usize,
    #[arg(long, default_value_t = pipeline::COARSE_GRID.1)]
    ntheta: usize,
    /// auto, cpu, gpu or reference.
    #[arg(long, default_value = "auto", value_parser = parse_backend::<BackendChoice>)]
    backend: BackendChoice,
    /// Output folder (default: out/<part name>-adjust).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print adjust.json on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct DesignArgs {
    /// The parts (JSON files).
    #[arg(long, num_args = 1.., required = true, value_name = "PART.json")]
    objects: Vec<PathBuf>,
    /// Finger spacing range on a plate, MIN:MAX (default: 0.1 to 1.6 of the largest part radius).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    spacing: Option<String>,
    /// Plate offset range (the pair's centre), MIN:MAX (default: 0:0, centred).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    offset: Option<String>,
    /// Step of both sweeps (default: 1/20 of the spacing range).
    #[arg(long, value_name = "STEP")]
    step: Option<f64>,
    /// Search the lower plate's spacing and offset independently of the upper one's.
    #[arg(long)]
    independent_plates: bool,
    /// Finger disc radius.
    #[arg(long, default_value_t = 0.0)]
    finger_radius: f64,
    /// The plates' stroke MIN:MAX.
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    stroke: Option<String>,
    #[command(flatten)]
    limits: LimitArgs,
    /// Grid of each evaluation (coarse: the search evaluates many).
    #[arg(long, default_value_t = 160)]
    nx: usize,
    #[arg(long, default_value_t = 240)]
    ntheta: usize,
    /// auto, cpu, gpu or reference (slow).
    #[arg(long, default_value = "auto", value_parser = parse_backend::<BackendChoice>)]
    backend: BackendChoice,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/design")]
    out: PathBuf,
    /// Print design.json on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct DemoArgs {
    /// Which bundled part (see `formcage parts`).
    #[arg(long, default_value = "convex39")]
    part: String,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/demo")]
    out: PathBuf,
    /// auto, cpu, gpu or reference.
    #[arg(long, default_value = "auto", value_parser = parse_backend::<BackendChoice>)]
    backend: BackendChoice,
}

fn main() -> ExitCode {
    // Mesa's Vulkan device-select layer complains on stderr on headless machines (no
    // XDG_RUNTIME_DIR); it adds nothing here. Set before any thread exists.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(&e),
    };
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("FORMCAGE_LOG"))
        .with_writer(std::io::stderr)
        .init();
    // Ctrl-C and SIGTERM remove the temporaries being written (a SIGKILL's are removed
    // by the next run into the folder), then exit as the shell expects.
    let _ = ctrlc::set_handler(|| {
        formcage::output::atomic::remove_all_temporaries();
        std::process::exit(130);
    });
    match run(cli) {
        Ok(code) => code,
        Err(e) if is_broken_pipe(&e) => {
            // The reader went away (`| head`): nothing is wrong, as with ripgrep.
            ExitCode::SUCCESS
        }
        Err(e) => {
            // One line: the chain of contexts joined by ': '.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("formcage: error: {msg}");
            ExitCode::FAILURE
        }
    }
}

/// Ends a run whose command line did not parse: `--help` and `--version` print as clap
/// prints them (status 0); anything else is one line on stderr and status USAGE.
fn usage_error(e: &clap::Error) -> ExitCode {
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

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli) -> Result<ExitCode> {
    let ok = |r: Result<()>| r.map(|()| ExitCode::SUCCESS);
    match cli.cmd {
        Cmd::Surface(a) => ok(cmd_surface(a)),
        Cmd::Analyze(a) => ok(cmd_analyze(a)),
        Cmd::Verify(a) => ok(cmd_verify(a)),
        Cmd::Adjust(a) => cmd_adjust(a),
        Cmd::Design(a) => cmd_design(a),
        Cmd::Demo(a) => ok(cmd_demo(a)),
        Cmd::GpuInfo => ok(out!("{}", formcage::eval::gpu::gpu_info_text())),
        Cmd::Bench(a) => ok(cmd_bench(a)),
        Cmd::Batch(a) => ok(cmd_batch(a)),
        Cmd::Import(a) => ok(cmd_import(a)),
        Cmd::Parts => ok((|| {
            for (name, pj, _) in pipeline::bundled::PARTS {
                let desc = serde_json::from_str::<serde_json::Value>(pj)
                    .ok()
                    .and_then(|v| v["description"].as_str().map(String::from))
                    .unwrap_or_default();
                outln!("{name:<10} {desc}")?;
            }
            Ok(())
        })()),
    }
}

/// `--backend` (a choice, or for `bench` each backend of the list): one line when wrong,
/// naming the values.
fn parse_backend<T: std::str::FromStr<Err = formcage::Error>>(s: &str) -> Result<T, String> {
    s.parse().map_err(|e: formcage::Error| e.to_string())
}

/// Opens the run's evaluator once and prints the warnings of opening it.
fn open_evaluator(choice: BackendChoice, gpu: &GpuOptions) -> Result<Evaluator> {
    let ev = Evaluator::open(choice, gpu)?;
    print_warnings(&ev);
    Ok(ev)
}

/// Prints the evaluator's warnings not printed yet (the library prints nothing).
fn print_warnings(ev: &Evaluator) {
    for w in ev.take_warnings() {
        eprintln!("warning: {w}");
    }
}

/// The default output folder of a part: out/<name as a safe path component><suffix>; a
/// name such as "../../etc/evil" or "/etc/evil" stays inside out/.
fn default_out(name: &str, suffix: &str) -> PathBuf {
    PathBuf::from("out").join(format!(
        "{}{suffix}",
        formcage::output::names::safe_component(name)
    ))
}

/// `MIN:MAX` with MIN < MAX.
fn parse_range(s: &str, what: &str) -> Result<(f64, f64)> {
    let (a, b) = parse_pair(s, what)?;
    if a >= b {
        bail!("{what} '{s}' must be finite with MIN < MAX");
    }
    Ok((a, b))
}

/// `MIN:MAX` with MIN <= MAX (a sweep may be a single value, as `--offset 0:0`).
fn parse_bounds(s: &str, what: &str) -> Result<(f64, f64)> {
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

fn cmd_import(a: ImportArgs) -> Result<()> {
    use formcage::model::cad::{self, ImportOptions};
    let opts = ImportOptions {
        chord_tol: a.chord_tol,
        layer: a.layer.clone(),
    };
    let out = match a.out {
        Some(o) => o,
        None => {
            let o = a.drawing.with_extension("json");
            if o == a.drawing {
                bail!(
                    "{} already ends in .json; give the drawing (.dxf, .svg) or --out",
                    a.drawing.display()
                );
            }
            o
        }
    };
    let outline = cad::load_outline(&a.drawing, &opts)?;
    // The polygon written is one the other commands accept.
    let part = Part::from_outline(&outline, &a.drawing, Origin::File)?;
    for w in part.warnings() {
        eprintln!("warning: {}: {w}", a.drawing.display());
    }
    let text = cad::part_json(&outline, &a.drawing);
    formcage::output::write_atomic(&out, |w| w.write_all(text.as_bytes()))?;
    outln!(
        "{}: {}, {} vertices, units {}, chord tolerance {:.3e}, {} hole{} ignored -> {}",
        a.drawing.display(),
        outline.entity,
        part.vertices().len(),
        outline.units,
        outline.chord_tol,
        outline.ignored.len(),
        if outline.ignored.len() == 1 { "" } else { "s" },
        out.display()
    )
}

fn load_inputs(a: &PartArgs) -> Result<(Part, Gripper)> {
    let origin = if a.origin == "file" {
        Origin::File
    } else {
        Origin::Centroid
    };
    let object = a
        .object
        .as_ref()
        .context("give the part with --object PART.json")?;
    let part = Part::load(object, origin)?;
    for w in part.warnings() {
        eprintln!("warning: {}: {w}", object.display());
    }
    // Flags override what a --gripper file says (documented in the README).
    let fingers = a
        .fingers
        .as_deref()
        .map(Gripper::parse_fingers)
        .transpose()
        .context("--fingers")?;
    let stroke = a
        .stroke
        .as_deref()
        .map(Stroke::parse)
        .transpose()
        .context("--stroke")?;
    let gripper = match (&a.gripper, fingers) {
        (Some(p), _) => Gripper::load(p)?.with(fingers, a.finger_radius, stroke)?,
        (None, Some(f)) => Gripper::new(
            f,
            a.finger_radius.unwrap_or(0.0),
            stroke.unwrap_or_default(),
        )?,
        (None, None) => bail!("give the fingers with --fingers F1,F2,F3,F4 or a --gripper file"),
    };
    Ok((part, gripper))
}

fn grid_from(
    g: &GridArgs,
    part: &Part,
    gripper: &Gripper,
) -> Result<(GridAxes, BackendChoice, GpuOptions)> {
    // The part and gripper within the range f32 and f64 can hold, before a grid is built
    // from them (fingers at 1e308 would overflow the default x range).
    formcage::eval::check_representable(part, gripper, None)?;
    let (lo, hi) = match &g.x_range {
        Some(s) => parse_range(s, "--x-range")?,
        None => pipeline::default_x_range(part, gripper),
    };
    let axes = GridAxes::new(lo, hi, g.nx, g.ntheta)?;
    if g.max_tile_cells == Some(0) {
        bail!("--max-tile-cells must be at least 1");
    }
    Ok((
        axes,
        g.backend,
        GpuOptions {
            adapter: g.adapter.clone(),
            // Evaluator::open decides: gpu takes any adapter, auto a hardware one.
            allow_software: false,
            max_tile_cells: g.max_tile_cells,
        },
    ))
}

fn print_surface_summary(part: &Part, run: &pipeline::SurfaceRun, out: &Path) -> Result<()> {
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

fn cmd_surface(a: SurfaceArgs) -> Result<()> {
    // Parsed here, not by clap, so a bad list is one line and exit 1 like any bad input.
    let outputs = formcage::output::Outputs::parse(&a.outputs)
        .with_context(|| format!("--outputs {}", a.outputs))?;
    let (part, gripper) = load_inputs(&a.part)?;
    let (axes, choice, gpu) = grid_from(&a.grid, &part, &gripper)?;
    let out = a.out.unwrap_or_else(|| default_out(part.name(), ""));
    let ev = open_evaluator(choice, &gpu)?;
    let run = pipeline::surface_job(&ev, &part, &gripper, &axes, &out, outputs)?;
    print_warnings(&ev);
    print_surface_summary(&part, &run, &out)
}

fn analyze_options(
    dv: Option<f64>,
    persistence: Option<f64>,
    max_basins: usize,
) -> Result<formcage::analysis::AnalyzeOptions> {
    if max_basins == 0 {
        bail!("--max-basins must be at least 1");
    }
    if let Some(v) = dv {
        if !(v.is_finite() && v > 0.0) {
            bail!("--dv {v} must be a positive number");
        }
    }
    if let Some(p) = persistence {
        if !(p.is_finite() && p >= 0.0) {
            bail!("--persistence {p} must be a non-negative number");
        }
    }
    Ok(formcage::analysis::AnalyzeOptions {
        dv,
        persistence_tolerance: persistence,
        max_basins,
        ..Default::default()
    })
}

fn print_analysis(run: &pipeline::AnalyzeRun, out: &Path, json: bool) -> Result<()> {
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

fn cmd_analyze(a: AnalyzeArgs) -> Result<()> {
    let plan = a.verify.map(|_| VerifyPlan {
        starts: None,
        seed: formcage::verify::VerifyOptions::default().seed,
        basins: None,
    });
    if a.verify == Some(0) {
        bail!("--verify must be at least 1");
    }
    analyze_and_verify(a, plan)
}

/// `analyze`, and `verify` from analyze's flags.
fn analyze_and_verify(a: AnalyzeArgs, verify: Option<VerifyPlan>) -> Result<()> {
    let opts = analyze_options(a.dv, a.persistence, a.max_basins)?;
    // Only a surface computed here needs an evaluator.
    let opened: Evaluator;
    let (part, gripper, axes, source, ev) = match &a.surface {
        Some(dir) => {
            let (s, meta) = formcage::output::read_surface_dir(dir)?;
            if a.part.object.is_some() || a.part.fingers.is_some() || a.part.gripper.is_some() {
                eprintln!("warning: --surface given: the part, gripper and grid come from {}/surface.json", dir.display());
            }
            let source = SurfaceSource::Reuse(s, Some(dir));
            (meta.object, meta.gripper, meta.axes, source, None)
        }
        None => {
            let (part, gripper) = load_inputs(&a.part)?;
            let (axes, choice, gpu) = grid_from(&a.grid, &part, &gripper)?;
            opened = open_evaluator(choice, &gpu)?;
            let source = SurfaceSource::Evaluate(&opened);
            (part, gripper, axes, source, Some(&opened))
        }
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| default_out(part.name(), ""));
    let vopts = verify.map(|v| formcage::verify::VerifyOptions {
        starts: v.starts.unwrap_or(a.verify.unwrap_or(0)),
        seed: v.seed,
        basins: v.basins,
        ..Default::default()
    });
    let bar = SqueezeBar::new(a.json);
    let (run, checked) = pipeline::analyze_verify_job(
        &part,
        &gripper,
        &axes,
        source,
        &opts,
        vopts.as_ref(),
        &|n, total| bar.tick(n, total),
        &out,
    )?;
    bar.finish();
    if let Some(ev) = ev {
        print_warnings(ev);
    }
    match (checked, verify) {
        (Some(c), Some(v)) if v.starts.is_some() => print_verify(&c, &run.report, &out, a.json),
        (Some(c), _) => {
            print_analysis(&run, &out, a.json)?;
            eprint!("verify: {}", c.report.summary_text(&run.report));
            Ok(())
        }
        _ => print_analysis(&run, &out, a.json),
    }
}

/// What `verify` adds to an analysis run.
#[derive(Clone, Copy)]
struct VerifyPlan {
    /// Some: the `verify` command (its output is verify.json); None: `analyze --verify`.
    starts: Option<usize>,
    seed: u64,
    basins: Option<usize>,
}

/// The progress of the squeezes: a bar on a terminal, nothing otherwise.
struct SqueezeBar(Option<indicatif::ProgressBar>);

impl SqueezeBar {
    fn new(quiet: bool) -> SqueezeBar {
        use std::io::IsTerminal;
        SqueezeBar((!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} squeezes, {elapsed} elapsed, eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        }))
    }
    fn tick(&self, n: usize, total: usize) {
        if let Some(b) = &self.0 {
            b.set_length(total as u64);
            b.set_position(n as u64);
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

fn print_verify(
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

fn cmd_verify(a: VerifyArgs) -> Result<()> {
    if a.analyze.verify.is_some() {
        bail!("--verify belongs to analyze; verify takes --starts N");
    }
    if a.starts == 0 {
        bail!("--starts must be at least 1");
    }
    // As --starts: zero basins would be a run that checks nothing and says ok.
    if a.basins == Some(0) {
        bail!("--basins must be at least 1");
    }
    let plan = VerifyPlan {
        starts: Some(a.starts),
        seed: a.seed,
        basins: a.basins,
    };
    let Some(dir) = &a.report else {
        return analyze_and_verify(a.analyze, Some(plan));
    };
    let vopts = formcage::verify::VerifyOptions {
        starts: a.starts,
        seed: a.seed,
        basins: a.basins,
        ..Default::default()
    };
    let out = a.analyze.out.clone().unwrap_or_else(|| dir.clone());
    // Only a folder without its surface needs an evaluator (the report's grid, again).
    let ev = Evaluator::cpu();
    let bar = SqueezeBar::new(a.analyze.json);
    let (report, run, _) =
        pipeline::verify_report_job(&ev, dir, &vopts, &|n, t| bar.tick(n, t), &out)?;
    bar.finish();
    print_verify(&run, &report, &out, a.analyze.json)
}

fn cmd_demo(a: DemoArgs) -> Result<()> {
    let (part, gripper) = pipeline::bundled_part(&a.part, Origin::Centroid)?;
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let (nx, nt) = pipeline::DEFAULT_GRID;
    let axes = GridAxes::new(lo, hi, nx, nt)?;
    let ev = open_evaluator(a.backend, &GpuOptions::default())?;
    eprintln!(
        "demo: bundled part '{}' ({} vertices), fingers {:?}",
        part.name(),
        part.vertices().len(),
        gripper.fingers()
    );
    let opts = formcage::analysis::AnalyzeOptions::default();
    // The demo checks its own report in the rigid-body engine too.
    let vopts = formcage::verify::VerifyOptions::default();
    let bar = SqueezeBar::new(false);
    let (run, checked) = pipeline::analyze_verify_job(
        &part,
        &gripper,
        &axes,
        SurfaceSource::Evaluate(&ev),
        &opts,
        Some(&vopts),
        &|n, t| bar.tick(n, t),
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

fn cmd_bench(a: BenchArgs) -> Result<()> {
    let (part, gripper) = pipeline::bundled_part(&a.part, Origin::Centroid)?;
    let sizes = match &a.sizes {
        Some(s) => s
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&n| n >= 2)
                    .with_context(|| format!("--sizes: '{t}' is not a grid size >= 2"))
            })
            .collect::<Result<Vec<_>>>()?,
        None => vec![],
    };
    let opts = formcage::bench::BenchOptions {
        sizes,
        backends: a.backend,
        quick: a.quick,
        part,
        gripper,
        gpu: GpuOptions {
            adapter: a.adapter.clone(),
            // The bench opens `gpu` as exactly that: any adapter, software included.
            allow_software: true,
            max_tile_cells: None,
        },
    };
    let report = formcage::bench::run(&opts)?;
    if let Some(dir) = a.plot.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    report.write_plot(&a.plot)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
        eprint!("{}", report.table());
    } else {
        out!("{}", report.table())?;
    }
    eprintln!("plot: {}", a.plot.display());
    Ok(())
}

/// How `batch` shows progress: a bar on a terminal, a line per job on a pipe, or nothing.
enum Progress {
    Bar(indicatif::ProgressBar),
    Lines,
    Quiet,
}

impl Progress {
    fn new(quiet: bool) -> Progress {
        use std::io::IsTerminal;
        if quiet {
            Progress::Quiet
        } else if std::io::stderr().is_terminal() {
            // Its length is set by the first event (the shard's job count).
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} jobs, {elapsed} elapsed, eta {eta} {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            Progress::Bar(b)
        } else {
            Progress::Lines
        }
    }

    fn event(&mut self, e: &formcage::batch::JobEvent) {
        use formcage::batch::JobStatus;
        let (n, total, key) = (e.index + 1, e.total, e.key);
        match self {
            Progress::Quiet => {}
            Progress::Lines => match e.status {
                JobStatus::Started => {}
                JobStatus::Skipped => eprintln!("[{n}/{total}] {key}: complete, skipped"),
                JobStatus::Done { seconds } => {
                    eprintln!("[{n}/{total}] {key}: done in {seconds:.2} s")
                }
                JobStatus::Failed { error } => eprintln!("[{n}/{total}] {key}: FAILED: {error}"),
            },
            Progress::Bar(b) => {
                if b.length() != Some(total as u64) {
                    b.set_length(total as u64);
                }
                match e.status {
                    JobStatus::Started => b.set_message(key.to_string()),
                    JobStatus::Failed { error } => {
                        b.println(format!("[{n}/{total}] {key}: FAILED: {error}"));
                        b.inc(1);
                    }
                    JobStatus::Skipped | JobStatus::Done { .. } => b.inc(1),
                }
            }
        }
    }

    fn finish(self) {
        if let Progress::Bar(b) = self {
            b.finish_and_clear();
        }
    }
}

fn cmd_batch(a: BatchArgs) -> Result<()> {
    let manifest = formcage::batch::Manifest::load(&a.manifest)?;
    let shard = match &a.shard {
        Some(s) => formcage::batch::Shard::parse(s).context("--shard")?,
        None => formcage::batch::Shard::ALL,
    };
    // One evaluator for every job of the run.
    let ev = open_evaluator(manifest.backend(), &GpuOptions::default())?;
    let mut progress = Progress::new(a.quiet);
    let report = formcage::batch::run(&ev, &manifest, shard, &mut |e| progress.event(e));
    progress.finish();
    print_warnings(&ev);
    let report = report?;
    eprintln!(
        "batch: {} done, {} already complete, {} failed; summary in {}",
        report.done.len(),
        report.skipped.len(),
        report.failed.len(),
        manifest.out.join("index.html").display()
    );
    if !report.failed.is_empty() {
        for (k, e) in &report.failed {
            eprintln!("  failed: {k}: {e}");
        }
        bail!(
            "{} of {} jobs failed",
            report.failed.len(),
            report.done.len() + report.skipped.len() + report.failed.len()
        );
    }
    Ok(())
}

fn cmd_adjust(a: AdjustArgs) -> Result<ExitCode> {
    use formcage::design::adjust;
    let (part, gripper) = load_inputs(&a.part)?;
    let limits = a.limits.limits()?;
    if let Some(d) = a.dl {
        if !(d.is_finite() && d > 0.0) {
            bail!("--dl {d} must be a positive number");
        }
    }
    GridAxes::new(0.0, 1.0, a.nx, a.ntheta)?;
    formcage::output::figures::check_grid(a.nx, a.ntheta)?;
    let opts = adjust::AdjustOptions {
        dl: a.dl,
        max_steps: a.max_steps,
        limits,
        nx: a.nx,
        ntheta: a.ntheta,
    };
    let out = a.out.unwrap_or_else(|| default_out(part.name(), "-adjust"));
    // One evaluator for every step.
    let ev = open_evaluator(a.backend, &GpuOptions::default())?;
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

fn cmd_design(a: DesignArgs) -> Result<ExitCode> {
    use formcage::design::run::{self, DesignRequest};
    let parts = a
        .objects
        .iter()
        .map(|p| Part::load(p, Origin::Centroid))
        .collect::<std::result::Result<Vec<_>, _>>()?;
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
        nx: a.nx,
        ntheta: a.ntheta,
    };
    // Refuse a bad request before opening a device.
    run::options(&parts, &req)?;
    // One evaluator for the search and the chosen placement's analyses.
    let ev = open_evaluator(a.backend, &GpuOptions::default())?;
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
            let b = c.deepest.as_ref();
            msg += &format!(
                "  {}: deepest basin {} (form closure {}), depth {:.5}; pictures in {}/\n",
                c.part,
                b.map(|b| b.bottom.name()).unwrap_or("none"),
                b.map(|b| if b.form_closure { "yes" } else { "no" })
                    .unwrap_or("-"),
                b.map(|b| b.depth).unwrap_or(0.0),
                c.dir.display()
            );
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
