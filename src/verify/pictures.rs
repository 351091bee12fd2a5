//! The pictures of `verify`: verify.png, the surface (with its cages and minima) with each
//! start joined to where the engine left the part, coloured by the basin reached (misses
//! in red); and an animated PNG of one squeeze per basin side by side, the plates closing
//! and the part turning into its grasp.

use std::io::Write;

use image::{Rgba, RgbaImage};

use super::check::dtheta;
use super::engine::{EngineOptions, Frame};
use super::VerifyRun;
use crate::analysis::Report;
use crate::eval::{reference, Surface};
use crate::model::{Gripper, Part};
use crate::output::pictures::{circle, line, pose_to_px, surface_with_cages};
use crate::output::png::colour_image;

const RED: Rgba<u8> = Rgba([230, 20, 20, 255]);
const WHITE: Rgba<u8> = Rgba([255, 255, 255, 255]);
const BLACK: Rgba<u8> = Rgba([0, 0, 0, 255]);
const BLUE: Rgba<u8> = Rgba([30, 80, 200, 255]);
const GREY: Rgba<u8> = Rgba([120, 120, 120, 255]);

/// Distinct colours for the basins reached (cycled), none of them red.
const PALETTE: [[u8; 3]; 8] = [
    [255, 255, 255],
    [0, 220, 255],
    [255, 170, 0],
    [120, 255, 120],
    [255, 0, 255],
    [255, 255, 0],
    [150, 150, 255],
    [0, 255, 180],
];

/// verify.png: the cages picture with a line from each start (a dot) to its end (a ring),
/// in the colour of the basin reached, red for a miss.
pub fn verify_png(surface: &Surface, report: &Report, run: &VerifyRun) -> RgbaImage {
    let ax = surface.axes;
    let mut img = surface_with_cages(&colour_image(surface), surface, report);
    let to_px = pose_to_px(&ax, &img);
    let tau = std::f64::consts::TAU;
    for s in &run.report.squeezes {
        let colour = if s.ok {
            let k = report
                .basins
                .iter()
                .position(|b| b.min.x == s.predicted.x && b.min.theta == s.predicted.theta)
                .unwrap_or(s.basin);
            let [r, g, b] = PALETTE[k % PALETTE.len()];
            Rgba([r, g, b, 255])
        } else {
            RED
        };
        let t0 = ax.theta_0() + (s.start.theta - ax.theta_0()).rem_euclid(tau);
        // The end the short way round from the start (a line may leave the picture across
        // the theta seam; it is clipped there).
        let t1 = t0 + dtheta(s.end.theta, t0);
        let (a, b) = (to_px(s.start.x, t0), to_px(s.end.x, t1));
        line(&mut img, a, b, colour);
        circle(&mut img, a, 1.5, colour, true);
        circle(&mut img, b, 3.0, colour, false);
    }
    img
}

/// One panel of the animation: the plates as lines, the pegs (shaft and tip), the part.
fn draw_panel(
    img: &mut RgbaImage,
    ox: f64,
    size: f64,
    part: &Part,
    gripper: &Gripper,
    frame: &Frame,
    half: f64,
) {
    let scale = size / (2.0 * half);
    let to_px = |p: [f64; 2]| (ox + (p[0] + half) * scale, (half - p[1]) * scale);
    line(img, (ox, 0.0), (ox, size - 1.0), GREY);
    let [x, y, theta] = frame.part;
    let f = gripper.fingers();
    let r = (gripper.finger_radius() * scale).max(2.5);
    for (h, fin, end) in [
        (frame.upper, [0, 1], 0.0),
        (frame.lower, [2, 3], size - 1.0),
    ] {
        for k in fin {
            let c = to_px([f[k], h]);
            line(img, (c.0, c.1), (c.0, end), GREY);
            circle(img, c, r, BLACK, true);
        }
    }
    let poly: Vec<[f64; 2]> = reference::place(part, x, theta)
        .into_iter()
        .map(|p| [p[0], p[1] + y])
        .collect();
    for e in 0..poly.len() {
        line(img, to_px(poly[e]), to_px(poly[(e + 1) % poly.len()]), BLUE);
    }
    let o = to_px([x, y]);
    line(img, (o.0 - 3.0, o.1), (o.0 + 3.0, o.1), BLUE);
    line(img, (o.0, o.1 - 3.0), (o.0, o.1 + 3.0), BLUE);
}

/// The animation's frames per squeeze.
pub const FRAMES: usize = 40;

/// Re-runs one squeeze per basin (the first start drawn for it, at most `panels` basins)
/// recording its motion, and writes them side by side as an animated PNG to `w`.
pub fn squeeze_animation(
    report: &Report,
    run: &VerifyRun,
    opts: &EngineOptions,
    panels: usize,
    panel_px: u32,
    w: &mut dyn Write,
) -> std::io::Result<()> {
    let mut chosen: Vec<(f64, f64, usize)> = vec![];
    let mut seen = std::collections::HashSet::new();
    for (s, e) in run.starts.iter().zip(&run.ends) {
        if chosen.len() < panels && seen.insert(s.basin) {
            chosen.push((s.x, s.theta, e.steps));
        }
    }
    // Each squeeze's motion resampled to FRAMES frames (the last held): the steps of each
    // are known from the run, so every squeeze runs once more, recorded.
    let (part, gripper) = (&report.part, &report.gripper);
    let rigid = super::RigidSqueezer::new(part, gripper, report.persistence_tolerance, opts);
    let movies: Vec<Vec<Frame>> = chosen
        .iter()
        .map(|&(x, theta, steps)| {
            let every = (steps / FRAMES).max(1);
            rigid.squeeze(x, theta, every).frames
        })
        .collect();
    let n = movies.len().max(1) as u32;
    let size = panel_px.max(64);
    let (wpx, hpx) = (size * n, size);
    let fx = gripper.fingers().iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let half = 1.3 * (part.radius() + gripper.finger_radius() + fx);
    let nframes = movies.iter().map(Vec::len).max().unwrap_or(1).max(1);
    let mut enc = png::Encoder::new(w, wpx, hpx);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_animated(nframes as u32, 0)
        .map_err(std::io::Error::other)?;
    enc.set_frame_delay(1, 12).map_err(std::io::Error::other)?;
    let mut writer = enc.write_header().map_err(std::io::Error::other)?;
    for t in 0..nframes {
        let mut img = RgbaImage::from_pixel(wpx, hpx, WHITE);
        for (k, m) in movies.iter().enumerate() {
            if let Some(fr) = m.get(t.min(m.len().saturating_sub(1))) {
                draw_panel(
                    &mut img,
                    (k as u32 * size) as f64,
                    size as f64,
                    part,
                    gripper,
                    fr,
                    half,
                );
            }
        }
        writer
            .write_image_data(img.as_raw())
            .map_err(std::io::Error::other)?;
    }
    writer.finish().map_err(std::io::Error::other)
}
