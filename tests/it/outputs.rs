//! The surface folder's outputs: the fast-encoded heightmaps decode to exactly the images
//! built in memory, `--outputs npy,json` (and a manifest's `outputs`) leaves the PNGs out
//! and `analyze --surface` still reads the folder, a bad list is a one-line error, and the
//! parallel staging keeps the all-or-nothing rule.

use std::io::Write;
use std::path::Path;
use std::process::Output;

use crate::common::{assets, bundled_surface, formcage_bin};
use formcage::output::{self, png, AtomicDir, Outputs};
use formcage::{BackendChoice, Evaluator, GpuOptions};

fn run(args: &[&str]) -> Output {
    formcage_bin().args(args).output().expect("run formcage")
}

fn surface_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "surface",
        "--object",
        "",
        "--gripper",
        "",
        "--nx",
        "301",
        "--ntheta",
        "211",
        "--backend",
        "cpu",
        "--out",
        out,
    ];
    v.extend_from_slice(extra);
    v
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

/// Runs `surface` on convex39 (301 x 211: odd sizes, rows of any length) into `out`.
fn convex39_surface(out: &Path, extra: &[&str]) -> Output {
    let part = assets().join("parts/convex39.json").display().to_string();
    let gripper = assets()
        .join("grippers/convex39.toml")
        .display()
        .to_string();
    let out = out.display().to_string();
    let mut args = surface_args(&out, extra);
    args[2] = &part;
    args[4] = &gripper;
    run(&args)
}

#[test]
fn heightmaps_decode_to_the_in_memory_images() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s");
    let o = convex39_surface(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (surface, meta) = output::read_surface_dir(&out).unwrap();
    assert_eq!(meta.heightmap.gray16.as_deref(), Some("surface_gray16.png"));
    assert_eq!(meta.heightmap.colour.as_deref(), Some("surface.png"));
    let (gray, range) = png::gray16_image(&surface);
    let colour = png::colour_image(&surface);
    assert_eq!(range, surface.finite_range());
    assert_eq!(
        (meta.heightmap.g_min, meta.heightmap.g_max),
        (range.map(|r| r.0), range.map(|r| r.1))
    );
    assert_eq!(meta.escape_cells, surface.escape_cells());

    // Both files are streamed straight from the surface (no image buffer): they decode to
    // the in-memory images, and with the same filter and deflate settings they are within
    // a few hundred bytes of the image crate's whole-image encoding of those images (only
    // the IDAT chunking and the stream's block boundaries differ).
    for (file, whole) in [
        ("surface_gray16.png", {
            let mut v = Vec::new();
            png::encode_heightmap_png(&gray, &mut v).unwrap();
            v
        }),
        ("surface.png", {
            let mut v = Vec::new();
            png::encode_heightmap_png(&colour, &mut v).unwrap();
            v
        }),
    ] {
        let n = std::fs::metadata(out.join(file)).unwrap().len() as f64;
        let m = whole.len() as f64;
        assert!(
            (n - m).abs() <= 0.01 * m + 256.0,
            "{file}: {n} bytes against {m}"
        );
    }
    let file_gray = image::open(out.join("surface_gray16.png")).unwrap();
    assert_eq!(file_gray.color(), image::ColorType::L16);
    assert_eq!(file_gray.into_luma16(), gray, "gray16 codes differ");
    let file_colour = image::open(out.join("surface.png")).unwrap();
    assert_eq!(file_colour.color(), image::ColorType::Rgba8);
    assert_eq!(file_colour.into_rgba8(), colour, "RGBA colours differ");

    // And the in-memory images are the definitions, pixel by pixel: row 0 the largest
    // theta, escape 0 / transparent, the viridis colour of each value.
    let (lo, hi) = range.unwrap();
    let (nx, nt) = (surface.axes.nx(), surface.axes.ntheta());
    let mut escapes = 0;
    for j in 0..nt {
        for (i, &v) in surface.row(j).iter().enumerate() {
            let y = (nt - 1 - j) as u32;
            let code = gray.get_pixel(i as u32, y).0[0];
            let want = if v.is_finite() {
                1 + (((v - lo) / (hi - lo)).clamp(0.0, 1.0) * 65534.0).round() as u16
            } else {
                0
            };
            assert_eq!(code, want, "code at ({i}, {j})");
            let px = colour.get_pixel(i as u32, y).0;
            if v.is_finite() {
                let [r, g, b] = formcage::output::colormap::viridis((v - lo) / (hi - lo));
                assert_eq!(px, [r, g, b, 255], "colour at ({i}, {j})");
            } else {
                escapes += 1;
                assert_eq!(px, [0, 0, 0, 0]);
            }
        }
    }
    assert!(
        escapes > 0 && escapes < nx * nt,
        "both escape and finite cells tested"
    );
}

