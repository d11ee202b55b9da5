//! The interactive app: a side panel and a 3D viewport where hot points are dragged.
//!
//! [`MannequinApp::ui`] draws one frame into any [`egui::Ui`]: eframe calls it through
//! [`eframe::App`], and tests call it through egui_kittest with the same wgpu render state.
//! The viewport is an egui paint callback: `prepare()` renders the frame scene into the
//! renderer's own colour + depth textures, `paint()` copies the result into egui's pass.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use eframe::egui;
use egui::{Color32, Pos2, Rect, RichText, Vec2};
use glam::Vec3;
use skeleton::Preset;

use crate::app::motion::{MotionEvent, MotionPanel};
use crate::error::ViewerError;
use crate::extract::{DisplayOptions, FrameScene, HandleId, HandleView, Highlight, extract_into};
use crate::headless::{default_camera, describe_adapter};
use crate::overlay::{heat_color, legend_top};
use crate::render::{Blitter, SceneRenderer, supported_sample_count};
use stage::camera::OrbitCamera;
use stage::history::History;
use stage::scene::{Scene, SolverKind};
use stage::session::{EffectorPreset, PoseState, Session};

pub mod grasp;
pub mod jobs;
pub mod motion;
pub mod reach;
pub mod stress;
mod tools;

/// Environment variable: close the app after this many frames (see [`AppOptions::from_env`]).
pub const ENV_EXIT_AFTER_FRAMES: &str = "MANNEQUIN_EXIT_AFTER_FRAMES";
/// Environment variable: save a screenshot (PNG) of the last frame to this path before closing.
pub const ENV_SCREENSHOT: &str = "MANNEQUIN_SCREENSHOT";

/// How the app starts.
#[derive(Debug, Clone, Default)]
pub struct AppOptions {
    /// The scene it opens.
    pub scene: Scene,
    /// The file the scene came from (shown in the scene path field), if any.
    pub scene_path: Option<PathBuf>,
    /// Messages to show from the start (e.g. a scene file that could not be read).
    pub messages: Vec<String>,
    /// Close after this many frames (the app then repaints continuously).
    pub exit_after_frames: Option<u64>,
    /// Save a PNG screenshot of the window just before closing (needs `exit_after_frames`).
    pub screenshot: Option<PathBuf>,
    /// An OBJ human mesh to bind as the avatar (`--avatar FILE.obj`).
    pub avatar: Option<PathBuf>,
}

impl AppOptions {
    /// The default scene, with `MANNEQUIN_EXIT_AFTER_FRAMES=N` and `MANNEQUIN_SCREENSHOT=PATH`
    /// read from the environment (a screenshot without a frame count closes after 60 frames).
    pub fn from_env() -> Result<AppOptions, ViewerError> {
        let frames = match std::env::var(ENV_EXIT_AFTER_FRAMES) {
            Ok(v) => Some(parse_frame_count(&v)?),
            Err(_) => None,
        };
        let screenshot = std::env::var_os(ENV_SCREENSHOT)
            .filter(|s| !s.is_empty())
            .map(PathBuf::from);
        Ok(AppOptions {
            scene: Scene::default_scene(),
            scene_path: None,
            messages: Vec::new(),
            exit_after_frames: frames.or(screenshot.as_ref().map(|_| 60)),
            screenshot,
            avatar: None,
        })
    }

    /// Opens the scene file at `path` instead of the default scene. A file that cannot be
    /// read or is invalid leaves the default scene and becomes a message in the side panel.
    pub fn with_scene_file(mut self, path: PathBuf) -> AppOptions {
        match Scene::load(&path).and_then(|s| Session::from_scene(&s).map(|_| s)) {
            Ok(s) => self.scene = s,
            Err(e) => self.messages.push(e.to_string()),
        }
        self.scene_path = Some(path);
        self
    }
}

/// Parses a positive frame count (the value of [`ENV_EXIT_AFTER_FRAMES`]).
pub fn parse_frame_count(value: &str) -> Result<u64, ViewerError> {
    value
        .trim()
        .parse::<u64>()
        .ok()
        .filter(|n| *n > 0)
        .ok_or_else(|| ViewerError::InvalidOption {
            name: ENV_EXIT_AFTER_FRAMES,
            value: value.to_owned(),
            reason: "expected a positive whole number of frames",
        })
}

/// GPU resources of the viewport, kept in egui-wgpu's callback resources.
struct ViewportResources {
    renderer: SceneRenderer,
    blitter: Blitter,
    /// The eye-view window's own renderer and blit (its own size and camera).
    eye_renderer: SceneRenderer,
    eye_blitter: Blitter,
}

/// Installs the viewport's renderer into an egui-wgpu render state whose egui pass has
/// `egui_msaa_samples` samples and `egui_depth` depth format (eframe: from its
/// `NativeOptions`; egui_kittest: 1 and `None`). Returns the adapter description.
pub fn install_viewport_renderer(
    render_state: &egui_wgpu::RenderState,
    egui_msaa_samples: u32,
    egui_depth: Option<wgpu::TextureFormat>,
) -> String {
    let device = &render_state.device;
    let info = render_state.adapter.get_info();
    // A software rasterizer (lavapipe) spends half its frame on 4x MSAA: the interactive
    // viewport keeps its frame rate there and uses MSAA only on real GPUs.
    let samples = if info.device_type == wgpu::DeviceType::Cpu {
        1
    } else {
        supported_sample_count(&render_state.adapter)
    };
    let renderer = SceneRenderer::new(device, samples);
    let blitter = Blitter::new(
        device,
        render_state.target_format,
        egui_msaa_samples,
        egui_depth,
    );
    let eye_renderer = SceneRenderer::new(device, samples);
    let eye_blitter = Blitter::new(
        device,
        render_state.target_format,
        egui_msaa_samples,
        egui_depth,
    );
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(ViewportResources {
            renderer,
            blitter,
            eye_renderer,
            eye_blitter,
        });
    format!("{} ({samples}x MSAA)", describe_adapter(&info))
}

struct ViewportCallback {
    scene: Arc<FrameScene>,
    camera: OrbitCamera,
    size_px: [u32; 2],
    /// Draw with the eye view's renderer instead of the main viewport's.
    eye: bool,
}

impl egui_wgpu::CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(r) = resources.get_mut::<ViewportResources>() {
            let (renderer, blitter) = if self.eye {
                (&mut r.eye_renderer, &mut r.eye_blitter)
            } else {
                (&mut r.renderer, &mut r.blitter)
            };
            renderer.render(
                device,
                queue,
                encoder,
                &self.scene,
                &self.camera,
                self.size_px,
            );
            blitter.prepare(device, renderer);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(r) = resources.get::<ViewportResources>() {
            if self.eye {
                r.eye_blitter.draw(pass);
            } else {
                r.blitter.draw(pass);
            }
        }
    }
}

/// A handle being dragged: the target moves in the plane through its start position that
/// faces the camera.
#[derive(Debug, Clone, Copy)]
struct Drag {
    handle: HandleId,
    plane_point: Vec3,
    plane_normal: Vec3,
    /// Target minus the ray's hit point at the start (so the handle does not jump).
    offset: Vec3,
}

/// Screenshot state shared with eframe's screenshot callback and with [`run_app`].
type ScreenshotResult = Arc<Mutex<Option<Result<PathBuf, String>>>>;

