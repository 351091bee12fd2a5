//! The gripper: two plates closing along y, fingers F1, F2 on the upper plate and F3, F4
//! on the lower one, disc radius r >= 0 and an optional stroke [d_min, d_max].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The plates' stroke: G never goes below `min`; G above `max` is escape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    pub min: f64,
    /// `f64::INFINITY` when unbounded (written as null in JSON).
    #[serde(with = "inf_as_null")]
    pub max: f64,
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
        let st = Stroke {
            min: num(a, 0.0)?,
            max: num(b, f64::INFINITY)?,
        };
        st.validate()?;
        Ok(st)
    }

    pub fn validate(&self) -> Result<()> {
        if !self.min.is_finite() || self.min < 0.0 {
            return Err(Error::InvalidGripper(format!(
                "stroke minimum {} must be finite and >= 0",
                self.min
            )));
        }
        if self.max.is_nan() || self.max <= self.min {
            return Err(Error::InvalidGripper(format!(
                "stroke maximum {} must be greater than the minimum {}",
                self.max, self.min
            )));
        }
        Ok(())
    }
}

/// A four-finger parallel-jaw gripper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gripper {
    /// x positions of F1, F2 (upper plate) and F3, F4 (lower plate).
    pub fingers: [f64; 4],
    /// Disc radius of every finger (0: point fingers).
    #[serde(default)]
    pub finger_radius: f64,
    #[serde(default)]
    pub stroke: Stroke,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GripperFile {
    fingers: Vec<f64>,
    #[serde(default)]
    finger_radius: f64,
    /// `[min, max]`; max may be omitted or null.
    #[serde(default)]
    stroke: Option<Vec<Option<f64>>>,
    /// Free text, ignored.
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
}

impl Gripper {
    pub fn new(fingers: [f64; 4], finger_radius: f64, stroke: Stroke) -> Result<Gripper> {
        let g = Gripper {
            fingers,
            finger_radius,
            stroke,
        };
        g.validate()?;
        Ok(g)
    }

    pub fn validate(&self) -> Result<()> {
        for (k, f) in self.fingers.iter().enumerate() {
            if !f.is_finite() {
                return Err(Error::InvalidGripper(format!(
                    "finger F{} position {f} is not finite",
                    k + 1
                )));
            }
        }
        if !self.finger_radius.is_finite() || self.finger_radius < 0.0 {
            return Err(Error::InvalidGripper(format!(
                "finger radius {} must be finite and >= 0",
                self.finger_radius
            )));
        }
        self.stroke.validate()
    }

    /// Parses `F1,F2,F3,F4`.
    pub fn parse_fingers(s: &str) -> Result<[f64; 4]> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            return Err(Error::InvalidGripper(format!(
                "--fingers needs 4 comma-separated positions F1,F2,F3,F4, got {} in '{s}'",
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
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let fmt = |message: String| Error::Format {
            path: path.to_path_buf(),
            message,
        };
        if text.trim().is_empty() {
            return Err(fmt("the file is empty".into()));
        }
        let is_toml = path.extension().is_some_and(|e| e == "toml");
        let file: GripperFile = if is_toml {
            toml::from_str(&text).map_err(|e| fmt(format!("not a gripper file: {e}")))?
        } else {
            serde_json::from_str(&text).map_err(|e| fmt(format!("not a gripper file: {e}")))?
        };
        if file.fingers.len() != 4 {
            return Err(fmt(format!(
                "fingers needs 4 positions F1, F2, F3, F4, got {}",
                file.fingers.len()
            )));
        }
        let stroke = match file.stroke {
            None => Stroke::default(),
            Some(v) if v.len() == 2 => Stroke {
                min: v[0].unwrap_or(0.0),
                max: v[1].unwrap_or(f64::INFINITY),
            },
            Some(v) => return Err(fmt(format!("stroke needs [MIN, MAX], got {} values", v.len()))),
        };
        let g = Gripper {
            fingers: [file.fingers[0], file.fingers[1], file.fingers[2], file.fingers[3]],
            finger_radius: file.finger_radius,
            stroke,
        };
        g.validate().map_err(|e| fmt(e.to_string()))?;
        Ok(g)
    }

    /// Every finger scaled by `s` (with the radius and the stroke).
    pub fn scaled(&self, s: f64) -> Gripper {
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
