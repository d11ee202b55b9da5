//! Static optimization per frame on the imported arm26 (path lengths and moment arms with
//! wrapping, Thelen capacities, inverse dynamics, the QP), with and without muscle
//! physiology, over the rows of OpenSim's arm26 motion.

use criterion::{Criterion, criterion_group, criterion_main};
use osim::analysis::{CoordinateMotion, StaticOptimizationOptions, StaticOptimizer};
use osim::{OsimModel, Storage};

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opensim")).join(name)
}

fn bench(c: &mut Criterion) {
    let text = std::fs::read_to_string(data("arm26.osim")).expect("arm26.osim");
    let text = text
        .replace("<Thelen2003Muscle ", "<Thelen2003Muscle_Deprecated ")
        .replace("</Thelen2003Muscle>", "</Thelen2003Muscle_Deprecated>");
    let model = OsimModel::from_xml(&text).expect("model");
    let mot = Storage::load(&data("arm26_InverseKinematics.mot")).expect("motion");
    let motion = CoordinateMotion::from_storage(&model, &mot, Some(6.0)).expect("coordinates");
    let rows: Vec<usize> = motion.rows_between(0.25, 0.75).collect();
    for physiology in [true, false] {
        let mut so = StaticOptimizer::new(
            &model,
            StaticOptimizationOptions {
                muscle_physiology: physiology,
            },
        )
        .expect("so");
        let mut a = vec![0.0; model.document.muscles.len()];
        let mut k = 0;
        let name = if physiology {
            "arm26 frame, muscle physiology"
        } else {
            "arm26 frame, F_max"
        };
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
criterion_main!(benches);
