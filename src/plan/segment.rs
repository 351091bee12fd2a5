//! Segmentation: a global threshold (Otsu's by default), the polarity (the background is
//! the class covering most of the image border), and the part as the largest 8-connected
//! component of part pixels, its holes filled. Other components and holes are counted for
//! the warnings; a part touching the border, no part, or a part under [`MIN_PART_PIXELS`]
//! is refused.

use serde::{Deserialize, Serialize};

use super::raster::Luma;
use crate::error::{Error, Result};

/// The smallest part accepted, in pixels.
pub const MIN_PART_PIXELS: usize = 100;

/// Which side of the threshold the part is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Polarity {
    /// Darker than the threshold (on a light table).
    Dark,
    /// Lighter than the threshold.
    Light,
}

impl std::str::FromStr for Polarity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Polarity> {
        match s {
            "dark" => Ok(Polarity::Dark),
            "light" => Ok(Polarity::Light),
            _ => Err(Error::Invalid(format!(
                "polarity '{s}': expected auto, dark or light"
            ))),
        }
    }
}

/// The segmented part.
#[derive(Debug, Clone)]
pub struct Segmented {
    pub threshold: f64,
    pub part_is: Polarity,
    /// The part's signed field: > 0 inside (luma minus threshold, sign by polarity) on
    /// the part and its neighbours, forced positive in filled holes and negative on other
    /// components, so that its zero set is the part's outer outline alone.
    pub field: Vec<f32>,
    /// The part's pixels (holes filled), row-major.
    pub mask: Vec<bool>,
    pub part_pixels: usize,
    pub ignored_components: usize,
    pub holes_ignored: usize,
    /// The part's pixel bounding box, inclusive: (u_min, v_min, u_max, v_max).
    pub bbox: (usize, usize, usize, usize),
}

/// Otsu's threshold of the luma values: the histogram (1024 bins over 0-256) threshold
/// maximising the between-class variance, then refined to the fixed point of Otsu's
/// stationarity condition t = (mean below t + mean above t) / 2, which removes the bins'
/// quantisation and centres the threshold between the two levels.
pub fn otsu(img: &Luma) -> f64 {
    const BINS: usize = 1024;
    let scale = BINS as f64 / 256.0;
    // Counts and value sums per bin: the class means below are exact for a threshold at
    // a bin edge (8-bit values fall one to a bin).
    let mut hist = vec![0u64; BINS];
    let mut sums = vec![0.0f64; BINS];
    for &v in &img.data {
        let k = ((v as f64 * scale) as usize).min(BINS - 1);
        hist[k] += 1;
        sums[k] += v as f64;
    }
    let total: u64 = hist.iter().sum();
    let sum_all: f64 = sums.iter().sum();
    // Class sizes and sums of the bins below edge k.
    let below = |k: usize| -> (u64, f64) { (hist[..k].iter().sum(), sums[..k].iter().sum()) };
    let (mut w0, mut s0, mut best, mut best_k) = (0u64, 0.0f64, -1.0f64, 0usize);
    for k in 0..BINS - 1 {
        w0 += hist[k];
        s0 += sums[k];
        let w1 = total - w0;
        if w0 == 0 || w1 == 0 {
            continue;
        }
        let d = s0 / w0 as f64 - (sum_all - s0) / w1 as f64;
        let var = w0 as f64 * w1 as f64 * d * d;
        if var > best {
            best = var;
            best_k = k + 1;
        }
    }
    let mut t = best_k as f64 / scale;
    for _ in 0..64 {
        let edge = ((t * scale).ceil() as usize).min(BINS);
        let (n0, m0) = below(edge);
        let (n1, m1) = (total - n0, sum_all - m0);
        if n0 == 0 || n1 == 0 {
            break;
        }
        let next = 0.5 * (m0 / n0 as f64 + m1 / n1 as f64);
        let done = (next - t).abs() < 1e-6;
        t = next;
        if done {
            break;
        }
    }
    t
}

/// The polarity that makes the border's majority class the background.
pub fn auto_polarity(img: &Luma, threshold: f64) -> Polarity {
    let (w, h) = (img.width, img.height);
    let (mut light, mut all) = (0usize, 0usize);
    let mut count = |u: usize, v: usize| {
        all += 1;
        light += usize::from(img.at(u, v) as f64 > threshold);
    };
    for u in 0..w {
        count(u, 0);
        if h > 1 {
            count(u, h - 1);
        }
    }
    for v in 1..h.saturating_sub(1) {
        count(0, v);
        if w > 1 {
            count(w - 1, v);
        }
    }
    if 2 * light >= all {
        Polarity::Dark
    } else {
        Polarity::Light
    }
}

