//! egui_kittest drives the app as a desktop user would: playback runs through the whole
//! motion, undo takes back an added hot point and a solver toggle, the title carries the file
//! name and the unsaved mark, Save asks before replacing a file the project ships, a scene
//! dropped onto the window opens, the plots' axes carry numbers, and the status bar shows the
//! frame time.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::common;
use crate::common::Dropped;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use viewer::app::motion::PredictedMotion;
use viewer::egui;
use viewer::{AppOptions, MannequinApp};

fn harness_with(test: &str, options: AppOptions) -> Option<Harness<'static, MannequinApp>> {
    common::app_harness_sized(test, options, egui::Vec2::new(1280.0, 900.0))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scratch folder of this test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mannequin-ui-files-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// A synthetic motion: the right shoulder flexes from 0 to 1.2 rad over 1.2 s.
fn lifted_arm_motion(app: &MannequinApp) -> PredictedMotion {
    let w = app.world();
    let name = w
        .model
        .dof_names
        .iter()
        .find(|n| n.contains("r_shoulder") && n.contains("flex"))
        .expect("right shoulder flexion")
        .clone();
    let times: Vec<f64> = (0..=24).map(|k| k as f64 * 0.05).collect();
    let values: Vec<f64> = times.to_vec();
    let clip = stage::export::MotionClip::from_named(
        &w.model,
        &w.model.zero_posture(),
        std::slice::from_ref(&name),
        &times,
        &values,
    )
    .expect("clip");
    PredictedMotion {
        source: PathBuf::from("synthetic"),
        body: w.body.clone(),
        clip,
        status: "Converged".into(),
        iterations: 0,
        energy_j: 0.0,
        max_violation: 0.0,
        secs: 0.0,
        load: None,
        objective: 0.0,
        kind: viewer::app::motion::SolveKind::Cold,
        path: Vec::new(),
    }
}

