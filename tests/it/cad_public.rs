//! Real public drawings (tests/fixtures/cad/public, each with its source and licence in
//! SOURCES.md and its expected outcome in expected.tsv): blocks, sheets of parts, HATCH
//! outlines, duplicate lines, gaps, unitless files and splines; the nested-INSERT
//! drawing against the same outline drawn flat; `import --all` and a batch over a sheet.

use std::path::{Path, PathBuf};

use crate::common::formcage_bin;
use formcage::batch::{self, Manifest, Shard};
use formcage::eval::cpu;
use formcage::model::cad::{self, ImportOptions};
use formcage::{
    jobs, BackendChoice, Evaluator, GpuOptions, GridAxes, Gripper, Origin, Part, Stroke,
};

fn public() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/cad/public")
}

fn cad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/cad")
}

/// The import options and `--all` of a row's arguments (the CLI's spelling).
fn options(args: &str) -> (ImportOptions, bool) {
    let words: Vec<&str> = if args == "-" {
        vec![]
    } else {
        args.split(' ').collect()
    };
    let (mut layer, mut choice, mut tol, mut units, mut all) = (None, None, None, None, false);
    let mut i = 0;
    while i < words.len() {
        match words[i] {
            "--all" => all = true,
            "--layer" => layer = Some(words[i + 1].to_string()),
            "--loop" => choice = Some(words[i + 1]),
            "--chord-tol" => tol = Some(words[i + 1].parse().unwrap()),
            "--units" => units = Some(words[i + 1].to_string()),
            w => panic!("expected.tsv: unknown argument {w}"),
        }
        i += if words[i] == "--all" { 1 } else { 2 };
    }
    (
        jobs::drawing_options(layer, choice, tol, units).unwrap(),
        all,
    )
}

/// One row's outcome as the test sees it: Ok(parts) or the error line.
fn import(file: &Path, opts: &ImportOptions, all: bool) -> Result<Vec<Part>, String> {
    let outlines = if all {
        cad::load_outlines(file, opts).map_err(|e| e.to_string())?
    } else {
        vec![cad::load_outline(file, opts).map_err(|e| e.to_string())?]
    };
    outlines
        .iter()
        .map(|o| Part::from_outline(o, file, Origin::File).map_err(|e| e.to_string()))
        .collect()
}

#[test]
fn public_drawings_meet_their_expected_outcomes() {
    let text = std::fs::read_to_string(public().join("expected.tsv")).unwrap();
    let sources = std::fs::read_to_string(public().join("SOURCES.md")).unwrap();
    let mut files = std::collections::BTreeSet::new();
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split('\t').collect();
        assert_eq!(f.len(), 5, "expected.tsv: {line}");
        let (file, source, licence, args, outcome) = (f[0], f[1], f[2], f[3], f[4]);
        assert!(!source.is_empty() && !licence.is_empty(), "{line}");
        assert!(sources.contains(file), "{file} is not in SOURCES.md");
        files.insert(file);
        let (opts, all) = options(args);
        let got = import(&public().join(file), &opts, all);
        let (kind, want) = outcome.split_once(' ').unwrap();
        let ctx = format!("{file} {args}: {got:?}");
        match kind {
            "ok" => {
                let parts = got.expect(&ctx);
                assert_eq!(
                    parts[0].vertices().len(),
                    want.parse::<usize>().unwrap(),
                    "{ctx}"
                );
            }
            "all" => assert_eq!(
                got.expect(&ctx).len(),
                want.parse::<usize>().unwrap(),
                "{ctx}"
            ),
            "units" => assert!(got.expect(&ctx).iter().all(|p| p.units() == want), "{ctx}"),
            "warn" => {
                let parts = got.expect(&ctx);
                assert!(
                    parts[0].warnings().iter().any(|w| w.contains(want)),
                    "{ctx}: {:?}",
                    parts[0].warnings()
                );
            }
            "err" => {
                let e = got.expect_err(&ctx);
                assert!(e.contains(want) && !e.contains('\n'), "{ctx}");
                assert!(e.contains(file), "the error names the file: {e}");
            }
            k => panic!("expected.tsv: unknown outcome {k}"),
        }
    }
    assert!(files.len() >= 12, "{} public drawings", files.len());
}

