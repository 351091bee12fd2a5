//! The native half of the `formcage` Python package (`formcage._native`, re-exported by
//! `formcage/__init__.py`): the library's part, gripper, evaluators and analysis behind
//! six Python calls, `Part`, `load_part`, `surface`, `analyze`, `verify` and `plan`
//! (from a camera image to a gripper placement: [`plan`]).
//!
//! Each call resolves its inputs through the library's job layer (`formcage::jobs`), as the
//! CLI does (same constructors, default x range, checks), with messages that name the
//! arguments as Python spells them, so its results equal the CLI's files bit for bit on
//! the deterministic backends. Every error the library reports raises `formcage.Error`, a
//! `ValueError` and `TypeError` ([`error`]) whose message is the CLI's one line; the GIL is
//! released while a surface, an analysis or a verification is computed (and while a part
//! file is read), and Ctrl-C raises KeyboardInterrupt within a fraction of a second
//! ([`interrupt`]). Every argument but the array-likes is read as any Python object and
//! checked here ([`args`]: integers, numbers, strs, paths), so that a bad one raises
//! `formcage.Error` naming the parameter; None for an optional parameter is its default.

use std::ffi::CString;
use std::sync::{Arc, Mutex};

use numpy::ndarray::Array2;
use numpy::{PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;

use formcage::analysis::AnalyzeOptions;
use formcage::jobs::{self, Need, Style};
use formcage::verify::VerifyOptions;
use formcage::{pipeline, BackendChoice, Evaluator, GpuOptions, Origin, Stroke};

mod args;
mod error;
mod interrupt;
mod plan;

pub(crate) use error::{file_err, invalid, lib_err};

/// A Python `warnings.warn(message, UserWarning)`: where the CLI prints `warning: ...`.
pub(crate) fn warn(py: Python<'_>, message: &str) -> PyResult<()> {
    let message = args::for_python(message);
    let c = CString::new(message.replace('\0', " ")).expect("NULs were replaced");
    PyErr::warn(py, py.get_type::<PyUserWarning>().as_any(), &c, 1)
}

/// `origin` ("centroid", the default, or "file").
fn parse_origin(origin: Option<&Bound<'_, PyAny>>) -> PyResult<Origin> {
    jobs::parse_origin(&args::text_or(origin, "origin", "centroid")?).map_err(lib_err)
}

/// `backend` ("auto", the default, "cpu", "gpu" or "reference").
pub(crate) fn parse_backend(backend: Option<&Bound<'_, PyAny>>) -> PyResult<BackendChoice> {
    let name = args::text_or(backend, "backend", "auto")?;
    let choice: BackendChoice = name.parse().map_err(lib_err)?;
    check_backend(choice)?;
    Ok(choice)
}

/// A shape as Python prints it: `(3,)`, `(4, 3)`.
pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Any array-like (list, tuple, numpy array of any real numeric dtype) as a float64
/// array, via `numpy.asarray`; `what` names the argument in errors. Complex values
/// (`numpy.iscomplexobj`) are refused rather than cut to their real parts.
pub(crate) fn float_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    // A ragged list makes iscomplexobj raise: asarray below names that fault.
    let complex = np
        .call_method1("iscomplexobj", (obj,))
        .and_then(|r| r.is_truthy())
        .unwrap_or(false);
    if complex {
        return Err(invalid(format!(
            "{what}: complex numbers are not coordinates"
        )));
    }
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| invalid(format!("{what}: not an array of numbers: {}", e.value(py))))?;
    Ok(arr.cast_into::<PyArrayDyn<f64>>()?)
}

/// Vertices `[[x, y], ...]` of shape (N, 2), in the given order (validated by
/// `formcage::Part`, which names faults on these indices).
fn read_vertices(obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    let arr = float_array(obj, "vertices")?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid(format!(
            "vertices must have shape (N, 2) (one x, y row per vertex), got shape {}",
            shape_text(&shape)
        )));
    }
    let ro = arr.readonly();
    Ok(ro
        .as_array()
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1]])
        .collect())
}

