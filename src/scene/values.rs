//! Scene values checked while the file is read, so that a bad one is reported with its line.

use serde::{Deserialize, Serialize};

/// A finite number > 0.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize)]
#[serde(try_from = "f32", into = "f32")]
pub struct Positive(pub f32);

impl TryFrom<f32> for Positive {
    type Error = String;
    fn try_from(v: f32) -> Result<Self, String> {
        if v.is_finite() && v > 0.0 {
            Ok(Self(v))
        } else {
            Err(format!("expected a finite number > 0, got {v}"))
        }
    }
}

impl From<Positive> for f32 {
    fn from(v: Positive) -> f32 {
        v.0
    }
}

/// Three finite numbers `(x, y, z)`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "(f32, f32, f32)", into = "(f32, f32, f32)")]
pub struct V3(pub [f32; 3]);

impl TryFrom<(f32, f32, f32)> for V3 {
    type Error = String;
    fn try_from((x, y, z): (f32, f32, f32)) -> Result<Self, String> {
        if x.is_finite() && y.is_finite() && z.is_finite() {
            Ok(Self([x, y, z]))
        } else {
            Err(format!("expected finite coordinates, got ({x}, {y}, {z})"))
        }
    }
}

impl From<V3> for (f32, f32, f32) {
    fn from(v: V3) -> Self {
        (v.0[0], v.0[1], v.0[2])
    }
}

impl From<V3> for glam::Vec3 {
    fn from(v: V3) -> Self {
        glam::Vec3::from_array(v.0)
    }
}

impl From<glam::Vec3> for V3 {
    fn from(v: glam::Vec3) -> Self {
        Self(v.to_array())
    }
}
