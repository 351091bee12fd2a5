//! The grasp choice: among the report's basins whose bottom is a V in form closure, the
//! one whose funnel (docs/model.md section 4: the component of {G < funnel level} around
//! the minimum, from every pose of which the squeeze ends at this minimum) leaves the
//! widest margin around its safest start, ties by depth. The safest start is the funnel
//! cell farthest, in (x, rho theta), from every cell outside the funnel (an exact
//! Euclidean distance transform over the grid, theta wrapping, x beyond the grid outside).

use crate::analysis::basins::component;
use crate::analysis::{BasinReport, Bottom, Report};
use crate::eval::Surface;

/// A start chosen in one basin's funnel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// The basin's index in the report.
    pub basin: usize,
    /// The start's grid cell and pose.
    pub cell: (usize, usize),
    pub x: f64,
    pub theta: f64,
    /// G at the start (the grid's value).
    pub g: f64,
    /// The distance in (x, rho theta) from the start to the nearest cell outside the
    /// funnel.
    pub clearance: f64,
    /// How far along x (at the start's theta) and along theta (at its x) the pose may be
    /// from the start and stay in the funnel: the grid poses inside it, the nearer side.
    pub margin_x: f64,
    pub margin_theta: f64,
    pub funnel_cells: usize,
}

/// Whether a basin is a secure grasp: a V bottom in form closure, not marginal.
pub fn is_secure(b: &BasinReport) -> bool {
    b.bottom == Bottom::V && b.form_closure.closed && !b.marginal && !b.disagreement
}

/// Felzenszwalb and Huttenlocher's 1-D squared distance transform of `f` (0 at sources,
/// +inf elsewhere) with sample spacing `h`, into `out`.
fn edt_1d(f: &[f64], h: f64, out: &mut [f64], v: &mut Vec<usize>, z: &mut Vec<f64>) {
    let n = f.len();
    v.clear();
    z.clear();
    let pos = |q: usize| q as f64 * h;
    for q in 0..n {
        if !f[q].is_finite() {
            continue;
        }
        while let Some(&p) = v.last() {
            let s =
                ((f[q] + pos(q) * pos(q)) - (f[p] + pos(p) * pos(p))) / (2.0 * (pos(q) - pos(p)));
            if s <= *z.last().unwrap_or(&f64::NEG_INFINITY) {
                v.pop();
                z.pop();
            } else {
                z.push(s);
                v.push(q);
                break;
            }
        }
        if v.is_empty() {
            v.push(q);
            z.push(f64::NEG_INFINITY);
        }
    }
    if v.is_empty() {
        out.fill(f64::INFINITY);
        return;
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while k + 1 < v.len() && z[k + 1] < pos(q) {
            k += 1;
        }
        let d = pos(q) - pos(v[k]);
        *o = d * d + f[v[k]];
    }
}

/// The start of one funnel: its cells' clearance, the farthest cell, and its margins.
pub fn funnel_start(
    surface: &Surface,
    basin: &BasinReport,
    index: usize,
    rho: f64,
) -> Option<Choice> {
    let ax = &surface.axes;
    let nt = ax.ntheta();
    let seed = (basin.grid_min.i, basin.grid_min.j);
    let cells = component(surface, seed, basin.funnel_level);
    if cells.is_empty() {
        return None;
    }
    let i_lo = cells.iter().map(|c| c.0).min()?;
    let i_hi = cells.iter().map(|c| c.0).max()?;
    // Columns i_lo - 1 ..= i_hi + 1 (the padding is outside), every theta row.
    let w = i_hi - i_lo + 3;
    let mut inside = vec![false; w * nt];
    for &(i, j) in &cells {
        inside[j * w + (i + 1 - i_lo)] = true;
    }
    let (hx, ht) = (ax.dx(), rho * ax.dtheta());
    let (mut v, mut z) = (Vec::new(), Vec::new());
    // Along theta, periodic: three turns, the middle one kept.
    let mut col = vec![0.0; 3 * nt];
    let mut out = vec![0.0; 3 * nt];
    let mut d2 = vec![0.0; w * nt];
    for a in 0..w {
        for k in 0..3 * nt {
            col[k] = if inside[(k % nt) * w + a] {
                f64::INFINITY
            } else {
                0.0
            };
        }
        edt_1d(&col, ht, &mut out, &mut v, &mut z);
        for j in 0..nt {
            d2[j * w + a] = out[nt + j];
        }
    }
    let mut row = vec![0.0; w];
    let mut rout = vec![0.0; w];
    for j in 0..nt {
        row.copy_from_slice(&d2[j * w..(j + 1) * w]);
        edt_1d(&row, hx, &mut rout, &mut v, &mut z);
        d2[j * w..(j + 1) * w].copy_from_slice(&rout);
    }
    let (&(i, j), best) = cells
        .iter()
        .map(|c| (c, d2[c.1 * w + (c.0 + 1 - i_lo)]))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let a = i + 1 - i_lo;
    let run = |step: &dyn Fn(usize) -> Option<usize>, max: usize| {
        let mut k = 0;
        while k < max && step(k + 1).is_some_and(|idx| inside[idx]) {
            k += 1;
        }
        k
    };
    let left = run(&|k| a.checked_sub(k).map(|aa| j * w + aa), w);
    let right = run(&|k| (a + k < w).then(|| j * w + a + k), w);
    let down = run(&|k| Some(((j + nt - k % nt) % nt) * w + a), nt);
    let up = run(&|k| Some(((j + k) % nt) * w + a), nt);
    let margin_theta = if down + up + 1 >= nt {
        std::f64::consts::PI
    } else {
        down.min(up) as f64 * ax.dtheta()
    };
    Some(Choice {
        basin: index,
        cell: (i, j),
        x: ax.x(i),
        theta: ax.theta(j),
        g: surface.get(i, j) as f64,
        clearance: best.sqrt(),
        margin_x: left.min(right) as f64 * ax.dx(),
        margin_theta,
        funnel_cells: cells.len(),
    })
}

/// The chosen start over every secure basin of `report`, or None when there is none.
pub fn choose(surface: &Surface, report: &Report) -> Option<Choice> {
    let rho = report.part.radius();
    let tie = 1e-9 * rho.max(1e-300);
    let mut best: Option<Choice> = None;
    for (k, b) in report.basins.iter().enumerate() {
        if !is_secure(b) {
            continue;
        }
        let Some(c) = funnel_start(surface, b, k, rho) else {
            continue;
        };
        let better = match &best {
            None => true,
            Some(o) => {
                c.clearance > o.clearance + tie
                    || ((c.clearance - o.clearance).abs() <= tie
                        && b.depth > report.basins[o.basin].depth)
            }
        };
        if better {
            best = Some(c);
        }
    }
    best
}
