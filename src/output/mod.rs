//! Outputs: the .npy surface, surface.json, the heightmap PNGs. Every file is written
//! under a temporary name in its folder and renamed into place, so a failure leaves the
//! old file or nothing, never half a file.

pub mod analysis_dir;
pub mod atomic;
pub mod colormap;
pub mod figures;
pub mod font;
pub mod names;
pub mod npy;
pub mod pictures;
pub mod png;
pub mod surface_json;

pub use analysis_dir::stage_analysis;
pub use atomic::{write_atomic, AtomicDir};

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::eval::{BackendInfo, Surface};
use crate::model::{Gripper, Part};

/// Which files of a surface folder are written (`--outputs`, a manifest's `outputs`).
/// surface.npy and surface.json are always written: the .npy is the surface and
/// surface.json the folder's index, without which readers refuse the folder; only the two
/// heightmap PNGs may be left out (for batch runs that do not need pictures).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Outputs {
    /// Write surface.png and surface_gray16.png.
    pub png: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs::ALL
    }
}

impl Outputs {
    /// Every file: surface.npy, both heightmaps, surface.json.
    pub const ALL: Outputs = Outputs { png: true };

    /// The names a list may hold.
    pub const NAMES: [&'static str; 3] = ["npy", "json", "png"];

    /// Parses a list of names ("npy", "json", "png"; repeats are harmless). The list must
    /// name npy and json, which every surface folder has.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Outputs> {
        let (mut npy, mut json, mut png) = (false, false, false);
        for n in names {
            match n.as_ref().trim() {
                "npy" => npy = true,
                "json" => json = true,
                "png" => png = true,
                other => {
                    return Err(Error::Invalid(format!(
                        "unknown output '{other}' (npy, json, png)"
                    )))
                }
            }
        }
        if !(npy && json) {
            return Err(Error::Invalid(
                "outputs must include npy and json (surface.npy is the surface, surface.json \
                 the folder's index); only png may be left out"
                    .into(),
            ));
        }
        Ok(Outputs { png })
    }

    /// Parses a comma-separated list ("npy,json" or "npy,json,png").
    pub fn parse(list: &str) -> Result<Outputs> {
        Outputs::from_names(&list.split(',').collect::<Vec<_>>())
    }

    /// The names this set writes, as `parse` reads them.
    pub fn names(&self) -> Vec<&'static str> {
        let mut n = vec!["npy", "json"];
        if self.png {
            n.push("png");
        }
        n
    }
}

/// Writes a surface folder: surface.npy, the heightmaps `outputs` asks for, then
/// surface.json, staged and renamed together. Returns the paths written.
#[allow(clippy::too_many_arguments)]
pub fn write_surface_dir(
    dir: &Path,
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    backend: &BackendInfo,
    evaluate_s: f64,
    outputs: Outputs,
) -> Result<Vec<PathBuf>> {
    let mut set = AtomicDir::new(dir)?;
    stage_surface(
        &mut set, "", surface, part, gripper, backend, evaluate_s, outputs,
    )?;
    set.commit()
}

/// Stages the surface files (surface.npy, the heightmaps when `outputs` asks for them,
/// surface.json last as the folder's index; its `heightmap` names no file when they are
/// left out) under `prefix` ("" or "before/") into a set that the caller commits,
/// possibly with more files.
#[allow(clippy::too_many_arguments)]
pub fn stage_surface(
    set: &mut AtomicDir,
    prefix: &str,
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    backend: &BackendInfo,
    evaluate_s: f64,
    outputs: Outputs,
) -> Result<Vec<PathBuf>> {
    let t0 = Instant::now();
    let shape = (surface.axes.ntheta(), surface.axes.nx());
    let name = |n: &str| format!("{prefix}{n}");
    let (range, escape_cells) = surface.range_and_escapes();
    // Each file is built, encoded, written and synced on a thread of its own: at 4096^2
    // the gray16 encoding alone takes longer than the .npy's write, and serially the
    // three files would take several times the evaluation (BENCHMARKS.md). Each image is built
    // inside its thread, so it is freed as soon as its file is written.
    let mut files: Vec<(String, atomic::Fill<'_>)> = vec![(
        name(names::SURFACE_NPY),
        Box::new(move |w| npy::write_f32(w, shape, &surface.data)),
    )];
    // Nothing that describes an earlier surface under `prefix` is left beside this one:
    // its heightmaps (written again unless `outputs` leaves them out) and any analysis
    // of it (an analysis folder stages its own after this, and those are kept).
    set.replaces(prefix, |n| {
        n == names::SURFACE_GRAY_PNG || n == names::SURFACE_PNG || names::is_analysis_file(n)
    });
    if outputs.png {
        files.push((
            name(names::SURFACE_GRAY_PNG),
            Box::new(move |w| png::encode_gray16_png(surface, range, w)),
        ));
        files.push((
            name(names::SURFACE_PNG),
            Box::new(move |w| png::encode_colour_png(surface, range, w)),
        ));
    }
    let mut staged = set.stage_parallel(files)?;
    let meta = surface_json::SurfaceMeta::new(
        &surface.axes,
        gripper,
        part,
        backend,
        surface_json::Timing {
            evaluate_s,
            write_s: t0.elapsed().as_secs_f64(),
        },
        escape_cells,
        range,
        outputs,
    );
    staged.push(set.stage_index(&name(names::SURFACE_JSON), |w| {
        serde_json::to_writer_pretty(&mut *w, &meta).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?);
    Ok(staged)
}

/// Reads a surface folder back (surface.json + surface.npy), checking that they agree.
pub fn read_surface_dir(dir: &Path) -> Result<(Surface, surface_json::SurfaceMeta)> {
    let meta = surface_json::SurfaceMeta::load(&dir.join(names::SURFACE_JSON))?;
    let npy_path = dir.join(names::SURFACE_NPY);
    let (shape, data) = npy::read_f32(&npy_path)?;
    if shape != (meta.axes.ntheta(), meta.axes.nx()) {
        return Err(Error::Format {
            path: npy_path,
            message: format!(
                "shape {shape:?} does not match surface.json's ({}, {})",
                meta.axes.ntheta(),
                meta.axes.nx()
            ),
        });
    }
    // G is a plate distance: finite and >= the stroke's minimum, or +inf for escape. A NaN
    // or a negative cell would silently change which basins exist.
    if let Some((k, v)) = data
        .iter()
        .enumerate()
        .find(|&(_, &v)| v.is_nan() || v < 0.0)
    {
        let nx = meta.axes.nx();
        return Err(Error::Format {
            path: npy_path,
            message: format!(
                "cell (row {}, column {}) holds {v}: G must be a distance >= 0 or +inf (escape)",
                k / nx,
                k % nx
            ),
        });
    }
    Ok((
        Surface {
            axes: meta.axes,
            data,
        },
        meta,
    ))
}
