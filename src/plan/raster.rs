//! Reading a camera image: PNG, JPEG, GIF, BMP or TIFF (8 or 16 bit, grey, RGB, RGBA)
//! into a luma grid on the 0-255 scale. The size in the header is checked, against fixed
//! limits and the memory available, before any pixel is decoded, so a decompression bomb
//! costs nothing.

use std::io::Cursor;
use std::path::Path;

use crate::error::{Error, Result};

/// The largest image file read (bytes on disk).
pub const MAX_IMAGE_BYTES: u64 = 512 << 20;

/// The largest width or height accepted.
pub const MAX_SIDE: u32 = 32_768;

/// The most pixels accepted (256 megapixels).
pub const MAX_PIXELS: u64 = 256 << 20;

/// Peak working bytes per pixel of a plan's image stage: the decoded image (at most 8
/// bytes a pixel for 16-bit RGBA), the luma grid (4), the labels and masks (about 10).
pub const BYTES_PER_PIXEL: u64 = 24;

/// A grey image, row-major, `data[v * width + u]`, values on the 0-255 scale (16-bit
/// images are scaled by 1/257, colour goes to luma with Rec. 709 weights, transparent
/// pixels are composited over white).
#[derive(Debug, Clone, PartialEq)]
pub struct Luma {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl Luma {
    /// A luma grid of `width` x `height` values; refuses a length that does not match.
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Luma> {
        if width.checked_mul(height) != Some(data.len()) || width == 0 || height == 0 {
            return Err(Error::Invalid(format!(
                "an image of {width} x {height} pixels needs {} values, got {}",
                width.saturating_mul(height),
                data.len()
            )));
        }
        if let Some(k) = data.iter().position(|v| !v.is_finite()) {
            return Err(Error::Invalid(format!(
                "pixel ({}, {}) is not a finite value",
                k % width,
                k / width
            )));
        }
        Ok(Luma {
            width,
            height,
            data,
        })
    }

    #[inline]
    pub fn at(&self, u: usize, v: usize) -> f32 {
        self.data[v * self.width + u]
    }
}

/// Refuses an image of `width` x `height` beyond the limits or the memory available.
pub fn check_size(width: u64, height: u64) -> Result<()> {
    if width > MAX_SIDE as u64 || height > MAX_SIDE as u64 || width * height > MAX_PIXELS {
        return Err(Error::Invalid(format!(
            "the image is {width} x {height} pixels; at most {MAX_SIDE} a side and {} \
             megapixels are read",
            MAX_PIXELS >> 20
        )));
    }
    let needed = width * height * BYTES_PER_PIXEL;
    let usable = crate::model::grid::available_memory() / 4 * 3;
    if needed > usable {
        return Err(Error::Invalid(format!(
            "the image ({width} x {height}) needs {} MiB to plan from, {} MiB available",
            needed.div_ceil(1 << 20),
            usable >> 20
        )));
    }
    Ok(())
}

fn format_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads and decodes the image file `path` (the format from its content).
pub fn load(path: &Path) -> Result<Luma> {
    let bytes = crate::input::read_bytes(path, MAX_IMAGE_BYTES)?;
    decode(&bytes, path)
}

/// Decodes an image held in memory; `path` names it in errors.
pub fn decode(bytes: &[u8], path: &Path) -> Result<Luma> {
    let reader = || -> Result<image::ImageReader<Cursor<&[u8]>>> {
        let r = image::ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format_err(path, e.to_string()))?;
        if r.format().is_none() {
            return Err(format_err(
                path,
                "is not an image formcage reads (PNG, JPEG, GIF, BMP, TIFF)",
            ));
        }
        Ok(r)
    };
    let (w, h) = reader()?
        .into_dimensions()
        .map_err(|e| format_err(path, format!("unreadable image header: {e}")))?;
    check_size(w as u64, h as u64)?;
    let mut r = reader()?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    // The header's size passed; a decoder asking for more than its pixels could need is
    // refused (a bomb whose header lies).
    limits.max_alloc = Some((w as u64 * h as u64 * 8).max(1 << 20) + (64 << 20));
    r.limits(limits);
    let img = r
        .decode()
        .map_err(|e| format_err(path, format!("cannot decode the image: {e}")))?;
    Ok(to_luma(&img))
}

/// Rec. 709 luma of an RGB triple.
#[inline]
fn luma709(r: f32, g: f32, b: f32) -> f32 {
    0.2126 * r + 0.7152 * g + 0.0722 * b
}

/// Any decoded image as luma on the 0-255 scale.
pub fn to_luma(img: &image::DynamicImage) -> Luma {
    use image::DynamicImage as D;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let data: Vec<f32> = match img {
        D::ImageLuma8(b) => b.as_raw().iter().map(|&v| v as f32).collect(),
        D::ImageLuma16(b) => b.as_raw().iter().map(|&v| v as f32 / 257.0).collect(),
        D::ImageRgb8(b) => b
            .as_raw()
            .chunks_exact(3)
            .map(|p| luma709(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect(),
        _ => {
            let f = img.to_rgba32f();
            f.as_raw()
                .chunks_exact(4)
                .map(|p| 255.0 * (p[3] * luma709(p[0], p[1], p[2]) + (1.0 - p[3])))
                .collect()
        }
    };
    Luma {
        width,
        height,
        data,
    }
}
