//! Forward kinematics, Jacobians and the centre of mass against finite differences.

use glam::DVec3;
use skeleton::com::{center_of_mass, com_jacobian, potential_energy, potential_energy_gradient};
use skeleton::jacobian::{frame_angular_jacobian, point_jacobian};
use skeleton::kinematics::{
    body_point_in_world, chains_to, forward_kinematics, forward_kinematics_subset,
};
use skeleton::sample_models::{Lcg, human_p50m, planar_arm, random_tree, upper_body_21};
use skeleton::{Data, Model, Preset};

fn random_posture(m: &Model, rng: &mut Lcg) -> Vec<f64> {
    (0..m.nv())
        .map(|i| {
            let (lo, hi) = (m.lower[i].max(-1.5), m.upper[i].min(1.5));
            rng.range(lo, hi)
        })
        .collect()
}

fn models() -> Vec<Model> {
    vec![
        planar_arm(3, 0.3, 1.0),
        random_tree(8, 1, true),
        random_tree(12, 2, false),
        upper_body_21(&Preset::P5F.anthropometry()).expect("upper body"),
        human_p50m(),
    ]
}

#[test]
fn planar_arm_tip_matches_closed_form() {
    let m = planar_arm(2, 0.5, 1.0);
    let mut d = Data::new(&m);
    let (a, b) = (0.3, -0.7);
    forward_kinematics(&m, &mut d, &[a, b]).expect("fk");
    let tip = body_point_in_world(&m, &d, m.point_index("tip").expect("tip"));
    // Rotation about +Y turns +X towards -Z.
    let expect = DVec3::new(
        0.5 * a.cos() + 0.5 * (a + b).cos(),
        0.0,
        -(0.5 * a.sin() + 0.5 * (a + b).sin()),
    );
    assert!(tip.distance(expect) < 1e-12, "{tip} vs {expect}");
}

#[test]
fn point_jacobians_match_central_differences() {
    let mut rng = Lcg::new(7);
    for m in models() {
        let mut d = Data::new(&m);
        let mut jac = vec![DVec3::ZERO; m.nv()];
        for _ in 0..3 {
            let q = random_posture(&m, &mut rng);
            for (pi, p) in m.points.iter().enumerate().step_by(3) {
                forward_kinematics(&m, &mut d, &q).expect("fk");
                point_jacobian(&m, &d, p.joint, p.point_in_joint, &mut jac);
                let h = 1e-6;
                for j in 0..m.nv() {
                    let mut qp = q.clone();
                    qp[j] += h;
                    forward_kinematics(&m, &mut d, &qp).expect("fk");
                    let xp = body_point_in_world(&m, &d, pi);
                    qp[j] -= 2.0 * h;
                    forward_kinematics(&m, &mut d, &qp).expect("fk");
                    let xm = body_point_in_world(&m, &d, pi);
                    let fd = (xp - xm) / (2.0 * h);
                    assert!(
                        (fd - jac[j]).length() < 1e-7,
                        "point {} dof {}: {fd} vs {}",
                        p.name,
                        m.dof_names[j],
                        jac[j]
                    );
                }
            }
        }
    }
}

#[test]
fn angular_jacobian_matches_rotation_differences() {
    let mut rng = Lcg::new(11);
    for m in models() {
        let mut d = Data::new(&m);
        let mut jac = vec![DVec3::ZERO; m.nv()];
        let q = random_posture(&m, &mut rng);
        for seg in (0..m.nv()).step_by(5) {
            forward_kinematics(&m, &mut d, &q).expect("fk");
            frame_angular_jacobian(&m, &d, seg, &mut jac);
            let r0 = d.world_from_joint[seg].matrix3;
            let h = 1e-6;
            for j in 0..m.nv() {
                let mut qp = q.clone();
                qp[j] += h;
                forward_kinematics(&m, &mut d, &qp).expect("fk");
                let rp = d.world_from_joint[seg].matrix3;
                // dR/dq R^T = [omega]x
                let w = (rp - r0) * r0.transpose() * (1.0 / h);
                let omega = DVec3::new(w.y_axis.z, w.z_axis.x, w.x_axis.y);
                assert!(
                    (omega - jac[j]).length() < 1e-5,
                    "frame {seg} dof {j}: {omega} vs {}",
                    jac[j]
                );
            }
        }
    }
}

