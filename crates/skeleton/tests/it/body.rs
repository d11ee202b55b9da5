//! The human body: layout, scaling, bad input.

use skeleton::body::build_body;
use skeleton::kinematics::{body_point_in_world, forward_kinematics};
use skeleton::{Anthropometry, Data, Preset, Sex, SkeletonError};

#[test]
fn full_body_has_over_100_dof_and_two_25_dof_hands() {
    let m = build_body(&Preset::P50M.anthropometry()).expect("preset builds");
    assert!(m.nv() >= 100, "nv = {}", m.nv());
    assert_eq!(m.hand_dof_count(), 50);
    for side in ["l", "r"] {
        let hand = m
            .dof_names
            .iter()
            .filter(|n| {
                n.starts_with(side)
                    && ["thumb", "index", "middle", "ring", "little"]
                        .iter()
                        .any(|f| n.contains(f))
            })
            .count();
        assert_eq!(hand, 25, "{side} hand");
    }
    assert!(m.spheres.len() >= 30);
    for name in [
        "l_thumb_tip",
        "r_little_tip",
        "l_palm",
        "r_palm",
        "l_wrist",
        "r_elbow",
        "l_shoulder",
        "head_top",
        "eyes",
        "pelvis",
        "l_hip",
        "r_knee",
        "l_ankle",
        "r_heel",
        "l_toe_tip",
        "lumbar_back",
        "thoracic_back",
        "l_ischium",
    ] {
        m.point_index(name)
            .unwrap_or_else(|_| panic!("missing point {name}"));
    }
    for i in 0..m.nv() {
        assert!(
            m.lower[i] <= m.neutral[i] && m.neutral[i] <= m.upper[i],
            "{}",
            m.dof_names[i]
        );
        assert!(!m.range_sources[i].is_empty());
    }
}

#[test]
fn stature_and_mass_match_the_spec() {
    for p in Preset::ALL {
        let a = p.anthropometry();
        let m = build_body(&a).expect("preset builds");
        assert!(
            (m.total_mass_kg() - a.mass_kg).abs() < 1e-9 * a.mass_kg,
            "{p:?}"
        );
        let mut d = Data::new(&m);
        forward_kinematics(&m, &mut d, &m.zero_posture()).expect("fk");
        let top = body_point_in_world(&m, &d, m.point_index("head_top").expect("head_top")).z;
        let heel = body_point_in_world(&m, &d, m.point_index("l_heel").expect("heel")).z;
        assert!((top - heel - a.stature_m).abs() < 1e-9, "{p:?}");
        assert!((m.stature_m - a.stature_m).abs() < 1e-9);
    }
}

#[test]
fn zero_posture_has_no_self_collision() {
    let m = build_body(&Preset::P50M.anthropometry()).expect("preset builds");
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &m.zero_posture()).expect("fk");
    for &(a, b) in &m.collision_pairs {
        let (sa, sb) = (&m.spheres[a as usize], &m.spheres[b as usize]);
        let ca = d.world_from_joint[sa.joint].transform_point3(sa.center_in_joint);
        let cb = d.world_from_joint[sb.joint].transform_point3(sb.center_in_joint);
        assert!(
            ca.distance(cb) > sa.radius_m + sb.radius_m,
            "spheres {a} ({}) and {b} ({}) overlap",
            m.segments[m.segment_of_joint[sa.joint]].name,
            m.segments[m.segment_of_joint[sb.joint]].name
        );
    }
}

#[test]
fn bad_anthropometry_is_a_clear_error() {
    for (s, kg) in [
        (-1.7, 70.0),
        (f64::NAN, 70.0),
        (1.7, f64::INFINITY),
        (1.7, -3.0),
        (0.2, 70.0),
    ] {
        let e = Anthropometry::custom(s, kg, Sex::Male).expect_err("must fail");
        assert!(
            matches!(e, SkeletonError::InvalidAnthropometry { .. }),
            "{e}"
        );
    }
    let mut a = Preset::P50F.anthropometry();
    a.hand_length_m = f64::NAN;
    assert!(build_body(&a).is_err());
    a.hand_length_m = 0.18;
    a.hand_breadth_m = -0.08;
    assert!(build_body(&a).is_err());
    let e = Preset::from_name("P42X").expect_err("unknown preset");
    assert!(e.to_string().contains("P42X"));
}

#[test]
fn hand_keeps_de_leva_mass_and_centre_of_mass() {
    // de Leva 1996 Table 4, male hand: 0.61 % of body mass, COM at 79.0 % from the wrist joint
    // centre to the third metacarpale (the middle MCP, 0.446 HL distal of the wrist).
    let a = Preset::P50M.anthropometry();
    let m = build_body(&a).expect("preset builds");
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &m.zero_posture()).expect("fk");
    let wrist = m.dof_index("r_wrist_radial_deviation").expect("dof");
    let (mut mass, mut moment) = (0.0, glam::DVec3::ZERO);
    for j in 0..m.nv() {
        if m.is_ancestor_or_self(wrist, j) {
            mass += m.mass_kg[j];
            moment += d.world_from_joint[j].transform_point3(m.com_in_joint[j]) * m.mass_kg[j];
        }
    }
    // The table's mass percentages sum to 100.0 (male).
    assert!((mass - 0.0061 * a.mass_kg).abs() < 1e-9, "hand mass {mass}");
    let wjc = d.world_from_joint[wrist].translation;
    let com = moment / mass;
    let expected = wjc + glam::DVec3::new(0.0, 0.0, -0.79 * 0.446 * a.hand_length_m);
    assert!(com.distance(expected) < 1e-9, "{com} vs {expected}");
}
