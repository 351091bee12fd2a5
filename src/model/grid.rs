//! Grid axes per docs/model.md section 3: x inclusive at both ends, theta periodic
//! (theta_0 + 2 pi is not repeated).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The (x, theta) sample grid. Row j is theta_j, column i is x_i.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridAxes {
    pub x_min: f64,
    pub x_max: f64,
    pub nx: usize,
    pub theta_0: f64,
    pub ntheta: usize,
}

impl GridAxes {
    pub fn new(x_min: f64, x_max: f64, nx: usize, ntheta: usize) -> Result<GridAxes> {
        let g = GridAxes {
            x_min,
            x_max,
            nx,
            theta_0: -PI,
            ntheta,
        };
        g.validate()?;
        Ok(g)
    }

    pub fn validate(&self) -> Result<()> {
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
        if !self.theta_0.is_finite() {
            return Err(Error::InvalidGrid("theta_0 is not finite".into()));
        }
        // Cell indices travel as u32 to the GPU and as i32 in a few places.
        if self.nx > (1 << 30) || self.ntheta > (1 << 30) {
            return Err(Error::InvalidGrid(format!(
                "{} x {} is beyond the 2^30 samples per axis this tool handles",
                self.nx, self.ntheta
            )));
        }
        Ok(())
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
        let available = available_memory();
        // Leave a quarter of what is free to the rest of the system.
        if needed > available / 4 * 3 {
            return Err(Error::GridTooLarge {
                nx: self.nx,
                ntheta: self.ntheta,
                needed_mib: needed.div_ceil(1 << 20),
                available_mib: available >> 20,
            });
        }
        Ok(())
    }
}

/// Bytes of memory available to this process: MemAvailable from /proc/meminfo, bounded by
/// the cgroup limit where there is one; 4 GiB where neither can be read.
pub fn available_memory() -> u64 {
    let mut avail = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map(|kib| kib * 1024)
        .unwrap_or(4 << 30);
    if let Ok(s) = std::fs::read_to_string("/sys/fs/cgroup/memory.max") {
        if let Ok(limit) = s.trim().parse::<u64>() {
            let used = std::fs::read_to_string("/sys/fs/cgroup/memory.current")
                .ok()
                .and_then(|s| s.trim().parse::<u64>().ok())
                .unwrap_or(0);
            avail = avail.min(limit.saturating_sub(used));
        }
    }
    avail
}
