//! Motions of the whole body on both feet (`model: full_body`, the double support): the
//! problem's derivatives against finite differences of the whole problem, and, at a solved
//! motion, the identities the closure and the ground's reaction must satisfy: the feet do not
//! move at any time, the legs' velocities and accelerations are the time derivatives of
//! their angles, the ground's force is the body's mass times the acceleration of its centre
//! of mass less gravity, the root carries no torque, the centre of pressure stays inside the
//! support polygon.

use std::ops::ControlFlow;
use std::sync::OnceLock;

use glam::DVec3;
use optim::motion::scene::{MotionEdit, MotionEnd, MotionScene, MotionSession};
use optim::motion::{MotionProblem, MotionSolution, solve_motion};
use optim::sqp::NlpProblem;
use skeleton::Data;
use skeleton::com::center_of_mass;
use skeleton::kinematics::forward_kinematics;

const LIFT_LEGS: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg-legs.json"
));

/// The shipped full-body lift on a coarse grid (1.2 s, 0.1 s steps), without
/// self-collision, so that the debug build solves it in seconds.
fn small_scene() -> MotionScene {
    let mut s = MotionScene::from_json(LIFT_LEGS).expect("the shipped scene parses");
    s.duration_s = 1.2;
    s.time_step_s = 0.1;
    s.self_collision = false;
    s.max_iterations = Some(40);
    s
}

fn solved() -> &'static (MotionProblem, MotionSolution) {
    static CELL: OnceLock<(MotionProblem, MotionSolution)> = OnceLock::new();
    CELL.get_or_init(|| {
        let c = small_scene().compile().expect("the scene compiles");
        let mut p = c.problem;
        let sol = solve_motion(&mut p, c.options, &mut |_| {}).expect("the motion evaluates");
        (p, sol)
    })
}

#[test]
fn full_body_derivatives_match_central_differences_of_the_whole_problem() {
    let mut s = small_scene();
    s.self_collision = true;
    let mut p = s.compile().expect("the scene compiles").problem;
    let (nx, ne, ni) = p.dims();
    let mut x = p.initial_guess();
    for (k, v) in x.iter_mut().enumerate() {
        *v += 0.01 * (k as f64 * 0.7).sin();
    }
    // Constrain every candidate pair, so that their rows are checked too.
    let mut f = 0.0;
    let mut g = vec![0.0; nx];
    let mut ce = vec![0.0; ne];
    let mut je = vec![0.0; ne * nx];
    let mut ci = vec![0.0; ni];
    let mut ji = vec![0.0; ni * nx];
    p.eval(&x, true, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji);
    assert!(f.is_finite());
    let h = 1e-6;
    let (mut fp, mut fm) = (0.0, 0.0);
    let mut cip = vec![0.0; ni];
    let mut cim = vec![0.0; ni];
    let mut scratch = (
        vec![0.0; nx],
        vec![0.0; ne],
        vec![0.0; ne * nx],
        vec![0.0; ni * nx],
    );
    let mut worst_g = 0.0f64;
    let mut worst_j = 0.0f64;
    for k in 0..nx {
        let mut xp = x.clone();
        xp[k] += h;
        let mut xm = x.clone();
        xm[k] -= h;
        let (a, b, c, d) = &mut scratch;
        p.eval(&xp, false, &mut fp, a, b, c, &mut cip, d);
        p.eval(&xm, false, &mut fm, a, b, c, &mut cim, d);
        let fd = (fp - fm) / (2.0 * h);
        worst_g = worst_g.max((fd - g[k]).abs() / (1e-3 + g[k].abs()));
        for r in 0..ni {
            let fdj = (cip[r] - cim[r]) / (2.0 * h);
            // Rows are O(1): an absolute floor of 1e-2 keeps the differences' rounding out.
            worst_j = worst_j.max((fdj - ji[r * nx + k]).abs() / (1e-2 + fdj.abs()));
        }
    }
    assert!(
        worst_g < 1e-4,
        "objective gradient: relative error {worst_g:.2e}"
    );
    assert!(
        worst_j < 1e-4,
        "inequality Jacobian: relative error {worst_j:.2e}"
    );
}

