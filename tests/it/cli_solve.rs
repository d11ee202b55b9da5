//! `mannequin solve`: a scene file in, the report, posture and static torques out; bad input is
//! a clear error and leaves earlier output files intact.

use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

fn scene(name: &str) -> String {
    format!("{}/assets/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn every_shipped_posture_scene_is_solved() {
    // The examples are reachable: each converges and meets every row. The elbow on the
    // armrest with the hand turned down has inconsistent linearised constraints at the
    // standing start; stopping there once reported it unreachable with the hand 25 cm off.
    let dir = format!("{}/assets/scenes", env!("CARGO_MANIFEST_DIR"));
    let mut solved = 0;
    for entry in std::fs::read_dir(&dir).expect("scenes") {
        let path = entry.expect("entry").path();
        let text = std::fs::read_to_string(&path).expect("scene");
        if text.contains("\"duration_s\"") {
            continue; // a motion scene (`mannequin motion`)
        }
        let out = mannequin(&["solve", path.to_str().expect("utf8"), "--json"]);
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        assert_eq!(v["status"], "Converged", "{}", path.display());
        let viol = v["max_violation"].as_f64().expect("violation");
        assert!(viol < 1e-6, "{}: violation {viol}", path.display());
        solved += 1;
    }
    assert!(solved >= 7, "{solved} posture scenes");
}

/// The JSON report of the cold solve of `scene` (JSON text) by `mannequin solve`, which must
/// converge; the scene is written to a directory of its own, named after `name`.
fn cold_solve(name: &str, scene: &str) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("mannequin-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("scene.json");
    std::fs::write(&path, scene).expect("scene");
    let out = mannequin(&["solve", path.to_str().expect("utf8"), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "Converged", "{name}");
    v
}

#[test]
fn reach_one_hand_takes_no_more_iterations_than_ipopt() {
    // IPOPT (CasADi 3.8.2, exact Hessian, `bench/compare_nlp.py` on `mannequin bench
    // export-nlp --scene assets/scenes/reach-one-hand.json`) reaches 0.0936669794 in 15
    // iterations from the scene's start. The quasi-Newton matrix alone took 34; with the
    // joint-range walls' curvature known exactly at each iterate it takes 13.
    let text = std::fs::read_to_string(scene("reach-one-hand.json")).expect("scene");
    let v = cold_solve("reach-iterations", &text);
    let f = v["objective"].as_f64().expect("objective");
    assert!(
        f <= 0.0936669794 * (1.0 + 1e-5) + 1e-5,
        "objective {f}, IPOPT's 0.0936669794"
    );
    let iterations = v["iterations"].as_u64().expect("iterations");
    assert!(iterations <= 15, "{iterations} iterations, IPOPT's 15");
}

#[test]
fn standing_knees_do_not_lock_on_their_limit() {
    // Random scene P0228 of `mannequin bench export-nlp --random 500 --seed 1`: both heels
    // pinned with balance, both palms on targets. Started from the standing posture, the knees
    // sit on their extension limit, where the discomfort penalty is at its flat maximum (about
    // 1 each): the solve once stopped there at 2.066. IPOPT (CasADi 3.8.2, exact Hessian,
    // `bench/compare_nlp.py`) from the same start reaches 0.130718, the knees bent.
    let v = cold_solve(
        "knees",
        r#"{"anthropometry": {"preset": "P95M"}, "frozen": ["hands"],
            "objectives": {"discomfort": 1.0, "joint_displacement": 1.0},
            "stance": {"balance": true},
            "targets": [{"pin": true, "point": "l_heel"}, {"pin": true, "point": "r_heel"},
              {"point": "r_palm", "target": [-0.19824480504272726, -0.20630445961686775, 0.9166281906075332]},
              {"point": "l_palm", "target": [-0.05678768672786577, 0.6800592935616695, 1.0768418397767212]}]}"#,
    );
    let f = v["objective"].as_f64().expect("objective");
    assert!(
        f <= 0.130718 * (1.0 + 1e-5) + 1e-5,
        "objective {f}, IPOPT's 0.130718"
    );
    for knee in ["r_knee_flexion", "l_knee_flexion"] {
        let q = v["posture"][knee].as_f64().expect(knee);
        assert!(q > 0.02, "{knee} {q}: on its limit");
    }
}

#[test]
fn a_hand_turned_far_from_its_direction_reaches_ipopts_optimum() {
    // Random scene P0244 of `mannequin bench export-nlp --random 500 --seed 1`: the right hand's
    // axis to be turned about 100 degrees, the elbow on a plane. With the orientation rows as
    // the sine's components the linearised constraints were inconsistent at the start, and the
    // solve, after an elastic phase, stopped at 2.78. IPOPT (CasADi 3.8.2, exact Hessian,
    // `bench/compare_nlp.py`) from the same start reaches 0.139043.
    let f = cold_solve(
        "axis",
        r#"{"anthropometry": {"preset": "P5F"}, "frozen": ["hands"],
            "objectives": {"discomfort": 1.0, "joint_displacement": 1.0},
            "orientations": [{"axis": [0.0, 1.0, 0.0], "segment": "r_hand",
              "direction": [0.47062350759367116, 0.6709894292144116, 0.5729630878012545]}],
            "planes": [{"normal": [0.0, 0.0, 1.0], "offset": 1.0171523702848335, "point": "r_elbow", "side": "on"}],
            "stance": {"balance": false},
            "targets": [{"pin": true, "point": "l_heel"}, {"pin": true, "point": "r_heel"},
              {"point": "r_palm", "target": [0.39568061901705837, -0.22627528329374766, 0.8921065492021977]}]}"#,
    )["objective"]
        .as_f64()
        .expect("objective");
    assert!(
        f <= 0.139043 * (1.0 + 1e-5) + 1e-5,
        "objective {f}, IPOPT's 0.139043"
    );
}

