//! Static optimization on the geometric problem: at real postures of the P50M body with the
//! shipped muscle sets, the KKT conditions of the QP and the torque equality `C a = T` hold,
//! a symmetric posture gives the same activations on both sides, over-capacity torques give a
//! status and finite residuals, and holding a weight in the hand activates the elbow flexors.

use muscle::{ActivationStatus, MuscleSet, PostureActivations, Side};
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::{PointLoad, static_torques};
use skeleton::sample_models::human_p50m;
use skeleton::{Data, GRAVITY, Model};

fn set_q(model: &Model, q: &mut [f64], side: &str, values: &[(&str, f64)]) {
    for (dof, deg) in values {
        q[model.dof_index(&format!("{side}_{dof}")).expect("dof")] = deg.to_radians();
    }
}

/// Static torques with `kg` in each hand (at the palm points).
fn torques(model: &Model, q: &[f64], kg: f64) -> Vec<f64> {
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, q).expect("fk");
    let loads: Vec<PointLoad> = ["l_palm", "r_palm"]
        .iter()
        .map(|p| {
            let bp = &model.points[model.point_index(p).expect("palm")];
            PointLoad {
                joint: bp.joint,
                point_in_joint: bp.point_in_joint,
                force_in_world: kg * GRAVITY,
            }
        })
        .collect();
    let mut tau = vec![0.0; model.nv()];
    static_torques(model, &mut d, q, &loads, &mut tau).expect("torques");
    tau
}

/// KKT of min sum a^2 s.t. C a = T, 0 <= a <= 1 at the solver's solution.
fn check_kkt(pa: &PostureActivations) {
    let c = &pa.arms.coefficients;
    let (n, m) = (pa.set.len(), pa.dofs().len());
    let a = &pa.solver.activations;
    let lambda = &pa.solver.torque_multipliers;
    let t = pa.required_torques_nm();
    for j in 0..m {
        let produced: f64 = (0..n).map(|i| c[j * n + i] * a[i]).sum();
        assert!(
            (produced - t[j]).abs() < 1e-7 * (1.0 + t[j].abs()),
            "axis {j}: C a = {produced} vs T = {}",
            t[j]
        );
    }
    for i in 0..n {
        assert!((0.0..=1.0).contains(&a[i]));
        let g = 2.0 * a[i] - (0..m).map(|j| c[j * n + i] * lambda[j]).sum::<f64>();
        let scale = 1e-7 * (1.0 + (0..m).map(|j| c[j * n + i].abs()).sum::<f64>());
        if a[i] > 1e-9 && a[i] < 1.0 - 1e-9 {
            assert!(g.abs() < scale, "stationarity, muscle {i}: {g}");
        } else if a[i] <= 1e-9 {
            assert!(g >= -scale, "dual feasibility at 0, muscle {i}: {g}");
        } else {
            assert!(g <= scale, "dual feasibility at 1, muscle {i}: {g}");
        }
    }
}

fn right_arm(model: &Model) -> PostureActivations {
    let set = MuscleSet::standard(model)
        .expect("loads")
        .filter(|m| m.side == Side::Right && m.source != "gait2392");
    let dofs: Vec<usize> = [
        "r_shoulder_flexion",
        "r_shoulder_internal_rotation",
        "r_elbow_flexion",
        "r_forearm_pronation",
        "r_wrist_flexion",
        "r_wrist_radial_deviation",
    ]
    .iter()
    .map(|n| model.dof_index(n).expect("dof"))
    .collect();
    PostureActivations::new(model, set, &dofs).expect("prepared")
}

#[test]
fn kkt_and_torque_equality_hold_on_the_arm_at_several_postures() {
    let model = human_p50m();
    let mut pa = right_arm(&model);
    let mut solved = 0;
    for (shoulder, elbow, pron, kg) in [
        (0.0, 90.0, 0.0, 2.0),
        (20.0, 60.0, 20.0, 1.0),
        (-10.0, 100.0, -30.0, 3.0),
        (40.0, 45.0, 10.0, 0.5),
    ] {
        let mut q = model.zero_posture();
        set_q(
            &model,
            &mut q,
            "r",
            &[
                ("shoulder_flexion", shoulder),
                ("elbow_flexion", elbow),
                ("forearm_pronation", pron),
            ],
        );
        let tau = torques(&model, &q, kg);
        let st = pa.solve(&model, &q, &tau).expect("solves");
        if st == ActivationStatus::Solved {
            check_kkt(&pa);
            solved += 1;
        } else {
            assert_eq!(st, ActivationStatus::OverCapacity);
        }
    }
    assert!(solved >= 3, "{solved} postures solved exactly");
}

