//! The OpenSim tab: an imported `.osim` model drawn beside the mannequin (bones, joints,
//! markers, wrap surfaces, muscle paths coloured by activation), posed by a slider per free
//! coordinate or played from a coordinates file (`.mot`/`.sto`), with the generalized forces
//! of inverse dynamics and static optimization's activations and forces at each state: the
//! same [`stage::opensim_pose::OsimPose`] and static optimization the command line's `muscle
//! --osim` runs, one state at a time. A pose set by hand is static (gravity alone); a motion's
//! row carries its speeds and accelerations.
//!
//! A model is drawn with its ground origin a metre to the mannequin's right, lifted when it
//! would reach below the floor (arm26's ground is at its shoulder). The model's poses are not
//! in the mannequin's undo history.

use std::path::{Path, PathBuf};
use std::time::Instant;

use eframe::egui::{self, RichText};
use glam::Vec3;
use stage::opensim::StaticOptimizationRun;
use stage::opensim_pose::OsimPose;

use super::Ctx;
use super::file_dialog::Purpose;
use super::jobs::Job;
use crate::extract::OsimDrawing;

/// Where an opened model's ground origin goes: a metre to the mannequin's right (m, world).
pub const DEFAULT_OFFSET_M: Vec3 = Vec3::new(0.0, -1.0, 0.0);
/// How far above the floor an opened model's lowest point is lifted when it would reach
/// below it (m).
pub const FLOOR_CLEARANCE_M: f32 = 0.05;
/// The low-pass cut-off a coordinates file is read with by default (Hz; OpenSim's set-ups
/// for its arm26 example use 6 Hz).
pub const DEFAULT_LOWPASS_HZ: f64 = 6.0;
/// Muscles listed at most, most active first.
const LISTED_MUSCLES: usize = 40;

/// The tab's state.
#[derive(Debug)]
pub struct OpenSimPanel {
    pose: Option<OsimPose>,
    /// Where the model's ground origin is drawn (m, world).
    pub offset: Vec3,
    /// Low-pass filter coordinates files at [`DEFAULT_LOWPASS_HZ`].
    lowpass: bool,
    playing: bool,
    last_tick: Option<Instant>,
    /// The motion's time shown (s).
    time_s: f64,
    /// The drawing is out of date.
    stale: bool,
    /// Frame the model once the viewport is laid out.
    frame_pending: bool,
    /// Static optimization over the motion, running.
    analysis: Option<Job<StaticOptimizationRun>>,
    /// Its result: the activation plot and the `.sto` files.
    run: Option<StaticOptimizationRun>,
}

impl Default for OpenSimPanel {
    fn default() -> Self {
        OpenSimPanel {
            pose: None,
            offset: DEFAULT_OFFSET_M,
            lowpass: true,
            playing: false,
            last_tick: None,
            time_s: 0.0,
            stale: false,
            frame_pending: false,
            analysis: None,
            run: None,
        }
    }
}

/// Where the Open dialogs start: the project's OpenSim examples when the app runs from a
/// source tree, else the working directory.
fn examples_folder() -> PathBuf {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/opensim");
    if data.is_dir() {
        data.join("arm26.osim")
    } else {
        PathBuf::from("model.osim")
    }
}

impl OpenSimPanel {
    /// The open model at its current state.
    pub fn pose(&self) -> Option<&OsimPose> {
        self.pose.as_ref()
    }

    /// Whether playback plays (the app then draws frames continuously).
    pub fn animating(&self) -> bool {
        self.playing || self.analysis.is_some()
    }

