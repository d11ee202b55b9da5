//! Motion prediction: spline derivatives, problem derivatives, the torques of the solution,
//! its constraints, and an analytic optimum.

use std::ops::ControlFlow;
use std::sync::OnceLock;

use glam::{DMat3, DVec3};
use optim::motion::scene::MotionScene;
use optim::motion::{
    BSpline, HandLoad, MotionObjective, MotionProblem, MotionSolution, MotionSpec,
    TorqueDerivatives, TorqueLimit, ViaPoint, default_sqp_options, solve_motion,
    solve_motion_cancellable,
};
use optim::sqp::{NlpProblem, SqpStatus};
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::{PointLoad, rnea, static_torques};
use skeleton::sample_models::{Lcg, planar_arm, upper_body_21};
use skeleton::{Data, Joint, JointKind, Model, ModelBuilder, Preset};

const LIFT: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg.json"
));

fn lift_scene() -> MotionScene {
    MotionScene::from_json(LIFT).expect("the shipped scene parses")
}

/// The paper's example, solved once and shared by the tests that inspect it.
fn lift() -> &'static (MotionProblem, MotionSolution) {
    static CELL: OnceLock<(MotionProblem, MotionSolution)> = OnceLock::new();
    CELL.get_or_init(|| {
        let mut p = lift_scene().compile().expect("the scene compiles").problem;
        let mut count = 0;
        let sol = solve_motion(&mut p, default_sqp_options(), &mut |_| count += 1)
            .expect("the solution evaluates");
        assert!(count > 0, "the progress callback was called");
        (p, sol)
    })
}

#[test]
fn bspline_basis_and_derivatives_match_finite_differences() {
    let mut rng = Lcg::new(7);
    for &(nc, t_end) in &[(4usize, 1.0), (7, 2.0), (10, 2.0), (13, 0.7)] {
        let s = BSpline::new(nc, t_end).expect("valid basis");
        let ctrl: Vec<f64> = (0..nc).map(|_| rng.range(-1.0, 1.0)).collect();
        assert!((s.eval(&ctrl, 0.0)[0] - ctrl[0]).abs() < 1e-14);
        assert!((s.eval(&ctrl, t_end)[0] - ctrl[nc - 1]).abs() < 1e-14);
        let h = 1e-6;
        for k in 0..=200 {
            // Include the knots themselves and points next to them.
            let t = (k as f64 / 200.0 * t_end).clamp(h, t_end - h);
            let b = s.basis(t);
            let sum: f64 = b.n[0].iter().sum();
            assert!((sum - 1.0).abs() < 1e-13, "partition of unity at {t}");
            assert!(b.n[0].iter().all(|v| *v >= -1e-15), "non-negative at {t}");
            assert!(b.n[1].iter().sum::<f64>().abs() < 1e-10);
            assert!(b.n[2].iter().sum::<f64>().abs() < 1e-8);
            let [_, d, dd] = s.eval(&ctrl, t);
            let p = s.eval(&ctrl, t + h);
            let m = s.eval(&ctrl, t - h);
            let fd1 = (p[0] - m[0]) / (2.0 * h);
            let fd2 = (p[1] - m[1]) / (2.0 * h);
            let scale = 1.0 + d.abs() + dd.abs();
            assert!((d - fd1).abs() < 1e-6 * scale, "qd at {t}: {d} vs {fd1}");
            // The second derivative jumps at the knots: compare inside the spans only.
            let near_knot = s.knots().iter().any(|u| (u - t).abs() < 2.0 * h);
            if !near_knot {
                assert!((dd - fd2).abs() < 1e-5 * scale, "qdd at {t}: {dd} vs {fd2}");
            }
        }
        // Zero end velocity from tied control points.
        let mut tied = ctrl.clone();
        tied[1] = tied[0];
        tied[nc - 2] = tied[nc - 1];
        assert!(s.eval(&tied, 0.0)[1].abs() < 1e-12);
        assert!(s.eval(&tied, t_end)[1].abs() < 1e-12);
        if nc >= 7 {
            tied[2] = tied[0];
            tied[nc - 3] = tied[nc - 1];
            assert!(s.eval(&tied, 0.0)[2].abs() < 1e-10);
            assert!(s.eval(&tied, t_end)[2].abs() < 1e-10);
        }
    }
    assert!(BSpline::new(3, 1.0).is_none());
    assert!(BSpline::new(5, 0.0).is_none());
}

