//! The evaluators of G(x, theta) behind one seam, [`Evaluator`]: the f64 reference (the
//! oracle), the fast multi-threaded CPU path and the WGSL path through wgpu. All of them
//! fill a [`Surface`] with the same layout and the same conventions. A run opens one
//! [`Evaluator`] from a [`BackendChoice`] (see `backend.rs`) and evaluates every surface
//! through it; [`BackendInfo`] says what computed each one. The WGSL path is the `gpu`
//! feature (on by default); without it `gpu` is `gpu_off.rs`, whose types are the same
//! and which finds no adapter.

pub mod backend;
pub mod cpu;
#[cfg(feature = "gpu")]
pub mod gpu;
#[cfg(not(feature = "gpu"))]
#[path = "gpu_off.rs"]
pub mod gpu;
pub mod params;
pub mod profile;
pub mod reference;

use serde::Serialize;

pub use backend::Evaluator;
pub use gpu::GpuOptions;

use crate::error::{Error, Result};
use crate::model::part::{MAX_COORDINATE, MAX_OFFSET_RATIO, MIN_PART_SIZE};
use crate::model::{GridAxes, Gripper, Part};

/// The largest finger radius and stroke minimum, in part sizes. G is stored in f32: a value
/// of 2e6 sizes keeps ~7 significant digits (its last place is ~0.1 size), and past this
/// the part is a speck under the discs. At the largest part size (`MAX_COORDINATE`) G
/// stays below 4e36, inside f32.
pub const MAX_LENGTH_RATIO: f64 = 1e6;

/// How far from the origin, in part sizes, a finger or an end of the grid's x range may
/// lie (the same bound as the part's own vertices, `model::part::MAX_OFFSET_RATIO`): finger
/// lines are f64 differences of such numbers, ~1e-7 of the size in error.
pub const MAX_POSITION_RATIO: f64 = MAX_OFFSET_RATIO;

/// The part's size: the larger side of its bounding box (within sqrt 2 of its diameter,
/// and O(N)). The representable range is stated in it.
pub fn part_size(part: &Part) -> f64 {
    let v = part.vertices();
    let ext = |k: usize| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[k]), hi.max(p[k]))
            });
        hi - lo
    };
    ext(0).max(ext(1))
}

/// Refuses a gripper (and a grid, when given) that lies outside what the evaluators
/// represent for this part: a finger radius or a stroke minimum above
/// [`MAX_LENGTH_RATIO`] part sizes, a finger or an x-range end farther than
/// [`MAX_POSITION_RATIO`] sizes from the origin. The part's own limits (coordinates within
/// +-`MAX_COORDINATE`, size at least `MIN_PART_SIZE`, vertices within `MAX_OFFSET_RATIO`
/// sizes of the origin) are checked when it is made. The error is `InvalidGripper` or
/// `InvalidGrid` and names the value and the limit. [`Evaluator`] runs it before every
/// evaluation; callers that build a default grid from the gripper can run it first with
/// `axes = None`.
pub fn check_representable(part: &Part, gripper: &Gripper, axes: Option<&GridAxes>) -> Result<()> {
    let size = part_size(part);
    debug_assert!((MIN_PART_SIZE..=2.0 * MAX_COORDINATE).contains(&size));
    let r = gripper.finger_radius();
    if r > MAX_LENGTH_RATIO * size {
        return Err(Error::InvalidGripper(format!(
            "finger radius {r:e} is more than {MAX_LENGTH_RATIO:e} times the part's size {size:e} (f32 surfaces would not resolve the part)"
        )));
    }
    let d_min = gripper.stroke().min();
    if d_min > MAX_LENGTH_RATIO * size {
        return Err(Error::InvalidGripper(format!(
            "stroke minimum {d_min:e} is more than {MAX_LENGTH_RATIO:e} times the part's size {size:e}"
        )));
    }
    let far = MAX_POSITION_RATIO * size;
    for (k, f) in gripper.fingers().iter().enumerate() {
        if f.abs() > far {
            return Err(Error::InvalidGripper(format!(
                "finger F{} position {f:e} lies more than {MAX_POSITION_RATIO:e} times the part's size {size:e} from the origin",
                k + 1
            )));
        }
    }
    if let Some(axes) = axes {
        for (end, x) in [("MIN", axes.x_min()), ("MAX", axes.x_max())] {
            if x.abs() > far {
                return Err(Error::InvalidGrid(format!(
                    "x range {end} {x:e} lies more than {MAX_POSITION_RATIO:e} times the part's size {size:e} from the origin"
                )));
            }
        }
    }
    Ok(())
}

