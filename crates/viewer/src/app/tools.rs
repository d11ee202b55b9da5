//! The app's OBJ and picking tools: load an OBJ human mesh as the avatar, add OBJ props,
//! click on the body to add a hot point there, select a hot point and delete it (Delete key
//! or the panel's button).

use std::path::Path;
use std::sync::Arc;

use eframe::egui::{self, Color32, RichText};

use super::{Ctx, MannequinApp};
use crate::extract::HandleId;
use crate::picking::SurfacePicker;
use stage::obj_avatar::{ObjHuman, is_obj_avatar, load_obj_human};
use stage::props::ObjProp;

/// State of the tools.
#[derive(Debug)]
pub(super) struct Tools {
    picker: SurfacePicker,
    selected: Option<usize>,
    avatar_path: String,
    prop_path: String,
    prop_position: [f64; 3],
    prop_yaw_deg: f64,
    /// The OBJ human mesh in use, re-bound when the body changes.
    obj_avatar: Option<Arc<ObjHuman>>,
    /// A click on the body adds a hot point.
    click_adds: bool,
}

impl Default for Tools {
    fn default() -> Self {
        Tools {
            picker: SurfacePicker::default(),
            selected: None,
            avatar_path: "data/mesh/makehuman_base.obj".into(),
            prop_path: "assets/props/car_seat.obj".into(),
            prop_position: [0.9, 0.0, 0.0],
            prop_yaw_deg: 180.0,
            obj_avatar: None,
            click_adds: true,
        }
    }
}

impl MannequinApp {
    /// Loads an OBJ human mesh and binds it to the body as the avatar. A file that cannot be
    /// read or bound is a message; the current avatar stays.
    pub fn load_avatar_file(&mut self, path: &Path) {
        let (panels, mut cx) = self.parts();
        panels.tools.load_avatar_file(path, &mut cx);
    }

    /// Adds an OBJ prop (drawn, and an obstacle of the solver). A file that cannot be read is
    /// a message.
    pub fn add_prop_file(&mut self, prop: &ObjProp) {
        let (_, mut cx) = self.parts();
        add_prop_file(prop, &mut cx);
    }

    /// The selected hot point (clicked or added), if any.
    pub fn selected_hot_point(&self) -> Option<usize> {
        self.panels.tools.selected
    }

    /// Deletes the selected hot point.
    pub fn delete_selected_hot_point(&mut self) {
        let (panels, mut cx) = self.parts();
        panels.tools.delete_selected_hot_point(&mut cx);
    }
}

/// Adds an OBJ prop to the session (drawn, and an obstacle of the solver); a file that
/// cannot be read is a message.
fn add_prop_file(prop: &ObjProp, cx: &mut Ctx) {
    match stage::scene::SceneObject::obj(prop.clone(), None) {
        Ok(object) => {
            let n = object.shapes.len();
            cx.world.add_object(object);
            cx.messages
                .notice(format!("added {} ({n} parts)", prop.path));
            cx.request_solve();
        }
        Err(e) => cx.report(e),
    }
}

impl Tools {
    /// A prop from the OBJ file at `path`, at the section's position and heading.
    pub(super) fn prop_at(&self, path: &str) -> ObjProp {
        ObjProp::at(path, self.prop_position, self.prop_yaw_deg)
    }

    /// Loads an OBJ human mesh and binds it to the body as the avatar; an error is a message.
    fn load_avatar_file(&mut self, path: &Path, cx: &mut Ctx) {
        let bound = load_obj_human(path).and_then(|h| {
            let r = cx.world.set_obj_avatar(&h)?;
            Ok((h, r))
        });
        match bound {
            Ok((h, r)) => {
                cx.messages.notice(format!(
                    "avatar {}: {} vertices, up {} front {}, {:.3} m per unit",
                    path.display(),
                    h.mesh.positions.len(),
                    r.up_axis,
                    r.front_axis,
                    r.scale
                ));
                self.obj_avatar = Some(Arc::new(h));
                self.selected = None;
            }
            Err(e) => cx.report(e),
        }
    }

    /// Deletes the selected hot point.
    fn delete_selected_hot_point(&mut self, cx: &mut Ctx) {
        if let Some(i) = self.selected.take()
            && i < cx.world.hot_points.len()
        {
            cx.record_undo();
            cx.world.remove_hot_point(i);
            cx.view.drag = None;
            cx.view.hovered = None;
            cx.request_solve();
        }
    }

