//! Grid artifacts are screened out of the report: on real surfaces no two basins report
//! the same exact minimum, and every reported minimum lies in its own cage's box.

use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::pipeline;
use formcage::{GridAxes, Origin};

#[test]
fn reported_basins_are_distinct_and_inside_their_cages() {
    let tau = std::f64::consts::TAU;
    for name in ["convex39", "triangle", "five_edge", "concave"] {
        let (part, gripper) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
        let (lo, hi) = pipeline::default_x_range(&part, &gripper);
        let axes = GridAxes::new(lo, hi, 384, 540).unwrap();
        let s = cpu::evaluate(&part, &gripper, &axes);
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            ..Default::default()
        };
        let r = analyze(&s, &part, &gripper, &opts).unwrap();
        let rho = part.radius();
        for (a, ba) in r.basins.iter().enumerate() {
            let bb = &ba.cage.bbox;
            assert!(
                ba.min.x >= bb.x_min - 2.0 * axes.dx() && ba.min.x <= bb.x_max + 2.0 * axes.dx(),
                "{name} #{a} outside its cage in x"
            );
            for (b, bc) in r.basins.iter().enumerate().skip(a + 1) {
                let dt = (ba.min.theta - bc.min.theta).rem_euclid(tau);
                let d = (ba.min.x - bc.min.x).hypot(rho * dt.min(tau - dt));
                assert!(
                    d > 1e-6 * rho,
                    "{name}: basins {a} and {b} report the same minimum"
                );
            }
        }
        // The convex part's surface has many grid minima along its sharp valleys: some
        // must have been screened (this test fails if screening silently stops working).
        if name == "convex39" {
            assert!(
                r.screened.left_cage + r.screened.duplicates > 0,
                "{:?}",
                r.screened
            );
        }
    }
}
