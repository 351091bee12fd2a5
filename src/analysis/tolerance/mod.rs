//! The certified finger tolerance of a V-bottom in form closure (docs/model.md section 4,
//! "Finger tolerance"): the largest delta found such that for every displacement of the
//! four fingers with each |df_i| <= delta the contact equations of the minimum have a
//! continuation with the same contact features, in form closure, below the funnel level.

mod degenerate;
mod equations;

use std::cell::Cell;

use serde::{Deserialize, Serialize};

use crate::eval::reference;
use crate::model::{Gripper, Part};
use equations::{keys_of, Eq, Expect, Slack, System};

/// What breaks first when the tolerance grows, and along which corner of the box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ToleranceLimit {
    /// The finger (1..=4) whose displacement moves the limiting gap most.
    pub finger: usize,
    /// The sign of that finger's displacement that breaks the grasp.
    pub sign: i32,
    /// The full breaking displacement's signs, one per finger (the box's corner).
    pub direction: [i32; 4],
    pub reason: String,
    /// Where the limit is not a corner but a point inside the box (a free finger's gap
    /// smallest there): that displacement per unit of delta; the grasp breaks just
    /// beyond delta times it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub along: Option<[f64; 4]>,
}

/// A basin's finger tolerance: `mm` null (with `reason`) where it cannot be certified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FingerTolerance {
    pub mm: Option<f64>,
    pub limit: Option<ToleranceLimit>,
    pub method: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

const METHOD: &str = "continuation of the contact equations: rates by finite differences of \
the solution, each gap's root along its worst corner of the box, all 16 corners verified, \
and 128 quasi-random points inside the box (and, for a finger without contact, its own \
displacement sampled with the others at the corners)";

impl FingerTolerance {
    /// One line: the tolerance and what limits it, or why there is none.
    pub fn summary(&self) -> String {
        match (self.mm, &self.limit) {
            (Some(mm), Some(l)) => format!(
                "finger tolerance +-{mm:.6}: limited by {} (F{} {}, corner {:?})",
                l.reason,
                l.finger,
                if l.sign > 0 { "+" } else { "-" },
                l.direction
            ),
            _ => format!(
                "finger tolerance not certified: {}",
                self.reason.as_deref().unwrap_or("unknown")
            ),
        }
    }

    fn none(reason: impl Into<String>) -> Self {
        FingerTolerance {
            mm: None,
            limit: None,
            method: METHOD.into(),
            reason: Some(reason.into()),
        }
    }
}

/// What the certificate needs of a basin.
#[derive(Debug, Clone, Copy)]
pub struct Basin {
    pub x: f64,
    pub theta: f64,
    pub funnel_level: f64,
}

/// Why a continuation is missing.
const NO_SOLUTION: &str = "the contact equations have no solution nearby";

/// The corner of the box with signs `s` scaled by `t`.
fn corner(s: [i32; 4], t: f64) -> [f64; 4] {
    scaled(s.map(f64::from), t)
}

/// The displacement `u` (per unit of delta) scaled by `t`.
fn scaled(u: [f64; 4], t: f64) -> [f64; 4] {
    u.map(|v| v * t)
}

/// Points of the unit box, beyond its corners, where a finger without contact at the
/// minimum is checked: its gap to the part follows the part's outline under it, which
/// need not be monotone in its own displacement, so that displacement is sampled at
/// 7 inner values (steps of 1/4) with the other three fingers at each of their 8 corners.
fn free_finger_samples(free: &[usize]) -> Vec<[f64; 4]> {
    let mut out = Vec::new();
    for &k in free {
        for c in 0..8 {
            for step in -3..=3 {
                let mut u = [0.0; 4];
                for (bit, i) in (0..4).filter(|&i| i != k).enumerate() {
                    u[i] = if c >> bit & 1 == 1 { 1.0 } else { -1.0 };
                }
                u[k] = f64::from(step) / 4.0;
                out.push(u);
            }
        }
    }
    out
}

/// How many points inside the box, beyond its corners and the free-finger samples, every
/// delta is verified at: a quasi-random (Halton) set, which no region of the box larger
/// than about 1/INNER_POINTS of it escapes.
const INNER_POINTS: usize = 128;

