//! Batch runs: resume redoes nothing that is complete, shards are disjoint and their union
//! is the whole run, a failed job does not stop the others.

use std::path::Path;

use crate::common::{assets, formcage_bin, BOWTIE_JSON};
use formcage::batch::{self, Manifest, RunReport, Shard};
use formcage::{BackendChoice, Evaluator, GpuOptions};

fn manifest(dir: &Path, out: &str, extra_part: Option<&str>) -> Manifest {
    let a = assets();
    let mut text = format!(
        r#"
out = "{out}"
jobs = ["surface"]
backend = "cpu"
[grid]
nx = 48
ntheta = 36
[[parts]]
file = "{a}/parts/triangle.json"
[[parts]]
file = "{a}/parts/rectangle.json"
[[parts]]
file = "{a}/parts/concave.json"
[[grippers]]
name = "wide"
fingers = [-12.0, 12.0, -12.0, 12.0]
[[grippers]]
name = "disc"
fingers = [-8.0, 9.0, -7.0, 8.0]
finger_radius = 1.5
"#,
        a = a.display()
    );
    if let Some(p) = extra_part {
        text.push_str(&format!("[[parts]]\nfile = \"{p}\"\n"));
    }
    let path = dir.join(format!("{out}.toml"));
    std::fs::write(&path, text).unwrap();
    Manifest::load(&path).unwrap()
}

/// A quiet run with one evaluator opened from the manifest's backend.
fn run(m: &Manifest, shard: Shard) -> RunReport {
    let ev = Evaluator::open(m.backend(), &GpuOptions::default()).unwrap();
    batch::run(&ev, m, shard, &mut |_| {}).unwrap()
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn resume_after_interruption_redoes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "run", None);
    let jobs = m.jobs().unwrap();
    assert_eq!(jobs.len(), 6);
    // An interrupted run: only some jobs finished (one shard), and one job died mid-write
    // (its folder has files but no done.json).
    let first = run(&m, Shard { index: 0, count: 2 });
    assert_eq!(first.done.len(), 3);
    let killed = jobs.iter().find(|j| !batch::is_complete(j)).unwrap();
    std::fs::create_dir_all(&killed.dir).unwrap();
    std::fs::write(killed.dir.join(".surface.npy.123.tmp"), b"half").unwrap();
    let stamps: Vec<_> = jobs
        .iter()
        .filter(|j| batch::is_complete(j))
        .map(|j| (j.dir.join("surface.npy"), mtime(&j.dir.join("surface.npy"))))
        .collect();
    std::thread::sleep(std::time::Duration::from_millis(20));

    let second = run(&m, Shard::ALL);
    assert_eq!(second.skipped.len(), 3, "complete jobs are skipped");
    assert_eq!(second.done.len(), 3, "only the missing jobs run");
    assert!(second.failed.is_empty());
    for (p, t) in stamps {
        assert_eq!(mtime(&p), t, "{} was rewritten", p.display());
    }
    assert!(jobs.iter().all(batch::is_complete));
    assert!(
        !killed.dir.join(".surface.npy.123.tmp").exists(),
        "stale temp file left"
    );

    let third = run(&m, Shard::ALL);
    assert_eq!((third.done.len(), third.skipped.len()), (0, 6));

    // A changed input invalidates exactly its jobs.
    let summary = std::fs::read_to_string(m.out.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 7);
    assert!(summary.lines().skip(1).all(|l| l.contains(",done,")));
    let html = std::fs::read_to_string(m.out.join("index.html")).unwrap();
    assert_eq!(html.matches("<img").count(), 6);
}

#[test]
fn shards_are_disjoint_and_their_union_is_the_whole_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = manifest(dir.path(), "whole", None);
    let w = run(&whole, Shard::ALL);
    let sharded = manifest(dir.path(), "sharded", None);
    let mut all = Vec::new();
    for i in 0..4 {
        let r = run(&sharded, Shard { index: i, count: 4 });
        assert!(r.skipped.is_empty(), "shard {i} overlapped another");
        all.extend(r.done);
    }
    let mut a = all.clone();
    a.sort();
    let mut b = w.done.clone();
    b.sort();
    assert_eq!(a, b);
    // Same results file for file.
    for (j, k) in whole
        .jobs()
        .unwrap()
        .iter()
        .zip(sharded.jobs().unwrap().iter())
    {
        assert_eq!(
            std::fs::read(j.dir.join("surface.npy")).unwrap(),
            std::fs::read(k.dir.join("surface.npy")).unwrap()
        );
    }
    assert!(
        Shard::parse("4/4").is_err() && Shard::parse("1/0").is_err() && Shard::parse("x").is_err()
    );
}

