//! Muscle stress in the app (NURBS finite elements, [`muscle::fem`]): the passive and active
//! force-extension curves of a catalogue muscle (the founding paper's Fig. 18), computed on a
//! worker thread with a progress bar and plotted; and the live stress overlay: the muscle's
//! solid laid along its line on the avatar at the posture's fibre stretch and activation,
//! its surface coloured by von Mises stress, following the posture. The schedule and the
//! solves are [`stage::stress_overlay`]'s; here they run as [`Job`]s, each frame only
//! handing out work and taking results (it never waits for a solve).

use std::time::Instant;

use eframe::egui;
use muscle::fem::force_length::{
    ForceLengthPoint, MuscleProblem, force_length_curves_with_progress,
};
use muscle::fem::fusiform::{MUSCLES, build_fusiform};
use muscle::fem::{FemOptions, MuscleMaterial};
use stage::stress_overlay::{LiveStress, StressDone, StressLevel, StressTarget, catalogue_entry};

pub use stage::stress_overlay::{StressOverlay, SurfaceStress};

use super::Ctx;
use super::jobs::Job;

/// Mesh of the force-extension sweep's solid: one span across, eight along (the CLI's
/// default).
const SPANS: (usize, usize) = (1, 8);

/// The app's muscle-stress state.
pub struct StressPanel {
    /// Catalogue muscle.
    pub muscle: &'static str,
    /// Activation of the active force-extension curve.
    pub activation: f64,
    /// The running sweep; it reports the stretches done (done, total).
    job: Option<Job<Vec<ForceLengthPoint>, (usize, usize)>>,
    /// The last force-extension curves.
    pub curves: Option<Vec<ForceLengthPoint>>,
    /// The last error.
    pub error: Option<String>,
    /// The live overlay is on.
    live_on: bool,
    /// Its solids being compiled, on a worker.
    starting: Option<Job<LiveStress>>,
    /// Its schedule, once compiled.
    live: Option<LiveStress>,
    /// Its solves out on workers (one per mesh level at most).
    solves: Vec<Job<StressDone>>,
    /// The schedule's clock.
    epoch: Instant,
}

impl std::fmt::Debug for StressPanel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StressPanel")
            .field("muscle", &self.muscle)
            .field("activation", &self.activation)
            .field("running", &self.job.is_some())
            .field("live", &self.live_on)
            .finish()
    }
}

impl Default for StressPanel {
    fn default() -> Self {
        StressPanel {
            muscle: "biceps_long",
            activation: 1.0,
            job: None,
            curves: None,
            error: None,
            live_on: false,
            starting: None,
            live: None,
            solves: Vec::new(),
            epoch: Instant::now(),
        }
    }
}

impl StressPanel {
    /// Whether the force-extension sweep runs.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Whether the live overlay is on.
    pub fn live(&self) -> bool {
        self.live_on
    }

    /// Whether a live solve runs on a worker (or the solids are being compiled).
    pub fn live_busy(&self) -> bool {
        self.starting.is_some() || !self.solves.is_empty()
    }

    /// Whether the live overlay shows the fine solid's field of the posture shown.
    pub fn live_settled(&self) -> bool {
        self.live.as_ref().is_some_and(LiveStress::settled)
    }

    /// Progress of a running sweep (done, total).
    pub fn progress(&self) -> Option<(usize, usize)> {
        self.job.as_ref().and_then(Job::progress)
    }

