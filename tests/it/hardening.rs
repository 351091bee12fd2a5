//! The faults a new user and a fault injector found, each provoked: memory and size limits,
//! unusable destinations, two runs into one folder, interrupted runs and their temporaries,
//! unsafe part names, closed and full stdout, late failures, exit statuses. Each ends in a
//! one-line error (exit 1; 64 for a command line that does not parse) or a documented
//! outcome, with nothing half-written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{assets, formcage_bin};

fn run(args: &[&str]) -> Output {
    formcage_bin().args(args).output().expect("run formcage")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failure: exit 1, one line on stderr (warnings aside) holding `needle`, no panic.
fn one_line_failure(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.starts_with("warning")).collect();
    assert_eq!(lines.len(), 1, "not one line: {err}");
    assert!(err.contains(needle), "lacks '{needle}': {err}");
}

fn tri() -> String {
    assets().join("parts/triangle.json").display().to_string()
}

const FINGERS: &str = "-10,10,-10,10";

fn surface_args<'a>(out: &'a str, part: &'a str, grid: (&'a str, &'a str)) -> Vec<&'a str> {
    vec![
        "surface",
        "--object",
        part,
        "--fingers",
        FINGERS,
        "--nx",
        grid.0,
        "--ntheta",
        grid.1,
        "--backend",
        "cpu",
        "--out",
        out,
    ]
}

/// Every name in a folder tree, relative to it.
fn tree(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    fn walk(root: &Path, d: &Path, v: &mut Vec<String>) {
        if let Ok(rd) = std::fs::read_dir(d) {
            for e in rd.flatten() {
                let p = e.path();
                v.push(p.strip_prefix(root).unwrap().display().to_string());
                if p.is_dir() {
                    walk(root, &p, v);
                }
            }
        }
    }
    walk(dir, dir, &mut v);
    v.sort();
    v
}

fn temporaries(dir: &Path) -> Vec<String> {
    tree(dir)
        .into_iter()
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn memory_is_refused_up_front_under_an_address_space_limit() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    // 20000^2 cells pass a 4 B/cell estimate under 2 GiB but abort later: refused first.
    let bin = env!("CARGO_BIN_EXE_formcage");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 2097152 && exec {bin} surface --object {} --fingers {FINGERS} --nx 20000 --ntheta 20000 --backend cpu --out {}",
            tri(),
            out.display()
        ))
        .output()
        .unwrap();
    one_line_failure(&o, "MiB available");
    assert!(stderr(&o).contains("needs "), "{}", stderr(&o));
    assert!(!out.exists(), "{:?}", tree(d.path()));
}

#[test]
fn non_regular_input_files_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = run(&surface_args(
        out.to_str().unwrap(),
        "/dev/zero",
        ("16", "8"),
    ));
    one_line_failure(&o, "not a regular file");
    let fifo = d.path().join("part.fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    // A FIFO with no writer would block a plain read forever.
    let mut child = formcage_bin()
        .args(surface_args(
            out.to_str().unwrap(),
            fifo.to_str().unwrap(),
            ("16", "8"),
        ))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            panic!("blocked on a FIFO");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    one_line_failure(&o, "not a regular file");
    assert!(!out.exists());
}

#[test]
fn an_unusable_destination_is_found_before_the_work() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let part = tri();
    for cmd in [
        vec!["surface"],
        vec!["analyze"],
        vec!["adjust", "--nx", "64", "--ntheta", "64"],
    ] {
        let mut args = cmd.clone();
        args.extend(["--object", &part, "--fingers", FINGERS]);
        args.extend(["--backend", "cpu", "--out", file.to_str().unwrap()]);
        let o = run(&args);
        one_line_failure(&o, "not a folder");
    }
    let o = run(&[
        "design",
        "--objects",
        &tri(),
        "--backend",
        "cpu",
        "--out",
        file.to_str().unwrap(),
    ]);
    one_line_failure(&o, "not a folder");
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
    // A folder that cannot be made (under a file) fails the same way, leaving nothing.
    let under = file.join("sub");
    let o = run(&surface_args(under.to_str().unwrap(), &tri(), ("16", "8")));
    one_line_failure(&o, "a-file");
}