#[test]
fn gray16_codes_round_as_f32_round_does() {
    // The codes' rounding avoids f32::round; near every half (where an `x + 0.5` shortcut
    // goes wrong) and across the range it must agree with it.
    let reference = |v: f32, lo: f32, hi: f32| {
        1 + (((v - lo) / (hi - lo)).clamp(0.0, 1.0) * 65534.0).round() as u16
    };
    let mut vals = vec![0.0f32, 1.0, 0.5, 0.5 / 65534.0, 1.0 - 0.5 / 65534.0];
    for k in 0..65535u32 {
        let x = (k as f32 + 0.5) / 65534.0;
        vals.extend([
            x,
            f32::from_bits(x.to_bits() - 1),
            f32::from_bits(x.to_bits() + 1),
        ]);
    }
    for &t in &vals {
        assert_eq!(
            png::gray16_code(t, 0.0, 1.0),
            reference(t, 0.0, 1.0),
            "t = {t:e}"
        );
        let v = 3.0 + 7.0 * t;
        assert_eq!(
            png::gray16_code(v, 3.0, 10.0),
            reference(v, 3.0, 10.0),
            "v = {v:e}"
        );
    }
    assert_eq!(png::gray16_code(f32::INFINITY, 0.0, 1.0), 0);
    assert_eq!(png::gray16_code(2.0, 2.0, 2.0), 1);
}

/// Values at and beside every rounding half of `steps` steps across [lo, hi], beyond both
/// ends, escapes, a NaN and -0: where a row function's selects could part from the
/// per-value definitions.
fn rounding_edges(lo: f32, hi: f32, steps: u32) -> Vec<f32> {
    let mut vals = vec![lo, hi, -0.0, lo - 1.0, hi + 1.0, f32::INFINITY, f32::NAN];
    vals.extend([f32::NEG_INFINITY, f32::MAX, f32::MIN_POSITIVE, 1e-30]);
    for k in 0..=steps {
        let v = lo + (hi - lo) * ((k as f32 + 0.5) / steps as f32);
        vals.extend([
            v,
            f32::from_bits(v.to_bits() - 1),
            f32::from_bits(v.to_bits() + 1),
        ]);
        if k % 97 == 0 {
            vals.push(f32::INFINITY);
        }
    }
    vals
}

