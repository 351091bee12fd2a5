//! The corpus of real outlines (tests/fixtures/corpus: drawings and silhouettes no one on
//! the project drew, each with its source and licence in SOURCES.md): every part imports,
//! analyses, and verifies with every funnel squeeze ending at its basin's minimum and no
//! engine fault. The gripper is chosen by one rule for every part: point fingers at
//! -w/4 and w/4 on both plates, w the part's extent along x about its area centroid.
//! The coarse grid and two starts for each of the six deepest basins keep this within a
//! few minutes on CI's two cores; `scripts/corpus_table.py` runs the default grid.

use std::path::{Path, PathBuf};

use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::verify::{self, StartKind, VerifyOptions};
use formcage::{pipeline, GridAxes, Gripper, Origin, Part, Stroke};

const GRID: (usize, usize) = pipeline::COARSE_GRID;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/corpus")
}

/// The fixtures manifest.tsv lists (file, kind, source, licence).
fn fixtures() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(corpus().join("manifest.tsv")).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert_eq!(f.len(), 4, "manifest.tsv: {l}");
            assert!(
                !f[2].is_empty() && !f[3].is_empty(),
                "no source or licence: {l}"
            );
            (f[0].to_string(), f[1].to_string())
        })
        .collect()
}

/// The corpus rule's gripper for a part (module doc).
pub fn corpus_gripper(part: &Part) -> Gripper {
    let xs = part.vertices().iter().map(|v| v[0]);
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let q = (hi - lo) / 4.0;
    Gripper::new([-q, q, -q, q], 0.0, Stroke::default()).unwrap()
}

#[test]
fn the_corpus_holds_at_least_30_sourced_fixtures_that_all_exist() {
    let f = fixtures();
    assert!(f.len() >= 30, "{} fixtures", f.len());
    let sources = std::fs::read_to_string(corpus().join("SOURCES.md")).unwrap();
    for (name, kind) in &f {
        assert!(corpus().join(name).is_file(), "{name}");
        assert!(
            ["dxf", "svg", "json"].contains(&kind.as_str()),
            "{name}: {kind}"
        );
        assert!(
            sources.contains(name.as_str()),
            "{name} is not in SOURCES.md"
        );
    }
}

/// The corpus parts where verify and the analysis still disagree (issue 30 is open on
/// them), each with the class of its disagreement. Every other part must verify clean;
/// these may fail only in their class, and a listed part that verifies clean fails the
/// test so that the list stays true.
const OPEN: [(&str, Class); 1] = [("sil_gear_square.json", Class::RestElsewhere)];

/// The classes of the open disagreements.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Class {
    /// A funnel squeeze at rest far from the predicted minimum, where the rest check
    /// finds no lower pose within reach: on the coarse grid the analysis misses a basin
    /// narrower than the grid, or merges it, so a funnel level is too high (an analysis
    /// fault; on the default grid these parts verify clean).
    RestElsewhere,
}

fn in_class(class: Class, q: &verify::RigidSqueezeRecord) -> bool {
    use verify::check::Status;
    match class {
        Class::RestElsewhere => q.status == Status::Miss && q.ended != verify::Ending::StepCap,
    }
}

#[test]
fn every_corpus_part_imports_analyses_and_verifies() {
    let opts = VerifyOptions {
        starts: 2,
        basins: Some(6),
        ..Default::default()
    };
    let mut failures = vec![];
    for (name, _) in fixtures() {
        let part = Part::load(&corpus().join(&name), Origin::Centroid)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let gripper = corpus_gripper(&part);
        let (lo, hi) = pipeline::default_x_range(&part, &gripper);
        let axes = GridAxes::new(lo, hi, GRID.0, GRID.1).unwrap();
        let surface = cpu::evaluate(&part, &gripper, &axes);
        let report = analyze(&surface, &part, &gripper, &AnalyzeOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        if report.basins.is_empty() {
            assert!(
                report.notes.iter().any(|n| n.starts_with("no basin")),
                "{name}: no basin and no note why"
            );
            continue;
        }
        // Every report analyze writes passes verify's consistency check.
        verify::report_check::check(&report).unwrap_or_else(|e| panic!("{name}: {e}"));
        let run = verify::verify(&report, &surface, &opts, &|_, _| {}).unwrap();
        let d = part.diameter();
        let open = OPEN.iter().find(|o| o.0 == name).map(|o| o.1);
        let mut failed = false;
        for q in &run.report.squeezes {
            let funnel_miss = q.start_kind == StartKind::Funnel && !q.ok;
            let fault = q.penetration > 1e-4 * d
                || q.plate_minus_g.abs() > 1e-4 * d
                || q.status == verify::check::Status::EngineFault;
            // A fault is never hidden: its status says so.
            assert_eq!(
                fault,
                q.status == verify::check::Status::EngineFault,
                "{name}: {q:?}"
            );
            if funnel_miss || fault {
                failed = true;
                if !open.is_some_and(|c| in_class(c, q)) {
                    failures.push(format!("{name}: {q:?}"));
                }
            }
        }
        if open.is_some() && !failed {
            failures.push(format!("{name} verifies clean now: take it off OPEN"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// maki_bar's dip between two rows of the default grid (1-3e-4 D deep at theta 117 deg,
/// inside the funnel of a flat basin at 90 deg): the analysis's squeezes find it, the
/// funnel is lowered below it and the dip is a narrow basin of its own, so verify's
/// funnel and cage starts all end where the report says.
#[test]
fn a_dip_between_grid_rows_lowers_the_funnel_and_becomes_a_basin() {
    let part = Part::load(&corpus().join("maki_bar.svg"), Origin::Centroid).unwrap();
    let gripper = corpus_gripper(&part);
    let (lo, hi) = pipeline::default_x_range(&part, &gripper);
    let (nx, nt) = pipeline::DEFAULT_GRID;
    let axes = GridAxes::new(lo, hi, nx, nt).unwrap();
    let surface = cpu::evaluate(&part, &gripper, &axes);
    let report = analyze(&surface, &part, &gripper, &AnalyzeOptions::default()).unwrap();
    let dip = |b: &&formcage::analysis::BasinReport| {
        b.narrow && (b.min.theta.to_degrees().abs() - 117.1586).abs() < 1e-3
    };
    let dips: Vec<_> = report.basins.iter().filter(dip).collect();
    assert!(
        dips.len() >= 2,
        "the dip and its mirror image: {}",
        dips.len()
    );
    for d in &dips {
        assert_eq!(d.funnel_level, d.min.g);
        // The flat basin whose funnel held it now stops below it.
        let host = report
            .basins
            .iter()
            .find(|b| b.cage.id == d.cage.id && b.bottom == formcage::analysis::Bottom::Flat)
            .expect("the flat basin of the dip's cage");
        assert!(
            host.funnel_level <= d.min.g,
            "{} > {}",
            host.funnel_level,
            d.min.g
        );
    }
    assert!(report.notes.iter().any(|n| n.contains("lowered from")));
    verify::report_check::check(&report).unwrap();
    let opts = VerifyOptions {
        starts: 4,
        basins: Some(12),
        ..Default::default()
    };
    let run = verify::verify(&report, &surface, &opts, &|_, _| {}).unwrap();
    let missed: Vec<_> = run.report.squeezes.iter().filter(|q| !q.ok).collect();
    assert!(missed.is_empty(), "{missed:?}");
}
