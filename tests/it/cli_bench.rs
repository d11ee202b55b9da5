//! `mannequin bench export-nlp`: a scene's compiled problem and random scenes are written with
//! the schema's fields, every number finite, and our values at our posture.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn mannequin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mannequin-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8")
}

/// Every leaf of `v` that is a null (a number that was not finite), by path.
fn nulls(v: &Value, at: &str, out: &mut Vec<String>) {
    match v {
        Value::Null => out.push(at.to_owned()),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| nulls(x, &format!("{at}[{i}]"), out)),
        Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| nulls(x, &format!("{at}.{k}"), out)),
        _ => {}
    }
}

/// The fields of the export schema, their shapes, and our values at our posture.
fn check_export(path: &Path) -> Value {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json");
    let mut bad = Vec::new();
    nulls(&v, "export", &mut bad);
    assert!(bad.is_empty(), "{}: nulls at {bad:?}", path.display());
    let n = v["n"].as_u64().expect("n") as usize;
    for key in [
        "parents",
        "kinds",
        "lower",
        "upper",
        "bound_lower",
        "bound_upper",
        "neutral",
        "dof_weights",
        "variable",
        "frozen",
        "mass_kg",
        "com_in_joint",
        "q0",
    ] {
        assert_eq!(v[key].as_array().map(Vec::len), Some(n), "{key}");
    }
    for key in [
        "joint_displacement",
        "discomfort",
        "potential_energy",
        "vision",
        "head_tilt",
    ] {
        assert!(v["weights"][key].is_f64(), "weights.{key}");
    }
    assert!(v["potential_energy"]["scale"].as_f64().expect("a number") > 0.0);
    assert!(v["spheres"].as_array().is_some_and(|a| !a.is_empty()));
    let constraints = v["constraints"].as_array().expect("constraints");
    assert!(!constraints.is_empty());
    let ours = &v["ours"];
    assert_eq!(ours["q"].as_array().map(Vec::len), Some(n));
    assert!(ours["iterations"].as_u64().is_some());
    assert!(ours["solve_secs_median"].as_f64().expect("a number") > 0.0);
    let ev = &ours["evaluated"];
    assert!(
        (ev["objective"].as_f64().expect("a number")
            - ours["objective"].as_f64().expect("a number"))
        .abs()
            < 1e-12,
        "the exported objective is the one at our posture"
    );
    assert_eq!(
        ev["c_eq"].as_array().map(Vec::len),
        v["eq_rows"].as_array().map(Vec::len)
    );
    assert_eq!(
        ev["c_ineq"].as_array().map(Vec::len),
        v["ineq_rows"].as_array().map(Vec::len)
    );
    // The variables are DOF the bounds leave free; frozen DOF are never variables.
    for i in 0..n {
        if v["frozen"][i].as_bool().expect("a bool") {
            assert!(
                !v["variable"][i].as_bool().expect("a bool"),
                "frozen DOF {i} is a variable"
            );
        }
    }
    v
}

#[test]
fn export_nlp_of_a_scene_holds_its_compiled_problem_and_our_solution() {
    let dir = temp_dir("bench-scene");
    let out = dir.join("reach.json");
    let scene = format!(
        "{}/assets/scenes/reach-one-hand.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let o = mannequin(&[
        "bench",
        "export-nlp",
        "--scene",
        &scene,
        "--out",
        s(&out),
        "--runs",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = check_export(&out);
    // The hand target, the two heel pins and the standing feet's rows.
    let kinds: Vec<&str> = v["constraints"]
        .as_array()
        .expect("constraints")
        .iter()
        .map(|c| c["kind"].as_str().expect("a string"))
        .collect();
    assert!(
        kinds.iter().filter(|k| **k == "target").count() >= 3,
        "{kinds:?}"
    );
    assert!(kinds.contains(&"plane"), "{kinds:?}");
    assert!(
        v["balance"]["hull"]
            .as_array()
            .is_some_and(|h| h.len() >= 3)
    );
    assert_eq!(v["ours"]["status"], "Converged");
    assert_eq!(v["source"]["kind"], "scene");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn export_nlp_random_writes_reproducible_scenes_of_the_shipped_kinds() {
    let dir = temp_dir("bench-random");
    let run = |sub: &str| {
        let d = dir.join(sub);
        let o = mannequin(&[
            "bench",
            "export-nlp",
            "--random",
            "3",
            "--seed",
            "7",
            "--out-dir",
            s(&d),
            "--runs",
            "1",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        d
    };
    let a = run("a");
    for k in 1..=3 {
        let v = check_export(&a.join(format!("P{k:04}.json")));
        assert_eq!(v["source"]["kind"], "random");
        assert!(
            v["scene"]["targets"]
                .as_array()
                .is_some_and(|t| t.len() >= 3)
        );
        assert!(v["unsupported"].as_array().is_some_and(|u| u.is_empty()));
    }
    // The same seed gives the same scenes.
    let b = run("b");
    let scene = |d: &Path| {
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("P0002.json")).expect("read"))
                .expect("json");
        v["scene"].clone()
    };
    assert_eq!(scene(&a), scene(&b));
    std::fs::remove_dir_all(&dir).ok();
}
