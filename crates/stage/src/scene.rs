//! The scene file: what every face reads and writes, `mannequin solve` and `render` as much as
//! the app and Python. One reader ([`Scene::from_json`], [`Scene::load`]) and one writer
//! ([`Scene::to_json`], [`Scene::save`]); the format is documented in `docs/scene-format.md`,
//! with one example file per feature in `assets/scenes/`.
//!
//! A scene is the posture problem of [`optim::scene::Scene`] (body, initial posture, targets
//! and pins, planes, orientations, look-at, objectives, options, frozen DOF, loads, the grasp
//! study) plus what this module reads itself:
//! - `obstacles`: the scene's objects ([`SceneObject`]), each drawn and, unless
//!   `"collide": false`, avoided: boxes, spheres, capsules, cylinders, inline triangle meshes,
//!   and OBJ files by reference (`{"shape": "obj", "path": ...}`, relative to the scene file,
//!   written back as their path). A scene declares its objects: nothing is added to it;
//! - `stance`: how the body stands ([`StanceSettings`]; see [`crate::stance`]);
//! - `camera`, `display` (layers to draw), `app` (the solver the app drags with, its frame
//!   budget, environment collision);
//! - `lift` and `ergonomics`: kept as they are for `mannequin ergo` and the app's panel.
//!
//! Older keys still read: `posture` (for `initial_posture`), `anthropometry` as a bare preset
//! name, `props` (boxes: `center_m`, `size_m`, `color`), the top-level `balance` and the
//! `app` block's `feet_flat` and `balance` (now in `stance`). Unknown fields are errors, so a
//! misspelt field never passes silently, and so is a key given twice; a byte-order mark is
//! accepted. Every number is checked, every count bounded ([`MAX_SHAPES`], [`MAX_TRIANGLES`],
//! [`MAX_SCENE_BYTES`], and the limits of [`optim::scene`]).

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use optim::geometry::Obstacle;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use skeleton::Preset;

use crate::camera::OrbitCamera;
use crate::error::StageError;
use crate::props::ObjProp;
use crate::stance::StanceSettings;

/// Which layers to draw (in a scene file: `"display": {"skeleton": true, ...}`, each field
/// optional).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DisplayOptions {
    /// The skinned avatar surface.
    pub surface: bool,
    /// Skeleton lines between joint centres (drawn over everything).
    pub skeleton: bool,
    /// The model's collision spheres (translucent, over everything).
    pub spheres: bool,
    /// Hot point handles and their targets.
    pub handles: bool,
    /// The ground grid.
    pub grid: bool,
    /// Shadows of the directional light.
    pub shadows: bool,
    /// The joint-torque overlay: the surface and markers at the joints coloured by the static
    /// joint torque.
    pub torques: bool,
    /// Top of the torque colour scale (N m); 0: the largest joint torque of the posture.
    pub torque_scale_nm: u32,
    /// The muscle-activation overlay: each muscle's path as a line coloured by its
    /// activation.
    pub muscles: bool,
}

impl Default for DisplayOptions {
    fn default() -> Self {
        DisplayOptions {
            surface: true,
            skeleton: false,
            spheres: false,
            handles: true,
            grid: true,
            shadows: true,
            torques: false,
            torque_scale_nm: 0,
            muscles: false,
        }
    }
}

/// Which posture solver the app's drags use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// The founding paper's "advanced IK": the optimization-based posture problem (performance
    /// measures, joint ranges, collisions), re-solved every frame by [`optim::ik::IkSession`].
    #[default]
    Advanced,
    /// Standard IK as in animation packages: damped least squares on the pinned points, no
    /// joint ranges, no measures ([`crate::standard_ik`]).
    Standard,
}

impl SolverKind {
    /// Both kinds, in the order the UI lists them.
    pub const ALL: [SolverKind; 2] = [SolverKind::Advanced, SolverKind::Standard];

    /// Name shown in the UI.
    pub fn label(self) -> &'static str {
        match self {
            SolverKind::Advanced => "Advanced IK (optimization)",
            SolverKind::Standard => "Standard IK (damped least squares)",
        }
    }
}

/// The solver settings of a scene file (`"app": {...}`, each field optional).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AppSettings {
    /// Which solver poses the body: the cold solve of every face and the app's drags.
    pub solver: SolverKind,
    /// The scene's objects with `"collide": true` are obstacles of the solver.
    pub environment_collision: bool,
    /// Time budget of one frame's solve in the app (microseconds).
    pub frame_budget_us: u64,
}