#[test]
fn heightmap_rows_are_their_per_value_definitions() {
    // The encoders and the in-memory images build rows with `gray16_codes` and
    // `colour_row` (vectorised blocks of 64): each value must get what `gray16_code` and
    // `colour_of` give it, in rows of every length around the block's (the tail).
    for (lo, hi) in [
        (0.0f32, 1.0f32),
        (3.0, 10.0),
        (71.3, 80.28),
        (2.0, 2.0),
        (5.0, 1.0),
    ] {
        let gray = rounding_edges(lo, hi, 65534);
        let colour = rounding_edges(lo, hi, 255);
        for vals in [&gray, &colour] {
            for len in [0, 1, 63, 64, 65, 130, vals.len()] {
                let row = &vals[..len];
                let mut codes = vec![7u16; len];
                png::gray16_codes(row, lo, hi, &mut codes);
                let mut be = vec![7u8; 2 * len];
                png::gray16_row_be(row, lo, hi, &mut be);
                let span = if hi > lo { hi - lo } else { 1.0 };
                let mut rgba = vec![7u8; 4 * len];
                png::colour_row(row, lo, span, &mut rgba);
                for (k, &v) in row.iter().enumerate() {
                    let want = png::gray16_code(v, lo, hi);
                    assert_eq!(codes[k], want, "gray16 of {v:e} over [{lo}, {hi}]");
                    assert_eq!(be[2 * k..2 * k + 2], want.to_be_bytes(), "big-endian {v:e}");
                    let want = png::colour_of(v, lo, span);
                    assert_eq!(
                        rgba[4 * k..4 * k + 4],
                        want,
                        "colour of {v:e} over [{lo}, {hi}]"
                    );
                }
            }
        }
    }
}

