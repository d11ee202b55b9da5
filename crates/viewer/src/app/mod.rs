//! The interactive app: a side panel and a 3D viewport where hot points are dragged.
//!
//! [`MannequinApp::ui`] draws one frame into any [`egui::Ui`]: eframe calls it through
//! [`eframe::App`], and tests call it through egui_kittest with the same wgpu render state.
//! The viewport is an egui paint callback: `prepare()` renders the frame scene into the
//! renderer's own colour + depth textures, `paint()` copies the result into egui's pass.
//!
//! This module is the shell: the frame loop, the menu bar (File, Edit, View, Help), the side
//! panel's tabs by task ([`Tab`]), the status bar, the viewport (paint callback, camera and
//! handle input, drag), undo/redo, messages and screenshots. Each side-panel section is a module of
//! its own that owns its state, its UI and what it draws (its part of
//! [`Overlays`] or of the viewport):
//!
//! - `body`: anthropometry presets and the custom-body sliders, neutral posture, pin all;
//! - `files`: New, Open, Open Recent, Save, Save As (through `file_dialog`), export and
//!   import, dropped files, the window title with the unsaved mark;
//! - `edits`: undo/redo steps and the unsaved revision;
//! - [`status`]: the status bar with the frame-time readout, the messages and help windows;
//! - `effectors`: end-effector presets and the hot points' pins and residuals;
//! - `solver`: the solver's settings, frame budget and weights, its residuals, the per-frame
//!   solve and its status line in the viewport;
//! - `measures`: the performance measures and the joints out of range;
//! - [`grasp`]: grasps of the study's object or a selected obstacle, the hand close-up;
//! - `ergonomics`: RULA, L4/L5, strength, balance, NIOSH lift, and the eye-view window;
//! - [`reach`]: reach envelopes (a [`jobs::Job`]), drawn and exported;
//! - `torques`: the joint-torque overlay's toggle and scale, its legend and bar chart;
//! - `muscles`: the muscle-activation overlay and its legend;
//! - [`stress`]: FEM force-extension curves and the stress overlay (jobs), its legend;
//! - [`motion`]: motion prediction (a job), playback on a timeline, torque plots;
//! - `tools`: OBJ avatar and props, click-to-add hot points, selection and Delete;
//! - `joints`: the joint-angle sliders.
//!
//! A section's UI reaches the rest of the app through a `Ctx` (the session, the viewport,
//! the overlays, the history, the messages and the per-frame solve).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use eframe::egui;
use egui::{Color32, Pos2, Rect, RichText, Vec2};
use glam::Vec3;

use crate::error::ViewerError;
use crate::extract::{
    DisplayOptions, FrameScene, HandleId, HandleView, Highlight, Overlays, extract_into,
};
use crate::headless::{default_camera, describe_adapter};
use crate::render::{Blitter, SceneRenderer, supported_sample_count};
use stage::camera::OrbitCamera;
use stage::scene::Scene;
use stage::session::{PoseState, Session};

mod body;
mod edits;
mod effectors;
mod ergonomics;
pub mod file_dialog;
mod files;
pub mod grasp;
pub mod jobs;
mod joints;
mod measures;
pub mod motion;
mod muscles;
pub mod opensim;
pub mod reach;
mod solver;
pub mod status;
pub mod stress;
mod tools;
mod torques;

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
    /// A motion scene to put in the Motion tab at start (`--scene` given a motion scene).
    pub motion_scene: Option<PathBuf>,
    /// An OpenSim model to open in the OpenSim tab at start (`--osim FILE.osim`).
    pub osim: Option<PathBuf>,
    /// A coordinates file for that model (`--osim-coordinates FILE.mot`).
    pub osim_coordinates: Option<PathBuf>,
    /// The folder where the app keeps its recent files (`None`: they last the session):
    /// [`ENV_CONFIG_DIR`], else `$XDG_CONFIG_HOME/mannequin`, else `~/.config/mannequin`.
    pub config_dir: Option<PathBuf>,
}

/// Environment variable: the folder of the app's settings (recent files).
pub const ENV_CONFIG_DIR: &str = "MANNEQUIN_CONFIG_DIR";

