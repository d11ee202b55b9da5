//! Static torques of a body standing on its feet: the supports take the floating base's
//! wrench (root entries vanish), their forces balance the body's weight, and the result is
//! the static torques of the same body with those forces as point loads.

use glam::DVec3;
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::{PointLoad, static_torques};
use skeleton::sample_models::human_p50m;
use skeleton::support::{Support, supported_static_torques};
use skeleton::{Data, GRAVITY, Model};

fn feet(m: &Model) -> Vec<Support> {
    ["l_heel", "r_heel", "l_toe_tip", "r_toe_tip"]
        .iter()
        .map(|n| {
            let p = &m.points[m.point_index(n).expect(n)];
            Support {
                joint: p.joint,
                point_in_joint: p.point_in_joint,
            }
        })
        .collect()
}

fn squat(m: &Model) -> Vec<f64> {
    let mut q = m.neutral.clone();
    for (name, v) in [
        ("hip_flexion", 0.5),
        ("knee_flexion", 0.9),
        ("ankle_dorsiflexion", 0.4),
    ] {
        for side in ["l", "r"] {
            if let Ok(i) = m.dof_index(&format!("{side}_{name}")) {
                q[i] = v;
            }
        }
    }
    q
}

/// `tau` equals the static torques of the floating body under `load` with the contact forces
/// `f` at `supports` as point loads.
fn assert_torques_of_contacts(
    m: &Model,
    d: &mut Data,
    q: &[f64],
    load: PointLoad,
    supports: &[Support],
    f: &[DVec3],
    tau: &[f64],
) {
    let mut loads = vec![load];
    loads.extend(supports.iter().zip(f).map(|(s, f)| PointLoad {
        joint: s.joint,
        point_in_joint: s.point_in_joint,
        force_in_world: *f,
    }));
    let mut check = vec![0.0; m.nv()];
    static_torques(m, d, q, &loads, &mut check).expect("static");
    for i in 0..m.nv() {
        assert!(
            (tau[i] - check[i]).abs() < 1e-6,
            "{}: {} vs {}",
            m.dof_names[i],
            tau[i],
            check[i]
        );
    }
}

#[test]
fn standing_on_the_feet_balances_the_body_and_equals_static_torques_with_the_contacts() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let supports = feet(&m);
    let load = PointLoad {
        joint: m.points[m.point_index("r_palm").expect("palm")].joint,
        point_in_joint: m.points[m.point_index("r_palm").expect("palm")].point_in_joint,
        force_in_world: GRAVITY * 5.0,
    };
    for q in [m.neutral.clone(), squat(&m)] {
        forward_kinematics(&m, &mut d, &q).expect("fk");
        let mut tau = vec![0.0; m.nv()];
        let mut f = [DVec3::ZERO; 4];
        supported_static_torques(&m, &mut d, &q, &[load], &supports, &mut f, &mut tau)
            .expect("supported");
        // The root holds nothing: the feet take the whole wrench.
        for (i, t) in tau.iter().take(6).enumerate() {
            assert!(t.abs() < 1e-6, "root DOF {i}: {t}");
        }
        // Force balance: the contact forces carry the body's and the load's weight.
        let total_mass: f64 = m.mass_kg.iter().sum();
        let up: DVec3 = f.iter().sum();
        let expect = -(GRAVITY * (total_mass + 5.0));
        assert!((up - expect).length() < 1e-6, "{up} vs {expect}");
        // The same torques as the floating body with the contact forces as point loads.
        assert_torques_of_contacts(&m, &mut d, &q, load, &supports, &f, &tau);
    }
}

#[test]
fn in_a_squat_the_knees_hold_the_body_not_just_the_shanks() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let q = squat(&m);
    forward_kinematics(&m, &mut d, &q).expect("fk");
    let (mut hanging, mut standing) = (vec![0.0; m.nv()], vec![0.0; m.nv()]);
    static_torques(&m, &mut d, &q, &[], &mut hanging).expect("static");
    let mut f = [DVec3::ZERO; 4];
    supported_static_torques(&m, &mut d, &q, &[], &feet(&m), &mut f, &mut standing)
        .expect("supported");
    let k = m.dof_index("r_knee_flexion").expect("knee");
    assert!(
        standing[k].abs() > 5.0 * hanging[k].abs().max(1.0),
        "knee {} N m standing, {} hanging",
        standing[k],
        hanging[k]
    );
    // Symmetric posture, symmetric feet: equal knee torques.
    let l = m.dof_index("l_knee_flexion").expect("knee");
    assert!((standing[k] - standing[l]).abs() < 1e-6 * standing[k].abs().max(1.0));
}

