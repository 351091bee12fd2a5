//! The contact model the analysis's form-closure check reads (docs/model.md section 4):
//! shaft contacts where a vertex sits on a finger's line or an edge lies along it, the
//! peg's corner at a tip on a convex vertex, a disc's contacts on fine round parts, in a
//! concave fillet and in a notch, and the spanning margin.

use formcage::analysis::closure::{contacts, form_closure, spanning_margin, DEFAULT_MIN_MARGIN};
use formcage::analysis::ContactKind;
use formcage::{Gripper, Origin, Part, Stroke};

/// A trapezoid whose left side lies along F1's line (x = -1, the part a hair to the
/// right) and rises above the upper plate's height (set by F2 on the sloping top edge):
/// F1 touches through its shaft, at the side's top vertex and at its tip's point on the
/// side, both pushing the part towards +x.
#[test]
fn an_edge_along_a_finger_line_is_a_shaft_contact() {
    let p = Part::from_vertices(
        "trapezoid",
        "mm",
        &[[-1.0, -1.0], [1.0, -1.0], [1.0, 0.0], [-1.0, 1.0]],
        Origin::File,
    )
    .unwrap();
    let g = Gripper::new([-1.0, 0.5, -0.5, 0.5], 0.0, Stroke::default()).unwrap();
    let x = 1e-12;
    let cs = contacts(&p, &g, x, 0.0, 1e-7);
    let f1: Vec<_> = cs.iter().filter(|c| c.finger == 1).collect();
    assert!(!f1.is_empty(), "{cs:?}");
    let mut points = 0;
    for c in &f1 {
        assert_eq!(c.kind, ContactKind::Shaft, "{cs:?}");
        for n in &c.normals {
            assert_eq!(
                *n,
                [-1.0, 0.0],
                "the part lies to the right: pushed towards +x"
            );
        }
        points += c.points.len();
    }
    // The top vertex (-1, 1) and the tip's point (-1, 0.25) on the side.
    assert_eq!(points, 2, "{f1:?}");
    assert!(cs
        .iter()
        .any(|c| c.finger == 2 && c.kind == ContactKind::Edge));
    let fc = form_closure(&p, &g, x, 0.0, 1e-7, DEFAULT_MIN_MARGIN);
    assert!(fc.wrenches >= 4 && fc.margin.is_finite(), "{fc:?}");
}

/// A vertex exactly on a finger's line touches only where it lies on the shaft, above the
/// tip: below the plate's height it is no contact.
#[test]
fn a_vertex_on_a_finger_line_touches_only_on_the_shaft() {
    let diamond = Part::from_vertices(
        "diamond",
        "mm",
        &[[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]],
        Origin::Centroid,
    )
    .unwrap();
    // F2 at x = 0 holds the top vertex (y = 1): the left vertex (y = 0) is below the tip.
    let g = Gripper::new([-1.0, 0.0, -0.2, 0.2], 0.0, Stroke::default()).unwrap();
    let cs = contacts(&diamond, &g, 1e-13, 0.0, 1e-7);
    assert!(!cs.iter().any(|c| c.finger == 1), "{cs:?}");
    // A quadrilateral whose leftmost vertex (-1, 0.5) sits above the plate's height
    // (F2 at x = 0.5 touches the right edge at y = -0.25): on F1's shaft.
    let quad = Part::from_vertices(
        "quad",
        "mm",
        &[[-1.0, 0.5], [0.0, -1.0], [1.0, -1.0], [0.2, 0.2]],
        Origin::File,
    )
    .unwrap();
    let g = Gripper::new([-1.0, 0.5, -0.2, 0.2], 0.0, Stroke::default()).unwrap();
    let cs = contacts(&quad, &g, 1e-13, 0.0, 1e-7);
    let c = cs
        .iter()
        .find(|c| c.finger == 1)
        .unwrap_or_else(|| panic!("{cs:?}"));
    assert_eq!(c.kind, ContactKind::Shaft);
    assert_eq!(c.normals, vec![[-1.0, 0.0]]);
}

