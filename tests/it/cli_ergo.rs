//! `mannequin ergo` and `mannequin reach-envelope` end to end: a lift scene in, RULA with its
//! sub-scores, L4/L5 loads against the NIOSH limits, strength percentages and the lifting
//! equation out, each with its source; a reach envelope written as OBJ.

use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

/// Runs `mannequin` with `args`, checks that it succeeded and parses its JSON output.
fn json_of(args: &[&str]) -> serde_json::Value {
    let out = mannequin(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

fn asset(name: &str) -> String {
    format!("{}/assets/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn ergo_reports_every_figure_with_its_source() {
    let v = json_of(&["ergo", &asset("ergonomics/lift-box.json"), "--json"]);
    assert_eq!(v["posture"], "solved");
    let rula = &v["rula"];
    assert!(
        rula["source"]
            .as_str()
            .expect("source")
            .contains("McAtamney")
    );
    let grand = rula["grand"].as_u64().expect("grand");
    assert!((1..=7).contains(&grand));
    for key in [
        "upper_arm",
        "lower_arm",
        "wrist",
        "wrist_twist",
        "posture_a",
        "neck",
        "trunk",
        "legs",
        "posture_b",
        "muscle_use",
        "force_load",
        "score_c",
        "score_d",
        "grand",
    ] {
        assert!(rula["right"]["scores"][key].is_u64(), "{key}");
    }
    // 6 kg static in each hand: force score 2.
    assert_eq!(rula["right"]["scores"]["force_load"], 2);
    // The pinned heels make the feet supports: whether they hold the posture, with a source.
    let b = &v["balance"];
    let margin = b["margin_m"].as_f64().expect("margin");
    let pulling = b["pulling_supports"].as_u64().expect("pulling");
    assert_eq!(b["stands"], margin > 0.0 && pulling == 0, "{b}");
    assert!(
        b["source"]
            .as_str()
            .expect("source")
            .contains("centre of pressure")
    );
    let lumbar = &v["lumbar"];
    let c = lumbar["compression_n"].as_f64().expect("compression");
    // Bent over with 12 kg: well above standing body weight on the disc.
    assert!(c > 1000.0 && c < 10000.0, "{c}");
    assert_eq!(lumbar["action_limit_n"], 3400.0);
    assert_eq!(lumbar["maximum_permissible_limit_n"], 6400.0);
    assert!(
        lumbar["limits_source"]
            .as_str()
            .expect("src")
            .contains("NIOSH 1981")
    );
    let strength = v["strength"].as_array().expect("strength");
    assert!(strength.iter().any(|s| s["percent"].is_f64()));
    assert!(v["limiting_joint"]["joint"].is_string());
    let lift = &v["lift"];
    assert!(
        lift["result"]["source"]
            .as_str()
            .expect("src")
            .contains("Waters")
    );
    let origin = &lift["task"]["origin"];
    // The origin is measured on the posture: hands about 0.45 m in front, 0.8 m high.
    assert!(
        (origin["v"].as_f64().expect("v") - 80.0).abs() < 3.0,
        "{origin}"
    );
    let rwl = lift["result"]["rwl"].as_f64().expect("rwl");
    let li = lift["result"]["li"].as_f64().expect("li");
    // Multipliers from their formulas unless the block asks for the worksheet rounding.
    assert_eq!(lift["rounding"], "exact");
    assert!(rwl > 0.0 && rwl < 23.0);
    assert!((li - 12.0 / rwl).abs() < 1e-9);
}

#[test]
fn ergo_rejects_a_bad_lift_block() {
    let dir = std::env::temp_dir().join(format!("mannequin-ergo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("bad.json");
    std::fs::write(
        &path,
        r#"{"lift": {"load_kg": 5, "origin": "elsewhere", "destination": "posture", "frequency_per_min": 1}}"#,
    )
    .expect("write");
    let out = mannequin(&["ergo", path.to_str().expect("utf8"), "--no-solve"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("posture"));
}

#[test]
fn reach_envelope_writes_obj_and_json() {
    let dir = std::env::temp_dir().join(format!("mannequin-reach-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let obj = dir.join("reach.obj");
    let v = json_of(&[
        "reach-envelope",
        "--hand",
        "right",
        "--seated",
        "--preset",
        "P50M",
        "--rings",
        "2",
        "--segments",
        "4",
        "--obj",
        obj.to_str().expect("utf8"),
        "--json",
    ]);
    assert_eq!(
        v["vertices_m"].as_array().expect("vertices").len(),
        2 + 2 * 4
    );
    assert_eq!(
        v["triangles"].as_array().expect("triangles").len(),
        2 * 4 * 2
    );
    let text = std::fs::read_to_string(&obj).expect("obj written");
    assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 10);
    assert_eq!(text.lines().filter(|l| l.starts_with("f ")).count(), 16);
}

#[test]
fn reach_envelope_honours_a_scene_obstacle_and_the_floor() {
    let dir = std::env::temp_dir().join(format!("mannequin-reach-obst-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let scene = dir.join("table.json");
    // A table top in front of the right shoulder (about 1.45 m high, 0.2 m to the right).
    let (c, h) = ([0.45, -0.2, 1.1], [0.2, 0.4, 0.03]);
    std::fs::write(
        &scene,
        format!(r#"{{"obstacles": [{{"shape": "box", "center": {c:?}, "half_extents": {h:?}}}]}}"#),
    )
    .expect("write");
    let v = json_of(&[
        "reach-envelope",
        "--seated",
        "--preset",
        "P50M",
        "--rings",
        "2",
        "--segments",
        "4",
        "--obstacles-from",
        scene.to_str().expect("utf8"),
        "--floor-z",
        "0.8",
        "--json",
    ]);
    assert_eq!(v["obstacles"], 1);
    assert_eq!(v["floor_z_m"], 0.8);
    for p in v["vertices_m"].as_array().expect("vertices") {
        let p: Vec<f64> = p
            .as_array()
            .expect("xyz")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect();
        assert!(p[2] >= 0.8, "vertex {p:?} below the floor");
        let inside = (0..3).all(|k| (p[k] - c[k]).abs() < h[k]);
        assert!(!inside, "vertex {p:?} inside the table");
    }
    let bad = mannequin(&["reach-envelope", "--floor-z", "nan"]);
    assert!(!bad.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The obstacles of a seated scene (a seat under the avatar's thighs, a desk in front) are
/// placed relative to its avatar: the envelope comes back on that avatar, with no vertex in
/// the seat, the desk or below the floor, and reaching farther than the arm alone. A seat in
/// front of the body's frozen legs is an error saying so, not an empty surface.
#[test]
fn reach_envelope_on_a_seated_scene_keeps_out_of_its_seat_and_desk() {
    let v = json_of(&[
        "reach-envelope",
        "--seated",
        "--rings",
        "2",
        "--segments",
        "4",
        "--obstacles-from",
        &asset("ergonomics/seated-desk.json"),
        "--floor-z",
        "0",
        "--json",
    ]);
    let xyz = |p: &serde_json::Value| -> Vec<f64> {
        p.as_array()
            .expect("xyz")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    // The scene lowers the pelvis by 0.43 m onto its seat: the envelope's support is there.
    let anchor = xyz(&v["anchor_m"]);
    assert!((anchor[2] - 0.50).abs() < 0.01, "support at {anchor:?}");
    assert_eq!(v["floor_z_m"], 0.0);
    // Seat and desk of assets/ergonomics/seated-desk.json (centre, half extents).
    let boxes = [
        ([0.15, 0.0, 0.38], [0.22, 0.25, 0.03]),
        ([0.70, 0.0, 0.72], [0.25, 0.60, 0.02]),
    ];
    for p in v["vertices_m"].as_array().expect("vertices") {
        let p = xyz(p);
        assert!(p[2] >= -1e-9, "vertex {p:?} below the floor");
        for (c, h) in &boxes {
            let inside = (0..3).all(|k| (p[k] - c[k]).abs() < h[k]);
            assert!(!inside, "vertex {p:?} inside the box at {c:?}");
        }
    }
    let r_max = v["radii_m"]
        .as_array()
        .expect("radii")
        .iter()
        .map(|r| r.as_f64().expect("number"))
        .fold(0.0, f64::max);
    // P50M: 0.63 m from the shoulder joint to the palm point; the trunk adds to it.
    assert!(r_max > 0.63 && r_max < 1.6, "largest radius {r_max} m");
    let bad = mannequin(&[
        "reach-envelope",
        "--seated",
        "--rings",
        "1",
        "--segments",
        "3",
        "--obstacles-from",
        &asset("props/seat-obstacle.json"),
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("reached no point") && err.contains("inside obstacle"),
        "{err}"
    );
}

#[test]
fn lift_box_posture_stands_on_the_feet() {
    // The scene pins both heels, so the posture solve keeps the centre of pressure of the
    // body weight and the 12 kg box inside the feet (shrunk by 1 cm): the assessment's
    // support forces then push everywhere and their centre of pressure lies inside the hull.
    let v = json_of(&["ergo", &asset("ergonomics/lift-box.json"), "--json"]);
    assert_eq!(v["solve_status"], "Converged");
    let b = &v["balance"];
    assert_eq!(b["stands"], true, "{b}");
    assert_eq!(b["pulling_supports"], 0, "{b}");
    let margin = b["margin_m"].as_f64().expect("margin");
    assert!(margin > 0.005, "{b}");

    // The same scene with the balance switched off leans over the box and does not stand:
    // the constraint is what holds it.
    let dir = std::env::temp_dir().join(format!("mannequin-ergo-bal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let text = std::fs::read_to_string(asset("ergonomics/lift-box.json")).expect("scene");
    let mut scene: serde_json::Value = serde_json::from_str(&text).expect("json");
    scene["balance"] = serde_json::Value::Bool(false);
    let path = dir.join("lift-box-no-balance.json");
    std::fs::write(&path, scene.to_string()).expect("write");
    let out = mannequin(&["ergo", path.to_str().expect("utf8"), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["balance"]["stands"], false, "{}", v["balance"]);
    let _ = std::fs::remove_dir_all(&dir);
}