/// Exactly `N` numbers (shape (N,)).
pub(crate) fn read_numbers<const N: usize>(
    obj: &Bound<'_, PyAny>,
    what: &str,
    form: &str,
) -> PyResult<[f64; N]> {
    let arr = float_array(obj, what)?;
    let shape = arr.shape().to_vec();
    if shape != [N] {
        return Err(invalid(format!(
            "{what} must be {N} numbers {form}, got shape {}",
            shape_text(&shape)
        )));
    }
    let ro = arr.readonly();
    let a = ro.as_array();
    Ok(std::array::from_fn(|i| a[i]))
}

/// The grid's `nx` and `ntheta` as given (None: the CLI's defaults).
pub(crate) fn grid_args(
    nx: Option<&Bound<'_, PyAny>>,
    ntheta: Option<&Bound<'_, PyAny>>,
) -> PyResult<(usize, usize)> {
    let (dx, dt) = pipeline::DEFAULT_GRID;
    Ok((
        args::positive(args::int_or(nx, "nx", dx as i128)?, "nx")?,
        args::positive(args::int_or(ntheta, "ntheta", dt as i128)?, "ntheta")?,
    ))
}

/// A polygon with its name and units, validated and normalised as formcage uses it:
/// counter-clockwise, repeated consecutive vertices dropped, in the object frame (the
/// area centroid at the origin unless `origin="file"`).
///
/// ``Part(vertices, name="part", units="mm", origin="centroid")`` validates `vertices`
/// (an (N, 2) array-like of x, y in either orientation); faults raise `formcage.Error`
/// naming the vertex or edges (or the parameter). None for `name`, `units` or `origin`:
/// its default. `load_part` reads one from a file.
#[pyclass(frozen, name = "Part", module = "formcage")]
pub(crate) struct Part {
    pub(crate) inner: formcage::Part,
}

impl Part {
    fn build(py: Python<'_>, inner: formcage::Part) -> PyResult<Part> {
        for w in inner.warnings() {
            warn(py, w)?;
        }
        Ok(Part { inner })
    }
}

#[pymethods]
impl Part {
    #[new]
    #[pyo3(signature = (vertices, name = None, units = None, origin = None))]
    #[pyo3(text_signature = "(vertices, name='part', units='mm', origin='centroid')")]
    fn new(
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        name: Option<&Bound<'_, PyAny>>,
        units: Option<&Bound<'_, PyAny>>,
        origin: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Part> {
        let name = args::text_or(name, "name", "part")?;
        let units = args::text_or(units, "units", "mm")?;
        let origin = parse_origin(origin)?;
        let raw = read_vertices(vertices)?;
        let inner = formcage::Part::from_vertices(name, units, &raw, origin)
            .map_err(|fault| lib_err(formcage::Error::InvalidPart { path: None, fault }))?;
        Part::build(py, inner)
    }

    /// The part's name (a file's stem when the file gives none).
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// The length unit of the coordinates (free text, "mm" by default).
    #[getter]
    fn units(&self) -> &str {
        self.inner.units()
    }

    /// The vertices as used, a new float64 array of shape (N, 2): counter-clockwise,
    /// repeats dropped, vertex = input vertex - origin_shift.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v = self.inner.vertices();
        let flat: Vec<f64> = v.iter().flatten().copied().collect();
        let a = Array2::from_shape_vec((v.len(), 2), flat).expect("two numbers per vertex");
        PyArray2::from_owned_array(py, a)
    }

    /// The point of the input's frame that became the origin, (x, y).
    #[getter]
    fn origin_shift(&self) -> (f64, f64) {
        let s = self.inner.origin_shift();
        (s[0], s[1])
    }

    /// True when the input listed the vertices clockwise and they were reversed.
    #[getter]
    fn reversed(&self) -> bool {
        self.inner.reversed()
    }

