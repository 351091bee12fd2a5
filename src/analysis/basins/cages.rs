//! What is read from a sweep's basins: their cage regions ({G < capture level} around each
//! minimum), the funnel levels of groups of grid basins (grid copies of one exact minimum),
//! and the paper's stepped Algorithm 2.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, VecDeque};

use super::{rows_around, GridBasin, SweepEvent};
use crate::eval::Surface;

/// Funnel levels of groups of grid basins (grid copies of one exact minimum form one
/// group) from the sweep's events: a group's funnel level is the first level at which the
/// union of its members' components meets a component holding another group, or reaches
/// the escape set. `group[k]` is basin k's group; `None` marks a basin that belongs to no
/// group (an artifact): meeting it does not end a funnel. Groups that never meet anything
/// get `None` (their funnel is their capture level).
pub fn funnel_levels(
    events: &[SweepEvent],
    group: &[Option<usize>],
    groups: usize,
) -> Vec<Option<f32>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Tag {
        Empty,
        One(usize),
        Mixed,
    }
    let n = group.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut tag: Vec<Tag> = group
        .iter()
        .map(|g| g.map_or(Tag::Empty, Tag::One))
        .collect();
    let mut funnel: Vec<Option<f32>> = vec![None; groups];
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let set = |funnel: &mut Vec<Option<f32>>, t: Tag, v: f32| {
        if let Tag::One(g) = t {
            if funnel[g].is_none() {
                funnel[g] = Some(v);
            }
        }
    };
    for e in events {
        match *e {
            SweepEvent::Merge { level, a, b } => {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                if ra == rb {
                    continue;
                }
                let (ta, tb) = (tag[ra], tag[rb]);
                let merged = match (ta, tb) {
                    (Tag::Empty, t) | (t, Tag::Empty) => t,
                    (Tag::One(g), Tag::One(h)) if g == h => Tag::One(g),
                    _ => {
                        set(&mut funnel, ta, level);
                        set(&mut funnel, tb, level);
                        Tag::Mixed
                    }
                };
                parent[rb] = ra;
                tag[ra] = merged;
            }
            SweepEvent::Escape { level, a } => {
                let ra = root(&mut parent, a);
                set(&mut funnel, tag[ra], level);
                tag[ra] = Tag::Mixed;
            }
        }
    }
    funnel
}

/// A cage region on the grid: the component of {G < level} holding a cell.
#[derive(Debug, Clone, PartialEq)]
pub struct GridCage {
    pub level: f32,
    /// Cell indices (j * nx + i), in flood order.
    pub cells: Vec<u32>,
    pub i_range: (usize, usize),
    /// First row and number of rows of the smallest circular run of rows holding the cage.
    pub j_start: usize,
    pub j_len: usize,
}

/// Labels the cage of every basin (cages of basins that share one are computed once).
/// Returns the cages and, per basin, its cage index. Under a stop asked for
/// ([`crate::cancel`]) the cages labelled so far; the caller reports the interruption.
pub fn cages(surface: &Surface, basins: &[GridBasin]) -> (Vec<GridCage>, Vec<usize>) {
    let nx = surface.axes.nx();
    let nt = surface.axes.ntheta();
    let data = &surface.data;
    let mut label: HashMap<u32, usize> = HashMap::new();
    let mut out: Vec<GridCage> = Vec::new();
    let mut which = Vec::with_capacity(basins.len());
    let mut mark = vec![false; nx * nt];
    let stop = crate::cancel::current();
    'basins: for b in basins {
        let c0 = (b.j * nx + b.i) as u32;
        if let Some(&k) = label.get(&c0) {
            which.push(k);
            continue;
        }
        let level = b.capture;
        let mut cells = vec![c0];
        mark[c0 as usize] = true;
        let mut q = VecDeque::from([c0]);
        let mut popped = 0usize;
        while let Some(c) = q.pop_front() {
            popped += 1;
            if popped.is_multiple_of(super::region::POLL_CELLS) && stop.stopped() {
                break 'basins;
            }
            let (i, j) = (c as usize % nx, c as usize / nx);
            let (rows, nr) = rows_around(j, nt);
            for &jj in &rows[..nr] {
                for ii in [i - 1, i, i + 1] {
                    if ii == 0 || ii == nx - 1 {
                        continue;
                    }
                    let nb = jj * nx + ii;
                    if !mark[nb] && data[nb] < level {
                        mark[nb] = true;
                        cells.push(nb as u32);
                        q.push_back(nb as u32);
                    }
                }
            }
        }
        let k = out.len();
        // Other basins' minima inside this cage share it.
        for o in basins {
            let oc = (o.j * nx + o.i) as u32;
            if mark[oc as usize] && o.capture == level {
                label.insert(oc, k);
            }
        }
        let (mut i0, mut i1) = (usize::MAX, 0);
        let mut rows = vec![false; nt];
        for &c in &cells {
            let (i, j) = (c as usize % nx, c as usize / nx);
            i0 = i0.min(i);
            i1 = i1.max(i);
            rows[j] = true;
        }
        let (j_start, j_len) = circular_run(&rows);
        for &c in &cells {
            mark[c as usize] = false;
        }
        label.insert(c0, k);
        which.push(k);
        out.push(GridCage {
            level,
            cells,
            i_range: (i0, i1),
            j_start,
            j_len,
        });
    }
    (out, which)
}

