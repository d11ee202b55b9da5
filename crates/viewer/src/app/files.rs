//! Files as a desktop app handles them: New, Open, Open Recent, Save and Save As (through the
//! egui-native [`FileDialog`]), a confirmation before a save replaces a file the project ships,
//! drag and drop of scene, OBJ and glTF files onto the window, glTF and BVH export and glTF
//! import, and the window title with the file name and an unsaved mark. The default scene
//! starts untitled.
//!
//! Recent files persist in `recent-files.json` of the app's configuration folder
//! ([`crate::AppOptions::config_dir`]), written atomically; without one they last the session.

use std::path::{Path, PathBuf};

use eframe::egui::{self, RichText};
use stage::export::Rig;

use super::file_dialog::{FileDialog, Outcome, Purpose, is_shipped};
use super::{Ctx, MannequinApp};

/// Recent files kept.
pub const MAX_RECENT: usize = 10;
/// Bytes of the recent-files list read at most.
const MAX_RECENT_BYTES: u64 = 64 * 1024;
/// The recent-files list's name in the configuration folder.
const RECENT_FILE: &str = "recent-files.json";

/// The files' state.
#[derive(Debug, Default)]
pub(super) struct Files {
    /// The scene file the session came from or was saved to; `None`: untitled.
    pub(super) scene_path: Option<PathBuf>,
    /// Recently opened or saved scene files, newest first.
    recent: Vec<PathBuf>,
    /// Where the recent files persist (`None`: in memory only).
    config_dir: Option<PathBuf>,
    /// The open file dialog.
    dialog: Option<FileDialog>,
    /// A plain Save over a shipped file, waiting for the user's choice.
    confirm_shipped: Option<PathBuf>,
    /// A dropped OBJ file, waiting for "avatar or prop".
    dropped_obj: Option<PathBuf>,
    /// The rig the exports write.
    pub(super) rig: Rig,
    /// The last window title sent.
    title_sent: String,
}

/// What the files ask of the app (opening replaces the session and the sections' state).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Request {
    /// Open the scene file at this path.
    Load(PathBuf),
    /// A new untitled session on the default scene.
    New,
    /// The dialog chose a path for another section (avatar, prop, motion, screenshot).
    Chosen(Purpose, PathBuf),
}

impl Files {
    /// The files' state for a session opened from `path` (`None`: untitled), with recent
    /// files read from `config_dir`.
    pub(super) fn new(path: Option<&Path>, config_dir: Option<PathBuf>) -> Files {
        let mut f = Files {
            scene_path: path.map(Path::to_path_buf),
            config_dir,
            ..Files::default()
        };
        f.recent = f.read_recent();
        if let Some(p) = path {
            f.remember(p);
        }
        f
    }

    /// Where other files go by default: beside the scene file, or in the working folder.
    pub(super) fn base_path(&self) -> PathBuf {
        self.scene_path
            .clone()
            .unwrap_or_else(|| PathBuf::from("untitled.json"))
    }