    /// Notes about the input that did not stop it (dropped repeated vertices); each was
    /// also issued as a UserWarning.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings().to_vec()
    }

    /// The part as surface.json's and report.json's "object"/"part" record: name, units,
    /// vertices, origin_shift, reversed (and warnings when there are any).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Part(name={:?}, units={:?}, {} vertices)",
            self.inner.name(),
            self.inner.units(),
            self.inner.vertices().len()
        )
    }
}

/// A serde record as Python objects, through JSON (so a dict equals the CLI's file).
pub(crate) fn json_to_py<'py, T: serde::Serialize + ?Sized>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| invalid(format!("serialising: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Reads a part file, or a DXF or SVG drawing of its outline (as `--object` does), and
/// validates it.
///
/// `path`: a str or os.PathLike. `origin`: "centroid" (the default, as the CLI) puts the
/// area centroid at the origin, "file" keeps the file's own origin. A drawing is read with
/// `layer` (a DXF layer, an SVG group or element id), `loop` (on a drawing of several
/// outer loops: "largest", a number from 1, or a DXF handle or SVG id), `chord_tol` (in
/// the drawing's units) and `units` (of a drawing that has none), as the CLI's --layer,
/// --loop, --chord-tol, --units; a part file ignores them. Each left out or None: the
/// default (origin "centroid"; no layer filter, the one outer loop, a chord tolerance of
/// 1e-4 of the outline's diameter, the drawing's own units). Returns a `Part`; its
/// warnings (dropped repeated vertices, ignored entities) are issued as UserWarnings
/// prefixed with the path. A bad argument, a missing or unreadable file, a file that is
/// not a part, or an invalid polygon raises `formcage.Error`.
#[pyfunction]
#[pyo3(signature = (path, origin = None, layer = None, r#loop = None, chord_tol = None, units = None))]
#[pyo3(
    text_signature = "(path, origin='centroid', layer=None, loop=None, chord_tol=None, units=None)"
)]
fn load_part(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    origin: Option<&Bound<'_, PyAny>>,
    layer: Option<&Bound<'_, PyAny>>,
    r#loop: Option<&Bound<'_, PyAny>>,
    chord_tol: Option<&Bound<'_, PyAny>>,
    units: Option<&Bound<'_, PyAny>>,
) -> PyResult<Part> {
    let path = args::path(path, "path")?;
    let origin = parse_origin(origin)?;
    let drawing = drawing_options(layer, r#loop, chord_tol, units)?;
    let (inner, warnings) = py
        .detach(|| jobs::load_part(&path, origin, &drawing))
        .map_err(file_err("path"))?;
    for w in &warnings {
        warn(py, w)?;
    }
    Ok(Part { inner })
}

/// The drawing options `layer`, `loop`, `chord_tol` and `units` of `load_part` and `plan`
/// (None: each one's default).
pub(crate) fn drawing_options(
    layer: Option<&Bound<'_, PyAny>>,
    choice: Option<&Bound<'_, PyAny>>,
    chord_tol: Option<&Bound<'_, PyAny>>,
    units: Option<&Bound<'_, PyAny>>,
) -> PyResult<formcage::model::cad::ImportOptions> {
    let layer = args::text_opt(layer, "layer")?;
    // loop=3 or loop="3" pick the third loop; loop="2F" the loop of handle 2F.
    let choice = match choice.filter(|c| !c.is_none()) {
        None => None,
        Some(c) if c.is_instance_of::<pyo3::types::PyString>() => Some(args::text(c, "loop")?),
        Some(c) => {
            let n = args::int(c, "loop").map_err(|_| {
                invalid(format!(
                    "loop must be 'largest', a number from 1, or a DXF handle or SVG id (a \
                     str), got {}",
                    args::what(c)
                ))
            })?;
            if n < 1 {
                return Err(invalid(format!("loop = {n}: loops are numbered from 1")));
            }
            Some(n.to_string())
        }
    };
    let chord_tol = args::number_opt(chord_tol, "chord_tol")?;
    if let Some(t) = chord_tol.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(invalid(format!(
            "chord_tol = {t} must be a positive number (in the drawing's units)"
        )));
    }
    let units = args::text_opt(units, "units")?;
    jobs::drawing_options(layer, choice.as_deref(), chord_tol, units)
        .map_err(|e| invalid(format!("loop: {}", args::for_python(&e.to_string()))))
}

