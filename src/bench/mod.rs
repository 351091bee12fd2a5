//! The grid-resolution benchmark behind `formcage bench`: backends (reference, cpu, gpu)
//! x square grids n x n on one part; a table, a JSON report and a log-log plot of grid
//! points per second against grid points.
//!
//! `points_per_s` is end to end: grid points over `total_s`, the time from the call to the
//! surface in host memory. `kernel_s` is the evaluation alone (GPU: timestamp queries where
//! the adapter has them), `transfer_s` the GPU upload plus readback (0 on the CPU paths).
//!
//! Each backend is opened once, as exactly that backend ([`Evaluator::open`] with no
//! `auto`), and its setup is not timed.
//!
//! Each backend but the reference is timed twice per grid: into a new surface (what
//! `Evaluator::evaluate` hands back; `points_per_s`) and into the buffer of one evaluated
//! before (`Evaluator::evaluate_into`; `reused_points_per_s`), which leaves out the
//! kernel's zeroing and mapping of the output's pages.
//!
//! The store floor ([`StoreFloor`]) of each grid size is measured in the same run, the
//! same two ways: one thread filling a freshly allocated f32 array of the grid's size (as
//! numpy's `np.full` does) and one already written (as `a.fill(v)` does). It is the
//! yardstick the CPU path is judged by, since absolute speeds differ by machine (the page
//! faults of a fresh 64 MiB array cost more on some VMs than the writing).

mod vertices;

pub use vertices::{edge_scatter, run_vertices, vertex_table, VertexOptions, VertexResult};

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::eval::gpu::{GpuEvaluator, GpuOptions, GpuTiming};
use crate::eval::{Backend, Evaluator};
use crate::model::{GridAxes, Gripper, Part};
use crate::output::figures::{self, Series};

/// The reference evaluator is O(N) per cell in f64: it runs only up to this n (n x n).
pub const REFERENCE_MAX_N: usize = 512;
/// A software adapter (lavapipe) is slower than the CPU path: default sizes stop here.
pub const SOFTWARE_GPU_MAX_N: usize = 4096;
/// Default largest n on a hardware GPU (bounded further by host memory).
pub const HARDWARE_GPU_MAX_N: usize = 32768;
/// Default largest n on the CPU path.
pub const CPU_MAX_N: usize = 16384;

/// What to run.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Square grid sizes n (n x n); empty: 256 doubling up to the largest that fits.
    pub sizes: Vec<usize>,
    /// The backends to time, in order; empty: all three.
    pub backends: Vec<Backend>,
    /// Small sizes and one repetition: under a minute on a 2-core CPU with lavapipe.
    pub quick: bool,
    pub part: Part,
    pub gripper: Gripper,
    pub gpu: GpuOptions,
}

/// One (backend, grid) measurement. The JSON field names are a contract.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    /// "reference", "cpu" or "gpu".
    pub backend: Backend,
    pub adapter: Option<String>,
    pub nx: usize,
    pub ntheta: usize,
    pub points_per_s: f64,
    pub kernel_s: f64,
    pub transfer_s: f64,
    pub total_s: f64,
    /// Grid points over `reused_s`; null for the reference (not timed that way).
    pub reused_points_per_s: Option<f64>,
    /// The time from the call to the surface in host memory when the output is the buffer
    /// of a surface evaluated before (`Evaluator::evaluate_into`).
    pub reused_s: Option<f64>,
}

/// The least wall time of `reps` runs of `f`.
fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The result of a host backend (no transfers: kernel = total) on an n x n grid.
fn host_result(backend: Backend, n: usize, secs: f64, reused_s: Option<f64>) -> BenchResult {
    BenchResult {
        backend,
        adapter: None,
        nx: n,
        ntheta: n,
        points_per_s: (n * n) as f64 / secs,
        kernel_s: secs,
        transfer_s: 0.0,
        total_s: secs,
        reused_points_per_s: reused_s.map(|t| (n * n) as f64 / t),
        reused_s,
    }
}