#[test]
fn a_weight_in_the_hand_activates_the_elbow_flexors() {
    // Forearm horizontal, 2 kg in the hand: the elbow must flex against the load, so the
    // flexors carry it and the extensors stay at (or near) zero.
    let model = human_p50m();
    let mut pa = right_arm(&model);
    let mut q = model.zero_posture();
    set_q(&model, &mut q, "r", &[("elbow_flexion", 90.0)]);
    let tau = torques(&model, &q, 2.0);
    let elbow = model.dof_index("r_elbow_flexion").expect("dof");
    assert!(tau[elbow] > 5.0, "elbow torque {}", tau[elbow]);
    assert_eq!(
        pa.solve(&model, &q, &tau).expect("solves"),
        ActivationStatus::Solved
    );
    let a = |name: &str| pa.solver.activations[pa.set.index(name).expect("muscle")];
    for flexor in ["r_BRA", "r_BIClong", "r_BICshort", "r_brachiorad_2"] {
        assert!(a(flexor) > 0.01, "{flexor}: {}", a(flexor));
    }
    for extensor in ["r_TRIlat", "r_TRImed", "r_anconeus_3"] {
        assert!(
            a(extensor) < a("r_BRA") / 10.0,
            "{extensor}: {}",
            a(extensor)
        );
    }
}

#[test]
fn a_symmetric_posture_gives_the_same_activations_on_both_sides() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    // Both sides' DOF from the clavicle to the wrist and from the hip to the toes (the
    // sided DOF; the spine's are not, and their trunk lines are checked elsewhere).
    let dofs: Vec<usize> = set
        .all_spanned_dofs(&model)
        .into_iter()
        .filter(|&j| model.dof_names[j].starts_with("l_") || model.dof_names[j].starts_with("r_"))
        .collect();
    assert_eq!(dofs.len(), 2 * (2 + 7 + 3 + 1 + 2 + 1));
    let mut pa = PostureActivations::new(&model, set, &dofs).expect("prepared");
    let mut q = model.zero_posture();
    for side in ["l", "r"] {
        set_q(
            &model,
            &mut q,
            side,
            &[
                ("shoulder_flexion", 30.0),
                ("shoulder_abduction", 10.0),
                ("elbow_flexion", 70.0),
                ("forearm_pronation", 15.0),
                ("wrist_flexion", 10.0),
                ("hip_flexion", 30.0),
                ("knee_flexion", 40.0),
                ("ankle_dorsiflexion", 10.0),
            ],
        );
    }
    // Loads in both hands; the torques of a symmetric posture are mirrored by the model's
    // same-anatomical-sign convention (checked here, then used as they are).
    let tau = torques(&model, &q, 1.0);
    for (j, name) in model.dof_names.iter().enumerate() {
        if let Some(rest) = name.strip_prefix("r_") {
            let l = model.dof_index(&format!("l_{rest}")).expect("left twin");
            assert!(
                (tau[j] - tau[l]).abs() < 1e-9,
                "{name}: {} vs {}",
                tau[j],
                tau[l]
            );
        }
    }
    let st = pa.solve(&model, &q, &tau).expect("solves");
    assert_eq!(st, ActivationStatus::Solved);
    check_kkt(&pa);
    for (i, m) in pa.set.muscles.iter().enumerate() {
        let Some(rest) = m.name.strip_prefix("r_") else {
            continue;
        };
        let il = pa.set.index(&format!("l_{rest}")).expect("left twin");
        let (ar, al) = (pa.solver.activations[i], pa.solver.activations[il]);
        assert!((ar - al).abs() < 1e-6, "{}: right {ar}, left {al}", m.name);
    }
    for (k, &j) in pa.dofs().iter().enumerate() {
        if let Some(rest) = model.dof_names[j].strip_prefix("r_") {
            let l = model.dof_index(&format!("l_{rest}")).expect("left twin");
            let kl = pa
                .dofs()
                .iter()
                .position(|&d| d == l)
                .expect("left DOF in the problem");
            let (rr, rl) = (pa.solver.residuals_nm[k], pa.solver.residuals_nm[kl]);
            assert!(
                (rr - rl).abs() < 1e-6,
                "{}: {rr} vs {rl}",
                model.dof_names[j]
            );
        }
    }
}

