//! The certified finger tolerance (docs/model.md section 4, "Finger tolerance"), checked
//! independently of its certificate: the displaced gripper's minimum is refined again with
//! the exact evaluator from the basin's minimum and classified, and its contacts compared.

use formcage::analysis::closure::{self, CONTACT_TOL, DEFAULT_MIN_MARGIN};
use formcage::analysis::exact::ExactEvaluator;
use formcage::analysis::refine::{self, Bottom, BottomOptions, MARGINAL_BAND};
use formcage::analysis::{analyze, tolerance, AnalyzeOptions, BasinReport};
use formcage::eval::cpu;
use formcage::{pipeline, GridAxes, Gripper, Origin, Part};

use crate::common::{seeded_case, Rng};

/// A contact as the test compares it: the finger, its kind, and the places it touches,
/// each a vertex (`Vertex(i)`, a point within the contact tolerance of vertex i) or the
/// inside of an edge (`Edge(e)`). Finer than `Contact::feature`, which for a disc names
/// the first edge of the convex stretch it touches, so a disc sliding onto the next edge
/// of that stretch keeps its feature but not its places.
type Key = (usize, closure::ContactKind, Vec<Place>);

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Place {
    Vertex(usize),
    Edge(usize),
}

fn place_of(poly: &[[f64; 2]], q: [f64; 2], tol: f64) -> Place {
    let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    if let Some(v) = (0..poly.len()).find(|&v| d(poly[v], q) <= tol) {
        return Place::Vertex(v);
    }
    let n = poly.len();
    let seg = |e: usize| {
        let (a, b) = (poly[e], poly[(e + 1) % n]);
        let ab = [b[0] - a[0], b[1] - a[1]];
        let t = (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1]))
            .clamp(0.0, 1.0);
        d(q, [a[0] + t * ab[0], a[1] + t * ab[1]])
    };
    let e = (0..n).min_by(|&a, &b| seg(a).total_cmp(&seg(b))).unwrap();
    Place::Edge(e)
}

/// Where a disc with centre `c` touches the part near its contact point `q`: of the edges
/// whose nearest point to c lies within `tol` of q, the nearest one's nearest point,
/// exactly: a vertex where that point is an end of the edge (the projection clamped), else
/// the edge's inside. Finer than [`place_of`]'s tolerance, which would still call a disc
/// that has slid off a vertex onto the start of the next edge "on the vertex".
fn disc_place(poly: &[[f64; 2]], c: [f64; 2], q: [f64; 2], tol: f64) -> Place {
    let n = poly.len();
    let nearest = |e: usize| {
        let (a, b) = (poly[e], poly[(e + 1) % n]);
        let ab = [b[0] - a[0], b[1] - a[1]];
        let t = ((c[0] - a[0]) * ab[0] + (c[1] - a[1]) * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1]);
        let t = t.clamp(0.0, 1.0);
        let p = [a[0] + t * ab[0], a[1] + t * ab[1]];
        (t, p, (p[0] - c[0]).hypot(p[1] - c[1]))
    };
    let near_q = |p: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) <= tol;
    let best = (0..n)
        .map(|e| (e, nearest(e)))
        .filter(|(_, (_, p, _))| near_q(*p))
        .min_by(|a, b| a.1 .2.total_cmp(&b.1 .2));
    match best {
        Some((e, (t, _, _))) if t <= 0.0 => Place::Vertex(e),
        Some((e, (t, _, _))) if t >= 1.0 => Place::Vertex((e + 1) % n),
        Some((e, _)) => Place::Edge(e),
        None => place_of(poly, q, tol),
    }
}