    /// Opens the model at `path` in place of the open one and frames it; an error leaves the
    /// open one and becomes a message.
    pub(super) fn open(&mut self, path: &Path, cx: &mut Ctx) {
        match OsimPose::open(path) {
            Ok(pose) => {
                let doc = &pose.model().document;
                cx.messages.notice(format!(
                    "opened {}: {} bodies, {} coordinates, {} muscles, {} wrap surfaces{}",
                    pose.name(),
                    doc.bodies.len(),
                    pose.model().nq(),
                    doc.muscles.len(),
                    doc.wrap_objects.len(),
                    if doc.warnings.is_empty() {
                        String::new()
                    } else {
                        format!(", {} warnings (OpenSim tab)", doc.warnings.len())
                    }
                ));
                // Above the floor: a model whose ground is at its shoulder (arm26) hangs
                // below its ground origin.
                let lowest = OsimDrawing::of(&pose, Vec3::ZERO).lowest().unwrap_or(0.0);
                self.offset = DEFAULT_OFFSET_M + Vec3::Z * (FLOOR_CLEARANCE_M - lowest).max(0.0);
                self.pose = Some(pose);
                self.playing = false;
                self.time_s = 0.0;
                self.analysis = None;
                self.run = None;
                self.refresh(cx);
                self.frame(cx);
            }
            Err(e) => cx.report(format!("{}: {e}", path.display())),
        }
    }

    /// Reads a coordinates file for the open model and shows its first row.
    pub(super) fn open_motion(&mut self, path: &Path, cx: &mut Ctx) {
        let Some(pose) = &mut self.pose else {
            cx.report(format!(
                "{}: open an OpenSim model (.osim) before its coordinates",
                path.display()
            ));
            return;
        };
        let lowpass = self.lowpass.then_some(DEFAULT_LOWPASS_HZ);
        match pose.load_motion(path, lowpass) {
            Ok((t0, _)) => {
                self.time_s = t0;
                self.playing = false;
                cx.messages
                    .notice(format!("coordinates {} on {}", path.display(), pose.name()));
                self.start_analysis(cx);
                self.refresh(cx);
            }
            Err(e) => cx.report(format!("{}: {e}", path.display())),
        }
    }

    /// Closes the model.
    pub(super) fn close(&mut self, cx: &mut Ctx) {
        self.pose = None;
        self.playing = false;
        self.analysis = None;
        self.run = None;
        cx.overlays.opensim = None;
    }

    /// Starts static optimization over the motion on a worker thread (the last result stays
    /// until the new one is in).
    fn start_analysis(&mut self, cx: &mut Ctx) {
        let Some(analysis) = self.pose.as_ref().and_then(OsimPose::motion_analysis) else {
            self.analysis = None;
            self.run = None;
            return;
        };
        match Job::spawn("static optimization over the motion", move |_| {
            analysis.run().map_err(|e| e.to_string())
        }) {
            Ok(job) => self.analysis = Some(job),
            Err(e) => cx.report(format!("static optimization could not start: {e}")),
        }
    }

    /// The last static optimization over the motion, once it is done.
    pub fn motion_run(&self) -> Option<&StaticOptimizationRun> {
        self.run.as_ref()
    }

    /// Whether static optimization over the motion is running.
    pub fn analysing(&self) -> bool {
        self.analysis.is_some()
    }

