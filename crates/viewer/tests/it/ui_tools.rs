//! egui_kittest drives the app's tools: undo/redo of a drag (Ctrl+Z and the buttons), the
//! joint-torque overlay and its legend, the screenshot button, and motion prediction with
//! playback from the Motion panel.

use crate::common;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use viewer::egui::{self, Vec2};
use viewer::{AppOptions, MannequinApp};

fn harness() -> Option<Harness<'static, MannequinApp>> {
    common::app_harness("ui_tools", AppOptions::default())
}

/// Drags the named hot point's handle by `delta` screen points, in small steps.
fn drag_handle(h: &mut Harness<'static, MannequinApp>, point: &str, delta: Vec2) {
    let p0 = h
        .state()
        .handle_screen_pos(point)
        .expect("handle on screen");
    let p1 = p0 + delta;
    h.hover_at(p0);
    h.step();
    h.drag_at(p0);
    h.step();
    for k in 1..=10 {
        h.hover_at(p0.lerp(p1, k as f32 / 10.0));
        h.step();
    }
    h.drop_at(p1);
    h.step();
    h.run_steps(8);
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn undo_restores_the_posture_before_a_drag_and_redo_returns_to_it() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    let before = h.state().world().q.clone();
    let pinned_before: Vec<bool> = h
        .state()
        .world()
        .hot_points
        .iter()
        .map(|p| p.pinned)
        .collect();
    assert_eq!(h.state().can_undo_redo(), (false, false));
    drag_handle(&mut h, "r_palm", Vec2::new(60.0, -100.0));
    let after = h.state().world().q.clone();
    assert!(max_diff(&before, &after) > 0.05, "the drag moved nothing");
    assert_eq!(h.state().can_undo_redo(), (true, false));

    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    let undone = h.state().world().q.clone();
    assert!(
        max_diff(&before, &undone) < 1e-12,
        "undo left the posture {} rad away",
        max_diff(&before, &undone)
    );
    // The hand was free before the drag pinned it: undo frees it again.
    let pinned: Vec<bool> = h
        .state()
        .world()
        .hot_points
        .iter()
        .map(|p| p.pinned)
        .collect();
    assert_eq!(pinned, pinned_before);
    assert_eq!(h.state().can_undo_redo(), (false, true));

    h.get_by_label("Redo").click();
    h.run_steps(3);
    let redone = h.state().world().q.clone();
    assert!(max_diff(&after, &redone) < 1e-12);
    h.get_by_label("Undo").click();
    h.run_steps(3);
    assert!(max_diff(&before, &h.state().world().q) < 1e-12);
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
}

#[test]
fn the_torque_overlay_colours_the_body_and_shows_a_legend() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    let vp = h.state().viewport_rect();
    let plain_img = h.render().expect("render");
    let skin: Vec<(u32, u32)> = plain_img
        .enumerate_pixels()
        .filter(|(x, y, p)| {
            vp.contains(egui::Pos2::new(*x as f32, *y as f32)) && common::is_skin(p)
        })
        .map(|(x, y, _)| (x, y))
        .collect();
    let plain = skin.len();
    h.get_by_label("Analyse").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Joint torques").click_accesskit();
    h.run_steps(2);
    h.get_by_label("colour the body by joint torque")
        .click_accesskit();
    h.run_steps(3);
    // The skin's pixels take the torque colours: most of them change colour.
    let coloured = h.render().expect("render");
    let overlay = skin
        .iter()
        .filter(|&&(x, y)| {
            let (a, b) = (plain_img.get_pixel(x, y).0, coloured.get_pixel(x, y).0);
            (0..3).any(|k| (i32::from(a[k]) - i32::from(b[k])).abs() > 40)
        })
        .count();
    // The legend: a colour bar at the viewport's top right, red at its top, blue at its foot.
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_torques.png");
    let at = |dy: f32| {
        img.get_pixel((vp.right() - 38.0) as u32, (vp.top() + dy) as u32)
            .0
    };
    let (top, foot) = (at(43.0), at(197.0));
    assert!(top[0] > 180 && top[2] < 90, "legend top {top:?}");
    assert!(foot[2] > 150 && foot[0] < 90, "legend foot {foot:?}");
    assert!(plain > 2000, "{plain} skin pixels without the overlay");
    assert!(
        3 * overlay > 2 * plain,
        "the overlay recoloured {overlay} of {plain} skin-coloured pixels"
    );
    // The largest static torques standing are in the lower body and spine, not the fingers.
    let w = h.state().world();
    let (g, _) = w
        .analyses
        .joint_torques
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("joints");
    let name = &w.analyses.joint_groups.names[g];
    assert!(
        [
            "l4l5", "t12l1", "t6t7", "r_hip", "l_hip", "r_ankle", "l_ankle", "r_knee", "l_knee"
        ]
        .contains(&name.as_str()),
        "largest torque at {name}"
    );
}