    /// Per frame: after a body change the world has a new procedural avatar: bind the OBJ
    /// mesh again; a selection past the hot points is dropped.
    pub(super) fn update(&mut self, cx: &mut Ctx) {
        if let Some(h) = self.obj_avatar.clone()
            && !is_obj_avatar(&cx.world.avatar)
            && let Err(e) = cx.world.set_obj_avatar(&h)
        {
            self.obj_avatar = None;
            cx.report(e);
        }
        if self
            .selected
            .is_some_and(|i| i >= cx.world.hot_points.len())
        {
            self.selected = None;
        }
    }

    /// Viewport input of the tools: a click selects a handle, or adds a hot point where it
    /// hits the body; Delete removes the selected hot point. Draws the selection ring.
    pub(super) fn input(&mut self, response: &egui::Response, ui: &egui::Ui, cx: &mut Ctx) {
        let shift = ui.input(|i| i.modifiers.shift);
        if response.clicked_by(egui::PointerButton::Primary)
            && !shift
            && let Some(p) = response.interact_pointer_pos()
        {
            match cx.view.pick(p) {
                Some(HandleId::HotPoint(i)) => self.selected = Some(i),
                Some(HandleId::LookAt | HandleId::MotionTarget(_)) => self.selected = None,
                None if self.click_adds => {
                    let (x, y) = cx.view.ndc(p);
                    let ray = cx.view.camera.ray(x, y, cx.view.rect.aspect_ratio());
                    let hit = self.picker.pick(cx.world, &ray);
                    let before = hit.as_ref().map(|_| cx.world.snapshot());
                    self.selected =
                        hit.and_then(|h| crate::picking::add_surface_hot_point(cx.world, &h));
                    if let (Some(_), Some(before)) = (self.selected, before) {
                        // Adding a point is an undo step.
                        cx.edits.record(before);
                    }
                    if let Some(i) = self.selected {
                        cx.messages
                            .notice(format!("added {}", cx.world.hot_points[i].label));
                    }
                }
                None => self.selected = None,
            }
        }
        if ui.input(|i| i.key_pressed(egui::Key::Delete)) && !ui.ctx().egui_wants_keyboard_input() {
            self.delete_selected_hot_point(cx);
        }
        if let Some(i) = self.selected
            && let Some(p) = cx.view.to_screen(cx.world.hot_point_position(i).as_vec3())
        {
            ui.painter_at(cx.view.rect).circle_stroke(
                p,
                11.0,
                egui::Stroke::new(2.0, Color32::from_rgb(255, 230, 90)),
            );
        }
    }

    /// The panel section: avatar and props from OBJ files, the selected hot point.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) {
        ui.strong("Avatar and props (OBJ)");
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.avatar_path)
                    .hint_text("human mesh .obj")
                    .desired_width(150.0),
            );
            if ui
                .button("Load avatar")
                .on_hover_text("an OBJ human mesh, bound to the skeleton automatically")
                .clicked()
            {
                let p = std::path::PathBuf::from(self.avatar_path.trim());
                self.load_avatar_file(&p, cx);
            }
        });
        if self.obj_avatar.is_some() && ui.button("Procedural avatar").clicked() {
            self.obj_avatar = None;
            let body = cx.world.body.clone();
            if let Err(e) = cx.world.set_body(body) {
                cx.report(e);
            }
        }
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.prop_path)
                    .hint_text("prop .obj")
                    .desired_width(150.0),
            );
            if ui.button("Add prop").clicked() {
                let prop =
                    ObjProp::at(self.prop_path.trim(), self.prop_position, self.prop_yaw_deg);
                add_prop_file(&prop, cx);
            }
        });
        ui.horizontal(|ui| {
            ui.label("at");
            for v in &mut self.prop_position {
                ui.add(egui::DragValue::new(v).speed(0.01).suffix(" m"));
            }
            ui.add(
                egui::DragValue::new(&mut self.prop_yaw_deg)
                    .speed(1.0)
                    .suffix("°"),
            );
        });
        ui.checkbox(&mut self.click_adds, "click on the body adds a hot point");
        if let Some(i) = self.selected
            && i < cx.world.hot_points.len()
        {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!("selected: {}", cx.world.hot_points[i].label)).small(),
                );
                if ui.button("Delete hot point").clicked() {
                    self.delete_selected_hot_point(cx);
                }
            });
        }
    }
}
