//! Motion prediction in the app: a motion scene (the CLI's `mannequin motion` format, e.g.
//! `assets/scenes/lift-9kg.json`) is solved on a worker thread while a progress bar shows the
//! solver's iterations, energy and violation; the result plays back on the avatar with a
//! timeline, and its torque profiles are plotted (egui_plot) with a cursor at the current
//! time.
//!
//! The motion model is a reduction of the full body (the 21-DOF upper body); playback puts its
//! DOF, by name, on the full body, every other DOF at zero (the reference standing posture,
//! as the reduction locks them).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use eframe::egui;
use optim::motion::scene::MotionScene;
use optim::motion::{MotionProgress, default_sqp_options, solve_motion_cancellable};
use optim::scene::BodySpec;
use stage::export::MotionClip;

use super::Ctx;
use super::jobs::Job;

/// A motion predicted in the app: the clip on the full body (the motion model's DOF by name,
/// every other DOF at zero, their torques per frame) with the solve's report.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedMotion {
    /// The scene file it came from.
    pub source: PathBuf,
    /// The body of the motion scene.
    pub body: BodySpec,
    /// The motion on the full body of `body`, with the motion model's DOF and torques.
    pub clip: MotionClip,
    /// Solver status (`Converged`, `MaxIterations`, ...).
    pub status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Metabolic energy (J).
    pub energy_j: f64,
    /// Largest constraint violation.
    pub max_violation: f64,
    /// Solve time (s).
    pub secs: f64,
    /// The mass carried through the motion (the scene's `load`), drawn during playback.
    pub load: Option<optim::motion::scene::MotionLoadSpec>,
}

/// Solves the motion scene at `path` (blocking) with the scene's iteration and time limits:
/// the motion on the full body of the scene's anthropometry, or the error as text.
/// `progress` sees each iteration's report and stops the solve by returning `Break` (the
/// best trajectory so far is returned, status `Cancelled`).
pub fn solve_clip(
    path: &Path,
    progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
) -> Result<PredictedMotion, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read motion scene {}: {e}", path.display()))?;
    let scene = MotionScene::from_json(&text).map_err(|e| format!("in {}: {e}", path.display()))?;
    let mut compiled = scene
        .compile()
        .map_err(|e| format!("in {}: {e}", path.display()))?;
    let sol = solve_motion_cancellable(&mut compiled.problem, compiled.options, progress)
        .map_err(|e| format!("motion of {}: {e}", path.display()))?;
    let tr = sol.trajectory;
    // The full body the motion model reduces: every DOF it locks stays at zero.
    let model = scene
        .anthropometry
        .anthropometry()
        .map_err(|e| e.to_string())
        .and_then(|a| skeleton::body::build_body(&a).map_err(|e| e.to_string()))
        .map_err(|e| format!("in {}: {e}", path.display()))?;
    let clip = MotionClip::from_named(
        &model,
        &model.zero_posture(),
        &tr.dof_names,
        &tr.times_s,
        &tr.q,
    )
    .and_then(|c| c.with_torques(tr.torques_nm))
    .map_err(|e| format!("motion of {}: {e}", path.display()))?;
    Ok(PredictedMotion {
        source: path.to_path_buf(),
        body: scene.anthropometry.clone(),
        clip,
        status: format!("{:?}", sol.report.status),
        iterations: sol.report.iterations,
        energy_j: tr.energy.total_j,
        max_violation: sol.report.max_violation,
        secs: sol.report.secs,
        load: scene.load.clone(),
    })
}