/// The app's state.
pub struct MannequinApp {
    world: Session,
    /// What the panels draw besides the session (stress, reach envelope, grasped object).
    overlays: crate::extract::Overlays,
    camera: OrbitCamera,
    camera_fixed: bool,
    framed: bool,
    display: DisplayOptions,
    frame_scene: Arc<FrameScene>,
    viewport: Rect,
    hovered: Option<HandleId>,
    drag: Option<Drag>,
    needs_solve: bool,
    last_residual: f64,
    /// Frames solved since the targets last changed.
    solve_frames: u32,
    gpu: Option<String>,
    messages: Vec<String>,
    notice: Option<String>,
    scene_path: String,
    /// An existing file that the next "Save scene" overwrites (asked once).
    overwrite_armed: Option<PathBuf>,
    frames: u64,
    options: AppOptions,
    screenshot_result: ScreenshotResult,
    screenshot_requested_at: Option<u64>,
    /// Undo/redo of edits (one step per drag, toggle, preset or slider edit).
    history: History<PoseState>,
    /// Where the screenshot button saves the window (PNG).
    screenshot_path: String,
    /// A screenshot the button asked for, until egui delivers it.
    button_shot: ScreenshotResult,
    /// Motion prediction, playback and torque plots.
    motion: MotionPanel,
    /// Reach envelopes.
    reach: crate::app::reach::ReachPanel,
    /// FEM muscle stress: force-extension curves and the stress overlay.
    stress: crate::app::stress::StressPanel,
    /// Stature, mass and sex while a body slider is dragged.
    body_edit: Option<(f64, f64, bool)>,
    /// The last grasp's report.
    grasp_report: Option<optim::grasp::GraspReport>,
    /// The object the Grasp button grasps (index into `grasp::graspable`).
    grasp_choice: usize,
    /// The hand that grasps a selected obstacle.
    grasp_side: optim::grasp::Side,
    /// Whether the eye-view window is open.
    pub eye_view: bool,
    /// The eye view's scene: the world without handles (what the avatar sees).
    eye_scene: Arc<FrameScene>,
    tools: tools::Tools,
}

/// Pixels within which a click picks a handle (screen points).
const PICK_RADIUS_PT: f32 = 14.0;

/// Frames the advanced IK goes on solving after the targets stop moving, at most.
const MAX_SOLVE_FRAMES: u32 = 600;