/// Labels the 8-connected components of `on`; returns the labels (0: off, 1..) and the
/// size of each label (index 0 unused).
fn label8(on: &[bool], w: usize, h: usize) -> (Vec<u32>, Vec<usize>) {
    let mut labels = vec![0u32; on.len()];
    let mut sizes = vec![0usize];
    let mut stack = Vec::new();
    for start in 0..on.len() {
        if !on[start] || labels[start] != 0 {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0;
        labels[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            size += 1;
            let (u, v) = ((k % w) as i64, (k / w) as i64);
            for dv in -1..=1i64 {
                for du in -1..=1i64 {
                    let (uu, vv) = (u + du, v + dv);
                    if uu < 0 || vv < 0 || uu >= w as i64 || vv >= h as i64 {
                        continue;
                    }
                    let n = vv as usize * w + uu as usize;
                    if on[n] && labels[n] == 0 {
                        labels[n] = id;
                        stack.push(n);
                    }
                }
            }
        }
        sizes.push(size);
    }
    (labels, sizes)
}

/// Fills the holes of `mask` (4-connected regions of the rest that do not reach the
/// border); returns how many there were.
fn fill_holes(mask: &mut [bool], w: usize, h: usize) -> usize {
    // 0: unvisited, 1: outside (reached from the border), 2: a hole.
    let mut state = vec![0u8; mask.len()];
    let mut stack = Vec::new();
    let flood = |seed: usize, mark: u8, state: &mut Vec<u8>, stack: &mut Vec<usize>| {
        state[seed] = mark;
        stack.push(seed);
        while let Some(k) = stack.pop() {
            let (u, v) = (k % w, k / w);
            let mut visit = |n: usize| {
                if !mask[n] && state[n] == 0 {
                    state[n] = mark;
                    stack.push(n);
                }
            };
            if u > 0 {
                visit(k - 1);
            }
            if u + 1 < w {
                visit(k + 1);
            }
            if v > 0 {
                visit(k - w);
            }
            if v + 1 < h {
                visit(k + w);
            }
        }
    };
    for k in 0..mask.len() {
        let (u, v) = (k % w, k / w);
        let border = u == 0 || v == 0 || u + 1 == w || v + 1 == h;
        if border && !mask[k] && state[k] == 0 {
            flood(k, 1, &mut state, &mut stack);
        }
    }
    let mut holes = 0;
    for k in 0..mask.len() {
        if !mask[k] && state[k] == 0 {
            holes += 1;
            flood(k, 2, &mut state, &mut stack);
        }
    }
    for (m, s) in mask.iter_mut().zip(&state) {
        *m |= *s == 2;
    }
    holes
}

/// Segments `img` at `threshold` (None: [`otsu`]) with the part on the `polarity` side
/// (None: [`auto_polarity`]).
pub fn segment(
    img: &Luma,
    threshold: Option<f64>,
    polarity: Option<Polarity>,
) -> Result<Segmented> {
    let (w, h) = (img.width, img.height);
    let t = threshold.unwrap_or_else(|| otsu(img));
    let part_is = polarity.unwrap_or_else(|| auto_polarity(img, t));
    let sign = if part_is == Polarity::Dark { -1.0 } else { 1.0 };
    let tf = t as f32;
    let mut field: Vec<f32> = img.data.iter().map(|&v| sign * (v - tf)).collect();
    let on: Vec<bool> = field.iter().map(|&s| s > 0.0).collect();
    let (labels, sizes) = label8(&on, w, h);
    let Some((best, &part_pixels)) = sizes.iter().enumerate().skip(1).max_by_key(|p| *p.1) else {
        return Err(Error::Invalid(format!(
            "no part in the image: no pixel is {} than the threshold {t:.1}",
            if part_is == Polarity::Dark {
                "darker"
            } else {
                "lighter"
            }
        )));
    };
    if part_pixels < MIN_PART_PIXELS {
        return Err(Error::Invalid(format!(
            "the part is {part_pixels} pixels, below {MIN_PART_PIXELS}: too small to plan from \
             (threshold {t:.1}, part {})",
            if part_is == Polarity::Dark {
                "dark"
            } else {
                "light"
            }
        )));
    }
    let best = best as u32;
    let mut mask: Vec<bool> = labels.iter().map(|&l| l == best).collect();
    let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
    for (k, _) in mask.iter().enumerate().filter(|p| *p.1) {
        let (u, v) = (k % w, k / w);
        (u0, v0, u1, v1) = (u0.min(u), v0.min(v), u1.max(u), v1.max(v));
    }
    if u0 == 0 || v0 == 0 || u1 + 1 == w || v1 + 1 == h {
        return Err(Error::Invalid(format!(
            "the part touches the image border (pixels {u0}..{u1} x {v0}..{v1} of {w} x {h}): \
             it may be cut off; frame it whole"
        )));
    }
    let holes_ignored = fill_holes(&mut mask, w, h);
    for (k, s) in field.iter_mut().enumerate() {
        if mask[k] {
            *s = s.abs().max(f32::MIN_POSITIVE);
        } else if labels[k] != 0 {
            *s = -s.abs();
        }
    }
    Ok(Segmented {
        threshold: t,
        part_is,
        field,
        part_pixels: mask.iter().filter(|&&m| m).count(),
        mask,
        ignored_components: sizes.len() - 2,
        holes_ignored,
        bbox: (u0, v0, u1, v1),
    })
}