/// The app's motion state: the file to solve, a running job, the solved clip and playback.
#[derive(Debug)]
pub struct MotionPanel {
    /// The motion scene file.
    pub path: String,
    /// The running solve, reporting each SQP iteration.
    job: Option<Job<PredictedMotion, MotionProgress>>,
    /// The solved motion.
    pub motion: Option<PredictedMotion>,
    /// Playback time (s).
    pub time_s: f64,
    /// Whether playback runs.
    pub playing: bool,
    /// Which third of the joints the torque plot shows (0: joints 1-7, 1: 8-14, 2: 15-21).
    pub plot_group: usize,
    /// The last error (bad file, failed solve).
    pub error: Option<String>,
    last_tick: Option<Instant>,
    /// The shown frame's driven DOF values and torques (playback allocates nothing per
    /// frame).
    frame_q: Vec<f64>,
    frame_tau: Vec<f64>,
}

impl Default for MotionPanel {
    fn default() -> Self {
        MotionPanel {
            path: "assets/scenes/lift-9kg.json".into(),
            job: None,
            motion: None,
            time_s: 0.0,
            playing: false,
            plot_group: 0,
            error: None,
            last_tick: None,
            frame_q: Vec::new(),
            frame_tau: Vec::new(),
        }
    }
}

/// What the panel asks of the app after a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionEvent {
    /// Nothing.
    None,
    /// A new clip arrived: show it from its start (the body may change).
    Loaded,
    /// Show the clip at [`MotionPanel::time_s`].
    Show,
}

impl MotionPanel {
    /// Iteration count the progress bar is scaled to: the running solve's limit (the scene's
    /// or the default).
    fn iteration_limit(&self) -> usize {
        self.progress()
            .map(|p| p.max_iterations)
            .unwrap_or(default_sqp_options().max_iterations)
            .max(1)
    }

    /// The solved motion's clip, if any.
    pub fn clip(&self) -> Option<&MotionClip> {
        self.motion.as_ref().map(|m| &m.clip)
    }

    /// Whether a solve runs.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The latest report of a running solve.
    pub fn progress(&self) -> Option<MotionProgress> {
        self.job.as_ref().and_then(Job::progress)
    }

