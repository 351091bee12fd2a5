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
    /// The part's signed field (luma minus threshold, sign by polarity): within the part's
    /// box grown by one pixel, > 0 exactly on the part (forced positive in its filled
    /// holes) and <= 0 elsewhere (forced negative on other components), so that its zero
    /// set there is the part's outer outline alone; outside that box, the raw value.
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

/// A run of pixels in one row: columns `s..e` of row `v`.
#[derive(Debug, Clone, Copy)]
struct Run {
    v: usize,
    s: usize,
    e: usize,
}

/// Union-find over run indices, with path halving.
struct Forest(Vec<u32>);

impl Forest {
    fn find(&mut self, mut a: u32) -> u32 {
        while self.0[a as usize] != a {
            let up = self.0[self.0[a as usize] as usize];
            self.0[a as usize] = up;
            a = up;
        }
        a
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // The smaller index is the root: a component's root is its first run.
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.0[hi as usize] = lo;
        }
    }
}

/// Joins the runs of each row to those of the row above that touch them: with `diag`,
/// 8-connected (columns overlapping or meeting at a corner), else 4-connected (sharing a
/// column). `rows[v]` is the index range of row v's runs, sorted by column.
fn join_runs(runs: &[Run], rows: &[(usize, usize)], diag: bool) -> Forest {
    let mut f = Forest((0..runs.len() as u32).collect());
    let reach = usize::from(diag);
    for v in 1..rows.len() {
        let (above, here) = (rows[v - 1], rows[v]);
        let mut j = above.0;
        for i in here.0..here.1 {
            let r = runs[i];
            // Skip runs above that end before this one can touch them.
            while j < above.1 && runs[j].e + reach <= r.s {
                j += 1;
            }
            let mut k = j;
            while k < above.1 && runs[k].s < r.e + reach {
                f.union(i as u32, k as u32);
                k += 1;
            }
        }
    }
    f
}

/// The runs of pixels with `inside(value)` in rows `v0..v1`, columns `u0..u1`, and each
/// row's range of run indices (relative to v0).
fn runs_of(
    width: usize,
    (u0, v0, u1, v1): (usize, usize, usize, usize),
    inside: impl Fn(usize) -> bool,
) -> (Vec<Run>, Vec<(usize, usize)>) {
    let mut runs = Vec::new();
    let mut rows = Vec::with_capacity(v1 - v0);
    for v in v0..v1 {
        let first = runs.len();
        let mut u = u0;
        while u < u1 {
            if !inside(v * width + u) {
                u += 1;
                continue;
            }
            let s = u;
            while u < u1 && inside(v * width + u) {
                u += 1;
            }
            runs.push(Run { v, s, e: u });
        }
        rows.push((first, runs.len()));
    }
    (runs, rows)
}

/// Fills the holes of the part (4-connected regions of the other pixels inside its box
/// `bbox`, inclusive, that do not reach the box's edge) into `mask`; returns how many.
fn fill_holes(
    mask: &mut [bool],
    width: usize,
    (u0, v0, u1, v1): (usize, usize, usize, usize),
) -> usize {
    let (runs, rows) = runs_of(width, (u0, v0, u1 + 1, v1 + 1), |k| !mask[k]);
    let mut f = join_runs(&runs, &rows, false);
    // Roots of the regions that reach the box's edge (and so the rest of the image).
    let mut open = vec![false; runs.len()];
    for (i, r) in runs.iter().enumerate() {
        if r.v == v0 || r.v == v1 || r.s == u0 || r.e == u1 + 1 {
            let root = f.find(i as u32) as usize;
            open[root] = true;
        }
    }
    let mut holes = 0;
    for (i, &r) in runs.iter().enumerate() {
        let root = f.find(i as u32) as usize;
        if open[root] {
            continue;
        }
        holes += usize::from(root == i);
        mask[r.v * width + r.s..r.v * width + r.e].fill(true);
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
    let (runs, rows) = runs_of(w, (0, 0, w, h), |k| field[k] > 0.0);
    let mut forest = join_runs(&runs, &rows, true);
    // Pixels per component, at its root run (the root is a component's first run).
    let mut sizes = vec![0usize; runs.len()];
    let mut components = 0;
    for (i, r) in runs.iter().enumerate() {
        let root = forest.find(i as u32) as usize;
        components += usize::from(root == i);
        sizes[root] += r.e - r.s;
    }
    // Ties go to the last component in raster order.
    let best = (0..runs.len())
        .filter(|&i| sizes[i] > 0)
        .max_by_key(|&i| sizes[i]);
    let Some(best) = best else {
        return Err(Error::Invalid(format!(
            "no part in the image: no pixel is {} than the threshold {t:.1}",
            if part_is == Polarity::Dark {
                "darker"
            } else {
                "lighter"
            }
        )));
    };
    let part_pixels = sizes[best];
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
    let mut mask = vec![false; w * h];
    let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, r) in runs.iter().enumerate() {
        if forest.find(i as u32) as usize == best {
            mask[r.v * w + r.s..r.v * w + r.e].fill(true);
            (u0, v0, u1, v1) = (u0.min(r.s), v0.min(r.v), u1.max(r.e - 1), v1.max(r.v));
        }
    }
    if u0 == 0 || v0 == 0 || u1 + 1 == w || v1 + 1 == h {
        return Err(Error::Invalid(format!(
            "the part touches the image border (pixels {u0}..{u1} x {v0}..{v1} of {w} x {h}): \
             it may be cut off; frame it whole"
        )));
    }
    let holes_ignored = fill_holes(&mut mask, w, (u0, v0, u1, v1));
    // Positive on the part (holes filled), negative on every other pixel of its box grown
    // by one (the nodes the contour reads; the box's rim is not the part's).
    for v in v0 - 1..=v1 + 1 {
        let row = v * w;
        for k in row + u0 - 1..=row + u1 + 1 {
            let s = &mut field[k];
            *s = if mask[k] {
                s.abs().max(f32::MIN_POSITIVE)
            } else {
                -s.abs()
            };
        }
    }
    let part_pixels = mask[v0 * w..(v1 + 1) * w].iter().filter(|&&m| m).count();
    Ok(Segmented {
        threshold: t,
        part_is,
        field,
        part_pixels,
        mask,
        ignored_components: components - 1,
        holes_ignored,
        bbox: (u0, v0, u1, v1),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark ring (one hole) with a diagonal spur, and a separate dark speck.
    #[test]
    fn components_holes_and_diagonals() {
        let (w, h) = (24, 20);
        let mut data = vec![200.0f32; w * h];
        let mut dark = |u: usize, v: usize| data[v * w + u] = 20.0;
        for v in 3..15 {
            for u in 3..15 {
                if !(5..10).contains(&u) || !(5..10).contains(&v) {
                    dark(u, v);
                }
            }
        }
        dark(15, 15); // touches the ring at a corner only: 8-connected to it
        dark(20, 3); // a component of its own
        let img = Luma::new(w, h, data).unwrap();
        let s = segment(&img, Some(100.0), None).unwrap();
        assert_eq!(s.part_is, Polarity::Dark);
        assert_eq!(s.bbox, (3, 3, 15, 15));
        assert_eq!((s.ignored_components, s.holes_ignored), (1, 1));
        assert_eq!(s.part_pixels, 144 + 1);
        assert!(s.mask[7 * w + 7] && !s.mask[3 * w + 20]);
        assert!(s.field[7 * w + 7] > 0.0 && s.field[15 * w + 14] <= 0.0);
    }
}
