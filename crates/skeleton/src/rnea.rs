//! Inverse dynamics by the recursive Newton-Euler algorithm (RNEA), O(n).
//!
//! Computes the joint torques of the founding paper's Lagrangian equations of motion,
//!
//! `tau = M(q) qdd + C(q, qd) qd + g(q) - sum_k J_k(q)^T F_k + K (q - q_N)`,
//!
//! without forming any matrix (the slow, literal form is [`crate::lagrangian`]).
//!
//! # Formulation
//! Everything is expressed in the world frame, using the joint frames that forward kinematics
//! has already computed. A forward pass over the joints (parents first) propagates each body's
//! angular velocity `w_i`, angular acceleration `a_i` and the linear acceleration of its joint
//! origin `o_i`; linear quantities are referred to the joint origins, so the numbers stay small
//! wherever the body stands. Gravity enters as an upward base acceleration `-GRAVITY`, so the
//! torques include the weight of every segment. A backward pass (children first) sums each
//! body's inertial force and moment, subtracts the external point loads, projects the moment
//! (revolute joint) or the force (prismatic joint) on the joint axis, and hands the result to
//! the parent.
//!
//! A joint whose body has zero mass carries no body: its inertia is ignored
//! ([`crate::ModelBuilder`] gives such frames zero inertia). Joints whose whole subtree carries
//! neither mass nor a load (the full body's fingers and toes, whose mass the hand and foot
//! carry) transmit nothing and are skipped, apart from their stiffness term.
//!
//! # Loads carried in the hand
//! A [`PointLoad`] is a force only: for a hand load of mass `m` use
//! `force_in_world = m * GRAVITY`. That covers statics (and the load's weight in motion); when
//! the inertia of a carried object matters in motion, add it to the body instead with
//! [`Model::with_point_mass`].

use glam::{DMat3, DVec3};

use crate::GRAVITY;
use crate::data::Data;
use crate::error::SkeletonError;
use crate::kinematics::check_len;
use crate::model::{JointKind, Model, NO_PARENT, outer};

/// An external force applied at a point of a body (e.g. the weight of a load held in the
/// hand, or a push on the shoulder).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLoad {
    /// The joint whose body the force acts on (index into the model's joints, `< nv`).
    pub joint: usize,
    /// Point of application in that joint's frame (m).
    pub point_in_joint: DVec3,
    /// The force the environment applies to the body, in the world frame (N). For a load of
    /// mass `m` held at the point: `m * GRAVITY`.
    pub force_in_world: DVec3,
}

impl PointLoad {
    /// The weight of a mass `mass_kg` hanging at a point of joint `joint`'s body:
    /// `force_in_world = mass_kg * GRAVITY`.
    pub fn weight(joint: usize, point_in_joint: DVec3, mass_kg: f64) -> Self {
        Self {
            joint,
            point_in_joint,
            force_in_world: GRAVITY * mass_kg,
        }
    }
}

impl Model {
    /// A copy of this model with a point mass `mass_kg` rigidly attached to joint `joint`'s
    /// body at `point_in_joint` (joint frame, m): the body's mass, centre of mass and inertia
    /// about the new centre of mass (parallel-axis theorem) are updated. Use it to model the
    /// inertia of a carried load in motion; for statics a [`PointLoad`] is equivalent.
    ///
    /// Errors: `joint >= nv` ([`SkeletonError::DimensionMismatch`]), a negative or non-finite
    /// mass or a non-finite point ([`SkeletonError::InvalidModel`]).
    pub fn with_point_mass(
        &self,
        joint: usize,
        point_in_joint: DVec3,
        mass_kg: f64,
    ) -> Result<Model, SkeletonError> {
        if joint >= self.nv() {
            return Err(SkeletonError::DimensionMismatch {
                what: "point-mass joint index (must be < nv)",
                got: joint,
                expected: self.nv(),
            });
        }
        if !mass_kg.is_finite() || mass_kg < 0.0 || !point_in_joint.is_finite() {
            return Err(SkeletonError::InvalidModel(format!(
                "point mass must be finite and non-negative at a finite point, got {mass_kg} kg \
                 at {point_in_joint}"
            )));
        }
        let mut m = self.clone();
        let m0 = self.mass_kg[joint];
        let total = m0 + mass_kg;
        if total == 0.0 {
            return Ok(m);
        }
        let c0 = self.com_in_joint[joint];
        let c = (c0 * m0 + point_in_joint * mass_kg) / total;
        let shift = |d: DVec3| DMat3::from_diagonal(DVec3::splat(d.length_squared())) - outer(d, d);
        m.mass_kg[joint] = total;
        m.com_in_joint[joint] = c;
        m.inertia_com_in_joint[joint] = self.inertia_com_in_joint[joint]
            + shift(c0 - c) * m0
            + shift(point_in_joint - c) * mass_kg;
        Ok(m)
    }
}

