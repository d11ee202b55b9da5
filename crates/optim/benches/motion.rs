//! Motion-prediction benchmark: the founding paper's example (`assets/scenes/lift-9kg.json`:
//! 9 kg moved by the right hand in 2 s, 21-DOF upper body, 51 grid points, 84 control-point
//! variables), one cold SQP solve per iteration from the initial guess. The end postures are
//! predicted once, outside the timing. Three variants: the default (analytic torque
//! derivatives, self-collision), without self-collision, and forward differences of RNEA
//! without self-collision (the configuration before the analytic derivatives).
//!
//! Run with `cargo bench -p optim --bench motion`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use optim::motion::scene::MotionScene;
use optim::motion::{TorqueDerivatives, default_sqp_options, solve_motion};
use optim::sqp::SqpStatus;

const LIFT: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg.json"
));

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

criterion_group!(benches, bench);
criterion_main!(benches);