#[test]
fn outputs_npy_json_writes_no_png_and_analyze_reads_it() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s");
    let o = convex39_surface(&out, &["--outputs", "npy,json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(names_in(&out), ["surface.json", "surface.npy"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.contains(".png"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("surface.json")).unwrap()).unwrap();
    assert!(
        json["heightmap"]["gray16"].is_null(),
        "{}",
        json["heightmap"]
    );
    assert!(
        json["heightmap"]["colour"].is_null(),
        "{}",
        json["heightmap"]
    );
    assert!(
        json["heightmap"]["g_min"].as_f64().unwrap() < json["heightmap"]["g_max"].as_f64().unwrap()
    );

    let an = d.path().join("an");
    let o = run(&[
        "analyze",
        "--surface",
        out.to_str().unwrap(),
        "--out",
        an.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(!report["basins"].as_array().unwrap().is_empty());
    assert!(an.join("report.json").is_file());

    // The same surface with every output: the .npy is the same bytes.
    let all = d.path().join("all");
    let o = convex39_surface(&all, &["--outputs", "png,json,npy"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(names_in(&all).len(), 4);
    assert_eq!(
        std::fs::read(all.join("surface.npy")).unwrap(),
        std::fs::read(out.join("surface.npy")).unwrap()
    );
}

#[test]
fn a_bad_outputs_list_is_one_line_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    for (list, needle) in [
        ("npy,json,pdf", "unknown output 'pdf'"),
        ("npy,png", "must include npy and json"),
        ("json", "must include npy and json"),
        ("", "unknown output ''"),
    ] {
        let out = d.path().join("x");
        let o = convex39_surface(&out, &["--outputs", list]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{list}: {err}");
        assert_eq!(err.lines().count(), 1, "{list}: not one line: {err}");
        assert!(
            err.contains("--outputs") && err.contains(needle),
            "{list}: {err}"
        );
        assert!(!out.exists(), "{list}: nothing written");
    }
}

#[test]
fn outputs_parse() {
    assert_eq!(Outputs::parse("npy,json,png").unwrap(), Outputs::ALL);
    assert_eq!(
        Outputs::parse(" json , npy ").unwrap(),
        Outputs { png: false }
    );
    assert_eq!(
        Outputs::parse("npy,json,npy").unwrap().names(),
        ["npy", "json"]
    );
    assert_eq!(Outputs::default(), Outputs::ALL);
}

#[test]
fn a_manifest_without_pngs_writes_none_and_reruns_when_the_list_changes() {
    let d = tempfile::tempdir().unwrap();
    let a = assets();
    let write = |outputs: &str| {
        let path = d.path().join("m.toml");
        std::fs::write(
            &path,
            format!(
                "out = \"run\"\njobs = [\"surface\"]\nbackend = \"cpu\"\n{outputs}\n[grid]\nnx = 40\nntheta = 30\n[[parts]]\nfile = \"{}/parts/triangle.json\"\n[[grippers]]\nname = \"g\"\nfingers = [-12.0, 12.0, -12.0, 12.0]\n",
                a.display()
            ),
        )
        .unwrap();
        formcage::batch::Manifest::load(&path)
    };
    let m = write("outputs = [\"npy\", \"json\"]").unwrap();
    let ev = Evaluator::open(BackendChoice::Cpu, &GpuOptions::default()).unwrap();
    let r = formcage::batch::run(&ev, &m, formcage::batch::Shard::ALL, &mut |_| {}).unwrap();
    assert_eq!(r.done.len(), 1, "{r:?}");
    let job = d.path().join("run/triangle/g/surface");
    // The job's lock file stays (batch's lock_job says why).
    assert_eq!(
        names_in(&job),
        [
            formcage::batch::JOB_LOCK,
            "done.json",
            "surface.json",
            "surface.npy"
        ]
    );
    let done: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(job.join("done.json")).unwrap()).unwrap();
    assert!(done["pictures"].as_array().unwrap().is_empty(), "{done}");

    // Asking for the pictures now is a different job: it runs again and writes them.
    let m = write("").unwrap();
    let r = formcage::batch::run(&ev, &m, formcage::batch::Shard::ALL, &mut |_| {}).unwrap();
    assert_eq!(r.done.len(), 1, "{r:?}");
    assert!(job.join("surface.png").is_file() && job.join("surface_gray16.png").is_file());

    let e = write("outputs = [\"npy\", \"svg\"]")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown output 'svg'"), "{e}");
}

#[test]
fn parallel_staging_is_all_or_nothing() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("set");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("a"), b"old").unwrap();
    let mut set = AtomicDir::new(&out).unwrap();
    let e = set
        .stage_parallel(vec![
            (
                "a".into(),
                Box::new(|w: &mut dyn Write| w.write_all(b"new")),
            ),
            (
                "b".into(),
                Box::new(|_: &mut dyn Write| Err(std::io::Error::other("boom"))),
            ),
            ("c".into(), Box::new(|w: &mut dyn Write| w.write_all(b"c"))),
        ])
        .unwrap_err()
        .to_string();
    assert!(e.contains("boom") && e.contains('b'), "{e}");
    // No temporary is left, and the old file is untouched.
    assert_eq!(names_in(&out), ["a"]);
    assert_eq!(std::fs::read(out.join("a")).unwrap(), b"old");
    let paths = set
        .stage_parallel(vec![
            (
                "a".into(),
                Box::new(|w: &mut dyn Write| w.write_all(b"new")),
            ),
            (
                "sub/b".into(),
                Box::new(|w: &mut dyn Write| w.write_all(b"b")),
            ),
        ])
        .unwrap();
    assert_eq!(paths, [out.join("a"), out.join("sub/b")]);
    set.stage_index("index.json", |w| w.write_all(b"{}"))
        .unwrap();
    assert_eq!(
        set.commit().unwrap(),
        [out.join("a"), out.join("sub/b"), out.join("index.json")]
    );
    assert_eq!(std::fs::read(out.join("a")).unwrap(), b"new");
    assert_eq!(std::fs::read(out.join("sub/b")).unwrap(), b"b");
}

#[test]
fn library_write_surface_dir_honours_outputs() {
    let (part, gripper, s) = bundled_surface("triangle", 64, 48);
    let d = tempfile::tempdir().unwrap();
    let backend = formcage::eval::BackendInfo::cpu();
    let files = output::write_surface_dir(
        d.path(),
        &s,
        &part,
        &gripper,
        &backend,
        0.0,
        Outputs { png: false },
    )
    .unwrap();
    assert_eq!(files.len(), 2);
    assert_eq!(names_in(d.path()), ["surface.json", "surface.npy"]);
    let (back, meta) = output::read_surface_dir(d.path()).unwrap();
    assert_eq!(back.data, s.data);
    assert!(meta.heightmap.gray16.is_none() && meta.heightmap.colour.is_none());
}

fn analyze_into(out: &Path, part: &str, extra: &[&str]) -> Output {
    let a = assets();
    let obj = a.join(format!("parts/{part}.json"));
    let grip = a.join(format!("grippers/{part}.toml"));
    let mut args = vec![
        "analyze",
        "--object",
        obj.to_str().unwrap(),
        "--gripper",
        grip.to_str().unwrap(),
        "--nx",
        "160",
        "--ntheta",
        "120",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn a_new_surface_removes_the_analysis_and_heightmaps_of_the_old_one() {
    // analyze writes a whole analysis folder (verify's files too); a surface of another
    // part into the same folder must not leave a word or a picture of the old one.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f");
    let o = analyze_into(&out, "triangle", &["--verify", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = names_in(&out);
    for n in [
        "report.json",
        "verify.json",
        "surface.png",
        "pose_1.png",
        "figure_3d.svg",
    ] {
        assert!(before.iter().any(|b| b == n), "{n} missing from {before:?}");
    }
    // A file the user put there is not formcage's and stays.
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let o = convex39_surface(&out, &["--outputs", "npy,json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        names_in(&out),
        ["notes.txt", "surface.json", "surface.npy"],
        "left beside the new surface"
    );
    let (s, _) = output::read_surface_dir(&out).unwrap();
    assert_eq!((s.axes.nx(), s.axes.ntheta()), (301, 211));
    // With the heightmaps asked for, they are the new surface's.
    let o = convex39_surface(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        names_in(&out),
        [
            "notes.txt",
            "surface.json",
            "surface.npy",
            "surface.png",
            "surface_gray16.png"
        ]
    );
}

#[test]
fn an_analysis_without_verify_removes_the_old_verify_files() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f");
    let o = analyze_into(&out, "triangle", &["--verify", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let verify_json = std::fs::read(out.join("verify.json")).unwrap();
    // Verified again: its own verify files, in place.
    let o = analyze_into(&out, "triangle", &["--verify", "4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_ne!(std::fs::read(out.join("verify.json")).unwrap(), verify_json);
    // Not verified: the report has no verification, and no verify file of the old one is
    // left to contradict it.
    let o = analyze_into(&out, "triangle", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = names_in(&out);
    for n in ["verify.json", "verify.png", "verify_squeezes.png"] {
        assert!(!names.iter().any(|b| b == n), "{n} left in {names:?}");
    }
    assert!(names.iter().any(|b| b == "report.json"));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert!(report.get("verification").is_none_or(|v| v.is_null()));
}

#[test]
fn an_analysis_of_a_surface_folder_elsewhere_removes_the_old_surface_files() {
    let d = tempfile::tempdir().unwrap();
    let (old, surf) = (d.path().join("old"), d.path().join("surf"));
    let o = analyze_into(&old, "triangle", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = convex39_surface(&surf, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let surf_s = surf.to_str().unwrap();
    // In place: the surface folder keeps its surface, and gains the analysis.
    let o = run(&["analyze", "--surface", surf_s, "--out", surf_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = names_in(&surf);
    for n in ["report.json", "surface.json", "surface.npy", "surface.png"] {
        assert!(names.iter().any(|b| b == n), "{n} missing from {names:?}");
    }
    // Into the triangle's old analysis folder: the triangle's surface files must not stay
    // beside convex39's report (verify --report would check it against them).
    let old_s = old.to_str().unwrap();
    let o = run(&["analyze", "--surface", surf_s, "--out", old_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = names_in(&old);
    for n in [
        "surface.json",
        "surface.npy",
        "surface.png",
        "surface_gray16.png",
    ] {
        assert!(!names.iter().any(|b| b == n), "{n} left in {names:?}");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(old.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["part"]["name"], "convex39");
    // verify then evaluates the report's own surface again.
    let o = run(&["verify", "--report", old_s, "--starts", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
