//! The WGSL path: `shaders/eval.wgsl` through wgpu, headless (no window, no surface).
//!
//! The host stage is the CPU path's (profile.rs, f64): per row and finger a list of slabs
//! with anchored primitives. Those lists are uploaded, and the shader evaluates one cell
//! per invocation with the same steps and f32 formulas as cpu.rs.
//!
//! - Adapter choice: our own (`select_adapter`): the instance honours `WGPU_BACKEND`
//!   (default: the primary backends), an adapter named by `GpuOptions::adapter` is found by
//!   case-insensitive substring of its name, otherwise the best hardware GPU (discrete, then
//!   integrated, then virtual/other), software rasterisers (llvmpipe/lavapipe) only when
//!   `allow_software`.
//! - Tiling: a grid is cut into bands of whole rows ("tiles") whose output fits the
//!   device's storage-binding, buffer and dispatch limits (and `max_tile_cells`); tiles are
//!   grouped into chunks evaluated in one submission each and streamed back into the host
//!   surface. Each cell's value does not depend on the tile it is in, so a tiled grid
//!   equals the untiled one bit for bit.
//! - Batching: many (part, gripper) pairs over one grid shape are tiles of the same chunks:
//!   one submission evaluates as many pairs as fit, with no round trip per pair.
//! - Faults (validation, out of memory, device lost) are caught with error scopes, the
//!   uncaptured-error handler and the device-lost callback, and become `Error::Gpu` naming
//!   the adapter; [`super::Evaluator`] falls back to the CPU path in `auto` mode.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::model::{GridAxes, Gripper, Part};

use super::cpu::params_for;
use super::params::EvalParams;
use super::profile::RowProfiles;
use super::Surface;

/// The WGSL source, validated by tests/naga_validate.rs.
pub const EVAL_WGSL: &str = include_str!("../../shaders/eval.wgsl");

/// Invocations per workgroup; keep in sync with `@workgroup_size` in shaders/eval.wgsl.
const WORKGROUP: u64 = 256;

/// The largest tile by default (cells): 64 Mi cells = 256 MiB of output per dispatch.
const DEFAULT_TILE_CELLS: u64 = 1 << 26;

/// The most output bytes one submission (chunk) holds before it is read back.
const CHUNK_BYTES: u64 = 512 << 20;

/// Options for the GPU path.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// Case-insensitive substring of the adapter's name; None: the best adapter.
    pub adapter: Option<String>,
    /// Whether an unnamed choice may take a software adapter (llvmpipe, lavapipe). An
    /// adapter picked by name is taken whatever its type.
    pub allow_software: bool,
    /// Upper bound on the cells of one tile (forces small tiles for tests and
    /// debugging); a tile always holds at least one whole row. It also caps a submission
    /// at four such tiles.
    pub max_tile_cells: Option<usize>,
}

/// What `formcage gpu-info` shows of an adapter, and what surface.json records.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub driver: String,
    pub driver_info: String,
    pub backend: String,
    pub device_type: String,
    /// A CPU rasteriser (llvmpipe, lavapipe, SwiftShader...).
    pub software: bool,
    /// Whether kernel times come from GPU timestamp queries.
    pub timestamp_query: bool,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
    pub min_storage_buffer_offset_alignment: u32,
    pub min_uniform_buffer_offset_alignment: u32,
}

impl AdapterSummary {
    fn of(adapter: &wgpu::Adapter) -> AdapterSummary {
        let info = adapter.get_info();
        let l = adapter.limits();
        AdapterSummary {
            software: is_software(&info),
            name: info.name,
            driver: info.driver,
            driver_info: info.driver_info,
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: format!("{:?}", info.device_type),
            timestamp_query: adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY),
            max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
            max_buffer_size: l.max_buffer_size,
            max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
            min_storage_buffer_offset_alignment: l.min_storage_buffer_offset_alignment,
            min_uniform_buffer_offset_alignment: l.min_uniform_buffer_offset_alignment,
        }
    }

    /// "name (driver driver_info, backend)" for messages.
    pub fn label(&self) -> String {
        let drv = format!("{} {}", self.driver, self.driver_info)
            .trim()
            .to_string();
        if drv.is_empty() {
            format!("{} ({})", self.name, self.backend)
        } else {
            format!("{} ({}, {})", self.name, drv, self.backend)
        }
    }
}

