//! The Lagrangian reference itself, against forward kinematics and a closed-form two-link arm.

use crate::common;

use common::{assert_close, random_posture};
use skeleton::kinematics::forward_kinematics;
use skeleton::lagrangian::{homogeneous, lagrangian_terms, lagrangian_torques, transform};
use skeleton::sample_models::{Lcg, planar_arm, random_tree};
use skeleton::{Data, GRAVITY_MPS2, PointLoad, SkeletonError};

#[test]
fn chain_transforms_equal_forward_kinematics() {
    let mut rng = Lcg::new(1);
    for prismatic_root in [false, true] {
        let m = random_tree(10, 9, prismatic_root);
        let q = random_posture(&mut rng, &m);
        let mut d = Data::new(&m);
        forward_kinematics(&m, &mut d, &q).unwrap();
        for i in 0..m.nv() {
            let t = transform(&m, &q, i);
            let fk = homogeneous(&d.world_from_joint[i]);
            assert_close(
                t.as_flattened(),
                fk.as_flattened(),
                1e-12,
                &format!("T_{i}"),
            );
        }
    }
}

#[test]
fn two_link_arm_matches_the_closed_form_equations() {
    let (l, mass) = (0.7, 2.5);
    let m = planar_arm(2, l, mass);
    let (lc, inertia) = (0.5 * l, mass * l * l / 12.0);
    let (q, qd, qdd): ([f64; 2], [f64; 2], [f64; 2]) = ([0.4, -1.1], [1.3, -0.8], [0.6, 2.0]);
    let (s2, c2) = q[1].sin_cos();
    let m11 = 2.0 * inertia + mass * lc * lc + mass * (l * l + lc * lc + 2.0 * l * lc * c2);
    let m12 = inertia + mass * (lc * lc + l * lc * c2);
    let m22 = inertia + mass * lc * lc;
    let h = mass * l * lc * s2;
    let v = [
        -h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
        h * qd[0] * qd[0],
    ];
    // Joints turn about +Y, so a positive angle lowers the arm (link direction (cos q, 0, -sin q)).
    let g1 =
        -GRAVITY_MPS2 * ((mass * lc + mass * l) * q[0].cos() + mass * lc * (q[0] + q[1]).cos());
    let g2 = -GRAVITY_MPS2 * mass * lc * (q[0] + q[1]).cos();
    let terms = lagrangian_terms(&m, &q, &qd, &[]).unwrap();
    assert_close(&terms.mass_matrix, &[m11, m12, m12, m22], 1e-12, "M");
    assert_close(&terms.velocity_torques, &v, 1e-12, "V");
    assert_close(&terms.gravity_torques, &[g1, g2], 1e-12, "G");
    let tau = lagrangian_torques(&m, &q, &qd, &qdd, &[]).unwrap();
    let expected = [
        m11 * qdd[0] + m12 * qdd[1] + v[0] + g1,
        m12 * qdd[0] + m22 * qdd[1] + v[1] + g2,
    ];
    assert_close(&tau, &expected, 1e-12, "tau");
}

#[test]
fn lagrangian_rejects_mismatched_lengths() {
    let m = random_tree(4, 1, false);
    let ok = [0.0; 4];
    let short = [0.0; 3];
    let mismatch = |r: Result<Vec<f64>, SkeletonError>| {
        matches!(r, Err(SkeletonError::DimensionMismatch { .. }))
    };
    assert!(lagrangian_torques(&m, &ok, &ok, &ok, &[]).is_ok());
    assert!(mismatch(lagrangian_torques(&m, &short, &ok, &ok, &[])));
    assert!(mismatch(lagrangian_torques(&m, &ok, &short, &ok, &[])));
    assert!(mismatch(lagrangian_torques(&m, &ok, &ok, &short, &[])));
    let far = PointLoad::weight(4, glam::DVec3::ZERO, 1.0);
    assert!(mismatch(lagrangian_torques(&m, &ok, &ok, &ok, &[far])));
}
