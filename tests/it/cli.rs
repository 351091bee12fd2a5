//! End-to-end tests of the `formcage` binary: the surface contract, and one test per class
//! of bad input (non-zero exit, a one-line message, no output files).

use std::path::{Path, PathBuf};
use std::process::Output;

use crate::common::{assets, formcage_bin, BOWTIE_JSON, REPORT_BASIN_KEYS};
use formcage::eval::cpu;
use formcage::output::{npy, read_surface_dir};
use formcage::{Gripper, Origin, Part};

fn run(args: &[&str]) -> Output {
    formcage_bin().args(args).output().expect("run formcage")
}

fn files_in(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => vec![],
    }
}

#[test]
fn surface_writes_the_contract_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tri");
    let part = assets().join("parts/triangle.json");
    let o = run(&[
        "surface",
        "--object",
        part.to_str().unwrap(),
        "--fingers",
        "-10,10,-12,8",
        "--nx",
        "97",
        "--ntheta",
        "60",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut names = files_in(&out);
    names.sort();
    assert_eq!(
        names,
        [
            "surface.json",
            "surface.npy",
            "surface.png",
            "surface_gray16.png"
        ]
    );

    // The .npy reads back with the right shape and equals the library's evaluation.
    let (shape, data) = npy::read_f32(&out.join("surface.npy")).unwrap();
    assert_eq!(shape, (60, 97));
    let (s, meta) = read_surface_dir(&out).unwrap();
    assert_eq!(s.data, data);
    let p = Part::load(&part, Origin::Centroid).unwrap();
    let g = Gripper::new([-10.0, 10.0, -12.0, 8.0], 0.0, Default::default()).unwrap();
    let axes = meta.axes;
    assert_eq!(cpu::evaluate(&p, &g, &axes).data, data);
    // The default x range reaches escape in the first and last columns.
    for j in 0..60 {
        assert!(data[j * 97].is_infinite() && data[j * 97 + 96].is_infinite());
    }
    assert!(data.iter().any(|v| v.is_finite()));

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("surface.json")).unwrap()).unwrap();
    assert_eq!(json["shape"], serde_json::json!([60, 97]));
    assert_eq!(json["axes"]["nx"], 97);
    assert_eq!(json["axes"]["ntheta"], 60);
    assert_eq!(json["backend"]["backend"], "cpu");
    assert!(json["timing"]["evaluate_s"].as_f64().unwrap() >= 0.0);
    assert!(json["timing"]["write_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(
        json["gripper"]["fingers"],
        serde_json::json!([-10.0, 10.0, -12.0, 8.0])
    );
    assert_eq!(json["object"]["vertices"].as_array().unwrap().len(), 3);
    assert!(json["object"]["origin_shift"].is_array());
    assert!(
        json["heightmap"]["g_min"].as_f64().unwrap() < json["heightmap"]["g_max"].as_f64().unwrap()
    );

    // The PNGs have the grid's size (width nx, height ntheta).
    let gray = image::open(out.join("surface_gray16.png")).unwrap();
    assert_eq!((gray.width(), gray.height()), (97, 60));
    assert!(matches!(gray, image::DynamicImage::ImageLuma16(_)));
    let col = image::open(out.join("surface.png")).unwrap().to_rgba8();
    assert_eq!((col.width(), col.height()), (97, 60));
    // Escape cells are transparent; row 0 of the image is the largest theta (j = 59).
    assert_eq!(col.get_pixel(0, 0)[3], 0);
    let gray = gray.to_luma16();
    for i in 0..97 {
        let v = data[59 * 97 + i];
        assert_eq!(gray.get_pixel(i as u32, 0)[0] == 0, v.is_infinite());
    }
}

