//! The Body section: the anthropometry preset, the custom body's stature, mass and sex
//! (applied when a slider is released), the neutral posture and "pin all here".

use eframe::egui;
use skeleton::Preset;

use super::Ctx;

/// The section's state.
#[derive(Debug, Default)]
pub(super) struct Body {
    /// Stature, mass and sex while a body slider is dragged.
    edit: Option<(f64, f64, bool)>,
}

impl Body {
    /// The section's widgets.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) {
        ui.strong("Body");
        let current = cx.world.preset();
        let mut preset = current;
        egui::ComboBox::from_label("anthropometry")
            .selected_text(current.map(|p| p.name()).unwrap_or("custom"))
            .show_ui(ui, |ui| {
                for p in Preset::ALL {
                    ui.selectable_value(&mut preset, Some(p), p.name());
                }
            });
        if preset != current
            && let Some(p) = preset
        {
            match cx.world.set_preset(p) {
                Ok(()) => cx.body_changed(),
                Err(e) => cx.report(e),
            }
        }
        if let Some(a) = cx.world.model.anthropometry.clone() {
            ui.label(format!(
                "{:.3} m, {:.1} kg, {} DOF",
                a.stature_m,
                a.mass_kg,
                cx.world.model.nv()
            ));
            // A custom body: stature, mass and sex (hand size from the stature, as the model
            // scales it), applied when a slider is released.
            let (mut stature, mut mass, mut female) =
                self.edit
                    .unwrap_or((a.stature_m, a.mass_kg, a.sex == skeleton::Sex::Female));
            let r1 = ui.add(
                egui::Slider::new(&mut stature, 1.40..=2.10)
                    .text("stature")
                    .suffix(" m")
                    .fixed_decimals(3),
            );
            let r2 = ui.add(
                egui::Slider::new(&mut mass, 40.0..=150.0)
                    .text("mass")
                    .suffix(" kg")
                    .fixed_decimals(1),
            );
            let r3 = ui.checkbox(&mut female, "female");
            let done = |r: &egui::Response| r.drag_stopped() || (r.changed() && !r.dragged());
            if r1.dragged() || r2.dragged() {
                self.edit = Some((stature, mass, female));
            }
            if done(&r1) || done(&r2) || r3.changed() {
                self.edit = None;
                let body = optim::scene::BodySpec::Custom {
                    stature_m: stature,
                    mass_kg: mass,
                    sex: if female { "F" } else { "M" }.to_owned(),
                    hand_length_m: None,
                    hand_breadth_m: None,
                };
                match cx.world.set_body(body) {
                    Ok(()) => cx.body_changed(),
                    Err(e) => cx.report(e),
                }
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Neutral posture").clicked() {
                cx.record_undo();
                if let Err(e) = cx.world.reset_posture() {
                    cx.report(e);
                }
                cx.view.drag = None;
            }
            if ui
                .button("Pin all here")
                .on_hover_text("Pin every hot point where it is now")
                .clicked()
            {
                cx.record_undo();
                for i in 0..cx.world.hot_points.len() {
                    cx.world.set_pinned(i, true);
                }
            }
        });
    }
}
