//! `mannequin stress`: force-extension curves of a NURBS muscle solid from the CLI (CSV,
//! PNG, JSON), and clear errors with a non-zero exit for bad input.

use std::process::Command;

fn mannequin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mannequin"))
        .args(args)
        .output()
        .expect("run")
}

#[test]
fn stress_curves_csv_png_json() {
    let dir = std::env::temp_dir().join(format!("mannequin-stress-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("curve.csv");
    let png = dir.join("curve.png");
    let out = mannequin(&[
        "stress",
        "--muscle",
        "biceps_long",
        "--activation",
        "1",
        "--stretch",
        "0.9:1.2:4",
        "--mesh",
        "1x6",
        "--csv",
        csv.to_str().expect("utf-8 path"),
        "--png",
        png.to_str().expect("utf-8 path"),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let pts = v["points"].as_array().expect("points");
    assert_eq!(pts.len(), 4);
    for p in pts {
        assert_eq!(p["converged"], true);
        let (a, q) = (
            p["active_force_n"].as_f64().expect("active"),
            p["passive_force_n"].as_f64().expect("passive"),
        );
        assert!(a > q, "{p}");
        assert!(p["active_max_fibre_stress_pa"].as_f64().expect("stress") > 0.0);
    }
    let text = std::fs::read_to_string(&csv).expect("csv");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5);
    assert!(lines[0].starts_with("stretch,length_m,passive_force_n,active_force_n"));
    let img = image::open(&png).expect("png decodes");
    assert_eq!((img.width(), img.height()), (900, 600));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stress_bad_input_is_a_clear_error() {
    for (args, needle) in [
        (vec!["stress", "--muscle", "deltoid_x"], "unknown muscle"),
        (
            vec![
                "stress",
                "--muscle",
                "biceps_long",
                "--stretch",
                "1.2:0.9:3",
            ],
            "FROM < TO",
        ),
        (
            vec!["stress", "--muscle", "biceps_long", "--stretch", "0.9:1.1"],
            "FROM:TO:STEPS",
        ),
        (
            vec![
                "stress",
                "--muscle",
                "biceps_long",
                "--stretch",
                "0.9:1.1:1",
            ],
            "STEPS",
        ),
        (
            vec!["stress", "--muscle", "biceps_long", "--activation", "1.5"],
            "activation",
        ),
        (
            vec!["stress", "--muscle", "biceps_long", "--mesh", "0x4"],
            "mesh",
        ),
        (
            vec!["stress", "--muscle", "biceps_long", "--quadrature", "gauss"],
            "--quadrature",
        ),
        (
            vec!["stress", "--muscle", "biceps_long", "--volumetric", "mixed"],
            "--volumetric",
        ),
        (
            // One span across: the reduced rule is refused.
            vec![
                "stress",
                "--muscle",
                "biceps_long",
                "--quadrature",
                "reduced",
            ],
            "two knot spans",
        ),
    ] {
        let out = mannequin(&args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// The active forces of `stress --activation 0.5 --stretch 1.0:1.1:2 --json` with the extra
/// options `extra`, each point checked converged.
fn active_forces_at_half_activation(extra: &[&str]) -> Vec<f64> {
    let mut args = vec![
        "stress",
        "--muscle",
        "biceps_long",
        "--activation",
        "0.5",
        "--stretch",
        "1.0:1.1:2",
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = mannequin(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    v["points"]
        .as_array()
        .expect("points")
        .iter()
        .map(|p| {
            assert_eq!(p["converged"], true, "{p}");
            p["active_force_n"].as_f64().expect("force")
        })
        .collect()
}

#[test]
fn stress_with_the_reduced_rule_matches_the_full_one() {
    let run =
        |rule: &str| active_forces_at_half_activation(&["--mesh", "2x8", "--quadrature", rule]);
    let (full, reduced) = (run("full"), run("reduced"));
    for (f, r) in full.iter().zip(&reduced) {
        assert!(
            (f - r).abs() < 0.02 * f,
            "full {full:?} N, reduced {reduced:?} N"
        );
    }
}

#[test]
fn stress_with_the_pointwise_penalty_matches_the_mean_dilatation() {
    // The two volumetric terms on a 4 x 4 x 26 solid, reduced rule: the same forces within
    // 1 % at rest length and at 110 %, activated to 50 % (the pointwise penalty's solves
    // start from the fibre-bundle prediction where continuation from rest fails).
    let run = |volumetric: &str| {
        active_forces_at_half_activation(&[
            "--mesh",
            "2x24",
            "--quadrature",
            "reduced",
            "--volumetric",
            volumetric,
        ])
    };
    let (md, pw) = (run("mean-dilatation"), run("pointwise"));
    assert_eq!(md.len(), 2);
    for (m, p) in md.iter().zip(&pw) {
        assert!(
            (m - p).abs() < 0.01 * m,
            "mean dilatation {md:?} N, pointwise {pw:?} N"
        );
    }
}
