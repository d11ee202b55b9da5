//! Recursive Newton-Euler inverse dynamics against the Lagrangian reference and energy.

use crate::common;

use common::{assert_close, mixed_tree, random_loads, random_posture, random_vec};
use glam::DVec3;
use skeleton::com::{potential_energy, potential_energy_gradient};
use skeleton::kinematics::forward_kinematics;
use skeleton::lagrangian::lagrangian_torques;
use skeleton::rnea::{gravity_torques, rnea, static_torques};
use skeleton::sample_models::{Lcg, human_p50m, random_tree, upper_body_21};
use skeleton::{Data, GRAVITY, Model, PointLoad, Preset, SkeletonError};

fn rnea_vec(m: &Model, q: &[f64], qd: &[f64], qdd: &[f64], loads: &[PointLoad]) -> Vec<f64> {
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, q).expect("fk");
    let mut tau = vec![0.0; m.nv()];
    rnea(m, &mut d, q, qd, qdd, loads, &mut tau).expect("rnea");
    tau
}

#[test]
fn rnea_matches_lagrangian_on_random_trees() {
    for prismatic_root in [false, true] {
        for n in 3..=12 {
            for seed in 0..3 {
                let base = random_tree(n, 100 * n as u64 + seed, prismatic_root);
                let mut rng = Lcg::new(7 + seed + 31 * n as u64);
                let m = base
                    .with_stiffness(&random_vec(&mut rng, n, 0.0, 50.0))
                    .unwrap();
                let q = random_posture(&mut rng, &m);
                let qd = random_vec(&mut rng, n, -2.0, 2.0);
                let qdd = random_vec(&mut rng, n, -5.0, 5.0);
                let loads = random_loads(&mut rng, &m, 3);
                let tau = rnea_vec(&m, &q, &qd, &qdd, &loads);
                let reference = lagrangian_torques(&m, &q, &qd, &qdd, &loads).unwrap();
                assert_close(
                    &tau,
                    &reference,
                    1e-9,
                    &format!("n={n} seed={seed} prismatic={prismatic_root}"),
                );
            }
        }
    }
}

#[test]
fn rnea_matches_lagrangian_with_prismatic_joints_on_rotating_parents() {
    for n in [3, 5, 8, 12] {
        for seed in 0..3 {
            let base = mixed_tree(n, 1000 + 10 * n as u64 + seed);
            let mut rng = Lcg::new(3 + seed + 17 * n as u64);
            let m = base
                .with_stiffness(&random_vec(&mut rng, n, 0.0, 50.0))
                .unwrap();
            let q = random_posture(&mut rng, &m);
            let qd = random_vec(&mut rng, n, -2.0, 2.0);
            let qdd = random_vec(&mut rng, n, -5.0, 5.0);
            let loads = random_loads(&mut rng, &m, 2);
            let tau = rnea_vec(&m, &q, &qd, &qdd, &loads);
            let reference = lagrangian_torques(&m, &q, &qd, &qdd, &loads).unwrap();
            assert_close(
                &tau,
                &reference,
                1e-9,
                &format!("mixed tree n={n} seed={seed}"),
            );
        }
    }
}

#[test]
fn rnea_matches_lagrangian_on_upper_body_with_hand_load() {
    let base = upper_body_21(&Preset::P50M.anthropometry()).unwrap();
    let n = base.nv();
    assert_eq!(n, 21);
    let mut rng = Lcg::new(21);
    let m = base
        .with_stiffness(&random_vec(&mut rng, n, 0.0, 20.0))
        .unwrap();
    let palm = &m.points[m.point_index("r_palm").unwrap()];
    let hand_load = PointLoad::weight(palm.joint, palm.point_in_joint, 9.0);
    assert_eq!(hand_load.force_in_world, GRAVITY * 9.0);
    for _ in 0..3 {
        let q = random_posture(&mut rng, &m);
        let qd = random_vec(&mut rng, n, -2.0, 2.0);
        let qdd = random_vec(&mut rng, n, -5.0, 5.0);
        let tau = rnea_vec(&m, &q, &qd, &qdd, &[hand_load]);
        let reference = lagrangian_torques(&m, &q, &qd, &qdd, &[hand_load]).unwrap();
        assert_close(&tau, &reference, 1e-9, "upper body, 9 kg hand load");
    }
}

