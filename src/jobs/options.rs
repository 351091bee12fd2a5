//! The options of a job beyond its inputs, checked: analysis, verification, plan, GPU.

use super::Style;
use crate::analysis::AnalyzeOptions;
use crate::error::{Error, Result};
use crate::eval::GpuOptions;
use crate::plan::verify::PlanVerifyOptions;
use crate::plan::{PlanOptions, Polarity};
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
    let basins = basins
        .map(|k| at_least_one(k, "basins", style))
        .transpose()?;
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

/// The plan options: `threshold` (None: Otsu's) in 0..255, `polarity` auto, dark or light
/// (None: auto), `simplify_px` non-negative, `fit_px` positive, and `verify` (None: no
/// squeezes) the poses around the start with their `seed`.
#[allow(clippy::too_many_arguments)]
pub fn plan_options(
    threshold: Option<f64>,
    polarity: Option<&str>,
    simplify_px: f64,
    fit_px: f64,
    nx: usize,
    ntheta: usize,
    verify: Option<usize>,
    seed: u64,
    style: Style,
) -> Result<PlanOptions> {
    if let Some(t) = threshold {
        if !(0.0..=255.0).contains(&t) {
            return Err(Error::Invalid(format!(
                "{} must be auto or a number in 0-255",
                style.name("threshold", &t, false)
            )));
        }
    }
    let polarity = match polarity.unwrap_or("auto") {
        "auto" => None,
        p => Some(p.parse::<Polarity>()?),
    };
    if !(simplify_px.is_finite() && simplify_px >= 0.0) {
        return Err(Error::Invalid(format!(
            "{} must be a non-negative number",
            style.name("simplify_px", &simplify_px, false)
        )));
    }
    if !(fit_px.is_finite() && fit_px > 0.0) {
        return Err(Error::Invalid(format!(
            "{} must be a positive number",
            style.name("fit_px", &fit_px, false)
        )));
    }
    Ok(PlanOptions {
        threshold,
        polarity,
        simplify_px,
        fit_px,
        nx,
        ntheta,
        verify: verify.map(|around| PlanVerifyOptions {
            around,
            seed,
            ..Default::default()
        }),
        ..Default::default()
    })
}