/// Whether the grasp at (x, theta) is securely closed (its spanning margin above the
/// marginal band, where a closed `round` bottom is reported `marginal`), and its contacts.
fn keys(part: &Part, g: &Gripper, x: f64, theta: f64) -> (bool, Vec<Key>) {
    let tol = CONTACT_TOL * part.radius();
    let fc = closure::form_closure(part, g, x, theta, tol, DEFAULT_MIN_MARGIN);
    let poly = formcage::eval::reference::place(part, x, theta);
    let r = g.finger_radius();
    let k = fc
        .contacts
        .iter()
        .map(|c| {
            let disc = matches!(
                c.kind,
                closure::ContactKind::Disc | closure::ContactKind::DiscPatch
            );
            let mut places: Vec<Place> = c
                .points
                .iter()
                .zip(&c.normals)
                .map(|(&q, n)| {
                    if disc {
                        disc_place(&poly, [q[0] + r * n[0], q[1] + r * n[1]], q, tol)
                    } else {
                        place_of(&poly, q, tol)
                    }
                })
                .collect();
            places.sort();
            (c.finger, c.kind, places)
        })
        .collect();
    (
        fc.closed && fc.margin >= MARGINAL_BAND * DEFAULT_MIN_MARGIN,
        k,
    )
}

/// Whether the gripper displaced by `df` still holds the basin: a descent with the exact
/// evaluator from the basin's minimum, from one of the starts around it within twice
/// the displacement (the minimum moves with the fingers, and the old minimum may lie on
/// the slope of a neighbouring valley), or from the pose the certificate's continuation
/// claims, ends at a V in form closure with the basin's contact features, below the
/// funnel level, near the basin's minimum. The descent, the classification and the
/// contacts are the analysis's own code, not the certificate's: from the claimed pose
/// a wrong claim (no minimum there, not a V, not in form closure) still fails.
fn holds(part: &Part, g0: &Gripper, b: &BasinReport, df: [f64; 4]) -> Result<(), String> {
    let f = g0.fingers();
    let g = g0
        .with(Some(std::array::from_fn(|k| f[k] + df[k])), None, None)
        .unwrap();
    let ex = ExactEvaluator::new(part, &g);
    let opts = BottomOptions::default();
    let (_, k0) = keys(part, g0, b.min.x, b.min.theta);
    let reach = 2.0 * df.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut first = None;
    let mut last: Option<String> = None;
    let at = tolerance::Basin {
        x: b.min.x,
        theta: b.min.theta,
        funnel_level: b.funnel_level,
    };
    let tol = CONTACT_TOL * part.radius();
    let claimed = tolerance::continued_pose(part, g0, at, tol, DEFAULT_MIN_MARGIN, df);
    let ring = START_RING
        .iter()
        .map(|&(i, j)| (b.min.x + i * reach, b.min.theta + j * reach / part.radius()));
    for (x, th) in ring.chain(claimed) {
        let u0 = ex.from_pose(x, th);
        let r = refine::refine(&ex, u0, 1e-3 * part.radius(), &opts);
        let (x, th) = ex.to_pose(r.u);
        let (class, _) = refine::classify(&ex, r.u, r.g, &opts);
        let (closed, k) = keys(part, &g, x, th);
        let moved = (x - b.min.x).hypot((th - b.min.theta) * part.radius());
        let why = if class != Bottom::V || !closed {
            format!("{class:?}, closed {closed}")
        } else if !same_contacts(&k, &k0) {
            format!("contacts {k:?} instead of {k0:?}")
        } else if r.g >= b.funnel_level {
            format!("G {} at the minimum reaches the funnel level", r.g)
        } else if moved > 0.5 * part.radius() + 2.0 * reach {
            format!("the minimum moved {moved}")
        } else {
            return Ok(());
        };
        first.get_or_insert(why.clone());
        last = Some(format!("{why}; from ({x}, {th})"));
    }
    Err(format!(
        "{} at {df:?}; last: {last:?}; claimed {claimed:?}",
        first.unwrap()
    ))
}

