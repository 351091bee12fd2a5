//! The fast sweep: the merge tree of [`sweep_by_cells`] found without visiting most cells
//! in order of G (descent regions, then only the cells where something happens).

use std::collections::HashMap;

use super::sweep_by_cells;
use super::{find, join_regions, key, new_region, rows_around, State, Sweep, ROOT, UNSET};
use crate::eval::Surface;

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
/// Event cells swept between two polls of the stop flag (some milliseconds).
const POLL_EVENTS: usize = 1 << 16;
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
///
/// Under a stop asked for ([`crate::cancel`], polled between the passes and every
/// [`POLL_EVENTS`] event cells) the sweep returns no basins; the caller reports the
/// interruption.
pub fn sweep(surface: &Surface, tolerance: f64) -> Sweep {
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
    let stop = crate::cancel::current();
    let stopped = || Sweep {
        basins: Vec::new(),
        events: Vec::new(),
        dropped: 0,
        tolerance: tol,
    };
    let blocks = Blocks::new(nx, nt);

    // 1, 2a: pointers and block-local regions.
    let mut low = vec![0u32; n];
    let counts = block_regions(data, blocks, &mut low, &stop);
    if stop.stopped() {
        return stopped();
    }
    let mut off = Vec::with_capacity(blocks.nblocks);
    let mut nreg = 0u32;
    for &k in &counts {
        off.push(nreg);
        nreg += k;
    }
    // 2b: the global labels of the chains that cross blocks.
    let btab = boundary_labels(&low, &off, blocks);
    if stop.stopped() {
        return stopped();
    }
    // 2c: every interior finite cell's global region id, in place.
    global_labels(&mut low, &off, &btab, blocks);
    let lab = low;

    if stop.stopped() {
        return stopped();
    }
    // 3: the event cells.
    let order = event_cells(data, &lab, blocks, &stop);
    if stop.stopped() {
        return stopped();
    }
    // 4: the sweep over them.
    if !sweep_events(&mut st, data, &lab, nt, nreg, &order, &stop) {
        return stopped();
    }
    st.finish(tol)
}

/// The blocks of rows the parallel passes work on, and the slots of `btab`: one per cell
/// on a block's first or last row.
#[derive(Clone, Copy)]
struct Blocks {
    nx: usize,
    nt: usize,
    /// Rows per parallel block.
    rows_per: usize,
    nblocks: usize,
}

impl Blocks {
    fn new(nx: usize, nt: usize) -> Self {
        let rows_per = (nt / (8 * rayon::current_num_threads()).max(1)).clamp(1, 128);
        Blocks {
            nx,
            nt,
            rows_per,
            nblocks: nt.div_ceil(rows_per),
        }
    }

    /// Slot in `btab` of a cell on a block's first or last row.
    fn slot(&self, c: usize) -> usize {
        let nx = self.nx;
        let (i, j) = (c % nx, c / nx);
        let b = j / self.rows_per;
        let last = (j != b * self.rows_per) as usize;
        (2 * b + last) * nx + i
    }

    /// The cell of a slot of `btab`.
    fn slot_cell(&self, s: usize) -> usize {
        let nx = self.nx;
        let (r, i) = (s / nx, s % nx);
        let b = r / 2;
        let j = if r % 2 == 0 {
            b * self.rows_per
        } else {
            ((b + 1) * self.rows_per).min(self.nt) - 1
        };
        j * nx + i
    }
}

/// Steps 1 and 2a, into `low` (zeroed: untouched pages until the parallel pass writes
/// every cell of its rows): the least preceding neighbour of every interior finite cell
/// (itself for a grid local minimum; UNSET elsewhere), then, within each block, the chains
/// followed to a minimum in the block (RES | local id) or out of the block (SLOT | the
/// cell's slot there). Returns the number of regions of each block.
fn block_regions(
    data: &[f32],
    blocks: Blocks,
    low: &mut [u32],
    stop: &crate::cancel::Check,
) -> Vec<u32> {
    use rayon::prelude::*;
    let Blocks {
        nx, nt, rows_per, ..
    } = blocks;
    low.par_chunks_mut(nx * rows_per)
        .enumerate()
        .map(|(blk, out)| {
            // (A block skipped under a stop is never read: the sweep returns.)
            if stop.stopped() {
                return 0;
            }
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
                        break SLOT | blocks.slot(p as usize) as u32;
                    }
                    x = p;
                };
                for s in stack.drain(..) {
                    out[(s - lo) as usize] = label;
                }
            }
            nreg
        })
        .collect()
}