/// The smallest circular run covering every true entry: (start, length).
fn circular_run(rows: &[bool]) -> (usize, usize) {
    let n = rows.len();
    if rows.iter().all(|&r| r) {
        return (0, n);
    }
    // The longest circular gap of false entries; the run starts right after it.
    let (mut best_len, mut best_end) = (0usize, 0usize);
    let mut run = 0usize;
    for k in 0..2 * n {
        if !rows[k % n] {
            run += 1;
            if run > best_len && run <= n {
                best_len = run;
                best_end = k % n;
            }
        } else {
            run = 0;
        }
    }
    ((best_end + 1) % n, n - best_len)
}

/// The paper's stepped Algorithm 2 for the minimum at cell (i, j): levels v0 + k dv,
/// k = 1, 2, ..., each slice's component of {G <= v} holding the minimum grown from the
/// last (an incremental flood), until that component touches the escape set. Returns the
/// last closed level v* (v0 itself when the first step already opens), its cell count and
/// the number of closed steps.
///
/// Levels at which no cell enters are skipped in one jump (the cells waiting at the rim are
/// kept in a min-heap), so the work is O(n log n) for n cells reached whatever dv is: a
/// tiny dv costs no more than a coarse one, and the result is the one the level-by-level
/// loop gives.
pub fn stepped_capture(surface: &Surface, i: usize, j: usize, dv: f64) -> (f64, usize, usize) {
    assert!(dv > 0.0, "dv must be positive");
    let nx = surface.axes.nx();
    let nt = surface.axes.ntheta();
    let data = &surface.data;
    let v0 = data[j * nx + i] as f64;
    let mut seen = vec![false; nx * nt];
    let c0 = j * nx + i;
    seen[c0] = true;
    let mut inside = 1usize;
    // Cells seen but above the current level, lowest first.
    let mut waiting: BinaryHeap<Reverse<Rim>> = BinaryHeap::new();
    let mut q: VecDeque<usize> = VecDeque::from([c0]);
    let mut k = 0usize;
    let mut last_closed = (v0, 1usize);
    loop {
        k += 1;
        let mut v = v0 + k as f64 * dv;
        if q.is_empty() {
            match waiting.peek() {
                // Nothing enters before the lowest waiting cell's level: every level
                // before it closes with the same component.
                Some(Reverse(Rim(g, _))) if *g > v => {
                    let next = ((g - v0) / dv).ceil();
                    if next.is_finite() && next > k as f64 {
                        k = next as usize;
                        last_closed = (v0 + (k - 1) as f64 * dv, inside);
                        v = v0 + k as f64 * dv;
                    }
                }
                Some(_) => {}
                // Nothing waits and nothing is open: the whole grid is inside.
                None => return (last_closed.0, last_closed.1, k - 1),
            }
        }
        while let Some(Reverse(Rim(g, c))) = waiting.peek().copied() {
            if g > v {
                break;
            }
            waiting.pop();
            inside += 1;
            q.push_back(c);
        }
        let mut open = false;
        while let Some(c) = q.pop_front() {
            let (ci, cj) = (c % nx, c / nx);
            let (rows, nr) = rows_around(cj, nt);
            for &jj in &rows[..nr] {
                for ii in [ci - 1, ci, ci + 1] {
                    if ii == 0 || ii == nx - 1 {
                        open = true;
                        continue;
                    }
                    let nb = jj * nx + ii;
                    if !data[nb].is_finite() {
                        open = true;
                        continue;
                    }
                    if !seen[nb] {
                        seen[nb] = true;
                        if (data[nb] as f64) <= v {
                            inside += 1;
                            q.push_back(nb);
                        } else {
                            waiting.push(Reverse(Rim(data[nb] as f64, nb)));
                        }
                    }
                }
            }
        }
        if open {
            return (last_closed.0, last_closed.1, k - 1);
        }
        last_closed = (v, inside);
    }
}

/// A cell waiting at the rim of the stepped flood, ordered by its G (finite here).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rim(f64, usize);

impl Eq for Rim {}

impl PartialOrd for Rim {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Rim {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}
