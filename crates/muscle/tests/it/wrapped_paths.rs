//! Paths over obstacle sets and moving points: the tendon-excursion identity `r = -dL/dq`
//! (central finite differences of the path length) for every shipped line that wraps or has a
//! moving point, on both sides, over sweeps of the knee, ankle, elbow, shoulder and clavicle in which
//! the wraps engage and let go; an ordered obstacle set of a cylinder, a sphere and an
//! ellipsoid on a made-up asset; and malformed assets refused with an error.

use muscle::{MomentArms, MuscleError, MuscleSet, Side};
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

/// Postures that sweep the DOF the wraps and moving points depend on, both sides at once.
fn sweeps(model: &Model) -> Vec<Vec<f64>> {
    let set = |pairs: &[(&str, f64)]| {
        let mut q = model.zero_posture();
        for side in ["l", "r"] {
            for (dof, deg) in pairs {
                q[model.dof_index(&format!("{side}_{dof}")).expect("dof")] = deg.to_radians();
            }
        }
        q
    };
    let mut out = Vec::new();
    for deg in [0.0, 12.0, 33.0, 57.0, 76.0, 88.0, 97.0, 111.0, 126.0] {
        out.push(set(&[("knee_flexion", deg)]));
    }
    out.push(set(&[
        ("knee_flexion", 61.0),
        ("ankle_dorsiflexion", -25.0),
    ]));
    out.push(set(&[("knee_flexion", 93.0), ("ankle_dorsiflexion", 14.0)]));
    for deg in [-25.0, 11.0, 37.0, 64.0, 91.0, 122.0, 151.0] {
        out.push(set(&[("shoulder_abduction", deg)]));
    }
    for deg in [-38.0, 27.0, 63.0, 96.0, 134.0] {
        out.push(set(&[("shoulder_flexion", deg)]));
    }
    for abd in [0.0, 88.0] {
        for deg in [-77.0, -31.0, 23.0, 62.0] {
            out.push(set(&[
                ("shoulder_abduction", abd),
                ("shoulder_internal_rotation", deg),
            ]));
        }
    }
    for (elev, prot) in [(0.0, -24.0), (9.0, -9.0), (21.0, 11.0), (4.0, 13.0)] {
        out.push(set(&[
            ("clavicle_elevation", elev),
            ("clavicle_protraction", prot),
            ("shoulder_abduction", 35.0),
        ]));
    }
    out
}

