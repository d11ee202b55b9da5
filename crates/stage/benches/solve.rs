//! The engine's cold solve of a shipped scene, as every face runs it (`Session::headless` then
//! `Session::solve_cold`, analyses included), and one case of the workstation study: the Rust
//! side of the call-overhead comparison of `crates/python/bench/bench_study.py`.
//!
//! Run with `cargo bench -p stage --bench solve`.

use criterion::{Criterion, criterion_group, criterion_main};
use stage::Session;
use stage::scene::Scene;
use stage::study::{Study, StudySpec};
use std::hint::black_box;
use std::path::Path;

fn bench_solve(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = Scene::load(&root.join("assets/scenes/reach-one-hand.json")).expect("scene");
    c.bench_function(
        "cold solve reach-one-hand (headless session + solve_cold)",
        |b| {
            b.iter(|| {
                let mut s = Session::headless(black_box(&scene)).expect("session");
                black_box(s.solve_cold().expect("solve"));
            })
        },
    );
    let spec = StudySpec::load(&root.join("examples/workstation/study.json")).expect("spec");
    let study = Study::new(spec).expect("study");
    let mut case = 0;
    c.bench_function("workstation study case (run_case)", |b| {
        b.iter(|| {
            case = (case + 1) % study.cases();
            black_box(study.run_case(case))
        })
    });
}

criterion_group!(benches, bench_solve);
criterion_main!(benches);
