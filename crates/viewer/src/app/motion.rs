//! Motion prediction in the app: a motion scene (the CLI's `mannequin motion` format, e.g.
//! `assets/scenes/lift-9kg.json`) is solved on a worker thread while a progress bar shows the
//! solver's iterations, energy and violation; the result plays back on the avatar with a
//! timeline, and its torque profiles are plotted (egui_plot) with a cursor at the current
//! time.
//!
//! Its via points and end hand targets are handles in the viewport: dragging one re-plans the
//! motion on the worker thread while the mouse moves ([`optim::motion::scene::MotionSession`],
//! warm from the last motion with the solver's state; the latest edit wins: the edits made
//! while a re-plan runs are collapsed into the latest, re-planned from where the last one got;
//! a re-plan overtaken for longer than [`REPLAN_PATIENCE_S`] stops at its next iteration).
//! When the drag ends, the edited scene is solved cold, as `mannequin motion` solves it once
//! saved, so that the motion shown is the one the scene file gives everywhere.
//!
//! The motion model is a reduction of the full body (the 21-DOF upper body); playback puts its
//! DOF, by name, on the full body, every other DOF at zero (the reference standing posture,
//! as the reduction locks them).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use eframe::egui;
use glam::{DVec3, Vec3};
use optim::motion::scene::{MotionEdit, MotionEnd, MotionScene, MotionSession};
use optim::motion::{MotionProgress, MotionSolution, default_sqp_options};
use optim::scene::BodySpec;
use skeleton::Model;
use skeleton::kinematics::forward_kinematics;
use stage::export::MotionClip;

use super::Ctx;
use super::file_dialog::Purpose;
use super::jobs::{Job, JobContext};
use crate::extract::{MotionTargetKind, MotionTargetView};

/// How a motion was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveKind {
    /// A cold solve of the scene file (Predict motion).
    Cold,
    /// A warm re-plan after an edit, while dragging.
    Replanned,
    /// The cold solve of the edited scene after a drag ended (what the saved scene gives).
    EditedCold,
}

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
    /// The objective minimised (J for metabolic energy: its smoothed absolute values).
    pub objective: f64,
    /// Largest constraint violation.
    pub max_violation: f64,
    /// Solve time (s).
    pub secs: f64,
    /// The mass carried through the motion (the scene's `load`), drawn during playback.
    pub load: Option<optim::motion::scene::MotionLoadSpec>,
    /// How it was solved.
    pub kind: SolveKind,
    /// The path of the edited body point (the first via point's, else an end target's) on
    /// the clip's frames (world, m); empty without one.
    pub path: Vec<Vec3>,
}

/// What a motion job ends with: the session back (for the next re-plan), the full body it
/// plays on, the edit revision it includes and the motion or the error.
#[derive(Debug)]
struct Solved {
    session: Option<MotionSession>,
    body: Option<Arc<Model>>,
    revision: u64,
    motion: Result<PredictedMotion, String>,
}

/// The full body of the motion scene (every DOF the motion model locks stays at zero).
fn full_body(scene: &MotionScene) -> Result<Model, String> {
    scene
        .anthropometry
        .anthropometry()
        .map_err(|e| e.to_string())
        .and_then(|a| skeleton::body::build_body(&a).map_err(|e| e.to_string()))
}

/// The motion of `sol` on the full body `model`.
fn predicted(
    path: &Path,
    scene: &MotionScene,
    model: &Model,
    sol: MotionSolution,
    kind: SolveKind,
) -> Result<PredictedMotion, String> {
    let tr = sol.trajectory;
    let clip = MotionClip::from_named(
        model,
        &model.zero_posture(),
        &tr.dof_names,
        &tr.times_s,
        &tr.q,
    )
    .and_then(|c| c.with_torques(tr.torques_nm))
    .map_err(|e| format!("motion of {}: {e}", path.display()))?;
    // The path of the point an edit moves.
    let point = scene
        .via
        .first()
        .map(|v| &v.at.at)
        .or(scene.final_.hand.as_ref().map(|h| &h.at))
        .or(scene.initial.hand.as_ref().map(|h| &h.at))
        .and_then(|at| at.resolve(model).ok());
    let mut drawn = Vec::new();
    if let Some(p) = point {
        let mut data = skeleton::Data::new(model);
        for q in &clip.frames {
            if forward_kinematics(model, &mut data, q).is_ok() {
                drawn.push(
                    data.world_from_joint[p.joint]
                        .transform_point3(p.point_in_joint)
                        .as_vec3(),
                );
            }
        }
    }
    Ok(PredictedMotion {
        source: path.to_path_buf(),
        body: scene.anthropometry.clone(),
        clip,
        status: format!("{:?}", sol.report.status),
        iterations: sol.report.iterations,
        energy_j: tr.energy.total_j,
        objective: sol.objective,
        max_violation: sol.report.max_violation,
        secs: sol.report.secs,
        load: scene.load.clone(),
        kind,
        path: drawn,
    })
}

