//! report.json's shape, the summary, and the pictures (red cage outlines, marked minima,
//! contacts in the pose picture).

use crate::common::{REPORT_BASIN_KEYS, REPORT_KEYS, V_TRIANGLE};
use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::eval::cpu;
use formcage::output::pictures::{pose_picture, surface_with_cages};
use formcage::{GridAxes, Gripper, Origin, Part, Stroke};
use image::{Rgba, RgbaImage};

fn setup() -> (Part, Gripper, formcage::Surface) {
    let tri = Part::from_vertices("tri", "mm", &V_TRIANGLE, Origin::Centroid).unwrap();
    let g = Gripper::new([-0.3, 0.3, -0.3, 0.3], 0.0, Stroke::default()).unwrap();
    let s = cpu::evaluate(&tri, &g, &GridAxes::new(-1.6, 1.6, 161, 180).unwrap());
    (tri, g, s)
}

#[test]
fn report_json_has_the_issue_fields_sorted_by_depth() {
    let (p, g, s) = setup();
    let opts = AnalyzeOptions {
        dv: Some(0.01),
        ..Default::default()
    };
    let r = analyze(&s, &p, &g, &opts).unwrap();
    let j: serde_json::Value = serde_json::to_value(&r).unwrap();
    assert_eq!(j["schema_version"], 2);
    for k in REPORT_KEYS {
        assert!(!j[k].is_null(), "{k}");
    }
    let bs = j["basins"].as_array().unwrap();
    assert!(!bs.is_empty());
    for b in bs {
        for k in REPORT_BASIN_KEYS {
            assert!(!b[k].is_null(), "{k}");
        }
        assert!(["v", "round", "flat"].contains(&b["bottom"].as_str().unwrap()));
        // The outline is stored once per cage, in the report's `cages`, not on the basin.
        assert!(b["cage"]["outline"].is_null());
        let id = b["cage"]["id"].as_u64().unwrap();
        let cage = j["cages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"].as_u64() == Some(id))
            .expect("the basin's cage in cages");
        assert!(cage["outline"].as_array().is_some_and(|o| !o.is_empty()));
        let st = &b["stepped"];
        let cap = b["capture_level"].as_f64().unwrap();
        let lvl = st["level"].as_f64().unwrap();
        assert!(lvl < cap && lvl >= cap - 0.01 - 1e-9);
    }
    let depths: Vec<f64> = bs.iter().map(|b| b["depth"].as_f64().unwrap()).collect();
    assert!(depths.windows(2).all(|w| w[0] >= w[1]));
    let text = r.summary();
    assert!(
        text.contains("basin") && text.contains("bottom v"),
        "{text}"
    );
    // Every sampled squeeze in the deepest cage ends at one of its minima (and a squeeze
    // that reaches none says why).
    for run in &r.basins[0].squeeze {
        assert!(run.reached.is_some(), "{run:?}");
        assert!(run.reason.is_none());
        assert!(run.end.g <= run.start.g);
    }
}

#[test]
fn pictures_show_cages_minima_and_contacts() {
    let (p, g, s) = setup();
    let r = analyze(&s, &p, &g, &AnalyzeOptions::default()).unwrap();
    let base = RgbaImage::from_pixel(
        s.axes.nx() as u32,
        s.axes.ntheta() as u32,
        Rgba([128, 128, 128, 255]),
    );
    let img = surface_with_cages(&base, &s, &r);
    assert!(img.width() >= 161 && img.width().is_multiple_of(161));
    let red = img.pixels().filter(|p| p.0 == [230, 20, 20, 255]).count();
    let white = img.pixels().filter(|p| p.0 == [255, 255, 255, 255]).count();
    assert!(red > 100 && white > 0, "red {red} white {white}");
    let b = &r.basins[0];
    let edge = b.cage.outline[0][0];
    let pose = pose_picture(
        &p,
        &g,
        (b.min.x, b.min.theta),
        Some((edge[0], edge[1])),
        None,
        300,
    );
    assert_eq!((pose.width(), pose.height()), (600, 300));
    let contacts = pose.pixels().filter(|p| p.0 == [230, 20, 20, 255]).count();
    let outline = pose.pixels().filter(|p| p.0 == [30, 80, 200, 255]).count();
    assert!(contacts > 20 && outline > 100);
    if let Ok(dir) = std::env::var("FORMCAGE_PICTURES") {
        img.save(format!("{dir}/cages.png")).unwrap();
        pose.save(format!("{dir}/pose.png")).unwrap();
    }
}

/// report.json stores each cage's outline once (version 2) and reads back into the same
/// report; a version-1 report (the outline on every basin, no `cages`) reads into it too.
#[test]
fn cage_outlines_are_stored_once_and_both_versions_read_back() {
    let (p, g, s) = setup();
    let r = analyze(&s, &p, &g, &AnalyzeOptions::default()).unwrap();
    let text = serde_json::to_string(&r).unwrap();
    let mut back: formcage::analysis::Report = serde_json::from_str(&text).unwrap();
    back.restore_outlines();
    assert_eq!(back, r);
    // Version 1: outlines on the basins, no cages.
    let mut v1: serde_json::Value = serde_json::from_str(&text).unwrap();
    v1["schema_version"] = 1.into();
    v1.as_object_mut().unwrap().remove("cages");
    for (k, b) in v1["basins"].as_array_mut().unwrap().iter_mut().enumerate() {
        b["cage"]["outline"] = serde_json::to_value(&r.basins[k].cage.outline).unwrap();
    }
    let mut old: formcage::analysis::Report = serde_json::from_value(v1).unwrap();
    old.restore_outlines();
    assert_eq!(old.basins, r.basins);
    assert_eq!(old.cages, r.cages);
}

/// A pose picture with a finger tolerance draws each finger's interval [f - d, f + d] in
/// green at the picture's scale, and nothing green without one.
#[test]
fn pose_pictures_draw_the_finger_tolerance_intervals() {
    let (p, g, s) = setup();
    let r = analyze(&s, &p, &g, &AnalyzeOptions::default()).unwrap();
    let b = &r.basins[0];
    let green = |img: &RgbaImage| -> Vec<(u32, u32)> {
        img.enumerate_pixels()
            .filter(|(_, _, px)| px.0 == [20, 150, 60, 255])
            .map(|(x, y, _)| (x, y))
            .collect()
    };
    let plain = pose_picture(&p, &g, (b.min.x, b.min.theta), None, None, 300);
    assert!(green(&plain).is_empty());
    // The picture's scale, as pose_picture sets it.
    let fx = g.fingers().iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let half = 1.25 * (p.radius() + g.finger_radius() + fx.max(b.min.x.abs()));
    let scale = 300.0 / (2.0 * half);
    let d = 0.05 * fx;
    let img = pose_picture(&p, &g, (b.min.x, b.min.theta), None, Some(d), 300);
    let marks = green(&img);
    assert!(!marks.is_empty());
    // Each plate's two intervals: their columns span 2 d (in pixels) each, give or take
    // a pixel at either end.
    for plate in [0..150u32, 150..300] {
        let mut cols: Vec<u32> = marks
            .iter()
            .filter(|(_, y)| plate.contains(y))
            .map(|&(x, _)| x)
            .collect();
        cols.sort_unstable();
        cols.dedup();
        let want = 2.0 * (2.0 * d * scale + 1.0);
        assert!(
            (cols.len() as f64 - want).abs() <= 4.0,
            "{} columns, want {want}",
            cols.len()
        );
    }
}
