//! Which loops of a drawing lie inside which: the pairs of loops whose bounding boxes
//! meet, found through a grid of cells rather than by testing every pair (256,000 circles
//! make 6.5e10 pairs), then the even-odd test of each such pair; and the lists of loops
//! that messages name, summarised when long.

thread_local! {
    /// Comparisons made joining and nesting loops on this thread ([`comparisons`]).
    static COMPARISONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Counts `k` comparisons (end point distances, box overlaps, edges a point is tested
/// against).
pub(super) fn count(k: usize) {
    COMPARISONS.with(|c| c.set(c.get() + k as u64));
}

/// The comparisons this thread has made joining entities and nesting loops since it
/// started: the tests' measure of the import's cost (counted, not timed).
pub fn comparisons() -> u64 {
    COMPARISONS.with(|c| c.get())
}

/// An axis-aligned box: (lower-left, upper-right).
pub(super) type BBox = ([f64; 2], [f64; 2]);

/// The most cells a box is entered in; a box over more is tested against every box.
const MAX_CELLS_PER_BOX: usize = 16;

/// The most pairs of large boxes (those over more than [`MAX_CELLS_PER_BOX`] cells) tested
/// against every other box: beyond it the drawing is refused rather than sorted out in
/// quadratic time (a drawing of one part has one outer loop, and its holes lie inside it).
pub(super) const MAX_BIG_PAIRS: usize = 1 << 28;

/// The ordered pairs (a, b), a != b, of boxes that meet, sorted (so that the first fault
/// found is the one a test of every pair in order finds). Err(count of large boxes) when
/// there are too many large boxes to test ([`MAX_BIG_PAIRS`]).
pub(super) fn meeting_pairs(boxes: &[BBox]) -> Result<Vec<(usize, usize)>, usize> {
    let n = boxes.len();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for b in boxes {
        for k in 0..2 {
            lo[k] = lo[k].min(b.0[k]);
            hi[k] = hi[k].max(b.1[k]);
        }
    }
    let g = ((n as f64).sqrt().ceil() as usize).max(1);
    let size = [(hi[0] - lo[0]) / g as f64, (hi[1] - lo[1]) / g as f64];
    let index = |v: f64, k: usize| -> usize {
        if size[k] > 0.0 {
            (((v - lo[k]) / size[k]) as usize).min(g - 1)
        } else {
            0
        }
    };
    let mut cells: Vec<Vec<usize>> = vec![Vec::new(); g * g];
    let mut big = Vec::new();
    for (a, b) in boxes.iter().enumerate() {
        let (i0, i1) = (index(b.0[0], 0), index(b.1[0], 0));
        let (j0, j1) = (index(b.0[1], 1), index(b.1[1], 1));
        if (i1 - i0 + 1) * (j1 - j0 + 1) > MAX_CELLS_PER_BOX {
            big.push(a);
            continue;
        }
        for i in i0..=i1 {
            for j in j0..=j1 {
                cells[i * g + j].push(a);
            }
        }
    }
    if big.len().saturating_mul(n) > MAX_BIG_PAIRS {
        return Err(big.len());
    }
    let mut pairs = Vec::new();
    let mut push = |a: usize, b: usize| {
        pairs.push((a, b));
        pairs.push((b, a));
    };
    for cell in &cells {
        for (k, &a) in cell.iter().enumerate() {
            count(cell.len() - k - 1);
            for &b in &cell[k + 1..] {
                if boxes_meet(&boxes[a], &boxes[b]) {
                    push(a, b);
                }
            }
        }
    }
    let is_big = {
        let mut v = vec![false; n];
        big.iter().for_each(|&a| v[a] = true);
        v
    };
    count(big.len() * n);
    for &a in &big {
        for b in 0..n {
            // Pairs of two large boxes once, from the lower index.
            if b != a && !(is_big[b] && b < a) && boxes_meet(&boxes[a], &boxes[b]) {
                push(a, b);
            }
        }
    }
    // Two small boxes may share several cells.
    pairs.sort_unstable();
    pairs.dedup();
    Ok(pairs)
}

pub(super) fn box_within(a: &BBox, b: &BBox) -> bool {
    (0..2).all(|k| a.0[k] >= b.0[k] && a.1[k] <= b.1[k])
}

pub(super) fn boxes_meet(a: &BBox, b: &BBox) -> bool {
    (0..2).all(|k| a.0[k] <= b.1[k] && b.0[k] <= a.1[k])
}

/// The loops a message names (after their count, "64,009 loops (the 5 largest: ...)"):
/// all of them when there are at most five, else the five largest by area, largest
/// first. `items` are (name, area) in the drawing's order.
pub(super) fn summary(items: &[(String, f64)]) -> String {
    if items.len() <= 5 {
        return items
            .iter()
            .map(|i| i.0.as_str())
            .collect::<Vec<_>>()
            .join(", ");
    }
    let mut by_area: Vec<&(String, f64)> = items.iter().collect();
    by_area.sort_by(|p, q| q.1.total_cmp(&p.1));
    let names: Vec<&str> = by_area.iter().take(5).map(|i| i.0.as_str()).collect();
    format!("the 5 largest: {}", names.join(", "))
}

/// n with commas between groups of three digits.
pub(super) fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (k, ch) in s.chars().enumerate() {
        if k > 0 && (s.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

pub(super) enum Relation {
    Inside,
    Outside,
    Crossing,
}

/// Where polygon `a` lies with respect to polygon `b` (`slabs` built over `b`), by the
/// even-odd test of every vertex of `a`: all inside, all outside, or some of each (the
/// loops cross). Every vertex, not a sample: a hole's spike across the outer loop must not
/// pass as a hole.
pub(super) fn relation(a: &[[f64; 2]], b: &[[f64; 2]], slabs: &Slabs) -> Relation {
    let (mut ins, mut outs) = (0usize, 0usize);
    for q in a {
        if slabs.point_in(*q, b) {
            ins += 1;
        } else {
            outs += 1;
        }
        if ins > 0 && outs > 0 {
            return Relation::Crossing;
        }
    }
    if outs == 0 {
        Relation::Inside
    } else {
        Relation::Outside
    }
}

/// A polygon's edges by horizontal slabs, so that the even-odd test of a point looks at
/// the edges of its slab only: edge i (from vertex i - 1 to vertex i) is listed in every
/// slab its y range meets. The slabs are as many as the edges, or fewer where tall edges
/// would be listed in too many (at most about 8 listings per edge in all).
pub(super) struct Slabs {
    y0: f64,
    h: f64,
    slabs: Vec<Vec<u32>>,
}

impl Slabs {
    pub(super) fn new(poly: &[[f64; 2]]) -> Slabs {
        let n = poly.len();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in poly {
            lo = lo.min(p[1]);
            hi = hi.max(p[1]);
        }
        let span = hi - lo;
        let edge = |i: usize| (poly[(i + n - 1) % n][1], poly[i][1]);
        let tall: f64 = (0..n).map(|i| (edge(i).0 - edge(i).1).abs()).sum::<f64>();
        let count = if span > 0.0 {
            let by_height = (8.0 * n as f64 * span / (tall + span)).floor();
            (by_height.min(n as f64) as usize).max(1)
        } else {
            1
        };
        let h = if span > 0.0 { span / count as f64 } else { 1.0 };
        let mut slabs = vec![Vec::new(); count];
        let at = |y: f64| (((y - lo) / h) as usize).min(count - 1);
        for i in 0..n {
            let (a, b) = edge(i);
            for s in &mut slabs[at(a.min(b))..=at(a.max(b))] {
                s.push(i as u32);
            }
        }
        Slabs { y0: lo, h, slabs }
    }

    /// The even-odd test of p against `poly` (the polygon these slabs were built over),
    /// with the plain loop's arithmetic over the edges that can straddle p's y.
    pub(super) fn point_in(&self, p: [f64; 2], poly: &[[f64; 2]]) -> bool {
        let n = poly.len();
        let k = (p[1] - self.y0) / self.h;
        if !(k >= 0.0 && k < self.slabs.len() as f64 + 1.0) {
            return false;
        }
        let mut inside = false;
        let slab = &self.slabs[(k as usize).min(self.slabs.len() - 1)];
        count(slab.len());
        for &i in slab {
            let i = i as usize;
            let (a, b) = (poly[i], poly[(i + n - 1) % n]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_those_of_every_pair_tested() {
        // A column, a row, nested boxes and a large one over all.
        let mut boxes: Vec<BBox> = (0..40)
            .map(|k| ([0.0, k as f64], [0.5, k as f64 + 0.5]))
            .collect();
        boxes.extend((0..40).map(|k| ([k as f64, 3.2], [k as f64 + 1.5, 3.4])));
        boxes.push(([-1.0, -1.0], [50.0, 50.0]));
        boxes.push(([10.0, 10.0], [12.0, 12.0]));
        boxes.push(([10.5, 10.5], [11.0, 11.0]));
        let all: Vec<(usize, usize)> = (0..boxes.len())
            .flat_map(|a| (0..boxes.len()).map(move |b| (a, b)))
            .filter(|&(a, b)| a != b && boxes_meet(&boxes[a], &boxes[b]))
            .collect();
        assert_eq!(meeting_pairs(&boxes).unwrap(), all);
    }

    #[test]
    fn long_lists_are_summarised() {
        let items: Vec<(String, f64)> = (0..64_009).map(|k| (format!("c{k}"), k as f64)).collect();
        assert_eq!(
            summary(&items),
            "the 5 largest: c64008, c64007, c64006, c64005, c64004"
        );
        assert_eq!(summary(&items[..2]), "c0, c1");
        assert_eq!(thousands(1_000_000), "1,000,000");
    }
}
