//! Refinements that followed the foot of a curved cliff round by round
//! (`bottom::SLIDE_SNAPS`): on random star-shaped 500-gons with spikes (radii 10 to 100
//! mm) one grid minimum of a few thousand crawled down a cliff's foot in a million steps,
//! which had made their analysis take minutes. Counted, not timed.

use crate::common::{star, Rng};
use formcage::analysis::{basins, bottom, BottomOptions};
use formcage::eval::Evaluator;
use formcage::{pipeline, GridAxes, Gripper, Stroke};

/// Every grid minimum of the seeded spiky 500-gon refines in a bounded number of steps,
/// and the one that crawled ends where the crawl did. Without the slide (seed 6, 512 x 720,
/// fingers at -30, 30 on both plates) the worst took 1,040,332 steps (9.5 s) and all 7,686
/// some 1.06 million; with it the worst takes 3,268 and all of them 19,900.
#[test]
fn spiky_star_refinements_do_not_crawl_along_cliffs() {
    let part = star(&mut Rng(6), 500, 0.1, 100.0);
    let gripper = Gripper::new([-30.0, 30.0, -30.0, 30.0], 0.0, Stroke::default()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, 512, 720).unwrap();
    let (surface, _) = Evaluator::cpu().evaluate(&part, &gripper, &axes).unwrap();
    let sw = basins::sweep(&surface, 1e-4 * part.diameter() / 16.0);
    let opts = BottomOptions::default();
    let ex = bottom::Exact::new(&part, &gripper);
    let spacing = axes.dx().max(ex.rho * axes.dtheta());
    let mut total = 0;
    let mut worst = (
        0,
        bottom::Refined {
            u: [0.0; 2],
            g: 0.0,
            steps: 0,
            converged: false,
            sharp: false,
        },
    );
    for b in &sw.basins {
        let r = bottom::refine(
            &ex,
            ex.from_pose(axes.x(b.i), axes.theta(b.j)),
            spacing,
            &opts,
        );
        total += r.steps;
        if r.steps > worst.0 {
            worst = (r.steps, r);
        }
    }
    assert!(sw.basins.len() > 5000, "{} grid minima", sw.basins.len());
    assert!(worst.0 < 10_000, "a refinement took {} steps", worst.0);
    assert!(total < 50_000, "the refinements took {total} steps");
    // The crawl's end (without the slide): the same corner, to the refinement's settling.
    let r = worst.1;
    assert!(r.converged);
    assert!(
        (r.g - 128.32409733252337).abs() <= 1e-9 * ex.rho,
        "the slide ended at G = {} ({:?})",
        r.g,
        r.u
    );
}