/// Checks the lengths shared by every function of this module.
fn check_common(
    model: &Model,
    data: &Data,
    q: &[f64],
    loads: &[PointLoad],
    tau_out: &[f64],
) -> Result<(), SkeletonError> {
    let n = model.nv();
    check_len("q", q, n)?;
    check_len("tau_out", tau_out, n)?;
    let b = &data.dynamics;
    for (what, len) in [
        (
            "data.world_from_joint (Data built for another model)",
            data.world_from_joint.len(),
        ),
        (
            "data.dynamics (Data built for another model)",
            b.force.len(),
        ),
        ("data.dynamics.moment", b.moment.len()),
        ("data.dynamics.active", b.active.len()),
        ("data.dynamics.angular_velocity", b.angular_velocity.len()),
        (
            "data.dynamics.angular_acceleration",
            b.angular_acceleration.len(),
        ),
        (
            "data.dynamics.origin_acceleration",
            b.origin_acceleration.len(),
        ),
        ("model.parents", model.parents.len()),
        ("model.kinds", model.kinds.len()),
        ("model.mass_kg", model.mass_kg.len()),
        ("model.com_in_joint", model.com_in_joint.len()),
        (
            "model.inertia_com_in_joint",
            model.inertia_com_in_joint.len(),
        ),
        ("model.stiffness", model.stiffness.len()),
        ("model.neutral", model.neutral.len()),
    ] {
        if len != n {
            return Err(SkeletonError::DimensionMismatch {
                what,
                got: len,
                expected: n,
            });
        }
    }
    if let Some(bad) = loads.iter().find(|l| l.joint >= n) {
        return Err(SkeletonError::DimensionMismatch {
            what: "PointLoad::joint (must be < nv)",
            got: bad.joint,
            expected: n,
        });
    }
    Ok(())
}

/// Inverse dynamics (recursive Newton-Euler, O(n)): writes into `tau_out` (length `nv`) the
/// joint torques (N·m for revolute joints, N for prismatic ones)
///
/// `tau = M(q) qdd + C(q, qd) qd + g(q) - sum_k J_k^T F_k + K (q - q_N)`,
///
/// the founding paper's Lagrangian equations of motion: `M` the joint-space mass matrix,
/// `C qd` the Coriolis and centrifugal torques, `g` the gravity torques, `J_k` the position
/// Jacobian of load `k`'s point and `F_k` its force, `K = model.stiffness` and
/// `q_N = model.neutral`.
///
/// `q`, `qd` (rad/s or m/s) and `qdd` (rad/s² or m/s²) have length `nv`. The joint reaction
/// forces and moments are left in `data.dynamics` (see [`crate::data::DynamicsBuffers`]).
///
/// Precondition: [`crate::kinematics::forward_kinematics`] has been called for `q` (callers
/// share one forward-kinematics pass between algorithms); `q` itself is used only by the
/// stiffness term.
///
/// Errors: [`SkeletonError::DimensionMismatch`] when a slice, `data` or a load's joint index
/// does not fit the model. Allocates nothing.
pub fn rnea(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    loads: &[PointLoad],
    tau_out: &mut [f64],
) -> Result<(), SkeletonError> {
    check_common(model, data, q, loads, tau_out)?;
    let n = model.nv();
    check_len("qd", qd, n)?;
    check_len("qdd", qdd, n)?;
    mark_active(model, data, loads);
    forward_pass(model, data, qd, qdd);
    subtract_loads(data, loads);
    backward_pass(model, data, q, true, tau_out);
    Ok(())
}