    /// Starts the force-extension sweep (stretch 0.8 to 1.3 in 6 steps).
    pub fn start_curves(&mut self) {
        let (entry, activation) = (catalogue_entry(self.muscle), self.activation);
        let spawned = Job::spawn("the FEM solve", move |cx| {
            let solid = build_fusiform(&entry.spec(SPANS.0, SPANS.1)).map_err(|e| e.to_string())?;
            let problem =
                MuscleProblem::new(solid, MuscleMaterial::default(), FemOptions::default())
                    .map_err(|e| e.to_string())?;
            let stretches: Vec<f64> = (0..6).map(|k| 0.8 + 0.1 * k as f64).collect();
            force_length_curves_with_progress(
                &problem,
                &stretches,
                activation,
                &mut |done, total, _| cx.report((done, total)),
            )
            .map_err(|e| e.to_string())
        });
        match spawned {
            Ok(job) => {
                self.job = Some(job);
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot start the FEM solve: {e}")),
        }
    }

    /// Turns the live overlay on (its solids compiled on a worker) or off.
    pub fn set_live(&mut self, on: bool) {
        self.live_on = on;
        self.live = None;
        self.starting = None;
        self.solves.clear();
        if !on {
            return;
        }
        let muscle = self.muscle;
        match Job::spawn("the stress solids", move |_| {
            LiveStress::new(muscle).map_err(|e| e.to_string())
        }) {
            Ok(job) => {
                self.starting = Some(job);
                self.error = None;
            }
            Err(e) => {
                self.live_on = false;
                self.error = Some(format!("cannot start the FEM solve: {e}"));
            }
        }
    }

    /// One frame of the live overlay: the posture's target to the schedule, its work out to
    /// workers, their results back; returns whether the overlay changed. Waits for nothing.
    fn live_frame(&mut self, cx: &mut Ctx) -> bool {
        if let Some(r) = Job::take_finished(&mut self.starting) {
            match r {
                Ok(live) => self.live = Some(live),
                Err(e) => {
                    self.error = Some(e);
                    self.live_on = false;
                }
            }
        }
        let Some(live) = &mut self.live else {
            return false;
        };
        cx.world.set_muscles_shown(true);
        let now = self.epoch.elapsed().as_secs_f64();
        let mut changed = live.set_target(StressTarget::of_session(cx.world, live.muscle()), now);
        let mut k = 0;
        while k < self.solves.len() {
            match self.solves[k].poll() {
                Some(Ok(done)) => {
                    changed |= live.finish(done);
                    self.solves.swap_remove(k);
                }
                Some(Err(e)) => {
                    // A solid lost with its worker: the overlay stops.
                    self.error = Some(e);
                    self.live_on = false;
                    self.live = None;
                    self.solves.clear();
                    return true;
                }
                None => k += 1,
            }
        }
        while let Some(work) = live.next_work(now) {
            match Job::spawn("the stress solve", move |_| Ok(work.run())) {
                Ok(job) => self.solves.push(job),
                Err(e) => {
                    self.error = Some(format!("cannot start the FEM solve: {e}"));
                    self.live_on = false;
                    self.live = None;
                    self.solves.clear();
                    return true;
                }
            }
        }
        changed
    }

    /// The panel's widgets.
    pub fn ui(&mut self, ui: &mut egui::Ui, overlay: Option<&StressOverlay>) {
        let before = self.muscle;
        egui::ComboBox::from_label("muscle solid")
            .selected_text(self.muscle)
            .show_ui(ui, |ui| {
                for m in MUSCLES {
                    ui.selectable_value(&mut self.muscle, m.name, m.name);
                }
            });
        if self.muscle != before && self.live_on {
            self.set_live(true);
        }
        let mut live = self.live_on;
        if ui
            .checkbox(&mut live, "Stress on the body")
            .on_hover_text(
                "The solid along the muscle's line, von Mises stress, following the posture: \
                 its fibre stretch from the line's length, its activation from the muscle \
                 activations; a coarse solid at once, a fine one when the posture rests",
            )
            .changed()
        {
            self.set_live(live);
        }
        ui.horizontal(|ui| {
            ui.add(
                egui::Slider::new(&mut self.activation, 0.0..=1.0).text("activation of the curves"),
            );
            if self.running() {
                ui.spinner();
            } else if ui
                .button("Force-extension curves")
                .on_hover_text(
                    "Passive and active tension at the activation, stretch 0.8 to 1.3 (Fig. 18)",
                )
                .clicked()
            {
                self.start_curves();
            }
        });
        if let Some((d, t)) = self.progress() {
            ui.add(
                egui::ProgressBar::new(d as f32 / t.max(1) as f32).text(format!("stretch {d}/{t}")),
            );
        }
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(255, 120, 100), e);
        }
        if self.live_on && overlay.is_none() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(egui::RichText::new("solving the muscle solid").small());
            });
        }
        if let Some(o) = overlay {
            let level = match o.level {
                StressLevel::Coarse => "coarse",
                StressLevel::Fine => "fine",
            };
            ui.label(
                egui::RichText::new(format!(
                    "{} at stretch {:.3}, activation {:.2}: force {:.0} N, von Mises median {:.0} \
                     kPa, 95th percentile {:.0} kPa; {level} solid, {} Newton iterations{}, \
                     {:.0} ms{}",
                    o.muscle,
                    o.stretch,
                    o.activation,
                    o.force_n,
                    o.median_von_mises_pa / 1e3,
                    o.p95_von_mises_pa / 1e3,
                    o.newton_iterations,
                    if o.warm { " from the last state" } else { "" },
                    o.solve_s * 1e3,
                    if o.converged { "" } else { " (not converged)" }
                ))
                .small(),
            );
        }
        if let Some(c) = &self.curves {
            let line = |f: fn(&ForceLengthPoint) -> f64| -> Vec<[f64; 2]> {
                c.iter().map(|p| [p.stretch, f(p)]).collect()
            };
            // The CLI's colours (`mannequin stress --png`): active red, passive blue.
            use stage::report::curve_colours as cc;
            let rgb = |c: [u8; 3]| egui::Color32::from_rgb(c[0], c[1], c[2]);
            egui_plot::Plot::new("force extension")
                .height(180.0)
                .legend(egui_plot::Legend::default().position(egui_plot::Corner::LeftTop))
                .x_axis_label("stretch L/L0")
                .y_axis_label("force (N)")
                .y_axis_min_width(40.0)
                .y_grid_spacer(super::motion::labelled_grid())
                .y_axis_formatter(super::motion::axis_number)
                .allow_scroll(false)
                .show(ui, |plot| {
                    plot.line(
                        egui_plot::Line::new("active", line(|p| p.active_force_n))
                            .color(rgb(cc::ACTIVE)),
                    );
                    plot.line(
                        egui_plot::Line::new("passive", line(|p| p.passive_force_n))
                            .color(rgb(cc::PASSIVE)),
                    );
                    plot.line(
                        egui_plot::Line::new(
                            "active - passive",
                            line(|p| p.active_force_n - p.passive_force_n),
                        )
                        .color(rgb(cc::DIFFERENCE)),
                    );
                });
        }
        ui.label(
            egui::RichText::new("isogeometric FEM, Blemker 2005 material (crates/muscle/src/fem)")
                .small()
                .weak(),
        );
    }
}

