//! The inputs of issue 35 that were quadratic, at the issue's sizes (the tests count
//! operations at modest sizes; these show the time): `analyze` of a 100 mm square whose
//! sides are 8,000 collinear points each (32,000 vertices; did not finish in 600 s), and
//! the import of a closed chain of 32,000 vertical LINEs (28 s) and of 256k circles in a
//! square (over 120 s).

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::model::cad::{self, Format, ImportOptions};
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Stroke};

fn split_square(k: usize) -> Part {
    let corners = [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]];
    let mut v = Vec::with_capacity(4 * k);
    for i in 0..4 {
        let (a, b): ([f64; 2], [f64; 2]) = (corners[i], corners[(i + 1) % 4]);
        for j in 0..k {
            let t = j as f64 / k as f64;
            v.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
        }
    }
    Part::from_vertices("square", "mm", &v, Origin::Centroid).unwrap()
}

fn vertical_chain(n: usize) -> String {
    let k = n / 2;
    let mut pts: Vec<[f64; 2]> = (0..k).map(|j| [0.0, j as f64]).collect();
    pts.extend((0..k).map(|j| [1.0, (k - j) as f64]));
    let mut s = String::from("0\nSECTION\n2\nENTITIES\n");
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        s += &format!(
            "0\nLINE\n5\n{:X}\n8\n0\n10\n{}\n20\n{}\n11\n{}\n21\n{}\n",
            i + 16,
            a[0],
            a[1],
            b[0],
            b[1]
        );
    }
    s + "0\nENDSEC\n0\nEOF\n"
}

fn circles(n: usize) -> String {
    let mut s = String::from(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1100mm" height="1100mm" viewBox="0 0 1100 1100"><rect x="0" y="0" width="1030" height="1030" fill="none" stroke="black"/>"#,
    );
    for i in 0..n {
        for j in 0..n {
            s += &format!(r#"<circle cx="{}" cy="{}" r="0.5"/>"#, 2 * i + 2, 2 * j + 2);
        }
    }
    s + "</svg>"
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("hardening");
    group.sample_size(10);
    let part = split_square(8_000);
    let gripper = Gripper::new([-10.0, 10.0, -10.0, 10.0], 0.0, Stroke::default()).unwrap();
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let axes = GridAxes::new(lo, hi, 512, 720).unwrap();
    let s = cpu::evaluate(&part, &gripper, &axes);
    let opts = AnalyzeOptions::default();
    group.bench_function("analyze_square_32k_collinear", |b| {
        b.iter(|| analyze(&s, &part, &gripper, &opts).unwrap())
    });
    for (name, file, text) in [
        ("import_32k_vertical_lines", "v.dxf", vertical_chain(32_000)),
        ("import_256k_circles", "c.svg", circles(512)),
    ] {
        let path = Path::new(file);
        let format = Format::detect(path, text.as_bytes());
        group.bench_function(name, |b| {
            b.iter(|| {
                cad::read_outline(path, text.as_bytes(), format, &ImportOptions::default()).unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