impl Default for AppSettings {
    fn default() -> Self {
        AppSettings {
            solver: SolverKind::Advanced,
            environment_collision: true,
            frame_budget_us: 4000,
        }
    }
}

/// The older `app` block, which also held the stance settings.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LegacyAppSettings {
    #[serde(default)]
    solver: Option<SolverKind>,
    #[serde(default)]
    environment_collision: Option<bool>,
    #[serde(default)]
    frame_budget_us: Option<u64>,
    #[serde(default)]
    feet_flat: Option<bool>,
    #[serde(default)]
    balance: Option<bool>,
}

/// Where an object of the scene comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectSource {
    /// A shape given in the scene file (box, sphere, capsule, cylinder or an inline triangle
    /// mesh).
    Shape,
    /// An OBJ file placed in the world; `resolved` is the file it was read from (the scene
    /// writes the path back relative to its own folder).
    Obj {
        /// The placement (path as written, position, rotation, scale).
        prop: ObjProp,
        /// The file read.
        resolved: PathBuf,
    },
}

/// An object of the scene: drawn, and avoided by the solver unless `collide` is off.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Name shown in the app (may be empty).
    pub name: String,
    /// sRGB colour (the app's default obstacle colour when `None`).
    pub color: Option<[u8; 3]>,
    /// Whether the posture solver keeps the body out of it (with environment collision on).
    pub collide: bool,
    /// Where it comes from.
    pub source: ObjectSource,
    /// Its shapes in the world: the one shape, or one mesh per object of an OBJ file.
    pub shapes: Vec<Obstacle>,
}

impl SceneObject {
    /// A named, coloured box (axis-aligned), avoided.
    pub fn boxed(name: &str, center: DVec3, size: DVec3, color: [u8; 3]) -> SceneObject {
        SceneObject {
            name: name.to_owned(),
            color: Some(color),
            collide: true,
            source: ObjectSource::Shape,
            shapes: vec![Obstacle::Box {
                center,
                half_extents: 0.5 * size,
                rotation: DMat3::IDENTITY,
            }],
        }
    }

    /// An unnamed shape, avoided.
    pub fn shape(shape: Obstacle) -> SceneObject {
        SceneObject {
            name: String::new(),
            color: None,
            collide: true,
            source: ObjectSource::Shape,
            shapes: vec![shape],
        }
    }

    /// An OBJ file placed by `prop`, read with relative paths taken from `base` (the scene
    /// file's folder), avoided; named by the file.
    ///
    /// Errors: a file that cannot be read or a placement that is not finite.
    pub fn obj(prop: ObjProp, base: Option<&Path>) -> Result<SceneObject, StageError> {
        let resolved = crate::obj::resolve_path(Path::new(&prop.path), base);
        let shapes = prop.load(base)?;
        let name = Path::new(&prop.path)
            .file_stem()
            .map(|s| s.to_string_lossy().replace('_', " "))
            .unwrap_or_default();
        Ok(SceneObject {
            name,
            color: None,
            collide: true,
            source: ObjectSource::Obj {
                prop,
                resolved: std::path::absolute(&resolved).unwrap_or(resolved),
            },
            shapes,
        })
    }

    /// Reads one entry of a scene's `obstacles` (or older `props`) array.
    fn from_json(value: Value, base: Option<&Path>) -> Result<SceneObject, String> {
        let Value::Object(mut map) = value else {
            return Err("an obstacle is a JSON object".into());
        };
        let name = match map.remove("name") {
            None => String::new(),
            Some(Value::String(s)) => s,
            Some(v) => return Err(format!("an obstacle's name is a string, not {v}")),
        };
        let color = map
            .remove("color")
            .map(serde_json::from_value::<[u8; 3]>)
            .transpose()
            .map_err(|e| format!("obstacle {name:?}: color: {e}"))?;
        let collide = map
            .remove("collide")
            .map(serde_json::from_value::<bool>)
            .transpose()
            .map_err(|e| format!("obstacle {name:?}: collide: {e}"))?
            .unwrap_or(true);
        let mut o = if map.get("shape").and_then(Value::as_str) == Some("obj") {
            map.remove("shape");
            let prop: ObjProp = serde_json::from_value(Value::Object(map))
                .map_err(|e| format!("obj obstacle {name:?}: {e}"))?;
            SceneObject::obj(prop, base).map_err(|e| e.to_string())?
        } else {
            let shape: Obstacle = serde_json::from_value(Value::Object(map))
                .map_err(|e| format!("obstacle {name:?}: {e}"))?;
            SceneObject::shape(shape)
        };
        if !name.is_empty() {
            o.name = name;
        }
        o.color = color.or(o.color);
        o.collide = collide;
        Ok(o)
    }

