//! Refines a part's grid minima with and without the corner solve (`analysis::corner_solve`), one
//! thread, and compares them (a development aid): `cargo run --release --example
//! refine_probe -- PART [STRIDE [NX NTHETA]]`, PART a bundled part, a part file or `regular-N` /
//! `jagged-N` (model::shapes, radius 40, with convex39's gripper).
use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::{basins, refine, BottomOptions};
use formcage::eval::Evaluator;
use formcage::{pipeline, GridAxes};
use std::time::Instant;

mod common;

fn main() {
    let arg = |k: usize| std::env::args().nth(k);
    let name = arg(1).unwrap_or_else(|| "jagged-10000".into());
    let stride: usize = arg(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let nx: usize = arg(3).and_then(|s| s.parse().ok()).unwrap_or(512);
    let nt: usize = arg(4).and_then(|s| s.parse().ok()).unwrap_or(720);
    let (part, gripper) = common::part_named(&name);
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, nx, nt).unwrap();
    let (surface, _) = Evaluator::cpu().evaluate(&part, &gripper, &axes).unwrap();
    let sw = basins::sweep(&surface, 1e-4 * part.diameter() / 16.0);
    let opts = BottomOptions::default();
    let new = ExactEvaluator::new(&part, &gripper);
    let old = ExactEvaluator::new(&part, &gripper).without_corner_solve();
    let spacing = axes.dx().max(new.rho * axes.dtheta());
    let starts: Vec<[f64; 2]> = sw
        .basins
        .iter()
        .step_by(stride)
        .map(|b| new.from_pose(axes.x(b.i), axes.theta(b.j)))
        .collect();
    let run = |ex: &ExactEvaluator| {
        let t = Instant::now();
        let r: Vec<refine::Refined> = starts
            .iter()
            .map(|&u0| refine::refine(ex, u0, spacing, &opts))
            .collect();
        (r, t.elapsed().as_secs_f64())
    };
    let (olds, t_old) = run(&old);
    let (news, t_new) = run(&new);
    let n = starts.len() as f64;
    let (mut same, mut unsettled) = (0, 0);
    for ((o, a), u0) in olds.iter().zip(&news).zip(&starts) {
        let d = (o.u[0] - a.u[0]).hypot(o.u[1] - a.u[1]) / new.rho;
        if d <= 1e-6 && (o.g - a.g).abs() <= 1e-9 * new.rho {
            same += 1;
        }
        let (eo, ea) = (
            refine::touches_escape(&old, o.u),
            refine::touches_escape(&new, a.u),
        );
        if eo != ea {
            eprintln!(
                "escape differs from {u0:?}: new {:?} {} {} {ea} old {:?} {} {} {eo}",
                a.u, a.g, a.converged, o.u, o.g, o.converged
            );
        }
        if o.converged && !a.converged {
            unsettled += 1;
            eprintln!(
                "unsettled from {u0:?}: new {:?} {} old {:?} {}",
                a.u, a.g, o.u, o.g
            );
        }
    }
    println!(
        "{name} {nx}x{nt}: {} of {} grid minima; {:.3} ms per minimum without the corner \
         solve, {:.3} ms with; {same} end at the same minimum, {unsettled} unsettled where \
         the old settled",
        starts.len(),
        sw.basins.len(),
        1e3 * t_old / n,
        1e3 * t_new / n
    );
}
