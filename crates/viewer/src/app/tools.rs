//! The app's OBJ and picking tools: load an OBJ human mesh as the avatar, add OBJ props,
//! click on the body to add a hot point there, select a hot point and delete it (Delete key
//! or the panel's button).

use std::path::Path;
use std::sync::Arc;

use eframe::egui::{self, Color32, RichText};

use super::MannequinApp;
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
        let bound = load_obj_human(path).and_then(|h| {
            let r = self.world.set_obj_avatar(&h)?;
            Ok((h, r))
        });
        match bound {
            Ok((h, r)) => {
                self.notice = Some(format!(
                    "avatar {}: {} vertices, up {} front {}, {:.3} m per unit",
                    path.display(),
                    h.mesh.positions.len(),
                    r.up_axis,
                    r.front_axis,
                    r.scale
                ));
                self.tools.obj_avatar = Some(Arc::new(h));
                self.tools.selected = None;
            }
            Err(e) => self.report(e),
        }
    }

    /// Adds an OBJ prop (drawn, and an obstacle of the solver). A file that cannot be read is
    /// a message.
    pub fn add_prop_file(&mut self, prop: &ObjProp) {
        match stage::scene::SceneObject::obj(prop.clone(), None) {
            Ok(object) => {
                let n = object.shapes.len();
                self.world.add_object(object);
                self.notice = Some(format!("added {} ({n} parts)", prop.path));
                self.request_solve();
            }
            Err(e) => self.report(e),
        }
    }

    /// The selected hot point (clicked or added), if any.
    pub fn selected_hot_point(&self) -> Option<usize> {
        self.tools.selected
    }

    /// Deletes the selected hot point.
    pub fn delete_selected_hot_point(&mut self) {
        if let Some(i) = self.tools.selected.take()
            && self.world.remove_hot_point(i)
        {
            self.drag = None;
            self.hovered = None;
            self.request_solve();
        }
    }

    /// After a body change the world has a new procedural avatar: bind the OBJ mesh again.
    pub(super) fn keep_obj_avatar(&mut self) {
        if let Some(h) = self.tools.obj_avatar.clone()
            && !is_obj_avatar(&self.world.avatar)
            && let Err(e) = self.world.set_obj_avatar(&h)
        {
            self.tools.obj_avatar = None;
            self.report(e);
        }
        if self
            .tools
            .selected
            .is_some_and(|i| i >= self.world.hot_points.len())
        {
            self.tools.selected = None;
        }
    }

    /// Viewport input of the tools: a click selects a handle, or adds a hot point where it
    /// hits the body; Delete removes the selected hot point. Draws the selection ring.
    pub(super) fn tools_input(&mut self, response: &egui::Response, ui: &egui::Ui) {
        let shift = ui.input(|i| i.modifiers.shift);
        if response.clicked_by(egui::PointerButton::Primary)
            && !shift
            && let Some(p) = response.interact_pointer_pos()
        {
            match self.pick(p) {
                Some(HandleId::HotPoint(i)) => self.tools.selected = Some(i),
                Some(HandleId::LookAt) => self.tools.selected = None,
                None if self.tools.click_adds => {
                    let (x, y) = self.ndc(p);
                    let ray = self.camera.ray(x, y, self.viewport.aspect_ratio());
                    let hit = self.tools.picker.pick(&self.world, &ray);
                    self.tools.selected = hit
                        .and_then(|h| crate::picking::add_surface_hot_point(&mut self.world, &h));
                    if let Some(i) = self.tools.selected {
                        self.notice = Some(format!("added {}", self.world.hot_points[i].label));
                    }
                }
                None => self.tools.selected = None,
            }
        }
        if ui.input(|i| i.key_pressed(egui::Key::Delete)) && !ui.ctx().egui_wants_keyboard_input() {
            self.delete_selected_hot_point();
        }
        if let Some(i) = self.tools.selected
            && let Some(p) = self.to_screen(self.world.hot_point_position(i).as_vec3())
        {
            ui.painter_at(self.viewport).circle_stroke(
                p,
                11.0,
                egui::Stroke::new(2.0, Color32::from_rgb(255, 230, 90)),
            );
        }
    }

    /// The panel section: avatar and props from OBJ files, the selected hot point.
    pub(super) fn tools_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Avatar and props (OBJ)");
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.tools.avatar_path)
                    .hint_text("human mesh .obj")
                    .desired_width(150.0),
            );
            if ui
                .button("Load avatar")
                .on_hover_text("an OBJ human mesh, bound to the skeleton automatically")
                .clicked()
            {
                let p = std::path::PathBuf::from(self.tools.avatar_path.trim());
                self.load_avatar_file(&p);
            }
        });
        if self.tools.obj_avatar.is_some() && ui.button("Procedural avatar").clicked() {
            self.tools.obj_avatar = None;
            let body = self.world.body.clone();
            if let Err(e) = self.world.set_body(body) {
                self.report(e);
            }
        }
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.tools.prop_path)
                    .hint_text("prop .obj")
                    .desired_width(150.0),
            );
            if ui.button("Add prop").clicked() {
                let t = &self.tools;
                let prop = ObjProp::at(t.prop_path.trim(), t.prop_position, t.prop_yaw_deg);
                self.add_prop_file(&prop);
            }
        });
        ui.horizontal(|ui| {
            ui.label("at");
            for v in &mut self.tools.prop_position {
                ui.add(egui::DragValue::new(v).speed(0.01).suffix(" m"));
            }
            ui.add(
                egui::DragValue::new(&mut self.tools.prop_yaw_deg)
                    .speed(1.0)
                    .suffix("°"),
            );
        });
        ui.checkbox(
            &mut self.tools.click_adds,
            "click on the body adds a hot point",
        );
        if let Some(i) = self.tools.selected
            && i < self.world.hot_points.len()
        {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!("selected: {}", self.world.hot_points[i].label)).small(),
                );
                if ui.button("Delete hot point").clicked() {
                    self.delete_selected_hot_point();
                }
            });
        }
    }
}