    /// The older `props` entry: an axis-aligned box by centre and full size.
    fn from_legacy_prop(value: Value) -> Result<SceneObject, String> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct BoxProp {
            #[serde(default)]
            name: String,
            center_m: [f64; 3],
            size_m: [f64; 3],
            #[serde(default = "default_prop_color")]
            color: [u8; 3],
        }
        let p: BoxProp = serde_json::from_value(value).map_err(|e| format!("prop: {e}"))?;
        Ok(SceneObject::boxed(
            &p.name,
            DVec3::from(p.center_m),
            DVec3::from(p.size_m),
            p.color,
        ))
    }

    /// The entry written back into a scene's `obstacles` array; OBJ paths relative to `dir`
    /// (the folder of the file being written) where they can be.
    fn to_json(&self, dir: Option<&Path>) -> Result<Value, serde_json::Error> {
        let mut map = match &self.source {
            ObjectSource::Obj { prop, resolved } => {
                let mut prop = prop.clone();
                prop.path = relative_path(resolved, dir).to_string_lossy().into_owned();
                let Value::Object(mut m) = serde_json::to_value(&prop)? else {
                    return Ok(Value::Null);
                };
                m.insert("shape".into(), Value::String("obj".into()));
                m
            }
            ObjectSource::Shape => match self.shapes.first().map(serde_json::to_value) {
                Some(Ok(Value::Object(m))) => m,
                Some(Err(e)) => return Err(e),
                _ => Map::new(),
            },
        };
        if !self.name.is_empty() {
            map.insert("name".into(), Value::String(self.name.clone()));
        }
        if let Some(c) = self.color {
            map.insert("color".into(), serde_json::to_value(c)?);
        }
        if !self.collide {
            map.insert("collide".into(), Value::Bool(false));
        }
        Ok(Value::Object(map))
    }
}

fn default_prop_color() -> [u8; 3] {
    [176, 184, 196]
}

/// `path` relative to the folder `dir` when both are absolute and `path` lies below one of
/// `dir`'s ancestors (with `..` steps), else `path` itself.
fn relative_path(path: &Path, dir: Option<&Path>) -> PathBuf {
    let Some(dir) = dir.and_then(|d| std::path::absolute(d).ok()) else {
        return path.to_path_buf();
    };
    if !path.is_absolute() {
        return path.to_path_buf();
    }
    let (a, b): (Vec<_>, Vec<_>) = (path.components().collect(), dir.components().collect());
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return path.to_path_buf();
    }
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &a[common..] {
        out.push(c.as_os_str());
    }
    out
}

/// A scene. See the module docs for the JSON format.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The posture problem: body, initial posture, targets (pinned hot points), planes,
    /// orientations, look-at, objectives, options, frozen DOF, loads, grasp study. Its
    /// `obstacles` are not used: the scene's objects are [`Scene::objects`].
    pub problem: optim::scene::Scene,
    /// The scene's objects (drawn; avoided where they collide).
    pub objects: Vec<SceneObject>,
    /// How the body stands.
    pub stance: StanceSettings,
    /// The file asked for balance (`"balance": true`): a scene without a standing foot is
    /// then an error.
    pub balance_required: bool,
    /// Camera; `None` frames the avatar.
    pub camera: Option<OrbitCamera>,
    /// Which layers to draw.
    pub display: DisplayOptions,
    /// The solver settings.
    pub app: AppSettings,
    /// Blocks other commands read and the app keeps as they are (`lift` and `ergonomics` of
    /// `mannequin ergo`), written back on save.
    pub kept: Map<String, Value>,
    /// The folder the scene was read from (OBJ paths are relative to it), if it was a file.
    pub folder: Option<PathBuf>,
}

/// Keys of other commands that the app keeps unread (see [`Scene::kept`]).
pub const KEPT_KEYS: [&str; 2] = ["lift", "ergonomics"];

/// Table top height (m): a standard office desk.
const TABLE_HEIGHT_M: f64 = 0.74;

