//! Muscle benchmarks:
//!
//! - `muscle/paper_qp_10`: the founding paper's worked example (10 elbow and forearm muscles,
//!   wrist and elbow axes; its printed coefficients), one [`ActivationSolver::solve`].
//! - `muscle/right_arm_posture`: a whole right arm per posture: forward kinematics of the
//!   105-DOF P50M body, the moment arms of the shipped set's right-side lines outside the legs
//!   (124, 88 of them crossing the arm) about the 7 DOF from the shoulder to the wrist, and the static optimization for the
//!   static torques of the posture (computed outside the timing), from a cold start.
//! - `muscle/right_arm_posture_warm`: the same, alternating between two postures 0.01 rad
//!   apart on every arm DOF, each solve warm-started from the previous multipliers (one frame
//!   of a slow motion).
//! - `muscle/right_arm_physiology_warm`: the same frames with muscle physiology (each line's
//!   Millard capacity from its path length and its lengthening speed at 0.5 rad/s per DOF).
//!
//! Run with `cargo bench -p muscle --bench muscle`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use muscle::static_opt::{PAPER_EXAMPLE_TORQUES_NM, paper_example};
use muscle::{ActivationSolver, ActivationStatus, MuscleSet, PostureActivations, Side};
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::static_torques;
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

/// The arm DOF from the shoulder to the wrist.
pub const ARM_DOFS: [&str; 7] = [
    "r_shoulder_flexion",
    "r_shoulder_abduction",
    "r_shoulder_internal_rotation",
    "r_elbow_flexion",
    "r_forearm_pronation",
    "r_wrist_flexion",
    "r_wrist_radial_deviation",
];

fn arm(model: &Model) -> (PostureActivations, Vec<f64>, Vec<f64>) {
    let set = MuscleSet::standard(model).expect("the shipped muscles load");
    let leg = |g: &str| g.starts_with("gait");
    let set = set.filter(|m| m.side == Side::Right && !leg(&m.source));
    let dofs: Vec<usize> = ARM_DOFS
        .iter()
        .map(|n| model.dof_index(n).expect("arm DOF"))
        .collect();
    let pa = PostureActivations::new(model, set, &dofs).expect("prepared");
    let mut q = model.zero_posture();
    q[dofs[0]] = 0.6;
    q[dofs[3]] = 1.2;
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, &q).expect("fk");
    let mut tau = vec![0.0; model.nv()];
    static_torques(model, &mut d, &q, &[], &mut tau).expect("torques");
    (pa, q, tau)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("muscle");
    let p = paper_example();
    let mut solver = ActivationSolver::new(p.n(), p.axes.len());
    group.bench_function("paper_qp_10", |b| {
        b.iter(|| {
            let st = solver.solve(
                black_box(&p.coefficients),
                black_box(&PAPER_EXAMPLE_TORQUES_NM),
            );
            assert_eq!(st, ActivationStatus::Solved);
            black_box(solver.activations[0])
        })
    });
    let model = human_p50m();
    let (mut pa, q, tau) = arm(&model);
    group.bench_function("right_arm_posture", |b| {
        b.iter(|| {
            let st = pa
                .solve(&model, black_box(&q), black_box(&tau))
                .expect("solves");
            black_box((st, pa.solver.activations[0]))
        })
    });
    // Per frame of a slow motion: postures 0.01 rad apart, each solve warm-started from the
    // previous multipliers.
    let mut q2 = q.clone();
    for j in ARM_DOFS
        .iter()
        .map(|n| model.dof_index(n).expect("arm DOF"))
    {
        q2[j] += 0.01;
    }
    pa.solver.set_warm_start(true);
    let mut flip = false;
    group.bench_function("right_arm_posture_warm", |b| {
        b.iter(|| {
            flip = !flip;
            let qk = if flip { &q2 } else { &q };
            let st = pa
                .solve(&model, black_box(qk), black_box(&tau))
                .expect("solves");
            black_box((st, pa.solver.activations[0]))
        })
    });
    // The same frames with muscle physiology: each muscle's Millard capacity from its path
    // length and lengthening speed (the joint velocities of a 0.5 rad/s motion).
    pa.set_physiology(&model, true).expect("physiology");
    let qd = vec![0.5; model.nv()];
    group.bench_function("right_arm_physiology_warm", |b| {
        b.iter(|| {
            flip = !flip;
            let qk = if flip { &q2 } else { &q };
            let st = pa
                .solve_moving(&model, black_box(qk), black_box(&qd), black_box(&tau))
                .expect("solves");
            black_box((st, pa.solver.activations[0]))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
