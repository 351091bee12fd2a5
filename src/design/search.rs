//! One finger placement for a set of parts: every candidate placement (per plate: spacing
//! and offset, within limits and a step) is evaluated for every part in GPU batches (the
//! CPU where there is no GPU), each surface is analysed, and the placements for which every
//! part has a V-bottom basin in form closure are ranked by the worst part's capture depth,
//! then by the worst part's cage area. With a required finger tolerance T, a part's grasp
//! is the V-bottom in form closure with the largest certified tolerance, it counts only
//! when that tolerance is at least T, and placements rank by the worst part's tolerance
//! first, then depth and area.

use rayon::prelude::*;
use serde::Serialize;

use super::FingerLimits;
use crate::analysis::{self, AnalyzeOptions, BasinReport};
use crate::error::{Error, Result};
use crate::eval::{BackendInfo, Evaluator};
use crate::model::{GridAxes, Gripper, Part, Stroke};
use crate::output::figures::{self, ObjectiveMap};

/// A closed range swept with a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sweep {
    pub min: f64,
    pub max: f64,
    pub step: f64,
}

impl Sweep {
    pub fn values(&self) -> Vec<f64> {
        if self.step <= 0.0 || self.max <= self.min {
            return vec![self.min];
        }
        let n = ((self.max - self.min) / self.step + 1e-9).floor() as usize;
        (0..=n).map(|k| self.min + k as f64 * self.step).collect()
    }
}

/// The search space and settings.
#[derive(Debug, Clone)]
pub struct DesignOptions {
    pub spacing: Sweep,
    pub offset: Sweep,
    /// Search the lower plate's spacing and offset independently (else the lower plate
    /// mirrors the upper one).
    pub independent_plates: bool,
    pub finger_radius: f64,
    pub stroke: Stroke,
    pub limits: FingerLimits,
    pub nx: usize,
    pub ntheta: usize,
    /// Candidates per evaluation batch (one GPU submission batch on the GPU).
    pub batch: usize,
    /// The finger tolerance (mm) every part's grasp must certify; None: any grasp counts.
    pub finger_tolerance: Option<f64>,
}

/// A part's result under one placement.
#[derive(Debug, Clone, Serialize)]
pub struct PartResult {
    pub part: String,
    /// The part's grasp, if any: the deepest V-bottom basin in form closure (with a
    /// required finger tolerance, the one with the largest tolerance that meets it).
    pub v_depth: Option<f64>,
    pub v_cage_area: Option<f64>,
    pub v_min: Option<(f64, f64)>,
    /// That grasp's certified finger tolerance (mm; null where it is not certified).
    pub finger_tolerance: Option<f64>,
    pub basins: usize,
}

/// One candidate placement.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// (spacing, offset) of the upper and the lower plate.
    pub upper: (f64, f64),
    pub lower: (f64, f64),
    pub fingers: [f64; 4],
    pub parts: Vec<PartResult>,
    /// Every part has a V-bottom in form closure.
    pub feasible: bool,
    /// The worst part's capture depth and cage area (None unless feasible).
    pub worst_depth: Option<f64>,
    pub worst_area: Option<f64>,
    /// The worst part's finger tolerance (None unless feasible and every grasp certified).
    pub worst_tolerance: Option<f64>,
    /// Why the placement was not evaluated (outside the limits).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
}

/// The ranking, written as design.json.
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    pub parts: Vec<String>,
    pub spacing: Sweep,
    pub offset: Sweep,
    pub independent_plates: bool,
    /// The finger tolerance required of every part's grasp (mm), if any.
    pub finger_tolerance: Option<f64>,
    pub grid: GridAxes,
    pub backend: BackendInfo,
    pub evaluated: usize,
    pub feasible: usize,
    /// Indices into `candidates`, best first (feasible ones only).
    pub ranking: Vec<usize>,
    pub candidates: Vec<Candidate>,
    pub found: bool,
    pub message: String,
}

impl DesignReport {
    pub fn best(&self) -> Option<&Candidate> {
        self.ranking.first().map(|&k| &self.candidates[k])
    }