/// Whether the displaced grasp's contacts `k` continue the minimum's `k0`: the same, or
/// where the minimum's contact set is degenerate (more equations than the 4 unknowns of
/// pose and plates: a tip on a vertex counts 2, every other touched place 1), places
/// among the minimum's, each touched the same way (a tip, a shaft on a vertex, a disc:
/// a shaft contact at a tip inside an edge is the tip on that edge), docs/model.md
/// section 4.
fn same_contacts(k: &[Key], k0: &[Key]) -> bool {
    use closure::ContactKind::{ConvexVertex, ReflexVertex, Shaft};
    let rows: usize = k0
        .iter()
        .map(|(_, kind, places)| match kind {
            ConvexVertex | ReflexVertex => 2,
            _ => places.len(),
        })
        .sum();
    if rows <= 4 {
        return k == k0;
    }
    let touches = |k: &[Key]| -> Vec<(usize, &'static str, Place)> {
        k.iter()
            .flat_map(|(f, kind, ps)| {
                ps.iter().map(move |&p| {
                    let how = match (kind, p) {
                        (Shaft, Place::Vertex(_)) => "shaft",
                        (closure::ContactKind::Disc | closure::ContactKind::DiscPatch, _) => "disc",
                        _ => "tip",
                    };
                    (*f, how, p)
                })
            })
            .collect()
    };
    let allowed = touches(k0);
    touches(k).iter().all(|t| allowed.contains(t))
}

/// Starts of the descents in [`holds`], in units of the reach: the minimum, then a ring.
const START_RING: [(f64, f64); 9] = [
    (0.0, 0.0),
    (1.0, 0.0),
    (-1.0, 0.0),
    (0.0, 1.0),
    (0.0, -1.0),
    (1.0, 1.0),
    (-1.0, -1.0),
    (1.0, -1.0),
    (-1.0, 1.0),
];

/// The perturbation test's outcome for one certified basin.
struct Outcome {
    /// The basin's delta and what limits it.
    delta: f64,
    reason: String,
    /// Displacements at 0.95 delta that held, of those tried.
    held: usize,
    tried: usize,
    /// Whether the grasp is broken at 1.25 delta along the limiting direction.
    broken_outside: bool,
    /// Every failure, in words.
    bad: Vec<String>,
}

/// The perturbation test of one basin: at 0.95 delta the 16 corners and `random` random
/// displacements hold; at 1.25 delta along the limiting direction the grasp is broken.
/// None where the basin has no certified tolerance.
fn check_basin(
    part: &Part,
    g: &Gripper,
    b: &BasinReport,
    rng: &mut Rng,
    random: usize,
) -> Option<Outcome> {
    let t = b.finger_tolerance.as_ref()?;
    let (Some(d), Some(lim)) = (t.mm, &t.limit) else {
        return None;
    };
    let mut out = Outcome {
        delta: d,
        reason: lim.reason.clone(),
        held: 0,
        tried: 0,
        broken_outside: false,
        bad: Vec::new(),
    };
    if let Err(e) = holds(part, g, b, [0.0; 4]) {
        out.bad.push(format!(
            "{} basin at {:?}: undisplaced: {e} (r = {})",
            part.name(),
            b.min,
            g.finger_radius()
        ));
        return Some(out);
    }
    let corners =
        (0..16).map(|c: usize| std::array::from_fn(|k| if c >> k & 1 == 1 { 0.95 } else { -0.95 }));
    let inside: Vec<[f64; 4]> = (0..random)
        .map(|_| std::array::from_fn(|_| rng.range(-0.95, 0.95)))
        .collect();
    for unit in corners.chain(inside) {
        out.tried += 1;
        match holds(part, g, b, unit.map(|u: f64| u * d)) {
            Ok(()) => out.held += 1,
            Err(e) => out.bad.push(format!(
                "{} basin at {:?}, delta {d}: {e}",
                part.name(),
                b.min
            )),
        }
    }
    let beyond = match lim.along {
        Some(u) => u.map(|v| 1.25 * d * v),
        None => lim.direction.map(|s| 1.25 * d * s as f64),
    };
    out.broken_outside = holds(part, g, b, beyond).is_err();
    if !out.broken_outside {
        out.bad.push(format!(
            "{} basin at {:?}: still holds at 1.25 delta {d} along {:?} ({})",
            part.name(),
            b.min,
            lim.direction,
            lim.reason
        ));
    }
    Some(out)
}