/// A tip on a convex vertex whose wedge does not contain the downward direction (the
/// finger on its slip-off line) has the edge normal and the horizontal as alternatives;
/// on a vertex pointing up at it, the two edge normals.
#[test]
fn a_tip_on_a_convex_vertex_has_the_peg_corner_alternatives() {
    let tri = Part::from_vertices(
        "tri",
        "mm",
        &[[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]],
        Origin::File,
    )
    .unwrap();
    // F1 on the top vertex (0, 1): its wedge holds the directions down and down-right:
    // the peg's ray down lies in it: the two edge normals.
    let g = Gripper::new([0.0, 5.0, 0.5, 5.0], 0.0, Stroke::default()).unwrap();
    let cs = contacts(&tri, &g, 0.0, 0.0, 1e-9);
    let c = cs.iter().find(|c| c.finger == 1).unwrap();
    assert_eq!(c.kind, ContactKind::ConvexVertex);
    let n = &c.normals;
    assert!(
        n.iter()
            .any(|v| (v[0] + 1.0).abs() < 1e-12 && v[1].abs() < 1e-12),
        "{n:?}"
    );
    assert!(n.iter().any(|v| v[0] > 0.4 && v[1] > 0.8), "{n:?}");
    // A wedge opening to the right, its apex under F1's tip (the finger on its slip-off
    // line): the peg's downward ray lies outside the wedge, so the alternatives are the
    // horizontal normal of the shaft and the upper edge's normal.
    let wedge = Part::from_vertices(
        "wedge",
        "mm",
        &[[0.0, 0.0], [2.0, -0.5], [2.0, 0.5]],
        Origin::File,
    )
    .unwrap();
    let g = Gripper::new([0.0, 5.0, 1.0, 5.0], 0.0, Stroke::default()).unwrap();
    let cs = contacts(&wedge, &g, 0.0, 0.0, 1e-9);
    let c = cs
        .iter()
        .find(|c| c.finger == 1)
        .unwrap_or_else(|| panic!("{cs:?}"));
    assert_eq!(c.kind, ContactKind::ConvexVertex, "{c:?}");
    assert!(c.normals.contains(&[-1.0, 0.0]), "{c:?}");
    let up = 0.5f64.atan2(2.0);
    assert!(
        c.normals
            .iter()
            .any(|v| (v[0] + up.sin()).abs() < 1e-12 && (v[1] - up.cos()).abs() < 1e-12),
        "{c:?}"
    );
}