/// A small problem on the 21-DOF upper body with a load, a via point and tight torque limits
/// (so that the smooth maximum weights matter), at a random point.
fn small_problem(objective: MotionObjective, mode: TorqueDerivatives) -> (MotionProblem, Vec<f64>) {
    let a = Preset::P50M.anthropometry();
    let model = upper_body_21(&a).expect("model");
    let n = model.nv();
    let mut k = vec![0.0; n];
    k[0] = 20.0;
    k[14] = 3.0;
    let model = model.with_stiffness(&k).expect("stiffness");
    let palm = model.point_index("r_palm").expect("palm");
    let palm = model.points[palm].clone();
    let q0 = model.neutral.clone();
    let mut q1 = model.neutral.clone();
    q1[0] = 0.3;
    q1[14] = 1.0;
    q1[17] = 0.8;
    let mut spec = MotionSpec::new(model, a.mass_kg, 1.0, 0.1, 8, q0, q1);
    spec.static_ends = false;
    spec.objective = objective;
    spec.load = Some(HandLoad {
        joint: palm.joint,
        point_in_joint: palm.point_in_joint,
        mass_kg: 5.0,
    });
    spec.via.push(ViaPoint {
        time_s: 0.45,
        joint: palm.joint,
        point_in_joint: palm.point_in_joint,
        target: DVec3::new(0.2, -0.3, 1.0),
    });
    for l in spec.torque_limits.iter_mut() {
        *l = TorqueLimit {
            lower_nm: -30.0,
            upper_nm: 25.0,
        };
    }
    spec.torque_limit_sharpness = 20.0;
    let mut p = MotionProblem::new(spec).expect("valid spec");
    p.derivatives = mode;
    let mut rng = Lcg::new(3);
    let mut x = p.initial_guess();
    let (mut lb, mut ub) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    p.bounds(&mut lb, &mut ub);
    for (i, v) in x.iter_mut().enumerate() {
        *v = (*v + rng.range(-0.1, 0.1)).clamp(lb[i], ub[i]);
    }
    (p, x)
}

struct Evaluation {
    f: f64,
    grad: Vec<f64>,
    ce: Vec<f64>,
    je: Vec<f64>,
    ci: Vec<f64>,
    ji: Vec<f64>,
}

fn evaluate(p: &mut MotionProblem, x: &[f64], derivatives: bool) -> Evaluation {
    let (n, me, mi) = p.dims();
    let mut e = Evaluation {
        f: 0.0,
        grad: vec![0.0; n],
        ce: vec![0.0; me],
        je: vec![0.0; me * n],
        ci: vec![0.0; mi],
        ji: vec![0.0; mi * n],
    };
    p.eval(
        x,
        derivatives,
        &mut e.f,
        &mut e.grad,
        &mut e.ce,
        &mut e.je,
        &mut e.ci,
        &mut e.ji,
    );
    e
}

fn check_derivatives(objective: MotionObjective, mode: TorqueDerivatives) {
    let (mut p, x) = small_problem(objective, mode);
    let (n, me, mi) = p.dims();
    assert_eq!((me, mi), (3, 21));
    let e = evaluate(&mut p, &x, true);
    assert!(e.f.is_finite());
    assert!(
        e.ci.iter().any(|c| *c < 0.5),
        "some torque limit is near-active"
    );
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[j] += h;
        xm[j] -= h;
        let ep = evaluate(&mut p, &xp, false);
        let em = evaluate(&mut p, &xm, false);
        let fd = (ep.f - em.f) / (2.0 * h);
        let err = (fd - e.grad[j]).abs() / (1e-3 + fd.abs().max(e.grad[j].abs()));
        worst = worst.max(err);
        assert!(
            err < 1e-4,
            "objective gradient {j}: analytic {} vs fd {fd}",
            e.grad[j]
        );
        for r in 0..me {
            let fd = (ep.ce[r] - em.ce[r]) / (2.0 * h);
            let an = e.je[r * n + j];
            assert!(
                (fd - an).abs() < 1e-6 + 1e-5 * fd.abs(),
                "via row {r} var {j}"
            );
        }
        for r in 0..mi {
            let fd = (ep.ci[r] - em.ci[r]) / (2.0 * h);
            let an = e.ji[r * n + j];
            assert!(
                (fd - an).abs() < 1e-5 + 1e-4 * fd.abs(),
                "torque-limit row {r} var {j}: analytic {an} vs fd {fd}"
            );
        }
    }
    assert!(worst < 1e-4);
}

#[test]
fn metabolic_gradient_and_jacobians_match_finite_differences() {
    check_derivatives(MotionObjective::default(), TorqueDerivatives::Analytic);
}

