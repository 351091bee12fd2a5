//! Prints the exact G along the segment between two poses and on rings about the first (a
//! development aid): `cargo run --example g_probe -- PART F1,F2,F3,F4 X0,T0 X1,T1 [R]`.
use formcage::analysis::exact::ExactEvaluator;
use formcage::{Gripper, Origin, Part, Stroke};

fn pair(s: &str) -> (f64, f64) {
    let v: Vec<f64> = s.split(',').map(|t| t.parse().unwrap()).collect();
    (v[0], v[1])
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let part = Part::load(std::path::Path::new(&a[1]), Origin::Centroid).unwrap();
    let r: f64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let g = Gripper::new(Gripper::parse_fingers(&a[2]).unwrap(), r, Stroke::default()).unwrap();
    let ex = ExactEvaluator::new(&part, &g);
    let (p0, p1) = (pair(&a[3]), pair(&a[4]));
    for k in 0..=20 {
        let t = k as f64 / 20.0;
        let (x, th) = (p0.0 + t * (p1.0 - p0.0), p0.1 + t * (p1.1 - p0.1));
        println!(
            "t {t:.2} x {x:.4} theta {th:.4} G {:.6}",
            ex.g(ex.from_pose(x, th))
        );
    }
    let u = ex.from_pose(p0.0, p0.1);
    for h in [1e-4, 1e-3, 1e-2, 1e-1] {
        let ring: Vec<String> = (0..16)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 16.0;
                format!(
                    "{:.4}",
                    ex.g([u[0] + h * ex.rho * a.cos(), u[1] + h * ex.rho * a.sin()])
                )
            })
            .collect();
        println!("ring {h}: G0 {:.6} {}", ex.g(u), ring.join(" "));
    }
}