    /// The top `n` as a text table.
    pub fn table(&self, n: usize) -> String {
        let mut s = format!(
            "{:>4} {:>10} {:>10} {:>10} {:>10}  {:>12} {:>12} {:>10}  fingers\n",
            "rank",
            "up space",
            "up offset",
            "lo space",
            "lo offset",
            "worst depth",
            "worst area",
            "worst tol"
        );
        for (r, &k) in self.ranking.iter().take(n).enumerate() {
            let c = &self.candidates[k];
            s += &format!(
                "{:>4} {:>10.4} {:>10.4} {:>10.4} {:>10.4}  {:>12.5} {:>12.5} {:>10.5}  [{:.3}, {:.3}, {:.3}, {:.3}]\n",
                r + 1,
                c.upper.0,
                c.upper.1,
                c.lower.0,
                c.lower.1,
                c.worst_depth.unwrap_or(f64::NAN),
                c.worst_area.unwrap_or(f64::NAN),
                c.worst_tolerance.unwrap_or(f64::NAN),
                c.fingers[0],
                c.fingers[1],
                c.fingers[2],
                c.fingers[3]
            );
        }
        s
    }
}

fn fingers_of(upper: (f64, f64), lower: (f64, f64)) -> [f64; 4] {
    [
        upper.1 - upper.0 / 2.0,
        upper.1 + upper.0 / 2.0,
        lower.1 - lower.0 / 2.0,
        lower.1 + lower.0 / 2.0,
    ]
}

/// Searches the placements for `parts`, every batch evaluated with `ev` (opened once for
/// the whole search).
pub fn design(ev: &Evaluator, parts: &[Part], opts: &DesignOptions) -> Result<DesignReport> {
    if parts.is_empty() {
        return Err(Error::Invalid("design needs at least one part".into()));
    }
    let mut cands = candidates(opts);
    let axes = search_grid(parts, &cands, opts)?;
    let aopts = AnalyzeOptions {
        squeeze_samples: 0,
        max_basins: 6,
        ..Default::default()
    };
    let todo: Vec<usize> = (0..cands.len())
        .filter(|&k| cands[k].skipped.is_none())
        .collect();
    let mut backend = ev.info();
    // A stop asked for ([`crate::cancel`]) is seen per chunk of placements and, through
    // the scope each analysis runs in, inside every analysis.
    let stop = crate::cancel::current();
    for chunk in todo.chunks(opts.batch.max(1)) {
        stop.check()?;
        backend =
            evaluate_chunk(ev, parts, &axes, &aopts, opts, chunk, &mut cands)?.unwrap_or(backend);
    }
    let ranking = rank(&cands, opts);
    let evaluated = todo.len();
    let feasible = ranking.len();
    let names: Vec<String> = parts.iter().map(|p| p.name().to_string()).collect();
    let message = summary_message(&cands, &ranking, parts.len(), evaluated, opts);
    Ok(DesignReport {
        parts: names,
        spacing: opts.spacing,
        offset: opts.offset,
        independent_plates: opts.independent_plates,
        finger_tolerance: opts.finger_tolerance,
        grid: axes,
        backend,
        evaluated,
        feasible,
        ranking,
        candidates: cands,
        found: feasible > 0,
        message,
    })
}

/// Every placement of the search space (spacing x offset, for each plate or for both), its
/// fingers, and why it is skipped where it is outside the finger limits.
fn candidates(opts: &DesignOptions) -> Vec<Candidate> {
    let plates: Vec<(f64, f64)> = opts
        .spacing
        .values()
        .into_iter()
        .flat_map(|s| opts.offset.values().into_iter().map(move |o| (s, o)))
        .collect();
    let mut cands: Vec<Candidate> = Vec::new();
    for &u in &plates {
        let lowers: Vec<(f64, f64)> = if opts.independent_plates {
            plates.clone()
        } else {
            vec![u]
        };
        for l in lowers {
            let fingers = fingers_of(u, l);
            let skipped = opts.limits.check(&fingers).err();
            cands.push(Candidate {
                upper: u,
                lower: l,
                fingers,
                parts: Vec::new(),
                feasible: false,
                worst_depth: None,
                worst_area: None,
                worst_tolerance: None,
                skipped,
            });
        }
    }
    cands
}