/// The app's configuration folder from the environment (see [`AppOptions::config_dir`]).
pub fn config_dir_from_env() -> Option<PathBuf> {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    var(ENV_CONFIG_DIR)
        .or_else(|| var("XDG_CONFIG_HOME").map(|d| d.join("mannequin")))
        .or_else(|| var("HOME").map(|d| d.join(".config").join("mannequin")))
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
            motion_scene: None,
            osim: None,
            osim_coordinates: None,
            config_dir: config_dir_from_env(),
        })
    }

    /// Opens the scene file at `path` instead of the default scene. A file that cannot be
    /// read or is invalid leaves the default scene and becomes a message in the side panel.
    pub fn with_scene_file(mut self, path: PathBuf) -> AppOptions {
        match Scene::load(&path).and_then(|s| Session::from_scene(&s).map(|_| s)) {
            Ok(s) => {
                self.scene = s;
                self.scene_path = Some(path);
            }
            Err(_) if files::is_motion_scene(&path) => self.motion_scene = Some(path),
            Err(e) => self.messages.push(e.to_string()),
        }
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

/// The camera and the 3D viewport: what it shows, where it is, the handle under the mouse
/// and the one dragged.
#[derive(Debug)]
struct View {
    camera: OrbitCamera,
    /// The camera was set (by the scene or a close-up): the first frame does not frame the
    /// avatar.
    camera_fixed: bool,
    /// The first frame has placed the camera.
    framed: bool,
    /// The display layers.
    display: DisplayOptions,
    /// What the renderer draws this frame.
    frame_scene: Arc<FrameScene>,
    /// The viewport's rectangle in the last frame (egui points).
    rect: Rect,
    hovered: Option<HandleId>,
    drag: Option<Drag>,
    /// The adapter description; `None` without a wgpu render state.
    gpu: Option<String>,
}

impl View {
    /// Projects a world point to screen (egui points) through the last viewport.
    fn to_screen(&self, p: Vec3) -> Option<Pos2> {
        let r = self.rect;
        if !r.is_positive() {
            return None;
        }
        let (x, y) = self.camera.project(p, r.aspect_ratio())?;
        Some(Pos2::new(
            r.left() + (x + 1.0) * 0.5 * r.width(),
            r.top() + (1.0 - y) * 0.5 * r.height(),
        ))
    }

    /// A screen point (egui points) in the viewport's normalised device coordinates.
    fn ndc(&self, p: Pos2) -> (f32, f32) {
        let r = self.rect;
        (
            (p.x - r.left()) / r.width() * 2.0 - 1.0,
            1.0 - (p.y - r.top()) / r.height() * 2.0,
        )
    }

    /// Width over height of the last viewport (1.5 before the first frame).
    fn aspect(&self) -> f32 {
        if self.rect.is_positive() {
            self.rect.aspect_ratio()
        } else {
            1.5
        }
    }

    /// The handle under `pointer`, if any.
    fn pick(&self, pointer: Pos2) -> Option<HandleId> {
        pick_handle(&self.frame_scene.handles, pointer, PICK_RADIUS_PT, |p| {
            self.to_screen(p)
        })
    }

    /// Frames a sphere of `radius` (m) about `center` (world) and keeps the camera there.
    fn close_up(&mut self, center: Vec3, radius: f32) {
        let aspect = self.aspect();
        self.camera.frame(center, radius, aspect);
        self.camera_fixed = true;
    }

    /// Frames the avatar.
    fn frame_avatar(&mut self, world: &Session) {
        let (c, r) = world.avatar_bounds();
        let aspect = self.aspect();
        self.camera.frame(c, r, aspect);
    }
}

/// The app's messages: errors (kept until cleared, listed in the messages window) and the
/// last notice; the status bar shows the latest of the two.
#[derive(Debug, Default)]
struct Messages {
    errors: Vec<String>,
    notice: Option<String>,
    /// The last message was an error (the status bar shows it rather than the notice).
    error_is_latest: bool,
}

impl Messages {
    /// Adds an error message unless it repeats the last one.
    fn report(&mut self, e: impl std::fmt::Display) {
        let msg = e.to_string();
        if self.errors.last() != Some(&msg) {
            self.errors.push(msg);
        }
        self.error_is_latest = true;
    }

    /// Adds an error message.
    fn push(&mut self, msg: String) {
        self.errors.push(msg);
        self.error_is_latest = true;
    }

    /// Replaces the notice (the status bar's line).
    fn notice(&mut self, msg: String) {
        self.notice = Some(msg);
        self.error_is_latest = false;
    }
}

/// The side panel's tabs, by task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tab {
    /// Body, end effectors, the solver, tools, joint angles.
    #[default]
    Pose,
    /// Measures, ergonomics and reach, joint torques, grasps.
    Analyse,
    /// Muscle activations and stress.
    Muscles,
    /// Motion prediction and playback.
    Motion,
    /// An imported OpenSim model: its coordinates, torques and muscles.
    OpenSim,
    /// Scene files, recent files, export and import, display.
    File,
}

impl Tab {
    /// Every tab in order.
    pub const ALL: [Tab; 6] = [
        Tab::Pose,
        Tab::Analyse,
        Tab::Muscles,
        Tab::Motion,
        Tab::OpenSim,
        Tab::File,
    ];

    /// The tab's label.
    pub fn label(self) -> &'static str {
        match self {
            Tab::Pose => "Pose",
            Tab::Analyse => "Analyse",
            Tab::Muscles => "Muscles",
            Tab::Motion => "Motion",
            Tab::OpenSim => "OpenSim",
            Tab::File => "Files",
        }
    }
}

/// What a side-panel section reaches of the app besides its own state: the session, the
/// viewport, the overlays, the history, the messages and the frame loop's solver.
struct Ctx<'a> {
    world: &'a mut Session,
    view: &'a mut View,
    overlays: &'a mut Overlays,
    edits: &'a mut edits::Edits,
    messages: &'a mut Messages,
    solve: &'a mut solver::SolveLoop,
    /// The app's frame count (for edits that join one undo step).
    frame: u64,
}

impl Ctx<'_> {
    /// Records the current state as an undo step (call before an edit).
    fn record_undo(&mut self) {
        self.edits.record(self.world.snapshot());
    }

    /// Records the state `before` an edit as an undo step, unless the same dragged widget
    /// (`dragged`, its id's value) goes on being edited: a slider drag is one step.
    fn record_undo_of(&mut self, dragged: Option<u64>, before: PoseState) {
        self.edits.record_coalesced(dragged, self.frame, before);
    }

    /// Solves again on the next frames.
    fn request_solve(&mut self) {
        self.solve.request();
    }

    /// An error message (not repeated).
    fn report(&mut self, e: impl std::fmt::Display) {
        self.messages.report(e);
    }

    /// A new body or scene: no drag goes on, the history is cleared, the solver runs.
    fn body_changed(&mut self) {
        self.view.drag = None;
        self.edits.body_changed();
        self.request_solve();
    }
}

/// The side panel's sections that keep state between frames.
#[derive(Debug, Default)]
struct Panels {
    body: body::Body,
    files: files::Files,
    grasp: grasp::GraspPanel,
    ergonomics: ergonomics::Ergonomics,
    reach: reach::ReachPanel,
    stress: stress::StressPanel,
    motion: motion::MotionPanel,
    opensim: opensim::OpenSimPanel,
    tools: tools::Tools,
}

/// Screenshot state shared with eframe's screenshot callback and with [`run_app`].
type ScreenshotResult = Arc<Mutex<Option<Result<PathBuf, String>>>>;

