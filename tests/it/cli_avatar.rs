//! `--avatar FILE.obj` (the app and `render`) and OBJ prop scenes on the command line: clear
//! errors for unusable files, and `solve` avoiding the shipped car seat.

use std::path::PathBuf;
use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mannequin-cli-avatar-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

#[test]
fn unusable_obj_files_are_clear_errors() {
    let bad = temp("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("write");
    let png = temp("never.png");
    for args in [
        vec!["--avatar", "/no/such/human.obj"],
        vec![
            "render",
            "--default-scene",
            "--png",
            png.to_str().expect("utf-8"),
            "--avatar",
            bad.to_str().expect("utf-8"),
        ],
    ] {
        let out = mannequin(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(
            stderr.contains("human.obj") || stderr.contains("bad.obj"),
            "{args:?}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    assert!(!png.exists());
    // A scene naming a missing OBJ prop.
    let scene = temp("scene.json");
    std::fs::write(
        &scene,
        r#"{"obstacles": [{"shape": "obj", "path": "missing_prop.obj"}]}"#,
    )
    .expect("write");
    let out = mannequin(&["solve", scene.to_str().expect("utf-8")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("missing_prop.obj"), "{stderr}");
}

#[test]
fn solve_reads_the_seat_scene_with_its_obj_prop() {
    let scene = format!(
        "{}/assets/props/seat-obstacle.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = mannequin(&["solve", &scene, "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(v["posture"].is_object(), "{v}");
}