/// Solves the motion scene at `path` (blocking) with the scene's iteration and time limits:
/// the motion on the full body of the scene's anthropometry, or the error as text.
/// `progress` sees each iteration's report and stops the solve by returning `Break` (the
/// best trajectory so far is returned, status `Cancelled`).
pub fn solve_clip(
    path: &Path,
    progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
) -> Result<PredictedMotion, String> {
    solve_file(path, progress).and_then(|s| s.motion)
}

/// [`solve_clip`] with the session and the full body kept for re-plans.
fn solve_file(
    path: &Path,
    progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
) -> Result<Solved, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read motion scene {}: {e}", path.display()))?;
    let scene = MotionScene::from_json(&text).map_err(|e| format!("in {}: {e}", path.display()))?;
    let mut session =
        MotionSession::new(scene).map_err(|e| format!("in {}: {e}", path.display()))?;
    let model = full_body(session.scene()).map_err(|e| format!("in {}: {e}", path.display()))?;
    let motion = session
        .solve(progress)
        .map_err(|e| format!("motion of {}: {e}", path.display()))
        .and_then(|sol| predicted(path, session.scene(), &model, sol, SolveKind::Cold));
    Ok(Solved {
        session: Some(session),
        body: Some(Arc::new(model)),
        revision: 0,
        motion,
    })
}

/// How long a re-plan that newer edits have overtaken may go on before it is stopped (s):
/// shorter re-plans finish and are shown, so that the motion follows a drag that never
/// pauses; a longer one gives way to the latest edit.
pub const REPLAN_PATIENCE_S: f64 = 0.1;

/// The progress callback of a motion job: reports each iteration, stops once cancelled.
fn reporter(
    cx: &JobContext<MotionProgress>,
) -> impl FnMut(&MotionProgress) -> ControlFlow<()> + '_ {
    move |r: &MotionProgress| {
        if cx.cancelled() {
            return ControlFlow::Break(());
        }
        cx.report(*r);
        ControlFlow::Continue(())
    }
}

/// A target of the motion that a drag moves.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionTarget {
    /// The edit it makes (with the target's current position).
    pub edit: MotionEdit,
    /// Where it is (world, m).
    pub position: DVec3,
}

impl MotionTarget {
    fn moved_to(&self, p: DVec3) -> MotionEdit {
        match self.edit {
            MotionEdit::Via { index, .. } => MotionEdit::Via { index, target: p },
            MotionEdit::EndTarget { end, .. } => MotionEdit::EndTarget { end, target: p },
        }
    }

    fn view(&self) -> MotionTargetView {
        let (kind, label) = match self.edit {
            MotionEdit::Via { index, .. } => {
                (MotionTargetKind::Via, format!("via point {}", index + 1))
            }
            MotionEdit::EndTarget {
                end: MotionEnd::Initial,
                ..
            } => (MotionTargetKind::Initial, "start target".to_owned()),
            MotionEdit::EndTarget {
                end: MotionEnd::Final,
                ..
            } => (MotionTargetKind::Final, "end target".to_owned()),
        };
        MotionTargetView {
            position: self.position.as_vec3(),
            kind,
            label,
        }
    }
}