#[test]
fn jacobian_times_velocity_is_the_fk_velocity() {
    let mut rng = Lcg::new(3);
    for m in models() {
        let mut d = Data::new(&m);
        let mut jac = vec![DVec3::ZERO; m.nv()];
        let q = random_posture(&m, &mut rng);
        let qd: Vec<f64> = (0..m.nv()).map(|_| rng.range(-2.0, 2.0)).collect();
        for (pi, p) in m.points.iter().enumerate().step_by(4) {
            forward_kinematics(&m, &mut d, &q).expect("fk");
            point_jacobian(&m, &d, p.joint, p.point_in_joint, &mut jac);
            let v: DVec3 = jac.iter().zip(&qd).map(|(c, r)| *c * *r).sum();
            // Velocity from FK along the path q(t) = q + t qd, by central differences in time.
            let h = 1e-6;
            let at = |t: f64, d: &mut Data| {
                let qt: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + t * b).collect();
                forward_kinematics(&m, d, &qt).expect("fk");
                body_point_in_world(&m, d, pi)
            };
            let fd = (at(h, &mut d) - at(-h, &mut d)) / (2.0 * h);
            assert!(
                (fd - v).length() < 1e-6 * (1.0 + v.length()),
                "{}: {fd} vs {v}",
                p.name
            );
        }
    }
}

#[test]
fn com_jacobian_and_energy_gradient_match_differences() {
    let mut rng = Lcg::new(5);
    for m in models() {
        let mut d = Data::new(&m);
        let mut jac = vec![DVec3::ZERO; m.nv()];
        let mut grad = vec![0.0; m.nv()];
        let q = random_posture(&m, &mut rng);
        forward_kinematics(&m, &mut d, &q).expect("fk");
        let c = com_jacobian(&m, &mut d, &mut jac);
        assert!(c.distance(center_of_mass(&m, &d)) < 1e-12);
        potential_energy_gradient(&m, &mut d, &mut grad);
        let h = 1e-6;
        for j in 0..m.nv() {
            let mut qp = q.clone();
            qp[j] += h;
            forward_kinematics(&m, &mut d, &qp).expect("fk");
            let (cp, vp) = (center_of_mass(&m, &d), potential_energy(&m, &d));
            qp[j] -= 2.0 * h;
            forward_kinematics(&m, &mut d, &qp).expect("fk");
            let (cm, vm) = (center_of_mass(&m, &d), potential_energy(&m, &d));
            assert!(((cp - cm) / (2.0 * h) - jac[j]).length() < 1e-7);
            assert!(((vp - vm) / (2.0 * h) - grad[j]).abs() < 1e-5 * (1.0 + grad[j].abs()));
        }
    }
}

#[test]
fn wrong_length_posture_is_an_error() {
    let m = planar_arm(3, 0.3, 1.0);
    let mut d = Data::new(&m);
    assert!(forward_kinematics(&m, &mut d, &[0.0; 2]).is_err());
}

#[test]
fn left_and_right_are_mirror_images() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let mut rng = Lcg::new(9);
    // Same anatomical angles on both sides give mirrored points.
    let mut q = m.zero_posture();
    for i in 0..m.nv() {
        if let Some(rest) = m.dof_names[i].strip_prefix("l_") {
            let v = rng.range(m.lower[i], m.upper[i]);
            q[i] = v;
            q[m.dof_index(&format!("r_{rest}")).expect("right twin")] = v;
        }
    }
    forward_kinematics(&m, &mut d, &q).expect("fk");
    for (i, p) in m.points.iter().enumerate() {
        if let Some(rest) = p.name.strip_prefix("l_") {
            let l = body_point_in_world(&m, &d, i);
            let r = body_point_in_world(&m, &d, m.point_index(&format!("r_{rest}")).expect("twin"));
            assert!(l.distance(DVec3::new(r.x, -r.y, r.z)) < 1e-12, "{}", p.name);
        }
    }
}

