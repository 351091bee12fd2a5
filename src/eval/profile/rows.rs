//! The four fingers' profiles of a band of rows, built in parallel.

use crate::model::{GridAxes, Gripper, Part};

use super::super::params::{Prim, Slab};
use super::envelope::hull_extremes;
use super::{FingerLine, RowSetup, Turning, UProfile};

/// The four fingers' slab lists for a band of rows, flattened for upload: row r of the
/// band, finger k, owns slabs[offsets[4 r + k] .. offsets[4 r + k + 1]].
/// All rows of one `RowProfiles` come from one part, so they share its [`Frame`]'s unit.
#[derive(Debug, Clone)]
pub struct RowProfiles {
    pub offsets: Vec<u32>,
    pub slabs: Vec<Slab>,
    pub prims: Vec<Prim>,
    /// The unit of the primitives' values (`Frame::unit`): the evaluators take `EvalParams`
    /// in it (`cpu::params_in`) and multiply their G by it.
    unit: f64,
}

impl Default for RowProfiles {
    fn default() -> Self {
        RowProfiles {
            offsets: Vec::new(),
            slabs: Vec::new(),
            prims: Vec::new(),
            unit: 1.0,
        }
    }
}

/// Reusable per-thread scratch for building rows.
#[derive(Debug, Default)]
pub struct RowScratch {
    rotated: Vec<[f64; 2]>,
    mirrored: Vec<[f64; 2]>,
    top: UProfile,
    bot: UProfile,
}

impl RowScratch {
    /// Builds grid row j's two profiles, the top of the part turned to the row's theta
    /// (fingers 0 and 1, [`profile`](Self::profile)) and the top of it mirrored in y (the
    /// lower plate's, fingers 2 and 3), and returns the four fingers' lines in the row's
    /// frame. `setup` is `RowSetup::of(part)`.
    pub fn build_row(
        &mut self,
        part: &Part,
        setup: &RowSetup,
        gripper: &Gripper,
        axes: &GridAxes,
        j: usize,
    ) -> [FingerLine; 4] {
        let frame = setup.frame;
        let inv_unit = 1.0 / frame.unit;
        let c0 = frame.centre;
        let (s, c) = axes.theta(j).sin_cos();
        self.rotated.clear();
        self.mirrored.clear();
        // (`extend` over the vertices' iterator: one length update, not one per vertex.)
        self.rotated.extend(part.vertices().iter().map(|p| {
            // R(theta) (p - c), in the frame's unit.
            let d = [p[0] - c0[0], p[1] - c0[1]];
            [
                (c * d[0] - s * d[1]) * inv_unit,
                (s * d[0] + c * d[1]) * inv_unit,
            ]
        }));
        self.mirrored
            .extend(self.rotated.iter().map(|q| [q[0], -q[1]]));
        let r = gripper.finger_radius() * inv_unit;
        // A part is stored counter-clockwise; turning keeps that, and mirroring reverses it.
        if setup.hull.len() >= 3 {
            let ends = hull_extremes(&self.rotated, &setup.hull);
            self.top
                .build_top_hull_from(&self.rotated, &setup.hull, Turning::Ccw, ends);
            self.bot
                .build_top_hull_from(&self.mirrored, &setup.hull, Turning::Cw, ends);
            if r > 0.0 {
                self.top.dilate(r);
                self.bot.dilate(r);
            }
        } else {
            self.top
                .build_top_turning(&self.rotated, r, Some(Turning::Ccw));
            self.bot
                .build_top_turning(&self.mirrored, r, Some(Turning::Cw));
        }
        let shift = frame.x_shift(s, c);
        std::array::from_fn(|k| FingerLine {
            f: gripper.fingers()[k],
            shift,
            unit: frame.unit,
        })
    }

    /// The profile finger k sees after [`build_row`](Self::build_row): the top for the
    /// upper plate's fingers (k < 2), the mirrored part's top for the lower plate's.
    pub fn profile(&self, k: usize) -> &UProfile {
        if k < 2 {
            &self.top
        } else {
            &self.bot
        }
    }
}

impl RowProfiles {
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.slabs.clear();
        self.prims.clear();
    }

    /// The unit of the primitives' values (see [`Frame::unit`]).
    pub fn unit(&self) -> f64 {
        self.unit
    }

    /// Appends grid row j (all four fingers).
    pub fn push_row(
        &mut self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        j: usize,
        scratch: &mut RowScratch,
    ) {
        self.push_row_in(part, &RowSetup::of(part), gripper, axes, j, scratch);
    }

    /// [`push_row`](Self::push_row) with the part's [`RowSetup`] made once by the caller
    /// (it is O(N log N); a grid of many rows should not pay it per row).
    pub fn push_row_in(
        &mut self,
        part: &Part,
        setup: &RowSetup,
        gripper: &Gripper,
        axes: &GridAxes,
        j: usize,
        scratch: &mut RowScratch,
    ) {
        let lines = scratch.build_row(part, setup, gripper, axes, j);
        self.push_built(axes, setup.frame.unit, &lines, scratch);
    }

    /// Appends the row `scratch` holds ([`RowScratch::build_row`], whose lines are
    /// `lines`, in a frame of unit `unit`): each finger's slabs, [`UProfile::emit`].
    pub fn push_built(
        &mut self,
        axes: &GridAxes,
        unit: f64,
        lines: &[FingerLine; 4],
        scratch: &RowScratch,
    ) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.unit = unit;
        for (k, &line) in lines.iter().enumerate() {
            let sign = if k < 2 { 1.0 } else { -1.0 };
            scratch
                .profile(k)
                .emit(axes, line, sign, &mut self.slabs, &mut self.prims);
            self.offsets.push(self.slabs.len() as u32);
        }
    }

    /// Builds rows [j0, j1) in parallel and concatenates them.
    pub fn build(
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        j0: usize,
        j1: usize,
    ) -> RowProfiles {
        Self::build_in(part, &RowSetup::of(part), gripper, axes, j0, j1)
    }

    /// [`build`](Self::build) with the part's [`RowSetup`] made once by the caller (the
    /// GPU path builds a part's rows tile by tile).
    pub fn build_in(
        part: &Part,
        setup: &RowSetup,
        gripper: &Gripper,
        axes: &GridAxes,
        j0: usize,
        j1: usize,
    ) -> RowProfiles {
        use rayon::prelude::*;
        let chunk = ((j1 - j0) / (4 * rayon::current_num_threads()).max(1)).max(1);
        let parts: Vec<RowProfiles> = (j0..j1)
            .collect::<Vec<_>>()
            .par_chunks(chunk)
            .map_init(RowScratch::default, |scratch, rows| {
                let mut rp = RowProfiles::default();
                for &j in rows {
                    rp.push_row_in(part, setup, gripper, axes, j, scratch);
                }
                rp
            })
            .collect();
        let mut out = RowProfiles {
            unit: setup.frame.unit,
            ..RowProfiles::default()
        };
        out.offsets.push(0);
        for p in parts {
            let (sb, pb) = (out.slabs.len() as u32, out.prims.len() as u32);
            out.offsets.extend(p.offsets[1..].iter().map(|o| o + sb));
            out.slabs.extend(p.slabs.iter().map(|s| Slab {
                prim_start: s.prim_start + pb,
                ..*s
            }));
            out.prims.extend_from_slice(&p.prims);
        }
        out
    }

    /// The slabs of band row r, finger k.
    pub fn finger(&self, r: usize, k: usize) -> &[Slab] {
        &self.slabs[self.offsets[4 * r + k] as usize..self.offsets[4 * r + k + 1] as usize]
    }
}