#[test]
fn huge_first_multipliers_do_not_lead_to_a_worse_optimum() {
    // Random scene P0161 of `mannequin bench export-nlp --random 500 --seed 1`: both heels
    // pinned with balance, the right elbow on a plane, both palms on targets. The first QP's
    // working set is nearly dependent and its multipliers are about 1e10: with penalty weights
    // that large the line search accepted any rise of the objective for a fall of the
    // violation for some 30 iterations, and the solve ended at 0.485576. IPOPT (CasADi 3.8.2,
    // exact Hessian, `bench/compare_nlp.py`) from the same start reaches 0.290812.
    let f = cold_solve(
        "penalty",
        r#"{"anthropometry": {"preset": "P5F"}, "frozen": ["hands"],
            "objectives": {"discomfort": 1.0, "joint_displacement": 1.0},
            "planes": [{"normal": [0.0, 0.0, 1.0], "offset": 1.0177751495176275, "point": "r_elbow", "side": "on"}],
            "stance": {"balance": true},
            "targets": [{"pin": true, "point": "l_heel"}, {"pin": true, "point": "r_heel"},
              {"point": "r_palm", "target": [-0.13109677166694828, -0.36890925503178085, 0.8376924667573882]},
              {"point": "l_palm", "target": [0.43041558530567503, 0.27774659546707486, 1.0644169365481742]}]}"#,
    )["objective"]
        .as_f64()
        .expect("objective");
    assert!(
        f <= 0.290812 * (1.0 + 1e-5) + 1e-5,
        "objective {f}, IPOPT's 0.290812"
    );
}