/// The first `n` points of the Halton sequence in bases 2, 3, 5, 7, mapped to the box
/// [-1, 1]^4 (per unit of delta): the same points for every basin.
fn inner_points(n: usize) -> Vec<[f64; 4]> {
    let radical = |mut i: usize, b: usize| {
        let (mut f, mut r) = (1.0, 0.0);
        while i > 0 {
            f /= b as f64;
            r += f * (i % b) as f64;
            i /= b;
        }
        r
    };
    (1..=n)
        .map(|i| [2, 3, 5, 7].map(|b| 2.0 * radical(i, b) - 1.0))
        .collect()
}

struct Certifier<'a> {
    /// Every equation of the minimum.
    full: System<'a>,
    /// The systems that continue it: `full` alone, or for a degenerate minimum each
    /// choice of 4 of its rows ([`degenerate::subsystems`]).
    systems: Vec<System<'a>>,
    z0: [f64; 4],
    expect: Expect,
    /// The system that held last (tried first at the next displacement).
    last: Cell<usize>,
}

impl Certifier<'_> {
    fn degenerate(&self) -> bool {
        matches!(self.expect, Expect::Among(_))
    }

    /// The slacks at displacement df, or None where the continuation is gone or its
    /// contacts are not the minimum's.
    fn at(&self, df: [f64; 4]) -> Option<Vec<Slack>> {
        self.explain(df).ok()
    }

    /// The slacks at df, or why there is no continuation with the minimum's contacts: of
    /// a system whose continuation holds (every slack positive) where one does, else of
    /// the one nearest to holding (its least slack largest).
    fn explain(&self, df: [f64; 4]) -> Result<Vec<Slack>, String> {
        let n = self.systems.len();
        let start = self.last.get();
        let mut best: Option<Vec<Slack>> = None;
        let mut first_err = None;
        for i in 0..n {
            let k = (start + i) % n;
            match self.explain_in(&self.systems[k], df) {
                Ok(s) if s.iter().all(|x| x.value > 0.0) => {
                    self.last.set(k);
                    return Ok(s);
                }
                Ok(s) => {
                    if best.as_ref().is_none_or(|b| least(&s) > least(b)) {
                        best = Some(s);
                    }
                }
                Err(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        best.ok_or_else(|| first_err.unwrap_or_else(|| NO_SOLUTION.into()))
    }

    fn explain_in(&self, sys: &System, df: [f64; 4]) -> Result<Vec<Slack>, String> {
        // Each solution's slacks as the acceptance test computed them.
        let mut seen: Vec<([f64; 4], Explained)> = Vec::new();
        let (_, z) = self
            .solve_along(sys, df, |g, z| {
                let (s, same) = sys.slacks(g, z, &self.expect);
                let verdict = match &same {
                    Err(_) => Verdict::Elsewhere,
                    Ok(()) if s.iter().all(|x| x.value > 0.0) => Verdict::Holds,
                    Ok(()) => Verdict::Breaks,
                };
                seen.push((z, same.map(|_| s)));
                verdict
            })
            .ok_or(NO_SOLUTION)?;
        let k = seen
            .iter()
            .position(|(zk, _)| *zk == z)
            .expect("an evaluated solution");
        seen.swap_remove(k).1
    }

    /// The continuation at df: Gauss-Newton from the minimum's solution; where that does
    /// not converge (a displacement large against the part's curvature of the solution),
    /// or where it lands on a solution that does not hold and is off the branch (a direct
    /// step can land on another root of the same equations, a disc's distance to a vertex
    /// being quadratic: the disc on the vertex's far side), along the ray to df in
    /// 4 and then 16 equal steps, each started from the last: the same branch, followed
    /// instead of jumped to. The first solution that `judge` finds holding, else the
    /// first found. (A degenerate minimum's other choices cover a jump, so its systems
    /// are not followed again.)
    fn solve_along(
        &self,
        sys: &System,
        df: [f64; 4],
        mut judge: impl FnMut(&Gripper, [f64; 4]) -> Verdict,
    ) -> Option<(Gripper, [f64; 4])> {
        let mut first = None;
        if let Some((g, z)) = sys.solve(self.z0, df) {
            match judge(&g, z) {
                Verdict::Holds => return Some((g, z)),
                _ if self.degenerate() || !self.jumped(sys, df, z) => return Some((g, z)),
                _ => first = Some((g, z)),
            }
        }
        for n in [4u32, 16] {
            let mut z = self.z0;
            let mut last = None;
            for i in 1..=n {
                let Some((g, zi)) = sys.solve(z, scaled(df, f64::from(i) / f64::from(n))) else {
                    last = None;
                    break;
                };
                z = zi;
                last = Some(g);
            }
            if let Some(g) = last {
                if judge(&g, z) == Verdict::Holds {
                    return Some((g, z));
                }
                first.get_or_insert((g, z));
            }
        }
        first
    }

    /// Whether the direct solution z at df is off the branch through the minimum: the
    /// path through df / 2 ends elsewhere (two solves, no contact search; only a jump
    /// found so is followed in steps).
    fn jumped(&self, sys: &System, df: [f64; 4], z: [f64; 4]) -> bool {
        let Some((_, zh)) = sys.solve(self.z0, scaled(df, 0.5)) else {
            return true;
        };
        let Some((_, zf)) = sys.solve(zh, df) else {
            return true;
        };
        let rho = sys.part.radius();
        let d = [
            zf[0] - z[0],
            (zf[1] - z[1]) * rho,
            zf[2] - z[2],
            zf[3] - z[3],
        ];
        d.iter().any(|v| v.abs() > 1e-9 * rho)
    }

    /// Whether the grasp holds at df: a continuation with every slack positive.
    fn holds(&self, df: [f64; 4]) -> bool {
        self.at(df).is_some_and(|s| s.iter().all(|x| x.value > 0.0))
    }

    /// The largest t in [0, hi] (to 1e-6 relative: a micrometre in a millimetre; each halving
    /// is a solve of the contact equations) with the grasp holding at t s, given
    /// that it holds at 0 and not at hi.
    fn root(&self, s: [i32; 4], lo: f64, hi: f64) -> f64 {
        self.root_along(s.map(f64::from), lo, hi)
    }

    /// [`Self::root`] along any displacement `u` per unit of delta.
    fn root_along(&self, u: [f64; 4], mut lo: f64, mut hi: f64) -> f64 {
        while hi - lo > 1e-6 * hi.max(1e-300) {
            let m = 0.5 * (lo + hi);
            if self.holds(scaled(u, m)) {
                lo = m;
            } else {
                hi = m;
            }
        }
        lo
    }

    /// Where the grasp first breaks along `u` before `hi` (where it does not hold): the
    /// ray is scanned in 8 steps, then the first failing step bisected ([`Self::root_along`]),
    /// so that a break inside the ray is found even where the grasp holds again beyond it.
    fn first_break(&self, u: [f64; 4], hi: f64) -> f64 {
        let mut lo = 0.0;
        for k in 1..=8 {
            let t = hi * f64::from(k) / 8.0;
            if !self.holds(scaled(u, t)) {
                return self.root_along(u, lo, t);
            }
            lo = t;
        }
        self.root_along(u, lo, hi)
    }

    /// The name of what fails first just beyond t along s: of the system nearest to
    /// holding there.
    fn broken_by(&self, u: [f64; 4], t: f64) -> String {
        let df = scaled(u, t * (1.0 + 1e-6));
        let mut best: Option<(f64, String)> = None;
        for sys in &self.systems {
            let Some((g, z)) = self.solve_along(sys, df, |_, _| Verdict::Holds) else {
                continue;
            };
            let (sl, same) = sys.slacks(&g, z, &self.expect);
            let named = match same {
                // A contact reaching an end of its edge changes kind within the contact
                // tolerance of it: name the gap that closed.
                Err(why) => {
                    let near = 10.0 * sys.tol;
                    let closed = sl
                        .into_iter()
                        .filter(|x| x.value <= near && !x.what.contains("margin"))
                        .min_by(|a, b| a.value.total_cmp(&b.value))
                        .map(|x| x.what)
                        .unwrap_or(why);
                    (f64::NEG_INFINITY, closed)
                }
                Ok(_) => {
                    let worst = sl.into_iter().min_by(|a, b| a.value.total_cmp(&b.value));
                    worst
                        .map(|x| (x.value, x.what))
                        .unwrap_or((f64::INFINITY, String::new()))
                }
            };
            if best.as_ref().is_none_or(|b| named.0 > b.0) {
                best = Some(named);
            }
        }
        best.map(|b| b.1).unwrap_or_else(|| NO_SOLUTION.into())
    }
}

/// The slacks at a continued solution, or why its contacts are not the minimum's.
type Explained = Result<Vec<Slack>, String>;

/// What a continued solution says of the grasp ([`Certifier::solve_along`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    /// The minimum's contacts, every slack positive.
    Holds,
    /// The minimum's contacts, a slack at or below zero: the grasp breaks there.
    Breaks,
    /// Other contacts than the minimum's, or a plate resting elsewhere.
    Elsewhere,
}

/// The least of the slacks.
fn least(s: &[Slack]) -> f64 {
    s.iter().map(|x| x.value).fold(f64::INFINITY, f64::min)
}

/// The certified finger tolerance of the basin at `b` (a V-bottom in form closure). `tol`
/// is the contact tolerance (absolute), `min_margin` the closure threshold.
pub fn finger_tolerance(
    part: &Part,
    gripper: &Gripper,
    b: Basin,
    tol: f64,
    min_margin: f64,
) -> FingerTolerance {
    let cert = match certifier(part, gripper, b, tol, min_margin) {
        Ok(c) => c,
        Err(why) => return FingerTolerance::none(why),
    };
    let s0 = match cert.explain([0.0; 4]) {
        Ok(s) => s,
        Err(why) => return FingerTolerance::none(format!("at the minimum: {why}")),
    };
    if let Some(bad) = s0.iter().find(|s| s.value <= 0.0) {
        return FingerTolerance::none(format!("already at a limit: {}", bad.what));
    }
    let cap = 0.5 * part.diameter();
    // Corners to follow, each with a first guess of its root.
    let (cand, rates) = if cert.degenerate() {
        // The slacks belong to whichever system holds, so they have no rates: every
        // corner is followed from a guess of 1e-3 of the diameter.
        let guess = 1e-3 * part.diameter();
        (corners().map(|s| (guess, s)).collect(), None)
    } else {
        match linear_candidates(&cert, &s0, part.radius(), cap) {
            Ok((c, r)) => (c, Some(r)),
            Err(why) => return FingerTolerance::none(why),
        }
    };
    if cand.is_empty() {
        return FingerTolerance::none("no gap changes with the fingers");
    }
    // Along each candidate corner, the true root (bracketed by doubling from the guess);
    // the least wins.
    let mut best: Option<(f64, [i32; 4])> = None;
    for &(t_lin, dir) in cand.iter().take(if cert.degenerate() { 16 } else { 6 }) {
        // Without rates every corner is followed; one that holds at the least root so far
        // cannot lower it.
        if let (true, Some((bt, _))) = (cert.degenerate(), best) {
            if !cert.holds(corner(dir, bt)) {
                best = Some((cert.first_break(dir.map(f64::from), bt), dir));
            }
            continue;
        }
        let mut hi = t_lin * 1.05;
        while cert.holds(corner(dir, hi)) && hi < cap {
            hi *= 2.0;
        }
        let lo = if cert.holds(corner(dir, 0.5 * t_lin)) {
            0.5 * t_lin
        } else {
            0.0
        };
        let t = cert.root(dir, lo, hi.min(cap));
        if best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, dir));
        }
    }
    let (delta, dir) = best.expect("a candidate");
    let Some((delta, dir, along)) = verified_box(&cert, delta, dir) else {
        return FingerTolerance::none("no box of displacements is verified at its corners");
    };
    let reason = cert.broken_by(along.unwrap_or(dir.map(f64::from)), delta);
    let lead = match &rates {
        Some(r) => leading_finger(&s0, r, &reason),
        None => leading_finger_at(&cert, dir, along, delta, &reason),
    };
    FingerTolerance {
        mm: Some(delta),
        limit: Some(ToleranceLimit {
            finger: lead + 1,
            sign: dir[lead],
            direction: dir,
            reason,
            along,
        }),
        method: METHOD.into(),
        reason: None,
    }
}

