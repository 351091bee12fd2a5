//! `formcage.plan`: a camera image as a numpy array to plan.json's dict, and the pixels'
//! conversion to the library's luma grid.
//!
//! The array is read in place through its strides (no contiguous copy is made, whatever
//! its layout), in one pass with the GIL held (so no Python thread writes it meanwhile),
//! into the one buffer the plan needs: the f32 luma grid of `formcage::plan::Luma`
//! (4 bytes a pixel). Everything after that runs with the GIL released.

use std::path::PathBuf;

use numpy::ndarray::{ArrayViewD, Axis};
use numpy::{
    PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use formcage::jobs::{self, Style};
use formcage::plan::{Luma, Scale};
use formcage::Origin;

use crate::{
    args, evaluator, grid_args, interrupt, invalid, json_to_py, lib_err, read_numbers, shape_text,
    warn, Part,
};

/// The order of a colour image's channels.
#[derive(Clone, Copy, PartialEq)]
enum Order {
    Rgb,
    Bgr,
}

/// Rec. 709 luma of an RGB triple.
#[inline]
fn luma709(r: f32, g: f32, b: f32) -> f32 {
    0.2126 * r + 0.7152 * g + 0.0722 * b
}

/// One pixel's channels (1, 3 or 4, each in 0..1) as luma on the 0-255 scale: colour by
/// the Rec. 709 weights, alpha composited over white, as image files are read.
#[inline]
fn pixel(c: &[f32], order: Order) -> f32 {
    let rgb = |c: &[f32]| match order {
        Order::Rgb => luma709(c[0], c[1], c[2]),
        Order::Bgr => luma709(c[2], c[1], c[0]),
    };
    255.0
        * match c.len() {
            1 => c[0],
            3 => rgb(c),
            _ => c[3] * rgb(c) + (1.0 - c[3]),
        }
}

/// The luma grid of a (H, W) or (H, W, C) view, each value scaled to 0..1 by `unit`; a
/// float value outside 0..1 (or NaN) is refused, naming its pixel.
fn to_luma<T: Copy>(
    a: &ArrayViewD<'_, T>,
    unit: impl Fn(T) -> f32,
    float: bool,
    order: Order,
) -> PyResult<Luma> {
    let (h, w) = (a.shape()[0], a.shape()[1]);
    let ch = if a.ndim() == 3 { a.shape()[2] } else { 1 };
    let mut data = Vec::with_capacity(h * w);
    let mut buf = [0f32; 4];
    let bad = |u: usize, v: usize, x: f32| {
        invalid(format!(
            "image: pixel (u {u}, v {v}) is {x}; float images are read on 0..1 (divide a \
             0-255 image by 255)"
        ))
    };
    for (v, row) in a.axis_iter(Axis(0)).enumerate() {
        if let (Some(s), 1) = (row.as_slice(), ch) {
            // A contiguous grey row (the common case): straight through.
            for (u, &x) in s.iter().enumerate() {
                let y = unit(x);
                if float && !(0.0..=1.0).contains(&y) {
                    return Err(bad(u, v, y));
                }
                data.push(255.0 * y);
            }
            continue;
        }
        for (u, px) in row.axis_iter(Axis(0)).enumerate() {
            for (k, &x) in px.iter().enumerate() {
                let y = unit(x);
                if float && !(0.0..=1.0).contains(&y) {
                    return Err(bad(u, v, y));
                }
                buf[k] = y;
            }
            data.push(pixel(&buf[..ch.max(1)], order));
        }
    }
    Luma::new(w, h, data).map_err(lib_err)
}

/// A numpy array (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) of uint8, uint16, float32 or
/// float64 as the luma grid; `order` names a colour image's channels.
fn read_image(obj: &Bound<'_, PyAny>, order: Order) -> PyResult<Luma> {
    let arr = obj.cast::<PyUntypedArray>().map_err(|_| {
        invalid(
            "image must be a numpy array (H, W) or (H, W, 3 or 4), as OpenCV or imageio give it",
        )
    })?;
    let dtype = arr.dtype();
    if dtype.kind() == b'c' {
        return Err(invalid("image: complex numbers are not pixels"));
    }
    let shape = arr.shape().to_vec();
    let channels_ok = match shape.len() {
        2 => true,
        3 => [1, 3, 4].contains(&shape[2]),
        _ => false,
    };
    if !channels_ok || shape[0] == 0 || shape[1] == 0 {
        return Err(invalid(format!(
            "image must have shape (H, W), (H, W, 3) or (H, W, 4), got shape {}",
            shape_text(&shape)
        )));
    }
    formcage::plan::raster::check_size(shape[1] as u64, shape[0] as u64).map_err(lib_err)?;
    macro_rules! read {
        ($t:ty, $unit:expr, $float:expr) => {{
            let a = arr.as_any().cast::<PyArrayDyn<$t>>()?.readonly();
            to_luma(&a.as_array(), $unit, $float, order)
        }};
    }
    let py = obj.py();
    if dtype.is_equiv_to(&numpy::dtype::<u8>(py)) {
        read!(u8, |x: u8| x as f32 / 255.0, false)
    } else if dtype.is_equiv_to(&numpy::dtype::<u16>(py)) {
        read!(u16, |x: u16| x as f32 / 65535.0, false)
    } else if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        read!(f32, |x: f32| x, true)
    } else if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        read!(f64, |x: f64| x as f32, true)
    } else {
        Err(invalid(format!(
            "image: dtype {dtype} is not a pixel type (uint8, uint16, float32 or float64)"
        )))
    }
}