#[test]
fn anatomical_signs() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let at = |d: &mut Data, dof: &str, v: f64, point: &str| {
        let mut q = m.zero_posture();
        q[m.dof_index(dof).expect("dof")] = v;
        forward_kinematics(&m, d, &q).expect("fk");
        body_point_in_world(&m, d, m.point_index(point).expect("point"))
    };
    for side in ["l", "r"] {
        let s = if side == "l" { 1.0 } else { -1.0 };
        let w0 = at(
            &mut d,
            &format!("{side}_shoulder_flexion"),
            0.0,
            &format!("{side}_wrist"),
        );
        // Flexion brings the hand forward, abduction sideways and out.
        assert!(
            at(
                &mut d,
                &format!("{side}_shoulder_flexion"),
                1.0,
                &format!("{side}_wrist")
            )
            .x > w0.x + 0.2
        );
        assert!(
            s * at(
                &mut d,
                &format!("{side}_shoulder_abduction"),
                1.0,
                &format!("{side}_wrist")
            )
            .y > s * w0.y + 0.2
        );
        assert!(
            at(
                &mut d,
                &format!("{side}_elbow_flexion"),
                1.5,
                &format!("{side}_wrist")
            )
            .x > w0.x + 0.2
        );
        assert!(
            at(
                &mut d,
                &format!("{side}_hip_flexion"),
                1.0,
                &format!("{side}_ankle")
            )
            .x > 0.3
        );
        assert!(
            at(
                &mut d,
                &format!("{side}_knee_flexion"),
                1.0,
                &format!("{side}_ankle")
            )
            .x < -0.2
        );
        // Finger flexion moves the fingertip towards the palm (medially for the hanging arm).
        let tip0 = at(
            &mut d,
            &format!("{side}_index_mcp_flexion"),
            0.0,
            &format!("{side}_index_tip"),
        );
        let tip1 = at(
            &mut d,
            &format!("{side}_index_mcp_flexion"),
            1.2,
            &format!("{side}_index_tip"),
        );
        assert!(s * (tip0.y - tip1.y) > 0.03, "{side}: {tip0} -> {tip1}");
    }
    let h0 = at(&mut d, "t12l1_flexion", 0.0, "head_top");
    assert!(at(&mut d, "t12l1_flexion", 0.5, "head_top").x > h0.x + 0.1);
    assert!(at(&mut d, "l4l5_lateral_bending", 0.3, "head_top").y > 0.1);
    let e0 = at(&mut d, "neck_axial_rotation", 0.5, "eyes");
    assert!(
        e0.y > 0.01,
        "axial rotation turns the head to the left: {e0}"
    );
}

#[test]
fn the_subset_kinematics_equals_the_full_one_on_its_joints() {
    let mut rng = Lcg::new(23);
    for m in models() {
        let n = m.nv();
        let (mut full, mut part) = (Data::new(&m), Data::new(&m));
        for trial in 0..6 {
            let q = random_posture(&m, &mut rng);
            // A few chain ends, the last trials with every joint or none.
            let ends: Vec<usize> = match trial {
                4 => (0..n).collect(),
                5 => Vec::new(),
                _ => (0..1 + trial)
                    .map(|_| ((rng.next_f64() * n as f64) as usize).min(n - 1))
                    .collect(),
            };
            let joints = chains_to(&m, ends.iter().copied()).expect("chains");
            assert!(joints.windows(2).all(|w| w[0] < w[1]));
            for &e in &ends {
                assert!(joints.contains(&e));
                let p = m.parents[e];
                assert!(p == skeleton::model::NO_PARENT || joints.contains(&p));
            }
            forward_kinematics(&m, &mut full, &q).expect("fk");
            // Stale entries elsewhere: the subset writes only its joints.
            part.world_from_joint.fill(glam::DAffine3::ZERO);
            forward_kinematics_subset(&m, &mut part, &q, &joints).expect("subset fk");
            for i in 0..n {
                if joints.contains(&i) {
                    assert_eq!(
                        part.world_from_joint[i], full.world_from_joint[i],
                        "joint {i}"
                    );
                    assert_eq!(part.joint_sin[i], full.joint_sin[i]);
                    assert_eq!(part.joint_cos[i], full.joint_cos[i]);
                } else {
                    assert_eq!(part.world_from_joint[i], glam::DAffine3::ZERO, "joint {i}");
                }
            }
        }
    }
}

