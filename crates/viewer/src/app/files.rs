//! The Scene file section: the scene path, load, save (asking once before overwriting a file)
//! and the default scene; glTF export of the posed avatar and import of an exported posture,
//! beside the scene file (the path with the extension `.glb`).

use std::path::{Path, PathBuf};

use eframe::egui::{self, RichText};

use super::{Ctx, MannequinApp, Messages};

/// The scene path the field shows when the app did not open a file.
const DEFAULT_SCENE_PATH: &str = "assets/scenes/reach-over-table.json";

/// The section's state.
#[derive(Debug)]
pub(super) struct Files {
    /// The scene path field.
    scene_path: String,
    /// An existing file that the next "Save scene" overwrites (asked once).
    overwrite_armed: Option<PathBuf>,
}

impl Default for Files {
    fn default() -> Self {
        Files::at(None)
    }
}

/// What the section asks of the app: opening a scene replaces the session and every
/// section's state that belongs to it.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Request {
    /// Open the scene file at this path.
    Load(PathBuf),
    /// Open the default scene.
    Default,
}

impl Files {
    /// The section with `path` in its field (or the default scene's path).
    pub(super) fn at(path: Option<&Path>) -> Files {
        Files {
            scene_path: path
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| DEFAULT_SCENE_PATH.to_owned()),
            overwrite_armed: None,
        }
    }

    /// The scene path field (other files are written beside it).
    pub(super) fn scene_path(&self) -> &str {
        self.scene_path.trim()
    }

    /// The section's widgets (the notice below them is [`notice_ui`]). Saving, export and
    /// import happen here; loading is returned for the app to do.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) -> Option<Request> {
        let mut request = None;
        ui.strong("Scene file");
        ui.add(
            egui::TextEdit::singleline(&mut self.scene_path)
                .hint_text(DEFAULT_SCENE_PATH)
                .desired_width(f32::INFINITY),
        );
        ui.horizontal(|ui| {
            if ui
                .button("Load scene")
                .on_hover_text("Open a scene file (the CLI's format, e.g. assets/scenes/*.json)")
                .clicked()
            {
                request = Some(Request::Load(PathBuf::from(self.scene_path())));
            }
            if ui
                .button("Save scene")
                .on_hover_text("Save body, posture, pinned targets, settings, camera; `mannequin solve` reads it")
                .clicked()
            {
                let path = PathBuf::from(self.scene_path());
                if path.exists() && self.overwrite_armed.as_ref() != Some(&path) {
                    cx.messages.notice(format!(
                        "{} exists: press Save scene again to overwrite it",
                        path.display()
                    ));
                    self.overwrite_armed = Some(path);
                } else {
                    self.overwrite_armed = None;
                    save_scene(cx, &path);
                }
            }
            if ui.button("Default scene").clicked() {
                request = Some(Request::Default);
            }
        });
        // glTF beside the scene file: the path with the extension .glb (stage::export).
        ui.horizontal(|ui| {
            let glb = PathBuf::from(self.scene_path()).with_extension("glb");
            if ui
                .button("Export glTF")
                .on_hover_text(
                    "Skinned avatar, skeleton, posture and props as .glb beside the scene file",
                )
                .clicked()
            {
                cx.messages
                    .notice(match stage::export::export_session(cx.world, &glb, None) {
                        Ok(_) => format!("exported {}", glb.display()),
                        Err(e) => format!("export failed: {e}"),
                    });
            }
            if ui
                .button("Import glTF")
                .on_hover_text("Read the posture of a .glb exported by mannequin")
                .clicked()
            {
                let before = cx.world.snapshot();
                let imported = stage::export::import_into_session(cx.world, &glb);
                if imported.is_ok() {
                    cx.history.record(before);
                    cx.solve.needs_solve = false;
                }
                cx.messages.notice(match imported {
                    Ok(_) => format!("imported the posture of {}", glb.display()),
                    Err(e) => format!("import failed: {e}"),
                });
            }
        });
        request
    }
}

/// The last notice (opened, saved, exported, ...), small, under the section.
pub(super) fn notice_ui(ui: &mut egui::Ui, messages: &Messages) {
    if let Some(n) = &messages.notice {
        ui.label(RichText::new(n).small().weak());
    }
}

/// Saves the session as a scene file (with the camera and display layers) to `path`,
/// atomically; the outcome is a notice or a message.
fn save_scene(cx: &mut Ctx, path: &Path) {
    let scene = cx.world.to_scene(Some(cx.view.camera), cx.view.display);
    match scene.save(path) {
        Ok(()) => cx.messages.notice(format!("saved {}", path.display())),
        Err(e) => cx.report(e),
    }
}

impl MannequinApp {
    /// Loads the scene file at `path` ([`MannequinApp::open_scene`]); errors become messages.
    pub fn load_scene_file(&mut self, path: &Path) {
        match stage::scene::Scene::load(path).and_then(|s| self.open_scene(&s)) {
            Ok(()) => self.messages.notice(format!("opened {}", path.display())),
            Err(e) => self.messages.report(e),
        }
    }

    /// Saves the current scene (the CLI's format plus camera, props, display, solver
    /// settings) to `path`, atomically; errors become messages.
    pub fn save_scene_file(&mut self, path: &Path) {
        let (_, mut cx) = self.parts();
        save_scene(&mut cx, path);
    }
}
