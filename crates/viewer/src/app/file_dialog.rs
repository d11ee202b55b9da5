//! An egui-native file dialog (it works the same under a window manager, under Xvfb and in
//! egui_kittest, where no platform dialog exists): a folder's listing with the files of the
//! wanted kinds, a path bar, a file-name field, Open or Save, and a confirmation before a
//! save replaces an existing file (worded more strongly for a file the project ships).
//!
//! Listings are bounded ([`MAX_ENTRIES`]) and every file-system error is shown in the dialog,
//! never a panic.

use std::path::{Path, PathBuf};

use eframe::egui::{self, Color32, RichText};

/// Entries a listing shows at most (a folder with more says so).
pub const MAX_ENTRIES: usize = 2000;

/// What the dialog is for: the app acts on the chosen path accordingly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// Open a scene file.
    OpenScene,
    /// Save the scene under a new name.
    SaveSceneAs,
    /// Export the posed avatar as glTF (`.glb`).
    ExportGlb,
    /// Export the posture as BVH.
    ExportBvh,
    /// Read the posture of a `.glb` exported by mannequin.
    ImportGltf,
    /// An OBJ human mesh as the avatar.
    LoadAvatar,
    /// An OBJ prop.
    AddProp,
    /// A motion scene to predict.
    OpenMotion,
    /// Where the screenshot goes.
    Screenshot,
    /// An OpenSim model for the OpenSim tab.
    OpenOsim,
    /// A coordinates file for the OpenSim tab's model.
    OpenOsimMotion,
    /// Where static optimization over the OpenSim tab's motion is saved (`.sto` prefix).
    SaveOsimSto,
    /// Save the edited motion scene (JSON).
    SaveMotionScene,
}

impl Purpose {
    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            Purpose::OpenScene => "Open scene",
            Purpose::SaveSceneAs => "Save scene as",
            Purpose::ExportGlb => "Export glTF",
            Purpose::ExportBvh => "Export BVH",
            Purpose::ImportGltf => "Import glTF posture",
            Purpose::LoadAvatar => "Load avatar (OBJ)",
            Purpose::AddProp => "Add prop (OBJ)",
            Purpose::OpenMotion => "Open motion scene",
            Purpose::Screenshot => "Save screenshot",
            Purpose::OpenOsim => "Open OpenSim model",
            Purpose::OpenOsimMotion => "Open coordinates (.mot, .sto)",
            Purpose::SaveOsimSto => "Save static optimization (.sto prefix)",
            Purpose::SaveMotionScene => "Save motion scene",
        }
    }

    /// Whether the dialog saves (a new name may be typed; an existing file is confirmed).
    pub fn saves(self) -> bool {
        matches!(
            self,
            Purpose::SaveSceneAs
                | Purpose::ExportGlb
                | Purpose::ExportBvh
                | Purpose::Screenshot
                | Purpose::SaveOsimSto
                | Purpose::SaveMotionScene
        )
    }

    /// The file kinds listed (lower-case extensions without the dot).
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            Purpose::OpenScene
            | Purpose::SaveSceneAs
            | Purpose::OpenMotion
            | Purpose::SaveMotionScene => &["json"],
            Purpose::ExportGlb => &["glb"],
            Purpose::ImportGltf => &["glb", "gltf"],
            Purpose::ExportBvh => &["bvh"],
            Purpose::LoadAvatar | Purpose::AddProp => &["obj"],
            Purpose::Screenshot => &["png"],
            Purpose::OpenOsim => &["osim"],
            Purpose::OpenOsimMotion | Purpose::SaveOsimSto => &["mot", "sto"],
        }
    }
}

/// Whether `path` is one of the files the project ships (its `assets/` and `data/` folders,
/// in the source tree the app was built from or under the working directory): saving over
/// one is confirmed with a warning.
pub fn is_shipped(path: &Path) -> bool {
    let Ok(abs) = std::path::absolute(path) else {
        return false;
    };
    let abs = abs.canonicalize().unwrap_or(abs);
    let mut roots: Vec<PathBuf> = Vec::new();
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    roots.push(source.canonicalize().unwrap_or(source));
    if let Ok(cwd) = std::env::current_dir() {
        roots.push(cwd.canonicalize().unwrap_or(cwd));
    }
    roots.iter().any(|r| {
        ["assets", "data"]
            .iter()
            .any(|d| abs.starts_with(r.join(d)))
    })
}

/// One entry of a listing.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    name: String,
    dir: bool,
}

/// What a frame of the dialog gives back.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Still open.
    Open,
    /// Closed without a choice.
    Cancelled,
    /// The chosen path (for a save: confirmed where it replaces a file).
    Chosen(Purpose, PathBuf),
}

/// The dialog's state.
#[derive(Debug, Clone)]
pub struct FileDialog {
    purpose: Purpose,
    dir: PathBuf,
    name: String,
    entries: Vec<Entry>,
    /// The listing stopped at [`MAX_ENTRIES`].
    truncated: bool,
    error: Option<String>,
    /// A save that would replace this existing file, waiting for confirmation.
    confirm: Option<PathBuf>,
}

