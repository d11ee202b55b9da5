//! `mannequin model`: the model summary, and clear errors on bad input.

use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

#[test]
fn model_json_summary() {
    let out = mannequin(&["model", "--preset", "P95M", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(v["dof"].as_u64().expect("dof") >= 100);
    assert_eq!(v["hand_dof"], 50);
    assert!(v["spheres"].as_u64().expect("spheres") >= 30);
    assert!((v["total_mass_kg"].as_f64().expect("mass") - 110.7).abs() < 1e-9);
    assert!((v["stature_m"].as_f64().expect("stature") - 1.870).abs() < 1e-9);
}

#[test]
fn custom_body_and_bad_input() {
    let out = mannequin(&[
        "model",
        "--stature",
        "1.62",
        "--mass",
        "58",
        "--sex",
        "F",
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!((v["stature_m"].as_f64().expect("stature") - 1.62).abs() < 1e-9);
    for bad in [
        vec!["model", "--preset", "P42X"],
        vec!["model", "--stature", "NaN", "--mass", "70", "--sex", "M"],
        vec!["model", "--stature", "1.7", "--mass=-4", "--sex", "M"],
        vec!["model", "--stature", "1.7", "--mass", "70", "--sex", "X"],
        vec!["model", "--preset", "P50M", "--hand-length", "0"],
    ] {
        let out = mannequin(&bad);
        assert!(!out.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("error"), "{bad:?}: {err}");
    }
}
