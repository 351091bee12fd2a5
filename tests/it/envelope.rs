//! The row profiles' upper envelope (eval::profile, built by divide and conquer) against
//! the reference's `top` on jagged, comb-shaped and random parts, point and disc fingers;
//! and the property that makes it fast: a slab holds few members even where a vertical
//! line crosses the part hundreds of times.

use crate::common::*;
use formcage::eval::{cpu, profile::UProfile, reference};
use formcage::model::shapes;
use formcage::{Gripper, Origin, Part, Stroke};

/// A comb: `teeth` thin teeth of height 1 on a base, so that turned by theta the teeth
/// overhang each other and caves open sideways (not star-shaped, unlike `star`).
fn comb(teeth: usize) -> Vec<[f64; 2]> {
    let w = 1.0 / teeth as f64;
    let mut v = vec![[0.0, -0.2], [1.0, -0.2]];
    for t in (0..teeth).rev() {
        let x0 = t as f64 * w;
        v.push([x0 + 0.8 * w, 0.0]);
        v.push([x0 + 0.6 * w, 1.0]);
        v.push([x0 + 0.3 * w, 1.0]);
        v.push([x0 + 0.2 * w, 0.0]);
    }
    v
}

fn random_star(seed: u64, n: usize) -> Vec<[f64; 2]> {
    star(&mut Rng(seed), n, 0.2, 10.0).vertices().to_vec()
}

/// The profile's value against reference::top at random u, at every vertex's x and just
/// inside and outside the ends of every vertex arc (vertex x +- r: there the top jumps, so
/// its value at the exact end is decided by rounding, here and in the reference alike);
/// returns the largest error relative to the part's size.
fn check_profile(poly: &[[f64; 2]], r: f64, seed: u64) -> f64 {
    let mut prof = UProfile::default();
    prof.build_top(poly, r);
    let lo = poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min) - r;
    let hi = poly.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max) + r;
    let size = hi - lo;
    let mut rng = Rng(seed);
    let mut us: Vec<f64> = (0..400)
        .map(|_| rng.range(lo - 0.05 * size, hi + 0.05 * size))
        .collect();
    for p in poly {
        us.push(p[0]);
        if r > 0.0 {
            for f in [1.0 - 1e-7, 1.0 + 1e-7] {
                us.extend([p[0] - f * r, p[0] + f * r]);
            }
        }
    }
    let mut worst = 0.0f64;
    for u in us {
        let want = reference::top(poly, u, r);
        let got = prof.value(u);
        if want.is_infinite() || got.is_infinite() {
            assert_eq!(want, got, "u = {u}: reference {want}, profile {got}");
        } else {
            worst = worst.max((want - got).abs() / size);
        }
    }
    worst
}

/// The part turned by theta about its own origin (the object at x = 0), as a row sees it.
fn turned(v: &[[f64; 2]], theta: f64) -> Vec<[f64; 2]> {
    let (s, c) = theta.sin_cos();
    v.iter()
        .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]])
        .collect()
}

#[test]
fn envelope_matches_reference_top_point_fingers() {
    let parts = [
        shapes::jagged_vertices(600, 40.0),
        shapes::regular_vertices(500, 40.0),
        comb(40),
        random_star(7, 300),
        random_star(8, 31),
    ];
    for (k, v) in parts.iter().enumerate() {
        for t in 0..24 {
            let th = std::f64::consts::PI / 12.0 * t as f64 + 0.01;
            let poly = turned(v, th);
            let e = check_profile(&poly, 0.0, 100 * k as u64 + t);
            assert!(e <= 1e-12, "part {k}, theta {th}: error {e:e} of the size");
        }
    }
}

#[test]
fn envelope_matches_reference_top_disc_fingers() {
    let parts = [
        (shapes::jagged_vertices(400, 40.0), 0.7),
        (shapes::jagged_vertices(400, 40.0), 6.0),
        (shapes::regular_vertices(300, 40.0), 2.5),
        (comb(25), 0.004),
        (comb(25), 0.03),
        (random_star(9, 200), 0.3),
        (random_star(10, 17), 2.0),
    ];
    for (k, (v, r)) in parts.iter().enumerate() {
        for t in 0..16 {
            let th = std::f64::consts::FRAC_PI_8 * t as f64 + 0.013;
            let poly = turned(v, th);
            let e = check_profile(&poly, *r, 1000 + 100 * k as u64 + t);
            // Arcs near their vertical tangents lose half their digits to sqrt in f64
            // (the reference's own formula); far below the surfaces' 1e-5 rule.
            assert!(
                e <= 1e-9,
                "part {k}, r {r}, theta {th}: error {e:e} of the size"
            );
        }
    }
}

