//! [`GpuEvaluator`]: a device with the evaluation pipeline, and one evaluation's work.
//!
//! An evaluation cuts its grids into tiles (bands of whole rows that fit the device's
//! limits), groups them into chunks of at most `CHUNK_BYTES` of output and runs each chunk
//! in four steps: `stage` (the row profiles and per-tile parameters on the host), `upload`
//! (device buffers), `dispatch` (one compute pass, timed) and `read_back` (into the host
//! surfaces). Faults are caught by error scopes around each step's device work ([`Scopes`])
//! and by the device's callbacks ([`FaultSink`]), and become `Error::Gpu` naming the
//! adapter.

use std::mem::{size_of, size_of_val};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::eval::cpu::{params_in, to_part_units};
use crate::eval::params::{EvalParams, Prim, Slab};
use crate::eval::profile::{Frame, RowProfiles, RowSetup};
use crate::eval::Surface;
use crate::model::{GridAxes, Gripper, Part};

mod steps;

use super::adapter::{instance, select_adapter, SelectError};
use super::{
    AdapterSummary, Binding, BindingKind, GpuOptions, GpuTiming, BINDINGS, BIND_GROUP, ENTRY_POINT,
    EVAL_WGSL, OFFSETS, OUT_BITS, PARAMS, PRIMS, SLABS, WORKGROUP_SIZE,
};

/// The largest tile by default (cells): 64 Mi cells = 256 MiB of output per dispatch.
const DEFAULT_TILE_CELLS: u64 = 1 << 26;

/// The most output bytes one submission (chunk) holds before it is read back.
const CHUNK_BYTES: u64 = 512 << 20;

/// Bytes of one output cell: an f32 (written as its u32 bit pattern by the shader).
const CELL_BYTES: u64 = size_of::<f32>() as u64;

/// The kernel's two timestamps (start and end of the compute pass).
const TIMESTAMPS: u32 = 2;

/// Bytes of the resolved timestamps: one u64 each.
const TIMESTAMP_BYTES: u64 = TIMESTAMPS as u64 * size_of::<u64>() as u64;

/// The floor of the binding offset alignments used (storage and uniform), whatever
/// smaller value a device reports: 256 is WebGPU's default for both.
const MIN_OFFSET_ALIGN: u64 = 256;

/// The layout entry of one row of [`BINDINGS`]. The uniform's minimum size is that of the
/// Rust struct it carries, so wgpu rejects a too-small binding before the shader runs.
fn layout_entry(b: &Binding) -> wgpu::BindGroupLayoutEntry {
    let (ty, min_binding_size) = match b.kind {
        BindingKind::Uniform => (
            wgpu::BufferBindingType::Uniform,
            wgpu::BufferSize::new(size_of::<EvalParams>() as u64),
        ),
        BindingKind::ReadOnlyStorage => {
            (wgpu::BufferBindingType::Storage { read_only: true }, None)
        }
        BindingKind::Storage => (wgpu::BufferBindingType::Storage { read_only: false }, None),
    };
    wgpu::BindGroupLayoutEntry {
        binding: b.binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size,
        },
        count: None,
    }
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

impl Tile {
    /// Its cells, for a grid `nx` cells wide.
    fn cells(&self, nx: usize) -> usize {
        (self.j1 - self.j0) * nx
    }

    /// Bytes of its output.
    fn out_bytes(&self, nx: usize) -> u64 {
        self.cells(nx) as u64 * CELL_BYTES
    }
}

/// What the host stage built for one chunk: the contents of its input buffers and the
/// layout of its output buffer, before any device work.
struct Staged {
    /// Every tile's row profiles, concatenated (slab and primitive indices rebased); tile
    /// n reads profile rows `row0[n] ..` (its `EvalParams::row0`).
    profiles: RowProfiles,
    /// Every tile's `EvalParams`, tile n at byte `n * param_stride`.
    params: Vec<u8>,
    /// The uniform binding offset alignment between tiles' parameters.
    param_stride: u64,
    /// The byte offset of tile n's output in the output buffer (storage-aligned).
    out_off: Vec<u64>,
    /// Bytes of the output buffer.
    out_bytes: u64,
}