#[test]
fn nested_inserts_equal_the_same_outline_drawn_flat_bit_for_bit() {
    let nested = Part::load(&cad_dir().join("nested_inserts.dxf"), Origin::Centroid).unwrap();
    let flat = Part::load(&cad_dir().join("nested_inserts_flat.dxf"), Origin::Centroid).unwrap();
    assert_eq!(nested.vertices(), flat.vertices());
    assert_eq!(nested.vertices().len(), 24);
    let g = Gripper::new([-12.0, 12.0, -12.0, 12.0], 0.0, Stroke::default()).unwrap();
    let axes = GridAxes::new(-30.0, 30.0, 48, 60).unwrap();
    let (a, b) = (
        cpu::evaluate(&nested, &g, &axes),
        cpu::evaluate(&flat, &g, &axes),
    );
    for j in 0..60 {
        let (ra, rb) = (a.row(j), b.row(j));
        assert!(
            ra.iter().zip(rb).all(|(x, y)| x.to_bits() == y.to_bits()),
            "row {j}"
        );
    }
    // The INSERTs are named in the entities.
    let o = cad::load_outline(&cad_dir().join("nested_inserts.dxf"), &Default::default()).unwrap();
    assert!(
        o.entity.contains("in block 'VBAR'") && o.entity.contains("in block 'SIDE'"),
        "{}",
        o.entity
    );
}

#[test]
fn spline_vertex_count_rises_as_the_chord_tolerance_shrinks() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/corpus");
    for file in [
        corpus.join("bjnortier_issue53_scroll.dxf"),
        public().join("bjnortier_issue50_spline.dxf"),
    ] {
        let counts: Vec<usize> = [1e-2, 1e-3, 5e-4]
            .iter()
            .map(|&t| {
                let opts = ImportOptions {
                    chord_tol: Some(t),
                    ..Default::default()
                };
                cad::load_outline(&file, &opts).unwrap().vertices.len()
            })
            .collect();
        assert!(
            counts[0] < counts[1] && counts[1] < counts[2],
            "{}: {counts:?}",
            file.display()
        );
    }
}

#[test]
fn a_self_crossing_outline_names_the_entities_that_cross() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bowtie.dxf");
    // A bow tie of four LINEs: the two diagonals cross at (5, 5).
    let line = |h: &str, a: [f64; 2], b: [f64; 2]| {
        format!(
            "0\nLINE\n5\n{h}\n8\n0\n10\n{}\n20\n{}\n11\n{}\n21\n{}\n",
            a[0], a[1], b[0], b[1]
        )
    };
    let body = line("A1", [0.0, 0.0], [10.0, 10.0])
        + &line("A2", [10.0, 10.0], [10.0, 0.0])
        + &line("A3", [10.0, 0.0], [0.0, 10.0])
        + &line("A4", [0.0, 10.0], [0.0, 0.0]);
    std::fs::write(
        &path,
        format!("0\nSECTION\n2\nENTITIES\n{body}0\nENDSEC\n0\nEOF\n"),
    )
    .unwrap();
    let e = Part::load(&path, Origin::File).unwrap_err().to_string();
    assert!(
        e.contains("LINE (handle A1) and LINE (handle A3) cross at (5, 5)"),
        "{e}"
    );
    assert!(
        !e.contains("e-") && !e.contains("edges"),
        "short numbers, entities not edges: {e}"
    );
}