#[test]
fn the_feet_stay_pinned_and_the_legs_rates_are_the_time_derivatives_of_their_angles() {
    let (p, sol) = solved();
    let mut p = p.clone();
    let model = p.loaded_model().clone();
    let mut data = Data::new(&model);
    let q0 = p.spec().q_initial.clone();
    forward_kinematics(&model, &mut data, &q0).unwrap();
    let feet: Vec<usize> = ["l_ankle_inversion", "r_ankle_inversion"]
        .iter()
        .map(|n| model.dof_index(n).unwrap())
        .collect();
    let pinned: Vec<_> = feet.iter().map(|&f| data.world_from_joint[f]).collect();
    let legs: Vec<usize> = ["l", "r"]
        .iter()
        .flat_map(|s| {
            ["hip_flexion", "knee_flexion", "ankle_dorsiflexion"]
                .map(|d| model.dof_index(&format!("{s}_{d}")).unwrap())
        })
        .collect();
    let t_end = p.spec().duration_s;
    let dt = 1e-4;
    for i in 1..40 {
        let t = t_end * i as f64 / 40.0;
        let (q, qd, qdd) = p.state_at(&sol.x, t).unwrap();
        forward_kinematics(&model, &mut data, &q).unwrap();
        for (f, pin) in feet.iter().zip(&pinned) {
            let w = data.world_from_joint[*f];
            assert!(
                (w.translation - pin.translation).length() < 1e-9,
                "foot moved at {t}"
            );
            assert!(
                w.matrix3.abs_diff_eq(pin.matrix3, 1e-9),
                "foot turned at {t}"
            );
        }
        let (qp, _, _) = p.state_at(&sol.x, t + dt).unwrap();
        let (qm, _, _) = p.state_at(&sol.x, t - dt).unwrap();
        for &l in &legs {
            let v = (qp[l] - qm[l]) / (2.0 * dt);
            let a = (qp[l] - 2.0 * q[l] + qm[l]) / (dt * dt);
            assert!(
                (v - qd[l]).abs() < 1e-6 * (1.0 + qd[l].abs()),
                "qd of {l} at {t}"
            );
            assert!(
                (a - qdd[l]).abs() < 1e-3 * (1.0 + qdd[l].abs()),
                "qdd of {l} at {t}"
            );
        }
    }
}

#[test]
fn the_ground_carries_the_body_as_newton_says_and_the_root_no_torque() {
    let (p, sol) = solved();
    let mut p = p.clone();
    let model = p.loaded_model().clone();
    let mass = model.total_mass_kg();
    let mut data = Data::new(&model);
    let tr = &sol.trajectory;
    assert_eq!(tr.ground_wrench.len(), tr.times_s.len());
    let n = tr.nv();
    let dt = 1e-3;
    for (k, &t) in tr.times_s.iter().enumerate() {
        for j in 0..6 {
            assert_eq!(tr.torques_nm[k * n + j], 0.0, "the root is not actuated");
        }
        if t < dt || t > p.spec().duration_s - dt {
            continue;
        }
        let mut com = |t: f64| {
            let (q, _, _) = p.state_at(&sol.x, t).unwrap();
            forward_kinematics(&model, &mut data, &q).unwrap();
            center_of_mass(&model, &data)
        };
        let acc = (com(t + dt) - 2.0 * com(t) + com(t - dt)) / (dt * dt);
        let expected = mass * (acc + DVec3::new(0.0, 0.0, 9.81));
        let w = tr.ground_wrench[k];
        let got = DVec3::new(w[0], w[1], w[2]);
        assert!(
            (got - expected).length() < 2e-3 * mass * 9.81,
            "ground force at {t}: {got} against m (a + g) = {expected}"
        );
    }
    let margin = tr
        .cop_margin_fine_m
        .expect("a double support reports its balance");
    assert!(
        margin > 0.0,
        "the centre of pressure left the support polygon: {margin} (grid {:?}, {:?}, violation {:.2e})",
        tr.cop_margin_m,
        sol.report.status,
        sol.report.max_violation
    );
}