/// One chunk's device buffers, written and ready to bind.
struct Uploaded {
    params: wgpu::Buffer,
    offsets: wgpu::Buffer,
    slabs: wgpu::Buffer,
    prims: wgpu::Buffer,
    /// The shader's output (storage), copied into `readback` after the kernel.
    output: wgpu::Buffer,
    readback: wgpu::Buffer,
    param_stride: u64,
    out_off: Vec<u64>,
}

impl Uploaded {
    /// What tile n binds at `b`: its slice of the parameters and of the output, the whole
    /// of the shared inputs.
    fn resource(&self, b: &Binding, n: usize, tile: &Tile, nx: usize) -> wgpu::BindingResource<'_> {
        match *b {
            PARAMS => wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &self.params,
                offset: n as u64 * self.param_stride,
                size: wgpu::BufferSize::new(size_of::<EvalParams>() as u64),
            }),
            OFFSETS => self.offsets.as_entire_binding(),
            SLABS => self.slabs.as_entire_binding(),
            PRIMS => self.prims.as_entire_binding(),
            OUT_BITS => wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &self.output,
                offset: self.out_off[n],
                size: wgpu::BufferSize::new(tile.out_bytes(nx)),
            }),
            _ => unreachable!("binding {b:?} of BINDINGS has no buffer"),
        }
    }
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
        let entries: Vec<wgpu::BindGroupLayoutEntry> = BINDINGS.iter().map(layout_entry).collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("eval"),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("eval"),
            // The layout's index is its group, BIND_GROUP (0).
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("eval"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(ENTRY_POINT),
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

    /// A GPU error naming the adapter.
    fn err(&self, msg: impl std::fmt::Display) -> Error {
        Error::Gpu(format!("{msg} (adapter {})", self.summary.label()))
    }

    /// The first fault reported outside the error scopes (device loss first), if any:
    /// such faults arrive asynchronously, so each step checks before and after its work.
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

    /// Like [`Self::evaluate`], into `out` (any earlier surface), whose buffer is reused
    /// when it holds enough cells: the read-back then writes into pages already mapped.
    pub fn evaluate_into(
        &self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        out: &mut Surface,
    ) -> Result<GpuTiming> {
        self.run_into(&[(part, gripper)], axes, std::slice::from_mut(out))
    }

    /// Like `evaluate_batch_timed`, into `out` (one earlier surface per job, reshaped to
    /// `axes`).
    pub(crate) fn evaluate_batch_into(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        out: &mut [Surface],
    ) -> Result<GpuTiming> {
        self.run_into(jobs, axes, out)
    }

    /// The largest tile in cells: the device's storage-binding and buffer limits, the
    /// dispatch limit, the default and `max_tile_cells`.
    fn tile_cells_limit(&self, nx: usize) -> Result<u64> {
        let l = &self.limits;
        let by_binding = l.max_storage_buffer_binding_size.min(l.max_buffer_size) / CELL_BYTES;
        // Workgroups: (groups per row) x rows folded into x, y <= max per dimension.
        let maxdim = l.max_compute_workgroups_per_dimension.max(1) as u64;
        let per_row = (nx as u64).div_ceil(WORKGROUP_SIZE as u64);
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

    /// G over `axes` for every job, into new surfaces (see [`Self::run_into`]).
    fn run(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
    ) -> Result<(Vec<Surface>, GpuTiming)> {
        // The host surfaces must fit in memory (the device side is streamed).
        axes.check_memory(CELL_BYTES * jobs.len().max(1) as u64)?;
        let mut out: Vec<Surface> = jobs.iter().map(|_| Surface::zeroed(axes)).collect();
        let t = self.run_into(jobs, axes, &mut out)?;
        Ok((out, t))
    }

    /// G over `axes` for every job into `out` (one surface per job, reshaped to `axes`):
    /// cuts the grids into tiles, groups the tiles into chunks and runs each chunk
    /// (`run_chunk`), streaming the results into the surfaces.
    fn run_into(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        out: &mut [Surface],
    ) -> Result<GpuTiming> {
        let t_start = Instant::now();
        assert_eq!(jobs.len(), out.len(), "one output surface per job");
        axes.check_memory(CELL_BYTES)?;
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
        for s in out.iter_mut() {
            s.reshape(axes);
        }
        let mut timing = GpuTiming {
            kernel_from_timestamps: self.timestamps,
            ..Default::default()
        };
        // Group tiles into chunks of at most CHUNK_BYTES of output (at least one tile),
        // counting each tile's output as `stage` will lay it out (aligned).
        let align = self.out_align();
        // Forced small tiles make small chunks too (four tiles each), so tests exercise
        // the streaming over several submissions.
        let budget = match self.max_tile_cells {
            Some(m) => CHUNK_BYTES.min(4 * m.max(nx) as u64 * CELL_BYTES),
            None => CHUNK_BYTES,
        }
        .min(self.limits.max_buffer_size);
        // A stop asked for ([`crate::cancel`]) is seen between chunks.
        let stop = crate::cancel::current();
        let mut k = 0;
        while k < tiles.len() {
            stop.check()?;
            let mut end = k;
            let mut bytes = 0u64;
            while end < tiles.len() {
                let b = tiles[end].out_bytes(nx);
                if end > k && bytes + b > budget {
                    break;
                }
                bytes += b.div_ceil(align) * align;
                end += 1;
            }
            self.run_chunk(jobs, axes, &tiles[k..end], out, &mut timing)?;
            k = end;
        }
        timing.total_s = t_start.elapsed().as_secs_f64();
        Ok(timing)
    }

    /// The alignment of each tile's output in a chunk's output buffer: the device's
    /// storage binding offset alignment, at least [`MIN_OFFSET_ALIGN`].
    fn out_align(&self) -> u64 {
        (self.limits.min_storage_buffer_offset_alignment as u64).max(MIN_OFFSET_ALIGN)
    }

    /// The distance between tiles' parameters in the uniform buffer: the device's uniform
    /// binding offset alignment, at least [`MIN_OFFSET_ALIGN`].
    fn param_stride(&self) -> u64 {
        (self.limits.min_uniform_buffer_offset_alignment as u64).max(MIN_OFFSET_ALIGN)
    }

    /// One chunk, start to end: [`Self::stage`], [`Self::upload`], [`Self::dispatch`],
    /// [`Self::read_back`], adding each step's time to `timing`.
    fn run_chunk(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        tiles: &[Tile],
        out: &mut [Surface],
        timing: &mut GpuTiming,
    ) -> Result<()> {
        let t0 = Instant::now();
        let staged = self.stage(jobs, axes, tiles)?;
        timing.host_s += t0.elapsed().as_secs_f64();

        // One set of scopes spans the upload and the dispatch: errors of buffer creation
        // and writes surface when the kernel's submission has completed, and are
        // reported as the evaluation's.
        let scopes = Scopes::push(&self.device);
        let t1 = Instant::now();
        // `upload` consumes the host copies, so they are freed before the kernel runs.
        let chunk = self.upload(staged);
        timing.upload_s += t1.elapsed().as_secs_f64();

        self.dispatch(&chunk, tiles, axes.nx(), scopes, timing)?;

        let tr = Instant::now();
        self.read_back(&chunk, tiles, axes.nx(), out)?;
        // The shader's G is in the unit of the tile's profiles (see `stage`).
        let nx = axes.nx();
        for t in tiles {
            let unit = Frame::of(jobs[t.job].0).unit;
            to_part_units(&mut out[t.job].data[t.j0 * nx..t.j1 * nx], unit);
        }
        timing.readback_s += tr.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Validation, out-of-memory and internal error scopes around a stretch of work.
struct Scopes {
    internal: wgpu::ErrorScopeGuard,
    oom: wgpu::ErrorScopeGuard,
    validation: wgpu::ErrorScopeGuard,
}

impl Scopes {
    /// Pushes the three scopes (validation innermost).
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
