//! The exported URDF loads in a standard robotics parser (urdf-rs) with the same DOF, masses,
//! ranges and kinematics as the model.

use std::collections::HashMap;
use std::process::Command;

use glam::{DAffine3, DQuat, DVec3, EulerRot};
use skeleton::kinematics::{body_point_in_world, forward_kinematics};
use skeleton::sample_models::{Lcg, human_p50m};
use skeleton::{Data, JointKind};

fn pose(o: &urdf_rs::Pose) -> DAffine3 {
    let [r, p, y] = o.rpy.0;
    let [x, yy, z] = o.xyz.0;
    DAffine3::from_rotation_translation(
        DQuat::from_euler(EulerRot::ZYX, y, p, r),
        DVec3::new(x, yy, z),
    )
}

#[test]
fn urdf_round_trip_matches_the_model() {
    let m = human_p50m();
    let xml = skeleton::urdf::to_urdf(&m, "test");
    let robot = urdf_rs::read_from_string(&xml).expect("urdf-rs parses the export");
    let movable: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .collect();
    assert_eq!(movable.len(), m.nv());
    let prismatic = movable
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Prismatic))
        .count();
    assert_eq!(
        prismatic,
        m.kinds
            .iter()
            .filter(|k| **k == JointKind::Prismatic)
            .count()
    );
    let mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
    assert!((mass - m.total_mass_kg()).abs() < 1e-6);
    // Each link carries its joint frame's mass (and the body points' links none).
    for i in 0..m.nv() {
        let name = skeleton::urdf::link_name(&m, i);
        let link = robot
            .links
            .iter()
            .find(|l| l.name == name)
            .expect("a link per joint frame");
        assert!(
            (link.inertial.mass.value - m.mass_kg[i]).abs() < 1e-9,
            "{name}: {} vs {}",
            link.inertial.mass.value,
            m.mass_kg[i]
        );
    }
    for (i, name) in m.dof_names.iter().enumerate() {
        let j = movable
            .iter()
            .find(|j| &j.name == name)
            .expect("joint per DOF");
        assert!(
            (j.limit.lower - m.lower[i]).abs() < 1e-9 && (j.limit.upper - m.upper[i]).abs() < 1e-9,
            "{name}"
        );
    }
    // Forward kinematics through the parsed URDF tree equals the model's, for a random posture.
    let mut rng = Lcg::new(4);
    let q: Vec<f64> = (0..m.nv())
        .map(|i| rng.range(m.lower[i].max(-1.0), m.upper[i].min(1.0)))
        .collect();
    let by_child: HashMap<&str, &urdf_rs::Joint> = robot
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let value: HashMap<&str, f64> = m
        .dof_names
        .iter()
        .map(String::as_str)
        .zip(q.iter().copied())
        .collect();
    let world_of = |link: &str| -> DAffine3 {
        let mut t = DAffine3::IDENTITY;
        let mut l = link;
        while let Some(j) = by_child.get(l) {
            let qi = value.get(j.name.as_str()).copied().unwrap_or(0.0);
            let motion = match j.joint_type {
                urdf_rs::JointType::Revolute => DAffine3::from_rotation_z(qi),
                urdf_rs::JointType::Prismatic => DAffine3::from_translation(DVec3::Z * qi),
                _ => DAffine3::IDENTITY,
            };
            t = pose(&j.origin) * motion * t;
            l = j.parent.link.as_str();
        }
        t
    };
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &q).expect("fk");
    for (pi, p) in m.points.iter().enumerate() {
        let link = robot
            .links
            .iter()
            .find(|l| l.name == p.name || l.name == format!("{}_point", p.name))
            .expect("point link");
        let from_urdf = world_of(&link.name).translation;
        let ours = body_point_in_world(&m, &d, pi);
        assert!(
            from_urdf.distance(ours) < 1e-7,
            "{}: {from_urdf} vs {ours}",
            p.name
        );
    }
}

#[test]
fn every_preset_loads_with_its_dof_count_masses_and_ranges() {
    for preset in skeleton::Preset::ALL {
        let m = skeleton::body::build_body(&preset.anthropometry()).expect("body");
        let robot = urdf_rs::read_from_string(&skeleton::urdf::to_urdf(&m, preset.name()))
            .expect("urdf-rs parses the export");
        let movable: Vec<&urdf_rs::Joint> = robot
            .joints
            .iter()
            .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
            .collect();
        assert_eq!(movable.len(), m.nv(), "{}", preset.name());
        let mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
        assert!((mass - m.total_mass_kg()).abs() < 1e-6, "{}", preset.name());
        for j in movable {
            let i = m.dof_index(&j.name).expect("joint named by its DOF");
            assert!((j.limit.lower - m.lower[i]).abs() < 1e-9, "{}", j.name);
            assert!((j.limit.upper - m.upper[i]).abs() < 1e-9, "{}", j.name);
        }
    }
}

#[test]
fn export_urdf_command_writes_a_parseable_file() {
    let dir = std::env::temp_dir().join(format!("mannequin-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("p5f.urdf");
    let status = Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(["export-urdf", "--preset", "P5F", "--out"])
        .arg(&out)
        .status()
        .expect("run mannequin");
    assert!(status.success());
    let robot = urdf_rs::read_file(&out).expect("parse");
    assert!(robot.joints.len() > 105);
    // A failed export (directory missing) leaves no file and exits non-zero.
    let bad = dir.join("missing-dir").join("x.urdf");
    let st = Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(["export-urdf", "--out"])
        .arg(&bad)
        .output()
        .expect("run");
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("error"));
    let _ = std::fs::remove_dir_all(&dir);
}