/// Step 2b: the global labels of the cells on every block's first and last row (the
/// chains that cross blocks end there), by the same chain following; `off` is each
/// block's first global region id.
fn boundary_labels(low: &[u32], off: &[u32], blocks: Blocks) -> Vec<u32> {
    let Blocks {
        nx,
        nt,
        rows_per,
        nblocks,
    } = blocks;
    let mut btab = vec![UNSET; 2 * nblocks * nx];
    let mut stack: Vec<usize> = Vec::new();
    for blk in 0..nblocks {
        let j0 = blk * rows_per;
        let j1 = ((blk + 1) * rows_per).min(nt) - 1;
        for j in [j0, j1] {
            for i in 1..nx - 1 {
                let c = j * nx + i;
                if low[c] == UNSET || btab[blocks.slot(c)] != UNSET {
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
                    stack.push(blocks.slot(x));
                    x = blocks.slot_cell((p & !SLOT) as usize);
                };
                btab[blocks.slot(x)] = label;
                for s in stack.drain(..) {
                    btab[s] = label;
                }
            }
        }
    }
    btab
}

/// Step 2c: every interior finite cell's global region id, in place.
fn global_labels(low: &mut [u32], off: &[u32], btab: &[u32], blocks: Blocks) {
    use rayon::prelude::*;
    low.par_chunks_mut(blocks.nx * blocks.rows_per)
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
}

/// Tag of an event "first next to an escape cell" in the event maps.
const INF_TAG: u32 = u32::MAX;
/// Tag of an event "first next to a border column" in the event maps.
const BORDER_TAG: u32 = u32::MAX - 1;

/// Step 3: the event cells, as (key << 32 | cell), sorted and without repeats: the grid
/// local minima and, per region, the first cell to meet each neighbouring region, an
/// escape cell or a border column.
fn event_cells(data: &[f32], lab: &[u32], blocks: Blocks, stop: &crate::cancel::Check) -> Vec<u64> {
    use rayon::prelude::*;
    let per_block: Vec<Vec<u64>> = (0..blocks.nblocks)
        .into_par_iter()
        .map(|blk| {
            if stop.stopped() {
                return Vec::new();
            }
            block_events(data, lab, blocks, blk)
        })
        .collect();
    let mut order: Vec<u64> = Vec::with_capacity(per_block.iter().map(Vec::len).sum());
    for b in per_block {
        order.extend_from_slice(&b);
    }
    order.par_sort_unstable();
    order.dedup();
    order
}

/// The event cells of one block of rows (step 3), unsorted.
fn block_events(data: &[f32], lab: &[u32], blocks: Blocks, blk: usize) -> Vec<u64> {
    let Blocks {
        nx, nt, rows_per, ..
    } = blocks;
    let mut first = EventMap::default();
    let mut ev = Vec::new();
    let note = |m: &mut EventMap, own: u32, other: u32, e: u64| {
        let k = ((own as u64) << 32) | other as u64;
        m.entry(k).and_modify(|v| *v = (*v).min(e)).or_insert(e);
    };
    let mut flags = vec![0u8; nx];
    for j in blk * rows_per..((blk + 1) * rows_per).min(nt) {
        quiet_cells(data, lab, nx, nt, j, &mut flags);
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
}

/// Step 4: the sweep over the event cells in order, with a union-find over the `nreg`
/// regions. False when a stop was asked for (polled every [`POLL_EVENTS`] cells).
fn sweep_events(
    st: &mut State,
    data: &[f32],
    lab: &[u32],
    nt: usize,
    nreg: u32,
    order: &[u64],
    stop: &crate::cancel::Check,
) -> bool {
    let nx = st.nx;
    let mut parent = vec![UNSET; nreg as usize];
    let mut roots = [0u32; 8];
    for (k, &e) in order.iter().enumerate() {
        if k.is_multiple_of(POLL_EVENTS) && stop.stopped() {
            return false;
        }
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
        let root = if nroots == 0 {
            new_region(st, &mut parent, lab[c], v, c)
        } else {
            join_regions(st, &mut parent, &roots[..nroots], v)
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
    true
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
