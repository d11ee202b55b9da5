//! Static optimization per frame on the imported arm26 (path lengths and moment arms with
//! wrapping, Thelen capacities, inverse dynamics, the QP), with and without muscle
//! physiology, over the rows of OpenSim's arm26 motion.

use criterion::{Criterion, criterion_group, criterion_main};
use osim::analysis::{CoordinateMotion, StaticOptimizationOptions, StaticOptimizer};
use osim::{OsimModel, Storage};

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opensim")).join(name)
}

/// arm26 with its muscles as `class` (as OpenSim's test renames them).
fn arm26_as(class: &str) -> OsimModel {
    let text = std::fs::read_to_string(data("arm26.osim")).expect("arm26.osim");
    let text = text
        .replace("<Thelen2003Muscle ", &format!("<{class} "))
        .replace("</Thelen2003Muscle>", &format!("</{class}>"));
    OsimModel::from_xml(&text).expect("model")
}

fn bench(c: &mut Criterion) {
    let mot = Storage::load(&data("arm26_InverseKinematics.mot")).expect("motion");
    let cases = [
        (
            "arm26 frame, muscle physiology",
            "Thelen2003Muscle_Deprecated",
            true,
        ),
        ("arm26 frame, F_max", "Thelen2003Muscle_Deprecated", false),
        (
            "arm26 frame, Thelen2003Muscle physiology",
            "Thelen2003Muscle",
            true,
        ),
        (
            "arm26 frame, Millard2012 physiology",
            "Millard2012EquilibriumMuscle",
            true,
        ),
    ];
    for (name, class, physiology) in cases {
        let model = arm26_as(class);
        let motion = CoordinateMotion::from_storage(&model, &mot, Some(6.0)).expect("coordinates");
        let rows: Vec<usize> = motion.rows_between(0.25, 0.75).collect();
        let mut so = StaticOptimizer::new(
            &model,
            StaticOptimizationOptions {
                muscle_physiology: physiology,
            },
        )
        .expect("so");
        let mut a = vec![0.0; model.document.muscles.len()];
        let mut k = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                let (q, qd, qdd) = motion.row(rows[k % rows.len()]);
                k += 1;
                so.solve_frame(&model, q, qd, qdd, &mut a).expect("frame")
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches, path_benches);

fn paths(c: &mut Criterion) {
    let model = OsimModel::load(&data("arm26.osim")).expect("model");
    let set = osim::paths::PathSet::new(&model).expect("paths");
    let mut eval = osim::paths::PathEvaluator::default();
    let mut d = skeleton::Data::new(&model.model);
    let q = [0.0, 0.8];
    skeleton::kinematics::forward_kinematics(&model.model, &mut d, &q).expect("fk");
    let mut dl = vec![0.0; 2];
    for m in 0..model.document.muscles.len() {
        let name = format!("path {}", model.document.muscles[m].name);
        c.bench_function(&name, |b| {
            b.iter(|| eval.evaluate(&model, &set, m, &d, &q, &mut dl))
        });
    }
}
criterion_group!(path_benches, paths);
