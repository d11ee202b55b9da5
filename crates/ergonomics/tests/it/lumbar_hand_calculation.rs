//! L4/L5 compression and shear against a hand calculation: the reference standing posture
//! holding a 10 kg load 0.40 m in front of the L4/L5 joint centre.

use ergonomics::{AssessOptions, Assessor};
use glam::DVec3;
use skeleton::rnea::PointLoad;
use skeleton::{GRAVITY_MPS2, sample_models::human_p50m};

#[test]
fn upright_with_a_load_in_front_matches_the_hand_calculation() {
    let model = human_p50m();
    let q = model.zero_posture();
    let l4l5 = model.dof_index("l4l5_flexion").expect("dof");
    let thorax = model.dof_index("t1t2_axial_rotation").expect("dof");
    let o = model.world_from_joint_zero[l4l5].translation;
    // Hand calculation from the segment table: the mass above L4/L5 and its centre (q = 0,
    // so every frame is its reference frame).
    let (mut m_up, mut moment_x) = (0.0, 0.0);
    for j in 0..model.nv() {
        if model.is_ancestor_or_self(l4l5, j) && model.mass_kg[j] > 0.0 {
            let c = model.world_from_joint_zero[j].transform_point3(model.com_in_joint[j]);
            m_up += model.mass_kg[j];
            moment_x += model.mass_kg[j] * (c.x - o.x);
        }
    }
    let load_kg = 10.0;
    let lever_m = 0.40;
    // The load hangs on the thorax at the L4/L5 height, 0.40 m in front of its centre.
    let at_world = o + DVec3::X * lever_m;
    let at_joint = model.world_from_joint_zero[thorax]
        .inverse()
        .transform_point3(at_world);
    let loads = [PointLoad::weight(thorax, at_joint, load_kg)];
    let g = GRAVITY_MPS2;
    let extensor_nm = g * (moment_x + load_kg * lever_m);
    let weight_n = g * (m_up + load_kg);
    let compression_n = extensor_nm / 0.05 + weight_n;

    let mut a = Assessor::new(&model, AssessOptions::default()).expect("model");
    let r = a.assess(&model, &q, &loads).expect("valid");
    let l = &r.lumbar;
    assert!(
        (l.extensor_moment_nm - extensor_nm).abs() < 1e-6,
        "{} vs {extensor_nm}",
        l.extensor_moment_nm
    );
    assert!((l.reaction_axial_n - weight_n).abs() < 1e-6);
    assert!((l.compression_n - compression_n).abs() < 1e-4);
    assert!(l.shear_n < 1e-6, "upright: no shear, got {}", l.shear_n);
    // The figures themselves: a 10 kg load at 40 cm alone needs 39.2 N m, i.e. 785 N of
    // muscle; compression lies between that plus the weight and the action limit.
    assert!(compression_n > 785.0 + weight_n && compression_n < 3400.0);
    assert_eq!(l.action_limit_n, 3400.0);
    assert_eq!(l.maximum_permissible_limit_n, 6400.0);
    // The RNEA flexion torque at L4/L5 is the same sagittal moment (an independent identity).
    assert!((a.torques()[l4l5] + extensor_nm).abs() < 1e-6);
}

#[test]
fn forward_flexion_adds_shear_and_compression() {
    let model = human_p50m();
    let mut q = model.zero_posture();
    let mut a = Assessor::new(&model, AssessOptions::default()).expect("model");
    let upright = a.assess(&model, &q, &[]).expect("valid").lumbar;
    q[model.dof_index("l4l5_flexion").expect("dof")] = 30f64.to_radians();
    let flexed = a.assess(&model, &q, &[]).expect("valid").lumbar;
    assert!(flexed.compression_n > upright.compression_n + 500.0);
    // The weight's component across a disc tilted 30 degrees: W sin 30.
    let w = flexed.reaction_force_n[2];
    assert!((flexed.shear_n - w * 0.5).abs() < 1e-6 * w);
    assert!(flexed.anterior_shear_n > 0.0);
}

#[test]
fn bad_input_is_an_error() {
    let model = human_p50m();
    let mut a = Assessor::new(&model, AssessOptions::default()).expect("model");
    let mut q = model.zero_posture();
    assert!(a.assess(&model, &q[1..], &[]).is_err());
    q[3] = f64::NAN;
    assert!(a.assess(&model, &q, &[]).is_err());
}
