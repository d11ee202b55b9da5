//! Population studies: a case is the scene solved for its body by the engine's cold solve, the
//! design variables set the scene's numbers, the table does not depend on how cases are split,
//! and bad specs are errors.

use std::path::PathBuf;

use optim::scene::BodySpec;
use serde_json::json;
use stage::Session;
use stage::scene::Scene;
use stage::study::{Study, StudySpec, sample_body, summarise};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn spec(design: serde_json::Value, bodies: usize) -> StudySpec {
    let text = json!({
        "scene": root().join("assets/scenes/reach-over-table.json"),
        "population": { "bodies": bodies, "seed": 3 },
        "design": design,
    })
    .to_string();
    StudySpec::from_json(&text, None).expect("spec")
}

#[test]
fn a_case_is_the_scene_solved_for_its_body() {
    let design = json!([
        { "name": "reach_z_m", "values": [0.80, 1.20],
          "set": [ { "pointer": "/targets/0/target/2" } ] },
        { "name": "table_z_m", "values": [0.70],
          "set": [ { "pointer": "/obstacles/0/center/2" } ] }
    ]);
    let study = Study::new(spec(design, 3)).expect("study");
    assert_eq!(study.design_points(), 2);
    assert_eq!(study.cases(), 6);
    // Case 4: design point 1 (reach at 1.2 m), body 1.
    let row = study.run_case(4);
    assert_eq!((row.design_point, row.body), (1, 1));
    assert_eq!(row.design, vec![1.20, 0.70]);
    // The same by hand: the scene with the target moved and the body's measures.
    let mut scene = Scene::load(&root().join("assets/scenes/reach-over-table.json")).unwrap();
    scene.problem.targets[0].target = Some([0.50, -0.10, 1.20].into());
    let body = sample_body(&study.spec().population, 1);
    scene.problem.anthropometry = BodySpec::Custom {
        stature_m: body.stature_m,
        mass_kg: body.mass_kg,
        sex: format!("{:?}", body.sex),
        hand_length_m: Some(body.hand_length_m),
        hand_breadth_m: Some(body.hand_breadth_m),
    };
    let mut s = Session::headless(&scene).unwrap();
    let solved = s.solve_cold().unwrap();
    let r = stage::report::solve_report(&s, &solved);
    assert_eq!(row.status, r.status, "{row:?}");
    assert_eq!(row.iterations, r.iterations);
    assert_eq!(row.objective, r.objective);
    assert_eq!(row.stature_m, body.stature_m);
    let a = s.analyses.assessment.as_ref().unwrap();
    assert_eq!(row.rula_grand, a.rula.grand);
    assert_eq!(row.l4l5_compression_n, a.lumbar.compression_n);
    assert!(row.error.is_empty(), "{}", row.error);
    // Every case, twice and in another order, gives the same rows.
    let forward: Vec<_> = (0..study.cases()).map(|c| study.run_case(c)).collect();
    let mut backward: Vec<_> = (0..study.cases())
        .rev()
        .map(|c| study.run_case(c))
        .collect();
    backward.reverse();
    assert_eq!(forward, backward);
    // The accommodation counts the rows.
    let summary = summarise(&study, &forward);
    assert_eq!(summary.len(), 2);
    for p in &summary {
        assert_eq!(p.cases, 3);
        let acc = forward
            .iter()
            .filter(|r| r.design_point == p.design_point && r.accommodated)
            .count();
        assert_eq!(p.accommodated, acc);
        assert!((p.fraction - acc as f64 / 3.0).abs() < 1e-15);
    }
    for r in &forward {
        assert_eq!(
            r.accommodated,
            r.status == "Converged" && r.stands && r.max_strength_percent <= 100.0,
            "{r:?}"
        );
    }
}

