//! An imported OpenSim model posed as the app poses it ([`stage::opensim_pose::OsimPose`]):
//! gravity torques against the slope of the potential energy, static optimization against
//! the command line's run over the same motion, the drawn paths against the path lengths,
//! and bad input.

use std::path::{Path, PathBuf};

use stage::opensim::{StaticOptimizationJob, run_static_optimization};
use stage::opensim_pose::OsimPose;

fn data(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opensim")).join(name)
}

fn open(name: &str) -> OsimPose {
    OsimPose::open(&data(name)).expect("model")
}

/// Potential energy `-sum m g . c` (J) at the pose's state, gravity in the world.
fn potential_energy(pose: &OsimPose) -> f64 {
    let model = pose.model();
    let g = model
        .world_from_ground
        .transform_vector3(model.document.gravity);
    model
        .document
        .bodies
        .iter()
        .enumerate()
        .map(|(b, body)| {
            let c = pose.world_from_body(b).transform_point3(body.mass_center);
            -body.mass * g.dot(c)
        })
        .sum()
}

#[test]
fn a_static_pose_carries_the_slope_of_the_potential_energy() {
    // arm26, and the knee model whose patella follows the knee through a coupler.
    for (name, poses) in [
        (
            "arm26.osim",
            vec![vec![0.3, 1.2], vec![-0.2, 0.4], vec![1.0, 2.0]],
        ),
        ("knee_coupled.osim", vec![]),
    ] {
        let mut pose = open(name);
        let nq = pose.model().nq();
        let mut states = poses;
        if states.is_empty() {
            // Within every range: a quarter and three quarters of the way.
            for f in [0.25, 0.75] {
                states.push(
                    pose.model()
                        .coordinate_ranges
                        .iter()
                        .map(|&(lo, hi)| lo + f * (hi - lo))
                        .collect(),
                );
            }
        }
        for q in states {
            for (i, &v) in q.iter().enumerate() {
                pose.set_coordinate(i, v);
            }
            pose.update().unwrap();
            let tau = pose.torques().to_vec();
            for i in 0..nq {
                let h = 1e-6;
                let q0 = pose.q()[i];
                pose.set_coordinate(i, q0 + h);
                pose.update().unwrap();
                let up = potential_energy(&pose);
                pose.set_coordinate(i, q0 - h);
                pose.update().unwrap();
                let down = potential_energy(&pose);
                pose.set_coordinate(i, q0);
                pose.update().unwrap();
                let slope = (up - down) / (2.0 * h);
                assert!(
                    (tau[i] - slope).abs() < 1e-6 * (1.0 + slope.abs()),
                    "{name} {}: torque {} against dV/dq {slope} at {q:?}",
                    pose.model().coordinates[i],
                    tau[i]
                );
            }
            if pose.feasible() {
                for (t, p) in pose.torques().iter().zip(pose.produced()) {
                    assert!((t - p).abs() < 1e-6 * (1.0 + t.abs()), "{name}: {t} vs {p}");
                }
            }
        }
    }
}

