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

/// The level at which each cell's region first reaches the escape set: the least, over
/// grid paths from the cell to an escape cell or a border column (8-neighbours, theta
/// wrapping), of the highest G along the path before it (a minimax Dijkstra from the
/// escape set). For a grid minimum this is its grid capture level.
fn escape_levels(s: &formcage::Surface) -> Vec<f32> {
    use std::cmp::Reverse;
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let mut level = vec![f32::INFINITY; nx * nt];
    let mut heap = std::collections::BinaryHeap::new();
    let key = |v: f32| Reverse(v.to_bits());
    let escape = |c: usize| {
        let i = c % nx;
        i == 0 || i == nx - 1 || s.data[c] == f32::INFINITY
    };
    for (c, l) in level.iter_mut().enumerate() {
        if escape(c) {
            continue;
        }
        let (i, j) = (c % nx, c / nx);
        let touches = (-1i64..=1).any(|dj| {
            let jj = (j as i64 + dj).rem_euclid(nt as i64) as usize;
            (i - 1..=i + 1).any(|ii| escape(jj * nx + ii))
        });
        if touches {
            *l = s.data[c];
            heap.push((key(s.data[c]), c));
        }
    }
    // G is positive where finite, so the bit patterns order like the values.
    while let Some((Reverse(bits), c)) = heap.pop() {
        let v = f32::from_bits(bits);
        if v > level[c] {
            continue;
        }
        let (i, j) = (c % nx, c / nx);
        for dj in -1i64..=1 {
            let jj = (j as i64 + dj).rem_euclid(nt as i64) as usize;
            for ii in i - 1..=i + 1 {
                let nb = jj * nx + ii;
                if escape(nb) {
                    continue;
                }
                let w = s.data[nb].max(v);
                if w < level[nb] {
                    level[nb] = w;
                    heap.push((key(w), nb));
                }
            }
        }
    }
    level
}

/// The cells of {G < level} connected to `c0` (8-neighbours, theta wrapping, never the
/// border columns): how the analysis floods a cage.
fn flood(s: &formcage::Surface, c0: usize, level: f32) -> usize {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let mut seen = vec![false; nx * nt];
    let mut q = vec![c0];
    seen[c0] = true;
    let mut n = 1;
    while let Some(c) = q.pop() {
        let (i, j) = (c % nx, c / nx);
        for dj in -1i64..=1 {
            let jj = (j as i64 + dj).rem_euclid(nt as i64) as usize;
            for ii in i - 1..=i + 1 {
                let nb = jj * nx + ii;
                if ii == 0 || ii == nx - 1 || seen[nb] || s.data[nb] >= level {
                    continue;
                }
                seen[nb] = true;
                n += 1;
                q.push(nb);
            }
        }
    }
    n
}

/// A basin's capture level is the lowest escape of the grid minima merged into it, and a
/// basin not flagged `narrow` has its exact minimum inside its cage: one of the four grid
/// nodes around the minimum floods to exactly the reported cage at the capture level.
/// (Before, the highest capture of the copies won: on convex39 at 512 x 720 two round
/// basins reported a two-cell pocket rimmed at 71.190 as their cage, while the copy that
/// two cells away descends to the same minimum lies in a region escaping at 71.151.)
#[test]
fn capture_levels_are_the_lowest_escape_of_the_copies_and_cages_hold_their_minima() {
    for (name, nx, nt) in [
        ("convex39", 512, 720),
        ("concave", 384, 540),
        ("five_edge", 384, 540),
    ] {
        let (part, gripper, s) = bundled_surface(name, nx, nt);
        let ax = s.axes;
        let opts = AnalyzeOptions {
            squeeze_samples: 0,
            ..Default::default()
        };
        let r = analyze(&s, &part, &gripper, &opts).unwrap();
        let esc = escape_levels(&s);
        let mut held = 0;
        for (k, b) in r.basins.iter().enumerate() {
            let members = std::iter::once(b.grid_min).chain(
                r.screened
                    .minima
                    .iter()
                    .filter(|m| m.same_as == Some(k))
                    .map(|m| m.grid_min),
            );
            for m in members {
                let e = esc[m.j * nx + m.i] as f64;
                assert!(
                    b.capture_level <= e,
                    "{name} #{k}: capture {} above the escape {e} of its copy at ({}, {})",
                    b.capture_level,
                    m.i,
                    m.j
                );
            }
            let fi = (b.min.x - ax.x_min()) / ax.dx();
            let fj = ((b.min.theta - ax.theta_0()) / ax.dtheta()).rem_euclid(nt as f64);
            let (i0, j0) = (fi.floor() as usize, fj.floor() as usize % nt);
            let level = b.capture_level as f32;
            let inside = [j0, (j0 + 1) % nt].iter().any(|&j| {
                [i0, i0 + 1].iter().any(|&i| {
                    let c = j * nx + i;
                    s.data[c] < level && flood(&s, c, level) == b.cage.cells
                })
            });
            assert!(
                b.narrow || inside,
                "{name} #{k}: not narrow, but its minimum is outside its cage ({} cells)",
                b.cage.cells
            );
            held += inside as usize;
        }
        assert!(held > 0, "{name}: no cage holds its minimum");
    }
}

/// The keyed grouping finds the group the plain scan of every founder finds: poses in a
/// cloud straddling theta's seam and bunched within the match distance, with every
/// candidate probing its buckets' neighbours, against one key for all.
#[test]
fn keyed_grouping_matches_the_scan_of_every_founder() {
    use formcage::analysis::minima_groups::{group, Candidate};
    use formcage::analysis::PoseG;
    let mut rng = crate::common::Rng(0x6709);
    let (rho, dist) = (10.0, 0.05);
    let tau = std::f64::consts::TAU;
    let n_turn = ((tau * rho / dist).floor() as i64).max(1);
    let cands: Vec<Candidate> = (0..600)
        .map(|k| {
            let theta = if k % 2 == 0 {
                rng.range(-0.01, 0.01)
            } else {
                rng.range(0.0, tau)
            };
            Candidate {
                exact: PoseG {
                    x: rng.range(-0.2, 0.2),
                    theta,
                    g: 1.0,
                },
                cage: k % 3,
                in_cage: k % 5 != 0,
                converged: k % 7 != 0,
                sharp: k % 11 == 0,
            }
        })
        .collect();
    let same = |a: &Candidate, b: &Candidate| {
        formcage::analysis::minima_groups::pose_dist(&a.exact, &b.exact, rho) <= dist
    };
    let bucket = |m: &PoseG| {
        let t = m.theta.rem_euclid(tau) / tau * n_turn as f64;
        (
            (m.x / dist).floor() as i64,
            (t.floor() as i64).clamp(0, n_turn - 1),
        )
    };
    let keyed = group(
        &cands,
        |c, probe, out: &mut Vec<(i64, i64)>| {
            let (bx, bt) = bucket(&c.exact);
            if !probe {
                out.push((bx, bt));
                return;
            }
            for dx in -1..=1 {
                for dt in -1..=1 {
                    out.push((bx + dx, (bt + dt).rem_euclid(n_turn)));
                }
            }
        },
        same,
    );
    let scan = group(&cands, |_, _, out: &mut Vec<u8>| out.push(0), same);
    assert_eq!(keyed, scan);
    assert!(
        scan.1 > 20 && scan.1 < 500,
        "{} groups: not a test of merging",
        scan.1
    );
}
