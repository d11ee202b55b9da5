//! `mannequin motion`: the paper's 9 kg example in, the report, torque CSV and plot out;
//! progress lines on stderr; bad input is a clear error and leaves earlier files intact.

use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

#[test]
fn motion_writes_report_csv_and_plot() {
    let scene = format!("{}/assets/scenes/lift-9kg.json", env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("mannequin-motion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let csv = dir.join("torques.csv");
    let png = dir.join("torques.png");
    let out = mannequin(&[
        "motion",
        &scene,
        "--json",
        "--csv",
        csv.to_str().expect("utf8"),
        "--png",
        png.to_str().expect("utf8"),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // Progress: a line every tenth iteration when stderr is not a terminal.
    assert!(
        stderr
            .lines()
            .filter(|l| l.starts_with("iter ") && l.contains(" objective "))
            .count()
            >= 3
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "Converged");
    assert!(v["max_violation"].as_f64().expect("violation") < 1e-6);
    assert!(v["max_torque_ratio"].as_f64().expect("ratio") <= 1.0);
    // Self-collision is on by default: no sphere pair interpenetrates.
    assert!(v["min_clearance_m"].as_f64().expect("clearance") >= 0.0);
    assert!(v["collision_pairs"].as_u64().expect("pairs") > 0);
    let e = v["energy_j"].as_f64().expect("energy");
    assert!(e > v["energy"]["basal_j"].as_f64().expect("basal"));
    assert_eq!(v["grid_points"], 51);
    // Each torque limit says where it comes from: the elbow's from population strength, the
    // spine's nominal; the heat coefficient says it has no published value.
    let limits = &v["torque_limits"];
    assert!(
        limits["r_elbow_flexion"]["source"]
            .as_str()
            .expect("source")
            .starts_with("Lategan & Kruger 2003")
    );
    assert!(
        limits["l4l5_flexion"]["source"]
            .as_str()
            .expect("source")
            .starts_with("nominal")
    );
    assert!(
        limits["r_elbow_flexion"]["upper_nm"]
            .as_f64()
            .expect("upper")
            > 0.0
    );
    assert_eq!(v["heat_rate"]["w_per_nm"], 0.0);
    assert!(
        v["heat_rate"]["source"]
            .as_str()
            .expect("source")
            .starts_with("no published value")
    );
    // CSV: a header with time and the 21 joints, one row per grid point.
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), 22);
    assert_eq!(header[0], "time_s");
    assert_eq!(header[1], "l4l5_flexion");
    assert_eq!(header[21], "r_wrist_radial_deviation");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 51);
    let first: Vec<f64> = rows[0]
        .split(',')
        .map(|s| s.parse().expect("number"))
        .collect();
    let t0 = v["initial_torques_nm"]["l4l5_lateral_bending"]
        .as_f64()
        .expect("torque");
    assert!((first[2] - t0).abs() < 1e-5);
    let last_t: f64 = rows[50].split(',').next().expect("t").parse().expect("t");
    assert!((last_t - 2.0).abs() < 1e-9);
    // The plot is a PNG.
    let bytes = std::fs::read(&png).expect("png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // A failing run (missing scene) leaves both files untouched.
    let before = std::fs::read(&csv).expect("read");
    let bad = mannequin(&[
        "motion",
        "/nonexistent/lift.json",
        "--csv",
        csv.to_str().expect("utf8"),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("cannot read motion scene"));
    assert_eq!(std::fs::read(&csv).expect("read"), before);
    let _ = std::fs::remove_dir_all(&dir);
}
