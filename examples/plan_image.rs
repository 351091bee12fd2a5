//! `formcage plan` without the CLI (until the binary wires it): plans from an image and
//! writes the output folder, printing plan.json and the stage timings; or renders a part
//! file into a synthetic camera image.
//!
//! cargo run --release --example plan_image -- plan IMAGE PX_MM GRIPPER.toml OUT [PART]
//! cargo run --release --example plan_image -- render PART.json PX_PER_MM ANGLE_DEG W H dark|light OUT.png

use std::path::PathBuf;

use formcage::plan::{self, PlanOptions, PlanRequest, Scale};
use formcage::{Evaluator, Gripper, Origin, Part};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    match a.first().map(String::as_str) {
        Some("plan") => {
            let t0 = std::time::Instant::now();
            let req = PlanRequest {
                image: PathBuf::from(&a[1]),
                px_mm: Some(a[2].parse()?),
                homography: None,
                gripper: Gripper::load(a[3].as_ref())?,
                part: a.get(5).map(PathBuf::from),
                drawing: Default::default(),
                options: PlanOptions::default(),
            };
            let ev = Evaluator::cpu();
            match plan::run(&req, &ev, a[4].as_ref()) {
                Ok(o) => {
                    println!("{}", serde_json::to_string_pretty(&o.plan)?);
                    for w in &o.warnings {
                        eprintln!("warning: {w}");
                    }
                    eprintln!("{:?}; whole {:.3} s; planned: {}", o.timing, t0.elapsed().as_secs_f64(), o.planned());
                    std::process::exit(if o.planned() { 0 } else { 2 });
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    std::process::exit(1);
                }
            }
        }
        Some("render") => {
            let part = Part::load(a[1].as_ref(), Origin::Centroid)?;
            let ppm: f64 = a[2].parse()?;
            let angle: f64 = a[3].parse::<f64>()?.to_radians();
            let (w, h): (usize, usize) = (a[4].parse()?, a[5].parse()?);
            let scale = Scale::px_mm(1.0 / ppm)?;
            let o = scale.to_world([w as f64 / 2.0, h as f64 / 2.0]);
            let px = plan::synth::part_in_image(&part, [o[0], o[1], angle], &scale);
            let (fg, bg) = if a[6] == "dark" { (35.0, 215.0) } else { (225.0, 30.0) };
            let img = plan::synth::render(&px, w, h, fg, bg);
            let g = image::GrayImage::from_fn(w as u32, h as u32, |u, v| {
                image::Luma([img.at(u as usize, v as usize).round() as u8])
            });
            g.save(&a[7])?;
            Ok(())
        }
        _ => Err("usage: plan IMAGE PX_MM GRIPPER OUT [PART] | render PART PX_PER_MM ANGLE W H dark|light OUT".into()),
    }
}