#[test]
fn a_motion_row_gives_the_command_lines_activations() {
    // The same model, coordinates file, filter and physiology as `mannequin muscle --osim`.
    let job = StaticOptimizationJob {
        model: data("arm26.osim"),
        coordinates: data("arm26_InverseKinematics.mot"),
        from: 0.0,
        to: 1.0,
        physiology: true,
        lowpass_hz: Some(6.0),
        thelen_as_deprecated: false,
    };
    let run = run_static_optimization(&job).unwrap();
    let mut pose = open("arm26.osim");
    pose.set_physiology(true).unwrap();
    let (t0, t1) = pose.load_motion(&job.coordinates, job.lowpass_hz).unwrap();
    // The file's own span, not the padded one.
    assert_eq!((t0, t1), (0.0, 1.0));
    let nm = run.result.muscles.len();
    let nq = run.result.coordinates.len();
    for row in [0, 17, 60, run.result.times.len() - 1] {
        let t = run.result.times[row];
        assert!(pose.set_time(t));
        pose.update().unwrap();
        assert_eq!(pose.time(), Some(t));
        let a = &run.result.activations[row * nm..(row + 1) * nm];
        for (m, (x, y)) in pose.activations().iter().zip(a).enumerate() {
            assert!(
                (x - y).abs() < 1e-12,
                "t = {t}, {}: {x} vs {y}",
                run.result.muscles[m]
            );
        }
        let tau = &run.result.torques[row * nq..(row + 1) * nq];
        for (x, y) in pose.torques().iter().zip(tau) {
            assert!((x - y).abs() < 1e-12, "t = {t}: torque {x} vs {y}");
        }
    }
    // The motion's analysis (the app's plot and its .sto files) is the command line's run.
    let analysis = pose.motion_analysis().expect("a motion with muscles");
    assert_eq!(analysis.span(), (0.0, 1.0));
    let over = analysis.run().unwrap();
    assert_eq!(over.result.times, run.result.times);
    assert_eq!(over.result.activations, run.result.activations);
    assert_eq!(over.result.forces, run.result.forces);
    // A coordinate set by hand leaves the motion: a static state.
    assert!(pose.set_coordinate(1, 1.0));
    assert_eq!(pose.time(), None);
}

#[test]
fn drawn_paths_run_from_origin_to_insertion_no_longer_than_the_path() {
    let mut pose = open("arm26.osim");
    for q in [[0.0, 0.0], [0.2, 1.4], [-0.3, 2.2]] {
        pose.set_coordinate(0, q[0]);
        pose.set_coordinate(1, q[1]);
        pose.update().unwrap();
        let doc = &pose.model().document;
        for (m, muscle) in doc.muscles.iter().enumerate() {
            let path = pose.muscle_path(m);
            assert!(path.len() >= 2, "{}", muscle.name);
            let at = |k: usize| {
                let p = &muscle.points[k];
                pose.world_from_body(p.body).transform_point3(p.location)
            };
            assert!((path[0] - at(0)).length() < 1e-12, "{}", muscle.name);
            assert!(
                (path[path.len() - 1] - at(muscle.points.len() - 1)).length() < 1e-12,
                "{}",
                muscle.name
            );
            // Chords between tangent points are no longer than the arcs over the surface.
            let chords: f64 = path.windows(2).map(|w| (w[1] - w[0]).length()).sum();
            let length = pose.lengths()[m];
            assert!(
                chords <= length + 1e-12,
                "{}: {chords} > {length}",
                muscle.name
            );
            if muscle.wraps.is_empty() {
                assert!((chords - length).abs() < 1e-12, "{}", muscle.name);
            }
        }
    }
}

#[test]
fn bad_coordinates_and_files_are_refused_without_harm() {
    let mut pose = open("arm26.osim");
    let before = pose.q().to_vec();
    assert!(!pose.set_coordinate(0, f64::NAN));
    assert!(!pose.set_coordinate(0, f64::INFINITY));
    assert!(!pose.set_coordinate(7, 0.1));
    assert_eq!(pose.q(), &before[..]);
    // Clamped to the range.
    let (lo, hi) = pose.model().coordinate_ranges[1];
    assert!(pose.set_coordinate(1, 100.0));
    assert_eq!(pose.q()[1], hi);
    assert!(pose.set_coordinate(1, -100.0));
    assert_eq!(pose.q()[1], lo);
    pose.update().unwrap();
    assert!(pose.torques().iter().all(|t| t.is_finite()));
    // Not a model, not there, and a coordinates file of another model.
    assert!(OsimPose::open(&data("arm26_InverseKinematics.mot")).is_err());
    assert!(OsimPose::open(&data("no such model.osim")).is_err());
    let mut knee = open("knee_coupled.osim");
    assert!(
        knee.load_motion(&data("arm26_InverseKinematics.mot"), None)
            .is_err()
    );
    assert!(knee.motion().is_none());
    assert!(!knee.set_time(0.5));
}
