//! Dev aid: how high G must rise from a pose before a lower one is reachable.
//! `cargo run --example saddle_probe -- PART F1,F2,F3,F4 X,T [FINGER_RADIUS]`
use formcage::analysis::exact::ExactEvaluator;
use formcage::verify::rest_check;
use formcage::{Gripper, Origin, Part, Stroke};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let part = Part::load(std::path::Path::new(&a[1]), Origin::Centroid).unwrap();
    let radius: f64 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let g = Gripper::new(
        Gripper::parse_fingers(&a[2]).unwrap(),
        radius,
        Stroke::default(),
    )
    .unwrap();
    let ex = ExactEvaluator::new(&part, &g);
    let v: Vec<f64> = a[3].split(',').map(|t| t.parse().unwrap()).collect();
    let u = ex.from_pose(v[0], v[1]);
    let g0 = ex.g(u);
    let d = part.diameter();
    println!("G {g0} D {d}");
    for rise in [1e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2] {
        let r = lower_pose(&ex, u, g0, rise * d);
        println!("rise {rise:e} D: {r:?}");
    }
    fn lower_pose(ex: &ExactEvaluator, u: [f64; 2], g0: f64, rise: f64) -> Option<(f64, f64, f64)> {
        let d = 1e-4 * 2.0 * ex.rho;
        rest_check::lower_pose(ex, u, g0, rise, d).map(|p| {
            let (x, t) = ex.to_pose(p);
            (x, t, ex.g(p))
        })
    }
}
