//! The reach envelope contains every point a direct posture solve reaches.

use std::sync::Arc;

use ergonomics::Side;
use ergonomics::reach::{ReachOptions, ReachProblem, Stance, reach_envelope};
use glam::{DMat3, DVec3};
use optim::geometry::{Obstacle, signed_distance};
use skeleton::sample_models::{Lcg, human_p50m};

fn check(stance: Stance) {
    let model = Arc::new(human_p50m());
    let options = ReachOptions {
        hand: Side::Right,
        stance,
        rings: 3,
        segments: 6,
        max_distance_m: 1.2,
        bisection_steps: 5,
        tolerance_m: 0.005,
        ..ReachOptions::default()
    };
    let env = reach_envelope(model.clone(), options.clone()).expect("envelope");
    assert_eq!(env.vertices_m.len(), 2 + 3 * 6);
    assert!(env.radii_m.iter().all(|r| r.is_finite() && *r >= 0.0));
    // Forward, at shoulder height, the arm's length at least is reachable.
    assert!(env.radii_m.iter().cloned().fold(0.0, f64::max) > 0.5);
    // Tolerance: the bisection resolution plus the sag of a chord between neighbouring
    // rays (largest angular spacing 60 degrees: r (1 - cos 30)) at the largest radius.
    let r_max = env.radii_m.iter().cloned().fold(0.0, f64::max);
    let tol = options.max_distance_m / 2f64.powi(options.bisection_steps as i32)
        + r_max * (1.0 - 30f64.to_radians().cos());
    let mut direct = ReachProblem::new(model, options).expect("problem");
    let center = direct.center;
    let mut rng = Lcg::new(7);
    let mut reached = 0;
    for _ in 0..24 {
        let p = center + rng.unit() * rng.range(0.2, 1.1);
        if direct.reaches(p) {
            reached += 1;
            assert!(
                env.contains(p, tol),
                "{p} reached directly but outside the envelope (radius {:?} along it, tol {tol})",
                env.radius_along((p - center).normalize())
            );
        }
    }
    assert!(reached >= 3, "only {reached} of 24 random targets reached");
    let obj = env.to_obj();
    assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 20);
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        env.triangles.len()
    );
}

#[test]
fn seated_envelope_contains_direct_solves() {
    check(Stance::Seated);
}

#[test]
fn standing_envelope_contains_direct_solves() {
    check(Stance::Standing);
}

#[test]
fn points_far_away_are_outside() {
    let model = Arc::new(human_p50m());
    let mut p = ReachProblem::new(model, ReachOptions::default()).expect("problem");
    let c = p.center;
    assert!(!p.reaches(c + DVec3::X * 3.0));
}

/// A seated reach over a table in front of the body and above a floor: no vertex lies inside
/// the table or below the floor, and every point a direct posture solve with the same table
/// and floor reaches lies inside the envelope.
#[test]
fn seated_envelope_honours_a_table_and_the_floor() {
    let model = Arc::new(human_p50m());
    let base = ReachOptions {
        hand: Side::Right,
        stance: Stance::Seated,
        rings: 3,
        segments: 6,
        max_distance_m: 1.2,
        bisection_steps: 5,
        tolerance_m: 0.005,
        ..ReachOptions::default()
    };
    let center = ReachProblem::new(model.clone(), base.clone())
        .expect("problem")
        .center;
    // A table top 5 cm thick, 0.3 m below the shoulder, from 0.25 m to 0.75 m in front of
    // it: the forward-down ray (polar 135 degrees, azimuth 0) crosses it at about 0.42 m.
    let table = Obstacle::Box {
        center: center + DVec3::new(0.5, 0.0, -0.3),
        half_extents: DVec3::new(0.25, 0.5, 0.025),
        rotation: DMat3::IDENTITY,
    };
    let floor = center.z - 0.9;
    let options = ReachOptions {
        obstacles: vec![table.clone()],
        floor_z_m: Some(floor),
        ..base
    };
    let env = reach_envelope(model.clone(), options.clone()).expect("envelope");
    assert_eq!(env.obstacles, 1);
    assert_eq!(env.floor_z_m, Some(floor));
    for v in &env.vertices_m {
        let v = DVec3::from_array(*v);
        assert!(
            signed_distance(&table, v).0 >= 0.0,
            "vertex {v} inside the table"
        );
        assert!(v.z >= floor, "vertex {v} below the floor");
    }
    let mut direct = ReachProblem::new(model, options.clone()).expect("problem");
    // The forward-down ray is cut by the table into two free intervals.
    let down_fwd = DVec3::new(1.0, 0.0, -1.0).normalize();
    assert_eq!(direct.free_intervals(down_fwd).len(), 2);
    // Inside the table and below the floor nothing is reached, without a solve.
    let solves = direct.solves;
    assert!(!direct.reaches(center + DVec3::new(0.5, 0.0, -0.3)));
    assert!(!direct.reaches(DVec3::new(center.x, center.y, floor - 0.05)));
    assert_eq!(direct.solves, solves);
    let r_max = env.radii_m.iter().cloned().fold(0.0, f64::max);
    let tol = options.max_distance_m / 2f64.powi(options.bisection_steps as i32)
        + r_max * (1.0 - 30f64.to_radians().cos());
    let mut rng = Lcg::new(11);
    let mut reached = 0;
    for _ in 0..24 {
        let p = center + rng.unit() * rng.range(0.2, 1.1);
        if direct.reaches(p) {
            reached += 1;
            assert!(signed_distance(&table, p).0 >= 0.0 && p.z >= floor);
            assert!(
                env.contains(p, tol),
                "{p} reached directly but outside the envelope (radius {:?} along it, tol {tol})",
                env.radius_along((p - center).normalize())
            );
        }
    }
    assert!(reached >= 3, "only {reached} of 24 random targets reached");
}

/// An obstacle through the frozen legs of the seated stance makes every solve fail: the
/// envelope is an error naming the segment inside it, not a surface of zero radius.
#[test]
fn a_seated_stance_inside_an_obstacle_is_an_error_not_an_empty_envelope() {
    let model = Arc::new(human_p50m());
    let base = ReachOptions {
        stance: Stance::Seated,
        rings: 1,
        segments: 3,
        bisection_steps: 2,
        ..ReachOptions::default()
    };
    let p = ReachProblem::new(model.clone(), base.clone()).expect("problem");
    // The seated stance's pelvis (its support) sits above its knees' height: a box from
    // 0.35 m to 0.55 m in front of it and 0.2 m to 0.4 m below it holds the knees and shanks.
    let legs = Obstacle::Box {
        center: p.anchor + DVec3::new(0.45, 0.0, -0.3),
        half_extents: DVec3::new(0.1, 0.3, 0.1),
        rotation: DMat3::IDENTITY,
    };
    let options = ReachOptions {
        obstacles: vec![legs],
        ..base
    };
    let overlap = ReachProblem::new(model.clone(), options.clone())
        .expect("problem")
        .start_overlap()
        .expect("an overlap");
    assert!(
        overlap.0.contains("shank") || overlap.0.contains("thigh"),
        "{overlap:?}"
    );
    assert_eq!(overlap.1, 0);
    let err = reach_envelope(model, options).expect_err("no point is reachable");
    let text = err.to_string();
    assert!(
        text.contains("reached no point") && text.contains(&overlap.0),
        "{text}"
    );
}
