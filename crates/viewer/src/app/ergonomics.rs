//! The Ergonomics section: the eye-view window's toggle, the reach envelope
//! ([`super::reach`]), and the live assessment of the posture (RULA with every sub-score,
//! the L4/L5 disc's compression and shear against the NIOSH limits, strength as a percentage
//! of the population's, whether the feet hold the posture, the scene's NIOSH lift), each
//! figure with its source; and the eye-view window: the world seen from the avatar's eyes
//! with the visual acuity field over it ([`crate::eye_view`]).

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, RichText, Vec2};
use stage::Session;

use super::reach::ReachPanel;
use super::{Ctx, ViewportCallback};
use crate::extract::{DisplayOptions, FrameScene, Highlight, extract_into};

/// The section's state.
#[derive(Debug, Default)]
pub(super) struct Ergonomics {
    /// Whether the eye-view window is open.
    pub(super) eye_view: bool,
    /// The eye view's scene: the world without handles (what the avatar sees).
    eye_scene: Arc<FrameScene>,
}

impl Ergonomics {
    /// The section: the eye-view toggle, `reach`'s widgets (its exports go beside
    /// `scene_path`) and the assessment.
    pub(super) fn ui(
        &mut self,
        ui: &mut egui::Ui,
        cx: &mut Ctx,
        reach: &mut ReachPanel,
        scene_path: &str,
    ) {
        egui::CollapsingHeader::new("Ergonomics")
            .default_open(true)
            .show(ui, |ui| {
                ui.checkbox(&mut self.eye_view, "eye view window")
                    .on_hover_text("What the avatar sees, with its visual acuity field");
                reach.section_ui(ui, cx, scene_path);
                assessment_ui(ui, cx.world);
            });
    }

    /// The eye-view window, while open.
    pub(super) fn eye_view_window(&mut self, ctx: &egui::Context, cx: &mut Ctx) {
        if !self.eye_view {
            return;
        }
        let mut open = true;
        egui::Window::new("Eye view")
            .open(&mut open)
            .default_size([420.0, 300.0])
            .resizable(true)
            .show(ctx, |ui| self.eye_view_ui(ui, cx));
        self.eye_view = open;
    }

    /// The eye view: the world rendered from the eyes, the acuity field over it.
    fn eye_view_ui(&mut self, ui: &mut egui::Ui, cx: &Ctx) {
        use crate::eye_view::{
            ACUITY_CONTOURS, EYE_VIEW_FOV_DEG, acuity, acuity_angle, angle_off_axis,
            contour_label_corner, eye_camera, ring_radius,
        };
        let size = ui.available_size().max(Vec2::new(120.0, 90.0));
        let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
        let Some(camera) = eye_camera(cx.world) else {
            ui.label("this model has no eyes");
            return;
        };
        let painter = ui.painter_at(rect);
        if cx.view.gpu.is_none() {
            painter.rect_filled(rect, 0.0, Color32::from_rgb(40, 44, 52));
            return;
        }
        // The world as the avatar sees it: no handles, no overlays of the editor.
        let display = DisplayOptions {
            handles: false,
            skeleton: false,
            spheres: false,
            ..cx.view.display
        };
        let scene = Arc::make_mut(&mut self.eye_scene);
        extract_into(scene, cx.world, cx.overlays, &display, Highlight::default());
        let ppp = ui.ctx().pixels_per_point();
        let size_px = [
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        ];
        painter.add(egui_wgpu::Callback::new_paint_callback(
            rect,
            ViewportCallback {
                scene: Arc::clone(&self.eye_scene),
                camera,
                size_px,
                eye: true,
            },
        ));
        // The acuity field: the periphery darkened by 1 - A(theta), in rings about the axis.
        let c = rect.center();
        let half_h = 0.5 * rect.height();
        let corner = (0.5 * rect.size()).length();
        let f = half_h / (0.5 * EYE_VIEW_FOV_DEG.to_radians()).tan();
        let theta_max = (corner / f).atan() as f64;
        let rings = 48;
        let segments = 64;
        let mut mesh = egui::Mesh::default();
        for k in 0..rings {
            let (t0, t1) = (
                theta_max * k as f64 / rings as f64,
                theta_max * (k + 1) as f64 / rings as f64,
            );
            let (Some(r0), Some(r1)) = (
                ring_radius(t0, EYE_VIEW_FOV_DEG, half_h),
                ring_radius(t1, EYE_VIEW_FOV_DEG, half_h),
            ) else {
                continue;
            };
            let shade = |t: f64| {
                let alpha = ((1.0 - acuity(t)) * 170.0).round().clamp(0.0, 255.0) as u8;
                Color32::from_black_alpha(alpha)
            };
            let (c0, c1) = (shade(t0), shade(t1));
            let base = mesh.vertices.len() as u32;
            for j in 0..=segments {
                let a = std::f32::consts::TAU * j as f32 / segments as f32;
                let dir = Vec2::new(a.cos(), a.sin());
                mesh.colored_vertex(c + dir * r0, c0);
                mesh.colored_vertex(c + dir * r1, c1);
            }
            for j in 0..segments as u32 {
                let i = base + 2 * j;
                mesh.add_triangle(i, i + 1, i + 3);
                mesh.add_triangle(i, i + 3, i + 2);
            }
        }
        painter.add(egui::Shape::mesh(mesh));
        let font = egui::FontId::proportional(11.0);
        for a in ACUITY_CONTOURS {
            if let Some(r) = acuity_angle(a).and_then(|t| ring_radius(t, EYE_VIEW_FOV_DEG, half_h))
            {
                painter.circle_stroke(c, r, egui::Stroke::new(1.0, Color32::from_white_alpha(150)));
                let text = format!("A = {a}");
                let galley =
                    painter.layout_no_wrap(text, font.clone(), Color32::from_white_alpha(200));
                let size = (galley.size().x, galley.size().y);
                let half = (0.5 * rect.width(), half_h);
                if let Some((x, y)) = contour_label_corner(r, size, half) {
                    let top_left = c + Vec2::new(x, y - size.1);
                    painter.galley(top_left, galley, Color32::from_white_alpha(200));
                }
            }
        }
        painter.line_segment(
            [c - Vec2::new(6.0, 0.0), c + Vec2::new(6.0, 0.0)],
            egui::Stroke::new(1.0, Color32::WHITE),
        );
        painter.line_segment(
            [c - Vec2::new(0.0, 6.0), c + Vec2::new(0.0, 6.0)],
            egui::Stroke::new(1.0, Color32::WHITE),
        );
        // The look-at target and its acuity.
        let target = cx.world.settings.look_at.as_vec3();
        if let (Some(theta), Some((x, y))) = (
            angle_off_axis(&camera, target),
            camera.project(target, rect.aspect_ratio()),
        ) {
            let p = Pos2::new(
                rect.left() + (x + 1.0) * 0.5 * rect.width(),
                rect.top() + (1.0 - y) * 0.5 * rect.height(),
            );
            painter.circle_stroke(
                p,
                6.0,
                egui::Stroke::new(2.0, Color32::from_rgb(110, 230, 140)),
            );
            painter.text(
                p + Vec2::new(9.0, 0.0),
                egui::Align2::LEFT_CENTER,
                format!(
                    "look-at target: {:.0}° off the line of sight, acuity {:.2}",
                    theta.to_degrees(),
                    acuity(theta as f64)
                ),
                font.clone(),
                Color32::from_rgb(110, 230, 140),
            );
        }
        painter.text(
            rect.left_bottom() + Vec2::new(6.0, -4.0),
            egui::Align2::LEFT_BOTTOM,
            "acuity exp(-7 (1 - cos θ)²), founding paper eq. (2)",
            font,
            Color32::from_white_alpha(200),
        );
    }
}

