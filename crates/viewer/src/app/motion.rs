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

use super::Ctx;
use super::jobs::Job;

/// A solved motion, ready for playback.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionClip {
    /// The scene file it came from.
    pub source: PathBuf,
    /// The body of the motion scene.
    pub body: BodySpec,
    /// DOF names of the motion model (columns of `q` and `torques_nm`).
    pub dof_names: Vec<String>,
    /// Grid times (s).
    pub times_s: Vec<f64>,
    /// Joint angles per grid time (row-major, `times x dof`).
    pub q: Vec<f64>,
    /// Joint torques per grid time (N m, row-major).
    pub torques_nm: Vec<f64>,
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
}

impl MotionClip {
    /// Number of DOF of the motion model.
    pub fn nv(&self) -> usize {
        self.dof_names.len()
    }

    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        self.times_s.last().copied().unwrap_or(0.0)
    }

    /// Joint angles and torques at time `t` (clamped to the clip), linearly interpolated
    /// between grid times, into `q` and `tau` (length [`MotionClip::nv`]).
    pub fn sample(&self, t: f64, q: &mut [f64], tau: &mut [f64]) {
        let n = self.nv();
        let k_max = self.times_s.len().saturating_sub(1);
        if n == 0 || q.len() < n || tau.len() < n || self.times_s.is_empty() {
            return;
        }
        let t = if t.is_finite() {
            t.clamp(0.0, self.duration_s())
        } else {
            0.0
        };
        let k = self
            .times_s
            .partition_point(|&x| x <= t)
            .saturating_sub(1)
            .min(k_max.saturating_sub(1));
        let (t0, t1) = (self.times_s[k], self.times_s[(k + 1).min(k_max)]);
        let f = if t1 > t0 {
            ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let k1 = (k + 1).min(k_max);
        for i in 0..n {
            q[i] = self.q[k * n + i] * (1.0 - f) + self.q[k1 * n + i] * f;
            tau[i] = self.torques_nm[k * n + i] * (1.0 - f) + self.torques_nm[k1 * n + i] * f;
        }
    }
}

/// Solves the motion scene at `path` (blocking) with the scene's iteration and time limits:
/// the clip, or the error as text. `progress` sees each iteration's report and stops the
/// solve by returning `Break` (the best trajectory so far is returned, status `Cancelled`).
pub fn solve_clip(
    path: &Path,
    progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
) -> Result<MotionClip, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read motion scene {}: {e}", path.display()))?;
    let scene = MotionScene::from_json(&text).map_err(|e| format!("in {}: {e}", path.display()))?;
    let mut compiled = scene
        .compile()
        .map_err(|e| format!("in {}: {e}", path.display()))?;
    let sol = solve_motion_cancellable(&mut compiled.problem, compiled.options, progress)
        .map_err(|e| format!("motion of {}: {e}", path.display()))?;
    let tr = sol.trajectory;
    Ok(MotionClip {
        source: path.to_path_buf(),
        body: scene.anthropometry.clone(),
        dof_names: tr.dof_names,
        times_s: tr.times_s,
        q: tr.q,
        torques_nm: tr.torques_nm,
        status: format!("{:?}", sol.report.status),
        iterations: sol.report.iterations,
        energy_j: tr.energy.total_j,
        max_violation: sol.report.max_violation,
        secs: sol.report.secs,
    })
}

/// The app's motion state: the file to solve, a running job, the solved clip and playback.
#[derive(Debug)]
pub struct MotionPanel {
    /// The motion scene file.
    pub path: String,
    /// The running solve, reporting each SQP iteration.
    job: Option<Job<MotionClip, MotionProgress>>,
    /// The solved motion.
    pub clip: Option<MotionClip>,
    /// Playback time (s).
    pub time_s: f64,
    /// Whether playback runs.
    pub playing: bool,
    /// Which third of the joints the torque plot shows (0: joints 1-7, 1: 8-14, 2: 15-21).
    pub plot_group: usize,
    /// The last error (bad file, failed solve).
    pub error: Option<String>,
    last_tick: Option<Instant>,
}

