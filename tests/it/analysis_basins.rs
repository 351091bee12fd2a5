//! The sweep against brute force: capture levels by an independent minimax search, funnel
//! levels by slicing, local minima counts, plateaus, the theta wrap, cages and outlines,
//! and the stepped Algorithm 2 within dv of the exact level.

use std::collections::{BinaryHeap, VecDeque};

use crate::common::{axes_for, random_case, Rng};
use formcage::analysis::basins::{cages, outline, stepped_capture, sweep};
use formcage::eval::cpu;
use formcage::{GridAxes, Surface};

fn surf(nx: usize, nt: usize, f: impl Fn(usize, usize) -> f32) -> Surface {
    let axes = GridAxes::new(-1.0, 1.0, nx, nt).unwrap();
    let mut data = Vec::new();
    for j in 0..nt {
        for i in 0..nx {
            data.push(f(i, j));
        }
    }
    Surface { axes, data }
}

fn nbrs(s: &Surface, c: usize) -> Vec<Option<usize>> {
    // None: a border column (escape).
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let (i, j) = (c % nx, c / nx);
    let mut out = Vec::new();
    for dj in [nt - 1, 0, 1] {
        for di in [-1i64, 0, 1] {
            let jj = (j + dj) % nt;
            let ii = i as i64 + di;
            if (dj == 0 && di == 0) || (nt < 3 && dj != 0 && jj == j) {
                continue;
            }
            if ii <= 0 || ii >= nx as i64 - 1 {
                out.push(None);
            } else {
                out.push(Some(jj * nx + ii as usize));
            }
        }
    }
    out
}

/// Least over paths from c to escape of the highest finite G on the path (a minimax
/// Dijkstra), independent of the sweep.
fn minimax_to_escape(s: &Surface, c: usize) -> f32 {
    let mut best = vec![f32::INFINITY; s.data.len()];
    let mut heap = BinaryHeap::new();
    let key = |v: f32| std::cmp::Reverse(v.to_bits()); // non-negative values: bits order
    best[c] = s.data[c];
    heap.push((key(s.data[c]), c));
    while let Some((std::cmp::Reverse(b), c)) = heap.pop() {
        let lvl = f32::from_bits(b);
        if lvl > best[c] {
            continue;
        }
        for n in nbrs(s, c) {
            match n {
                None => return lvl,
                Some(n) if !s.data[n].is_finite() => return lvl,
                Some(n) => {
                    let v = lvl.max(s.data[n]);
                    if v < best[n] {
                        best[n] = v;
                        heap.push((key(v), n));
                    }
                }
            }
        }
    }
    f32::INFINITY
}

/// Component of {G <= v} holding c (flood); whether it touches escape.
fn comp(s: &Surface, c: usize, v: f32, strict: bool) -> (Vec<bool>, bool) {
    let mut m = vec![false; s.data.len()];
    let mut q = VecDeque::from([c]);
    m[c] = true;
    let mut esc = false;
    while let Some(c) = q.pop_front() {
        for n in nbrs(s, c) {
            match n {
                None => esc = true,
                Some(n) if !s.data[n].is_finite() => esc = true,
                Some(n) => {
                    let inside = if strict {
                        s.data[n] < v
                    } else {
                        s.data[n] <= v
                    };
                    if !m[n] && inside {
                        m[n] = true;
                        q.push_back(n);
                    }
                }
            }
        }
    }
    (m, esc)
}

fn random_field(rng: &mut Rng, nx: usize, nt: usize, levels: f64, holes: f64) -> Surface {
    let mut s = surf(nx, nt, |_, _| 0.0);
    for v in s.data.iter_mut() {
        *v = if rng.f64() < holes {
            f32::INFINITY
        } else {
            ((rng.f64() * levels).floor() / levels) as f32
        };
    }
    s
}