/// Time spent in one GPU evaluation, seconds.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct GpuTiming {
    /// The compute passes: from GPU timestamps when `kernel_from_timestamps`, otherwise the
    /// wall time from submit to completion (which then includes the upload's transfer).
    pub kernel_s: f64,
    /// Writing the profiles into device buffers (host side of the upload).
    pub upload_s: f64,
    /// Copying the results to mappable memory, mapping and copying into the surface.
    pub readback_s: f64,
    /// Building the row profiles on the host (f64).
    pub host_s: f64,
    /// Everything, from the call to the surface in host memory.
    pub total_s: f64,
    pub kernel_from_timestamps: bool,
}

fn is_software(info: &wgpu::AdapterInfo) -> bool {
    let n = info.name.to_lowercase();
    info.device_type == wgpu::DeviceType::Cpu
        || [
            "llvmpipe",
            "lavapipe",
            "softpipe",
            "swiftshader",
            "software",
        ]
        .iter()
        .any(|s| n.contains(s))
}

/// Rank of an adapter type for an unnamed choice: lower is better.
fn rank(info: &wgpu::AdapterInfo) -> u32 {
    if is_software(info) {
        return 4;
    }
    match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The backends the instance uses: `WGPU_BACKEND` (e.g. `vulkan`, `gl`, `metal`) when set,
/// otherwise the primary ones (Vulkan, Metal, DX12).
fn backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY)
}

fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
    desc.backends = backends();
    wgpu::Instance::new(desc)
}

fn enumerate(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(backends()))
}

/// Every adapter wgpu finds with the current `WGPU_BACKEND`.
pub fn list_adapters() -> Vec<AdapterSummary> {
    enumerate(&instance())
        .iter()
        .map(AdapterSummary::of)
        .collect()
}

/// The human table behind `formcage gpu-info`.
pub fn gpu_info_text() -> String {
    let list = list_adapters();
    let mut s = String::new();
    let env = std::env::var("WGPU_BACKEND").unwrap_or_default();
    s.push_str(&format!(
        "backends: {} ({})\n",
        format!("{:?}", backends()).to_lowercase(),
        if env.is_empty() {
            "default; set WGPU_BACKEND=vulkan|gl|metal|dx12 to choose".to_string()
        } else {
            format!("WGPU_BACKEND={env}")
        }
    ));
    if list.is_empty() {
        s.push_str(
            "no GPU adapter found: `--backend auto` uses the CPU path, `--backend gpu` fails.\n",
        );
        s.push_str("(on Debian/Ubuntu `apt-get install mesa-vulkan-drivers` gives the lavapipe software adapter)\n");
        return s;
    }
    for (k, a) in list.iter().enumerate() {
        s.push_str(&format!("[{k}] {}\n", a.name));
        s.push_str(&format!(
            "    type: {}{}   backend: {}\n",
            a.device_type,
            if a.software { " (software)" } else { "" },
            a.backend
        ));
        s.push_str(&format!("    driver: {} {}\n", a.driver, a.driver_info));
        s.push_str(&format!(
            "    max storage binding: {} MiB   max buffer: {} MiB   max workgroups/dim: {}\n",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension
        ));
        s.push_str(&format!(
            "    timestamp queries: {}   auto would {}\n",
            if a.timestamp_query { "yes" } else { "no" },
            if a.software {
                "skip it (software)"
            } else {
                "use it"
            }
        ));
    }
    s
}