#[test]
fn the_subset_kinematics_rejects_bad_joint_lists() {
    let m = planar_arm(3, 0.3, 1.0);
    let mut d = Data::new(&m);
    let q = m.zero_posture();
    assert!(forward_kinematics_subset(&m, &mut d, &q, &[0, 1, 3]).is_err());
    assert!(forward_kinematics_subset(&m, &mut d, &q, &[0, 2, 1]).is_err());
    assert!(forward_kinematics_subset(&m, &mut d, &q, &[0, 0]).is_err());
    assert!(forward_kinematics_subset(&m, &mut d, &q[..2], &[0]).is_err());
    assert!(forward_kinematics_subset(&m, &mut d, &q, &[0, 1, 2]).is_ok());
    assert!(chains_to(&m, [3]).is_err());
    assert_eq!(chains_to(&m, [2]).expect("chain"), vec![0, 1, 2]);
}

#[test]
fn forward_kinematics_equals_the_chain_of_full_products() {
    // The transforms composed as `(world(parent) * parent_from_joint_zero) * Rz(q)` with
    // glam's full product, against the kinematics that permutes columns for the joints turned by
    // multiples of 90 degrees: equal values (`==`: only the sign of a zero may differ).
    let mut models = vec![human_p50m()];
    for seed in 1..4 {
        models.push(skeleton::sample_models::random_tree(
            30,
            seed,
            seed % 2 == 0,
        ));
    }
    for m in &models {
        let mut rng = Lcg::new(11);
        for _ in 0..20 {
            let q: Vec<f64> = (0..m.nv())
                .map(|i| rng.range(m.lower[i].max(-3.0), m.upper[i].min(3.0)))
                .collect();
            let mut d = Data::new(m);
            forward_kinematics(m, &mut d, &q).expect("fk");
            let mut world = Vec::with_capacity(m.nv());
            for i in 0..m.nv() {
                let fixed = m.parent_from_joint_zero[i];
                let base = match m.parents[i] {
                    skeleton::model::NO_PARENT => fixed,
                    p => world[p] * fixed,
                };
                // Then the joint's own motion on the columns, as the kinematics applies it.
                let (s, c) = skeleton::fastmath::sin_cos(q[i]);
                let (x, y, z) = (
                    base.matrix3.x_axis,
                    base.matrix3.y_axis,
                    base.matrix3.z_axis,
                );
                let w = match m.kinds[i] {
                    skeleton::JointKind::Revolute => glam::DAffine3 {
                        matrix3: glam::DMat3::from_cols(x * c + y * s, y * c - x * s, z),
                        translation: base.translation,
                    },
                    skeleton::JointKind::Prismatic => glam::DAffine3 {
                        matrix3: base.matrix3,
                        translation: base.translation + z * q[i],
                    },
                };
                world.push(w);
                let got = d.world_from_joint[i];
                assert!(
                    got.matrix3 == w.matrix3 && got.translation == w.translation,
                    "joint {i} ({}): {got:?} against {w:?}",
                    m.dof_names[i]
                );
            }
        }
    }
}
