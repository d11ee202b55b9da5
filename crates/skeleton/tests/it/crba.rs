//! Composite rigid body algorithm: properties of M(q) and agreement with the other algorithms.

use crate::common;

use common::{assert_close, cholesky, mat_vec, mixed_tree, random_posture, random_vec};
use glam::DVec3;
use skeleton::crba::crba;
use skeleton::jacobian::{frame_angular_jacobian, point_jacobian};
use skeleton::kinematics::forward_kinematics;
use skeleton::lagrangian::lagrangian_mass_matrix;
use skeleton::rnea::rnea;
use skeleton::sample_models::{Lcg, human_p50m, random_tree, upper_body_21};
use skeleton::{Data, Model, Preset, SkeletonError};

fn mass_matrix(m: &Model, d: &mut Data, q: &[f64]) -> Vec<f64> {
    forward_kinematics(m, d, q).expect("fk");
    let mut mm = vec![f64::NAN; m.nv() * m.nv()];
    crba(m, d, &mut mm).expect("crba");
    mm
}

/// Whether some body below joint `j` (or its own) has mass.
fn moves_mass(m: &Model, j: usize) -> bool {
    (j..m.nv()).any(|i| m.mass_kg[i] > 0.0 && m.is_ancestor_or_self(j, i))
}

#[test]
fn crba_is_symmetric_and_positive_definite_on_the_full_body() {
    // Every DOF of the body moves mass (the fingers and toes carry a share of de Leva's hand and
    // foot), so M is positive definite on all 105 DOF.
    let m = human_p50m();
    let n = m.nv();
    assert!((0..n).all(|j| moves_mass(&m, j)));
    let mut d = Data::new(&m);
    let mut rng = Lcg::new(17);
    for trial in 0..3 {
        let q = if trial == 0 {
            m.zero_posture()
        } else {
            random_posture(&mut rng, &m)
        };
        let mm = mass_matrix(&m, &mut d, &q);
        for i in 0..n {
            for j in 0..n {
                assert_eq!(mm[i * n + j], mm[j * n + i], "M[{i}][{j}]");
            }
        }
        assert!(
            cholesky(&mm, n).is_some(),
            "M is not positive definite (trial {trial})"
        );
    }
}

#[test]
fn crba_is_positive_definite_on_random_trees_and_the_upper_body() {
    let mut rng = Lcg::new(19);
    let mut models: Vec<Model> = (3..=12)
        .map(|n| random_tree(n, 900 + n as u64, n % 2 == 0))
        .collect();
    models.push(upper_body_21(&Preset::P50M.anthropometry()).unwrap());
    for m in &models {
        let n = m.nv();
        let mut d = Data::new(m);
        let mm = mass_matrix(m, &mut d, &random_posture(&mut rng, m));
        for i in 0..n {
            for j in 0..n {
                assert_eq!(mm[i * n + j], mm[j * n + i]);
            }
        }
        assert!(cholesky(&mm, n).is_some(), "n={n}");
    }
}

#[test]
fn crba_matches_lagrangian_mass_matrix() {
    let mut rng = Lcg::new(23);
    for prismatic_root in [false, true] {
        for n in 3..=12 {
            let m = random_tree(n, 500 + n as u64, prismatic_root);
            let q = random_posture(&mut rng, &m);
            let mut d = Data::new(&m);
            let mm = mass_matrix(&m, &mut d, &q);
            let reference = lagrangian_mass_matrix(&m, &q).unwrap();
            assert_close(
                &mm,
                &reference,
                1e-10,
                &format!("random tree n={n} prismatic={prismatic_root}"),
            );
            assert!(cholesky(&mm, n).is_some());
        }
    }
    for n in [3, 6, 12] {
        let m = mixed_tree(n, 700 + n as u64);
        let q = random_posture(&mut rng, &m);
        let mut d = Data::new(&m);
        let mm = mass_matrix(&m, &mut d, &q);
        assert_close(
            &mm,
            &lagrangian_mass_matrix(&m, &q).unwrap(),
            1e-10,
            &format!("mixed tree n={n}"),
        );
    }
    let m = upper_body_21(&Preset::P50M.anthropometry()).unwrap();
    let q = random_posture(&mut rng, &m);
    let mut d = Data::new(&m);
    let mm = mass_matrix(&m, &mut d, &q);
    assert_close(
        &mm,
        &lagrangian_mass_matrix(&m, &q).unwrap(),
        1e-10,
        "upper body",
    );
    let m = human_p50m();
    let q = random_posture(&mut rng, &m);
    let mut d = Data::new(&m);
    let mm = mass_matrix(&m, &mut d, &q);
    assert_close(
        &mm,
        &lagrangian_mass_matrix(&m, &q).unwrap(),
        1e-10,
        "full body",
    );
}

