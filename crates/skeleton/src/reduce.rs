//! Model reduction: a model with some DOF locked, their bodies merged into the kept joints.
//!
//! Set-up code (it allocates): the grasp problem solves on the hand's DOF of the full body,
//! [`crate::sample_models::upper_body_21`] is the body reduced to the founding paper's 21 DOF.

use crate::data::Data;
use crate::error::SkeletonError;
use crate::kinematics::forward_kinematics;
use crate::model::{Body, Joint, Model, ModelBuilder, NO_PARENT};

/// A reduced model of `model` that keeps only the named DOF; every other DOF is locked at the
/// value it has in `q_locked` (length [`Model::nv`] of `model`). Locked joints become rigid:
/// their bodies' mass and inertia are merged into the nearest kept ancestor (or into the fixed
/// world, when no kept joint lies above them), and their points and spheres are re-attached
/// there.
///
/// Kept DOF keep their names, ranges, neutral values and stiffness, in the original order.
///
/// Errors: `q_locked` has the wrong length, a name in `keep` is not a DOF of `model`, or the
/// reduced model fails [`ModelBuilder::build`]'s checks.
pub fn reduced_model(
    model: &Model,
    keep: &[&str],
    q_locked: &[f64],
) -> Result<Model, SkeletonError> {
    if q_locked.len() != model.nv() {
        return Err(SkeletonError::DimensionMismatch {
            what: "q_locked",
            got: q_locked.len(),
            expected: model.nv(),
        });
    }
    let mut kept = vec![false; model.nv()];
    for name in keep {
        kept[model.dof_index(name)?] = true;
    }
    // World transforms at the locked posture (kept joints at zero).
    let mut q = q_locked.to_vec();
    for (qi, k) in q.iter_mut().zip(&kept) {
        if *k {
            *qi = 0.0;
        }
    }
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q)?;
    let world = data.world_from_joint;
    // Nearest kept ancestor-or-self of every joint.
    let mut owner = vec![NO_PARENT; model.nv()];
    for i in 0..model.nv() {
        owner[i] = if kept[i] {
            i
        } else if model.parents[i] == NO_PARENT {
            NO_PARENT
        } else {
            owner[model.parents[i]]
        };
    }
    let new_index: Vec<usize> = {
        let mut next = 0;
        kept.iter()
            .map(|k| {
                if *k {
                    next += 1;
                    next - 1
                } else {
                    NO_PARENT
                }
            })
            .collect()
    };
    let mut b = ModelBuilder::new();
    b.floating_base_dofs = kept[..model.floating_base_dofs]
        .iter()
        .filter(|k| **k)
        .count();
    for i in 0..model.nv() {
        if !kept[i] {
            continue;
        }
        let parent_old = if model.parents[i] == NO_PARENT {
            NO_PARENT
        } else {
            owner[model.parents[i]]
        };
        let w = world[i];
        let axis = w.matrix3.z_axis.normalize();
        b.joints.push(Joint {
            name: model.dof_names[i].clone(),
            kind: model.kinds[i],
            parent: (parent_old != NO_PARENT).then(|| new_index[parent_old]),
            origin_in_world: w.translation,
            axis_in_world: axis,
            lower: model.lower[i],
            upper: model.upper[i],
            neutral: model.neutral[i],
            range_source: model.range_sources[i].clone(),
        });
        b.frames.push(Some(w));
        b.stiffness.push(model.stiffness[i]);
        b.bodies.push(Vec::new());
    }
    for i in 0..model.nv() {
        let o = owner[i];
        if o == NO_PARENT || model.mass_kg[i] == 0.0 {
            continue;
        }
        let r = world[i].matrix3;
        b.bodies[new_index[o]].push(Body {
            mass_kg: model.mass_kg[i],
            com_in_world: world[i].transform_point3(model.com_in_joint[i]),
            inertia_com_in_world: r * model.inertia_com_in_joint[i] * r.transpose(),
        });
    }
    for s in &model.segments {
        let o = owner[s.joint];
        if o != NO_PARENT && !b.segments.iter().any(|(_, j)| *j == new_index[o]) {
            b.segments.push((s.name.clone(), new_index[o]));
        }
    }
    for p in &model.points {
        let o = owner[p.joint];
        if o != NO_PARENT {
            b.points.push((
                p.name.clone(),
                new_index[o],
                world[p.joint].transform_point3(p.point_in_joint),
            ));
        }
    }
    for s in &model.spheres {
        let o = owner[s.joint];
        if o != NO_PARENT {
            b.spheres.push((
                new_index[o],
                world[s.joint].transform_point3(s.center_in_joint),
                s.radius_m,
            ));
        }
    }
    let mut m = b.build()?;
    m.anthropometry = model.anthropometry.clone();
    m.stature_m = model.stature_m;
    Ok(m)
}
