//! Forward kinematics: joint angles to the world transform of every joint frame, or of the
//! frames on the chains to some joints ([`forward_kinematics_subset`]).

use glam::{DAffine3, DMat3, DVec3};

use crate::data::Data;
use crate::error::SkeletonError;
use crate::model::{FixedForm, JointKind, Model, NO_PARENT};

/// Transform of joint `i` relative to its parent (or to the world, for a root) at value `qi`:
/// `parent_from_joint_zero[i] * Rz(qi)` (revolute) or `* Tz(qi)` (prismatic).
#[inline]
pub fn parent_from_joint(model: &Model, i: usize, qi: f64) -> DAffine3 {
    let fixed = model.parent_from_joint_zero[i];
    apply_joint_motion(fixed, model.kinds[i], qi)
}

/// `parent * fixed`, where `form` is `fixed`'s [`FixedForm`]: for a rotation by multiples of
/// 90 degrees the parent's columns permuted and negated, and the translation only where
/// there is one.
#[inline(always)]
fn compose(parent: &DAffine3, fixed: &DAffine3, form: FixedForm) -> DAffine3 {
    match form {
        FixedForm::Axes { axis, sign, along } => {
            let m = &parent.matrix3;
            let col = |k: u8| match k {
                0 => m.x_axis,
                1 => m.y_axis,
                _ => m.z_axis,
            };
            let t = fixed.translation;
            // The product's other terms are products by zero: leaving them out changes no value.
            let translation = match along {
                0 => m.x_axis * t.x + parent.translation,
                1 => m.y_axis * t.y + parent.translation,
                2 => m.z_axis * t.z + parent.translation,
                3 => parent.translation,
                _ => *m * t + parent.translation,
            };
            DAffine3 {
                matrix3: DMat3::from_cols(
                    col(axis[0]) * sign[0],
                    col(axis[1]) * sign[1],
                    col(axis[2]) * sign[2],
                ),
                translation,
            }
        }
        FixedForm::General => *parent * *fixed,
    }
}

/// `frame * Rz(q)` or `frame * Tz(q)`, computed on the columns (no full matrix product).
#[inline(always)]
pub(crate) fn apply_joint_motion(frame: DAffine3, kind: JointKind, q: f64) -> DAffine3 {
    match kind {
        JointKind::Revolute => {
            let (s, c) = crate::fastmath::sin_cos(q);
            let x = frame.matrix3.x_axis;
            let y = frame.matrix3.y_axis;
            DAffine3 {
                matrix3: DMat3::from_cols(x * c + y * s, y * c - x * s, frame.matrix3.z_axis),
                translation: frame.translation,
            }
        }
        JointKind::Prismatic => DAffine3 {
            matrix3: frame.matrix3,
            translation: frame.translation + frame.matrix3.z_axis * q,
        },
    }
}

/// Forward kinematics: fills `data.world_from_joint` for posture `q` (length `nv`).
///
/// `world_from_joint[i] = world_from_joint[parent(i)] * parent_from_joint_zero[i] * Rz(q_i)`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), SkeletonError> {
    check_len("q", q, model.nv())?;
    crate::fastmath::sin_cos_slice(q, &mut data.joint_sin, &mut data.joint_cos);
    // Slices of one length let the compiler drop the bounds checks on index `i`.
    let n = model.nv();
    let (parents, fixed, forms, kinds) = (
        &model.parents[..n],
        &model.parent_from_joint_zero[..n],
        &model.fixed_forms[..n],
        &model.kinds[..n],
    );
    let (sin, cos, q) = (&data.joint_sin[..n], &data.joint_cos[..n], &q[..n]);
    let w = &mut data.world_from_joint[..n];
    // The frame of joint `i - 1`, kept in registers for joint `i` when it is the parent (the
    // usual case along a chain) instead of a round trip through `w`.
    let mut prev = DAffine3::IDENTITY;
    for i in 0..n {
        let p = parents[i];
        let base = if p == NO_PARENT {
            fixed[i]
        } else if p + 1 == i {
            compose(&prev, &fixed[i], forms[i])
        } else {
            compose(&w[p], &fixed[i], forms[i])
        };
        let frame = match kinds[i] {
            JointKind::Revolute => rotate_z(base, sin[i], cos[i]),
            JointKind::Prismatic => apply_joint_motion(base, JointKind::Prismatic, q[i]),
        };
        w[i] = frame;
        prev = frame;
    }
    Ok(())
}