#[test]
fn a_full_disk_leaves_the_old_folder_or_nothing() {
    // A tmpfs of 600 KiB (root only; CI runs as root): the surface fits, the analysis
    // with its figures does not.
    let d = tempfile::tempdir().unwrap();
    let mnt = d.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=600k", "tmpfs"])
        .arg(&mnt)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        // .ci/run sets FORMCAGE_REQUIRE_TMPFS where it can mount one: there it must run.
        assert!(
            std::env::var_os("FORMCAGE_REQUIRE_TMPFS").is_none(),
            "could not mount a tmpfs for the full-disk test"
        );
        eprintln!("note: not root or no mount privilege: the full-disk test is skipped");
        return;
    }
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(mnt.clone());
    let out = mnt.join("o");
    let o = run(&surface_args(out.to_str().unwrap(), &tri(), ("64", "48")));
    assert!(o.status.success(), "{}", stderr(&o));
    let before = tree(&out);
    let old_json = std::fs::read(out.join("surface.json")).unwrap();
    // The analysis of a larger grid: figures and surface files exceed the disk.
    let analyze_into = |dir: &Path| {
        run(&[
            "analyze",
            "--object",
            &tri(),
            "--fingers",
            FINGERS,
            "--nx",
            "400",
            "--ntheta",
            "400",
            "--backend",
            "cpu",
            "--out",
            dir.to_str().unwrap(),
        ])
    };
    one_line_failure(&analyze_into(&out), "No space left");
    assert_eq!(tree(&out), before, "the old folder changed");
    assert_eq!(std::fs::read(out.join("surface.json")).unwrap(), old_json);
    // A new folder on the full disk is removed again.
    let fresh = mnt.join("fresh");
    one_line_failure(&analyze_into(&fresh), "No space left");
    assert!(!fresh.exists());
}

#[test]
fn a_second_run_into_a_folder_in_use_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    // This process holds the folder as a running formcage would.
    let held = formcage::output::AtomicDir::new(&out).unwrap();
    let o = run(&surface_args(out.to_str().unwrap(), &tri(), ("16", "8")));
    one_line_failure(&o, "in use by another formcage run");
    drop(held);
    let o = run(&surface_args(out.to_str().unwrap(), &tri(), ("16", "8")));
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Starts a surface run big enough to be caught writing, and waits until its first
/// temporary appears.
fn start_and_catch_writing(out: &Path) -> std::process::Child {
    let child = formcage_bin()
        .args(surface_args(
            out.to_str().unwrap(),
            &tri(),
            ("3000", "3000"),
        ))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while temporaries(out).is_empty() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no temporary appeared"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child
}

#[test]
fn interrupted_runs_leave_no_temporaries() {
    let d = tempfile::tempdir().unwrap();
    for (k, signal) in ["TERM", "INT"].into_iter().enumerate() {
        // The run may finish its writing between the first temporary and the signal (a
        // loaded machine delays the kill): then it exits 0 with the whole folder, which
        // says nothing of an interruption, and is tried again in a fresh folder.
        let mut caught = false;
        for attempt in 0..5 {
            let out = d.path().join(format!("o{k}-{attempt}"));
            let mut child = start_and_catch_writing(&out);
            let killed = Command::new("kill")
                .args([&format!("-{signal}"), &child.id().to_string()])
                .status()
                .unwrap();
            assert!(killed.success());
            let status = child.wait().unwrap();
            if status.success() {
                assert!(out.join("surface.json").exists(), "{:?}", tree(&out));
                assert!(temporaries(&out).is_empty(), "{:?}", tree(&out));
                continue;
            }
            assert_eq!(status.code(), Some(130), "SIG{signal}: {status:?}");
            assert!(temporaries(&out).is_empty(), "{:?}", tree(&out));
            assert!(!out.join("surface.json").exists());
            caught = true;
            break;
        }
        assert!(
            caught,
            "SIG{signal} never arrived while the run was writing"
        );
    }
    // SIGKILL cannot be caught: the next run into the folder removes what was left.
    let out = d.path().join("killed");
    let mut child = start_and_catch_writing(&out);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !temporaries(&out).is_empty(),
        "the kill left nothing to clean"
    );
    let o = run(&surface_args(out.to_str().unwrap(), &tri(), ("16", "8")));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(temporaries(&out).is_empty(), "{:?}", tree(&out));
}