/// A stroke as Python gives it: (MIN, MAX), (MIN,) or "MIN:MAX"; MAX None is unbounded.
pub(crate) fn read_stroke(s: &Bound<'_, PyAny>) -> PyResult<Stroke> {
    if let Ok(text) = s.extract::<String>() {
        return Stroke::parse(&text).map_err(lib_err);
    }
    let list: Vec<Option<f64>> = s.extract().map_err(|_| {
        invalid("stroke must be (MIN, MAX), (MIN,) or 'MIN:MAX'; MAX None is unbounded")
    })?;
    Stroke::from_list(&list).map_err(lib_err)
}

/// The inputs of one evaluation, built and checked by the job layer as the CLI's.
struct Job {
    job: jobs::Job,
    choice: BackendChoice,
}

#[allow(clippy::too_many_arguments)]
fn job(
    vertices: &Bound<'_, PyAny>,
    fingers: &Bound<'_, PyAny>,
    finger_radius: Option<&Bound<'_, PyAny>>,
    stroke: Option<&Bound<'_, PyAny>>,
    x_range: Option<&Bound<'_, PyAny>>,
    (nx, ntheta): (usize, usize),
    backend: Option<&Bound<'_, PyAny>>,
) -> PyResult<Job> {
    let py = vertices.py();
    let part = match vertices.cast::<Part>() {
        Ok(p) => p.get().inner.clone(),
        Err(_) => Part::new(py, vertices, None, None, None)?.inner,
    };
    let fingers = read_numbers::<4>(
        fingers,
        "fingers",
        "F1, F2 (upper plate), F3, F4 (lower plate)",
    )?;
    let finger_radius = args::number_or(finger_radius, "finger_radius", 0.0)?;
    let stroke = match stroke {
        None => Stroke::default(),
        Some(s) => read_stroke(s)?,
    };
    let spec = jobs::GripperSpec {
        file: None,
        fingers: Some(fingers),
        finger_radius: Some(finger_radius),
        stroke: Some(stroke),
    };
    let gripper = spec.resolve("give the fingers").map_err(lib_err)?;
    let inputs = jobs::Inputs::new(part, gripper).map_err(lib_err)?;
    let x_range = match x_range {
        None => None,
        Some(r) => {
            let [lo, hi] = read_numbers::<2>(r, "x_range", "(MIN, MAX)")?;
            Some((lo, hi))
        }
    };
    let job = inputs.on_grid(x_range, nx, ntheta).map_err(lib_err)?;
    let choice = parse_backend(backend)?;
    Ok(Job { job, choice })
}

/// What `backend="gpu"` raises in a build without the `gpu` feature (python/Cargo.toml).
pub(crate) const NO_GPU: &str = "backend = 'gpu': this build of the formcage package has no \
    GPU backend (it was compiled without its gpu feature, as `pip install ./python` builds \
    it); use backend=\"auto\" or \"cpu\", which compute the same surfaces on the CPU, or \
    install a build with it: MATURIN_PEP517_ARGS=\"--features gpu\" pip install ./python";

/// Refuses a backend this build cannot run: "gpu" without the `gpu` feature ("auto" then
/// computes on the CPU path, quietly, as on a machine without a GPU).
fn check_backend(choice: BackendChoice) -> PyResult<()> {
    if !cfg!(feature = "gpu") && choice == BackendChoice::Gpu {
        return Err(invalid(NO_GPU));
    }
    Ok(())
}

/// One evaluator per backend choice for the life of the process: opening one finds and
/// sets up the GPU adapter, which a loop over many parts should pay once (as a CLI run
/// does). A choice that fails to open is not kept, so it is tried again next time.
static EVALUATORS: Mutex<Vec<(BackendChoice, Arc<Evaluator>)>> = Mutex::new(Vec::new());