/// Corners of the box from the linear estimate, with each slack's rates per finger (by
/// central differences of the continued solution): slack s with rates a breaks first at
/// the corner -sign(a), at t = s / sum |a_i|. Sorted by that t, one per corner.
#[allow(clippy::type_complexity)]
fn linear_candidates(
    cert: &Certifier,
    s0: &[Slack],
    rho: f64,
    cap: f64,
) -> Result<(Vec<(f64, [i32; 4])>, Vec<[f64; 4]>), String> {
    let h = 1e-6 * rho;
    let mut rates = vec![[0.0f64; 4]; s0.len()];
    for k in 0..4 {
        let mut e = [0.0; 4];
        e[k] = h;
        let (p, m) = match (cert.explain(e), cert.explain(e.map(|v| -v))) {
            (Ok(p), Ok(m)) => (p, m),
            (Err(why), _) | (_, Err(why)) => {
                return Err(format!("F{} moved by {h:.1e}: {why}", k + 1));
            }
        };
        for (i, r) in rates.iter_mut().enumerate() {
            r[k] = (p[i].value - m[i].value) / (2.0 * h);
        }
    }
    let mut cand: Vec<(f64, [i32; 4])> = Vec::new();
    for (s, a) in s0.iter().zip(&rates) {
        let sum: f64 = a.iter().map(|v| v.abs()).sum();
        if s.value.is_finite() && sum > 1e-12 {
            let dir = a.map(|v| if v > 0.0 { -1 } else { 1 });
            cand.push(((s.value / sum).min(cap), dir));
        }
    }
    cand.sort_by(|a, b| a.0.total_cmp(&b.0));
    cand.dedup_by(|a, b| a.1 == b.1);
    Ok((cand, rates))
}

