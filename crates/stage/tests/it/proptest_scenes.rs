//! Random valid scenes (hand targets inside and outside obstacles, planes, pins, loads, both
//! feet or one pinned) through the engine's session: the scene reads, the cold solve returns a
//! finite posture within the joint ranges, and a posture it calls converged meets its targets
//! and overlaps no obstacle; an unreachable one is the closest posture, never a crash.

use glam::DVec3;
use optim::geometry::{Obstacle, signed_distance};
use proptest::prelude::*;
use stage::session::SolveStatus;
use stage::{Scene, Session};

#[derive(Debug, Clone)]
struct RandomScene {
    hand: [f64; 3],
    obstacle: Option<(u8, [f64; 3], f64)>,
    target_inside: bool,
    elbow_plane: Option<f64>,
    load_kg: Option<f64>,
    one_foot: bool,
}

fn scene_strategy() -> impl Strategy<Value = RandomScene> {
    (
        [-0.4..1.0f64, -0.9..0.5f64, 0.2..2.0f64],
        proptest::option::of((
            0u8..3,
            [0.3..0.7f64, -0.5..0.1f64, 0.8..1.4f64],
            0.06..0.16f64,
        )),
        any::<bool>(),
        proptest::option::of(0.7..1.5f64),
        proptest::option::of(0.0..20.0f64),
        any::<bool>(),
    )
        .prop_map(
            |(hand, obstacle, target_inside, elbow_plane, load_kg, one_foot)| RandomScene {
                hand,
                obstacle,
                target_inside,
                elbow_plane,
                load_kg,
                one_foot,
            },
        )
}

fn shape(kind: u8, c: DVec3, r: f64) -> Obstacle {
    match kind {
        0 => Obstacle::Sphere {
            center: c,
            radius: r,
        },
        1 => Obstacle::Box {
            center: c,
            half_extents: DVec3::splat(r),
            rotation: glam::DMat3::IDENTITY,
        },
        _ => Obstacle::Capsule {
            a: c - DVec3::Z * r,
            b: c + DVec3::Z * r,
            radius: r,
        },
    }
}

fn json(s: &RandomScene) -> (String, Option<Obstacle>) {
    let obstacle = s.obstacle.map(|(k, c, r)| shape(k, DVec3::from(c), r));
    let target = match (&obstacle, s.target_inside, s.obstacle) {
        (Some(_), true, Some((_, c, _))) => c,
        _ => s.hand,
    };
    let mut parts = vec![format!(
        r#""targets": [{{"point": "r_palm", "target": [{}, {}, {}]}}, {{"point": "r_heel", "pin": true}}{}]"#,
        target[0],
        target[1],
        target[2],
        if s.one_foot {
            ""
        } else {
            r#", {"point": "l_heel", "pin": true}"#
        }
    )];
    parts.push(r#""frozen": ["hands"]"#.into());
    if let Some(o) = &obstacle {
        parts.push(format!(
            r#""obstacles": [{}]"#,
            serde_json::to_string(o).expect("json")
        ));
    }
    if let Some(z) = s.elbow_plane {
        parts.push(format!(
            r#""planes": [{{"point": "r_elbow", "normal": [0, 0, 1], "offset": {z}, "side": "above"}}]"#
        ));
    }
    if let Some(m) = s.load_kg {
        parts.push(format!(
            r#""loads": [{{"point": "r_palm", "mass_kg": {m}}}]"#
        ));
    }
    (format!("{{{}}}", parts.join(", ")), obstacle)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_scenes_solve_to_honest_postures(s in scene_strategy()) {
        let (text, obstacle) = json(&s);
        let scene = Scene::from_json(&text, None).expect("a valid scene reads");
        let mut w = Session::headless(&scene).expect("and compiles");
        let solved = w.solve_cold().expect("solves");
        let m = w.model.clone();
        prop_assert!(w.q.iter().all(|v| v.is_finite()));
        for i in 0..m.nv() {
            prop_assert!(w.q[i] >= m.lower[i] - 1e-6 && w.q[i] <= m.upper[i] + 1e-6,
                "{} outside its range", m.dof_names[i]);
        }
        if solved.summary.status == SolveStatus::Converged {
            prop_assert!(w.max_target_distance() < 1e-3, "{text}");
            if let Some(o) = &obstacle {
                for sp in &m.spheres {
                    let c = w.data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint);
                    prop_assert!(signed_distance(o, c).0 - sp.radius_m > -2e-3, "{text}");
                }
            }
        }
        if s.target_inside && obstacle.is_some() {
            prop_assert_ne!(solved.summary.status, SolveStatus::Converged, "{}", text);
        }
    }
}