pub(crate) fn evaluator(choice: BackendChoice) -> formcage::Result<Arc<Evaluator>> {
    // A panic elsewhere cannot leave the list half-changed (push is the only write).
    let mut cache = EVALUATORS.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, ev)) = cache.iter().find(|(c, _)| *c == choice) {
        return Ok(ev.clone());
    }
    // As the CLI: `auto` takes a hardware adapter only, `gpu` any adapter.
    let ev = Arc::new(Evaluator::open(choice, &GpuOptions::default())?);
    cache.push((choice, ev.clone()));
    Ok(ev)
}

/// Evaluates the job's surface with the GIL released and Ctrl-C honoured
/// ([`interrupt::run`]); returns it and the evaluator's warnings (fallbacks) for the
/// caller to issue.
fn evaluate(py: Python<'_>, job: &Job, need: Need) -> PyResult<(formcage::Surface, Vec<String>)> {
    let (surface, warnings) = interrupt::run(py, || -> formcage::Result<_> {
        job.job.check_memory(need)?;
        let ev = evaluator(job.choice)?;
        let j = &job.job;
        let result = ev.evaluate(&j.part, &j.gripper, &j.axes);
        let warnings = ev.take_warnings();
        Ok((result, warnings))
    })?;
    for w in &warnings {
        warn(py, w)?;
    }
    let (surface, _info) = surface.map_err(lib_err)?;
    Ok((surface, warnings))
}

/// G(x, theta) of the part squeezed by the gripper over a grid, as `formcage surface` computes it.
///
/// `vertices`: a `Part` (from `load_part` or `Part(...)`, used as it is) or an (N, 2)
/// array-like of x, y (validated as `Part(vertices)`: centroid origin). `fingers`: F1, F2
/// (upper plate), F3, F4 (lower plate). `finger_radius`: the finger discs' radius (0:
/// point fingers; the default). `stroke`: None (unbounded), (MIN, MAX), (MIN,) or
/// "MIN:MAX"; G never goes below MIN and above MAX is escape. `x_range`: (MIN, MAX),
/// default wide enough to reach escape on both sides (the CLI's). `nx`, `ntheta`: samples
/// along x (both ends included; 512) and along theta over one turn (from -pi, periodic;
/// 720). `backend`: "auto" (the default: a hardware GPU if there is one, else the CPU
/// path), "cpu", "gpu" or "reference"; a build without the GPU backend
/// (`formcage.HAS_GPU` False, as `pip install ./python` builds it) computes "auto" on the
/// CPU path and raises `formcage.Error` for "gpu". Every optional parameter may be left out or given
/// as None for its default (the value in the signature).
///
/// Returns `(G, axes)`: G a float32 array of shape (ntheta, nx), row j = theta_j, column
/// i = x_i, +inf = escape, whose memory is the Rust result's own (no copy: `G.base` holds
/// it, `G.flags.owndata` is False; writeable). axes: surface.json's "axes" (x_min, x_max,
/// nx, theta_0, ntheta) with its "dx" and "dtheta". x_i = x_min + i dx, theta_j = theta_0 +
/// j dtheta. The GIL is released while computing. Errors raise `formcage.Error` (a
/// ValueError and a TypeError): a bad argument's name the parameter, the others are the
/// CLI's message; fallbacks (a GPU fault on "auto") are issued as UserWarnings.
#[pyfunction]
#[pyo3(signature = (vertices, fingers, finger_radius = None, stroke = None, x_range = None, nx = None, ntheta = None, backend = None))]
#[pyo3(
    text_signature = "(vertices, fingers, finger_radius=0.0, stroke=None, x_range=None, nx=512, ntheta=720, backend='auto')"
)]
#[allow(clippy::too_many_arguments)]
fn surface<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    fingers: &Bound<'py, PyAny>,
    finger_radius: Option<&Bound<'py, PyAny>>,
    stroke: Option<&Bound<'py, PyAny>>,
    x_range: Option<&Bound<'py, PyAny>>,
    nx: Option<&Bound<'py, PyAny>>,
    ntheta: Option<&Bound<'py, PyAny>>,
    backend: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyAny>)> {
    let job = job(
        vertices,
        fingers,
        finger_radius,
        stroke,
        x_range,
        grid_args(nx, ntheta)?,
        backend,
    )?;
    let (surface, _) = evaluate(py, &job, Need::Surface)?;
    let ax = surface.axes;
    let mut axes = serde_json::to_value(ax).map_err(|e| invalid(format!("serialising: {e}")))?;
    axes["dx"] = ax.dx().into();
    axes["dtheta"] = ax.dtheta().into();
    // Reshaped in place (row-major, as the Surface holds it) and handed over: numpy's
    // array points into the Vec, which its base object owns.
    let g = Array2::from_shape_vec((ax.ntheta(), ax.nx()), surface.data)
        .expect("a surface holds ntheta x nx cells");
    Ok((PyArray2::from_owned_array(py, g), json_to_py(py, &axes)?))
}

