//! Heightmap PNGs (docs/model.md section 3): a 16-bit grayscale image for machines (escape = 0,
//! finite values linear onto 1..=65535 from G_min to G_max) and an RGBA colour image for
//! people (viridis, escape transparent). Row 0 of either is the largest theta; x runs
//! right.

use std::io::Write;

use image::{ImageBuffer, Luma, Rgba, RgbaImage};

use super::colormap::viridis;
use crate::eval::Surface;

/// The 16-bit code of a value: 0 for escape, 1..=65535 across [lo, hi].
#[inline]
pub fn gray16_code(v: f32, lo: f32, hi: f32) -> u16 {
    if !v.is_finite() {
        return 0;
    }
    if hi <= lo {
        return 1;
    }
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    1 + (t * 65534.0).round() as u16
}

/// A 16-bit grayscale image.
pub type Gray16Image = ImageBuffer<Luma<u16>, Vec<u16>>;

/// The grayscale heightmap, and the (G_min, G_max) it maps from (None: all escape).
pub fn gray16_image(s: &Surface) -> (Gray16Image, Option<(f32, f32)>) {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let range = s.finite_range();
    let (lo, hi) = range.unwrap_or((0.0, 0.0));
    let mut img = ImageBuffer::new(nx as u32, nt as u32);
    for j in 0..nt {
        let y = (nt - 1 - j) as u32;
        for (i, &v) in s.row(j).iter().enumerate() {
            img.put_pixel(i as u32, y, Luma([gray16_code(v, lo, hi)]));
        }
    }
    (img, range)
}

/// The colour heightmap: viridis from G_min (dark) to G_max (yellow), escape transparent.
pub fn colour_image(s: &Surface) -> RgbaImage {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let (lo, hi) = s.finite_range().unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut img = RgbaImage::new(nx as u32, nt as u32);
    for j in 0..nt {
        let y = (nt - 1 - j) as u32;
        for (i, &v) in s.row(j).iter().enumerate() {
            let px = if v.is_finite() {
                let [r, g, b] = viridis((v - lo) / span);
                Rgba([r, g, b, 255])
            } else {
                Rgba([0, 0, 0, 0])
            };
            img.put_pixel(i as u32, y, px);
        }
    }
    img
}

/// PNG-encodes any image into a writer (for atomic staging).
pub fn encode_png<P, C>(img: &ImageBuffer<P, C>, w: &mut dyn Write) -> std::io::Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    use image::ImageEncoder;
    let enc = image::codecs::png::PngEncoder::new(w);
    enc.write_image(
        image::EncodableLayout::as_bytes(img.as_raw().deref_slice()),
        img.width(),
        img.height(),
        P::COLOR_TYPE,
    )
    .map_err(std::io::Error::other)
}

trait DerefSlice<T> {
    fn deref_slice(&self) -> &[T];
}

impl<T, C: std::ops::Deref<Target = [T]>> DerefSlice<T> for C {
    fn deref_slice(&self) -> &[T] {
        self
    }
}
