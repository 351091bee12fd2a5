//! The image and world frames (docs/model.md section 6). Pixel (i, j) spans u in
//! [i, i + 1], v in [j, j + 1] (u right, v down). The world is the table in mm, y up:
//! with a scale S (mm per pixel) X = u S, Y = -v S; with a homography H (3 x 3, row
//! major) (X, Y, w) = H (u, v, 1), divided by w.

use std::path::Path;

use crate::error::{Error, Result};

/// How image coordinates map to the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// mm per pixel: X = u S, Y = -v S.
    PxMm(f64),
    /// (u, v, 1) -> table mm, row major.
    Homography([[f64; 3]; 3]),
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// The inverse of a 3 x 3 matrix (adjugate over determinant).
pub fn inverse3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let d = det3(m);
    if !(d.abs() > 0.0 && d.is_finite()) {
        return None;
    }
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [c(1, 1, 2, 2), -c(0, 1, 2, 2), c(0, 1, 1, 2)],
        [-c(1, 0, 2, 2), c(0, 0, 2, 2), -c(0, 0, 1, 2)],
        [c(1, 0, 2, 1), -c(0, 0, 2, 1), c(0, 0, 1, 1)],
    ];
    Some(adj.map(|r| r.map(|v| v / d)))
}

fn apply(m: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
    [
        (m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w,
        (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w,
    ]
}

impl Scale {
    /// A scale of `s` mm per pixel; refuses one that is not a positive finite number.
    pub fn px_mm(s: f64) -> Result<Scale> {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::Invalid(format!(
                "--px-mm {s} must be a positive number"
            )));
        }
        Ok(Scale::PxMm(s))
    }

    /// A homography; refuses a singular or non-finite one.
    pub fn homography(h: [[f64; 3]; 3]) -> Result<Scale> {
        if h.iter().flatten().any(|v| !v.is_finite()) || inverse3(&h).is_none() {
            return Err(Error::Invalid(
                "the homography must be a finite, invertible 3 x 3 matrix".into(),
            ));
        }
        Ok(Scale::Homography(h))
    }

    /// Reads a homography file: JSON, a 3 x 3 array of rows or 9 numbers row by row
    /// (bare, or as the value of a top-level "homography" or "H" key).
    pub fn load_homography(path: &Path) -> Result<Scale> {
        let text = crate::input::read_text(path)?;
        let bad = |m: String| Error::Format {
            path: path.to_path_buf(),
            message: m,
        };
        let mut v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
        if let Some(inner) = v.get("homography").or_else(|| v.get("H")) {
            v = inner.clone();
        }
        let nums: Vec<f64> = match &v {
            serde_json::Value::Array(rows)
                if rows.len() == 3 && rows.iter().all(|r| r.is_array()) =>
            {
                rows.iter()
                    .flat_map(|r| r.as_array().cloned().unwrap_or_default())
                    .map(|x| x.as_f64().unwrap_or(f64::NAN))
                    .collect()
            }
            serde_json::Value::Array(xs) => {
                xs.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()
            }
            _ => vec![],
        };
        if nums.len() != 9 {
            return Err(bad(
                "expected a 3 x 3 matrix (3 rows of 3 numbers, or 9 numbers)".into(),
            ));
        }
        let h = [
            [nums[0], nums[1], nums[2]],
            [nums[3], nums[4], nums[5]],
            [nums[6], nums[7], nums[8]],
        ];
        Scale::homography(h).map_err(|e| bad(e.to_string()))
    }

    /// The table point (mm) of image point (u, v).
    pub fn to_world(&self, p: [f64; 2]) -> [f64; 2] {
        match self {
            Scale::PxMm(s) => [p[0] * s, -p[1] * s],
            Scale::Homography(h) => apply(h, p),
        }
    }

    /// The image point (u, v) of table point (X, Y) mm.
    pub fn to_px(&self, p: [f64; 2]) -> [f64; 2] {
        match self {
            Scale::PxMm(s) => [p[0] / s, -p[1] / s],
            Scale::Homography(h) => apply(&inverse3(h).expect("checked invertible"), p),
        }
    }

    /// Refuses a homography under which some corner of a `w` x `h` image maps beyond the
    /// horizon (w of opposite signs: the table's line at infinity crosses the image).
    pub fn check_image(&self, w: usize, h: usize) -> Result<()> {
        if let Scale::Homography(m) = self {
            let ws: Vec<f64> = [
                (0.0, 0.0),
                (w as f64, 0.0),
                (0.0, h as f64),
                (w as f64, h as f64),
            ]
            .iter()
            .map(|&(u, v)| m[2][0] * u + m[2][1] * v + m[2][2])
            .collect();
            if !(ws.iter().all(|&x| x > 0.0) || ws.iter().all(|&x| x < 0.0)) {
                return Err(Error::Invalid(
                    "the homography sends part of the image beyond the horizon (its third row \
                     changes sign over the image)"
                        .into(),
                ));
            }
        }
        Ok(())
    }

    /// mm per pixel near image point `p` (the root of the local area scale).
    pub fn mm_per_px(&self, p: [f64; 2]) -> f64 {
        match self {
            Scale::PxMm(s) => *s,
            Scale::Homography(_) => {
                let e = 0.5;
                let a = self.to_world([p[0] - e, p[1]]);
                let b = self.to_world([p[0] + e, p[1]]);
                let c = self.to_world([p[0], p[1] - e]);
                let d = self.to_world([p[0], p[1] + e]);
                let (du, dv) = ([b[0] - a[0], b[1] - a[1]], [d[0] - c[0], d[1] - c[1]]);
                (du[0] * dv[1] - du[1] * dv[0]).abs().sqrt() / (2.0 * e)
            }
        }
    }

    /// The matrix, for plan.json (None with a plain scale).
    pub fn matrix(&self) -> Option<[[f64; 3]; 3]> {
        match self {
            Scale::PxMm(_) => None,
            Scale::Homography(h) => Some(*h),
        }
    }
}