/// One grid for every candidate (a batch shares its grid): wide enough for the widest
/// placement and the largest part.
fn search_grid(parts: &[Part], cands: &[Candidate], opts: &DesignOptions) -> Result<GridAxes> {
    let reach = parts.iter().map(|p| p.radius()).fold(0.0, f64::max) + opts.finger_radius;
    let fx: Vec<f64> = cands
        .iter()
        .filter(|c| c.skipped.is_none())
        .flat_map(|c| c.fingers)
        .collect();
    if fx.is_empty() {
        return Err(Error::Invalid(
            "every placement of the search space is outside the finger limits".into(),
        ));
    }
    let (lo, hi) = crate::pipeline::x_range_for(fx.iter().copied(), reach);
    GridAxes::new(lo, hi, opts.nx, opts.ntheta)
}

/// One chunk of placements (the candidates `chunk`): their surfaces evaluated in one
/// batch, every part analysed on each, and each candidate's results and worst values
/// filled in. Returns the backend that evaluated the batch.
fn evaluate_chunk(
    ev: &Evaluator,
    parts: &[Part],
    axes: &GridAxes,
    aopts: &AnalyzeOptions,
    opts: &DesignOptions,
    chunk: &[usize],
    cands: &mut [Candidate],
) -> Result<Option<BackendInfo>> {
    let stop = crate::cancel::current();
    let grippers: Vec<Gripper> = chunk
        .iter()
        .map(|&k| Gripper::new(cands[k].fingers, opts.finger_radius, opts.stroke))
        .collect::<Result<_>>()?;
    let pairs: Vec<(&Part, &Gripper)> = grippers
        .iter()
        .flat_map(|g| parts.iter().map(move |p| (p, g)))
        .collect();
    let (surfaces, infos): (Vec<_>, Vec<_>) = ev.evaluate_many(&pairs, axes)?.into_iter().unzip();
    let backend = infos.into_iter().last();
    let results: Vec<Result<PartResult>> = pairs
        .par_iter()
        .zip(surfaces.par_iter())
        .map(|(&(p, g), s)| {
            let rep = stop.scope(|| analysis::analyze(s, p, g, aopts))?;
            let best = grasp_of(&rep.basins, opts.finger_tolerance);
            Ok(PartResult {
                part: p.name().to_string(),
                v_depth: best.map(|b| b.depth),
                v_cage_area: best.map(|b| b.cage.area),
                v_min: best.map(|b| (b.min.x, b.min.theta)),
                finger_tolerance: best.and_then(tolerance_mm),
                basins: rep.basins.len(),
            })
        })
        .collect();
    let mut it = results.into_iter();
    for &k in chunk {
        let prs: Vec<PartResult> = (0..parts.len())
            .map(|_| it.next().unwrap())
            .collect::<Result<_>>()?;
        let c = &mut cands[k];
        c.feasible = prs.iter().all(|r| r.v_depth.is_some());
        if c.feasible {
            c.worst_depth = prs.iter().filter_map(|r| r.v_depth).reduce(f64::min);
            c.worst_area = prs.iter().filter_map(|r| r.v_cage_area).reduce(f64::min);
            c.worst_tolerance = prs
                .iter()
                .map(|r| r.finger_tolerance)
                .collect::<Option<Vec<f64>>>()
                .and_then(|t| t.into_iter().reduce(f64::min));
        }
        c.parts = prs;
    }
    Ok(backend)
}

/// The feasible candidates, best first: by worst certified tolerance where one is
/// required, then worst capture depth, then worst cage area.
fn rank(cands: &[Candidate], opts: &DesignOptions) -> Vec<usize> {
    let mut ranking: Vec<usize> = (0..cands.len()).filter(|&k| cands[k].feasible).collect();
    let by = |a: Option<f64>, b: Option<f64>| {
        b.unwrap_or(f64::NEG_INFINITY)
            .total_cmp(&a.unwrap_or(f64::NEG_INFINITY))
    };
    ranking.sort_by(|&a, &b| {
        let (ca, cb) = (&cands[a], &cands[b]);
        let tolerance = match opts.finger_tolerance {
            Some(_) => by(ca.worst_tolerance, cb.worst_tolerance),
            None => std::cmp::Ordering::Equal,
        };
        tolerance
            .then(by(ca.worst_depth, cb.worst_depth))
            .then(by(ca.worst_area, cb.worst_area))
    });
    ranking
}

