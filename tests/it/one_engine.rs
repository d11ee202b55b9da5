//! One scene, one result: for every shipped posture scene, `mannequin solve`, the posture
//! `mannequin render` drew and a headless `stage::Session` (the engine the app and Python use)
//! give the same posture to 1e-9 rad and the same static torques.

#![cfg(feature = "gui")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

/// Every posture scene the project ships (motion scenes, with a `duration_s`, excepted).
fn shipped_scenes() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut v = Vec::new();
    for dir in ["scenes", "ergonomics", "props"] {
        for entry in std::fs::read_dir(root.join(dir)).expect("assets") {
            let path = entry.expect("entry").path();
            let is_json = path.extension().is_some_and(|e| e == "json");
            if is_json
                && !std::fs::read_to_string(&path)
                    .expect("scene")
                    .contains("\"duration_s\"")
            {
                v.push(path);
            }
        }
    }
    v.sort();
    v
}

fn by_name(v: &serde_json::Value) -> BTreeMap<String, f64> {
    v.as_object()
        .expect("a map by DOF name")
        .iter()
        .map(|(k, x)| (k.clone(), x.as_f64().expect("a number")))
        .collect()
}

fn assert_close(what: &str, a: &BTreeMap<String, f64>, b: &BTreeMap<String, f64>, tol: f64) {
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{what}: other DOF"
    );
    for (k, x) in a {
        let y = b[k];
        assert!((x - y).abs() <= tol, "{what}: {k} {x} against {y}");
    }
}

/// Whether `MANNEQUIN_SKIP_GPU=1` asks to skip the rendering face when there is no adapter.
fn skip_gpu() -> bool {
    std::env::var("MANNEQUIN_SKIP_GPU").is_ok_and(|v| v == "1")
}

#[test]
fn solve_render_and_the_session_give_one_posture_per_scene() {
    let dir = std::env::temp_dir().join(format!("mannequin-one-engine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scenes = shipped_scenes();
    assert!(scenes.len() >= 9, "{scenes:?}");
    for path in &scenes {
        let p = path.to_str().expect("utf-8 path");
        // The command line.
        let out = mannequin(&["solve", p, "--json"]);
        assert!(
            out.status.success(),
            "{p}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let solved: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let cli_q = by_name(&solved["posture"]);
        let mut cli_tau = by_name(&solved["static_torques_nm"]);
        cli_tau.extend(by_name(&solved["static_forces_n"]));
        // The engine, in process.
        let scene = stage::Scene::load(path).expect("scene");
        let mut session = stage::Session::headless(&scene).expect("session");
        session.solve_cold().expect("solve");
        let names = &session.model.dof_names;
        let q: BTreeMap<String, f64> = names.iter().cloned().zip(session.q.clone()).collect();
        let tau: BTreeMap<String, f64> = names
            .iter()
            .cloned()
            .zip(session.analyses.torques.clone())
            .collect();
        assert_close(&format!("{p}: posture, solve vs session"), &cli_q, &q, 1e-9);
        assert_close(
            &format!("{p}: torques, solve vs session"),
            &cli_tau,
            &tau,
            1e-6,
        );
        // The renderer: the posture it drew.
        let png = dir.join("frame.png");
        let out = mannequin(&[
            "render",
            p,
            "--png",
            png.to_str().expect("utf-8"),
            "--width",
            "64",
            "--height",
            "48",
            "--json",
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() && stderr.contains("no wgpu adapter") && skip_gpu() {
            eprintln!("{p}: render SKIPPED (MANNEQUIN_SKIP_GPU=1): {stderr}");
            continue;
        }
        assert!(out.status.success(), "{p}: {stderr}");
        let drawn: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        assert_close(
            &format!("{p}: posture, render vs session"),
            &by_name(&drawn["posture"]),
            &q,
            1e-9,
        );
        assert_close(
            &format!("{p}: torques, render vs session"),
            &by_name(&drawn["static_torques"]),
            &tau,
            1e-6,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_floor_carries_a_body_standing_on_its_pinned_heels() {
    // The command line's report: per-contact support forces, the root's forces at zero.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/hold-9kg.json");
    let out = mannequin(&["solve", scene.to_str().expect("utf-8"), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["torques"], "supported");
    let weight = -v["weight_and_loads_n"][2].as_f64().expect("weight");
    assert!(weight > 80.0 * 9.81, "{weight} N");
    let supports = v["supports"].as_array().expect("supports");
    let total: f64 = supports
        .iter()
        .map(|s| s["force_n"][2].as_f64().expect("force"))
        .sum();
    assert!(
        (total - weight).abs() < 1e-6 * weight,
        "{total} N of {weight} N"
    );
    for (name, f) in v["static_forces_n"].as_object().expect("root forces") {
        assert!(f.as_f64().expect("N").abs() < 1e-6 * weight, "{name}: {f}");
    }
    for name in ["pelvis_rz", "pelvis_ry", "pelvis_rx"] {
        let t = v["static_torques_nm"][name].as_f64().expect("N m");
        assert!(t.abs() < 1e-6 * weight, "{name}: {t}");
    }
}
