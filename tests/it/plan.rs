//! `plan` (issue 31): images rendered here from the bundled parts at random poses and
//! scales (anti-aliased, noisy, both polarities, JPEG too) give contours within 0.5 px of
//! the true outline; the plan's gripper placement, applied to the true part, squeezes it
//! into the plan's grasp in the rigid-body engine; registration recovers the pose; a
//! homography gives the rectified image's plan; every error is one line and writes
//! nothing; the committed silhouettes plan or report no V-bottom.

use std::path::Path;

use formcage::geometry::seg_dist;
use formcage::plan::{self, Luma, PlanOptions, Polarity, Scale};
use formcage::verify::{rigid_squeeze, EngineOptions};
use formcage::{pipeline, Evaluator, Origin, Part};

use crate::common::Rng;

/// Renders `poly` (pixels) with uniform noise of +-`noise` from the test's generator.
pub fn render(
    poly: &[[f64; 2]],
    w: usize,
    h: usize,
    fg: f32,
    bg: f32,
    noise: f32,
    rng: &mut Rng,
) -> Luma {
    let mut img = plan::synth::render(poly, w, h, fg, bg);
    for v in &mut img.data {
        *v = (*v + noise * (2.0 * rng.f64() as f32 - 1.0)).clamp(0.0, 255.0);
    }
    img
}