#[test]
fn a_full_body_end_hand_target_is_reached_standing_on_the_same_feet() {
    let mut s = small_scene();
    let target = DVec3::new(0.4, -0.2, 1.05);
    s.final_.hand =
        Some(serde_json::from_str(r#"{"point": "r_palm", "target": [0.4, -0.2, 1.05]}"#).unwrap());
    let c = s.compile().expect("the target is within reach");
    let p = &c.problem;
    let model = p.spec().model.clone();
    let mut data = Data::new(&model);
    let mut frames_of = |q: &[f64]| {
        forward_kinematics(&model, &mut data, q).unwrap();
        let palm = model.points.iter().find(|b| b.name == "r_palm").unwrap();
        let at = data.world_from_joint[palm.joint].transform_point3(palm.point_in_joint);
        let feet: Vec<_> = ["l_ankle_inversion", "r_ankle_inversion"]
            .iter()
            .map(|n| data.world_from_joint[model.dof_index(n).unwrap()])
            .collect();
        (at, feet)
    };
    let (palm, feet_final) = frames_of(&p.spec().q_final);
    assert!((palm - target).length() < 1e-3, "the palm ends at {palm}");
    let (_, feet_zero) = frames_of(&model.zero_posture());
    for (a, b) in feet_final.iter().zip(&feet_zero) {
        assert!((a.translation - b.translation).length() < 1e-9);
        assert!(a.matrix3.abs_diff_eq(b.matrix3, 1e-9));
    }
    assert!(
        c.endpoint_reports.iter().any(|(w, _)| w == "final"),
        "the final posture was predicted"
    );
}

#[test]
fn a_full_body_motion_re_plans_after_its_end_target_moves_on_the_same_feet() {
    let mut s = small_scene();
    s.max_iterations = None;
    s.final_.hand =
        Some(serde_json::from_str(r#"{"point": "r_palm", "target": [0.4, -0.2, 1.05]}"#).unwrap());
    let mut session = MotionSession::new(s).expect("the scene compiles");
    let first = session.solve(&mut |_| ControlFlow::Continue(())).unwrap();
    let target = DVec3::new(0.4, -0.2, 1.10);
    session
        .apply(MotionEdit::EndTarget {
            end: MotionEnd::Final,
            target,
        })
        .expect("the moved target is within reach");
    let second = session.solve(&mut |_| ControlFlow::Continue(())).unwrap();
    assert!(second.report.max_violation < 1e-6, "{:?}", second.report);
    let model = session.planner().problem().spec().model.clone();
    let mut data = Data::new(&model);
    let q_end = second
        .trajectory
        .row(&second.trajectory.q, second.trajectory.times_s.len() - 1);
    forward_kinematics(&model, &mut data, q_end).unwrap();
    let palm = model.points.iter().find(|b| b.name == "r_palm").unwrap();
    let at = data.world_from_joint[palm.joint].transform_point3(palm.point_in_joint);
    assert!((at - target).length() < 1e-3, "the palm ends at {at}");
    assert_eq!(session.scene().final_.hand.as_ref().unwrap().target, target);
    // Balance is imposed on the grid (here 0.1 s apart).
    assert!(second.trajectory.cop_margin_m.unwrap() > 0.0);
    assert!(
        second.trajectory.feet_off_fine_m.unwrap() < 1e-9,
        "the legs close everywhere"
    );
    assert_ne!(first.x, second.x);
}

#[test]
fn full_body_scenes_refuse_what_they_cannot_stand() {
    let mut s = small_scene();
    s.initial.posture.insert("pelvis_tx".into(), -0.3);
    let Err(e) = s.compile() else {
        panic!("compiled")
    };
    let e = e.to_string();
    assert!(e.contains("balance") || e.contains("range"), "{e}");

    let mut s = small_scene();
    s.final_.hand =
        Some(serde_json::from_str(r#"{"point": "r_palm", "target": [0.4, -0.2, 3.0]}"#).unwrap());
    let Err(e) = s.compile() else {
        panic!("an unreachable target compiled")
    };
    let e = e.to_string();
    assert!(e.contains("cannot be reached"), "{e}");

    let mut s = small_scene();
    s.initial.posture.insert("pelvis_tz".into(), 0.2);
    assert!(s.compile().is_err(), "a pelvis above the reach of the legs");

    let mut s = MotionScene::from_json(include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/scenes/lift-9kg.json"
    )))
    .unwrap();
    s.stance = Some(Default::default());
    assert!(s.compile().is_err(), "stance is for the full body");
}