/// `delta` lowered until every corner of the box holds, and every point inside it that is
/// tested: for a finger without contact at the minimum its own displacement sampled with
/// the others at the corners, and [`INNER_POINTS`] quasi-random points: the verified delta,
/// the corner that limits it, and the inner point where that is one; None where no box
/// is verified.
#[allow(clippy::type_complexity)]
fn verified_box(
    cert: &Certifier,
    mut delta: f64,
    mut dir: [i32; 4],
) -> Option<(f64, [i32; 4], Option<[f64; 4]>)> {
    let mut samples = free_finger_samples(&cert.full.free);
    samples.extend(inner_points(INNER_POINTS));
    let mut along = None;
    for _ in 0..32 {
        if delta <= 0.0 {
            return None;
        }
        if let Some(s) = corners().find(|&s| !cert.holds(corner(s, delta))) {
            delta = cert.first_break(s.map(f64::from), delta);
            dir = s;
            along = None;
        } else if let Some(&u) = samples.iter().find(|&&u| !cert.holds(scaled(u, delta))) {
            delta = cert.first_break(u, delta);
            dir = u.map(|v| if v < 0.0 { -1 } else { 1 });
            along = Some(u);
        } else {
            return Some((delta, dir, along));
        }
    }
    None
}

/// The finger (0-based) whose displacement moves the limiting slack `reason` most, by
/// its rates at the minimum (every slack's largest where none is named so).
fn leading_finger(s0: &[Slack], rates: &[[f64; 4]], reason: &str) -> usize {
    let which = s0.iter().position(|x| x.what == reason);
    let weight = |k: usize| match which {
        Some(i) => rates[i][k].abs(),
        None => rates.iter().map(|r| r[k].abs()).fold(0.0, f64::max),
    };
    (0..4)
        .max_by(|&i, &j| weight(i).total_cmp(&weight(j)))
        .unwrap_or(0)
}

