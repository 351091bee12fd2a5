//! The analysis's exact evaluator (`exact::ExactEvaluator`, on the edge index of
//! `analysis::edge_tree`) against the reference, bit for bit, on random and jagged parts
//! with many edges, at poses far apart (far outside the part, across theta's wrap, many
//! turns away); and its cost per call on 10,000-gons, which the plain loop over every
//! edge cannot meet. And the windows of candidates the refinement's calls go through
//! (`ExactEvaluator::focus`, `EdgeTree::window`): bit for bit the reference inside, at the edges
//! of and beyond a window, on random, jagged, regular and comb-like parts; a refinement
//! through them ends where one by the tree alone ends; and they do answer its calls.

use formcage::analysis::edge_tree::Cost;
use formcage::analysis::exact::ExactEvaluator;
#[cfg(feature = "baselines")]
use formcage::analysis::refine::{self, BottomOptions};
use formcage::eval::reference;
use formcage::model::shapes;
use formcage::{Gripper, Part, Stroke};

use crate::common::{random_case, Rng};

/// Compares heights and G with the reference at `poses`, bit for bit.
fn check(part: &Part, g: &Gripper, poses: &[(f64, f64)], what: &str) {
    let ex = ExactEvaluator::new(part, g);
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
        let ex = ExactEvaluator::new(&part, &g);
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

/// A comb: a bar with `k` upright teeth of half the pitch, `width` wide in all: a line
/// meets it at up to 2 k edges, and the teeth's tops tie in height.
fn comb(k: usize, width: f64, height: f64) -> Part {
    let p = width / k as f64;
    let mut v = vec![[0.0, -0.5 * height], [(k as f64 - 0.5) * p, -0.5 * height]];
    for i in (0..k).rev() {
        let x = i as f64 * p;
        v.extend([[x + 0.5 * p, height], [x, height]]);
        if i > 0 {
            v.extend([[x, 0.0], [x - 0.5 * p, 0.0]]);
        }
    }
    Part::from_vertices(format!("comb-{k}"), "mm", &v, formcage::Origin::Centroid).unwrap()
}

/// The parts the window tests walk, each with grippers at its scale (point fingers and
/// discs): random stars, a jagged and a regular 10,000-gon, a comb.
fn window_cases(rng: &mut Rng) -> Vec<(Part, Gripper, f64)> {
    let mut out = Vec::new();
    for (n, rmin) in [(300, 0.3), (3000, 0.05), (1000, 1.0)] {
        let scale = rng.range(0.1, 50.0);
        for radius in [0.0, 0.05 * scale] {
            let (part, g) = random_case(rng, n, rmin, scale, radius);
            out.push((part, g, scale));
        }
    }
    for part in [
        shapes::jagged(10_000, 40.0),
        shapes::regular(10_000, 40.0),
        comb(400, 80.0, 10.0),
    ] {
        for (fingers, radius) in [
            ([-15.0, 15.0, -15.0, 15.0], 0.0),
            ([-30.0, 2.0, -7.0, 38.0], 0.5),
            ([-20.0, -20.0, 10.0, 10.0], 0.0),
        ] {
            let g = Gripper::new(fingers, radius, Stroke::default()).unwrap();
            out.push((part.clone(), g, 40.0));
        }
    }
    out
}

/// Heights and G through the windows (focused calls on circles and boxes about a centre,
/// at their very edges and just beyond, and unfocused walks) against the reference, bit
/// for bit; and the windows answered most of them.
#[test]
fn windowed_exact_equals_reference_bitwise_in_and_at_the_edges_of_windows() {
    let mut rng = Rng(0x0a1d_0b0e);
    for (part, g, scale) in window_cases(&mut rng) {
        let ex = ExactEvaluator::new(&part, &g);
        let what = format!("{} {:?} r {}", part.name(), g.fingers(), g.finger_radius());
        let mut calls = 0;
        let mut check = |u: [f64; 2]| {
            calls += 1;
            let (x, th) = ex.to_pose(u);
            let want = reference::finger_heights(&part, &g, x, th);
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
                reference::g(&part, &g, x, th).to_bits(),
                "{what}: G at x {x}, theta {th}"
            );
        };
        for _ in 0..6 {
            let c = ex.from_pose(rng.range(-1.0, 1.0) * scale, rng.range(-7.0, 7.0));
            for h in [1e-10, 1e-7, 1e-4, 1e-2, 0.3].map(|f| f * scale) {
                ex.focus(c, h);
                // The circle, the box's corners and sides (the window's very edge), just
                // beyond it, and inside.
                for k in 0..12 {
                    let a = k as f64 * std::f64::consts::TAU / 12.0 + 0.1;
                    check([c[0] + h * a.cos(), c[1] + h * a.sin()]);
                }
                for (sx, st) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                    check([c[0] + sx * h, c[1] + st * h]);
                    check([c[0] + sx * h, c[1]]);
                    check([c[0], c[1] + st * h]);
                    check([c[0] + sx * h * 1.001, c[1] + st * h * 1.001]);
                }
                for _ in 0..8 {
                    check([
                        c[0] + rng.range(-1.0, 1.0) * h,
                        c[1] + rng.range(-1.0, 1.0) * h,
                    ]);
                }
            }
            // Unfocused: a walk in shrinking steps (windows about lone calls), and the
            // same points again (the memo).
            let mut u = c;
            let mut walk = Vec::new();
            for k in 0..40 {
                let step = scale * 1e-2 * 0.7f64.powi(k);
                u = [
                    u[0] + rng.range(-1.0, 1.0) * step,
                    u[1] + rng.range(-1.0, 1.0) * step,
                ];
                walk.push(u);
                check(u);
            }
            for &u in &walk {
                check(u);
            }
        }
        let st = ex.stats();
        let answered = st.calls();
        // `check` calls heights and g: two calls per point.
        assert_eq!(answered, 2 * calls, "{what}: {st:?}");
        assert!(
            st.in_window + st.memo_hits >= calls,
            "{what}: windows and memo answered too few calls: {st:?}"
        );
    }
}

