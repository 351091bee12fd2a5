//! A drawing's loops sorted into outer loops and their holes, and the choice among outer
//! loops: the one outer loop of a part drawing, the one `--loop` names on a sheet of
//! parts, or every one of them (`import --all`, a manifest's `loops = "all"`).

use super::cleanup;
use super::flatten::Piece;
use super::join::{join_loops, Loop};
use super::nesting::{self, box_within, relation, Relation, Slabs};
use super::outline::{
    extent, short, signed_area, Drawing, LoopChoice, Outline, DEFAULT_CHORD_TOL, JOIN_TOL,
};
use crate::geometry::bbox;

type Res<T> = std::result::Result<T, String>;

/// The loops of a drawing, classified.
pub(crate) struct Sheet {
    pieces: Vec<Piece>,
    loops: Vec<Loop>,
    /// Each loop flattened at the classification tolerance.
    polys: Vec<Vec<[f64; 2]>>,
    /// The outer loops, in the order of their first entity in the drawing.
    pub outer: Vec<usize>,
    /// inside[a]: the loops that contain loop a.
    inside: Vec<Vec<usize>>,
    units: String,
    /// The drawing's notes and those of the clean-up.
    warnings: Vec<String>,
}

impl Sheet {
    /// Cleans the pieces (duplicates, overlaps, gaps), joins them into loops and sorts the
    /// loops into outer loops and holes.
    pub fn new(drawing: Drawing, chord_tol: Option<f64>) -> Res<Sheet> {
        let Drawing {
            mut pieces,
            units,
            mut warnings,
        } = drawing;
        if pieces.is_empty() {
            return Err(
                "no outline in the drawing (no line, arc, circle, polyline, spline or path)".into(),
            );
        }
        // A reader hands over finite points (each names its own fault); a curve computed
        // from finite numbers that is not (an overflowing radius) is named here rather
        // than failing to join its neighbours.
        if let Some(p) = pieces.iter().find(|p| {
            let mut ok = true;
            p.for_each_control_point(|q| ok &= q[0].is_finite() && q[1].is_finite());
            !ok
        }) {
            return Err(format!(
                "{} has a non-finite point (a coordinate, angle or radius out of range)",
                p.entity
            ));
        }
        let size = extent(&pieces);
        if !(size.is_finite() && size > 0.0) {
            return Err(format!(
                "the drawing's extent {size:e} is not a positive finite length"
            ));
        }
        let join = JOIN_TOL * size;
        if let Some(w) = cleanup::clean(&mut pieces, join) {
            warnings.push(w);
        }
        // Gaps the polygon could not show: below the chord tolerance (by default that of
        // the whole drawing's extent).
        let gap_tol = chord_tol.unwrap_or(DEFAULT_CHORD_TOL * size);
        let (loops, gaps) = join_loops(&pieces, join, gap_tol)?;
        if gaps.count > 0 {
            warnings.push(format!(
                "{} gap{} of up to {} between entity ends closed (below the chord tolerance {})",
                nesting::thousands(gaps.count),
                if gaps.count == 1 { "" } else { "s" },
                short(gaps.widest),
                short(gap_tol)
            ));
        }
        // Classify on polygons flattened at the default tolerance of the whole drawing:
        // fine enough that loops a tolerance apart are told apart.
        let coarse_tol = chord_tol
            .unwrap_or(DEFAULT_CHORD_TOL * size)
            .max(1e-6 * size);
        let polys = loops
            .iter()
            .map(|l| l.flatten(&pieces, coarse_tol).map(|(p, _)| p))
            .collect::<Res<Vec<_>>>()?;
        for (l, p) in loops.iter().zip(&polys) {
            if p.len() < 3 {
                return Err(format!(
                    "{} closes on itself with zero area",
                    l.name(&pieces)
                ));
            }
        }
        let inside = nest(&pieces, &loops, &polys)?;
        let mut outer: Vec<usize> = (0..loops.len()).filter(|&a| inside[a].is_empty()).collect();
        outer.sort_by_key(|&a| loops[a].parts.iter().map(|p| p.0).min());
        if outer.is_empty() {
            return Err("no outer loop (every loop lies inside another)".into());
        }
        let sheet = Sheet {
            pieces,
            loops,
            polys,
            outer,
            inside,
            units,
            warnings,
        };
        sheet.check_islands()?;
        Ok(sheet)
    }

