//! `formcage plan` end to end (issue 31): exit 0 with plan.json and plan.png on a bundled
//! image; exit 2 with the one-line hint and the folder written when no V-bottom in form
//! closure exists; every error one line, status 1 (or the usage status for flags clap
//! refuses), and nothing written.

use std::path::Path;
use std::process::Output;

use crate::common::{assets, formcage_bin};

fn plan(args: &[&str]) -> Output {
    formcage_bin()
        .arg("plan")
        .args(args)
        .output()
        .expect("run formcage plan")
}

fn image(name: &str) -> String {
    assets()
        .join("images")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// The files in `dir` (none if it does not exist), temporaries included.
fn files_in(dir: &Path) -> Vec<String> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => vec![],
    }
}

const GRID: [&str; 4] = ["--nx", "256", "--ntheta", "360"];

#[test]
fn plan_writes_plan_json_and_png_on_a_bundled_image() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("convex39");
    let img = image("convex39.png");
    let mut args = vec!["--image", &img, "--px-mm", "0.2", "--fingers=-15,15,-15,15"];
    args.extend(GRID);
    args.extend(["--json", "--out", out.to_str().unwrap()]);
    let o = plan(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let files = files_in(&out);
    for f in ["plan.json", "plan.png", "part.json", "report.json"] {
        assert!(files.iter().any(|x| x == f), "{f} missing: {files:?}");
    }
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(json, on_disk);
    assert_eq!(json["schema_version"], 1);
    assert_eq!(json["grasp"]["form_closure"], true);
    assert!(json["gripper"]["opening_mm"].as_f64().unwrap() > 0.0);
    assert!(err.contains("gripper at ("), "{err}");
    // The contour as a part file every command reads.
    let part = formcage::Part::load(&out.join("part.json"), formcage::Origin::Centroid).unwrap();
    assert!(part.vertices().len() >= 10);
}

#[test]
fn plan_exits_2_with_a_hint_when_no_v_bottom() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("far");
    let img = image("triangle.png");
    // The triangle is 60 mm wide: fingers at +-80 mm never touch it.
    let mut args = vec![
        "--image",
        &img,
        "--px-mm",
        "0.25",
        "--fingers=-80,80,-80,80",
    ];
    args.extend(GRID);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = plan(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains("no V-bottom in form closure")
            && last.contains("formcage adjust")
            && last.contains(out.to_str().unwrap()),
        "{err}"
    );
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert!(
        plan["grasp"].is_null() && plan["gripper"].is_null(),
        "{plan}"
    );
    assert!(out.join("plan.png").is_file());
}

#[test]
fn plan_errors_are_one_line_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let img = image("convex39.png");
    let h = d.path().join("h.json");
    std::fs::write(&h, "[[0.2, 0, 0], [0, -0.2, 0], [0, 0, 1]]").unwrap();
    let missing = d.path().join("missing.png");
    let fingers = "--fingers=-15,15,-15,15";
    let cases: Vec<(Vec<&str>, &str, i32)> = vec![
        (
            vec![
                "--image",
                missing.to_str().unwrap(),
                "--px-mm",
                "0.2",
                fingers,
            ],
            "missing.png",
            1,
        ),
        (
            vec![
                "--image",
                &img,
                "--px-mm",
                "0.2",
                "--homography",
                h.to_str().unwrap(),
                fingers,
            ],
            "--homography",
            64,
        ),
        (
            vec![
                "--image",
                &img,
                "--px-mm",
                "0.2",
                fingers,
                "--threshold",
                "300",
            ],
            "--threshold",
            1,
        ),
        (
            vec!["--image", &img, "--px-mm", "0.2", fingers, "--threshold=-1"],
            "--threshold",
            1,
        ),
        (vec!["--image", &img, fingers], "--px-mm", 64),
        (vec!["--image", &img, "--px-mm", "0.2"], "--fingers", 1),
    ];
    for (k, (args, needle, code)) in cases.into_iter().enumerate() {
        let out = d.path().join(format!("out{k}"));
        let mut all = args.clone();
        all.extend(GRID);
        all.extend(["--out", out.to_str().unwrap()]);
        let o = plan(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
        assert!(!out.exists(), "{args:?}: wrote {:?}", files_in(&out));
        eprintln!("{args:?}: {}", err.trim_end());
    }
}