impl FileDialog {
    /// A dialog for `purpose` showing `start`'s folder (or `start` itself when it is a
    /// folder), with `start`'s file name in the name field.
    pub fn new(purpose: Purpose, start: &Path) -> FileDialog {
        let (dir, name) = if start.is_dir() {
            (start.to_path_buf(), String::new())
        } else {
            let dir = start
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .map(Path::to_path_buf)
                .unwrap_or_else(|| PathBuf::from("."));
            let name = start
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            (dir, name)
        };
        let dir = std::path::absolute(&dir).unwrap_or(dir);
        let mut d = FileDialog {
            purpose,
            dir,
            name,
            entries: Vec::new(),
            truncated: false,
            error: None,
            confirm: None,
        };
        d.list();
        d
    }

    /// What the dialog is for.
    pub fn purpose(&self) -> Purpose {
        self.purpose
    }

    /// The folder shown.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The name field (e.g. for tests).
    pub fn name_mut(&mut self) -> &mut String {
        &mut self.name
    }

    /// Whether a save waits for the confirmation to replace a file.
    pub fn confirming(&self) -> bool {
        self.confirm.is_some()
    }

    /// Reads the folder's listing: sub-folders, then the files of the wanted kinds, each
    /// sorted by name; hidden entries are left out.
    fn list(&mut self) {
        self.entries.clear();
        self.truncated = false;
        self.error = None;
        let read = match std::fs::read_dir(&self.dir) {
            Ok(r) => r,
            Err(e) => {
                self.error = Some(format!("cannot read {}: {e}", self.dir.display()));
                return;
            }
        };
        let exts = self.purpose.extensions();
        for item in read.flatten() {
            if self.entries.len() >= MAX_ENTRIES {
                self.truncated = true;
                break;
            }
            let name = item.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let dir = item.file_type().map(|t| t.is_dir()).unwrap_or(false)
                || (item.file_type().is_ok_and(|t| t.is_symlink()) && item.path().is_dir());
            let wanted = dir
                || Path::new(&name)
                    .extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)));
            if wanted {
                self.entries.push(Entry { name, dir });
            }
        }
        self.entries
            .sort_by(|a, b| b.dir.cmp(&a.dir).then_with(|| a.name.cmp(&b.name)));
    }

    /// Goes into `dir` and lists it.
    fn enter(&mut self, dir: PathBuf) {
        self.dir = dir;
        self.confirm = None;
        self.list();
    }

    /// The path the name field names (relative names are in the folder shown; a name without
    /// an extension gets the purpose's first one when saving).
    pub fn chosen_path(&self) -> Option<PathBuf> {
        let name = self.name.trim();
        if name.is_empty() {
            return None;
        }
        let mut p = self.dir.join(name);
        if self.purpose.saves() && p.extension().is_none() {
            p.set_extension(self.purpose.extensions()[0]);
        }
        Some(p)
    }

    /// Accepts the name field: a folder is entered; an open needs an existing file; a save
    /// that would replace a file asks first.
    pub fn accept(&mut self) -> Outcome {
        let Some(path) = self.chosen_path() else {
            self.error = Some("type or pick a file name".into());
            return Outcome::Open;
        };
        if path.is_dir() {
            self.name.clear();
            self.enter(path);
            return Outcome::Open;
        }
        if self.purpose.saves() {
            if path.exists() && self.confirm.as_ref() != Some(&path) {
                self.confirm = Some(path);
                return Outcome::Open;
            }
            if !path.parent().is_some_and(Path::is_dir) {
                self.error = Some(format!("no folder {}", self.dir.display()));
                return Outcome::Open;
            }
            return Outcome::Chosen(self.purpose, path);
        }
        if path.is_file() {
            Outcome::Chosen(self.purpose, path)
        } else {
            self.error = Some(format!("no file {}", path.display()));
            Outcome::Open
        }
    }

    /// Confirms replacing the file a save asked about.
    pub fn confirm_replace(&mut self) -> Outcome {
        match self.confirm.take() {
            Some(p) => Outcome::Chosen(self.purpose, p),
            None => Outcome::Open,
        }
    }

    /// The dialog's window for one frame.
    pub fn show(&mut self, ctx: &egui::Context) -> Outcome {
        let mut outcome = Outcome::Open;
        let mut open = true;
        egui::Window::new(self.purpose.title())
            .open(&mut open)
            .collapsible(false)
            .resizable(true)
            .default_size([520.0, 420.0])
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| outcome = self.contents(ui));
        if !open {
            return Outcome::Cancelled;
        }
        outcome
    }

    fn contents(&mut self, ui: &mut egui::Ui) -> Outcome {
        let mut outcome = Outcome::Open;
        ui.horizontal(|ui| {
            if ui.button("Up").on_hover_text("the parent folder").clicked()
                && let Some(parent) = self.dir.parent().map(Path::to_path_buf)
            {
                self.enter(parent);
            }
            if let Ok(cwd) = std::env::current_dir()
                && ui
                    .button("Working folder")
                    .on_hover_text(cwd.display().to_string())
                    .clicked()
            {
                self.enter(cwd);
            }
            ui.add(
                egui::Label::new(RichText::new(self.dir.display().to_string()).monospace())
                    .truncate(),
            );
        });
        ui.separator();
        let list_height = (ui.available_height() - 90.0).max(120.0);
        let mut enter: Option<PathBuf> = None;
        let mut pick_and_accept = false;
        egui::ScrollArea::vertical()
            .max_height(list_height)
            .auto_shrink([false, false])
            .show(ui, |ui| {
                for e in &self.entries {
                    let label = if e.dir {
                        format!("[folder] {}", e.name)
                    } else {
                        e.name.clone()
                    };
                    let selected = !e.dir && self.name == e.name;
                    let r = ui.selectable_label(selected, label);
                    if e.dir && r.clicked() {
                        enter = Some(self.dir.join(&e.name));
                    } else if r.double_clicked() {
                        self.name = e.name.clone();
                        pick_and_accept = true;
                    } else if r.clicked() {
                        self.name = e.name.clone();
                        self.confirm = None;
                    }
                }
                if self.entries.is_empty() && self.error.is_none() {
                    ui.label(RichText::new("no files of this kind here").weak());
                }
                if self.truncated {
                    ui.label(RichText::new(format!("(first {MAX_ENTRIES} entries)")).weak());
                }
            });
        if let Some(d) = enter {
            self.enter(d);
        }
        ui.separator();
        let kinds = self
            .purpose
            .extensions()
            .iter()
            .map(|e| format!(".{e}"))
            .collect::<Vec<_>>()
            .join(", ");
        let mut submitted = false;
        ui.horizontal(|ui| {
            ui.label("file name");
            let r = ui.add(
                egui::TextEdit::singleline(&mut self.name)
                    .hint_text(kinds.as_str())
                    .desired_width(ui.available_width() - 8.0),
            );
            if r.changed() {
                self.confirm = None;
            }
            submitted = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        });
        if let Some(e) = &self.error {
            ui.colored_label(Color32::from_rgb(255, 120, 100), e);
        }
        if let Some(p) = self.confirm.clone() {
            let shipped = is_shipped(&p);
            let text = if shipped {
                format!(
                    "{} is a file mannequin ships: replacing it changes the example for \
                     everyone using this folder. Replace it?",
                    p.display()
                )
            } else {
                format!("{} exists. Replace it?", p.display())
            };
            ui.colored_label(Color32::from_rgb(255, 200, 90), text);
            ui.horizontal(|ui| {
                if ui.button("Replace").clicked() {
                    outcome = self.confirm_replace();
                }
                if ui.button("Keep it").clicked() {
                    self.confirm = None;
                }
            });
            return outcome;
        }
        ui.horizontal(|ui| {
            let verb = if self.purpose.saves() { "Save" } else { "Open" };
            if ui.button(verb).clicked() || submitted || pick_and_accept {
                outcome = self.accept();
            }
            if ui.button("Cancel").clicked() {
                outcome = Outcome::Cancelled;
            }
            ui.label(RichText::new(kinds.as_str()).weak());
        });
        outcome
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("mannequin-dialog-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("sub")).unwrap();
        d
    }

    #[test]
    fn a_listing_shows_folders_then_the_wanted_files() {
        let d = temp_dir("list");
        for f in ["b.json", "a.json", "c.glb", ".hidden.json", "notes.txt"] {
            std::fs::write(d.join(f), b"{}").unwrap();
        }
        let dialog = FileDialog::new(Purpose::OpenScene, &d.join("a.json"));
        let names: Vec<&str> = dialog.entries.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["sub", "a.json", "b.json"]);
        assert_eq!(dialog.name, "a.json");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn open_needs_a_file_and_save_confirms_replacing_one() {
        let d = temp_dir("accept");
        std::fs::write(d.join("scene.json"), b"{}").unwrap();
        let mut open = FileDialog::new(Purpose::OpenScene, &d.join("missing.json"));
        assert_eq!(open.accept(), Outcome::Open);
        assert!(open.error.as_deref().unwrap_or("").contains("no file"));
        open.name = "sub".into();
        assert_eq!(open.accept(), Outcome::Open);
        assert!(open.dir().ends_with("sub"), "a folder is entered");
        let mut save = FileDialog::new(Purpose::SaveSceneAs, &d.join("scene.json"));
        assert_eq!(save.accept(), Outcome::Open);
        assert!(save.confirming(), "an existing file is confirmed first");
        assert_eq!(
            save.confirm_replace(),
            Outcome::Chosen(Purpose::SaveSceneAs, d.join("scene.json"))
        );
        save.name = "new".into();
        assert_eq!(
            save.accept(),
            Outcome::Chosen(Purpose::SaveSceneAs, d.join("new.json")),
            "a new name gets the kind's extension and needs no confirmation"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn the_shipped_examples_are_recognised() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        assert!(is_shipped(
            &root.join("assets/scenes/reach-over-table.json")
        ));
        assert!(!is_shipped(&std::env::temp_dir().join("mine.json")));
    }
}
