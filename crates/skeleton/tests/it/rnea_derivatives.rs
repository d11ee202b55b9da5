//! Analytic RNEA derivatives against central finite differences of RNEA.

use crate::common;

use common::{mixed_tree, random_loads, random_posture, random_vec};
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::rnea;
use skeleton::rnea_derivatives::{RneaDerivatives, rnea_derivatives};
use skeleton::sample_models::{Lcg, human_p50m, random_tree, upper_body_21};
use skeleton::{Data, Model, PointLoad, Preset, SkeletonError};

fn torques(m: &Model, q: &[f64], qd: &[f64], qdd: &[f64], loads: &[PointLoad]) -> Vec<f64> {
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, q).expect("fk");
    let mut tau = vec![0.0; m.nv()];
    rnea(m, &mut d, q, qd, qdd, loads, &mut tau).expect("rnea");
    tau
}

/// Compares both analytic partials with central differences (step `h` in `q`, 1 in `qd`:
/// the torques are quadratic in `qd`, so the difference there is exact up to rounding).
fn check(m: &Model, q: &[f64], qd: &[f64], qdd: &[f64], loads: &[PointLoad], what: &str) {
    let n = m.nv();
    let mut data = Data::new(m);
    forward_kinematics(m, &mut data, q).expect("fk");
    let mut tau = vec![0.0; n];
    let mut der = RneaDerivatives::new(m);
    rnea_derivatives(m, &data, q, qd, qdd, loads, &mut tau, &mut der).expect("derivatives");
    // The torques are RNEA's.
    let reference = torques(m, q, qd, qdd, loads);
    let scale = reference.iter().fold(1.0f64, |s, t| s.max(t.abs()));
    for i in 0..n {
        assert!(
            (tau[i] - reference[i]).abs() <= 1e-11 * scale,
            "{what}: tau_{i} = {} vs RNEA {}",
            tau[i],
            reference[i]
        );
    }
    let h = 1e-6;
    for j in 0..n {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[j] += h;
        qm[j] -= h;
        let tp = torques(m, &qp, qd, qdd, loads);
        let tm = torques(m, &qm, qd, qdd, loads);
        let mut vp = qd.to_vec();
        let mut vm = qd.to_vec();
        vp[j] += 1.0;
        vm[j] -= 1.0;
        let sp = torques(m, q, &vp, qdd, loads);
        let sm = torques(m, q, &vm, qdd, loads);
        for i in 0..n {
            let fd_q = (tp[i] - tm[i]) / (2.0 * h);
            let fd_qd = (sp[i] - sm[i]) / 2.0;
            assert!(
                (der.dq(i, j) - fd_q).abs() <= 1e-6 * scale,
                "{what}: d tau_{i} / d q_{j} = {} vs {fd_q}",
                der.dq(i, j)
            );
            assert!(
                (der.dqd(i, j) - fd_qd).abs() <= 1e-9 * scale,
                "{what}: d tau_{i} / d qd_{j} = {} vs {fd_qd}",
                der.dqd(i, j)
            );
        }
    }
}

fn random_state(rng: &mut Lcg, m: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = m.nv();
    (
        random_posture(rng, m),
        random_vec(rng, n, -2.0, 2.0),
        random_vec(rng, n, -5.0, 5.0),
    )
}

#[test]
fn derivatives_match_finite_differences_on_random_trees() {
    for prismatic_root in [false, true] {
        for n in [1, 2, 4, 7, 12] {
            for seed in 0..3 {
                let base = random_tree(n, 300 * n as u64 + seed, prismatic_root);
                let mut rng = Lcg::new(11 + seed + 13 * n as u64);
                let m = base
                    .with_stiffness(&random_vec(&mut rng, n, 0.0, 50.0))
                    .expect("stiffness");
                let (q, qd, qdd) = random_state(&mut rng, &m);
                let loads = random_loads(&mut rng, &m, 3);
                check(
                    &m,
                    &q,
                    &qd,
                    &qdd,
                    &loads,
                    &format!("tree n={n} seed={seed} prismatic={prismatic_root}"),
                );
            }
        }
    }
}

#[test]
fn derivatives_match_finite_differences_with_prismatic_joints_anywhere() {
    for n in [3, 6, 10] {
        let base = mixed_tree(n, 900 + n as u64);
        let mut rng = Lcg::new(n as u64);
        let m = base
            .with_stiffness(&random_vec(&mut rng, n, 0.0, 50.0))
            .expect("stiffness");
        let (q, qd, qdd) = random_state(&mut rng, &m);
        let loads = random_loads(&mut rng, &m, 2);
        check(&m, &q, &qd, &qdd, &loads, &format!("mixed tree n={n}"));
    }
}

#[test]
fn derivatives_match_finite_differences_on_the_upper_body_carrying_a_load() {
    let base = upper_body_21(&Preset::P50M.anthropometry()).expect("model");
    let n = base.nv();
    let mut rng = Lcg::new(4);
    let palm = &base.points[base.point_index("r_palm").expect("palm")];
    let m = base
        .with_point_mass(palm.joint, palm.point_in_joint, 9.0)
        .expect("point mass")
        .with_stiffness(&random_vec(&mut rng, n, 0.0, 20.0))
        .expect("stiffness");
    let load = PointLoad::weight(palm.joint, palm.point_in_joint, 5.0);
    for _ in 0..2 {
        let (q, qd, qdd) = random_state(&mut rng, &m);
        check(
            &m,
            &q,
            &qd,
            &qdd,
            &[load],
            "upper body, 9 kg point mass, 5 kg load",
        );
    }
}

#[test]
fn derivatives_match_finite_differences_on_the_full_body() {
    let base = human_p50m();
    let n = base.nv();
    let mut rng = Lcg::new(9);
    let m = base
        .with_stiffness(&random_vec(&mut rng, n, 0.0, 20.0))
        .expect("stiffness");
    let (q, qd, qdd) = random_state(&mut rng, &m);
    let loads = random_loads(&mut rng, &m, 4);
    check(&m, &q, &qd, &qdd, &loads, "full body");
}

#[test]
fn buffers_of_another_model_are_an_error() {
    let m = random_tree(4, 1, false);
    let other = random_tree(5, 1, false);
    let mut data = Data::new(&m);
    let q = vec![0.0; 4];
    forward_kinematics(&m, &mut data, &q).expect("fk");
    let mut tau = vec![0.0; 4];
    let mut der = RneaDerivatives::new(&other);
    let r = rnea_derivatives(&m, &data, &q, &q, &q, &[], &mut tau, &mut der);
    assert!(matches!(r, Err(SkeletonError::DimensionMismatch { .. })));
}