/// Why no adapter was chosen: nothing suitable present (not a fault), or a fault.
pub(crate) enum SelectError {
    /// No adapter of the wanted kind is present.
    Absent(String),
    /// The named adapter is missing, or the device could not be made.
    Fault(String),
}

impl SelectError {
    fn message(&self) -> &str {
        match self {
            SelectError::Absent(m) | SelectError::Fault(m) => m,
        }
    }
}

fn select_adapter(
    instance: &wgpu::Instance,
    opts: &GpuOptions,
) -> std::result::Result<wgpu::Adapter, SelectError> {
    let all = enumerate(instance);
    let names = || {
        if all.is_empty() {
            "none".to_string()
        } else {
            all.iter()
                .map(|a| {
                    let i = a.get_info();
                    format!("'{}' ({:?})", i.name, i.device_type)
                })
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    if let Some(want) = &opts.adapter {
        let w = want.to_lowercase();
        let mut hits: Vec<wgpu::Adapter> = all
            .iter()
            .filter(|a| a.get_info().name.to_lowercase().contains(&w))
            .cloned()
            .collect();
        hits.sort_by_key(|a| rank(&a.get_info()));
        return hits.into_iter().next().ok_or_else(|| {
            SelectError::Fault(format!(
                "no adapter name contains '{want}' (adapters: {})",
                names()
            ))
        });
    }
    let mut cands: Vec<wgpu::Adapter> = all
        .iter()
        .filter(|a| opts.allow_software || !is_software(&a.get_info()))
        .cloned()
        .collect();
    cands.sort_by_key(|a| rank(&a.get_info()));
    cands.into_iter().next().ok_or_else(|| {
        if all.is_empty() {
            SelectError::Absent(format!(
                "no GPU adapter found (backends {:?}; set WGPU_BACKEND or install a Vulkan driver)",
                backends()
            ))
        } else {
            SelectError::Absent(format!("no hardware GPU adapter (adapters: {})", names()))
        }
    })
}

/// Faults reported outside error scopes (the uncaptured-error handler, device loss).
#[derive(Default)]
struct FaultSink {
    lost: Option<String>,
    uncaptured: Option<String>,
}

/// A device with the evaluation pipeline, reusable for many evaluations.
pub struct GpuEvaluator {
    summary: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    timestamps: bool,
    limits: wgpu::Limits,
    max_tile_cells: Option<usize>,
    faults: Arc<Mutex<FaultSink>>,
}

/// One band of whole rows of one job.
#[derive(Debug, Clone, Copy)]
struct Tile {
    job: usize,
    j0: usize,
    j1: usize,
}

impl GpuEvaluator {
    /// Picks the adapter per `opts` and builds the device and pipeline.
    pub fn new(opts: &GpuOptions) -> Result<GpuEvaluator> {
        Self::build(opts).map_err(|e| Error::Gpu(e.message().to_string()))
    }

    /// Like `new`, telling an absent adapter (auto's quiet fallback) from a fault.
    pub(crate) fn build(opts: &GpuOptions) -> std::result::Result<GpuEvaluator, SelectError> {
        let instance = instance();
        let adapter = select_adapter(&instance, opts)?;
        let summary = AdapterSummary::of(&adapter);
        let fault = |m: String| SelectError::Fault(format!("{m} (adapter {})", summary.label()));
        let timestamps = summary.timestamp_query;
        let mut features = wgpu::Features::empty();
        if timestamps {
            features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        // The adapter's own limits: the largest buffers and bindings it allows.
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("formcage"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| fault(format!("cannot open the device: {e}")))?;
        let faults = Arc::new(Mutex::new(FaultSink::default()));
        {
            let f = faults.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                let mut f = f.lock().unwrap();
                if f.uncaptured.is_none() {
                    f.uncaptured = Some(e.to_string());
                }
            }));
            let f = faults.clone();
            device.set_device_lost_callback(move |reason, msg| {
                f.lock().unwrap().lost = Some(format!("device lost ({reason:?}): {msg}"));
            });
        }
        let scopes = Scopes::push(&device);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("eval.wgsl"),
            source: wgpu::ShaderSource::Wgsl(EVAL_WGSL.into()),
        });
        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("eval"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<EvalParams>() as u64
                        ),
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("eval"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("eval"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = scopes.pop() {
            return Err(fault(format!("building the shader pipeline failed: {e}")));
        }
        let ev = GpuEvaluator {
            summary,
            device,
            queue,
            pipeline,
            layout,
            timestamps,
            limits,
            max_tile_cells: opts.max_tile_cells,
            faults,
        };
        ev.check_faults()
            .map_err(|e| SelectError::Fault(e.to_string()))?;
        Ok(ev)
    }

    /// The adapter in use.
    pub fn info(&self) -> &AdapterSummary {
        &self.summary
    }

    fn err(&self, msg: impl std::fmt::Display) -> Error {
        Error::Gpu(format!("{msg} (adapter {})", self.summary.label()))
    }

    fn check_faults(&self) -> Result<()> {
        let f = self.faults.lock().unwrap();
        if let Some(m) = &f.lost {
            return Err(self.err(m));
        }
        if let Some(m) = &f.uncaptured {
            return Err(self.err(m));
        }
        Ok(())
    }

    /// G over `axes` for one pair, with the time it took.
    pub fn evaluate(
        &self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
    ) -> Result<(Surface, GpuTiming)> {
        let (mut v, t) = self.run(&[(part, gripper)], axes)?;
        Ok((v.pop().unwrap(), t))
    }

    /// G over `axes` for many pairs: the pairs are tiles of the same submissions (as many
    /// per submission as fit in `CHUNK_BYTES` of output), without a round trip per pair.
    pub fn evaluate_batch(
        &self,
        jobs: &[(Part, Gripper)],
        axes: &GridAxes,
    ) -> Result<Vec<Surface>> {
        let refs: Vec<(&Part, &Gripper)> = jobs.iter().map(|(p, g)| (p, g)).collect();
        self.run(&refs, axes).map(|(v, _)| v)
    }

    /// Like `evaluate_batch`, with the timing of the whole batch.
    pub fn evaluate_batch_timed(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
    ) -> Result<(Vec<Surface>, GpuTiming)> {
        self.run(jobs, axes)
    }

    /// The largest tile in cells: the device's storage-binding and buffer limits, the
    /// dispatch limit, the default and `max_tile_cells`.
    fn tile_cells_limit(&self, nx: usize) -> Result<u64> {
        let l = &self.limits;
        let by_binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) / 4;
        // Workgroups: (groups per row) x rows folded into x, y <= max per dimension.
        let maxdim = l.max_compute_workgroups_per_dimension.max(1) as u64;
        let per_row = (nx as u64).div_ceil(WORKGROUP);
        let by_dispatch = maxdim * maxdim / per_row.max(1) * nx as u64;
        // Cell indices inside a tile are u32 in the shader.
        let by_index = u32::MAX as u64;
        let hw = by_binding
            .min(by_dispatch)
            .min(by_index)
            .min(DEFAULT_TILE_CELLS.max(nx as u64));
        if (nx as u64) > by_binding.min(by_dispatch).min(by_index) {
            return Err(self.err(format!(
                "one row of {nx} cells exceeds the device's limits ({} cells per binding)",
                by_binding.min(by_index)
            )));
        }
        Ok(match self.max_tile_cells {
            Some(m) => hw.min(m as u64),
            None => hw,
        })
    }

    fn run(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
    ) -> Result<(Vec<Surface>, GpuTiming)> {
        let t_start = Instant::now();
        // The host surfaces must fit in memory (the device side is streamed).
        axes.check_memory(4 * jobs.len().max(1) as u64)?;
        self.check_faults()?;
        let nx = axes.nx();
        let rows_per_tile = (self.tile_cells_limit(nx)? / nx as u64).max(1) as usize;
        let mut tiles = Vec::new();
        for job in 0..jobs.len() {
            let mut j0 = 0;
            while j0 < axes.ntheta() {
                let j1 = (j0 + rows_per_tile).min(axes.ntheta());
                tiles.push(Tile { job, j0, j1 });
                j0 = j1;
            }
        }
        let mut out: Vec<Surface> = jobs
            .iter()
            .map(|_| Surface {
                axes: *axes,
                data: vec![0f32; axes.cells()],
            })
            .collect();
        let mut timing = GpuTiming {
            kernel_from_timestamps: self.timestamps,
            ..Default::default()
        };
        // Group tiles into chunks of at most CHUNK_BYTES of output (at least one tile).
        let align = (self.limits.min_storage_buffer_offset_alignment as u64).max(256);
        // Forced small tiles make small chunks too (four tiles each), so tests exercise
        // the streaming over several submissions.
        let budget = match self.max_tile_cells {
            Some(m) => CHUNK_BYTES.min(16 * m.max(nx) as u64),
            None => CHUNK_BYTES,
        }
        .min(self.limits.max_buffer_size);
        let mut k = 0;
        while k < tiles.len() {
            let mut end = k;
            let mut bytes = 0u64;
            while end < tiles.len() {
                let b = ((tiles[end].j1 - tiles[end].j0) * nx * 4) as u64;
                if end > k && bytes + b > budget {
                    break;
                }
                bytes += b.div_ceil(align) * align;
                end += 1;
            }
            self.run_chunk(jobs, axes, &tiles[k..end], &mut out, &mut timing)?;
            k = end;
        }
        timing.total_s = t_start.elapsed().as_secs_f64();
        Ok((out, timing))
    }

    fn run_chunk(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        tiles: &[Tile],
        out: &mut [Surface],
        timing: &mut GpuTiming,
    ) -> Result<()> {
        let nx = axes.nx();
        let dev = &self.device;
        // Host stage: the profiles of every tile, concatenated; tile t reads profile rows
        // row0[t] .. row0[t] + rows.
        let t0 = Instant::now();
        let mut all = RowProfiles::default();
        all.offsets.push(0);
        let mut row0 = Vec::with_capacity(tiles.len());
        for t in tiles {
            let (part, gripper) = jobs[t.job];
            let rp = RowProfiles::build(part, gripper, axes, t.j0, t.j1);
            row0.push((all.offsets.len() - 1) / 4);
            let (sb, pb) = (all.slabs.len() as u32, all.prims.len() as u32);
            all.offsets.extend(rp.offsets[1..].iter().map(|o| o + sb));
            all.slabs
                .extend(rp.slabs.iter().map(|s| super::params::Slab {
                    prim_start: s.prim_start + pb,
                    ..*s
                }));
            all.prims.extend_from_slice(&rp.prims);
        }
        if all.prims.is_empty() {
            // Every finger misses everywhere; bindings must not be empty.
            all.prims.push(super::params::Prim {
                kind: 0,
                a: 0.0,
                b: 0.0,
                c: 0.0,
            });
        }
        let max_bind = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size);
        for (what, len) in [
            ("slab offsets", all.offsets.len() * 4),
            ("slabs", all.slabs.len() * 16),
            ("primitives", all.prims.len() * 16),
        ] {
            if len as u64 > max_bind {
                return Err(self.err(format!(
                    "the {what} of one tile take {len} bytes, over the device's {max_bind}-byte binding limit; use a smaller --max-tile-cells"
                )));
            }
        }
        timing.host_s += t0.elapsed().as_secs_f64();

        // Output layout: tile t at out_off[t] (aligned), rows * nx cells.
        let align = (self.limits.min_storage_buffer_offset_alignment as u64).max(256);
        let ualign = (self.limits.min_uniform_buffer_offset_alignment as u64).max(256);
        let mut out_off = Vec::with_capacity(tiles.len());
        let mut total = 0u64;
        for t in tiles {
            out_off.push(total);
            total += (((t.j1 - t.j0) * nx * 4) as u64).div_ceil(align) * align;
        }

        let scopes = Scopes::push(dev);
        let t1 = Instant::now();
        let usage_in = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let mk = |label: &str, size: u64, usage: wgpu::BufferUsages| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(4).div_ceil(4) * 4,
                usage,
                mapped_at_creation: false,
            })
        };
        let b_off = mk("offsets", (all.offsets.len() * 4) as u64, usage_in);
        let b_slab = mk("slabs", (all.slabs.len() * 16) as u64, usage_in);
        let b_prim = mk("prims", (all.prims.len() * 16) as u64, usage_in);
        let b_par = mk(
            "params",
            tiles.len() as u64 * ualign,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let b_out = mk(
            "output",
            total,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let b_read = mk(
            "readback",
            total,
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        );
        self.queue
            .write_buffer(&b_off, 0, bytemuck::cast_slice(&all.offsets));
        self.queue
            .write_buffer(&b_slab, 0, bytemuck::cast_slice(&all.slabs));
        self.queue
            .write_buffer(&b_prim, 0, bytemuck::cast_slice(&all.prims));
        let mut par_bytes = vec![0u8; (tiles.len() as u64 * ualign) as usize];
        for (n, t) in tiles.iter().enumerate() {
            let mut p = params_for(jobs[t.job].1, axes, 0, t.j1 - t.j0);
            p.row0 = row0[n] as u32;
            let at = n * ualign as usize;
            par_bytes[at..at + std::mem::size_of::<EvalParams>()]
                .copy_from_slice(bytemuck::bytes_of(&p));
        }
        self.queue.write_buffer(&b_par, 0, &par_bytes);
        drop(all);
        timing.upload_s += t1.elapsed().as_secs_f64();

        let groups: Vec<wgpu::BindGroup> = tiles
            .iter()
            .enumerate()
            .map(|(n, t)| {
                dev.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("eval tile"),
                    layout: &self.layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                                buffer: &b_par,
                                offset: n as u64 * ualign,
                                size: wgpu::BufferSize::new(
                                    std::mem::size_of::<EvalParams>() as u64
                                ),
                            }),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: b_off.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: b_slab.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: b_prim.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 4,
                            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                                buffer: &b_out,
                                offset: out_off[n],
                                size: wgpu::BufferSize::new(((t.j1 - t.j0) * nx * 4) as u64),
                            }),
                        },
                    ],
                })
            })
            .collect();
        let query = self.timestamps.then(|| {
            (
                dev.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("kernel"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2,
                }),
                mk(
                    "timestamps",
                    16,
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                ),
                mk(
                    "timestamps read",
                    16,
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ),
            )
        });

        // Submission 1: every tile's dispatch in one compute pass.
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("eval"),
        });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("eval"),
                timestamp_writes: query.as_ref().map(|(q, _, _)| {
                    wgpu::ComputePassTimestampWrites {
                        query_set: q,
                        beginning_of_pass_write_index: Some(0),
                        end_of_pass_write_index: Some(1),
                    }
                }),
            });
            pass.set_pipeline(&self.pipeline);
            let maxdim = self.limits.max_compute_workgroups_per_dimension.max(1) as u64;
            for (n, t) in tiles.iter().enumerate() {
                let groups_total = (nx as u64).div_ceil(WORKGROUP) * (t.j1 - t.j0) as u64;
                let gx = groups_total.min(maxdim);
                let gy = groups_total.div_ceil(gx);
                pass.set_bind_group(0, &groups[n], &[]);
                pass.dispatch_workgroups(gx as u32, gy as u32, 1);
            }
        }
        if let Some((q, resolve, read)) = &query {
            enc.resolve_query_set(q, 0..2, resolve, 0);
            enc.copy_buffer_to_buffer(resolve, 0, read, 0, 16);
        }
        let tk = Instant::now();
        self.queue.submit([enc.finish()]);
        self.wait()?;
        let kernel_wall = tk.elapsed().as_secs_f64();
        if let Some(e) = scopes.pop() {
            return Err(self.err(format!("evaluation failed: {e}")));
        }
        self.check_faults()?;
        match &query {
            Some((_, _, read)) => {
                let ticks: Vec<u64> = self.read_back(read, 16, bytemuck::pod_collect_to_vec)?;
                let period = self.queue.get_timestamp_period() as f64;
                let dt = ticks[1].wrapping_sub(ticks[0]) as f64 * period * 1e-9;
                // A zero or absurd reading (some drivers) falls back to the wall time.
                if ticks[1] > ticks[0] && dt <= kernel_wall * 1.5 + 1e-3 {
                    timing.kernel_s += dt;
                } else {
                    timing.kernel_s += kernel_wall;
                    timing.kernel_from_timestamps = false;
                }
            }
            None => timing.kernel_s += kernel_wall,
        }

        // Submission 2: the results to mappable memory, then into the surfaces.
        let tr = Instant::now();
        let scopes = Scopes::push(dev);
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback"),
        });
        enc.copy_buffer_to_buffer(&b_out, 0, &b_read, 0, b_out.size());
        self.queue.submit([enc.finish()]);
        self.read_back(&b_read, b_read.size(), |bytes| {
            for (n, t) in tiles.iter().enumerate() {
                let len = (t.j1 - t.j0) * nx;
                let src = &bytes[out_off[n] as usize..out_off[n] as usize + len * 4];
                let dst = &mut out[t.job].data[t.j0 * nx..t.j1 * nx];
                match bytemuck::try_cast_slice::<u8, f32>(src) {
                    Ok(s) => dst.copy_from_slice(s),
                    Err(_) => {
                        for (d, c) in dst.iter_mut().zip(src.chunks_exact(4)) {
                            *d = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                        }
                    }
                }
            }
        })?;
        if let Some(e) = scopes.pop() {
            return Err(self.err(format!("reading the results back failed: {e}")));
        }
        self.check_faults()?;
        timing.readback_s += tr.elapsed().as_secs_f64();
        Ok(())
    }

    fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| self.err(format!("waiting for the GPU failed: {e}")))
    }

    /// Maps the first `size` bytes of `buf` (MAP_READ), hands them to `f`, unmaps.
    fn read_back<T>(&self, buf: &wgpu::Buffer, size: u64, f: impl FnOnce(&[u8]) -> T) -> Result<T> {
        let (tx, rx) = std::sync::mpsc::channel();
        buf.map_async(wgpu::MapMode::Read, 0..size, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        match rx.try_recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(self.err(format!("mapping a result buffer failed: {e}"))),
            Err(_) => {
                self.check_faults()?;
                return Err(self.err("mapping a result buffer did not complete"));
            }
        }
        let r = {
            let view = buf
                .get_mapped_range(0..size)
                .map_err(|e| self.err(format!("mapping a result buffer failed: {e:?}")))?;
            f(&view)
        };
        buf.unmap();
        Ok(r)
    }
}

/// Validation, out-of-memory and internal error scopes around a stretch of work.
struct Scopes {
    internal: wgpu::ErrorScopeGuard,
    oom: wgpu::ErrorScopeGuard,
    validation: wgpu::ErrorScopeGuard,
}

impl Scopes {
    fn push(device: &wgpu::Device) -> Scopes {
        Scopes {
            internal: device.push_error_scope(wgpu::ErrorFilter::Internal),
            oom: device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
            validation: device.push_error_scope(wgpu::ErrorFilter::Validation),
        }
    }

    /// Pops the scopes (innermost first) and returns the first error caught, if any.
    fn pop(self) -> Option<wgpu::Error> {
        let v = pollster::block_on(self.validation.pop());
        let o = pollster::block_on(self.oom.pop());
        let i = pollster::block_on(self.internal.pop());
        v.or(o).or(i)
    }
}
