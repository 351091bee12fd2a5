//! [`ExactEvaluator`]'s per-thread state: the memo of repeated points, the windows of candidate
//! edges, and the bounds that answer "not below" without the rest of the candidates.
//!
//! [`ExactEvaluator`] answers a part of more than 64 edges from its `EdgeTree`, and, because a
//! refinement's calls cluster, mostly from windows of candidate edges (`edge_tree`'s docs:
//! a box of poses, each finger's few edges that can hold its top there, the same bits as
//! the tree). `ExactEvaluator` is shared by the rayon threads that refine the minima, so each
//! thread keeps its own state, in a thread-local named by the evaluator's id (never
//! reused: a state met with another id starts over):
//! - a memo of 1024 slots keyed by the bits of u: the refinement evaluates the same point
//!   again (the current point at each round's start, the contact equations' Newton
//!   steps), and a memo by bits is exact by construction;
//! - the 3 windows used last. The pattern search and the rings say where their next calls
//!   lie ([`ExactEvaluator::focus`]: a circle of radius h about u), so the first of those calls
//!   builds one window about u that holds them all (up to 256 candidates a finger; a
//!   window held that is more than 8 times wider than the focus is replaced, as it holds
//!   more candidates than needed). Where that window is refused (too many candidates: a
//!   wide circle on a jagged part), the calls go to the tree. A call outside any focus gets
//!   a window about itself, at most 4 times its distance from the last window's centre,
//!   its width adapted (grown after each build, cut after each refusal) so that it holds
//!   at most 8 candidates a finger. A window whose box lies inside a held window's box
//!   is built from that window's candidates (`EdgeTree::window_from`) rather than by the
//!   tree's walk: every other edge is below the top all over the larger box.
//! - the bounds ([`ExactEvaluator::g_below`]): where a window answers u, each finger's first
//!   candidate that meets its line bounds its height (it is one of the terms the
//!   reference's maximum runs over), and G from those four bounds is often already at
//!   least the level, without the rest of the candidates.

use std::cell::{Cell, RefCell};

use super::{ExactEvaluator, WindowStats};
use crate::analysis::edge_tree::{Candidates, Cost};
use crate::eval::reference;
use crate::model::Gripper;

/// A box of poses |x - x0| <= wx, |theta - t0| <= wt (wx = rho wt), with each finger's
/// candidates.
struct Window {
    x0: f64,
    t0: f64,
    wx: f64,
    wt: f64,
    cands: [Candidates; 4],
}

impl Window {
    fn holds(&self, x: f64, theta: f64) -> bool {
        (x - self.x0).abs() <= self.wx && (theta - self.t0).abs() <= self.wt
    }
    /// How far any point of the part (within `radius` of the origin) is at pose
    /// (x, theta) from where it is at the window's centre.
    fn moved(&self, x: f64, theta: f64, radius: f64) -> f64 {
        (x - self.x0).abs() + radius * (theta - self.t0).abs()
    }
}

/// Windows kept per thread (the latest used first).
const WINDOWS: usize = 3;
/// Candidates per finger beyond which a focus window is refused (it serves a whole
/// circle of calls, so it may hold many), and a window about a lone call.
const FOCUS_CAP: usize = 256;
const LONE_CAP: usize = 8;
/// A focus window is built even where a held window holds the call when that one is
/// more than this many times wider (it would hold more candidates than needed).
const FOCUS_SHRINK: f64 = 8.0;
/// Memo slots (a power of two).
const MEMO: usize = 1024;

/// One thread's windows and memo for the [`ExactEvaluator`] named `owner` (see the module docs).
pub(super) struct Local {
    pub(super) owner: u64,
    rho: f64,
    windows: Vec<Window>,
    /// Candidate lists of windows dropped, for the next ones.
    spare: Vec<[Candidates; 4]>,
    /// The half-width (a length: x and rho theta) of the next window about a lone call:
    /// grown after each build, cut after each refusal.
    w_lone: f64,
    /// (owner, the bits of u) and the heights there.
    memo: Vec<([u64; 3], [f64; 4])>,
    pub(super) stats: WindowStats,
    /// Where the caller says the next calls lie: (x, theta, half-width in lengths), and
    /// whether a window there was refused.
    pub(super) focus: Option<(f64, f64, f64)>,
    pub(super) focus_refused: bool,
    /// The finger of each plate whose bound [`window_not_below`] tries first.
    lead: [usize; 2],
    /// Each finger's edge that held its top at the last call answered by the tree (a
    /// hint for `EdgeTree::top_led`).
    tree_leads: [Cell<u32>; 4],
}