#[test]
fn over_capacity_torques_give_a_status_and_finite_residuals() {
    let model = human_p50m();
    let mut pa = right_arm(&model);
    let mut q = model.zero_posture();
    set_q(&model, &mut q, "r", &[("elbow_flexion", 90.0)]);
    let elbow = model.dof_index("r_elbow_flexion").expect("dof");
    let wrist = model.dof_index("r_wrist_flexion").expect("dof");
    for (e, w) in [
        (1.0e4, 0.0),
        (-5.0e3, 3.0e3),
        (1.0e12, -1.0e12),
        (300.0, 0.0),
    ] {
        let mut tau = vec![0.0; model.nv()];
        tau[elbow] = e;
        tau[wrist] = w;
        let st = pa.solve(&model, &q, &tau).expect("solves");
        assert_eq!(st, ActivationStatus::OverCapacity, "{e} {w}");
        let k = pa
            .dofs()
            .iter()
            .position(|&d| d == elbow)
            .expect("elbow row");
        assert!(pa.solver.is_over_capacity(k));
        assert!(pa.solver.residuals_nm[k].signum() == e.signum());
        for v in pa
            .solver
            .activations
            .iter()
            .chain(&pa.solver.residuals_nm)
            .chain(&pa.solver.produced_torques_nm)
        {
            assert!(v.is_finite());
        }
        assert!(
            pa.solver
                .activations
                .iter()
                .all(|a| (0.0..=1.0).contains(a))
        );
    }
    // NaN torques are invalid input, not NaN activations.
    let mut tau = vec![0.0; model.nv()];
    tau[elbow] = f64::NAN;
    assert_eq!(
        pa.solve(&model, &q, &tau).expect("solves"),
        ActivationStatus::InvalidInput
    );
    assert!(pa.solver.activations.iter().all(|a| *a == 0.0));
}

#[test]
fn the_dual_newton_method_agrees_with_the_active_set_qp() {
    // Both solve the same strictly convex QP exactly, so their activations agree; the dual
    // method is tried first and must be the one that solved (no fallback) at these postures.
    let model = human_p50m();
    let mut pa = right_arm(&model);
    let mut qp = right_arm(&model);
    qp.solver.set_dual_newton(false);
    for (shoulder, elbow, kg) in [(0.0, 90.0, 2.0), (20.0, 60.0, 1.0), (45.0, 30.0, 0.5)] {
        let mut q = model.zero_posture();
        set_q(
            &model,
            &mut q,
            "r",
            &[("shoulder_flexion", shoulder), ("elbow_flexion", elbow)],
        );
        let tau = torques(&model, &q, kg);
        assert_eq!(
            pa.solve(&model, &q, &tau).expect("solves"),
            ActivationStatus::Solved
        );
        assert!(pa.solver.dual_iterations() > 0);
        assert_eq!(
            qp.solve(&model, &q, &tau).expect("solves"),
            ActivationStatus::Solved
        );
        for (a, b) in pa.solver.activations.iter().zip(&qp.solver.activations) {
            assert!((a - b).abs() < 1e-7, "{a} vs {b}");
        }
        check_kkt(&pa);
    }
}

#[test]
fn the_partial_forward_kinematics_gives_the_full_moment_arms() {
    // PostureActivations updates only the frames its muscles need; the moment arms must equal
    // those from a full forward kinematics.
    let model = human_p50m();
    let mut pa = right_arm(&model);
    let mut q = model.zero_posture();
    for (j, v) in q.iter_mut().enumerate().skip(model.floating_base_dofs) {
        *v = 0.3 * ((j as f64) * 0.7).sin();
    }
    let tau = torques(&model, &q, 1.0);
    pa.solve(&model, &q, &tau).expect("solves");
    let mut full = muscle::MomentArms::new(&model, &pa.set, pa.dofs()).expect("prepared");
    let mut d = Data::new(&model);
    forward_kinematics(&model, &mut d, &q).expect("fk");
    full.update(&pa.set, &d);
    for (a, b) in pa.arms.moment_arms_m.iter().zip(&full.moment_arms_m) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    // A non-finite posture is invalid input, not a panic or NaN activations.
    q[model.dof_index("r_elbow_flexion").expect("dof")] = f64::NAN;
    assert_eq!(
        pa.solve(&model, &q, &tau).expect("lengths are right"),
        ActivationStatus::InvalidInput
    );
    assert!(pa.solver.activations.iter().all(|a| *a == 0.0));
}