#[test]
fn rnea_matches_lagrangian_on_the_full_body() {
    let base = human_p50m();
    let n = base.nv();
    let mut rng = Lcg::new(77);
    let m = base
        .with_stiffness(&random_vec(&mut rng, n, 0.0, 20.0))
        .unwrap();
    let q = random_posture(&mut rng, &m);
    let qd = random_vec(&mut rng, n, -2.0, 2.0);
    let qdd = random_vec(&mut rng, n, -5.0, 5.0);
    let loads = random_loads(&mut rng, &m, 4);
    let tau = rnea_vec(&m, &q, &qd, &qdd, &loads);
    let reference = lagrangian_torques(&m, &q, &qd, &qdd, &loads).unwrap();
    assert_close(&tau, &reference, 1e-9, "full body");
}

#[test]
fn carried_point_mass_matches_lagrangian_and_equals_point_load_at_rest() {
    let m = upper_body_21(&Preset::P50M.anthropometry()).unwrap();
    let n = m.nv();
    let palm = &m.points[m.point_index("r_palm").unwrap()];
    let loaded = m
        .with_point_mass(palm.joint, palm.point_in_joint, 9.0)
        .unwrap();
    assert!((loaded.total_mass_kg() - m.total_mass_kg() - 9.0).abs() < 1e-12);
    let mut rng = Lcg::new(5);
    let q = random_posture(&mut rng, &m);
    let qd = random_vec(&mut rng, n, -2.0, 2.0);
    let qdd = random_vec(&mut rng, n, -5.0, 5.0);
    // In motion the carried mass's inertia counts: compare with the reference on the new model.
    let tau = rnea_vec(&loaded, &q, &qd, &qdd, &[]);
    let reference = lagrangian_torques(&loaded, &q, &qd, &qdd, &[]).unwrap();
    assert_close(&tau, &reference, 1e-9, "upper body carrying 9 kg");
    // At rest the carried mass is the same as its weight applied as a point load.
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &q).unwrap();
    let mut with_load = vec![0.0; n];
    static_torques(
        &m,
        &mut d,
        &q,
        &[PointLoad::weight(palm.joint, palm.point_in_joint, 9.0)],
        &mut with_load,
    )
    .unwrap();
    let mut dl = Data::new(&loaded);
    forward_kinematics(&loaded, &mut dl, &q).unwrap();
    let mut with_mass = vec![0.0; n];
    static_torques(&loaded, &mut dl, &q, &[], &mut with_mass).unwrap();
    assert_close(&with_mass, &with_load, 1e-12, "point mass vs point load");
    assert!(m.with_point_mass(n, DVec3::ZERO, 1.0).is_err());
    assert!(m.with_point_mass(0, DVec3::ZERO, -1.0).is_err());
    assert!(m.with_point_mass(0, DVec3::NAN, 1.0).is_err());
}

#[test]
fn static_and_gravity_torques_are_rnea_at_rest() {
    let base = human_p50m();
    let n = base.nv();
    let mut rng = Lcg::new(3);
    let m = base
        .with_stiffness(&random_vec(&mut rng, n, 0.0, 30.0))
        .unwrap();
    let q = random_posture(&mut rng, &m);
    let zeros = vec![0.0; n];
    let loads = random_loads(&mut rng, &m, 4);
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &q).unwrap();
    let mut stat = vec![0.0; n];
    static_torques(&m, &mut d, &q, &loads, &mut stat).unwrap();
    let mut dynamic = vec![0.0; n];
    rnea(&m, &mut d, &q, &zeros, &zeros, &loads, &mut dynamic).unwrap();
    assert_close(&stat, &dynamic, 1e-12, "static_torques vs rnea at rest");
    let mut grav = vec![0.0; n];
    gravity_torques(&m, &mut d, &q, &mut grav).unwrap();
    let no_stiffness = base.clone();
    let mut d0 = Data::new(&no_stiffness);
    forward_kinematics(&no_stiffness, &mut d0, &q).unwrap();
    let mut plain = vec![0.0; n];
    rnea(&no_stiffness, &mut d0, &q, &zeros, &zeros, &[], &mut plain).unwrap();
    assert_close(
        &grav,
        &plain,
        1e-12,
        "gravity_torques vs rnea at rest without stiffness",
    );
}

