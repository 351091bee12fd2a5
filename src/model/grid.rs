//! Grid axes per docs/model.md section 3: x inclusive at both ends, theta periodic
//! (theta_0 + 2 pi is not repeated). A `GridAxes` is valid by construction: the fields are
//! private, every constructor and every deserialised file goes through [`GridAxes::check`].

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The (x, theta) sample grid. Row j is theta_j, column i is x_i.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridAxesRecord")]
pub struct GridAxes {
    x_min: f64,
    x_max: f64,
    nx: usize,
    theta_0: f64,
    ntheta: usize,
}

/// The fields as a file holds them, before they are checked.
#[derive(Deserialize)]
struct GridAxesRecord {
    x_min: f64,
    x_max: f64,
    nx: usize,
    theta_0: f64,
    ntheta: usize,
}

impl TryFrom<GridAxesRecord> for GridAxes {
    type Error = Error;
    fn try_from(r: GridAxesRecord) -> Result<GridAxes> {
        GridAxes::with_theta_0(r.x_min, r.x_max, r.nx, r.ntheta, r.theta_0)
    }
}

/// The most samples along one axis: cell indices travel as u32 to the GPU and as i32 in a
/// few places.
pub const MAX_AXIS_SAMPLES: usize = 1 << 30;

/// The most cells of one grid: the analysis labels cells with u32 whose top bit is a flag.
pub const MAX_CELLS: usize = (1 << 31) - 1;

impl GridAxes {
    /// The grid with theta starting at -pi (the default turn).
    pub fn new(x_min: f64, x_max: f64, nx: usize, ntheta: usize) -> Result<GridAxes> {
        Self::with_theta_0(x_min, x_max, nx, ntheta, -PI)
    }

    /// The grid with theta starting at `theta_0`.
    pub fn with_theta_0(
        x_min: f64,
        x_max: f64,
        nx: usize,
        ntheta: usize,
        theta_0: f64,
    ) -> Result<GridAxes> {
        let g = GridAxes {
            x_min,
            x_max,
            nx,
            theta_0,
            ntheta,
        };
        g.check()?;
        Ok(g)
    }

    /// The same theta axis over another x range.
    pub fn with_x_range(&self, x_min: f64, x_max: f64) -> Result<GridAxes> {
        Self::with_theta_0(x_min, x_max, self.nx, self.ntheta, self.theta_0)
    }

    /// The same x axis with another number of theta samples.
    pub fn with_ntheta(&self, ntheta: usize) -> Result<GridAxes> {
        Self::with_theta_0(self.x_min, self.x_max, self.nx, ntheta, self.theta_0)
    }

    fn check(&self) -> Result<()> {
        if self.nx < 2 {
            return Err(Error::InvalidGrid(format!("nx = {} (needs >= 2)", self.nx)));
        }
        if self.ntheta < 1 {
            return Err(Error::InvalidGrid(format!(
                "ntheta = {} (needs >= 1)",
                self.ntheta
            )));
        }
        if !self.x_min.is_finite() || !self.x_max.is_finite() || self.x_min >= self.x_max {
            return Err(Error::InvalidGrid(format!(
                "x range {}:{} must be finite with MIN < MAX",
                self.x_min, self.x_max
            )));
        }
        // Samples must be distinct numbers at both ends of the range (where f64 is
        // coarsest), or columns would repeat.
        let n = self.nx;
        if !self.dx().is_finite()
            || self.dx() <= 0.0
            || self.x(1) <= self.x(0)
            || self.x(n - 1) <= self.x(n - 2)
        {
            return Err(Error::InvalidGrid(format!(
                "x range {}:{} over {} samples has no representable spacing",
                self.x_min, self.x_max, self.nx
            )));
        }
        if !self.theta_0.is_finite() {
            return Err(Error::InvalidGrid("theta_0 is not finite".into()));
        }
        if self.nx > MAX_AXIS_SAMPLES || self.ntheta > MAX_AXIS_SAMPLES {
            return Err(Error::InvalidGrid(format!(
                "{} x {} is beyond the 2^30 samples per axis this tool handles",
                self.nx, self.ntheta
            )));
        }
        if self.nx.saturating_mul(self.ntheta) > MAX_CELLS {
            return Err(Error::InvalidGrid(format!(
                "{} x {} = {} cells is beyond the 2^31 - 1 cells one grid may have",
                self.nx,
                self.ntheta,
                self.nx as u64 * self.ntheta as u64
            )));
        }
        Ok(())
    }

    /// The first x sample.
    #[inline]
    pub fn x_min(&self) -> f64 {
        self.x_min
    }

    /// The last x sample.
    #[inline]
    pub fn x_max(&self) -> f64 {
        self.x_max
    }

    /// Samples along x (columns).
    #[inline]
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Samples along theta (rows).
    #[inline]
    pub fn ntheta(&self) -> usize {
        self.ntheta
    }

    /// The first theta sample (radians).
    #[inline]
    pub fn theta_0(&self) -> f64 {
        self.theta_0
    }

    /// Spacing between x samples.
    #[inline]
    pub fn dx(&self) -> f64 {
        (self.x_max - self.x_min) / (self.nx - 1) as f64
    }

