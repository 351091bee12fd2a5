//! `plan --verify N` and `verify --plan DIR` (issue 31 item 11): a plan made from a
//! rendered bundled part squeezes into its grasp from the planned start and from poses
//! around it within the margin; `verify --plan` reads the folder back and agrees; a
//! plan.json edited so its files disagree is refused naming the field, and one whose
//! start was moved (consistently with the gripper) out of the funnel is judged a miss.

use std::path::{Path, PathBuf};

use formcage::plan::{self, verify, Scale};
use formcage::verify::EngineOptions;
use formcage::{pipeline, Origin};
use serde_json::Value;

use crate::common::{assets, formcage_bin};

const PX_MM: f64 = 0.25;

/// The bundled part `name` rendered dark on light at 4 px per mm, 25 degrees, into
/// `dir/name.png`.
fn rendered(name: &str, dir: &Path) -> PathBuf {
    let (part, _) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
    let scale = Scale::px_mm(PX_MM).unwrap();
    let side = (part.diameter() / PX_MM * 1.4).ceil() as usize + 20;
    let o = scale.to_world([side as f64 / 2.0 + 0.3, side as f64 / 2.0 - 0.2]);
    let px = plan::synth::part_in_image(&part, [o[0], o[1], 25f64.to_radians()], &scale);
    let img = plan::synth::render(&px, side, side, 40.0, 210.0);
    let g = image::GrayImage::from_fn(side as u32, side as u32, |u, v| {
        image::Luma([img.at(u as usize, v as usize).round() as u8])
    });
    let path = dir.join(format!("{name}.png"));
    g.save(&path).unwrap();
    path
}

fn plan_cli(image: &Path, name: &str, out: &Path, verify: Option<usize>) {
    let mut cmd = formcage_bin();
    cmd.arg("plan")
        .arg("--image")
        .arg(image)
        .args(["--px-mm", &PX_MM.to_string(), "--gripper"])
        .arg(assets().join(format!("grippers/{name}.toml")))
        .args([
            "--nx",
            "256",
            "--ntheta",
            "360",
            "--backend",
            "cpu",
            "--out",
        ])
        .arg(out);
    if let Some(n) = verify {
        cmd.args(["--verify", &n.to_string()]);
    }
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "plan: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn plan_verify_and_verify_plan_end_at_the_grasp() {
    let d = tempfile::tempdir().unwrap();
    let img = rendered("triangle", d.path());
    let out = d.path().join("plan");
    plan_cli(&img, "triangle", &out, Some(8));
    let p = read_json(&out.join("plan.json"));
    let v = &p["verify"];
    assert_eq!(v["squeezes"], 9, "{v}");
    assert_eq!(v["ok"], 9, "{v}");
    assert_eq!(v["around"], 8);
    assert_eq!(v["start_ok"], true);
    let vj = read_json(&out.join("verify.json"));
    assert_eq!(vj["squeezes"].as_array().unwrap().len(), 9);
    assert_eq!(vj["squeezes"][0]["start"]["x"], p["start"]["x"]);

    // verify --plan reads the folder back: the same 9 squeezes, all at the grasp.
    let again = d.path().join("again");
    let o = formcage_bin()
        .args(["verify", "--plan"])
        .arg(&out)
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "verify --plan: {err}");
    assert!(err.contains("ended at the grasp"), "{err}");
    let vj2 = read_json(&again.join("verify.json"));
    assert_eq!(vj2["summary"]["ok"], 9, "{}", vj2["summary"]);
    assert_eq!(vj2["squeezes"], vj["squeezes"]);
}

#[test]
fn verify_plan_without_verify_squeezes_the_start() {
    let d = tempfile::tempdir().unwrap();
    let img = rendered("convex39", d.path());
    let out = d.path().join("plan");
    plan_cli(&img, "convex39", &out, None);
    assert!(read_json(&out.join("plan.json")).get("verify").is_none());
    assert!(!out.join("verify.json").exists());
    let (_, report, check) = verify::verify_dir(&out, None, &EngineOptions::default()).unwrap();
    assert_eq!(report.squeezes.len(), 1);
    assert!(check.start_ok && check.all_ok(), "{check:?}");
}

/// The plan folder `src` copied to `dst` with plan.json changed by `edit`.
fn tampered(src: &Path, dst: &Path, edit: impl Fn(&mut Value)) -> PathBuf {
    std::fs::create_dir_all(dst).unwrap();
    for f in ["report.json", "part.json"] {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
    let mut p = read_json(&src.join("plan.json"));
    edit(&mut p);
    std::fs::write(dst.join("plan.json"), p.to_string()).unwrap();
    dst.to_path_buf()
}

fn add(v: &mut Value, by: f64) {
    *v = (v.as_f64().unwrap() + by).into();
}

#[test]
fn a_tampered_plan_is_refused_or_missed() {
    let d = tempfile::tempdir().unwrap();
    let img = rendered("triangle", d.path());
    let out = d.path().join("plan");
    plan_cli(&img, "triangle", &out, None);
    let eng = EngineOptions::default();
    let refused = |name: &str, edit: &dyn Fn(&mut Value), field: &str| {
        let dir = tampered(&out, &d.path().join(name), edit);
        let e = verify::verify_dir(&dir, None, &eng)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{name}: {e}");
        assert!(!e.contains('\n'), "{name}: {e}");
        // The CLI: one line, exit 1, nothing written.
        let o = formcage_bin()
            .args(["verify", "--plan"])
            .arg(&dir)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{name}");
        assert!(!dir.join("verify.json").exists(), "{name}");
        eprintln!("{name}: {e}");
    };
    refused("grasp", &|p| add(&mut p["grasp"]["x"], 0.5), "grasp");
    refused(
        "basin",
        &|p| p["grasp"]["basin"] = 999.into(),
        "grasp.basin",
    );
    refused("start", &|p| add(&mut p["start"]["x"], 1.0), "start");
    refused(
        "pose",
        &|p| add(&mut p["part"]["pose"]["x_mm"], 1.0),
        "part.pose",
    );
    refused("none", &|p| p["grasp"] = Value::Null, "no grasp");

    // The start moved well outside the funnel, with the gripper moved to match: the part
    // is squeezed from there and does not end at the grasp.
    let plan0 = read_json(&out.join("plan.json"));
    let phi = plan0["gripper"]["angle_deg"].as_f64().unwrap().to_radians();
    let dx = 40.0;
    let dir = tampered(&out, &d.path().join("moved"), |p| {
        add(&mut p["start"]["x"], dx);
        add(&mut p["gripper"]["x_mm"], -dx * phi.cos());
        add(&mut p["gripper"]["y_mm"], -dx * phi.sin());
    });
    let (_, report, check) = verify::verify_dir(&dir, None, &eng).unwrap();
    assert!(!check.start_ok, "{check:?}");
    assert_eq!(check.misses, 1, "{check:?}");
    assert!(!report.squeezes[0].ok);
}
