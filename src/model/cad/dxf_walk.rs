//! The walk over a DXF drawing's model space that turns entities into pieces, expanding
//! INSERTs: a block's entities are placed by the insert's base point, scale (negative:
//! mirrored), rotation, column and row array and extrusion, nested blocks inside
//! blocks, each piece named after its entity and the INSERTs it came through. A block's
//! entities on layer 0 take the INSERT's layer (as CAD programs draw them), so `--layer`
//! selects what is seen on that layer. HATCH boundaries are kept aside and used only
//! when nothing else is drawn.

use std::collections::{BTreeMap, HashMap};

use ::dxf::entities::{Entity, EntityType, Insert};
use ::dxf::Block;

use super::dxf_entities::{entity_segs, facing, kind};
use super::dxf_raw::Raw;
use super::flatten::{Affine, Piece};

/// INSERTs nested deeper than this are refused (a block that inserts itself, directly or
/// through others, is refused by name before this).
const MAX_DEPTH: usize = 64;

/// The most entities the expansion of a drawing's INSERTs may give (each a piece of
/// about 1 KB): a 1000 x 1000 array of a block is refused rather than exhausting memory.
pub const MAX_EXPANDED: usize = 2_000_000;

/// Where a piece is: the placement from its block to the world, its layer, its name's
/// suffix ("in block ... (INSERT handle ...)"), and the handles of its INSERTs.
#[derive(Clone)]
struct Place {
    xf: Affine,
    identity: bool,
    layer: Option<String>,
    suffix: String,
    inserts: Vec<String>,
}

pub(crate) struct Walk<'a> {
    blocks: HashMap<String, &'a Block>,
    raw: &'a Raw,
    layer: Option<&'a str>,
    pieces: Vec<Piece>,
    hatch_pieces: Vec<Piece>,
    hatch_faults: Vec<String>,
    ignored: BTreeMap<String, usize>,
    layers: BTreeMap<String, usize>,
    stack: Vec<String>,
    expanded: usize,
}

