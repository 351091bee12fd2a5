//! Registration of a CAD outline to the traced contour: the pose (origin and angle in the
//! world) of the part's object frame that best lays its outline over the contour. Starts:
//! the centroids matched, the angle from the principal axes of both outlines (both senses)
//! and every 5 degrees (symmetric parts have no principal axis); each is scored, the best
//! few are refined by a pattern search minimising the mean squared distance between the
//! outlines (contour vertices to the outline and outline vertices to the contour). A worst
//! distance over `fit_px` is refused.

use super::frames::Scale;
use super::types::Fit;
use super::Traced;
use crate::error::{Error, Result};
use crate::geometry::seg_dist;
use crate::model::polygon::area_centroid;
use crate::model::Part;

/// The registered pose and its residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Registered {
    /// The part's object frame in the world: (x mm, y mm, angle rad).
    pub pose: [f64; 3],
    pub fit: Fit,
}

fn dist_to_ring(p: [f64; 2], ring: &[[f64; 2]]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|k| seg_dist(p, ring[k], ring[(k + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

fn placed(part: &Part, pose: [f64; 3]) -> Vec<[f64; 2]> {
    let (s, c) = pose[2].sin_cos();
    part.vertices()
        .iter()
        .map(|p| [c * p[0] - s * p[1] + pose[0], s * p[0] + c * p[1] + pose[1]])
        .collect()
}

/// Distances both ways between the outline at `pose` and the contour (mm).
fn residuals(part: &Part, contour: &[[f64; 2]], pose: [f64; 3]) -> Vec<f64> {
    let ring = placed(part, pose);
    contour
        .iter()
        .map(|&p| dist_to_ring(p, &ring))
        .chain(ring.iter().map(|&p| dist_to_ring(p, contour)))
        .collect()
}

fn cost(part: &Part, contour: &[[f64; 2]], pose: [f64; 3]) -> f64 {
    let r = residuals(part, contour, pose);
    r.iter().map(|d| d * d).sum::<f64>() / r.len() as f64
}

/// The angle of the principal (major) axis of a polygon's area, about its centroid.
fn principal_angle(p: &[[f64; 2]]) -> f64 {
    let (_, c) = area_centroid(p);
    let n = p.len();
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (a, b) = (
            [p[k][0] - c[0], p[k][1] - c[1]],
            [p[(k + 1) % n][0] - c[0], p[(k + 1) % n][1] - c[1]],
        );
        let cr = a[0] * b[1] - b[0] * a[1];
        sxx += cr * (a[1] * a[1] + a[1] * b[1] + b[1] * b[1]);
        syy += cr * (a[0] * a[0] + a[0] * b[0] + b[0] * b[0]);
        sxy += cr * (a[0] * b[1] + 2.0 * a[0] * a[1] + 2.0 * b[0] * b[1] + b[0] * a[1]);
    }
    // 12 integral y^2 = sxx, 12 integral x^2 = syy, 24 integral x y = sxy: the major axis
    // of the covariance [[x^2, xy], [xy, y^2]] is at half the angle of (2 xy, x^2 - y^2).
    0.5 * sxy.atan2(syy - sxx)
}

/// Refines `pose` by a pattern search on (x, y, angle) from steps of `step` mm and the
/// matching angle.
fn refine(
    part: &Part,
    contour: &[[f64; 2]],
    mut pose: [f64; 3],
    step: f64,
    rho: f64,
) -> ([f64; 3], f64) {
    let mut best = cost(part, contour, pose);
    let mut h = step;
    while h > step * 1e-5 {
        let mut moved = false;
        for axis in 0..3 {
            for sgn in [1.0, -1.0] {
                let mut q = pose;
                q[axis] += sgn * if axis == 2 { h / rho } else { h };
                let c = cost(part, contour, q);
                if c < best {
                    best = c;
                    pose = q;
                    moved = true;
                }
            }
        }
        if !moved {
            h /= 2.0;
        }
    }
    (pose, best)
}

/// Registers `part` to the traced contour.
pub fn register(part: &Part, traced: &Traced, scale: &Scale, fit_px: f64) -> Result<Registered> {
    let contour = &traced.vertices_mm;
    let (a_contour, c_contour) = area_centroid(contour);
    let (a_part, c_part) = area_centroid(part.vertices());
    let mm_px = scale.mm_per_px(scale.to_px(c_contour));
    let rho = part.radius().max(1e-12);
    let theta_c = principal_angle(contour);
    let theta_p = principal_angle(part.vertices());
    let start = |a: f64| {
        let (s, c) = a.sin_cos();
        [
            c_contour[0] - (c * c_part[0] - s * c_part[1]),
            c_contour[1] - (s * c_part[0] + c * c_part[1]),
            a,
        ]
    };
    let mut starts: Vec<f64> = vec![theta_c - theta_p, theta_c - theta_p + std::f64::consts::PI];
    starts.extend((0..72).map(|k| k as f64 * std::f64::consts::TAU / 72.0));
    let mut scored: Vec<([f64; 3], f64)> = starts
        .into_iter()
        .map(|a| {
            let p = start(a);
            (p, cost(part, contour, p))
        })
        .collect();
    scored.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (pose, _) = scored
        .iter()
        .take(4)
        .map(|&(p, _)| refine(part, contour, p, mm_px, rho))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("at least one start");
    let r = residuals(part, contour, pose);
    let rms = (r.iter().map(|d| d * d).sum::<f64>() / r.len() as f64).sqrt() / mm_px;
    let max = r.iter().copied().fold(0.0, f64::max) / mm_px;
    if !(max <= fit_px) {
        let ratio = a_part.abs() / a_contour.abs().max(1e-300);
        let cause = if !(0.9..=1.1).contains(&ratio) {
            format!(
                "the part's area is {:.2} times the contour's: a wrong scale (--px-mm, \
                 the homography) or another part",
                ratio
            )
        } else {
            "another part in the image, or a part lying on another face".to_string()
        };
        return Err(Error::Invalid(format!(
            "the part does not fit the contour: worst distance {max:.2} px (rms {rms:.2} px) \
             over --fit-px {fit_px}; likely {cause}"
        )));
    }
    Ok(Registered {
        pose: [pose[0], pose[1], pose[2].rem_euclid(std::f64::consts::TAU)],
        fit: Fit {
            rms_px: rms,
            max_px: max,
        },
    })
}
