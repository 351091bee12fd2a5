//! Basins of the grid surface in one sweep over the cells in order of G: a union-find
//! merge tree (docs/model.md section 4).
//!
//! Cells are visited from the lowest value up. A cell with no visited neighbour starts a
//! component (a grid local minimum); a cell joins every visited neighbour's component; a
//! cell next to the escape set (an escape cell, or the first or last x column) makes its
//! component escaped. theta wraps, x does not; neighbours are the 8 cells around.
//!
//! Persistence: when two components meet at level v, the younger (higher minimum; on equal
//! minima, the one visited later) dies there. Its persistence v - min is the depth of its
//! funnel; a minimum whose persistence is at most the tolerance is noise (rounding ripples
//! in a flat bottom, or one plateau seen as two pieces) and is absorbed into the elder
//! component. Every other minimum is a basin: its funnel level is the first level at which
//! its component meets another basin's component or the escape set, and its capture level
//! the level at which its component (grown by every merge) reaches the escape set.
//! Equal values: ties are visited in cell-index order, and equal-valued neighbours are
//! connected, so a flat plateau minimum is one basin whatever its shape.
//!
//! Layout: this module holds the sweep's types and the union-find state both sweeps share;
//! [`sweep()`] (the fast region sweep) is in `sweep.rs`, [`sweep_by_cells`] (the plain
//! per-cell oracle it is tested against) in `oracle.rs`, what is read from a sweep's
//! result (cages, funnel levels of grouped basins, the stepped Algorithm 2) in `cages.rs`,
//! and cage outlines in `outline.rs`.

use std::collections::HashMap;

mod cages;
mod oracle;
mod outline;
mod region;
mod sweep;

pub use cages::{cages, funnel_levels, stepped_capture, GridCage};
pub use oracle::sweep_by_cells;
pub use outline::{outline, simplified};
pub use region::component;
pub use sweep::sweep;

const ROOT: u32 = 0x8000_0000;
const UNSET: u32 = u32::MAX;
const NONE: u32 = u32::MAX;

/// A basin as the sweep finds it, on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridBasin {
    /// x index and theta index of the minimum cell (the first one visited on a plateau).
    pub i: usize,
    pub j: usize,
    pub min: f32,
    pub funnel: f32,
    pub capture: f32,
    /// The component reached the escape set only through the border columns: the grid is
    /// too narrow to show this basin's real escape, so `capture` is a lower bound.
    pub border_escape: bool,
}

impl GridBasin {
    pub fn depth(&self) -> f32 {
        self.capture - self.min
    }
}

/// A moment of the sweep that matters for funnel levels: two components holding basins
/// meet, or a component holding basins reaches the escape set. Indices are into
/// [`Sweep::basins`] (any basin of each component); events come in sweep order, so their
/// levels never decrease.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SweepEvent {
    Merge { level: f32, a: usize, b: usize },
    Escape { level: f32, a: usize },
}

/// Everything the sweep finds.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Basins sorted by depth, deepest first (ties: lower minimum, then cell index).
    pub basins: Vec<GridBasin>,
    /// The merge tree's events among the basins, in order (see [`funnel_levels`]).
    pub events: Vec<SweepEvent>,
    /// Grid local minima absorbed or dropped by the persistence tolerance.
    pub dropped: usize,
    pub tolerance: f32,
}

#[derive(Clone, Copy)]
struct Rec {
    min: f32,
    cell: u32,
    /// Kept basins waiting for their capture level (a linked list through `Pending::next`).
    head: u32,
    tail: u32,
    escaped: bool,
    border_only: bool,
    own_pending: bool,
}

struct Pending {
    basin: GridBasin,
    next: u32,
    open: bool,
}

/// Key with the order of the f32 values (finite, -0.0 folded onto 0.0).
#[inline]
fn key(v: f32) -> u32 {
    let b = (v + 0.0).to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

#[inline]
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    loop {
        let p = parent[x as usize];
        if p & ROOT != 0 {
            return x;
        }
        let gp = parent[p as usize];
        if gp & ROOT != 0 {
            return p;
        }
        parent[x as usize] = gp;
        x = gp;
    }
}

/// Rows next to row j (theta periodic), without repeats on tiny grids.
#[inline]
fn rows_around(j: usize, nt: usize) -> ([usize; 3], usize) {
    match nt {
        1 => ([j, 0, 0], 1),
        2 => ([j, 1 - j, 0], 2),
        _ => ([(j + nt - 1) % nt, j, (j + 1) % nt], 3),
    }
}

/// An event with pending-basin ids, before they are renumbered by the final sort.
#[derive(Clone, Copy)]
enum RawEvent {
    Merge(f32, u32, u32),
    Escape(f32, u32),
}

struct State {
    recs: Vec<Rec>,
    pend: Vec<Pending>,
    events: Vec<RawEvent>,
    tol: f32,
    dropped: usize,
    nx: usize,
}

