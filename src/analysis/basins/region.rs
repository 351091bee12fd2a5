//! Regions of the grid under a level: the component of a basin's funnel or cage as read on
//! the surface (the analysis's funnel check and `verify`'s starts).

use std::collections::VecDeque;

use crate::eval::Surface;

/// Cells a flood fill visits between two polls of the stop flag (some milliseconds).
pub(crate) const POLL_CELLS: usize = 1 << 16;

/// The cells (i, j) of the 8-connected component of {G < level} that holds `seed`
/// (theta wraps, x does not). Empty when the seed cell itself is not below the level.
/// Under a stop asked for ([`crate::cancel`]) the cells found so far; the caller reports
/// the interruption.
pub fn component(surface: &Surface, seed: (usize, usize), level: f64) -> Vec<(usize, usize)> {
    let ax = &surface.axes;
    let (nx, nt) = (ax.nx(), ax.ntheta());
    let below = |i: usize, j: usize| (surface.get(i, j) as f64) < level;
    if seed.0 >= nx || seed.1 >= nt || !below(seed.0, seed.1) {
        return vec![];
    }
    let mut seen = vec![false; nx * nt];
    let mut out = vec![];
    let mut queue = VecDeque::from([seed]);
    seen[seed.1 * nx + seed.0] = true;
    let stop = crate::cancel::current();
    while let Some((i, j)) = queue.pop_front() {
        if out.len().is_multiple_of(POLL_CELLS) && stop.stopped() {
            break;
        }
        out.push((i, j));
        for dj in [nt - 1, 0, 1] {
            for di in [-1i64, 0, 1] {
                let ii = i as i64 + di;
                if ii < 0 || ii >= nx as i64 || (di == 0 && dj == 0) {
                    continue;
                }
                let (ii, jj) = (ii as usize, (j + dj) % nt);
                if !seen[jj * nx + ii] && below(ii, jj) {
                    seen[jj * nx + ii] = true;
                    queue.push_back((ii, jj));
                }
            }
        }
    }
    out.sort_unstable_by_key(|&(i, j)| (j, i));
    out
}
