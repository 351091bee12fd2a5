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

/// Writes a surface folder: surface.npy, both heightmaps, then surface.json, staged and
/// renamed together. Returns the paths written.
pub fn write_surface_dir(
    dir: &Path,
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    backend: &BackendInfo,
    evaluate_s: f64,
) -> Result<Vec<PathBuf>> {
    let mut set = AtomicDir::new(dir)?;
    stage_surface(&mut set, "", surface, part, gripper, backend, evaluate_s)?;
    set.commit()
}

/// Stages the surface files (surface.npy, both heightmaps, surface.json last, as the
/// folder's index) under `prefix` ("" or "before/") into a set that the caller commits,
/// possibly with more files.
pub fn stage_surface(
    set: &mut AtomicDir,
    prefix: &str,
    surface: &Surface,
    part: &Part,
    gripper: &Gripper,
    backend: &BackendInfo,
    evaluate_s: f64,
) -> Result<Vec<PathBuf>> {
    let t0 = Instant::now();
    let shape = (surface.axes.ntheta(), surface.axes.nx());
    let name = |n: &str| format!("{prefix}{n}");
    let mut staged = vec![set.stage(&name(names::SURFACE_NPY), |w| {
        npy::write_f32(w, shape, &surface.data)
    })?];
    let (gray, range) = png::gray16_image(surface);
    staged.push(set.stage(&name(names::SURFACE_GRAY_PNG), |w| {
        png::encode_png(&gray, w)
    })?);
    drop(gray);
    let colour = png::colour_image(surface);
    staged.push(set.stage(&name(names::SURFACE_PNG), |w| png::encode_png(&colour, w))?);
    drop(colour);
    let meta = surface_json::SurfaceMeta::new(
        &surface.axes,
        gripper,
        part,
        backend,
        surface_json::Timing {
            evaluate_s,
            write_s: t0.elapsed().as_secs_f64(),
        },
        surface.escape_cells(),
        range,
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
