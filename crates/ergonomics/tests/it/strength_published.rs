//! The strength models give their published values at the published angles, through the
//! assessment of a posed model.

use ergonomics::{AssessOptions, Assessor, JointStrength};
use skeleton::Model;
use skeleton::anthropometry::{Preset, Sex};
use skeleton::body::build_body;
use skeleton::rnea::PointLoad;

/// The strength rows of `model` posed with the right shoulder flexed `shoulder_deg` and the
/// right elbow at `elbow_deg`, a `load_kg` weight in the right palm.
fn rows(model: &Model, shoulder_deg: f64, elbow_deg: f64, load_kg: f64) -> Vec<JointStrength> {
    let mut q = model.zero_posture();
    q[model.dof_index("r_shoulder_flexion").expect("dof")] = shoulder_deg.to_radians();
    q[model.dof_index("r_elbow_flexion").expect("dof")] = elbow_deg.to_radians();
    let palm = &model.points[model.point_index("r_palm").expect("point")];
    let loads = [PointLoad::weight(palm.joint, palm.point_in_joint, load_kg)];
    let mut a = Assessor::new(model, AssessOptions::default()).expect("model");
    a.assess(model, &q, &loads).expect("valid").strength.clone()
}

fn row<'a>(rows: &'a [JointStrength], joint: &str) -> &'a JointStrength {
    rows.iter().find(|r| r.joint == joint).expect("row")
}

/// Shoulder flexion ("Dynamic shoulder flexion strength for use in occupational risk
/// analysis and clinical assessment", abstract): men 89.9 N m static at 0 degrees and
/// 68.6 N m at 45 degrees of flexion; women on average half.
#[test]
fn shoulder_flexion_at_the_measured_angles() {
    let men = build_body(&Preset::P50M.anthropometry()).expect("body");
    let women = build_body(&Preset::P50F.anthropometry()).expect("body");
    assert_eq!(
        women.anthropometry.as_ref().map(|a| a.sex),
        Some(Sex::Female)
    );
    // A weight in the hand with the arm forward asks for flexion torque at the shoulder.
    for (model, scale) in [(&men, 1.0), (&women, 0.5)] {
        for (deg, published) in [(0.0, 89.9), (45.0, 68.6)] {
            let r = rows(model, deg, 90.0, 5.0);
            let s = row(&r, "right shoulder");
            assert_eq!(s.direction, "flexion");
            let got = s.strength_nm.expect("shoulder flexion data");
            assert!((got - scale * published).abs() < 1e-9, "{deg} deg: {got}");
            assert!((s.percent.expect("percent") - 100.0 * s.torque_nm / got).abs() < 1e-9);
        }
        // Outside the measured angles the nearer measured value holds.
        let r = rows(model, 80.0, 90.0, 5.0);
        let got = row(&r, "right shoulder").strength_nm.expect("data");
        assert!((got - scale * 68.6).abs() < 1e-9);
    }
}

/// Elbow (Lategan & Kruger 2003, abstract): men's concentric peak flexion 78 % and extension
/// 67 % of body mass (N m per kg); no data for women.
#[test]
fn elbow_per_body_mass() {
    let men = build_body(&Preset::P50M.anthropometry()).expect("body");
    let m = men.total_mass_kg();
    // A weight in the hand with the forearm forward asks for elbow flexion torque.
    let r = rows(&men, 0.0, 90.0, 5.0);
    let e = row(&r, "right elbow");
    assert_eq!(e.direction, "flexion");
    assert!((e.strength_nm.expect("elbow flexion data") - 0.78 * m).abs() < 1e-9);
    // An upward pull on the hand (a negative weight) asks for extension.
    let r = rows(&men, 0.0, 90.0, -5.0);
    let e = row(&r, "right elbow");
    assert_eq!(e.direction, "extension");
    assert!((e.strength_nm.expect("elbow extension data") - 0.67 * m).abs() < 1e-9);
    let women = build_body(&Preset::P50F.anthropometry()).expect("body");
    let r = rows(&women, 0.0, 90.0, 5.0);
    let e = row(&r, "right elbow");
    assert!(e.strength_nm.is_none() && e.percent.is_none());
    assert!(e.source.contains("Lategan"));
}