#[test]
fn capture_and_funnel_levels_match_brute_force_on_random_fields() {
    let mut rng = Rng(3);
    let mut checked = 0;
    for t in 0..60 {
        let (nx, nt) = (3 + t % 17, 1 + (t * 7) % 13);
        // Coarse levels give plateaus and ties; a few escape holes.
        let levels = if t % 3 == 0 { 4.0 } else { 1e6 };
        let s = random_field(&mut rng, nx, nt, levels, 0.05);
        let tol = if t % 2 == 0 { 0.0 } else { 0.05 };
        let sw = sweep(&s, tol);
        for b in &sw.basins {
            let c = b.j * nx + b.i;
            assert_eq!(s.data[c], b.min);
            assert_eq!(minimax_to_escape(&s, c), b.capture, "t {t} basin {b:?}");
            assert!(b.capture - b.min > tol as f32);
            assert!(b.funnel <= b.capture && b.funnel - b.min > tol as f32);
            // No neighbour is lower than a basin's minimum.
            for n in nbrs(&s, c).into_iter().flatten() {
                assert!(
                    s.data[n].partial_cmp(&b.min) != Some(std::cmp::Ordering::Less),
                    "t {t}: basin {b:?} is not a local minimum"
                );
            }
            // Funnel: below it the component holds no other basin's minimum and does not
            // escape; at it, it does one or the other.
            let (below, esc_below) = comp(&s, c, b.funnel, true);
            assert!(!esc_below);
            let others: Vec<usize> = sw
                .basins
                .iter()
                .filter(|o| *o != b)
                .map(|o| o.j * nx + o.i)
                .collect();
            assert!(
                others
                    .iter()
                    .all(|&o| !below[o] || s.data[o] == b.min && o > c),
                "t {t} {b:?}"
            );
            let (at, esc_at) = comp(&s, c, b.funnel, false);
            assert!(esc_at || others.iter().any(|&o| at[o]), "t {t} {b:?}");
            checked += 1;
        }
        // With tol = 0 and distinct values, every strict local minimum away from escape is a
        // basin.
        let mut sorted: Vec<f32> = s.data.iter().copied().filter(|v| v.is_finite()).collect();
        sorted.sort_by(f32::total_cmp);
        let distinct = sorted.windows(2).all(|w| w[0] < w[1]);
        if tol == 0.0 && distinct {
            let strict_minima = (0..s.data.len())
                .filter(|&c| {
                    let i = c % nx;
                    i > 0
                        && i < nx - 1
                        && s.data[c].is_finite()
                        && nbrs(&s, c).into_iter().all(|n| {
                            n.is_some_and(|n| s.data[n].is_finite() && s.data[n] > s.data[c])
                        })
                })
                .count();
            assert_eq!(strict_minima, sw.basins.len(), "t {t}");
        }
    }
    assert!(checked > 40, "{checked}");
}

#[test]
fn a_plateau_is_one_basin_and_two_bowls_are_two() {
    // An L-shaped plateau at 0 inside a bowl, the bowl's rim at 5.
    let s = surf(12, 10, |i, j| {
        if (3..=7).contains(&i) && j == 4 || i == 3 && (4..=7).contains(&j) {
            0.0
        } else if (2..=8).contains(&i) && (2..=8).contains(&j) {
            2.0
        } else {
            5.0
        }
    });
    let sw = sweep(&s, 1e-6);
    assert_eq!(sw.basins.len(), 1, "{:?}", sw.basins);
    // The way out crosses the rim.
    assert_eq!(sw.basins[0].capture, 5.0);
    assert_eq!(sw.basins[0].funnel, 5.0);
    assert_eq!(sw.basins[0].min, 0.0);
    assert_eq!((sw.basins[0].i, sw.basins[0].j), (3, 4));
    // Two equal plateaus in two bowls separated by a wall at 3: two basins, capture 2
    // (their rims reach the border at 2) and one funnel each.
    let s = surf(14, 6, |i, _| match i {
        3 | 10 => 0.0,
        7 => 3.0,
        _ => 2.0,
    });
    let sw = sweep(&s, 1e-6);
    assert_eq!(sw.basins.len(), 2, "{:?}", sw.basins);
    assert!(sw
        .basins
        .iter()
        .all(|b| b.capture == 2.0 && b.border_escape));
}

#[test]
fn shallow_basin_keeps_the_capture_of_the_merged_component() {
    // Two pits in one bowl: -1 and -0.5, a saddle at 0 between them, rim at 1.
    let s = surf(11, 5, |i, _| match i {
        3 => -1.0,
        7 => -0.5,
        5 => 0.0,
        1 | 9 => 1.0,
        _ => -0.2,
    });
    let sw = sweep(&s, 1e-3);
    assert_eq!(sw.basins.len(), 2);
    let (deep, shallow) = (&sw.basins[0], &sw.basins[1]);
    assert_eq!((deep.min, shallow.min), (-1.0, -0.5));
    assert_eq!(deep.capture, 1.0);
    assert_eq!(shallow.capture, 1.0);
    assert_eq!(deep.funnel, 0.0);
    assert_eq!(shallow.funnel, 0.0);
    assert!(deep.border_escape);
    // The persistence tolerance drops the shallow one when its funnel depth is below it.
    let sw = sweep(&s, 0.6);
    assert_eq!(sw.basins.len(), 1);
    assert_eq!(sw.dropped, 1);
}