impl StressPanel {
    /// Per frame: the finished curves taken; the live overlay's frame
    /// ([`crate::extract::Overlays::stress`] follows it); frames go on while a computation
    /// runs.
    pub(super) fn update(&mut self, ctx: &egui::Context, cx: &mut Ctx) {
        match Job::take_finished(&mut self.job) {
            Some(Ok(c)) => self.curves = Some(c),
            Some(Err(e)) => self.error = Some(e),
            None => {}
        }
        let was_live = self.live_on;
        if self.live_on && self.live_frame(cx) {
            cx.overlays.stress = self.live.as_ref().and_then(|l| l.overlay().cloned());
        }
        if was_live && !self.live_on {
            self.stopped(cx);
        }
        cx.overlays.stress_live = self.live_on;
        if self.running() || self.live_busy() {
            ctx.request_repaint();
        } else if self.live_on && !self.live_settled() {
            // The fine solid is due once the posture has rested.
            ctx.request_repaint_after(std::time::Duration::from_secs_f64(
                stage::stress_overlay::REST_S / 3.0,
            ));
        }
    }

    /// The live overlay has stopped: it is no longer drawn, and the muscle activations are
    /// no longer solved unless they are shown.
    fn stopped(&mut self, cx: &mut Ctx) {
        cx.overlays.stress = None;
        cx.overlays.stress_live = false;
        if !cx.view.display.muscles {
            cx.world.set_muscles_shown(false);
        }
    }

    /// The Muscle stress (FEM) section: [`StressPanel::ui`], then the overlay's close-up
    /// button while it is drawn.
    pub(super) fn section_ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) {
        egui::CollapsingHeader::new("Muscle stress (FEM)")
            .default_open(false)
            .show(ui, |ui| {
                let was_live = self.live_on;
                self.ui(ui, cx.overlays.stress.as_ref());
                if was_live && !self.live_on {
                    self.stopped(cx);
                }
                if cx.overlays.stress.is_some() && ui.button("Close-up").clicked() {
                    close_up(cx);
                }
            });
    }
}

/// Frames the muscle solid of the stress overlay, if any.
pub(super) fn close_up(cx: &mut Ctx) {
    if let Some(o) = &cx.overlays.stress {
        let c = o.center();
        cx.view.close_up(c, 0.16);
    }
}

/// The von Mises legend of the stress overlay, while drawn, in the viewport's legend `slot`.
pub(super) fn paint_legend(
    painter: &egui::Painter,
    rect: egui::Rect,
    overlays: &crate::extract::Overlays,
    slot: usize,
) {
    if let Some(o) = &overlays.stress {
        let top = o.p95_von_mises_pa / 1e3;
        crate::overlay::paint_legend(painter, rect, top, "von Mises (kPa)", slot);
    }
}