    fn name(&self, k: usize) -> String {
        self.loops[k].name(&self.pieces)
    }

    fn named(&self, ks: &[usize]) -> String {
        let items: Vec<(String, f64)> = ks
            .iter()
            .map(|&k| (self.name(k), signed_area(&self.polys[k]).abs()))
            .collect();
        nesting::summary(&items)
    }

    /// Refuses a loop inside a hole (inside two loops): not part of one outline.
    fn check_islands(&self) -> Res<()> {
        for (a, ins) in self.inside.iter().enumerate() {
            if ins.len() > 1 {
                // The outermost container is the part; the other the hole.
                let o = *ins
                    .iter()
                    .find(|&&b| self.inside[b].is_empty())
                    .unwrap_or(&ins[0]);
                let hole = ins.iter().copied().find(|&b| b != o).unwrap_or(ins[0]);
                return Err(format!(
                    "{} lies inside the hole {} of the outer loop {}: an island in a hole is not part of one outline",
                    self.name(a),
                    self.name(hole),
                    self.name(o)
                ));
            }
        }
        Ok(())
    }

    /// The outer loop `choice` names; without a choice, the only one.
    pub fn choose(&self, choice: Option<&LoopChoice>) -> Res<usize> {
        let n = self.outer.len();
        let list = || {
            let items: Vec<String> = self
                .outer
                .iter()
                .enumerate()
                .take(8)
                .map(|(i, &k)| format!("{} {}", i + 1, self.name(k)))
                .collect();
            let more = if n > 8 {
                format!(", and {} more", n - 8)
            } else {
                String::new()
            };
            format!("{}{more}", items.join(", "))
        };
        match choice {
            None if n == 1 => Ok(self.outer[0]),
            None => Err(format!(
                "{} disjoint outer loops ({}); a part is one outline: pick one with --loop largest, --loop N or --loop HANDLE, or import each with import --all",
                nesting::thousands(n),
                self.named(&self.outer)
            )),
            Some(LoopChoice::Largest) => Ok(*self
                .outer
                .iter()
                .max_by(|&&a, &&b| {
                    signed_area(&self.polys[a])
                        .abs()
                        .total_cmp(&signed_area(&self.polys[b]).abs())
                        // The first of equal ones.
                        .then(b.cmp(&a))
                })
                .expect("at least one outer loop")),
            Some(LoopChoice::Index(i)) => {
                if (1..=n).contains(i) {
                    Ok(self.outer[i - 1])
                } else {
                    Err(format!(
                        "loop {i} does not exist: the drawing has {n} outer loop{} ({})",
                        if n == 1 { "" } else { "s" },
                        list()
                    ))
                }
            }
            Some(LoopChoice::Named(id)) => {
                let hits: Vec<usize> = self
                    .outer
                    .iter()
                    .copied()
                    .filter(|&k| {
                        self.loops[k].parts.iter().any(|&(i, _)| {
                            self.pieces[i].ids.iter().any(|h| h.eq_ignore_ascii_case(id))
                        })
                    })
                    .collect();
                match hits.as_slice() {
                    [k] => Ok(*k),
                    [] => Err(format!(
                        "no outer loop has an entity with handle or id '{id}' (the outer loops: {})",
                        list()
                    )),
                    more => Err(format!(
                        "{} outer loops have an entity with handle '{id}' (an INSERT's copies): pick one by its number with --loop N ({})",
                        more.len(),
                        list()
                    )),
                }
            }
        }
    }