#[test]
fn a_failed_job_does_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bowtie.json");
    std::fs::write(&bad, BOWTIE_JSON).unwrap();
    let m = manifest(dir.path(), "fails", Some(bad.to_str().unwrap()));
    let r = run(&m, Shard::ALL);
    assert_eq!(r.done.len(), 6);
    assert_eq!(r.failed.len(), 2);
    assert!(r.failed[0].1.contains("cross"), "{}", r.failed[0].1);
    let csv = std::fs::read_to_string(m.out.join("summary.csv")).unwrap();
    assert_eq!(csv.matches(",failed,").count(), 2);

    // The CLI lists the failures and exits non-zero.
    let o = formcage_bin()
        .args(["batch", "--quiet", m.path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bowtie/wide/surface"), "{err}");
}

#[test]
fn one_evaluator_serves_every_job_and_hears_each_event() {
    use formcage::batch::JobStatus;
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "events", None);
    assert_eq!(m.backend(), BackendChoice::Cpu);
    let ev = Evaluator::open(m.backend(), &GpuOptions::default()).unwrap();
    let mut seen: Vec<(usize, usize, String, &'static str)> = Vec::new();
    let mut record = |e: &batch::JobEvent| {
        let s = match e.status {
            JobStatus::Started => "started",
            JobStatus::Skipped => "skipped",
            JobStatus::Done { .. } => "done",
            JobStatus::Failed { .. } => "failed",
        };
        seen.push((e.index, e.total, e.key.to_string(), s));
    };
    let r = batch::run(&ev, &m, Shard::ALL, &mut record).unwrap();
    assert_eq!(r.done.len(), 6);
    assert_eq!(seen.len(), 12, "{seen:?}");
    for (k, pair) in seen.chunks(2).enumerate() {
        assert_eq!((pair[0].0, pair[0].1, pair[0].3), (k, 6, "started"));
        assert_eq!((pair[1].0, pair[1].3), (k, "done"));
        assert_eq!(pair[0].2, pair[1].2);
    }
    // The same evaluator again: every job is complete now.
    seen.clear();
    let mut record = |e: &batch::JobEvent| seen.push((e.index, e.total, e.key.to_string(), "x"));
    let r = batch::run(&ev, &m, Shard::ALL, &mut record).unwrap();
    assert_eq!((r.done.len(), r.skipped.len()), (0, 6));
    assert_eq!(seen.len(), 6);
    assert!(ev.warnings().is_empty());
    // What the surfaces record is the run's backend.
    let j = &m.jobs().unwrap()[0];
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(j.dir.join("surface.json")).unwrap())
            .unwrap();
    assert_eq!(json["backend"]["backend"], "cpu");
}

#[test]
fn ambiguous_manifests_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = assets();
    let head = format!(
        "[[parts]]\nfile = \"{}/parts/triangle.json\"\n",
        a.display()
    );
    for (body, needle) in [
        (
            format!(
                "[[grippers]]\nname = \"g\"\nfile = \"{}/grippers/triangle.toml\"\nfingers = [-1.0, 1.0, -1.0, 1.0]\n",
                a.display()
            ),
            "both file",
        ),
        (
            "[[grippers]]\nname = \"g\"\nfingers = [-1.0, 1.0, -1.0, 1.0]\n[[grippers]]\nname = \"g\"\nfingers = [-2.0, 2.0, -2.0, 2.0]\n".to_string(),
            "appears twice",
        ),
        (
            "[[grippers]]\nname = \"g\"\nfinger_radius = 1.0\n".to_string(),
            "needs a file or fingers",
        ),
    ] {
        let path = dir.path().join("m.toml");
        std::fs::write(&path, format!("{head}{body}")).unwrap();
        let e = Manifest::load(&path).unwrap_err().to_string();
        assert!(e.contains(needle) && e.contains("m.toml"), "{e}");
    }
    // An inline stroke may leave out its maximum, as a gripper file's may.
    let path = dir.path().join("ok.toml");
    std::fs::write(
        &path,
        format!(
            "{head}[[grippers]]\nname = \"g\"\nfingers = [-9.0, 9.0, -9.0, 9.0]\nstroke = [2.0]\n"
        ),
    )
    .unwrap();
    let jobs = Manifest::load(&path).unwrap().jobs().unwrap();
    let (_, g, _) = jobs[0].inputs.as_ref().unwrap();
    assert_eq!((g.stroke().min(), g.stroke().max()), (2.0, f64::INFINITY));
}

