//! Batch runs: resume redoes nothing that is complete, shards are disjoint and their union
//! is the whole run, a failed job does not stop the others.

use std::path::{Path, PathBuf};

use formcage::batch::{self, Manifest, Progress, Shard};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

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
    let first = batch::run(&m, Shard { index: 0, count: 2 }, Progress::Quiet).unwrap();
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

    let second = batch::run(&m, Shard::ALL, Progress::Quiet).unwrap();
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

    let third = batch::run(&m, Shard::ALL, Progress::Quiet).unwrap();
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
    let w = batch::run(&whole, Shard::ALL, Progress::Quiet).unwrap();
    let sharded = manifest(dir.path(), "sharded", None);
    let mut all = Vec::new();
    for i in 0..4 {
        let r = batch::run(&sharded, Shard { index: i, count: 4 }, Progress::Quiet).unwrap();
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
    std::fs::write(&bad, r#"{"vertices": [[0, 0], [2, 2], [2, 0], [0, 2]]}"#).unwrap();
    let m = manifest(dir.path(), "fails", Some(bad.to_str().unwrap()));
    let r = batch::run(&m, Shard::ALL, Progress::Quiet).unwrap();
    assert_eq!(r.done.len(), 6);
    assert_eq!(r.failed.len(), 2);
    assert!(r.failed[0].1.contains("cross"), "{}", r.failed[0].1);
    let csv = std::fs::read_to_string(m.out.join("summary.csv")).unwrap();
    assert_eq!(csv.matches(",failed,").count(), 2);

    // The CLI lists the failures and exits non-zero.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_formcage"))
        .args(["batch", "--quiet", m.path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bowtie/wide/surface"), "{err}");
}