/// G over a grid: row-major (n_theta, n_x), row j = theta_j, column i = x_i, +inf = escape.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    pub axes: GridAxes,
    pub data: Vec<f32>,
}

impl Surface {
    /// A surface of `axes` with every cell 0 (see [`crate::memory::zeroed_f32`]), for an
    /// evaluator to fill.
    pub(crate) fn zeroed(axes: &GridAxes) -> Surface {
        Surface {
            axes: *axes,
            data: crate::memory::zeroed_f32(axes.cells()),
        }
    }

    /// Makes this surface one of `axes`, keeping its buffer where it is large enough (a
    /// new one, [`crate::memory::zeroed_f32`], where it is not). The values are left as
    /// they were (or 0): the caller overwrites every cell.
    pub(crate) fn reshape(&mut self, axes: &GridAxes) {
        self.axes = *axes;
        if self.data.capacity() < axes.cells() {
            self.data = crate::memory::zeroed_f32(axes.cells());
        } else {
            self.data.resize(axes.cells(), 0.0);
        }
    }

    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.data[j * self.axes.nx() + i]
    }

    pub fn row(&self, j: usize) -> &[f32] {
        &self.data[j * self.axes.nx()..(j + 1) * self.axes.nx()]
    }

    /// Least and greatest finite values, or None when every cell is escape.
    pub fn finite_range(&self) -> Option<(f32, f32)> {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for &v in &self.data {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    pub fn escape_cells(&self) -> usize {
        self.data.iter().filter(|v| !v.is_finite()).count()
    }

    /// [`Self::finite_range`] and [`Self::escape_cells`] in one parallel pass: two serial
    /// passes over a 4096^2 surface cost more than its evaluation. Min and max do not
    /// depend on the order, so the range is the same.
    pub fn range_and_escapes(&self) -> (Option<(f32, f32)>, usize) {
        use rayon::prelude::*;
        let (lo, hi, esc) = self
            .data
            .par_chunks(1 << 16)
            .map(|c| {
                c.iter().fold(
                    (f32::INFINITY, f32::NEG_INFINITY, 0usize),
                    |(lo, hi, e), &v| {
                        if v.is_finite() {
                            (lo.min(v), hi.max(v), e)
                        } else {
                            (lo, hi, e + 1)
                        }
                    },
                )
            })
            .reduce(
                || (f32::INFINITY, f32::NEG_INFINITY, 0),
                |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 + b.2),
            );
        ((lo <= hi).then_some((lo, hi)), esc)
    }
}

/// Which evaluator computes a surface (also the backends `formcage bench` times).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// f64, every finger against every edge: slow, plainly right.
    Reference,
    /// The fast CPU path.
    Cpu,
    /// WGSL compute shaders through wgpu.
    Gpu,
}

/// Which backend the user asked for (`--backend auto|cpu|gpu|reference`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// A hardware GPU when there is one, else the CPU path; GPU faults fall back to the
    /// CPU path with a warning.
    #[default]
    Auto,
    /// The fast CPU path.
    Cpu,
    /// Any adapter, software included; no adapter or a fault is an error.
    Gpu,
    /// The f64 reference (slow; for checking).
    Reference,
}

/// The backend enums' names on the command line and in files, without clap (the library
/// builds without the `cli` feature): every value in declaration order, and each one's name.
trait Named: Copy + 'static {
    const ALL: &'static [Self];
    fn name(self) -> &'static str;
}

impl Named for Backend {
    const ALL: &'static [Self] = &[Backend::Reference, Backend::Cpu, Backend::Gpu];
    fn name(self) -> &'static str {
        match self {
            Backend::Reference => "reference",
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
        }
    }
}

impl Named for BackendChoice {
    const ALL: &'static [Self] = &[
        BackendChoice::Auto,
        BackendChoice::Cpu,
        BackendChoice::Gpu,
        BackendChoice::Reference,
    ];
    fn name(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Cpu => "cpu",
            BackendChoice::Gpu => "gpu",
            BackendChoice::Reference => "reference",
        }
    }
}

/// The name a value goes by on the command line and in files (`auto`, `cpu`...).
fn value_name<T: Named>(v: &T) -> String {
    v.name().to_string()
}

/// Every name of a value enum, "a, b or c".
fn value_names<T: Named>() -> String {
    let names: Vec<&str> = T::ALL.iter().map(|v| v.name()).collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    }
}

