//! The joint-torque overlay: static joint torques (gravity, the scene's loads and the joint
//! stiffness, from `skeleton::rnea::static_torques`) gathered per anatomical joint, mapped to
//! colours on the avatar's surface and on markers at the joint centres, with a legend.
//!
//! A joint's torque is the Euclidean norm of the torques of its DOF
//! ([`stage::joint_groups::JointGroups`]) (a shoulder's three, an
//! elbow's one): the magnitude of the moment the joint must hold. The colour scale runs from
//! zero to the legend's top value: the largest joint torque of the posture unless the user
//! fixes the top. [`paint_legend`] draws the colour bar of this and the other overlays in the
//! viewport.

use eframe::egui::{self, Color32, Pos2, Rect, Vec2};

/// A colour map for values in [0, 1]: dark blue, cyan, green, yellow, red (sRGB).
pub fn heat_color(t: f32) -> [u8; 4] {
    const STOPS: [[f32; 3]; 5] = [
        [40.0, 70.0, 200.0],
        [40.0, 190.0, 220.0],
        [70.0, 200.0, 90.0],
        [240.0, 215.0, 60.0],
        [225.0, 50.0, 40.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f32;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f32;
    let c = |j: usize| (STOPS[k][j] + (STOPS[k + 1][j] - STOPS[k][j]) * f).round() as u8;
    [c(0), c(1), c(2), 255]
}

/// The legend's top value (N m): `fixed` when set and positive, else the largest joint torque
/// (at least 1 N m so that a posture with no load does not show noise as red).
pub fn legend_top(magnitudes: &[f64], fixed: Option<f64>) -> f64 {
    match fixed {
        Some(v) if v.is_finite() && v > 0.0 => v,
        _ => magnitudes
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(1.0, f64::max),
    }
}

/// Colour of a torque magnitude on the legend from 0 to `top`.
pub fn torque_color(magnitude_nm: f64, top_nm: f64) -> [u8; 4] {
    heat_color((magnitude_nm / top_nm.max(1e-9)) as f32)
}

/// Paints a legend: a vertical colour bar ([`heat_color`]) from 0 to `top` with its title,
/// at the top right of the viewport `rect` (`slot` 0, 1, ... from the right).
pub fn paint_legend(painter: &egui::Painter, rect: Rect, top: f64, title: &str, slot: usize) {
    let bar = Rect::from_min_size(
        rect.right_top() + Vec2::new(-46.0 - 150.0 * slot as f32, 40.0),
        Vec2::new(16.0, 160.0),
    );
    let steps = 32;
    for k in 0..steps {
        let t0 = k as f32 / steps as f32;
        let c = heat_color(t0 + 0.5 / steps as f32);
        let y1 = bar.bottom() - t0 * bar.height();
        let y0 = bar.bottom() - (k + 1) as f32 / steps as f32 * bar.height();
        painter.rect_filled(
            Rect::from_x_y_ranges(bar.x_range(), y0..=y1),
            0.0,
            Color32::from_rgb(c[0], c[1], c[2]),
        );
    }
    painter.rect_stroke(
        bar,
        0.0,
        egui::Stroke::new(1.0, Color32::from_gray(200)),
        egui::StrokeKind::Outside,
    );
    let font = egui::FontId::proportional(12.0);
    let text = Color32::from_gray(220);
    let fmt = |v: f64| {
        if top < 10.0 {
            format!("{v:.1}")
        } else {
            format!("{v:.0}")
        }
    };
    for (t, label) in [
        (1.0, fmt(top)),
        (0.5, fmt(0.5 * top)),
        (0.0, "0".to_owned()),
    ] {
        painter.text(
            Pos2::new(bar.left() - 6.0, bar.bottom() - t * bar.height()),
            egui::Align2::RIGHT_CENTER,
            label,
            font.clone(),
            text,
        );
    }
    painter.text(
        Pos2::new(bar.right(), bar.top() - 6.0),
        egui::Align2::RIGHT_BOTTOM,
        title,
        font,
        text,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_map_runs_cold_to_hot_and_is_total() {
        assert_eq!(heat_color(0.0), [40, 70, 200, 255]);
        assert_eq!(heat_color(1.0), [225, 50, 40, 255]);
        assert_eq!(heat_color(f32::NAN), heat_color(0.0));
        assert_eq!(heat_color(7.0), heat_color(1.0));
        // Red rises and blue falls from the bottom to the top of the scale.
        assert!(heat_color(0.9)[0] > heat_color(0.1)[0]);
        assert!(heat_color(0.9)[2] < heat_color(0.1)[2]);
        assert_eq!(legend_top(&[0.2, 0.5], None), 1.0);
        assert_eq!(legend_top(&[20.0, 55.0], None), 55.0);
        assert_eq!(legend_top(&[20.0, 55.0], Some(100.0)), 100.0);
        assert_eq!(legend_top(&[20.0, f64::NAN], Some(-1.0)), 20.0);
    }
}