#[test]
fn forward_difference_mode_matches_finite_differences() {
    check_derivatives(
        MotionObjective::default(),
        TorqueDerivatives::ForwardDifferences,
    );
}

#[test]
fn central_difference_mode_matches_finite_differences() {
    check_derivatives(
        MotionObjective::default(),
        TorqueDerivatives::CentralDifferences,
    );
}

#[test]
fn torque_squared_gradient_matches_finite_differences() {
    check_derivatives(MotionObjective::TorqueSquared, TorqueDerivatives::Analytic);
}

#[test]
fn lift_example_converges() {
    let (_, sol) = lift();
    assert_eq!(sol.report.status, SqpStatus::Converged, "{:?}", sol.report);
    let e = sol.trajectory.energy;
    assert!((e.total_j - (e.mechanical_j + e.heat_j + e.basal_j)).abs() < 1e-9);
    // Basal rate of the 50th-percentile man (84.6 kg) for 2 s.
    assert!((e.basal_j - 2.0 * (0.685 * 84.6 + 29.8)).abs() < 1e-9);
    assert!(
        sol.objective < e.total_j,
        "smoothing lowers |x| by at most e"
    );
}

#[test]
fn output_torques_are_rnea_of_the_output_trajectory() {
    let (p, sol) = lift();
    let tr = &sol.trajectory;
    let model = p.loaded_model();
    let n = model.nv();
    let mut data = Data::new(model);
    let mut tau = vec![0.0; n];
    let spline = p.spline();
    let nc = spline.n_ctrl();
    for (k, &t) in tr.times_s.iter().enumerate() {
        let q = tr.row(&tr.q, k);
        let qd = tr.row(&tr.qd, k);
        let qdd = tr.row(&tr.qdd, k);
        // The trajectory is the spline of the control points.
        for j in 0..n {
            let v = spline.eval(&tr.control_points[j * nc..(j + 1) * nc], t);
            assert!((v[0] - q[j]).abs() < 1e-12);
            assert!((v[1] - qd[j]).abs() < 1e-10);
            assert!((v[2] - qdd[j]).abs() < 1e-9);
        }
        forward_kinematics(model, &mut data, q).expect("fk");
        rnea(model, &mut data, q, qd, qdd, &[], &mut tau).expect("rnea");
        for i in 0..n {
            assert!((tau[i] - tr.row(&tr.torques_nm, k)[i]).abs() < 1e-9);
        }
    }
    // Independent check of the load: at the static ends (qd = qdd = 0) the torques are the
    // static torques of the unloaded model with the load's weight as a point force.
    let base = &p.spec().model;
    let load = p.spec().load.expect("the scene has a load");
    let weight = PointLoad::weight(load.joint, load.point_in_joint, load.mass_kg);
    let mut data = Data::new(base);
    for k in [0, tr.times_s.len() - 1] {
        let q = tr.row(&tr.q, k);
        assert!(tr.row(&tr.qd, k).iter().all(|v| v.abs() < 1e-12));
        assert!(tr.row(&tr.qdd, k).iter().all(|v| v.abs() < 1e-9));
        forward_kinematics(base, &mut data, q).expect("fk");
        static_torques(base, &mut data, q, &[weight], &mut tau).expect("static");
        for i in 0..n {
            assert!((tau[i] - tr.row(&tr.torques_nm, k)[i]).abs() < 1e-6);
        }
    }
}

#[test]
fn constraints_hold_at_the_lift_solution() {
    let (p, sol) = lift();
    let tr = &sol.trajectory;
    let spec = p.spec();
    let n = tr.nv();
    let last = tr.times_s.len() - 1;
    for i in 0..n {
        assert!((tr.row(&tr.q, 0)[i] - spec.q_initial[i]).abs() < 1e-12);
        assert!((tr.row(&tr.q, last)[i] - spec.q_final[i]).abs() < 1e-12);
    }
    // Joint ranges: control points within the bounds, hence the profile (convex hull), which
    // is checked on a fine grid.
    let spline = p.spline();
    let nc = spline.n_ctrl();
    for j in 0..n {
        let ctrl = &tr.control_points[j * nc..(j + 1) * nc];
        for c in ctrl {
            assert!(*c >= spec.model.lower[j] - 1e-12 && *c <= spec.model.upper[j] + 1e-12);
        }
        for s in 0..=400 {
            let q = spline.eval(ctrl, 2.0 * s as f64 / 400.0)[0];
            assert!(q >= spec.model.lower[j] - 1e-12 && q <= spec.model.upper[j] + 1e-12);
        }
    }
    // Torque limits on the full grid (and the report agrees with a recount).
    for i in 0..n {
        let lim = spec.torque_limits[i];
        let worst = (0..=last)
            .map(|k| lim.ratio(tr.row(&tr.torques_nm, k)[i]))
            .fold(0.0, f64::max);
        assert!((worst - tr.max_torque_ratio[i]).abs() < 1e-12);
        assert!(worst <= 1.0, "{} at {worst} of its limit", tr.dof_names[i]);
        assert!(tr.max_torque_ratio_fine[i] <= 1.0);
    }
    // The hand starts and ends on the scene's targets (posture prediction).
    let scene = lift_scene();
    let model = p.loaded_model();
    let palm = &model.points[model.point_index("r_palm").expect("palm")];
    let mut data = Data::new(model);
    for (k, target) in [
        (0, scene.initial.hand.as_ref().map(|h| h.target)),
        (last, scene.final_.hand.as_ref().map(|h| h.target)),
    ] {
        forward_kinematics(model, &mut data, tr.row(&tr.q, k)).expect("fk");
        let p = data.world_from_joint[palm.joint].transform_point3(palm.point_in_joint);
        let target = target.expect("hand targets in the scene");
        assert!((p - target).length() < 1e-6, "hand at {p}, target {target}");
    }
}