/// The one-line outcome: how many placements serve every part and the best one, or how
/// far the best placements got.
fn summary_message(
    cands: &[Candidate],
    ranking: &[usize],
    nparts: usize,
    evaluated: usize,
    opts: &DesignOptions,
) -> String {
    let feasible = ranking.len();
    let wanted = match opts.finger_tolerance {
        Some(t) => format!(" with finger tolerance >= {t}"),
        None => String::new(),
    };
    if feasible > 0 {
        let b = &cands[ranking[0]];
        let tol = match b.worst_tolerance {
            Some(t) => format!(", worst finger tolerance {t:.5}"),
            None => String::new(),
        };
        format!(
            "{feasible} of {evaluated} placements give every part a V-bottom in form closure{wanted}; the best, fingers {:?}, has worst capture depth {:.5}{tol}",
            b.fingers,
            b.worst_depth.unwrap_or(f64::NAN)
        )
    } else {
        let most = cands
            .iter()
            .map(|c| c.parts.iter().filter(|r| r.v_depth.is_some()).count())
            .max()
            .unwrap_or(0);
        format!(
            "no placement in the search space gives every part a V-bottom in form closure{wanted} (the best placements serve {most} of {} parts); widen the spacing or offset range, or refine the step",
            nparts
        )
    }
}

/// A part's grasp among its basins: the deepest V-bottom in form closure the analysis
/// trusts; with a required tolerance `t`, the one with the largest certified tolerance
/// among those whose tolerance is at least `t` (ties: the deeper).
pub fn grasp_of(basins: &[BasinReport], t: Option<f64>) -> Option<&BasinReport> {
    let held = basins
        .iter()
        .filter(|b| b.bottom == crate::analysis::Bottom::V && b.form_closure.closed)
        .filter(|b| !b.disagreement);
    match t {
        None => held.max_by(|a, b| a.depth.total_cmp(&b.depth)),
        Some(t) => held
            .filter(|b| tolerance_mm(b).is_some_and(|mm| mm >= t))
            .max_by(|a, b| {
                let (ta, tb) = (tolerance_mm(a).unwrap(), tolerance_mm(b).unwrap());
                ta.total_cmp(&tb).then(a.depth.total_cmp(&b.depth))
            }),
    }
}

/// A basin's certified finger tolerance in mm, if it has one.
fn tolerance_mm(b: &BasinReport) -> Option<f64> {
    b.finger_tolerance.as_ref().and_then(|t| t.mm)
}

/// Plots the objective over the placement space: the worst part's capture depth at each
/// (spacing, offset) of the upper plate (with independent plates, the best lower plate for
/// it), infeasible placements grey, skipped ones white, the chosen one ringed; drawn by
/// [`figures::objective_plot`].
pub fn write_objective_plot<'a>(
    rep: &DesignReport,
    dest: impl Into<figures::Dest<'a>>,
) -> Result<()> {
    let sp = rep.spacing.values();
    let of = rep.offset.values();
    let mut best: std::collections::HashMap<(usize, usize), Option<f64>> = Default::default();
    let idx = |v: f64, vals: &[f64]| {
        vals.iter()
            .enumerate()
            .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))
            .map(|(k, _)| k)
            .unwrap_or(0)
    };
    for c in &rep.candidates {
        if c.skipped.is_some() {
            continue;
        }
        let key = (idx(c.upper.0, &sp), idx(c.upper.1, &of));
        let e = best.entry(key).or_insert(None);
        if let Some(d) = c.worst_depth {
            *e = Some(e.map_or(d, |x: f64| x.max(d)));
        }
    }
    figures::objective_plot(
        &ObjectiveMap {
            spacing: sp,
            offset: of,
            cells: best,
            chosen: rep.best().map(|b| b.upper),
        },
        dest,
    )
}