/// With muscle physiology each muscle's force per unit activation is its Millard capacity at
/// its path length and lengthening speed (computed here independently: the length from the
/// set, the speed by a central difference of the length along the joint velocities), and the
/// torque equality holds with those capacities.
#[test]
fn physiology_scales_each_muscle_by_its_capacity() {
    use muscle::hill::Millard2012;
    let model = human_p50m();
    let mut pa = right_arm(&model);
    pa.set_physiology(&model, true).expect("physiology");
    let mut q = model.zero_posture();
    set_q(
        &model,
        &mut q,
        "r",
        &[("shoulder_flexion", 20.0), ("elbow_flexion", 70.0)],
    );
    let mut qd = vec![0.0; model.nv()];
    qd[model.dof_index("r_elbow_flexion").expect("dof")] = 2.0;
    qd[model.dof_index("r_shoulder_flexion").expect("dof")] = -0.5;
    let tau = torques(&model, &q, 1.0);
    let st = pa.solve_moving(&model, &q, &qd, &tau).expect("solves");
    assert_eq!(st, ActivationStatus::Solved);
    let mut d = Data::new(&model);
    let length = |q: &[f64], d: &mut Data, i: usize| {
        forward_kinematics(&model, d, q).expect("fk");
        pa.set.path_length(d, i)
    };
    let h = 1e-6;
    let mut differs = 0;
    for (i, m) in pa.set.muscles.iter().enumerate() {
        let l = length(&q, &mut d, i);
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
        let speed = (length(&qp, &mut d, i) - length(&qm, &mut d, i)) / (2.0 * h);
        let unit = Millard2012::new(
            m.fmax_n,
            m.optimal_fibre_length_m,
            m.tendon_slack_length_m,
            m.pennation_rad,
            10.0,
            0.1,
        );
        let expected = unit.capacity(l, speed);
        let got = pa.capacity_n()[i];
        assert!(
            (got - expected).abs() <= 1e-6 * m.fmax_n,
            "{}: capacity {got} vs {expected}",
            m.name
        );
        if (got - m.fmax_n).abs() > 0.01 * m.fmax_n {
            differs += 1;
        }
    }
    assert!(
        differs > 10,
        "the capacities differ from F_max for {differs} muscles only"
    );
    // The torques are produced with the capacities.
    for (k, &j) in pa.dofs().iter().enumerate() {
        let produced: f64 = (0..pa.set.len())
            .map(|i| {
                pa.arms.moment_arms_m[k * pa.set.len() + i]
                    * pa.capacity_n()[i]
                    * pa.solver.activations[i]
            })
            .sum();
        assert!(
            (produced - tau[j]).abs() < 1e-6,
            "{}: {produced} vs {}",
            model.dof_names[j],
            tau[j]
        );
    }
    // Off again: F_max.
    pa.set_physiology(&model, false).expect("off");
    pa.solve(&model, &q, &tau).expect("solves");
    for (i, m) in pa.set.muscles.iter().enumerate() {
        assert_eq!(pa.capacity_n()[i], m.fmax_n);
    }
}

/// The groups the shoulder-girdle and trunk lines belong to (DAS4 girdle elements, the
/// clavicular deltoid and pectoralis, gait2392's erector spinae and obliques).
const GIRDLE_AND_TRUNK: [&str; 11] = [
    "trapezius_scapular",
    "trapezius_clavicular",
    "levator_scapulae",
    "rhomboids",
    "serratus_anterior",
    "pectoralis_minor",
    "deltoid_clavicular",
    "pectoralis_major_clavicular",
    "ercspn",
    "intobl",
    "extobl",
];

