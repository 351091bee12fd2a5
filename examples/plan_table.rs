//! The closing table of issue 31 (BENCHMARKS.md, "formcage plan on the test images"): per
//! test image, the contour error (px), the registration error with `--part`, whether
//! the rigid-body squeeze from the planned start ends at the plan's grasp, and the time
//! of `plan::run` (the command's work: decode, plan at the default grid, write).
//!
//! cargo run --release --example plan_table
//!
//! Contour error: against the true outline for the renders (away from corners sharper
//! than 120 degrees, as tests/it/plan.rs measures it), against the silhouette's own pixel
//! boundary for the real images. Registration error: the registered CAD outline's worst
//! vertex from the true one (px). Squeeze: the part analysed (the contour; with --part the
//! CAD outline), squeezed in the rigid-body engine from the plan's start in the gripper
//! frame, ends within 2 % of its diameter and 2 degrees of the grasp.

use std::path::{Path, PathBuf};
use std::time::Instant;

use formcage::geometry::seg_dist;
use formcage::plan::{self, PlanOptions, PlanRequest, Scale};
use formcage::verify::{check::dtheta, rigid_squeeze, EngineOptions};
use formcage::{Evaluator, Gripper, Origin, Part};

/// One image: its file, scale (mm per px), gripper, and for a render the true part and
/// its pose (angle, centroid at the image centre).
struct Row {
    group: &'static str,
    file: PathBuf,
    mm_per_px: f64,
    gripper: Option<Gripper>,
    truth: Option<(Part, PathBuf, f64)>,
}

fn to_ring(x: [f64; 2], q: &[[f64; 2]]) -> f64 {
    (0..q.len())
        .map(|k| seg_dist(x, q[k], q[(k + 1) % q.len()]))
        .fold(f64::INFINITY, f64::min)
}

/// The contour's error against `truth`, both ways, the true outline sampled every 0.1 px
/// and left out within 2 px of its corners sharper than 120 degrees.
fn contour_error(contour: &[[f64; 2]], truth: &[[f64; 2]]) -> f64 {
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
    let mut worst = contour
        .iter()
        .map(|&p| to_ring(p, truth))
        .fold(0.0, f64::max);
    for k in 0..n {
        let (a, b) = (truth[k], truth[(k + 1) % n]);
        let m = ((b[0] - a[0]).hypot(b[1] - a[1]) / 0.1).ceil() as usize;
        for s in 0..=m {
            let t = s as f64 / m as f64;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            if !sharp.iter().any(|c| (c[0] - p[0]).hypot(c[1] - p[1]) < 2.0) {
                worst = worst.max(to_ring(p, contour));
            }
        }
    }
    worst
}

/// The contour's distance from the mask's pixel boundary, both ways (px).
fn pixel_boundary_error(contour: &[[f64; 2]], mask: &[bool], w: usize, h: usize) -> f64 {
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
            if at(u, v) {
                let (x, y) = (u as f64, v as f64);
                for (du, dv, a, b) in [
                    (-1, 0, [x, y], [x, y + 1.0]),
                    (1, 0, [x + 1.0, y], [x + 1.0, y + 1.0]),
                    (0, -1, [x, y], [x + 1.0, y]),
                    (0, 1, [x, y + 1.0], [x + 1.0, y + 1.0]),
                ] {
                    if !at(u + du, v + dv) {
                        edges.push((a, b));
                    }
                }
            }
        }
    }
    let to_edges = |p: [f64; 2]| {
        edges
            .iter()
            .map(|&(a, b)| seg_dist(p, a, b))
            .fold(f64::INFINITY, f64::min)
    };
    let a = contour.iter().map(|&p| to_edges(p)).fold(0.0, f64::max);
    let b = edges
        .iter()
        .map(|&(p, q)| to_ring([(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0], contour))
        .fold(0.0, f64::max);
    a.max(b)
}

/// Whether `part` squeezed from (x, theta) ends within 2 % of its diameter and 2 degrees
/// of (gx, gtheta).
fn ends_at(part: &Part, g: &Gripper, x: f64, theta: f64, gx: f64, gt: f64) -> bool {
    let end = rigid_squeeze::squeeze(part, g, x, theta, &EngineOptions::default(), 0);
    end.at_rest
        && !end.escaped
        && (end.x - gx).abs() < 0.02 * part.diameter()
        && dtheta(end.theta, gt).abs().to_degrees() < 2.0
}