impl<'a> Walk<'a> {
    pub fn new(d: &'a ::dxf::Drawing, raw: &'a Raw, layer: Option<&'a str>) -> Walk<'a> {
        // Block names are case-insensitive in DXF.
        let blocks = d
            .blocks()
            .map(|b| (b.name.to_ascii_uppercase(), b))
            .collect();
        Walk {
            blocks,
            raw,
            layer,
            pieces: Vec::new(),
            hatch_pieces: Vec::new(),
            hatch_faults: Vec::new(),
            ignored: BTreeMap::new(),
            layers: BTreeMap::new(),
            stack: Vec::new(),
            expanded: 0,
        }
    }

    /// Walks the drawing's model-space entities.
    pub fn model_space(&mut self, d: &'a ::dxf::Drawing) -> Result<(), String> {
        let top = Place {
            xf: Affine::IDENTITY,
            identity: true,
            layer: None,
            suffix: String::new(),
            inserts: Vec::new(),
        };
        let entities: Vec<&Entity> = d
            .entities()
            .filter(|e| !e.common.is_in_paper_space)
            .collect();
        self.entities(&entities, &top, None)
    }

    /// The pieces (HATCH boundaries when nothing else is drawn) and the warnings: the
    /// ignored entity types, counted, whatever the import does with the pieces next.
    pub fn finish(
        mut self,
        layer: Option<&str>,
        mut warnings: Vec<String>,
    ) -> Result<(Vec<Piece>, Vec<String>), String> {
        if let Some(l) = layer {
            if !self.layers.contains_key(l) {
                let names: Vec<&str> = self.layers.keys().map(String::as_str).collect();
                return Err(format!(
                    "no entity on layer '{l}' (the layers with entities: {})",
                    names.join(", ")
                ));
            }
        }
        let pieces = if self.pieces.is_empty() && !self.hatch_pieces.is_empty() {
            if let Some(f) = self.hatch_faults.first() {
                return Err(f.clone());
            }
            let n = self.ignored.remove("HATCH").unwrap_or(0);
            warnings.push(format!(
                "the outline is read from the boundary paths of {n} HATCH entit{} (the drawing has no lines, arcs, polylines or splines)",
                if n == 1 { "y" } else { "ies" }
            ));
            std::mem::take(&mut self.hatch_pieces)
        } else {
            std::mem::take(&mut self.pieces)
        };
        if !self.ignored.is_empty() {
            let list: Vec<String> = self
                .ignored
                .iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect();
            warnings.push(format!(
                "entities that are not outlines were ignored: {}",
                list.join(", ")
            ));
        }
        Ok((pieces, warnings))
    }

    fn entities(
        &mut self,
        entities: &[&'a Entity],
        place: &Place,
        block: Option<&str>,
    ) -> Result<(), String> {
        // What the crate read here, by type: the scan's counts beyond these are entities
        // it skipped.
        let mut read: BTreeMap<String, usize> = BTreeMap::new();
        for e in entities {
            *read.entry(kind(&e.specific)).or_default() += 1;
        }
        for (index, e) in entities.iter().enumerate() {
            let own = &e.common.layer;
            // Layer 0 inside a block takes the INSERT's layer.
            let layer = match &place.layer {
                Some(l) if own == "0" => l.clone(),
                _ => own.clone(),
            };
            let k = kind(&e.specific);
            let handle = e.common.handle.as_string();
            let name = if e.common.handle.0 == 0 {
                format!("{k} (entity {index}, no handle)")
            } else {
                format!("{k} (handle {handle})")
            };
            if let EntityType::Insert(ins) = &e.specific {
                let named = format!("{name}{}", place.suffix);
                self.insert(ins, &named, &handle, &layer, place)?;
                continue;
            }
            *self.layers.entry(layer.clone()).or_default() += 1;
            if self.layer.is_some_and(|l| l != layer) {
                continue;
            }
            let entity = format!("{name}{}", place.suffix);
            match entity_segs(&e.specific, &entity)? {
                Some(segs) if !segs.is_empty() => {
                    let segs = if place.identity {
                        segs
                    } else {
                        segs.iter().map(|s| s.mapped(&place.xf)).collect()
                    };
                    let mut ids = vec![handle];
                    ids.extend(place.inserts.iter().cloned());
                    self.pieces.push(Piece {
                        entity,
                        segs,
                        ids,
                        layer,
                    });
                }
                Some(_) => {}
                None => *self.ignored.entry(k).or_default() += 1,
            }
        }
        self.raw_items(block, place, &read);
        Ok(())
    }

    /// The entities of `block` (None: model space) that the `dxf` crate did not read
    /// (the scan's count beyond `read`): counted, and HATCH boundaries kept aside.
    fn raw_items(&mut self, block: Option<&str>, place: &Place, read: &BTreeMap<String, usize>) {
        let key = block.map(str::to_string);
        if let Some(counts) = self.raw.counts.get(&key) {
            for (k, &n) in counts {
                let skipped = n.saturating_sub(read.get(k).copied().unwrap_or(0));
                if skipped > 0 {
                    *self.ignored.entry(k.clone()).or_default() += skipped;
                }
            }
        }
        for h in self.raw.hatches.get(&key).into_iter().flatten() {
            let layer = match &place.layer {
                Some(l) if h.layer == "0" => l.clone(),
                _ => h.layer.clone(),
            };
            *self.layers.entry(layer.clone()).or_default() += 1;
            if self.layer.is_some_and(|l| l != layer) {
                continue;
            }
            let name = if h.handle.is_empty() {
                "HATCH (no handle)".to_string()
            } else {
                format!("HATCH (handle {})", h.handle)
            };
            if let Some(f) = &h.fault {
                self.hatch_faults.push(format!("{f}{}", place.suffix));
                continue;
            }
            let many = h.paths.len() > 1;
            for (k, path) in h.paths.iter().enumerate() {
                let entity = if many {
                    format!("{name} boundary path {}{}", k + 1, place.suffix)
                } else {
                    format!("{name} boundary{}", place.suffix)
                };
                let mut ids = vec![h.handle.clone()];
                ids.extend(place.inserts.iter().cloned());
                // The edges of a boundary path are not always in order: each is its own
                // piece, joined by its end points as separate entities are.
                for seg in path {
                    self.hatch_pieces.push(Piece {
                        entity: entity.clone(),
                        segs: vec![seg.mapped(&place.xf)],
                        ids: ids.clone(),
                        layer: layer.clone(),
                    });
                }
            }
        }
    }

    /// Expands one INSERT (every copy of its array) into pieces.
    fn insert(
        &mut self,
        ins: &Insert,
        name: &str,
        handle: &str,
        layer: &str,
        place: &Place,
    ) -> Result<(), String> {
        let key = ins.name.to_ascii_uppercase();
        let Some(block) = self.blocks.get(&key).copied() else {
            return Err(format!(
                "{name} refers to block '{}', which the drawing does not define",
                ins.name
            ));
        };
        if self.stack.contains(&key) {
            return Err(format!(
                "{name} inserts block '{}' inside itself (through {}): a block cannot contain itself",
                ins.name,
                self.stack.join(" > ")
            ));
        }
        if self.stack.len() >= MAX_DEPTH {
            return Err(format!("{name} nests blocks more than {MAX_DEPTH} deep"));
        }
        let s = facing(&ins.extrusion_direction, name)?;
        let (sx, sy) = (ins.x_scale_factor, ins.y_scale_factor);
        let (loc, base) = (
            [ins.location.x, ins.location.y],
            [block.base_point.x, block.base_point.y],
        );
        let (cs, rs) = (ins.column_spacing, ins.row_spacing);
        let all = [
            sx,
            sy,
            ins.rotation,
            loc[0],
            loc[1],
            base[0],
            base[1],
            cs,
            rs,
        ];
        if all.iter().any(|v| !v.is_finite()) || sx == 0.0 || sy == 0.0 {
            return Err(format!(
                "{name} has a scale, rotation, location or spacing that is zero or not a finite number (scale {sx}, {sy})"
            ));
        }
        let (cols, rows) = (
            usize::try_from(ins.column_count).unwrap_or(1).max(1),
            usize::try_from(ins.row_count).unwrap_or(1).max(1),
        );
        let copies = cols * rows;
        let per_copy = count_leaves(block, &self.blocks, 0);
        if self.expanded + copies.saturating_mul(per_copy) > MAX_EXPANDED {
            return Err(format!(
                "{name} expands to more than {} entities ({cols} x {rows} copies of block '{}'), more than an outline is made of",
                super::nesting::thousands(MAX_EXPANDED),
                ins.name
            ));
        }
        let (c, sn) = cos_sin_deg(ins.rotation);
        let entities: Vec<&Entity> = block.entities.iter().collect();
        self.stack.push(key);
        for r in 0..rows {
            for col in 0..cols {
                let off = [col as f64 * cs, r as f64 * rs];
                let local = copy_map((c, sn), (sx, sy), base, loc, off, s);
                let at = if copies > 1 {
                    format!(", row {} column {}", r + 1, col + 1)
                } else {
                    String::new()
                };
                let mut inserts = place.inserts.clone();
                inserts.push(handle.to_string());
                let inner = Place {
                    xf: place.xf.then_inner(&local),
                    identity: false,
                    layer: Some(layer.to_string()),
                    suffix: format!(" in block '{}' ({name}{at})", block.name),
                    inserts,
                };
                self.expanded += per_copy;
                self.entities(&entities, &inner, Some(&block.name))?;
            }
        }
        self.stack.pop();
        Ok(())
    }
}

/// The map of one copy of an INSERT's array from its block to the INSERT's container:
/// in object coordinates p -> R S (p - base) + loc + R off (the array offset `off` is
/// along the rotated axes, not scaled), then x mirrored when the INSERT faces -Z (`s`).
fn copy_map(
    (c, sn): (f64, f64),
    (sx, sy): (f64, f64),
    base: [f64; 2],
    loc: [f64; 2],
    off: [f64; 2],
    s: f64,
) -> Affine {
    let t = [
        loc[0] + c * off[0] - sn * off[1],
        loc[1] + sn * off[0] + c * off[1],
    ];
    let m = [[c * sx, -sn * sy], [sn * sx, c * sy]];
    let local = Affine {
        m,
        t: [
            t[0] - (m[0][0] * base[0] + m[0][1] * base[1]),
            t[1] - (m[1][0] * base[0] + m[1][1] * base[1]),
        ],
    };
    if s < 0.0 {
        Affine {
            m: [[-local.m[0][0], -local.m[0][1]], local.m[1]],
            t: [-local.t[0], local.t[1]],
        }
    } else {
        local
    }
}

/// The entities one copy of `block` expands to (capped, and bounded in depth so that a
/// block inserting itself counts as large instead of looping; the walk names it).
fn count_leaves(block: &Block, blocks: &HashMap<String, &Block>, depth: usize) -> usize {
    if depth > MAX_DEPTH {
        return MAX_EXPANDED;
    }
    let mut n: usize = 0;
    for e in &block.entities {
        n = n.saturating_add(match &e.specific {
            EntityType::Insert(i) => {
                let copies = (i.column_count.max(1) as usize) * (i.row_count.max(1) as usize);
                match blocks.get(&i.name.to_ascii_uppercase()) {
                    Some(b) => copies.saturating_mul(count_leaves(b, blocks, depth + 1)),
                    None => 1,
                }
            }
            _ => 1,
        });
        if n > MAX_EXPANDED {
            return n;
        }
    }
    n.max(1)
}

/// cos and sin of an angle in degrees, exact at multiples of 90 (so that a block turned
/// by a right angle lands on the same coordinates as the same outline drawn turned).
fn cos_sin_deg(a: f64) -> (f64, f64) {
    let r = a.rem_euclid(360.0);
    if r == 0.0 {
        (1.0, 0.0)
    } else if r == 90.0 {
        (0.0, 1.0)
    } else if r == 180.0 {
        (-1.0, 0.0)
    } else if r == 270.0 {
        (0.0, -1.0)
    } else {
        let (s, c) = r.to_radians().sin_cos();
        (c, s)
    }
}