/// The whole refinement through the windows ends where the refinement by the tree alone
/// ends, bit for bit (the same G at every call, so the same path), on a jagged part.
#[cfg(feature = "baselines")]
#[test]
fn refinement_through_windows_equals_refinement_by_the_tree() {
    let part = shapes::jagged(4000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap();
    let ex = ExactEvaluator::new(&part, &g);
    let tree = ExactEvaluator::new(&part, &g).without_windows();
    let opts = BottomOptions::default();
    let mut rng = Rng(0x7e1e);
    for _ in 0..4 {
        let u0 = ex.from_pose(rng.range(-20.0, 20.0), rng.range(-3.0, 3.0));
        let a = refine::refine_counted(&ex, u0, 0.3, &opts);
        let b = refine::refine_counted(&tree, u0, 0.3, &opts);
        assert_eq!(
            (a.0[0].to_bits(), a.0[1].to_bits(), a.1.to_bits(), a.2, a.3),
            (b.0[0].to_bits(), b.0[1].to_bits(), b.1.to_bits(), b.2, b.3),
            "from {u0:?}"
        );
    }
    assert_eq!(
        tree.stats(),
        Default::default(),
        "the tree-only evaluator held windows"
    );
}

/// A refinement on the jagged 10,000-gon is answered from windows and the memo, not the
/// tree: few tree calls, and a few candidates looked at per call where the tree tests
/// about a hundred nodes. Fails if the window path is not taken.
#[cfg(feature = "baselines")]
#[test]
fn refinement_on_a_jagged_part_runs_on_windows() {
    let part = shapes::jagged(10_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 0.0, Stroke::default()).unwrap();
    let ex = ExactEvaluator::new(&part, &g);
    let u0 = ex.from_pose(-15.05, -3.1);
    refine::refine_counted(&ex, u0, 0.35, &BottomOptions::default());
    let st = ex.stats();
    let calls = st.calls();
    assert!(calls > 1000, "{st:?}");
    assert!(
        st.in_window + st.memo_hits >= 9 * calls / 10,
        "most calls should be answered by windows: {st:?}"
    );
    let per_call = (st.cost.nodes + st.cost.scanned) as f64 / calls as f64;
    assert!(
        per_call <= 30.0,
        "{per_call} nodes and candidates per call: {st:?}"
    );
    // The same calls by the tree: a hundred-odd node tests each.
    let mut tree = Cost::default();
    let t = ExactEvaluator::new(&part, &g).without_windows();
    t.heights_counted(u0, &mut tree);
    assert!(tree.nodes as f64 > 2.0 * per_call, "{tree:?} vs {per_call}");
}

/// `ExactEvaluator::g_below` (the descents' question "is G here below this level?", answered from
/// bounds on the heights where they decide it) gives the answer of comparing the
/// reference's G, bit for bit, at levels at, one ulp around and near G, on the window
/// cases; and windows built from a held window's candidates (a focus shrinking inside
/// the one before, as a descent's steps do) answer as the reference does. Fails if
/// either path is not taken.
#[test]
fn bounded_calls_and_windows_from_windows_equal_the_reference() {
    let mut rng = Rng(0xb0_4d5);
    // Per part (over its grippers): calls decided by bounds, windows built from windows.
    let mut taken: Vec<(String, usize, usize)> = Vec::new();
    for (part, g, scale) in window_cases(&mut rng) {
        let ex = ExactEvaluator::new(&part, &g);
        let what = format!("{} {:?} r {}", part.name(), g.fingers(), g.finger_radius());
        for _ in 0..4 {
            let c = ex.from_pose(rng.range(-1.0, 1.0) * scale, rng.range(-7.0, 7.0));
            // Shrinking, as a pattern search's steps do: each focus lies in the last.
            for h in [0.3, 1e-2, 1e-4, 1e-7, 1e-10].map(|f| f * scale) {
                ex.focus(c, h);
                for k in 0..24 {
                    let a = k as f64 * std::f64::consts::TAU / 24.0 + 0.05;
                    let rad = if k % 3 == 0 {
                        rng.range(0.0, 1.0) * h
                    } else {
                        h
                    };
                    let u = [c[0] + rad * a.cos(), c[1] + rad * a.sin()];
                    let (x, th) = ex.to_pose(u);
                    let want = reference::g(&part, &g, x, th);
                    let near = if want.is_finite() {
                        want + rng.range(-1.0, 1.0) * 1e-9 * scale
                    } else {
                        rng.range(0.0, 3.0) * scale
                    };
                    let level = match k % 6 {
                        0 => want,
                        1 => want.next_up(),
                        2 => want.next_down(),
                        3 => near,
                        4 => f64::INFINITY,
                        _ => want - 1e-3 * scale,
                    };
                    // First, before the memo holds u (so the bounds are what answer).
                    let got = ex.g_below(u, level);
                    assert_eq!(
                        got.map(f64::to_bits),
                        (want < level).then_some(want.to_bits()),
                        "{what}: G {want} at x {x}, theta {th}, level {level}"
                    );
                    assert_eq!(
                        ex.g(u).to_bits(),
                        want.to_bits(),
                        "{what}: x {x}, theta {th}"
                    );
                }
            }
        }
        let st = ex.stats();
        match taken.iter_mut().find(|t| t.0 == part.name()) {
            Some(t) => {
                t.1 += st.bounded;
                t.2 += st.derived;
            }
            None => taken.push((part.name().to_string(), st.bounded, st.derived)),
        }
    }
    // (A gripper whose plates miss the part at most of these poses gives G = +inf, which
    // the bounds leave to the full evaluation, so the count is over each part's grippers.)
    for (name, bounded, derived) in taken {
        assert!(bounded > 0, "{name}: no call was decided by bounds");
        assert!(derived > 0, "{name}: no window was built from another");
    }
}

/// Disc fingers on a finely tessellated convex part: near the contact dozens of edges lie
/// within a window's slack of the top, and the window's bounds rank them nearly backwards.
/// A descent's calls try the edge that held the top last first (the candidates' lead), so
/// a call computes a few capsules, not dozens; and a bound from that edge decides most of
/// the samples that are not lower. The squeeze (a descent sliding some 15 mm, thousands of
/// calls) ends where the tree alone ends it, bit for bit. Fails without the lead (149
/// capsules a call, and not one sample decided by a bound; with it 12, and 94 % bounded).
#[cfg(feature = "baselines")]
#[test]
fn a_disc_squeeze_on_a_fine_convex_part_computes_few_capsules_per_call() {
    let part = shapes::regular(10_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 1.0, Stroke::default()).unwrap();
    // The pattern search throughout (the refinement's own ends with the corner solve,
    // whose few calls are another mix: `corner_solve::disc_refinement_on_a_fine_round_part_is_quick`).
    let ex = ExactEvaluator::new(&part, &g).without_corner_solve();
    let u0 = ex.from_pose(-14.88, 2.57);
    let (u, gu, steps, _) = refine::refine_counted(&ex, u0, 0.06, &BottomOptions::default());
    let st = ex.stats();
    let calls = st.calls();
    let per_call = st.cost.edges as f64 / calls as f64;
    assert!(calls > 1000, "{st:?}");
    assert!(per_call <= 20.0, "{per_call} capsules per call: {st:?}");
    assert!(
        4 * st.bounded >= 3 * st.in_window,
        "few calls bounded: {st:?}"
    );
    let t = ExactEvaluator::new(&part, &g)
        .without_windows()
        .without_corner_solve();
    let (ut, gt, steps_t, _) = refine::refine_counted(&t, u0, 0.06, &BottomOptions::default());
    assert_eq!(
        (u[0].to_bits(), u[1].to_bits(), gu.to_bits()),
        (ut[0].to_bits(), ut[1].to_bits(), gt.to_bits())
    );
    assert_eq!(steps, steps_t);
}

/// The tree's walk for disc fingers on a finely tessellated convex part: a node's bound is
/// its capsule's own top on the finger's line (not its axis's highest point within the
/// radius plus the radius, a box that rises r tan(slope) too high over every node within r
/// of the contact), so a call computes a few dozen capsules (25 here) where the box bound
/// had it compute hundreds (297); the heights are the plain loop's, bit for bit.
#[cfg(feature = "baselines")]
#[test]
fn tree_walks_for_discs_on_a_fine_convex_part_compute_few_capsules() {
    let part = shapes::regular(20_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 1.0, Stroke::default()).unwrap();
    let ex = ExactEvaluator::new(&part, &g).without_windows();
    let mut rng = Rng(5);
    let mut cost = Cost::default();
    let m = 300;
    for _ in 0..m {
        let u = ex.from_pose(rng.range(-8.0, 8.0), rng.range(-3.1, 3.1));
        let h = ex.heights_counted(u, &mut cost);
        let hl = ex.heights_linear(u, &mut Cost::default());
        for k in 0..4 {
            assert_eq!(h[k].to_bits(), hl[k].to_bits());
        }
    }
    let per_call = cost.edges as f64 / m as f64;
    assert!(per_call <= 100.0, "{per_call} capsules per call: {cost:?}");
}

/// Disc fingers on a very finely tessellated round part (a disc of radius 1 spans some
/// 800 of its 0.0025 mm edges): the windows hold few candidates all the same, since
/// each edge's least top over a window is its capsule's of radius r - m at the window's
/// centre (every point moves at most m), and the edge the disc rests on bounds the top
/// wherever it lies. The pattern search's calls are answered by the windows (before that
/// bound, every window was refused and all 541,000 calls went to the tree: measured), and
/// the refinement ends where the tree alone (no windows, no leads, no bounds) ends it,
/// bit for bit.
#[cfg(feature = "baselines")]
#[test]
fn disc_descents_on_a_very_fine_part_run_on_windows() {
    let part = shapes::regular(100_000, 40.0);
    let g = Gripper::new([-15.0, 15.0, -15.0, 15.0], 1.0, Stroke::default()).unwrap();
    let opts = BottomOptions::default();
    // The pattern search throughout, as above.
    let ex = ExactEvaluator::new(&part, &g).without_corner_solve();
    let u0 = ex.from_pose(-14.88, 2.57);
    let (u, gu, steps, _) = refine::refine_counted(&ex, u0, 0.06, &opts);
    let st = ex.stats();
    assert!(st.in_window > 100_000, "{st:?}");
    assert!(
        st.in_window >= 50 * st.by_tree,
        "the windows were refused: {st:?}"
    );
    let t = ExactEvaluator::new(&part, &g)
        .without_windows()
        .without_corner_solve();
    let (ut, gt, steps_t, _) = refine::refine_counted(&t, u0, 0.06, &opts);
    let bits = |u: [f64; 2], g: f64| (u[0].to_bits(), u[1].to_bits(), g.to_bits());
    assert_eq!(bits(u, gu), bits(ut, gt));
    assert_eq!(steps, steps_t);
}