/// A job another batch run is at is left to it: this run fails it without touching its
/// folder (no record, its staged files kept), runs the others, and a later run does it;
/// files in a job folder that batch did not write stay.
#[test]
fn a_job_another_batch_runs_is_left_alone_and_foreign_files_stay() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), "locked", None);
    let jobs = m.jobs().unwrap();
    std::fs::create_dir_all(&jobs[0].dir).unwrap();
    let notes = jobs[0].dir.join(".notes.tmp");
    let staged = jobs[0].dir.join(".surface.npy.4242.tmp");
    std::fs::write(&notes, b"mine").unwrap();
    std::fs::write(&staged, b"another run's staged file").unwrap();
    // Held as the other run holds it.
    let held = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(jobs[0].dir.join(batch::JOB_LOCK))
        .unwrap();
    held.try_lock().unwrap();
    let r = run(&m, Shard::ALL);
    assert_eq!((r.done.len(), r.failed.len()), (5, 1));
    assert!(
        r.failed[0].1.contains("in use by another formcage run"),
        "{r:?}"
    );
    assert!(staged.exists(), "the other run's staged file was removed");
    assert!(!jobs[0].dir.join("failed.json").exists());
    drop(held);
    let r = run(&m, Shard::ALL);
    assert_eq!((r.done.len(), r.skipped.len()), (1, 5));
    assert!(notes.exists(), "a file batch did not write was removed");
    assert!(!staged.exists(), "a killed run's temporary was left");
}

/// A job that fails leaves failed.json alone (the done.json of its earlier inputs goes),
/// one that succeeds leaves done.json alone; a FIFO as a part is refused without reading.
#[test]
fn a_job_folder_holds_done_or_failed_and_fifo_parts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let part = dir.path().join("extra.json");
    std::fs::copy(assets().join("parts/triangle.json"), &part).unwrap();
    let m = manifest(dir.path(), "records", Some(part.to_str().unwrap()));
    assert_eq!(run(&m, Shard::ALL).done.len(), 8);
    std::fs::write(&part, BOWTIE_JSON).unwrap();
    let m = manifest(dir.path(), "records", Some(part.to_str().unwrap()));
    let r = run(&m, Shard::ALL);
    assert_eq!((r.failed.len(), r.skipped.len()), (2, 6));
    for j in m.jobs().unwrap() {
        let (done, failed) = (j.dir.join("done.json"), j.dir.join("failed.json"));
        assert!(done.exists() != failed.exists(), "{}", j.dir.display());
    }
    std::fs::copy(assets().join("parts/triangle.json"), &part).unwrap();
    let m = manifest(dir.path(), "records", Some(part.to_str().unwrap()));
    assert_eq!(run(&m, Shard::ALL).done.len(), 2);
    assert!(m
        .jobs()
        .unwrap()
        .iter()
        .all(|j| j.dir.join("done.json").exists() && !j.dir.join("failed.json").exists()));

    let fifo = dir.path().join("part.fifo");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let m = manifest(dir.path(), "fifo", Some(fifo.to_str().unwrap()));
    let r = run(&m, Shard::ALL);
    assert_eq!(r.failed.len(), 2);
    assert!(
        r.failed
            .iter()
            .all(|(_, e)| e.contains("not a regular file")),
        "{r:?}"
    );
}