/// The symmetric Hausdorff distance between two rings, vertex to ring both ways.
pub fn hausdorff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let one = |p: &[[f64; 2]], q: &[[f64; 2]]| {
        p.iter()
            .map(|&x| {
                (0..q.len())
                    .map(|k| seg_dist(x, q[k], q[(k + 1) % q.len()]))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    };
    one(a, b).max(one(b, a))
}

/// The contour's error against the true outline `truth` (pixels): the largest distance
/// from a contour vertex to the outline, and from a point of the outline (every 0.1 px) to
/// the contour, leaving out the outline within 2 px of a corner sharper than 120 degrees (of the part, or
/// of the background in a notch): there an area-sampled image has lost the tip (a 48 degree corner's half-coverage line
/// passes about 1.2 px inside it), and no threshold contour can recover it.
pub fn contour_error(contour: &[[f64; 2]], truth: &[[f64; 2]]) -> f64 {
    let to = |x: [f64; 2], q: &[[f64; 2]]| {
        (0..q.len())
            .map(|k| seg_dist(x, q[k], q[(k + 1) % q.len()]))
            .fold(f64::INFINITY, f64::min)
    };
    let n = truth.len();
    let sharp: Vec<[f64; 2]> = (0..n)
        .filter(|&k| {
            let (a, b, c) = (truth[(k + n - 1) % n], truth[k], truth[(k + 1) % n]);
            let (u, v) = ([a[0] - b[0], a[1] - b[1]], [c[0] - b[0], c[1] - b[1]]);
            let ang = (u[0] * v[1] - u[1] * v[0])
                .abs()
                .atan2(u[0] * v[0] + u[1] * v[1]);
            ang.to_degrees() < 120.0
        })
        .map(|k| truth[k])
        .collect();
    let mut worst = contour.iter().map(|&p| to(p, truth)).fold(0.0, f64::max);
    for k in 0..n {
        let (a, b) = (truth[k], truth[(k + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let m = (len / 0.1).ceil() as usize;
        for s in 0..=m {
            let t = s as f64 / m as f64;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            if sharp.iter().any(|c| (c[0] - p[0]).hypot(c[1] - p[1]) < 2.0) {
                continue;
            }
            worst = worst.max(to(p, contour));
        }
    }
    worst
}

/// A bundled part placed in an image: the pixel polygon, the world pose of its object
/// frame (x mm, y mm, angle rad) and the scale.
pub struct Scene {
    pub part: Part,
    pub gripper: formcage::Gripper,
    pub px: Vec<[f64; 2]>,
    pub pose: [f64; 3],
    pub scale: Scale,
    pub w: usize,
    pub h: usize,
}

/// `part` at a random angle, `px_per_mm` pixels per mm, centred near the middle of a
/// `w` x `h` image.
pub fn scene_of(
    part: Part,
    gripper: formcage::Gripper,
    rng: &mut Rng,
    px_per_mm: f64,
    w: usize,
    h: usize,
) -> Scene {
    let scale = Scale::px_mm(1.0 / px_per_mm).unwrap();
    let angle = rng.range(0.0, std::f64::consts::TAU);
    let c = [
        w as f64 / 2.0 + rng.range(-5.0, 5.0),
        h as f64 / 2.0 + rng.range(-5.0, 5.0),
    ];
    let o = scale.to_world(c);
    let pose = [o[0], o[1], angle];
    let (s, co) = angle.sin_cos();
    let px = part
        .vertices()
        .iter()
        .map(|p| scale.to_px([co * p[0] - s * p[1] + o[0], s * p[0] + co * p[1] + o[1]]))
        .collect();
    Scene {
        part,
        gripper,
        px,
        pose,
        scale,
        w,
        h,
    }
}

pub fn bundled_scene(name: &str, rng: &mut Rng) -> Scene {
    let (part, gripper) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
    let ppm = rng.range(2.5, 5.0);
    let side = (part.diameter() * ppm * 1.4).ceil() as usize + 20;
    scene_of(part, gripper, rng, ppm, side, side)
}

fn opts() -> PlanOptions {
    PlanOptions {
        nx: 256,
        ntheta: 360,
        ..Default::default()
    }
}

#[test]
fn contours_are_within_half_a_pixel() {
    let mut rng = Rng(31);
    let mut worst: f64 = 0.0;
    for name in crate::common::BUNDLED_PARTS {
        for (fg, bg) in [(40.0, 215.0), (230.0, 25.0)] {
            let sc = bundled_scene(name, &mut rng);
            let img = render(&sc.px, sc.w, sc.h, fg, bg, 6.0, &mut rng);
            let t = plan::trace(&img, &sc.scale, &opts()).unwrap();
            let want = if fg < bg {
                Polarity::Dark
            } else {
                Polarity::Light
            };
            assert_eq!(t.seg.part_is, want, "{name}");
            let d = contour_error(&t.vertices_px, &sc.px);
            worst = worst.max(d);
            let corners = hausdorff(&t.vertices_px, &sc.px);
            eprintln!("{name} fg {fg}: contour error {d:.3} px, at sharp corners {corners:.3} px");
            assert!(d < 0.5, "{name} fg {fg}: contour error {d:.3} px");
        }
    }
    eprintln!("worst contour error {worst:.3} px");
}

#[test]
fn jpeg_contours_are_within_half_a_pixel() {
    let mut rng = Rng(7);
    for name in ["convex39", "concave", "five_edge"] {
        let sc = bundled_scene(name, &mut rng);
        let img = render(&sc.px, sc.w, sc.h, 30.0, 220.0, 3.0, &mut rng);
        let grey = image::GrayImage::from_fn(sc.w as u32, sc.h as u32, |u, v| {
            image::Luma([img.at(u as usize, v as usize).round() as u8])
        });
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90)
            .encode_image(&grey)
            .unwrap();
        let back = plan::raster::decode(&bytes, Path::new("x.jpg")).unwrap();
        let t = plan::trace(&back, &sc.scale, &opts()).unwrap();
        let d = contour_error(&t.vertices_px, &sc.px);
        eprintln!("{name} JPEG: contour error {d:.3} px");
        assert!(d < 0.5, "{name} JPEG: contour error {d:.3} px");
    }
}

/// The true part's pose in the gripper frame of a placement (x, theta), and the end of
/// its squeeze as the pose of the planned part's frame (x, theta).
fn squeeze_truth(sc: &Scene, planned: &plan::Planned) -> ([f64; 2], [f64; 2]) {
    let gp = planned.plan.gripper.unwrap();
    let phi = gp.angle_deg.to_radians();
    let (s, c) = phi.sin_cos();
    let d = [sc.pose[0] - gp.x_mm, sc.pose[1] - gp.y_mm];
    let x_true = d[0] * c + d[1] * s;
    let th_true = sc.pose[2] - phi;
    let end = rigid_squeeze::squeeze(
        &sc.part,
        &sc.gripper,
        x_true,
        th_true,
        &EngineOptions::default(),
        0,
    );
    assert!(
        end.at_rest && !end.escaped,
        "the squeeze did not come to rest: {end:?}"
    );
    // The planned frame relative to the true one, then at the end pose.
    let pp = &planned.plan.part.pose;
    let a = sc.pose[2];
    let rel = [pp.x_mm - sc.pose[0], pp.y_mm - sc.pose[1]];
    let rel = [
        rel[0] * a.cos() + rel[1] * a.sin(),
        -rel[0] * a.sin() + rel[1] * a.cos(),
    ];
    let (se, ce) = end.theta.sin_cos();
    let x_end = end.x + ce * rel[0] - se * rel[1];
    let th_end = end.theta + pp.angle_deg.to_radians() - a;
    ([x_true, th_true], [x_end, th_end])
}

#[test]
fn the_plan_squeezes_the_true_part_into_its_grasp() {
    let mut rng = Rng(5);
    let ev = Evaluator::cpu();
    for name in ["triangle", "five_edge", "convex39", "concave"] {
        let sc = bundled_scene(name, &mut rng);
        let img = render(&sc.px, sc.w, sc.h, 40.0, 210.0, 4.0, &mut rng);
        let planned = plan::plan(&img, name, &sc.scale, &sc.gripper, None, &opts(), &ev).unwrap();
        let g = planned
            .plan
            .grasp
            .unwrap_or_else(|| panic!("{name}: no grasp"));
        assert!(g.form_closure);
        let (_, end) = squeeze_truth(&sc, &planned);
        let dx = (end[0] - g.x).abs();
        let dt = formcage::verify::check::dtheta(end[1], g.theta)
            .abs()
            .to_degrees();
        let dmax = 0.02 * sc.part.diameter();
        assert!(
            dx < dmax && dt < 2.0,
            "{name}: squeeze ended {dx:.3} mm, {dt:.2} deg from the grasp"
        );
    }
}

#[test]
fn registration_recovers_the_pose() {
    let mut rng = Rng(11);
    let ev = Evaluator::cpu();
    for name in ["triangle", "concave", "convex39"] {
        let sc = bundled_scene(name, &mut rng);
        let img = render(&sc.px, sc.w, sc.h, 40.0, 210.0, 4.0, &mut rng);
        let planned = plan::plan(
            &img,
            name,
            &sc.scale,
            &sc.gripper,
            Some((&sc.part, name)),
            &opts(),
            &ev,
        )
        .unwrap();
        let p = planned.plan.part.pose;
        let fit = planned.plan.part.fit.unwrap();
        let a = p.angle_deg.to_radians();
        let worst = sc
            .part
            .vertices()
            .iter()
            .zip(&sc.px)
            .map(|(v, truth)| {
                let w = [
                    a.cos() * v[0] - a.sin() * v[1] + p.x_mm,
                    a.sin() * v[0] + a.cos() * v[1] + p.y_mm,
                ];
                let q = sc.scale.to_px(w);
                (q[0] - truth[0]).hypot(q[1] - truth[1])
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 0.3,
            "{name}: registered vertex {worst:.3} px off (fit {fit:?})"
        );
        assert!(planned.plan.grasp.is_some(), "{name}: no grasp");
    }
}

#[test]
fn a_homography_gives_the_rectified_plan() {
    let mut rng = Rng(3);
    let ev = Evaluator::cpu();
    let sc = bundled_scene("triangle", &mut rng);
    let rect = render(&sc.px, sc.w, sc.h, 40.0, 210.0, 0.0, &mut rng);
    let a = plan::plan(&rect, "rect", &sc.scale, &sc.gripper, None, &opts(), &ev).unwrap();
    // A camera tilt: pixel (u, v) -> table through H; the part drawn where H sends it.
    let s = match sc.scale {
        Scale::PxMm(s) => s,
        _ => unreachable!(),
    };
    let h = [
        [s * 1.05, 0.02 * s, -3.0],
        [0.03 * s, -s * 0.97, 2.0],
        [2e-4, 1e-4, 1.0],
    ];
    let hs = Scale::homography(h).unwrap();
    let world: Vec<[f64; 2]> = sc.px.iter().map(|&p| sc.scale.to_world(p)).collect();
    let warped: Vec<[f64; 2]> = world.iter().map(|&p| hs.to_px(p)).collect();
    let img = render(&warped, sc.w + 60, sc.h + 60, 40.0, 210.0, 0.0, &mut rng);
    let b = plan::plan(&img, "tilt", &hs, &sc.gripper, None, &opts(), &ev).unwrap();
    let (ga, gb) = (a.plan.gripper.unwrap(), b.plan.gripper.unwrap());
    let d = (ga.x_mm - gb.x_mm).hypot(ga.y_mm - gb.y_mm);
    // The bundled grippers are symmetric: a half turn is the same gripper.
    let dphi = plan::wrap_deg(ga.angle_deg - gb.angle_deg).abs();
    let dphi = dphi.min(180.0 - dphi);
    assert!(
        d < 0.05 * sc.part.diameter() && dphi < 3.0,
        "rectified {ga:?} vs homography {gb:?}"
    );
    assert_eq!(
        a.plan.grasp.map(|g| g.bottom),
        b.plan.grasp.map(|g| g.bottom)
    );
}

/// A PNG whose header claims `w` x `h` (the chunk's CRC recomputed).
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    let img = image::GrayImage::new(8, 8);
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(img.as_raw(), 8, 8, image::ExtendedColorType::L8)
        .unwrap();
    bytes[16..20].copy_from_slice(&w.to_be_bytes());
    bytes[20..24].copy_from_slice(&h.to_be_bytes());
    let mut crc = 0xffff_ffffu32;
    for &b in &bytes[12..29] {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    bytes[29..33].copy_from_slice(&(!crc).to_be_bytes());
    bytes
}

use image::ImageEncoder;

#[test]
fn every_error_is_one_line_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let mut rng = Rng(2);
    let (part, gripper) = pipeline::bundled_part("triangle", Origin::Centroid).unwrap();
    let save = |name: &str, img: &Luma| {
        let g = image::GrayImage::from_fn(img.width as u32, img.height as u32, |u, v| {
            image::Luma([img.at(u as usize, v as usize) as u8])
        });
        let p = d.path().join(name);
        g.save(&p).unwrap();
        p
    };
    // The part cut by the border, no part, a tiny part, a bomb, not an image.
    let sc = scene_of(part.clone(), gripper.clone(), &mut rng, 3.0, 120, 120);
    let border = save(
        "border.png",
        &render(&sc.px, 120, 120, 30.0, 220.0, 0.0, &mut rng),
    );
    let empty = save(
        "empty.png",
        &Luma::new(64, 64, vec![200.0; 64 * 64]).unwrap(),
    );
    let tiny_poly = [[30.0, 30.0], [36.0, 30.0], [33.0, 36.0]];
    let tiny = save(
        "tiny.png",
        &render(&tiny_poly, 64, 64, 30.0, 220.0, 0.0, &mut rng),
    );
    let bomb = d.path().join("bomb.png");
    std::fs::write(&bomb, png_claiming(30_000, 30_000)).unwrap();
    let text = d.path().join("text.png");
    std::fs::write(&text, "not an image").unwrap();
    let ev = Evaluator::cpu();
    let cases = [
        (border, "border"),
        (empty, "no part"),
        (tiny, "too small"),
        (bomb, "megapixels"),
        (text, "not an image"),
        (d.path().join("missing.png"), "missing"),
    ];
    for (k, (img, want)) in cases.iter().enumerate() {
        let out = d.path().join(format!("out{k}"));
        let req = plan::PlanRequest {
            image: img.clone(),
            px_mm: Some(0.3),
            homography: None,
            gripper: gripper.clone(),
            part: None,
            drawing: Default::default(),
            options: opts(),
        };
        let e = plan::run(&req, &ev, &out).unwrap_err().to_string();
        assert!(!e.contains('\n'), "{want}: {e}");
        let _ = want;
        let written: Vec<_> = std::fs::read_dir(&out)
            .map(|r| {
                r.flatten()
                    .filter(|f| !f.file_name().to_string_lossy().starts_with('.'))
                    .collect()
            })
            .unwrap_or_default();
        assert!(written.is_empty(), "{want}: {e}: wrote {written:?}");
        eprintln!("{want}: {e}");
    }
}

/// The committed silhouette images (tests/fixtures/images/manifest.tsv): each run ends
/// with a plan or with no V-bottom, never an error, and the contour lies within a pixel
/// of the silhouette (away from its sharp corners, as above).
#[test]
fn silhouette_images_plan_or_report_no_v_bottom() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let manifest = std::fs::read_to_string(dir.join("images/manifest.tsv")).unwrap();
    let ev = Evaluator::cpu();
    let mut planned_count = 0;
    for line in manifest.lines().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        let part = Part::load(&dir.join("corpus").join(f[1]), Origin::Centroid).unwrap();
        let ppm: f64 = f[2].parse().unwrap();
        let angle = f[3].parse::<f64>().unwrap().to_radians();
        let (w, h): (f64, f64) = (f[4].parse().unwrap(), f[5].parse().unwrap());
        let scale = Scale::px_mm(1.0 / ppm).unwrap();
        let o = scale.to_world([w / 2.0, h / 2.0]);
        let truth = plan::synth::part_in_image(&part, [o[0], o[1], angle], &scale);
        let img = plan::raster::load(&dir.join("images").join(f[0])).unwrap();
        let t = plan::trace(&img, &scale, &opts()).unwrap();
        assert_eq!(
            format!("{:?}", t.seg.part_is).to_lowercase(),
            f[6],
            "{}",
            f[0]
        );
        let d = contour_error(&t.vertices_px, &truth);
        assert!(d < 1.0, "{}: contour error {d:.3} px", f[0]);
        // Fingers at -/+ a quarter of the contour's x extent about its centroid.
        let xs = t.vertices_mm.iter().map(|p| p[0]);
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let q = (hi - lo) / 4.0;
        let gripper = formcage::Gripper::new([-q, q, -q, q], 0.0, Default::default()).unwrap();
        let p = plan::plan(&img, f[0], &scale, &gripper, None, &opts(), &ev)
            .unwrap_or_else(|e| panic!("{}: {e}", f[0]));
        planned_count += usize::from(p.plan.grasp.is_some());
        eprintln!(
            "{}: contour error {d:.3} px, grasp {:?}",
            f[0],
            p.plan.grasp.map(|g| (g.basin, g.bottom))
        );
    }
    assert!(planned_count > 0, "no silhouette planned");
}

/// The largest 8-connected component of the pixels on the part's side of `threshold`,
/// its holes (4-connected, not reaching the border) filled: the silhouette as its own
/// pixels say, computed here apart from `plan::segment`.
fn silhouette_mask(img: &Luma, threshold: f64, part_is: Polarity) -> Vec<bool> {
    let (w, h) = (img.width, img.height);
    let on: Vec<bool> = img
        .data
        .iter()
        .map(|&v| match part_is {
            Polarity::Dark => (v as f64) < threshold,
            Polarity::Light => (v as f64) > threshold,
        })
        .collect();
    // Flood fill from `seed` over `ok` with 8 (diag) or 4 neighbours; returns the region.
    let flood = |seed: usize, ok: &dyn Fn(usize) -> bool, diag: bool, seen: &mut [bool]| {
        let mut region = vec![seed];
        seen[seed] = true;
        let mut k = 0;
        while k < region.len() {
            let (u, v) = ((region[k] % w) as i64, (region[k] / w) as i64);
            k += 1;
            for (du, dv) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                if !diag && du != 0 && dv != 0 {
                    continue;
                }
                let (uu, vv) = (u + du, v + dv);
                if uu < 0 || vv < 0 || uu >= w as i64 || vv >= h as i64 {
                    continue;
                }
                let n = vv as usize * w + uu as usize;
                if !seen[n] && ok(n) {
                    seen[n] = true;
                    region.push(n);
                }
            }
        }
        region
    };
    let mut seen = vec![false; w * h];
    let mut best: Vec<usize> = Vec::new();
    for s in 0..w * h {
        if on[s] && !seen[s] {
            let r = flood(s, &|n| on[n], true, &mut seen);
            if r.len() > best.len() {
                best = r;
            }
        }
    }
    let mut mask = vec![false; w * h];
    for &k in &best {
        mask[k] = true;
    }
    // Outside: the rest reached from the border; everything else is the part.
    let mut outside = vec![false; w * h];
    for s in 0..w * h {
        let (u, v) = (s % w, s / w);
        let border = u == 0 || v == 0 || u + 1 == w || v + 1 == h;
        if border && !mask[s] && !outside[s] {
            flood(s, &|n| !mask[n], false, &mut outside);
        }
    }
    outside.iter().map(|&o| !o).collect()
}