#[test]
fn bad_supports_are_errors() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let q = m.neutral.clone();
    forward_kinematics(&m, &mut d, &q).expect("fk");
    let mut tau = vec![0.0; m.nv()];
    let bad = [Support {
        joint: m.nv(),
        point_in_joint: DVec3::ZERO,
    }];
    let mut f = [DVec3::ZERO; 1];
    assert!(supported_static_torques(&m, &mut d, &q, &[], &bad, &mut f, &mut tau).is_err());
    let s = feet(&m);
    let mut short = [DVec3::ZERO; 1];
    assert!(supported_static_torques(&m, &mut d, &q, &[], &s, &mut short, &mut tau).is_err());
}

/// A vertical load `newton` carried by the head at `offset` (m, world) from the top of the
/// head. Needs forward kinematics of the posture.
fn load_off_head(m: &Model, d: &Data, newton: f64, offset: DVec3) -> PointLoad {
    let p = &m.points[m.point_index("head_top").expect("head")];
    let world = d.world_from_joint[p.joint].transform_point3(p.point_in_joint) + offset;
    PointLoad {
        joint: p.joint,
        point_in_joint: d.world_from_joint[p.joint]
            .inverse()
            .transform_point3(world),
        force_in_world: DVec3::new(0.0, 0.0, -newton),
    }
}

#[test]
fn contacts_push_whenever_the_centre_of_pressure_is_inside_the_feet() {
    // 300 N 40 cm ahead of and 30 cm left of the head: the centre of pressure moves near the
    // front left corner of the feet, still inside, where the plain least-norm split makes the
    // right heel pull (-31 N).
    let m = human_p50m();
    let mut d = Data::new(&m);
    let q = m.neutral.clone();
    forward_kinematics(&m, &mut d, &q).expect("fk");
    let supports = feet(&m);
    let mut tau = vec![0.0; m.nv()];
    let mut f = [DVec3::ZERO; 4];
    let load = load_off_head(&m, &d, 300.0, DVec3::new(0.4, 0.3, 0.0));
    supported_static_torques(&m, &mut d, &q, &[load], &supports, &mut f, &mut tau)
        .expect("supported");
    // The centre of pressure lies inside the feet's rectangle.
    let fz: f64 = f.iter().map(|v| v.z).sum();
    let at = |s: &Support| d.world_from_joint[s.joint].transform_point3(s.point_in_joint);
    let cop = supports
        .iter()
        .zip(&f)
        .map(|(s, v)| at(s) * v.z)
        .sum::<DVec3>()
        / fz;
    let (lo, hi) = supports.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), s| (a.min(at(s)), b.max(at(s))),
    );
    assert!(
        cop.x > lo.x && cop.x < hi.x && cop.y > lo.y && cop.y < hi.y,
        "cop {cop} outside {lo}..{hi}"
    );
    // Every contact pushes, within the grip of a floor.
    for (k, v) in f.iter().enumerate() {
        assert!(
            v.truncate().length() <= v.z.max(0.0) + 1e-6,
            "support {k}: {v}"
        );
    }
    for (k, v) in f.iter().enumerate() {
        assert!(v.z > -1e-9, "support {k} pulls: {v}");
    }
    for (i, t) in tau.iter().take(6).enumerate() {
        assert!(t.abs() < 1e-6, "root DOF {i}: {t}");
    }
    // Still the static torques of the body with these forces as point loads.
    assert_torques_of_contacts(&m, &mut d, &q, load, &supports, &f, &tau);
}

#[test]
fn a_body_that_would_tip_keeps_its_wrench_balanced_with_a_pulling_contact() {
    let m = human_p50m();
    let mut d = Data::new(&m);
    let q = m.neutral.clone();
    forward_kinematics(&m, &mut d, &q).expect("fk");
    let mut tau = vec![0.0; m.nv()];
    let mut f = [DVec3::ZERO; 4];
    // A huge load 40 cm ahead of the head: no pushing split can hold it.
    let load = load_off_head(&m, &d, 5000.0, DVec3::new(0.4, 0.0, 0.0));
    supported_static_torques(&m, &mut d, &q, &[load], &feet(&m), &mut f, &mut tau)
        .expect("supported");
    assert!(f.iter().any(|v| v.z < 0.0), "{f:?}");
    // Balanced to round-off relative to the 5,800 N of weight and load.
    for (i, t) in tau.iter().take(6).enumerate() {
        assert!(t.abs() < 1e-6 * 6000.0, "root DOF {i}: {t}");
    }
}
