//! Motion-prediction benchmark: the founding paper's example (`assets/scenes/lift-9kg.json`:
//! 9 kg moved by the right hand in 2 s, 21-DOF upper body, 51 grid points, 84 control-point
//! variables), one cold SQP solve per iteration from the initial guess. The end postures are
//! predicted once, outside the timing. Three variants: the default (analytic torque
//! derivatives, self-collision), without self-collision, and forward differences of RNEA
//! without self-collision (the configuration before the analytic derivatives).
//!
//!
//! Re-planning (`MotionSession`, `assets/scenes/lift-9kg-via.json`: the lift with the palm
//! through a via point at 1 s): from the cold solution and its solver state, one edit and
//! the warm re-plan, per iteration: the via point moved 5 cm forward, the final hand target
//! 10 cm up (its end posture predicted again inside the timing), each beside the cold solve
//! of the edited scene.
//!
//! Full body on both feet (`assets/scenes/lift-9kg-legs.json`: the 9 kg lift from a squat,
//! 53 DOF, the legs closed onto the pinned feet, balance, self-collision, 51 grid points, 82
//! variables): one cold solve per iteration (`motion_legs/lift_9kg_legs_cold_solve`), to the
//! scene's iteration limit.
//!
//! Run with `cargo bench -p optim --bench motion`.

use std::hint::black_box;

use std::ops::ControlFlow;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use glam::DVec3;
use optim::motion::scene::{MotionEdit, MotionEnd, MotionScene, MotionSession};
use optim::motion::{TorqueDerivatives, default_sqp_options, solve_motion};
use optim::sqp::SqpStatus;

const LIFT: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg.json"
));

const LIFT_LEGS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg-legs.json"
));

const LIFT_VIA: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg-via.json"
));

fn replan(c: &mut Criterion) {
    let mut group = c.benchmark_group("motion_replan");
    group.sample_size(20);
    let go = &mut |_: &optim::motion::MotionProgress| ControlFlow::Continue(());
    let scene = MotionScene::from_json(LIFT_VIA).expect("the shipped scene parses");
    let mut solved = MotionSession::new(scene).expect("the scene compiles");
    let first = solved.solve(go).expect("the solution evaluates");
    assert_eq!(first.report.status, SqpStatus::Converged);
    for (name, edit) in [
        (
            "via_point_5cm",
            MotionEdit::Via {
                index: 0,
                target: DVec3::new(0.40, -0.35, 1.0),
            },
        ),
        (
            "final_target_10cm",
            MotionEdit::EndTarget {
                end: MotionEnd::Final,
                target: DVec3::new(0.45, -0.20, 1.35),
            },
        ),
    ] {
        let mut edited = solved.clone();
        edited.apply(edit).expect("a valid edit");
        let warm = edited.solve(go).expect("evaluates");
        let mut cold = MotionSession::new(edited.scene().clone()).expect("compiles");
        let cold_sol = cold.solve(go).expect("evaluates");
        eprintln!(
            "{name}: warm {} iterations, {:.4} J; cold {} iterations, {:.4} J",
            warm.report.iterations, warm.objective, cold_sol.report.iterations, cold_sol.objective
        );
        group.bench_function(format!("{name}_warm"), |b| {
            b.iter_batched(
                || solved.clone(),
                |mut s| {
                    s.apply(edit).expect("a valid edit");
                    let sol = s.solve(go).expect("evaluates");
                    assert_eq!(sol.report.status, SqpStatus::Converged);
                    black_box(sol.objective)
                },
                BatchSize::SmallInput,
            )
        });
        let scene = edited.scene().clone();
        group.sample_size(10);
        group.bench_function(format!("{name}_cold"), |b| {
            b.iter(|| {
                let mut s = MotionSession::new(scene.clone()).expect("compiles");
                let sol = s.solve(go).expect("evaluates");
                black_box(sol.objective)
            })
        });
        group.sample_size(20);
    }
    group.finish();
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("motion");
    group.sample_size(10);
    // The default (analytic torque derivatives, self-collision), then without self-collision,
    // then as before this work (forward differences of RNEA, no self-collision), side by side
    // on the same machine state.
    for (name, mode, collision) in [
        ("lift_9kg_cold_solve", TorqueDerivatives::Analytic, true),
        (
            "lift_9kg_cold_solve_no_self_collision",
            TorqueDerivatives::Analytic,
            false,
        ),
        (
            "lift_9kg_cold_solve_forward_differences_no_self_collision",
            TorqueDerivatives::ForwardDifferences,
            false,
        ),
    ] {
        let text = if collision {
            LIFT.to_string()
        } else {
            LIFT.replace("\"model\"", "\"self_collision\": false, \"model\"")
        };
        let scene = MotionScene::from_json(&text).expect("the shipped scene parses");
        let problem = scene.compile().expect("the scene compiles").problem;
        group.bench_function(name, |b| {
            b.iter(|| {
                // A fresh problem: the solve activates collision pairs in it.
                let mut p = problem.clone();
                p.derivatives = mode;
                let sol = solve_motion(&mut p, default_sqp_options(), &mut |_| {})
                    .expect("the solution evaluates");
                assert_eq!(sol.report.status, SqpStatus::Converged);
                black_box(sol.objective)
            })
        });
    }
    group.finish();
}

fn legs(c: &mut Criterion) {
    let mut group = c.benchmark_group("motion_legs");
    group.sample_size(10);
    let scene = MotionScene::from_json(LIFT_LEGS).expect("the shipped scene parses");
    let compiled = scene.compile().expect("the scene compiles");
    group.bench_function("lift_9kg_legs_cold_solve", |b| {
        b.iter(|| {
            let mut p = compiled.problem.clone();
            let sol = solve_motion(&mut p, compiled.options, &mut |_| {})
                .expect("the solution evaluates");
            assert!(sol.report.max_violation < 1e-6, "a feasible motion");
            black_box(sol.objective)
        })
    });
    group.finish();
}

criterion_group!(benches, replan, bench, legs);
criterion_main!(benches);