/// Evaluates the surface and analyses it as `formcage analyze` does; returns report.json's
/// content as a dict (part, gripper, grid, basins with their bottoms, form closure and
/// cages, notes...).
///
/// The arguments before `dv` are `surface`'s. `dv`: also run the paper's stepped
/// Algorithm 2 with this level step. `persistence`: drop minima shallower than this
/// (units of G; default 1e-4 of the part's diameter). `max_basins`: report at most this
/// many distinct basins, the deepest (100). None for any of them: its default. The GIL is
/// released while computing; errors raise `formcage.Error`.
#[pyfunction]
#[pyo3(signature = (vertices, fingers, finger_radius = None, stroke = None, x_range = None, nx = None, ntheta = None, backend = None, dv = None, persistence = None, max_basins = None))]
#[pyo3(
    text_signature = "(vertices, fingers, finger_radius=0.0, stroke=None, x_range=None, nx=512, ntheta=720, backend='auto', dv=None, persistence=None, max_basins=100)"
)]
#[allow(clippy::too_many_arguments)]
fn analyze<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    fingers: &Bound<'py, PyAny>,
    finger_radius: Option<&Bound<'py, PyAny>>,
    stroke: Option<&Bound<'py, PyAny>>,
    x_range: Option<&Bound<'py, PyAny>>,
    nx: Option<&Bound<'py, PyAny>>,
    ntheta: Option<&Bound<'py, PyAny>>,
    backend: Option<&Bound<'py, PyAny>>,
    dv: Option<&Bound<'py, PyAny>>,
    persistence: Option<&Bound<'py, PyAny>>,
    max_basins: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let opts = analyze_options(dv, persistence, max_basins)?;
    let job = job(
        vertices,
        fingers,
        finger_radius,
        stroke,
        x_range,
        grid_args(nx, ntheta)?,
        backend,
    )?;
    let (_, report) = evaluate_and_analyze(py, &job, &opts)?;
    json_to_py(py, &report)
}

/// The job layer's checks of --dv, --persistence and --max-basins, named as arguments here.
fn analyze_options(
    dv: Option<&Bound<'_, PyAny>>,
    persistence: Option<&Bound<'_, PyAny>>,
    max_basins: Option<&Bound<'_, PyAny>>,
) -> PyResult<AnalyzeOptions> {
    let dv = args::number_opt(dv, "dv")?;
    let persistence = args::number_opt(persistence, "persistence")?;
    let default = AnalyzeOptions::default().max_basins as i128;
    let max_basins = args::small(
        args::int_or(max_basins, "max_basins", default)?,
        "max_basins",
    )?;
    jobs::analyze_options(dv, persistence, max_basins, Style::Keywords).map_err(lib_err)
}

/// The job's surface and its analysis, both computed with the GIL released.
fn evaluate_and_analyze(
    py: Python<'_>,
    job: &Job,
    opts: &AnalyzeOptions,
) -> PyResult<(formcage::Surface, formcage::analysis::Report)> {
    let (surface, _) = evaluate(py, job, Need::Analysis)?;
    let report = interrupt::run(py, || {
        formcage::analysis::analyze(&surface, &job.job.part, &job.job.gripper, opts)
    })?;
    Ok((surface, report))
}

