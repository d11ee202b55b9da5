//! The mannequin engine: everything a face of the product (the command line, the app, the
//! offscreen renderer, Python) needs without a window or a GPU.
//!
//! - [`scene`]: the scene file, one reader and one writer (legacy keys, OBJ objects by
//!   reference, camera, display layers, solver settings, the `lift`, `ergonomics` and `grasp`
//!   blocks).
//! - [`session`]: the posing [`Session`]: hot points and targets, dragging, look-at, the
//!   per-frame warm time-boxed solve and the cold solve every face shares, analyses, undo
//!   snapshots ([`history`]).
//! - [`avatar`], [`skinning`], [`obj_avatar`]: the skinned avatar surface (procedural or an OBJ
//!   human mesh bound to the skeleton).
//! - [`export`]: glTF 2.0, BVH, glTF posture import; [`obj`], [`props`]: OBJ reading and the
//!   shipped props; [`io`]: atomic, kill-safe writes; [`json`]: duplicate keys and nesting
//!   checked before a file is read.
//! - [`report`]: the report of a solved scene every face prints.
//! - [`stance`]: the one rule for the feet that carry the body (floor, balance, supports).
//! - [`standard_ik`]: the damped-least-squares IK shown beside the optimization-based one;
//!   [`joint_groups`]: DOF grouped by anatomical joint; [`muscle_overlay`]: muscle activations
//!   of a posture; [`stress_overlay`]: a muscle solid's stress at the posture, solved warm,
//!   coarse then fine, scheduled for a worker thread; [`camera`]: the orbit camera a scene
//!   file stores.
//!
//! It depends on no GUI or GPU crate (`scripts/check.sh` checks it).

pub mod avatar;
pub mod camera;
pub mod error;
pub mod export;
pub mod grasp;
pub mod history;
pub mod io;
pub mod joint_groups;
pub mod json;
pub mod muscle_overlay;
pub mod obj;
pub mod obj_avatar;
pub mod opensim;
pub mod opensim_pose;
pub mod props;
pub mod report;
pub mod scene;
pub mod session;
pub mod skinning;
pub mod stance;
pub mod standard_ik;
pub mod stress_overlay;
pub mod study;

pub use error::StageError;
pub use scene::Scene;
pub use session::Session;

/// `v`, or 0 where it is not finite: for reports that must not carry `null` for a number
/// (their status says what went wrong).
pub fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}
