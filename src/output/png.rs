//! Heightmap PNGs (docs/model.md section 3): a 16-bit grayscale image for machines (escape = 0,
//! finite values linear onto 1..=65535 from G_min to G_max) and an RGBA colour image for
//! people (viridis, escape transparent). Row 0 of either is the largest theta; x runs
//! right.
//!
//! The heightmaps of a large grid are the slowest part of writing a surface folder, so
//! the files are streamed straight from the surface, a band of rows at a time, each row's
//! codes computed in vectorised blocks ([`gray16_codes`], [`colour_row`]: the per-value
//! definitions [`gray16_code`] and [`colour_of`] a row at a time), with the fastest
//! settings that keep them small ([`encode_gray16_png`], [`encode_colour_png`]);
//! the in-memory images ([`gray16_image`], [`colour_image`]) are for the pictures and the
//! tests.

use std::io::Write;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageBuffer, Luma, RgbaImage};
use rayon::prelude::*;

use super::colormap::VIRIDIS;
use crate::eval::Surface;

/// `x.round()` (half away from zero) for 0 <= x < 2^24, without the libm call that
/// `f32::round` is on baseline x86-64 (no SSE4.1 rounding instruction), which per pixel
/// would dominate building a heightmap. `x - trunc(x)` is exact, so the
/// comparison with 0.5 decides as `round` does (`(x + 0.5) as u32` would not: it rounds
/// 0.5 - 2^-25 up).
#[inline]
fn round_nonneg(x: f32) -> u32 {
    let i = x as u32;
    i + u32::from(x - i as f32 >= 0.5)
}

/// The 16-bit code of a value: 0 for escape, 1..=65535 across [lo, hi]. The definition
/// that [`gray16_codes`] computes a row at a time.
#[inline]
pub fn gray16_code(v: f32, lo: f32, hi: f32) -> u16 {
    if !v.is_finite() {
        return 0;
    }
    if hi <= lo {
        return 1;
    }
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    1 + round_nonneg(t * 65534.0) as u16
}

/// The RGBA colour of a value: viridis across [lo, lo + span] (as
/// [`super::colormap::viridis`], with the rounding of [`round_nonneg`]), escape transparent
/// black. The definition that [`colour_row`] computes a row at a time.
#[inline]
pub fn colour_of(v: f32, lo: f32, span: f32) -> [u8; 4] {
    if v.is_finite() {
        let t = (v - lo) / span;
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let [r, g, b] = VIRIDIS[round_nonneg(t * 255.0) as usize];
        [r, g, b, 255]
    } else {
        [0, 0, 0, 0]
    }
}

/// Pixels per block of the row functions ([`gray16_codes`], [`gray16_row_be`],
/// [`colour_row`]): each block's codes are computed first in a loop with no branch and no
/// table, which the compiler vectorises, then stored or looked up.
const BLOCK: usize = 64;

/// The codes of a block: `1 + round(clamp((v - lo) / span, 0, 1) * scale)`, 0 for an
/// escape, in [`gray16_code`]'s arithmetic with its branches as selects. `max(0).min(1)`
/// is `clamp(0, 1)` wherever the code is kept, and, unlike `clamp`, turns a NaN (an
/// escape's, whose code is 0) into a number, so `x` stays inside i32 and `as i32` (whose
/// saturation never acts here) is the truncation of `round_nonneg`.
#[allow(clippy::manual_clamp)]
#[inline(always)]
fn codes_of(vs: &[f32], lo: f32, span: f32, scale: f32, out: &mut [u16]) {
    for (o, &v) in out.iter_mut().zip(vs) {
        let x = ((v - lo) / span).max(0.0).min(1.0) * scale;
        let i = x as i32;
        let code = 1 + i + i32::from(x - i as f32 >= 0.5);
        *o = if v.is_finite() { code as u16 } else { 0 };
    }
}

/// [`codes_of`], compiled for AVX2 where the processor has it (8 values an instruction
/// instead of SSE2's 4; the same operations, so the same codes).
#[inline(always)]
fn codes(vs: &[f32], lo: f32, span: f32, scale: f32, out: &mut [u16]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        return unsafe { codes_avx2(vs, lo, span, scale, out) };
    }
    codes_of(vs, lo, span, scale, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn codes_avx2(vs: &[f32], lo: f32, span: f32, scale: f32, out: &mut [u16]) {
    codes_of(vs, lo, span, scale, out)
}

/// [`gray16_code`] of every value of `row` into `out` (as long).
pub fn gray16_codes(row: &[f32], lo: f32, hi: f32, out: &mut [u16]) {
    debug_assert_eq!(row.len(), out.len());
    if hi <= lo {
        for (o, &v) in out.iter_mut().zip(row) {
            *o = u16::from(v.is_finite());
        }
        return;
    }
    for (vs, os) in row.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
        codes(vs, lo, hi - lo, 65534.0, os);
    }
}

