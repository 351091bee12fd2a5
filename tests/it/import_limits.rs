//! Drawings that were slow, that exhausted memory, or whose messages named the wrong
//! fault (issue 35, items 6, 7, 8, 9 and 11), each provoked. The costs are counted
//! (`cad::comparisons`), not timed; the issue's sizes are benches (benches/hardening.rs).

use std::path::Path;
use std::process::Command;

use formcage::model::cad::{self, Format, ImportOptions, Outline};

fn line(h: usize, a: [f64; 2], b: [f64; 2]) -> String {
    format!(
        "0\nLINE\n5\n{h:X}\n8\n0\n10\n{}\n20\n{}\n30\n0\n11\n{}\n21\n{}\n31\n0\n",
        a[0], a[1], b[0], b[1]
    )
}

fn dxf(header: &str, entities: &str) -> String {
    format!("{header}0\nSECTION\n2\nENTITIES\n{entities}0\nENDSEC\n0\nEOF\n")
}

fn read(name: &str, text: &str) -> Result<Outline, String> {
    let path = Path::new(name);
    let format = Format::detect(path, text.as_bytes());
    cad::read_outline(path, text.as_bytes(), format, &ImportOptions::default())
        .map_err(|e| e.to_string())
}

/// (The outline, the comparisons reading it made.)
fn counted(name: &str, text: &str) -> (Result<Outline, String>, u64) {
    let before = cad::comparisons();
    let r = read(name, text);
    (r, cad::comparisons() - before)
}

/// A closed chain of `n` LINEs, two columns of vertical ones: `n` ends share each x.
fn vertical_chain(n: usize) -> String {
    let k = n / 2;
    let mut pts: Vec<[f64; 2]> = (0..k).map(|j| [0.0, j as f64]).collect();
    pts.extend((0..k).map(|j| [1.0, (k - j) as f64]));
    let ents: String = (0..n)
        .map(|i| line(i + 16, pts[i], pts[(i + 1) % n]))
        .collect();
    dxf("", &ents)
}

/// A square with `n` x `n` circles inside it (holes).
fn circles(n: usize) -> String {
    let mut s = String::from(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="300mm" height="300mm" viewBox="0 0 300 300"><rect x="0" y="0" width="260" height="260" fill="none" stroke="black"/>"#,
    );
    let step = 256.0 / n as f64;
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (2.0 + (i as f64 + 0.5) * step, 2.0 + (j as f64 + 0.5) * step);
            s += &format!(r#"<circle cx="{x}" cy="{y}" r="{}"/>"#, 0.3 * step);
        }
    }
    s + "</svg>"
}

/// A chain of 32,000 vertical LINEs took 28 s (horizontal: 0.42 s): the join's sweep
/// over x met every end of a column. Ends are now found in cells of the join tolerance.
#[test]
fn joining_a_column_of_lines_is_linear() {
    let (a, ca) = counted("v.dxf", &vertical_chain(2_000));
    let (b, cb) = counted("v.dxf", &vertical_chain(4_000));
    assert_eq!(a.unwrap().vertices.len(), 2_000);
    assert_eq!(b.unwrap().vertices.len(), 4_000);
    assert!(cb < 3 * ca, "doubling the lines: {ca} -> {cb} comparisons");
}

/// 256k circles took over 120 s (every pair of loops tested) and the warning listed every
/// hole on one line; pairs now come from a grid of cells, and long lists are summarised.
#[test]
fn nesting_many_holes_is_near_linear_and_summarised() {
    let (a, ca) = counted("c.svg", &circles(16));
    let (b, cb) = counted("c.svg", &circles(32));
    let (a, b) = (a.unwrap(), b.unwrap());
    assert_eq!((a.ignored.len(), b.ignored.len()), (256, 1024));
    assert!(cb < 8 * ca, "4 x the loops: {ca} -> {cb} comparisons");
    let w = b.warnings.join("\n");
    assert!(
        w.contains("1,024 inner loops ignored") && w.contains("the 5 largest: "),
        "{w}"
    );
    assert!(w.len() < 400, "{w}");
}

#[test]
fn many_outer_loops_are_summarised() {
    let s = circles(30).replace(
        r#"<rect x="0" y="0" width="260" height="260" fill="none" stroke="black"/>"#,
        "",
    );
    let e = read("c.svg", &s).unwrap_err();
    assert!(
        e.contains("900 disjoint outer loops (the 5 largest: "),
        "{e}"
    );
    assert!(e.len() < 400, "{e}");
}

/// An LWPOLYLINE with bulge `b` on its first edge: a 10 x 5 rectangle.
fn bulged(b: &str) -> String {
    dxf(
        "",
        &format!(
            "0\nLWPOLYLINE\n5\n2F\n8\n0\n90\n4\n70\n1\n10\n0\n20\n0\n42\n{b}\n10\n10\n20\n0\n10\n10\n20\n5\n10\n0\n20\n5\n"
        ),
    )
}

/// Bulges of 1e-16 to 1e-6 had inflated the extent (the arc's whole circle) and so the
/// join tolerance ("zero area", "open"); 1e-300 gave an infinite extent; NaN and inf were
/// read as straight edges.
#[test]
fn tiny_bulges_import_and_non_finite_ones_are_refused() {
    for b in ["1e-16", "1e-12", "1e-6", "1e-300", "-1e-9"] {
        let o = read("b.dxf", &bulged(b)).unwrap_or_else(|e| panic!("bulge {b}: {e}"));
        assert!(o.vertices.len() >= 4, "bulge {b}: {:?}", o.vertices);
        assert!(o.chord_tol < 1e-2, "bulge {b}: tolerance {}", o.chord_tol);
    }
    for b in ["nan", "inf", "-inf"] {
        let e = read("b.dxf", &bulged(b)).unwrap_err();
        assert!(
            e.contains("LWPOLYLINE (handle 2F) has a non-finite bulge"),
            "bulge {b}: {e}"
        );
    }
}