#[test]
fn the_screenshot_button_saves_a_png_of_the_window() {
    let Some(mut h) = harness() else {
        return;
    };
    let path = std::env::temp_dir().join(format!("mannequin-ui-shot-{}.png", std::process::id()));
    let _ = std::fs::remove_file(&path);
    h.run_steps(3);
    h.state_mut().set_screenshot_path(&path);
    h.get_by_label("Files").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Screenshot").click_accesskit();
    h.run_steps(4);
    let img = image::open(&path).expect("screenshot written");
    assert_eq!((img.width(), img.height()), (1100, 700));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn motion_prediction_runs_in_the_background_and_plays_back() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    let scene =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/lift-9kg.json");
    h.state_mut().motion_mut().path = scene.display().to_string();
    h.get_by_label("Motion").click_accesskit();
    h.run_steps(2);
    h.get_by_label("Predict motion").click_accesskit();
    h.step();
    assert!(h.state_mut().motion_mut().running());
    let t0 = std::time::Instant::now();
    // The UI keeps drawing frames while the worker solves.
    let mut frames = 0;
    while h.state_mut().motion_mut().running() && t0.elapsed().as_secs() < 300 {
        h.step();
        frames += 1;
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let m = h.state_mut().motion_mut();
    assert!(m.error.is_none(), "{:?}", m.error);
    let motion = m.motion.clone().expect("a motion");
    let clip = &motion.clip;
    assert!(frames > 3, "only {frames} frames while solving");
    assert_eq!(clip.dof_names.len(), 21);
    assert_eq!(motion.status, "Converged");
    // Playback: the start and the end of the clip put the right palm where the motion has it.
    let palm = |h: &mut Harness<'static, MannequinApp>| {
        let i = h.state().world().hot_point_index("r_palm").expect("palm");
        h.state().world().hot_point_position(i)
    };
    h.state_mut().motion_mut().playing = false;
    h.state_mut().motion_mut().time_s = 0.0;
    h.state_mut().show_motion_now();
    h.step();
    let start = palm(&mut h);
    h.state_mut().motion_mut().time_s = clip.duration_s();
    h.state_mut().show_motion_now();
    h.step();
    let end = palm(&mut h);
    assert!(
        (end - start).length() > 0.2,
        "the hand moved {} m over the motion",
        (end - start).length()
    );
    h.get_by_label("Analyse").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Joint torques").click_accesskit();
    h.run_steps(3);
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_motion.png");
    // The shown posture is the clip's last row on its DOF.
    let w = h.state().world();
    let last = clip.times_s.len() - 1;
    for (k, name) in clip.dof_names.iter().enumerate() {
        let i = w.model.dof_index(name).expect("dof");
        assert!(
            (w.q[i] - clip.frames[last][clip.dofs[k]]).abs() < 1e-12,
            "{name}"
        );
    }
}

#[test]
fn the_ergonomics_panel_and_the_eye_view_window() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    h.get_by_label("Analyse").click_accesskit();
    h.run_steps(2);
    // The live panel shows the RULA grand score and the L4/L5 load of the posture.
    let a = h
        .state()
        .world()
        .analyses
        .assessment
        .clone()
        .expect("an assessment of the full body");
    h.get_by_label_contains(&format!("grand score {}", a.rula.grand));
    h.get_by_label_contains(&format!("compression {:.0} N", a.lumbar.compression_n));
    assert!(a.lumbar.compression_n > 200.0, "{:?}", a.lumbar);
    let before = h.render().expect("render");
    h.get_by_label("eye view window").click_accesskit();
    h.run_steps(4);
    assert!(h.state().eye_view_open());
    h.get_by_label("Eye view");
    let after = h.render().expect("render");
    common::save_shot("ui_tools", &after, "mannequin_kittest_eye_view.png");
    let changed = before
        .pixels()
        .zip(after.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 30))
        .count();
    assert!(
        changed > 20_000,
        "the eye view changed only {changed} pixels"
    );
}

