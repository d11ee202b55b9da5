//! Obstacles are honoured wherever they are: 200 random scenes put the hand's target inside a
//! sphere, box, capsule or mesh obstacle away from the start posture (the hands hang at the
//! sides; the obstacles float in front of the body). No solve may converge with the palm
//! inside its obstacle or a collision sphere in one: the engine's cold solve (which every face
//! uses) and `mannequin batch` report the closest posture instead.

use std::process::Command;

use glam::DVec3;
use optim::geometry::{Obstacle, TriMesh, signed_distance};

/// A small linear congruential generator, for reproducible scenes.
struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// A closed octahedron of "radius" `r` about `c`.
fn octahedron(c: DVec3, r: f64) -> Obstacle {
    let v = [
        c + DVec3::X * r,
        c - DVec3::X * r,
        c + DVec3::Y * r,
        c - DVec3::Y * r,
        c + DVec3::Z * r,
        c - DVec3::Z * r,
    ];
    let t = [
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    Obstacle::Mesh(TriMesh::new(v.to_vec(), t.to_vec()).expect("mesh"))
}

/// Scene `k`: the obstacle and the JSON of a scene whose right-hand target is its centre.
fn random_scene(rng: &mut Lcg, k: usize) -> (Obstacle, String) {
    let c = DVec3::new(
        rng.range(0.30, 0.65),
        rng.range(-0.55, 0.05),
        rng.range(0.85, 1.45),
    );
    let size = rng.range(0.08, 0.18);
    let shape = match k % 4 {
        0 => Obstacle::Sphere {
            center: c,
            radius: size,
        },
        1 => Obstacle::Box {
            center: c,
            half_extents: DVec3::new(size, rng.range(0.06, 0.18), rng.range(0.06, 0.18)),
            rotation: glam::DMat3::from_rotation_z(rng.range(-0.6, 0.6)),
        },
        2 => Obstacle::Capsule {
            a: c - DVec3::new(0.0, 0.0, size),
            b: c + DVec3::new(0.0, 0.0, size),
            radius: rng.range(0.06, 0.12),
        },
        _ => octahedron(c, size + 0.04),
    };
    let obstacle = serde_json::to_string(&shape).expect("json");
    let text = format!(
        r#"{{"targets": [{{"point": "r_palm", "target": [{}, {}, {}]}},
             {{"point": "l_heel", "pin": true}}, {{"point": "r_heel", "pin": true}}],
            "frozen": ["hands"], "obstacles": [{obstacle}]}}"#,
        c.x, c.y, c.z
    );
    (shape, text)
}

#[test]
fn no_solve_converges_with_the_hand_inside_an_obstacle() {
    let dir = std::env::temp_dir().join(format!("mannequin-obstacles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let mut rng = Lcg(18);
    let mut files = Vec::new();
    let mut unreachable = 0;
    for k in 0..200 {
        let (shape, text) = random_scene(&mut rng, k);
        let scene = stage::Scene::from_json(&text, None).expect("scene");
        let mut s = stage::Session::headless(&scene).expect("session");
        let solved = s.solve_cold().expect("solve");
        let palm = s.hot_point_index("r_palm").expect("palm");
        let p = s.hot_point_position(palm);
        let (inside, _) = signed_distance(&shape, p);
        assert!(
            inside > 0.0,
            "scene {k} ({}): the palm is {:.1} mm inside, status {:?}",
            text,
            -inside * 1e3,
            solved.summary.status
        );
        assert_ne!(
            solved.summary.status,
            stage::session::SolveStatus::Converged,
            "scene {k}: the target inside the obstacle was reached"
        );
        for sp in &s.model.spheres {
            let c = s.data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint);
            let gap = signed_distance(&shape, c).0 - sp.radius_m;
            assert!(
                gap > -2e-3,
                "scene {k}: a sphere is {:.1} mm inside",
                -gap * 1e3
            );
        }
        if solved.summary.status == stage::session::SolveStatus::Unreachable {
            unreachable += 1;
        }
        let path = dir.join(format!("scene-{k:03}.json"));
        std::fs::write(&path, &text).expect("write");
        files.push(path.to_str().expect("utf-8").to_owned());
    }
    assert!(unreachable >= 190, "{unreachable} of 200 said Unreachable");
    // The same scenes through `mannequin batch`: no row converges.
    let csv = dir.join("study.csv");
    let mut args = vec![
        "batch",
        "--quiet",
        "--presets",
        "P50M",
        "--csv",
        csv.to_str().expect("utf-8"),
        "--scenes",
    ];
    args.extend(files.iter().map(String::as_str));
    let out = Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(&args)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("csv");
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 200);
    for r in rows {
        let status = r.split(',').nth(2).expect("status");
        assert_ne!(status, "Converged", "{r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