/// Forward kinematics of some joints only: fills `data.world_from_joint[i]` (and
/// `data.joint_sin[i]`, `data.joint_cos[i]`) for every joint `i` in `joints`, with the same
/// products as [`forward_kinematics`] and hence the same values, bit for bit. The other
/// entries are left as they were. Allocates nothing.
///
/// Preconditions: `joints` is in topological order (strictly increasing) and closed under
/// parents: every ancestor of a listed joint is listed too, as [`chains_to`] builds it.
/// A listed joint whose parent is not listed is composed with whatever transform the parent's
/// entry holds (checked in debug builds only).
///
/// Errors ([`SkeletonError::DimensionMismatch`]): `q` is not of length `nv`, `joints` names a
/// joint `>= nv` or is not strictly increasing.
pub fn forward_kinematics_subset(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    joints: &[usize],
) -> Result<(), SkeletonError> {
    check_len("q", q, model.nv())?;
    let n = model.nv();
    let mut next = 0;
    for &i in joints {
        if i >= n {
            return Err(SkeletonError::DimensionMismatch {
                what: "joints entry (must be < nv)",
                got: i,
                expected: n,
            });
        }
        if i < next {
            return Err(SkeletonError::DimensionMismatch {
                what: "joints entry (must be strictly increasing: at least the expected)",
                got: i,
                expected: next,
            });
        }
        next = i + 1;
    }
    let (parents, fixed, forms, kinds) = (
        &model.parents[..n],
        &model.parent_from_joint_zero[..n],
        &model.fixed_forms[..n],
        &model.kinds[..n],
    );
    let (sin, cos) = (&mut data.joint_sin[..n], &mut data.joint_cos[..n]);
    let w = &mut data.world_from_joint[..n];
    for (k, &i) in joints.iter().enumerate() {
        let p = parents[i];
        debug_assert!(
            p == NO_PARENT || joints[..k].binary_search(&p).is_ok(),
            "joint {i}'s parent {p} is not listed before it"
        );
        (sin[i], cos[i]) = crate::fastmath::sin_cos(q[i]);
        let base = if p == NO_PARENT {
            fixed[i]
        } else {
            compose(&w[p], &fixed[i], forms[i])
        };
        w[i] = match kinds[i] {
            JointKind::Revolute => rotate_z(base, sin[i], cos[i]),
            JointKind::Prismatic => apply_joint_motion(base, JointKind::Prismatic, q[i]),
        };
    }
    Ok(())
}

/// The joints on the chains from the roots to `ends` (every ancestor-or-self of each), in
/// topological order: the joint list of [`forward_kinematics_subset`] that computes the frames
/// of `ends`. Set-up code (allocates).
///
/// Errors: an end is not a joint of `model`.
pub fn chains_to(
    model: &Model,
    ends: impl IntoIterator<Item = usize>,
) -> Result<Vec<usize>, SkeletonError> {
    let n = model.nv();
    let mut mark = vec![false; n];
    for j in ends {
        if j >= n {
            return Err(SkeletonError::DimensionMismatch {
                what: "chain end joint index (must be < nv)",
                got: j,
                expected: n,
            });
        }
        let mut k = j;
        while k != NO_PARENT && !mark[k] {
            mark[k] = true;
            k = model.parents[k];
        }
    }
    Ok((0..n).filter(|&j| mark[j]).collect())
}

/// `frame * Rz(q)` given `sin q` and `cos q`.
#[inline(always)]
fn rotate_z(frame: DAffine3, s: f64, c: f64) -> DAffine3 {
    let x = frame.matrix3.x_axis;
    let y = frame.matrix3.y_axis;
    DAffine3 {
        matrix3: DMat3::from_cols(x * c + y * s, y * c - x * s, frame.matrix3.z_axis),
        translation: frame.translation,
    }
}

/// World position of a point given in joint `joint`'s frame (after forward kinematics).
#[inline]
pub fn point_in_world(data: &Data, joint: usize, point_in_joint: DVec3) -> DVec3 {
    data.world_from_joint[joint].transform_point3(point_in_joint)
}

/// World position of the named body point with index `point` (after forward kinematics).
#[inline]
pub fn body_point_in_world(model: &Model, data: &Data, point: usize) -> DVec3 {
    let p = &model.points[point];
    point_in_world(data, p.joint, p.point_in_joint)
}

pub(crate) fn check_len(
    what: &'static str,
    v: &[f64],
    expected: usize,
) -> Result<(), SkeletonError> {
    if v.len() != expected {
        return Err(SkeletonError::DimensionMismatch {
            what,
            got: v.len(),
            expected,
        });
    }
    Ok(())
}
