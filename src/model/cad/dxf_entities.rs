//! DXF entities as pieces' segments (through the `dxf` crate): LWPOLYLINE and POLYLINE
//! with bulges, LINE, ARC, CIRCLE, ELLIPSE and SPLINE. Entities are seen from +Z: those
//! whose extrusion direction is -Z (mirrored object coordinates) are mirrored back, any
//! other tilt is refused. Shared by the walk of the parsed drawing ([`super::dxf_walk`])
//! and the raw scan ([`super::dxf_raw`]).

use std::f64::consts::PI;

use ::dxf::entities::{EntityType, Polyline};
use ::dxf::{Point, Vector};

use super::flatten::{BSpline, Seg};

pub(crate) fn kind(e: &EntityType) -> String {
    match e {
        EntityType::Arc(_) => "ARC".into(),
        EntityType::Circle(_) => "CIRCLE".into(),
        EntityType::Ellipse(_) => "ELLIPSE".into(),
        EntityType::Insert(_) => "INSERT".into(),
        EntityType::Line(_) => "LINE".into(),
        EntityType::LwPolyline(_) => "LWPOLYLINE".into(),
        EntityType::Polyline(_) => "POLYLINE".into(),
        EntityType::Spline(_) => "SPLINE".into(),
        // The crate's variant name: "Text(...)" -> "TEXT", but for those whose DXF name
        // is another word.
        other => {
            let d = format!("{other:?}");
            let v = d.split(['(', ' ', '{']).next().unwrap_or("entity");
            match v {
                "Face3D" => "3DFACE".into(),
                "Solid3D" => "3DSOLID".into(),
                "ProxyEntity" => "ACAD_PROXY_ENTITY".into(),
                "AttributeDefinition" => "ATTDEF".into(),
                "Attribute" => "ATTRIB".into(),
                "ModelPoint" => "POINT".into(),
                _ if v.ends_with("Dimension") => "DIMENSION".into(),
                _ => v.to_ascii_uppercase(),
            }
        }
    }
}

/// +1 for entities seen from +Z, -1 for those drawn with extrusion -Z (their object
/// coordinates are mirrored in x).
pub(crate) fn facing(n: &Vector, entity: &str) -> Result<f64, String> {
    let len = (n.x * n.x + n.y * n.y + n.z * n.z).sqrt();
    if len > 0.0 && n.x.abs() <= 1e-9 * len && n.y.abs() <= 1e-9 * len {
        return Ok(n.z.signum());
    }
    Err(format!(
        "{entity} is not in the XY plane (extrusion direction ({}, {}, {})); formcage reads outlines drawn in XY",
        n.x, n.y, n.z
    ))
}

pub(crate) fn finite(p: [f64; 2], entity: &str) -> Result<[f64; 2], String> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(p)
    } else {
        Err(format!(
            "{entity} has a non-finite coordinate ({}, {})",
            p[0], p[1]
        ))
    }
}

/// An arc given in object coordinates (counter-clockwise about the extrusion), in world
/// coordinates seen from +Z (`s` = -1 mirrors x and so the sense).
pub(crate) fn arc(c: [f64; 2], r: f64, a0: f64, sweep: f64, s: f64) -> Seg {
    let (c, a0, sweep) = if s < 0.0 {
        ([-c[0], c[1]], PI - a0, -sweep)
    } else {
        (c, a0, sweep)
    };
    let at = |a: f64| [c[0] + r * a.cos(), c[1] + r * a.sin()];
    Seg::Arc {
        c,
        r,
        a0,
        sweep,
        from: at(a0),
        to: at(a0 + sweep),
    }
}

/// The segment from `p` to `q` (object coordinates) with the DXF bulge `b` = tan(theta /
/// 4), theta the included angle (positive: counter-clockwise).
fn bulge_seg(p: [f64; 2], q: [f64; 2], b: f64, s: f64) -> Seg {
    let m = |v: [f64; 2]| [s * v[0], v[1]];
    if b == 0.0 {
        return Seg::Line(m(p), m(q));
    }
    let d = [q[0] - p[0], q[1] - p[1]];
    let chord = d[0].hypot(d[1]);
    let k = (1.0 - b * b) / (4.0 * b);
    let c = [
        0.5 * (p[0] + q[0]) - k * d[1],
        0.5 * (p[1] + q[1]) + k * d[0],
    ];
    let r = chord * (1.0 + b * b) / (4.0 * b.abs());
    let a0 = (p[1] - c[1]).atan2(p[0] - c[0]);
    let mut seg = arc(c, r, a0, 4.0 * b.atan(), s);
    // The exact vertices as the arc's ends, so consecutive segments share them.
    if let Seg::Arc { from, to, .. } = &mut seg {
        *from = m(p);
        *to = m(q);
    }
    seg
}

/// The segments of a polyline's vertices (location, bulge); a non-finite bulge is refused
/// (not read as a straight edge), naming the entity and the vertex.
pub(crate) fn vertices_to_segs(
    v: &[([f64; 2], f64)],
    closed: bool,
    s: f64,
    entity: &str,
) -> Result<Vec<Seg>, String> {
    let n = v.len();
    let count = if closed { n } else { n.saturating_sub(1) };
    if let Some(i) = (0..count).find(|&i| !v[i].1.is_finite()) {
        return Err(format!(
            "{entity} has a non-finite bulge {} at vertex {i}; a bulge is tan(angle / 4), a finite number",
            v[i].1
        ));
    }
    Ok((0..count)
        .filter_map(|i| {
            let (p, b) = v[i];
            let (q, _) = v[(i + 1) % n];
            (p != q).then(|| bulge_seg(p, q, b, s))
        })
        .collect())
}

