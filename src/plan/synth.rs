//! Synthetic camera images: a polygon rendered with exact area coverage along u and 16
//! sub-rows per pixel along v (an anti-aliased silhouette, as a focused camera's pixels
//! integrate it). For the tests, the bundled example images and the benchmark.

use super::raster::Luma;

/// Renders the polygon `poly` (pixel coordinates, either orientation, even-odd fill) into
/// a `w` x `h` image: the part `fg`, the background `bg`, each pixel mixing them by the
/// part's share of its area.
pub fn render(poly: &[[f64; 2]], w: usize, h: usize, fg: f32, bg: f32) -> Luma {
    const SUB: usize = 16;
    let mut cover = vec![0.0f64; w * h];
    let n = poly.len();
    let mut xs = Vec::new();
    for v in 0..h {
        for s in 0..SUB {
            let y = v as f64 + (s as f64 + 0.5) / SUB as f64;
            xs.clear();
            for k in 0..n {
                let (a, b) = (poly[k], poly[(k + 1) % n]);
                if (a[1] <= y) != (b[1] <= y) {
                    xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            xs.sort_by(|a, b| a.total_cmp(b));
            for span in xs.chunks_exact(2) {
                let (x0, x1) = (span[0].max(0.0), span[1].min(w as f64));
                let mut u = x0.floor().max(0.0) as usize;
                while (u as f64) < x1 && u < w {
                    let lo = x0.max(u as f64);
                    let hi = x1.min(u as f64 + 1.0);
                    cover[v * w + u] += (hi - lo).max(0.0) / SUB as f64;
                    u += 1;
                }
            }
        }
    }
    let data = cover
        .iter()
        .map(|&c| (bg + (fg - bg) * c as f32).clamp(0.0, 255.0))
        .collect();
    Luma {
        width: w,
        height: h,
        data,
    }
}

/// The vertices of `part` placed at `pose` (x mm, y mm, angle rad) in the world, in the
/// image's pixels.
pub fn part_in_image(part: &crate::Part, pose: [f64; 3], scale: &super::Scale) -> Vec<[f64; 2]> {
    let (s, c) = pose[2].sin_cos();
    part.vertices()
        .iter()
        .map(|p| scale.to_px([c * p[0] - s * p[1] + pose[0], s * p[0] + c * p[1] + pose[1]]))
        .collect()
}
