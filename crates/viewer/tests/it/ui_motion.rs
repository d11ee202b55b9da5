//! egui_kittest drags a motion's via point in the viewport: the motion is re-planned (warm, on
//! the worker thread) while the mouse moves, frames go on being drawn, the torque plot
//! changes, and once the drag ends the edited scene's cold solve is shown; saved, that scene
//! gives the same motion.

#![allow(clippy::unwrap_used)]

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crate::common;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use optim::motion::scene::{MotionEdit, MotionScene, MotionSession};
use viewer::app::motion::SolveKind;
use viewer::egui::Vec2;
use viewer::{AppOptions, MannequinApp};

type H = Harness<'static, MannequinApp>;

/// Steps frames until `done` or `secs` pass; returns the frames stepped.
fn step_until(h: &mut H, secs: u64, mut done: impl FnMut(&mut H) -> bool) -> usize {
    let t0 = Instant::now();
    let mut frames = 0;
    while !done(h) {
        assert!(
            t0.elapsed().as_secs() < secs,
            "timed out after {frames} frames"
        );
        h.step();
        frames += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    frames
}

/// Pixels that differ (by more than 24 in a channel) between two renders inside the rows
/// `y0..y1`.
fn changed_pixels(a: &image::RgbaImage, b: &image::RgbaImage, y0: u32, y1: u32) -> usize {
    let mut n = 0;
    for y in y0..y1.min(a.height()) {
        for x in 0..a.width() {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            if p.0.iter().zip(q.0).any(|(u, v)| u.abs_diff(v) > 24) {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn dragging_a_via_point_replans_the_motion_and_its_torque_plot() {
    let Some(mut h) =
        common::app_harness_sized("ui_motion", AppOptions::default(), Vec2::new(1100.0, 800.0))
    else {
        return;
    };
    h.run_steps(3);
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/scenes/lift-9kg-via.json");
    h.state_mut().motion_mut().path = scene.display().to_string();
    h.get_by_label("Motion").click_accesskit();
    h.run_steps(2);
    h.get_by_label("Predict motion").click_accesskit();
    h.step();
    step_until(&mut h, 300, |h| !h.state_mut().motion_mut().busy());
    let m = h.state_mut().motion_mut();
    assert!(m.error.is_none(), "{:?}", m.error);
    let first = m.motion.clone().expect("a motion");
    assert_eq!(first.status, "Converged");
    assert_eq!(first.kind, SolveKind::Cold);
    // The via point and both end targets are handles; the via point's is dragged.
    let targets = m.targets().to_vec();
    assert_eq!(targets.len(), 3, "{targets:?}");
    let (i, via) = targets
        .iter()
        .enumerate()
        .find(|(_, t)| matches!(t.edit, MotionEdit::Via { .. }))
        .expect("the via point");
    let start = via.position;
    assert_eq!(h.state().overlays().motion_targets.len(), 3);
    assert!(
        h.state().overlays().motion_path.len() > 10,
        "the palm's path is drawn"
    );
    // Show the frame at the start (the palm away from the via point), paused.
    h.state_mut().motion_mut().playing = false;
    h.state_mut().motion_mut().time_s = 0.0;
    h.state_mut().show_motion_now();
    h.run_steps(2);
    let before = h.render().expect("render");
    let p0 = h.state().to_screen(start.as_vec3()).expect("on screen");
    let p1 = p0 + Vec2::new(-30.0, -25.0);
    h.hover_at(p0);
    h.step();
    h.drag_at(p0);
    h.step();
    let mut longest = Duration::ZERO;
    for k in 1..=10 {
        h.hover_at(p0.lerp(p1, k as f32 / 10.0));
        let t = Instant::now();
        h.step();
        longest = longest.max(t.elapsed());
        std::thread::sleep(Duration::from_millis(30));
    }
    // Still holding the mouse: a re-plan of the latest position arrives.
    step_until(&mut h, 300, |h| {
        let m = h.state_mut().motion_mut();
        !m.busy() && m.motion.as_ref().map(|m| m.kind) == Some(SolveKind::Replanned)
    });
    let m = h.state_mut().motion_mut();
    let replanned = m.motion.clone().unwrap();
    assert_eq!(replanned.status, "Converged");
    let moved = m.targets()[i].position;
    assert!(
        (moved - start).length() > 0.03,
        "the via point moved {} m",
        (moved - start).length()
    );
    let MotionEdit::Via { index, .. } = m.targets()[i].edit else {
        unreachable!()
    };
    assert_eq!(m.scene().unwrap().via[index].at.target, moved);
    // The drag's frames did not wait for the solver (each a UI frame, not a solve; debug
    // build on a shared machine: a generous bound).
    assert!(
        longest < Duration::from_millis(1500),
        "a frame took {longest:?} while re-planning"
    );
    // Let go: the edited scene is solved cold, and that motion is shown.
    h.drop_at(p1);
    h.step();
    step_until(&mut h, 300, |h| !h.state_mut().motion_mut().busy());
    let m = h.state_mut().motion_mut();
    assert!(m.error.is_none(), "{:?}", m.error);
    let last = m.motion.clone().unwrap();
    assert_eq!(last.kind, SolveKind::EditedCold);
    assert_eq!(last.status, "Converged");
    assert!(m.edited);
    // The torques changed, and so did the plot below the viewport.
    let dt = last
        .clip
        .torques_nm
        .iter()
        .zip(&first.clip.torques_nm)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dt > 0.5, "the torques changed by {dt} N m at most");
    h.state_mut().motion_mut().time_s = 0.0;
    h.state_mut().show_motion_now();
    h.run_steps(2);
    let after = h.render().expect("render");
    common::save_shot("ui_motion", &after, "mannequin_kittest_motion_replan.png");
    let plot_rows = (after.height() * 3 / 4, after.height());
    let changed = changed_pixels(&before, &after, plot_rows.0, plot_rows.1);
    assert!(changed > 200, "{changed} pixels of the timeline changed");
    // At the via point's time the palm is on the moved target.
    let t_via = h.state_mut().motion_mut().scene().unwrap().via[index].time_s;
    h.state_mut().motion_mut().time_s = t_via;
    h.state_mut().show_motion_now();
    h.step();
    let w = h.state().world();
    let palm = w.hot_point_position(w.hot_point_index("r_palm").unwrap());
    assert!(
        (palm - moved).length() < 0.01,
        "the palm at {palm}, the via point at {moved}"
    );
    // Saved, the scene solves (cold, as `mannequin motion` does) to the motion shown.
    let out = std::env::temp_dir().join(format!("mannequin-ui-motion-{}.json", std::process::id()));
    h.state_mut().motion_mut().save_scene(&out).expect("saved");
    assert!(!h.state_mut().motion_mut().edited);
    let text = std::fs::read_to_string(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    let saved = MotionScene::from_json(&text).unwrap();
    assert_eq!(saved.via[index].at.target, moved);
    let mut cold = MotionSession::new(saved).unwrap();
    let sol = cold.solve(&mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(sol.objective, last.objective, "one scene, one motion");
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
}