#[test]
fn the_grasp_button_closes_the_hand_on_the_joystick_and_the_close_up_frames_it() {
    let scene =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/joystick.json");
    let Some(mut h) = common::app_harness("ui_tools", AppOptions::default().with_scene_file(scene))
    else {
        return;
    };
    // Let the arm reach the handle's place first.
    for _ in 0..200 {
        h.step();
        if !h.state().solving() {
            break;
        }
    }
    h.get_by_label("Analyse").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Grasp").click_accesskit();
    h.run_steps(2);
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    assert!(h.state().overlays().grasp_object.is_some());
    h.get_by_label_contains("Grasped");
    h.get_by_label("Hand close-up").click_accesskit();
    h.run_steps(3);
    assert!(h.state().camera().distance_m < 0.8);
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_grasp.png");
    // Undo opens the hand again.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    let w = h.state().world();
    let i = w.model.dof_index("r_index_pip_flexion").expect("dof");
    assert!(w.q[i].abs() < 0.3, "index PIP {} rad after undo", w.q[i]);
}

#[test]
fn muscle_activations_and_a_custom_body_from_the_panel() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    h.get_by_label("Muscles").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Muscle activations").click_accesskit();
    h.run_steps(2);
    h.get_by_label("show muscle activations").click_accesskit();
    h.run_steps(3);
    let n = h
        .state()
        .world()
        .analyses
        .muscles
        .as_ref()
        .map(|m| m.len())
        .unwrap_or(0);
    assert!(n > 200, "{n} muscle lines");
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_muscles.png");
    // The stature slider builds a custom body of that stature (on release).
    h.get_by_label("Pose").click_accesskit();
    h.run_steps(1);
    let stature = h.get_by_role_and_label(egui::accesskit::Role::Slider, "stature");
    stature.set_value_accesskit(1.90);
    h.run_steps(3);
    let a = h
        .state()
        .world()
        .model
        .anthropometry
        .clone()
        .expect("anthropometry");
    assert!((a.stature_m - 1.90).abs() < 1e-9, "stature {}", a.stature_m);
    assert!(h.state().world().preset().is_none());
}

#[test]
fn force_extension_curves_from_the_panel() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    h.get_by_label("Muscles").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Muscle stress (FEM)").click_accesskit();
    h.run_steps(2);
    h.get_by_label("Force-extension curves").click_accesskit();
    h.run_steps(2);
    // The button gives way to a spinner while the sweep runs.
    assert!(h.state().stress().running());
    assert!(h.query_by_label("Force-extension curves").is_none());
    let t0 = std::time::Instant::now();
    while h.state().stress().running() {
        assert!(t0.elapsed().as_secs() < 300, "the sweep did not finish");
        h.step();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    h.run_steps(1);
    assert!(h.query_by_label("Force-extension curves").is_some());
    let curves = h.state().stress().curves.clone().expect("curves");
    assert_eq!(curves.len(), 6);
    assert!(curves.iter().all(|p| p.converged), "{curves:?}");
    // Active tension above passive at every stretch of the sweep.
    assert!(curves.iter().all(|p| p.active_force_n > p.passive_force_n));
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
}

