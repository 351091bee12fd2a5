//! The paper's Algorithm 1 (docs/model.md section 5): the part's deepest basin is not a V-bottom;
//! keep the part at that minimum X0, open the plates by dL each (distance d + 2 k dL), slide
//! each plate's fingers along the plate towards each other until they touch the part again,
//! and re-evaluate; repeat until a V-bottom in form closure appears or no placement is left
//! (the fingers would meet, leave their range or come closer than the minimum spacing, the
//! part does not reach the plate, or the stroke is exceeded).

use serde::Serialize;

use super::FingerLimits;
use crate::analysis::{self, AnalyzeOptions, BasinReport, Bottom, Report};
use crate::error::Result;
use crate::eval::{reference, Evaluator, Surface};
use crate::model::{GridAxes, Gripper, Part};
use crate::output::{self, names, AtomicDir};
use crate::pipeline;

/// Settings of an adjustment.
#[derive(Debug, Clone)]
pub struct AdjustOptions {
    /// Opening per step (each plate); None: 1 % of the part's diameter.
    pub dl: Option<f64>,
    pub max_steps: usize,
    pub limits: FingerLimits,
    /// Grid samples of each re-evaluation; the x range follows the fingers.
    pub nx: usize,
    pub ntheta: usize,
}

impl Default for AdjustOptions {
    fn default() -> Self {
        AdjustOptions {
            dl: None,
            max_steps: 60,
            limits: FingerLimits::default(),
            nx: crate::pipeline::COARSE_GRID.0,
            ntheta: crate::pipeline::COARSE_GRID.1,
        }
    }
}

/// The deepest basin of one evaluation, in brief.
#[derive(Debug, Clone, Serialize)]
pub struct BasinBrief {
    pub x: f64,
    pub theta: f64,
    pub g: f64,
    pub depth: f64,
    pub bottom: Bottom,
    pub form_closure: bool,
    pub contacts: usize,
    pub cage_area: f64,
    /// The basin's certified finger tolerance (a V-bottom in form closure), else null.
    pub finger_tolerance: Option<analysis::tolerance::FingerTolerance>,
}

impl BasinBrief {
    pub fn of(b: &BasinReport) -> Self {
        BasinBrief {
            x: b.min.x,
            theta: b.min.theta,
            g: b.min.g,
            depth: b.depth,
            bottom: b.bottom,
            form_closure: b.form_closure.closed,
            contacts: b.form_closure.contacts.len(),
            cage_area: b.cage.area,
            finger_tolerance: b.finger_tolerance.clone(),
        }
    }

    pub fn is_v_closed(&self) -> bool {
        self.bottom == Bottom::V && self.form_closure
    }
}

/// One step of Algorithm 1.
#[derive(Debug, Clone, Serialize)]
pub struct AdjustStep {
    pub step: usize,
    /// Each plate opened by this much from the plates' positions at X0.
    pub opening: f64,
    /// Plate distance (finger-centre lines) with the part held at X0.
    pub plate_distance: f64,
    pub fingers: [f64; 4],
    /// The analytic form-closure test at X0 with these fingers (all four touch by
    /// construction).
    pub closure_at_x0: bool,
    /// The deepest basin of the re-evaluated surface.
    pub deepest: Option<BasinBrief>,
    pub v_bottom: bool,
}

/// The whole adjustment, written as adjust.json.
#[derive(Debug, Clone, Serialize)]
pub struct AdjustReport {
    pub part: String,
    pub start: Gripper,
    pub initial: Option<BasinBrief>,
    /// The pose held while the fingers move (the initial deepest basin's minimum).
    pub x0: Option<(f64, f64)>,
    pub dl: f64,
    pub limits: FingerLimits,
    pub steps: Vec<AdjustStep>,
    /// The gripper found, if any.
    pub result: Option<Gripper>,
    /// "already a V-bottom", "V-bottom after N steps" or why it stopped.
    pub outcome: String,
}

