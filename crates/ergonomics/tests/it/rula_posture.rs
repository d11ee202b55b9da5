//! RULA read off a posed model: a posture built to given angles is measured back and scored
//! by the rules of McAtamney & Corlett 1993 (Figures 1 and 2, Tables 1 and 2, Figure 6), scored
//! here by hand.

use ergonomics::{AssessOptions, Assessor};
use skeleton::rnea::PointLoad;
use skeleton::sample_models::human_p50m;

#[test]
fn built_posture_scores_as_hand_scored() {
    let model = human_p50m();
    let mut q = model.zero_posture();
    let set = |q: &mut Vec<f64>, n: &str, deg: f64| {
        q[model.dof_index(n).expect("dof")] = deg.to_radians();
    };
    // Right upper arm 60 deg forward of the trunk, elbow 80 deg, wrist flexed 10 deg, neck
    // flexed 15 deg on a trunk flexed 30 deg; a 5 kg load in the right hand, intermittent.
    set(&mut q, "r_shoulder_flexion", 60.0);
    set(&mut q, "r_elbow_flexion", 80.0);
    set(&mut q, "r_wrist_flexion", 10.0);
    set(&mut q, "neck_flexion", 15.0);
    set(&mut q, "l4l5_flexion", 30.0);
    let palm = &model.points[model.point_index("r_palm").expect("point")];
    let loads = [PointLoad::weight(palm.joint, palm.point_in_joint, 5.0)];
    let mut a = Assessor::new(&model, AssessOptions::default()).expect("model");
    let r = a.assess(&model, &q, &loads).expect("valid").rula;
    let ang = r.right.angles;
    assert!((ang.upper_arm_flexion_deg - 60.0).abs() < 1e-6, "{ang:?}");
    assert!((ang.elbow_flexion_deg - 80.0).abs() < 1e-6);
    assert!((ang.neck_flexion_deg - 15.0).abs() < 1e-6);
    assert!((ang.trunk_flexion_deg - 30.0).abs() < 1e-6);
    assert!(ang.trunk_twist_deg < 1e-6 && ang.trunk_side_bend_deg < 1e-6);
    let s = r.right.scores;
    // Upper arm 45-90: 3. Lower arm 60-100: 1. Wrist 0-15: 2. Twist mid-range: 1.
    assert_eq!(
        (s.upper_arm, s.lower_arm, s.wrist, s.wrist_twist),
        (3, 1, 2, 1)
    );
    // Table A(3, 1, 2, 1) = 4.
    assert_eq!(s.posture_a, 4);
    // Neck 10-20: 2. Trunk 20-60: 3. Legs supported: 1. Table B(2, 3, 1) = 4.
    assert_eq!((s.neck, s.trunk, s.legs, s.posture_b), (2, 3, 1, 4));
    // Muscle use 0, force 2-10 kg intermittent 1: C = 5, D = 5; Table C(5, 5) = 6.
    assert_eq!(
        (s.muscle_use, s.force_load, s.score_c, s.score_d),
        (0, 1, 5, 5)
    );
    assert_eq!((s.grand, s.action_level), (6, 3));
    // The left arm hangs (upper arm 1, elbow 0: lower arm 2), no load: C = Table A(1,2,1,1)
    // = 2, D = 4, grand Table C(2, 4) = 4; the assessment reports the worse side.
    assert_eq!(r.left.scores.posture_a, 2);
    assert_eq!(r.left.scores.grand, 4);
    assert_eq!(r.grand, 6);
}

#[test]
fn raised_abducted_arm_across_the_midline() {
    let model = human_p50m();
    let mut q = model.zero_posture();
    let set = |q: &mut Vec<f64>, n: &str, deg: f64| {
        q[model.dof_index(n).expect("dof")] = deg.to_radians();
    };
    set(&mut q, "r_shoulder_abduction", 100.0);
    set(&mut q, "r_clavicle_elevation", 20.0);
    let mut a = Assessor::new(&model, AssessOptions::default()).expect("model");
    let s = a.assess(&model, &q, &[]).expect("valid").rula.right;
    assert!(s.angles.upper_arm_abduction_deg > 20.0);
    // Upper arm in the frontal plane: flexion score 1 (or more), +1 raised, +1 abducted.
    assert!(s.scores.upper_arm >= 3, "{:?}", s);
    // Out to the side: the wrist far lateral of the shoulder: lower arm +1.
    assert!(s.angles.wrist_lateral_of_shoulder_m > 0.10);
    assert_eq!(s.scores.lower_arm, 3);
}

#[test]
fn neck_extension_scores_four() {
    let model = human_p50m();
    let mut q = model.zero_posture();
    q[model.dof_index("neck_flexion").expect("dof")] = (-20f64).to_radians();
    let mut a = Assessor::new(&model, AssessOptions::default()).expect("model");
    let s = a.assess(&model, &q, &[]).expect("valid").rula.right;
    assert!((s.angles.neck_flexion_deg + 20.0).abs() < 1e-6);
    assert_eq!(s.scores.neck, 4);
    // Upright at q = 0: neck 1, trunk 1.
    let s = a
        .assess(&model, &model.zero_posture(), &[])
        .expect("valid")
        .rula
        .right;
    assert_eq!((s.scores.neck, s.scores.trunk), (1, 1));
}