#[test]
fn the_girdle_and_trunk_muscles_carry_the_clavicle_and_lumbar_torques() {
    // Arms 60 deg forward, elbows at 30 deg, trunk bent 10 deg forward at each lumbar joint,
    // 3 kg in each hand: the clavicle must be held up and forward-pulled against the arm's
    // weight and the lumbar spine extended against the trunk's and the loads'.
    let model = human_p50m();
    let mut q = model.neutral.clone();
    for side in ["l", "r"] {
        set_q(
            &model,
            &mut q,
            side,
            &[("shoulder_flexion", 60.0), ("elbow_flexion", 30.0)],
        );
    }
    for level in ["l4l5", "t12l1"] {
        q[model.dof_index(&format!("{level}_flexion")).expect("dof")] = 10f64.to_radians();
    }
    let tau = torques(&model, &q, 3.0);
    let mut with = PostureActivations::standard_body(&model, |_| true).expect("prepared");
    let dofs = with.dofs().to_vec();
    let name = |j: usize| model.dof_names[j].as_str();
    let carried = |n: &str| n.contains("clavicle") || n.starts_with("l4l5");
    for n in [
        "r_clavicle_elevation",
        "l_clavicle_protraction",
        "l4l5_flexion",
        "l4l5_axial_rotation",
    ] {
        assert!(
            dofs.contains(&model.dof_index(n).expect("dof")),
            "{n} in the problem"
        );
    }
    // The same problem without the new lines: latissimus dorsi and pectoralis major are the
    // only other muscles that cross the clavicle, and none crosses the spine.
    let full = MuscleSet::standard(&model).expect("loads");
    let without_set = full.filter(|m| !GIRDLE_AND_TRUNK.contains(&m.group.as_str()));
    assert!(without_set.len() + 2 * 45 == full.len(), "{}", full.len());
    let mut without = PostureActivations::new(&model, without_set, &dofs).expect("prepared");
    let st_with = with.solve(&model, &q, &tau).expect("solves");
    let st_without = without.solve(&model, &q, &tau).expect("solves");
    assert_eq!(st_without, ActivationStatus::OverCapacity);
    let mut before_total = 0.0;
    for (k, &j) in dofs.iter().enumerate() {
        let (before, after) = (without.solver.residuals_nm[k], with.solver.residuals_nm[k]);
        if carried(name(j)) {
            eprintln!(
                "{:28} torque {:8.2} N m, residual without the new lines {before:8.2}, with {after:8.4}",
                name(j),
                tau[j]
            );
            before_total += before.abs();
            assert!(after.abs() < 1e-3, "{}: residual {after}", name(j));
        }
    }
    // The lumbar torque is large and had no muscle at all before.
    let j = model.dof_index("l4l5_flexion").expect("dof");
    let k = dofs.iter().position(|&d| d == j).expect("row");
    assert!(tau[j] < -20.0, "l4l5_flexion: {} N m", tau[j]);
    assert!((without.solver.residuals_nm[k] - tau[j]).abs() < 1e-6);
    // Extended by the erector spinae.
    let a = |m: &str| with.solver.activations[with.set.index(m).expect("muscle")];
    assert!(a("r_ercspn") > 0.01 && a("l_ercspn") > 0.01);
    assert!(before_total > 50.0, "{before_total}");
    assert_eq!(
        st_with,
        ActivationStatus::Solved,
        "{:?}",
        with.solver.residuals_nm
    );
    check_kkt(&with);
    // Every force within [0, capacity].
    for (i, m) in with.set.muscles.iter().enumerate() {
        let f = with.solver.activations[i] * with.capacity_n()[i];
        assert!(
            (0.0..=with.capacity_n()[i]).contains(&f),
            "{}: {f} N of {}",
            m.name,
            with.capacity_n()[i]
        );
    }
    // The neck stays without muscles, and says why.
    let gaps = with.dofs_without_muscles(&model);
    for n in ["neck_flexion", "head_flexion"] {
        let j = model.dof_index(n).expect("dof");
        let (_, reason) = gaps.iter().find(|(d, _)| *d == j).expect("neck listed");
        assert!(
            reason.is_some_and(|r| r.contains("no muscle data")),
            "{n}: {reason:?}"
        );
        eprintln!(
            "{n:28} torque {:8.2} N m, without muscles: {reason:?}",
            tau[j]
        );
    }
    for n in ["t12l1_flexion", "t6t7_flexion", "t1t2_flexion"] {
        let j = model.dof_index(n).expect("dof");
        let (_, reason) = gaps.iter().find(|(d, _)| *d == j).expect("listed");
        assert!(reason.is_some(), "{n}");
        eprintln!(
            "{n:28} torque {:8.2} N m, without muscles: {reason:?}",
            tau[j]
        );
    }
}