/// [`leading_finger`] for a degenerate minimum: the slack's rates by central differences
/// just inside the limit, in the system that holds there.
fn leading_finger_at(
    cert: &Certifier,
    dir: [i32; 4],
    along: Option<[f64; 4]>,
    delta: f64,
    reason: &str,
) -> usize {
    let at = scaled(along.unwrap_or(dir.map(f64::from)), 0.99 * delta);
    let slack = |df: [f64; 4]| {
        cert.at(df)
            .and_then(|s| s.into_iter().find(|x| x.what == reason))
            .map(|x| x.value)
    };
    let h = 1e-3 * delta;
    let rate = |k: usize| {
        let mut p = at;
        let mut m = at;
        p[k] += h;
        m[k] -= h;
        match (slack(p), slack(m)) {
            (Some(a), Some(b)) => ((a - b) / (2.0 * h)).abs(),
            _ => 0.0,
        }
    };
    (0..4)
        .max_by(|&i, &j| rate(i).total_cmp(&rate(j)))
        .unwrap_or(0)
}

/// The pose (x, theta) of the continuation of the basin's contact equations with the
/// fingers displaced by `df`, where the contact equations have a solution with the
/// minimum's contact features (for checks of a tolerance from outside: the descent
/// from this pose must end at it).
pub fn continued_pose(
    part: &Part,
    gripper: &Gripper,
    b: Basin,
    tol: f64,
    min_margin: f64,
    df: [f64; 4],
) -> Option<(f64, f64)> {
    let cert = certifier(part, gripper, b, tol, min_margin).ok()?;
    // A system whose continuation holds, else the first with the minimum's contacts.
    let ok = |sys: &&System| cert.explain_in(sys, df).ok();
    let sys = cert
        .systems
        .iter()
        .find(|sys| ok(sys).is_some_and(|s| s.iter().all(|x| x.value > 0.0)))
        .or_else(|| cert.systems.iter().find(|sys| ok(sys).is_some()))?;
    let (_, z) = cert.solve_along(sys, df, |g, z| {
        let (s, same) = sys.slacks(g, z, &cert.expect);
        match same {
            Err(_) => Verdict::Elsewhere,
            Ok(()) if s.iter().all(|x| x.value > 0.0) => Verdict::Holds,
            Ok(()) => Verdict::Breaks,
        }
    })?;
    Some((z[0], z[1]))
}

