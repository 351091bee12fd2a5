//! The plain sweep, cell by cell in order of G with one union-find over all cells: slow on
//! large grids, but simple enough to trust, so the fast [`sweep`](fn@super::sweep) is
//! tested against it (tests/it/analysis_sweep_fast.rs) and falls back to it on grids too
//! large for its tagged pointers.

use super::{find, join_regions, key, new_region, rows_around, State, Sweep, ROOT, UNSET};
use crate::eval::Surface;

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

/// The sweep cell by cell, in one union-find over all cells: the plain form of
/// [`sweep`](fn@super::sweep), kept as its oracle (it gives the same result, slower on
/// large grids).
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

    let order = interior_order(data, nx, nt);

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
        let root = if nroots == 0 {
            new_region(&mut st, &mut parent, c as u32, v, c)
        } else {
            let root = join_regions(&mut st, &mut parent, &roots[..nroots], v);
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

/// The interior, finite cells in order of G (ties by cell index), as (key << 32 | cell).
fn interior_order(data: &[f32], nx: usize, nt: usize) -> Vec<u64> {
    let n = nx * nt;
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
    order
}