/// A table in front of the avatar (top 0.6 m deep, 1.0 m wide, 0.74 m high, front edge 0.3 m
/// in front of the pelvis): the objects of the app's default scene.
pub fn default_table() -> Vec<SceneObject> {
    let top_color = [214, 218, 224];
    let leg_color = [120, 126, 138];
    let (x0, x1, half_w, t) = (0.3, 0.9, 0.5, 0.035);
    let mut v = vec![SceneObject::boxed(
        "table top",
        DVec3::new(0.5 * (x0 + x1), 0.0, TABLE_HEIGHT_M - 0.5 * t),
        DVec3::new(x1 - x0, 2.0 * half_w, t),
        top_color,
    )];
    let (leg, inset) = (0.04, 0.05);
    for (i, (x, y)) in [
        (x0 + inset, -half_w + inset),
        (x0 + inset, half_w - inset),
        (x1 - inset, -half_w + inset),
        (x1 - inset, half_w - inset),
    ]
    .into_iter()
    .enumerate()
    {
        let h = TABLE_HEIGHT_M - t;
        v.push(SceneObject::boxed(
            &format!("table leg {}", i + 1),
            DVec3::new(x, y, 0.5 * h),
            DVec3::new(leg, leg, h),
            leg_color,
        ));
    }
    v
}

impl Default for Scene {
    fn default() -> Self {
        Scene::default_scene()
    }
}

fn take<T: serde::de::DeserializeOwned>(
    map: &mut Map<String, Value>,
    key: &str,
) -> Result<Option<T>, serde_json::Error> {
    map.remove(key).map(serde_json::from_value).transpose()
}

impl Scene {
    /// A scene of `problem` alone: no objects, the default stance and settings.
    pub fn of_problem(problem: optim::scene::Scene) -> Scene {
        Scene {
            problem,
            objects: Vec::new(),
            stance: StanceSettings::default(),
            balance_required: false,
            camera: None,
            display: DisplayOptions::default(),
            app: AppSettings::default(),
            kept: Map::new(),
            folder: None,
        }
    }

    /// The built-in default scene: a 50th-percentile man standing in his neutral posture in
    /// front of a table, feet pinned, fingers frozen, seen from the front right.
    pub fn default_scene() -> Scene {
        let heel = |p: &str| optim::scene::TargetSpec {
            at: optim::scene::PointSpec {
                point: Some(p.to_owned()),
                ..Default::default()
            },
            target: None,
            pin: true,
        };
        Scene {
            objects: default_table(),
            ..Scene::of_problem(optim::scene::Scene {
                targets: vec![heel("r_heel"), heel("l_heel")],
                frozen: vec!["hands".to_owned()],
                ..optim::scene::Scene::default()
            })
        }
    }