    /// Starts solving the motion scene at [`MotionPanel::path`] on a worker thread (a solve
    /// already running is abandoned).
    pub fn start(&mut self) {
        self.cancel();
        let path = PathBuf::from(self.path.trim());
        let name = format!("the motion solver for {}", path.display());
        let spawned = Job::spawn(&name, move |cx| {
            let mut progress = |r: &MotionProgress| {
                if cx.cancelled() {
                    return ControlFlow::Break(());
                }
                cx.report(*r);
                ControlFlow::Continue(())
            };
            solve_clip(&path, &mut progress)
        });
        match spawned {
            Ok(job) => {
                self.job = Some(job);
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot start the motion solver: {e}")),
        }
    }

    /// Play or pause (from the end, play starts again at the beginning).
    pub fn toggle_play(&mut self) {
        let duration = self.clip().map(MotionClip::duration_s).unwrap_or(0.0);
        if !self.playing && self.time_s >= duration {
            self.time_s = 0.0;
        }
        self.playing = !self.playing;
        self.last_tick = None;
    }

    /// Forgets the motion (another scene was opened): a running solve stops, the clip, its
    /// timeline and plots go.
    pub fn clear(&mut self) {
        self.cancel();
        self.motion = None;
        self.playing = false;
        self.time_s = 0.0;
        self.last_tick = None;
        self.error = None;
    }

    /// Whether the session shows a frame of the clip rather than a solved posture.
    pub fn shown(&self) -> bool {
        self.motion.is_some()
    }

    /// Stops a running solve (the worker ends at its next iteration; its result is dropped).
    pub fn cancel(&mut self) {
        self.job = None;
    }

    /// Takes a finished solve; advances playback. Call once per frame.
    pub fn poll(&mut self) -> MotionEvent {
        let mut event = MotionEvent::None;
        match Job::take_finished(&mut self.job) {
            Some(Ok(motion)) => {
                self.motion = Some(motion);
                self.time_s = 0.0;
                self.playing = true;
                self.last_tick = None;
                event = MotionEvent::Loaded;
            }
            Some(Err(e)) => self.error = Some(e),
            None => {}
        }
        if self.playing
            && event == MotionEvent::None
            && let Some(PredictedMotion { clip, .. }) = &self.motion
        {
            let now = Instant::now();
            let dt = self
                .last_tick
                .map(|t| now.duration_since(t).as_secs_f64())
                .unwrap_or(0.0);
            self.last_tick = Some(now);
            self.time_s += dt.min(0.1);
            if self.time_s >= clip.duration_s() {
                self.time_s = clip.duration_s();
                self.playing = false;
                self.last_tick = None;
            }
            event = MotionEvent::Show;
        }
        event
    }

    /// Whether the panel needs frames (a solve runs or playback plays).
    pub fn animating(&self) -> bool {
        self.running() || self.playing
    }

    /// The side panel's widgets: the scene file, predict/cancel, the progress bar, errors.
    pub fn controls_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Motion prediction");
        ui.label(
            egui::RichText::new(
                "A motion scene (the format of `mannequin motion`): the motion minimising \
                 metabolic energy between its end postures, played on the avatar.",
            )
            .small(),
        );
        ui.label("motion scene (File > Open motion scene... picks one)");
        ui.add(
            egui::TextEdit::singleline(&mut self.path)
                .hint_text("assets/scenes/lift-9kg.json")
                .desired_width(f32::INFINITY),
        );
        ui.horizontal(|ui| {
            if self.running() {
                if ui.button("Cancel").clicked() {
                    self.cancel();
                }
            } else if ui
                .button("Predict motion")
                .on_hover_text("Solve the motion scene (the format of `mannequin motion`)")
                .clicked()
            {
                self.start();
            }
        });
        if let Some(job) = &self.job {
            let (it, text) = match job.progress() {
                Some(p) => (
                    p.iteration,
                    format!(
                        "iteration {} · {:.1} J · violation {:.1e} · {:.1} s",
                        p.iteration, p.objective, p.max_violation, p.elapsed_s
                    ),
                ),
                None => (
                    0,
                    format!(
                        "posture prediction of the end postures · {:.1} s",
                        job.elapsed_s()
                    ),
                ),
            };
            ui.add(
                egui::ProgressBar::new((it as f32 / self.iteration_limit() as f32).min(1.0))
                    .text(text)
                    .animate(true),
            );
        }
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(255, 120, 100), e);
        }
        if self.motion.is_some() {
            ui.label(
                egui::RichText::new("the timeline and torque plot are below the viewport")
                    .small()
                    .weak(),
            );
        }
    }

    /// Per frame: a finished solve is loaded (the body changes to the motion's), playback
    /// advances and shows its frame.
    pub(super) fn update(&mut self, cx: &mut Ctx) {
        let event = self.poll();
        self.apply(event, cx);
    }

    /// Shows what `event` asks for on the session.
    fn apply(&mut self, event: MotionEvent, cx: &mut Ctx) {
        let Some(motion) = &self.motion else {
            return;
        };
        match event {
            MotionEvent::None => {}
            MotionEvent::Loaded => {
                if motion.body != cx.world.body {
                    let body = motion.body.clone();
                    if let Err(e) = cx.world.set_body(body) {
                        cx.report(e);
                        return;
                    }
                    cx.edits.body_changed();
                }
                // The carried mass, on the body it was solved for.
                cx.overlays.carried = motion
                    .load
                    .as_ref()
                    .and_then(|l| l.at.resolve(&cx.world.model).ok().map(|p| (p, l.mass_kg)));
                self.show_time(cx);
            }
            MotionEvent::Show => self.show_time(cx),
        }
    }

    /// Shows the clip at [`MotionPanel::time_s`] on the session (the drag and the solver
    /// stop).
    pub(super) fn show_time(&mut self, cx: &mut Ctx) {
        let Some(PredictedMotion { clip, .. }) = &self.motion else {
            return;
        };
        let n = clip.dof_names.len();
        // Sized once per clip: no allocation on later frames.
        self.frame_q.resize(n, 0.0);
        self.frame_tau.resize(n, 0.0);
        clip.sample_driven(self.time_s, &mut self.frame_q, &mut self.frame_tau);
        if let Err(e) = cx
            .world
            .show_motion_frame(&clip.dof_names, &self.frame_q, &self.frame_tau)
        {
            cx.report(e);
        }
        cx.view.drag = None;
        cx.solve.needs_solve = false;
    }

    /// The timeline panel below the viewport (with a clip): status, play/pause, the time
    /// slider and the torque profiles; a moved timeline shows its frame.
    pub(super) fn timeline_ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) {
        let event = self.timeline_widgets(ui);
        self.apply(event, cx);
    }

    /// The timeline panel's widgets (with a clip): status, play/pause, the time slider and the
    /// torque profiles with a cursor at the current time. Returns [`MotionEvent::Show`] when
    /// the user moved the timeline.
    fn timeline_widgets(&mut self, ui: &mut egui::Ui) -> MotionEvent {
        let mut event = MotionEvent::None;
        let Some(motion) = &self.motion else {
            return event;
        };
        let clip = &motion.clip;
        let duration = clip.duration_s();
        let mut toggle = false;
        ui.horizontal(|ui| {
            let label = if self.playing { "Pause" } else { "Play" };
            if ui.button(label).on_hover_text("Space").clicked() {
                toggle = true;
            }
            // The slider edits a copy: it rounds what it shows to its decimals, and that
            // rounding must not count as the user moving the timeline (playback would stop
            // itself). Only the user's own drag, click or keys on it move the time.
            let mut t = self.time_s;
            let r = ui.add(
                egui::Slider::new(&mut t, 0.0..=duration)
                    .suffix(" s")
                    .fixed_decimals(2),
            );
            let by_user = r.dragged() || r.clicked() || r.drag_stopped() || r.has_focus();
            if r.changed() && by_user {
                self.time_s = t.clamp(0.0, duration);
                self.playing = false;
                event = MotionEvent::Show;
            }
            egui::ComboBox::from_label("torques")
                .selected_text(group_label(self.plot_group))
                .show_ui(ui, |ui| {
                    for g in 0..3 {
                        ui.selectable_value(&mut self.plot_group, g, group_label(g));
                    }
                });
            let source = motion.source.display().to_string();
            ui.add(
                egui::Label::new(
                    egui::RichText::new(format!(
                        "{} · {} it · {:.0} J · {:.2} s solve · {} DOF · {source}",
                        motion.status,
                        motion.iterations,
                        motion.energy_j,
                        motion.secs,
                        clip.dof_names.len(),
                    ))
                    .small(),
                )
                .truncate(),
            )
            .on_hover_text(source);
        });
        let n = clip.dof_names.len();
        let (lo, hi) = (7 * self.plot_group, (7 * self.plot_group + 7).min(n));
        let height = ui.available_height().clamp(100.0, 240.0);
        // The legend is a column beside the plot, so it never covers the curves.
        ui.horizontal_top(|ui| {
            let legend_w = 190.0;
            let plot_w = (ui.available_width() - legend_w - 8.0).max(160.0);
            egui_plot::Plot::new("motion torques")
                .width(plot_w)
                .height(height)
                .x_axis_label("time (s)")
                .y_axis_label("torque (N m)")
                .y_axis_min_width(44.0)
                .x_grid_spacer(labelled_grid())
                .y_grid_spacer(labelled_grid())
                .x_axis_formatter(axis_number)
                .y_axis_formatter(axis_number)
                .include_x(0.0)
                .include_x(duration)
                .allow_scroll(false)
                .show(ui, |plot| {
                    for i in lo..hi {
                        let points: Vec<[f64; 2]> = clip
                            .times_s
                            .iter()
                            .enumerate()
                            .filter_map(|(k, &t)| Some([t, *clip.torques_nm.get(k * n + i)?]))
                            .collect();
                        plot.line(
                            egui_plot::Line::new(clip.dof_names[i].as_str(), points)
                                .color(series_colour(i - lo))
                                .width(1.8),
                        );
                    }
                    plot.vline(
                        egui_plot::VLine::new("now", self.time_s)
                            .color(egui::Color32::from_gray(200)),
                    );
                });
            ui.vertical(|ui| {
                ui.set_width(legend_w);
                for i in lo..hi {
                    ui.horizontal(|ui| {
                        let (r, _) =
                            ui.allocate_exact_size(egui::vec2(18.0, 10.0), egui::Sense::hover());
                        ui.painter().line_segment(
                            [r.left_center(), r.right_center()],
                            egui::Stroke::new(2.5, series_colour(i - lo)),
                        );
                        ui.label(egui::RichText::new(&clip.dof_names[i]).small());
                    });
                }
            });
        });
        if toggle {
            self.toggle_play();
        }
        event
    }
}

