//! The OpenSim readers on any bytes: a storage file, and the `.osim` document into a model
//! whose muscle paths are then evaluated at zero coordinates; an error or finite results,
//! never a panic.

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(storage) = osim::Storage::parse(text) {
        assert!(storage.values.iter().all(|v| v.is_finite()));
        assert_eq!(storage.values.len(), storage.rows() * storage.labels.len());
    }
    let Ok(model) = osim::OsimModel::from_xml(text) else {
        return;
    };
    let Ok(paths) = osim::paths::PathSet::new(&model) else {
        return;
    };
    let mut data = skeleton::Data::new(&model.model);
    let q = vec![0.0; model.nq()];
    let mut q_axes = vec![0.0; model.model.nv()];
    if model.forward_kinematics(&mut data, &q, &mut q_axes).is_ok() {
        let mut eval = osim::paths::PathEvaluator::default();
        let mut dl = vec![0.0; model.nq()];
        for m in 0..paths.paths.len() {
            let _ = eval.evaluate(&model, &paths, m, &data, &q, &mut dl);
        }
    }
});