/// The unit pixel edges between `mask` and the rest (pixel (u, v) spans [u, u+1] x [v, v+1]).
fn mask_boundary(mask: &[bool], w: usize, h: usize) -> Vec<([f64; 2], [f64; 2])> {
    let at = |u: i64, v: i64| {
        u >= 0
            && v >= 0
            && (u as usize) < w
            && (v as usize) < h
            && mask[v as usize * w + u as usize]
    };
    let mut edges = Vec::new();
    for v in 0..h as i64 {
        for u in 0..w as i64 {
            if !at(u, v) {
                continue;
            }
            let (x, y) = (u as f64, v as f64);
            if !at(u - 1, v) {
                edges.push(([x, y], [x, y + 1.0]));
            }
            if !at(u + 1, v) {
                edges.push(([x + 1.0, y], [x + 1.0, y + 1.0]));
            }
            if !at(u, v - 1) {
                edges.push(([x, y], [x + 1.0, y]));
            }
            if !at(u, v + 1) {
                edges.push(([x, y + 1.0], [x + 1.0, y + 1.0]));
            }
        }
    }
    edges
}

/// How far the contour strays from the silhouette's pixel boundary (px): the larger of
/// the farthest contour vertex from the boundary's edges and the farthest boundary edge
/// midpoint from the contour.
pub fn pixel_boundary_error(contour: &[[f64; 2]], mask: &[bool], w: usize, h: usize) -> f64 {
    let edges = mask_boundary(mask, w, h);
    let n = contour.len();
    let to_contour = |p: [f64; 2]| {
        (0..n)
            .map(|k| seg_dist(p, contour[k], contour[(k + 1) % n]))
            .fold(f64::INFINITY, f64::min)
    };
    let to_edges = |p: [f64; 2]| {
        edges
            .iter()
            .map(|&(a, b)| seg_dist(p, a, b))
            .fold(f64::INFINITY, f64::min)
    };
    let a = contour.iter().map(|&p| to_edges(p)).fold(0.0, f64::max);
    let b = edges
        .iter()
        .map(|&(p, q)| to_contour([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0]))
        .fold(0.0, f64::max);
    a.max(b)
}