/// Refuses a non-finite angle (or ellipse parameter) of `entity`, naming it (a NaN angle
/// would make the arc's ends NaN, and a later message blame the entity they fail to
/// meet).
pub(crate) fn finite_angles(entity: &str, what: &str, a: f64, b: f64) -> Result<(), String> {
    if a.is_finite() && b.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "{entity} has {what} ({a}, {b}) that are not finite numbers"
        ))
    }
}

fn xy(p: &Point) -> [f64; 2] {
    [p.x, p.y]
}

fn polyline(p: &Polyline, entity: &str) -> Result<Option<Vec<Seg>>, String> {
    if p.is_3d_polygon_mesh() || p.is_polyface_mesh() {
        return Ok(None);
    }
    let three_d = p.is_3d_polyline();
    let s = if three_d {
        1.0
    } else {
        facing(&p.normal, entity)?
    };
    let mut v = Vec::new();
    for vx in p.vertices() {
        // A spline-fit polyline lists its frame (control) vertices beside the fitted
        // ones; the fitted ones are the curve.
        if vx.is_spline_frame_control_point() {
            continue;
        }
        let bulge = if three_d { 0.0 } else { vx.bulge };
        v.push((finite(xy(&vx.location), entity)?, bulge));
    }
    Ok(Some(vertices_to_segs(&v, p.is_closed(), s, entity)?))
}

/// The curves of one entity in its own (object or block) coordinates seen from +Z, `None`
/// for an entity that is not an outline (INSERTs are expanded by the caller).
pub(crate) fn entity_segs(e: &EntityType, entity: &str) -> Result<Option<Vec<Seg>>, String> {
    Ok(match e {
        EntityType::Line(l) => {
            let (a, b) = (finite(xy(&l.p1), entity)?, finite(xy(&l.p2), entity)?);
            (a != b).then(|| vec![Seg::Line(a, b)])
        }
        EntityType::Arc(a) => {
            let s = facing(&a.normal, entity)?;
            let c = finite(xy(&a.center), entity)?;
            radius(a.radius, entity)?;
            finite_angles(entity, "start and end angles", a.start_angle, a.end_angle)?;
            let mut sweep = (a.end_angle - a.start_angle).rem_euclid(360.0);
            if sweep == 0.0 {
                sweep = 360.0;
            }
            Some(vec![arc(
                c,
                a.radius,
                a.start_angle.to_radians(),
                sweep.to_radians(),
                s,
            )])
        }
        EntityType::Circle(ci) => {
            let s = facing(&ci.normal, entity)?;
            let c = finite(xy(&ci.center), entity)?;
            radius(ci.radius, entity)?;
            let mut seg = arc(c, ci.radius, 0.0, 2.0 * PI, s);
            // Exactly closed.
            if let Seg::Arc { from, to, .. } = &mut seg {
                *to = *from;
            }
            Some(vec![seg])
        }
        EntityType::Ellipse(el) => {
            let nz = facing(&el.normal, entity)?;
            let c = finite(xy(&el.center), entity)?;
            let major = finite([el.major_axis.x, el.major_axis.y], entity)?;
            let ratio = el.minor_axis_ratio;
            if !(ratio.is_finite() && ratio > 0.0 && major[0].hypot(major[1]) > 0.0) {
                return Err(format!("{entity} has a degenerate axis"));
            }
            // minor = ratio (normal x major).
            let minor = [-nz * ratio * major[1], nz * ratio * major[0]];
            finite_angles(
                entity,
                "start and end parameters",
                el.start_parameter,
                el.end_parameter,
            )?;
            let mut sweep = (el.end_parameter - el.start_parameter).rem_euclid(2.0 * PI);
            if sweep == 0.0 {
                sweep = 2.0 * PI;
            }
            Some(vec![Seg::Ellipse {
                c,
                major,
                minor,
                t0: el.start_parameter,
                sweep,
            }])
        }
        EntityType::LwPolyline(p) => {
            let s = facing(&p.extrusion_direction, entity)?;
            let v = p
                .vertices
                .iter()
                .map(|v| Ok((finite([v.x, v.y], entity)?, v.bulge)))
                .collect::<Result<Vec<_>, String>>()?;
            Some(vertices_to_segs(&v, p.is_closed(), s, entity)?)
        }
        EntityType::Polyline(p) => polyline(p, entity)?,
        EntityType::Spline(sp) => {
            if sp.control_points.is_empty() {
                return Err(format!(
                    "{entity} has {} fit points and no control points; formcage reads splines by their control points (save the drawing with them)",
                    sp.fit_points.len()
                ));
            }
            let ctrl = sp
                .control_points
                .iter()
                .map(|p| finite(xy(p), entity))
                .collect::<Result<Vec<_>, String>>()?;
            let degree = usize::try_from(sp.degree_of_curve).unwrap_or(0);
            let b = BSpline::new(
                degree,
                sp.knot_values.clone(),
                ctrl,
                sp.weight_values.clone(),
            )
            .map_err(|m| format!("{entity} {m}"))?;
            Some(vec![Seg::Spline(b)])
        }
        _ => None,
    })
}

/// A circle's or arc's radius: finite and > 0.
pub(crate) fn radius(r: f64, entity: &str) -> Result<(), String> {
    if r.is_finite() && r > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "{entity} has radius {r}; it must be finite and > 0"
        ))
    }
}