/// The store floor of an n x n grid: one thread writing a freshly allocated f32 array of
/// that many values (what numpy's `np.full` does, huge pages included where numpy would
/// use them), the pace no evaluator that hands back a new surface can beat by much on this
/// machine (its page faults included); and one
/// thread writing an array already written (numpy's `a.fill(v)`), the pace of an
/// evaluation into a reused buffer. The JSON field names are a contract.
#[derive(Debug, Clone, Serialize)]
pub struct StoreFloor {
    pub nx: usize,
    pub ntheta: usize,
    /// Values stored per second into a fresh array (the best of the runs).
    pub values_per_s: f64,
    pub secs: f64,
    /// Values stored per second into an array already written (the best of the runs).
    pub reused_values_per_s: f64,
    pub reused_secs: f64,
}

/// Measures the [`StoreFloor`] of n x n.
pub fn store_floor(n: usize, reps: usize) -> StoreFloor {
    store_floor_of(n, n, reps)
}

/// Measures the [`StoreFloor`] of nx x ntheta.
pub fn store_floor_of(nx: usize, ntheta: usize, reps: usize) -> StoreFloor {
    let cells = nx * ntheta;
    let secs = best_of(reps, || {
        // numpy's `np.full`: a new array, advised for huge pages as numpy advises its large
        // arrays (and as a surface is allocated), then filled.
        let mut v = crate::memory::zeroed_f32(cells);
        v.fill(f32::INFINITY);
        std::hint::black_box(&v);
    });
    let mut v = vec![0f32; cells];
    v.fill(1.0);
    let mut x = 2.0;
    let reused_secs = best_of(reps, || {
        v.fill(x);
        std::hint::black_box(&mut v);
        x += 1.0;
    });
    StoreFloor {
        nx,
        ntheta,
        values_per_s: cells as f64 / secs,
        secs,
        reused_values_per_s: cells as f64 / reused_secs,
        reused_secs,
    }
}

/// `{"results": [...], "store_floor": [...]}`; the notes (skipped sizes, kernel-time
/// source) go to the table.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BenchReport {
    pub results: Vec<BenchResult>,
    /// The store floor of each grid size timed, measured in the same run.
    pub store_floor: Vec<StoreFloor>,
    #[serde(skip)]
    pub notes: Vec<String>,
}

/// The grid for n x n: x over the fingers' span widened by the part's radius (so both
/// sides reach escape), theta over the full turn.
pub fn bench_axes(part: &Part, gripper: &Gripper, n: usize) -> Result<GridAxes> {
    let (lo, hi) = crate::pipeline::default_x_range(part, gripper);
    GridAxes::new(lo, hi, n, n)
}

fn fits_in_memory(n: usize) -> bool {
    // The surface plus the CPU comparison copy a caller may hold.
    GridAxes::new(0.0, 1.0, n, n).is_ok_and(|axes| axes.check_memory(8).is_ok())
}

fn doubling(max_n: usize) -> Vec<usize> {
    let mut v = Vec::new();
    let mut n = 256;
    while n <= max_n && fits_in_memory(n) {
        v.push(n);
        n *= 2;
    }
    v
}

/// The sizes a backend runs by default: 256 doubling up to its cap (and host memory).
fn default_sizes(b: Backend, ev: &Evaluator, quick: bool) -> Vec<usize> {
    let max_n = match b {
        Backend::Reference => {
            if quick {
                256
            } else {
                REFERENCE_MAX_N
            }
        }
        Backend::Cpu => {
            if quick {
                1024
            } else {
                CPU_MAX_N
            }
        }
        Backend::Gpu => match (ev.gpu().is_some_and(|g| g.info().software), quick) {
            (true, true) => 1024,
            (true, false) => SOFTWARE_GPU_MAX_N,
            (false, true) => 4096,
            (false, false) => HARDWARE_GPU_MAX_N,
        },
    };
    doubling(max_n)
}