#[test]
fn wrapped_and_moving_lines_keep_the_tendon_excursion_identity() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let lines: Vec<usize> = (0..set.len()).filter(|&i| !set.is_straight(i)).collect();
    // Both sides carry them: the knee extensors and gastrocnemius, the shoulder's wrapped lines,
    // arm26's elbow lines.
    for side in [Side::Left, Side::Right] {
        let n = lines
            .iter()
            .filter(|&&i| set.muscles[i].side == side)
            .count();
        assert!(n > 70, "{side:?}: {n} wrapped or moving lines");
    }
    let dofs: Vec<usize> = {
        let mut d: Vec<usize> = lines
            .iter()
            .flat_map(|&i| set.spanned_dofs(&model, i))
            .collect();
        d.sort_unstable();
        d.dedup();
        d
    };
    let mut arms = MomentArms::new(&model, &set, &dofs).expect("prepared");
    let n = set.len();
    let mut d = Data::new(&model);
    let h = 1e-6;
    let mut engaged = vec![0usize; set.wraps.len()];
    let mut free = vec![0usize; set.wraps.len()];
    let mut checked = 0;
    for q in sweeps(&model) {
        forward_kinematics(&model, &mut d, &q).expect("fk");
        arms.update(&set, &d);
        for &i in &lines {
            // The length the update kept is the path's own (physiology reads it).
            if let Some(l) = arms.built_length(i) {
                assert_eq!(l, set.path_length(&d, i), "{}", set.muscles[i].name);
            }
            let path = set.path_at(&d, i);
            for wi in set.wraps.iter().enumerate().filter(|(_, w)| w.muscle == i) {
                if path.wraps_over(wi.0) {
                    engaged[wi.0] += 1;
                } else {
                    free[wi.0] += 1;
                }
            }
        }
        for (row, &j) in dofs.iter().enumerate() {
            let spanning: Vec<usize> = lines
                .iter()
                .copied()
                .filter(|&i| set.spanned_dofs(&model, i).contains(&j))
                .collect();
            let mut qp = q.clone();
            qp[j] += h;
            forward_kinematics(&model, &mut d, &qp).expect("fk");
            let lp: Vec<f64> = spanning.iter().map(|&i| set.path_length(&d, i)).collect();
            qp[j] -= 2.0 * h;
            forward_kinematics(&model, &mut d, &qp).expect("fk");
            for (k, &i) in spanning.iter().enumerate() {
                let fd = -(lp[k] - set.path_length(&d, i)) / (2.0 * h);
                let r = arms.moment_arms_m[row * n + i];
                assert!(
                    (r - fd).abs() < 1e-7,
                    "{} about {}: r {r} vs -dL/dq {fd}",
                    set.muscles[i].name,
                    model.dof_names[j]
                );
                checked += 1;
            }
        }
    }
    // Nearly every surface holds its line somewhere in the sweeps, and most let it go
    // somewhere too, so both regimes (and the changes between them) are covered, on both
    // sides. (arm26's triceps do not reach its elbow cylinder on our arm in these sweeps;
    // gastrocnemius stays on Rajagopal2016's shank cylinder, brachialis on the anterior half
    // of arm26's, and serratus anterior on the thorax: they let go nowhere here.)
    let (mut never, mut always) = (Vec::new(), Vec::new());
    for (wi, w) in set.wraps.iter().enumerate() {
        let name = set.muscles[w.muscle].name.as_str();
        if engaged[wi] == 0 {
            never.push(name);
        }
        if free[wi] == 0 {
            always.push(name);
        }
    }
    println!("never held: {never:?}\nheld at every posture: {always:?}");
    assert!(
        never.len() * 10 < set.wraps.len() && always.len() * 5 < set.wraps.len(),
        "of {} wraps, {} never hold and {} never let go",
        set.wraps.len(),
        never.len(),
        always.len()
    );
    assert!(checked > 5000, "{checked} line-DOF pairs checked");
}

/// A made-up asset: a line from the pelvis over the thigh and shank to the foot, over an
/// ellipsoid at the hip, a sphere at the knee and a cylinder on the shank above the ankle, in
/// that order and each over its own range of path points (OpenSim's obstacle set).
const OBSTACLES: &str = r#"{
 "attachments": {
  "pelvis": {"frame": "segment:pelvis", "landmark": "{s}_hip", "scale": ["{s}_hip", "{s}_knee"], "source_length_m": 0.4},
  "thigh": {"frame": "segment:{s}_thigh", "landmark": "{s}_knee", "scale": ["{s}_hip", "{s}_knee"], "source_length_m": 0.4},
  "shank": {"frame": "segment:{s}_shank", "landmark": "{s}_knee", "scale": ["{s}_hip", "{s}_knee"], "source_length_m": 0.4},
  "foot": {"frame": "segment:{s}_foot", "landmark": "{s}_ankle", "scale": ["{s}_hip", "{s}_knee"], "source_length_m": 0.4}
 },
 "muscles": [{
  "name": "test", "muscle": "test", "source": "test", "pcsa_cm2": 10.0,
  "optimal_fibre_length_m": 0.1, "tendon_slack_length_m": 0.2, "pennation_rad": 0.0,
  "path": [
   {"attachment": "pelvis", "offset_m": [-0.02, 0.0, 0.08]},
   {"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15]},
   {"attachment": "shank", "offset_m": [-0.03, 0.0, -0.1]},
   {"attachment": "foot", "offset_m": [-0.05, 0.0, 0.02]}
  ],
  "wraps": [
   {"name": "egg", "shape": "ellipsoid", "attachment": "pelvis", "offset_m": [0.0, 0.0, 0.0],
    "axis": [0.0, 0.0, 1.0], "x_axis": [1.0, 0.0, 0.0], "radii_m": [0.03, 0.035, 0.045],
    "quadrant": "all", "range": [1, 2]},
   {"name": "ball", "shape": "sphere", "attachment": "thigh", "offset_m": [0.0, 0.0, 0.0],
    "axis": [0.0, 1.0, 0.0], "x_axis": [1.0, 0.0, 0.0], "radius_m": 0.035,
    "quadrant": "all", "range": [2, 3]},
   {"name": "cyl", "shape": "cylinder", "attachment": "shank", "offset_m": [-0.03, 0.0, -0.3],
    "axis": [0.0, 1.0, 0.0], "x_axis": [1.0, 0.0, 0.0], "radius_m": 0.03, "length_m": 0.2,
    "quadrant": "-x", "range": [3, 4]}
  ]
 }]
}"#;