#[test]
fn negative_values_work_with_and_without_equals() {
    let dir = tempfile::tempdir().unwrap();
    let part = assets().join("parts/rectangle.json");
    for (k, args) in [
        vec!["--fingers=-20,20,-20,20", "--x-range=-70:70"],
        vec!["--fingers", "-20,20,-20,20", "--x-range", "-70:70"],
    ]
    .into_iter()
    .enumerate()
    {
        let out = dir.path().join(format!("r{k}"));
        let mut a = vec![
            "surface",
            "--object",
            part.to_str().unwrap(),
            "--nx",
            "41",
            "--ntheta",
            "12",
            "--backend",
            "cpu",
        ];
        a.extend(args);
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (s, meta) = read_surface_dir(&out).unwrap();
        assert_eq!((meta.axes.x_min(), meta.axes.x_max()), (-70.0, 70.0));
        assert_eq!(meta.gripper.fingers(), [-20.0, 20.0, -20.0, 20.0]);
        assert_eq!(s.data.len(), 41 * 12);
    }
}

#[test]
fn demo_runs_without_arguments_but_out() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = run(&["demo", "--out", out.to_str().unwrap(), "--backend", "cpu"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "surface.npy",
        "surface.json",
        "report.json",
        "surface_cages.png",
        "pose_1.png",
    ] {
        assert!(out.join(f).exists(), "demo did not write {f}");
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("basin(s)") && stdout.contains("files in"),
        "{stdout}"
    );
}

/// Runs a failing command; checks exit, a one-line message naming `needle`, no files.
fn fails(args: &[&str], needle: &str, out: &Path) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "expected failure for {args:?}");
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.starts_with("warning")).collect();
    assert!(lines.len() <= 3, "too long a message for {args:?}: {err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "message for {args:?} lacks '{needle}': {err}"
    );
    assert!(
        files_in(out).is_empty(),
        "{args:?} left files: {:?}",
        files_in(out)
    );
}