fn check_gravity_is_potential_gradient(m: &Model, q: &[f64], what: &str) {
    let n = m.nv();
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, q).expect("fk");
    let mut g = vec![0.0; n];
    gravity_torques(m, &mut d, q, &mut g).expect("gravity");
    let mut grad = vec![0.0; n];
    potential_energy_gradient(m, &mut d, &mut grad);
    assert_close(
        &g,
        &grad,
        1e-12,
        &format!("{what}: gravity vs potential gradient"),
    );
    let h = 1e-6;
    let mut fd = vec![0.0; n];
    let mut qh = q.to_vec();
    for j in 0..n {
        qh[j] = q[j] + h;
        forward_kinematics(m, &mut d, &qh).expect("fk");
        let up = potential_energy(m, &d);
        qh[j] = q[j] - h;
        forward_kinematics(m, &mut d, &qh).expect("fk");
        let down = potential_energy(m, &d);
        qh[j] = q[j];
        fd[j] = (up - down) / (2.0 * h);
    }
    assert_close(
        &g,
        &fd,
        1e-6,
        &format!("{what}: gravity vs finite differences"),
    );
}

#[test]
fn gravity_torques_are_the_potential_energy_gradient() {
    let m = human_p50m();
    let mut rng = Lcg::new(11);
    for _ in 0..3 {
        let q = random_posture(&mut rng, &m);
        check_gravity_is_potential_gradient(&m, &q, "full body");
    }
    check_gravity_is_potential_gradient(&m, &m.zero_posture(), "full body, zero posture");
    for n in [3, 7, 12] {
        for prismatic_root in [false, true] {
            let m = random_tree(n, 40 + n as u64, prismatic_root);
            let q = random_posture(&mut rng, &m);
            check_gravity_is_potential_gradient(&m, &q, &format!("random tree n={n}"));
        }
    }
}

#[test]
fn rnea_rejects_mismatched_lengths() {
    let m = random_tree(5, 1, true);
    let mut d = Data::new(&m);
    let ok = vec![0.0; 5];
    let short = vec![0.0; 4];
    let mut tau = vec![0.0; 5];
    let mut tau_short = vec![0.0; 6];
    let mismatch =
        |r: Result<(), SkeletonError>| matches!(r, Err(SkeletonError::DimensionMismatch { .. }));
    assert!(rnea(&m, &mut d, &ok, &ok, &ok, &[], &mut tau).is_ok());
    assert!(mismatch(rnea(&m, &mut d, &short, &ok, &ok, &[], &mut tau)));
    assert!(mismatch(rnea(&m, &mut d, &ok, &short, &ok, &[], &mut tau)));
    assert!(mismatch(rnea(&m, &mut d, &ok, &ok, &short, &[], &mut tau)));
    assert!(mismatch(rnea(
        &m,
        &mut d,
        &ok,
        &ok,
        &ok,
        &[],
        &mut tau_short
    )));
    let far = PointLoad::weight(5, DVec3::ZERO, 1.0);
    assert!(mismatch(rnea(&m, &mut d, &ok, &ok, &ok, &[far], &mut tau)));
    assert!(mismatch(static_torques(&m, &mut d, &ok, &[far], &mut tau)));
    assert!(mismatch(static_torques(&m, &mut d, &short, &[], &mut tau)));
    assert!(mismatch(gravity_torques(&m, &mut d, &ok, &mut tau_short)));
    // Data built for another model.
    let other = random_tree(4, 2, false);
    let mut d_other = Data::new(&other);
    assert!(mismatch(rnea(
        &m,
        &mut d_other,
        &ok,
        &ok,
        &ok,
        &[],
        &mut tau
    )));
    assert!(mismatch(gravity_torques(&m, &mut d_other, &ok, &mut tau)));
}