#[test]
fn an_ordered_obstacle_set_of_three_shapes_keeps_the_identity() {
    let model = human_p50m();
    let set = MuscleSet::from_asset(&model, OBSTACLES, &[Side::Right, Side::Left]).expect("loads");
    assert_eq!(set.len(), 2);
    for i in 0..2 {
        assert_eq!(set.wraps_of(i).len(), 3);
    }
    let dofs: Vec<usize> = (0..2).flat_map(|i| set.spanned_dofs(&model, i)).collect();
    let mut arms = MomentArms::new(&model, &set, &dofs).expect("prepared");
    let mut d = Data::new(&model);
    let h = 1e-6;
    let mut held = [0usize; 3];
    for (knee, ankle, hip) in [
        (0.0, 0.0, 0.0),
        (35.0, -10.0, 15.0),
        (70.0, 10.0, -10.0),
        (100.0, -20.0, 30.0),
        (125.0, 15.0, 60.0),
        (20.0, 18.0, 95.0),
        (60.0, -40.0, -15.0),
    ] {
        let mut q = model.zero_posture();
        for side in ["l", "r"] {
            for (dof, deg) in [
                ("knee_flexion", knee),
                ("ankle_dorsiflexion", ankle),
                ("hip_flexion", hip),
            ] {
                q[model.dof_index(&format!("{side}_{dof}")).expect("dof")] = f64::to_radians(deg);
            }
        }
        forward_kinematics(&model, &mut d, &q).expect("fk");
        arms.update(&set, &d);
        for i in 0..2 {
            let path = set.path_at(&d, i);
            // The path's length is the sum of its pieces and surface arcs, never shorter than
            // the straight polyline through the path points.
            let straight: f64 = set
                .path(i)
                .windows(2)
                .map(|w| {
                    (d.world_from_joint[w[1].joint].transform_point3(w[1].point_in_joint)
                        - d.world_from_joint[w[0].joint].transform_point3(w[0].point_in_joint))
                    .length()
                })
                .sum();
            assert!(path.length() >= straight - 1e-12);
            for (k, wi) in set.wraps_range(i).enumerate() {
                held[k] += usize::from(path.wraps_over(wi));
            }
        }
        for (row, &j) in dofs.iter().enumerate() {
            for i in 0..2 {
                let mut qp = q.clone();
                qp[j] += h;
                forward_kinematics(&model, &mut d, &qp).expect("fk");
                let lp = set.path_length(&d, i);
                qp[j] -= 2.0 * h;
                forward_kinematics(&model, &mut d, &qp).expect("fk");
                let fd = -(lp - set.path_length(&d, i)) / (2.0 * h);
                let r = arms.moment_arms_m[row * set.len() + i];
                assert!(
                    (r - fd).abs() < 1e-7,
                    "{} about {}: r {r} vs -dL/dq {fd}",
                    set.muscles[i].name,
                    model.dof_names[j]
                );
            }
        }
    }
    // Each of the three surfaces holds the line at some posture.
    assert!(held.iter().all(|&k| k > 0), "held {held:?}");
}

