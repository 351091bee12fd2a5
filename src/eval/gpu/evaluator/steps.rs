//! One chunk's four steps on [`GpuEvaluator`] (see [`super`]): `stage` (the row profiles
//! and per-tile parameters on the host), `upload` (device buffers), `dispatch` (one
//! compute pass, timed) and `read_back` (into the host surfaces), with the waits and
//! mappings they share.

use super::*;

impl GpuEvaluator {
    /// Stage: builds on the host (f64 profiles, as the CPU path does) everything the
    /// chunk's buffers will hold: the row profiles of every tile concatenated, the
    /// parameters of each tile (which profile rows it reads, its stroke), and where each
    /// tile's output goes. Nothing touches the device, so this is the host's share of the
    /// time; the sizes are checked against the binding limits here, to fail with a
    /// message that names the fix rather than with a validation error.
    pub(super) fn stage(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        tiles: &[Tile],
    ) -> Result<Staged> {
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
    pub(super) fn buffer(&self, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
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
    pub(super) fn upload(&self, staged: Staged) -> Uploaded {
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

    /// One bind group per tile, built from [`BINDINGS`].
    fn bind_groups(&self, chunk: &Uploaded, tiles: &[Tile], nx: usize) -> Vec<wgpu::BindGroup> {
        let dev = &self.device;
        tiles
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
            .collect()
    }

    /// The kernel's timestamp queries: the query set, the buffer they resolve into and
    /// its mappable copy.
    fn timestamp_query(&self) -> (wgpu::QuerySet, wgpu::Buffer, wgpu::Buffer) {
        let dev = &self.device;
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
    }

    /// Dispatch: binds each tile (one bind group per tile, built from [`BINDINGS`]),
    /// records every tile's dispatch in one compute pass, submits it and waits. The
    /// workgroup counts are the tile's cells over [`WORKGROUP_SIZE`], folded into two
    /// dimensions to stay under the per-dimension limit (the shader unfolds them). Then
    /// pops `scopes` (pushed before the upload) and adds the kernel time to `timing`:
    /// from GPU timestamps when the device has them and they are plausible, otherwise
    /// the wall time of the submission.
    pub(super) fn dispatch(
        &self,
        chunk: &Uploaded,
        tiles: &[Tile],
        nx: usize,
        scopes: Scopes,
        timing: &mut GpuTiming,
    ) -> Result<()> {
        let dev = &self.device;
        let groups = self.bind_groups(chunk, tiles, nx);
        let query = self.timestamps.then(|| self.timestamp_query());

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
    pub(super) fn read_back(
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
    pub(super) fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| self.err(format!("waiting for the GPU failed: {e}")))
    }

    /// Maps the first `size` bytes of `buf` (MAP_READ), hands them to `f`, unmaps.
    pub(super) fn map_read<T>(
        &self,
        buf: &wgpu::Buffer,
        size: u64,
        f: impl FnOnce(&[u8]) -> T,
    ) -> Result<T> {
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