/// The app's motion state: the file to solve, a running job, the solved clip and playback,
/// the edited scene and its re-plans.
#[derive(Debug)]
pub struct MotionPanel {
    /// The motion scene file.
    pub path: String,
    /// The running solve, reporting each SQP iteration.
    job: Option<Job<Solved, MotionProgress>>,
    /// What the running job does.
    job_kind: SolveKind,
    /// The solved motion.
    pub motion: Option<PredictedMotion>,
    /// Playback time (s).
    pub time_s: f64,
    /// Whether playback runs.
    pub playing: bool,
    /// Which group of seven joints the torque plot shows (0: the first seven with torques,
    /// 1: the next seven, ...; the unactuated pelvis of a motion on both feet is left out).
    pub plot_group: usize,
    /// The last error (bad file, failed solve).
    pub error: Option<String>,
    last_tick: Option<Instant>,
    /// The shown frame's driven DOF values and torques (playback allocates nothing per
    /// frame).
    frame_q: Vec<f64>,
    frame_tau: Vec<f64>,
    /// The edited scene and its solver state, while no job holds it.
    session: Option<MotionSession>,
    /// The full body the motion plays on.
    body: Option<Arc<Model>>,
    /// The scene with every edit so far (what Save writes).
    scene: Option<MotionScene>,
    /// The draggable targets, where the user put them.
    targets: Vec<MotionTarget>,
    /// Edits not yet given to a re-plan (the latest per target).
    pending: Vec<(usize, MotionEdit)>,
    /// Edits made so far; a result that does not include the latest is not shown.
    revision: u64,
    /// The revision the running job includes.
    job_revision: u64,
    /// A drag ended: solve the edited scene cold once the re-plans are done.
    final_wanted: bool,
    /// The scene has edits that were not saved.
    pub edited: bool,
}