/// Evaluates and analyses as `analyze`, then squeezes the part in the rigid-body engine
/// from `starts` starts per basin and checks where each comes to rest, as `formcage
/// verify` does (no files are written).
///
/// The arguments before `starts` are `analyze`'s. `starts`: starts per basin (half in its
/// funnel, half in its cage outside the funnel), at least 1 (10). `seed`: the starts' seed
/// (one seed gives one result; 1). `basins`: only the K deepest basins (None: all). None
/// for `starts` or `seed`: its default.
///
/// Returns `(report, verification)`: report.json's dict as `formcage verify` writes it
/// (analyze's, with the summary under "verification") and verify.json's dict
/// (schema_version, engine, squeezes, summary), which `formcage verify --json` prints.
/// The GIL is released while computing; errors raise `formcage.Error`.
#[pyfunction]
#[pyo3(signature = (vertices, fingers, finger_radius = None, stroke = None, x_range = None, nx = None, ntheta = None, backend = None, dv = None, persistence = None, max_basins = None, starts = None, seed = None, basins = None))]
#[pyo3(
    text_signature = "(vertices, fingers, finger_radius=0.0, stroke=None, x_range=None, nx=512, ntheta=720, backend='auto', dv=None, persistence=None, max_basins=100, starts=10, seed=1, basins=None)"
)]
#[allow(clippy::too_many_arguments)]
fn verify<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    fingers: &Bound<'py, PyAny>,
    finger_radius: Option<&Bound<'py, PyAny>>,
    stroke: Option<&Bound<'py, PyAny>>,
    x_range: Option<&Bound<'py, PyAny>>,
    nx: Option<&Bound<'py, PyAny>>,
    ntheta: Option<&Bound<'py, PyAny>>,
    backend: Option<&Bound<'py, PyAny>>,
    dv: Option<&Bound<'py, PyAny>>,
    persistence: Option<&Bound<'py, PyAny>>,
    max_basins: Option<&Bound<'py, PyAny>>,
    starts: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    basins: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let opts = analyze_options(dv, persistence, max_basins)?;
    // The job layer's checks of --starts and --basins, named as arguments here.
    let defaults = VerifyOptions::default();
    let starts = args::small(
        args::int_or(starts, "starts", defaults.starts as i128)?,
        "starts",
    )?;
    let seed = args::seed(args::int_or(seed, "seed", defaults.seed as i128)?, "seed")?;
    let basins = basins
        .map(|b| args::small(args::int(b, "basins")?, "basins"))
        .transpose()?;
    let vopts = jobs::verify_options(starts, seed, basins, Style::Keywords).map_err(lib_err)?;
    let job = job(
        vertices,
        fingers,
        finger_radius,
        stroke,
        x_range,
        grid_args(nx, ntheta)?,
        backend,
    )?;
    let (surface, mut report) = evaluate_and_analyze(py, &job, &opts)?;
    // As pipeline::analyze_verify_job: the report as analysed is checked, then carries
    // the summary.
    vopts.check_memory(&report).map_err(lib_err)?;
    let run = interrupt::run(py, || {
        formcage::verify::verify(&report, &surface, &vopts, &|_, _| {})
    })?;
    report.verification = Some(run.report.summary.clone());
    Ok((json_to_py(py, &report)?, json_to_py(py, &run.report)?))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // One interpreter makes many calls: a file one call read may be what a later call
    // writes, so outputs are not checked against earlier inputs.
    formcage::input::track_inputs(false);
    m.add_class::<Part>()?;
    m.add_function(wrap_pyfunction!(load_part, m)?)?;
    m.add_function(wrap_pyfunction!(surface, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add("Error", error::error_type(m.py())?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Whether backend="gpu" exists in this build (the extension's `gpu` feature).
    m.add("HAS_GPU", cfg!(feature = "gpu"))?;
    Ok(())
}