    /// A short label for outer loop k, for file names: its layer when every outer loop
    /// has a layer of its own (other than 0), else the handle or id of its top-level
    /// entity when those are distinct, else its number.
    pub fn labels(&self) -> Vec<String> {
        let first = |k: usize| {
            let i = self.loops[k].parts.iter().map(|p| p.0).min().unwrap_or(0);
            &self.pieces[i]
        };
        let distinct = |v: &[String]| {
            let mut s = v.to_vec();
            s.sort();
            s.dedup();
            s.len() == v.len() && v.iter().all(|x| !x.is_empty())
        };
        let layers: Vec<String> = self.outer.iter().map(|&k| first(k).layer.clone()).collect();
        if distinct(&layers) && layers.iter().all(|l| l != "0") {
            return layers;
        }
        let ids: Vec<String> = self
            .outer
            .iter()
            .map(|&k| first(k).ids.last().cloned().unwrap_or_default())
            .collect();
        if distinct(&ids) {
            return ids;
        }
        (1..=self.outer.len()).map(|i| i.to_string()).collect()
    }

    /// Outer loop `o` flattened within the chord tolerance (by default
    /// [`DEFAULT_CHORD_TOL`] of its own diameter), counter-clockwise, with its holes and
    /// the notes.
    pub fn outline(&self, o: usize, name: String, chord_tol: Option<f64>) -> Res<Outline> {
        let holes: Vec<usize> = (0..self.loops.len())
            .filter(|&a| self.inside[a] == [o])
            .collect();
        let tol = match chord_tol {
            Some(t) => t,
            None => DEFAULT_CHORD_TOL * crate::model::polygon::diameter(&self.polys[o]),
        };
        let (mut vertices, mut edges) = self.loops[o].flatten(&self.pieces, tol)?;
        if vertices.len() < 3 {
            return Err(format!("{} has zero area", self.name(o)));
        }
        if signed_area(&vertices) < 0.0 {
            vertices.reverse();
            // Keep the loop's first point first.
            vertices.rotate_right(1);
            // The new edge k is the old edge n - 1 - k reversed.
            edges.reverse();
        }
        let mut warnings = self.warnings.clone();
        if !holes.is_empty() {
            warnings.push(format!(
                "{} inner loop{} ignored (holes; the fingers touch only the outside): {}",
                nesting::thousands(holes.len()),
                if holes.len() == 1 { "" } else { "s" },
                self.named(&holes)
            ));
        }
        let others = self.outer.len() - 1;
        if others > 0 {
            warnings.push(format!(
                "{} other outer loop{} of the drawing not used",
                nesting::thousands(others),
                if others == 1 { "" } else { "s" }
            ));
        }
        let sources = self.loops[o]
            .parts
            .iter()
            .map(|&(i, _)| self.pieces[i].entity.clone())
            .collect();
        Ok(Outline {
            name,
            units: self.units.clone(),
            vertices,
            entity: self.name(o),
            chord_tol: tol,
            ignored: holes.iter().map(|&h| self.name(h)).collect(),
            warnings,
            sources,
            edge_source: edges,
        })
    }
}

/// inside[a] = the loops that contain loop a; crossing loops are refused.
fn nest(pieces: &[Piece], loops: &[Loop], polys: &[Vec<[f64; 2]>]) -> Res<Vec<Vec<usize>>> {
    let n = loops.len();
    let boxes: Vec<_> = polys.iter().map(|p| bbox(p)).collect();
    let pairs = nesting::meeting_pairs(&boxes).map_err(|big| {
        format!(
            "{} loops of {} have bounding boxes across much of the drawing: more than a drawing of one part holds (one outer loop, its holes inside it)",
            nesting::thousands(big),
            nesting::thousands(n)
        )
    })?;
    let mut inside: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut slabs: Vec<Option<Slabs>> = (0..n).map(|_| None).collect();
    for (a, b) in pairs {
        let sb = slabs[b].get_or_insert_with(|| Slabs::new(&polys[b]));
        match relation(&polys[a], &polys[b], sb) {
            Relation::Inside if box_within(&boxes[a], &boxes[b]) => inside[a].push(b),
            Relation::Inside | Relation::Crossing => {
                let (a, b) = (a.min(b), a.max(b));
                return Err(format!(
                    "{} and {} cross or overlap: the loops of a drawing must be disjoint or nested",
                    loops[a].name(pieces),
                    loops[b].name(pieces)
                ));
            }
            Relation::Outside => {}
        }
    }
    Ok(inside)
}