    /// Parses scene JSON. `origin` names the source in error messages, and its folder is the
    /// one OBJ paths are relative to (`None`: the working folder).
    pub fn from_json(text: &str, origin: Option<&Path>) -> Result<Scene, StageError> {
        let name = origin.map_or_else(|| PathBuf::from("scene"), Path::to_path_buf);
        let parse_error = |error| StageError::SceneParse {
            path: name.clone(),
            error,
        };
        let invalid = |m: String| StageError::InvalidScene(format!("{}: {m}", name.display()));
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        crate::json::check(text).map_err(parse_error)?;
        let value: Value = serde_json::from_str(text).map_err(parse_error)?;
        let Value::Object(mut map) = value else {
            return Err(invalid("a scene is a JSON object".into()));
        };
        let folder = origin.and_then(Path::parent).map(|p| {
            if p.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                p.to_path_buf()
            }
        });
        // The older names of the render scene format.
        if let Some(p) = map.remove("posture") {
            if map.contains_key("initial_posture") {
                return Err(invalid(
                    "give \"initial_posture\" or its older name \"posture\", not both".into(),
                ));
            }
            map.insert("initial_posture".into(), p);
        }
        if let Some(Value::String(name)) = map.get("anthropometry") {
            let spec = serde_json::json!({ "preset": name });
            map.insert("anthropometry".into(), spec);
        }
        let mut objects = Vec::new();
        for (key, legacy) in [("obstacles", false), ("props", true)] {
            match map.remove(key) {
                None => {}
                Some(Value::Array(list)) => {
                    for v in list {
                        let o = if legacy {
                            SceneObject::from_legacy_prop(v)
                        } else {
                            SceneObject::from_json(v, folder.as_deref())
                        };
                        objects.push(o.map_err(&invalid)?);
                    }
                }
                Some(v) => return Err(invalid(format!("\"{key}\" is a list, not {v}"))),
            }
        }
        let camera = take(&mut map, "camera").map_err(parse_error)?;
        let display = take(&mut map, "display").map_err(parse_error)?;
        let legacy_app: Option<LegacyAppSettings> = take(&mut map, "app").map_err(parse_error)?;
        let mut stance: StanceSettings = take(&mut map, "stance")
            .map_err(parse_error)?
            .unwrap_or_default();
        let balance: Option<bool> = take(&mut map, "balance").map_err(parse_error)?;
        let mut app = AppSettings::default();
        if let Some(a) = legacy_app {
            app.solver = a.solver.unwrap_or(app.solver);
            app.environment_collision = a.environment_collision.unwrap_or(true);
            app.frame_budget_us = a.frame_budget_us.unwrap_or(app.frame_budget_us);
            if let Some(f) = a.feet_flat {
                stance.feet_flat = f;
            }
            if a.balance == Some(false) {
                stance.balance = false;
            }
        }
        if balance == Some(false) {
            stance.balance = false;
        }
        let kept: Map<String, Value> = KEPT_KEYS
            .iter()
            .filter_map(|k| map.remove(*k).map(|v| ((*k).to_owned(), v)))
            .collect();
        let problem: optim::scene::Scene =
            serde_json::from_value(Value::Object(map)).map_err(parse_error)?;
        let scene = Scene {
            problem,
            objects,
            stance,
            balance_required: balance == Some(true),
            camera,
            display: display.unwrap_or_default(),
            app,
            kept,
            folder,
        };
        scene.validate()?;
        Ok(scene)
    }

    /// Reads and parses a scene file (at most [`MAX_SCENE_BYTES`]).
    pub fn load(path: &Path) -> Result<Scene, StageError> {
        let read_error = |error| StageError::SceneRead {
            path: path.to_path_buf(),
            error,
        };
        let len = std::fs::metadata(path).map_err(read_error)?.len();
        if len > MAX_SCENE_BYTES {
            return Err(StageError::InvalidScene(format!(
                "{}: {len} bytes, at most {MAX_SCENE_BYTES} bytes (64 MiB) are read",
                path.display()
            )));
        }
        let text = std::fs::read_to_string(path).map_err(read_error)?;
        Scene::from_json(&text, Some(path))
    }

    /// The scene as pretty JSON for a file in the folder `dir` (OBJ paths are written
    /// relative to it; `None`: as they were given). Empty lists and default blocks are left
    /// out.
    pub fn to_json(&self, dir: Option<&Path>) -> String {
        match self.to_value(dir) {
            Ok(v) => serde_json::to_string_pretty(&v)
                .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}")),
            Err(e) => format!("{{\"error\": \"{e}\"}}"),
        }
    }

    fn to_value(&self, dir: Option<&Path>) -> Result<Value, serde_json::Error> {
        let mut map = match serde_json::to_value(&self.problem)? {
            Value::Object(m) => m,
            _ => Map::new(),
        };
        map.remove("obstacles");
        map.retain(|_, v| match v {
            Value::Null => false,
            Value::Array(a) => !a.is_empty(),
            Value::Object(o) => !o.is_empty(),
            _ => true,
        });
        if !self.objects.is_empty() {
            let list = self
                .objects
                .iter()
                .map(|o| o.to_json(dir))
                .collect::<Result<Vec<_>, _>>()?;
            map.insert("obstacles".into(), Value::Array(list));
        }
        if self.stance != StanceSettings::default() {
            map.insert("stance".into(), serde_json::to_value(self.stance)?);
        }
        if self.balance_required {
            map.insert("balance".into(), Value::Bool(true));
        }
        if let Some(c) = &self.camera {
            map.insert("camera".into(), serde_json::to_value(c)?);
        }
        if self.display != DisplayOptions::default() {
            map.insert("display".into(), serde_json::to_value(self.display)?);
        }
        if self.app != AppSettings::default() {
            map.insert("app".into(), serde_json::to_value(self.app)?);
        }
        for (k, v) in &self.kept {
            map.insert(k.clone(), v.clone());
        }
        Ok(Value::Object(map))
    }

    /// Writes the scene to `path` atomically (OBJ paths relative to its folder).
    pub fn save(&self, path: &Path) -> Result<(), StageError> {
        let dir = path.parent().map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        });
        crate::io::write_atomic(path, self.to_json(dir).as_bytes())
    }

    /// The preset the scene's body names, if it names one (a custom body names none).
    pub fn preset(&self) -> Option<Preset> {
        match &self.problem.anthropometry {
            optim::scene::BodySpec::Preset { preset } => Preset::from_name(preset).ok(),
            optim::scene::BodySpec::Custom { .. } => None,
        }
    }

    /// The shapes the solver avoids: those of every object that collides (all of them, even
    /// with environment collision off; the session drops them then).
    pub fn obstacles(&self) -> Vec<Obstacle> {
        self.objects
            .iter()
            .filter(|o| o.collide)
            .flat_map(|o| o.shapes.iter().cloned())
            .collect()
    }

    /// The scene's `lift` block (the NIOSH lifting task `mannequin ergo` evaluates), if any.
    ///
    /// Errors: a block that is not a [`ergonomics::niosh::LiftSpec`].
    pub fn lift_spec(&self) -> Result<Option<ergonomics::niosh::LiftSpec>, StageError> {
        self.kept
            .get("lift")
            .map(|v| {
                serde_json::from_value(v.clone())
                    .map_err(|e| StageError::InvalidScene(format!("in the lift block: {e}")))
            })
            .transpose()
    }

    /// The assessment options of the scene's `ergonomics` block (`{"rula": {...}}`, as
    /// `mannequin ergo` reads it), the defaults without one.
    ///
    /// Errors: a block that is not `{"rula": RulaOptions}`.
    pub fn assess_options(&self) -> Result<ergonomics::AssessOptions, StageError> {
        #[derive(serde::Deserialize, Default)]
        #[serde(deny_unknown_fields, default)]
        struct Block {
            rula: ergonomics::RulaOptions,
        }
        let Some(v) = self.kept.get("ergonomics") else {
            return Ok(ergonomics::AssessOptions::default());
        };
        let b: Block = serde_json::from_value(v.clone())
            .map_err(|e| StageError::InvalidScene(format!("in the ergonomics block: {e}")))?;
        Ok(ergonomics::AssessOptions { rula: b.rula })
    }

    /// Checks what can be checked without building the model: the body, finite initial
    /// posture values, the camera, the objects' sizes, the frame budget. Names are checked
    /// against the model by [`crate::Session::from_scene`].
    pub fn validate(&self) -> Result<(), StageError> {
        self.problem
            .anthropometry
            .anthropometry()
            .map_err(|e| StageError::InvalidScene(e.to_string()))?;
        if let Some((name, v)) = self
            .problem
            .initial_posture
            .iter()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(StageError::InvalidScene(format!(
                "posture value of {name} is not finite: {v}"
            )));
        }
        if let Some(c) = &self.camera {
            c.validate().map_err(StageError::InvalidScene)?;
        }
        let shapes: usize = self.objects.iter().map(|o| o.shapes.len()).sum();
        if shapes > MAX_SHAPES {
            return Err(StageError::InvalidScene(format!(
                "{shapes} shapes in the scene's objects: at most {MAX_SHAPES}"
            )));
        }
        let triangles: usize = self
            .objects
            .iter()
            .flat_map(|o| &o.shapes)
            .map(|s| match s {
                Obstacle::Mesh(m) => m.triangles.len(),
                _ => 0,
            })
            .sum();
        if triangles > MAX_TRIANGLES {
            return Err(StageError::InvalidScene(format!(
                "{triangles} triangles in the scene's meshes: at most {MAX_TRIANGLES}"
            )));
        }
        for o in &self.objects {
            for s in &o.shapes {
                check_shape(s)
                    .map_err(|m| StageError::InvalidScene(format!("obstacle {:?}: {m}", o.name)))?;
            }
        }
        if !(100..=1_000_000).contains(&self.app.frame_budget_us) {
            return Err(StageError::InvalidScene(format!(
                "app.frame_budget_us must be within 100..=1000000, not {}",
                self.app.frame_budget_us
            )));
        }
        Ok(())
    }
}

