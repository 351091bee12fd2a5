//! The gripper: two plates closing along y, fingers F1, F2 on the upper plate and F3, F4
//! on the lower one, disc radius r >= 0 and an optional stroke [d_min, d_max].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The plates' stroke: G never goes below `min`; G above `max` is escape. Valid by
/// construction: `0 <= min < max`, `min` finite, `max` possibly infinite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StrokeRecord")]
pub struct Stroke {
    min: f64,
    /// `f64::INFINITY` when unbounded (written as null in JSON).
    #[serde(with = "inf_as_null")]
    max: f64,
}

#[derive(Deserialize)]
struct StrokeRecord {
    min: f64,
    #[serde(with = "inf_as_null")]
    max: f64,
}

impl TryFrom<StrokeRecord> for Stroke {
    type Error = Error;
    fn try_from(r: StrokeRecord) -> Result<Stroke> {
        Stroke::new(r.min, r.max)
    }
}

impl Default for Stroke {
    fn default() -> Self {
        Stroke {
            min: 0.0,
            max: f64::INFINITY,
        }
    }
}

impl Stroke {
    /// The stroke `[min, max]` (`max` = `f64::INFINITY` when unbounded).
    pub fn new(min: f64, max: f64) -> Result<Stroke> {
        if !min.is_finite() || min < 0.0 {
            return Err(Error::InvalidGripper(format!(
                "stroke minimum {min} must be finite and >= 0"
            )));
        }
        if max.is_nan() || max <= min {
            return Err(Error::InvalidGripper(format!(
                "stroke maximum {max} must be greater than the minimum {min}"
            )));
        }
        Ok(Stroke { min, max })
    }

    /// Parses `MIN:MAX` (either side may be empty: `:40`, `2:`).
    pub fn parse(s: &str) -> Result<Stroke> {
        let (a, b) = s
            .split_once(':')
            .ok_or_else(|| Error::InvalidGripper(format!("stroke '{s}' is not MIN:MAX")))?;
        let num = |t: &str, default: f64| -> Result<f64> {
            if t.trim().is_empty() {
                return Ok(default);
            }
            t.trim()
                .parse::<f64>()
                .map_err(|_| Error::InvalidGripper(format!("stroke '{s}': '{t}' is not a number")))
        };
        Stroke::new(num(a, 0.0)?, num(b, f64::INFINITY)?)
    }

    /// Reads a stroke list as gripper files and manifests give it: `[MIN]` or `[MIN, MAX]`,
    /// where MAX may be null (JSON) or left out (TOML has no null) for an unbounded stroke.
    pub fn from_list(v: &[Option<f64>]) -> Result<Stroke> {
        match v {
            [min] => Stroke::new(min.unwrap_or(0.0), f64::INFINITY),
            [min, max] => Stroke::new(min.unwrap_or(0.0), max.unwrap_or(f64::INFINITY)),
            _ => Err(Error::InvalidGripper(format!(
                "stroke needs [MIN] or [MIN, MAX], got {} values",
                v.len()
            ))),
        }
    }

    /// The smallest plate distance.
    #[inline]
    pub fn min(&self) -> f64 {
        self.min
    }

    /// The largest plate distance (`f64::INFINITY` when unbounded).
    #[inline]
    pub fn max(&self) -> f64 {
        self.max
    }
}

/// A four-finger parallel-jaw gripper. Valid by construction: finite finger positions, a
/// finite radius >= 0, a valid stroke; the fields are private and every constructor and
/// deserialised file is checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GripperRecord")]
pub struct Gripper {
    /// x positions of F1, F2 (upper plate) and F3, F4 (lower plate).
    fingers: [f64; 4],
    /// Disc radius of every finger (0: point fingers).
    finger_radius: f64,
    stroke: Stroke,
}

