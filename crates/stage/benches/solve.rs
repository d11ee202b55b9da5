//! The engine's cold solve of every shipped posture scene and of a target inside the table, as
//! every face runs it (`Session::headless` then
//! `Session::solve_cold`, analyses included), an imported OpenSim model's update as the app's
//! OpenSim tab runs it, and one case of the workstation study: the Rust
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
    // Every shipped posture scene (the motion scene is `mannequin motion`'s).
    let mut names: Vec<_> = std::fs::read_dir(root.join("assets/scenes"))
        .expect("scenes")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| std::fs::read_to_string(p).is_ok_and(|t| !t.contains("\"duration_s\"")))
        .collect();
    names.sort();
    for path in names {
        let scene = Scene::load(&path).expect("scene");
        let name = path.file_stem().map(|n| n.to_string_lossy().into_owned());
        c.bench_function(&format!("cold solve {}", name.unwrap_or_default()), |b| {
            b.iter(|| {
                let mut s = Session::headless(black_box(&scene)).expect("session");
                black_box(s.solve_cold().expect("solve"));
            })
        });
    }
    // A hand target inside the table: unreachable, the closest posture found.
    let mut scene = Scene::load(&root.join("assets/scenes/reach-over-table.json")).expect("scene");
    let inside = scene
        .objects
        .iter()
        .flat_map(|o| o.shapes.iter())
        .find_map(|s| match s {
            optim::geometry::Obstacle::Box { center, .. } => Some(*center),
            _ => None,
        });
    if let (Some(c0), Some(t)) = (inside, scene.problem.targets.first_mut()) {
        t.target = Some(c0);
        c.bench_function(
            "cold solve reach-over-table, target inside the table (unreachable)",
            |b| {
                b.iter(|| {
                    let mut s = Session::headless(black_box(&scene)).expect("session");
                    black_box(s.solve_cold().expect("solve"));
                })
            },
        );
    }
    // The app's OpenSim tab, once per change: forward kinematics, every path and static
    // optimization with muscle physiology at a motion's row.
    let data = root.join("data/opensim");
    let mut pose = stage::opensim_pose::OsimPose::open(&data.join("arm26.osim")).expect("arm26");
    pose.set_physiology(true).expect("physiology");
    pose.load_motion(&data.join("arm26_InverseKinematics.mot"), Some(6.0))
        .expect("motion");
    let mut k = 0;
    c.bench_function(
        "opensim pose update arm26 (a motion row, physiology)",
        |b| {
            b.iter(|| {
                k = (k + 1) % 100;
                pose.set_time(0.01 * k as f64);
                pose.update().expect("update");
                black_box(pose.activations()[0])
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
