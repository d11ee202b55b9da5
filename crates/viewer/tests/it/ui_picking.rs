//! egui_kittest drives the app's surface picking: a click on the chest adds a hot point
//! there (ray picking on the skinned surface's BVH), dragging that hot point moves the body,
//! the Delete key removes it; an unreadable OBJ avatar or prop is a message, not a crash.

#![allow(clippy::unwrap_used)]

use crate::common;

use egui_kittest::Harness;
use stage::props::ObjProp;
use viewer::egui::{self, Vec2};
use viewer::{AppOptions, MannequinApp};

fn harness() -> Option<Harness<'static, MannequinApp>> {
    common::app_harness("ui_picking", AppOptions::default())
}

fn point(app: &MannequinApp, name: &str) -> glam::DVec3 {
    let w = app.world();
    let i = w.model.point_index(name).unwrap();
    let p = &w.model.points[i];
    w.data.world_from_joint[p.joint].transform_point3(p.point_in_joint)
}

#[test]
fn clicking_the_chest_adds_a_hot_point_that_drags_the_body_and_deletes() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(3);
    let n = h.state().world().hot_points.len();
    // A point on the front of the chest, below the sternum.
    let chest = point(h.state(), "sternum") - glam::DVec3::new(0.0, 0.0, 0.06);
    let p = h
        .state()
        .to_screen(chest.as_vec3())
        .expect("chest on screen");
    h.hover_at(p);
    h.step();
    h.drag_at(p);
    h.step();
    h.drop_at(p);
    h.step();
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.world().hot_points.len(), n + 1, "{:?}", app.messages());
    let i = app
        .selected_hot_point()
        .expect("the new hot point is selected");
    assert_eq!(i, n);
    let hp = &app.world().hot_points[i];
    let seg = hp.spec.segment.clone().expect("a segment point");
    assert!(seg.ends_with("_segment"), "picked on {seg}");
    let at = app.world().hot_point_position(i);
    assert!(
        at.distance(chest) < 0.06,
        "hot point {at} far from the chest {chest}"
    );
    let shown = app.to_screen(at.as_vec3()).unwrap();
    assert!(
        shown.distance(p) < 4.0,
        "handle at {shown:?}, clicked at {p:?}"
    );

    // Drag it to the right on screen: the chest follows, the body leans.
    let name = hp.name.clone();
    let q0 = app.world().q.clone();
    let p0 = app.handle_screen_pos(&name).unwrap();
    let p1 = p0 + Vec2::new(40.0, 10.0);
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
    h.run_steps(20);
    let app = h.state();
    let moved = app.world().hot_point_position(i).distance(at);
    assert!(moved > 0.03, "the picked point moved {moved} m");
    assert!(app.world().hot_points[i].pinned);
    let dq = app
        .world()
        .q
        .iter()
        .zip(&q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dq > 0.02, "the posture changed by {dq} rad at most");
    assert_eq!(app.selected_hot_point(), Some(i));

    // Delete it with the Delete key.
    h.key_press(egui::Key::Delete);
    h.step();
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.world().hot_points.len(), n);
    assert!(app.world().hot_points.iter().all(|p| p.name != name));
    assert_eq!(app.selected_hot_point(), None);
    assert!(app.messages().is_empty(), "{:?}", app.messages());
}

#[test]
fn bad_obj_files_are_messages_and_keep_the_scene() {
    let Some(mut h) = harness() else {
        return;
    };
    h.run_steps(2);
    let verts = h.state().world().avatar.positions.len();
    let obstacles = h.state().world().solver_obstacles().len();
    h.state_mut()
        .load_avatar_file(std::path::Path::new("/no/such/avatar.obj"));
    h.state_mut()
        .add_prop_file(&ObjProp::at("/no/such/prop.obj", [1.0, 0.0, 0.0], 0.0));
    h.run_steps(2);
    let app = h.state();
    assert_eq!(app.world().avatar.positions.len(), verts);
    assert_eq!(app.world().solver_obstacles().len(), obstacles);
    assert!(
        app.messages().iter().any(|m| m.contains("avatar.obj")),
        "{:?}",
        app.messages()
    );
    assert!(
        app.messages().iter().any(|m| m.contains("prop.obj")),
        "{:?}",
        app.messages()
    );
    // A shipped prop loads, is drawn and becomes obstacles.
    let seat =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/props/car_seat.obj");
    h.state_mut().add_prop_file(&ObjProp::at(
        &seat.display().to_string(),
        [1.2, 0.0, 0.0],
        180.0,
    ));
    h.run_steps(2);
    assert_eq!(h.state().world().solver_obstacles().len(), obstacles + 4);
}