#[test]
fn lift_torques_match_the_papers_observations() {
    // Initial posture: large spine lateral-bending torques; final posture: large spine
    // flexion-axis torques (the paper's Fig. 9 discussion).
    let (p, sol) = lift();
    let tr = &sol.trajectory;
    let names = &p.loaded_model().dof_names;
    let last = tr.times_s.len() - 1;
    let idx = |s: &str| names.iter().position(|n| n == s).expect("dof");
    let t0 = tr.row(&tr.torques_nm, 0);
    let t1 = tr.row(&tr.torques_nm, last);
    let lat = idx("l4l5_lateral_bending");
    let flex = idx("l4l5_flexion");
    assert!(t0[lat].abs() > 2.0 * t1[lat].abs());
    let upper_flex = idx("t6t7_flexion");
    assert!(t1[upper_flex].abs() > 1.5 * t0[upper_flex].abs());
    assert!(t0[lat].abs() > 30.0 && t1[flex].abs() > 30.0);
}

#[test]
fn via_points_and_binding_torque_limits_are_met() {
    // A two-link arm in a vertical plane swinging up fast, minimum torque squared: the free
    // solution's peak shoulder torque exceeds the limit imposed next (90 % of it), which must
    // then bind. (At 85 % the SQP ends in elastic mode without converging.)
    let model = planar_arm(2, 0.3, 2.0);
    let tip = model.points[model.point_index("tip").expect("tip")].clone();
    let make = |limit: f64| {
        let mut spec = MotionSpec::new(
            model.clone(),
            70.0,
            0.6,
            0.02,
            9,
            vec![0.0, 0.0],
            vec![-1.5, 0.0],
        );
        spec.objective = MotionObjective::TorqueSquared;
        spec.torque_limits = vec![TorqueLimit::symmetric(limit); 2];
        spec.via.push(ViaPoint {
            time_s: 0.3,
            joint: tip.joint,
            point_in_joint: tip.point_in_joint,
            target: DVec3::new(0.45, 0.0, 0.3),
        });
        MotionProblem::new(spec).expect("valid")
    };
    let mut free = make(1e4);
    let sol = solve_motion(&mut free, default_sqp_options(), &mut |_| {}).expect("solve");
    assert_eq!(sol.report.status, SqpStatus::Converged, "{:?}", sol.report);
    assert!(sol.trajectory.via_error_m < 1e-6);
    let peak = sol.max_torque_ratio() * 1e4;
    let limit = 0.9 * peak;

    let mut bound = make(limit);
    let sol = solve_motion(&mut bound, default_sqp_options(), &mut |_| {}).expect("solve");
    assert_eq!(sol.report.status, SqpStatus::Converged, "{:?}", sol.report);
    assert!(sol.trajectory.via_error_m < 1e-6);
    let ratio = sol.max_torque_ratio();
    assert!(ratio <= 1.0 + 1e-9, "limit held on the grid: {ratio}");
    assert!(ratio > 0.95, "the limit binds: {ratio}");
}