/// Where a vertical line crosses the jagged part hundreds of times, a slab still holds a
/// handful of members (the pieces that cross inside it), not every piece spanning it: the
/// cost of a row does not grow with the crossings.
#[test]
fn jagged_slabs_hold_few_members() {
    let v = shapes::jagged_vertices(4000, 40.0);
    for r in [0.0, 0.2, 3.0] {
        for t in 0..6 {
            let th = 0.5 * t as f64 + 0.1;
            let mut prof = UProfile::default();
            prof.build_top(&turned(&v, th), r);
            let m = prof.max_members();
            assert!(m <= 3, "r {r}, theta {th}: a slab holds {m} members");
            assert!(m >= 1);
            // The envelope's slabs stay O(N) too (pieces, their ends and crossings).
            let slabs = prof.slab_count();
            assert!(slabs <= 4 * 8000, "r {r}: {slabs} slabs");
        }
    }
}

/// Disc fingers: the profile is the point-finger top swept by the disc, one capsule per
/// stretch of it, each slab one arc or one offset line. On a convex outline every stretch
/// is an edge whose offset and whose vertex arc both show: about twice the point top's
/// slabs. On a zig-zag outline the disc rests on the outer tips only, and the envelope
/// keeps their arcs and drops the rest: no more slabs than the point top's (one flank of
/// each tooth, the other hidden behind the next tooth).
/// The values match the reference throughout (the top and the mirrored outline's, which
/// is the bottom profile).
#[test]
fn disc_profiles_are_the_point_top_swept_by_the_disc() {
    let convex = shapes::regular_vertices(3000, 40.0);
    for t in 0..8 {
        let th = 0.37 * t as f64 + 0.05;
        let poly = turned(&convex, th);
        let mirrored: Vec<[f64; 2]> = poly.iter().map(|p| [p[0], -p[1]]).collect();
        for (side, outline, seed) in [("top", &poly, 7000), ("mirrored", &mirrored, 8000)] {
            let mut point = UProfile::default();
            point.build_top(outline, 0.0);
            for r in [0.01, 1.0, 15.0] {
                let mut prof = UProfile::default();
                prof.build_top(outline, r);
                assert_eq!(prof.max_members(), 1, "{side}, r {r}, theta {th}");
                let (ps, ds) = (point.slab_count(), prof.slab_count());
                assert!(
                    ds <= 2 * ps + 2 && ds >= ps,
                    "{side}, r {r}, theta {th}: {ds} disc slabs, {ps} point slabs"
                );
                let e = check_profile(outline, r, seed + t);
                assert!(
                    e <= 1e-9,
                    "{side}, r {r}, theta {th}: error {e:e} of the size"
                );
            }
        }
    }
    // The zig-zag outline's tips alternate between radii 40 and 28, 0.25 apart: a disc of
    // r = 0.7 touches the outer tips and nothing between them.
    let jagged = turned(&shapes::jagged_vertices(2000, 40.0), 0.3);
    let mut point = UProfile::default();
    point.build_top(&jagged, 0.0);
    let mut prof = UProfile::default();
    prof.build_top(&jagged, 0.7);
    let (ps, ds) = (point.slab_count(), prof.slab_count());
    assert!(ds <= ps + 2, "{ds} disc slabs against {ps} point slabs");
    assert_eq!(prof.max_members(), 1);
    assert!(check_profile(&jagged, 0.7, 9000) <= 1e-9);
}

/// An L-shaped part and a comb turned to exact multiples of a quarter turn: vertical
/// edges, so the point top jumps (at an overhang's tip and at each tooth), and the discs'
/// stretches end inside edges, under a higher vertex. Discs far smaller and far larger
/// than the features.
#[test]
fn disc_profiles_over_vertical_edges_and_jumps() {
    let ell = vec![
        [0.0, 0.0],
        [3.0, 0.0],
        [3.0, 0.5],
        [1.0, 0.5],
        [1.0, 2.0],
        [2.5, 2.0],
        [2.5, 2.4],
        [0.0, 2.4],
    ];
    for (name, v) in [("ell", ell), ("comb", comb(9))] {
        for q in 0..4 {
            let th = std::f64::consts::FRAC_PI_2 * q as f64;
            // (Turned exactly: a quarter turn's sin and cos in f64 are not 0 and 1.)
            let poly: Vec<[f64; 2]> = v
                .iter()
                .map(|p| match q {
                    0 => *p,
                    1 => [-p[1], p[0]],
                    2 => [-p[0], -p[1]],
                    _ => [p[1], -p[0]],
                })
                .collect();
            let mirrored: Vec<[f64; 2]> = poly.iter().map(|p| [p[0], -p[1]]).collect();
            for outline in [&poly, &mirrored] {
                for r in [1e-3, 0.05, 0.3, 1.7, 40.0] {
                    let e = check_profile(outline, r, 500 + q as u64);
                    assert!(e <= 1e-9, "{name}, theta {th}, r {r}: error {e:e}");
                }
            }
        }
    }
}