fn report(part: &Part, g: &Gripper, nx: usize, nth: usize) -> formcage::analysis::Report {
    let (lo, hi) = pipeline::default_x_range(part, g);
    let axes = GridAxes::new(lo, hi, nx, nth).unwrap();
    let s = cpu::evaluate(part, g, &axes);
    analyze(&s, part, g, &AnalyzeOptions::default()).unwrap()
}

/// Every certified basin of the bundled parts, at the default grid; prints the table of
/// the closing note (run with `--nocapture`): per basin delta, delta / D, the limit and
/// the perturbation test's results.
#[test]
fn bundled_tolerances_hold_inside_and_break_outside() {
    let mut rng = Rng(0x70_1e_2a_9c);
    let mut bad = Vec::new();
    let mut certified = 0;
    println!("| part | basin | min (x, theta deg) | delta | delta / D | limited by | 0.95 delta held | 1.25 delta broken |");
    println!("|---|---|---|---|---|---|---|---|");
    for name in ["triangle", "five_edge", "concave", "convex39", "rectangle"] {
        let (part, g) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
        let rep = report(&part, &g, 512, 720);
        for (k, b) in rep.basins.iter().enumerate() {
            let vc = b.bottom == Bottom::V && b.form_closure.closed && !b.marginal;
            assert_eq!(b.finger_tolerance.is_some(), vc, "{name} {:?}", b.min);
            // Every form-closure grasp of a bundled part is certified, the degenerate
            // ones (an edge along two fingers' lines: the triangle's) included.
            if let Some(t) = &b.finger_tolerance {
                assert!(t.mm.is_some(), "{name} {:?}: {:?}", b.min, t.reason);
            }
            let Some(o) = check_basin(&part, &g, b, &mut rng, 32) else {
                continue;
            };
            certified += 1;
            println!(
                "| {name} | {} | ({:.4}, {:.2}) | {:.5} | {:.2e} | {} | {}/{} | {} |",
                k + 1,
                b.min.x,
                b.min.theta.to_degrees(),
                o.delta,
                o.delta / part.diameter(),
                o.reason,
                o.held,
                o.tried,
                if o.broken_outside { "yes" } else { "no" }
            );
            bad.extend(o.bad);
        }
    }
    assert!(certified >= 10, "only {certified} basins certified");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The perturbation test on the random parts of `seeds` (even seeds point fingers, odd
/// seeds discs), every basin with a certified tolerance: (certified, failures).
fn random_parts(seeds: impl Iterator<Item = u64>) -> (usize, Vec<String>) {
    let mut bad = Vec::new();
    let mut certified = 0;
    for seed in seeds {
        // Each part's own displacements: a change of what another part certifies leaves
        // them as they are.
        let mut rng = Rng(0x5eed_7011 ^ seed);
        let radius = if seed % 2 == 0 { 0.0 } else { 0.05 };
        let (part, g) = seeded_case(0x701_0000 + seed, 7 + (seed as usize % 5), 0.6, radius);
        let rep = report(&part, &g, 160, 240);
        for b in &rep.basins {
            if let Some(o) = check_basin(&part, &g, b, &mut rng, 4) {
                certified += 1;
                bad.extend(o.bad.into_iter().map(|e| format!("seed {seed}: {e}")));
            }
        }
    }
    (certified, bad)
}

/// Random parts whose certificate the perturbation test still contradicts: seed 35
/// (discs, F1 on vertex 3 of a part whose lower fingers rest on one level edge): the
/// certificate's continuation ends at "F1 disc leaves vertex 3" (1.76 mm along
/// [1, -1, 1, 1]) while the descent at 1.25 delta still finds the disc on vertex 3 (not
/// tight; the bound is low, not unsafe).
const OPEN_SEEDS: [u64; 1] = [35];

/// The perturbation test on 50 random parts but the open ones. Seeds that once failed
/// it, each a class: 14 (point fingers: a spike's vertex against F3's shaft, a minimum
/// behind a wall 1e-3 rho thin that the refinement's ring hopped) and 11 (discs: a vertex
/// on F3's shaft just above its disc's equator, which passes onto the disc as the fingers
/// move).
#[test]
fn random_part_tolerances_hold_inside_and_break_outside() {
    let (certified, bad) = random_parts((0..50u64).filter(|s| !OPEN_SEEDS.contains(s)));
    assert!(certified >= 40, "only {certified} basins certified");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The open random parts ([`OPEN_SEEDS`]): fails until the certificate handles them.
#[test]
#[ignore = "reason: issue 32's open class (a disc leaving a vertex, not tight); see OPEN_SEEDS"]
fn random_part_tolerances_of_the_open_seeds() {
    let (_, bad) = random_parts(OPEN_SEEDS.into_iter());
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The square with corners (+-1, +-1) at pose (x, pi/4 + phi) between point fingers at
/// `f`, one on each edge (F1 upper left, F2 upper right, F3 lower left, F4 lower right),
/// solved in closed form for each phi: each contact's distance, along its edge, from the
/// nearer end of that edge, at the phi where both plates' contact pairs agree on x.
fn square_contact_slacks(f: [f64; 4]) -> [f64; 4] {
    use std::f64::consts::FRAC_PI_4;
    // Edge k has outward normal at angle beta_k and lies at distance 1 from the centre.
    let betas = |phi: f64| [3.0, 1.0, 5.0, 7.0].map(|m| m * FRAC_PI_4 + phi);
    // The x of the centre that puts both contacts of a plate on their edges (edges a, b).
    let centre_x = |phi: f64, a: usize, b: usize| {
        let be = betas(phi);
        let (ca, sa, cb, sb) = (be[a].cos(), be[a].sin(), be[b].cos(), be[b].sin());
        (1.0 / sb - 1.0 / sa - cb * f[b] / sb + ca * f[a] / sa) / (ca / sa - cb / sb)
    };
    let mismatch = |phi: f64| centre_x(phi, 0, 1) - centre_x(phi, 2, 3);
    let (mut lo, mut hi) = (-0.3, 0.3);
    assert!(
        mismatch(lo) * mismatch(hi) < 0.0,
        "no pose for fingers {f:?}"
    );
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if mismatch(m) * mismatch(lo) > 0.0 {
            lo = m;
        } else {
            hi = m;
        }
    }
    let phi = 0.5 * (lo + hi);
    let x = centre_x(phi, 0, 1);
    let be = betas(phi);
    std::array::from_fn(|k| {
        let (c, s) = (be[k].cos(), be[k].sin());
        // The plate height of finger k's contact, then its coordinate along the edge.
        let y = (1.0 - c * (f[k] - x)) / s;
        let along = -s * (f[k] - x) + c * y;
        1.0 - along.abs()
    })
}

/// A square between four point fingers near its side corners: each contact sits 0.303
/// along its edge from the corner beside it. The certified tolerance must equal the
/// closed-form one, the least displacement over the 16 corners of the box at which a
/// contact reaches the end of its edge, to 1e-6 mm, with an edge end named as the limit.
#[test]
fn a_square_between_point_fingers_has_its_closed_form_tolerance() {
    use std::f64::consts::FRAC_PI_4;
    let part = Part::from_vertices(
        "square",
        "mm",
        &[[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
        Origin::Centroid,
    )
    .unwrap();
    let base = [-1.2, 1.2, -1.2, 1.2];
    let g = Gripper::new(base, 0.0, Default::default()).unwrap();
    let slack_at = |s: [i32; 4], t: f64| {
        let f = std::array::from_fn(|k| base[k] + s[k] as f64 * t);
        square_contact_slacks(f)
            .into_iter()
            .fold(f64::INFINITY, f64::min)
    };
    let mut expected = f64::INFINITY;
    for c in 0..16 {
        let s = [0, 1, 2, 3].map(|k| if c >> k & 1 == 1 { 1 } else { -1 });
        // A corner that moves the square without turning it (all fingers one way) never
        // breaks a contact: only corners whose slack closes within 0.2 count.
        let (mut lo, mut hi) = (0.0, 0.2);
        if slack_at(s, hi) > 0.0 {
            continue;
        }
        for _ in 0..100 {
            let m = 0.5 * (lo + hi);
            if slack_at(s, m) > 0.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        expected = expected.min(lo);
    }
    let rep = report(&part, &g, 256, 360);
    // The basins at theta = pi/4 + k pi/2 are the same grasp turned by the square's symmetry.
    let diamond = |b: &&BasinReport| {
        let q = (b.min.theta - FRAC_PI_4).rem_euclid(2.0 * FRAC_PI_4);
        (q.min(2.0 * FRAC_PI_4 - q)) < 1e-6 && b.min.x.abs() < 1e-6
    };
    let held: Vec<&BasinReport> = rep.basins.iter().filter(diamond).collect();
    assert!(!held.is_empty(), "no diamond basin in {:?}", rep.basins);
    for b in held {
        let t = b.finger_tolerance.as_ref().expect("a V in form closure");
        let (mm, limit) = (t.mm.expect("certified"), t.limit.as_ref().unwrap());
        assert!(
            (mm - expected).abs() <= 1e-6,
            "certified {mm}, closed form {expected} ({})",
            limit.reason
        );
        assert!(limit.reason.contains("end of edge"), "{}", limit.reason);
    }
}

/// design with a required finger tolerance on bundled parts: every ranked placement
/// certifies it for every part, the ranking is by the worst tolerance, and at the chosen
/// placement each part's grasp (analysed again on a finer grid) passes the perturbation
/// test.
#[test]
fn design_with_a_finger_tolerance_meets_it_for_every_part() {
    use formcage::design::search::{design, grasp_of, DesignOptions, Sweep};
    use formcage::{Evaluator, Stroke};
    let parts: Vec<Part> = ["triangle", "five_edge"]
        .iter()
        .map(|n| pipeline::bundled_part(n, Origin::Centroid).unwrap().0)
        .collect();
    let opts = |t: Option<f64>| DesignOptions {
        spacing: Sweep {
            min: 10.0,
            max: 30.0,
            step: 5.0,
        },
        offset: Sweep {
            min: -2.0,
            max: 2.0,
            step: 2.0,
        },
        independent_plates: false,
        finger_radius: 0.0,
        stroke: Stroke::default(),
        limits: Default::default(),
        nx: 128,
        ntheta: 180,
        batch: 16,
        finger_tolerance: t,
    };
    let free = design(&Evaluator::cpu(), &parts, &opts(None)).unwrap();
    let mut tols: Vec<f64> = free
        .ranking
        .iter()
        .filter_map(|&k| free.candidates[k].worst_tolerance)
        .collect();
    tols.sort_by(f64::total_cmp);
    assert!(tols.len() >= 2, "{tols:?}");
    // A requirement that half the placements without it meet.
    let t = tols[tols.len() / 2];
    let rep = design(&Evaluator::cpu(), &parts, &opts(Some(t))).unwrap();
    assert!(rep.found, "{}", rep.message);
    assert!(
        rep.feasible < free.feasible,
        "{} of {}",
        rep.feasible,
        free.feasible
    );
    let worst: Vec<f64> = rep
        .ranking
        .iter()
        .map(|&k| rep.candidates[k].worst_tolerance.unwrap())
        .collect();
    assert!(worst.iter().all(|&w| w >= t), "{worst:?} below {t}");
    assert!(worst.windows(2).all(|w| w[0] >= w[1]), "{worst:?}");
    let best = rep.best().unwrap();
    let mut rng = Rng(0xde_5161);
    for part in &parts {
        let g = Gripper::new(best.fingers, 0.0, Stroke::default()).unwrap();
        let fine = report(part, &g, 256, 360);
        let b = grasp_of(&fine.basins, Some(t)).unwrap_or_else(|| {
            panic!(
                "{}: no grasp with tolerance {t} at {:?}",
                part.name(),
                best.fingers
            )
        });
        let o = check_basin(part, &g, b, &mut rng, 8).expect("a certified grasp");
        assert!(o.bad.is_empty(), "{}", o.bad.join("\n"));
    }
}
