//! arm26 imported and compared with OpenSim 4.6's own values.

use osim::OsimModel;
use osim::paths::{PathEvaluator, PathSet};
use skeleton::Data;

pub(crate) fn data_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opensim")).join(name)
}

pub(crate) fn arm26() -> OsimModel {
    OsimModel::load(&data_path("arm26.osim")).expect("arm26.osim imports")
}

/// Rows of a reference CSV (comment lines skipped): the header's labels and the rows.
pub(crate) fn csv(name: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(data_path(name)).expect("reference CSV");
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

#[test]
fn moment_arms_match_opensim_over_the_elbow_range() {
    let m = arm26();
    let set = PathSet::new(&m).expect("paths resolve");
    let mut eval = PathEvaluator::default();
    let mut data = Data::new(&m.model);
    let (h, rows) = csv("opensim_arm26_moment_arms.csv");
    let col = |n: &str| h.iter().position(|x| x == n).expect("column");
    let (ce, cm, cl, cre, crs) = (
        col("elbow_flex_deg"),
        col("muscle"),
        col("length_m"),
        col("moment_arm_elbow_m"),
        col("moment_arm_shoulder_m"),
    );
    let shoulder = m.model.dof_index("r_shoulder_elev").expect("dof");
    let elbow = m.model.dof_index("r_elbow_flex").expect("dof");
    let mut worst: f64 = 0.0;
    for r in &rows {
        let deg: f64 = r[ce].parse().expect("number");
        let mi = m
            .document
            .muscles
            .iter()
            .position(|x| x.name == r[cm])
            .expect("muscle");
        let mut q = vec![0.0; m.model.nv()];
        q[elbow] = deg.to_radians();
        skeleton::kinematics::forward_kinematics(&m.model, &mut data, &q).expect("fk");
        let mut dl = vec![0.0; m.model.nv()];
        let l = eval.evaluate(&m, &set, mi, &data, &q, &mut dl);
        let lo: f64 = r[cl].parse().expect("number");
        let re: f64 = r[cre].parse().expect("number");
        let rs: f64 = r[crs].parse().expect("number");
        println!(
            "{deg:5} {:8} L {:+.6} ({:+.2e})  r_e {:+.5} ({:+.2e})  r_s {:+.5} ({:+.2e})",
            r[cm],
            l,
            l - lo,
            -dl[elbow],
            -dl[elbow] - re,
            -dl[shoulder],
            -dl[shoulder] - rs
        );
        worst = worst
            .max((-dl[elbow] - re).abs())
            .max((-dl[shoulder] - rs).abs());
        assert!(
            (l - lo).abs() < 5e-5,
            "{} at {deg} deg: length {l} against OpenSim's {lo}",
            r[cm]
        );
    }
    println!("worst moment-arm difference {worst:.3e} m");
    assert!(
        worst < 1e-3,
        "moment arms within 1 mm of OpenSim's: worst {worst:.3e} m"
    );
}

#[test]
fn moment_arms_are_minus_the_length_derivative() {
    let m = arm26();
    let set = PathSet::new(&m).expect("paths resolve");
    let mut eval = PathEvaluator::default();
    let mut data = Data::new(&m.model);
    let nv = m.model.nv();
    let h = 1e-6;
    for (shoulder, elbow) in [
        (0.0, 0.1),
        (0.3, 0.8),
        (-0.4, 1.6),
        (1.2, 2.2),
        (0.05, 0.02),
    ] {
        let q = [shoulder, elbow];
        for mi in 0..m.document.muscles.len() {
            skeleton::kinematics::forward_kinematics(&m.model, &mut data, &q).expect("fk");
            let mut dl = vec![0.0; nv];
            eval.evaluate(&m, &set, mi, &data, &q, &mut dl);
            for j in 0..nv {
                let mut lq = |d: f64| {
                    let mut qq = q;
                    qq[j] += d;
                    skeleton::kinematics::forward_kinematics(&m.model, &mut data, &qq).expect("fk");
                    let mut s = vec![0.0; nv];
                    eval.evaluate(&m, &set, mi, &data, &qq, &mut s)
                };
                let fd = (lq(h) - lq(-h)) / (2.0 * h);
                let name = &m.document.muscles[mi].name;
                // BIClong and TRIlong wrap ellipsoids (BIClonghh, TRIlonghh) the way OpenSim
                // does, on a plane section that is not the geodesic: there the derivative
                // with the tangent points held on the surface's body (what OpenSim's forces
                // and moment arms use) differs from -dL/dq, by up to 3.4e-4 m here (BIClong
                // about the shoulder; OpenSim's own difference at the zero pose is 2.6e-4 m,
                // ours 2.6e-4 m). Point paths and the cylinder's helix are exact.
                let tol = if name == "BIClong" || name == "TRIlong" {
                    5e-4
                } else {
                    1e-7
                };
                assert!(
                    (dl[j] - fd).abs() < tol,
                    "{name} dof {j} at {q:?}: dL/dq {:.8} vs finite difference {fd:.8}",
                    dl[j]
                );
            }
        }
    }
}

#[test]
fn the_version_4_document_is_the_same_model() {
    let a = arm26();
    let b = OsimModel::load(&data_path("arm26_v4.osim")).expect("the OpenSim 4 document imports");
    assert_eq!(a.coordinates, b.coordinates);
    assert_eq!(a.document.muscles.len(), b.document.muscles.len());
    let (mut da, mut db) = (Data::new(&a.model), Data::new(&b.model));
    let q = [0.4, 1.1];
    skeleton::kinematics::forward_kinematics(&a.model, &mut da, &q).expect("fk");
    skeleton::kinematics::forward_kinematics(&b.model, &mut db, &q).expect("fk");
    let (sa, sb) = (
        PathSet::new(&a).expect("paths"),
        PathSet::new(&b).expect("paths"),
    );
    let (mut ea, mut eb) = (PathEvaluator::default(), PathEvaluator::default());
    for mi in 0..a.document.muscles.len() {
        let (mut ga, mut gb) = (vec![0.0; 2], vec![0.0; 2]);
        let la = ea.evaluate(&a, &sa, mi, &da, &q, &mut ga);
        let lb = eb.evaluate(&b, &sb, mi, &db, &q, &mut gb);
        assert!(
            (la - lb).abs() < 1e-12
                && (ga[0] - gb[0]).abs() < 1e-12
                && (ga[1] - gb[1]).abs() < 1e-12
        );
    }
    let (mut ta, mut tb, mut s) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
    a.inverse_dynamics(&mut da, &q, &[0.5, -1.0], &[2.0, 3.0], &mut s, &mut ta)
        .expect("id");
    b.inverse_dynamics(&mut db, &q, &[0.5, -1.0], &[2.0, 3.0], &mut s, &mut tb)
        .expect("id");
    assert!(
        (ta[0] - tb[0]).abs() < 1e-12 && (ta[1] - tb[1]).abs() < 1e-12,
        "{ta:?} vs {tb:?}"
    );
}

/// Conditional and moving path points (arm26 has neither; here BRA's insertion is made
/// conditional on the elbow angle, and its origin a moving point whose x follows the elbow
/// angle linearly): the conditional point leaves the path outside its range, the moving
/// point's location follows its function, and the moment arms stay -dL/dq.
#[test]
fn conditional_and_moving_points_follow_their_coordinates() {
    let text = std::fs::read_to_string(data_path("arm26.osim")).expect("arm26.osim");
    let start = text.find("<PathPoint name=\"BRA-P1\">").expect("BRA-P1");
    let end = start + text[start..].find("</PathPoint>").expect("end") + "</PathPoint>".len();
    let moving = "<MovingPathPoint name=\"BRA-P1\"><location> 0.0068 -0.1739 -0.0036</location><body>r_humerus</body>\
        <x_location><LinearFunction><coefficients> 0.01 0.0068</coefficients></LinearFunction></x_location>\
        <x_coordinate>r_elbow_flex</x_coordinate></MovingPathPoint>\
        <ConditionalPathPoint name=\"BRA-via\"><location> 0.02 -0.25 -0.003</location><body>r_humerus</body>\
        <coordinate>r_elbow_flex</coordinate><range> 0 1</range></ConditionalPathPoint>";
    let text = format!("{}{}{}", &text[..start], moving, &text[end..]);
    let m = OsimModel::from_xml(&text).expect("imports");
    let set = PathSet::new(&m).expect("paths");
    let bra = m
        .document
        .muscles
        .iter()
        .position(|x| x.name == "BRA")
        .expect("BRA");
    let mut eval = PathEvaluator::default();
    let mut data = Data::new(&m.model);
    let count = |eval: &PathEvaluator| eval.points().count();
    let mut dl = vec![0.0; 2];
    for (elbow, via_active) in [(0.5, true), (0.99, true), (1.5, false), (2.0, false)] {
        let q = [0.1, elbow];
        skeleton::kinematics::forward_kinematics(&m.model, &mut data, &q).expect("fk");
        eval.evaluate(&m, &set, bra, &data, &q, &mut dl);
        let first = eval.points().next().expect("a point");
        // The moving origin's x in the humerus frame is 0.0068 + 0.01 q_elbow.
        let humerus = m.body_index("r_humerus").expect("body");
        let local = m
            .world_from_body(&data, humerus)
            .inverse()
            .transform_point3(first);
        assert!((local.x - (0.0068 + 0.01 * elbow)).abs() < 1e-12, "{local}");
        let via = m
            .world_from_body(&data, humerus)
            .transform_point3(glam::DVec3::new(0.02, -0.25, -0.003));
        let has_via = eval.points().any(|p| (p - via).length() < 1e-12);
        assert_eq!(
            has_via, via_active,
            "the conditional point at elbow {elbow}"
        );
        assert!(count(&eval) >= if via_active { 3 } else { 2 });
        // -dL/dq by central differences, away from the conditional range's ends.
        let h = 1e-6;
        for j in 0..2 {
            let mut lq = |d: f64| {
                let mut qq = q;
                qq[j] += d;
                skeleton::kinematics::forward_kinematics(&m.model, &mut data, &qq).expect("fk");
                let mut s = vec![0.0; 2];
                eval.evaluate(&m, &set, bra, &data, &qq, &mut s)
            };
            let fd = (lq(h) - lq(-h)) / (2.0 * h);
            skeleton::kinematics::forward_kinematics(&m.model, &mut data, &q).expect("fk");
            eval.evaluate(&m, &set, bra, &data, &q, &mut dl);
            assert!(
                (dl[j] - fd).abs() < 1e-7,
                "dof {j} at elbow {elbow}: {} vs {fd}",
                dl[j]
            );
        }
    }
}