/// An evaluation and analysis of one gripper on the adjustment's grid.
pub struct Evaluated {
    pub gripper: Gripper,
    pub axes: GridAxes,
    pub surface: Surface,
    /// What computed the surface, and how long it took (for surface.json).
    pub backend: crate::eval::BackendInfo,
    pub evaluate_s: f64,
    pub report: Report,
}

/// Evaluates (with the run's evaluator) and analyses one gripper on the adjustment's grid.
pub fn evaluate(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    opts: &AdjustOptions,
) -> Result<Evaluated> {
    let (lo, hi) = pipeline::default_x_range(part, gripper);
    let axes = GridAxes::new(lo, hi, opts.nx, opts.ntheta)?;
    let (surface, backend, evaluate_s) = pipeline::evaluate_timed(ev, part, gripper, &axes)?;
    // The same analysis `analyze` writes: the first and the last step's reports are the
    // ones adjust writes, without analysing their surfaces again.
    let report = analysis::analyze(&surface, part, gripper, &AnalyzeOptions::default())?;
    Ok(Evaluated {
        gripper: gripper.clone(),
        axes,
        surface,
        backend,
        evaluate_s,
        report,
    })
}

/// Slides a finger from `from` towards `to` along the plate at height `h` until it touches
/// the placed part (`height(f) == h`, approached from outside); None when it reaches `to`
/// first. `height` is top (upper plate, touching when >= h) or -bot (lower plate).
fn slide(height: &dyn Fn(f64) -> f64, from: f64, to: f64, h: f64, step: f64) -> Option<f64> {
    // A finger that touches now stays; `step` also sets the touching tolerance (rounding
    // of the plate height computed from the same finger).
    let h = h - 1e-9 * step;
    if height(from) >= h {
        return Some(from);
    }
    let dir = if to > from { 1.0 } else { -1.0 };
    let n = ((to - from).abs() / step).ceil() as usize;
    let mut prev = from;
    for k in 1..=n {
        let f = if k == n {
            to
        } else {
            from + dir * step * k as f64
        };
        if height(f) >= h {
            // Bisect the crossing between prev (below h) and f (at or above).
            let (mut a, mut b) = (prev, f);
            for _ in 0..80 {
                let m = 0.5 * (a + b);
                if height(m) >= h {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Some(b);
        }
        prev = f;
    }
    None
}

/// The pose Algorithm 1 holds the part at: the basin's minimum, or for a flat bottom the
/// middle of the longest level segment of G through it (in (x, rho theta)). At an end of
/// a flat segment a free finger is about to touch, and sliding the free fingers there puts
/// both of a plate's fingers on either side of one corner, so that they meet after an
/// opening or two (a 2.5 x 1 rectangle between fingers at -0.5, 0.5, -0.5, 0.5); from the
/// middle they close on the part symmetrically, as in the paper's Figs. 7 and 13.
fn hold_pose(part: &Part, gripper: &Gripper, b: &BasinReport) -> (f64, f64) {
    let (x0, th0, g0) = (b.min.x, b.min.theta, b.min.g);
    if b.bottom != Bottom::Flat {
        return (x0, th0);
    }
    let rho = part.radius();
    let level = g0 + 1e-9 * rho;
    let flat = |x: f64| reference::g(part, gripper, x, th0) <= level;
    // How far G stays at the minimum's level along x (a polygon's flat bottom is a
    // translation along parallel contacts, so it runs along x at the minimum's theta):
    // steps of 1e-3 rho, then bisection of the last.
    let reach = |dir: f64| {
        let h = 1e-3 * rho;
        let mut t = 0.0;
        while t < 4.0 * rho && flat(x0 + dir * (t + h)) {
            t += h;
        }
        let (mut lo, mut hi) = (t, t + h);
        for _ in 0..50 {
            let m = 0.5 * (lo + hi);
            if flat(x0 + dir * m) {
                lo = m;
            } else {
                hi = m;
            }
        }
        lo
    };
    (x0 + 0.5 * (reach(1.0) - reach(-1.0)), th0)
}

/// The fingers at plate heights (hu, hl) (at `opening`): each plate's two fingers slid
/// from `f` until they touch the part (`heights`: the part's top and its negated bottom
/// under a finger), within the finger limits and the stroke; Err says why no placement
/// is left.
fn fingers_at(
    f: [f64; 4],
    (top, nbot): (&dyn Fn(f64) -> f64, &dyn Fn(f64) -> f64),
    (hu, hl): (f64, f64),
    step: f64,
    opening: f64,
    opts: &AdjustOptions,
    gripper: &Gripper,
) -> std::result::Result<[f64; 4], String> {
    let (l1, r2) = if f[0] <= f[1] { (0, 1) } else { (1, 0) };
    let (l3, r4) = if f[2] <= f[3] { (2, 3) } else { (3, 2) };
    let mut nf = f;
    let mut fail = None;
    for (a, b, height, hh, plate) in [(l1, r2, top, hu, "upper"), (l3, r4, nbot, -hl, "lower")] {
        match (
            slide(height, f[a], f[b], hh, step),
            slide(height, f[b], f[a], hh, step),
        ) {
            (Some(p), Some(q)) if p <= q => {
                nf[a] = p;
                nf[b] = q;
            }
            _ => {
                fail = Some(format!(
                "the {plate} plate's fingers meet before touching the part at opening {opening:.6}"
            ))
            }
        }
    }
    if fail.is_none() {
        if let Err(why) = opts.limits.check(&nf) {
            fail = Some(why);
        }
    }
    if fail.is_none() && hu - hl > gripper.stroke().max() {
        fail = Some(format!(
            "the plate distance {:.6} exceeds the stroke's maximum {}",
            hu - hl,
            gripper.stroke().max()
        ));
    }
    match fail {
        Some(why) => Err(why),
        None => Ok(nf),
    }
}

/// Runs Algorithm 1 from `gripper`, every step evaluated with `ev` (opened once for the
/// whole adjustment). `initial` may carry an evaluation already made.
pub fn adjust(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    opts: &AdjustOptions,
    initial: Option<Evaluated>,
) -> Result<(AdjustReport, Evaluated, Option<Evaluated>)> {
    let dl = opts.dl.unwrap_or(0.01 * part.diameter());
    let first = match initial {
        Some(e) => e,
        None => evaluate(ev, part, gripper, opts)?,
    };
    let mut rep = AdjustReport {
        part: part.name().to_string(),
        start: gripper.clone(),
        initial: first.report.basins.first().map(BasinBrief::of),
        x0: None,
        dl,
        limits: opts.limits,
        steps: Vec::new(),
        result: None,
        outcome: String::new(),
    };
    let Some(b0) = first.report.basins.first() else {
        rep.outcome = "no basin: the part is not caged by this gripper, so there is no pose to hold while adjusting".into();
        return Ok((rep, first, None));
    };
    if BasinBrief::of(b0).is_v_closed() {
        rep.outcome = "already a V-bottom in form closure; nothing to adjust".into();
        rep.result = Some(gripper.clone());
        return Ok((rep, first, None));
    }
    let (x0, th0) = hold_pose(part, gripper, b0);
    rep.x0 = Some((x0, th0));
    let poly = reference::place(part, x0, th0);
    let r = gripper.finger_radius();
    let top = |f: f64| reference::top(&poly, f, r);
    let nbot = |f: f64| -reference::bot(&poly, f, r);
    let h = reference::finger_heights(part, gripper, x0, th0);
    let (up0, lo0) = (h[0].max(h[1]), h[2].min(h[3]));
    let step = part.diameter() * 1e-3;
    let f = gripper.fingers();
    let mut last: Option<Evaluated> = None;
    for k in 0..=opts.max_steps {
        // Step 0 is the paper's Step 1: slide a finger that does not touch until it does,
        // the plates where they are; then each step opens them by dl more.
        let (hu, hl) = (up0 + k as f64 * dl, lo0 - k as f64 * dl);
        let nf = match fingers_at(
            f,
            (&top, &nbot),
            (hu, hl),
            step,
            k as f64 * dl,
            opts,
            gripper,
        ) {
            Ok(nf) => nf,
            Err(why) => {
                rep.outcome = format!("no placement left after {} step(s): {why}", rep.steps.len());
                return Ok((rep, first, last));
            }
        };
        if k > 0 && nf == rep.steps.last().map(|s| s.fingers).unwrap_or(f) {
            continue;
        }
        let g = gripper.with(Some(nf), None, None)?;
        let closure = analysis::closure::form_closure(
            part,
            &g,
            x0,
            th0,
            analysis::closure::CONTACT_TOL * part.radius(),
            analysis::closure::DEFAULT_MIN_MARGIN,
        )
        .closed;
        let evaluated = evaluate(ev, part, &g, opts)?;
        let deepest = evaluated.report.basins.first().map(BasinBrief::of);
        let v = deepest.as_ref().is_some_and(|d| d.is_v_closed());
        rep.steps.push(AdjustStep {
            step: rep.steps.len() + 1,
            opening: k as f64 * dl,
            plate_distance: hu - hl,
            fingers: nf,
            closure_at_x0: closure,
            deepest,
            v_bottom: v,
        });
        last = Some(evaluated);
        if v {
            rep.outcome = format!("V-bottom in form closure after {} step(s)", rep.steps.len());
            rep.result = Some(g);
            return Ok((rep, first, last));
        }
    }
    rep.outcome = format!("no V-bottom within {} steps of {dl:.6}", opts.max_steps);
    Ok((rep, first, last))
}

/// Stages an adjustment's folder into `set`: before/ (and after/, when a V-bottom was
/// found) as analysis folders with their surface files, from the surfaces and reports the
/// adjustment already holds (nothing is evaluated or analysed again), and adjust.json.
pub fn stage(
    set: &mut AtomicDir,
    part: &Part,
    rep: &AdjustReport,
    before: &Evaluated,
    after: Option<&Evaluated>,
) -> Result<Vec<std::path::PathBuf>> {
    let mut files = Vec::new();
    for (prefix, e) in std::iter::once(("before/", before)).chain(after.map(|a| ("after/", a))) {
        files.extend(output::stage_analysis(
            set,
            prefix,
            &e.surface,
            part,
            &e.gripper,
            Some((&e.backend, e.evaluate_s)),
            &e.report,
        )?);
    }
    files.push(set.stage_index(names::ADJUST_JSON, |w| {
        serde_json::to_writer_pretty(&mut *w, rep).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })?);
    Ok(files)
}

/// Runs an adjustment and writes its folder `out` (see [`stage`]). The folder is opened
/// (locked, checked writable) before any work; an earlier run's after/ is removed when this
/// one finds no V-bottom.
pub fn run(
    ev: &Evaluator,
    part: &Part,
    gripper: &Gripper,
    opts: &AdjustOptions,
    out: &std::path::Path,
) -> Result<(AdjustReport, Vec<std::path::PathBuf>)> {
    output::figures::check_grid(opts.nx, opts.ntheta)?;
    let mut set = AtomicDir::new(out)?;
    let (rep, before, after) = adjust(ev, part, gripper, opts, None)?;
    stage(&mut set, part, &rep, &before, after.as_ref())?;
    if after.is_none() {
        // An after/ of an earlier run would read as this run's result.
        set.replaces("after/", |_| true);
    }
    let files = set.commit()?;
    if after.is_none() {
        let _ = std::fs::remove_dir(out.join("after"));
    }
    Ok((rep, files))
}
