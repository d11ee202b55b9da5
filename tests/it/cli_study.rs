//! `mannequin study` end to end: every case in the CSV in case order whatever the thread
//! count, the summary counts the CSV's rows, the plot is a PNG, and a bad spec is an error
//! that writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mannequin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run mannequin")
}

/// A fresh scratch folder for test `test`.
fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mannequin-cli-study-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// A small study of the shipped workstation: 6 bodies at 2 x 2 design points.
fn small_spec(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = serde_json::json!({
        "scene": root.join("examples/workstation/scene.json"),
        "population": { "bodies": 6, "seed": 11 },
        "design": [
            { "name": "shelf_height_m", "values": [1.4, 2.1],
              "set": [ { "pointer": "/targets/0/target/2", "offset": 0.05 },
                       { "pointer": "/obstacles/1/center/2", "offset": -0.015 } ] },
            { "name": "shelf_depth_m", "values": [0.45, 0.60],
              "set": [ { "pointer": "/targets/0/target/0" },
                       { "pointer": "/obstacles/1/center/0", "offset": 0.17 } ] }
        ]
    });
    let p = dir.join("spec.json");
    std::fs::write(&p, text.to_string()).expect("write spec");
    p
}

#[test]
fn a_study_writes_every_case_in_order_whatever_the_threads() {
    let dir = scratch("order");
    let spec = small_spec(&dir);
    let (csv1, csv2, png) = (
        dir.join("one.csv"),
        dir.join("two.csv"),
        dir.join("acc.png"),
    );
    let spec = spec.to_str().unwrap();
    let out = mannequin(&[
        "study",
        spec,
        "--csv",
        csv1.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = mannequin(&[
        "study",
        spec,
        "--csv",
        csv2.to_str().unwrap(),
        "--threads",
        "3",
        "--plot",
        png.to_str().unwrap(),
        "--json",
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (a, b) = (
        std::fs::read_to_string(&csv1).unwrap(),
        std::fs::read_to_string(&csv2).unwrap(),
    );
    assert_eq!(a, b, "the table does not depend on the thread count");
    let lines: Vec<&str> = a.lines().collect();
    assert_eq!(lines.len(), 1 + 24, "a header and 2 x 2 x 6 cases");
    let head: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).expect(name);
    let (case, status, acc, residual) = (
        col("case"),
        col("status"),
        col("accommodated"),
        col("reach_residual_m"),
    );
    let mut accommodated = 0;
    for (i, l) in lines[1..].iter().enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), head.len(), "{l}");
        assert_eq!(f[case], i.to_string(), "rows are in case order");
        assert!(!l.contains("null") && !l.contains("NaN"), "{l}");
        if f[status] == "Converged" {
            let r: f64 = f[residual].parse().unwrap();
            assert!(r < 1e-5, "a converged case reaches its target: {l}");
        }
        if f[acc] == "true" {
            accommodated += 1;
            assert_eq!(f[status], "Converged", "{l}");
        }
    }
    // The JSON summary counts the table's rows.
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json summary");
    let points = v["points"].as_array().expect("points");
    assert_eq!(points.len(), 4);
    let total: u64 = points
        .iter()
        .map(|p| p["accommodated"].as_u64().unwrap())
        .sum();
    assert_eq!(total, accommodated);
    for p in points {
        assert_eq!(p["cases"], 6);
    }
    // A shelf at 2.1 m, 60 cm deep, is out of reach of some of the six: the study tells
    // designs apart.
    let low = points[0]["accommodated"].as_u64().unwrap();
    let high_deep = points[3]["accommodated"].as_u64().unwrap();
    assert!(high_deep < low, "{v}");
    let png = std::fs::read(&png).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn a_bad_spec_is_an_error_that_writes_nothing() {
    let dir = scratch("bad");
    let spec = dir.join("bad.json");
    std::fs::write(
        &spec,
        r#"{"scene": "missing.json", "population": {"bodies": 3}, "design": []}"#,
    )
    .unwrap();
    let csv = dir.join("out.csv");
    let out = mannequin(&[
        "study",
        spec.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.json"));
    assert!(!csv.exists());
    std::fs::write(
        &spec,
        r#"{"scene": "missing.json", "population": {"bodies": 1e12}, "design": []}"#,
    )
    .unwrap();
    let out = mannequin(&[
        "study",
        spec.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!csv.exists());
}