/// The gripper from a file and/or inline values, as `--gripper` and `--fingers` give it.
fn gripper(
    fingers: Option<&Bound<'_, PyAny>>,
    finger_radius: Option<&Bound<'_, PyAny>>,
    stroke: Option<&Bound<'_, PyAny>>,
    file: Option<&Bound<'_, PyAny>>,
) -> PyResult<formcage::Gripper> {
    let finger_radius = args::number_opt(finger_radius, "finger_radius")?;
    let file = args::path_opt(file, "gripper")?;
    let fingers = fingers
        .map(|f| read_numbers::<4>(f, "fingers", "F1, F2 (upper plate), F3, F4 (lower plate)"))
        .transpose()?;
    let spec = jobs::GripperSpec {
        file,
        fingers,
        finger_radius,
        stroke: stroke.map(crate::read_stroke).transpose()?,
    };
    spec.resolve("give the fingers (fingers=[F1, F2, F3, F4]) or a gripper file (gripper=PATH)")
        .map_err(crate::file_err("gripper"))
}

/// The image's scale: exactly one of px_mm and homography.
fn scale(
    px_mm: Option<&Bound<'_, PyAny>>,
    homography: Option<&Bound<'_, PyAny>>,
) -> PyResult<Scale> {
    let px_mm = args::number_opt(px_mm, "px_mm")?;
    match (px_mm, homography.filter(|h| !h.is_none())) {
        (Some(s), None) => Scale::px_mm(s).map_err(lib_err),
        (None, Some(h)) => {
            let arr = crate::float_array(h, "homography")?;
            if arr.shape() != [3, 3] {
                return Err(invalid(format!(
                    "homography must be a 3 x 3 matrix mapping (u, v, 1) to table mm, got shape {}",
                    shape_text(arr.shape())
                )));
            }
            let ro = arr.readonly();
            let m: Vec<f64> = ro.as_array().iter().copied().collect();
            Scale::homography(std::array::from_fn(|r| {
                std::array::from_fn(|c| m[3 * r + c])
            }))
            .map_err(lib_err)
        }
        _ => Err(invalid(
            "give the image's scale with exactly one of px_mm and homography",
        )),
    }
}