/// Forward pass of [`rnea`]: the velocity and acceleration of every active body and its
/// inertial force and moment about the joint origin. Lengths have been checked.
///
/// The state of joint `i - 1` stays in registers for joint `i` when it is the parent (the
/// usual case along a chain), instead of a round trip through the buffers.
fn forward_pass(model: &Model, data: &mut Data, qd: &[f64], qdd: &[f64]) {
    let n = model.nv();
    // Slices of one length let the compiler drop the bounds checks on index `i`.
    let (parents, kinds, mass, com, inertia) = (
        &model.parents[..n],
        &model.kinds[..n],
        &model.mass_kg[..n],
        &model.com_in_joint[..n],
        &model.inertia_com_in_joint[..n],
    );
    let (qd, qdd) = (&qd[..n], &qdd[..n]);
    let world = &data.world_from_joint[..n];
    let b = &mut data.dynamics;
    let active = &b.active[..n];
    let w_out = &mut b.angular_velocity[..n];
    let a_out = &mut b.angular_acceleration[..n];
    let acc_out = &mut b.origin_acceleration[..n];
    let force = &mut b.force[..n];
    let moment = &mut b.moment[..n];
    // (angular velocity, angular acceleration, origin acceleration, origin) of joint `i - 1`.
    let mut prev = (DVec3::ZERO, DVec3::ZERO, -GRAVITY, DVec3::ZERO);
    for i in 0..n {
        if !active[i] {
            // Nothing below moves mass or takes a load: the joint transmits nothing, and its
            // descendants are inactive too (none is the child that uses `prev`).
            continue;
        }
        let frame = &world[i];
        let z = frame.matrix3.z_axis;
        let p = parents[i];
        let (w_p, a_p, acc_p, o_p) = if p == NO_PARENT {
            (DVec3::ZERO, DVec3::ZERO, -GRAVITY, DVec3::ZERO)
        } else if p + 1 == i {
            prev
        } else if p < n {
            (w_out[p], a_out[p], acc_out[p], world[p].translation)
        } else {
            (DVec3::ZERO, DVec3::ZERO, -GRAVITY, DVec3::ZERO)
        };
        let r = frame.translation - o_p;
        // A joint at its parent's origin (the inner axes of a multi-axis joint): the terms in
        // `r` are zeros and leave `acc_p` as it is.
        let mut acc = if r == DVec3::ZERO {
            acc_p
        } else {
            acc_p + a_p.cross(r) + w_p.cross(w_p.cross(r))
        };
        let (w, a) = match kinds[i] {
            JointKind::Revolute => {
                let wz = z * qd[i];
                (w_p + wz, a_p + z * qdd[i] + w_p.cross(wz))
            }
            JointKind::Prismatic => {
                acc += w_p.cross(z * (2.0 * qd[i])) + z * qdd[i];
                (w_p, a_p)
            }
        };
        w_out[i] = w;
        a_out[i] = a;
        acc_out[i] = acc;
        prev = (w, a, acc, frame.translation);
    }
    // Newton and Euler for each body: independent of one another, so a loop of its own that
    // the processor overlaps freely.
    for i in 0..n {
        let m = mass[i];
        if !active[i] || m == 0.0 {
            force[i] = DVec3::ZERO;
            moment[i] = DVec3::ZERO;
            continue;
        }
        let rot = world[i].matrix3;
        let (w, a, acc) = (w_out[i], a_out[i], acc_out[i]);
        // Centre of mass relative to the joint origin, its acceleration, Newton and Euler.
        let d = rot * com[i];
        let acc_c = acc + a.cross(d) + w.cross(w.cross(d));
        let f = acc_c * m;
        let inertia = inertia[i];
        let w_l = rot.transpose_mul_vec3(w);
        let a_l = rot.transpose_mul_vec3(a);
        let euler_l = inertia_mul(&inertia, a_l) + w_l.cross(inertia_mul(&inertia, w_l));
        force[i] = f;
        moment[i] = rot * euler_l + d.cross(f);
    }
}

/// `inertia * v`; for a diagonal inertia (principal axes along the joint frame's, most
/// bodies) only the diagonal's products, which are the full product's values: the others are
/// products by zero.
#[inline(always)]
fn inertia_mul(inertia: &DMat3, v: DVec3) -> DVec3 {
    let (x, y, z) = (inertia.x_axis, inertia.y_axis, inertia.z_axis);
    if x.y == 0.0 && x.z == 0.0 && y.x == 0.0 && y.z == 0.0 && z.x == 0.0 && z.y == 0.0 {
        DVec3::new(x.x * v.x, y.y * v.y, z.z * v.z)
    } else {
        *inertia * v
    }
}

/// Gravity torques `g(q)` (length `nv`, N·m or N): the torques that hold the posture against
/// the weight of the segments, i.e. [`rnea`] with `qd = qdd = 0`, no loads and no stiffness.
/// Equals the gradient of [`crate::com::potential_energy`].
///
/// Precondition: [`crate::kinematics::forward_kinematics`] has been called for `q`; `q` is
/// only checked for its length. Errors as [`rnea`]. Allocates nothing.
pub fn gravity_torques(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    out: &mut [f64],
) -> Result<(), SkeletonError> {
    check_common(model, data, q, &[], out)?;
    mark_active(model, data, &[]);
    weights(model, data);
    backward_pass(model, data, q, false, out);
    Ok(())
}

