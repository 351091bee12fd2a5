//! The options of a job beyond its inputs, checked: analysis, verification, GPU.

use super::Style;
use crate::analysis::AnalyzeOptions;
use crate::error::{Error, Result};
use crate::eval::GpuOptions;
use crate::verify::VerifyOptions;

/// A count that must be at least 1 (any integer type: Python passes signed ones).
pub fn at_least_one<T>(value: T, name: &str, style: Style) -> Result<usize>
where
    T: Copy + std::fmt::Display + TryInto<usize>,
{
    match value.try_into() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(Error::Invalid(format!(
            "{} must be at least 1",
            style.name(name, &value, true)
        ))),
    }
}

/// The analysis options: `dv` positive, `persistence` non-negative, `max_basins` at least 1.
pub fn analyze_options<T>(
    dv: Option<f64>,
    persistence: Option<f64>,
    max_basins: T,
    style: Style,
) -> Result<AnalyzeOptions>
where
    T: Copy + std::fmt::Display + TryInto<usize>,
{
    let max_basins = at_least_one(max_basins, "max_basins", style)?;
    if let Some(v) = dv {
        if !(v.is_finite() && v > 0.0) {
            return Err(Error::Invalid(format!(
                "{} must be a positive number",
                style.name("dv", &v, false)
            )));
        }
    }
    if let Some(p) = persistence {
        if !(p.is_finite() && p >= 0.0) {
            return Err(Error::Invalid(format!(
                "{} must be a non-negative number",
                style.name("persistence", &p, false)
            )));
        }
    }
    Ok(AnalyzeOptions {
        dv,
        persistence_tolerance: persistence,
        max_basins,
        ..Default::default()
    })
}

/// The verification options: at least one start per basin and, when given, at least one
/// basin (zero of either would check nothing and say ok).
/// A `basins` that is no count at all (a negative Python int) is named as such.
pub fn verify_options<T, B>(
    starts: T,
    seed: u64,
    basins: Option<B>,
    style: Style,
) -> Result<VerifyOptions>
where
    T: Copy + std::fmt::Display + TryInto<usize>,
    B: Copy + std::fmt::Display + TryInto<usize>,
{
    let starts = at_least_one(starts, "starts", style)?;
    let basins = match basins {
        None => None,
        Some(k) if k.try_into().is_err() => {
            return Err(Error::Invalid(format!(
                "{} must be a non-negative integer",
                style.name("basins", &k, false)
            )))
        }
        Some(k) => Some(at_least_one(k, "basins", style)?),
    };
    Ok(VerifyOptions {
        starts,
        seed,
        basins,
        ..Default::default()
    })
}

/// The GPU options of a run: the adapter whose name contains `adapter`, tiles of at most
/// `max_tile_cells` (at least 1). Software adapters are left to `Evaluator::open` (`gpu`
/// takes any adapter, `auto` a hardware one).
pub fn gpu_options(adapter: Option<String>, max_tile_cells: Option<usize>) -> Result<GpuOptions> {
    if let Some(n) = max_tile_cells {
        at_least_one(n, "max_tile_cells", Style::Flags)?;
    }
    Ok(GpuOptions {
        adapter,
        allow_software: false,
        max_tile_cells,
    })
}
