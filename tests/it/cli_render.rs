//! `mannequin render`: offscreen PNGs of scenes, and clear errors for bad input.

#![cfg(feature = "gui")]

use std::path::PathBuf;
use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mannequin-cli-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// Whether `MANNEQUIN_SKIP_GPU=1` asks to skip when there is no wgpu adapter (without it, a
/// missing adapter fails the test).
fn skip_gpu() -> bool {
    std::env::var("MANNEQUIN_SKIP_GPU").is_ok_and(|v| v == "1")
}

#[test]
fn renders_the_default_scene_and_a_scene_file() {
    let png = temp("default.png");
    let out = mannequin(&[
        "render",
        "--default-scene",
        "--png",
        png.to_str().expect("utf-8 path"),
        "--width",
        "200",
        "--height",
        "150",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Straight to stderr (past libtest's capture): the adapter shows in CI logs.
    let _ = std::io::Write::write_all(&mut std::io::stderr(), stderr.as_bytes());
    if !out.status.success() && stderr.contains("no wgpu adapter") && skip_gpu() {
        eprintln!("SKIPPED (MANNEQUIN_SKIP_GPU=1): no wgpu adapter");
        return;
    }
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("adapter:"),
        "the adapter is reported: {stderr}"
    );
    let img = image::open(&png).expect("a PNG").to_rgba8();
    assert_eq!(img.dimensions(), (200, 150));

    let scene = temp("scene.json");
    std::fs::write(
        &scene,
        r#"{"anthropometry": "P5F", "posture": {"r_elbow_flexion": 1.4},
            "props": [], "display": {"skeleton": true}}"#,
    )
    .expect("write scene");
    let png2 = temp("scene.png");
    let out = mannequin(&[
        "render",
        scene.to_str().expect("utf-8 path"),
        "--png",
        png2.to_str().expect("utf-8 path"),
        "--width",
        "120",
        "--height",
        "160",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img2 = image::open(&png2).expect("a PNG").to_rgba8();
    assert_eq!(img2.dimensions(), (120, 160));
}

/// Runs `mannequin render ARGS...`, asserts that it fails, and returns its stderr.
fn render_fails(args: &[&str]) -> String {
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    let out = mannequin(&all);
    assert!(!out.status.success(), "render {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_scenes_are_clear_errors_and_leave_no_file() {
    let png = temp("never.png");
    let png_s = png.to_str().expect("utf-8 path");
    let e = render_fails(&["/nonexistent/scene.json", "--png", png_s]);
    assert!(e.contains("/nonexistent/scene.json"), "{e}");

    let bad = temp("bad.json");
    let bad_s = bad.to_str().expect("utf-8 path");
    std::fs::write(&bad, "{\"posture\": {\"r_elbow_flexion\": }").expect("write");
    let e = render_fails(&[bad_s, "--png", png_s]);
    assert!(e.contains("malformed scene") && e.contains("line 1"), "{e}");

    std::fs::write(&bad, "{\"posture\": {\"r_elbw\": 1.0}}").expect("write");
    let e = render_fails(&[bad_s, "--png", png_s]);
    assert!(e.contains("r_elbw"), "{e}");

    // A scene file or --default-scene is required.
    render_fails(&["--png", png_s]);
    let e = render_fails(&["--default-scene", "--png", png_s, "--width", "0"]);
    assert!(e.contains("invalid image size"), "{e}");
    assert!(!png.exists(), "no output file after an error");
}

#[test]
fn render_draws_the_solved_posture_unless_asked_for_the_initial_one() {
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/reach-one-hand.json"
    );
    let (solved, initial) = (temp("solved.png"), temp("initial.png"));
    let run = |png: &PathBuf, extra: &[&str]| {
        let mut args = vec![
            "render",
            scene,
            "--png",
            png.to_str().expect("utf-8 path"),
            "--width",
            "240",
            "--height",
            "180",
        ];
        args.extend_from_slice(extra);
        mannequin(&args)
    };
    let out = run(&solved, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && stderr.contains("no wgpu adapter") && skip_gpu() {
        eprintln!("SKIPPED (MANNEQUIN_SKIP_GPU=1): no wgpu adapter");
        return;
    }
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("posture solved: converged"),
        "the solve is reported: {stderr}"
    );
    let out = run(&initial, &["--unsolved"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("posture solved"), "{stderr}");
    let (a, b) = (
        image::open(&solved).expect("png").to_rgba8(),
        image::open(&initial).expect("png").to_rgba8(),
    );
    let changed = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 40))
        .count();
    // The reaching arm moved: a visible part of the image differs.
    assert!(changed > 300, "only {changed} pixels differ");
}
