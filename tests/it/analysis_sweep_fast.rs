//! The region sweep (`sweep`) against the plain cell-by-cell union-find sweep
//! (`sweep_by_cells`): the same basins, levels, flags and dropped counts on random
//! surfaces with plateaus, escape cells, signed zeros and tiny grids, and on real surfaces.

use crate::common::{axes_for, random_case, Rng};
use formcage::analysis::basins::{sweep, sweep_by_cells};
use formcage::eval::cpu;
use formcage::{GridAxes, Surface};

fn same(s: &Surface, tol: f64, what: &str) {
    let a = sweep(s, tol);
    let b = sweep_by_cells(s, tol);
    assert_eq!(a.basins, b.basins, "{what}: basins differ");
    assert_eq!(a.dropped, b.dropped, "{what}: dropped differ");
    assert_eq!(a.tolerance.to_bits(), b.tolerance.to_bits(), "{what}");
}

#[test]
fn random_surfaces_with_plateaus_and_escape() {
    let mut rng = Rng(0x5eed_cafe);
    for case in 0..800 {
        // Small grids, then taller ones (several rows per parallel block).
        let (nx, nt) = if case < 600 {
            (
                2 + (rng.next_u64() % 23) as usize,
                1 + (rng.next_u64() % 20) as usize,
            )
        } else {
            (
                3 + (rng.next_u64() % 60) as usize,
                20 + (rng.next_u64() % 400) as usize,
            )
        };
        if GridAxes::new(-1.0, 1.0, nx, nt).is_err() {
            continue;
        }
        let levels = 1 + rng.next_u64() % 12;
        let p_inf = rng.f64() * 0.3;
        let smooth = rng.next_u64().is_multiple_of(2);
        let (a, b) = (rng.range(0.5, 3.0), rng.range(0.5, 3.0));
        let mut data = Vec::with_capacity(nx * nt);
        for j in 0..nt {
            for i in 0..nx {
                let v = if rng.f64() < p_inf {
                    f32::INFINITY
                } else if smooth {
                    let t = j as f64 / nt as f64 * std::f64::consts::TAU;
                    let x = i as f64 / nx as f64;
                    ((a * t).sin() * (b * x * 6.0).cos() * levels as f64).round() as f32 * 0.25
                } else {
                    (rng.next_u64() % levels) as f32 - 2.0
                };
                // Signed zeros must behave as one value.
                let v = if v == 0.0 && rng.next_u64().is_multiple_of(2) {
                    -0.0
                } else {
                    v
                };
                data.push(v);
            }
        }
        let axes = GridAxes::new(-1.0, 1.0, nx, nt).unwrap();
        let s = Surface { axes, data };
        for tol in [0.0, 0.2, 1.0] {
            same(&s, tol, &format!("case {case} ({nx} x {nt}), tol {tol}"));
        }
    }
}

#[test]
fn real_surfaces() {
    let mut rng = Rng(77);
    for case in 0..6 {
        let radius = if case % 2 == 0 { 0.0 } else { 0.05 };
        let (p, g) = random_case(&mut rng, 5 + case * 3, 0.4, 1.0, radius);
        let axes = axes_for(&p, &g, 96 + 17 * case, 128 + 9 * case);
        let s = cpu::evaluate(&p, &g, &axes);
        for tol in [0.0, 1e-4 * p.diameter(), 1e-2 * p.diameter()] {
            same(&s, tol, &format!("real case {case}, tol {tol}"));
        }
    }
}
