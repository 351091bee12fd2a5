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

use super::adapter::{instance, select_adapter, AdapterSummary, SelectError};
use super::{
    Binding, BindingKind, GpuOptions, GpuTiming, BINDINGS, BIND_GROUP, ENTRY_POINT, EVAL_WGSL,
    OFFSETS, OUT_BITS, PARAMS, PRIMS, SLABS, WORKGROUP_SIZE,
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
        let mut k = 0;
        while k < tiles.len() {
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

    /// Stage: builds on the host (f64 profiles, as the CPU path does) everything the
    /// chunk's buffers will hold: the row profiles of every tile concatenated, the
    /// parameters of each tile (which profile rows it reads, its stroke), and where each
    /// tile's output goes. Nothing touches the device, so this is the host's share of the
    /// time; the sizes are checked against the binding limits here, to fail with a
    /// message that names the fix rather than with a validation error.
    fn stage(&self, jobs: &[(&Part, &Gripper)], axes: &GridAxes, tiles: &[Tile]) -> Result<Staged> {
        let nx = axes.nx();
        // Tile n reads profile rows row0[n] .. row0[n] + rows of the concatenation.
        let mut profiles = RowProfiles::default();
        profiles.offsets.push(0);
        let mut row0 = Vec::with_capacity(tiles.len());
        // Each job's setup (frame and hull, O(N log N)) once, not once per tile.
        let mut setups: Vec<Option<RowSetup>> = vec![None; jobs.len()];
        for t in tiles {
            let (part, gripper) = jobs[t.job];
            let setup = setups[t.job].get_or_insert_with(|| RowSetup::of(part));
            let rp = RowProfiles::build_in(part, setup, gripper, axes, t.j0, t.j1);
            // Four fingers, so four offsets (plus the shared leading 0) per row.
            row0.push((profiles.offsets.len() - 1) / 4);
            let (sb, pb) = (profiles.slabs.len() as u32, profiles.prims.len() as u32);
            profiles
                .offsets
                .extend(rp.offsets[1..].iter().map(|o| o + sb));
            profiles.slabs.extend(rp.slabs.iter().map(|s| Slab {
                prim_start: s.prim_start + pb,
                ..*s
            }));
            profiles.prims.extend_from_slice(&rp.prims);
        }
        if profiles.prims.is_empty() {
            // Every finger misses everywhere; bindings must not be empty.
            profiles.prims.push(Prim {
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
            ("slab offsets", size_of_val(profiles.offsets.as_slice())),
            ("slabs", size_of_val(profiles.slabs.as_slice())),
            ("primitives", size_of_val(profiles.prims.as_slice())),
        ] {
            if len as u64 > max_bind {
                return Err(self.err(format!(
                    "the {what} of one tile take {len} bytes, over the device's {max_bind}-byte binding limit; use smaller tiles"
                )));
            }
        }

        // One uniform buffer for all tiles, each tile's parameters at its own aligned
        // offset, so one buffer write serves the chunk.
        let param_stride = self.param_stride();
        let mut params = vec![0u8; (tiles.len() as u64 * param_stride) as usize];
        for (n, t) in tiles.iter().enumerate() {
            // In the unit of the tile's profiles (`RowProfiles::unit`, per job).
            let unit = Frame::of(jobs[t.job].0).unit;
            let mut p = params_in(jobs[t.job].1, axes, 0, t.j1 - t.j0, unit);
            p.row0 = row0[n] as u32;
            let at = n * param_stride as usize;
            params[at..at + size_of::<EvalParams>()].copy_from_slice(bytemuck::bytes_of(&p));
        }

        // Output layout: tile n at out_off[n] (aligned for its storage binding).
        let align = self.out_align();
        let mut out_off = Vec::with_capacity(tiles.len());
        let mut out_bytes = 0u64;
        for t in tiles {
            out_off.push(out_bytes);
            out_bytes += t.out_bytes(nx).div_ceil(align) * align;
        }
        Ok(Staged {
            profiles,
            params,
            param_stride,
            out_off,
            out_bytes,
        })
    }

    /// A buffer of at least `size` bytes (and at least one copy unit, since wgpu wants
    /// sizes that are multiples of `COPY_BUFFER_ALIGNMENT` and bindings that are not
    /// empty).
    fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        let unit = wgpu::COPY_BUFFER_ALIGNMENT;
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(unit).div_ceil(unit) * unit,
            usage,
            mapped_at_creation: false,
        })
    }

    /// Upload: creates the chunk's device buffers (inputs, output, and the mappable copy
    /// the results are read from) and queues the writes of the staged host data. The
    /// writes are only queued; they reach the device with the dispatch's submission.
    /// Consumes `staged`, so its host memory goes as soon as the writes are queued.
    fn upload(&self, staged: Staged) -> Uploaded {
        let usage_in = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let p = &staged.profiles;
        let up = Uploaded {
            params: self.buffer(
                "params",
                staged.params.len() as u64,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            offsets: self.buffer(
                "offsets",
                size_of_val(p.offsets.as_slice()) as u64,
                usage_in,
            ),
            slabs: self.buffer("slabs", size_of_val(p.slabs.as_slice()) as u64, usage_in),
            prims: self.buffer("prims", size_of_val(p.prims.as_slice()) as u64, usage_in),
            output: self.buffer(
                "output",
                staged.out_bytes,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: self.buffer(
                "readback",
                staged.out_bytes,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            param_stride: staged.param_stride,
            out_off: staged.out_off,
        };
        let q = &self.queue;
        q.write_buffer(&up.offsets, 0, bytemuck::cast_slice(&p.offsets));
        q.write_buffer(&up.slabs, 0, bytemuck::cast_slice(&p.slabs));
        q.write_buffer(&up.prims, 0, bytemuck::cast_slice(&p.prims));
        q.write_buffer(&up.params, 0, &staged.params);
        up
    }

    /// Dispatch: binds each tile (one bind group per tile, built from [`BINDINGS`]),
    /// records every tile's dispatch in one compute pass, submits it and waits. The
    /// workgroup counts are the tile's cells over [`WORKGROUP_SIZE`], folded into two
    /// dimensions to stay under the per-dimension limit (the shader unfolds them). Then
    /// pops `scopes` (pushed before the upload) and adds the kernel time to `timing`:
    /// from GPU timestamps when the device has them and they are plausible, otherwise
    /// the wall time of the submission.
    fn dispatch(
        &self,
        chunk: &Uploaded,
        tiles: &[Tile],
        nx: usize,
        scopes: Scopes,
        timing: &mut GpuTiming,
    ) -> Result<()> {
        let dev = &self.device;
        let groups: Vec<wgpu::BindGroup> = tiles
            .iter()
            .enumerate()
            .map(|(n, t)| {
                let entries: Vec<wgpu::BindGroupEntry> = BINDINGS
                    .iter()
                    .map(|b| wgpu::BindGroupEntry {
                        binding: b.binding,
                        resource: chunk.resource(b, n, t, nx),
                    })
                    .collect();
                dev.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("eval tile"),
                    layout: &self.layout,
                    entries: &entries,
                })
            })
            .collect();
        let query = self.timestamps.then(|| {
            (
                dev.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("kernel"),
                    ty: wgpu::QueryType::Timestamp,
                    count: TIMESTAMPS,
                }),
                self.buffer(
                    "timestamps",
                    TIMESTAMP_BYTES,
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                ),
                self.buffer(
                    "timestamps read",
                    TIMESTAMP_BYTES,
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ),
            )
        });

        // Every tile's dispatch in one compute pass, one submission.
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
                let groups_total =
                    (nx as u64).div_ceil(WORKGROUP_SIZE as u64) * (t.j1 - t.j0) as u64;
                let gx = groups_total.min(maxdim);
                let gy = groups_total.div_ceil(gx);
                pass.set_bind_group(BIND_GROUP, &groups[n], &[]);
                pass.dispatch_workgroups(gx as u32, gy as u32, 1);
            }
        }
        if let Some((q, resolve, read)) = &query {
            enc.resolve_query_set(q, 0..TIMESTAMPS, resolve, 0);
            enc.copy_buffer_to_buffer(resolve, 0, read, 0, TIMESTAMP_BYTES);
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
                let ticks: Vec<u64> =
                    self.map_read(read, TIMESTAMP_BYTES, bytemuck::pod_collect_to_vec)?;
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
        Ok(())
    }

    /// Read back: copies the chunk's output into mappable memory (a second submission:
    /// storage buffers cannot be mapped), maps it and copies each tile's cells into its
    /// rows of its job's surface, under error scopes of its own.
    fn read_back(
        &self,
        chunk: &Uploaded,
        tiles: &[Tile],
        nx: usize,
        out: &mut [Surface],
    ) -> Result<()> {
        let dev = &self.device;
        let scopes = Scopes::push(dev);
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback"),
        });
        enc.copy_buffer_to_buffer(&chunk.output, 0, &chunk.readback, 0, chunk.output.size());
        self.queue.submit([enc.finish()]);
        self.map_read(&chunk.readback, chunk.readback.size(), |bytes| {
            for (n, t) in tiles.iter().enumerate() {
                let at = chunk.out_off[n] as usize;
                let src = &bytes[at..at + t.out_bytes(nx) as usize];
                let dst = &mut out[t.job].data[t.j0 * nx..t.j1 * nx];
                // The mapped range is normally aligned for f32; where it is not, the
                // cells are decoded one by one.
                match bytemuck::try_cast_slice::<u8, f32>(src) {
                    Ok(s) => dst.copy_from_slice(s),
                    Err(_) => {
                        for (d, c) in dst.iter_mut().zip(src.chunks_exact(size_of::<f32>())) {
                            *d = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                        }
                    }
                }
            }
        })?;
        if let Some(e) = scopes.pop() {
            return Err(self.err(format!("reading the results back failed: {e}")));
        }
        self.check_faults()
    }

    /// Waits until the device has finished all submitted work.
    fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| self.err(format!("waiting for the GPU failed: {e}")))
    }

    /// Maps the first `size` bytes of `buf` (MAP_READ), hands them to `f`, unmaps.
    fn map_read<T>(&self, buf: &wgpu::Buffer, size: u64, f: impl FnOnce(&[u8]) -> T) -> Result<T> {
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
