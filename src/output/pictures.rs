//! Pictures of the analysis: the colour surface with each cage outline in red and each
//! minimum marked (the paper's Figs. 9-15), and the part between the fingers at a basin's
//! minimum and at a cage-boundary pose (Fig. 9(e)). Lines are drawn by hand (Bresenham);
//! saving is left to the caller.

use image::{imageops, Rgba, RgbaImage};

use crate::analysis::Report;
use crate::eval::{reference, Surface};
use crate::model::{GridAxes, Gripper, Part};

const RED: Rgba<u8> = Rgba([230, 20, 20, 255]);
const WHITE: Rgba<u8> = Rgba([255, 255, 255, 255]);
const BLACK: Rgba<u8> = Rgba([0, 0, 0, 255]);
const BLUE: Rgba<u8> = Rgba([30, 80, 200, 255]);
const GREY: Rgba<u8> = Rgba([120, 120, 120, 255]);
/// A finger's shaft (the peg behind its tip, back to the plate).
const SHAFT: Rgba<u8> = Rgba([90, 90, 90, 255]);
/// Where the part leans on a shaft from the side.
const ORANGE: Rgba<u8> = Rgba([245, 140, 0, 255]);
/// The finger tolerance intervals.
const GREEN: Rgba<u8> = Rgba([20, 150, 60, 255]);

