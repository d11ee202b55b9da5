//! `mannequin muscle --paper-example`: the founding paper's activation table from the CLI.

use std::process::Command;

#[test]
fn paper_example_json() {
    let out = Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(["muscle", "--paper-example", "--json"])
        .output()
        .expect("run");
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "Solved");
    for (name, published) in [
        ("brachialis", 0.303),
        ("brachioradialis", 0.186),
        ("biceps_long", 0.445),
        ("biceps_short", 0.384),
        ("supinator", 0.093),
        ("triceps_long", 0.0),
    ] {
        let a = v["activations"][name].as_f64().expect("activation");
        assert!((a - published).abs() <= 0.005, "{name}: {a} vs {published}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(["muscle"])
        .output()
        .expect("run");
    assert!(!bad.status.success());
}

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run")
}

#[test]
fn scene_activations_produce_the_static_torques_of_the_solved_posture() {
    let out = mannequin(&["muscle", "assets/scenes/hold-9kg.json", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_ne!(v["status"], "InvalidInput");
    // The torques the muscles must produce are the static torques `mannequin solve` reports
    // for the same scene.
    let solved = mannequin(&["solve", "assets/scenes/hold-9kg.json", "--json"]);
    assert!(solved.status.success());
    let s: serde_json::Value = serde_json::from_slice(&solved.stdout).expect("json");
    let axes = v["axes"].as_array().expect("axes");
    assert!(axes.len() >= 20, "{} axes", axes.len());
    for a in axes {
        let dof = a["dof"].as_str().expect("dof");
        let req = a["required_nm"].as_f64().expect("required");
        let st = s["static_torques_nm"][dof]
            .as_f64()
            .expect("solve's torque");
        assert!(
            (req - st).abs() < 1e-6 * (1.0 + st.abs()),
            "{dof}: {req} vs {st}"
        );
        let (prod, res) = (
            a["produced_nm"].as_f64().expect("produced"),
            a["residual_nm"].as_f64().expect("residual"),
        );
        assert!((req - prod - res).abs() < 1e-9 * (1.0 + req.abs()));
        if a["over_capacity"] == false {
            assert!(res.abs() <= 1e-3, "{dof}: residual {res} within capacity");
        }
    }
    let muscles = v["muscles"].as_array().expect("muscles");
    assert_eq!(muscles.len() % 2, 0);
    for m in muscles {
        let a = m["activation"].as_f64().expect("activation");
        assert!((0.0..=1.0).contains(&a));
        let f = m["force_n"].as_f64().expect("force");
        let fmax = m["fmax_n"].as_f64().expect("fmax");
        assert!((f - a * fmax).abs() < 1e-9 * (1.0 + fmax));
    }
    // The 9 kg held in the right hand loads the right shoulder (abduction) far more than the
    // left: the right deltoid works harder.
    let deltoid = |side: &str| -> f64 {
        muscles
            .iter()
            .filter(|m| {
                m["group"] == "deltoid_scapular"
                    && m["name"].as_str().is_some_and(|n| n.starts_with(side))
            })
            .map(|m| m["activation"].as_f64().expect("activation").powi(2))
            .sum()
    };
    assert!(
        deltoid("r_") > 2.0 * deltoid("l_"),
        "{} vs {}",
        deltoid("r_"),
        deltoid("l_")
    );
}

#[test]
fn motion_activations_per_frame_to_csv() {
    let dir = std::env::temp_dir().join(format!("mannequin-muscle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("activations.csv");
    let out = mannequin(&[
        "muscle",
        "assets/scenes/lift-9kg.json",
        "--motion",
        "--csv",
        csv.to_str().expect("path"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(&header[..2], &["time_s", "status"]);
    let n_res = header.iter().filter(|h| h.starts_with("residual_")).count();
    let n_mus = header.len() - 2 - n_res;
    // The joints the set's lines cross in the 21-DOF upper body: the right arm's 7, the right
    // clavicle's 2 (the girdle lines) and L4/L5's 3 (erector spinae and the obliques).
    assert!(
        n_mus >= 40 && n_res == 12,
        "{n_mus} muscles, {n_res} joints"
    );
    for h in [
        "r_BRA",
        "residual_r_elbow_flexion",
        "r_trap_scap_1",
        "residual_r_clavicle_elevation",
        "residual_l4l5_flexion",
    ] {
        assert!(header.contains(&h), "{h} in {header:?}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    // 2 s on the 0.04 s grid.
    assert_eq!(rows.len(), 51);
    for r in &rows {
        assert_eq!(r.len(), header.len());
        assert!(r[1] == 0.0 || r[1] == 1.0, "status {}", r[1]);
        assert!(r[2..2 + n_mus].iter().all(|a| (0.0..=1.0).contains(a)));
        if r[1] == 0.0 {
            assert!(r[2 + n_mus..].iter().all(|x| x.abs() <= 1e-3));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_muscle_input_is_an_error() {
    let missing = mannequin(&["muscle", "assets/scenes/no-such-scene.json"]);
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such-scene"));
    let csv = mannequin(&["muscle", "assets/scenes/hold-9kg.json", "--csv", "x.csv"]);
    assert!(!csv.status.success());
    assert!(String::from_utf8_lossy(&csv.stderr).contains("--motion"));
}

/// `mannequin muscle --osim`: OpenSim's arm26 static optimization from the command line,
/// its `.sto` files read back and compared with OpenSim's reference within 0.005 in
/// activation (the tolerance OpenSim's own test accepts for the deprecated class): read as
/// `Thelen2003Muscle_Deprecated` against that class's reference, and as shipped
/// (`Thelen2003Muscle`) against its own.
#[test]
fn opensim_static_optimization_writes_storage_files() {
    let dir = std::env::temp_dir().join(format!("mannequin-osim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/data/opensim/");
    let prefix = dir.join("arm26");
    let read = |p: &std::path::Path| {
        let text = std::fs::read_to_string(p).expect("sto");
        let mut lines = text.lines().skip_while(|l| *l != "endheader").skip(1);
        let labels: Vec<String> = lines
            .next()
            .expect("labels")
            .split('\t')
            .map(str::to_owned)
            .collect();
        let rows: Vec<Vec<f64>> = lines
            .map(|l| {
                l.split_whitespace()
                    .map(|v| v.parse().expect("number"))
                    .collect()
            })
            .collect();
        (labels, rows)
    };
    for (flag, reference) in [
        (
            Some("--thelen-deprecated"),
            "std_Thelen2003Muscle_Deprecated_arm26_StaticOptimization_activation.sto",
        ),
        (
            None,
            "std_Thelen2003Muscle_arm26_StaticOptimization_activation.sto",
        ),
    ] {
        let (model, motion) = (
            format!("{data}arm26.osim"),
            format!("{data}arm26_InverseKinematics.mot"),
        );
        let mut args = vec![
            "muscle",
            "--osim",
            &model,
            "--coordinates",
            &motion,
            "--from",
            "0.25",
            "--to",
            "0.75",
            "--physiology",
            "--lowpass",
            "6",
            "--sto",
            prefix.to_str().expect("utf-8 path"),
        ];
        args.extend(flag);
        let out = mannequin(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (labels, ours) = read(&dir.join("arm26_StaticOptimization_activation.sto"));
        let (ref_labels, reference) = read(std::path::Path::new(&format!("{data}{reference}")));
        assert_eq!(labels, ref_labels);
        // The rows analysed (0.25 to 0.75 s; the current class's reference has all of 0 to
        // 1 s), each matched by its time.
        assert!(ours.len() >= 60);
        for a in &ours {
            let b = reference
                .iter()
                .find(|b| (a[0] - b[0]).abs() < 1e-9)
                .unwrap_or_else(|| panic!("{flag:?}: no reference row at {}", a[0]));
            for c in 1..a.len() {
                assert!(
                    (a[c] - b[c]).abs() < 0.005,
                    "{flag:?}: {} at {}: {} vs OpenSim's {}",
                    labels[c],
                    a[0],
                    a[c],
                    b[c]
                );
            }
        }
    }
    assert!(dir.join("arm26_StaticOptimization_force.sto").exists());
    assert!(dir.join("arm26_InverseDynamics.sto").exists());
    // A model that is not one is an error naming it, exit 1.
    let bad = mannequin(&[
        "muscle",
        "--osim",
        &format!("{data}arm26_InverseKinematics.mot"),
        "--coordinates",
        &format!("{data}arm26_InverseKinematics.mot"),
    ]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("not an OpenSim model"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `muscle SCENE --physiology`: each muscle's force is its activation times its capacity at
/// the posture (at most `F_max`: a static posture's force-length factor and pennation cosine
/// are at most 1), the capacities differ from `F_max`, and the muscles still produce the
/// required torques where they can.
#[test]
fn scene_activations_with_physiology_use_the_capacities() {
    let out = mannequin(&[
        "muscle",
        "assets/scenes/hold-9kg.json",
        "--json",
        "--physiology",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_ne!(v["status"], "InvalidInput");
    let mut below = 0;
    for m in v["muscles"].as_array().expect("muscles") {
        let (a, f, fmax, cap) = (
            m["activation"].as_f64().expect("activation"),
            m["force_n"].as_f64().expect("force"),
            m["fmax_n"].as_f64().expect("fmax"),
            m["capacity_n"].as_f64().expect("capacity"),
        );
        assert!((f - a * cap).abs() <= 1e-9 * (1.0 + f.abs()));
        assert!(
            cap >= 0.0 && cap <= fmax * (1.0 + 1e-12),
            "{}: capacity {cap} above F_max {fmax}",
            m["name"]
        );
        if cap < 0.99 * fmax {
            below += 1;
        }
    }
    assert!(below > 50, "only {below} capacities below F_max");
    for a in v["axes"].as_array().expect("axes") {
        if a["over_capacity"] == false {
            assert!(
                a["residual_nm"].as_f64().expect("residual").abs() <= 1e-3,
                "{a}"
            );
        }
    }
}