fn bad_part(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_inputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let good = assets().join("parts/triangle.json");
    let good = good.to_str().unwrap();
    let f = "-10,10,-10,10";
    let surf = |obj: &str, extra: &[&str]| {
        let mut a: Vec<String> = [
            "surface", "--object", obj, "--out", o, "--nx", "16", "--ntheta", "8",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let check = |args: Vec<String>, needle: &str| {
        let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        fails(&refs, needle, &out);
    };
    let d = dir.path();
    let cases: Vec<(PathBuf, &str)> = vec![
        (d.join("missing.json"), "missing.json"),
        (bad_part(d, "empty.json", ""), "empty"),
        (
            bad_part(d, "notjson.json", "vertices: 1 2 3"),
            "not a part file",
        ),
        (
            bad_part(d, "nokey.json", r#"{"name": "x"}"#),
            "missing field `vertices`",
        ),
        (
            bad_part(
                d,
                "nonnum.json",
                r#"{"vertices": [[0, 0], ["a", 1], [1, 0]]}"#,
            ),
            "not a part file",
        ),
        (
            bad_part(
                d,
                "inf.json",
                r#"{"vertices": [[0, 0], [1e999, 1], [1, 0]]}"#,
            ),
            "out of range",
        ),
        (
            bad_part(d, "two.json", r#"{"vertices": [[0, 0], [1, 1]]}"#),
            "only 2 distinct vertices",
        ),
        (
            bad_part(
                d,
                "flat.json",
                r#"{"vertices": [[0, 0], [1, 1], [2, 2], [3, 3]]}"#,
            ),
            "zero area",
        ),
        (
            bad_part(d, "bowtie.json", BOWTIE_JSON),
            "edges 0 and 2 cross at (1.000000, 1.000000)",
        ),
    ];
    for (p, needle) in cases {
        check(surf(p.to_str().unwrap(), &["--fingers", f]), needle);
        // The file is named in the message.
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        check(surf(p.to_str().unwrap(), &["--fingers", f]), &name);
    }
    check(surf(good, &["--fingers", "-10,10,5"]), "4 comma-separated");
    check(surf(good, &["--fingers", "nan,10,-10,10"]), "not finite");
    check(surf(good, &["--fingers", f, "--nx", "0"]), "nx = 0");
    check(
        surf(good, &["--fingers", f, "--x-range", "5:-5"]),
        "MIN < MAX",
    );
    check(
        surf(good, &["--fingers", f, "--finger-radius", "-1"]),
        "radius",
    );
    check(
        surf(
            good,
            &[
                "--fingers",
                f,
                "--nx",
                "1000000000",
                "--ntheta",
                "1000000000",
            ],
        ),
        "2^31 - 1 cells",
    );
    check(surf(good, &["--fingers", f, "--stroke", "5:1"]), "stroke");
    check(surf(good, &[]), "--fingers");
    check(
        surf(good, &["--fingers", f, "--backend", "fast"]),
        "unknown backend",
    );
}

#[test]
fn analyze_writes_the_report_and_reuses_a_surface() {
    let dir = tempfile::tempdir().unwrap();
    let part = assets().join("parts/triangle.json");
    let grip = assets().join("grippers/triangle.toml");
    let surf = dir.path().join("s");
    let o = run(&[
        "surface",
        "--object",
        part.to_str().unwrap(),
        "--gripper",
        grip.to_str().unwrap(),
        "--nx",
        "160",
        "--ntheta",
        "180",
        "--backend",
        "cpu",
        "--out",
        surf.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("a");
    let o = run(&[
        "analyze",
        "--surface",
        surf.to_str().unwrap(),
        "--json",
        "--dv",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report, on_disk);
    assert_eq!(report["schema_version"], 2);
    assert!(report["persistence_tolerance"].as_f64().unwrap() > 0.0);
    let basins = report["basins"].as_array().unwrap();
    assert!(!basins.is_empty(), "the triangle has a basin");
    let depths: Vec<f64> = basins
        .iter()
        .map(|b| b["depth"].as_f64().unwrap())
        .collect();
    assert!(
        depths.windows(2).all(|w| w[0] >= w[1]),
        "sorted deepest first: {depths:?}"
    );
    let b = &basins[0];
    for key in REPORT_BASIN_KEYS {
        assert!(!b[key].is_null(), "basin lacks {key}");
    }
    assert_eq!(b["bottom"], "v");
    assert_eq!(b["form_closure"]["closed"], true);
    let cap = b["capture_level"].as_f64().unwrap();
    let stepped = b["stepped"]["level"].as_f64().unwrap();
    assert!(
        stepped <= cap + 1e-9 && stepped >= cap - 0.5 - 1e-9,
        "stepped {stepped} vs capture {cap}"
    );
    // Pictures, and no surface files (the surface was reused).
    assert!(out.join("surface_cages.png").exists() && out.join("pose_1.png").exists());
    for f in ["figure_surface.png", "figure_3d.png"] {
        let img = image::open(out.join(f)).unwrap();
        assert!(img.width() > 600 && img.height() > 400, "{f}");
    }
    let svg = std::fs::read_to_string(out.join("figure_3d.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("theta [deg]"));
    assert!(!out.join("surface.npy").exists());
    let img = image::open(out.join("surface_cages.png"))
        .unwrap()
        .to_rgba8();
    assert!(
        img.pixels()
            .any(|p| p[0] > 200 && p[1] < 60 && p[2] < 60 && p[3] == 255),
        "no red cage outline"
    );
}

/// `--max-basins N` caps the distinct basins reported and lists the rest; 0 is refused.
#[test]
fn analyze_caps_distinct_basins() {
    let dir = tempfile::tempdir().unwrap();
    let part = assets().join("parts/five_edge.json");
    let grip = assets().join("grippers/five_edge.toml");
    let (p, g) = (part.to_str().unwrap(), grip.to_str().unwrap());
    let out = dir.path().join("capped");
    let o = run(&[
        "analyze",
        "--object",
        p,
        "--gripper",
        g,
        "--nx",
        "128",
        "--ntheta",
        "180",
        "--backend",
        "cpu",
        "--max-basins",
        "2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["basins"].as_array().unwrap().len(), 2);
    let omitted = r["omitted_basins"].as_u64().unwrap();
    assert!(omitted > 0);
    assert_eq!(r["omitted"].as_array().unwrap().len() as u64, omitted);
    let bad = dir.path().join("bad");
    fails(
        &[
            "analyze",
            "--object",
            p,
            "--gripper",
            g,
            "--nx",
            "64",
            "--ntheta",
            "90",
            "--max-basins",
            "0",
            "--out",
            bad.to_str().unwrap(),
        ],
        "max-basins",
        &bad,
    );
}

/// `analyze --surface` reads surface.json and surface.npy through the same validators as the
/// command line: a tampered folder is refused with a message naming the file and the fault.
#[test]
fn analyze_surface_refuses_tampered_folders() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    let part = assets().join("parts/triangle.json");
    let o = run(&[
        "surface",
        "--object",
        part.to_str().unwrap(),
        "--fingers",
        "-10,10,-10,10",
        "--nx",
        "64",
        "--ntheta",
        "48",
        "--backend",
        "cpu",
        "--out",
        good.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(good.join("surface.json")).unwrap()).unwrap();
    let (shape, cells) = npy::read_f32(&good.join("surface.npy")).unwrap();
    // Each case: how surface.json or surface.npy is changed, and what the message names.
    type Json = fn(&mut serde_json::Value);
    let json_cases: [(&str, Json, &str); 6] = [
        (
            "bow tie",
            |m| m["object"]["vertices"] = serde_json::json!([[0, 0], [1, 1], [1, 0], [0, 1]]),
            "cross",
        ),
        (
            "negative radius",
            |m| m["gripper"]["finger_radius"] = serde_json::json!(-1.0),
            "finger radius",
        ),
        (
            "stroke min > max",
            |m| m["gripper"]["stroke"] = serde_json::json!({"min": 5.0, "max": 1.0}),
            "stroke maximum",
        ),
        (
            "one grid sample",
            |m| m["axes"]["nx"] = serde_json::json!(1),
            "nx = 1",
        ),
        (
            "clockwise stored part",
            |m| {
                let v = m["object"]["vertices"].as_array_mut().unwrap();
                v.reverse();
            },
            "counter-clockwise",
        ),
        (
            "x range reversed",
            |m| m["axes"]["x_max"] = serde_json::json!(-1e9),
            "x range",
        ),
    ];
    let analyze = |surf: &Path, out: &Path| {
        run(&[
            "analyze",
            "--surface",
            surf.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    for (k, (what, change, needle)) in json_cases.iter().enumerate() {
        let surf = dir.path().join(format!("json{k}"));
        std::fs::create_dir_all(&surf).unwrap();
        std::fs::copy(good.join("surface.npy"), surf.join("surface.npy")).unwrap();
        let mut m = meta.clone();
        change(&mut m);
        std::fs::write(surf.join("surface.json"), m.to_string()).unwrap();
        let out = dir.path().join(format!("out_json{k}"));
        let o = analyze(&surf, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what}: accepted");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(
            err.contains("surface.json") && err.contains(needle),
            "{what}: {err}"
        );
        assert!(
            files_in(&out).is_empty(),
            "{what}: wrote {:?}",
            files_in(&out)
        );
    }
    for (k, bad) in [f32::NAN, f32::NEG_INFINITY, -1.0].into_iter().enumerate() {
        let surf = dir.path().join(format!("npy{k}"));
        std::fs::create_dir_all(&surf).unwrap();
        std::fs::copy(good.join("surface.json"), surf.join("surface.json")).unwrap();
        let mut data = cells.clone();
        // The deepest cell: a NaN there must not delete the deepest basin silently.
        let deepest = (0..data.len())
            .min_by(|&a, &b| data[a].total_cmp(&data[b]))
            .unwrap();
        data[deepest] = bad;
        let f = std::fs::File::create(surf.join("surface.npy")).unwrap();
        let mut w = std::io::BufWriter::new(f);
        npy::write_f32(&mut w, shape, &data).unwrap();
        drop(w);
        let out = dir.path().join(format!("out_npy{k}"));
        let o = analyze(&surf, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "cell {bad}: accepted");
        assert!(
            err.contains("surface.npy") && err.contains("must be a distance"),
            "cell {bad}: {err}"
        );
        assert!(files_in(&out).is_empty());
    }
}
