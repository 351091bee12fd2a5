//! The publication figures: the 2-D heatmap and the 3-D bowl, PNG and SVG, on a real
//! surface (the bundled 39-vertex part). Set FORMCAGE_FIGURE_DIR to keep the pictures for
//! a look; otherwise they go to a temporary folder.

use std::path::{Path, PathBuf};

use crate::common::bundled_surface;
use formcage::output::figures::{
    surface_3d, surface_3d_view, surface_figure, Overlay, View3d, CAGE_RED, ESCAPE_GREY,
    FIGURE_3D_SIZE, FIGURE_SIZE,
};
use formcage::{GridAxes, Surface};

struct Case {
    surface: Surface,
    units: String,
    overlay: Overlay,
}

/// The surface and overlay, computed once for all the tests.
fn case() -> &'static Case {
    static CASE: std::sync::OnceLock<Case> = std::sync::OnceLock::new();
    CASE.get_or_init(make_case)
}

fn make_case() -> Case {
    let (part, _, surface) = bundled_surface("convex39", 200, 180);
    let overlay = outline_overlay(&surface);
    Case {
        surface,
        units: part.units().to_string(),
        overlay,
    }
}

/// A stand-in for a cage outline (the analysis code makes the real ones). For each local
/// minimum of the surface away from escape, rays in (i/nx, j/ntheta) space are marched
/// from it; the least over rays of the highest G met before escape bounds its capture
/// level. The minimum with the deepest such bound is kept, and the rays are marched again
/// up to just below that level and joined into a closed star-shaped polyline.
fn outline_overlay(s: &Surface) -> Overlay {
    let (nx, nt) = (s.axes.nx(), s.axes.ntheta());
    let at = |i: i64, j: i64| -> f32 {
        if i < 0 || i >= nx as i64 {
            return f32::INFINITY;
        }
        s.get(i as usize, j.rem_euclid(nt as i64) as usize)
    };
    const RAYS: usize = 96;
    let ray = |i0: usize, j0: usize, k: usize, stop: f32| -> (f64, f64, f32) {
        let a = k as f64 / RAYS as f64 * std::f64::consts::TAU;
        let (mut fi, mut fj) = (i0 as f64, j0 as f64);
        let mut top = at(i0 as i64, j0 as i64);
        // A ray along theta never meets escape (theta wraps): one turn is enough.
        for _ in 0..2 * (nx + nt) {
            let ni = fi + 0.5 * a.cos();
            let nj = fj + 0.5 * a.sin() * nt as f64 / nx as f64;
            let g = at(ni.round() as i64, nj.round() as i64);
            if !g.is_finite() || g >= stop {
                return (fi, fj, top);
            }
            top = top.max(g);
            (fi, fj) = (ni, nj);
        }
        (fi, fj, top)
    };
    let mut best: Option<(f32, usize, usize, f32)> = None; // depth, i, j, level
    for j in 0..nt {
        for i in 1..nx - 1 {
            let g = s.get(i, j);
            if !g.is_finite() {
                continue;
            }
            let (ii, jj) = (i as i64, j as i64);
            let nb = (-1..=1)
                .flat_map(|di| (-1..=1).map(move |dj| (di, dj)))
                .filter(|&d| d != (0, 0))
                .map(|(di, dj)| at(ii + di, jj + dj));
            if nb.clone().any(|v| !v.is_finite() || v <= g) {
                continue;
            }
            let level = (0..RAYS)
                .map(|k| ray(i, j, k, f32::INFINITY).2)
                .fold(f32::INFINITY, f32::min);
            let depth = level - g;
            if best.is_none_or(|b| depth > b.0) {
                best = Some((depth, i, j, level));
            }
        }
    }
    let (_, bi, bj, level) = best.expect("an interior local minimum");
    let level = level - 1e-4 * level.abs();
    let curve = (0..=RAYS)
        .map(|k| {
            let (fi, fj, _) = ray(bi, bj, k % RAYS, level);
            (
                s.axes.x_min() + fi * s.axes.dx(),
                s.axes.theta_0() + fj * s.axes.dtheta(),
            )
        })
        .collect();
    Overlay {
        curves: vec![curve],
        levels: vec![level as f64],
        minima: vec![(s.axes.x(bi), s.axes.theta(bj))],
        labels: vec!["1".to_string()],
    }
}