/// Runs the benchmark. A backend that cannot open (no GPU adapter) is skipped with a
/// note; a failure while running is an error.
pub fn run(opts: &BenchOptions) -> Result<BenchReport> {
    let mut report = BenchReport::default();
    let mut backends: Vec<Backend> = if opts.backends.is_empty() {
        vec![Backend::Reference, Backend::Cpu, Backend::Gpu]
    } else {
        opts.backends.clone()
    };
    // Each backend once, in the order asked.
    let mut seen = std::collections::HashSet::new();
    backends.retain(|b| seen.insert(*b));
    for &n in &opts.sizes {
        if n < 2 {
            return Err(Error::Invalid(format!("bench size {n}: needs n >= 2")));
        }
    }
    let reps = |cells: usize| reps_for(opts, cells);
    for &b in &backends {
        let ev = match Evaluator::open(b.into(), &opts.gpu) {
            Ok(ev) => ev,
            Err(e) => {
                report.notes.push(format!("{b} skipped: {e}"));
                continue;
            }
        };
        let sizes: Vec<usize> = if !opts.sizes.is_empty() {
            opts.sizes.clone()
        } else {
            default_sizes(b, &ev, opts.quick)
        };
        if let Some(g) = ev.gpu() {
            // Warm-up: the first dispatch may compile the pipeline.
            let small = bench_axes(&opts.part, &opts.gripper, 64)?;
            g.evaluate(&opts.part, &opts.gripper, &small)?;
        }
        for n in sizes {
            let axes = bench_axes(&opts.part, &opts.gripper, n)?;
            if !report.store_floor.iter().any(|f| f.nx == n) {
                report
                    .store_floor
                    .push(store_floor(n, reps(axes.cells()).max(3)));
            }
            if b == Backend::Reference && n > REFERENCE_MAX_N {
                report.notes.push(format!(
                    "reference skipped at {n}^2 (capped at {REFERENCE_MAX_N}^2: it is O(N) per cell in f64)"
                ));
                continue;
            }
            let result = match ev.gpu() {
                Some(g) => time_gpu(g, &axes, opts, &mut report.notes)?,
                None => time_host(&ev, b, &axes, opts)?,
            };
            report.results.push(result);
        }
    }
    Ok(report)
}

/// Timings repeated per grid: one in a quick run and above 2048^2 cells, else three.
fn reps_for(opts: &BenchOptions, cells: usize) -> usize {
    if opts.quick || cells > 2048 * 2048 {
        1
    } else {
        3
    }
}

/// A host backend's timing on `axes`: no transfers, kernel = total.
fn time_host(
    ev: &Evaluator,
    b: Backend,
    axes: &GridAxes,
    opts: &BenchOptions,
) -> Result<BenchResult> {
    let n = axes.nx();
    let reps = |cells: usize| reps_for(opts, cells);
    let axes = *axes;
    // The CPU path is timed three
    // times up to 4096^2 (a fresh output's page faults vary from run to run).
    let fresh_reps = if b == Backend::Cpu && !opts.quick && n <= 4096 {
        3
    } else {
        reps(axes.cells())
    };
    let mut fault = None;
    let best = best_of(fresh_reps, || {
        if let Err(e) = ev.evaluate(&opts.part, &opts.gripper, &axes) {
            fault.get_or_insert(e);
        }
    });
    if let Some(e) = fault {
        return Err(e);
    }
    let reused = if b == Backend::Reference {
        None
    } else {
        // Into the buffer of a surface just evaluated (its pages already
        // written), the best of at least three.
        let mut s = ev.evaluate(&opts.part, &opts.gripper, &axes)?.0;
        let t = best_of(reps(axes.cells()).max(3), || {
            if let Err(e) = ev.evaluate_into(&opts.part, &opts.gripper, &axes, &mut s) {
                fault.get_or_insert(e);
            }
        });
        if let Some(e) = fault {
            return Err(e);
        }
        Some(t)
    };
    Ok(host_result(b, n, best, reused))
}

