//! Squeezes a part from a few starts, one thread, and prints the time, the steps and the
//! exact evaluator's window statistics (a development aid): `cargo run --release
//! --example squeeze_probe -- PART [R [N]]`, PART a bundled part, a part file or `regular-N` /
//! `jagged-N` (model::shapes, radius 40, with convex39's gripper), R the finger radius;
//! `SQUEEZE_AT=x,theta` squeezes from that pose only.
use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::{quasi_static, refine, BottomOptions};
use formcage::model::Gripper;
use formcage::{pipeline, GridAxes};
use std::time::Instant;

mod common;

fn main() {
    let arg = |k: usize| std::env::args().nth(k);
    let name = arg(1).unwrap_or_else(|| "regular-50000".into());
    let radius: f64 = arg(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let n: usize = arg(3).and_then(|s| s.parse().ok()).unwrap_or(8);
    let (part, gripper) = common::part_named(&name);
    let gripper = Gripper::new(gripper.fingers(), radius, gripper.stroke()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, 512, 720).unwrap();
    let ex = ExactEvaluator::new(&part, &gripper);
    let spacing = axes.dx().max(ex.rho * axes.dtheta());
    let opts = BottomOptions::default();
    if let Ok(at) = std::env::var("RINGS_AT") {
        // RINGS_AT=x,theta: the least slope of G on rings about that pose, radius by radius.
        let v: Vec<f64> = at.split(',').map(|t| t.parse().unwrap()).collect();
        let u = ex.from_pose(v[0], v[1]);
        let g0 = ex.g(u);
        for k in 0..=12 {
            let r = 10f64.powf(-9.0 + 0.5 * k as f64);
            let mut least = (f64::INFINITY, 0.0);
            for d in 0..720 {
                let a = d as f64 * std::f64::consts::TAU / 720.0;
                let q = [u[0] + r * ex.rho * a.cos(), u[1] + r * ex.rho * a.sin()];
                let s = (ex.g(q) - g0) / (r * ex.rho);
                if s < least.0 {
                    least = (s, a.to_degrees());
                }
            }
            println!(
                "radius {r:.1e} rho: least slope {:.4e} at {:.1} deg",
                least.0, least.1
            );
        }
        return;
    }
    if let Ok(at) = std::env::var("REFINE_AT") {
        // REFINE_AT=i,j: refine from that grid cell and print each round (KDBG for more).
        let v: Vec<usize> = at.split(',').map(|t| t.parse().unwrap()).collect();
        let u0 = ex.from_pose(axes.x(v[0]), axes.theta(v[1]));
        let r = refine::refine(&ex, u0, spacing, &opts);
        let (c, s) = refine::classify(&ex, r.u, r.g, &opts);
        println!(
            "refine from {u0:?} G {}: {r:?}; {c:?} slope {s:e}",
            ex.g(u0)
        );
        return;
    }
    // SQUEEZE_AT=x,theta: squeeze from that pose only (N times).
    let at: Option<Vec<f64>> = std::env::var("SQUEEZE_AT")
        .ok()
        .map(|s| s.split(',').map(|t| t.parse().unwrap()).collect());
    let t = Instant::now();
    for k in 0..n {
        let x = lo + (hi - lo) * (0.3 + 0.4 * (k as f64 + 0.5) / n as f64);
        let theta = 0.37 + 0.71 * k as f64;
        let (x, theta) = at.as_ref().map_or((x, theta), |v| (v[0], v[1]));
        let t1 = Instant::now();
        let (s, e, steps) = quasi_static::squeeze_with(&ex, x, theta, 0.5 * spacing, &opts);
        println!(
            "start ({:.4}, {:.4}) G {:.9} -> ({:.3e}, {:.6}) G {:.12}: {steps} steps, {:.1} ms",
            s.x,
            s.theta,
            s.g,
            e.x,
            e.theta,
            e.g,
            1e3 * t1.elapsed().as_secs_f64()
        );
    }
    println!(
        "{name} r = {radius}: {n} squeezes in {:.3} s",
        t.elapsed().as_secs_f64()
    );
    println!("{:?}", ex.stats());
}
