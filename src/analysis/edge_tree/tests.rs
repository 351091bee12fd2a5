use super::*;

/// A +0 / -0 tie between two edges is resolved in the reference's order: the query
/// falls back and gives the reference's bits, whichever zero that is.
#[test]
fn signed_zero_ties_follow_the_reference() {
    let vals = [-1.0, -0.0, 0.0, 1.0];
    let mut fallbacks = 0;
    let mut checked = 0;
    // Triangles and quadrilaterals with coordinates in {-1, -0, 0, 1}, at poses and
    // finger lines through their vertices, where two edges meet the line at height 0.
    for code in 0..4usize.pow(8) {
        let p: Vec<[f64; 2]> = (0..4)
            .map(|k| [vals[(code >> (4 * k)) & 3], vals[(code >> (4 * k + 2)) & 3]])
            .collect();
        for n in [3, 4] {
            let v = &p[..n];
            let tree = EdgeTree::new(v);
            for theta in [0.0f64, -0.0] {
                let (s, c) = theta.sin_cos();
                for x in [0.0, -0.0] {
                    for f in [-1.0, -0.0, 0.0, 1.0] {
                        for flip in [false, true] {
                            let mut cost = Cost::default();
                            let got = tree.top(s, c, x, f, 0.0, flip, &mut cost);
                            let poly: Vec<[f64; 2]> = reference_place(v, x, theta)
                                .into_iter()
                                .map(|q| if flip { [q[0], -q[1]] } else { q })
                                .collect();
                            let want = reference::top(&poly, f, 0.0);
                            assert_eq!(got.to_bits(), want.to_bits(), "{v:?} {x} {theta} {f}");
                            fallbacks += cost.fallbacks;
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 0);
    assert!(fallbacks > 0, "no +0/-0 tie met: the fallback is untested");
}

/// The same ties met through a window's candidates: the same fallback, the same bits.
#[test]
fn signed_zero_ties_follow_the_reference_in_windows() {
    let vals = [-1.0, -0.0, 0.0, 1.0];
    let mut fallbacks = 0;
    let mut windowed = 0;
    for code in 0..4usize.pow(8) {
        let p: Vec<[f64; 2]> = (0..4)
            .map(|k| [vals[(code >> (4 * k)) & 3], vals[(code >> (4 * k + 2)) & 3]])
            .collect();
        for n in [3, 4] {
            let v = &p[..n];
            let tree = EdgeTree::new(v);
            for f in [-1.0, -0.0, 0.0, 1.0] {
                for flip in [false, true] {
                    // A window about pose (0, 0) reaching 1e-3 in x and theta.
                    let mut cands = Candidates::default();
                    let mut cost = Cost::default();
                    let m = 1e-3 + tree.radius() * 1e-3;
                    if !tree.window(0.0, 1.0, 0.0, m, f, 0.0, flip, 64, &mut cands, &mut cost) {
                        continue;
                    }
                    for theta in [0.0f64, -0.0, 1e-3, -1e-3] {
                        let (s, c) = theta.sin_cos();
                        for x in [0.0f64, -0.0, 1e-3, -1e-3] {
                            let mq = x.abs() + tree.radius() * theta.abs();
                            let mut cost = Cost::default();
                            let got = tree.top_among(&cands, mq, s, c, x, f, 0.0, flip, &mut cost);
                            let poly: Vec<[f64; 2]> = reference_place(v, x, theta)
                                .into_iter()
                                .map(|q| if flip { [q[0], -q[1]] } else { q })
                                .collect();
                            let want = reference::top(&poly, f, 0.0);
                            assert_eq!(got.to_bits(), want.to_bits(), "{v:?} {x} {theta} {f}");
                            fallbacks += cost.fallbacks;
                            windowed += cost.windowed;
                        }
                    }
                }
            }
        }
    }
    assert!(windowed > 0);
    assert!(
        fallbacks > 0,
        "no +0/-0 tie met in a window: the fallback is untested"
    );
}

fn reference_place(v: &[[f64; 2]], x: f64, theta: f64) -> Vec<[f64; 2]> {
    let (s, c) = theta.sin_cos();
    v.iter()
        .map(|p| [c * p[0] - s * p[1] + x, s * p[0] + c * p[1]])
        .collect()
}