/// Steps the app until `done` holds (at most 300 s), each frame's own time (the app's
/// `update` and egui's layout) recorded in `frames_s`.
fn step_until(
    h: &mut Harness<'static, MannequinApp>,
    frames_s: &mut Vec<f64>,
    busy_frames: &mut usize,
    done: impl Fn(&MannequinApp) -> bool,
) {
    let t0 = std::time::Instant::now();
    while !done(h.state()) {
        assert!(t0.elapsed().as_secs() < 300, "not reached in 300 s");
        let t = std::time::Instant::now();
        h.step();
        frames_s.push(t.elapsed().as_secs_f64());
        if h.state().stress().live_busy() {
            *busy_frames += 1;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

#[test]
fn the_live_stress_overlay_follows_the_elbow_without_holding_up_a_frame() {
    use stage::stress_overlay::{StressLevel, StressSolid, catalogue_entry};
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    h.get_by_label("Muscles").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Muscle stress (FEM)").click_accesskit();
    h.run_steps(2);
    h.get_by_label("Stress on the body").click_accesskit();
    let mut frames_s = Vec::new();
    let mut busy = 0;
    // Coarse at once, fine once the posture rests.
    step_until(&mut h, &mut frames_s, &mut busy, |app| {
        app.stress().live_settled()
    });
    let before = h.state().overlays().stress.clone().expect("an overlay");
    assert_eq!(before.level, StressLevel::Fine);
    assert!(before.converged, "{before:?}");
    // Bend the elbow with its slider (Pose tab, Joint angles, Right arm).
    h.get_by_label("Pose").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Joint angles").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Right arm").click_accesskit();
    h.run_steps(1);
    let elbow = h
        .state()
        .world()
        .model
        .dof_index("r_elbow_flexion")
        .expect("dof");
    let q_before = h.state().world().q[elbow];
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "r_elbow_flexion")
        .set_value_accesskit(q_before.to_degrees() + 60.0);
    // The coarse solid follows first...
    step_until(&mut h, &mut frames_s, &mut busy, |app| {
        app.overlays()
            .stress
            .as_ref()
            .is_some_and(|o| (o.stretch - before.stretch).abs() > 1e-3)
    });
    let q_after = h.state().world().q[elbow];
    assert!(q_after > q_before + 0.5, "{q_before} -> {q_after}");
    let coarse = h.state().overlays().stress.clone().expect("an overlay");
    assert_eq!(coarse.level, StressLevel::Coarse);
    assert!(coarse.warm, "solved from the last state: {coarse:?}");
    // ...then the fine one, warm from its last state.
    step_until(&mut h, &mut frames_s, &mut busy, |app| {
        app.stress().live_settled()
    });
    let after = h.state().overlays().stress.clone().expect("an overlay");
    assert_eq!(after.level, StressLevel::Fine);
    assert!(after.converged && after.warm, "{after:?}");
    // Flexion shortens the biceps, and its stress field changes with the stretch.
    assert!(
        after.stretch < before.stretch - 0.05,
        "{} -> {}",
        before.stretch,
        after.stretch
    );
    assert_ne!(after.median_von_mises_pa, before.median_von_mises_pa);
    // The live result is the cold solve of the same state, to the solver's tolerance.
    let mut cold =
        StressSolid::new(catalogue_entry("biceps_long"), StressLevel::Fine).expect("solid");
    assert!(cold.solve(after.stretch, after.activation).converged);
    let t_cold = cold.problem().tension_n(cold.workspace());
    assert!(
        (after.force_n - t_cold).abs() < 1e-6 * t_cold.abs(),
        "live {} N, cold {t_cold} N",
        after.force_n
    );
    // Frames went on while the solves ran (a frame that waited for one would find none
    // running), none held up beyond its budget: 100 ms for the app's frame (its `ui` and
    // egui's layout) in a debug build, where the fine solid's warm solve alone takes longer.
    assert!(busy >= 3, "only {busy} frames while a solve ran");
    assert!(
        after.solve_s > 0.1,
        "the fine warm solve took {} s",
        after.solve_s
    );
    let mut sorted = frames_s.clone();
    sorted.sort_by(f64::total_cmp);
    let worst = sorted.last().copied().unwrap_or(0.0);
    common::say(&format!(
        "live stress: {} frames, median {:.1} ms, worst {:.1} ms, {busy} while a solve ran; \
         warm solves: coarse {:.0} ms ({} Newton), fine {:.0} ms ({} Newton)",
        sorted.len(),
        1e3 * sorted[sorted.len() / 2],
        1e3 * worst,
        1e3 * coarse.solve_s,
        coarse.newton_iterations,
        1e3 * after.solve_s,
        after.newton_iterations
    ));
    assert!(worst < 0.1, "a frame took {:.0} ms", 1e3 * worst);
    h.get_by_label("Muscles").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Close-up").click_accesskit();
    h.run_steps(2);
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_stress.png");
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
}

fn asset(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

/// Steps until the posture solver rests (at most `n` frames).
fn settle(h: &mut Harness<'static, MannequinApp>, n: usize) {
    for _ in 0..n {
        h.step();
        if !h.state().solving() {
            break;
        }
    }
}

#[test]
fn the_ergonomics_panel_of_the_lift_shows_every_figure_with_its_source() {
    let options = AppOptions::default().with_scene_file(asset("assets/ergonomics/lift-box.json"));
    let Some(mut h) = common::app_harness_sized("ui_tools", options, Vec2::new(1100.0, 2600.0))
    else {
        return;
    };
    settle(&mut h, 300);
    h.get_by_label("Analyse").click_accesskit();
    h.run_steps(3);
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_ergonomics_lift.png");
    let a = h
        .state()
        .world()
        .analyses
        .assessment
        .clone()
        .expect("an assessment");
    // The scene's ergonomics block holds the load statically: 6 kg in each hand is force
    // score 2 (McAtamney & Corlett 1993: 2-10 kg static or repeated), as `mannequin ergo`
    // scores the same file; without the block it would be 1 (intermittent).
    assert_eq!(
        a.rula.right.scores.force_load, 2,
        "{:?}",
        a.rula.right.scores
    );
    assert_eq!(a.rula.left.scores.force_load, 2, "{:?}", a.rula.left.scores);
    // Every figure shows its source as text, not only on hover.
    h.get_by_label_contains(a.rula.source);
    h.get_by_label_contains(a.lumbar.source);
    h.get_by_label_contains(a.lumbar.limits_source);
    let mut rows: Vec<_> = a.strength.iter().filter(|s| s.percent.is_some()).collect();
    rows.sort_by(|x, y| {
        y.percent
            .unwrap_or(0.0)
            .total_cmp(&x.percent.unwrap_or(0.0))
    });
    assert!(rows.len() >= 6, "{} strength rows", rows.len());
    for s in rows.iter().take(6) {
        let _ = h.get_all_by_label_contains(&format!("{} {}", s.joint, s.direction));
        let _ = h.get_all_by_label_contains(s.source);
    }
    h.get_by_label_contains(a.strength_no_data);
    // Whether the feet hold the posture, with its source.
    let b = a
        .balance
        .expect("the heels are pinned: the feet are supports");
    assert_eq!(
        b.stands,
        b.margin_m > 0.0 && b.pulling_supports == 0,
        "{b:?}"
    );
    let _ = h.get_all_by_label_contains("centre of pressure");
    h.get_by_label_contains(b.source);
    // The scene's lift block: the NIOSH lift on the posture, its figures tied by the
    // equation's identities (RWL = LC HM VM DM AM FM CM, LI = load / RWL), with its source.
    let lift = h
        .state()
        .world()
        .analyses
        .lift
        .clone()
        .expect("the scene has a lift")
        .expect("the lift evaluates");
    let o = &lift.result.origin;
    let product = o.lc * o.hm * o.vm * o.dm * o.am * o.fm * o.cm;
    assert!((o.rwl - product).abs() < 1e-9, "{o:?}");
    assert!((lift.result.li - 12.0 / lift.result.rwl).abs() < 1e-9);
    // The origin is measured on the posture: the hands 0.80 m above the floor (the scene's
    // targets), the destination as the block gives it.
    assert!(
        (lift.task.origin.v - 80.0).abs() < 1.0,
        "{:?}",
        lift.task.origin
    );
    assert_eq!(lift.task.destination.v, 140.0);
    h.get_by_label_contains(&format!("lifting index {:.2}", lift.result.li));
    h.get_by_label_contains(&format!("HM {:.2}, VM {:.2}", o.hm, o.vm));
    h.get_by_label_contains(lift.result.source);
}

#[test]
fn the_seated_reach_envelope_stays_out_of_the_seat_the_desk_and_the_floor() {
    let options =
        AppOptions::default().with_scene_file(asset("assets/ergonomics/seated-desk.json"));
    let Some(mut h) = common::app_harness_sized("ui_tools", options, Vec2::new(1100.0, 1900.0))
    else {
        return;
    };
    settle(&mut h, 300);
    {
        // The app's grid of rays (7 x 16; a coarser one, 4 x 8, lets a chord cut the desk's
        // corner by 5 mm), with fewer bisection steps to keep the debug test short.
        let o = &mut h.state_mut().reach_mut().options;
        assert_eq!((o.rings, o.segments), (7, 16));
        o.bisection_steps = 5;
    }
    h.get_by_label("Analyse").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Reach envelope").click_accesskit();
    h.step();
    let t0 = std::time::Instant::now();
    while h.state_mut().reach_mut().running() && t0.elapsed().as_secs() < 400 {
        h.step();
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    h.run_steps(3);
    let img = h.render().expect("render");
    common::save_shot("ui_tools", &img, "mannequin_kittest_reach_seated.png");
    assert!(
        h.state().messages().is_empty(),
        "{:?}",
        h.state().messages()
    );
    let w = h.state().world();
    // The scene's ergonomics block says the trunk is well supported seated: trunk score 1
    // before its twist and side-bending adjustments (McAtamney & Corlett 1993, Figure 2).
    let a = w.analyses.assessment.as_ref().expect("an assessment");
    let o = ergonomics::RulaOptions::default();
    for s in [&a.rula.right, &a.rula.left] {
        let expect = 1
            + u8::from(s.angles.trunk_twist_deg > o.twist_deg)
            + u8::from(s.angles.trunk_side_bend_deg > o.side_bend_deg);
        assert_eq!(s.scores.trunk, expect, "{:?}", s.angles);
    }
    let d = h
        .state()
        .overlays()
        .reach
        .as_ref()
        .expect("an envelope drawn");
    let r_max = d.envelope.radii_m.iter().cloned().fold(0.0, f64::max);
    // A seated adult reaches well beyond the length of the arm (0.63 m from shoulder to
    // palm for P50M) with the trunk, and not farther than the rays go.
    assert!(r_max > 0.63 && r_max < 1.6, "largest radius {r_max} m");
    // Drawn on the avatar: every vertex outside the seat and the desk where they stand in the
    // app, and above the floor.
    let obstacles = w.solver_obstacles();
    assert_eq!(obstacles.len(), 2);
    for v in &d.vertices {
        let p = v.as_dvec3();
        assert!(p.z >= -1e-4, "vertex {p} below the floor");
        for o in &obstacles {
            let sd = optim::geometry::signed_distance(o, p).0;
            assert!(sd >= -1e-4, "vertex {p} {sd} m inside {o:?}");
        }
    }
    // Nor does the surface between them pass through the seat or the desk, except where the
    // hand reaches on both sides of a slab (above and below the desk top: a surface of one
    // radius per direction then has to cross it): points sampled over every drawn triangle
    // lie outside both, or the triangle's corners lie beyond two opposite faces of the box
    // (the floor holds by convexity).
    let n = 8;
    let straddles = |o: &optim::geometry::Obstacle, corners: &[glam::DVec3; 3]| match o {
        optim::geometry::Obstacle::Box {
            center,
            half_extents,
            rotation,
        } => (0..3).any(|k| {
            let local = |p: &glam::DVec3| (rotation.transpose() * (*p - *center))[k];
            corners.iter().any(|p| local(p) > half_extents[k])
                && corners.iter().any(|p| local(p) < -half_extents[k])
        }),
        _ => false,
    };
    for t in &d.envelope.triangles {
        let corners = t.map(|i| d.vertices[i as usize].as_dvec3());
        let [a, b, c] = corners;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let p = a * (1.0 - u - v) + b * u + c * v;
                for o in &obstacles {
                    let sd = optim::geometry::signed_distance(o, p).0;
                    assert!(
                        sd >= -1e-4 || straddles(o, &corners),
                        "triangle {t:?} passes {sd} m inside {o:?} at {p}"
                    );
                }
            }
        }
    }
    // The panel says what it honoured.
    h.get_by_label_contains("2 obstacles and the floor");
}