/// Plans a gripper placement from a top-down image of a part, as `formcage plan` does,
/// and returns plan.json's content as a dict (no file is written).
///
/// `image`: a numpy array (H, W) grey, or (H, W, 3) / (H, W, 4) colour, as OpenCV
/// (`channels="bgr"`) or imageio and PIL (`channels="rgb"`, the default) give it; dtype
/// uint8 (0-255), uint16 (0-65535) or float32/float64 on 0..1 (a float outside 0..1 is
/// refused). Colour goes to luma (Rec. 709), alpha over white. The array is read in place
/// (any strides); the one buffer made is the plan's f32 luma grid. `px_mm` (mm per pixel)
/// or `homography` (3 x 3, (u, v, 1) to table mm): exactly one. The gripper: `fingers`
/// (F1, F2, F3, F4), `finger_radius` (default 0) and `stroke`, or a `gripper` file whose
/// values those override. `part`: the CAD outline to register: a `Part` (from `load_part`,
/// used as it is), or a path to a part file, DXF or SVG, read as `load_part(part, layer=,
/// loop=, chord_tol=, units=)` reads it (those four apply to a path only: with a `Part`
/// they raise `formcage.Error`, load the part with them instead). `threshold` (0-255;
/// None: Otsu's), `polarity` ("auto", "dark", "light"; None or "auto": the border
/// decides), `simplify_px` (0.25), `fit_px` (2.0), `nx` (512), `ntheta` (720), `backend`
/// ("auto"): as the CLI's flags. `verify`: also squeeze from the start and this many poses
/// around it (the dict's "verify" field), seeded by `seed` (1). `name`: plan.json's
/// image.path and the contour's part name ("image"). Every optional parameter may be left
/// out or given as None for its default. Errors, a bad argument's included, raise
/// `formcage.Error` naming the parameter; warnings are UserWarnings. The GIL is released
/// while planning, and Ctrl-C raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (image, px_mm = None, homography = None, fingers = None, finger_radius = None, stroke = None, gripper = None, part = None, threshold = None, polarity = None, simplify_px = None, fit_px = None, nx = None, ntheta = None, backend = None, verify = None, seed = None, channels = None, name = None, layer = None, r#loop = None, chord_tol = None, units = None))]
#[pyo3(
    text_signature = "(image, px_mm=None, homography=None, fingers=None, finger_radius=None, stroke=None, gripper=None, part=None, threshold=None, polarity=None, simplify_px=0.25, fit_px=2.0, nx=512, ntheta=720, backend='auto', verify=None, seed=1, channels='rgb', name='image', layer=None, loop=None, chord_tol=None, units=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    px_mm: Option<&Bound<'py, PyAny>>,
    homography: Option<&Bound<'py, PyAny>>,
    fingers: Option<&Bound<'py, PyAny>>,
    finger_radius: Option<&Bound<'py, PyAny>>,
    stroke: Option<&Bound<'py, PyAny>>,
    gripper: Option<&Bound<'py, PyAny>>,
    part: Option<&Bound<'py, PyAny>>,
    threshold: Option<&Bound<'py, PyAny>>,
    polarity: Option<&Bound<'py, PyAny>>,
    simplify_px: Option<&Bound<'py, PyAny>>,
    fit_px: Option<&Bound<'py, PyAny>>,
    nx: Option<&Bound<'py, PyAny>>,
    ntheta: Option<&Bound<'py, PyAny>>,
    backend: Option<&Bound<'py, PyAny>>,
    verify: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    channels: Option<&Bound<'py, PyAny>>,
    name: Option<&Bound<'py, PyAny>>,
    layer: Option<&Bound<'py, PyAny>>,
    r#loop: Option<&Bound<'py, PyAny>>,
    chord_tol: Option<&Bound<'py, PyAny>>,
    units: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let order = match args::text_or(channels, "channels", "rgb")?.as_str() {
        "rgb" => Order::Rgb,
        "bgr" => Order::Bgr,
        c => {
            return Err(invalid(format!(
                "channels = {c:?}: expected 'rgb' or 'bgr'"
            )))
        }
    };
    let name = args::text_or(name, "name", "image")?;
    let opts = options(
        threshold,
        polarity,
        simplify_px,
        fit_px,
        grid_args(nx, ntheta)?,
        verify,
        seed,
    )?;
    let scale = scale(px_mm, homography)?;
    let gripper = self::gripper(fingers, finger_radius, stroke, gripper)?;
    let drawing = [layer, r#loop, chord_tol, units];
    let cad = cad_part(py, part, drawing)?;
    let choice = crate::parse_backend(backend)?;
    let img = read_image(image, order)?;
    let (planned, ev_warnings) = interrupt::run(py, || -> formcage::Result<_> {
        let ev = evaluator(choice)?;
        let cad_ref = cad.as_ref().map(|(p, n)| (p, n.as_str()));
        let r = formcage::plan::plan(&img, &name, &scale, &gripper, cad_ref, &opts, &ev);
        Ok((r, ev.take_warnings()))
    })?;
    for w in &ev_warnings {
        warn(py, w)?;
    }
    let planned = planned.map_err(lib_err)?;
    for w in &planned.warnings {
        warn(py, w)?;
    }
    json_to_py(py, &planned.plan)
}