/// The gaps between the circle of radius r about `centre` and the edges of `poly` whose
/// closest point to the centre lies within `tol` of it (the places the contact search
/// weighs).
fn gaps_within(poly: &[[f64; 2]], centre: [f64; 2], r: f64, tol: f64) -> Vec<f64> {
    (0..poly.len())
        .map(|e| {
            let (a, b) = (poly[e], poly[(e + 1) % poly.len()]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = (((centre[0] - a[0]) * dx + (centre[1] - a[1]) * dy) / (dx * dx + dy * dy))
                .clamp(0.0, 1.0);
            let q = [a[0] + t * dx, a[1] + t * dy];
            (q[0] - centre[0]).hypot(q[1] - centre[1]) - r
        })
        .filter(|d| d.abs() <= tol)
        .collect()
}

/// A disc on a finely tessellated round part touches one place: the edges beside it lie
/// within the contact tolerance too (a disc of r = 1 stays within 4e-6 of a 100,000-gon
/// of radius 40 for some 0.003 mm, a few of its 0.0025 mm edges), but a disc touches a
/// convex outline at one point. Counted as contacts, those neighbours had given each
/// finger a fan of three normals and the grasp form closure (margin 1.7e-3) on a bottom
/// whose least slope is 7.7e-6: reported as a disagreement.
#[test]
fn a_disc_on_a_fine_round_part_touches_one_place() {
    let part = formcage::model::shapes::regular(100_000, 40.0);
    let g = Gripper::new(
        [-15.0, 15.0, -15.0, 15.0],
        1.0,
        Stroke::new(0.0, 200.0).unwrap(),
    )
    .unwrap();
    let tol = formcage::analysis::closure::CONTACT_TOL * part.radius();
    for theta in [0.0, 1e-5, 0.7, -3.1334873445448497] {
        let cs = contacts(&part, &g, 0.0, theta, tol);
        assert_eq!(cs.len(), 4, "theta {theta}: {cs:?}");
        for c in &cs {
            assert_eq!(c.kind, ContactKind::Disc, "theta {theta}: {c:?}");
            assert_eq!(c.points.len(), 1, "theta {theta}: {c:?}");
        }
        // The places within the tolerance that are not the contact: several, so the test
        // is about them.
        let poly = formcage::eval::reference::place(&part, 0.0, theta);
        let h = formcage::eval::reference::finger_heights(&part, &g, 0.0, theta);
        let centre = [-15.0, h[0].max(h[1])];
        let near = gaps_within(&poly, centre, 1.0, tol).len();
        assert!(
            near >= 3,
            "theta {theta}: {near} edges within the tolerance"
        );
        let fc = form_closure(&part, &g, 0.0, theta, tol, DEFAULT_MIN_MARGIN);
        assert!(!fc.closed, "theta {theta}: {fc:?}");
        assert!(
            fc.margin < DEFAULT_MIN_MARGIN,
            "theta {theta}: {}",
            fc.margin
        );
    }
}

/// Inside a finely tessellated concave fillet wider than the disc (a bay of radius 5
/// cut into the top, 20,000 edges, a disc of r = 1), the edges beside the contact lie
/// within the tolerance, across reflex vertices; they are near misses, not contacts. The
/// disc touches one chord, or two where it sits in the shallow notch between them (to
/// 1e-9 rho: where its line passes within about 1e-4 of the notch's bisector).
#[test]
fn a_disc_in_a_fine_concave_fillet_touches_only_its_nearest_places() {
    let k = 20_000;
    let mut v = vec![[10.0, -10.0], [10.0, 0.0]];
    // The bay, from (5, 0) down around (0, 0) to (-5, 0).
    v.extend((0..=k).map(|t| {
        let a = -std::f64::consts::PI * t as f64 / k as f64;
        [5.0 * a.cos(), 5.0 * a.sin()]
    }));
    v.extend([[-10.0, 0.0], [-10.0, -10.0]]);
    let part = Part::from_vertices("bay", "mm", &v, Origin::File).unwrap();
    let tol = formcage::analysis::closure::CONTACT_TOL * part.radius();
    let poly = part.vertices();
    let mut singles = 0;
    for t in 0..10 {
        let f = 0.3 + 1e-4 * t as f64;
        let g = Gripper::new([f, 20.0, -5.0, 5.0], 1.0, Stroke::new(0.0, 50.0).unwrap()).unwrap();
        let cs = contacts(&part, &g, 0.0, 0.0, tol);
        let f1: Vec<_> = cs.iter().filter(|c| c.finger == 1).collect();
        assert_eq!(f1.len(), 1, "{cs:?}");
        assert_eq!(f1[0].kind, ContactKind::Disc);
        let h = formcage::eval::reference::finger_heights(&part, &g, 0.0, 0.0);
        let centre = [f, h[0]];
        let gap = |q: [f64; 2]| (q[0] - centre[0]).hypot(q[1] - centre[1]) - 1.0;
        let gaps = gaps_within(poly, centre, 1.0, tol);
        assert!(
            gaps.len() >= 3,
            "f {f}: {} edges within the tolerance",
            gaps.len()
        );
        let least = gaps.iter().cloned().fold(f64::INFINITY, f64::min);
        let points = &f1[0].points;
        assert!((1..=2).contains(&points.len()), "f {f}: {f1:?}");
        for &q in points {
            assert!(
                gap(q) <= least + 1e-9 * part.radius(),
                "f {f}: {q:?} is a near miss"
            );
        }
        singles += (points.len() == 1) as usize;
    }
    assert!(singles >= 5, "{singles} of 10 positions touch one chord");
}

/// A disc in a notch touches both its sides at once: across the reflex vertex the two
/// places are separate contacts that act together, one `disc` contact with two points.
#[test]
fn a_disc_in_a_notch_touches_both_sides() {
    // A square with a V-notch cut into its top: sides from (-1, 1) down to (0, 0) and up
    // to (1, 1), at 45 degrees. A disc of r = 0.5 centred on the notch's axis rests on
    // both sides at height sqrt(2) r = 0.7071.
    let part = Part::from_vertices(
        "notched",
        "mm",
        &[
            [-2.0, -2.0],
            [2.0, -2.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [0.0, 0.0],
            [-1.0, 1.0],
            [-2.0, 1.0],
        ],
        Origin::File,
    )
    .unwrap();
    let g = Gripper::new([0.0, 5.0, 0.0, 5.0], 0.5, Stroke::new(0.0, 50.0).unwrap()).unwrap();
    let cs = contacts(&part, &g, 0.0, 0.0, 1e-9);
    let f1: Vec<_> = cs.iter().filter(|c| c.finger == 1).collect();
    assert_eq!(f1.len(), 1, "{cs:?}");
    assert_eq!(f1[0].kind, ContactKind::Disc);
    assert_eq!(f1[0].points.len(), 2, "{f1:?}");
    let s = 0.5f64.sqrt();
    for n in &f1[0].normals {
        assert!(
            (n[0].abs() - s).abs() < 1e-12 && (n[1] - s).abs() < 1e-12,
            "{n:?}"
        );
    }
}

/// The spanning margin: positive exactly for sets that positively span R^3, and the
/// distance from the origin to their hull.
#[test]
fn spanning_margin_is_the_distance_to_the_hull() {
    let cube: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    // The octahedron's faces lie at 1/sqrt(3) from its centre.
    assert!((spanning_margin(&cube) - 1.0 / 3f64.sqrt()).abs() < 1e-12);
    // Three wrenches never span; four on one side of a plane do not either.
    assert!(spanning_margin(&cube[..3]) <= 0.0);
    let half = vec![
        [1.0, 0.0, 0.1],
        [0.0, 1.0, 0.2],
        [-1.0, 0.0, 0.3],
        [0.0, -1.0, 0.4],
    ];
    assert!(spanning_margin(&half) <= 0.0);
    // A simplex around the origin spans.
    let simplex = vec![
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ];
    assert!(spanning_margin(&simplex) > 0.5);
}
