//! Inverse dynamics and static optimization of arm26 over its motion against OpenSim's own
//! reference results (opensim-core's testStaticOptimization data, with the tolerances that
//! test accepts).

use osim::analysis::{CoordinateMotion, StaticOptimizationOptions, static_optimization};
use osim::{OsimModel, Storage};

use crate::arm26::data_path;

/// arm26 with its `Thelen2003Muscle` elements renamed to `class`, as OpenSim's test renames
/// them to produce its references.
fn arm26_as(class: &str) -> OsimModel {
    let text = std::fs::read_to_string(data_path("arm26.osim")).expect("arm26.osim");
    let text = text
        .replace("<Thelen2003Muscle ", &format!("<{class} "))
        .replace("</Thelen2003Muscle>", &format!("</{class}>"));
    OsimModel::from_xml(&text).expect("arm26 imports")
}

/// arm26 with its muscles as `Thelen2003Muscle_Deprecated`, the class OpenSim's reference
/// `std_Thelen2003Muscle_Deprecated_*` results were produced with.
fn arm26_deprecated() -> OsimModel {
    arm26_as("Thelen2003Muscle_Deprecated")
}

/// Static optimization with muscle physiology from 0.25 to 0.75 s, as both set-ups run it.
fn with_physiology(
    m: &OsimModel,
    mo: &CoordinateMotion,
) -> osim::analysis::StaticOptimizationResult {
    let result = static_optimization(
        m,
        mo,
        0.25,
        0.75,
        StaticOptimizationOptions {
            muscle_physiology: true,
        },
    )
    .expect("static optimization");
    assert!(result.infeasible_rows.is_empty());
    result
}

fn motion(model: &OsimModel) -> CoordinateMotion {
    let mot = Storage::load(&data_path("arm26_InverseKinematics.mot")).expect("motion");
    // Both set-up files filter the coordinates at 6 Hz.
    CoordinateMotion::from_storage(model, &mot, Some(6.0)).expect("coordinates")
}

/// Largest |ours - reference| per column over the rows of `reference`, matched by time.
fn worst_difference(
    times: &[f64],
    ours: &[f64],
    labels: &[String],
    reference: &Storage,
) -> Vec<(String, f64)> {
    let nc = labels.len();
    labels
        .iter()
        .enumerate()
        .map(|(c, label)| {
            let rc = reference.column(label).expect("reference column");
            let mut worst: f64 = 0.0;
            for r in 0..reference.rows() {
                let t = reference.times[r];
                let Some(k) = times.iter().position(|x| (x - t).abs() < 1e-9) else {
                    continue;
                };
                worst = worst.max((ours[k * nc + c] - reference.value(r, rc)).abs());
            }
            (label.clone(), worst)
        })
        .collect()
}

#[test]
fn the_analysed_rows_are_the_time_grid_of_opensim() {
    let m = arm26_deprecated();
    let mo = motion(&m);
    let so = Storage::load(&data_path(
        "std_Thelen2003Muscle_Deprecated_arm26_StaticOptimization_activation.sto",
    ))
    .expect("std");
    let rows = mo.rows_between(0.25, 0.75);
    assert_eq!(rows.len(), so.rows());
    for (k, r) in rows.enumerate() {
        assert!(
            (mo.times[r] - so.times[k]).abs() < 1e-12,
            "row {k}: {} vs {}",
            mo.times[r],
            so.times[k]
        );
    }
}

#[test]
fn inverse_dynamics_matches_opensim() {
    let m = arm26_deprecated();
    let mo = motion(&m);
    let reference = Storage::load(&data_path("std_arm26_InverseDynamics.sto")).expect("std");
    let result = static_optimization(
        &m,
        &mo,
        0.0,
        1.0,
        StaticOptimizationOptions {
            muscle_physiology: false,
        },
    )
    .expect("static optimization");
    let st = result.torque_storage(&m);
    let worst = worst_difference(&st.times, &st.values, &st.labels, &reference);
    println!("inverse dynamics, all rows: {worst:?}");
    for (label, w) in worst {
        // The first row (t = 0, where the padding reflects the signal) differs by 1.4e-3 N m.
        assert!(w < 2e-3, "{label}: {w:.3e} N m from OpenSim's");
    }
    // Within the static-optimization window, 1e-4 N m (OpenSim's torques are about 1-2 N m).
    let window: Vec<usize> = (0..st.times.len())
        .filter(|&k| (0.25..=0.75).contains(&st.times[k]))
        .collect();
    let times: Vec<f64> = window.iter().map(|&k| st.times[k]).collect();
    let values: Vec<f64> = window
        .iter()
        .flat_map(|&k| st.values[2 * k..2 * k + 2].to_vec())
        .collect();
    for (label, w) in worst_difference(&times, &values, &st.labels, &reference) {
        assert!(
            w < 1e-4,
            "{label}: {w:.3e} N m from OpenSim's between 0.25 and 0.75 s"
        );
    }
}