/// [`gray16_codes`] of `row` in PNG's big-endian byte order (`out` twice as long).
pub fn gray16_row_be(row: &[f32], lo: f32, hi: f32, out: &mut [u8]) {
    debug_assert_eq!(2 * row.len(), out.len());
    let mut block = [0u16; BLOCK];
    for (vs, os) in row.chunks(BLOCK).zip(out.chunks_mut(2 * BLOCK)) {
        let block = &mut block[..vs.len()];
        gray16_codes(vs, lo, hi, block);
        for (o, c) in os.chunks_exact_mut(2).zip(block.iter()) {
            o.copy_from_slice(&c.to_be_bytes());
        }
    }
}

/// The colours of [`colour_of`] by code: 0 escape (transparent black), 1 + k viridis k.
const COLOURS: [[u8; 4]; 257] = {
    let mut t = [[0u8; 4]; 257];
    let mut k = 0;
    while k < 256 {
        let [r, g, b] = VIRIDIS[k];
        t[k + 1] = [r, g, b, 255];
        k += 1;
    }
    t
};

/// [`colour_of`] of every value of `row` into `out` (RGBA, four times as long). The
/// codes are those of [`gray16_code`]'s arithmetic on 255 steps: `(v - lo) / span` is
/// NaN only where `v` is (an escape), so the NaN test of `colour_of` is the clamp's.
pub fn colour_row(row: &[f32], lo: f32, span: f32, out: &mut [u8]) {
    debug_assert_eq!(4 * row.len(), out.len());
    let mut block = [0u16; BLOCK];
    for (vs, os) in row.chunks(BLOCK).zip(out.chunks_mut(4 * BLOCK)) {
        let block = &mut block[..vs.len()];
        codes(vs, lo, span, 255.0, block);
        for (o, &c) in os.chunks_exact_mut(4).zip(block.iter()) {
            o.copy_from_slice(&COLOURS[usize::from(c).min(256)]);
        }
    }
}

/// A 16-bit grayscale image.
pub type Gray16Image = ImageBuffer<Luma<u16>, Vec<u16>>;

/// The grayscale heightmap, and the (G_min, G_max) it maps from (None: all escape).
pub fn gray16_image(s: &Surface) -> (Gray16Image, Option<(f32, f32)>) {
    let range = s.finite_range();
    (gray16_image_in(s, range), range)
}

/// The grayscale heightmap over `range` (the surface's finite range, computed once by a
/// caller that needs it for more than one picture).
pub fn gray16_image_in(s: &Surface, range: Option<(f32, f32)>) -> Gray16Image {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let (lo, hi) = range.unwrap_or((0.0, 0.0));
    let mut raw = vec![0u16; nx * nt];
    // Image row y holds surface row nt - 1 - y (row 0 is the largest theta).
    raw.par_chunks_mut(nx.max(1))
        .enumerate()
        .for_each(|(y, out)| gray16_codes(s.row(nt - 1 - y), lo, hi, out));
    ImageBuffer::from_raw(nx as u32, nt as u32, raw).expect("buffer of nx * ntheta pixels")
}

/// surface_gray16.png's file, written straight from the surface: the codes of
/// [`gray16_image_in`] in PNG's big-endian order, encoded as [`encode_heightmap_png`]
/// encodes the image (fdeflate's fast path, [`HEIGHTMAP_FILTER`]) but streamed band by
/// band (`encode_streamed`): no image buffer, no compressed copy in memory. The pixels
/// are those of the image; the IDAT chunking differs.
pub fn encode_gray16_png(
    s: &Surface,
    range: Option<(f32, f32)>,
    w: &mut dyn Write,
) -> std::io::Result<()> {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let (lo, hi) = range.unwrap_or((0.0, 0.0));
    let info = (::png::ColorType::Grayscale, ::png::BitDepth::Sixteen, 2);
    encode_streamed(w, nx, nt, info, |y, out| {
        gray16_row_be(s.row(nt - 1 - y), lo, hi, out)
    })
}

/// surface.png's file, written straight from the surface: the pixels of
/// [`colour_image_in`], streamed as [`encode_gray16_png`] streams its codes.
pub fn encode_colour_png(
    s: &Surface,
    range: Option<(f32, f32)>,
    w: &mut dyn Write,
) -> std::io::Result<()> {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let (lo, hi) = range.unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let info = (::png::ColorType::Rgba, ::png::BitDepth::Eight, 4);
    encode_streamed(w, nx, nt, info, |y, out| {
        colour_row(s.row(nt - 1 - y), lo, span, out)
    })
}

/// Rows per band of a streamed heightmap: a few hundred KiB of pixels at 4096 columns.
const STREAM_BAND_ROWS: usize = 16;
/// The size of each IDAT chunk of a streamed heightmap (and of the png crate's buffer).
const STREAM_CHUNK_BYTES: usize = 1 << 20;