/// One revolute joint about the vertical axis (gravity exerts no torque about it) carrying a
/// rod: `tau = I qdd`.
fn turntable() -> (Model, f64) {
    let mut b = ModelBuilder::new();
    let j = b.add_joint(Joint {
        name: "yaw".into(),
        kind: JointKind::Revolute,
        parent: None,
        origin_in_world: DVec3::ZERO,
        axis_in_world: DVec3::Z,
        lower: -3.0,
        upper: 3.0,
        neutral: 0.0,
        range_source: "test".into(),
    });
    let (m, l) = (2.0, 0.5);
    let rod = m * l * l / 12.0;
    b.add_body(
        j,
        m,
        DVec3::new(0.5 * l, 0.0, 0.0),
        DVec3::new(1e-4, rod, rod),
        DMat3::IDENTITY,
    );
    // Inertia about the axis: rod about its centre plus the parallel-axis term.
    let inertia = rod + m * (0.5 * l) * (0.5 * l);
    (b.build().expect("valid model"), inertia)
}

#[test]
fn one_joint_minimum_effort_is_the_analytic_cubic() {
    // min int_0^T tau^2 dt = I^2 int qdd^2 dt with q(0) = a, q(T) = b, qd(0) = qd(T) = 0.
    // Euler-Lagrange: q'''' = 0, so q is a cubic; the four boundary conditions give
    // q*(t) = a + (b - a)(3 s^2 - 2 s^3), s = t / T, the unique minimiser (the objective is
    // strictly convex on the affine space of admissible q). q* is a cubic polynomial, hence a
    // spline of the basis, with P_0 = P_1 and P_{n-2} = P_{n-1} (zero end velocities). The
    // integrand qdd^2 is quadratic on each span and every knot (0.4 s apart) lies on a
    // Simpson panel boundary (0.08 s), so the discrete objective equals the continuous one on
    // the spline space: the discrete minimiser is q* exactly.
    let (model, inertia) = turntable();
    let (a, b, t_end) = (-0.4, 1.1, 2.0);
    let mut spec = MotionSpec::new(model, 70.0, t_end, 0.04, 8, vec![a], vec![b]);
    spec.static_ends = false;
    spec.objective = MotionObjective::TorqueSquared;
    let mut p = MotionProblem::new(spec).expect("valid");
    let sol = solve_motion(&mut p, default_sqp_options(), &mut |_| {}).expect("solve");
    assert_eq!(sol.report.status, SqpStatus::Converged, "{:?}", sol.report);
    let tr = &sol.trajectory;
    for (k, &t) in tr.times_s.iter().enumerate() {
        let s = t / t_end;
        let q = a + (b - a) * (3.0 * s * s - 2.0 * s * s * s);
        let qdd = (b - a) * (6.0 - 12.0 * s) / (t_end * t_end);
        assert!((tr.q[k] - q).abs() < 1e-6, "q({t}) = {} vs {q}", tr.q[k]);
        assert!((tr.torques_nm[k] - inertia * qdd).abs() < 1e-5);
    }
    // The optimal effort: I^2 int qdd^2 = I^2 12 (b - a)^2 / T^3.
    let optimum = inertia * inertia * 12.0 * (b - a) * (b - a) / t_end.powi(3);
    assert!((sol.objective - optimum).abs() < 1e-6 * optimum);
}

#[test]
fn scene_errors_are_reported() {
    let bad_step = LIFT.replace("\"time_step_s\": 0.04", "\"time_step_s\": 0.03");
    let err = MotionScene::from_json(&bad_step)
        .expect("parses")
        .compile()
        .expect_err("0.03 does not divide 2");
    assert!(err.to_string().contains("does not divide"), "{err}");
    let unknown = LIFT.replace("\"duration_s\"", "\"duraton_s\"");
    assert!(MotionScene::from_json(&unknown).is_err());
    let far = LIFT.replace("[0.45, -0.20, 1.25]", "[2.0, -0.2, 1.25]");
    let err = MotionScene::from_json(&far)
        .expect("parses")
        .compile()
        .expect_err("unreachable");
    assert!(err.to_string().contains("cannot be reached"), "{err}");
}

/// A scene with the paper's lift and self-collision off: the unconstrained motion.
/// The lift with a heat coefficient of 0.5 W per N m for every joint, with and without
/// self-collision: the optimum swings the loaded arm behind the back, past the pelvis.
fn lift_with_heat(self_collision: bool) -> (MotionProblem, MotionSolution) {
    let text = LIFT.replace(
        "\"kind\": \"metabolic_energy\"",
        "\"kind\": \"metabolic_energy\", \"heat_rate\": 0.5",
    );
    assert!(text.contains("heat_rate"));
    let text = if self_collision {
        text
    } else {
        text.replace("\"model\"", "\"self_collision\": false, \"model\"")
    };
    let mut p = MotionScene::from_json(&text)
        .expect("parses")
        .compile()
        .expect("compiles")
        .problem;
    let sol = solve_motion(&mut p, default_sqp_options(), &mut |_| {}).expect("solves");
    (p, sol)
}