#[test]
fn playback_advances_through_the_whole_motion() {
    let test = "playback_advances_through_the_whole_motion";
    let Some(mut h) = harness_with(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(2);
    let motion = lifted_arm_motion(h.state());
    let duration = motion.clip.duration_s();
    {
        let m = h.state_mut().motion_mut();
        m.motion = Some(motion);
        m.time_s = 0.0;
        m.playing = false;
    }
    h.run_steps(2);
    h.get_by_label("Play").click_accesskit();
    h.step();
    assert!(h.state_mut().motion_mut().playing, "Play starts playback");
    let mut last = 0.0;
    let t0 = std::time::Instant::now();
    let mut frames = 0;
    while h.state_mut().motion_mut().playing && t0.elapsed().as_secs() < 60 {
        h.step();
        frames += 1;
        let t = h.state_mut().motion_mut().time_s;
        assert!(t >= last, "the time went back from {last} to {t}");
        last = t;
        std::thread::sleep(std::time::Duration::from_millis(15));
    }
    eprintln!("{test}: {frames} frames, reached {last:.3} s of {duration:.3} s");
    assert!(frames > 5, "playback stopped itself after {frames} frames");
    assert!(
        (last - duration).abs() < 1e-9,
        "playback stopped at {last} s of {duration} s"
    );
    // Space plays it again from the start.
    h.key_press(egui::Key::Space);
    h.step();
    assert!(h.state_mut().motion_mut().playing);
    assert!(h.state_mut().motion_mut().time_s < duration);
}

#[test]
fn undo_takes_back_an_added_hot_point_and_a_solver_toggle() {
    let test = "undo_takes_back_an_added_hot_point_and_a_solver_toggle";
    let Some(mut h) = harness_with(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(3);
    // A click on the chest adds a hot point there.
    let n0 = h.state().world().hot_points.len();
    let w = h.state().world();
    let sternum = &w.model.points[w.model.point_index("sternum").expect("sternum")];
    let at = (w.data.world_from_joint[sternum.joint].transform_point3(sternum.point_in_joint)
        - glam::DVec3::new(0.0, 0.0, 0.06))
    .as_vec3();
    let p = h.state().to_screen(at).expect("chest on screen");
    h.hover_at(p);
    h.step();
    h.drag_at(p);
    h.step();
    h.drop_at(p);
    h.run_steps(3);
    let n1 = h.state().world().hot_points.len();
    assert_eq!(n1, n0 + 1, "a click on the chest adds one hot point");
    let label = h.state().world().hot_points[n0].label.clone();
    assert!(label.contains("point 1"), "{label}");
    assert!(
        !label.contains('_'),
        "a person's name, not a technical one: {label}"
    );
    assert!(
        h.state().window_title().contains('*'),
        "an edit marks the scene unsaved"
    );
    assert!(h.state_mut().undo());
    h.run_steps(2);
    assert_eq!(
        h.state().world().hot_points.len(),
        n0,
        "undo removed the point"
    );

    // A solver toggle is an undo step too.
    let before = h.state().world().settings.options.self_collision;
    h.get_by_label("self-collision").click();
    h.run_steps(2);
    assert_ne!(h.state().world().settings.options.self_collision, before);
    assert!(h.state_mut().undo());
    h.run_steps(2);
    assert_eq!(h.state().world().settings.options.self_collision, before);
}

#[test]
fn the_title_names_the_file_and_marks_unsaved_changes() {
    let test = "the_title_names_the_file_and_marks_unsaved_changes";
    let Some(mut h) = harness_with(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(2);
    assert_eq!(h.state().window_title(), "Untitled - mannequin");
    assert!(
        h.state().scene_path().is_none(),
        "the default scene starts untitled"
    );
    // Pin all: an edit.
    h.get_by_label("Pin all here").click();
    h.run_steps(2);
    assert_eq!(h.state().window_title(), "Untitled* - mannequin");
    // Save on an untitled scene asks for a name: the dialog opens; name it and save.
    let d = scratch("title");
    h.state_mut().save();
    h.run_steps(2);
    {
        let dialog = h.state_mut().file_dialog_mut().expect("Save as dialog");
        assert_eq!(
            dialog.purpose(),
            viewer::app::file_dialog::Purpose::SaveSceneAs
        );
        *dialog.name_mut() = d.join("mine").display().to_string();
    }
    h.run_steps(1);
    h.get_by_label("Save").click();
    h.run_steps(3);
    let saved = d.join("mine.json");
    assert!(saved.is_file(), "{} written", saved.display());
    assert_eq!(h.state().window_title(), "mine.json - mannequin");
    assert_eq!(h.state().recent_files().first(), Some(&saved));
    // The window's title follows: the viewport command was sent.
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn save_asks_before_replacing_a_shipped_file() {
    let test = "save_asks_before_replacing_a_shipped_file";
    let shipped = repo().join("assets/scenes/reach-over-table.json");
    let bytes = std::fs::read(&shipped).expect("shipped scene");
    let options = AppOptions::default().with_scene_file(shipped.clone());
    let Some(mut h) = harness_with(test, options) else {
        return;
    };
    h.run_steps(2);
    assert_eq!(
        h.state().window_title(),
        "reach-over-table.json - mannequin"
    );
    h.get_by_label("Pin all here").click();
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(2);
    assert!(
        h.state().asks_before_replacing(),
        "Save on a shipped file asks first"
    );
    h.get_by_label_contains("example that ships with mannequin");
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert!(!h.state().asks_before_replacing());
    assert_eq!(
        std::fs::read(&shipped).expect("still there"),
        bytes,
        "not replaced"
    );
    assert!(h.state().window_title().contains('*'), "still unsaved");
}

#[test]
fn a_scene_dropped_onto_the_window_opens() {
    let test = "a_scene_dropped_onto_the_window_opens";
    let Some(mut h) = harness_with(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(2);
    let scene = repo().join("assets/scenes/elbow-on-armrest.json");
    h.input_mut()
        .dropped_files
        .push(Arc::new(Dropped(scene.clone())));
    h.run_steps(3);
    assert_eq!(h.state().scene_path(), Some(scene.as_path()));
    assert_eq!(
        h.state().window_title(),
        "elbow-on-armrest.json - mannequin"
    );
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    // A file of another kind is a message, not a crash.
    h.input_mut()
        .dropped_files
        .push(Arc::new(Dropped(PathBuf::from("/nonexistent/notes.txt"))));
    h.run_steps(2);
    assert!(
        h.state().messages().iter().any(|m| m.contains("notes.txt")),
        "{:?}",
        h.state().messages()
    );
}

/// The texts the last frame painted.
fn painted_texts(h: &Harness<'static, MannequinApp>) -> Vec<String> {
    let mut out = Vec::new();
    for clipped in &h.output().shapes {
        collect_texts(&clipped.shape, &mut out);
    }
    out
}

fn collect_texts(shape: &egui::Shape, out: &mut Vec<String>) {
    match shape {
        egui::Shape::Text(t) => out.push(t.galley.text().to_owned()),
        egui::Shape::Vec(v) => v.iter().for_each(|s| collect_texts(s, out)),
        _ => {}
    }
}

#[test]
fn the_torque_plot_axes_carry_numbers_and_the_status_bar_the_frame_time() {
    let test = "the_torque_plot_axes_carry_numbers_and_the_status_bar_the_frame_time";
    // The test window's default size (1100 x 700): a short plot, where egui_plot's own grid
    // labelled only 0 for a range of +-60 N m.
    let Some(mut h) = common::app_harness(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(2);
    let motion = lifted_arm_motion(h.state());
    let n = motion.clip.times_s.len();
    let mut motion = motion;
    // Torques from -60 to 60 N m: the y axis needs marks on both sides of zero.
    motion.clip.torques_nm = (0..n)
        .map(|k| -60.0 + 120.0 * k as f64 / (n - 1) as f64)
        .collect();
    h.state_mut().motion_mut().motion = Some(motion);
    h.run_steps(4);
    let texts = painted_texts(&h);
    let numbers: Vec<f64> = texts
        .iter()
        .filter_map(|t| t.trim().replace('\u{2212}', "-").parse::<f64>().ok())
        .collect();
    assert!(
        numbers.iter().any(|v| *v <= -10.0) && numbers.iter().any(|v| *v >= 10.0),
        "the torque axis has no numbers: {texts:?}"
    );
    assert!(
        numbers.iter().any(|v| *v > 0.0 && *v <= 1.2),
        "the time axis has no numbers: {texts:?}"
    );
    // The status bar's readout: frame time and rate once frames have been drawn.
    let status = texts
        .iter()
        .find(|t| t.starts_with("frame ") && t.contains("FPS"))
        .unwrap_or_else(|| panic!("no frame-time readout: {texts:?}"));
    eprintln!("{test}: {status}");
    let img = h.render().expect("render");
    common::save_shot(test, &img, "mannequin_kittest_plot.png");
}

#[test]
fn the_files_tab_exports_a_bvh_on_the_segment_rig_through_the_dialog() {
    let test = "the_files_tab_exports_a_bvh_on_the_segment_rig_through_the_dialog";
    let Some(mut h) = harness_with(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(2);
    h.get_by_label("Files").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Export BVH...").click_accesskit();
    h.run_steps(2);
    let d = scratch("bvh");
    {
        let dialog = h.state_mut().file_dialog_mut().expect("Export BVH dialog");
        *dialog.name_mut() = d.join("posture").display().to_string();
    }
    h.run_steps(1);
    // The dialog's Save (the Files tab has one too; the dialog's window comes last).
    h.get_all_by_label("Save")
        .last()
        .expect("the dialog's Save")
        .click_accesskit();
    h.run_steps(3);
    let path = d.join("posture.bvh");
    let text = std::fs::read_to_string(&path).expect("BVH written");
    let bvh = stage::export::bvh::read(&text).expect("a BVH");
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names.first(), Some(&"Hips"), "{names:?}");
    for n in [
        "Spine",
        "Head",
        "RightArm",
        "RightForeArm",
        "RightHand",
        "LeftUpLeg",
    ] {
        assert!(names.contains(&n), "no {n} in {names:?}");
    }
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_motion_scene_opens_in_the_motion_tab_and_f1_opens_the_help() {
    let test = "a_motion_scene_opens_in_the_motion_tab_and_f1_opens_the_help";
    let lift = repo().join("assets/scenes/lift-9kg.json");
    let options = AppOptions::default().with_scene_file(lift.clone());
    let Some(mut h) = harness_with(test, options) else {
        return;
    };
    h.run_steps(2);
    assert_eq!(h.state().tab(), viewer::app::Tab::Motion);
    assert_eq!(
        h.state_mut().motion_mut().path,
        lift.display().to_string(),
        "the motion scene is ready to predict"
    );
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    h.get_by_label("Predict motion");
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(h.state().help_open());
    h.get_by_label("Shortcuts");
    h.get_by_label_contains("undo / redo");
    let img = h.render().expect("render");
    common::save_shot(test, &img, "mannequin_kittest_help.png");
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(!h.state().help_open());
}

#[test]
fn the_muscles_tab_turns_muscle_physiology_on() {
    let test = "the_muscles_tab_turns_muscle_physiology_on";
    let Some(mut h) = harness_with(test, AppOptions::default()) else {
        return;
    };
    h.run_steps(2);
    h.get_by_label("Muscles").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Muscle activations").click_accesskit();
    h.run_steps(2);
    h.get_by_label("show muscle activations").click_accesskit();
    h.run_steps(2);
    let fmax: Vec<f64> = {
        let m = h
            .state()
            .world()
            .analyses
            .muscles
            .as_ref()
            .expect("muscles");
        (0..m.len()).map(|i| m.capacity_n(i)).collect()
    };
    h.get_by_label("muscle physiology (Hill-type capacities)")
        .click_accesskit();
    h.run_steps(2);
    let w = h.state().world();
    assert!(w.analyses.muscle_physiology);
    let m = w.analyses.muscles.as_ref().expect("muscles");
    let lower = (0..m.len())
        .filter(|&i| m.capacity_n(i) < 0.95 * fmax[i])
        .count();
    assert!(lower > 20, "{lower} muscles below 95 % of F_max");
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
}
