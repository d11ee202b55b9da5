//! Forward kinematics and Jacobians of the full 105-DOF body.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use skeleton::Data;
use skeleton::com::com_jacobian;
use skeleton::jacobian::point_jacobian;
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::{Lcg, human_p50m};

fn kinematics(c: &mut Criterion) {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let mut rng = Lcg::new(1);
    let q: Vec<f64> = (0..m.nv())
        .map(|i| rng.range(m.lower[i].max(-1.0), m.upper[i].min(1.0)))
        .collect();
    c.bench_function("fk_full_body", |b| {
        b.iter(|| forward_kinematics(&m, &mut d, black_box(&q)))
    });
    let (mut s, mut co) = (vec![0.0; m.nv()], vec![0.0; m.nv()]);
    c.bench_function("sin_cos_105", |b| {
        b.iter(|| skeleton::fastmath::sin_cos_slice(black_box(&q), &mut s, &mut co))
    });
    let points: Vec<usize> = ["r_palm", "l_palm", "eyes", "l_heel", "r_index_tip"]
        .iter()
        .map(|n| m.point_index(n).expect("point"))
        .collect();
    let mut jac = vec![DVec3::ZERO; m.nv()];
    forward_kinematics(&m, &mut d, &q).expect("fk");
    c.bench_function("jacobians_5_points", |b| {
        b.iter(|| {
            for &p in &points {
                let bp = &m.points[p];
                point_jacobian(&m, &d, bp.joint, bp.point_in_joint, &mut jac);
                black_box(&jac);
            }
        })
    });
    c.bench_function("fk_plus_jacobians_5_points", |b| {
        b.iter(|| {
            forward_kinematics(&m, &mut d, black_box(&q)).expect("fk");
            for &p in &points {
                let bp = &m.points[p];
                point_jacobian(&m, &d, bp.joint, bp.point_in_joint, &mut jac);
                black_box(&jac);
            }
        })
    });
    c.bench_function("com_jacobian_full_body", |b| {
        b.iter(|| black_box(com_jacobian(&m, &mut d, &mut jac)))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