/// Smallest clearance `|c_a - c_b| - r_a - r_b` over the candidate pairs of `p` along the
/// spline of `control_points`, sampled `samples + 1` times (independent of the problem's own
/// check: spline, forward kinematics and sphere centres recomputed here).
fn clearance_along(p: &MotionProblem, control_points: &[f64], samples: usize) -> (f64, f64) {
    let model = p.loaded_model();
    let n = model.nv();
    let spline = p.spline();
    let nc = spline.n_ctrl();
    let spheres = &p.spec().spheres;
    let mut data = Data::new(model);
    let mut q = vec![0.0; n];
    let mut worst = (f64::INFINITY, 0.0);
    for s in 0..=samples {
        let t = spline.duration() * s as f64 / samples as f64;
        for j in 0..n {
            q[j] = spline.eval(&control_points[j * nc..(j + 1) * nc], t)[0];
        }
        forward_kinematics(model, &mut data, &q).expect("fk");
        let centre = |i: usize| match spheres[i].joint {
            Some(j) => data.world_from_joint[j].transform_point3(spheres[i].center),
            None => spheres[i].center,
        };
        for (a, b) in p.collision_candidates() {
            let c = (centre(a) - centre(b)).length() - spheres[a].radius_m - spheres[b].radius_m;
            if c < worst.0 {
                worst = (c, t);
            }
        }
    }
    worst
}

#[test]
fn lift_keeps_the_arm_out_of_the_body() {
    let (p, sol) = lift();
    assert!(p.collision_candidates().next().is_some());
    assert!(!p.collision_pairs().is_empty());
    // No pair interpenetrates, on the grid (where it is imposed with a 5 mm margin) and on a
    // grid ten times finer.
    let fine = clearance_along(p, &sol.trajectory.control_points, 500);
    assert!(fine.0 >= 0.0, "clearance {} m at t = {} s", fine.0, fine.1);
    let grid = sol.trajectory.min_clearance_m.expect("pairs");
    assert!(grid >= 0.005 - 1e-4, "grid clearance {grid}");
    assert!(sol.trajectory.min_clearance_fine_m.expect("pairs") >= 0.0);
    // With a heat coefficient of 0.5 W per N m the arm swings behind the back; without
    // self-collision that swing passes the right forearm through the pelvis: the constraint
    // matters there, and keeping the arm out costs energy.
    let (hp, heated) = lift_with_heat(true);
    let (_, free) = lift_with_heat(false);
    assert_eq!(free.report.status, SqpStatus::Converged);
    let kept = clearance_along(&hp, &heated.trajectory.control_points, 500);
    assert!(kept.0 >= 0.0, "clearance {} m at t = {} s", kept.0, kept.1);
    let through = clearance_along(&hp, &free.trajectory.control_points, 500);
    assert!(through.0 < -0.02, "free motion clearance {} m", through.0);
    assert!(heated.trajectory.energy.total_j > free.trajectory.energy.total_j);
}

/// The right palm's world position at every grid time of a lift solution.
fn palm_path(p: &MotionProblem, sol: &MotionSolution) -> Vec<DVec3> {
    let model = &p.spec().model;
    let palm = model
        .points
        .iter()
        .position(|b| b.name == "r_palm")
        .expect("palm");
    let mut data = Data::new(model);
    let tr = &sol.trajectory;
    (0..tr.times_s.len())
        .map(|k| {
            forward_kinematics(model, &mut data, tr.row(&tr.q, k)).expect("fk");
            skeleton::kinematics::body_point_in_world(model, &data, palm)
        })
        .collect()
}

/// The paper's 9 kg lift as its subjects moved: the loaded hand passes in front of the trunk
/// (ahead of the hips' frontal plane, x > 0, at every grid time) and rises without going
/// back down. The cause of the earlier swing behind the back is the heat term: with one heat
/// coefficient of 0.5 W per N m for every joint (no published value exists) the optimum is a
/// pendulum wind-up that takes the palm 30 cm or more behind the back.
#[test]
fn the_loaded_hand_passes_in_front_of_the_trunk() {
    let (p, sol) = lift();
    let path = palm_path(p, sol);
    let min_x = path.iter().map(|x| x.x).fold(f64::INFINITY, f64::min);
    assert!(min_x > 0.0, "the palm goes {min_x:.3} m behind the hips");
    for w in path.windows(2) {
        assert!(
            w[1].z > w[0].z - 0.005,
            "the palm drops: {} -> {}",
            w[0].z,
            w[1].z
        );
    }
    let (hp, heated) = lift_with_heat(true);
    let behind = palm_path(&hp, &heated)
        .iter()
        .map(|x| x.x)
        .fold(f64::INFINITY, f64::min);
    assert!(
        behind < -0.3,
        "with heat the palm reaches x = {behind:.3} m"
    );
}