/// The frame count and clock, the tab, the help and messages windows, closing after a
/// number of frames, and screenshots.
#[derive(Debug)]
struct Shell {
    frames: u64,
    /// Frame times for the status bar.
    clock: status::FrameClock,
    /// The side panel's tab.
    tab: Tab,
    /// The help window is open.
    help_open: bool,
    /// The messages window is open.
    messages_open: bool,
    /// A screenshot chosen in the dialog, taken on the next frame.
    pending_screenshot: Option<PathBuf>,
    /// Close after this many frames ([`AppOptions::exit_after_frames`]).
    exit_after_frames: Option<u64>,
    /// Save the window there before closing ([`AppOptions::screenshot`]).
    exit_screenshot: Option<PathBuf>,
    /// The outcome of that screenshot, shared with [`run_app`].
    exit_screenshot_result: ScreenshotResult,
    /// The frame that asked for it.
    exit_screenshot_requested_at: Option<u64>,
    /// Where the screenshot button saves the window (PNG).
    screenshot_path: String,
    /// A screenshot the button asked for, until egui delivers it.
    button_shot: ScreenshotResult,
}

/// The app's state.
pub struct MannequinApp {
    /// The posing session.
    world: Session,
    /// The camera and the viewport.
    view: View,
    /// What the panels draw besides the session (stress, reach envelope, grasped object).
    overlays: Overlays,
    /// The per-frame solve: whether it goes on.
    solve: solver::SolveLoop,
    /// Undo/redo of edits (one step per drag, toggle, preset or slider edit) and the
    /// unsaved mark.
    edits: edits::Edits,
    /// Errors and the last notice.
    messages: Messages,
    /// The side panel's sections.
    panels: Panels,
    /// Frames, closing and screenshots.
    shell: Shell,
}

/// Pixels within which a click picks a handle (screen points).
const PICK_RADIUS_PT: f32 = 14.0;

impl MannequinApp {
    /// The app on `options.scene`. `gpu` is the adapter description that
    /// [`install_viewport_renderer`] returned after installing the viewport renderer into
    /// eframe's (or a test's) wgpu render state; with `None` the viewport shows a message
    /// instead of the 3D view.
    pub fn new(options: AppOptions, gpu: Option<String>) -> Result<MannequinApp, ViewerError> {
        let mut world = Session::from_scene(&options.scene)?;
        // The scene's posture as every face gives it (see [`MannequinApp::open_scene`]).
        world.solve_cold()?;
        let view = View {
            camera: options.scene.camera.unwrap_or_default(),
            camera_fixed: options.scene.camera.is_some(),
            framed: false,
            display: options.scene.display,
            frame_scene: Arc::new(FrameScene::default()),
            rect: Rect::NOTHING,
            hovered: None,
            drag: None,
            gpu,
        };
        let panels = Panels {
            files: files::Files::new(options.scene_path.as_deref(), options.config_dir.clone()),
            ..Panels::default()
        };
        let mut app = MannequinApp {
            world,
            view,
            overlays: Overlays::default(),
            solve: solver::SolveLoop::default(),
            edits: edits::Edits::default(),
            messages: Messages {
                error_is_latest: !options.messages.is_empty(),
                errors: options.messages,
                notice: None,
            },
            panels,
            shell: Shell {
                frames: 0,
                clock: status::FrameClock::default(),
                tab: Tab::default(),
                help_open: false,
                messages_open: false,
                pending_screenshot: None,
                exit_after_frames: options.exit_after_frames,
                exit_screenshot: options.screenshot,
                exit_screenshot_result: Arc::new(Mutex::new(None)),
                exit_screenshot_requested_at: None,
                screenshot_path: "mannequin-screenshot.png".into(),
                button_shot: Arc::new(Mutex::new(None)),
            },
        };
        if let Some(path) = &options.avatar {
            app.load_avatar_file(path);
        }
        if let Some(path) = &options.motion_scene {
            app.open_motion_scene(path);
        }
        if let Some(path) = &options.osim {
            app.open_osim(path);
        }
        if let Some(path) = &options.osim_coordinates {
            app.open_osim_coordinates(path);
        }
        app.solve.needs_solve = app.world.needs_solve();
        app.refresh_scene();
        Ok(app)
    }

    /// The panels' state and what they reach of the rest of the app.
    fn parts(&mut self) -> (&mut Panels, Ctx<'_>) {
        (
            &mut self.panels,
            Ctx {
                world: &mut self.world,
                view: &mut self.view,
                overlays: &mut self.overlays,
                edits: &mut self.edits,
                messages: &mut self.messages,
                solve: &mut self.solve,
                frame: self.shell.frames,
            },
        )
    }

    /// What the panels draw besides the session.
    pub fn overlays(&self) -> &Overlays {
        &self.overlays
    }

    /// Opens an OpenSim model in the OpenSim tab (and shows the tab); an error becomes a
    /// message.
    pub fn open_osim(&mut self, path: &std::path::Path) {
        let (panels, mut cx) = self.parts();
        panels.opensim.open(path, &mut cx);
        self.shell.tab = Tab::OpenSim;
    }

    /// Reads a coordinates file for the OpenSim tab's model; an error becomes a message.
    pub fn open_osim_coordinates(&mut self, path: &std::path::Path) {
        let (panels, mut cx) = self.parts();
        panels.opensim.open_motion(path, &mut cx);
        self.shell.tab = Tab::OpenSim;
    }

    /// Writes the OpenSim tab's static optimization over its motion as OpenSim's `.sto` files
    /// under `prefix` (its extension dropped); an error becomes a message.
    pub fn save_osim_storages(&mut self, prefix: &std::path::Path) {
        let (panels, mut cx) = self.parts();
        panels.opensim.save_storages(prefix, &mut cx);
    }

    /// The OpenSim tab's state.
    pub fn opensim(&self) -> &opensim::OpenSimPanel {
        &self.panels.opensim
    }