fn rows(root: &Path) -> Vec<Row> {
    let assets = root.join("assets");
    let fx = root.join("tests/fixtures");
    let mut rows = Vec::new();
    for (name, ppm, ang) in [
        ("convex39", 5.0, 25.0),
        ("triangle", 4.0, -40.0),
        ("concave", 5.0, 70.0),
    ] {
        let p = assets.join(format!("parts/{name}.json"));
        rows.push(Row {
            group: "assets",
            file: assets.join(format!("images/{name}.png")),
            mm_per_px: 1.0 / ppm,
            gripper: Some(Gripper::load(&assets.join(format!("grippers/{name}.toml"))).unwrap()),
            truth: Some((Part::load(&p, Origin::Centroid).unwrap(), p, ang)),
        });
    }
    let horse = fx.join("corpus/sil_horse.json");
    rows.push(Row {
        group: "assets",
        file: assets.join("images/horse.png"),
        mm_per_px: 0.25,
        gripper: Some(Gripper::new([-20.0, 20.0, -20.0, 20.0], 0.0, Default::default()).unwrap()),
        truth: Some((Part::load(&horse, Origin::Centroid).unwrap(), horse, 15.0)),
    });
    let manifest = std::fs::read_to_string(fx.join("images/manifest.tsv")).unwrap();
    for line in manifest.lines().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        let p = fx.join("corpus").join(f[1]);
        rows.push(Row {
            group: "fixtures",
            file: fx.join("images").join(f[0]),
            mm_per_px: 1.0 / f[2].parse::<f64>().unwrap(),
            gripper: None,
            truth: Some((
                Part::load(&p, Origin::Centroid).unwrap(),
                p,
                f[3].parse().unwrap(),
            )),
        });
    }
    let real = std::fs::read_to_string(fx.join("images/real.tsv")).unwrap();
    for line in real.lines().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        let q: Vec<f64> = f[2].split(',').map(|x| x.parse().unwrap()).collect();
        rows.push(Row {
            group: "real",
            file: fx.join("images").join(f[0]),
            mm_per_px: f[1].parse().unwrap(),
            gripper: Some(Gripper::new([q[0], q[1], q[2], q[3]], 0.0, Default::default()).unwrap()),
            truth: None,
        });
    }
    rows
}

/// Squeezes the part analysed from the plan's start: "yes", "no", or "-" without a plan.
fn squeeze_cell(part: &Part, g: &Gripper, p: &plan::Plan) -> &'static str {
    match (p.start, p.grasp) {
        (Some(s), Some(gr)) if ends_at(part, g, s.x, s.theta, gr.x, gr.theta) => "yes",
        (Some(_), Some(_)) => "no",
        _ => "- (exit 2)",
    }
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ev = Evaluator::cpu();
    let tmp = std::env::temp_dir().join(format!("formcage_plan_table_{}", std::process::id()));
    println!("| set | image | size | contour error (px) | registration error (px) | squeeze ends at the grasp | whole command (s) |");
    println!("|---|---|---|---:|---:|---|---:|");
    for (k, r) in rows(root).iter().enumerate() {
        let img = plan::raster::load(&r.file).unwrap();
        let scale = Scale::px_mm(r.mm_per_px).unwrap();
        let traced = plan::trace(&img, &scale, &PlanOptions::default()).unwrap();
        // The fixtures' fingers: -/+ a quarter of the contour's x extent.
        let gripper = r.gripper.clone().unwrap_or_else(|| {
            let (lo, hi) = traced
                .vertices_mm
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p[0]), b.max(p[0]))
                });
            let q = (hi - lo) / 4.0;
            Gripper::new([-q, q, -q, q], 0.0, Default::default()).unwrap()
        });
        let (truth_px, contour_err) = match &r.truth {
            Some((part, _, ang)) => {
                let o = scale.to_world([img.width as f64 / 2.0, img.height as f64 / 2.0]);
                let t = plan::synth::part_in_image(part, [o[0], o[1], ang.to_radians()], &scale);
                let e = contour_error(&traced.vertices_px, &t);
                (Some(t), e)
            }
            None => (
                None,
                pixel_boundary_error(&traced.vertices_px, &traced.seg.mask, img.width, img.height),
            ),
        };
        let mut req = PlanRequest {
            image: r.file.clone(),
            px_mm: Some(r.mm_per_px),
            homography: None,
            gripper: gripper.clone(),
            part: None,
            drawing: Default::default(),
            options: PlanOptions::default(),
        };
        let out = tmp.join(format!("{k}"));
        let t0 = Instant::now();
        let o = plan::run(&req, &ev, &out).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        let own = Part::load(&out.join(plan::PART_JSON), Origin::Centroid).unwrap();
        let mut squeeze = format!("contour: {}", squeeze_cell(&own, &gripper, &o.plan));
        let mut reg = "-".to_string();
        if let (Some((part, path, _)), Some(t)) = (&r.truth, &truth_px) {
            req.part = Some(path.clone());
            let o2 = plan::run(&req, &ev, &tmp.join(format!("{k}p"))).unwrap();
            let p = o2.plan.part.pose;
            let a = p.angle_deg.to_radians();
            let worst = part
                .vertices()
                .iter()
                .zip(t)
                .map(|(v, tr)| {
                    let w = [
                        a.cos() * v[0] - a.sin() * v[1] + p.x_mm,
                        a.sin() * v[0] + a.cos() * v[1] + p.y_mm,
                    ];
                    let q = scale.to_px(w);
                    (q[0] - tr[0]).hypot(q[1] - tr[1])
                })
                .fold(0.0, f64::max);
            reg = format!("{worst:.3}");
            squeeze += &format!("; --part: {}", squeeze_cell(part, &gripper, &o2.plan));
        }
        println!(
            "| {} | {} | {} x {} | {contour_err:.3} | {reg} | {squeeze} | {secs:.3} |",
            r.group,
            r.file.file_name().unwrap().to_string_lossy(),
            img.width,
            img.height
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