    /// Writes the last run's `.sto` files with OpenSim's names under `prefix`.
    pub(super) fn save_storages(&mut self, prefix: &Path, cx: &mut Ctx) {
        let Some(run) = &self.run else {
            cx.report("no static optimization over a motion to save");
            return;
        };
        let prefix = prefix.with_extension("");
        match stage::opensim::write_storages(run, &prefix) {
            Ok(files) => cx.messages.notice(format!(
                "wrote {}",
                files
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
            Err(e) => cx.report(e),
        }
    }

    /// Points the camera at the model (on the next frame, once the viewport has its size).
    fn frame(&mut self, _cx: &mut Ctx) {
        self.frame_pending = true;
    }

    /// Solves the current state again and redraws it.
    fn refresh(&mut self, cx: &mut Ctx) {
        self.stale = false;
        let Some(pose) = &mut self.pose else {
            cx.overlays.opensim = None;
            return;
        };
        if let Err(e) = pose.update() {
            cx.report(format!("{}: {e}", pose.name()));
        }
        cx.overlays.opensim = Some(OsimDrawing::of(pose, self.offset));
    }

    /// Playback and the analysis's result, once a frame.
    pub(super) fn update(&mut self, cx: &mut Ctx) {
        match Job::take_finished(&mut self.analysis) {
            Some(Ok(run)) => self.run = Some(run),
            Some(Err(e)) => cx.report(format!("static optimization over the motion: {e}")),
            None => {}
        }
        if self.playing
            && let Some(pose) = &mut self.pose
            && let Some((_, t0, t1)) = pose.motion()
        {
            let now = Instant::now();
            let dt = self
                .last_tick
                .map_or(0.0, |t| now.duration_since(t).as_secs_f64());
            self.last_tick = Some(now);
            self.time_s += dt.min(0.1);
            if self.time_s > t1 {
                self.time_s = t0 + (self.time_s - t1) % (t1 - t0).max(1e-3);
            }
            pose.set_time(self.time_s);
            self.stale = true;
        }
        if self.stale {
            self.refresh(cx);
        }
        if self.frame_pending
            && cx.view.framed
            && let Some((c, r)) = cx.overlays.opensim.as_ref().and_then(OsimDrawing::bounds)
        {
            self.frame_pending = false;
            cx.view.close_up(c, 1.3 * r);
        }
    }

    /// The tab. Returns a file dialog to open: what for and where it starts.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) -> Option<(Purpose, PathBuf)> {
        let mut dialog = None;
        ui.strong("OpenSim model");
        let Some(pose) = &mut self.pose else {
            ui.label(
                RichText::new(
                    "Open an OpenSim model (.osim, version 4 or older documents): its bodies, \
                     joints, muscles and wrap surfaces, posed by its coordinates or by a \
                     coordinates file (.mot, .sto), with the joint torques and the muscle \
                     activations of static optimization at each state. Drop a .osim onto \
                     the window to open it.",
                )
                .small(),
            );
            if ui.button("Open model...").clicked() {
                dialog = Some((Purpose::OpenOsim, examples_folder()));
            }
            return dialog;
        };
        let doc = &pose.model().document;
        ui.label(RichText::new(pose.name()).strong());
        ui.label(
            RichText::new(format!(
                "{} bodies, {} coordinates, {} muscles, {} wrap surfaces, {} markers",
                doc.bodies.len(),
                pose.model().nq(),
                doc.muscles.len(),
                doc.wrap_objects.len(),
                doc.markers.len()
            ))
            .small(),
        );
        if !doc.warnings.is_empty() {
            egui::CollapsingHeader::new(format!("{} import warnings", doc.warnings.len()))
                .default_open(false)
                .show(ui, |ui| {
                    for w in &doc.warnings {
                        ui.label(RichText::new(w).small());
                    }
                });
        }
        let mut close = false;
        let mut frame = false;
        let mut moved = false;
        let mut restart = false;
        ui.horizontal_wrapped(|ui| {
            if ui.button("Open model...").clicked() {
                dialog = Some((Purpose::OpenOsim, examples_folder()));
            }
            frame = ui.button("Frame model").clicked();
            close = ui.button("Close").clicked();
        });
        ui.horizontal(|ui| {
            ui.label("placed at").on_hover_text(
                "Where the model's ground origin is drawn, beside the mannequin (m)",
            );
            for (v, axis) in [
                (&mut self.offset.x, "x "),
                (&mut self.offset.y, "y "),
                (&mut self.offset.z, "z "),
            ] {
                moved |= ui
                    .add(
                        egui::DragValue::new(v)
                            .speed(0.01)
                            .range(-10.0..=10.0)
                            .prefix(axis)
                            .suffix(" m"),
                    )
                    .changed();
            }
        });
        let mut physiology = pose.physiology();
        if ui
            .checkbox(&mut physiology, "muscle physiology")
            .on_hover_text(
                "On: each muscle's force per unit activation is its muscle model's capacity at \
                 its length and speed (OpenSim's use_muscle_physiology); off: F_max",
            )
            .changed()
        {
            if let Err(e) = pose.set_physiology(physiology) {
                cx.report(e);
            }
            self.stale = true;
            restart = true;
        }

        ui.separator();
        ui.strong("Coordinates");
        let following = pose.time().is_some();
        let names = pose.model().coordinates.clone();
        for (i, name) in names.iter().enumerate() {
            let rotational = pose.model().coordinate_rotational[i];
            let (lo, hi) = pose.model().coordinate_ranges[i];
            let scale = if rotational {
                180.0 / std::f64::consts::PI
            } else {
                1.0
            };
            let mut v = pose.q()[i] * scale;
            let slider = egui::Slider::new(&mut v, lo * scale..=hi * scale)
                .text(name)
                .suffix(if rotational { " deg" } else { " m" })
                // A motion's row may lie outside the range: shown as it is, not clamped
                // (which would count as an edit and stop playback).
                .clamping(egui::SliderClamping::Edits);
            if ui.add(slider).changed() && pose.set_coordinate(i, v / scale) {
                self.playing = false;
                self.stale = true;
            }
        }
        if ui
            .button("Default pose")
            .on_hover_text("Every coordinate at its default value")
            .clicked()
        {
            pose.reset();
            self.playing = false;
            self.stale = true;
        }

        ui.separator();
        ui.strong("Motion");
        ui.horizontal_wrapped(|ui| {
            if ui.button("Open coordinates...").clicked() {
                dialog = Some((
                    Purpose::OpenOsimMotion,
                    examples_folder().with_file_name("arm26_InverseKinematics.mot"),
                ));
            }
            ui.checkbox(
                &mut self.lowpass,
                format!("low-pass {DEFAULT_LOWPASS_HZ} Hz"),
            )
            .on_hover_text("Filter the coordinates a file is read with (read again to apply)");
        });
        if let Some((name, t0, t1)) = pose.motion().map(|(n, a, b)| (n.to_owned(), a, b)) {
            ui.label(RichText::new(format!("{name}: {t0:.3}-{t1:.3} s")).small());
            ui.horizontal(|ui| {
                let label = if self.playing { "Pause" } else { "Play" };
                if ui.button(label).clicked() {
                    self.playing = !self.playing;
                    self.last_tick = None;
                    if self.playing && !following {
                        pose.set_time(self.time_s);
                        self.stale = true;
                    }
                }
                let mut t = self.time_s;
                if ui
                    .add(egui::Slider::new(&mut t, t0..=t1).suffix(" s"))
                    .changed()
                {
                    self.time_s = t;
                    self.playing = false;
                    pose.set_time(t);
                    self.stale = true;
                }
            });
            ui.label(
                RichText::new(if following {
                    "the motion's row: its speeds and accelerations in the torques"
                } else {
                    "a pose set by hand: static, gravity alone"
                })
                .small()
                .weak(),
            );
        }

        if pose.motion().is_some() {
            let now = pose.time();
            if self.analysis.is_some() {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(RichText::new("static optimization over the motion...").small());
                });
            }
            if let Some(run) = &self.run {
                activation_plot(ui, run, now);
                if ui
                    .button("Save .sto...")
                    .on_hover_text(
                        "The activations, forces and inverse dynamics over the motion as \
                         OpenSim's storage files (PREFIX_StaticOptimization_activation.sto, \
                         _force.sto, PREFIX_InverseDynamics.sto)",
                    )
                    .clicked()
                {
                    let start = std::env::current_dir()
                        .unwrap_or_default()
                        .join(format!("{}.sto", pose.name().trim_end_matches(".osim")));
                    dialog = Some((Purpose::SaveOsimSto, start));
                }
            }
        }