impl State {
    fn finish(self, tol: f32) -> Sweep {
        let nx = self.nx;
        // Every interior component touches the border columns, so every list is closed; a
        // grid with no interior (nx < 3) has none.
        let mut ids: Vec<(u32, GridBasin)> = self
            .pend
            .into_iter()
            .enumerate()
            .filter(|(_, p)| !p.open)
            .map(|(k, p)| (k as u32, p.basin))
            .collect();
        ids.sort_by(|(_, a), (_, b)| {
            b.depth()
                .total_cmp(&a.depth())
                .then(a.min.total_cmp(&b.min))
                .then((a.j * nx + a.i).cmp(&(b.j * nx + b.i)))
        });
        let mut pos: HashMap<u32, usize> = HashMap::with_capacity(ids.len());
        for (k, (id, _)) in ids.iter().enumerate() {
            pos.insert(*id, k);
        }
        let events = self
            .events
            .iter()
            .filter_map(|e| match *e {
                RawEvent::Merge(level, a, b) => Some(SweepEvent::Merge {
                    level,
                    a: *pos.get(&a)?,
                    b: *pos.get(&b)?,
                }),
                RawEvent::Escape(level, a) => Some(SweepEvent::Escape {
                    level,
                    a: *pos.get(&a)?,
                }),
            })
            .collect();
        let basins = ids.into_iter().map(|(_, b)| b).collect();
        Sweep {
            basins,
            events,
            dropped: self.dropped,
            tolerance: tol,
        }
    }

    fn push_basin(&mut self, r: usize, b: GridBasin) {
        let id = self.pend.len() as u32;
        self.pend.push(Pending {
            basin: b,
            next: NONE,
            open: true,
        });
        let rec = &mut self.recs[r];
        if rec.tail == NONE {
            rec.head = id;
        } else {
            self.pend[rec.tail as usize].next = id;
        }
        let rec = &mut self.recs[r];
        rec.tail = id;
    }

    fn grid_basin(&self, r: usize, funnel: f32) -> GridBasin {
        let rec = &self.recs[r];
        GridBasin {
            i: rec.cell as usize % self.nx,
            j: rec.cell as usize / self.nx,
            min: rec.min,
            funnel,
            capture: f32::INFINITY,
            border_escape: false,
        }
    }

    /// Record r reaches the escape set at level v.
    fn escape(&mut self, r: usize, v: f32, border: bool) {
        if self.recs[r].own_pending {
            self.recs[r].own_pending = false;
            if v - self.recs[r].min > self.tol {
                let b = self.grid_basin(r, v);
                self.push_basin(r, b);
            } else {
                self.dropped += 1;
            }
        }
        let mut k = self.recs[r].head;
        if k != NONE {
            self.events.push(RawEvent::Escape(v, k));
        }
        while k != NONE {
            let p = &mut self.pend[k as usize];
            p.basin.capture = v;
            p.basin.border_escape = border;
            p.open = false;
            k = p.next;
        }
        let rec = &mut self.recs[r];
        rec.head = NONE;
        rec.tail = NONE;
        rec.escaped = true;
        rec.border_only = border;
    }

    /// Joins the components of records a and b at level v; returns the surviving record.
    fn join(&mut self, a: usize, b: usize, v: f32) -> usize {
        let (ea, eb) = (self.recs[a].escaped, self.recs[b].escaped);
        if ea && eb {
            let border = self.recs[a].border_only && self.recs[b].border_only;
            self.recs[a].border_only = border;
            return a;
        }
        if ea {
            let border = self.recs[a].border_only;
            self.escape(b, v, border);
            return a;
        }
        if eb {
            let border = self.recs[b].border_only;
            self.escape(a, v, border);
            return b;
        }
        // Records are created in visiting order: the lower index is the elder.
        let (old, young) = if a < b { (a, b) } else { (b, a) };
        let mut young_holds = self.recs[young].head != NONE;
        if self.recs[young].own_pending {
            self.recs[young].own_pending = false;
            if v - self.recs[young].min > self.tol {
                let bsn = self.grid_basin(young, v);
                self.push_basin(young, bsn);
                young_holds = true;
            } else {
                self.dropped += 1;
            }
        }
        if young_holds && self.recs[old].own_pending {
            self.recs[old].own_pending = false;
            let bsn = self.grid_basin(old, v);
            self.push_basin(old, bsn);
        }
        // Concatenate the young list onto the old one.
        let (yh, yt) = (self.recs[young].head, self.recs[young].tail);
        if yh != NONE && self.recs[old].head != NONE {
            self.events
                .push(RawEvent::Merge(v, self.recs[old].head, yh));
        }
        if yh != NONE {
            let ot = self.recs[old].tail;
            if ot == NONE {
                self.recs[old].head = yh;
            } else {
                self.pend[ot as usize].next = yh;
            }
            self.recs[old].tail = yt;
        }
        self.recs[young].head = NONE;
        self.recs[young].tail = NONE;
        old
    }
}

/// A grid local minimum at cell `c` (G `v`) opens the record of its region `own`, the
/// root of its own set. Returns the root.
fn new_region(st: &mut State, parent: &mut [u32], own: u32, v: f32, c: usize) -> u32 {
    let r = st.recs.len();
    st.recs.push(Rec {
        min: v,
        cell: c as u32,
        head: NONE,
        tail: NONE,
        escaped: false,
        border_only: false,
        own_pending: true,
    });
    parent[own as usize] = ROOT | r as u32;
    own
}

/// An event cell at G `v` joins the sets of `roots` (at least one), their records merged
/// by [`State::join`]. Returns the root of the joined set.
fn join_regions(st: &mut State, parent: &mut [u32], roots: &[u32], v: f32) -> u32 {
    let mut root = roots[0];
    let mut rec = (parent[root as usize] & !ROOT) as usize;
    for &r2 in &roots[1..] {
        let rec2 = (parent[r2 as usize] & !ROOT) as usize;
        let keep = st.join(rec, rec2, v);
        if keep == rec {
            parent[r2 as usize] = root;
        } else {
            parent[root as usize] = r2;
            root = r2;
            rec = rec2;
        }
    }
    root
}
