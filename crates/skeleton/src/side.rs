//! The sides of the body.

use serde::{Deserialize, Serialize};

/// A side of the body: which hand, arm or leg.
///
/// Serialised as `"left"` / `"right"` (the scene files' `"side"` of a grasp study, the
/// reach options' `"hand"`, the assessments' RULA sides). The body's DOF and points of a side
/// start with [`Side::prefix`] and an underscore (`l_elbow_flexion`, `r_palm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The left side (`l_` DOF and points).
    Left,
    /// The right side (`r_` DOF and points).
    #[default]
    Right,
}

impl Side {
    /// The DOF and point name prefix, `"l"` or `"r"`.
    pub fn prefix(self) -> &'static str {
        match self {
            Side::Left => "l",
            Side::Right => "r",
        }
    }

    /// 0 for left, 1 for right.
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}