#[test]
fn import_all_writes_each_part_of_a_sheet_once_and_batch_runs_over_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forms");
    let r = formcage_bin()
        .args(["import", "--all", "--out"])
        .arg(&out)
        .arg(public().join("ezdxf_forms.dxf"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let mut shapes = Vec::new();
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        assert_eq!(p.extension().unwrap(), "json", "{}", p.display());
        let part = Part::load(&p, Origin::File).unwrap();
        shapes.push(part.vertices().to_vec());
    }
    assert_eq!(shapes.len(), 23);
    let n = shapes.len();
    shapes.sort_by(|a, b| a.partial_cmp(b).unwrap());
    shapes.dedup();
    assert_eq!(shapes.len(), n, "each part once");
    // A refused --all writes nothing.
    let bad = dir.path().join("bad");
    let r = formcage_bin()
        .args(["import", "--all", "--out"])
        .arg(&bad)
        .arg(public().join("ezdxf_clockwise_arcs_hatch.dxf"))
        .output()
        .unwrap();
    assert!(!r.status.success() && !bad.exists());

    // The sheet with blocks as a manifest entry with loops = "all".
    let m = dir.path().join("m.toml");
    std::fs::write(
        &m,
        format!(
            "out = \"b\"\njobs = [\"surface\"]\nbackend = \"cpu\"\noutputs = [\"npy\", \"json\"]\n[grid]\nnx = 16\nntheta = 12\n[[parts]]\nfile = \"{}\"\nloops = \"all\"\n[[grippers]]\nname = \"g\"\nfingers = [-1.0, 1.0, -1.0, 1.0]\n",
            public().join("ezdxf_custom_blocks.dxf").display()
        ),
    )
    .unwrap();
    let manifest = Manifest::load(&m).unwrap();
    let jobs = manifest.jobs().unwrap();
    let mut names: Vec<&str> = jobs.iter().map(|j| j.part_name.as_str()).collect();
    assert_eq!(names.len(), 8, "{names:?}");
    names.dedup();
    assert_eq!(names.len(), 8, "{names:?}");
    let ev = Evaluator::open(BackendChoice::Cpu, &GpuOptions::default()).unwrap();
    let report = batch::run(&ev, &manifest, Shard::ALL, &mut |_| {}).unwrap();
    assert_eq!(
        (report.done.len(), report.failed.len()),
        (8, 0),
        "{:?}",
        report.failed
    );
}

#[test]
fn every_command_that_takes_a_part_reads_the_drawing_options() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = public().join("ezdxf_custom_blocks.dxf");
    let r = formcage_bin()
        .args([
            "surface",
            "--backend",
            "cpu",
            "--nx",
            "16",
            "--ntheta",
            "12",
            "--outputs",
            "npy,json",
        ])
        .args([
            "--fingers",
            "-1,1,-1,1",
            "--loop",
            "largest",
            "--chord-tol",
            "0.01",
            "--object",
        ])
        .arg(&sheet)
        .arg("--out")
        .arg(dir.path().join("s"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for cmd in ["analyze", "verify", "adjust", "design", "plan"] {
        let r = formcage_bin().args([cmd, "--help"]).output().unwrap();
        let help = String::from_utf8_lossy(&r.stdout);
        for flag in ["--layer", "--loop", "--chord-tol", "--units"] {
            assert!(help.contains(flag), "{cmd} has no {flag}");
        }
    }
    // Without a choice the sheet is refused in one line naming --loop and --all.
    let r = formcage_bin()
        .args(["surface", "--fingers", "-1,1,-1,1", "--object"])
        .arg(&sheet)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && e.contains("--loop") && e.contains("import --all"),
        "{e}"
    );
}

#[test]
fn plan_reads_its_part_drawing_with_the_drawing_options() {
    let dir = tempfile::tempdir().unwrap();
    let sheet = public().join("ezdxf_custom_blocks.dxf");
    let out = dir.path().join("p");
    let run = |extra: &[&str]| {
        let r = formcage_bin()
            .args([
                "plan",
                "--px-mm",
                "0.25",
                "--fingers",
                "-1,1,-1,1",
                "--image",
            ])
            .arg(dir.path().join("none.png"))
            .arg("--part")
            .arg(&sheet)
            .args(extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(!r.status.success());
        String::from_utf8_lossy(&r.stderr).into_owned()
    };
    // The drawing is read before the image: without a choice the sheet is refused, with
    // one the missing image is what stops the plan.
    let e = run(&[]);
    assert!(
        e.contains("ezdxf_custom_blocks.dxf") && e.contains("--loop"),
        "{e}"
    );
    let e = run(&["--loop", "largest"]);
    assert!(e.contains("none.png") && !e.contains("--loop"), "{e}");
    assert!(!out.exists());
}

#[test]
fn drawing_options_where_no_drawing_is_read_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // verify --report and --plan read a folder, not a drawing: the options are a usage
    // error (exit 64), before the folder is looked at.
    for (flag, opt) in [("--report", "--loop"), ("--plan", "--chord-tol")] {
        let r = formcage_bin()
            .args(["verify", flag])
            .arg(dir.path())
            .args([opt, "2"])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(64), "{flag} {opt}: {e}");
        assert!(e.contains(opt), "{e}");
    }
}