/// The plan options, named as `plan`'s arguments.
fn options(
    threshold: Option<&Bound<'_, PyAny>>,
    polarity: Option<&Bound<'_, PyAny>>,
    simplify_px: Option<&Bound<'_, PyAny>>,
    fit_px: Option<&Bound<'_, PyAny>>,
    (nx, ntheta): (usize, usize),
    verify: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
) -> PyResult<formcage::plan::PlanOptions> {
    let verify = verify
        .map(|n| args::non_negative(args::int(n, "verify")?, "verify"))
        .transpose()?;
    let seed = args::seed(args::int_or(seed, "seed", 1)?, "seed")?;
    let threshold = args::number_opt(threshold, "threshold")?;
    let polarity = args::text_opt(polarity, "polarity")?;
    let simplify_px = args::number_or(
        simplify_px,
        "simplify_px",
        formcage::plan::DEFAULT_SIMPLIFY_PX,
    )?;
    let fit_px = args::number_or(fit_px, "fit_px", formcage::plan::DEFAULT_FIT_PX)?;
    jobs::plan_options(
        threshold,
        polarity.as_deref(),
        simplify_px,
        fit_px,
        nx,
        ntheta,
        verify,
        seed,
        Style::Keywords,
    )
    .map_err(lib_err)
}

/// The CAD outline `part` (a `Part`, or a path read with the drawing options `layer`,
/// `loop`, `chord_tol`, `units`) and its name in plan.json; None without one.
fn cad_part(
    py: Python<'_>,
    part: Option<&Bound<'_, PyAny>>,
    [layer, choice, chord_tol, units]: [Option<&Bound<'_, PyAny>>; 4],
) -> PyResult<Option<(formcage::Part, String)>> {
    let given = [
        ("layer", layer),
        ("loop", choice),
        ("chord_tol", chord_tol),
        ("units", units),
    ]
    .into_iter()
    .filter(|(_, v)| v.is_some_and(|v| !v.is_none()))
    .map(|(k, _)| k)
    .collect::<Vec<_>>();
    let Some(part) = part.filter(|p| !p.is_none()) else {
        if let Some(first) = given.first() {
            return Err(invalid(format!(
                "{first}: a drawing option, for a part given as a path (part=PATH); no part \
                 was given"
            )));
        }
        return Ok(None);
    };
    if let Ok(p) = part.cast::<Part>() {
        if let Some(first) = given.first() {
            return Err(invalid(format!(
                "{first}: a drawing option, for a part given as a path; this part is a \
                 loaded formcage.Part (give the option to load_part, or pass the path)"
            )));
        }
        let inner = p.get().inner.clone();
        let n = inner.name().to_string();
        return Ok(Some((inner, n)));
    }
    let path: PathBuf = args::path(part, "part").map_err(|_| {
        invalid(format!(
            "part must be a formcage.Part or a path to a part file, DXF or SVG, got {}",
            args::what(part)
        ))
    })?;
    let drawing = crate::drawing_options(layer, choice, chord_tol, units)?;
    let (inner, warnings) = py
        .detach(|| jobs::load_part(&path, Origin::Centroid, &drawing))
        .map_err(crate::file_err("part"))?;
    for w in &warnings {
        warn(py, w)?;
    }
    Ok(Some((inner, path.display().to_string())))
}