/// A gripper as surface.json and report.json hold it, before it is checked.
#[derive(Deserialize)]
struct GripperRecord {
    fingers: [f64; 4],
    #[serde(default)]
    finger_radius: f64,
    #[serde(default)]
    stroke: Stroke,
}

impl TryFrom<GripperRecord> for Gripper {
    type Error = Error;
    fn try_from(r: GripperRecord) -> Result<Gripper> {
        Gripper::new(r.fingers, r.finger_radius, r.stroke)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GripperFile {
    fingers: Vec<f64>,
    #[serde(default)]
    finger_radius: f64,
    /// `[min]` or `[min, max]`; max may be omitted or null.
    #[serde(default)]
    stroke: Option<Vec<Option<f64>>>,
    /// Free text, ignored.
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
}

impl Gripper {
    /// A checked gripper.
    pub fn new(fingers: [f64; 4], finger_radius: f64, stroke: Stroke) -> Result<Gripper> {
        for (k, f) in fingers.iter().enumerate() {
            if !f.is_finite() {
                return Err(Error::InvalidGripper(format!(
                    "finger F{} position {f} is not finite",
                    k + 1
                )));
            }
        }
        if !finger_radius.is_finite() || finger_radius < 0.0 {
            return Err(Error::InvalidGripper(format!(
                "finger radius {finger_radius} must be finite and >= 0"
            )));
        }
        Ok(Gripper {
            fingers,
            finger_radius,
            stroke,
        })
    }

    /// This gripper with some of its values replaced (the command line's and a batch
    /// manifest's overrides of a gripper file), checked again.
    pub fn with(
        &self,
        fingers: Option<[f64; 4]>,
        finger_radius: Option<f64>,
        stroke: Option<Stroke>,
    ) -> Result<Gripper> {
        Gripper::new(
            fingers.unwrap_or(self.fingers),
            finger_radius.unwrap_or(self.finger_radius),
            stroke.unwrap_or(self.stroke),
        )
    }

    /// x positions of F1, F2 (upper plate) and F3, F4 (lower plate).
    #[inline]
    pub fn fingers(&self) -> [f64; 4] {
        self.fingers
    }

    /// Disc radius of every finger (0: point fingers).
    #[inline]
    pub fn finger_radius(&self) -> f64 {
        self.finger_radius
    }

    /// The plates' stroke.
    #[inline]
    pub fn stroke(&self) -> Stroke {
        self.stroke
    }

    /// Parses `F1,F2,F3,F4`.
    pub fn parse_fingers(s: &str) -> Result<[f64; 4]> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            return Err(Error::InvalidGripper(format!(
                "fingers need 4 comma-separated positions F1,F2,F3,F4, got {} in '{s}'",
                parts.len()
            )));
        }
        let mut f = [0.0; 4];
        for (k, t) in parts.iter().enumerate() {
            f[k] = t.parse::<f64>().map_err(|_| {
                Error::InvalidGripper(format!("finger F{} '{t}' is not a number", k + 1))
            })?;
        }
        Ok(f)
    }

    /// Reads a gripper file: TOML (`.toml`) or JSON, with `fingers = [F1, F2, F3, F4]`,
    /// optional `finger_radius` and `stroke = [MIN, MAX]`.
    pub fn load(path: &Path) -> Result<Gripper> {
        let text = crate::input::read_text(path)?;
        let is_toml = path.extension().is_some_and(|e| e == "toml");
        Self::parse_text(&text, path, is_toml)
    }

    /// Parses gripper TOML; `path` names the source in errors.
    pub fn parse_toml(text: &str, path: &Path) -> Result<Gripper> {
        Self::parse_text(text, path, true)
    }

