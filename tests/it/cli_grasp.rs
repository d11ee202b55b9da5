//! `mannequin grasp`: the joystick study (assets/scenes/joystick.json) grasps a 40 mm handle
//! with the 5th-percentile female and 95th-percentile male hands; a 90 mm handle is too large
//! for the small hand; an OBJ object is read; bad input is a clear error.

use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

fn joystick() -> String {
    format!("{}/assets/scenes/joystick.json", env!("CARGO_MANIFEST_DIR"))
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

#[test]
fn joystick_is_grasped_by_both_hands() {
    let v = json(&mannequin(&["grasp", &joystick(), "--json"]));
    let hands = v["hands"].as_array().expect("hands");
    let names: Vec<&str> = hands
        .iter()
        .map(|h| h["body"].as_str().expect("body"))
        .collect();
    assert_eq!(names, ["P5F", "P95M"]);
    for h in hands {
        assert_eq!(h["status"], "Grasped", "{h:#}");
        let digits = h["digits"].as_array().expect("digits");
        assert_eq!(digits.len(), 5);
        for d in digits {
            assert!(d["gap_m"].as_f64().expect("gap").abs() <= 5e-4, "{d}");
            assert_eq!(d["reached"], true);
        }
        assert!(h["min_clearance_m"].as_f64().expect("clearance") >= -1e-5);
        let angles = h["angles_deg"].as_object().expect("angles");
        assert_eq!(angles.len(), 25);
        // The fingers flex around the handle.
        assert!(angles["r_index_mcp_flexion"].as_f64().expect("mcp") > 20.0);
        assert!(h["discomfort"].as_f64().expect("discomfort").is_finite());
    }
    // The larger hand is larger.
    assert!(hands[1]["hand_length_m"].as_f64() > hands[0]["hand_length_m"].as_f64());
}

#[test]
fn a_90_mm_handle_leaves_the_small_hands_fingers_open() {
    let v = json(&mannequin(&[
        "grasp",
        &joystick(),
        "--json",
        "--diameter-mm",
        "90",
    ]));
    let small = &v["hands"][0];
    assert_eq!(small["body"], "P5F");
    assert_eq!(small["status"], "Unreachable", "{small:#}");
    let open: Vec<&serde_json::Value> = small["digits"]
        .as_array()
        .expect("digits")
        .iter()
        .filter(|d| d["reached"] == false)
        .collect();
    assert!(!open.is_empty());
    for d in open {
        assert!(
            d["closure_residual"].as_f64().expect("residual") > 0.0,
            "{d}"
        );
    }
    // The text report names the status too.
    let text = mannequin(&["grasp", &joystick(), "--diameter-mm", "90"]);
    assert!(text.status.success());
    assert!(String::from_utf8_lossy(&text.stdout).contains("Unreachable"));
}

#[test]
fn an_obj_handle_is_read_and_grasped() {
    let dir = std::env::temp_dir().join(format!("mannequin-grasp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    // A 120 x 32 x 32 mm bar in millimetres, in the palm frame: its radial end 20 mm radial of
    // the palm point, touching the palm.
    let (x0, x1, h) = (-100.0, 20.0, 16.0);
    let mut obj = String::new();
    for i in 0..8 {
        let x = if i & 1 == 0 { x0 } else { x1 };
        let y = if i & 2 == 0 { -h } else { h };
        let z = if i & 4 == 0 { 0.0 } else { 2.0 * h };
        obj.push_str(&format!("v {x} {y} {z}\n"));
    }
    for q in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        obj.push_str(&format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]));
    }
    std::fs::write(dir.join("bar.obj"), obj).expect("obj");
    let scene = dir.join("bar.json");
    std::fs::write(
        &scene,
        r#"{ "grasp": { "bodies": ["P95M"],
             "object": { "shape": "obj", "path": "bar.obj", "scale": 0.001 } } }"#,
    )
    .expect("scene");
    let v = json(&mannequin(&[
        "grasp",
        scene.to_str().expect("utf8"),
        "--json",
    ]));
    assert_eq!(v["hands"][0]["status"], "Grasped", "{:#}", v["hands"][0]);
    // A missing OBJ is a clear error.
    std::fs::remove_file(dir.join("bar.obj")).expect("rm");
    let out = mannequin(&["grasp", scene.to_str().expect("utf8")]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bar.obj"));
}

#[test]
fn scenes_without_a_grasp_are_errors() {
    let reach = format!(
        "{}/assets/scenes/reach-one-hand.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = mannequin(&["grasp", &reach]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no \"grasp\" section"));
    let out = mannequin(&["grasp", &joystick(), "--diameter-mm", "-5"]);
    assert!(!out.status.success());
}
