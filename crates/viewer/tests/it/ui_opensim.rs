//! The OpenSim tab driven as a user drives it: a `.osim` dropped onto the window opens beside
//! the mannequin, above the floor; its elbow slider bends the drawn forearm and changes the
//! torques and activations; a coordinates file dropped next plays, and the pose follows the
//! motion's rows.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::common;
use crate::common::Dropped;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use viewer::app::Tab;
use viewer::egui;
use viewer::{AppOptions, MannequinApp};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/opensim")
        .join(name)
}

fn drop_file(h: &mut Harness<'static, MannequinApp>, path: PathBuf) {
    h.input_mut().dropped_files.push(Arc::new(Dropped(path)));
    h.run_steps(3);
}

#[test]
fn an_opensim_model_opens_poses_and_plays_its_motion() {
    let test = "an_opensim_model_opens_poses_and_plays_its_motion";
    let Some(mut h) =
        common::app_harness_sized(test, AppOptions::default(), egui::Vec2::new(1280.0, 1000.0))
    else {
        return;
    };
    h.run_steps(2);
    drop_file(&mut h, data("arm26.osim"));
    assert_eq!(h.state().tab(), Tab::OpenSim);
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    let drawn = h.state().overlays().opensim.clone().expect("drawn");
    assert_eq!(drawn.muscles.len(), 6);
    assert!(!drawn.bones.is_empty() && !drawn.wrap_lines.is_empty());
    assert_eq!(drawn.markers.len(), 3);
    let lowest = drawn.lowest().expect("points");
    assert!(lowest >= 0.0, "below the floor: {lowest}");
    // Beside the mannequin: a metre to its right.
    let (centre, _) = drawn.bounds().expect("bounds");
    assert!(centre.y < -0.8, "{centre}");
    let img = h.render().expect("render");
    common::save_shot(test, &img, "mannequin_kittest_opensim.png");

    // The elbow slider (degrees) bends the forearm: the wrist marker moves forward and up.
    let wrist_before = drawn.markers[2];
    let elbow_torque_before = h.state().opensim().pose().expect("pose").torques()[1];
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "r_elbow_flex")
        .set_value_accesskit(90.0);
    h.run_steps(2);
    let pose = h.state().opensim().pose().expect("pose");
    assert!(
        (pose.q()[1] - 90f64.to_radians()).abs() < 1e-9,
        "{:?}",
        pose.q()
    );
    let drawn = h.state().overlays().opensim.clone().expect("drawn");
    let wrist = drawn.markers[2];
    assert!(wrist.z > wrist_before.z + 0.15, "{wrist_before} -> {wrist}");
    // Gravity on the flexed forearm: a larger elbow torque, carried by the flexors.
    let tau = pose.torques()[1];
    assert!(
        tau.abs() > elbow_torque_before.abs() + 1.0,
        "{elbow_torque_before} -> {tau}"
    );
    assert!(pose.feasible());
    let a = pose.activations();
    let doc = &pose.model().document;
    let active = |name: &str| {
        a[doc
            .muscles
            .iter()
            .position(|m| m.name == name)
            .expect("muscle")]
    };
    // The elbow flexors hold it (the triceps heads may co-contract for the shoulder).
    let flexors = ["BIClong", "BICshort", "BRA"].map(active);
    let strongest = flexors.iter().copied().fold(0.0, f64::max);
    assert!(strongest > 0.01, "flexors {flexors:?}");
    for head in ["TRIlat", "TRImed"] {
        assert!(
            active(head) < strongest,
            "{head} {} vs flexors {flexors:?}",
            active(head)
        );
    }
    assert!(
        drawn.muscles.iter().any(|m| m.2 > 0.01),
        "activations drawn"
    );

    // The motion: its rows played, the pose following them.
    drop_file(&mut h, data("arm26_InverseKinematics.mot"));
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    let pose = h.state().opensim().pose().expect("pose");
    // The first row at or before the file's start (the processing resamples onto a uniform
    // grid of the file's mean step).
    let t0 = pose.time().expect("a motion row");
    assert!(t0.abs() < 1e-6, "{t0}");
    let first = pose.q().to_vec();
    // Static optimization over the motion runs on a worker thread; its activations are
    // plotted and saved as OpenSim's storage files.
    let started = std::time::Instant::now();
    while h.state().opensim().analysing() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    let run = h
        .state()
        .opensim()
        .motion_run()
        .expect("the analysis finished");
    assert!(
        run.result.times.len() > 100,
        "{} rows",
        run.result.times.len()
    );
    assert!(run.result.infeasible_rows.is_empty());
    let rows = run.result.times.len();
    let dir = std::env::temp_dir().join(format!("mannequin-ui-opensim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    h.state_mut().save_osim_storages(&dir.join("arm26.sto"));
    let activations = dir.join("arm26_StaticOptimization_activation.sto");
    let text = std::fs::read_to_string(&activations).expect("written");
    let body = text
        .split("endheader")
        .nth(1)
        .expect("an OpenSim storage header");
    let mut lines = body.lines().filter(|l| !l.trim().is_empty());
    let labels = lines.next().expect("labels");
    assert!(
        labels.starts_with("time") && labels.contains("BRA"),
        "{labels}"
    );
    assert_eq!(lines.count(), rows);
    h.get_by_label("Play").click_accesskit();
    std::thread::sleep(std::time::Duration::from_millis(120));
    h.run_steps(3);
    std::thread::sleep(std::time::Duration::from_millis(120));
    h.run_steps(3);
    let pose = h.state().opensim().pose().expect("pose");
    let t = pose.time().expect("a motion row");
    assert!(t > 0.05, "played to {t}");
    assert_ne!(pose.q(), &first[..]);
}