#[test]
fn a_design_point_that_is_no_scene_is_rows_with_their_reason() {
    // A table 5 km up is past the scene's coordinate limit: its cases are error rows, the
    // other point's cases are solved.
    let design = json!([
        { "name": "table_z_m", "values": [0.70, 5000.0],
          "set": [ { "pointer": "/obstacles/0/center/2" } ] }
    ]);
    let study = Study::new(spec(design, 2)).expect("study");
    let rows: Vec<_> = (0..study.cases()).map(|c| study.run_case(c)).collect();
    assert!(rows[..2].iter().all(|r| r.status != "Error"), "{rows:?}");
    for r in &rows[2..] {
        assert_eq!(r.status, "Error");
        assert!(
            r.error.contains("1 km") || r.error.contains("coordinate"),
            "{}",
            r.error
        );
        assert!(!r.accommodated);
    }
    // A case past the last is a row too, not a panic.
    assert_eq!(study.run_case(99).status, "Error");
}

#[test]
fn bad_specs_are_errors() {
    let scene = root().join("assets/scenes/reach-over-table.json");
    let bad = [
        (
            json!({ "scene": scene, "population": { "bodies": 0 } }),
            "bodies",
        ),
        (
            json!({ "scene": scene, "population": { "bodies": 2, "female_fraction": 1.5 } }),
            "female_fraction",
        ),
        (
            json!({ "scene": scene, "population": { "bodies": 2, "sexes": "both" } }),
            "unknown field",
        ),
        (
            json!({ "scene": scene, "design": [ { "name": "h", "values": [], "set": [ { "pointer": "/x" } ] } ] }),
            "no values",
        ),
        (
            json!({ "scene": scene, "design": [ { "name": "h", "values": [1.0], "set": [] } ] }),
            "numbers of the scene",
        ),
        (
            json!({ "scene": scene, "design": [ { "name": "h", "values": [1.0], "set": [ { "pointer": "x" } ] } ] }),
            "JSON pointer",
        ),
        (
            json!({ "scene": scene, "design": [ { "name": "h", "range": { "from": 0, "to": 1, "steps": 100000000 }, "set": [ { "pointer": "/x" } ] } ] }),
            "steps",
        ),
        (
            json!({ "scene": scene, "accommodation": { "max_strength_percent": -1 } }),
            "max_strength_percent",
        ),
        (
            json!({ "scene": scene, "accommodation": { "max_rula": 9 } }),
            "max_rula",
        ),
        (json!({ "scene": "/no/such/scene.json" }), "cannot read"),
    ];
    for (doc, expected) in bad {
        let text = doc.to_string();
        let err = StudySpec::from_json(&text, None)
            .and_then(Study::new)
            .expect_err(&text)
            .to_string();
        assert!(err.contains(expected), "{text}: {err}");
    }
    // A pointer to something that is not a number of the scene.
    let s = spec(
        json!([ { "name": "h", "values": [1.0], "set": [ { "pointer": "/targets/0/point" } ] } ]),
        1,
    );
    let err = Study::new(s).expect_err("pointer").to_string();
    assert!(err.contains("not a number of the scene"), "{err}");
    // Duplicate keys and NaN are refused by the reader.
    assert!(StudySpec::from_json(r#"{"scene": "a.json", "scene": "b.json"}"#, None).is_err());
    assert!(
        StudySpec::from_json(
            r#"{"scene": "a.json", "population": {"bodies": NaN}}"#,
            None
        )
        .is_err()
    );
}

#[test]
fn a_resolved_spec_carries_its_scene_and_gives_the_same_rows() {
    let design = json!([
        { "name": "reach_x_m", "values": [0.45, 0.6],
          "set": [ { "pointer": "/targets/0/target/0" } ] }
    ]);
    let s = spec(design, 2);
    let resolved = s.resolved().unwrap();
    let text = serde_json::to_string(&resolved).unwrap();
    assert!(!text.contains("reach-over-table.json"), "{text}");
    let a = Study::new(s).unwrap();
    let b = Study::new(StudySpec::from_json(&text, None).unwrap()).unwrap();
    for c in 0..a.cases() {
        assert_eq!(a.run_case(c), b.run_case(c));
    }
}
