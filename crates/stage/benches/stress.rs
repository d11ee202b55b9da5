//! The live stress overlay's update after a posture change (`stage::stress_overlay`): the
//! right elbow of the 50th-percentile man, a 4 kg load in the hand, flexed by 3 degrees and
//! back, each update solving the biceps long head's solid at the new fibre stretch and
//! activation warm from the other posture's state, sampling its stress field and laying it
//! along the line, for the coarse (1 x 8 spans) and the fine (2 x 24) solid; beside them the
//! solid compiled and solved from scratch, as the overlay's button did before it followed
//! the posture.
//!
//! Run with `cargo bench -p stage --bench stress`.

use criterion::{Criterion, criterion_group, criterion_main};
use stage::Session;
use stage::scene::Scene;
use stage::stress_overlay::{
    StressLevel, StressOverlay, StressSolid, StressTarget, catalogue_entry,
};
use std::hint::black_box;

fn target_at(elbow_rad: f64) -> StressTarget {
    let scene = Scene::from_json(
        &format!(
            r#"{{"anthropometry": {{"preset": "P50M"}},
                "initial_posture": {{"r_elbow_flexion": {elbow_rad}}},
                "loads": [{{"point": "r_palm", "mass_kg": 4.0}}]}}"#
        ),
        None,
    )
    .expect("scene");
    let mut s = Session::from_scene(&scene).expect("session");
    s.set_muscles_shown(true);
    StressTarget::of_session(&s, "biceps_long").expect("a biceps target")
}

fn update(solid: &mut StressSolid, t: &StressTarget) -> StressOverlay {
    let solve = solid.solve(t.stretch, t.activation);
    assert!(solve.converged, "{solve:?}");
    let field = solid.field(solve);
    StressOverlay::place("biceps_long", solid.level(), t, &field, t)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("live_stress");
    group.sample_size(20);
    let targets = [target_at(1.0), target_at(1.0 + 3f64.to_radians())];
    let entry = catalogue_entry("biceps_long");
    for (name, level) in [("coarse", StressLevel::Coarse), ("fine", StressLevel::Fine)] {
        let mut solid = StressSolid::new(entry, level).expect("solid");
        update(&mut solid, &targets[0]);
        let mut k = 0;
        group.bench_function(format!("{name}_warm_update_after_elbow_3deg"), |b| {
            b.iter(|| {
                k = 1 - k;
                black_box(update(&mut solid, &targets[k]).force_n)
            })
        });
        group.bench_function(format!("{name}_compiled_and_solved_from_scratch"), |b| {
            b.iter(|| {
                let mut fresh = StressSolid::new(entry, level).expect("solid");
                black_box(update(&mut fresh, &targets[1]).force_n)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