#[test]
fn collision_jacobian_matches_finite_differences() {
    let (p0, _) = lift();
    let mut spec = p0.spec().clone();
    // Every candidate constrained, on a coarse grid.
    spec.collision_activation_m = 10.0;
    spec.time_step_s = 0.1;
    spec.control_points = 8;
    let mut p = MotionProblem::new(spec).expect("valid");
    let (nx, _, mi) = p.dims();
    let n = 21;
    // One row per pair of the spec, and every pair apart at the ends is constrained.
    assert_eq!(mi, n + p.spec().collision_pairs.len());
    assert_eq!(p.collision_pairs().len(), p.collision_candidates().count());
    let mut rng = Lcg::new(12);
    let mut x = p.initial_guess();
    let (mut lb, mut ub) = (vec![0.0; nx], vec![0.0; nx]);
    p.bounds(&mut lb, &mut ub);
    for (i, v) in x.iter_mut().enumerate() {
        *v = (*v + rng.range(-0.2, 0.2)).clamp(lb[i], ub[i]);
    }
    let e = evaluate(&mut p, &x, true);
    assert!(e.ci[n..].iter().all(|c| c.is_finite() && *c < 1.0));
    let h = 1e-6;
    let mut checked = 0;
    for j in 0..nx {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[j] += h;
        xm[j] -= h;
        let ep = evaluate(&mut p, &xp, false);
        let em = evaluate(&mut p, &xm, false);
        for r in n..mi {
            let fd = (ep.ci[r] - em.ci[r]) / (2.0 * h);
            let an = e.ji[r * nx + j];
            assert!(
                (fd - an).abs() < 1e-6 + 1e-4 * fd.abs(),
                "collision row {r} var {j}: analytic {an} vs fd {fd}"
            );
            checked += usize::from(fd.abs() > 1e-3);
        }
    }
    assert!(checked > 50, "the rows depend on the variables ({checked})");
}

#[test]
fn impossible_timing_ends_with_a_status_and_the_best_trajectory() {
    // The lift in 0.2 s needs far more torque than the limits allow.
    let text = LIFT
        .replace("\"duration_s\": 2.0", "\"duration_s\": 0.2")
        .replace("\"time_step_s\": 0.04", "\"time_step_s\": 0.02")
        .replace("\"model\"", "\"max_iterations\": 40, \"model\"");
    let compiled = MotionScene::from_json(&text)
        .expect("parses")
        .compile()
        .expect("compiles");
    assert_eq!(compiled.options.max_iterations, 40);
    let mut p = compiled.problem;
    let sol = solve_motion(&mut p, compiled.options, &mut |_| {}).expect("evaluates");
    assert_ne!(sol.report.status, SqpStatus::Converged, "{:?}", sol.report);
    assert!(sol.report.iterations <= 40);
    assert!(sol.report.max_violation > 1e-3);
    assert!(sol.max_torque_ratio() > 1.0);
    assert!(sol.trajectory.torques_nm.iter().all(|t| t.is_finite()));
    assert_eq!(sol.trajectory.times_s.len(), 11);
}

#[test]
fn loads_beyond_the_torque_limits_end_within_the_time_limit() {
    // 150 kg in one hand: no motion holds it within the limits.
    let text = LIFT
        .replace("\"mass_kg\": 9.0", "\"mass_kg\": 150.0")
        .replace("\"model\"", "\"time_limit_s\": 0.5, \"model\"");
    let compiled = MotionScene::from_json(&text)
        .expect("parses")
        .compile()
        .expect("compiles");
    assert_eq!(compiled.options.time_budget_us, Some(500_000));
    let mut p = compiled.problem;
    let sol = solve_motion(&mut p, compiled.options, &mut |_| {}).expect("evaluates");
    assert!(
        matches!(
            sol.report.status,
            SqpStatus::TimeLimit | SqpStatus::Unreachable | SqpStatus::MaxIterations
        ),
        "{:?}",
        sol.report
    );
    // The budget is kept to within one iteration (evaluations are milliseconds).
    assert!(sol.report.secs < 1.5, "{} s", sol.report.secs);
    assert!(sol.max_torque_ratio() > 1.0);
    assert!(sol.trajectory.q.iter().all(|v| v.is_finite()));
    // Bad limits are scene errors.
    for bad in ["\"time_limit_s\": 0.0,", "\"max_iterations\": 0,"] {
        let t = LIFT.replace("\"model\"", &format!("{bad} \"model\""));
        let err = MotionScene::from_json(&t)
            .expect("parses")
            .compile()
            .expect_err("bad limit");
        assert!(err.to_string().contains("must be"), "{err}");
    }
}