/// The whole fast path on jagged and comb parts against the reference (the surface rule of
/// the other comparisons: 1e-5 of the diameter), point and disc fingers.
#[test]
fn jagged_and_comb_surfaces_match_the_reference() {
    let parts = [
        Part::from_vertices(
            "jagged",
            "mm",
            &shapes::jagged_vertices(120, 40.0),
            Origin::Centroid,
        )
        .unwrap(),
        Part::from_vertices("comb", "mm", &comb(12), Origin::Centroid).unwrap(),
    ];
    for part in &parts {
        let s = part.radius();
        for r in [0.0, 0.03 * s] {
            let g = Gripper::new(
                [-0.3 * s, 0.4 * s, -0.5 * s, 0.2 * s],
                r,
                Stroke::new(0.0, 3.0 * s).unwrap(),
            )
            .unwrap();
            let axes = axes_for(part, &g, 53, 41);
            let surf = cpu::evaluate(part, &g, &axes);
            let bad = compare(part, &g, &surf);
            assert!(bad.is_empty(), "r {r}: {}", bad.join("\n"));
            assert!(surf.escape_cells() < surf.data.len());
        }
    }
}

/// A spiral band, `turns` turns of width 0.1 about the origin: its hull's pockets hold
/// whole turns, chains that reach past their lid's span under the neighbouring lids.
fn spiral(turns: f64, k: usize) -> Vec<[f64; 2]> {
    let at = |t: usize, dr: f64| {
        let a = std::f64::consts::TAU * turns * t as f64 / k as f64;
        let r = 1.0 + 0.15 * a - dr;
        [r * a.cos(), r * a.sin()]
    };
    let mut v: Vec<[f64; 2]> = (0..=k).map(|t| at(t, 0.0)).collect();
    v.extend((0..=k).rev().map(|t| at(t, 0.1)));
    v
}

/// Parts whose rows the pocket-by-pocket envelope is checked on, counter-clockwise as
/// stored: convex, zig-zag, comb, random stars, spirals, and a square with vertices on its
/// edges (collinear with the hull's lids).
fn pocket_parts() -> Vec<(String, Vec<[f64; 2]>)> {
    let mut square = Vec::new();
    for k in 0..4 {
        let (a, b) = (
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]][k],
            [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]][k],
        );
        for t in 0..5 {
            let s = [0.0, 0.1, 0.45, 0.5, 0.9][t];
            square.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
        }
    }
    let raw = vec![
        ("regular-60".to_string(), shapes::regular_vertices(60, 5.0)),
        ("jagged-400".to_string(), shapes::jagged_vertices(400, 5.0)),
        ("comb-25".to_string(), comb(25)),
        ("star-200".to_string(), random_star(21, 200)),
        ("star-31".to_string(), random_star(22, 31)),
        ("spiral-2".to_string(), spiral(2.0, 300)),
        ("spiral-3.4".to_string(), spiral(3.4, 500)),
        ("square".to_string(), square),
    ];
    raw.into_iter()
        .map(|(name, v)| {
            let p = Part::from_vertices(&name, "mm", &v, Origin::File).expect("a simple part");
            (name, p.vertices().to_vec())
        })
        .collect()
}

