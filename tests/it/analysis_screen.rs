//! Grid copies are merged: on real surfaces no two basins report the same exact minimum,
//! every reported minimum that the grid resolves lies in its own cage's box, and every
//! merged or dropped grid minimum is listed with where it was and why.

use crate::common::{bundled_surface, BUNDLED_WITHOUT_RECTANGLE};
use formcage::analysis::{analyze, AnalyzeOptions};

#[test]
fn reported_basins_are_distinct_and_inside_their_cages() {
    let tau = std::f64::consts::TAU;
    for name in BUNDLED_WITHOUT_RECTANGLE {
        let (part, gripper, s) = bundled_surface(name, 384, 540);
        let axes = s.axes;
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            ..Default::default()
        };
        let r = analyze(&s, &part, &gripper, &opts).unwrap();
        let rho = part.radius();
        for (a, ba) in r.basins.iter().enumerate() {
            let bb = &ba.cage.bbox;
            assert!(
                ba.narrow
                    || ba.min.x >= bb.x_min - 2.0 * axes.dx()
                        && ba.min.x <= bb.x_max + 2.0 * axes.dx(),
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
        // must have been merged (this test fails if merging silently stops working), and
        // each one is listed and points at a reported basin that holds its minimum.
        if name == "convex39" {
            assert!(r.screened.duplicates > 0, "{:?}", r.screened);
        }
        assert_eq!(
            r.screened.minima.len(),
            r.screened.duplicates + r.screened.dropped
        );
        let copies: usize = r.basins.iter().map(|b| b.grid_copies - 1).sum();
        assert!(copies <= r.screened.duplicates);
        for m in &r.screened.minima {
            if let Some(k) = m.same_as {
                let b = &r.basins[k];
                let dt = (b.min.theta - m.exact.theta).rem_euclid(tau);
                let d = (b.min.x - m.exact.x).hypot(rho * dt.min(tau - dt));
                assert!(
                    d <= 1e-6 * rho || b.bottom == formcage::analysis::Bottom::Flat,
                    "{name}: {m:?} is no copy of basin {k}"
                );
            }
        }
    }
}
