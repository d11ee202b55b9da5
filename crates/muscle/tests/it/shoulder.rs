//! The shoulder lines over DAS4's wrap surfaces (humeral-head spheres, humerus cylinders,
//! thorax ellipsoid): the actions anatomy gives them, with the surfaces holding the lines, on
//! both sides.

use muscle::{MomentArms, MuscleSet};
use skeleton::kinematics::forward_kinematics;
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

/// The moment arms (m) and torques at full activation (N·m) about `dof` of every line of
/// `set` at posture `q`.
fn arms_at(model: &Model, set: &MuscleSet, q: &[f64], dof: &str) -> (Vec<f64>, Vec<f64>) {
    let j = model.dof_index(dof).expect("dof");
    let mut arms = MomentArms::new(model, set, &[j]).expect("prepared");
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, q).expect("fk");
    arms.update(set, &d);
    (arms.moment_arms_m, arms.coefficients)
}

fn lines<'a>(
    set: &'a MuscleSet,
    side: &'a str,
    group: &'a str,
) -> impl Iterator<Item = usize> + 'a {
    (0..set.len())
        .filter(move |&i| set.muscles[i].group == group && set.muscles[i].side.prefix() == side)
}

#[test]
fn the_deltoid_abducts_the_arm_from_0_to_90_degrees() {
    // Kendall, McCreary, Provance, Rodgers & Romani, Muscles: Testing and Function (5th ed.,
    // 2005), and Gray's Anatomy (41st ed.): the deltoid abducts the shoulder joint (its
    // acromial part throughout, the clavicular and spinal parts with it as the arm rises);
    // supraspinatus abducts it from the side. Our abduction is + on both sides
    // (crates/skeleton/src/body.rs).
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    for side in ["r", "l"] {
        let dof = format!("{side}_shoulder_abduction");
        let mut held = 0;
        for k in 0..=9 {
            let deg = 10.0 * k as f64;
            let mut q = model.zero_posture();
            q[model.dof_index(&dof).expect("dof")] = f64::to_radians(deg);
            let (_, torque) = arms_at(&model, &set, &q, &dof);
            let total = |group: &str| lines(&set, side, group).map(|i| torque[i]).sum::<f64>();
            let scapular = total("deltoid_scapular");
            let whole = scapular + total("deltoid_clavicular");
            assert!(
                scapular > 10.0,
                "{side} scapular deltoid at {deg} deg: {scapular:.1} N·m"
            );
            assert!(whole > 10.0, "{side} deltoid at {deg} deg: {whole:.1} N·m");
            if deg <= 30.0 {
                let supra = total("supraspinatus");
                assert!(
                    supra > 1.0,
                    "{side} supraspinatus at {deg} deg: {supra:.1} N·m"
                );
            }
            let mut d = Data::new(&model);
            forward_kinematics(&model, &mut d, &q).expect("fk");
            for group in ["deltoid_scapular", "deltoid_clavicular"] {
                for i in lines(&set, side, group) {
                    held += set
                        .wraps_range(i)
                        .filter(|&w| set.path_at(&d, i).wraps_over(w))
                        .count();
                }
            }
        }
        // The humeral-head sphere holds deltoid lines in this range.
        assert!(held > 0, "{side}: no deltoid line over the humeral head");
    }
}

#[test]
fn infraspinatus_and_teres_minor_rotate_the_arm_laterally_over_their_cylinders() {
    // Kendall et al. (2005) and Gray's Anatomy: infraspinatus and teres minor laterally
    // (externally) rotate the shoulder joint. Our internal rotation is +, so their moment arms
    // are negative, also with the arm turned inward, where DAS4's humerus cylinders hold them
    // round the back of the humeral shaft.
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let mut d = Data::new(&model);
    for side in ["r", "l"] {
        let dof = format!("{side}_shoulder_internal_rotation");
        let mut held = 0;
        for deg in [0.0, 20.0, 40.0, 60.0] {
            let mut q = model.zero_posture();
            q[model.dof_index(&dof).expect("dof")] = f64::to_radians(deg);
            let (arm, _) = arms_at(&model, &set, &q, &dof);
            forward_kinematics(&model, &mut d, &q).expect("fk");
            for group in ["infraspinatus", "teres_minor"] {
                for i in lines(&set, side, group) {
                    assert!(
                        arm[i] < 0.0,
                        "{} at {deg} deg of internal rotation: {:.4} m",
                        set.muscles[i].name,
                        arm[i]
                    );
                    held += usize::from(set.path_at(&d, i).wraps_over(set.wraps_range(i).start));
                }
            }
        }
        assert!(held > 0, "{side}: no line over the humerus cylinders");
    }
}

