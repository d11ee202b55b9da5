//! The scene reader on any bytes: an error or a scene, never a panic, an abort or a hang; a
//! scene read writes back to text that reads to the same scene, and compiles onto its body
//! (or says why not).

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(scene) = stage::Scene::from_json(text, None) else {
        return;
    };
    let back = stage::Scene::from_json(&scene.to_json(None), None)
        .expect("a scene written back reads again");
    assert_eq!(back.problem, scene.problem);
    assert_eq!(back.objects, scene.objects);
    if let Ok(session) = stage::Session::headless(&scene) {
        let (problem, rows) = session.build_problem();
        assert_eq!(problem.constraints.len(), rows.len());
    }
});