        ui.separator();
        ui.strong("Joint torques (inverse dynamics)");
        let produced = pose.produced();
        egui::Grid::new("opensim torques")
            .striped(true)
            .show(ui, |ui| {
                ui.label(RichText::new("coordinate").small());
                ui.label(RichText::new("required").small());
                ui.label(RichText::new("by muscles").small());
                ui.end_row();
                for (i, name) in names.iter().enumerate() {
                    let unit = if pose.model().coordinate_rotational[i] {
                        "N m"
                    } else {
                        "N"
                    };
                    ui.label(RichText::new(name).small());
                    ui.label(RichText::new(format!("{:.2} {unit}", pose.torques()[i])).small());
                    ui.label(RichText::new(format!("{:.2} {unit}", produced[i])).small());
                    ui.end_row();
                }
            });
        let doc = &pose.model().document;
        let nm = doc.muscles.len();
        if nm == 0 {
            ui.label(RichText::new("no muscles: no static optimization").small());
        } else {
            if !pose.feasible() {
                ui.colored_label(
                    egui::Color32::from_rgb(230, 120, 80),
                    "the muscles cannot carry these torques within their activation bounds",
                );
            }
            ui.separator();
            ui.strong("Muscles (static optimization)");
            let mut order: Vec<usize> = (0..nm).collect();
            let a = pose.activations();
            order.sort_by(|&i, &j| a[j].total_cmp(&a[i]));
            egui::Grid::new("opensim muscles")
                .striped(true)
                .show(ui, |ui| {
                    for &m in order.iter().take(LISTED_MUSCLES) {
                        ui.label(RichText::new(&doc.muscles[m].name).small());
                        ui.add(
                            egui::ProgressBar::new(a[m].clamp(0.0, 1.0) as f32)
                                .desired_width(70.0)
                                .text(RichText::new(format!("{:.3}", a[m])).small()),
                        );
                        ui.label(RichText::new(format!("{:.1} N", pose.forces()[m])).small());
                        ui.label(
                            RichText::new(format!("{:.1} mm", 1e3 * pose.lengths()[m])).small(),
                        );
                        ui.end_row();
                    }
                });
            if nm > LISTED_MUSCLES {
                ui.label(
                    RichText::new(format!("... and {} more", nm - LISTED_MUSCLES))
                        .small()
                        .weak(),
                );
            }
        }
        if moved {
            self.stale = true;
        }
        if restart {
            self.start_analysis(cx);
        }
        if close {
            self.close(cx);
        } else {
            if self.stale {
                self.refresh(cx);
            }
            if frame {
                self.frame(cx);
            }
        }
        dialog
    }
}

