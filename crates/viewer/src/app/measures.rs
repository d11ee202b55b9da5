//! The Measures section: the posture's performance measures (joint displacement,
//! discomfort, potential energy, visual acuity and gaze, head tilt) and the joints outside
//! their range.

use eframe::egui::{self, Color32, RichText};
use stage::Session;

/// The section's widgets.
pub(super) fn ui(ui: &mut egui::Ui, world: &Session) {
    ui.strong("Measures");
    let m = world.analyses.measures;
    egui::Grid::new("measures").num_columns(2).show(ui, |ui| {
        let rows = [
            ("joint displacement", format!("{:.4}", m.joint_displacement)),
            ("discomfort", format!("{:.4}", m.discomfort)),
            (
                "Δ potential energy",
                format!("{:+.1} J", m.delta_potential_energy_j),
            ),
            (
                "visual acuity",
                format!(
                    "{:.3} (gaze {:.1}°)",
                    m.visual_acuity,
                    m.gaze_angle_rad.to_degrees()
                ),
            ),
            ("head tilt", format!("{:.3}", m.head_tilt)),
        ];
        for (name, value) in rows {
            ui.label(name);
            ui.label(value);
            ui.end_row();
        }
        ui.label("joints outside range");
        let out = &world.analyses.out_of_range;
        if out.is_empty() {
            ui.label("0");
        } else {
            ui.colored_label(Color32::from_rgb(255, 150, 90), out.len().to_string());
        }
        ui.end_row();
    });
    let out = &world.analyses.out_of_range;
    if !out.is_empty() {
        let names: Vec<&str> = out
            .iter()
            .take(4)
            .map(|&i| world.model.dof_names[i].as_str())
            .collect();
        let more = if out.len() > 4 { ", ..." } else { "" };
        ui.add(
            egui::Label::new(
                RichText::new(format!("{}{more}", names.join(", ")))
                    .small()
                    .color(Color32::from_rgb(255, 150, 90)),
            )
            .wrap(),
        );
    }
}
