//! The analysis's exact evaluator (`bottom::Exact`, on the edge index of
//! `analysis::edge_tree`) against the reference, bit for bit, on random and jagged parts
//! with many edges, at poses far apart (far outside the part, across theta's wrap, many
//! turns away); and its cost per call on 10,000-gons, which the plain loop over every
//! edge cannot meet.

use formcage::analysis::bottom::Exact;
use formcage::analysis::edge_tree::Cost;
use formcage::eval::reference;
use formcage::model::shapes;
use formcage::{Gripper, Part, Stroke};

use crate::common::{random_case, Rng};

/// Compares heights and G with the reference at `poses`, bit for bit.
fn check(part: &Part, g: &Gripper, poses: &[(f64, f64)], what: &str) {
    let ex = Exact::new(part, g);
    for &(x, th) in poses {
        let u = ex.from_pose(x, th);
        let (ux, ut) = ex.to_pose(u);
        let want = reference::finger_heights(part, g, ux, ut);
        let got = ex.heights(u);
        for k in 0..4 {
            assert_eq!(
                got[k].to_bits(),
                want[k].to_bits(),
                "{what}: finger {} at x {x}, theta {th}: {} vs {}",
                k + 1,
                got[k],
                want[k]
            );
        }
        assert_eq!(
            ex.g(u).to_bits(),
            reference::g(part, g, ux, ut).to_bits(),
            "{what}: G at x {x}, theta {th}"
        );
    }
}

/// Poses spread over (and beyond) the part, and theta at and around the wrap (0, 2 pi,
/// -pi, many turns), jumping about so that no call is near the one before.
fn poses(rng: &mut Rng, scale: f64, m: usize) -> Vec<(f64, f64)> {
    let tau = std::f64::consts::TAU;
    (0..m)
        .map(|k| {
            let x = match k % 5 {
                0 => rng.range(-3.0, 3.0) * scale,
                _ => rng.range(-1.2, 1.2) * scale,
            };
            let th = match k % 7 {
                0 => tau + rng.range(-1e-9, 1e-9),
                1 => rng.range(-1e-12, 1e-12),
                2 => -std::f64::consts::PI + rng.range(-1e-6, 1e-6),
                3 => rng.range(-60.0, 60.0),
                _ => rng.range(-tau, tau),
            };
            (x, th)
        })
        .collect()
}

#[test]
fn exact_equals_reference_bitwise_on_random_parts() {
    let mut rng = Rng(0x5eed_ed9e);
    for case in 0..24 {
        let n = [3, 9, 40, 200, 1000, 3000][case % 6];
        let scale = rng.range(0.01, 100.0);
        let radius = [0.0, 0.02, 0.3][case % 3] * scale;
        let rmin = [1.0, 0.3, 0.05][(case / 3) % 3];
        let (part, g) = random_case(&mut rng, n, rmin, scale, radius);
        let ps = poses(&mut rng, scale, 300);
        check(&part, &g, &ps, &format!("case {case} (n {n}, r {radius})"));
    }
}

#[test]
fn exact_equals_reference_bitwise_on_jagged_parts() {
    let mut rng = Rng(0x001a_99ed);
    for (n, radius) in [(2000, 0.0), (2000, 0.5), (10_000, 0.0), (10_000, 2.0)] {
        for part in [shapes::jagged(n, 40.0), shapes::regular(n, 40.0)] {
            for fingers in [[-15.0, 15.0, -15.0, 15.0], [-30.0, 2.0, -7.0, 38.0]] {
                let g = Gripper::new(fingers, radius, Stroke::default()).unwrap();
                let ps = poses(&mut rng, 40.0, 150);
                check(&part, &g, &ps, &format!("{} r {radius}", part.name()));
            }
        }
    }
}

/// Calls in a tight cluster (as the refinement makes them) and scattered, on 10,000-gons:
/// the index examines a few dozen edges per call where the plain loop examines all 4 N.
#[test]
fn exact_examines_few_edges_per_call_on_a_10000_gon() {
    let n = 10_000;
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap();
    let mut rng = Rng(77);
    for (part, max_edges) in [
        (shapes::regular(n, 40.0), 16.0),
        (shapes::jagged(n, 40.0), 400.0),
    ] {
        let ex = Exact::new(&part, &g);
        let mut cost = Cost::default();
        let mut linear = Cost::default();
        let m = 2000;
        for k in 0..m {
            let (x, th) = if k % 2 == 0 {
                (rng.range(-10.0, 10.0), rng.range(-7.0, 7.0))
            } else {
                (0.3 + rng.range(-1e-4, 1e-4), 1.0 + rng.range(-1e-5, 1e-5))
            };
            let u = ex.from_pose(x, th);
            let h = ex.heights_counted(u, &mut cost);
            let hl = ex.heights_linear(u, &mut linear);
            for k in 0..4 {
                assert_eq!(h[k].to_bits(), hl[k].to_bits());
            }
        }
        let per_call = cost.edges as f64 / m as f64;
        let nodes = cost.nodes as f64 / m as f64;
        // The baseline counts every edge per finger: the measure sees an O(N) evaluator.
        assert_eq!(linear.edges, 4 * n * m, "{}", part.name());
        assert!(
            per_call <= max_edges && nodes <= 1000.0,
            "{}: {per_call} edges and {nodes} nodes per call (N = {n})",
            part.name()
        );
    }
}