    fn parse_text(text: &str, path: &Path, is_toml: bool) -> Result<Gripper> {
        let fmt = |message: String| Error::Format {
            path: path.to_path_buf(),
            message,
        };
        if text.trim().is_empty() {
            return Err(fmt("the file is empty".into()));
        }
        let file: GripperFile = if is_toml {
            toml::from_str(text).map_err(|e| fmt(format!("not a gripper file: {e}")))?
        } else {
            serde_json::from_str(text).map_err(|e| fmt(format!("not a gripper file: {e}")))?
        };
        if file.fingers.len() != 4 {
            return Err(fmt(format!(
                "fingers needs 4 positions F1, F2, F3, F4, got {}",
                file.fingers.len()
            )));
        }
        let stroke = match &file.stroke {
            None => Stroke::default(),
            Some(v) => Stroke::from_list(v).map_err(|e| fmt(e.to_string()))?,
        };
        Gripper::new(
            [
                file.fingers[0],
                file.fingers[1],
                file.fingers[2],
                file.fingers[3],
            ],
            file.finger_radius,
            stroke,
        )
        .map_err(|e| fmt(e.to_string()))
    }

    /// Every finger scaled by `s` > 0 (with the radius and the stroke).
    pub fn scaled(&self, s: f64) -> Gripper {
        assert!(s > 0.0 && s.is_finite(), "scale {s} must be finite and > 0");
        Gripper {
            fingers: self.fingers.map(|f| f * s),
            finger_radius: self.finger_radius * s,
            stroke: Stroke {
                min: self.stroke.min * s,
                max: self.stroke.max * s,
            },
        }
    }
}

mod inf_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_toml_stroke_may_leave_out_its_maximum() {
        let g = Gripper::parse_toml(
            "fingers = [-1, 1, -1, 1]\nstroke = [10.0]\n",
            Path::new("g"),
        )
        .unwrap();
        assert_eq!(g.stroke(), Stroke::new(10.0, f64::INFINITY).unwrap());
        let g = Gripper::parse_toml(
            "fingers = [-1, 1, -1, 1]\nstroke = [1, 8]\n",
            Path::new("g"),
        )
        .unwrap();
        assert_eq!((g.stroke().min(), g.stroke().max()), (1.0, 8.0));
        let e = Gripper::parse_toml(
            "fingers = [-1, 1, -1, 1]\nstroke = [1, 2, 3]\n",
            Path::new("g"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("3 values"), "{e}");
    }

    #[test]
    fn deserialised_grippers_are_checked() {
        let ok = r#"{"fingers": [-1, 1, -1, 1], "finger_radius": 0.5, "stroke": {"min": 0, "max": null}}"#;
        let g: Gripper = serde_json::from_str(ok).unwrap();
        assert_eq!(g.stroke().max(), f64::INFINITY);
        // What serialises reads back equal.
        let back: Gripper = serde_json::from_str(&serde_json::to_string(&g).unwrap()).unwrap();
        assert_eq!(back, g);
        for (bad, needle) in [
            (
                r#"{"fingers": [-1, 1, -1, 1], "finger_radius": -0.5}"#,
                "finger radius",
            ),
            (r#"{"fingers": [-1, 1, -1, 1e400]}"#, ""),
            (
                r#"{"fingers": [-1, 1, -1, 1], "stroke": {"min": 3, "max": 2}}"#,
                "stroke maximum",
            ),
            (
                r#"{"fingers": [-1, 1, -1, 1], "stroke": {"min": -1, "max": 2}}"#,
                "stroke minimum",
            ),
        ] {
            let e = serde_json::from_str::<Gripper>(bad).unwrap_err();
            assert!(e.to_string().contains(needle), "{bad}: {e}");
        }
    }

    #[test]
    fn overrides_are_checked_again() {
        let g = Gripper::new([-1.0, 1.0, -1.0, 1.0], 0.0, Stroke::default()).unwrap();
        assert!(g.with(None, Some(-1.0), None).is_err());
        assert!(g.with(Some([0.0, 0.0, 0.0, f64::NAN]), None, None).is_err());
        let h = g.with(None, Some(0.25), None).unwrap();
        assert_eq!((h.fingers(), h.finger_radius()), (g.fingers(), 0.25));
    }
}