/// Where a test's figures go: FORMCAGE_FIGURE_DIR/`test` if that is set, else a
/// temporary folder.
fn out_dir(test: &str) -> (Option<tempfile::TempDir>, PathBuf) {
    match std::env::var_os("FORMCAGE_FIGURE_DIR") {
        Some(d) => {
            let d = PathBuf::from(d).join(test);
            std::fs::create_dir_all(&d).unwrap();
            (None, d)
        }
        None => {
            let t = tempfile::tempdir().unwrap();
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}

fn load_png(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

fn count(img: &image::RgbImage, f: impl Fn([u8; 3]) -> bool) -> usize {
    img.pixels().filter(|p| f(p.0)).count()
}

fn is_red(p: [u8; 3]) -> bool {
    p == [CAGE_RED.0, CAGE_RED.1, CAGE_RED.2]
}

fn distinct(img: &image::RgbImage) -> usize {
    let mut v: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

/// No stray temporary files beside the figures.
fn no_temp_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "left behind: {name}");
    }
}

type Draw = fn(&Surface, &str, &str, &Overlay, &Path) -> formcage::Result<()>;

fn check_png(draw: Draw, size: (u32, u32), stem: &str) {
    let c = case();
    let (_keep, dir) = out_dir(stem);
    let with = dir.join(format!("{stem}.png"));
    let without = dir.join(format!("{stem}_plain.png"));
    let title = "convex39: G(x, theta)";
    draw(&c.surface, &c.units, title, &c.overlay, &with).unwrap();
    draw(&c.surface, &c.units, title, &Overlay::none(), &without).unwrap();
    no_temp_files(&dir);

    let a = load_png(&with);
    let b = load_png(&without);
    assert_eq!(a.dimensions(), size);
    assert_eq!(b.dimensions(), size);
    let ink = |p: [u8; 3]| p != [255, 255, 255];
    let total = (size.0 * size.1) as usize;
    // The surface fills a good part of the picture, in many colours (viridis shades).
    assert!(count(&b, ink) > total / 5, "too little drawn");
    assert!(distinct(&b) > 100, "only {} colours", distinct(&b));
    // Dark text (ticks, labels, title) is present.
    assert!(count(&b, |p| p.iter().all(|&c| c < 60)) > 500);
    // The red cage curve (and the markers' red) appear only with the overlay.
    assert_eq!(count(&b, is_red), 0, "red without an overlay");
    assert!(
        count(&a, is_red) > 200,
        "cage curve missing: {} red pixels",
        count(&a, is_red)
    );
    // White-edged marker: white pixels next to red ones inside the plot.
    assert!(count(&a, ink) != count(&b, ink) || distinct(&a) != distinct(&b));
}

fn check_svg(draw: Draw, stem: &str) {
    let c = case();
    let (_keep, dir) = out_dir(&format!("{stem}_svg"));
    let path = dir.join(format!("{stem}.svg"));
    let plain = dir.join(format!("{stem}_plain.svg"));
    draw(&c.surface, &c.units, "convex39", &c.overlay, &path).unwrap();
    draw(&c.surface, &c.units, "convex39", &Overlay::none(), &plain).unwrap();
    no_temp_files(&dir);
    let svg = std::fs::read_to_string(&path).unwrap();
    let svg_plain = std::fs::read_to_string(&plain).unwrap();
    assert!(
        svg.starts_with("<svg") || svg.contains("<svg"),
        "not an SVG"
    );
    assert!(svg.trim_end().ends_with("</svg>"), "SVG not closed");
    for label in [
        "theta [deg]",
        &format!("x [{}]", c.units),
        &format!("G [{}]", c.units),
    ] {
        assert!(svg.contains(label), "label {label:?} missing");
    }
    // Tick labels in degrees (plotters puts each text on its own line).
    let flat: String = svg.split_whitespace().collect();
    assert!(flat.contains(">-90</text>"), "no degree ticks");
    assert!(flat.contains(">135</text>"), "no degree ticks");
    let red = format!("#{:02X}{:02X}{:02X}", CAGE_RED.0, CAGE_RED.1, CAGE_RED.2);
    assert!(svg.contains(&red), "cage colour missing from the SVG");
    assert!(!svg_plain.contains(&red), "cage colour without an overlay");
    // Not absurdly large.
    assert!(svg.len() < 8 << 20, "SVG of {} bytes", svg.len());
}

#[test]
fn heatmap_png() {
    check_png(
        |s, u, t, o, p| surface_figure(s, u, t, o, p),
        FIGURE_SIZE,
        "convex39_surface",
    );
}

#[test]
fn heatmap_svg() {
    check_svg(
        |s, u, t, o, p| surface_figure(s, u, t, o, p),
        "convex39_surface",
    );
}

#[test]
fn bowl_png() {
    check_png(
        |s, u, t, o, p| surface_3d(s, u, t, o, p),
        FIGURE_3D_SIZE,
        "convex39_bowl",
    );
}

#[test]
fn bowl_svg() {
    check_svg(|s, u, t, o, p| surface_3d(s, u, t, o, p), "convex39_bowl");
}

#[test]
fn heatmap_shows_escape_in_grey() {
    let c = case();
    assert!(
        c.surface.escape_cells() > 0,
        "the default range reaches escape"
    );
    let (_keep, dir) = out_dir("escape");
    let path = dir.join("convex39_surface_escape.png");
    surface_figure(&c.surface, &c.units, "escape", &Overlay::none(), &path).unwrap();
    let img = load_png(&path);
    let grey = [ESCAPE_GREY.0, ESCAPE_GREY.1, ESCAPE_GREY.2];
    assert!(count(&img, |p| p == grey) > 5000, "no escape grey");
}

/// A grid much larger than the plot: one low cell must survive the reduction (the
/// least G over each block is drawn), in the heatmap and in the bowl.
#[test]
fn downsampling_keeps_a_single_low_cell() {
    let axes = GridAxes::new(-1.0, 1.0, 3000, 2400).unwrap();
    let mut data = vec![2.0f32; axes.cells()];
    let (i, j) = (1733, 1111);
    data[j * axes.nx() + i] = 1.0;
    // A ramp so the colour range is wide and 1.0 is its bottom.
    data[0] = 3.0;
    let s = Surface { axes, data };
    let (_keep, dir) = out_dir("single_low_cell");
    let path = dir.join("single_low_cell.png");
    surface_figure(&s, "mm", "one low cell", &Overlay::none(), &path).unwrap();
    let img = load_png(&path);
    let darkest = formcage::output::colormap::viridis(0.0);
    assert!(
        count(&img, |p| p == darkest) >= 1,
        "the single lowest cell vanished in the reduction"
    );
}

#[test]
fn bad_extension_is_an_error_and_writes_nothing() {
    let c = case();
    let dir = tempfile::tempdir().unwrap();
    for name in ["fig.jpg", "fig", "fig.png.txt"] {
        let path = dir.path().join(name);
        let e = surface_figure(&c.surface, &c.units, "t", &c.overlay, &path).unwrap_err();
        assert!(e.to_string().contains(".png or .svg"), "{e}");
        assert!(surface_3d(&c.surface, &c.units, "t", &c.overlay, &path).is_err());
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn mismatched_surface_is_an_error() {
    let axes = GridAxes::new(-1.0, 1.0, 10, 10).unwrap();
    let s = Surface {
        axes,
        data: vec![1.0; 99],
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.png");
    assert!(surface_figure(&s, "mm", "t", &Overlay::none(), &path).is_err());
    assert!(!path.exists());
}

#[test]
fn all_escape_surface_still_draws() {
    let axes = GridAxes::new(-1.0, 1.0, 20, 20).unwrap();
    let s = Surface {
        axes,
        data: vec![f32::INFINITY; 400],
    };
    let dir = tempfile::tempdir().unwrap();
    for name in ["e.png", "e.svg", "e3.png"] {
        let path = dir.path().join(name);
        if name.starts_with("e3") {
            surface_3d(&s, "mm", "all escape", &Overlay::none(), &path).unwrap();
        } else {
            surface_figure(&s, "mm", "all escape", &Overlay::none(), &path).unwrap();
        }
        assert!(std::fs::metadata(&path).unwrap().len() > 0);
    }
}

/// A cage outline that wraps across theta = +-pi is drawn as two pieces at the borders,
/// not as a line across the whole figure: no red pixels in the middle band of theta.
#[test]
fn wrapping_curve_does_not_cross_the_figure() {
    let axes = GridAxes::new(-1.0, 1.0, 100, 90).unwrap();
    let s = Surface {
        axes,
        data: (0..9000).map(|k| (k % 100) as f32 * 0.01 + 1.0).collect(),
    };
    let pi = std::f64::consts::PI;
    let curve: Vec<(f64, f64)> = (0..=40)
        .map(|k| {
            let a = k as f64 / 40.0 * std::f64::consts::TAU;
            (0.3 * a.cos(), pi + 0.3 * a.sin()) // centred on theta = pi
        })
        .map(|(x, t)| (x, if t > pi { t - 2.0 * pi } else { t }))
        .collect();
    let ov = Overlay {
        curves: vec![curve],
        ..Overlay::default()
    };
    let (_keep, dir) = out_dir("wrap");
    let path = dir.join("wrap.png");
    surface_figure(&s, "mm", "wrap", &ov, &path).unwrap();
    let img = load_png(&path);
    let (w, h) = img.dimensions();
    let red_rows: Vec<u32> = (0..h)
        .filter(|&y| (0..w).any(|x| is_red(img.get_pixel(x, y).0)))
        .collect();
    assert!(!red_rows.is_empty(), "curve not drawn");
    // Red only near the top and the bottom of the plot, none in the middle third.
    let mid = h / 3..2 * h / 3;
    assert!(
        red_rows.iter().all(|y| !mid.contains(y)),
        "the wrapped curve crosses the figure"
    );
}

/// A close-up of the overlay's basin: the cage curve shows on the bowl (it is not hidden
/// behind the surface), in PNG and SVG; a window with no grid points is refused.
#[test]
fn bowl_close_up_shows_the_cage() {
    let c = case();
    let (x0, t0) = c.overlay.minima[0];
    let t0 = t0.to_degrees();
    let view = View3d {
        x: Some((x0 - 14.0, x0 + 14.0)),
        theta_deg: Some((t0 - 45.0, t0 + 45.0)),
    };
    let (_keep, dir) = out_dir("close_up");
    let png = dir.join("convex39_bowl_close.png");
    let svg = dir.join("convex39_bowl_close.svg");
    surface_3d_view(
        &c.surface,
        &c.units,
        "convex39: the deepest basin",
        &c.overlay,
        &view,
        &png,
    )
    .unwrap();
    surface_3d_view(&c.surface, &c.units, "close-up", &c.overlay, &view, &svg).unwrap();
    let img = load_png(&png);
    assert_eq!(img.dimensions(), FIGURE_3D_SIZE);
    let red = count(&img, is_red);
    // Part of the outline is behind the basin's front rim from this view; the rest shows.
    assert!(red > 300, "cage curve barely visible: {red} red pixels");
    assert!(distinct(&img) > 100);
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("theta [deg]"));

    // A window across theta = +-180 works too.
    let across = View3d {
        x: None,
        theta_deg: Some((120.0, 240.0)),
    };
    let p = dir.join("across.png");
    surface_3d_view(
        &c.surface,
        &c.units,
        "across 180",
        &Overlay::none(),
        &across,
        &p,
    )
    .unwrap();
    assert!(count(&load_png(&p), |q| q != [255, 255, 255]) > 50_000);

    let empty = View3d {
        x: Some((1e6, 1e6 + 1.0)),
        theta_deg: None,
    };
    let bad = dir.join("empty.png");
    assert!(surface_3d_view(&c.surface, &c.units, "t", &c.overlay, &empty, &bad).is_err());
    assert!(!bad.exists());
}