impl Default for MotionPanel {
    fn default() -> Self {
        MotionPanel {
            path: "assets/scenes/lift-9kg.json".into(),
            job: None,
            clip: None,
            time_s: 0.0,
            playing: false,
            plot_group: 0,
            error: None,
            last_tick: None,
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

    /// Stops a running solve (the worker ends at its next iteration; its result is dropped).
    pub fn cancel(&mut self) {
        self.job = None;
    }

    /// Takes a finished solve; advances playback. Call once per frame.
    pub fn poll(&mut self) -> MotionEvent {
        let mut event = MotionEvent::None;
        match Job::take_finished(&mut self.job) {
            Some(Ok(clip)) => {
                self.clip = Some(clip);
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
            && let Some(clip) = &self.clip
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
        if self.clip.is_some() {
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
        let Some(clip) = &self.clip else {
            return;
        };
        match event {
            MotionEvent::None => {}
            MotionEvent::Loaded => {
                if clip.body != cx.world.body {
                    let body = clip.body.clone();
                    if let Err(e) = cx.world.set_body(body) {
                        cx.report(e);
                        return;
                    }
                    cx.history.clear();
                }
                self.show_time(cx);
            }
            MotionEvent::Show => self.show_time(cx),
        }
    }

    /// Shows the clip at [`MotionPanel::time_s`] on the session (the drag and the solver
    /// stop).
    pub(super) fn show_time(&mut self, cx: &mut Ctx) {
        let Some(clip) = &self.clip else {
            return;
        };
        let n = clip.nv();
        let (mut q, mut tau) = (vec![0.0; n], vec![0.0; n]);
        clip.sample(self.time_s, &mut q, &mut tau);
        let names = clip.dof_names.clone();
        if let Err(e) = cx.world.show_motion_frame(&names, &q, &tau) {
            cx.report(e);
        }
        cx.view.drag = None;
        cx.solve.needs_solve = false;
    }

    /// The Motion section of the side panel (closed at first): [`MotionPanel::controls_ui`].
    pub(super) fn section_ui(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Motion")
            .default_open(false)
            .show(ui, |ui| self.controls_ui(ui));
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
        let Some(clip) = &self.clip else {
            return event;
        };
        let duration = clip.duration_s();
        ui.horizontal(|ui| {
            let label = if self.playing { "Pause" } else { "Play" };
            if ui.button(label).clicked() {
                if !self.playing && self.time_s >= duration {
                    self.time_s = 0.0;
                }
                self.playing = !self.playing;
                self.last_tick = None;
            }
            let r = ui.add(
                egui::Slider::new(&mut self.time_s, 0.0..=duration)
                    .suffix(" s")
                    .fixed_decimals(2),
            );
            if r.changed() {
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
            ui.label(
                egui::RichText::new(format!(
                    "{} · {} it · {:.0} J · {:.2} s solve · {} DOF · {}",
                    clip.status,
                    clip.iterations,
                    clip.energy_j,
                    clip.secs,
                    clip.nv(),
                    clip.source.display()
                ))
                .small(),
            );
        });
        let n = clip.nv();
        let (lo, hi) = (7 * self.plot_group, (7 * self.plot_group + 7).min(n));
        egui_plot::Plot::new("motion torques")
            .height(ui.available_height().clamp(80.0, 220.0))
            .legend(egui_plot::Legend::default())
            .x_axis_label("time (s)")
            .y_axis_label("torque (N m)")
            .allow_scroll(false)
            .show(ui, |plot| {
                for i in lo..hi {
                    let points: Vec<[f64; 2]> = clip
                        .times_s
                        .iter()
                        .enumerate()
                        .map(|(k, &t)| [t, clip.torques_nm[k * n + i]])
                        .collect();
                    plot.line(egui_plot::Line::new(
                        format!("{} {}", i + 1, clip.dof_names[i]),
                        points,
                    ));
                }
                plot.vline(egui_plot::VLine::new("now", self.time_s));
            });
        event
    }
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

    fn clip() -> MotionClip {
        MotionClip {
            source: PathBuf::new(),
            body: BodySpec::default(),
            dof_names: vec!["a".into(), "b".into()],
            times_s: vec![0.0, 0.5, 1.0],
            q: vec![0.0, 1.0, 1.0, 3.0, 2.0, 5.0],
            torques_nm: vec![10.0, 0.0, 20.0, 0.0, 40.0, -10.0],
            status: "Converged".into(),
            iterations: 3,
            energy_j: 1.0,
            max_violation: 0.0,
            secs: 0.1,
        }
    }

    #[test]
    fn sampling_interpolates_between_grid_times_and_clamps() {
        let c = clip();
        let (mut q, mut tau) = ([0.0; 2], [0.0; 2]);
        c.sample(0.25, &mut q, &mut tau);
        assert_eq!(q, [0.5, 2.0]);
        assert_eq!(tau, [15.0, 0.0]);
        c.sample(1.0, &mut q, &mut tau);
        assert_eq!(q, [2.0, 5.0]);
        c.sample(7.0, &mut q, &mut tau);
        assert_eq!(q, [2.0, 5.0]);
        c.sample(f64::NAN, &mut q, &mut tau);
        assert_eq!(q, [0.0, 1.0]);
        c.sample(0.75, &mut q, &mut tau);
        assert_eq!(tau, [30.0, -5.0]);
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
        assert!(p.clip.is_none());
        let e = p.error.as_deref().unwrap_or("");
        assert!(e.contains("/nonexistent/motion.json"), "{e}");
    }
}