    /// The scene's file name, or "Untitled".
    pub(super) fn display_name(&self) -> String {
        self.scene_path
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "Untitled".to_owned())
    }

    /// The window title: the file name, a `*` when unsaved, and the app's name.
    pub(super) fn title(&self, dirty: bool) -> String {
        let mark = if dirty { "*" } else { "" };
        format!("{}{mark} - mannequin", self.display_name())
    }

    /// Recent scene files, newest first.
    pub(super) fn recent(&self) -> &[PathBuf] {
        &self.recent
    }

    /// The open dialog (e.g. for tests).
    pub(super) fn dialog_mut(&mut self) -> Option<&mut FileDialog> {
        self.dialog.as_mut()
    }

    /// Opens the file dialog for `purpose`, starting at `start`.
    pub(super) fn open_dialog(&mut self, purpose: Purpose, start: &Path) {
        self.dialog = Some(FileDialog::new(purpose, start));
    }

    /// Puts `path` first among the recent files and writes the list.
    pub(super) fn remember(&mut self, path: &Path) {
        let p = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|r| r != &p);
        self.recent.insert(0, p);
        self.recent.truncate(MAX_RECENT);
        self.write_recent();
    }

    fn read_recent(&self) -> Vec<PathBuf> {
        let Some(dir) = &self.config_dir else {
            return Vec::new();
        };
        let path = dir.join(RECENT_FILE);
        let Ok(meta) = std::fs::metadata(&path) else {
            return Vec::new();
        };
        if meta.len() > MAX_RECENT_BYTES {
            return Vec::new();
        }
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let list: Vec<String> = serde_json::from_str(&text).unwrap_or_default();
        list.into_iter()
            .take(MAX_RECENT)
            .map(PathBuf::from)
            .collect()
    }

    fn write_recent(&self) {
        let Some(dir) = &self.config_dir else {
            return;
        };
        let list: Vec<String> = self
            .recent
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        if let Ok(text) = serde_json::to_string_pretty(&list) {
            let _ = std::fs::create_dir_all(dir);
            // A list that cannot be written only costs the next session its recent files.
            let _ = stage::io::write_atomic(&dir.join(RECENT_FILE), text.as_bytes());
        }
    }

    /// The File tab: the scene's name, the file actions, recent files, the export rig.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Ctx) -> Option<Request> {
        let mut request = None;
        ui.label(RichText::new(self.title(cx.edits.dirty())).strong());
        if let Some(p) = &self.scene_path {
            ui.add(egui::Label::new(RichText::new(p.display().to_string()).small()).truncate());
        }
        ui.horizontal_wrapped(|ui| {
            if ui
                .button("New")
                .on_hover_text("Ctrl+N: the default scene, untitled")
                .clicked()
            {
                request = Some(Request::New);
            }
            if ui
                .button("Open...")
                .on_hover_text("Ctrl+O: open a scene file")
                .clicked()
            {
                self.open_dialog(Purpose::OpenScene, &self.base_path());
            }
            if ui.button("Save").on_hover_text("Ctrl+S").clicked() {
                self.save(cx);
            }
            if ui
                .button("Save as...")
                .on_hover_text("Ctrl+Shift+S")
                .clicked()
            {
                self.open_dialog(Purpose::SaveSceneAs, &self.base_path());
            }
        });
        ui.add_space(4.0);
        ui.strong("Recent");
        if self.recent.is_empty() {
            ui.label(RichText::new("none yet").weak());
        }
        for p in self.recent.clone() {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| p.display().to_string());
            if ui
                .button(name)
                .on_hover_text(p.display().to_string())
                .clicked()
            {
                request = Some(Request::Load(p));
            }
        }
        ui.add_space(4.0);
        ui.strong("Export and import");
        ui.horizontal(|ui| {
            ui.label("rig");
            ui.selectable_value(&mut self.rig, Rig::Segment, "one bone per segment")
                .on_hover_text(
                    "Conventional bone names (Hips, Spine, LeftArm, ...) and a world-aligned \
                     rest pose: imports in Blender with its defaults and retargets",
                );
            ui.selectable_value(&mut self.rig, Rig::Dof, "one bone per DOF")
                .on_hover_text(
                    "The model's own 105 DOF joints, exact; read its BVH with quaternions",
                );
        });
        ui.horizontal_wrapped(|ui| {
            if ui
                .button("Export glTF...")
                .on_hover_text("Skinned avatar, skeleton, posture and props (.glb)")
                .clicked()
            {
                let start = self.base_path().with_extension("glb");
                self.open_dialog(Purpose::ExportGlb, &start);
            }
            if ui
                .button("Export BVH...")
                .on_hover_text("The posture as BVH")
                .clicked()
            {
                let start = self.base_path().with_extension("bvh");
                self.open_dialog(Purpose::ExportBvh, &start);
            }
            if ui
                .button("Import glTF...")
                .on_hover_text("Read the posture of a .glb exported by mannequin")
                .clicked()
            {
                let start = self.base_path().with_extension("glb");
                self.open_dialog(Purpose::ImportGltf, &start);
            }
        });
        ui.label(
            RichText::new("Drop a scene (.json), an OBJ or a .glb onto the window to open it.")
                .small()
                .weak(),
        );
        request
    }

    /// Save: to the scene's file (a file the project ships is confirmed first), or Save As
    /// when untitled.
    pub(super) fn save(&mut self, cx: &mut Ctx) {
        match self.scene_path.clone() {
            None => self.open_dialog(Purpose::SaveSceneAs, &self.base_path()),
            Some(p) if is_shipped(&p) => self.confirm_shipped = Some(p),
            Some(p) => self.save_to(cx, &p),
        }
    }

    /// Saves the session as a scene file at `path` (atomically): it becomes the scene's file.
    pub(super) fn save_to(&mut self, cx: &mut Ctx, path: &Path) {
        let scene = cx.world.to_scene(Some(cx.view.camera), cx.view.display);
        match scene.save(path) {
            Ok(()) => {
                cx.messages.notice(format!("saved {}", path.display()));
                cx.edits.saved();
                self.scene_path = Some(path.to_path_buf());
                self.remember(path);
            }
            Err(e) => cx.report(e),
        }
    }

    /// The dialogs and questions of this frame; what they choose is done here or returned.
    pub(super) fn windows(&mut self, ctx: &egui::Context, cx: &mut Ctx) -> Option<Request> {
        let mut request = None;
        if let Some(d) = &mut self.dialog {
            match d.show(ctx) {
                Outcome::Open => {}
                Outcome::Cancelled => self.dialog = None,
                Outcome::Chosen(purpose, path) => {
                    self.dialog = None;
                    request = self.chosen(purpose, &path, cx);
                }
            }
        }
        if let Some(p) = self.confirm_shipped.clone() {
            egui::Window::new("Replace a shipped file?")
                .collapsible(false)
                .resizable(false)
                .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
                .show(ctx, |ui| {
                    ui.label(format!(
                        "{} is an example that ships with mannequin. Save your scene under \
                         another name, or replace the example?",
                        p.display()
                    ));
                    ui.horizontal(|ui| {
                        if ui.button("Save as...").clicked() {
                            self.confirm_shipped = None;
                            self.open_dialog(Purpose::SaveSceneAs, &p);
                        }
                        if ui.button("Replace the example").clicked() {
                            self.confirm_shipped = None;
                            self.save_to(cx, &p);
                        }
                        if ui.button("Cancel").clicked() {
                            self.confirm_shipped = None;
                        }
                    });
                });
        }
        if let Some(p) = self.dropped_obj.clone() {
            egui::Window::new("Dropped OBJ")
                .collapsible(false)
                .resizable(false)
                .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
                .show(ctx, |ui| {
                    ui.label(format!("Use {} as", p.display()));
                    ui.horizontal(|ui| {
                        if ui.button("the avatar").clicked() {
                            self.dropped_obj = None;
                            request = Some(Request::Chosen(Purpose::LoadAvatar, p.clone()));
                        }
                        if ui.button("a prop").clicked() {
                            self.dropped_obj = None;
                            request = Some(Request::Chosen(Purpose::AddProp, p.clone()));
                        }
                        if ui.button("Cancel").clicked() {
                            self.dropped_obj = None;
                        }
                    });
                });
        }
        request
    }

    /// Acts on a path the dialog chose.
    fn chosen(&mut self, purpose: Purpose, path: &Path, cx: &mut Ctx) -> Option<Request> {
        match purpose {
            Purpose::OpenScene => return Some(Request::Load(path.to_path_buf())),
            Purpose::SaveSceneAs => self.save_to(cx, path),
            Purpose::ExportGlb | Purpose::ExportBvh => {
                let rig = self.rig;
                cx.messages.notice(
                    match stage::export::export_session_rig(cx.world, path, None, rig) {
                        Ok(_) => format!("exported {}", path.display()),
                        Err(e) => format!("export failed: {e}"),
                    },
                );
            }
            Purpose::ImportGltf => import_gltf(cx, path),
            _ => return Some(Request::Chosen(purpose, path.to_path_buf())),
        }
        None
    }

    /// Files dropped onto the window: a scene opens, a `.glb`/`.gltf` posture is imported,
    /// an OBJ asks whether it is the avatar or a prop, an OpenSim model (`.osim`) or
    /// coordinates file (`.mot`, `.sto`) goes to the OpenSim tab. Other kinds are a message.
    pub(super) fn dropped(&mut self, paths: &[PathBuf], cx: &mut Ctx) -> Option<Request> {
        let mut request = None;
        for p in paths {
            let ext = p
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
                .unwrap_or_default();
            match ext.as_str() {
                "json" => request = Some(Request::Load(p.clone())),
                "glb" | "gltf" => import_gltf(cx, p),
                "obj" => self.dropped_obj = Some(p.clone()),
                "osim" => request = Some(Request::Chosen(Purpose::OpenOsim, p.clone())),
                "mot" | "sto" => {
                    request = Some(Request::Chosen(Purpose::OpenOsimMotion, p.clone()));
                }
                _ => cx.report(format!(
                    "{}: not a file mannequin opens (scene .json, .obj, .glb, .gltf, OpenSim \
                     .osim, .mot or .sto)",
                    p.display()
                )),
            }
        }
        request
    }

    /// Sends the window title when it changed.
    pub(super) fn update_title(&mut self, ctx: &egui::Context, dirty: bool) {
        let title = self.title(dirty);
        if title != self.title_sent {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title_sent = title;
        }
    }
}

