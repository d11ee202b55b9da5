//! Linear blend skinning of the avatar: the bind-pose mesh deformed by the joint frames of a
//! posture.
//!
//! For joint `j`, the skinning transform is `world_from_joint[j] * joint_from_world_zero[j]`:
//! it carries a point bound in the zero posture to where joint `j`'s frame takes it now. A
//! vertex moves by the weighted sum of its joints' transforms,
//! `p = sum_k w_k M_{j_k} p_bind`, and its normal by the same blend of the linear parts
//! (renormalised; the transforms are rigid, so this is the usual LBS normal).

use glam::{Affine3A, Vec3, Vec3A};
use skeleton::{Data, Model};

use crate::avatar::AvatarMesh;

/// Fills `out` (resized to the model's joint count) with each joint's skinning transform for
/// the posture whose forward kinematics is in `data` (call
/// [`skeleton::kinematics::forward_kinematics`] first).
pub fn skinning_transforms(model: &Model, data: &Data, mesh: &AvatarMesh, out: &mut Vec<Affine3A>) {
    out.resize(model.nv(), Affine3A::IDENTITY);
    for (j, m) in out.iter_mut().enumerate() {
        let world = data.world_from_joint[j];
        let bind_inv = mesh
            .joint_from_world_zero
            .get(j)
            .copied()
            .unwrap_or(glam::DAffine3::IDENTITY);
        let t = world * bind_inv;
        *m = Affine3A {
            matrix3: t.matrix3.as_mat3().into(),
            translation: t.translation.as_vec3().into(),
        };
    }
}

/// Deforms the mesh: writes skinned positions and unit normals (resized to the vertex count).
/// `transforms` comes from [`skinning_transforms`]; joints beyond its length count as
/// identity.
pub fn skin_mesh(
    mesh: &AvatarMesh,
    transforms: &[Affine3A],
    positions: &mut Vec<Vec3>,
    normals: &mut Vec<Vec3>,
) {
    let n = mesh.positions.len();
    positions.resize(n, Vec3::ZERO);
    normals.resize(n, Vec3::Z);
    let get = |j: u16| {
        transforms
            .get(j as usize)
            .copied()
            .unwrap_or(Affine3A::IDENTITY)
    };
    for i in 0..n {
        let skin = &mesh.skin[i];
        let p = Vec3A::from(mesh.positions[i]);
        let nb = Vec3A::from(mesh.normals[i]);
        let (pos, nor) = if skin.weights[1] == 0.0 {
            let m = get(skin.joints[0]);
            (m.transform_point3a(p), m.transform_vector3a(nb))
        } else {
            let mut pos = Vec3A::ZERO;
            let mut nor = Vec3A::ZERO;
            for k in 0..skin.joints.len() {
                let w = skin.weights[k];
                if w == 0.0 {
                    continue;
                }
                let m = get(skin.joints[k]);
                pos += m.transform_point3a(p) * w;
                nor += m.transform_vector3a(nb) * w;
            }
            (pos, nor)
        };
        positions[i] = pos.into();
        normals[i] = nor.normalize_or(nb).into();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::build_avatar;
    use skeleton::kinematics::forward_kinematics;
    use skeleton::sample_models::human_p50m;

    fn skin_at(model: &Model, mesh: &AvatarMesh, q: &[f64]) -> (Vec<Vec3>, Vec<Vec3>) {
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, q).unwrap();
        let mut t = Vec::new();
        skinning_transforms(model, &data, mesh, &mut t);
        let (mut p, mut n) = (Vec::new(), Vec::new());
        skin_mesh(mesh, &t, &mut p, &mut n);
        (p, n)
    }

    #[test]
    fn zero_posture_gives_the_bind_mesh() {
        let model = human_p50m();
        let mesh = build_avatar(&model).unwrap();
        let (p, n) = skin_at(&model, &mesh, &model.zero_posture());
        for i in 0..p.len() {
            assert!((p[i] - mesh.positions[i]).length() < 1e-5);
            assert!((n[i] - mesh.normals[i]).length() < 1e-4);
        }
    }

    #[test]
    fn a_rotated_and_moved_root_moves_every_vertex_rigidly() {
        let model = human_p50m();
        let mesh = build_avatar(&model).unwrap();
        let mut q = model.zero_posture();
        let names = ["pelvis_tx", "pelvis_ty", "pelvis_rz", "pelvis_ry"];
        let values = [0.3, -0.2, 0.7, 0.25];
        for (name, v) in names.iter().zip(values) {
            q[model.dof_index(name).unwrap()] = v;
        }
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, &q).unwrap();
        // The rigid motion of the root frame relative to the zero posture.
        let root = model.dof_index("pelvis_rx").unwrap();
        let motion = data.world_from_joint[root] * model.world_from_joint_zero[root].inverse();
        let (p, n) = skin_at(&model, &mesh, &q);
        for i in 0..p.len() {
            let expected = motion
                .transform_point3(mesh.positions[i].as_dvec3())
                .as_vec3();
            assert!((p[i] - expected).length() < 1e-4, "vertex {i}");
            let en = motion
                .transform_vector3(mesh.normals[i].as_dvec3())
                .as_vec3();
            assert!((n[i] - en).length() < 1e-3);
        }
        // And the motion really moved things.
        assert!((p[0] - mesh.positions[0]).length() > 0.1);
    }

    #[test]
    fn bending_the_elbow_moves_the_hand_not_the_upper_arm() {
        let model = human_p50m();
        let mesh = build_avatar(&model).unwrap();
        let mut q = model.zero_posture();
        q[model.dof_index("r_elbow_flexion").unwrap()] = 1.5;
        let (p, _) = skin_at(&model, &mesh, &q);
        let hand = mesh.part("r_palm").unwrap();
        let moved = (hand.vertices.start..hand.vertices.end)
            .map(|i| (p[i as usize] - mesh.positions[i as usize]).length())
            .fold(f32::MAX, f32::min);
        assert!(moved > 0.1, "the hand moved only {moved} m");
        let trunk = mesh.part("trunk").unwrap();
        let still = (trunk.vertices.start..trunk.vertices.end)
            .map(|i| (p[i as usize] - mesh.positions[i as usize]).length())
            .fold(0.0, f32::max);
        assert!(still < 1e-5);
        // The bent forearm points forward (+X): the fingertips end up in front of the body.
        let tip = mesh.part("r_middle").unwrap();
        let x = (tip.vertices.start..tip.vertices.end)
            .map(|i| p[i as usize].x)
            .fold(f32::MIN, f32::max);
        assert!(x > 0.25, "fingertips at x = {x}");
    }
}
