//! Hostile and faulty input: every case exits non-zero with a message that names the problem
//! (never a panic, an abort or a hang), bounded sizes are refused before any allocation, and
//! no output carries `null` for a number.

use std::path::PathBuf;
use std::process::{Command, Output};

fn mannequin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("mannequin-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn write(name: &str, text: &str) -> String {
    let p = dir().join(name);
    std::fs::write(&p, text).expect("write");
    p.to_str().expect("utf-8").to_owned()
}

/// Runs the command, which must fail with exit code 1 (an error, not a crash: a panic exits
/// 101, an abort by signal has no code) and a message containing every one of `needles`.
fn fails_with(args: &[&str], needles: &[&str]) {
    let out = mannequin(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {err:?} lacks {n:?}");
    }
}

const FEET: &str = r#"{"point": "l_heel", "pin": true}, {"point": "r_heel", "pin": true}"#;

fn scene_with(extra: &str) -> String {
    format!(
        r#"{{"targets": [{{"point": "r_palm", "target": [0.45, -0.3, 1.1]}}, {FEET}], {extra}}}"#
    )
}

#[test]
fn malformed_shapes_and_oversized_scenes_are_errors_not_crashes() {
    // An inline mesh with an index past its vertices, and one with no vertices.
    let s = write(
        "bad-mesh.json",
        &scene_with(
            r#""obstacles": [{"shape": "mesh", "vertices": [[0,0,0],[1,0,0],[0,1,0]], "triangles": [[0, 1, 7]]}]"#,
        ),
    );
    fails_with(&["solve", &s], &["vertex count", "bad-mesh.json"]);
    fails_with(
        &["render", &s, "--png", &write("x.png", "")],
        &["vertex count"],
    );
    let s = write(
        "empty-mesh.json",
        &scene_with(r#""obstacles": [{"shape": "mesh", "vertices": [], "triangles": []}]"#),
    );
    fails_with(&["solve", &s], &["at least one vertex"]);
    // Collision rows beyond the bound.
    let s = write(
        "rows.json",
        &scene_with(r#""options": {"max_obstacle": 1000000000000}"#),
    );
    fails_with(&["solve", &s], &["max_obstacle", "at most 512"]);
    // 70,000 obstacles.
    let spheres: Vec<String> = (0..70_000)
        .map(|k| {
            format!(
                r#"{{"shape": "sphere", "center": [3, {}, 0.5], "radius": 0.01}}"#,
                k as f64 * 1e-3
            )
        })
        .collect();
    let s = write(
        "many.json",
        &scene_with(&format!(r#""obstacles": [{}]"#, spheres.join(","))),
    );
    fails_with(&["solve", &s], &["70000 shapes", "at most 4096"]);
    fails_with(
        &["export", &s, "--glb", &write("m.glb", "")],
        &["at most 4096"],
    );
    // Non-finite and absurd numbers, negative and empty sizes.
    for (extra, needle) in [
        (r#""look_at": [1e308, 0, 1]"#, "within 1000 m"),
        (
            r#""loads": [{"point": "r_palm", "mass_kg": 1e308}]"#,
            "at most",
        ),
        (
            r#""planes": [{"point": "r_elbow", "normal": [0,0,1], "offset": 1e300}]"#,
            "plane offset",
        ),
        (
            r#""obstacles": [{"shape": "sphere", "center": [1,0,1], "radius": -0.1}]"#,
            "positive",
        ),
        (
            r#""obstacles": [{"shape": "box", "center": [1,0,1], "half_extents": [0,0.1,0.1]}]"#,
            "positive",
        ),
        (r#""objectives": {"discomfort": 1e300}"#, "discomfort"),
        (
            r#""options": {"collision_margin_m": 1e9}"#,
            "collision_margin_m",
        ),
    ] {
        let s = write("numbers.json", &scene_with(extra));
        fails_with(&["solve", &s], &[needle]);
    }
    let s = write(
        "far.json",
        r#"{"targets": [{"point": "r_palm", "target": [1e308, 0, 1]}]}"#,
    );
    fails_with(&["solve", &s], &["within 1000 m"]);
}

#[test]
fn typos_and_duplicate_keys_are_errors() {
    for (extra, needle) in [
        (r#""options": {"self_colision": true}"#, "self_colision"),
        (r#""objectives": {"discomfortt": 1}"#, "discomfortt"),
        (
            r#""obstacles": [{"shape": "sphere", "center": [1,0,1], "radiuss": 0.1}]"#,
            "radiuss",
        ),
        (r#""stance": {"feetflat": true}"#, "feetflat"),
        (
            r#""frozen": ["hands"], "frozen": []"#,
            "duplicate key \"frozen\"",
        ),
    ] {
        let s = write("typo.json", &scene_with(extra));
        fails_with(&["solve", &s], &[needle]);
    }
    // A byte-order mark is not a typo.
    let s = write(
        "bom.json",
        &format!("\u{feff}{}", scene_with(r#""frozen": ["hands"]"#)),
    );
    let out = mannequin(&["solve", &s]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn sizes_of_motions_and_envelopes_are_bounded() {
    let lift = format!("{}/assets/scenes/lift-9kg.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&lift).expect("lift");
    for (from, to, needle) in [
        (
            "\"control_points\": 10",
            "\"control_points\": 100000",
            "at most 60",
        ),
        (
            "\"control_points\": 10",
            "\"control_points\": 2000",
            "at most 60",
        ),
        (
            "\"time_step_s\": 0.04",
            "\"time_step_s\": 0.00001",
            "at most 2000",
        ),
    ] {
        let s = write("motion.json", &text.replace(from, to));
        fails_with(&["motion", &s, "--quiet"], &[needle]);
    }
    let s = write(
        "dup-motion.json",
        &text.replacen('{', "{\"duration_s\": 1.0, ", 1),
    );
    fails_with(
        &["motion", &s, "--quiet"],
        &["duplicate key \"duration_s\""],
    );
    fails_with(
        &["reach-envelope", "--hand", "right", "--rings", "100000"],
        &["1..=90 rings"],
    );
}

#[test]
fn messages_name_the_problem_once_and_early() {
    fails_with(
        &["model", "--stature", "1.7", "--mass", "70", "--sex", "X"],
        &["invalid sex 'X'"],
    );
    // A negative number is a value, not a flag.
    fails_with(
        &["model", "--stature", "-1", "--mass", "70", "--sex", "M"],
        &["invalid stature_m: -1"],
    );
    // The operating system's reason appears once.
    let out = mannequin(&["solve", "/nonexistent/scene.json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
    // An output that cannot be written is found before the solve.
    let scene = format!(
        "{}/assets/scenes/reach-one-hand.json",
        env!("CARGO_MANIFEST_DIR")
    );
    for args in [
        vec!["solve", scene.as_str(), "--out", "/nonexistent/pose.json"],
        vec!["export", scene.as_str(), "--glb", "/nonexistent/pose.glb"],
        vec![
            "batch",
            "--scenes",
            scene.as_str(),
            "--csv",
            "/nonexistent/s.csv",
        ],
    ] {
        let out = mannequin(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("cannot write /nonexistent/"),
            "{args:?}: {err}"
        );
        assert!(out.stdout.is_empty(), "{args:?}: the solve ran first");
    }
    // A grasp study with no bodies says so.
    let s = write(
        "grasp.json",
        r#"{"grasp": {"bodies": [], "side": "right", "kind": "power",
            "object": {"shape": "handle", "diameter_m": 0.04, "height_m": 0.12, "top_radial_m": 0.02}}}"#,
    );
    fails_with(&["grasp", &s], &["names no bodies"]);
}

/// A small linear congruential generator, for reproducible random scenes.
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

#[test]
fn random_solves_never_print_null_for_a_number() {
    let mut rng = Lcg(2026);
    let mut scenes = Vec::new();
    for k in 0..12 {
        // Reachable and unreachable hands, an elbow plane, a look-at point, a load.
        let hand = [
            rng.range(-0.6, 1.2),
            rng.range(-1.0, 0.6),
            rng.range(0.0, 2.2),
        ];
        let mut extra = vec![format!(
            r#""look_at": [{:.3}, {:.3}, {:.3}], "objectives": {{"joint_displacement": 1, "discomfort": 1, "vision": 1}}"#,
            rng.range(0.3, 2.0),
            rng.range(-1.0, 1.0),
            rng.range(0.5, 2.0)
        )];
        if k % 3 == 0 {
            extra.push(format!(
                r#""planes": [{{"point": "r_elbow", "normal": [0, 0, 1], "offset": {:.3}}}]"#,
                rng.range(0.6, 1.6)
            ));
        }
        if k % 4 == 1 {
            extra.push(format!(
                r#""loads": [{{"point": "r_palm", "mass_kg": {:.2}}}]"#,
                rng.range(0.0, 40.0)
            ));
        }
        let text = format!(
            r#"{{"targets": [{{"point": "r_palm", "target": [{:.3}, {:.3}, {:.3}]}}, {FEET}], "frozen": ["hands"], {}}}"#,
            hand[0],
            hand[1],
            hand[2],
            extra.join(", ")
        );
        scenes.push(write(&format!("random-{k}.json"), &text));
    }
    for s in &scenes {
        let out = mannequin(&["solve", s, "--json"]);
        assert!(
            out.status.success(),
            "{s}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(!text.contains("null"), "{s}: {text}");
        let out = mannequin(&["ergo", s, "--json"]);
        assert!(
            out.status.success(),
            "{s}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            !String::from_utf8_lossy(&out.stdout).contains("null"),
            "{s}"
        );
    }
    // The same cases through batch.
    let csv = dir().join("random.csv");
    let mut args = vec![
        "batch",
        "--quiet",
        "--csv",
        csv.to_str().expect("utf-8"),
        "--json",
        "--scenes",
    ];
    args.extend(scenes.iter().map(String::as_str));
    let out = mannequin(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("null"));
    // A lift whose RWL is 0 has no lifting index to print, and says why.
    let lift = write(
        "lift.json",
        &format!(
            r#"{{"targets": [{FEET}], "lift": {{"load_kg": 10, "origin": {{"h": 70, "v": 75, "asymmetry_deg": 0}},
               "destination": {{"h": 30, "v": 100, "asymmetry_deg": 0}}, "frequency_per_min": 1,
               "duration": "short", "coupling": "good", "control_at_destination": false}}}}"#
        ),
    );
    let out = mannequin(&["ergo", &lift, "--json", "--no-solve"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("null"), "{text}");
    assert!(text.contains("\"unbounded\""), "{text}");
}

#[test]
fn infeasible_hard_constraints_end_unreachable_with_the_closest_posture() {
    for (name, extra) in [
        // A pin against a plane: the pinned hand cannot rise above 1.5 m.
        (
            "pin-plane",
            r#""targets": [{"point": "r_palm", "pin": true}, {"point": "l_heel", "pin": true},
                {"point": "r_heel", "pin": true}],
               "planes": [{"point": "r_palm", "normal": [0, 0, 1], "offset": 1.5, "side": "above"}]"#,
        ),
        // Two planes that disagree.
        (
            "two-planes",
            r#""targets": [{"point": "l_heel", "pin": true}, {"point": "r_heel", "pin": true}],
               "planes": [{"point": "r_elbow", "normal": [0, 0, 1], "offset": 1.0},
                          {"point": "r_elbow", "normal": [0, 0, 1], "offset": 1.2}]"#,
        ),
    ] {
        let s = write(
            &format!("{name}.json"),
            &format!(r#"{{{extra}, "frozen": ["hands"]}}"#),
        );
        let out = mannequin(&["solve", &s, "--json"]);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        assert_eq!(v["status"], "Unreachable", "{name}: {}", v["status"]);
        let violated = v["violated"].as_array().expect("the violated rows");
        assert!(
            violated
                .iter()
                .any(|r| r["row"].as_str().is_some_and(|n| n.starts_with("plane"))),
            "{name}: {violated:?}"
        );
        assert!(
            violated
                .iter()
                .all(|r| r["violation"].as_f64().is_some_and(|x| x > 0.0))
        );
    }
}
