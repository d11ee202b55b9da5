//! Re-planning a motion after an edit (`MotionSession`): a warm re-plan from the last motion
//! reaches the optimum a cold solve of the edited scene reaches, the scene it keeps is the
//! problem it solves, and bad edits change nothing.

use std::ops::ControlFlow;
use std::sync::OnceLock;

use glam::DVec3;
use optim::motion::scene::{MotionEdit, MotionEnd, MotionScene, MotionSession};
use optim::motion::{MotionProblem, MotionSolution};
use optim::sqp::{NlpProblem, SqpStatus};
use skeleton::Data;
use skeleton::kinematics::forward_kinematics;

const LIFT_VIA: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/scenes/lift-9kg-via.json"
));

fn go(_: &optim::motion::MotionProgress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// The shipped lift with a via point, solved cold once: the session (its solver state
/// included) and the solution.
fn solved() -> &'static (MotionSession, MotionSolution) {
    static CELL: OnceLock<(MotionSession, MotionSolution)> = OnceLock::new();
    CELL.get_or_init(|| {
        let scene = MotionScene::from_json(LIFT_VIA).expect("the shipped scene parses");
        let mut s = MotionSession::new(scene).expect("compiles");
        assert!(!s.planner().warm());
        let sol = s.solve(&mut go).expect("evaluates");
        assert_eq!(sol.report.status, SqpStatus::Converged);
        assert!(s.planner().warm());
        (s, sol)
    })
}

/// A cold solve of `scene` (as `mannequin motion` solves it).
fn cold(scene: &MotionScene) -> (MotionSession, MotionSolution) {
    let mut s = MotionSession::new(scene.clone()).expect("the edited scene compiles");
    let sol = s.solve(&mut go).expect("evaluates");
    (s, sol)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Where `point_in_joint` of `joint` is at time `t` of the solution's spline.
fn point_at(p: &MotionProblem, ctrl: &[f64], joint: usize, point: DVec3, t: f64) -> DVec3 {
    let model = p.loaded_model();
    let n = model.nv();
    let nc = p.spline().n_ctrl();
    let q: Vec<f64> = (0..n)
        .map(|j| p.spline().eval(&ctrl[j * nc..(j + 1) * nc], t)[0])
        .collect();
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, &q).expect("fk");
    data.world_from_joint[joint].transform_point3(point)
}

#[test]
fn a_warm_replan_after_a_via_point_moves_reaches_the_cold_optimum_of_the_edited_scene() {
    let (session, first) = solved();
    let mut s = session.clone();
    let dims = s.planner().problem().dims();
    let moved = DVec3::new(0.40, -0.35, 1.0); // 5 cm forward
    s.apply(MotionEdit::Via {
        index: 0,
        target: moved,
    })
    .expect("a valid edit");
    assert_eq!(
        s.scene().via[0].at.target,
        moved,
        "the scene follows the edit"
    );
    assert_eq!(s.planner().problem().dims(), dims, "the structure stays");
    let warm = s.solve(&mut go).expect("evaluates");
    assert_eq!(warm.report.status, SqpStatus::Converged);
    // The saved scene, solved cold, is the same motion.
    let text = serde_json::to_string(s.scene()).expect("serialises");
    let reread = MotionScene::from_json(&text).expect("reads back");
    assert_eq!(&reread, s.scene());
    let (_, cold_sol) = cold(&reread);
    assert_eq!(cold_sol.report.status, SqpStatus::Converged);
    let rel = (warm.objective - cold_sol.objective).abs() / cold_sol.objective;
    assert!(
        rel < 1e-7,
        "warm {} J, cold {} J",
        warm.objective,
        cold_sol.objective
    );
    let dx = max_abs_diff(&warm.x, &cold_sol.x);
    assert!(dx < 1e-3, "control points differ by {dx} rad");
    assert!(
        warm.report.iterations < cold_sol.report.iterations,
        "warm {} iterations, cold {}",
        warm.report.iterations,
        cold_sol.report.iterations
    );
    // The via point is met where it moved to, and the motion changed.
    let via = s.planner().problem().spec().via[0];
    let p = point_at(
        s.planner().problem(),
        &warm.trajectory.control_points,
        via.joint,
        via.point_in_joint,
        via.time_s,
    );
    assert!((p - moved).length() < 1e-6, "the palm at {p}");
    assert!(max_abs_diff(&warm.x, &first.x) > 1e-2);
    // Moved back, the re-plan returns to the first motion.
    s.apply(MotionEdit::Via {
        index: 0,
        target: DVec3::new(0.35, -0.35, 1.0),
    })
    .expect("a valid edit");
    let back = s.solve(&mut go).expect("evaluates");
    assert_eq!(back.report.status, SqpStatus::Converged);
    assert!((back.objective - first.objective).abs() / first.objective < 1e-7);
    assert!(max_abs_diff(&back.x, &first.x) < 1e-3);
}