#[test]
fn progress_is_reported_per_iteration_and_a_solve_can_be_cancelled() {
    // Per iteration, in order, through the solver's hook.
    let mut p = lift_scene().compile().expect("compiles").problem;
    let mut seen = Vec::new();
    let sol = solve_motion_cancellable(&mut p, default_sqp_options(), &mut |it| {
        seen.push(*it);
        if it.iteration == 5 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .expect("evaluates");
    assert_eq!(sol.report.status, SqpStatus::Cancelled);
    assert_eq!(sol.report.iterations, 5);
    let iterations: Vec<usize> = seen.iter().map(|s| s.iteration).collect();
    assert_eq!(iterations, (0..=5).collect::<Vec<_>>());
    assert!(
        seen.iter()
            .all(|s| s.max_iterations == 300 && s.objective > 0.0)
    );
    assert!(sol.trajectory.torques_nm.iter().all(|t| t.is_finite()));
}

/// The torque limits of a motion are the population strengths the ergonomic assessment uses
/// where published data exist (Lategan & Kruger 2003: elbow flexion 0.78 and extension 0.67
/// N m per kg of men; Anderson et al. 2007: knee extension 0.163 body weight x stature), and
/// nominal elsewhere, each with its source; a scene's own limit says so.
#[test]
fn torque_limits_come_from_population_strength_where_data_exist() {
    let man = Preset::P50M.anthropometry();
    let names: Vec<String> = [
        "r_elbow_flexion",
        "r_knee_flexion",
        "r_shoulder_flexion",
        "l4l5_flexion",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (limits, sources) =
        optim::motion::population_torque_limits(&names, man.sex, man.mass_kg, man.stature_m);
    let weight_stature = man.mass_kg * skeleton::GRAVITY_MPS2 * man.stature_m;
    assert!((limits[0].upper_nm - 0.78 * man.mass_kg).abs() < 1e-9);
    assert!((limits[0].lower_nm + 0.67 * man.mass_kg).abs() < 1e-9);
    assert!(
        sources[0].starts_with("Lategan & Kruger 2003"),
        "{}",
        sources[0]
    );
    assert!((limits[1].lower_nm + 0.163 * weight_stature).abs() < 1e-9);
    assert!((limits[1].upper_nm - 0.087 * weight_stature).abs() < 1e-9);
    // Shoulder flexion at its best angle (89.9 N m at 0 deg); its extension has no data.
    assert!((limits[2].upper_nm - 89.9).abs() < 1e-9);
    assert_eq!(
        limits[2].lower_nm,
        optim::motion::default_torque_limit("r_shoulder_flexion").lower_nm
    );
    assert!(sources[2].contains("extension: nominal"), "{}", sources[2]);
    assert_eq!(sources[3], optim::motion::NOMINAL_TORQUE_LIMIT);
    // Women: no elbow data, so the nominal limit.
    let woman = Preset::P50F.anthropometry();
    let (limits, sources) =
        optim::motion::population_torque_limits(&names, woman.sex, woman.mass_kg, woman.stature_m);
    assert_eq!(
        limits[0],
        optim::motion::default_torque_limit("r_elbow_flexion")
    );
    assert_eq!(sources[0], optim::motion::NOMINAL_TORQUE_LIMIT);

    // The shipped lift takes them, and a scene's own limit is reported as the scene's.
    let compiled = lift_scene().compile().expect("compiles");
    let spec = compiled.problem.spec();
    let elbow = spec.model.dof_index("r_elbow_flexion").expect("dof");
    assert!(spec.torque_limit_sources[elbow].starts_with("Lategan & Kruger 2003"));
    let mut scene = lift_scene();
    scene.torque_limits_nm.insert(
        "r_elbow_flexion".into(),
        optim::motion::scene::TorqueLimitSpec::Symmetric(70.0),
    );
    let compiled = scene.compile().expect("compiles");
    let spec = compiled.problem.spec();
    assert_eq!(spec.torque_limit_sources[elbow], "the scene");
    assert_eq!(spec.torque_limits[elbow].upper_nm, 70.0);
}
