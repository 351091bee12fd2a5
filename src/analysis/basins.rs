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

use std::collections::{HashMap, VecDeque};

use crate::eval::Surface;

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

/// Stable LSD radix sort of (key << 32 | cell) on the key half, 11-bit digits; passes
/// where every key shares the digit are skipped.
fn radix_sort(v: &mut Vec<u64>) {
    let n = v.len();
    let mut tmp = vec![0u64; n];
    for (shift, bits) in [(32u32, 11u32), (43, 11), (54, 10)] {
        let mask = (1u64 << bits) - 1;
        let mut count = vec![0usize; 1 << bits];
        for &x in v.iter() {
            count[((x >> shift) & mask) as usize] += 1;
        }
        if count.contains(&n) {
            continue;
        }
        let mut sum = 0;
        for c in count.iter_mut() {
            let t = *c;
            *c = sum;
            sum += t;
        }
        for &x in v.iter() {
            let d = ((x >> shift) & mask) as usize;
            tmp[count[d]] = x;
            count[d] += 1;
        }
        std::mem::swap(v, &mut tmp);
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

/// Hasher of the sweep's event maps (keys are already well mixed by the multiply).
#[derive(Default)]
struct MulHash(u64);

impl std::hash::Hasher for MulHash {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ b as u64).wrapping_mul(0x517c_c1b7_2722_0a95);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

type EventMap = HashMap<u64, u64, std::hash::BuildHasherDefault<MulHash>>;

/// Tags of the sweep's pointer array: a resolved block-local region id, and a slot of
/// `btab` (a chain that left its block); untagged values are cell indices.
const RES: u32 = 0x8000_0000;
const SLOT: u32 = 0x4000_0000;

/// The sweep. `tolerance` is the persistence tolerance in units of G.
///
/// The same merge tree as a union-find over every cell in order of G
/// ([`sweep_by_cells`]), without visiting most cells in that order: every interior finite
/// cell points to its least preceding neighbour (in the order (G, cell index)), and the
/// chains of those pointers split the cells into descent regions, one per grid local
/// minimum. The visited part of a region is always connected (every visited cell's chain
/// runs through visited cells down to the minimum), so a cell whose preceding neighbours
/// all lie in its own region, and which touches no escape, changes nothing in the sweep.
/// Of the other cells only the first (in sweep order) of each kind matters: the first
/// to meet each neighbouring region, the first next to an escape cell, the first next to
/// a border column, per region; a later one finds its regions already joined and its
/// escape already recorded. Those cells and the minima are swept in order, with a
/// union-find over regions. Pointers, regions (block by block) and event cells are found
/// in parallel over blocks of rows.
pub fn sweep(surface: &Surface, tolerance: f64) -> Sweep {
    use rayon::prelude::*;
    let nx = surface.axes.nx();
    let nt = surface.axes.ntheta();
    let n = nx * nt;
    assert!(
        n < (ROOT as usize),
        "grid too large for the analysis ({n} cells)"
    );
    if n >= SLOT as usize {
        // Cell indices need the tag bits: the plain sweep.
        return sweep_by_cells(surface, tolerance);
    }
    let data = &surface.data;
    let tol = tolerance as f32;
    let mut st = State {
        events: Vec::new(),
        recs: Vec::new(),
        pend: Vec::new(),
        tol,
        dropped: 0,
        nx,
    };
    if nx < 3 {
        return st.finish(tol);
    }
    // Rows per parallel block.
    let rows_per = (nt / (8 * rayon::current_num_threads()).max(1)).clamp(1, 128);
    let nblocks = nt.div_ceil(rows_per);

    // 1. The least preceding neighbour of every interior finite cell (itself for a grid
    //    local minimum; UNSET elsewhere). 2a. Within each block, the chains are followed
    //    to a minimum in the block (RES | local id) or out of the block (the cell there).
    // Slot in `btab` of a cell on a block's first or last row, and back.
    let slot = |c: usize| {
        let (i, j) = (c % nx, c / nx);
        let b = j / rows_per;
        let last = (j != b * rows_per) as usize;
        (2 * b + last) * nx + i
    };
    let slot_cell = |s: usize| {
        let (r, i) = (s / nx, s % nx);
        let b = r / 2;
        let j = if r % 2 == 0 {
            b * rows_per
        } else {
            ((b + 1) * rows_per).min(nt) - 1
        };
        j * nx + i
    };
    // Zeroed (untouched pages until the parallel pass writes every cell of its rows).
    let mut low = vec![0u32; n];
    let counts: Vec<u32> = low
        .par_chunks_mut(nx * rows_per)
        .enumerate()
        .map(|(blk, out)| {
            let j0 = blk * rows_per;
            for (dj, orow) in out.chunks_mut(nx).enumerate() {
                least_preceding(data, nx, nt, j0 + dj, orow);
            }
            let (lo, hi) = ((j0 * nx) as u32, (j0 * nx + out.len()) as u32);
            let mut nreg = 0u32;
            let mut stack: Vec<u32> = Vec::new();
            for c in 0..out.len() {
                if out[c] & (RES | SLOT) != 0 {
                    continue;
                }
                let mut x = c as u32 + lo;
                let label = loop {
                    let p = out[(x - lo) as usize];
                    if p & (RES | SLOT) != 0 {
                        break p;
                    }
                    if p == x {
                        let l = RES | nreg;
                        nreg += 1;
                        out[(x - lo) as usize] = l;
                        break l;
                    }
                    stack.push(x);
                    if !(lo..hi).contains(&p) {
                        break SLOT | slot(p as usize) as u32;
                    }
                    x = p;
                };
                for s in stack.drain(..) {
                    out[(s - lo) as usize] = label;
                }
            }
            nreg
        })
        .collect();
    let mut off = Vec::with_capacity(nblocks);
    let mut nreg = 0u32;
    for &k in &counts {
        off.push(nreg);
        nreg += k;
    }
    // 2b. Global labels of the cells on every block's first and last row (the chains
    //     that cross blocks end there), by the same chain following.
    let mut btab = vec![UNSET; 2 * nblocks * nx];
    {
        let mut stack: Vec<usize> = Vec::new();
        for blk in 0..nblocks {
            let j0 = blk * rows_per;
            let j1 = ((blk + 1) * rows_per).min(nt) - 1;
            for j in [j0, j1] {
                for i in 1..nx - 1 {
                    let c = j * nx + i;
                    if low[c] == UNSET || btab[slot(c)] != UNSET {
                        continue;
                    }
                    let mut x = c;
                    let label = loop {
                        let p = low[x];
                        if p & RES != 0 {
                            break (p & !RES) + off[x / nx / rows_per];
                        }
                        let t = btab[(p & !SLOT) as usize];
                        if t != UNSET {
                            break t;
                        }
                        stack.push(slot(x));
                        x = slot_cell((p & !SLOT) as usize);
                    };
                    btab[slot(x)] = label;
                    for s in stack.drain(..) {
                        btab[s] = label;
                    }
                }
            }
        }
    }
    // 2c. Every interior finite cell's global region id, in place.
    low.par_chunks_mut(nx * rows_per)
        .enumerate()
        .for_each(|(blk, out)| {
            let o = off[blk];
            for x in out.iter_mut() {
                let p = *x;
                if p != UNSET {
                    *x = if p & RES != 0 {
                        (p & !RES) + o
                    } else {
                        btab[(p & !SLOT) as usize]
                    };
                }
            }
        });
    let lab = low;

    // 3. The event cells, as (key << 32 | cell), sorted.
    const INF_TAG: u32 = u32::MAX;
    const BORDER_TAG: u32 = u32::MAX - 1;
    let blocks: Vec<Vec<u64>> = (0..nblocks)
        .into_par_iter()
        .map(|blk| {
            let mut first = EventMap::default();
            let mut ev = Vec::new();
            let note = |m: &mut EventMap, own: u32, other: u32, e: u64| {
                let k = ((own as u64) << 32) | other as u64;
                m.entry(k).and_modify(|v| *v = (*v).min(e)).or_insert(e);
            };
            let mut flags = vec![0u8; nx];
            for j in blk * rows_per..((blk + 1) * rows_per).min(nt) {
                quiet_cells(data, &lab, nx, nt, j, &mut flags);
                let (rows, nr) = rows_around(j, nt);
                for (i, &fl) in flags.iter().enumerate().take(nx - 1).skip(1) {
                    let c = j * nx + i;
                    let v = data[c];
                    if !v.is_finite() || fl == QUIET {
                        continue;
                    }
                    let e = ((key(v) as u64) << 32) | c as u64;
                    let own = lab[c];
                    let mut preceded = false;
                    let mut touch_inf = false;
                    let mut others = [0u32; 8];
                    let mut no = 0;
                    for &jj in &rows[..nr] {
                        let base = jj * nx;
                        for ii in [i - 1, i, i + 1] {
                            if (ii == i && jj == j) || ii == 0 || ii == nx - 1 {
                                continue;
                            }
                            let nb = base + ii;
                            let w = data[nb];
                            if !w.is_finite() {
                                touch_inf = true;
                                continue;
                            }
                            if w < v || (w == v && nb < c) {
                                preceded = true;
                                let l = lab[nb];
                                if l != own && !others[..no].contains(&l) {
                                    others[no] = l;
                                    no += 1;
                                }
                            }
                        }
                    }
                    if !preceded {
                        ev.push(e);
                    }
                    for &o in &others[..no] {
                        note(&mut first, own, o, e);
                    }
                    if touch_inf {
                        note(&mut first, own, INF_TAG, e);
                    }
                    if i == 1 || i == nx - 2 {
                        note(&mut first, own, BORDER_TAG, e);
                    }
                }
            }
            ev.extend(first.into_values());
            ev
        })
        .collect();
    let mut order: Vec<u64> = Vec::with_capacity(blocks.iter().map(Vec::len).sum());
    for b in blocks {
        order.extend_from_slice(&b);
    }
    order.par_sort_unstable();
    order.dedup();

    // 4. The sweep over the event cells, with a union-find over regions.
    let mut parent = vec![UNSET; nreg as usize];
    let mut roots = [0u32; 8];
    for &e in &order {
        let c = (e & 0xFFFF_FFFF) as usize;
        let v = data[c];
        let (i, j) = (c % nx, c / nx);
        let (rows, nr) = rows_around(j, nt);
        let mut nroots = 0;
        let mut touch_inf = false;
        let mut touch_border = false;
        for &jj in &rows[..nr] {
            let base = jj * nx;
            for ii in [i - 1, i, i + 1] {
                if ii == i && jj == j {
                    continue;
                }
                if ii == 0 || ii == nx - 1 {
                    touch_border = true;
                    continue;
                }
                let nb = base + ii;
                let w = data[nb];
                if !w.is_finite() {
                    touch_inf = true;
                    continue;
                }
                if w < v || (w == v && nb < c) {
                    let r = find(&mut parent, lab[nb]);
                    if !roots[..nroots].contains(&r) {
                        roots[nroots] = r;
                        nroots += 1;
                    }
                }
            }
        }
        let root: u32 = if nroots == 0 {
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
            let own = lab[c];
            parent[own as usize] = ROOT | r as u32;
            own
        } else {
            let mut root = roots[0];
            let mut rec = (parent[root as usize] & !ROOT) as usize;
            for &r2 in &roots[1..nroots] {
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
        };
        if touch_inf || touch_border {
            let rec = (parent[root as usize] & !ROOT) as usize;
            if st.recs[rec].escaped {
                if touch_inf {
                    st.recs[rec].border_only = false;
                }
            } else {
                st.escape(rec, v, !touch_inf);
            }
        }
    }
    st.finish(tol)
}

/// `flags` value of a cell that changes nothing in the sweep.
const QUIET: u8 = 1;

/// Row j of the event test: per cell whose neighbours are all interior (2 <= i < nx - 2),
/// bit 0: some neighbour precedes it, bit 1: a preceding neighbour lies in another
/// region, bit 2: a neighbour is an escape cell. `QUIET` (only bit 0) marks a cell that
/// changes nothing; cells 1 and nx - 2 touch the border and are never quiet. Branch-free
/// passes over the row, one per neighbour direction.
fn quiet_cells(data: &[f32], lab: &[u32], nx: usize, nt: usize, j: usize, flags: &mut [u8]) {
    flags.fill(0);
    if nx < 5 {
        return;
    }
    let (rows, nr) = rows_around(j, nt);
    let mid = &data[j * nx + 2..(j + 1) * nx - 2];
    let own = &lab[j * nx + 2..(j + 1) * nx - 2];
    let fl = &mut flags[2..nx - 2];
    let c0 = (j * nx + 2) as u32;
    for &jj in &rows[..nr] {
        for d in 0..3usize {
            if jj == j && d == 1 {
                continue;
            }
            let s0 = jj * nx + 1 + d;
            let ws = &data[s0..s0 + mid.len()];
            let ls = &lab[s0..s0 + mid.len()];
            let nb0 = s0 as u32;
            for (k, ((((&w, &l), &v), &o), f)) in ws
                .iter()
                .zip(ls)
                .zip(mid)
                .zip(own)
                .zip(fl.iter_mut())
                .enumerate()
            {
                let (nb, c) = (nb0 + k as u32, c0 + k as u32);
                let fin = w.is_finite();
                let prec = fin & ((w < v) | ((w == v) & (nb < c)));
                *f |= prec as u8 | ((prec & (l != o)) as u8) << 1 | (!fin as u8) << 2;
            }
        }
    }
}

/// Row j of the sweep's pointers: per interior finite cell, its least preceding interior
/// finite neighbour in the order (G, cell index), or itself when it has none. One pass
/// over the row per neighbour direction, branch-free, so the compiler vectorises it.
fn least_preceding(data: &[f32], nx: usize, nt: usize, j: usize, out: &mut [u32]) {
    let (rows, nr) = rows_around(j, nt);
    let mid = &data[j * nx..(j + 1) * nx];
    let mut bv: Vec<f32> = mid.to_vec();
    let mut best: Vec<u32> = (0..nx as u32).map(|i| (j * nx) as u32 + i).collect();
    for &jj in &rows[..nr] {
        let row = &data[jj * nx..(jj + 1) * nx];
        let base = (jj * nx) as u32;
        for d in 0..3usize {
            if jj == j && d == 1 {
                continue;
            }
            // Neighbour of cell i: row[i + d - 1]; only interior neighbours count, so
            // cells 1 and nx - 2 skip the border column.
            let (i0, i1) = (
                if d == 0 { 2 } else { 1 },
                if d == 2 { nx - 2 } else { nx - 1 },
            );
            if i0 >= i1 {
                continue;
            }
            let ws = &row[i0 + d - 1..i1 + d - 1];
            let bvs = &mut bv[i0..i1];
            let bs = &mut best[i0..i1];
            let nb0 = base + (i0 + d - 1) as u32;
            for (k, ((&w, b), bi)) in ws.iter().zip(bvs.iter_mut()).zip(bs.iter_mut()).enumerate() {
                let nb = nb0 + k as u32;
                let take = w.is_finite() & ((w < *b) | ((w == *b) & (nb < *bi)));
                *b = if take { w } else { *b };
                *bi = if take { nb } else { *bi };
            }
        }
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = if i > 0 && i < nx - 1 && mid[i].is_finite() {
            best[i]
        } else {
            UNSET
        };
    }
}

/// The sweep cell by cell, in one union-find over all cells: the plain form of [`sweep`],
/// kept as its oracle (it gives the same result, slower on large grids).
#[doc(hidden)]
pub fn sweep_by_cells(surface: &Surface, tolerance: f64) -> Sweep {
    let nx = surface.axes.nx();
    let nt = surface.axes.ntheta();
    let n = nx * nt;
    assert!(
        n < (ROOT as usize),
        "grid too large for the analysis ({n} cells)"
    );
    let data = &surface.data;
    let tol = tolerance as f32;

    // Interior, finite cells in order of G (ties by cell index).
    let mut order: Vec<u64> = Vec::with_capacity(n);
    if nx >= 3 {
        for j in 0..nt {
            let row = &data[j * nx..(j + 1) * nx];
            for (i, &v) in row.iter().enumerate().take(nx - 1).skip(1) {
                if v.is_finite() {
                    order.push(((key(v) as u64) << 32) | (j * nx + i) as u64);
                }
            }
        }
    }
    radix_sort(&mut order);

    let mut parent = vec![UNSET; n];
    let mut st = State {
        events: Vec::new(),
        recs: Vec::new(),
        pend: Vec::new(),
        tol,
        dropped: 0,
        nx,
    };
    let mut roots = [0u32; 8];
    for &e in &order {
        let c = (e & 0xFFFF_FFFF) as usize;
        let v = data[c];
        let (i, j) = (c % nx, c / nx);
        let (rows, nr) = rows_around(j, nt);
        let mut nroots = 0;
        let mut touch_inf = false;
        let mut touch_border = false;
        for &jj in &rows[..nr] {
            let base = jj * nx;
            for ii in [i - 1, i, i + 1] {
                if ii == i && jj == j {
                    continue;
                }
                if ii == 0 || ii == nx - 1 {
                    touch_border = true;
                    continue;
                }
                let nb = base + ii;
                if !data[nb].is_finite() {
                    touch_inf = true;
                    continue;
                }
                if parent[nb] != UNSET {
                    let r = find(&mut parent, nb as u32);
                    if !roots[..nroots].contains(&r) {
                        roots[nroots] = r;
                        nroots += 1;
                    }
                }
            }
        }
        let root: u32 = if nroots == 0 {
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
            parent[c] = ROOT | r as u32;
            c as u32
        } else {
            let mut root = roots[0];
            let mut rec = (parent[root as usize] & !ROOT) as usize;
            for &r2 in &roots[1..nroots] {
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
            parent[c] = root;
            root
        };
        if touch_inf || touch_border {
            let rec = (parent[root as usize] & !ROOT) as usize;
            if st.recs[rec].escaped {
                if touch_inf {
                    st.recs[rec].border_only = false;
                }
            } else {
                st.escape(rec, v, !touch_inf);
            }
        }
    }
    st.finish(tol)
}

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
/// Returns the cages and, per basin, its cage index.
pub fn cages(surface: &Surface, basins: &[GridBasin]) -> (Vec<GridCage>, Vec<usize>) {
    let nx = surface.axes.nx();
    let nt = surface.axes.ntheta();
    let data = &surface.data;
    let mut label: HashMap<u32, usize> = HashMap::new();
    let mut out: Vec<GridCage> = Vec::new();
    let mut which = Vec::with_capacity(basins.len());
    let mut mark = vec![false; nx * nt];
    for b in basins {
        let c0 = (b.j * nx + b.i) as u32;
        if let Some(&k) = label.get(&c0) {
            which.push(k);
            continue;
        }
        let level = b.capture;
        let mut cells = vec![c0];
        mark[c0 as usize] = true;
        let mut q = VecDeque::from([c0]);
        while let Some(c) = q.pop_front() {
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
/// last closed level v* (v0 itself when the first step already opens) and its cell count.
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
    // Cells seen but above the current level wait in `waiting`.
    let mut waiting: Vec<usize> = Vec::new();
    let mut q: VecDeque<usize> = VecDeque::from([c0]);
    let mut k = 0usize;
    let mut last_closed = (v0, 1usize);
    loop {
        k += 1;
        let v = v0 + k as f64 * dv;
        let mut open = false;
        let mut still = Vec::new();
        for c in waiting.drain(..) {
            if (data[c] as f64) <= v {
                inside += 1;
                q.push_back(c);
            } else {
                still.push(c);
            }
        }
        waiting = still;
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
                            waiting.push(nb);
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

/// The cage outline: marching squares on the cage mask at `level` (corners inside the
/// cage count as inside; 8-connected insides stay connected at saddles), as (x, theta)
/// polylines. theta runs up to theta_0 + 2 pi inside the last row's squares; a curve that
/// crosses the wrap is split there, so no polyline jumps across the picture.
pub fn outline(surface: &Surface, cage: &GridCage) -> Vec<Vec<[f64; 2]>> {
    let ax = surface.axes;
    let (nx, nt) = (ax.nx(), ax.ntheta());
    let data = &surface.data;
    // The cage as a bitmap over the grid.
    let mut inside = vec![0u64; (nx * nt).div_ceil(64)];
    for &c in &cage.cells {
        inside[c as usize / 64] |= 1 << (c % 64);
    }
    let is_in = |i: usize, j: usize| {
        let c = j * nx + i;
        inside[c / 64] >> (c % 64) & 1 != 0
    };
    let level = cage.level as f64;
    // Point on the grid edge from corner a (inside) to corner b (outside).
    let cross = |ia: usize, ja: f64, ib: usize, jb: f64, va: f32, vb: f32, b_border: bool| {
        let t = if vb.is_finite() && !b_border && (vb as f64) > (va as f64) {
            ((level - va as f64) / (vb as f64 - va as f64)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let xa = ax.x(ia);
        let xb = ax.x(ib);
        let ta = ax.theta_0() + ja * ax.dtheta();
        let tb = ax.theta_0() + jb * ax.dtheta();
        [xa + t * (xb - xa), ta + t * (tb - ta)]
    };
    struct Seg {
        e: [u64; 2],
        p: [[f64; 2]; 2],
    }
    let mut segs: Vec<Seg> = Vec::new();
    let i_lo = cage.i_range.0.saturating_sub(1);
    let i_hi = cage.i_range.1.min(nx - 2);
    let rows: Vec<usize> = if cage.j_len >= nt {
        (0..nt).collect()
    } else {
        (0..=cage.j_len)
            .map(|k| (cage.j_start + nt - 1 + k) % nt)
            .collect()
    };
    for &j in &rows {
        if nt == 1 {
            break;
        }
        let j1 = (j + 1) % nt;
        for i in i_lo..=i_hi {
            let b = [is_in(i, j), is_in(i + 1, j), is_in(i + 1, j1), is_in(i, j1)];
            let case = b[0] as u8 | (b[1] as u8) << 1 | (b[2] as u8) << 2 | (b[3] as u8) << 3;
            if case == 0 || case == 15 {
                continue;
            }
            // Corners: (i, j, row coordinate) with the upper row unwrapped.
            let cs = [
                (i, j, j as f64),
                (i + 1, j, j as f64),
                (i + 1, j1, j as f64 + 1.0),
                (i, j1, j as f64 + 1.0),
            ];
            // Edges: 0 bottom (c0-c1), 1 right (c1-c2), 2 top (c3-c2), 3 left (c0-c3).
            let ends = [(0usize, 1usize), (1, 2), (3, 2), (0, 3)];
            let eid = [
                2 * (j * nx + i) as u64,
                2 * (j * nx + i + 1) as u64 + 1,
                2 * (j1 * nx + i) as u64,
                2 * (j * nx + i) as u64 + 1,
            ];
            let point = |e: usize| {
                let (a, bb) = ends[e];
                let (ia, ib) = if b[a] { (a, bb) } else { (bb, a) };
                let (ci, cj, cr) = cs[ia];
                let (di, dj, dr) = cs[ib];
                cross(
                    ci,
                    cr,
                    di,
                    dr,
                    data[cj * nx + ci],
                    data[dj * nx + di],
                    di == 0 || di == nx - 1,
                )
            };
            let pairs: &[(usize, usize)] = match case {
                5 => &[(0, 1), (2, 3)],  // c0, c2 inside: cut off c1 and c3
                10 => &[(3, 0), (1, 2)], // c1, c3 inside: cut off c0 and c2
                _ => {
                    let crossing: Vec<usize> =
                        (0..4).filter(|&e| b[ends[e].0] != b[ends[e].1]).collect();
                    segs.push(Seg {
                        e: [eid[crossing[0]], eid[crossing[1]]],
                        p: [point(crossing[0]), point(crossing[1])],
                    });
                    continue;
                }
            };
            for &(e0, e1) in pairs {
                segs.push(Seg {
                    e: [eid[e0], eid[e1]],
                    p: [point(e0), point(e1)],
                });
            }
        }
    }
    // Chain the segments through their shared grid edges.
    let mut at: HashMap<u64, Vec<(usize, usize)>> = HashMap::new();
    for (k, s) in segs.iter().enumerate() {
        at.entry(s.e[0]).or_default().push((k, 0));
        at.entry(s.e[1]).or_default().push((k, 1));
    }
    let mut used = vec![false; segs.len()];
    let mut lines = Vec::new();
    let free = |k: usize, end: usize| at[&segs[k].e[end]].len() < 2;
    // Chains with a free end first (none in a proper cage, but be safe), then loops.
    let mut start_order: Vec<usize> = (0..segs.len()).collect();
    start_order.sort_by_key(|&k| !(free(k, 0) || free(k, 1)));
    for &s0 in &start_order {
        if used[s0] {
            continue;
        }
        let open_chain = free(s0, 0) || free(s0, 1);
        let mut entry_end = if free(s0, 1) && !free(s0, 0) { 1 } else { 0 };
        let mut k = s0;
        let mut steps: Vec<([f64; 2], [f64; 2])> = Vec::new();
        loop {
            used[k] = true;
            let exit_end = 1 - entry_end;
            steps.push((segs[k].p[entry_end], segs[k].p[exit_end]));
            let e = segs[k].e[exit_end];
            match at[&e].iter().find(|&&(kk, _)| !used[kk]).copied() {
                Some((kk, ee)) => {
                    k = kk;
                    entry_end = ee;
                }
                None => break,
            }
        }
        // Split where consecutive steps do not meet (the theta wrap).
        let jump =
            |a: [f64; 2], b: [f64; 2]| (a[1] - b[1]).abs() > 1e-12 || (a[0] - b[0]).abs() > 1e-12;
        let n = steps.len();
        let breaks: Vec<usize> = (1..n)
            .filter(|&q| jump(steps[q - 1].1, steps[q].0))
            .collect();
        let loop_jump = !open_chain && jump(steps[n - 1].1, steps[0].0);
        // Rotate a loop that crosses the wrap so it starts at a break.
        let rot = if open_chain || loop_jump || breaks.is_empty() {
            0
        } else {
            breaks[0]
        };
        let seq: Vec<([f64; 2], [f64; 2])> = (0..n).map(|q| steps[(q + rot) % n]).collect();
        let mut line = vec![seq[0].0];
        for q in 0..n {
            if q > 0 && jump(seq[q - 1].1, seq[q].0) {
                lines.push(std::mem::take(&mut line));
                line.push(seq[q].0);
            }
            line.push(seq[q].1);
        }
        lines.push(line);
    }
    lines
}