#[test]
fn part_names_cannot_leave_the_output_folder() {
    let d = tempfile::tempdir().unwrap();
    let part = d.path().join("evil.json");
    for name in ["../../etc/evil", "/tmp/evil-abs"] {
        std::fs::write(
            &part,
            format!(r#"{{"name": "{name}", "vertices": [[0, 0], [4, 0], [0, 3]]}}"#),
        )
        .unwrap();
        let cwd = d.path().join("work");
        std::fs::create_dir_all(&cwd).unwrap();
        let o = formcage_bin()
            .current_dir(&cwd)
            .args([
                "surface",
                "--object",
                part.to_str().unwrap(),
                "--fingers",
                FINGERS,
                "--nx",
                "16",
                "--ntheta",
                "8",
                "--backend",
                "cpu",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let written = tree(&cwd);
        assert!(
            written.iter().all(|n| n.starts_with("out")),
            "{name}: {written:?}"
        );
        assert!(written.iter().any(|n| n.ends_with("surface.json")));
        std::fs::remove_dir_all(&cwd).unwrap();
    }
    assert!(!Path::new("/tmp/evil-abs").exists());
}

#[test]
fn design_keeps_every_part_of_one_name_and_exits_2_when_nothing_fits() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a.json");
    let b = d.path().join("b.json");
    std::fs::write(
        &a,
        r#"{"name": "same", "vertices": [[-1, -0.6], [1, -0.6], [0.1, 1.0]]}"#,
    )
    .unwrap();
    std::fs::write(
        &b,
        r#"{"name": "same", "vertices": [[-1, -0.7], [1.1, -0.6], [0.1, 1.1]]}"#,
    )
    .unwrap();
    let out = d.path().join("design");
    // --offset 0:0 (the documented default) is accepted as a single value.
    let o = run(&[
        "design",
        "--objects",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--spacing",
        "0.5:0.7",
        "--offset",
        "0:0",
        "--step",
        "0.1",
        "--nx",
        "96",
        "--ntheta",
        "120",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(o.status.code(), Some(0), "{err}");
    for dir in ["chosen/same", "chosen/same-2"] {
        assert!(
            out.join(dir).join("report.json").exists(),
            "{dir}: {:?}",
            tree(&out)
        );
    }
    assert!(out.join("design.json").exists());
    // A stroke that never closes on the part: every placement is escape, nothing to
    // recommend, exit 2.
    let out2 = d.path().join("none");
    let o = run(&[
        "design",
        "--objects",
        a.to_str().unwrap(),
        "--stroke",
        "0:0.001",
        "--nx",
        "64",
        "--ntheta",
        "64",
        "--backend",
        "cpu",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(out2.join("design.json").exists());
    assert!(!out2.join("chosen").exists());
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_stdout_is_one_line() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let bin = env!("CARGO_BIN_EXE_formcage");
    // `true` exits at once, so the report is written to a pipe nobody reads.
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "{bin} analyze --object {} --fingers {FINGERS} --nx 64 --ntheta 64 --backend cpu --json --out {} | true; exit ${{PIPESTATUS[0]}}",
            tri(),
            out.display()
        ))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(!err.contains("panicked") && !err.contains("error"), "{err}");
    assert_eq!(o.status.code(), Some(0), "{err}");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!("{bin} parts > /dev/full"))
        .output()
        .unwrap();
    one_line_failure(&o, "writing to stdout");
}

#[test]
fn a_late_failure_is_refused_up_front() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = run(&[
        "analyze",
        "--object",
        &tri(),
        "--fingers",
        FINGERS,
        "--nx",
        "64",
        "--ntheta",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    one_line_failure(&o, "at least 2 samples");
    assert!(!out.exists());
}

#[test]
fn parse_and_os_errors_are_one_line() {
    let d = tempfile::tempdir().unwrap();
    let g = d.path().join("g.toml");
    std::fs::write(&g, "fingers = [1, 2, 3\nstroke = \n").unwrap();
    let out = d.path().join("o");
    let o = run(&[
        "surface",
        "--object",
        &tri(),
        "--gripper",
        g.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    one_line_failure(&o, "g.toml");
    let o = run(&[
        "surface",
        "--object",
        "/no/such/part.json",
        "--fingers",
        FINGERS,
        "--out",
        out.to_str().unwrap(),
    ]);
    one_line_failure(&o, "No such file");
    assert_eq!(stderr(&o).matches("os error").count(), 1, "{}", stderr(&o));
}

/// A command line that does not parse: one line on stderr, nothing on stdout, and exit 64
/// (EX_USAGE), apart from 1 (an error) and 2 (`adjust`/`design` found nothing), so that a
/// script can tell the three apart. `--help` and `--version` still print and exit 0.
#[test]
fn usage_errors_are_one_line_with_their_own_status() {
    for (args, needle) in [
        (
            &["adjust", "--max-steps", "x"][..],
            "formcage: error: invalid value 'x' for '--max-steps <MAX_STEPS>': \
             invalid digit found in string",
        ),
        (&["surface", "--foo"][..], "unexpected argument '--foo'"),
        (
            &["surface", "--objet", "a.json"][..],
            "(tip: a similar argument exists: '--object')",
        ),
        (
            &["surface", "--object"][..],
            "a value is required for '--object",
        ),
        (
            &["surface", "--backend", "fast"][..],
            "unknown backend 'fast'",
        ),
        (&["bogus"][..], "unrecognized subcommand 'bogus'"),
        (&[][..], "no command given; one of demo, surface,"),
    ] {
        let o = run(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(64), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err}");
        assert!(err.starts_with("formcage: error: "), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: lacks '{needle}': {err}");
        assert!(o.stdout.is_empty(), "{args:?}: wrote to stdout");
    }
    for args in [
        &["--help"][..],
        &["-h"][..],
        &["surface", "--help"][..],
        &["help", "adjust"][..],
        &["--version"][..],
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).is_empty(), "{args:?}: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("Usage: formcage") || text.starts_with("formcage "),
            "{args:?}: {text}"
        );
    }
}

#[test]
fn a_rerun_replaces_the_whole_analysis_folder() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let analyze = |part: &str| {
        run(&[
            "analyze",
            "--object",
            part,
            "--fingers",
            "-0.3,0.3,-0.3,0.3",
            "--nx",
            "96",
            "--ntheta",
            "96",
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let concave = assets().join("parts/concave.json");
    let o = analyze(concave.to_str().unwrap());
    assert!(o.status.success(), "{}", stderr(&o));
    // A pose picture the next run will not draw.
    std::fs::write(out.join("pose_9.png"), b"old").unwrap();
    let v = d.path().join("v.json");
    std::fs::write(&v, r#"{"vertices": [[-1, -0.6], [1, -0.6], [0.1, 1.0]]}"#).unwrap();
    let o = analyze(v.to_str().unwrap());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("pose_9.png").exists());
    assert!(temporaries(&out).is_empty());
    // Every basin with a picture, and the bowl figure.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let n = report["basins"].as_array().unwrap().len().min(3);
    for k in 1..=n {
        assert!(out.join(format!("pose_{k}.png")).exists());
    }
    assert!(out.join("figure_bowl.png").exists());
}

#[test]
fn ignored_settings_are_warned_about() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut args = surface_args(out.to_str().unwrap(), "", ("16", "8"));
    let part = tri();
    args[2] = &part;
    args.extend(["--adapter", "nvidia"]);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: the adapter 'nvidia' is ignored"),
        "{}",
        stderr(&o)
    );
    let o = formcage_bin()
        .env("WGPU_BACKEND", "no-such-api")
        .args([
            "surface",
            "--object",
            &part,
            "--fingers",
            FINGERS,
            "--nx",
            "16",
            "--ntheta",
            "8",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("WGPU_BACKEND='no-such-api' names no backend"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn adjust_without_a_v_bottom_exits_2() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    // A stroke that never closes on the part: no basin to adjust from.
    let o = run(&[
        "adjust",
        "--object",
        &tri(),
        "--fingers",
        FINGERS,
        "--stroke",
        "0:0.001",
        "--nx",
        "48",
        "--ntheta",
        "48",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(out.join("adjust.json").exists());
    assert!(out.join("before/report.json").exists());
    assert!(!out.join("after").exists());
}

#[test]
fn the_bowl_is_drawn_when_the_deepest_cage_wraps_theta() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let a = assets();
    let o = run(&[
        "analyze",
        "--object",
        a.join("parts/concave.json").to_str().unwrap(),
        "--gripper",
        a.join("grippers/concave.toml").to_str().unwrap(),
        "--nx",
        "256",
        "--ntheta",
        "360",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // The bundled concave part's deepest cage crosses the theta seam (the case that used
    // to be skipped silently).
    assert_eq!(report["basins"][0]["cage"]["bbox"]["wraps"], true);
    assert!(out.join("figure_bowl.png").exists(), "{:?}", tree(&out));
}

/// An output is renamed into place only over a regular file that is not an input of the
/// run: a device node, a FIFO or a folder there, or the input itself under its own name or
/// a hard link, is refused with one line and left as it was.
#[test]
fn outputs_never_replace_devices_fifos_folders_or_inputs() {
    use std::os::unix::fs::FileTypeExt;
    let d = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/cad/slot_lwpolyline.dxf");
    let victim = d.path().join("victim.dxf");
    std::fs::copy(&src, &victim).unwrap();
    let before = std::fs::read(&victim).unwrap();
    let v = victim.to_str().unwrap();
    let import_to = |out: &Path| run(&["import", v, "--out", out.to_str().unwrap()]);
    one_line_failure(&import_to(&victim), "is an input of this run");
    let link = d.path().join("link.json");
    std::fs::hard_link(&victim, &link).unwrap();
    one_line_failure(&import_to(&link), "is an input of this run");
    assert_eq!(std::fs::read(&victim).unwrap(), before);
    let fifo = d.path().join("part.json");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    one_line_failure(&import_to(&fifo), "not a regular file");
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    let folder = d.path().join("folder.json");
    std::fs::create_dir(&folder).unwrap();
    one_line_failure(&import_to(&folder), "not a regular file");
    // A file of a surface folder that is a folder itself.
    let out = d.path().join("s");
    std::fs::create_dir_all(out.join("surface.npy")).unwrap();
    let o = run(&surface_args(out.to_str().unwrap(), &tri(), ("16", "8")));
    one_line_failure(&o, "not a regular file");
    assert!(out.join("surface.npy").is_dir());
    assert!(!out.join("surface.json").exists());
    let root = Command::new("id").arg("-u").output().unwrap().stdout == b"0\n";
    if !root {
        eprintln!("skipped the device node: mknod needs root");
        return;
    }
    let node = d.path().join("null.json");
    assert!(Command::new("mknod")
        .args([node.to_str().unwrap(), "c", "1", "3"])
        .status()
        .unwrap()
        .success());
    one_line_failure(&import_to(&node), "not a regular file");
    assert!(std::fs::symlink_metadata(&node)
        .unwrap()
        .file_type()
        .is_char_device());
}

/// A count of starts beyond memory is refused before anything is drawn, with one line:
/// `verify --report`, `verify` and `analyze --verify` alike (it had panicked with a
/// capacity overflow).
#[test]
fn a_count_of_starts_beyond_memory_is_one_line() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("a");
    let o = out.to_str().unwrap();
    let t = tri();
    let analyze = [
        "analyze",
        "--object",
        &t,
        "--fingers",
        FINGERS,
        "--nx",
        "64",
        "--ntheta",
        "72",
        "--backend",
        "cpu",
        "--out",
        o,
    ];
    assert!(run(&analyze).status.success());
    let huge = u64::MAX.to_string();
    let o2 = d.path().join("v");
    let v = o2.to_str().unwrap();
    let r = run(&["verify", "--report", o, "--starts", &huge, "--out", v]);
    one_line_failure(&r, "MiB are available");
    assert!(!o2.exists());
    // Zero basins would check nothing, as zero starts would.
    let r = run(&["verify", "--report", o, "--basins", "0", "--out", v]);
    one_line_failure(&r, "--basins must be at least 1");
    let mut with_verify = analyze.to_vec();
    with_verify.extend(["--verify", "1000000000000"]);
    one_line_failure(&run(&with_verify), "MiB are available");
}
