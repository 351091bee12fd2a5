//! The CPU evaluator's two ways from a row's profiles to its G, each finger's slabs swept
//! (`cpu::eval_row`, the shader's twin) or each finger's heights written and combined
//! (`cpu::finger_heights`, `cpu::combine_heights`: what `cpu::evaluate` takes on
//! many-vertex rows), held equal bit for bit; and many-vertex parts against the reference.

use crate::common::*;
use formcage::eval::cpu;
use formcage::eval::profile::{RowProfiles, RowScratch, RowSetup};
use formcage::model::shapes;
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Stroke};

fn convex39_gripper() -> Gripper {
    pipeline::bundled_part("convex39", Origin::Centroid)
        .unwrap()
        .1
}

/// Every row of `axes`: the slabs through `eval_row_scalar` (cell by cell through
/// `finger_height` and `combine`), the heights through `combine_heights`, and the row
/// `cpu::evaluate` wrote, all the same bits. Returns how many rows the evaluator takes
/// through the heights.
fn check_rows(what: &str, part: &Part, g: &Gripper, axes: &GridAxes) -> usize {
    let (nx, nt) = (axes.nx(), axes.ntheta());
    let setup = RowSetup::of(part);
    let unit = setup.frame.unit;
    let params = cpu::params_in(g, axes, 0, nt, unit);
    let whole = cpu::evaluate(part, g, axes);
    let mut scratch = RowScratch::default();
    // Heights start as NaN, so a cell the walk leaves unwritten shows.
    let mut heights: [Vec<f32>; 4] = std::array::from_fn(|_| vec![f32::NAN; nx]);
    let mut taken = 0;
    for j in 0..nt {
        let lines = scratch.build_row(part, &setup, g, axes, j);
        let mut rp = RowProfiles::default();
        rp.push_built(axes, unit, &lines, &scratch);
        let mut plain = vec![1f32; nx];
        cpu::eval_row_scalar(&rp, 0, &params, &mut plain);
        for (k, h) in heights.iter_mut().enumerate() {
            h.fill(f32::NAN);
            cpu::finger_heights(scratch.profile(k), axes, lines[k], k, params.dx, h);
        }
        let mut combined = vec![2f32; nx];
        cpu::combine_heights(&heights, &params, &mut combined);
        cpu::to_part_units(&mut plain, unit);
        cpu::to_part_units(&mut combined, unit);
        for i in 0..nx {
            let w = whole.get(i, j);
            assert!(
                plain[i].to_bits() == combined[i].to_bits() && w.to_bits() == plain[i].to_bits(),
                "{what}: nx {nx}, row {j}, cell {i}: slabs {}, heights {}, evaluate {w}",
                plain[i],
                combined[i]
            );
        }
        taken += usize::from(cpu::prefers_heights(&scratch, nx));
    }
    taken
}

/// Random convex and concave parts with point and disc fingers, with and without a
/// stroke, on rows from 2 cells (every run a few cells, or none) to 333.
#[test]
fn heights_equal_the_slabs_on_random_parts() {
    let mut cases: Vec<(formcage::Part, Gripper)> = (0..24)
        .map(|s| {
            seeded_case(
                7000 + s,
                3 + (s as usize % 30),
                if s % 2 == 0 { 0.3 } else { 1.0 },
                if s % 3 == 0 { 0.05 } else { 0.0 },
            )
        })
        .collect();
    let stroked: Vec<_> = cases
        .iter()
        .step_by(4)
        .map(|(p, g)| {
            let d = 2.0 * p.radius();
            let stroke = Stroke::new(0.3 * d, 0.8 * d).unwrap();
            (p.clone(), g.with(None, None, Some(stroke)).unwrap())
        })
        .collect();
    cases.extend(stroked);
    let mut taken = 0;
    for (n, (part, g)) in cases.iter().enumerate() {
        for nx in [2, 7, 9, 61, 333] {
            taken += check_rows(&format!("case {n}"), part, g, &axes_for(part, g, nx, 9));
        }
    }
    // The small rows of these parts have more breaks than cells: the evaluator took the
    // heights there, and the slabs elsewhere.
    assert!(taken > 0, "no row took the heights");
}

/// Regular and jagged parts of 1,000 and 10,000 vertices (point fingers, and discs of 1
/// mm on the 1,000-gons) on rows of 64 to 2,048 cells, where runs are one or two cells.
#[test]
fn heights_equal_the_slabs_on_many_vertex_parts() {
    let g = convex39_gripper();
    let disc = Gripper::new(g.fingers(), 1.0, g.stroke()).unwrap();
    for n in [1000, 10_000] {
        for (kind, part) in [
            ("regular", shapes::regular(n, 40.0)),
            ("jagged", shapes::jagged(n, 40.0)),
        ] {
            let mut grippers = vec![&g];
            if n == 1000 {
                grippers.push(&disc);
            }
            for gr in grippers {
                for nx in [64, 512, 2048] {
                    let (lo, hi) = pipeline::default_x_range(&part, gr);
                    let axes = GridAxes::new(lo, hi, nx, 6).unwrap();
                    let what = format!("{kind}-{n}, r {}", gr.finger_radius());
                    let taken = check_rows(&what, &part, gr, &axes);
                    assert_eq!(taken, 6, "{what}, nx {nx}: rows through the slabs");
                }
            }
        }
    }
}

/// Cells exactly on a profile's breakpoints (a square's corners under cells at multiples
/// of 1/2, at theta = 0 where the turn is exact), which both ways give the point value.
#[test]
fn heights_equal_the_slabs_on_breakpoints() {
    let square = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
    let part = Part::from_vertices("square", "mm", &square, Origin::File).unwrap();
    let g = Gripper::new([-0.5, 0.5, -0.5, 0.5], 0.0, Stroke::default()).unwrap();
    for nx in [2, 3, 5, 9, 17] {
        let axes = GridAxes::new(-2.0, 2.0, nx, 4).unwrap();
        check_rows("square", &part, &g, &axes);
    }
}

/// Regular and jagged 1,000- and 10,000-gons (point fingers; discs of 1 mm on the
/// 1,000-gons) against the f64 reference, with the tolerance of the other comparisons,
/// on grids whose rows see several vertices per cell.
#[test]
fn many_vertex_surfaces_match_the_reference() {
    let g = convex39_gripper();
    let disc = Gripper::new(g.fingers(), 1.0, g.stroke()).unwrap();
    for n in [1000, 10_000] {
        for part in [shapes::regular(n, 40.0), shapes::jagged(n, 40.0)] {
            let mut grippers = vec![&g];
            if n == 1000 {
                grippers.push(&disc);
            }
            for gr in grippers {
                let (lo, hi) = pipeline::default_x_range(&part, gr);
                let axes = GridAxes::new(lo, hi, 96, 12).unwrap();
                let s = cpu::evaluate(&part, gr, &axes);
                let bad = compare(&part, gr, &s);
                assert!(
                    bad.is_empty(),
                    "{} r {}: {}",
                    part.name(),
                    gr.finger_radius(),
                    bad.join("\n")
                );
                assert!(s.escape_cells() > 0 && s.escape_cells() < s.data.len());
            }
        }
    }
}