#[test]
fn theta_wraps_and_x_does_not() {
    // A bowl centred on row 0: it must be found whole across the wrap.
    let (nx, nt) = (21, 24);
    let s = surf(nx, nt, |i, j| {
        let dj = (j.min(nt - j)) as f32;
        let di = (i as f32 - 10.0).abs();
        if di >= 8.0 || dj >= 6.0 {
            f32::INFINITY
        } else {
            di * di + dj * dj
        }
    });
    let sw = sweep(&s, 1e-6);
    assert_eq!(sw.basins.len(), 1);
    let b = &sw.basins[0];
    assert_eq!((b.i, b.j), (10, 0));
    assert!(!b.border_escape);
    assert_eq!(minimax_to_escape(&s, 10), b.capture);
    let (cs, which) = cages(&s, &sw.basins);
    let cage = &cs[which[0]];
    assert!(
        cage.j_start + cage.j_len > nt,
        "the cage crosses the wrap: {cage:?}"
    );
    let (m, _) = comp(&s, 10, b.capture, true);
    assert_eq!(cage.cells.len(), m.iter().filter(|&&x| x).count());
    let lines = outline(&s, cage);
    assert!(lines.len() >= 2, "split at the wrap: {lines:?}");
    let dth = s.axes.dtheta();
    for l in &lines {
        for w in l.windows(2) {
            assert!(
                (w[1][1] - w[0][1]).abs() <= 1.01 * dth
                    && (w[1][0] - w[0][0]).abs() <= 1.01 * s.axes.dx()
            );
        }
    }
}

#[test]
fn cages_and_stepped_algorithm_on_real_surfaces() {
    let mut rng = Rng(21);
    let mut n = 0;
    for t in 0..12 {
        let (p, g) = random_case(
            &mut rng,
            6 + t,
            if t % 2 == 0 { 1.0 } else { 0.5 },
            1.0,
            0.0,
        );
        let s = cpu::evaluate(&p, &g, &axes_for(&p, &g, 90, 100));
        let sw = sweep(&s, 1e-4 * p.diameter());
        let (cs, which) = cages(&s, &sw.basins);
        for (b, &k) in sw.basins.iter().zip(&which) {
            let c = b.j * s.axes.nx() + b.i;
            assert_eq!(minimax_to_escape(&s, c), b.capture);
            let cage = &cs[k];
            let (m, esc) = comp(&s, c, b.capture, true);
            assert!(!esc);
            assert_eq!(cage.cells.len(), m.iter().filter(|&&x| x).count());
            assert!(cage.cells.iter().all(|&q| m[q as usize]));
            // Just above the capture level the region reaches escape: a pose there can leave.
            let (_, esc_at) = comp(&s, c, b.capture, false);
            assert!(esc_at);
            // A closed outline when the cage does not cross the wrap.
            let lines = outline(&s, cage);
            assert!(!lines.is_empty());
            if cage.j_start > 0 && cage.j_start + cage.j_len < s.axes.ntheta() {
                assert!(lines.iter().all(|l| l.first() == l.last()), "{lines:?}");
            }
            // 1e-12 would be ~1e13 levels one at a time; empty levels are skipped, so it
            // costs what a coarse step costs, and lands within dv of the capture level.
            for dv in [1e-12, 1e-3, 1e-2, 0.05] {
                let (level, cells, steps) = stepped_capture(&s, b.i, b.j, dv);
                let cap = b.capture as f64;
                assert!(
                    level < cap + 1e-6 && level >= cap - dv - 1e-6,
                    "dv {dv}: {level} vs {cap}"
                );
                assert!(cells >= 1 && cells <= cage.cells.len() + 1000);
                assert!(dv < 1e-6 || steps < 100_000);
            }
            n += 1;
        }
    }
    assert!(n >= 10, "{n}");
}