#[test]
fn malformed_wraps_and_moving_points_are_errors() {
    let model = human_p50m();
    let cases = [
        // An ellipsoid needs its three semi-axes.
        (r#""radii_m": [0.03, 0.035, 0.045]"#, r#""radius_m": 0.03"#),
        (
            r#""radii_m": [0.03, 0.035, 0.045]"#,
            r#""radii_m": [0.03, -0.035, 0.045]"#,
        ),
        // A sphere has no length.
        (
            r#""radius_m": 0.035,"#,
            r#""radius_m": 0.035, "length_m": 0.1,"#,
        ),
        // Unknown shape, quadrant, zero axis.
        (r#""shape": "sphere""#, r#""shape": "torus""#),
        (r#""quadrant": "-x""#, r#""quadrant": "w""#),
        (r#""axis": [0.0, 0.0, 1.0]"#, r#""axis": [0.0, 0.0, 0.0]"#),
        // A range without a segment.
        (r#""range": [2, 3]"#, r#""range": [3, 3]"#),
        (r#""range": [2, 3]"#, r#""range": [3, 2]"#),
        // A moving point on a prismatic DOF, and a malformed spline.
        (
            r#"{"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15]}"#,
            r#"{"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15], "moving": {"dof": "pelvis_tx", "source_per_rad": 1.0, "offset_m": [null, null, null]}}"#,
        ),
        (
            r#"{"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15]}"#,
            r#"{"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15], "moving": {"dof": "{s}_knee_flexion", "source_per_rad": 1.0, "offset_m": [{"x": [0.0, 0.0], "y": [1.0, 2.0], "b": [0.0, 0.0], "c": [0.0, 0.0], "d": [0.0, 0.0]}, null, null]}}"#,
        ),
        (
            r#"{"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15]}"#,
            r#"{"attachment": "thigh", "offset_m": [-0.03, 0.0, 0.15], "moving": {"dof": "{s}_knee_flexion", "source_per_rad": 1.0, "offset_m": [{"x": [0.0, 1.0], "y": [1.0], "b": [0.0, 0.0], "c": [0.0, 0.0], "d": [0.0, 0.0]}, null, null]}}"#,
        ),
    ];
    for (from, to) in cases {
        assert!(OBSTACLES.contains(from), "{from}");
        let json = OBSTACLES.replacen(from, to, 1);
        match MuscleSet::from_asset(&model, &json, &[Side::Right]) {
            Err(MuscleError::Invalid(_) | MuscleError::Parse(_) | MuscleError::Skeleton(_)) => {}
            other => panic!("{to}: {other:?}"),
        }
    }
    // More wraps than a path holds.
    let extra = r#"{"name": "ball", "shape": "sphere""#;
    let five = OBSTACLES.replacen(
        extra,
        &format!(
            "{}{}",
            r#"{"name": "b1", "shape": "sphere", "attachment": "thigh", "offset_m": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "x_axis": [1.0, 0.0, 0.0], "radius_m": 0.03, "quadrant": "all", "range": [-1, -1]},
   {"name": "b2", "shape": "sphere", "attachment": "thigh", "offset_m": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "x_axis": [1.0, 0.0, 0.0], "radius_m": 0.03, "quadrant": "all", "range": [-1, -1]},
   "#,
            extra
        ),
        1,
    );
    assert!(matches!(
        MuscleSet::from_asset(&model, &five, &[Side::Right]),
        Err(MuscleError::Invalid(_))
    ));
}