/// The GPU's timing on `axes`: the best total of fresh evaluations, and of evaluations
/// into a surface already written; a note where the kernel time is wall time.
fn time_gpu(
    g: &GpuEvaluator,
    axes: &GridAxes,
    opts: &BenchOptions,
    notes: &mut Vec<String>,
) -> Result<BenchResult> {
    let n = axes.nx();
    let cells = axes.cells() as f64;
    let reps = |cells: usize| reps_for(opts, cells);
    let axes = *axes;
    let mut best: Option<GpuTiming> = None;
    for _ in 0..reps(axes.cells()) {
        let (s, t) = g.evaluate(&opts.part, &opts.gripper, &axes)?;
        drop(s);
        if best.is_none_or(|b| t.total_s < b.total_s) {
            best = Some(t);
        }
    }
    let t = best.unwrap();
    let mut s = g.evaluate(&opts.part, &opts.gripper, &axes)?.0;
    let mut reused_s = f64::INFINITY;
    for _ in 0..reps(axes.cells()).max(3) {
        reused_s = reused_s.min(
            g.evaluate_into(&opts.part, &opts.gripper, &axes, &mut s)?
                .total_s,
        );
    }
    drop(s);
    if !t.kernel_from_timestamps && !notes.iter().any(|n| n.starts_with("gpu kernel")) {
        notes.push(
            "gpu kernel_s is submit-to-done wall time (no timestamp queries on this adapter)"
                .into(),
        );
    }
    Ok(BenchResult {
        backend: Backend::Gpu,
        adapter: Some(g.info().name.clone()),
        nx: n,
        ntheta: n,
        points_per_s: cells / t.total_s,
        kernel_s: t.kernel_s,
        transfer_s: t.upload_s + t.readback_s,
        total_s: t.total_s,
        reused_points_per_s: Some(cells / reused_s),
        reused_s: Some(reused_s),
    })
}

fn si(v: f64) -> String {
    let (d, s) = crate::output::figures::plots::si_prefix(v);
    format!("{:.2} {s}", v / d)
}

impl BenchReport {
    /// The human table (points/s end to end, and of the kernel alone).
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<10} {:>12} {:>14} {:>14} {:>14} {:>11} {:>11} {:>11}  {}\n",
            "backend",
            "grid",
            "points/s",
            "reused pts/s",
            "kernel pts/s",
            "kernel s",
            "transfer s",
            "total s",
            "adapter"
        );
        for r in &self.results {
            let pts = (r.nx * r.ntheta) as f64;
            s.push_str(&format!(
                "{:<10} {:>12} {:>14} {:>14} {:>14} {:>11.5} {:>11.5} {:>11.5}  {}\n",
                r.backend,
                format!("{}x{}", r.nx, r.ntheta),
                si(r.points_per_s),
                r.reused_points_per_s.map(si).unwrap_or_else(|| "-".into()),
                si(pts / r.kernel_s.max(1e-12)),
                r.kernel_s,
                r.transfer_s,
                r.total_s,
                r.adapter.as_deref().unwrap_or("-")
            ));
        }
        for f in &self.store_floor {
            let cpu = self
                .results
                .iter()
                .find(|r| r.backend == Backend::Cpu && r.nx == f.nx && r.ntheta == f.ntheta);
            s.push_str(&format!(
                "store floor {:>12}: {} values/s (one thread filling a fresh f32 array){}\n",
                format!("{}x{}", f.nx, f.ntheta),
                si(f.values_per_s),
                cpu.map(|r| format!(
                    "; cpu end to end = {:.2} of it",
                    r.points_per_s / f.values_per_s
                ))
                .unwrap_or_default()
            ));
            s.push_str(&format!(
                "store floor {:>12}: {} values/s (one thread filling an f32 array written before){}\n",
                format!("{}x{}", f.nx, f.ntheta),
                si(f.reused_values_per_s),
                cpu.and_then(|r| r.reused_points_per_s)
                    .map(|p| format!("; cpu into a reused buffer = {:.2} of it", p / f.reused_values_per_s))
                    .unwrap_or_default()
            ));
        }
        for n in &self.notes {
            s.push_str(&format!("note: {n}\n"));
        }
        s
    }

    /// A log-log PNG of points/s against grid points, one line per backend (and the GPU
    /// kernel alone, dashed), drawn by [`figures::bench_plot`]. Written under a temporary
    /// name, then renamed.
    pub fn write_plot(&self, path: &Path) -> Result<()> {
        let mut series: Vec<Series> = Vec::new();
        for r in &self.results {
            let pts = (r.nx * r.ntheta) as f64;
            let mut add = |name: String, y: f64, dashed: bool| {
                if let Some(s) = series.iter_mut().find(|s| s.name == name) {
                    s.points.push((pts, y));
                } else {
                    series.push(Series {
                        name,
                        points: vec![(pts, y)],
                        dashed,
                    });
                }
            };
            add(r.backend.to_string(), r.points_per_s, false);
            if r.backend == Backend::Gpu {
                add("gpu kernel".into(), pts / r.kernel_s.max(1e-12), true);
            }
        }
        figures::bench_plot(&series, path)
    }
}