/// The hull's vertices (`hull_indices`) enclose every vertex, turn left at each, and come
/// in the boundary's order (so the rows can walk the pockets along it).
#[test]
fn hull_indices_are_the_hull_in_boundary_order() {
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let p = |q: [f64; 2]| robust::Coord { x: q[0], y: q[1] };
        robust::orient2d(p(a), p(b), p(c))
    };
    for (name, v) in pocket_parts() {
        let h = formcage::model::polygon::hull_indices(&v);
        assert!(h.len() >= 3, "{name}");
        assert!(h.windows(2).all(|w| w[0] < w[1]), "{name}: {h:?}");
        for k in 0..h.len() {
            let (a, b, c) = (v[h[k]], v[h[(k + 1) % h.len()]], v[h[(k + 2) % h.len()]]);
            assert!(
                orient(a, b, c) > 0.0,
                "{name}: no strict turn at hull vertex {}",
                h[(k + 1) % h.len()]
            );
            for (i, &q) in v.iter().enumerate() {
                assert!(
                    orient(a, b, q) >= 0.0,
                    "{name}: vertex {i} outside hull edge {k}"
                );
            }
        }
    }
    // The square's hull is its four corners, not the vertices on its edges.
    let square = &pocket_parts()[7].1;
    let h = formcage::model::polygon::hull_indices(square);
    assert_eq!(h.len(), 4, "{h:?}");
}

/// The rows' point-finger envelope built pocket by pocket on the hull (`build_top_hull`)
/// is the whole boundary's (`build_top_turning`): the same number of slabs and bit for
/// bit the same value at every vertex's x, between each two neighbouring ones and at
/// random u, turned to 24 angles, for the top (counter-clockwise) and for the bottom
/// (mirrored, clockwise).
#[test]
fn hull_pockets_give_the_whole_boundary_envelope() {
    use formcage::eval::profile::Turning;
    let mut rng = Rng(77);
    for (name, v) in pocket_parts() {
        let hull: Vec<u32> = formcage::model::polygon::hull_indices(&v)
            .into_iter()
            .map(|k| k as u32)
            .collect();
        for t in 0..24 {
            let th = std::f64::consts::TAU * t as f64 / 24.0 + 0.021 * (t % 3) as f64;
            let rot = turned(&v, th);
            let mir: Vec<[f64; 2]> = rot.iter().map(|q| [q[0], -q[1]]).collect();
            for (poly, turning) in [(&rot, Turning::Ccw), (&mir, Turning::Cw)] {
                let (mut whole, mut pockets) = (UProfile::default(), UProfile::default());
                whole.build_top_turning(poly, 0.0, Some(turning));
                pockets.build_top_hull(poly, &hull, turning);
                let at = format!("{name}, theta {th}, {turning:?}");
                assert_eq!(whole.slab_count(), pockets.slab_count(), "{at}: slabs");
                let mut us: Vec<f64> = poly.iter().map(|q| q[0]).collect();
                us.sort_by(f64::total_cmp);
                let mids: Vec<f64> = us.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
                let (lo, hi) = (us[0], us[us.len() - 1]);
                let random: Vec<f64> = (0..200).map(|_| rng.range(lo, hi)).collect();
                for &u in us.iter().chain(&mids).chain(&random) {
                    let (a, b) = (whole.value(u), pockets.value(u));
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "{at}: u {u}: whole {a}, pockets {b}"
                    );
                }
            }
        }
    }
}

/// `diameter` (all pairs up to 64 points, the hull's pairs up to 1024 hull vertices, then
/// rotating calipers) is bit for bit the largest distance over every pair of vertices.
#[test]
fn diameter_is_the_farthest_pair_bit_for_bit() {
    let brute = |v: &[[f64; 2]]| {
        let mut m: f64 = 0.0;
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                m = m.max((v[i][0] - v[j][0]).powi(2) + (v[i][1] - v[j][1]).powi(2));
            }
        }
        m.sqrt()
    };
    let mut rng = Rng(5);
    let mut parts: Vec<(String, Vec<[f64; 2]>)> = pocket_parts();
    for n in [3000, 4096, 6001] {
        parts.push((format!("regular-{n}"), shapes::regular_vertices(n, 7.0)));
    }
    parts.push(("jagged-5000".into(), shapes::jagged_vertices(5000, 3.0)));
    for k in 0..6 {
        let n = [70, 500, 1500, 2500, 3000, 4000][k];
        let rmin = [0.2, 0.9, 0.99, 0.999, 1.0, 1.0][k];
        let off = [rng.range(-50.0, 50.0), rng.range(-50.0, 50.0)];
        let p = star(&mut rng, n, rmin, 10.0);
        let v: Vec<[f64; 2]> = p
            .vertices()
            .iter()
            .map(|q| [q[0] + off[0], q[1] + off[1]])
            .collect();
        parts.push((format!("star-{n}-{rmin}"), v));
    }
    for (name, v) in parts {
        let (want, got) = (brute(&v), formcage::model::polygon::diameter(&v));
        assert_eq!(
            want.to_bits(),
            got.to_bits(),
            "{name}: every pair {want}, diameter {got}"
        );
    }
}
