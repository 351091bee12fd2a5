// formcage: the attractive function G(x, theta) on the GPU, the twin of src/eval/cpu.rs.
//
// One invocation evaluates one cell (column i, row r of the tile). Per finger it finds the
// slab of that row holding i by binary search (narrowed to the slabs between those of the
// workgroup's first and last cells, which eight invocations find first), evaluates the
// slab's primitives (max for the upper-plate fingers 0 and 1, min for the lower-plate
// fingers 2 and 3) with `prim_value` and `finger_height`, and joins the four heights with
// `combine`: the same steps under the same names and with the same f32 formulas as the
// CPU path. No sine or cosine is taken here: the host builds the row profiles in f64
// (src/eval/profile.rs).
//
// WGSL lets an implementation assume that no infinity or NaN occurs, so this shader never
// computes with infinities: a finger that misses is a `hit = false` flag, and an escape
// cell is written as the bit pattern of +inf into a u32 view of the output.

// Keep in sync with src/eval/params.rs: PRIM_LINE, PRIM_ARC_UP, PRIM_ARC_DOWN.
const PRIM_LINE: u32 = 0u;
const PRIM_ARC_UP: u32 = 1u;
const PRIM_ARC_DOWN: u32 = 2u;
// Keep in sync with src/eval/params.rs: FLAG_HAS_D_MAX.
const FLAG_HAS_D_MAX: u32 = 1u;

// The bit patterns of f32 +inf and of a quiet NaN (an unknown primitive kind).
const POS_INF_BITS: u32 = 0x7f800000u;
const NAN_BITS: u32 = 0x7fc00000u;

// Keep in sync with src/eval/params.rs `EvalParams` (field order, types, meaning).
struct EvalParams {
    // Cells per row.
    nx: u32,
    // Rows in this dispatch (a tile holds a band of whole rows).
    rows: u32,
    // Row r of the tile reads the slab offsets of profile row row0 + r.
    row0: u32,
    // FLAG_* bits.
    flags: u32,
    // The x spacing.
    dx: f32,
    // The stroke: G is never below d_min; above d_max is escape (when flagged).
    d_min: f32,
    d_max: f32,
    _pad: u32,
}

// Keep in sync with src/eval/params.rs `Slab`.
struct Slab {
    start: u32,
    end: u32,
    prim_start: u32,
    prim_count: u32,
}

// Keep in sync with src/eval/params.rs `Prim`.
struct Prim {
    kind: u32,
    a: f32,
    b: f32,
    c: f32,
}

// A finger's height at a cell; hit = false where the finger misses the part (the CPU's
// -inf for an upper finger, +inf for a lower one).
struct Height {
    value: f32,
    hit: bool,
}

@group(0) @binding(0) var<uniform> params: EvalParams;
// Profile row q, finger k owns slabs[offsets[4 q + k] .. offsets[4 q + k + 1]].
@group(0) @binding(1) var<storage, read> offsets: array<u32>;
@group(0) @binding(2) var<storage, read> slabs: array<Slab>;
@group(0) @binding(3) var<storage, read> prims: array<Prim>;
// The tile's cells, row-major (rows, nx), as f32 bit patterns.
@group(0) @binding(4) var<storage, read_write> out_bits: array<u32>;

const WORKGROUP: u32 = 256u;

// Per finger k: bounds[k] is the slab of the workgroup's first cell, bounds[4 + k] that
// of its last cell.
var<workgroup> bounds: array<u32, 8>;

// Value of one primitive at cell i of a slab (cpu.rs `prim_value`).
fn prim_value(p: Prim, slab: Slab, i: u32, dx: f32) -> f32 {
    let s = f32(i - slab.start);
    if p.kind == PRIM_LINE {
        return p.a + p.b * s;
    }
    let t = f32(slab.end - 1u - i);
    let h = sqrt(max((p.b + s * dx) * (p.c + t * dx), 0.0));
    if p.kind == PRIM_ARC_UP {
        return p.a + h;
    }
    if p.kind == PRIM_ARC_DOWN {
        return p.a - h;
    }
    return bitcast<f32>(NAN_BITS);
}

// Index of the slab holding cell i among slabs[lo..hi) (sorted by start, contiguous):
// the last one with start <= i.
fn slab_index(lo0: u32, hi0: u32, i: u32) -> u32 {
    var lo = lo0;
    var hi = hi0;
    while hi - lo > 1u {
        let mid = lo + (hi - lo) / 2u;
        if slabs[mid].start <= i {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

// The slab of profile row q, finger k that holds cell i, searched among the slabs that
// hold the workgroup's first and last cells (`bounds`, found once per workgroup): a row's
// slabs are sorted by start, contiguous, and cover 0..nx, so cell i's slab lies between.
fn find_slab(k: u32, i: u32) -> Slab {
    return slabs[slab_index(bounds[k], bounds[4u + k] + 1u, i)];
}

// Height seen by finger k (0, 1: upper plate, max of its primitives; 2, 3: lower plate,
// min) at cell i of `slab` (cpu.rs `finger_height`).
fn finger_height(k: u32, slab: Slab, i: u32, dx: f32) -> Height {
    if slab.prim_count == 0u {
        return Height(0.0, false);
    }
    var m = prim_value(prims[slab.prim_start], slab, i, dx);
    for (var n = 1u; n < slab.prim_count; n++) {
        let v = prim_value(prims[slab.prim_start + n], slab, i, dx);
        if k < 2u {
            m = max(m, v);
        } else {
            m = min(m, v);
        }
    }
    return Height(m, true);
}

// G from the four heights (docs/model.md section 2; cpu.rs `combine`), as f32 bits.
fn combine(t1: Height, t2: Height, b3: Height, b4: Height) -> u32 {
    if !(t1.hit || t2.hit) || !(b3.hit || b4.hit) {
        return POS_INF_BITS;
    }
    var upper = t1.value;
    if !t1.hit {
        upper = t2.value;
    } else if t2.hit {
        upper = max(t1.value, t2.value);
    }
    var lower = b3.value;
    if !b3.hit {
        lower = b4.value;
    } else if b4.hit {
        lower = min(b3.value, b4.value);
    }
    let g = upper - lower;
    if (params.flags & FLAG_HAS_D_MAX) != 0u && g > params.d_max {
        return POS_INF_BITS;
    }
    return bitcast<u32>(max(g, params.d_min));
}

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    // The dispatch is (groups per row x rows) workgroups folded into two dimensions to
    // stay under the 65535-per-dimension limit. r and i0 are uniform in the workgroup.
    let per_row = (params.nx + WORKGROUP - 1u) / WORKGROUP;
    let group = wg.x + wg.y * nwg.x;
    let r = group / per_row;
    let i0 = (group - r * per_row) * WORKGROUP;
    let q = params.row0 + r;
    if lid < 8u && r < params.rows {
        let k = lid & 3u;
        var edge = i0;
        if lid >= 4u {
            edge = min(i0 + WORKGROUP - 1u, params.nx - 1u);
        }
        bounds[lid] = slab_index(offsets[4u * q + k], offsets[4u * q + k + 1u], edge);
    }
    workgroupBarrier();
    let i = i0 + lid;
    if r >= params.rows || i >= params.nx {
        return;
    }
    let dx = params.dx;
    let t1 = finger_height(0u, find_slab(0u, i), i, dx);
    let t2 = finger_height(1u, find_slab(1u, i), i, dx);
    let b3 = finger_height(2u, find_slab(2u, i), i, dx);
    let b4 = finger_height(3u, find_slab(3u, i), i, dx);
    out_bits[r * params.nx + i] = combine(t1, t2, b3, b4);
}