/// The assessment of the posture: RULA, the L4/L5 disc, strength and balance, the scene's
/// NIOSH lift, each with its source.
fn assessment_ui(ui: &mut egui::Ui, world: &Session) {
    let Some(a) = &world.analyses.assessment else {
        ui.label("no assessment for this model");
        return;
    };
    let source = |ui: &mut egui::Ui, text: &str| {
        ui.add(egui::Label::new(RichText::new(text).small().weak()).wrap());
    };
    let level_color = |level: u8| match level {
        0..=1 => Color32::from_rgb(120, 210, 120),
        2 => Color32::from_rgb(230, 210, 90),
        3 => Color32::from_rgb(245, 150, 70),
        _ => Color32::from_rgb(255, 90, 80),
    };
    let r = &a.rula;
    ui.horizontal(|ui| {
        ui.strong("RULA");
        ui.colored_label(
            level_color(r.action_level),
            format!("grand score {} · action level {}", r.grand, r.action_level),
        );
    });
    egui::Grid::new("rula scores")
        .num_columns(3)
        .striped(true)
        .show(ui, |ui| {
            ui.label("");
            ui.label("right");
            ui.label("left");
            ui.end_row();
            let (rs, ls) = (&r.right.scores, &r.left.scores);
            let n = |v: u8| v.to_string();
            let rows: [(&str, String, String); 13] = [
                ("upper arm", n(rs.upper_arm), n(ls.upper_arm)),
                ("lower arm", n(rs.lower_arm), n(ls.lower_arm)),
                ("wrist", n(rs.wrist), n(ls.wrist)),
                ("wrist twist", n(rs.wrist_twist), n(ls.wrist_twist)),
                ("posture A", n(rs.posture_a), n(ls.posture_a)),
                ("neck", n(rs.neck), n(ls.neck)),
                ("trunk", n(rs.trunk), n(ls.trunk)),
                ("legs", n(rs.legs), n(ls.legs)),
                ("posture B", n(rs.posture_b), n(ls.posture_b)),
                ("muscle use", n(rs.muscle_use), n(ls.muscle_use)),
                ("force/load", n(rs.force_load), n(ls.force_load)),
                (
                    "score C / D",
                    format!("{} / {}", rs.score_c, rs.score_d),
                    format!("{} / {}", ls.score_c, ls.score_d),
                ),
                ("grand", n(rs.grand), n(ls.grand)),
            ];
            for (name, right, left) in rows {
                ui.label(name);
                ui.label(right);
                ui.label(left);
                ui.end_row();
            }
        });
    source(ui, r.source);

    let l = &a.lumbar;
    ui.strong("L4/L5 disc");
    let zone = match l.zone {
        ergonomics::lumbar::LimitZone::BelowActionLimit => {
            (Color32::from_rgb(120, 210, 120), "below the action limit")
        }
        ergonomics::lumbar::LimitZone::AboveActionLimit => {
            (Color32::from_rgb(245, 150, 70), "above the action limit")
        }
        ergonomics::lumbar::LimitZone::AboveMaximumPermissibleLimit => (
            Color32::from_rgb(255, 90, 80),
            "above the maximum permissible limit",
        ),
    };
    ui.colored_label(
        zone.0,
        format!(
            "compression {:.0} N ({}), shear {:.0} N",
            l.compression_n, zone.1, l.shear_n
        ),
    );
    ui.label(format!(
        "limits {:.0} N (action), {:.0} N (maximum permissible)",
        l.action_limit_n, l.maximum_permissible_limit_n
    ));
    source(ui, l.source);
    source(ui, l.limits_source);

    ui.strong("Strength");
    if let Some(b) = &a.balance {
        if b.stands {
            ui.label(format!(
                "stands: centre of pressure {:.0} mm inside the feet",
                b.margin_m * 1000.0
            ));
        } else {
            ui.colored_label(
                Color32::from_rgb(255, 120, 100),
                format!(
                    "does not stand: centre of pressure {:.0} mm {} the feet, {} supports \
                     pulling; the floor cannot hold this posture and the torques (the \
                     ankles' first) are not those of a real stance",
                    b.margin_m.abs() * 1000.0,
                    if b.margin_m < 0.0 {
                        "outside"
                    } else {
                        "inside"
                    },
                    b.pulling_supports
                ),
            );
        }
        source(ui, b.source);
    }
    match &a.limiting_joint {
        Some(j) => {
            ui.label(format!(
                "limiting joint: {} {} at {:.0}% of strength",
                j.joint,
                j.direction,
                j.percent.unwrap_or(0.0)
            ));
        }
        None => {
            ui.label("no joint with strength data holds a torque");
        }
    }
    let mut rows: Vec<&ergonomics::strength::JointStrength> =
        a.strength.iter().filter(|s| s.percent.is_some()).collect();
    rows.sort_by(|x, y| {
        y.percent
            .unwrap_or(0.0)
            .total_cmp(&x.percent.unwrap_or(0.0))
    });
    // Each shown row names its strength model by number; the models follow the grid.
    let shown = &rows[..rows.len().min(6)];
    let mut sources: Vec<&str> = Vec::new();
    for s in shown {
        if !sources.contains(&s.source) {
            sources.push(s.source);
        }
    }
    egui::Grid::new("strength rows")
        .num_columns(4)
        .show(ui, |ui| {
            for s in shown {
                let k = sources.iter().position(|x| *x == s.source).unwrap_or(0) + 1;
                ui.label(format!("{} {}", s.joint, s.direction));
                ui.label(format!("{:.0} N m", s.torque_nm));
                ui.label(format!("{:.0}%", s.percent.unwrap_or(0.0)))
                    .on_hover_text(s.source);
                ui.label(RichText::new(format!("[{k}]")).small().weak());
                ui.end_row();
            }
        });
    for (k, s) in sources.iter().enumerate() {
        source(ui, &format!("[{}] {s}", k + 1));
    }
    source(ui, a.strength_no_data);

    match &world.analyses.lift {
        None => {}
        Some(Err(e)) => {
            ui.strong("NIOSH lift");
            ui.colored_label(Color32::from_rgb(255, 120, 100), e);
        }
        Some(Ok(l)) => {
            ui.strong("NIOSH lift");
            let r = &l.result;
            // The manual: LI above 1 puts some workers at risk, above 3 many.
            let li_color = if r.li <= 1.0 {
                Color32::from_rgb(120, 210, 120)
            } else if r.li <= 3.0 {
                Color32::from_rgb(245, 150, 70)
            } else {
                Color32::from_rgb(255, 90, 80)
            };
            ui.colored_label(
                li_color,
                format!(
                    "lifting index {:.2} ({:.1} kg / RWL {:.1} kg)",
                    r.li, l.task.load, r.rwl
                ),
            );
            let ends = [
                ("origin", &l.task.origin, Some(&r.origin)),
                ("destination", &l.task.destination, r.destination.as_ref()),
            ];
            for (name, p, m) in ends {
                let Some(m) = m else { continue };
                ui.label(format!(
                    "{name}: H {:.0} cm, V {:.0} cm, A {:.0}°: RWL {:.1} kg",
                    p.h, p.v, p.asymmetry_deg, m.rwl
                ));
                ui.label(
                    RichText::new(format!(
                        "HM {:.2}, VM {:.2}, DM {:.2}, AM {:.2}, FM {:.2}, CM {:.2}",
                        m.hm, m.vm, m.dm, m.am, m.fm, m.cm
                    ))
                    .small(),
                );
            }
            source(ui, r.source);
        }
    }
}