/// Muscles drawn in the activation plot at most: the most active over the motion.
const PLOTTED_MUSCLES: usize = 6;

/// The activations over the motion of the muscles most active in it, with a cursor at the
/// state shown.
fn activation_plot(ui: &mut egui::Ui, run: &StaticOptimizationRun, now: Option<f64>) {
    let r = &run.result;
    let nm = r.muscles.len();
    if nm == 0 || r.times.is_empty() {
        return;
    }
    let peak = |m: usize| {
        r.activations
            .iter()
            .skip(m)
            .step_by(nm)
            .copied()
            .fold(0.0, f64::max)
    };
    let mut order: Vec<usize> = (0..nm).collect();
    order.sort_by(|&a, &b| peak(b).total_cmp(&peak(a)));
    order.truncate(PLOTTED_MUSCLES);
    let (t0, t1) = (r.times[0], r.times[r.times.len() - 1]);
    egui_plot::Plot::new("opensim activations")
        .height(150.0)
        .x_axis_label("time (s)")
        .y_axis_label("activation")
        .x_grid_spacer(super::motion::labelled_grid())
        .y_grid_spacer(super::motion::labelled_grid())
        .x_axis_formatter(super::motion::axis_number)
        .y_axis_formatter(super::motion::axis_number)
        .include_x(t0)
        .include_x(t1)
        .include_y(0.0)
        .allow_scroll(false)
        .legend(egui_plot::Legend::default())
        .show(ui, |plot| {
            for (k, &m) in order.iter().enumerate() {
                let points: Vec<[f64; 2]> = r
                    .times
                    .iter()
                    .enumerate()
                    .filter_map(|(row, &t)| Some([t, *r.activations.get(row * nm + m)?]))
                    .collect();
                plot.line(
                    egui_plot::Line::new(r.muscles[m].as_str(), points)
                        .color(super::motion::series_colour(k))
                        .width(1.6),
                );
            }
            if let Some(t) = now {
                plot.vline(egui_plot::VLine::new("now", t).color(egui::Color32::from_gray(200)));
            }
        });
    if !r.infeasible_rows.is_empty() {
        ui.colored_label(
            egui::Color32::from_rgb(230, 120, 80),
            format!(
                "{} of {} rows: the muscles cannot carry the torques",
                r.infeasible_rows.len(),
                r.times.len()
            ),
        );
    }
}