fn put(img: &mut RgbaImage, x: i64, y: i64, c: Rgba<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A line from (x0, y0) to (x1, y1) (pixels), Bresenham.
pub fn line(img: &mut RgbaImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: Rgba<u8>) {
    let (mut x, mut y) = (x0.round() as i64, y0.round() as i64);
    let (xe, ye) = (x1.round() as i64, y1.round() as i64);
    let (dx, dy) = ((xe - x).abs(), -(ye - y).abs());
    let (sx, sy) = (if x < xe { 1 } else { -1 }, if y < ye { 1 } else { -1 });
    let mut err = dx + dy;
    let mut guard = 0;
    loop {
        put(img, x, y, c);
        if (x == xe && y == ye) || guard > 1 << 20 {
            break;
        }
        guard += 1;
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

pub fn circle(img: &mut RgbaImage, (cx, cy): (f64, f64), r: f64, c: Rgba<u8>, fill: bool) {
    let r = r.max(1.0);
    let n = (r * 8.0).ceil().max(12.0) as usize;
    for k in 0..n {
        let a0 = std::f64::consts::TAU * k as f64 / n as f64;
        let a1 = std::f64::consts::TAU * (k + 1) as f64 / n as f64;
        line(
            img,
            (cx + r * a0.cos(), cy + r * a0.sin()),
            (cx + r * a1.cos(), cy + r * a1.sin()),
            c,
        );
    }
    if fill {
        let ri = r.ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if ((dx * dx + dy * dy) as f64) <= r * r {
                    put(img, cx.round() as i64 + dx, cy.round() as i64 + dy, c);
                }
            }
        }
    }
}

fn cross_mark(img: &mut RgbaImage, (x, y): (f64, f64), s: f64) {
    for (o, c) in [(1.0, BLACK), (0.0, WHITE)] {
        line(img, (x - s - o, y), (x + s + o, y), c);
        line(img, (x, y - s - o), (x, y + s + o), c);
    }
}

/// Maps a pose (x, theta) to pixel coordinates of `img`, a heightmap of `ax` (row 0 =
/// largest theta) possibly scaled up: cell (i, j) covers pixels [i sx, (i + 1) sx) x
/// [(nt - 1 - j) sy, (nt - j) sy), and a cell's pose lands on its centre.
pub fn pose_to_px(ax: &GridAxes, img: &RgbaImage) -> impl Fn(f64, f64) -> (f64, f64) {
    let ax = *ax;
    let sx = img.width() as f64 / ax.nx() as f64;
    let sy = img.height() as f64 / ax.ntheta() as f64;
    move |x: f64, theta: f64| {
        let fi = (x - ax.x_min()) / ax.dx();
        let fj = (theta - ax.theta_0()) / ax.dtheta();
        ((fi + 0.5) * sx, (ax.ntheta() as f64 - 0.5 - fj) * sy)
    }
}

/// The colour heightmap `base` (width nx, height ntheta, row 0 = largest theta, x right)
/// with every cage outline in red and every refined minimum marked with a cross. Grids
/// under 512 cells a side are scaled up (nearest) so the marks stay readable.
pub fn surface_with_cages(base: &RgbaImage, surface: &Surface, report: &Report) -> RgbaImage {
    let ax = surface.axes;
    let k = (512 / ax.nx().max(ax.ntheta())).max(1) as u32;
    let mut img = imageops::resize(
        base,
        base.width() * k,
        base.height() * k,
        imageops::FilterType::Nearest,
    );
    let to_px = pose_to_px(&ax, &img);
    let mut drawn = std::collections::HashSet::new();
    for b in &report.basins {
        if drawn.insert(b.cage.id) {
            for l in &b.cage.outline {
                for w in l.windows(2) {
                    line(
                        &mut img,
                        to_px(w[0][0], w[0][1]),
                        to_px(w[1][0], w[1][1]),
                        RED,
                    );
                }
            }
        }
    }
    let tau = std::f64::consts::TAU;
    for b in &report.basins {
        let th = ax.theta_0() + (b.min.theta - ax.theta_0()).rem_euclid(tau);
        cross_mark(&mut img, to_px(b.min.x, th), 2.0 + k as f64);
    }
    img
}

/// A finger's tolerance interval: a bar of half-width `half_px` centred on the finger's
/// tip `c`, three pixels thick, just outside the plate (`side` -1 above, +1 below, the
/// plate's far side from the part) with end ticks reaching across the plate line.
fn tolerance_interval(img: &mut RgbaImage, c: (f64, f64), half_px: f64, side: f64) {
    let (x0, x1) = (c.0 - half_px, c.0 + half_px);
    for t in 0..3 {
        let y = c.1 + side * (8.0 + t as f64);
        line(img, (x0, y), (x1, y), GREEN);
    }
    for x in [x0, x1] {
        line(img, (x, c.1 + side * 4.0), (x, c.1 + side * 14.0), GREEN);
    }
}

/// The part and the four fingers at pose `pose_min` and, when given, at `pose_boundary`
/// (side by side): the plates as horizontal lines at their finger-centre heights, the
/// fingers as discs (red where they touch), the part's outline in blue and its origin.
/// With `finger_tolerance` (mm, the basin's certified delta), the first panel marks each
/// finger's tolerance interval `[f - delta, f + delta]` on its plate in green, with end
/// ticks. Each panel is `size` x `size` pixels.
pub fn pose_picture(
    part: &Part,
    gripper: &Gripper,
    pose_min: (f64, f64),
    pose_boundary: Option<(f64, f64)>,
    finger_tolerance: Option<f64>,
    size: u32,
) -> RgbaImage {
    let size = size.max(32);
    let poses: Vec<(f64, f64)> = std::iter::once(pose_min).chain(pose_boundary).collect();
    let mut img = RgbaImage::from_pixel(size * poses.len() as u32, size, WHITE);
    // One scale for every panel: the part's radius and the fingers' spread.
    let rho = part.radius() + gripper.finger_radius();
    let fx = gripper.fingers().iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let half = 1.25 * (rho + fx.max(pose_min.0.abs()));
    let scale = size as f64 / (2.0 * half);
    for (k, &(x, theta)) in poses.iter().enumerate() {
        let ox = k as f64 * size as f64;
        let to_px = |p: [f64; 2]| (ox + (p[0] + half) * scale, (half - p[1]) * scale);
        let poly = reference::place(part, x, theta);
        let h = reference::finger_heights(part, gripper, x, theta);
        let upper = h[0].max(h[1]);
        let lower = h[2].min(h[3]);
        // Panel frame.
        line(&mut img, (ox, 0.0), (ox, size as f64 - 1.0), GREY);
        for (y, fin) in [(upper, [0, 1]), (lower, [2, 3])] {
            if !y.is_finite() {
                continue;
            }
            let py = (half - y) * scale;
            line(&mut img, (ox, py), (ox + size as f64 - 1.0, py), GREY);
            for f in fin {
                let c = to_px([gripper.fingers()[f], y]);
                let touch = (h[f] - y).abs()
                    <= crate::analysis::closure::CONTACT_TOL * rho.max(f64::MIN_POSITIVE);
                let r = (gripper.finger_radius() * scale).max(3.0);
                // The shaft: from the tip back to the panel's edge (the plate's side), a
                // line for a point finger, the strip's two edges for a disc.
                let end = if f < 2 { 0.0 } else { size as f64 - 1.0 };
                let offs: &[f64] = if gripper.finger_radius() > 0.0 {
                    &[-1.0, 1.0]
                } else {
                    &[0.0]
                };
                for &o in offs {
                    let sx = c.0 + o * gripper.finger_radius() * scale;
                    line(&mut img, (sx, c.1), (sx, end), SHAFT);
                }
                circle(&mut img, c, r, if touch { RED } else { BLACK }, touch);
                if let Some(d) = finger_tolerance.filter(|d| k == 0 && *d > 0.0) {
                    tolerance_interval(&mut img, c, d * scale, if f < 2 { -1.0 } else { 1.0 });
                }
            }
        }
        // Shaft contacts: an orange dot where the part leans on a shaft, with a tick in
        // the direction the shaft pushes.
        let tol = crate::analysis::closure::CONTACT_TOL * part.radius().max(f64::MIN_POSITIVE);
        for ct in crate::analysis::closure::contacts(part, gripper, x, theta, tol) {
            if ct.kind != crate::analysis::ContactKind::Shaft {
                continue;
            }
            for (q, n) in ct.points.iter().zip(&ct.normals) {
                let c = to_px(*q);
                circle(&mut img, c, 4.0, ORANGE, true);
                line(&mut img, c, (c.0 - 12.0 * n[0], c.1 + 12.0 * n[1]), ORANGE);
            }
        }
        for e in 0..poly.len() {
            line(
                &mut img,
                to_px(poly[e]),
                to_px(poly[(e + 1) % poly.len()]),
                BLUE,
            );
        }
        let o = to_px([x, 0.0]);
        line(&mut img, (o.0 - 3.0, o.1), (o.0 + 3.0, o.1), BLUE);
        line(&mut img, (o.0, o.1 - 3.0), (o.0, o.1 + 3.0), BLUE);
    }
    img
}
