//! Verifies a part file with engine settings from the environment and prints the summary
//! (a development aid for tuning the engine): `cargo run --example verify_probe -- PART
//! F1,F2,F3,F4 [STARTS]`, with VERIFY_PUSH, VERIFY_HZ, VERIFY_TIP (point radius in D),
//! VERIFY_DT, VERIFY_ITER, VERIFY_REST (rest_motion) overriding `EngineOptions`.
use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::verify::{self, EngineOptions, VerifyOptions};
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Stroke};

fn env(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let part = Part::load(std::path::Path::new(&args[1]), Origin::Centroid).unwrap();
    let fingers = Gripper::parse_fingers(&args[2]).unwrap();
    let starts: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(4);
    let gripper = Gripper::new(fingers, 0.0, Stroke::default()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, 256, 360).unwrap();
    let surface = cpu::evaluate(&part, &gripper, &axes);
    let report = analyze(&surface, &part, &gripper, &AnalyzeOptions::default()).unwrap();
    let mut engine = EngineOptions::default();
    engine.push = env("VERIFY_PUSH").unwrap_or(engine.push);
    engine.contact_hz = env("VERIFY_HZ").unwrap_or(engine.contact_hz);
    engine.point_radius = env("VERIFY_TIP").unwrap_or(engine.point_radius);
    engine.dt = env("VERIFY_DT").unwrap_or(engine.dt);
    engine.iterations = env("VERIFY_ITER").map_or(engine.iterations, |v| v as usize);
    engine.rest_motion = env("VERIFY_REST").unwrap_or(engine.rest_motion);
    let opts = VerifyOptions {
        starts,
        basins: Some(12),
        engine,
        ..Default::default()
    };
    if let Ok(at) = std::env::var("SQUEEZE_AT") {
        let v: Vec<f64> = at.split(',').map(|t| t.parse().unwrap()).collect();
        let sq = verify::RigidSqueezer::new(&part, &gripper, report.persistence_tolerance, &engine);
        let e = sq.squeeze(v[0], v[1], 0);
        println!(
            "{:?} {} shakes, x {} theta {} g {} pen {:.2e} pmg {:.2e}",
            e.ending, e.shakes, e.x, e.theta, e.g, e.penetration, e.plate_minus_g
        );
        return;
    }
    let t0 = std::time::Instant::now();
    let run = verify::verify(&report, &surface, &opts, &|_, _| {}).unwrap();
    let d = part.diameter();
    let s = &run.report.summary;
    let steps: usize = run.report.squeezes.iter().map(|q| q.steps).sum();
    println!(
        "{}: {} squeezes, ok {}, miss {}, fault {}, endings {:?}, pen {:.2e} D, plates-G {:.2e} D, {:.0} steps/squeeze, {:.2} s",
        part.name(),
        s.squeezes,
        s.ok,
        s.misses,
        s.engine_faults,
        s.endings,
        s.worst_penetration / d,
        s.worst_plate_minus_g / d,
        steps as f64 / s.squeezes.max(1) as f64,
        t0.elapsed().as_secs_f64()
    );
}
