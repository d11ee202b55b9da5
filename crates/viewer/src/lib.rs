//! The mannequin app: the eframe window, its side-panel features, the wgpu renderer and the
//! offscreen renderer. Everything without a window or a GPU (scene files, the posing session,
//! analyses, export) is the engine, [`stage`].
//!
//! Data flow, one frame:
//!
//! ```text
//! stage::Session (model, q, pinned targets, look-at, settings)
//!   --solve_posture: optim's IkSession (advanced IK: warm-started, time-boxed per frame)
//!                    or the standard IK (damped least squares)--> q
//!   --forward kinematics--> joint frames --skinning--> posed avatar surface
//!   --extract (pure)--> FrameScene (triangles, lines, handles)
//!   --render::SceneRenderer (wgpu)--> colour texture --> egui viewport | PNG
//! ```
//!
//! - [`extract`]: the pure scene extraction; [`render`]: its wgpu renderer.
//! - [`eye_view`]: the avatar's view from its eyes with the visual acuity field.
//! - [`app`]: the window: the shell and one module per side-panel section.
//! - [`app::jobs`]: the one background-job type of every long task (progress, cancel).
//! - [`app::grasp`]: the scene's grasp study solved on the avatar's hand.
//! - [`app::motion`]: motion prediction on a worker thread, playback and torque plots.
//! - [`app::reach`]: reach envelopes on a worker thread, drawn and exported.
//! - [`app::stress`]: FEM force-extension curves and the stress overlay of a muscle solid.
//! - [`overlay`]: the colour maps and legend scale of the overlays.
//! - [`picking`]: ray picking on the skinned surface (a BVH).
//! - [`headless`]: offscreen rendering to images (lavapipe in CI).

pub mod app;
pub mod error;
pub mod extract;
pub mod eye_view;
pub mod headless;
pub mod overlay;
pub mod picking;
pub mod render;

pub use app::{AppOptions, MannequinApp, run_app};
pub use error::ViewerError;
pub use headless::{HeadlessRenderer, render_scene_png};

/// Re-exported for the binary and tests: the egui, egui-wgpu and wgpu versions the viewer
/// is built with.
pub use eframe::egui;
pub use egui_wgpu;
pub use wgpu;