#[test]
fn moving_an_end_target_replans_to_the_edited_end_posture() {
    let (session, _) = solved();
    let mut s = session.clone();
    let target = DVec3::new(0.45, -0.20, 1.35); // 10 cm up
    s.apply(MotionEdit::EndTarget {
        end: MotionEnd::Final,
        target,
    })
    .expect("a reachable target");
    let warm = s.solve(&mut go).expect("evaluates");
    assert_eq!(warm.report.status, SqpStatus::Converged);
    let (c, cold_sol) = cold(s.scene());
    assert_eq!(cold_sol.report.status, SqpStatus::Converged);
    // The end posture is the one the compile of the edited scene predicts, exactly.
    let (pw, pc) = (s.planner().problem().spec(), c.planner().problem().spec());
    assert_eq!(pw.q_final, pc.q_final);
    assert_eq!(pw.q_initial, pc.q_initial);
    // The motion ends there with the palm on the new target.
    let load = pw.load.expect("the scene's load");
    let p = point_at(
        s.planner().problem(),
        &warm.trajectory.control_points,
        load.joint,
        load.point_in_joint,
        2.0,
    );
    assert!((p - target).length() < 1e-3, "the palm ends at {p}");
    // A local optimum at least as good as the cold solve's (from the smoothstep guess the
    // cold solve may settle in another basin; it never finds a lower one here).
    assert!(
        warm.objective <= cold_sol.objective * (1.0 + 1e-7),
        "warm {} J, cold {} J",
        warm.objective,
        cold_sol.objective
    );
}

#[test]
fn bad_edits_are_errors_and_change_nothing() {
    let (session, _) = solved();
    let mut s = session.clone();
    let before = s.scene().clone();
    let spec_before = s.planner().problem().spec().q_final.clone();
    for (edit, needle) in [
        (
            MotionEdit::Via {
                index: 3,
                target: DVec3::ZERO,
            },
            "no via point 3",
        ),
        (
            MotionEdit::Via {
                index: 0,
                target: DVec3::new(f64::NAN, 0.0, 1.0),
            },
            "finite",
        ),
        (
            MotionEdit::EndTarget {
                end: MotionEnd::Final,
                target: DVec3::new(0.0, f64::INFINITY, 1.0),
            },
            "not finite",
        ),
        (
            MotionEdit::EndTarget {
                end: MotionEnd::Final,
                target: DVec3::new(3.0, -0.2, 1.25),
            },
            "cannot be reached",
        ),
    ] {
        let e = s.apply(edit).expect_err("a bad edit");
        assert!(e.to_string().contains(needle), "{edit:?}: {e}");
        assert_eq!(s.scene(), &before, "{edit:?}");
        assert_eq!(s.planner().problem().spec().q_final, spec_before);
        assert_eq!(
            s.planner().problem().spec().via[0].target,
            before.via[0].at.target
        );
    }
    // An end given by angles alone has no target to move.
    let mut by_angles = before.clone();
    by_angles.initial.hand = None;
    by_angles
        .initial
        .posture
        .insert("r_elbow_flexion".into(), 0.3);
    let mut t = MotionSession::new(by_angles).expect("compiles");
    let e = t
        .apply(MotionEdit::EndTarget {
            end: MotionEnd::Initial,
            target: DVec3::new(0.1, -0.3, 0.8),
        })
        .expect_err("no hand target");
    assert!(e.to_string().contains("no hand target"), "{e}");
    assert_eq!(
        t.edit_targets().len(),
        2,
        "the via point and the final target"
    );
    // The problem's own setters check too.
    let mut p = session.planner().problem().clone();
    let (qi, qf) = (p.spec().q_initial.clone(), p.spec().q_final.clone());
    assert!(p.set_end_postures(&qi[1..], &qf).is_err());
    let mut out = qf.clone();
    out[0] = 10.0;
    let e = p.set_end_postures(&qi, &out).expect_err("out of range");
    assert!(e.to_string().contains("outside its range"), "{e}");
    assert_eq!(p.spec().q_final, qf);
    assert!(p.set_via_target(1, DVec3::ZERO).is_err());
    // Unchanged end postures keep every pair as it was.
    let pairs = p.collision_pairs();
    p.set_end_postures(&qi, &qf).expect("valid");
    assert_eq!(p.collision_pairs(), pairs);
}
