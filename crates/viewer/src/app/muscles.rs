//! The Muscles section and overlay: the toggle that shows the muscle activations of the
//! posture's static torques (static optimization, founding paper eq. (4); the paths are
//! drawn by [`crate::extract`]), the most active muscles, the joints over capacity, and the
//! activation legend in the viewport.

use eframe::egui::{self, Color32, RichText};
use stage::Session;

use super::Ctx;
use crate::extract::DisplayOptions;

/// The section (closed at first).
pub(super) fn ui(ui: &mut egui::Ui, cx: &mut Ctx) {
    egui::CollapsingHeader::new("Muscle activations")
        .default_open(false)
        .show(ui, |ui| section_body(ui, cx));
}

/// The activation legend while the activations are shown, in the viewport's legend `slot`;
/// returns the slots it took (0 or 1).
pub(super) fn paint_legend(
    painter: &egui::Painter,
    rect: egui::Rect,
    world: &Session,
    display: &DisplayOptions,
    slot: usize,
) -> usize {
    if !(display.muscles && world.analyses.muscles.is_some()) {
        return 0;
    }
    crate::overlay::paint_legend(painter, rect, 1.0, "muscle activation", slot);
    1
}

/// The section's body.
fn section_body(ui: &mut egui::Ui, cx: &mut Ctx) {
    ui.checkbox(&mut cx.view.display.muscles, "show muscle activations")
        .on_hover_text(
            "Static optimization of the posture's joint torques (founding paper eq. (4)): \
             each muscle's path coloured by its activation",
        );
    cx.world
        .set_muscles_shown(cx.view.display.muscles || cx.overlays.stress_live);
    if cx.world.analyses.muscles.is_none() {
        return;
    }
    let mut physiology = cx.world.analyses.muscle_physiology;
    if ui
        .checkbox(&mut physiology, "muscle physiology (Hill-type capacities)")
        .on_hover_text(
            "On: each muscle's force per unit activation is its Millard (2012) force-length \
             capacity at its path length (inextensible tendon); off: its maximum isometric \
             force F_max, as the founding paper's eq. (4)",
        )
        .changed()
        && let Err(e) = cx.world.set_muscle_physiology(physiology)
    {
        cx.report(e);
    }
    let Some(m) = &cx.world.analyses.muscles else {
        return;
    };
    ui.label(format!("{} muscle lines · {:?}", m.len(), m.status));
    egui::Grid::new("most active muscles")
        .num_columns(2)
        .show(ui, |ui| {
            for (i, a) in m.most_active(8) {
                ui.label(m.name(i));
                ui.add(
                    egui::ProgressBar::new(a as f32)
                        .text(format!("{a:.2}"))
                        .desired_width(120.0),
                );
                ui.end_row();
            }
        });
    if !m.over_capacity.is_empty() {
        let names: Vec<String> = m
            .over_capacity
            .iter()
            .take(4)
            .map(|&(j, r)| format!("{} {r:+.0} N m", cx.world.model.dof_names[j]))
            .collect();
        ui.colored_label(
            Color32::from_rgb(255, 150, 90),
            format!("over capacity: {}", names.join(", ")),
        );
    }
    ui.label(
        RichText::new("muscle sets: OpenSim gait2392, arm26, DAS4 (assets/muscles)")
            .small()
            .weak(),
    );
}