/// Largest coordinate or size of an object (m): 1 km.
pub const MAX_OBJECT_EXTENT_M: f64 = 1000.0;

/// Largest scene file read (bytes): 64 MiB.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;

/// Most shapes of a scene's objects (each OBJ file's objects count one each): the solver
/// indexes them with 16 bits, and each is drawn.
pub const MAX_SHAPES: usize = 4096;

/// Most triangles of all of a scene's meshes together: what the renderer draws in one buffer
/// and an export writes stay near 100 MB.
pub const MAX_TRIANGLES: usize = 1_000_000;

/// Whether a shape is finite, positive in size and within [`MAX_OBJECT_EXTENT_M`].
fn check_shape(s: &Obstacle) -> Result<(), String> {
    let point = |p: DVec3| p.is_finite() && p.abs().max_element() <= MAX_OBJECT_EXTENT_M;
    let size = |v: f64| v.is_finite() && v > 0.0 && v <= MAX_OBJECT_EXTENT_M;
    let ok = match s {
        Obstacle::Sphere { center, radius } => point(*center) && size(*radius),
        Obstacle::Box {
            center,
            half_extents,
            rotation,
        } => {
            point(*center)
                && size(half_extents.x)
                && size(half_extents.y)
                && size(half_extents.z)
                && rotation.is_finite()
                && (rotation.transpose() * *rotation - DMat3::IDENTITY)
                    .to_cols_array()
                    .iter()
                    .all(|v| v.abs() < 1e-6)
        }
        Obstacle::Capsule { a, b, radius } => point(*a) && point(*b) && size(*radius),
        Obstacle::Cylinder {
            center,
            axis,
            radius,
            height,
        } => {
            point(*center)
                && axis.is_finite()
                && axis.length() > 1e-9
                && size(*radius)
                && size(*height)
        }
        Obstacle::Mesh(m) => m.vertices.iter().all(|v| point(*v)),
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "every coordinate must be finite and within {MAX_OBJECT_EXTENT_M} m, every radius \
             and half extent positive, a box's rotation a rotation"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Scene, StageError> {
        Scene::from_json(s, Some(Path::new("test.json")))
    }

    fn assets(dir: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets")
            .join(dir)
    }

    #[test]
    fn empty_object_is_the_default_problem_with_no_objects() {
        let s = parse("{}").unwrap();
        assert_eq!(s.problem, optim::scene::Scene::default());
        assert!(s.objects.is_empty(), "nothing is injected");
        assert_eq!(s.app, AppSettings::default());
        assert_eq!(s.stance, StanceSettings::default());
        assert!(s.camera.is_none());
        // The app's default scene declares its table.
        assert_eq!(Scene::default_scene().objects.len(), 5);
    }

    #[test]
    fn ergonomics_blocks_are_kept_and_written_back() {
        let s = Scene::load(&assets("ergonomics/lift-box.json")).expect("the ergo example");
        assert!(s.kept.contains_key("lift"), "{:?}", s.kept.keys());
        let back = Scene::from_json(&s.to_json(None), Some(Path::new("saved"))).expect("reload");
        assert_eq!(back.kept, s.kept);
        let s = Scene::load(&assets("scenes/joystick.json")).expect("joystick scene");
        assert!(s.problem.grasp.is_some());
        let back = Scene::from_json(&s.to_json(None), None).expect("reload");
        assert_eq!(back.problem.grasp, s.problem.grasp);
    }

    #[test]
    fn round_trips_through_json() {
        let mut s = Scene::default_scene();
        s.problem
            .initial_posture
            .insert("r_elbow_flexion".into(), 1.0);
        s.problem.look_at = Some(glam::DVec3::new(0.5, 0.1, 1.2));
        s.camera = Some(OrbitCamera::default());
        s.app.solver = SolverKind::Standard;
        s.display.skeleton = true;
        s.stance.feet_flat = false;
        s.objects[1].collide = false;
        // Read from "test.json": OBJ paths would be relative to its folder.
        s.folder = Some(PathBuf::from("."));
        assert_eq!(parse(&s.to_json(None)).unwrap(), s);
        let mut bare = s.clone();
        bare.objects.clear();
        assert_eq!(parse(&bare.to_json(None)).unwrap(), bare);
    }

    #[test]
    fn an_obj_object_is_written_back_as_its_path() {
        let path = assets("props/seat-obstacle.json");
        let s = Scene::load(&path).expect("seat scene");
        assert_eq!(s.objects.len(), 1);
        assert!(s.objects[0].shapes.len() >= 2, "one mesh per OBJ object");
        let text = s.to_json(path.parent());
        assert!(text.contains("\"path\": \"car_seat.obj\""), "{text}");
        assert!(!text.contains("\"triangles\""), "no inline meshes: {text}");
        // Saved elsewhere, the path leads back to the same file.
        let dir = std::env::temp_dir().join(format!("mannequin-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let saved = dir.join("seat.json");
        s.save(&saved).expect("save");
        let back = Scene::load(&saved).expect("reload");
        assert_eq!(back.objects[0].shapes, s.objects[0].shapes);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn reads_the_older_keys_and_every_shipped_scene() {
        let s = parse(r#"{"anthropometry": "P5F", "posture": {"r_elbow_flexion": 1.4}}"#).unwrap();
        assert_eq!(s.preset(), Some(Preset::P5F));
        assert_eq!(s.problem.initial_posture["r_elbow_flexion"], 1.4);
        let s = parse(
            r#"{"props": [{"name": "box", "center_m": [1, 0, 0.5], "size_m": [0.2, 0.2, 1]}],
                "app": {"feet_flat": false, "balance": false}}"#,
        )
        .unwrap();
        assert_eq!(s.objects.len(), 1);
        assert_eq!(s.objects[0].name, "box");
        assert!(!s.stance.feet_flat && !s.stance.balance);
        assert!(!parse(r#"{"balance": false}"#).unwrap().stance.balance);
        assert!(parse(r#"{"balance": true}"#).unwrap().balance_required);
        // A byte-order mark is accepted.
        assert!(parse("\u{feff}{}").is_ok());
        let mut n = 0;
        for dir in ["scenes", "ergonomics", "props"] {
            for entry in std::fs::read_dir(assets(dir)).unwrap() {
                let path = entry.unwrap().path();
                let text = std::fs::read_to_string(&path).unwrap();
                // Motion scenes (lift-9kg.json) are for `mannequin motion`.
                if path.extension().is_none_or(|e| e != "json") || text.contains("\"duration_s\"") {
                    continue;
                }
                Scene::from_json(&text, Some(&path)).unwrap();
                n += 1;
            }
        }
        assert!(n >= 9);
    }

    #[test]
    fn bad_input_is_a_clear_error() {
        let e = parse("{\"anthropometry\": \"P51M\"}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("P51M"), "{e}");
        let e = parse("{\"posture\": {\"x\": \"a\"}}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("test.json"), "{e}");
        let e = parse("{\"camera_typo\": 1}").unwrap_err().to_string();
        assert!(e.contains("camera_typo"), "{e}");
        for bad in [
            r#"{"props": [{"center_m": [0,0,0], "size_m": [1,-1,1]}]}"#,
            r#"{"obstacles": [{"shape": "sphere", "center": [0,0,0], "radius": -1}]}"#,
            r#"{"obstacles": [{"shape": "sphere", "center": [0,0,0], "radius": 1, "colour": 3}]}"#,
            r#"{"obstacles": [{"shape": "box", "center": [0,0,0], "half_extents": [0,1,1]}]}"#,
            r#"{"obstacles": [{"shape": "mesh", "vertices": [[0,0,0]], "triangles": [[0,1,2]]}]}"#,
            r#"{"obstacles": [{"shape": "mesh", "vertices": [], "triangles": []}]}"#,
            r#"{"obstacles": [{"shape": "sphere", "center": [1e308,0,0], "radius": 1}]}"#,
            r#"{"obstacles": {"shape": "sphere"}}"#,
            r#"{"camera": {"target": [0,0,0], "distance_m": 0, "yaw_deg": 0, "pitch_deg": 0}}"#,
            r#"{"app": {"frame_budget_us": 0}}"#,
            r#"{"app": {"solver": "magic"}}"#,
            r#"{"stance": {"feet_flatt": true}}"#,
            r#"{"posture": {}, "initial_posture": {}}"#,
            r#"{"options": {"self_colision": true}}"#,
            r#"{"objectives": {"discomfortt": 1}}"#,
            r#"{"anthropometry": {"preset": "P5F"}, "anthropometry": {"preset": "P95M"}}"#,
            "[1, 2]",
            "not json",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn missing_file_names_the_path() {
        let e = Scene::load(Path::new("/nonexistent/scene.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/scene.json"), "{e}");
    }

    #[test]
    fn relative_paths_climb_to_the_common_folder() {
        let p = relative_path(Path::new("/a/b/c.obj"), Some(Path::new("/a/d")));
        assert_eq!(p, Path::new("../b/c.obj"));
        let p = relative_path(Path::new("/a/b/c.obj"), Some(Path::new("/a/b")));
        assert_eq!(p, Path::new("c.obj"));
        assert_eq!(
            relative_path(Path::new("x.obj"), Some(Path::new("/a"))),
            Path::new("x.obj")
        );
    }
}
