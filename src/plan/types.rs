//! plan.json (schema version 1, docs/model.md section 6) and its assembly from the
//! stages' results.

use serde::{Deserialize, Serialize};

use super::frames::Scale;
use super::grasp::Choice;
use super::raster::Luma;
use super::segment::Polarity;
use super::Traced;
use crate::analysis::{Bottom, Report};
use crate::model::{Gripper, Part};

/// plan.json's version.
pub const PLAN_SCHEMA_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageInfo {
    pub path: String,
    pub width: usize,
    pub height: usize,
    pub px_mm: Option<f64>,
    pub homography: Option<[[f64; 3]; 3]>,
    pub threshold: f64,
    pub part_is: Polarity,
    pub part_pixels: usize,
    pub ignored_components: usize,
    pub holes_ignored: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContourInfo {
    /// Counter-clockwise in the world frame, pixel coordinates (u, v).
    pub vertices_px: Vec<[f64; 2]>,
    pub simplify_px: f64,
}

/// Where an object frame sits in the world: its origin (mm) and the angle of its x axis
/// (degrees, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x_mm: f64,
    pub y_mm: f64,
    pub angle_deg: f64,
}

/// The registration's residuals: distances from the contour's vertices to the
/// registered outline, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    pub rms_px: f64,
    pub max_px: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartInfo {
    /// "image", or the CAD file registered to the contour.
    pub source: String,
    pub pose: Pose,
    pub fit: Option<Fit>,
}

/// The planned grasp: a basin of report.json (x, theta, g in the gripper frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    pub basin: usize,
    pub x: f64,
    pub theta: f64,
    pub g: f64,
    pub bottom: Bottom,
    pub form_closure: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    pub x: f64,
    pub theta: f64,
    pub g: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Margin {
    pub x_mm: f64,
    pub theta_deg: f64,
}

/// Where the gripper goes: its centre (table mm and image px), the angle of its x axis
/// (along the plates, degrees CCW), and the opening between the finger lines.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub x_mm: f64,
    pub y_mm: f64,
    pub angle_deg: f64,
    pub u_px: f64,
    pub v_px: f64,
    pub opening_mm: f64,
    pub min_opening_mm: f64,
}

/// plan.json. `grasp`, `start`, `margin` and `gripper` are null when no basin is a
/// V-bottom in form closure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub schema_version: u32,
    pub image: ImageInfo,
    pub contour: ContourInfo,
    pub part: PartInfo,
    pub grasp: Option<Grasp>,
    pub start: Option<StartPose>,
    pub margin: Option<Margin>,
    pub gripper: Option<Placement>,
    /// The squeezes of `plan --verify N` (absent without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verify: Option<super::verify::PlanCheck>,
}

/// An angle in degrees in (-180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let w = (a + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

/// The inputs of [`assemble`].
pub(super) struct Parts<'a> {
    pub image_name: &'a str,
    pub img: &'a Luma,
    pub scale: &'a Scale,
    pub traced: &'a Traced,
    pub part: &'a Part,
    pub gripper: &'a Gripper,
    /// The part's object frame in the world: (x mm, y mm, angle rad).
    pub pose: [f64; 3],
    pub fit: Option<Fit>,
    pub source: String,
    pub report: &'a Report,
    pub choice: Option<&'a Choice>,
}

pub(super) fn assemble(p: &Parts) -> Plan {
    let seg = &p.traced.seg;
    let (grasp, start, margin, gripper) = match p.choice {
        None => (None, None, None, None),
        Some(c) => {
            let b = &p.report.basins[c.basin];
            let (centre, phi) = super::place(p.part, p.gripper, p.pose, c.x, c.theta);
            let px = p.scale.to_px(centre);
            (
                Some(Grasp {
                    basin: c.basin,
                    x: b.min.x,
                    theta: b.min.theta,
                    g: b.min.g,
                    bottom: b.bottom,
                    form_closure: b.form_closure.closed,
                }),
                Some(StartPose {
                    x: c.x,
                    theta: c.theta,
                    g: c.g,
                }),
                Some(Margin {
                    x_mm: c.margin_x,
                    theta_deg: c.margin_theta.to_degrees(),
                }),
                Some(Placement {
                    x_mm: centre[0],
                    y_mm: centre[1],
                    angle_deg: wrap_deg(phi.to_degrees()),
                    u_px: px[0],
                    v_px: px[1],
                    opening_mm: b.funnel_level,
                    min_opening_mm: c.g,
                }),
            )
        }
    };
    Plan {
        schema_version: PLAN_SCHEMA_VERSION,
        image: ImageInfo {
            path: p.image_name.to_string(),
            width: p.img.width,
            height: p.img.height,
            px_mm: match p.scale {
                Scale::PxMm(s) => Some(*s),
                Scale::Homography(_) => None,
            },
            homography: p.scale.matrix(),
            threshold: seg.threshold,
            part_is: seg.part_is,
            part_pixels: seg.part_pixels,
            ignored_components: seg.ignored_components,
            holes_ignored: seg.holes_ignored,
        },
        contour: ContourInfo {
            vertices_px: p.traced.vertices_px.clone(),
            simplify_px: p.traced.simplify_px,
        },
        part: PartInfo {
            source: p.source.clone(),
            pose: Pose {
                x_mm: p.pose[0],
                y_mm: p.pose[1],
                angle_deg: wrap_deg(p.pose[2].to_degrees()),
            },
            fit: p.fit,
        },
        grasp,
        start,
        margin,
        gripper,
        verify: None,
    }
}