#[test]
fn solve_prints_report_posture_and_torques() {
    let dir = std::env::temp_dir().join(format!("mannequin-solve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let pose = dir.join("pose.json");
    let out = mannequin(&[
        "solve",
        &scene("reach-one-hand.json"),
        "--json",
        "--out",
        pose.to_str().expect("utf8"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "Converged");
    for r in v["residuals"].as_array().expect("residuals") {
        assert!(r["residual"].as_f64().expect("residual") < 1e-4);
    }
    assert!(v["posture"].as_object().expect("posture").len() >= 100);
    // Standing on the pinned feet: the floor carries the body weight, the root holds nothing.
    let weight = 84.6 * 9.81;
    assert_eq!(v["torques"], "supported");
    let forces = v["static_forces_n"].as_object().expect("root forces");
    assert!(forces["pelvis_tz"].as_f64().expect("tz").abs() < 1e-6 * weight);
    let carried = v["support_total_n"][2].as_f64().expect("support");
    assert!(
        (carried - weight).abs() < 1e-6 * weight,
        "{carried} N of {weight} N"
    );
    assert_eq!(v["supports"].as_array().expect("supports").len(), 6);
    // Hanging from the pelvis instead, the vertical root DOF holds the body weight (in N).
    let out = mannequin(&[
        "solve",
        &scene("reach-one-hand.json"),
        "--json",
        "--hanging",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["torques"], "hanging");
    let tz = v["static_forces_n"]["pelvis_tz"].as_f64().expect("tz");
    assert!((tz - weight).abs() < 1e-6 * weight, "{tz} N");
    assert!(v["static_torques_nm"].get("pelvis_tz").is_none());
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&pose).expect("pose file"))
            .expect("pose json");
    assert_eq!(saved, v["posture"]);
    // A failing solve (missing scene) leaves the saved posture untouched.
    let before = std::fs::read(&pose).expect("read");
    let bad = mannequin(&[
        "solve",
        "/nonexistent/scene.json",
        "--out",
        pose.to_str().expect("utf8"),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("cannot read scene"));
    assert_eq!(std::fs::read(&pose).expect("read"), before);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_and_invalid_scenes_are_errors() {
    let dir = std::env::temp_dir().join(format!("mannequin-badscene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    for (i, (text, needle)) in [
        ("{ not json", "malformed"),
        (
            r#"{"targets": [{"point": "wing_tip", "target": [0, 0, 1]}]}"#,
            "wing_tip",
        ),
        (
            r#"{"targets": [{"point": "r_palm", "target": [0, 0, 1e999]}]}"#,
            "malformed",
        ),
    ]
    .iter()
    .enumerate()
    {
        let f = dir.join(format!("s{i}.json"));
        std::fs::write(&f, text).expect("write");
        let out = mannequin(&["solve", f.to_str().expect("utf8")]);
        assert!(!out.status.success(), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{text}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn solve_reads_the_app_scene_format() {
    // A scene as the app saves it: the CLI's keys plus the viewer's camera, props, display and
    // solver settings, which `solve` ignores; the older render keys are read too.
    let dir = std::env::temp_dir().join(format!("mannequin-appscene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let f = dir.join("app.json");
    std::fs::write(
        &f,
        r#"{"anthropometry": "P50M", "posture": {"r_elbow_flexion": 0.5},
            "targets": [{"point": "r_palm", "target": [0.45, -0.3, 1.1]},
                        {"point": "r_heel", "pin": true}, {"point": "l_heel", "pin": true}],
            "frozen": ["hands"],
            "camera": {"target": [0, 0, 0.9], "distance_m": 4, "yaw_deg": -72, "pitch_deg": 14},
            "props": [], "display": {"skeleton": true}, "app": {"solver": "standard"}}"#,
    )
    .expect("write");
    let out = mannequin(&["solve", f.to_str().expect("utf8"), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "Converged");
    // A misspelt key is still an error.
    std::fs::write(&f, r#"{"camera_typo": 1}"#).expect("write");
    let out = mannequin(&["solve", f.to_str().expect("utf8")]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("camera_typo"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_impossible_balance_is_a_status_and_a_missing_foot_an_error() {
    let dir = std::env::temp_dir().join(format!("mannequin-balance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    // 100 kg held 80 cm ahead: no posture with the hands there keeps the centre of pressure
    // over the feet. The balance (hard) holds and the hands (soft targets) stop short.
    let far = dir.join("far.json");
    std::fs::write(
        &far,
        r#"{ "targets": [ { "point": "r_palm", "target": [0.8, -0.15, 0.9] },
                         { "point": "l_palm", "target": [0.8, 0.15, 0.9] },
                         { "point": "l_heel", "pin": true }, { "point": "r_heel", "pin": true } ],
             "loads": [ { "point": "r_palm", "mass_kg": 50.0 }, { "point": "l_palm", "mass_kg": 50.0 } ],
             "frozen": ["hands"] }"#,
    )
    .expect("write");
    let out = mannequin(&["solve", far.to_str().expect("utf8"), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "Unreachable", "{}", v["status"]);
    let margin = v["balance"]["margin_m"].as_f64().expect("margin");
    assert!(margin > -1e-6, "{}", v["balance"]);
    let hand = v["residuals"][0]["residual"].as_f64().expect("residual");
    assert!(
        hand > 0.1,
        "the hand reached 80 cm ahead with 100 kg: {hand}"
    );
    // "balance": true without a standing foot is an error, not a silent no-op.
    let none = dir.join("none.json");
    std::fs::write(
        &none,
        r#"{ "targets": [ { "point": "r_palm", "target": [0.4, -0.2, 1.0] } ], "balance": true }"#,
    )
    .expect("write");
    let out = mannequin(&["solve", none.to_str().expect("utf8")]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("standing foot"));
    let _ = std::fs::remove_dir_all(&dir);
}