thread_local! {
    pub(super) static LOCAL: RefCell<Local> = const {
        RefCell::new(Local {
            owner: 0,
            rho: 1.0,
            windows: Vec::new(),
            spare: Vec::new(),
            w_lone: 0.0,
            memo: Vec::new(),
            stats: WindowStats {
                memo_hits: 0,
                in_window: 0,
                by_tree: 0,
                bounded: 0,
                tree_bounded: 0,
                derived: 0,
                built: 0,
                refused: 0,
                cost: Cost {
                    nodes: 0,
                    edges: 0,
                    fallbacks: 0,
                    windowed: 0,
                    scanned: 0,
                    placed: 0,
                },
            },
            focus: None,
            focus_refused: false,
            lead: [0, 2],
            tree_leads: [const { Cell::new(0) }; 4],
        })
    };
}

impl Local {
    /// Starts over for the evaluator `owner` (the memo's entries name their owner, so
    /// they need no clearing).
    pub(super) fn reset(&mut self, owner: u64, rho: f64) {
        self.owner = owner;
        self.rho = rho;
        while let Some(w) = self.windows.pop() {
            self.spare.push(w.cands);
        }
        self.w_lone = 1e-3 * rho;
        if self.memo.is_empty() {
            self.memo = vec![([0; 3], [0.0; 4]); MEMO];
        }
        self.stats = WindowStats::default();
        self.focus = None;
        self.focus_refused = false;
    }

    pub(super) fn heights(
        &mut self,
        ex: &ExactEvaluator,
        u: [f64; 2],
        cost: &mut Cost,
    ) -> [f64; 4] {
        self.heights_unless_above(ex, u, None, cost)
            .expect("without a level the heights are always computed")
    }

    pub(super) fn g_below(
        &mut self,
        ex: &ExactEvaluator,
        u: [f64; 2],
        level: f64,
        cost: &mut Cost,
    ) -> Option<f64> {
        let h = self.heights_unless_above(ex, u, Some(level), cost)?;
        let g = reference::combine(h, ex.gripper);
        (g < level).then_some(g)
    }

    /// The heights at u, from the memo or computed (and remembered). Given a `level`,
    /// None instead where the window's bounds show that G(u) is at least that level
    /// (nothing is remembered then).
    fn heights_unless_above(
        &mut self,
        ex: &ExactEvaluator,
        u: [f64; 2],
        level: Option<f64>,
        cost: &mut Cost,
    ) -> Option<[f64; 4]> {
        let key = [self.owner, u[0].to_bits(), u[1].to_bits()];
        let slot = memo_slot(u);
        if self.memo[slot].0 == key {
            self.stats.memo_hits += 1;
            return Some(self.memo[slot].1);
        }
        let (x, theta) = (u[0], u[1] / self.rho);
        let (s, c) = theta.sin_cos();
        let h = if self.locate(ex, x, theta, s, c, cost) {
            let w = &self.windows[0];
            if let Some(level) = level {
                if window_not_below(ex, w, theta, s, c, x, level, &mut self.lead, cost) {
                    self.stats.bounded += 1;
                    return None;
                }
            }
            window_heights(ex, w, theta, s, c, x, cost)
        } else {
            if let Some(level) = level {
                if lead_not_below(ex, &self.tree_leads, s, c, x, level, cost) {
                    self.stats.bounded += 1;
                    self.stats.tree_bounded += 1;
                    return None;
                }
            }
            ex.tree_heights(s, c, x, Some(&self.tree_leads), cost)
        };
        self.memo[slot] = (key, h);
        Some(h)
    }