/// Static joint torques at zero velocity and acceleration (length `nv`, N·m or N):
/// `g(q) - sum_k J_k^T F_k + K (q - q_N)` — gravity, external point loads and passive
/// stiffness. These are the joint torques the application shows for a posture.
///
/// Precondition: [`crate::kinematics::forward_kinematics`] has been called for `q`.
/// Errors as [`rnea`]. Allocates nothing.
pub fn static_torques(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    loads: &[PointLoad],
    out: &mut [f64],
) -> Result<(), SkeletonError> {
    check_common(model, data, q, loads, out)?;
    mark_active(model, data, loads);
    weights(model, data);
    subtract_loads(data, loads);
    backward_pass(model, data, q, true, out);
    Ok(())
}

/// Marks the joints whose subtree carries mass or a load. Load joint indices have been checked.
fn mark_active(model: &Model, data: &mut Data, loads: &[PointLoad]) {
    let n = model.nv();
    let (active, parents) = (&mut data.dynamics.active[..n], &model.parents[..n]);
    for (a, m) in active.iter_mut().zip(&model.mass_kg) {
        *a = *m != 0.0;
    }
    for load in loads {
        active[load.joint] = true;
    }
    for i in (0..n).rev() {
        let p = parents[i];
        if active[i] && p < n {
            active[p] = true;
        }
    }
}

/// Fills `force`/`moment` with each body's weight support at rest: `m (-GRAVITY)` applied at
/// the centre of mass, moment about the joint origin.
fn weights(model: &Model, data: &mut Data) {
    let b = &mut data.dynamics;
    for i in 0..model.nv() {
        let m = model.mass_kg[i];
        if m == 0.0 {
            b.force[i] = DVec3::ZERO;
            b.moment[i] = DVec3::ZERO;
            continue;
        }
        let f = -GRAVITY * m;
        let d = data.world_from_joint[i].matrix3 * model.com_in_joint[i];
        b.force[i] = f;
        b.moment[i] = d.cross(f);
    }
}

/// Subtracts the external loads from the bodies' force and moment (about the joint origin).
/// Load joint indices have been checked.
fn subtract_loads(data: &mut Data, loads: &[PointLoad]) {
    let b = &mut data.dynamics;
    for load in loads {
        let k = load.joint;
        let d = data.world_from_joint[k].matrix3 * load.point_in_joint;
        b.force[k] -= load.force_in_world;
        b.moment[k] -= d.cross(load.force_in_world);
    }
}

/// Backward pass: accumulates subtree forces and moments towards the root and projects them on
/// the joint axes; adds `K (q - q_N)` when `stiffness` is set. Inactive joints transmit nothing.
/// Lengths have been checked.
fn backward_pass(model: &Model, data: &mut Data, q: &[f64], stiffness: bool, tau_out: &mut [f64]) {
    let n = model.nv();
    // Slices of one length let the compiler drop the bounds checks on index `i`.
    let (parents, kinds, k, neutral) = (
        &model.parents[..n],
        &model.kinds[..n],
        &model.stiffness[..n],
        &model.neutral[..n],
    );
    let (q, tau_out) = (&q[..n], &mut tau_out[..n]);
    let world = &data.world_from_joint[..n];
    let b = &mut data.dynamics;
    let active = &b.active[..n];
    let force = &mut b.force[..n];
    let moment = &mut b.moment[..n];
    // What joint `i + 1` hands to its parent `i` (the usual case along a chain), kept in
    // registers rather than added into the buffers. Joint `i + 1` is the last of `i`'s
    // children to be visited, so the sums are formed in the same order as through the buffers.
    let mut carry = (DVec3::ZERO, DVec3::ZERO);
    for i in (0..n).rev() {
        let passive = if stiffness {
            k[i] * (q[i] - neutral[i])
        } else {
            0.0
        };
        let (carry_f, carry_m) = std::mem::replace(&mut carry, (DVec3::ZERO, DVec3::ZERO));
        if !active[i] {
            // Inactive joints transmit nothing, so nothing was carried to this one.
            tau_out[i] = passive;
            continue;
        }
        let f = force[i] + carry_f;
        let moment_i = moment[i] + carry_m;
        force[i] = f;
        moment[i] = moment_i;
        let frame = &world[i];
        let z = frame.matrix3.z_axis;
        tau_out[i] = passive
            + match kinds[i] {
                JointKind::Revolute => z.dot(moment_i),
                JointKind::Prismatic => z.dot(f),
            };
        let p = parents[i];
        if p < n {
            let r = frame.translation - world[p].translation;
            let m = moment_i + r.cross(f);
            if p + 1 == i {
                carry = (f, m);
            } else {
                force[p] += f;
                moment[p] += m;
            }
        }
    }
}
