//! Refinements that followed the foot of a curved cliff round by round
//! (`refine::SLIDE_SNAPS`): on random star-shaped 500-gons with spikes (radii 10 to 100
//! mm) one grid minimum of a few thousand crawled down a cliff's foot in a million steps,
//! which had made their analysis take minutes. Counted, not timed.

use crate::common::{star, Rng};
use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::{basins, refine, BottomOptions};
use formcage::eval::Evaluator;
use formcage::{pipeline, GridAxes, Gripper, Stroke};

/// Every grid minimum of the seeded spiky 500-gon refines in a bounded number of steps,
/// and the corner the crawl went to is still reached. Without the slide (seed 6, 512 x 720,
/// fingers at -30, 30 on both plates) the worst took 1,040,332 steps (9.5 s) and all 7,686
/// some 1.06 million; with it the worst took 3,268 and all of them 19,900; with the
/// foot-crawl cap and the slide's legs (`refine::FOOT_CRAWL`, `SLIDE_LEGS`) the worst takes
/// 594 (a grid minimum beside the corner, ending at a lower minimum that grid minima sit
/// at) and all 14,666.
#[test]
fn spiky_star_refinements_do_not_crawl_along_cliffs() {
    let part = star(&mut Rng(6), 500, 0.1, 100.0);
    let gripper = Gripper::new([-30.0, 30.0, -30.0, 30.0], 0.0, Stroke::default()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, 512, 720).unwrap();
    let (surface, _) = Evaluator::cpu().evaluate(&part, &gripper, &axes).unwrap();
    let sw = basins::sweep(&surface, 1e-4 * part.diameter() / 16.0);
    let opts = BottomOptions::default();
    let ex = ExactEvaluator::new(&part, &gripper);
    let spacing = axes.dx().max(ex.rho * axes.dtheta());
    let mut total = 0;
    // Ends of refinements of at most one step (grid minima at their exact minimum), and
    // refinements that end at the corner the crawl went to.
    let mut direct = vec![];
    let mut corner = 0;
    let mut worst = (
        0,
        refine::Refined {
            u: [0.0; 2],
            g: 0.0,
            steps: 0,
            converged: false,
            sharp: false,
        },
    );
    for b in &sw.basins {
        let r = refine::refine(
            &ex,
            ex.from_pose(axes.x(b.i), axes.theta(b.j)),
            spacing,
            &opts,
        );
        total += r.steps;
        if r.steps <= 1 {
            direct.push(r.g);
        }
        if (r.g - 128.32409733252337).abs() <= 1e-9 * ex.rho {
            corner += 1;
        }
        if r.steps > worst.0 {
            worst = (r.steps, r);
        }
    }
    assert!(sw.basins.len() > 5000, "{} grid minima", sw.basins.len());
    assert!(worst.0 < 10_000, "a refinement took {} steps", worst.0);
    assert!(total < 50_000, "the refinements took {total} steps");
    // The crawl's end (without the slide) is still reached, and the worst refinement now
    // ends at a minimum that grid minima sit at (mirror pairs of it refine in one step).
    assert!(
        corner >= 2,
        "{corner} refinements end at the crawl's corner"
    );
    let r = worst.1;
    assert!(r.converged);
    assert!(
        direct.iter().any(|&g| (g - r.g).abs() <= 1e-9 * ex.rho),
        "the worst ended at G = {} ({:?}), which no grid minimum sits at",
        r.g,
        r.u
    );
}

/// Grid minima of real outlines (the corpus rule's gripper, 512 x 720) whose refinements
/// crept along a cliff's curved foot after each snap to it, or crawled to it in the
/// descent, until `bottom`'s foot-crawl cap and hand-over (`FOOT_CRAWL`) and the slide's
/// legs (`SLIDE_LEGS`) sent them along the foot at once: (part, grid minimum, the steps it
/// took before, G at its end). Each now refines in at most 2,000 steps to the same end.
const CRAWLED: [(&str, usize, usize, usize, f64); 5] = [
    ("sil_horse.json", 111, 258, 1_352_648, 24.162638804651433),
    ("sil_spider.json", 319, 108, 1_350_484, 79.97350310334647),
    ("sil_spider.json", 319, 324, 452_227, 66.06620850493621),
    (
        "openscad_polygon_concave.dxf",
        189,
        489,
        4_514,
        195.94241635299227,
    ),
    (
        "bjnortier_issue53_scroll.dxf",
        115,
        300,
        71_110,
        0.26279415313591176,
    ),
];

#[test]
fn corpus_refinements_do_not_creep_along_cliff_feet() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/corpus");
    let opts = BottomOptions::default();
    for (name, i, j, before, g_end) in CRAWLED {
        let part = formcage::Part::load(&dir.join(name), formcage::Origin::Centroid).unwrap();
        let gripper = crate::corpus::corpus_gripper(&part);
        let (lo, hi) = pipeline::default_x_range(&part, &gripper);
        let axes = GridAxes::new(lo, hi, 512, 720).unwrap();
        let ex = ExactEvaluator::new(&part, &gripper);
        let spacing = axes.dx().max(ex.rho * axes.dtheta());
        let r = refine::refine(&ex, ex.from_pose(axes.x(i), axes.theta(j)), spacing, &opts);
        assert!(
            r.steps <= 2_000,
            "{name} ({i}, {j}): {} steps (before the fix {before})",
            r.steps
        );
        assert!(r.converged, "{name} ({i}, {j}) did not converge");
        assert!(
            (r.g - g_end).abs() <= 1e-9 * ex.rho,
            "{name} ({i}, {j}) ended at G = {} ({:?}), not {g_end}",
            r.g,
            r.u
        );
    }
}