    /// Where the call at (x, theta) is answered: true when by the first window (found,
    /// or built here), false when by the tree.
    fn locate(
        &mut self,
        ex: &ExactEvaluator,
        x: f64,
        theta: f64,
        s: f64,
        c: f64,
        cost: &mut Cost,
    ) -> bool {
        // Windows only where theta's rounding is far below their margins (the refinement
        // stays within a few turns).
        if !(x.is_finite() && theta.abs() <= 64.0) {
            self.stats.by_tree += 1;
            return false;
        }
        let hit = self.windows.iter().position(|w| w.holds(x, theta));
        let mut in_focus = false;
        if let Some((fx, ft, fw)) = self.focus {
            if (x - fx).abs() <= fw && self.rho * (theta - ft).abs() <= fw {
                in_focus = true;
                let loose = hit.is_some_and(|k| self.windows[k].wx > FOCUS_SHRINK * fw);
                if !self.focus_refused && (hit.is_none() || loose) {
                    let (fs, fc) = ft.sin_cos();
                    if let Some(win) = self.build(ex, fx, ft, fs, fc, fw, FOCUS_CAP, cost) {
                        self.keep(win);
                        self.stats.in_window += 1;
                        return true;
                    }
                    self.focus_refused = true;
                }
            }
        }
        if let Some(k) = hit {
            self.windows[..=k].rotate_right(1);
            self.stats.in_window += 1;
            return true;
        }
        if in_focus {
            // Its window was refused: too many candidates for a circle this wide.
            self.stats.by_tree += 1;
            return false;
        }
        // A call outside the focus: a window about it, up to 4 times its distance from
        // the last window's centre and as wide as the candidates allow (found by growing
        // the width after each build and cutting it after each refusal).
        let d = self.windows.first().map_or(f64::INFINITY, |w| {
            (x - w.x0).abs().max(self.rho * (theta - w.t0).abs())
        });
        let mut w = (4.0 * d).min(self.w_lone).max(1e-9 * self.rho);
        for _ in 0..2 {
            if let Some(win) = self.build(ex, x, theta, s, c, w, LONE_CAP, cost) {
                self.w_lone = (self.w_lone * 1.25).min(1e-1 * self.rho);
                self.keep(win);
                self.stats.in_window += 1;
                return true;
            }
            w *= 0.125;
            self.w_lone = w;
        }
        self.stats.by_tree += 1;
        false
    }

    /// Holds `win` first, dropping the least recently used window if need be.
    fn keep(&mut self, win: Window) {
        if self.windows.len() == WINDOWS {
            let old = self.windows.pop().expect("full");
            self.spare.push(old.cands);
        }
        self.windows.insert(0, win);
        self.stats.built += 1;
    }

    /// The window of half-width `w` (a length) about (x, theta), (s, c) =
    /// theta.sin_cos(), or None when a finger would have more than `cap` candidates.
    #[allow(clippy::too_many_arguments)]
    fn build(
        &mut self,
        ex: &ExactEvaluator,
        x: f64,
        theta: f64,
        s: f64,
        c: f64,
        w: f64,
        cap: usize,
        cost: &mut Cost,
    ) -> Option<Window> {
        let (wx, wt) = (w, w / self.rho);
        // How far any point of the part moves between the centre and a pose of the box.
        let m = wx + ex.tree.radius() * wt;
        let f = ex.gripper.fingers();
        let r = ex.gripper.finger_radius();
        let mut cands = self.spare.pop().unwrap_or_default();
        // A held window whose box holds this one has every edge that can be a top here
        // among its candidates: build from those (a window with the same answers, far
        // cheaper than the tree's walk).
        let parent = self
            .windows
            .iter()
            .find(|p| (x - p.x0).abs() + wx <= p.wx && (theta - p.t0).abs() + wt <= p.wt);
        if parent.is_some() {
            self.stats.derived += 1;
        }
        for k in 0..4 {
            let ok = match parent {
                Some(p) => ex.tree.window_from(
                    &p.cands[k],
                    s,
                    c,
                    x,
                    m,
                    f[k],
                    r,
                    k >= 2,
                    cap,
                    &mut cands[k],
                    cost,
                ),
                None => ex
                    .tree
                    .window(s, c, x, m, f[k], r, k >= 2, cap, &mut cands[k], cost),
            };
            if !ok {
                self.spare.push(cands);
                self.stats.refused += 1;
                return None;
            }
        }
        Some(Window {
            x0: x,
            t0: theta,
            wx,
            wt,
            cands,
        })
    }
}

/// The memo slot of u (the bits of u, hashed).
fn memo_slot(u: [f64; 2]) -> usize {
    let slot = (u[0].to_bits().wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ u[1].to_bits())
        .wrapping_mul(0xff51_afd7_ed55_8ccd)
        >> 40;
    slot as usize & (MEMO - 1)
}