/// Encodes a `width` x `height` image whose row y `row(y, out)` writes into `out` (`bytes`
/// per pixel, PNG's sample order), with the heightmaps' settings: the png crate's fdeflate
/// path ([`CompressionType::Fast`]) and [`HEIGHTMAP_FILTER`], the rows built a band at a
/// time and handed to its stream writer. At 4096^2 that leaves out the 32 MiB (gray16)
/// or 64 MiB (RGBA) image and the compressed copy the whole-image encoder builds, whose
/// fresh pages cost more than their encoding on the 2-core VM of BENCHMARKS.md.
fn encode_streamed(
    w: &mut dyn Write,
    width: usize,
    height: usize,
    (colour, depth, bytes): (::png::ColorType, ::png::BitDepth, usize),
    row: impl Fn(usize, &mut [u8]),
) -> std::io::Result<()> {
    let io = std::io::Error::other;
    let mut enc = ::png::Encoder::with_info(w, ::png::Info::with_size(width as u32, height as u32))
        .map_err(io)?;
    enc.set_color(colour);
    enc.set_depth(depth);
    enc.set_compression(::png::Compression::Fast);
    enc.set_filter(match HEIGHTMAP_FILTER {
        FilterType::Paeth => ::png::Filter::Paeth,
        FilterType::Up => ::png::Filter::Up,
        FilterType::Sub => ::png::Filter::Sub,
        FilterType::Avg => ::png::Filter::Avg,
        FilterType::NoFilter => ::png::Filter::NoFilter,
        _ => ::png::Filter::Adaptive,
    });
    let mut writer = enc.write_header().map_err(io)?;
    let mut stream = writer
        .stream_writer_with_size(STREAM_CHUNK_BYTES)
        .map_err(io)?;
    let row_bytes = width * bytes;
    let mut band = vec![0u8; STREAM_BAND_ROWS * row_bytes];
    for y0 in (0..height).step_by(STREAM_BAND_ROWS) {
        let rows = STREAM_BAND_ROWS.min(height - y0);
        for (k, out) in band
            .chunks_exact_mut(row_bytes.max(1))
            .take(rows)
            .enumerate()
        {
            row(y0 + k, out);
        }
        stream.write_all(&band[..rows * row_bytes])?;
    }
    stream.finish().map_err(io)?;
    writer.finish().map_err(io)
}

/// The colour heightmap: viridis from G_min (dark) to G_max (yellow), escape transparent.
pub fn colour_image(s: &Surface) -> RgbaImage {
    colour_image_in(s, s.finite_range())
}

/// The colour heightmap over `range` (see [`gray16_image_in`]).
pub fn colour_image_in(s: &Surface, range: Option<(f32, f32)>) -> RgbaImage {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let (lo, hi) = range.unwrap_or((0.0, 1.0));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let mut raw = vec![0u8; 4 * nx * nt];
    raw.par_chunks_mut((4 * nx).max(1))
        .enumerate()
        .for_each(|(y, out)| colour_row(s.row(nt - 1 - y), lo, span, out));
    ImageBuffer::from_raw(nx as u32, nt as u32, raw).expect("buffer of nx * ntheta pixels")
}

/// PNG-encodes any image into a writer (for atomic staging), with the image crate's
/// default settings (fast deflate, adaptive filter): for pictures, where the adaptive
/// filter's smaller files are worth its time.
pub fn encode_png<P, C>(img: &ImageBuffer<P, C>, w: &mut dyn Write) -> std::io::Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    encode_with(img, PngEncoder::new(w))
}

/// The filter of the heightmaps. Measured on convex39 at 4096^2 (BENCHMARKS.md, "Writing
/// a surface folder"): Paeth gives the smallest files of the single filters (the gray16
/// as small as Adaptive's, 15 MB against 18.5 MB for Sub or Up) and is faster than
/// Adaptive, which tries every filter on every row.
pub const HEIGHTMAP_FILTER: FilterType = FilterType::Paeth;

/// PNG-encodes a heightmap: the png crate's fdeflate fast path ([`CompressionType::Fast`])
/// with [`HEIGHTMAP_FILTER`]. The pixels are exactly those of `img`; only the deflate
/// stream differs from [`encode_png`]'s.
pub fn encode_heightmap_png<P, C>(img: &ImageBuffer<P, C>, w: &mut dyn Write) -> std::io::Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    encode_with(
        img,
        PngEncoder::new_with_quality(w, CompressionType::Fast, HEIGHTMAP_FILTER),
    )
}

fn encode_with<P, C>(
    img: &ImageBuffer<P, C>,
    enc: PngEncoder<&mut dyn Write>,
) -> std::io::Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    use image::ImageEncoder;
    let raw: &[P::Subpixel] = img.as_raw();
    enc.write_image(
        image::EncodableLayout::as_bytes(raw),
        img.width(),
        img.height(),
        P::COLOR_TYPE,
    )
    .map_err(std::io::Error::other)
}