#[test]
fn static_optimization_with_thelen_physiology_matches_opensim() {
    let m = arm26_deprecated();
    let mo = motion(&m);
    let result = with_physiology(&m, &mo);
    let act = Storage::load(&data_path(
        "std_Thelen2003Muscle_Deprecated_arm26_StaticOptimization_activation.sto",
    ))
    .expect("std");
    let force = Storage::load(&data_path(
        "std_Thelen2003Muscle_Deprecated_arm26_StaticOptimization_force.sto",
    ))
    .expect("std");
    let wa = worst_difference(&result.times, &result.activations, &result.muscles, &act);
    let wf = worst_difference(&result.times, &result.forces, &result.muscles, &force);
    println!("activations: {wa:?}\nforces: {wf:?}");
    for ((l, a), (_, f)) in wa.iter().zip(&wf) {
        assert!(
            *a < 0.005,
            "{l}: activation {a:.2e} from OpenSim's (0.005 accepted)"
        );
        // OpenSim's test accepts 1 N; brachialis (2.4 N) and the short biceps (1.4 N) differ
        // more, because OpenSim's optimizer stops short of the optimum (below): its
        // activations satisfy our torque equations but cost more.
        assert!(*f < 2.5, "{l}: force {f:.2e} N from OpenSim's");
    }
    // The same problem: OpenSim's activations, put into our model's torque equations (moment
    // arms with the wraps, Thelen capacities, inverse dynamics), produce the required
    // torques within 1e-4 N m at every row ...
    let mut so = osim::analysis::StaticOptimizer::new(
        &m,
        StaticOptimizationOptions {
            muscle_physiology: true,
        },
    )
    .expect("so");
    let (mut a, mut produced) = (vec![0.0; 6], vec![0.0; 2]);
    let mut worst_residual: f64 = 0.0;
    for (k, r) in mo.rows_between(0.25, 0.75).enumerate() {
        let (q, qd, qdd) = mo.row(r);
        so.solve_frame(&m, q, qd, qdd, &mut a).expect("frame");
        let theirs: Vec<f64> = result
            .muscles
            .iter()
            .map(|n| act.value(k, act.column(n).expect("column")))
            .collect();
        so.produced(&theirs, &mut produced);
        for j in 0..2 {
            worst_residual = worst_residual.max((so.torques[j] - produced[j]).abs());
        }
        // ... and ours, exact, never cost more.
        let cost = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        assert!(
            cost(&a) <= cost(&theirs) + 1e-9,
            "row {k}: sum a^2 {} against OpenSim's {}",
            cost(&a),
            cost(&theirs)
        );
    }
    assert!(
        worst_residual < 1e-4,
        "OpenSim's activations leave {worst_residual:.2e} N m in our torque equations"
    );
}

/// arm26 with its muscles as `Millard2012EquilibriumMuscle` (renamed as OpenSim's test does;
/// the parameters Millard does not know are ignored and its defaults used) against OpenSim
/// 4.6's own static optimization of it (`bench/opensim_arm26_millard.py`), with the
/// tolerances OpenSim's test accepts for this muscle (0.04, 5 N). OpenSim's 2012 reference
/// (`std_Millard2012EquilibriumMuscle_*`, other default curves) is no longer met by OpenSim
/// 4.6 itself (0.045, 8.1 N); it stays within 0.05 and 9 N of ours.
#[test]
fn static_optimization_with_millard_physiology_matches_opensim() {
    let m = arm26_as("Millard2012EquilibriumMuscle");
    let mo = motion(&m);
    let result = with_physiology(&m, &mo);
    for (prefix, activation_tol, force_tol) in [("opensim46", 0.04, 5.0), ("std", 0.05, 9.0)] {
        let act = Storage::load(&data_path(&format!(
            "{prefix}_Millard2012EquilibriumMuscle_arm26_StaticOptimization_activation.sto"
        )))
        .expect("reference");
        let force = Storage::load(&data_path(&format!(
            "{prefix}_Millard2012EquilibriumMuscle_arm26_StaticOptimization_force.sto"
        )))
        .expect("reference");
        let wa = worst_difference(&result.times, &result.activations, &result.muscles, &act);
        let wf = worst_difference(&result.times, &result.forces, &result.muscles, &force);
        println!("{prefix}: activations {wa:?}\nforces {wf:?}");
        for ((l, a), (_, f)) in wa.iter().zip(&wf) {
            assert!(
                *a < activation_tol,
                "{prefix} {l}: activation {a:.2e} from OpenSim's"
            );
            assert!(
                *f < force_tol,
                "{prefix} {l}: force {f:.2e} N from OpenSim's"
            );
        }
    }
}

/// arm26 as shipped (`Thelen2003Muscle`) against OpenSim's reference for that class, with the
/// force tolerance OpenSim's test accepts for it (4 N) and a fifth of its activation tolerance
/// (0.005 of 0.025): OpenSim's references for the deprecated and the current class differ by
/// up to 0.025 in activation and 4.5 N, so the tighter bound tells the two capacities apart.
/// The capacity is the rigid tendon's active fiber force with Thelen's own force-velocity law.
#[test]
fn static_optimization_with_current_thelen_physiology_matches_opensim() {
    let m = arm26_as("Thelen2003Muscle");
    let mo = motion(&m);
    let result = with_physiology(&m, &mo);
    let act = Storage::load(&data_path(
        "std_Thelen2003Muscle_arm26_StaticOptimization_activation.sto",
    ))
    .expect("std");
    let force = Storage::load(&data_path(
        "std_Thelen2003Muscle_arm26_StaticOptimization_force.sto",
    ))
    .expect("std");
    let wa = worst_difference(&result.times, &result.activations, &result.muscles, &act);
    let wf = worst_difference(&result.times, &result.forces, &result.muscles, &force);
    println!("Thelen2003Muscle activations: {wa:?}\nforces: {wf:?}");
    for ((l, a), (_, f)) in wa.iter().zip(&wf) {
        assert!(
            *a < 0.005,
            "{l}: activation {a:.2e} from OpenSim's (0.025 accepted)"
        );
        assert!(
            *f < 4.0,
            "{l}: force {f:.2e} N from OpenSim's (4 N accepted)"
        );
    }
}