/// The contact equations of the minimum at `b`, or why there are none to continue.
fn certifier<'a>(
    part: &'a Part,
    gripper: &'a Gripper,
    b: Basin,
    tol: f64,
    min_margin: f64,
) -> Result<Certifier<'a>, String> {
    let poly = reference::place(part, b.x, b.theta);
    let cs = crate::analysis::closure::contacts(part, gripper, b.x, b.theta, tol);
    let eqs = equations::equations(&poly, gripper, &cs, tol)?;
    let touching: Vec<usize> = eqs.iter().map(|e| e.finger()).collect();
    let free = (0..4).filter(|k| !touching.contains(k)).collect();
    let h = reference::finger_heights(part, gripper, b.x, b.theta);
    let z0 = [b.x, b.theta, h[0].max(h[1]), h[2].min(h[3])];
    let full = System {
        part,
        base: gripper,
        eqs,
        free,
        min_margin,
        tol,
        funnel_level: b.funnel_level,
    };
    let rows = full.rows();
    if rows < 4 {
        return Err(format!(
            "{rows} contact equations for the 4 unknowns of the pose and plates"
        ));
    }
    let (systems, expect) = if rows == 4 {
        (vec![full.clone()], Expect::Same(keys_of(&cs)))
    } else {
        let places = degenerate::features_of(&poly, &cs, tol);
        (degenerate::subsystems(&full)?, Expect::Among(places))
    };
    let mut cert = Certifier {
        full,
        systems,
        z0,
        expect,
        last: Cell::new(0),
    };
    if cert.degenerate() {
        // Only the choices whose solution is the minimum itself: the others (equations of
        // rank below 4, or a solution at another place) continue nothing. Those whose
        // contacts at the minimum are its own come first; then those that solve to within
        // the contact tolerance of it without resting there (a vertex on a disc's shaft
        // just above its equator, the disc's choice: the vertex passes onto the disc
        // once the fingers move, and that choice holds from there).
        let all = std::mem::take(&mut cert.systems);
        let near = |z: [f64; 4]| {
            let d = [
                z[0] - z0[0],
                (z[1] - z0[1]) * part.radius(),
                z[2] - z0[2],
                z[3] - z0[3],
            ];
            d.iter().all(|v| v.abs() <= tol)
        };
        let (mut own, mut close) = (Vec::new(), Vec::new());
        for sys in all {
            if cert.explain_in(&sys, [0.0; 4]).is_ok() {
                own.push(sys);
            } else if shaft_onto_disc(&cert.full, &sys)
                && sys.solve(z0, [0.0; 4]).is_some_and(|(_, z)| near(z))
            {
                close.push(sys);
            }
        }
        own.extend(close);
        cert.systems = own;
    }
    Ok(cert)
}

/// Whether `choice` holds a disc on a vertex that the minimum's equations (`full`) also
/// have against the same finger's shaft: the vertex near the disc's equator, which the
/// fingers' displacement may move from the shaft onto the disc.
fn shaft_onto_disc(full: &System, choice: &System) -> bool {
    choice.eqs.iter().any(|e| {
        match *e {
        Eq::DiscVertex { finger, vertex } => full.eqs.iter().any(|f| {
            matches!(*f, Eq::Shaft { finger: sf, vertex: sv, .. } if sf == finger && sv == vertex)
        }),
        _ => false,
    }
    })
}

/// The 16 corners of the box, as signs.
fn corners() -> impl Iterator<Item = [i32; 4]> {
    (0..16).map(|c| [0, 1, 2, 3].map(|k| if c >> k & 1 == 1 { 1 } else { -1 }))
}
