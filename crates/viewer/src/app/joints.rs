//! The Joint angles section: a slider per DOF (degrees, or metres for the root's
//! translations) within its range, grouped by part of the body; one undo step per slider
//! drag.

use eframe::egui;

use super::Ctx;

/// The section (closed at first).
pub(super) fn ui(ui: &mut egui::Ui, cx: &mut Ctx) {
    egui::CollapsingHeader::new("Joint angles")
        .default_open(false)
        .show(ui, |ui| section_body(ui, cx));
}

/// The section's body: one collapsing group of sliders per part of the body.
fn section_body(ui: &mut egui::Ui, cx: &mut Ctx) {
    let n = cx.world.model.nv();
    let mut edit: Option<(usize, f64)> = None;
    let mut started = false;
    for group in DOF_GROUPS {
        egui::CollapsingHeader::new(group)
            .id_salt(("dof group", group))
            .show(ui, |ui| {
                for i in 0..n {
                    let name = &cx.world.model.dof_names[i];
                    if dof_group(name) != group {
                        continue;
                    }
                    let (lo, hi) = (cx.world.model.lower[i], cx.world.model.upper[i]);
                    let prismatic = cx.world.model.kinds[i] == skeleton::JointKind::Prismatic;
                    let mut v = cx.world.q[i];
                    let response = if prismatic {
                        ui.add(
                            egui::Slider::new(&mut v, lo.max(-3.0)..=hi.min(3.0))
                                .text(name.as_str())
                                .suffix(" m"),
                        )
                    } else {
                        let mut deg = v.to_degrees();
                        let r = ui.add(
                            egui::Slider::new(&mut deg, lo.to_degrees()..=hi.to_degrees())
                                .text(name.as_str())
                                .suffix("°"),
                        );
                        v = deg.to_radians();
                        r
                    };
                    let changed = response.changed();
                    // One undo step per slider drag (or per click or key edit).
                    if response.drag_started() || (changed && !response.dragged()) {
                        started = true;
                    }
                    if changed {
                        edit = Some((i, v));
                    }
                }
            });
    }
    if started {
        cx.record_undo();
    }
    if let Some((i, v)) = edit
        && let Err(e) = cx.world.set_dof(i, v)
    {
        cx.report(e);
    }
}

/// Groups of the joint-angle sliders.
const DOF_GROUPS: [&str; 9] = [
    "Root",
    "Spine",
    "Neck and head",
    "Right arm",
    "Left arm",
    "Right hand",
    "Left hand",
    "Right leg",
    "Left leg",
];

/// The slider group of a DOF name of the 105-DOF body.
fn dof_group(name: &str) -> &'static str {
    const HAND: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];
    const LEG: [&str; 4] = ["hip", "knee", "ankle", "toe"];
    let side = |right: &'static str, left: &'static str| {
        if name.starts_with("r_") { right } else { left }
    };
    if name.starts_with("pelvis") {
        "Root"
    } else if ["l4l5", "t12l1", "t6t7", "t1t2"]
        .iter()
        .any(|s| name.starts_with(s))
    {
        "Spine"
    } else if name.starts_with("neck") || name.starts_with("head") {
        "Neck and head"
    } else if HAND.iter().any(|f| name.contains(f)) {
        side("Right hand", "Left hand")
    } else if LEG.iter().any(|f| name.contains(f)) {
        side("Right leg", "Left leg")
    } else {
        side("Right arm", "Left arm")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dof_groups_cover_the_body() {
        let m = skeleton::sample_models::human_p50m();
        for name in &m.dof_names {
            assert!(DOF_GROUPS.contains(&dof_group(name)), "{name}");
        }
        assert_eq!(dof_group("r_index_pip_flexion"), "Right hand");
        assert_eq!(dof_group("l_knee_flexion"), "Left leg");
        assert_eq!(dof_group("r_forearm_pronation"), "Right arm");
        assert_eq!(dof_group("t6t7_flexion"), "Spine");
    }
}