    /// Spacing between theta samples.
    #[inline]
    pub fn dtheta(&self) -> f64 {
        2.0 * PI / self.ntheta as f64
    }

    /// x_i; the evaluators and the reference all use this one formula so their samples
    /// agree bit for bit.
    #[inline]
    pub fn x(&self, i: usize) -> f64 {
        self.x_min + i as f64 * self.dx()
    }

    #[inline]
    pub fn theta(&self, j: usize) -> f64 {
        self.theta_0 + j as f64 * self.dtheta()
    }

    pub fn cells(&self) -> usize {
        self.nx * self.ntheta
    }

    /// Refuses a grid whose working set (`bytes_per_cell` per cell) cannot fit in the
    /// memory available now, before anything is allocated.
    pub fn check_memory(&self, bytes_per_cell: u64) -> Result<()> {
        let needed = (self.nx as u64)
            .checked_mul(self.ntheta as u64)
            .and_then(|c| c.checked_mul(bytes_per_cell))
            .unwrap_or(u64::MAX);
        // A quarter of what is free is left to the rest of the system.
        let usable = available_memory() / 4 * 3;
        if needed > usable {
            return Err(Error::GridTooLarge {
                nx: self.nx,
                ntheta: self.ntheta,
                needed_mib: needed.div_ceil(1 << 20),
                available_mib: usable >> 20,
            });
        }
        Ok(())
    }
}

/// Peak bytes per cell of each job: the peak resident memory at 4096^2 on convex39 over
/// the cells, 13.0 for `surface` (the surface, and its two heightmaps built and encoded
/// beside the .npy's write) and 13.8 for `analyze` (labels, sweep and pictures), rounded
/// up. The up-front memory check uses them, so a grid that passes it does not run out
/// of memory later.
pub const SURFACE_BYTES_PER_CELL: u64 = 14;
pub const ANALYZE_BYTES_PER_CELL: u64 = 15;

/// Bytes of memory available to this process: the least of MemAvailable (/proc/meminfo),
/// the cgroup's limit less its usage (v2 memory.max, v1 memory.limit_in_bytes) and the
/// address-space limit (RLIMIT_AS, `ulimit -v`) less what the process has mapped; 4 GiB
/// where none can be read.
pub fn available_memory() -> u64 {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let num = |s: Option<String>| s.and_then(|s| s.trim().parse::<u64>().ok());
    let mut avail = read("/proc/meminfo")
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map(|kib| kib * 1024)
        .unwrap_or(4 << 30);
    for (limit, usage) in [
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ),
    ] {
        // "max" (v2) does not parse: no limit.
        if let Some(l) = num(read(limit)) {
            avail = avail.min(l.saturating_sub(num(read(usage)).unwrap_or(0)));
        }
    }
    if let Some(l) = address_space_limit() {
        let mapped = read("/proc/self/status")
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("VmSize:"))
                    .and_then(|l| l.split_whitespace().nth(1))
                    .and_then(|v| v.parse::<u64>().ok())
            })
            .map(|kib| kib * 1024)
            .unwrap_or(0);
        avail = avail.min(l.saturating_sub(mapped));
    }
    avail
}

/// RLIMIT_AS (`ulimit -v`) in bytes, if one is set.
fn address_space_limit() -> Option<u64> {
    #[cfg(unix)]
    {
        let mut r = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes one rlimit into the struct it is given.
        let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut r) } == 0;
        // rlim_t is u64 on Linux but not on every unix.
        #[allow(clippy::unnecessary_cast)]
        let cur = r.rlim_cur as u64;
        (ok && r.rlim_cur != libc::RLIM_INFINITY).then_some(cur)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deserialised_axes_are_checked() {
        let ok = r#"{"x_min": -2, "x_max": 2, "nx": 5, "theta_0": 0.5, "ntheta": 4}"#;
        let a: GridAxes = serde_json::from_str(ok).unwrap();
        assert_eq!((a.nx(), a.ntheta(), a.theta_0(), a.dx()), (5, 4, 0.5, 1.0));
        for (bad, needle) in [
            (
                r#"{"x_min": 2, "x_max": -2, "nx": 5, "theta_0": 0, "ntheta": 4}"#,
                "x range",
            ),
            (
                r#"{"x_min": -2, "x_max": 2, "nx": 1, "theta_0": 0, "ntheta": 4}"#,
                "nx = 1",
            ),
            (
                r#"{"x_min": -2, "x_max": 2, "nx": 5, "theta_0": 0, "ntheta": 0}"#,
                "ntheta = 0",
            ),
            (
                r#"{"x_min": -2, "x_max": 2, "nx": 65536, "theta_0": 0, "ntheta": 65536}"#,
                "2^31 - 1 cells",
            ),
        ] {
            let e = serde_json::from_str::<GridAxes>(bad).unwrap_err();
            assert!(e.to_string().contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn a_spacing_that_underflows_is_refused() {
        // Distinct ends whose difference over the samples is not a number.
        assert!(GridAxes::new(-f64::MAX, f64::MAX, 3, 4).is_err());
        assert!(GridAxes::new(1.0, 1.0 + f64::EPSILON, 1 << 20, 4).is_err());
    }
}
