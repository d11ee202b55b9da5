//! The mannequin human model: an anthropometric, over-100-DOF body built from
//! Denavit-Hartenberg joints, with its kinematics and dynamics.
//!
//! # Conventions (stated once, used everywhere)
//! - SI units: metres, kilograms, seconds, newtons, radians. Names carry units where it helps
//!   (`stature_m`, `torque_nm`).
//! - World frame: right-handed, **+Z up**, **+X forward** (anterior of the avatar in its zero
//!   posture), **+Y to the avatar's left**. Gravity is `(0, 0, -9.81)` m/s².
//! - Frames are named `a_from_b`: `world_from_joint * point_in_joint = point_in_world`.
//! - Every DOF is a joint of the Denavit-Hartenberg kind: a constant transform followed by a
//!   motion along or about the joint's local **z** axis (`Rz(q)` for revolute joints, `Tz(q)`
//!   for prismatic ones). For a joint that continues a serial chain, the constant part is the
//!   modified-DH product `Rx(alpha) Tx(a) Rz(theta0) Tz(d)`; where the tree branches it is a
//!   general rigid transform ([`Model::parent_from_joint_zero`]). The body's joint frame `i`
//!   is rigidly attached to the segment that joint `i` moves.
//! - Joints are stored in topological order: `parents[i] < i`, the root has no parent.
//! - `q = 0` is the reference posture in which the body is built: standing upright, arms hanging
//!   at the sides with the palms facing the thighs (forearm mid-position), thumbs forward, feet
//!   flat. Each DOF also has a *neutral* value `q_N` (the rest posture used by comfort measures
//!   and by the stiffness term `K (q - q_N)`).
//! - Anatomical signs are the same on both sides of the body: positive flexion, abduction,
//!   internal rotation, pronation, elevation and protraction mean the same anatomical motion on
//!   the left and on the right. Spine and neck: positive flexion bends forward, positive
//!   lateral bending bends to the left, positive axial rotation turns to the left.
//! - Algorithms are free functions `f(&Model, &mut Data, q, ...)`; [`Data`] holds every buffer,
//!   allocated once per model, so nothing allocates in the per-frame path.
//! - The generalized coordinates `q` and velocities `qd` have the same length
//!   ([`Model::nv`]): the root's six DOF are three prismatic joints (x, y, z) followed by
//!   three revolute joints (about z, y, x).

pub mod anthropometry;
pub mod body;
pub mod com;
pub mod crba;
pub mod data;
pub mod error;
pub mod fastmath;
pub mod jacobian;
pub mod kinematics;
pub mod lagrangian;
pub mod model;
pub mod reduce;
pub mod rnea;
pub mod rnea_derivatives;
pub mod sample_models;
pub mod side;
pub mod strength;
pub mod support;
pub mod urdf;

pub use anthropometry::{Anthropometry, Preset, Sex};
pub use data::Data;
pub use error::SkeletonError;
pub use model::{BodyPoint, CollisionSphere, Joint, JointKind, Model, ModelBuilder};
pub use rnea::PointLoad;
pub use side::Side;

/// Standard gravity, m/s², pointing along -Z.
pub const GRAVITY_MPS2: f64 = 9.81;

/// The gravity vector in the world frame (m/s²).
pub const GRAVITY: glam::DVec3 = glam::DVec3::new(0.0, 0.0, -GRAVITY_MPS2);