    /// The Muscle stress (FEM) section's state.
    pub fn stress(&self) -> &stress::StressPanel {
        &self.panels.stress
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
        self.solve.needs_solve || self.view.drag.is_some()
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
        self.edits.opened();
        self.panels.grasp.forget_report();
        // The motion, its timeline and plots, the last grasp's object and a motion's carried
        // mass belong to the scene that was open.
        self.panels.motion.clear();
        self.messages.notice = None;
        self.overlays.grasp_object = None;
        self.overlays.carried = None;
        let v = &mut self.view;
        v.display = scene.display;
        v.camera_fixed = scene.camera.is_some();
        if let Some(c) = scene.camera {
            v.camera = c;
        }
        v.framed = false;
        v.drag = None;
        v.hovered = None;
        self.request_solve();
        self.solve.needs_solve = self.world.needs_solve();
        Ok(())
    }

    /// Records the current state as an undo step (call before an edit).
    pub fn record_undo(&mut self) {
        self.edits.record(self.world.snapshot());
    }

    /// Undoes the last edit (a drag, toggle, preset or slider edit): the posture, targets and
    /// settings before it come back, unsolved. Returns whether there was one.
    pub fn undo(&mut self) -> bool {
        let current = self.world.snapshot();
        let Some(back) = self.edits.undo(current) else {
            return false;
        };
        self.go_to(&back);
        true
    }

    /// Redoes an undone edit. Returns whether there was one.
    pub fn redo(&mut self) -> bool {
        let current = self.world.snapshot();
        let Some(next) = self.edits.redo(current) else {
            return false;
        };
        self.go_to(&next);
        true
    }

    fn go_to(&mut self, state: &PoseState) {
        self.view.drag = None;
        self.panels.motion.playing = false;
        // A notice about the undone edit (a point added, a file imported) no longer holds.
        self.messages.notice = None;
        match self.world.restore(state) {
            Ok(()) => {
                // The state was a solved (or deliberately unsolved) posture: show it as it was.
                self.solve.settle();
            }
            Err(e) => {
                self.edits.body_changed();
                self.messages.report(e);
            }
        }
    }

    /// Whether an edit can be undone / redone.
    pub fn can_undo_redo(&self) -> (bool, bool) {
        self.edits.can_undo_redo()
    }

    /// Where the screenshot button saves the window.
    pub fn set_screenshot_path(&mut self, path: &std::path::Path) {
        self.shell.screenshot_path = path.display().to_string();
    }

    /// Shows the motion clip at the panel's current time (as the timeline does).
    pub fn show_motion_now(&mut self) {
        let (panels, mut cx) = self.parts();
        panels.motion.show_time(&mut cx);
    }

    /// The motion panel (e.g. for tests: its file path, its clip).
    pub fn motion_mut(&mut self) -> &mut motion::MotionPanel {
        &mut self.panels.motion
    }

    /// The reach-envelope panel (e.g. for tests: its options, its drawn envelope).
    pub fn reach_mut(&mut self) -> &mut reach::ReachPanel {
        &mut self.panels.reach
    }

    /// The side panel's tab.
    pub fn tab(&self) -> Tab {
        self.shell.tab
    }

    /// Whether the help window is open.
    pub fn help_open(&self) -> bool {
        self.shell.help_open
    }

    /// Whether the eye-view window is open.
    pub fn eye_view_open(&self) -> bool {
        self.panels.ergonomics.eye_view
    }

    /// Grasps the selected object (the scene's study object, or a selected obstacle or prop
    /// with the chosen hand) from the current posture (one undo step); the outcome shows in
    /// the Grasp section, an error among the messages.
    pub fn grasp(&mut self) {
        let (panels, mut cx) = self.parts();
        panels.grasp.grasp(&mut cx);
    }

    /// Frames the muscle solid of the stress overlay, if any.
    pub fn stress_close_up(&mut self) {
        let (_, mut cx) = self.parts();
        stress::close_up(&mut cx);
    }

    /// Frames the grasping hand (or the right hand) in a close-up.
    pub fn hand_close_up(&mut self) {
        let (panels, mut cx) = self.parts();
        panels.grasp.hand_close_up(&mut cx);
    }

    /// Saves a screenshot of the whole window to `path` (PNG, written atomically) when egui
    /// delivers the next frame; the outcome appears as a notice or a message.
    pub fn request_screenshot(&mut self, ctx: &egui::Context, path: PathBuf) {
        let result = Arc::clone(&self.shell.button_shot);
        if let Ok(mut slot) = result.lock() {
            *slot = None;
        }
        ctx.request_screenshot(move |image| {
            let saved = save_color_image(&image, &path).map(|()| path.clone());
            if let Ok(mut slot) = result.lock() {
                *slot = Some(saved.map_err(|e| e.to_string()));
            }
        });
        self.messages.notice("taking a screenshot...".into());
    }

    fn poll_screenshot(&mut self) {
        let taken = self
            .shell
            .button_shot
            .lock()
            .ok()
            .and_then(|mut s| s.take());
        match taken {
            Some(Ok(p)) => self
                .messages
                .notice(format!("screenshot saved to {}", p.display())),
            Some(Err(e)) => self.messages.push(format!("screenshot not saved: {e}")),
            None => {}
        }
    }

    /// The camera.
    pub fn camera(&self) -> &OrbitCamera {
        &self.view.camera
    }

    /// Display options (mutable, e.g. for tests).
    pub fn display_mut(&mut self) -> &mut DisplayOptions {
        &mut self.view.display
    }

    /// Error and status messages shown in the side panel.
    pub fn messages(&self) -> &[String] {
        &self.messages.errors
    }

    /// The viewport's rectangle in the last frame (egui points).
    pub fn viewport_rect(&self) -> Rect {
        self.view.rect
    }

    /// Frames drawn so far.
    pub fn frames(&self) -> u64 {
        self.shell.frames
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
        self.view.to_screen(p)
    }