/// Whether G at a pose of `w` ((s, c) = theta.sin_cos()) is surely at least `level`, from
/// bounds on the heights (see [`ExactEvaluator::g_below`]): each finger's first candidate that meets
/// its line, no higher than an upper finger's height and no lower than a lower finger's.
/// One finger of each plate is tried first, those in `lead` (the last to hold their
/// plate), and the other two only when those do not decide it: at a V both fingers of a
/// plate touch, so one finger of each plate can decide a sample on its own.
#[allow(clippy::too_many_arguments)]
fn window_not_below(
    ex: &ExactEvaluator,
    w: &Window,
    theta: f64,
    s: f64,
    c: f64,
    x: f64,
    level: f64,
    lead: &mut [usize; 2],
    cost: &mut Cost,
) -> bool {
    let f = ex.gripper.fingers();
    let r = ex.gripper.finger_radius();
    let t = &ex.tree;
    let mq = w.moved(x, theta, t.radius());
    let mut bound = |k: usize| {
        let v = t.top_among_first(&w.cands[k], mq, s, c, x, f[k], r, k >= 2, cost);
        if k >= 2 {
            -v
        } else {
            v
        }
    };
    // Fingers not yet bounded take the values that leave their plate's max (upper) or
    // min (lower) alone.
    let mut b = [
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::INFINITY,
    ];
    let [up, low] = *lead;
    b[up] = bound(up);
    b[low] = bound(low);
    if not_below(b, level, ex.gripper) {
        return true;
    }
    b[1 - up] = bound(1 - up);
    b[5 - low] = bound(5 - low);
    // Next time lead with the finger of each plate that holds it here.
    *lead = [
        if b[0] >= b[1] { 0 } else { 1 },
        if b[2] <= b[3] { 2 } else { 3 },
    ];
    not_below(b, level, ex.gripper)
}

/// [`window_not_below`] for a call the tree answers (disc fingers): the bounds are the tops
/// of each finger's lead, the edge that held its top at the tree's last call here (one of
/// the terms the reference's maximum runs over, so no higher than an upper finger's height
/// and no lower than a lower finger's). Where a disc rests on a finely tessellated outline
/// the windows are refused (thousands of edges near the contact stay candidates), and
/// without these bounds each of a squeeze's samples, most of them higher, costs four walks
/// of the tree. Point
/// fingers: false (their tree calls are cheap, and the leads are for discs).
fn lead_not_below(
    ex: &ExactEvaluator,
    leads: &[Cell<u32>; 4],
    s: f64,
    c: f64,
    x: f64,
    level: f64,
    cost: &mut Cost,
) -> bool {
    let r = ex.gripper.finger_radius();
    if r <= 0.0 {
        return false;
    }
    let f = ex.gripper.fingers();
    let b: [f64; 4] = std::array::from_fn(|k| {
        let v = ex
            .tree
            .edge_top(leads[k].get() as usize, s, c, x, f[k], r, k >= 2, cost);
        if k >= 2 {
            -v
        } else {
            v
        }
    });
    not_below(b, level, ex.gripper)
}

/// Whether G is surely at least `level` given bounds `b` on the heights (see
/// [`window_not_below`]): `reference::combine` is monotone in each height (up in the upper
/// ones, down in the lower ones, rounding included), so G from the bounds is no higher
/// than G. False when the bounds do not decide it (a plate without a bound).
fn not_below(b: [f64; 4], level: f64, gripper: &Gripper) -> bool {
    let upper = b[0].max(b[1]);
    let lower = b[2].min(b[3]);
    if !(upper.is_finite() && lower.is_finite()) {
        return false;
    }
    let g = upper - lower;
    // Above the stroke G is +inf, which is below no level.
    g > gripper.stroke().max() || g.max(gripper.stroke().min()) >= level
}

/// The four heights at a pose of `w` ((s, c) = theta.sin_cos()) from its candidates.
fn window_heights(
    ex: &ExactEvaluator,
    w: &Window,
    theta: f64,
    s: f64,
    c: f64,
    x: f64,
    cost: &mut Cost,
) -> [f64; 4] {
    let f = ex.gripper.fingers();
    let r = ex.gripper.finger_radius();
    let t = &ex.tree;
    let mq = w.moved(x, theta, t.radius());
    [
        t.top_among(&w.cands[0], mq, s, c, x, f[0], r, false, cost),
        t.top_among(&w.cands[1], mq, s, c, x, f[1], r, false, cost),
        -t.top_among(&w.cands[2], mq, s, c, x, f[2], r, true, cost),
        -t.top_among(&w.cands[3], mq, s, c, x, f[3], r, true, cost),
    ]
}