#[test]
fn crba_times_qdd_equals_rnea_difference_on_the_full_body() {
    let base = human_p50m();
    let n = base.nv();
    let mut rng = Lcg::new(29);
    let m = base
        .with_stiffness(&random_vec(&mut rng, n, 0.0, 30.0))
        .unwrap();
    let mut d = Data::new(&m);
    for _ in 0..3 {
        let q = random_posture(&mut rng, &m);
        let qdd = random_vec(&mut rng, n, -5.0, 5.0);
        let zeros = vec![0.0; n];
        let mm = mass_matrix(&m, &mut d, &q);
        let mut with_acc = vec![0.0; n];
        rnea(&m, &mut d, &q, &zeros, &qdd, &[], &mut with_acc).unwrap();
        let mut at_rest = vec![0.0; n];
        rnea(&m, &mut d, &q, &zeros, &zeros, &[], &mut at_rest).unwrap();
        let diff: Vec<f64> = with_acc.iter().zip(&at_rest).map(|(a, b)| a - b).collect();
        assert_close(
            &mat_vec(&mm, &qdd),
            &diff,
            1e-10,
            "M qdd vs rnea(q,0,qdd) - rnea(q,0,0)",
        );
    }
}

fn kinetic_energy_from_jacobians(m: &Model, d: &Data, qd: &[f64]) -> f64 {
    let n = m.nv();
    let mut jv = vec![DVec3::ZERO; n];
    let mut jw = vec![DVec3::ZERO; n];
    let mut ke = 0.0;
    for i in 0..n {
        if m.mass_kg[i] == 0.0 {
            continue;
        }
        point_jacobian(m, d, i, m.com_in_joint[i], &mut jv);
        frame_angular_jacobian(m, d, i, &mut jw);
        let v: DVec3 = jv.iter().zip(qd).map(|(c, r)| *c * *r).sum();
        let w: DVec3 = jw.iter().zip(qd).map(|(c, r)| *c * *r).sum();
        let rot = d.world_from_joint[i].matrix3;
        let inertia = rot * m.inertia_com_in_joint[i] * rot.transpose();
        ke += 0.5 * m.mass_kg[i] * v.length_squared() + 0.5 * w.dot(inertia * w);
    }
    ke
}

#[test]
fn kinetic_energy_equals_the_sum_over_bodies() {
    let mut rng = Lcg::new(31);
    let models = [
        human_p50m(),
        random_tree(9, 3, true),
        random_tree(12, 4, false),
    ];
    for m in &models {
        let n = m.nv();
        let mut d = Data::new(m);
        let q = random_posture(&mut rng, m);
        let qd = random_vec(&mut rng, n, -2.0, 2.0);
        let mm = mass_matrix(m, &mut d, &q);
        let quadratic = 0.5
            * qd.iter()
                .zip(mat_vec(&mm, &qd))
                .map(|(a, b)| a * b)
                .sum::<f64>();
        let bodies = kinetic_energy_from_jacobians(m, &d, &qd);
        assert!(bodies > 0.0);
        assert!(
            (quadratic - bodies).abs() <= 1e-10 * bodies,
            "n={n}: {quadratic} vs {bodies}"
        );
    }
}

#[test]
fn crba_rejects_mismatched_lengths() {
    let m = random_tree(5, 1, false);
    let mut d = Data::new(&m);
    let mut wrong = vec![0.0; 24];
    assert!(matches!(
        crba(&m, &mut d, &mut wrong),
        Err(SkeletonError::DimensionMismatch { .. })
    ));
    let other = random_tree(4, 2, false);
    let mut d_other = Data::new(&other);
    let mut mm = vec![0.0; 25];
    assert!(matches!(
        crba(&m, &mut d_other, &mut mm),
        Err(SkeletonError::DimensionMismatch { .. })
    ));
    assert!(crba(&m, &mut d, &mut mm).is_ok());
}
