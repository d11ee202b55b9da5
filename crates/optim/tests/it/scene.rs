//! The posture problem's part of a scene and motion scenes: every motion scene in
//! assets/scenes (they have a `duration_s`) parses and compiles; bad scenes are clear errors.

use std::sync::Arc;

use optim::scene::Scene;

fn scenes_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes")
}

#[test]
fn example_motion_scenes_compile() {
    // Posture scenes are read by the engine's one scene reader (`stage::Scene`), which
    // resolves their objects (OBJ files); its tests read every one of them.
    let mut count = 0;
    for entry in std::fs::read_dir(scenes_dir()).expect("assets/scenes") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "json") {
            let text = std::fs::read_to_string(&path).expect("read");
            if text.contains("\"duration_s\"") {
                optim::motion::scene::MotionScene::from_json(&text)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
                    .compile()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                count += 1;
            }
        }
    }
    assert!(count >= 1);
}

#[test]
fn bad_scenes_are_errors() {
    let model = Arc::new(Scene::default().build_model().expect("model"));
    for (text, needle) in [
        ("{", "malformed"),
        (
            r#"{"targets": [{"point": "nose_tip", "target": [0,0,1]}]}"#,
            "nose_tip",
        ),
        (r#"{"targets": [{"point": "r_palm"}]}"#, "target"),
        (r#"{"anthropometry": {"preset": "P99Z"}}"#, "P99Z"),
        (r#"{"frozen": ["tail"]}"#, "tail"),
        (
            r#"{"planes": [{"point": "r_elbow", "normal": [0,0,0], "offset": 1}]}"#,
            "zero length",
        ),
        (r#"{"objectives": {"vision": -1}}"#, "vision"),
        (r#"{"loads": [{"point": "r_palm"}]}"#, "load"),
        (r#"{"unknown_field": 1}"#, "unknown"),
    ] {
        let err = Scene::from_json(text)
            .map_err(|e| e.to_string())
            .and_then(|s| {
                let m = if s.anthropometry == Scene::default().anthropometry {
                    model.clone()
                } else {
                    Arc::new(s.build_model().map_err(|e| e.to_string())?)
                };
                s.compile(m).map(|_| ()).map_err(|e| e.to_string())
            });
        let msg = err.expect_err(text);
        assert!(msg.contains(needle), "{text}: {msg}");
    }
}