/// Case-insensitive, surrounding blanks ignored; the error lists the choices.
fn parse_value<T: Named>(s: &str) -> crate::Result<T> {
    let t = s.trim();
    T::ALL
        .iter()
        .copied()
        .find(|v| v.name().eq_ignore_ascii_case(t))
        .ok_or_else(|| {
            crate::Error::Invalid(format!("unknown backend '{s}' ({})", value_names::<T>()))
        })
}

impl std::str::FromStr for BackendChoice {
    type Err = crate::Error;
    /// Case-insensitive; the error lists the choices.
    fn from_str(s: &str) -> crate::Result<Self> {
        parse_value(s)
    }
}

impl std::fmt::Display for BackendChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(&value_name(self))
    }
}

impl std::str::FromStr for Backend {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        parse_value(s)
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(&value_name(self))
    }
}

impl From<Backend> for BackendChoice {
    /// Exactly that backend, without fallbacks.
    fn from(b: Backend) -> Self {
        match b {
            Backend::Reference => BackendChoice::Reference,
            Backend::Cpu => BackendChoice::Cpu,
            Backend::Gpu => BackendChoice::Gpu,
        }
    }
}

/// What computed a surface, for surface.json.
#[derive(Debug, Clone, Serialize)]
pub struct BackendInfo {
    pub backend: Backend,
    /// The adapter's name and driver (GPU only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapter: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// Why this backend and not the one asked for (a fallback), if so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Seconds spent opening the run's backend (probing adapters, creating the device):
    /// paid once per run, so every surface of a run reports the same value; never counted
    /// in an evaluation's time.
    #[serde(default)]
    pub setup_s: f64,
}

impl BackendInfo {
    /// The fast CPU path, no setup, no note.
    pub fn cpu() -> Self {
        Self::host(Backend::Cpu, 0.0)
    }

    /// A host backend (no adapter, no driver) with the run's setup time.
    pub(crate) fn host(backend: Backend, setup_s: f64) -> Self {
        BackendInfo {
            backend,
            adapter: None,
            driver: None,
            note: None,
            setup_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_and_escapes_agree_with_the_serial_passes() {
        let axes = GridAxes::new(-1.0, 1.0, 300, 700).unwrap();
        let mut s = Surface::zeroed(&axes);
        for (k, v) in s.data.iter_mut().enumerate() {
            // Finite values with their extremes far apart in memory, and escapes.
            *v = match k % 7 {
                0 => f32::INFINITY,
                _ => ((k * 7919) % 10007) as f32 - 5000.5,
            };
        }
        assert_eq!(s.range_and_escapes(), (s.finite_range(), s.escape_cells()));
        s.data.fill(f32::INFINITY);
        assert_eq!(s.range_and_escapes(), (None, s.data.len()));
    }

    #[test]
    fn backend_choices_parse_by_name_in_any_case() {
        assert_eq!(
            value_names::<BackendChoice>(),
            "auto, cpu, gpu or reference"
        );
        for &c in BackendChoice::ALL {
            assert_eq!(c.to_string().parse::<BackendChoice>().unwrap(), c);
            let upper = format!(" {} ", c.to_string().to_uppercase());
            assert_eq!(upper.parse::<BackendChoice>().unwrap(), c);
        }
        assert_eq!(BackendChoice::default().to_string(), "auto");
        assert_eq!(format!("{:>5}", BackendChoice::Cpu), "  cpu");
        let e = "".parse::<BackendChoice>().unwrap_err().to_string();
        assert!(e.contains("unknown backend ''"), "{e}");
    }

    #[test]
    fn reshape_keeps_a_large_enough_buffer_and_replaces_a_small_one() {
        let big = GridAxes::new(-1.0, 1.0, 64, 32).unwrap();
        let small = GridAxes::new(-1.0, 1.0, 16, 8).unwrap();
        let mut s = Surface::zeroed(&big);
        let ptr = s.data.as_ptr();
        s.reshape(&small);
        assert_eq!((s.axes, s.data.len(), s.data.as_ptr()), (small, 128, ptr));
        s.reshape(&big);
        assert_eq!((s.axes, s.data.len(), s.data.as_ptr()), (big, 2048, ptr));
        let larger = GridAxes::new(-1.0, 1.0, 128, 64).unwrap();
        s.reshape(&larger);
        assert_eq!(s.data.len(), larger.cells());
    }
}