    fn refresh_scene(&mut self) {
        let v = &mut self.view;
        let highlight = Highlight {
            hovered: v.hovered,
            dragged: v.drag.map(|d| d.handle),
        };
        let scene = Arc::make_mut(&mut v.frame_scene);
        extract_into(scene, &self.world, &self.overlays, &v.display, highlight);
    }

    /// Draws one frame of the whole app into `ui`.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.shell.frames += 1;
        if self.shell.frames == 1 {
            // Small print readable at a glance (egui's default is about 9 px).
            ui.ctx().global_style_mut(|s| {
                s.text_styles
                    .insert(egui::TextStyle::Small, egui::FontId::proportional(11.5));
            });
        }
        self.shell.clock.start(std::time::Instant::now());
        self.shortcuts(ui);
        {
            // The background jobs' results and playback.
            let (panels, mut cx) = self.parts();
            panels.motion.update(&mut cx);
            panels.stress.update(ui.ctx(), &mut cx);
            panels.reach.update(&mut cx);
            panels.opensim.update(&mut cx);
        }
        self.poll_screenshot();
        {
            let (panels, mut cx) = self.parts();
            panels.tools.update(&mut cx);
        }
        let dropped: Vec<PathBuf> = ui.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        if !dropped.is_empty() {
            let request = {
                let (panels, mut cx) = self.parts();
                panels.files.dropped(&dropped, &mut cx)
            };
            self.file_request(request);
        }
        egui::Panel::top("mannequin menu bar").show(ui, |ui| self.menu_bar(ui));
        egui::Panel::bottom("mannequin status bar").show(ui, |ui| {
            status::status_bar(
                ui,
                &self.messages,
                &self.shell.clock,
                &self.world,
                &mut self.shell.messages_open,
            );
        });
        egui::Panel::left("mannequin side panel")
            .resizable(true)
            .default_size(320.0)
            .size_range(260.0..=460.0)
            .show(ui, |ui| self.side_panel(ui));
        if self.panels.motion.clip().is_some() {
            egui::Panel::bottom("mannequin timeline")
                .resizable(true)
                .default_size(250.0)
                .show(ui, |ui| {
                    let (panels, mut cx) = self.parts();
                    panels.motion.timeline_ui(ui, &mut cx);
                });
        }
        egui::CentralPanel::no_frame().show(ui, |ui| self.viewport_ui(ui));
        {
            let (panels, mut cx) = self.parts();
            panels.ergonomics.eye_view_window(ui.ctx(), &mut cx);
        }
        let request = {
            let (panels, mut cx) = self.parts();
            panels.files.windows(ui.ctx(), &mut cx)
        };
        self.file_request(request);
        if let Some(p) = self.shell.pending_screenshot.take() {
            self.request_screenshot(ui.ctx(), p);
        }
        status::help_window(
            ui.ctx(),
            &mut self.shell.help_open,
            self.view.gpu.as_deref(),
        );
        status::messages_window(ui.ctx(), &mut self.messages, &mut self.shell.messages_open);
        if ui.ctx().input(|i| !i.raw.hovered_files.is_empty()) {
            paint_drop_hint(ui.ctx());
        }
        // A motion target's drag re-plans the motion, not the posture.
        let posing = self
            .view
            .drag
            .is_some_and(|d| !matches!(d.handle, HandleId::MotionTarget(_)));
        self.solve.step(&mut self.world, &mut self.messages, posing);
        self.refresh_scene();
        self.panels.files.update_title(ui.ctx(), self.edits.dirty());
        self.exit_and_screenshot(ui.ctx());
        self.shell.clock.end(std::time::Instant::now());
    }

    /// The keyboard shortcuts (listed in the help window, [`status::SHORTCUTS`]).
    fn shortcuts(&mut self, ui: &mut egui::Ui) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let cmd = Modifiers::COMMAND;
        let cmd_shift = Modifiers::COMMAND | Modifiers::SHIFT;
        let typing = ui.ctx().egui_wants_keyboard_input();
        let (redo, undo, new, open, save_as, save, help, space) = ui.input_mut(|i| {
            let redo = i.consume_shortcut(&KeyboardShortcut::new(cmd_shift, Key::Z))
                || i.consume_shortcut(&KeyboardShortcut::new(cmd, Key::Y));
            let undo = i.consume_shortcut(&KeyboardShortcut::new(cmd, Key::Z));
            let new = i.consume_shortcut(&KeyboardShortcut::new(cmd, Key::N));
            let open = i.consume_shortcut(&KeyboardShortcut::new(cmd, Key::O));
            let save_as = i.consume_shortcut(&KeyboardShortcut::new(cmd_shift, Key::S));
            let save = i.consume_shortcut(&KeyboardShortcut::new(cmd, Key::S));
            let help = i.key_pressed(Key::F1);
            let space = !typing && i.key_pressed(Key::Space);
            (redo, undo, new, open, save_as, save, help, space)
        });
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        if new {
            self.file_request(Some(files::Request::New));
        }
        if open {
            let start = self.panels.files.base_path();
            self.panels
                .files
                .open_dialog(file_dialog::Purpose::OpenScene, &start);
        }
        if save_as {
            let start = self.panels.files.base_path();
            self.panels
                .files
                .open_dialog(file_dialog::Purpose::SaveSceneAs, &start);
        } else if save {
            self.save();
        }
        if help {
            self.shell.help_open = !self.shell.help_open;
        }
        if space && self.panels.motion.clip().is_some() {
            self.panels.motion.toggle_play();
        }
    }

    /// Does what the files ask: open a scene, start a new one, or use a chosen file.
    fn file_request(&mut self, request: Option<files::Request>) {
        use file_dialog::Purpose;
        match request {
            Some(files::Request::Load(path)) => self.load_scene_file(&path),
            Some(files::Request::New) => match self.open_scene(&Scene::default_scene()) {
                Ok(()) => {
                    self.panels.files.scene_path = None;
                    self.messages.notice("new scene (untitled)".into());
                }
                Err(e) => self.messages.report(e),
            },
            Some(files::Request::Chosen(Purpose::LoadAvatar, p)) => self.load_avatar_file(&p),
            Some(files::Request::Chosen(Purpose::AddProp, p)) => {
                let t = &self.panels.tools;
                let prop = t.prop_at(&p.display().to_string());
                self.add_prop_file(&prop);
            }
            Some(files::Request::Chosen(Purpose::OpenMotion, p)) => {
                self.panels.motion.path = p.display().to_string();
                self.shell.tab = Tab::Motion;
            }
            Some(files::Request::Chosen(Purpose::OpenOsim, p)) => self.open_osim(&p),
            Some(files::Request::Chosen(Purpose::OpenOsimMotion, p)) => {
                self.open_osim_coordinates(&p);
            }
            Some(files::Request::Chosen(Purpose::SaveOsimSto, p)) => self.save_osim_storages(&p),
            Some(files::Request::Chosen(Purpose::SaveMotionScene, p)) => {
                match self.panels.motion.save_scene(&p) {
                    Ok(()) => self.messages.notice(format!("saved {}", p.display())),
                    Err(e) => self
                        .messages
                        .report(format!("cannot save {}: {e}", p.display())),
                }
            }
            Some(files::Request::Chosen(Purpose::Screenshot, p)) => {
                self.shell.screenshot_path = p.display().to_string();
                self.shell.pending_screenshot = Some(p);
            }
            Some(files::Request::Chosen(..)) | None => {}
        }
    }

    /// The menu bar: File, Edit, View, Help.
    fn menu_bar(&mut self, ui: &mut egui::Ui) {
        use file_dialog::Purpose;
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("New          Ctrl+N").clicked() {
                    self.file_request(Some(files::Request::New));
                }
                if ui.button("Open...      Ctrl+O").clicked() {
                    let start = self.panels.files.base_path();
                    self.panels.files.open_dialog(Purpose::OpenScene, &start);
                }
                ui.menu_button("Open recent", |ui| {
                    let recent = self.panels.files.recent().to_vec();
                    if recent.is_empty() {
                        ui.label("none yet");
                    }
                    for p in recent {
                        if ui.button(p.display().to_string()).clicked() {
                            self.load_scene_file(&p);
                        }
                    }
                });
                if ui.button("Save         Ctrl+S").clicked() {
                    self.save();
                }
                if ui.button("Save as...   Ctrl+Shift+S").clicked() {
                    let start = self.panels.files.base_path();
                    self.panels.files.open_dialog(Purpose::SaveSceneAs, &start);
                }
                ui.separator();
                for (label, purpose, ext) in [
                    ("Export glTF...", Purpose::ExportGlb, "glb"),
                    ("Export BVH...", Purpose::ExportBvh, "bvh"),
                    ("Import glTF posture...", Purpose::ImportGltf, "glb"),
                ] {
                    if ui.button(label).clicked() {
                        let start = self.panels.files.base_path().with_extension(ext);
                        self.panels.files.open_dialog(purpose, &start);
                    }
                }
                ui.separator();
                if ui.button("Load avatar (OBJ)...").clicked() {
                    self.panels.files.open_dialog(
                        Purpose::LoadAvatar,
                        Path::new("data/mesh/makehuman_base.obj"),
                    );
                }
                if ui.button("Add prop (OBJ)...").clicked() {
                    self.panels
                        .files
                        .open_dialog(Purpose::AddProp, Path::new("assets/props/car_seat.obj"));
                }
                if ui.button("Open motion scene...").clicked() {
                    let start = PathBuf::from(self.panels.motion.path.trim());
                    self.panels.files.open_dialog(Purpose::OpenMotion, &start);
                }
                ui.separator();
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("Edit", |ui| {
                let (can_undo, can_redo) = self.can_undo_redo();
                if ui
                    .add_enabled(can_undo, egui::Button::new("Undo   Ctrl+Z"))
                    .clicked()
                {
                    self.undo();
                }
                if ui
                    .add_enabled(can_redo, egui::Button::new("Redo   Ctrl+Shift+Z"))
                    .clicked()
                {
                    self.redo();
                }
            });
            ui.menu_button("View", |ui| self.display_ui(ui));
            ui.menu_button("Help", |ui| {
                if ui.button("Shortcuts and measures   F1").clicked() {
                    self.shell.help_open = true;
                }
            });
            ui.separator();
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
            ui.separator();
            ui.label(RichText::new(self.window_title()).weak());
        });
    }

    /// Solves again on the next frames (after a change of targets or settings).
    pub fn request_solve(&mut self) {
        self.solve.request();
    }

    fn exit_and_screenshot(&mut self, ctx: &egui::Context) {
        let Some(n) = self.shell.exit_after_frames else {
            if self.solving() || self.panels.motion.animating() || self.panels.opensim.animating() {
                ctx.request_repaint();
            }
            return;
        };
        ctx.request_repaint();
        let s = &mut self.shell;
        if s.frames < n {
            return;
        }
        match (&s.exit_screenshot, s.exit_screenshot_requested_at) {
            (Some(path), None) => {
                let path = path.clone();
                let result = Arc::clone(&s.exit_screenshot_result);
                ctx.request_screenshot(move |image| {
                    let saved = save_color_image(&image, &path).map(|()| path.clone());
                    if let Ok(mut slot) = result.lock() {
                        *slot = Some(saved.map_err(|e| e.to_string()));
                    }
                });
                s.exit_screenshot_requested_at = Some(s.frames);
            }
            (Some(_), Some(at)) => {
                let done = s
                    .exit_screenshot_result
                    .lock()
                    .map(|s| s.is_some())
                    .unwrap_or(true);
                // Give up waiting for the integration after 120 more frames.
                if done || s.frames > at + 120 {
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            (None, _) => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
        }
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            for t in Tab::ALL {
                ui.selectable_value(&mut self.shell.tab, t, RichText::new(t.label()).strong());
            }
        });
        ui.separator();
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| match self.shell.tab {
                Tab::Pose => self.pose_tab(ui),
                Tab::Analyse => self.analyse_tab(ui),
                Tab::Muscles => {
                    let (panels, mut cx) = self.parts();
                    muscles::ui(ui, &mut cx);
                    ui.separator();
                    panels.stress.section_ui(ui, &mut cx);
                }
                Tab::Motion => {
                    if let Some((purpose, start)) = self.panels.motion.controls_ui(ui) {
                        self.panels.files.open_dialog(purpose, &start);
                    }
                }
                Tab::OpenSim => {
                    let dialog = {
                        let (panels, mut cx) = self.parts();
                        panels.opensim.ui(ui, &mut cx)
                    };
                    if let Some((purpose, start)) = dialog {
                        self.panels.files.open_dialog(purpose, &start);
                    }
                }
                Tab::File => {
                    let request = {
                        let (panels, mut cx) = self.parts();
                        panels.files.ui(ui, &mut cx)
                    };
                    self.file_request(request);
                    ui.separator();
                    ui.strong("Display");
                    self.display_ui(ui);
                }
            });
    }

    /// The Pose tab: body, end effectors, the solver, the tools, joint angles.
    fn pose_tab(&mut self, ui: &mut egui::Ui) {
        let playback = self.panels.motion.shown() && self.world.last_solve.is_none();
        let (panels, mut cx) = self.parts();
        panels.body.ui(ui, &mut cx);
        ui.separator();
        effectors::ui(ui, &mut cx, playback);
        ui.separator();
        solver::ui(ui, &mut cx);
        ui.separator();
        panels.tools.ui(ui, &mut cx);
        ui.separator();
        joints::ui(ui, &mut cx);
    }

    /// The Analyse tab: measures, ergonomics and reach, joint torques, grasps.
    fn analyse_tab(&mut self, ui: &mut egui::Ui) {
        let (panels, mut cx) = self.parts();
        measures::ui(ui, cx.world);
        ui.separator();
        let base = panels.files.base_path().display().to_string();
        panels.ergonomics.ui(ui, &mut cx, &mut panels.reach, &base);
        ui.separator();
        torques::ui(ui, &mut cx);
        ui.separator();
        panels.grasp.ui(ui, &mut cx);
    }

    /// The display layers, framing and the screenshot (the View menu and the File tab).
    fn display_ui(&mut self, ui: &mut egui::Ui) {
        let d = &mut self.view.display;
        ui.checkbox(&mut d.surface, "surface");
        ui.checkbox(&mut d.skeleton, "skeleton");
        ui.checkbox(&mut d.spheres, "collision spheres");
        ui.checkbox(&mut d.handles, "handles");
        ui.checkbox(&mut d.grid, "grid");
        ui.checkbox(&mut d.shadows, "shadows");
        if ui.button("Frame avatar (F)").clicked() {
            self.view.frame_avatar(&self.world);
        }
        if ui
            .button("Screenshot")
            .on_hover_text("Save the window as PNG to the path below")
            .clicked()
        {
            let path = PathBuf::from(self.shell.screenshot_path.trim());
            self.request_screenshot(ui.ctx(), path);
        }
        if ui.button("Screenshot as...").clicked() {
            let start = PathBuf::from(self.shell.screenshot_path.trim());
            self.panels
                .files
                .open_dialog(file_dialog::Purpose::Screenshot, &start);
        }
        ui.add(
            egui::TextEdit::singleline(&mut self.shell.screenshot_path)
                .hint_text("mannequin-screenshot.png")
                .desired_width(240.0),
        );
    }

    fn viewport_ui(&mut self, ui: &mut egui::Ui) {
        let size = ui.available_size().max(Vec2::splat(16.0));
        let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
        let v = &mut self.view;
        v.rect = rect;
        if !v.framed {
            if !v.camera_fixed {
                v.camera = default_camera(&self.world, rect.aspect_ratio());
            }
            v.framed = true;
        }
        let (shift, scroll, press_origin) = ui.input(|i| {
            (
                i.modifiers.shift,
                i.smooth_scroll_delta.y,
                i.pointer.press_origin(),
            )
        });

        // Hover.
        v.hovered = match (v.drag, response.hover_pos()) {
            (None, Some(p)) => v.pick(p),
            _ => None,
        };
        // Start dragging a handle.
        if v.drag.is_none()
            && response.drag_started_by(egui::PointerButton::Primary)
            && !shift
            && let Some(origin) = press_origin
            && let Some(handle) = v.pick(origin)
        {
            self.panels.motion.playing = false;
            let target = match handle {
                HandleId::HotPoint(i) => {
                    self.edits.record(self.world.snapshot());
                    if !self.world.hot_points[i].pinned {
                        self.world.set_pinned(i, true);
                    }
                    self.world.hot_points[i].target.as_vec3()
                }
                HandleId::LookAt => {
                    self.edits.record(self.world.snapshot());
                    self.world.settings.look_at.as_vec3()
                }
                HandleId::MotionTarget(i) => self
                    .overlays
                    .motion_targets
                    .get(i)
                    .map_or(Vec3::ZERO, |t| t.position),
            };
            let normal = v.camera.forward();
            let (x, y) = v.ndc(origin);
            let ray = v.camera.ray(x, y, rect.aspect_ratio());
            let hit = ray
                .hit_plane(target, normal)
                .map(|t| ray.at(t))
                .unwrap_or(target);
            v.drag = Some(Drag {
                handle,
                plane_point: target,
                plane_normal: normal,
                offset: target - hit,
            });
            if !matches!(handle, HandleId::MotionTarget(_)) {
                self.solve.request();
            }
        }
        if let Some(d) = v.drag {
            if let Some(p) = response.interact_pointer_pos() {
                let (x, y) = v.ndc(p);
                let ray = v.camera.ray(x, y, rect.aspect_ratio());
                if let Some(t) = ray.hit_plane(d.plane_point, d.plane_normal) {
                    let target = (ray.at(t) + d.offset).as_dvec3();
                    if target.is_finite() {
                        match d.handle {
                            HandleId::HotPoint(i) => {
                                self.world.drag_target(i, target);
                                self.solve.request();
                            }
                            HandleId::LookAt => {
                                self.world.settings.look_at = target;
                                self.solve.request();
                            }
                            HandleId::MotionTarget(i) => {
                                self.panels.motion.drag_target(i, target);
                            }
                        }
                    }
                }
            }
            if response.drag_stopped() || !response.dragged() {
                v.drag = None;
                if matches!(d.handle, HandleId::MotionTarget(_)) {
                    self.panels.motion.drag_released();
                }
            }
        } else {
            let delta = response.drag_delta();
            let orbit = (response.dragged_by(egui::PointerButton::Primary) && !shift)
                || response.dragged_by(egui::PointerButton::Middle);
            let pan = (response.dragged_by(egui::PointerButton::Primary) && shift)
                || response.dragged_by(egui::PointerButton::Secondary);
            if orbit {
                v.camera.orbit(-delta.x * 0.4, delta.y * 0.4);
            } else if pan {
                let h = rect.height().max(1.0);
                v.camera.pan(-delta.x / h, delta.y / h);
            }
        }
        {
            let (panels, mut cx) = self.parts();
            panels.tools.input(&response, ui, &mut cx);
        }
        let v = &mut self.view;
        if response.hovered() && scroll != 0.0 {
            v.camera.zoom((-scroll * 0.0015).exp());
        }
        if ui.input(|i| i.key_pressed(egui::Key::F)) && !ui.ctx().egui_wants_keyboard_input() {
            v.frame_avatar(&self.world);
        }

        let painter = ui.painter_at(rect);
        if v.gpu.is_some() {
            let ppp = ui.ctx().pixels_per_point();
            let size_px = [
                (rect.width() * ppp).round().max(1.0) as u32,
                (rect.height() * ppp).round().max(1.0) as u32,
            ];
            painter.add(egui_wgpu::Callback::new_paint_callback(
                rect,
                ViewportCallback {
                    scene: Arc::clone(&v.frame_scene),
                    camera: v.camera,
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
        let hint = if self.overlays.motion_targets.is_empty() {
            "drag a handle: pose  ·  left drag: orbit  ·  shift or right drag: pan  ·  wheel: zoom  ·  F: frame"
        } else {
            "drag a motion target (via point, start, end): re-plan  ·  left drag: orbit  ·  shift or right drag: pan  ·  wheel: zoom  ·  F: frame"
        };
        painter.text(
            rect.left_top() + Vec2::new(10.0, 8.0),
            egui::Align2::LEFT_TOP,
            hint,
            egui::FontId::proportional(12.0),
            Color32::from_gray(190),
        );
        // The overlays' legends, side by side from the right.
        let (world, display) = (&self.world, &self.view.display);
        let mut slot = torques::paint_legend(&painter, rect, world, display, 0);
        slot += muscles::paint_legend(&painter, rect, world, display, slot);
        stress::paint_legend(&painter, rect, &self.overlays, slot);
        solver::paint_status(&painter, rect, world);
        let v = &self.view;
        let label = v.drag.map(|d| d.handle).or(v.hovered);
        let labelled = match label {
            Some(HandleId::HotPoint(i)) => Some((
                world.hot_point_position(i),
                world.hot_points[i].label.as_str(),
            )),
            Some(HandleId::LookAt) => Some((world.settings.look_at, "look-at target")),
            Some(HandleId::MotionTarget(i)) => self
                .overlays
                .motion_targets
                .get(i)
                .map(|t| (t.position.as_dvec3(), t.label.as_str())),
            None => None,
        };
        if let Some((at, text)) = labelled
            && let Some(p) = v.to_screen(at.as_vec3())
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
    // A motion's targets first: at the end of a motion the hand's hot point sits on the end
    // target, and the motion shown is what a drag there means to edit.
    let mut best: Option<(HandleId, f32, bool)> = None;
    for h in handles {
        let Some(p) = to_screen(h.position) else {
            continue;
        };
        let d = p.distance(pointer);
        let motion = matches!(h.id, HandleId::MotionTarget(_));
        let better = best.is_none_or(|(_, bd, bm)| (motion && !bm) || (motion == bm && d < bd));
        if d <= radius && better {
            best = Some((h.id, d, motion));
        }
    }
    best.map(|(i, _, _)| i)
}

/// While files are dragged over the window: a hint over everything.
fn paint_drop_hint(ctx: &egui::Context) {
    let rect = ctx.content_rect();
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::unique("mannequin drop hint"),
    ));
    painter.rect_filled(rect, 0.0, Color32::from_black_alpha(160));
    painter.text(
        rect.center(),
        egui::Align2::CENTER_CENTER,
        "Drop to open: a scene (.json), an OBJ (avatar or prop), a .glb posture",
        egui::FontId::proportional(20.0),
        Color32::WHITE,
    );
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
            app.shell.exit_screenshot_result = result_in_app;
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
        // A motion's target wins over a nearer hot point within the radius.
        let mut with_target = handles.to_vec();
        with_target.push(HandleView {
            id: HandleId::MotionTarget(0),
            position: Vec3::new(13.0, 0.0, 0.0),
            ..handles[0].clone()
        });
        assert_eq!(
            pick_handle(&with_target, Pos2::new(11.0, 0.0), 5.0, to_screen),
            Some(HandleId::MotionTarget(0))
        );
        assert_eq!(
            pick_handle(&with_target, Pos2::new(1.0, 0.0), 5.0, to_screen),
            Some(HandleId::HotPoint(0))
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