impl MannequinApp {
    /// The app on `options.scene`. `gpu` is the adapter description that
    /// [`install_viewport_renderer`] returned after installing the viewport renderer into
    /// eframe's (or a test's) wgpu render state; with `None` the viewport shows a message
    /// instead of the 3D view.
    pub fn new(options: AppOptions, gpu: Option<String>) -> Result<MannequinApp, ViewerError> {
        let mut world = Session::from_scene(&options.scene)?;
        // The scene's posture as every face gives it (see [`MannequinApp::open_scene`]).
        world.solve_cold()?;
        let camera = options.scene.camera.unwrap_or_default();
        let mut app = MannequinApp {
            camera_fixed: options.scene.camera.is_some(),
            world,
            overlays: crate::extract::Overlays::default(),
            camera,
            framed: false,
            display: options.scene.display,
            frame_scene: Arc::new(FrameScene::default()),
            viewport: Rect::NOTHING,
            hovered: None,
            drag: None,
            needs_solve: false,
            last_residual: f64::MAX,
            solve_frames: 0,
            gpu,
            messages: options.messages.clone(),
            notice: None,
            overwrite_armed: None,
            scene_path: options
                .scene_path
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "assets/scenes/reach-over-table.json".to_owned()),
            frames: 0,
            options,
            screenshot_result: Arc::new(Mutex::new(None)),
            screenshot_requested_at: None,
            history: History::default(),
            screenshot_path: "mannequin-screenshot.png".into(),
            button_shot: Arc::new(Mutex::new(None)),
            motion: MotionPanel::default(),
            grasp_report: None,
            grasp_choice: 0,
            grasp_side: optim::grasp::Side::Right,
            reach: crate::app::reach::ReachPanel::default(),
            body_edit: None,
            stress: crate::app::stress::StressPanel::default(),
            eye_view: false,
            eye_scene: Arc::new(FrameScene::default()),
            tools: tools::Tools::default(),
        };
        if let Some(path) = app.options.avatar.clone() {
            app.load_avatar_file(&path);
        }
        app.needs_solve = app.world.needs_solve();
        app.refresh_scene();
        Ok(app)
    }

    /// What the panels draw besides the session.
    pub fn overlays(&self) -> &crate::extract::Overlays {
        &self.overlays
    }

    /// The posing session.
    pub fn world(&self) -> &Session {
        &self.world
    }

    /// The posed world (mutable, e.g. for tests); call [`MannequinApp::request_solve`] after
    /// changing targets or settings.
    pub fn world_mut(&mut self) -> &mut Session {
        &mut self.world
    }

    /// Whether the solver still runs on the next frames.
    pub fn solving(&self) -> bool {
        self.needs_solve || self.drag.is_some()
    }

    /// Opens a scene: its body, posture, pinned targets, obstacles and props, its camera (or
    /// a view framing the avatar) and display layers. On error the current scene stays and
    /// the error is shown among the messages.
    pub fn open_scene(&mut self, scene: &Scene) -> Result<(), stage::StageError> {
        let mut world = Session::from_scene(scene)?;
        // The posture every face gives this scene (`mannequin solve`, `render`, Python): the
        // session's cold solve; the frames then go on from it.
        world.solve_cold()?;
        self.world = world;
        self.history.clear();
        self.grasp_report = None;
        self.display = scene.display;
        self.camera_fixed = scene.camera.is_some();
        if let Some(c) = scene.camera {
            self.camera = c;
        }
        self.framed = false;
        self.drag = None;
        self.hovered = None;
        self.request_solve();
        self.needs_solve = self.world.needs_solve();
        Ok(())
    }

    /// Loads the scene file at `path` ([`MannequinApp::open_scene`]); errors become messages.
    pub fn load_scene_file(&mut self, path: &std::path::Path) {
        match Scene::load(path).and_then(|s| self.open_scene(&s)) {
            Ok(()) => self.notice = Some(format!("opened {}", path.display())),
            Err(e) => self.report(e),
        }
    }

    /// Saves the current scene (the CLI's format plus camera, props, display, solver
    /// settings) to `path`, atomically; errors become messages.
    pub fn save_scene_file(&mut self, path: &std::path::Path) {
        let scene = self.world.to_scene(Some(self.camera), self.display);
        match scene.save(path) {
            Ok(()) => self.notice = Some(format!("saved {}", path.display())),
            Err(e) => self.report(e),
        }
    }

    /// Records the current state as an undo step (call before an edit).
    pub fn record_undo(&mut self) {
        self.history.record(self.world.snapshot());
    }

    /// Undoes the last edit (a drag, toggle, preset or slider edit): the posture, targets and
    /// settings before it come back, unsolved. Returns whether there was one.
    pub fn undo(&mut self) -> bool {
        let current = self.world.snapshot();
        let Some(back) = self.history.undo(current) else {
            return false;
        };
        self.go_to(&back);
        true
    }

    /// Redoes an undone edit. Returns whether there was one.
    pub fn redo(&mut self) -> bool {
        let current = self.world.snapshot();
        let Some(next) = self.history.redo(current) else {
            return false;
        };
        self.go_to(&next);
        true
    }

    fn go_to(&mut self, state: &PoseState) {
        self.drag = None;
        self.motion.playing = false;
        match self.world.restore(state) {
            Ok(()) => {
                // The state was a solved (or deliberately unsolved) posture: show it as it was.
                self.needs_solve = false;
                self.solve_frames = 0;
            }
            Err(e) => {
                self.history.clear();
                self.report(e);
            }
        }
    }

    /// Whether an edit can be undone / redone.
    pub fn can_undo_redo(&self) -> (bool, bool) {
        (self.history.can_undo(), self.history.can_redo())
    }

    /// Where the screenshot button saves the window.
    pub fn set_screenshot_path(&mut self, path: &std::path::Path) {
        self.screenshot_path = path.display().to_string();
    }

    /// Shows the motion clip at the panel's current time (as the timeline does).
    pub fn show_motion_now(&mut self) {
        self.show_motion_time();
    }

    /// The motion panel (e.g. for tests: its file path, its clip).
    pub fn motion_mut(&mut self) -> &mut MotionPanel {
        &mut self.motion
    }

    /// The reach-envelope panel (e.g. for tests: its options, its drawn envelope).
    pub fn reach_mut(&mut self) -> &mut crate::app::reach::ReachPanel {
        &mut self.reach
    }

    /// Saves a screenshot of the whole window to `path` (PNG, written atomically) when egui
    /// delivers the next frame; the outcome appears as a notice or a message.
    pub fn request_screenshot(&mut self, ctx: &egui::Context, path: PathBuf) {
        let result = Arc::clone(&self.button_shot);
        if let Ok(mut slot) = result.lock() {
            *slot = None;
        }
        ctx.request_screenshot(move |image| {
            let saved = save_color_image(&image, &path).map(|()| path.clone());
            if let Ok(mut slot) = result.lock() {
                *slot = Some(saved.map_err(|e| e.to_string()));
            }
        });
        self.notice = Some("taking a screenshot...".into());
    }

    fn poll_screenshot(&mut self) {
        let taken = self.button_shot.lock().ok().and_then(|mut s| s.take());
        match taken {
            Some(Ok(p)) => self.notice = Some(format!("screenshot saved to {}", p.display())),
            Some(Err(e)) => self.messages.push(format!("screenshot not saved: {e}")),
            None => {}
        }
    }

    fn motion_frame(&mut self, event: MotionEvent) {
        let Some(clip) = &self.motion.clip else {
            return;
        };
        match event {
            MotionEvent::None => {}
            MotionEvent::Loaded => {
                if clip.body != self.world.body {
                    let body = clip.body.clone();
                    if let Err(e) = self.world.set_body(body) {
                        self.report(e);
                        return;
                    }
                    self.history.clear();
                }
                self.show_motion_time();
            }
            MotionEvent::Show => self.show_motion_time(),
        }
    }

    fn show_motion_time(&mut self) {
        let Some(clip) = &self.motion.clip else {
            return;
        };
        let n = clip.nv();
        let (mut q, mut tau) = (vec![0.0; n], vec![0.0; n]);
        clip.sample(self.motion.time_s, &mut q, &mut tau);
        let names = clip.dof_names.clone();
        if let Err(e) = self.world.show_motion_frame(&names, &q, &tau) {
            self.report(e);
        }
        self.drag = None;
        self.needs_solve = false;
    }

    /// The camera.
    pub fn camera(&self) -> &OrbitCamera {
        &self.camera
    }

    /// Display options (mutable, e.g. for tests).
    pub fn display_mut(&mut self) -> &mut DisplayOptions {
        &mut self.display
    }

    /// Error and status messages shown in the side panel.
    pub fn messages(&self) -> &[String] {
        &self.messages
    }

    /// The viewport's rectangle in the last frame (egui points).
    pub fn viewport_rect(&self) -> Rect {
        self.viewport
    }

    /// Frames drawn so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Where the handle of the named hot point appears on screen (egui points), if visible.
    pub fn handle_screen_pos(&self, point_name: &str) -> Option<Pos2> {
        let i = self.world.hot_point_index(point_name)?;
        let p = self.world.hot_point_position(i).as_vec3();
        self.to_screen(p)
    }

    /// Where the look-at handle appears on screen (egui points), if visible.
    pub fn look_at_screen_pos(&self) -> Option<Pos2> {
        self.to_screen(self.world.settings.look_at.as_vec3())
    }

    /// Projects a world point to screen (egui points) through the last viewport.
    pub fn to_screen(&self, p: Vec3) -> Option<Pos2> {
        let r = self.viewport;
        if !r.is_positive() {
            return None;
        }
        let (x, y) = self.camera.project(p, r.aspect_ratio())?;
        Some(Pos2::new(
            r.left() + (x + 1.0) * 0.5 * r.width(),
            r.top() + (1.0 - y) * 0.5 * r.height(),
        ))
    }

    fn ndc(&self, p: Pos2) -> (f32, f32) {
        let r = self.viewport;
        (
            (p.x - r.left()) / r.width() * 2.0 - 1.0,
            1.0 - (p.y - r.top()) / r.height() * 2.0,
        )
    }

    fn refresh_scene(&mut self) {
        let highlight = Highlight {
            hovered: self.hovered,
            dragged: self.drag.map(|d| d.handle),
        };
        let scene = Arc::make_mut(&mut self.frame_scene);
        extract_into(scene, &self.world, &self.overlays, &self.display, highlight);
    }

    fn report(&mut self, e: impl std::fmt::Display) {
        let msg = e.to_string();
        if self.messages.last() != Some(&msg) {
            self.messages.push(msg);
        }
    }

    /// Draws one frame of the whole app into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.frames += 1;
        let (undo, redo) = ui.input_mut(|i| {
            let redo = i.consume_shortcut(&egui::KeyboardShortcut::new(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            )) || i.consume_shortcut(&egui::KeyboardShortcut::new(
                egui::Modifiers::COMMAND,
                egui::Key::Y,
            ));
            let undo = i.consume_shortcut(&egui::KeyboardShortcut::new(
                egui::Modifiers::COMMAND,
                egui::Key::Z,
            ));
            (undo, redo)
        });
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        let event = self.motion.poll();
        self.motion_frame(event);
        if let Some(o) = self.stress.poll() {
            self.overlays.stress = Some(o);
        }
        if self.stress.running() {
            ui.ctx().request_repaint();
        }
        if self.reach.poll(&self.world) {
            self.overlays.reach = self.reach.drawn.clone();
        }
        self.poll_screenshot();
        self.keep_obj_avatar();
        egui::Panel::left("mannequin side panel")
            .resizable(true)
            .default_size(290.0)
            .size_range(240.0..=420.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.side_panel(ui));
            });
        if self.motion.clip.is_some() {
            egui::Panel::bottom("mannequin timeline")
                .resizable(true)
                .default_size(230.0)
                .show(ui, |ui| {
                    let event = self.motion.timeline_ui(ui);
                    self.motion_frame(event);
                });
        }
        egui::CentralPanel::no_frame().show(ui, |ui| self.viewport_ui(ui));
        if self.eye_view {
            let mut open = true;
            egui::Window::new("Eye view")
                .open(&mut open)
                .default_size([420.0, 300.0])
                .resizable(true)
                .show(ui.ctx(), |ui| self.eye_view_ui(ui));
            self.eye_view = open;
        }
        self.step_solver();
        self.refresh_scene();
        self.exit_and_screenshot(ui.ctx());
    }

    fn step_solver(&mut self) {
        if !self.solving() {
            return;
        }
        match self.world.solve_posture() {
            Ok(r) => {
                // Keep solving on later frames until finished: the advanced IK until it
                // converges (each frame is time-boxed), the standard IK while it improves.
                self.solve_frames += 1;
                let residual = r.max_target_residual_m();
                self.needs_solve = match r.solver {
                    SolverKind::Advanced => {
                        !r.status.finished() && self.solve_frames < MAX_SOLVE_FRAMES
                    }
                    SolverKind::Standard => {
                        !r.status.finished() && residual < self.last_residual - 1e-6
                    }
                };
                self.last_residual = residual;
            }
            Err(e) => {
                self.needs_solve = false;
                self.report(e);
            }
        }
    }

    /// Solves again on the next frames (after a change of targets or settings).
    pub fn request_solve(&mut self) {
        self.needs_solve = true;
        self.last_residual = f64::MAX;
        self.solve_frames = 0;
    }

    fn exit_and_screenshot(&mut self, ctx: &egui::Context) {
        let Some(n) = self.options.exit_after_frames else {
            if self.solving() || self.motion.animating() {
                ctx.request_repaint();
            }
            return;
        };
        ctx.request_repaint();
        if self.frames < n {
            return;
        }
        match (&self.options.screenshot, self.screenshot_requested_at) {
            (Some(path), None) => {
                let path = path.clone();
                let result = Arc::clone(&self.screenshot_result);
                ctx.request_screenshot(move |image| {
                    let saved = save_color_image(&image, &path).map(|()| path.clone());
                    if let Ok(mut slot) = result.lock() {
                        *slot = Some(saved.map_err(|e| e.to_string()));
                    }
                });
                self.screenshot_requested_at = Some(self.frames);
            }
            (Some(_), Some(at)) => {
                let done = self
                    .screenshot_result
                    .lock()
                    .map(|s| s.is_some())
                    .unwrap_or(true);
                // Give up waiting for the integration after 120 more frames.
                if done || self.frames > at + 120 {
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            (None, _) => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("mannequin");
        ui.label(
            RichText::new("Drag a handle to pose the body.")
                .small()
                .weak(),
        );
        if !self.messages.is_empty() {
            ui.separator();
            ui.strong("Messages");
            for m in &self.messages {
                ui.colored_label(Color32::from_rgb(255, 120, 100), m);
            }
            if ui.button("Clear messages").clicked() {
                self.messages.clear();
            }
        }
        ui.horizontal(|ui| {
            let (can_undo, can_redo) = self.can_undo_redo();
            if ui
                .add_enabled(can_undo, egui::Button::new("Undo"))
                .on_hover_text("Ctrl+Z: back to before the last drag or edit")
                .clicked()
            {
                self.undo();
            }
            if ui
                .add_enabled(can_redo, egui::Button::new("Redo"))
                .on_hover_text("Ctrl+Shift+Z or Ctrl+Y")
                .clicked()
            {
                self.redo();
            }
        });
        ui.separator();
        self.body_ui(ui);
        ui.separator();
        self.scene_ui(ui);
        ui.separator();
        self.effectors_ui(ui);
        ui.separator();
        self.solver_ui(ui);
        ui.separator();
        self.measures_ui(ui);
        ui.separator();
        egui::CollapsingHeader::new("Grasp an object")
            .default_open(self.world.grasp_study().is_some())
            .show(ui, |ui| self.grasp_ui(ui));
        ui.separator();
        egui::CollapsingHeader::new("Ergonomics")
            .default_open(true)
            .show(ui, |ui| self.ergonomics_ui(ui));
        ui.separator();
        egui::CollapsingHeader::new("Joint torques")
            .default_open(false)
            .show(ui, |ui| self.torques_ui(ui));
        ui.separator();
        egui::CollapsingHeader::new("Muscles")
            .default_open(false)
            .show(ui, |ui| self.muscles_ui(ui));
        ui.separator();
        egui::CollapsingHeader::new("Muscle stress (FEM)")
            .default_open(false)
            .show(ui, |ui| {
                if self.stress.ui(ui, self.overlays.stress.as_ref()) {
                    self.stress.start_overlay(&self.world);
                }
                if self.overlays.stress.is_some() {
                    ui.horizontal(|ui| {
                        if ui.button("Close-up").clicked() {
                            self.stress_close_up();
                        }
                        if ui.button("Hide stress").clicked() {
                            self.overlays.stress = None;
                        }
                    });
                }
            });
        ui.separator();
        egui::CollapsingHeader::new("Motion")
            .default_open(false)
            .show(ui, |ui| self.motion.controls_ui(ui));
        ui.separator();

        ui.strong("Display");
        let d = &mut self.display;
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut d.surface, "surface");
            ui.checkbox(&mut d.skeleton, "skeleton");
            ui.checkbox(&mut d.spheres, "collision spheres");
            ui.checkbox(&mut d.handles, "handles");
            ui.checkbox(&mut d.grid, "grid");
            ui.checkbox(&mut d.shadows, "shadows");
        });
        ui.horizontal(|ui| {
            if ui.button("Frame avatar (F)").clicked() {
                self.frame_avatar();
            }
            if ui
                .button("Screenshot")
                .on_hover_text("Save the window as PNG to the path below")
                .clicked()
            {
                let path = PathBuf::from(self.screenshot_path.trim());
                self.request_screenshot(ui.ctx(), path);
            }
        });
        ui.add(
            egui::TextEdit::singleline(&mut self.screenshot_path)
                .hint_text("mannequin-screenshot.png")
                .desired_width(f32::INFINITY),
        );
        ui.separator();
        self.tools_ui(ui);
        ui.separator();

        egui::CollapsingHeader::new("Joint angles")
            .default_open(false)
            .show(ui, |ui| self.dof_sliders(ui));
        ui.separator();

        ui.strong("Renderer");
        ui.label(
            RichText::new(self.gpu.as_deref().unwrap_or("no GPU adapter"))
                .small()
                .weak(),
        );
    }

    fn body_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Body");
        let current = self.world.preset();
        let mut preset = current;
        egui::ComboBox::from_label("anthropometry")
            .selected_text(current.map(|p| p.name()).unwrap_or("custom"))
            .show_ui(ui, |ui| {
                for p in Preset::ALL {
                    ui.selectable_value(&mut preset, Some(p), p.name());
                }
            });
        if preset != current
            && let Some(p) = preset
        {
            match self.world.set_preset(p) {
                Ok(()) => {
                    self.drag = None;
                    self.history.clear();
                    self.request_solve();
                }
                Err(e) => self.report(e),
            }
        }
        if let Some(a) = self.world.model.anthropometry.clone() {
            ui.label(format!(
                "{:.3} m, {:.1} kg, {} DOF",
                a.stature_m,
                a.mass_kg,
                self.world.model.nv()
            ));
            // A custom body: stature, mass and sex (hand size from the stature, as the model
            // scales it), applied when a slider is released.
            let (mut stature, mut mass, mut female) =
                self.body_edit
                    .unwrap_or((a.stature_m, a.mass_kg, a.sex == skeleton::Sex::Female));
            let r1 = ui.add(
                egui::Slider::new(&mut stature, 1.40..=2.10)
                    .text("stature")
                    .suffix(" m")
                    .fixed_decimals(3),
            );
            let r2 = ui.add(
                egui::Slider::new(&mut mass, 40.0..=150.0)
                    .text("mass")
                    .suffix(" kg")
                    .fixed_decimals(1),
            );
            let r3 = ui.checkbox(&mut female, "female");
            let done = |r: &egui::Response| r.drag_stopped() || (r.changed() && !r.dragged());
            if r1.dragged() || r2.dragged() {
                self.body_edit = Some((stature, mass, female));
            }
            if done(&r1) || done(&r2) || r3.changed() {
                self.body_edit = None;
                let body = optim::scene::BodySpec::Custom {
                    stature_m: stature,
                    mass_kg: mass,
                    sex: if female { "F" } else { "M" }.to_owned(),
                    hand_length_m: None,
                    hand_breadth_m: None,
                };
                match self.world.set_body(body) {
                    Ok(()) => {
                        self.drag = None;
                        self.history.clear();
                        self.request_solve();
                    }
                    Err(e) => self.report(e),
                }
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Neutral posture").clicked() {
                self.record_undo();
                if let Err(e) = self.world.reset_posture() {
                    self.report(e);
                }
                self.drag = None;
            }
            if ui
                .button("Pin all here")
                .on_hover_text("Pin every hot point where it is now")
                .clicked()
            {
                self.record_undo();
                for i in 0..self.world.hot_points.len() {
                    self.world.set_pinned(i, true);
                }
            }
        });
    }

    fn scene_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Scene file");
        ui.add(
            egui::TextEdit::singleline(&mut self.scene_path)
                .hint_text("assets/scenes/reach-over-table.json")
                .desired_width(f32::INFINITY),
        );
        ui.horizontal(|ui| {
            if ui
                .button("Load scene")
                .on_hover_text("Open a scene file (the CLI's format, e.g. assets/scenes/*.json)")
                .clicked()
            {
                let path = PathBuf::from(self.scene_path.trim());
                self.load_scene_file(&path);
            }
            if ui
                .button("Save scene")
                .on_hover_text("Save body, posture, pinned targets, settings, camera; `mannequin solve` reads it")
                .clicked()
            {
                let path = PathBuf::from(self.scene_path.trim());
                if path.exists() && self.overwrite_armed.as_ref() != Some(&path) {
                    self.notice = Some(format!(
                        "{} exists: press Save scene again to overwrite it",
                        path.display()
                    ));
                    self.overwrite_armed = Some(path);
                } else {
                    self.overwrite_armed = None;
                    self.save_scene_file(&path);
                }
            }
            if ui.button("Default scene").clicked()
                && let Err(e) = self.open_scene(&Scene::default_scene())
            {
                self.report(e);
            }
        });
        // glTF beside the scene file: the path with the extension .glb (stage::export).
        ui.horizontal(|ui| {
            let glb = PathBuf::from(self.scene_path.trim()).with_extension("glb");
            if ui
                .button("Export glTF")
                .on_hover_text(
                    "Skinned avatar, skeleton, posture and props as .glb beside the scene file",
                )
                .clicked()
            {
                self.notice = Some(
                    match stage::export::export_session(&self.world, &glb, None) {
                        Ok(_) => format!("exported {}", glb.display()),
                        Err(e) => format!("export failed: {e}"),
                    },
                );
            }
            if ui
                .button("Import glTF")
                .on_hover_text("Read the posture of a .glb exported by mannequin")
                .clicked()
            {
                let before = self.world.snapshot();
                let imported = stage::export::import_into_session(&mut self.world, &glb);
                if imported.is_ok() {
                    self.history.record(before);
                    self.needs_solve = false;
                }
                self.notice = Some(match imported {
                    Ok(_) => format!("imported the posture of {}", glb.display()),
                    Err(e) => format!("import failed: {e}"),
                });
            }
        });
        if let Some(n) = &self.notice {
            ui.label(RichText::new(n).small().weak());
        }
    }

    fn effectors_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("End effectors");
        ui.horizontal_wrapped(|ui| {
            for p in EffectorPreset::ALL {
                let hint = format!(
                    "Pin {} where they are; free the rest",
                    p.points().join(", ")
                );
                if ui.button(p.label()).on_hover_text(hint).clicked() {
                    self.record_undo();
                    self.world.apply_effector_preset(p);
                    self.request_solve();
                }
            }
        });
        ui.label(
            RichText::new(
                "pinned points are constraints and hold their targets; free points are none",
            )
            .small()
            .weak(),
        );
        let mut toggled: Option<(usize, bool)> = None;
        egui::Grid::new("hot points").num_columns(2).show(ui, |ui| {
            for i in 0..self.world.hot_points.len() {
                let h = &self.world.hot_points[i];
                let mut pinned = h.pinned;
                if ui.checkbox(&mut pinned, h.label.as_str()).changed() {
                    toggled = Some((i, pinned));
                }
                let residual = self.world.last_solve.as_ref().and_then(|_| {
                    self.world
                        .residuals
                        .iter()
                        .find(|r| r.hot_point() == Some(i))
                        .map(|r| r.value)
                });
                ui.label(match (h.pinned, residual) {
                    (true, Some(r)) => format!("{:.1} mm", r * 1e3),
                    (true, None) => {
                        let d = (self.world.hot_point_position(i) - h.target).length();
                        format!("{:.1} mm", d * 1e3)
                    }
                    (false, _) => "free".to_owned(),
                });
                ui.end_row();
            }
        });
        if let Some((i, pinned)) = toggled {
            self.record_undo();
            self.world.set_pinned(i, pinned);
            self.request_solve();
        }
    }

    fn solver_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Posture solver");
        let before = self.world.settings.clone();
        let hands_before = self.world.hands_frozen();
        let mut hands = hands_before;
        let s = &mut self.world.settings;
        egui::ComboBox::from_label("solver")
            .selected_text(s.app.solver.label())
            .width(200.0)
            .truncate()
            .show_ui(ui, |ui| {
                for k in SolverKind::ALL {
                    ui.selectable_value(&mut s.app.solver, k, k.label());
                }
            });
        match s.app.solver {
            SolverKind::Advanced => {
                ui.label(
                    RichText::new(
                        "minimizes the weighted measures subject to the pinned points, joint \
                         ranges and collisions; warm-started, time-boxed per frame",
                    )
                    .small()
                    .weak(),
                );
                ui.checkbox(&mut s.options.joint_ranges, "joint ranges")
                    .on_hover_text("Off: joints may leave their range, as with standard IK");
                ui.checkbox(&mut s.options.self_collision, "self-collision");
                ui.checkbox(
                    &mut s.app.environment_collision,
                    "environment collision (props, obstacles)",
                );
                if ui
                    .checkbox(&mut s.vision, "vision: look at the green target")
                    .changed()
                    && s.vision
                    && s.weights.vision <= 0.0
                {
                    s.weights.vision = 1.0;
                }
                let mut budget_ms = s.app.frame_budget_us as f64 / 1000.0;
                if ui
                    .add(
                        egui::Slider::new(&mut budget_ms, 0.5..=30.0)
                            .logarithmic(true)
                            .text("ms budget / frame"),
                    )
                    .changed()
                {
                    s.app.frame_budget_us = (budget_ms * 1000.0).round() as u64;
                }
                egui::CollapsingHeader::new("Objective weights")
                    .default_open(true)
                    .show(ui, |ui| {
                        let w = &mut s.weights;
                        for (v, name) in [
                            (&mut w.joint_displacement, "joint displacement"),
                            (&mut w.discomfort, "discomfort"),
                            (&mut w.potential_energy, "potential energy"),
                            (&mut w.vision, "vision"),
                            (&mut w.head_tilt, "head tilt (in vision)"),
                        ] {
                            ui.add(egui::Slider::new(v, 0.0..=10.0).text(name));
                        }
                    });
            }
            SolverKind::Standard => {
                ui.label(
                    RichText::new(
                        "damped least squares on the pinned points: no joint ranges, no \
                         measures, no collisions",
                    )
                    .small()
                    .weak(),
                );
                let o = &mut s.standard;
                ui.add(
                    egui::Slider::new(&mut o.damping, 0.005..=0.5)
                        .logarithmic(true)
                        .text("damping"),
                );
                ui.add(
                    egui::Slider::new(&mut o.max_iterations, 1..=100).text("iterations / frame"),
                );
            }
        }
        ui.checkbox(
            &mut s.stance.feet_flat,
            "pinned feet stay flat on the floor",
        );
        ui.checkbox(&mut hands, "freeze hands (finger DOF)");
        let changed = *s != before;
        if hands != hands_before {
            self.world.set_hands_frozen(hands);
        }
        if changed || hands != hands_before {
            self.request_solve();
        }
        match &self.world.last_solve {
            Some(r) => {
                ui.label(format!(
                    "last frame: {:.2} ms, {} iterations, {}",
                    r.secs * 1e3,
                    r.iterations,
                    r.status.label()
                ));
                if r.objective.is_finite() {
                    ui.label(format!(
                        "objective {:.4}, max violation {:.2e}",
                        r.objective, r.max_violation
                    ));
                }
                if !self.world.residuals.is_empty() {
                    egui::CollapsingHeader::new("Constraint residuals")
                        .default_open(true)
                        .show(ui, |ui| {
                            for res in &self.world.residuals {
                                let value = if res.kind == "axis" {
                                    format!("{:.2}°", res.value.to_degrees())
                                } else {
                                    format!("{:.2} mm", res.value * 1e3)
                                };
                                let label = self.world.row_label(res.row);
                                ui.add(
                                    egui::Label::new(
                                        RichText::new(format!("{value}  {label}")).small(),
                                    )
                                    .wrap(),
                                );
                            }
                        });
                }
            }
            None => {
                ui.label("last solve: none yet");
            }
        }
    }

    fn measures_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Measures");
        let m = self.world.analyses.measures;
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
            let out = &self.world.analyses.out_of_range;
            if out.is_empty() {
                ui.label("0");
            } else {
                ui.colored_label(Color32::from_rgb(255, 150, 90), out.len().to_string());
            }
            ui.end_row();
        });
        let out = &self.world.analyses.out_of_range;
        if !out.is_empty() {
            let names: Vec<&str> = out
                .iter()
                .take(4)
                .map(|&i| self.world.model.dof_names[i].as_str())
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

    fn eye_view_ui(&mut self, ui: &mut egui::Ui) {
        use crate::eye_view::{
            ACUITY_CONTOURS, EYE_VIEW_FOV_DEG, acuity, acuity_angle, angle_off_axis,
            contour_label_corner, eye_camera, ring_radius,
        };
        let size = ui.available_size().max(Vec2::new(120.0, 90.0));
        let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
        let Some(camera) = eye_camera(&self.world) else {
            ui.label("this model has no eyes");
            return;
        };
        let painter = ui.painter_at(rect);
        if self.gpu.is_none() {
            painter.rect_filled(rect, 0.0, Color32::from_rgb(40, 44, 52));
            return;
        }
        // The world as the avatar sees it: no handles, no overlays of the editor.
        let display = DisplayOptions {
            handles: false,
            skeleton: false,
            spheres: false,
            ..self.display
        };
        let scene = Arc::make_mut(&mut self.eye_scene);
        extract_into(
            scene,
            &self.world,
            &self.overlays,
            &display,
            Highlight::default(),
        );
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
        let target = self.world.settings.look_at.as_vec3();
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

    /// Grasps the selected object (the scene's study object, or a selected obstacle or prop
    /// with the chosen hand) from the current posture (one undo step); the outcome shows in
    /// the Grasp section, an error among the messages.
    pub fn grasp(&mut self) {
        let objects = crate::app::grasp::graspable(&self.world);
        let Some((_, choice)) = objects.get(self.grasp_choice).cloned() else {
            self.messages
                .push("grasp: nothing to grasp in this scene".into());
            return;
        };
        let before = self.world.snapshot();
        let result = match (choice, self.world.grasp_study().cloned()) {
            (Some(o), _) => crate::app::grasp::grasp_spec(
                &mut self.world,
                &crate::app::grasp::obstacle_spec(&o, self.grasp_side),
            ),
            (None, Some(study)) => crate::app::grasp::grasp_world(&mut self.world, &study),
            (None, None) => Err("grasp: nothing selected".into()),
        };
        match result {
            Ok((report, object)) => {
                self.history.record(before);
                self.overlays.grasp_object = Some(object);
                self.grasp_report = Some(report);
                self.needs_solve = false;
            }
            Err(e) => self.messages.push(e),
        }
    }

    /// Width over height of the last viewport (1.5 before the first frame).
    fn viewport_aspect(&self) -> f32 {
        if self.viewport.is_positive() {
            self.viewport.aspect_ratio()
        } else {
            1.5
        }
    }

    /// Frames the muscle solid of the stress overlay, if any.
    pub fn stress_close_up(&mut self) {
        let Some(o) = &self.overlays.stress else {
            return;
        };
        let c = o.center();
        let aspect = self.viewport_aspect();
        self.camera.frame(c, 0.16, aspect);
        self.camera_fixed = true;
    }

    /// Frames the grasping hand (or the right hand) in a close-up.
    pub fn hand_close_up(&mut self) {
        let side = self
            .world
            .grasp_study()
            .map(|s| s.side.prefix())
            .unwrap_or(self.grasp_side.prefix());
        let Some(i) = self.world.hot_point_index(&format!("{side}_palm")) else {
            return;
        };
        let palm = self.world.hot_point_position(i).as_vec3();
        let aspect = self.viewport_aspect();
        self.camera.frame(palm, 0.14, aspect);
        self.camera_fixed = true;
    }

    fn grasp_ui(&mut self, ui: &mut egui::Ui) {
        let objects = crate::app::grasp::graspable(&self.world);
        if objects.is_empty() {
            ui.label("no object in this scene");
            return;
        }
        self.grasp_choice = self.grasp_choice.min(objects.len() - 1);
        egui::ComboBox::from_label("object")
            .selected_text(objects[self.grasp_choice].0.as_str())
            .show_ui(ui, |ui| {
                for (k, (name, _)) in objects.iter().enumerate() {
                    ui.selectable_value(&mut self.grasp_choice, k, name.as_str());
                }
            });
        if objects[self.grasp_choice].1.is_some() {
            egui::ComboBox::from_label("grasping hand")
                .selected_text(match self.grasp_side {
                    optim::grasp::Side::Left => "left",
                    optim::grasp::Side::Right => "right",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.grasp_side, optim::grasp::Side::Right, "right");
                    ui.selectable_value(&mut self.grasp_side, optim::grasp::Side::Left, "left");
                });
            ui.label(
                RichText::new("drag the hand to the object first; the wrist and fingers close")
                    .small()
                    .weak(),
            );
        }
        ui.horizontal(|ui| {
            if ui
                .button("Grasp")
                .on_hover_text("Grasp the scene's study object with this body's hand")
                .clicked()
            {
                self.grasp();
            }
            if ui.button("Hand close-up").clicked() {
                self.hand_close_up();
            }
        });
        let Some(r) = &self.grasp_report else {
            return;
        };
        ui.label(format!(
            "{:?} · {} it · {:.1} ms · discomfort {:.3}",
            r.status,
            r.iterations,
            r.solve_secs * 1e3,
            r.discomfort
        ));
        egui::Grid::new("grasp digits")
            .num_columns(3)
            .show(ui, |ui| {
                for d in &r.digits {
                    ui.label(&d.digit);
                    ui.label(if d.contact {
                        format!("gap {:.2} mm", d.gap_m * 1e3)
                    } else {
                        "no contact asked".to_owned()
                    });
                    let text = if d.reached { "reached" } else { "unreachable" };
                    let color = if d.reached {
                        Color32::from_rgb(120, 210, 120)
                    } else {
                        Color32::from_rgb(255, 120, 100)
                    };
                    ui.colored_label(color, text);
                    ui.end_row();
                }
            });
        ui.label(
            RichText::new(format!(
                "palm gap {:.1} mm · smallest finger clearance {:.1} mm",
                r.palm_gap_m * 1e3,
                r.min_clearance_m * 1e3
            ))
            .small()
            .weak(),
        );
    }

    fn ergonomics_ui(&mut self, ui: &mut egui::Ui) {
        ui.checkbox(&mut self.eye_view, "eye view window")
            .on_hover_text("What the avatar sees, with its visual acuity field");
        if let Some(gltf) = self.reach.ui(ui, &self.world) {
            let base = PathBuf::from(self.scene_path.trim());
            let (path, r) = if gltf {
                let p = base.with_extension("reach.glb");
                let r = self.reach.export_gltf(&self.world, &p);
                (p, r)
            } else {
                let p = base.with_extension("reach.obj");
                let r = self.reach.export_obj(&p);
                (p, r)
            };
            match r {
                Ok(()) => self.notice = Some(format!("exported {}", path.display())),
                Err(e) => self.messages.push(format!("export failed: {e}")),
            }
        }
        let shown = self.reach.show && self.reach.drawn.is_some();
        if shown != self.overlays.reach.is_some() {
            self.overlays.reach = if shown {
                self.reach.drawn.clone()
            } else {
                None
            };
        }
        if self.reach.running() {
            ui.ctx().request_repaint();
        }
        let Some(a) = &self.world.analyses.assessment else {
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

        match &self.world.analyses.lift {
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

    fn torques_ui(&mut self, ui: &mut egui::Ui) {
        let d = &mut self.display;
        ui.checkbox(&mut d.torques, "colour the body by joint torque")
            .on_hover_text("Static torques: gravity, the scene's loads and joint stiffness");
        let mut auto = d.torque_scale_nm == 0;
        ui.horizontal(|ui| {
            ui.checkbox(&mut auto, "auto scale");
            if auto {
                d.torque_scale_nm = 0;
            } else {
                if d.torque_scale_nm == 0 {
                    d.torque_scale_nm = 100;
                }
                ui.add(
                    egui::Slider::new(&mut d.torque_scale_nm, 5..=400)
                        .suffix(" N m")
                        .logarithmic(true),
                );
            }
        });
        let w = &self.world;
        let top = legend_top(
            &w.analyses.joint_torques,
            (self.display.torque_scale_nm > 0).then_some(self.display.torque_scale_nm as f64),
        );
        // The joints holding the most, largest first.
        let mut order: Vec<usize> = (0..w.analyses.joint_torques.len()).collect();
        order.sort_by(|&a, &b| w.analyses.joint_torques[b].total_cmp(&w.analyses.joint_torques[a]));
        order.truncate(12);
        let bars: Vec<egui_plot::Bar> = order
            .iter()
            .enumerate()
            .map(|(k, &g)| {
                let c = heat_color((w.analyses.joint_torques[g] / top) as f32);
                egui_plot::Bar::new(k as f64, w.analyses.joint_torques[g])
                    .name(&w.analyses.joint_groups.names[g])
                    .fill(Color32::from_rgb(c[0], c[1], c[2]))
                    .width(0.7)
            })
            .collect();
        let names: Vec<String> = order
            .iter()
            .map(|&g| w.analyses.joint_groups.names[g].clone())
            .collect();
        egui_plot::Plot::new("joint torque bars")
            .height(160.0)
            .y_axis_label("N m")
            .allow_scroll(false)
            .allow_drag(false)
            .allow_zoom(false)
            .include_y(0.0)
            .x_axis_formatter(move |mark, _range| {
                let k = mark.value.round();
                if (mark.value - k).abs() < 1e-6 && k >= 0.0 {
                    names.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .show(ui, |plot| {
                plot.bar_chart(egui_plot::BarChart::new("joint torque", bars));
            });
        ui.label(
            RichText::new("largest static joint torques (norm over each joint's DOF)")
                .small()
                .weak(),
        );
    }

    fn muscles_ui(&mut self, ui: &mut egui::Ui) {
        ui.checkbox(&mut self.display.muscles, "show muscle activations")
            .on_hover_text(
                "Static optimization of the posture's joint torques (founding paper eq. (4)): \
                 each muscle's path coloured by its activation",
            );
        self.world.set_muscles_shown(self.display.muscles);
        let Some(m) = &self.world.analyses.muscles else {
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
                .map(|&(j, r)| format!("{} {r:+.0} N m", self.world.model.dof_names[j]))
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

    fn torque_legend(&self, painter: &egui::Painter, rect: Rect) {
        let top = legend_top(
            &self.world.analyses.joint_torques,
            (self.display.torque_scale_nm > 0).then_some(self.display.torque_scale_nm as f64),
        );
        self.legend(painter, rect, top, "joint torque (N m)", 0);
    }

    /// A vertical colour bar from 0 to `top` at the viewport's top right (`slot` 0, 1, ...
    /// from the right).
    fn legend(&self, painter: &egui::Painter, rect: Rect, top: f64, title: &str, slot: usize) {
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

    fn dof_sliders(&mut self, ui: &mut egui::Ui) {
        let n = self.world.model.nv();
        let mut edit: Option<(usize, f64)> = None;
        let mut started = false;
        for group in DOF_GROUPS {
            egui::CollapsingHeader::new(group)
                .id_salt(("dof group", group))
                .show(ui, |ui| {
                    for i in 0..n {
                        let name = &self.world.model.dof_names[i];
                        if dof_group(name) != group {
                            continue;
                        }
                        let (lo, hi) = (self.world.model.lower[i], self.world.model.upper[i]);
                        let prismatic = self.world.model.kinds[i] == skeleton::JointKind::Prismatic;
                        let mut v = self.world.q[i];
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
            self.record_undo();
        }
        if let Some((i, v)) = edit
            && let Err(e) = self.world.set_dof(i, v)
        {
            self.report(e);
        }
    }

    fn frame_avatar(&mut self) {
        let (c, r) = self.world.avatar_bounds();
        let aspect = self.viewport_aspect();
        self.camera.frame(c, r, aspect);
    }

    fn pick(&self, pointer: Pos2) -> Option<HandleId> {
        pick_handle(&self.frame_scene.handles, pointer, PICK_RADIUS_PT, |p| {
            self.to_screen(p)
        })
    }

    fn viewport_ui(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size().max(Vec2::splat(16.0));
        let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
        self.viewport = rect;
        if !self.framed {
            if !self.camera_fixed {
                self.camera = default_camera(&self.world, rect.aspect_ratio());
            }
            self.framed = true;
        }
        let (shift, scroll, press_origin) = ui.input(|i| {
            (
                i.modifiers.shift,
                i.smooth_scroll_delta.y,
                i.pointer.press_origin(),
            )
        });

        // Hover.
        self.hovered = match (self.drag, response.hover_pos()) {
            (None, Some(p)) => self.pick(p),
            _ => None,
        };
        // Start dragging a handle.
        if self.drag.is_none()
            && response.drag_started_by(egui::PointerButton::Primary)
            && !shift
            && let Some(origin) = press_origin
            && let Some(handle) = self.pick(origin)
        {
            self.record_undo();
            self.motion.playing = false;
            let target = match handle {
                HandleId::HotPoint(i) => {
                    if !self.world.hot_points[i].pinned {
                        self.world.set_pinned(i, true);
                    }
                    self.world.hot_points[i].target.as_vec3()
                }
                HandleId::LookAt => self.world.settings.look_at.as_vec3(),
            };
            let normal = self.camera.forward();
            let (x, y) = self.ndc(origin);
            let ray = self.camera.ray(x, y, rect.aspect_ratio());
            let hit = ray
                .hit_plane(target, normal)
                .map(|t| ray.at(t))
                .unwrap_or(target);
            self.drag = Some(Drag {
                handle,
                plane_point: target,
                plane_normal: normal,
                offset: target - hit,
            });
            self.request_solve();
        }
        if let Some(d) = self.drag {
            if let Some(p) = response.interact_pointer_pos() {
                let (x, y) = self.ndc(p);
                let ray = self.camera.ray(x, y, rect.aspect_ratio());
                if let Some(t) = ray.hit_plane(d.plane_point, d.plane_normal) {
                    let target = (ray.at(t) + d.offset).as_dvec3();
                    if target.is_finite() {
                        match d.handle {
                            HandleId::HotPoint(i) => self.world.drag_target(i, target),
                            HandleId::LookAt => self.world.settings.look_at = target,
                        }
                        self.request_solve();
                    }
                }
            }
            if response.drag_stopped() || !response.dragged() {
                self.drag = None;
            }
        } else {
            let delta = response.drag_delta();
            let orbit = (response.dragged_by(egui::PointerButton::Primary) && !shift)
                || response.dragged_by(egui::PointerButton::Middle);
            let pan = (response.dragged_by(egui::PointerButton::Primary) && shift)
                || response.dragged_by(egui::PointerButton::Secondary);
            if orbit {
                self.camera.orbit(-delta.x * 0.4, delta.y * 0.4);
            } else if pan {
                let h = rect.height().max(1.0);
                self.camera.pan(-delta.x / h, delta.y / h);
            }
        }
        self.tools_input(&response, ui);
        if response.hovered() && scroll != 0.0 {
            self.camera.zoom((-scroll * 0.0015).exp());
        }
        if ui.input(|i| i.key_pressed(egui::Key::F)) && !ui.ctx().egui_wants_keyboard_input() {
            self.frame_avatar();
        }

        let painter = ui.painter_at(rect);
        if self.gpu.is_some() {
            let ppp = ui.ctx().pixels_per_point();
            let size_px = [
                (rect.width() * ppp).round().max(1.0) as u32,
                (rect.height() * ppp).round().max(1.0) as u32,
            ];
            painter.add(egui_wgpu::Callback::new_paint_callback(
                rect,
                ViewportCallback {
                    scene: Arc::clone(&self.frame_scene),
                    camera: self.camera,
                    size_px,
                    eye: false,
                },
            ));
        } else {
            painter.rect_filled(rect, 0.0, Color32::from_rgb(40, 44, 52));
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "3D viewport unavailable: no wgpu render state",
                egui::FontId::proportional(16.0),
                Color32::LIGHT_RED,
            );
        }
        painter.text(
            rect.left_top() + Vec2::new(10.0, 8.0),
            egui::Align2::LEFT_TOP,
            "drag a handle: pose  ·  left drag: orbit  ·  shift or right drag: pan  ·  wheel: zoom  ·  F: frame",
            egui::FontId::proportional(12.0),
            Color32::from_gray(190),
        );
        if self.display.torques {
            self.torque_legend(&painter, rect);
        }
        if self.display.muscles && self.world.analyses.muscles.is_some() {
            let slot = usize::from(self.display.torques);
            self.legend(&painter, rect, 1.0, "muscle activation", slot);
        }
        if let Some(o) = &self.overlays.stress {
            let slot = usize::from(self.display.torques)
                + usize::from(self.display.muscles && self.world.analyses.muscles.is_some());
            let top = o.p95_von_mises_pa / 1e3;
            self.legend(&painter, rect, top, "von Mises (kPa)", slot);
        }
        if let Some(r) = &self.world.last_solve {
            let name = match r.solver {
                SolverKind::Advanced => "advanced IK",
                SolverKind::Standard => "standard IK",
            };
            painter.text(
                rect.right_bottom() + Vec2::new(-10.0, -8.0),
                egui::Align2::RIGHT_BOTTOM,
                format!(
                    "{name} {:.2} ms · {} it · {} · {:.1} mm",
                    r.secs * 1e3,
                    r.iterations,
                    r.status.label(),
                    r.max_target_residual_m() * 1e3
                ),
                egui::FontId::monospace(12.0),
                Color32::from_gray(190),
            );
        }
        let label = self.drag.map(|d| d.handle).or(self.hovered);
        let labelled = match label {
            Some(HandleId::HotPoint(i)) => Some((
                self.world.hot_point_position(i),
                self.world.hot_points[i].label.as_str(),
            )),
            Some(HandleId::LookAt) => Some((self.world.settings.look_at, "look-at target")),
            None => None,
        };
        if let Some((at, text)) = labelled
            && let Some(p) = self.to_screen(at.as_vec3())
        {
            painter.text(
                p + Vec2::new(12.0, -12.0),
                egui::Align2::LEFT_BOTTOM,
                text,
                egui::FontId::proportional(14.0),
                Color32::WHITE,
            );
        }
    }
}

/// The handle nearest the pointer within `radius` screen points (using the projected handle
/// centre), preferring the one nearest the camera when several overlap.
pub fn pick_handle(
    handles: &[HandleView],
    pointer: Pos2,
    radius: f32,
    to_screen: impl Fn(Vec3) -> Option<Pos2>,
) -> Option<HandleId> {
    let mut best: Option<(HandleId, f32)> = None;
    for h in handles {
        let Some(p) = to_screen(h.position) else {
            continue;
        };
        let d = p.distance(pointer);
        if d <= radius && best.is_none_or(|(_, bd)| d < bd) {
            best = Some((h.id, d));
        }
    }
    best.map(|(i, _)| i)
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

/// Saves an egui screenshot as PNG, atomically.
fn save_color_image(image: &egui::ColorImage, path: &std::path::Path) -> Result<(), ViewerError> {
    let [w, h] = image.size;
    let mut bytes = Vec::with_capacity(w * h * 4);
    for c in &image.pixels {
        bytes.extend_from_slice(&c.to_srgba_unmultiplied());
    }
    let img = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
        .ok_or_else(|| ViewerError::Image("screenshot has the wrong size".into()))?;
    let png = crate::headless::encode_png(&img)?;
    Ok(stage::io::write_atomic(path, &png)?)
}

impl eframe::App for MannequinApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        MannequinApp::ui(self, ui);
    }
}

/// Opens the app window on `options.scene` and runs until it is closed.
///
/// Errors: the window or the GPU could not be set up, or a requested screenshot could not be
/// saved.
pub fn run_app(options: AppOptions) -> Result<(), ViewerError> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("mannequin")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([640.0, 400.0]),
        renderer: eframe::Renderer::Wgpu,
        multisampling: 0,
        depth_buffer: 0,
        ..Default::default()
    };
    let screenshot = options.screenshot.clone();
    let result: ScreenshotResult = Arc::new(Mutex::new(None));
    let result_in_app = Arc::clone(&result);
    eframe::run_native(
        "mannequin",
        native,
        Box::new(move |cc| {
            let gpu = cc
                .wgpu_render_state
                .as_ref()
                .map(|rs| install_viewport_renderer(rs, 1, None));
            match &gpu {
                Some(g) => eprintln!("mannequin: wgpu adapter: {g}"),
                None => eprintln!("mannequin: no wgpu render state; the viewport is disabled"),
            }
            let mut app = MannequinApp::new(options, gpu)?;
            app.screenshot_result = result_in_app;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| ViewerError::App(e.to_string()))?;
    if let Some(path) = screenshot {
        let outcome = result.lock().map(|s| s.clone()).unwrap_or(None);
        match outcome {
            Some(Ok(p)) => eprintln!("mannequin: saved screenshot {}", p.display()),
            Some(Err(e)) => return Err(ViewerError::App(format!("screenshot: {e}"))),
            None => {
                return Err(ViewerError::App(format!(
                    "no screenshot was taken for {}",
                    path.display()
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extract::HandleState;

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

    #[test]
    fn picking_takes_the_nearest_handle_within_the_radius() {
        let h = |i: usize, x: f32| HandleView {
            id: HandleId::HotPoint(i),
            position: Vec3::new(x, 0.0, 0.0),
            radius: 0.02,
            state: HandleState::Free,
            target: None,
        };
        let handles = [h(0, 0.0), h(1, 10.0), h(2, 20.0)];
        let to_screen = |p: Vec3| Some(Pos2::new(p.x, p.y));
        assert_eq!(
            pick_handle(&handles, Pos2::new(12.0, 1.0), 5.0, to_screen),
            Some(HandleId::HotPoint(1))
        );
        assert_eq!(
            pick_handle(&handles, Pos2::new(15.0, 9.0), 5.0, to_screen),
            None
        );
    }

    #[test]
    fn frame_counts_are_validated() {
        assert_eq!(parse_frame_count(" 120 ").unwrap(), 120);
        for bad in ["0", "-3", "ten", ""] {
            let e = parse_frame_count(bad).unwrap_err().to_string();
            assert!(e.contains(ENV_EXIT_AFTER_FRAMES), "{e}");
        }
    }
}