/// One row of tests/fixtures/images/real.tsv: an image nobody on the project drew.
pub struct RealImage {
    pub file: String,
    pub mm_per_px: f64,
    pub fingers: [f64; 4],
    pub polarity: String,
}

pub fn real_images() -> Vec<RealImage> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/images");
    let text = std::fs::read_to_string(dir.join("real.tsv")).unwrap();
    text.lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split('\t').collect();
            let fingers: Vec<f64> = f[2].split(',').map(|x| x.parse().unwrap()).collect();
            RealImage {
                file: f[0].to_string(),
                mm_per_px: f[1].parse().unwrap(),
                fingers: [fingers[0], fingers[1], fingers[2], fingers[3]],
                polarity: f[3].to_string(),
            }
        })
        .collect()
}

/// The real images (tests/fixtures/images/real.tsv: scikit-image's CC0 horse silhouette
/// and crops of its photograph of Greek coins): `plan::run` on the file ends with a plan
/// or with no V-bottom (exit 2), plan.json written either way, and the contour lies within
/// a pixel of the silhouette's own pixel boundary, both ways.
#[test]
fn real_images_plan_and_match_their_pixels() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/images");
    let tmp = tempfile::tempdir().unwrap();
    let ev = Evaluator::cpu();
    let rows = real_images();
    assert!(rows.len() >= 3);
    for r in &rows {
        let path = dir.join(&r.file);
        let req = plan::PlanRequest {
            image: path.clone(),
            px_mm: Some(r.mm_per_px),
            homography: None,
            gripper: formcage::Gripper::new(r.fingers, 0.0, Default::default()).unwrap(),
            part: None,
            drawing: Default::default(),
            options: opts(),
        };
        let out = tmp.path().join(&r.file);
        let o = plan::run(&req, &ev, &out).unwrap_or_else(|e| panic!("{}: {e}", r.file));
        assert!(out.join(plan::PLAN_JSON).is_file(), "{}", r.file);
        let info = &o.plan.image;
        assert_eq!(format!("{:?}", info.part_is).to_lowercase(), r.polarity);
        let img = plan::raster::load(&path).unwrap();
        let mask = silhouette_mask(&img, info.threshold, info.part_is);
        assert_eq!(
            mask.iter().filter(|&&m| m).count(),
            info.part_pixels,
            "{}: part pixels",
            r.file
        );
        let d = pixel_boundary_error(&o.plan.contour.vertices_px, &mask, img.width, img.height);
        eprintln!(
            "{}: {} x {}, threshold {:.1}, {} px, contour within {d:.3} px of the pixel \
             boundary, grasp {:?}",
            r.file,
            img.width,
            img.height,
            info.threshold,
            info.part_pixels,
            o.plan.grasp.map(|g| (g.basin, g.bottom))
        );
        assert!(
            d <= 1.0,
            "{}: contour {d:.3} px from the silhouette",
            r.file
        );
    }
}