/// Imports the posture of a `.glb`/`.gltf` exported by mannequin (one undo step).
fn import_gltf(cx: &mut Ctx, path: &Path) {
    let before = cx.world.snapshot();
    let imported = stage::export::import_into_session(cx.world, path);
    if imported.is_ok() {
        cx.edits.record(before);
        cx.solve.needs_solve = false;
    }
    cx.messages.notice(match imported {
        Ok(_) => format!("imported the posture of {}", path.display()),
        Err(e) => format!("import failed: {e}"),
    });
}

/// Whether `path` holds a motion scene (the format of `mannequin motion`), read within the
/// scene files' size limit.
pub fn is_motion_scene(path: &Path) -> bool {
    let small = std::fs::metadata(path).is_ok_and(|m| m.len() <= stage::scene::MAX_SCENE_BYTES);
    small
        && std::fs::read_to_string(path)
            .ok()
            .is_some_and(|t| optim::motion::scene::MotionScene::from_json(&t).is_ok())
}

impl MannequinApp {
    /// Loads the scene file at `path` ([`MannequinApp::open_scene`]): it becomes the scene's
    /// file and a recent file. A motion scene goes to the Motion tab, ready to predict; other
    /// errors become messages.
    pub fn load_scene_file(&mut self, path: &Path) {
        match stage::scene::Scene::load(path).and_then(|s| self.open_scene(&s)) {
            Ok(()) => {
                self.messages.notice(format!("opened {}", path.display()));
                self.panels.files.scene_path = Some(path.to_path_buf());
                self.panels.files.remember(path);
            }
            Err(_) if is_motion_scene(path) => self.open_motion_scene(path),
            Err(e) => self.messages.report(e),
        }
    }