/// A grid of 1-2-5 steps with about four labelled marks over the visible range, so a short
/// plot keeps numbers on its axis (egui_plot's decimal grid labels only 0 for a range of
/// +-60).
pub fn labelled_grid() -> impl Fn(egui_plot::GridInput) -> Vec<egui_plot::GridMark> {
    egui_plot::uniform_grid_spacer(|input| {
        let (lo, hi) = input.bounds;
        let major = nice_step((hi - lo).abs() / 4.0);
        [major / 10.0, major / 2.0, major]
    })
}

/// An axis number as short as it can be without rounding a 1-2-5 mark away (egui_plot's
/// own formatter takes its decimals from the step and prints 0.5 as "0").
pub fn axis_number(mark: egui_plot::GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let v = mark.value;
    let text = format!("{v:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_owned()
    } else {
        text.to_owned()
    }
}

/// The smallest of 1, 2, 5 times a power of ten at or above `x` (1 for a bad `x`).
fn nice_step(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// The colour of the `k`-th curve of a plot (distinct on the dark theme).
pub(super) fn series_colour(k: usize) -> egui::Color32 {
    const C: [[u8; 3]; 7] = [
        [239, 83, 80],
        [66, 165, 245],
        [102, 187, 106],
        [255, 202, 40],
        [171, 71, 188],
        [38, 198, 218],
        [255, 138, 101],
    ];
    let c = C[k % C.len()];
    egui::Color32::from_rgb(c[0], c[1], c[2])
}

fn group_label(g: usize) -> &'static str {
    match g {
        0 => "joints 1-7",
        1 => "joints 8-14",
        _ => "joints 15-21",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(30.0), 50.0);
        assert_eq!(nice_step(20.0), 20.0);
        assert_eq!(nice_step(0.3), 0.5);
        assert_eq!(nice_step(7.0), 10.0);
        assert_eq!(nice_step(f64::NAN), 1.0);
        let mark = |value| egui_plot::GridMark {
            value,
            step_size: 0.5,
        };
        assert_eq!(axis_number(mark(0.5), &(0.0..=2.0)), "0.5");
        assert_eq!(axis_number(mark(-25.0), &(0.0..=2.0)), "-25");
        assert_eq!(axis_number(mark(-0.0), &(0.0..=2.0)), "0");
    }

    #[test]
    fn a_missing_file_is_an_error_message_not_a_panic() {
        let mut p = MotionPanel {
            path: "/nonexistent/motion.json".into(),
            ..MotionPanel::default()
        };
        p.start();
        let t0 = Instant::now();
        while p.running() && t0.elapsed().as_secs() < 30 {
            p.poll();
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(!p.running());
        assert!(p.motion.is_none());
        let e = p.error.as_deref().unwrap_or("");
        assert!(e.contains("/nonexistent/motion.json"), "{e}");
    }
}