/// An ARC with a NaN angle blamed the LINE it failed to meet.
#[test]
fn a_non_finite_arc_angle_names_the_arc() {
    let arc = "0\nARC\n5\n21\n8\n0\n10\n10\n20\n5\n30\n0\n40\n5\n50\nnan\n51\n90\n";
    let s = dxf(
        "",
        &(line(0x20, [0.0, 0.0], [10.0, 0.0])
            + arc
            + &line(0x22, [10.0, 10.0], [0.0, 10.0])
            + &line(0x23, [0.0, 10.0], [0.0, 0.0])),
    );
    let e = read("a.dxf", &s).unwrap_err();
    assert!(e.contains("ARC (handle 21)") && e.contains("NaN"), "{e}");
}

/// `$INSUNITS` 999 was reported as 0.
#[test]
fn an_unknown_insunits_code_is_named() {
    let tri = line(1, [0.0, 0.0], [10.0, 0.0])
        + &line(2, [10.0, 0.0], [10.0, 10.0])
        + &line(3, [10.0, 10.0], [0.0, 0.0]);
    let o = read(
        "u.dxf",
        &dxf(
            "0\nSECTION\n2\nHEADER\n9\n$INSUNITS\n70\n999\n0\nENDSEC\n",
            &tri,
        ),
    )
    .unwrap();
    let w = o.warnings.join("\n");
    assert!(w.contains("$INSUNITS 999"), "{w}");
    assert!(!w.contains("is 0"), "{w}");
}

/// A hole whose spike reaches out of the outer loop (across a notch, so its bounding
/// box stays inside) between the vertices a sample of 64 looked at was accepted as a hole.
#[test]
fn a_hole_spiking_across_the_outline_is_refused() {
    let outer = [
        [0.0, 0.0],
        [10.0, 0.0],
        [10.0, 10.0],
        [6.0, 10.0],
        [6.0, 6.0],
        [4.0, 6.0],
        [4.0, 10.0],
        [0.0, 10.0],
    ];
    let mut hole: Vec<[f64; 2]> = (0..200)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / 200.0;
            [5.0 + 2.0 * t.cos(), 3.0 + 2.0 * t.sin()]
        })
        .collect();
    hole[50] = [5.0, 8.0];
    let poly = |h: &str, v: &[[f64; 2]]| {
        let mut s = format!("0\nLWPOLYLINE\n5\n{h}\n8\n0\n90\n{}\n70\n1\n", v.len());
        for p in v {
            s += &format!("10\n{}\n20\n{}\n", p[0], p[1]);
        }
        s
    };
    let e = read("s.dxf", &dxf("", &(poly("A", &outer) + &poly("B", &hole)))).unwrap_err();
    assert!(e.contains("cross or overlap"), "{e}");
}

fn svg(body: &str, view_box: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm"{view_box}>{body}</svg>"#
    )
}

#[test]
fn svg_faults_are_named() {
    let e = read(
        "v.svg",
        &svg(r#"<path d="M0 0 L5 0 L5 5 Z"/>"#, r#" viewBox="0 0 0 0""#),
    )
    .unwrap_err();
    assert!(e.contains("viewBox \"0 0 0 0\""), "{e}");
    for d in [
        "M0 0 L5 NaN L5 5 Z",
        "M0 0 L5 inf L5 5 Z",
        "M0 0 L5 1e39 L5 5 Z",
    ] {
        let e = read("n.svg", &svg(&format!(r#"<path id="p" d="{d}"/>"#), "")).unwrap_err();
        assert!(
            e.contains(r#"<path id="p"> has a non-finite coordinate"#),
            "{d}: {e}"
        );
    }
    let e = read(
        "r.svg",
        &svg(r#"<rect x="NaN" y="0" width="5" height="5"/>"#, ""),
    )
    .unwrap_err();
    assert!(
        e.contains("<rect> has a non-finite coordinate in x="),
        "{e}"
    );
}

/// 1,000,001 straight segments asked for "a larger --chord-tol" (there are no curves).
#[test]
fn too_many_straight_segments_are_not_a_matter_of_the_tolerance() {
    let mut d = String::from("M0 0");
    for i in 0..1_000_001 {
        d += &format!(" L{} 0", (i + 1) as f64 * 1e-5);
    }
    d += " L0 5 Z";
    let e = read("m.svg", &svg(&format!(r#"<path d="{d}"/>"#), "")).unwrap_err();
    assert!(e.contains("1,000,003 segments"), "{e}");
    assert!(!e.contains("chord-tol"), "{e}");
}

/// 9.6 M bare LINEs (64 MiB) aborted on an allocation of 6.8 GB under a 4 GB limit: the
/// entities are counted and their memory estimated before the drawing is parsed.
#[test]
fn a_drawing_beyond_memory_is_refused_before_parsing() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("lines.dxf");
    let mut s = String::from("0\nSECTION\n2\nENTITIES\n");
    s += &"0\nLINE\n".repeat(1_500_000);
    s += "0\nENDSEC\n0\nEOF\n";
    std::fs::write(&path, s).unwrap();
    let bin = env!("CARGO_BIN_EXE_formcage");
    let out = d.path().join("p.json");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1048576 && exec {bin} import {} --out {}",
            path.display(),
            out.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("1,500,00")
            && err.contains("entities need about")
            && err.contains("MiB available"),
        "{err}"
    );
    assert!(!out.exists());
}
