//! plan.png: the image, with the traced contour (green), the gripper at the start with its
//! plates opened to the planned opening (blue), the part and the plates at the final
//! grasp (red), and the margin (orange: the stretch of x along the plates and the arc of
//! angles about the part's origin within which the part still ends in this grasp).

use image::{Rgba, RgbaImage};

use super::frames::Scale;
use super::raster::Luma;
use super::types::Plan;
use crate::eval::reference;
use crate::model::{Gripper, Part};
use crate::output::pictures::{circle, line};

const GREEN: Rgba<u8> = Rgba([20, 190, 60, 255]);
const BLUE: Rgba<u8> = Rgba([30, 90, 230, 255]);
const RED: Rgba<u8> = Rgba([230, 20, 20, 255]);
const ORANGE: Rgba<u8> = Rgba([245, 140, 0, 255]);

/// A polyline, closed or not, in image pixels.
fn poly(img: &mut RgbaImage, pts: &[[f64; 2]], closed: bool, c: Rgba<u8>) {
    let n = pts.len();
    let m = if closed { n } else { n.saturating_sub(1) };
    for k in 0..m {
        let (a, b) = (pts[k], pts[(k + 1) % n]);
        line(img, (a[0], a[1]), (b[0], b[1]), c);
    }
}

/// The plates and fingers of `gripper` at plate distance `d`, in the gripper frame.
fn gripper_lines(gripper: &Gripper, d: f64, shaft: f64) -> Vec<([f64; 2], [f64; 2])> {
    let f = gripper.fingers();
    let r = gripper.finger_radius();
    let (lo, hi) = (
        f.iter().copied().fold(f64::INFINITY, f64::min) - shaft,
        f.iter().copied().fold(f64::NEG_INFINITY, f64::max) + shaft,
    );
    let (up, down) = (d / 2.0 + r + shaft, -d / 2.0 - r - shaft);
    let mut out = vec![([lo, up], [hi, up]), ([lo, down], [hi, down])];
    for (k, &x) in f.iter().enumerate() {
        let (tip, plate) = if k < 2 {
            (d / 2.0, up)
        } else {
            (-d / 2.0, down)
        };
        out.push(([x, tip], [x, plate]));
    }
    out
}

/// Draws plan.png: the image in grey with the plan over it.
pub fn plan_png(
    img: &Luma,
    scale: &Scale,
    part: &Part,
    gripper: &Gripper,
    plan: &Plan,
) -> RgbaImage {
    let mut out = RgbaImage::from_fn(img.width as u32, img.height as u32, |u, v| {
        let g = img.at(u as usize, v as usize).clamp(0.0, 255.0) as u8;
        Rgba([g, g, g, 255])
    });
    poly(&mut out, &plan.contour.vertices_px, true, GREEN);
    let (Some(gp), Some(start), Some(grasp), Some(margin)) =
        (plan.gripper, plan.start, plan.grasp, plan.margin)
    else {
        return out;
    };
    let phi = gp.angle_deg.to_radians();
    let (s, c) = phi.sin_cos();
    let centre = [gp.x_mm, gp.y_mm];
    // Gripper frame -> image pixels.
    let to_px = |q: [f64; 2]| {
        scale.to_px([
            centre[0] + q[0] * c - q[1] * s,
            centre[1] + q[0] * s + q[1] * c,
        ])
    };
    let shaft = 0.15 * part.diameter();
    let r_px = |r: f64| r / scale.mm_per_px(to_px([0.0, 0.0]));
    let draw_gripper = |out: &mut RgbaImage, d: f64, col: Rgba<u8>| {
        for (a, b) in gripper_lines(gripper, d, shaft) {
            let (a, b) = (to_px(a), to_px(b));
            line(out, (a[0], a[1]), (b[0], b[1]), col);
        }
        for (k, &x) in gripper.fingers().iter().enumerate() {
            let y = if k < 2 { d / 2.0 } else { -d / 2.0 };
            let p = to_px([x, y]);
            circle(
                out,
                (p[0], p[1]),
                r_px(gripper.finger_radius()).max(2.0),
                col,
                true,
            );
        }
    };
    draw_gripper(&mut out, gp.opening_mm, BLUE);
    // The part at the final grasp, centred between the plates as there.
    let h = reference::finger_heights(part, gripper, grasp.x, grasp.theta);
    let ystar = -(h[0].max(h[1]) + h[2].min(h[3])) / 2.0;
    let placed: Vec<[f64; 2]> = reference::place(part, grasp.x, grasp.theta)
        .into_iter()
        .map(|p| to_px([p[0], p[1] + ystar]))
        .collect();
    poly(&mut out, &placed, true, RED);
    draw_gripper(&mut out, grasp.g, RED);
    // The margin about the part's origin at the start.
    let h0 = reference::finger_heights(part, gripper, start.x, start.theta);
    let y0 = -(h0[0].max(h0[1]) + h0[2].min(h0[3])) / 2.0;
    let (a, b) = (
        to_px([start.x - margin.x_mm, y0]),
        to_px([start.x + margin.x_mm, y0]),
    );
    line(&mut out, (a[0], a[1]), (b[0], b[1]), ORANGE);
    let o = to_px([start.x, y0]);
    circle(&mut out, (o[0], o[1]), 3.0, ORANGE, true);
    let rho = part.radius();
    let t = margin.theta_deg.to_radians();
    let n = 48;
    let arc: Vec<[f64; 2]> = (0..=n)
        .map(|k| {
            let a = -t + 2.0 * t * k as f64 / n as f64;
            to_px([start.x + rho * a.cos(), y0 + rho * a.sin()])
        })
        .collect();
    poly(&mut out, &arc, false, ORANGE);
    out
}