impl Default for MotionPanel {
    fn default() -> Self {
        MotionPanel {
            path: "assets/scenes/lift-9kg.json".into(),
            job: None,
            job_kind: SolveKind::Cold,
            motion: None,
            time_s: 0.0,
            playing: false,
            plot_group: 0,
            error: None,
            last_tick: None,
            frame_q: Vec::new(),
            frame_tau: Vec::new(),
            session: None,
            body: None,
            scene: None,
            targets: Vec::new(),
            pending: Vec::new(),
            revision: 0,
            job_revision: 0,
            final_wanted: false,
            edited: false,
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
    /// A re-planned clip arrived: show it at the current time.
    Replanned,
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

    /// Whether a solve runs or edits wait for one (the motion shown is not yet the edited
    /// scene's).
    pub fn busy(&self) -> bool {
        self.job.is_some() || !self.pending.is_empty() || self.final_wanted
    }

    /// What the running job does.
    pub fn job_kind(&self) -> Option<SolveKind> {
        self.job.as_ref().map(|_| self.job_kind)
    }

    /// The latest report of a running solve.
    pub fn progress(&self) -> Option<MotionProgress> {
        self.job.as_ref().and_then(Job::progress)
    }

    /// The targets a drag can move (via points, end hand targets), where they are now.
    pub fn targets(&self) -> &[MotionTarget] {
        &self.targets
    }

    /// The scene with its edits (what Save writes), once a motion was predicted.
    pub fn scene(&self) -> Option<&MotionScene> {
        self.scene.as_ref()
    }

    /// Starts solving the motion scene at [`MotionPanel::path`] on a worker thread (a solve
    /// already running is abandoned, and so are the edits of the last scene).
    pub fn start(&mut self) {
        self.clear();
        let path = PathBuf::from(self.path.trim());
        let name = format!("the motion solver for {}", path.display());
        let spawned = Job::spawn(&name, move |cx| {
            let mut progress = reporter(cx);
            solve_file(&path, &mut progress)
        });
        self.spawned(spawned, SolveKind::Cold);
    }

    fn spawned(&mut self, job: std::io::Result<Job<Solved, MotionProgress>>, kind: SolveKind) {
        match job {
            Ok(job) => {
                self.job = Some(job);
                self.job_kind = kind;
                self.job_revision = self.revision;
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot start the motion solver: {e}")),
        }
    }

    /// Target `i` dragged to `position`: the handle follows at once and the motion is
    /// re-planned (warm) as soon as the worker is free; a re-plan under way for an older
    /// position stops at its next iteration.
    pub fn drag_target(&mut self, i: usize, position: DVec3) {
        let Some(t) = self.targets.get_mut(i) else {
            return;
        };
        if !position.is_finite() || t.position == position {
            return;
        }
        t.position = position;
        let edit = t.moved_to(position);
        t.edit = edit;
        if let Some(scene) = &mut self.scene {
            match edit {
                MotionEdit::Via { index, target } => {
                    if let Some(v) = scene.via.get_mut(index) {
                        v.at.target = target;
                    }
                }
                MotionEdit::EndTarget { end, target } => {
                    let spec = match end {
                        MotionEnd::Initial => &mut scene.initial,
                        MotionEnd::Final => &mut scene.final_,
                    };
                    if let Some(h) = &mut spec.hand {
                        h.target = target;
                    }
                }
            }
        }
        self.pending.retain(|(k, _)| *k != i);
        self.pending.push((i, edit));
        self.revision += 1;
        self.edited = true;
        self.kick();
    }

    /// The drag of a target ended: once the re-plans are done, the edited scene is solved
    /// cold (as `mannequin motion` solves the saved scene).
    pub fn drag_released(&mut self) {
        if self.revision > 0 {
            self.final_wanted = true;
            self.kick();
        }
    }

    /// Gives the worker what is waiting: a re-plan of the pending edits, or the cold solve
    /// after a drag. A running re-plan that newer edits overtake goes on to its end (its
    /// motion is shown, the next re-plan starts from it) unless it has run for
    /// [`REPLAN_PATIENCE_S`]; the cold solve after a drag stops at once for a new edit.
    fn kick(&mut self) {
        if let Some(job) = &self.job {
            let overtaken = self.job_revision != self.revision;
            let stop = match self.job_kind {
                SolveKind::Cold => false,
                SolveKind::Replanned => overtaken && job.elapsed_s() > REPLAN_PATIENCE_S,
                SolveKind::EditedCold => overtaken,
            };
            if stop {
                job.cancel();
            }
            return;
        }
        let Some(mut session) = self.session.take() else {
            return;
        };
        let Some(body) = self.body.clone() else {
            self.session = Some(session);
            return;
        };
        let path = PathBuf::from(self.path.trim());
        let revision = self.revision;
        if !self.pending.is_empty() {
            let edits: Vec<MotionEdit> = self.pending.drain(..).map(|(_, e)| e).collect();
            let spawned = Job::spawn("the motion re-planner", move |cx| {
                let mut progress = reporter(cx);
                let mut motion = Ok(());
                for e in edits {
                    if let Err(err) = session.apply(e) {
                        motion = Err(err.to_string());
                    }
                }
                let motion = motion.and_then(|()| {
                    session
                        .solve(&mut progress)
                        .map_err(|e| e.to_string())
                        .and_then(|sol| {
                            predicted(&path, session.scene(), &body, sol, SolveKind::Replanned)
                        })
                });
                Ok(Solved {
                    session: Some(session),
                    body: Some(body),
                    revision,
                    motion,
                })
            });
            self.spawned(spawned, SolveKind::Replanned);
        } else if self.final_wanted {
            self.final_wanted = false;
            let spawned = Job::spawn("the motion solver", move |cx| {
                let mut progress = reporter(cx);
                let mut cold = match MotionSession::new(session.scene().clone()) {
                    Ok(c) => c,
                    Err(e) => {
                        return Ok(Solved {
                            session: Some(session),
                            body: Some(body),
                            revision,
                            motion: Err(e.to_string()),
                        });
                    }
                };
                let sol = cold.solve(&mut progress);
                // Stopped by a newer edit: the warm session goes on from where it was.
                let stopped = cx.cancelled();
                let motion = sol.map_err(|e| e.to_string()).and_then(|sol| {
                    predicted(&path, cold.scene(), &body, sol, SolveKind::EditedCold)
                });
                Ok(Solved {
                    session: Some(if stopped { session } else { cold }),
                    body: Some(body),
                    revision,
                    motion,
                })
            });
            self.spawned(spawned, SolveKind::EditedCold);
        } else {
            self.session = Some(session);
        }
    }

    /// Writes the edited scene to `path` (JSON, atomically).
    pub fn save_scene(&mut self, path: &Path) -> Result<(), String> {
        let Some(scene) = &self.scene else {
            return Err("no motion scene to save: predict a motion first".into());
        };
        let text = serde_json::to_string_pretty(scene).map_err(|e| e.to_string())?;
        stage::io::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())?;
        self.path = path.display().to_string();
        self.edited = false;
        Ok(())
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
    /// timeline and plots go, and so do the edited scene and its targets.
    pub fn clear(&mut self) {
        self.cancel();
        self.motion = None;
        self.playing = false;
        self.time_s = 0.0;
        self.last_tick = None;
        self.error = None;
        self.session = None;
        self.scene = None;
        self.targets.clear();
        self.pending.clear();
        self.final_wanted = false;
        self.edited = false;
    }

    /// Whether the session shows a frame of the clip rather than a solved posture.
    pub fn shown(&self) -> bool {
        self.motion.is_some()
    }

    /// Stops a running solve (the worker ends at its next iteration; its result is dropped,
    /// and with a re-plan the edited scene's solver state: Predict motion starts again).
    pub fn cancel(&mut self) {
        self.job = None;
        if self.session.is_none() {
            self.pending.clear();
            self.final_wanted = false;
        }
    }

    /// Takes a finished solve, gives the worker what waits; advances playback. Call once per
    /// frame.
    pub fn poll(&mut self) -> MotionEvent {
        let mut event = MotionEvent::None;
        let kind = self.job_kind;
        match Job::take_finished(&mut self.job) {
            Some(Ok(solved)) => {
                if solved.session.is_some() {
                    self.session = solved.session;
                }
                if solved.body.is_some() {
                    self.body = solved.body;
                }
                // A result that misses a later edit is shown if it is a converged re-plan
                // (the next re-plan follows from it); a stopped one is not.
                let current = solved.revision == self.revision;
                let shown = |m: &PredictedMotion| {
                    current || (m.kind == SolveKind::Replanned && m.status == "Converged")
                };
                match solved.motion {
                    Ok(motion) if shown(&motion) => {
                        if kind == SolveKind::Cold {
                            self.time_s = 0.0;
                            self.playing = true;
                            self.last_tick = None;
                            event = MotionEvent::Loaded;
                        } else {
                            self.time_s = self.time_s.min(motion.clip.duration_s());
                            event = MotionEvent::Replanned;
                        }
                        self.motion = Some(motion);
                        self.error = None;
                    }
                    Ok(_) => {}
                    Err(e) => self.error = Some(e),
                }
                if let Some(session) = &self.session
                    && self.pending.is_empty()
                    && current
                {
                    // The targets and the scene as solved (an edit that failed snaps back).
                    self.scene = Some(session.scene().clone());
                    self.targets = session
                        .edit_targets()
                        .into_iter()
                        .map(|(edit, position)| MotionTarget { edit, position })
                        .collect();
                }
                self.kick();
            }
            Some(Err(e)) => {
                self.error = Some(e);
                self.pending.clear();
                self.final_wanted = false;
            }
            None => self.kick(),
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

    /// Whether the panel needs frames (a solve runs, edits wait or playback plays).
    pub fn animating(&self) -> bool {
        self.busy() || self.playing
    }

    /// The side panel's widgets: the scene file, predict/cancel, the progress bar, errors,
    /// saving the edited scene. Returns a file dialog to open.
    pub fn controls_ui(&mut self, ui: &mut egui::Ui) -> Option<(Purpose, PathBuf)> {
        let mut dialog = None;
        ui.strong("Motion prediction");
        ui.label(
            egui::RichText::new(
                "A motion scene (the format of `mannequin motion`): the motion minimising \
                 metabolic energy between its end postures, played on the avatar. Drag its \
                 via points and end targets in the viewport: the motion is re-planned while \
                 you drag.",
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
                .on_hover_text(if self.edited {
                    "Solve the motion scene file again: the moved targets, not yet saved, are \
                     dropped"
                } else {
                    "Solve the motion scene (the format of `mannequin motion`)"
                })
                .clicked()
            {
                self.start();
            }
            if self.scene.is_some() {
                let label = if self.edited {
                    "Save motion scene... *"
                } else {
                    "Save motion scene..."
                };
                if ui
                    .button(label)
                    .on_hover_text("Save the scene with its moved targets (JSON)")
                    .clicked()
                {
                    dialog = Some((Purpose::SaveMotionScene, PathBuf::from(self.path.trim())));
                }
            }
        });
        if let Some(job) = &self.job {
            let what = match self.job_kind {
                SolveKind::Cold => "",
                SolveKind::Replanned => "re-planning (warm) · ",
                SolveKind::EditedCold => "the edited scene, cold · ",
            };
            let (it, text) = match job.progress() {
                Some(p) => (
                    p.iteration,
                    format!(
                        "{what}iteration {} · {:.1} J · violation {:.1e} · {:.2} s",
                        p.iteration, p.objective, p.max_violation, p.elapsed_s
                    ),
                ),
                None => (
                    0,
                    format!(
                        "{what}posture prediction of the end postures · {:.1} s",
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
        if self.edited {
            ui.label(
                egui::RichText::new(
                    "moved targets not saved: Save motion scene... keeps them (Predict motion \
                     reads the file again)",
                )
                .small()
                .color(egui::Color32::from_rgb(255, 200, 120)),
            );
        }
        if self.motion.is_some() {
            ui.label(
                egui::RichText::new("the timeline and torque plot are below the viewport")
                    .small()
                    .weak(),
            );
        }
        dialog
    }

    /// Per frame: a finished solve is loaded (the body changes to the motion's), playback
    /// advances and shows its frame; the targets and the hand path go to the overlays.
    pub(super) fn update(&mut self, cx: &mut Ctx) {
        let event = self.poll();
        self.apply(event, cx);
        let targets = &mut cx.overlays.motion_targets;
        if targets.len() != self.targets.len()
            || targets
                .iter()
                .zip(&self.targets)
                .any(|(v, t)| v.position != t.position.as_vec3())
        {
            *targets = self.targets.iter().map(MotionTarget::view).collect();
        }
        let path = self
            .motion
            .as_ref()
            .map(|m| m.path.as_slice())
            .unwrap_or(&[]);
        if cx.overlays.motion_path.as_slice() != path {
            cx.overlays.motion_path = path.to_vec();
        }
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
            MotionEvent::Replanned | MotionEvent::Show => self.show_time(cx),
        }
    }

    /// Shows the clip at [`MotionPanel::time_s`] on the session (a hot-point drag and the
    /// posture solver stop; a motion target's drag goes on).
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
        if !matches!(
            cx.view.drag.map(|d| d.handle),
            Some(crate::extract::HandleId::MotionTarget(_))
        ) {
            cx.view.drag = None;
        }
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
        let mut shown: Vec<usize> = Vec::new();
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
            // The joints with torques: on both feet the ground carries the pelvis, whose six
            // DOF have none.
            let nv = clip.dof_names.len();
            let plotted: Vec<usize> = (0..nv)
                .filter(|&i| {
                    (0..clip.times_s.len())
                        .any(|k| clip.torques_nm.get(k * nv + i).is_some_and(|t| *t != 0.0))
                })
                .collect();
            let groups = plotted.len().div_ceil(7).max(1);
            self.plot_group = self.plot_group.min(groups - 1);
            egui::ComboBox::from_label("torques")
                .selected_text(group_label(&plotted, self.plot_group))
                .show_ui(ui, |ui| {
                    for g in 0..groups {
                        ui.selectable_value(&mut self.plot_group, g, group_label(&plotted, g));
                    }
                });
            shown = plotted;
            let source = motion.source.display().to_string();
            ui.add(
                egui::Label::new(
                    egui::RichText::new(format!(
                        "{} · {} it · {:.1} J · {:.0} ms {} · {} DOF · {source}{}",
                        motion.status,
                        motion.iterations,
                        motion.energy_j,
                        motion.secs * 1e3,
                        match motion.kind {
                            SolveKind::Cold => "solve",
                            SolveKind::Replanned => "warm re-plan",
                            SolveKind::EditedCold => "cold solve of the edited scene",
                        },
                        clip.dof_names.len(),
                        if self.edited {
                            " (edited, unsaved)"
                        } else {
                            ""
                        },
                    ))
                    .small(),
                )
                .truncate(),
            )
            .on_hover_text(source);
        });
        let n = clip.dof_names.len();
        let (lo, hi) = (
            (7 * self.plot_group).min(shown.len()),
            (7 * self.plot_group + 7).min(shown.len()),
        );
        let shown = &shown[lo..hi];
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
                    for (slot, &i) in shown.iter().enumerate() {
                        let points: Vec<[f64; 2]> = clip
                            .times_s
                            .iter()
                            .enumerate()
                            .filter_map(|(k, &t)| Some([t, *clip.torques_nm.get(k * n + i)?]))
                            .collect();
                        plot.line(
                            egui_plot::Line::new(clip.dof_names[i].as_str(), points)
                                .color(series_colour(slot))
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
                for (slot, &i) in shown.iter().enumerate() {
                    ui.horizontal(|ui| {
                        let (r, _) =
                            ui.allocate_exact_size(egui::vec2(18.0, 10.0), egui::Sense::hover());
                        ui.painter().line_segment(
                            [r.left_center(), r.right_center()],
                            egui::Stroke::new(2.5, series_colour(slot)),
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

/// "joints a-b" of group `g` of seven among the `plotted` joints (1-based).
fn group_label(plotted: &[usize], g: usize) -> String {
    let lo = 7 * g + 1;
    let hi = (7 * g + 7).min(plotted.len());
    format!("joints {lo}-{hi}")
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