#[test]
fn serratus_anterior_protracts_over_the_thorax_ellipsoid() {
    // Kendall et al. (2005), Gray's Anatomy: serratus anterior protracts (abducts) the scapula,
    // holding it to the chest wall. Our clavicle protraction + brings the shoulder forward.
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let mut d = Data::new(&model);
    for side in ["r", "l"] {
        let dof = format!("{side}_clavicle_protraction");
        for deg in [-20.0, 0.0, 10.0] {
            let mut q = model.neutral.clone();
            q[model.dof_index(&dof).expect("dof")] = f64::to_radians(deg);
            let (_, torque) = arms_at(&model, &set, &q, &dof);
            forward_kinematics(&model, &mut d, &q).expect("fk");
            let total: f64 = lines(&set, side, "serratus_anterior")
                .map(|i| torque[i])
                .sum();
            assert!(total > 1.0, "{side} serratus at {deg} deg: {total:.1} N·m");
            let held = lines(&set, side, "serratus_anterior")
                .filter(|&i| set.path_at(&d, i).wraps_over(set.wraps_range(i).start))
                .count();
            assert!(
                held > 0,
                "{side} at {deg} deg: no serratus line over the thorax"
            );
        }
    }
}

/// Our scapulohumeral lines against DAS4's own in OpenSim 4.6, set to the humerus-in-scapula
/// pose ours have and abducted about our axis
/// (`data/opensim/opensim_das4_shoulder_moment_arms.csv`,
/// `scripts/opensim_das4_shoulder_moment_arms.py`), DAS4's scaled as the set scales its
/// points (our upper arm over the source's). Each element is within 25 % of DAS4's plus 3 mm:
/// the geometry is DAS4's, over the same spheres and cylinders, but DAS4 turns the humerus
/// about its glenohumeral centre gh1, 13 mm from the centre the fit places (ours), and the
/// elements whose arm changes sign in the range pass near zero (hence the 3 mm).
#[test]
fn scapulohumeral_moment_arms_follow_das4_in_opensim() {
    let model = human_p50m();
    let set = MuscleSet::standard(&model).expect("loads");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opensim/opensim_das4_shoulder_moment_arms.csv"
    ))
    .expect("OpenSim's moment arms");
    let asset: serde_json::Value =
        serde_json::from_str(muscle::geometry::STANDARD_ASSET).expect("asset");
    let source = asset["attachments"]["upper_arm"]["source_length_m"]
        .as_f64()
        .expect("length");
    let point = |n: &str| {
        let p = &model.points[model.point_index(n).expect("point")];
        model.world_from_joint_zero[p.joint].transform_point3(p.point_in_joint)
    };
    let scale = (point("r_shoulder") - point("r_elbow")).length() / source;
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let deg: f64 = f[1].parse().expect("angle");
        let theirs = scale * f[2].parse::<f64>().expect("moment arm");
        for side in ["r", "l"] {
            let dof = format!("{side}_shoulder_abduction");
            let mut q = model.zero_posture();
            q[model.dof_index(&dof).expect("dof")] = deg.to_radians();
            let (arm, _) = arms_at(&model, &set, &q, &dof);
            let ours = arm[set.index(&format!("{side}_{}", f[0])).expect("line")];
            let allowed = 0.25 * theirs.abs() + 0.003;
            worst = worst.max((ours - theirs).abs() / allowed);
            assert!(
                (ours - theirs).abs() < allowed,
                "{side}_{} at {deg} deg: ours {ours:.4} m, DAS4's {theirs:.4} m",
                f[0]
            );
            checked += 1;
        }
    }
    println!("worst difference: {worst:.2} of the allowance, scale {scale:.3}");
    assert_eq!(checked, 2 * 35 * 7);
}