    /// Puts the motion scene at `path` in the Motion tab and shows the tab.
    pub fn open_motion_scene(&mut self, path: &Path) {
        self.panels.motion.path = path.display().to_string();
        self.shell.tab = super::Tab::Motion;
        self.messages.notice(format!(
            "{} is a motion scene: Predict motion solves it",
            path.display()
        ));
    }

    /// Saves the current scene (the CLI's format plus camera, props, display, solver
    /// settings) to `path`, atomically: it becomes the scene's file; errors become messages.
    pub fn save_scene_file(&mut self, path: &Path) {
        let (panels, mut cx) = self.parts();
        panels.files.save_to(&mut cx, path);
    }

    /// Save, as the menu's Save does: to the scene's file, asking before replacing a file
    /// the project ships, or Save As when untitled.
    pub fn save(&mut self) {
        let (panels, mut cx) = self.parts();
        panels.files.save(&mut cx);
    }

    /// The window title: the scene's file name (or "Untitled") and `*` when unsaved.
    pub fn window_title(&self) -> String {
        self.panels.files.title(self.edits.dirty())
    }

    /// The scene's file (`None`: untitled).
    pub fn scene_path(&self) -> Option<&Path> {
        self.panels.files.scene_path.as_deref()
    }

    /// Recent scene files, newest first.
    pub fn recent_files(&self) -> &[PathBuf] {
        self.panels.files.recent()
    }

    /// Whether the question before replacing a shipped file is open.
    pub fn asks_before_replacing(&self) -> bool {
        self.panels.files.confirm_shipped.is_some()
    }

    /// The open file dialog, if any (e.g. for tests: its name field).
    pub fn file_dialog_mut(&mut self) -> Option<&mut FileDialog> {
        self.panels.files.dialog_mut()
    }
}
