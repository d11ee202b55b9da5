//! The scene file: what the app opens and saves and what `mannequin render SCENE.json` draws.
//!
//! One format for the app and the CLI: a scene is the CLI's posture scene
//! ([`optim::scene::Scene`], what `mannequin solve` reads; documented in `crates/optim/src/scene.rs`
//! with examples in `assets/scenes/`) plus four keys only the viewer reads: `camera`, `props`,
//! `display` and `app`. `mannequin solve` ignores those four, so a scene saved by the app solves
//! on the command line, and every `assets/scenes/*.json` file opens in the app.
//!
//! # Format (JSON, every field optional)
//!
//! ```json
//! {
//!   "anthropometry": { "preset": "P50M" },
//!   "initial_posture": { "r_elbow_flexion": 1.2, "r_shoulder_flexion": 0.6 },
//!   "targets": [ { "point": "r_palm", "target": [0.45, -0.3, 1.1] },
//!                { "point": "r_heel", "pin": true }, { "point": "l_heel", "pin": true } ],
//!   "look_at": [0.6, 0.0, 0.75],
//!   "objectives": { "joint_displacement": 1, "discomfort": 1, "vision": 1 },
//!   "options": { "joint_ranges": true, "self_collision": true },
//!   "frozen": ["hands"],
//!   "obstacles": [ { "shape": "box", "center": [0.6, 0, 0.7], "half_extents": [0.3, 0.6, 0.02] } ],
//!   "camera": { "target": [0.15, 0.0, 0.9], "distance_m": 4.2, "yaw_deg": -72.0,
//!               "pitch_deg": 14.0, "fov_deg": 35.0 },
//!   "props": [ { "name": "box", "center_m": [0.8, 0.0, 0.4], "size_m": [0.4, 0.4, 0.8],
//!                "color": [150, 160, 175] } ],
//!   "display": { "skeleton": true, "handles": false },
//!   "app": { "solver": "advanced", "feet_flat": true, "balance": true,
//!            "environment_collision": true, "frame_budget_us": 4000 }
//! }
//! ```
//!
//! The CLI's keys (see [`optim::scene`]): `anthropometry` (also a bare preset name, `"P5F"`,
//! `"P50F"`, `"P95F"`, `"P5M"`, `"P50M"` or `"P95M"`), `initial_posture` (also under its older
//! name `posture`: joint values by DOF name in radians, metres for `pelvis_tx/ty/tz`; see
//! `mannequin model --json` for the names), `targets` (the app's pinned hot points), `planes`,
//! `orientations`, `look_at` (the vision target; vision is on when the `vision` objective is
//! positive), `objectives`, `options`, `frozen`, `obstacles` and `loads`.
//!
//! The viewer's keys:
//! - `camera`: an orbit camera ([`OrbitCamera`]); `fov_deg` may be left out (35). Without a
//!   camera the view frames the avatar from the front right.
//! - `props`: axis-aligned boxes (centre and full size in metres, sRGB colour, optional) that
//!   are drawn and that the app's solver avoids (with environment collision on). When the key
//!   is missing a scene without `obstacles` gets the default table in front of the avatar and
//!   one with obstacles none; `[]` means no props.
//! - `display`: layers to draw, each optional: `surface`, `handles`, `grid`, `shadows`
//!   (default on), `skeleton`, `spheres` (collision spheres; default off).
//! - `app`: the app's solver settings ([`AppSettings`]).
//!
//! An obstacle may also be an OBJ file: `{"shape": "obj", "path": "../props/car_seat.obj",
//! "position": [x, y, z], "rotation_deg": [rx, ry, rz], "scale": 1}` (see [`crate::props`]).
//!
//! Unknown fields are errors, so a misspelt field never passes silently.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use skeleton::Preset;

use crate::camera::OrbitCamera;
use crate::error::StageError;

/// Which layers to draw (in a scene file: `"display": {"skeleton": true, ...}`, each field
/// optional).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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
    /// joint torque (the viewer's torque overlay).
    pub torques: bool,
    /// Top of the torque colour scale (N m); 0: the largest joint torque of the posture.
    pub torque_scale_nm: u32,
    /// The muscle-activation overlay: each muscle's path as a line coloured by its
    /// activation ([`crate::muscle_overlay`]).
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

/// An axis-aligned box in the environment (a table top, a table leg, a shelf).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxProp {
    /// Name shown in the UI.
    #[serde(default)]
    pub name: String,
    /// Centre (world, m).
    pub center_m: [f32; 3],
    /// Full size along X, Y, Z (m), each positive.
    pub size_m: [f32; 3],
    /// sRGB colour.
    #[serde(default = "default_prop_color")]
    pub color: [u8; 3],
}

impl BoxProp {
    /// The box as an obstacle of the posture problem.
    pub fn obstacle(&self) -> optim::geometry::Obstacle {
        optim::geometry::Obstacle::Box {
            center: glam::Vec3::from(self.center_m).as_dvec3(),
            half_extents: 0.5 * glam::Vec3::from(self.size_m).as_dvec3(),
            rotation: glam::DMat3::IDENTITY,
        }
    }
}

fn default_prop_color() -> [u8; 3] {
    [176, 184, 196]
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

/// The app's solver settings in a scene file (`"app": {...}`, each field optional).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AppSettings {
    /// Which solver drags use.
    pub solver: SolverKind,
    /// A pinned foot also keeps the ball of the foot on the floor, where it was when pinned
    /// (two plane constraints: no tipping, no turning about the heel).
    pub feet_flat: bool,
    /// Balance (advanced IK; needs a pinned foot). With both feet pinned, the centre of
    /// pressure of the body weight and the scene's loads stays inside the hull of the pinned
    /// heels and balls of the feet, shrunk by 1 cm (optim's `Balance` rows), and the upper
    /// back (`c7`) is neither behind the heels by more than in the standing posture nor beside
    /// the feet. With one foot
    /// pinned it is approximated by planes: the pelvis above the foot (between heel and ball),
    /// the upper back neither behind the heel by more than standing nor beside the foot.
    /// Without it the optimum leans back or sideways, since the root costs nothing.
    pub balance: bool,
    /// The props and obstacles are obstacles of the solver.
    pub environment_collision: bool,
    /// Time budget of one frame's solve (microseconds).
    pub frame_budget_us: u64,
}

impl Default for AppSettings {
    fn default() -> Self {
        AppSettings {
            solver: SolverKind::Advanced,
            feet_flat: true,
            balance: true,
            environment_collision: true,
            frame_budget_us: 4000,
        }
    }
}

/// A scene: the CLI's posture scene plus the viewer's camera, props, display layers and solver
/// settings. See the module docs for the JSON format.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The posture problem in the CLI's format: body, initial posture, targets (pinned hot
    /// points), planes, orientations, look-at, objectives, options, frozen DOF, obstacles, loads.
    pub problem: optim::scene::Scene,
    /// Camera; `None` frames the avatar.
    pub camera: Option<OrbitCamera>,
    /// Environment boxes (drawn, and obstacles of the app's solver).
    pub props: Vec<BoxProp>,
    /// Which layers to draw.
    pub display: DisplayOptions,
    /// The app's solver settings.
    pub app: AppSettings,
    /// Blocks other commands read and the app keeps as they are (`lift` and `ergonomics` of
    /// `mannequin ergo`), written back on save.
    pub kept: Map<String, Value>,
}

/// Keys of other commands that the app keeps unread (see [`Scene::kept`]).
pub const KEPT_KEYS: [&str; 2] = ["lift", "ergonomics"];

/// The keys only the viewer reads.
pub const VIEWER_KEYS: [&str; 4] = ["camera", "props", "display", "app"];

/// Table top height (m): a standard office desk.
const TABLE_HEIGHT_M: f32 = 0.74;

/// The default props: a table in front of the avatar (top 0.6 m deep, 1.0 m wide, 0.74 m high,
/// front edge 0.3 m in front of the pelvis).
pub fn default_props() -> Vec<BoxProp> {
    let top_color = [214, 218, 224];
    let leg_color = [120, 126, 138];
    let (x0, x1, half_w, t) = (0.3f32, 0.9f32, 0.5f32, 0.035f32);
    let mut v = vec![BoxProp {
        name: "table top".into(),
        center_m: [0.5 * (x0 + x1), 0.0, TABLE_HEIGHT_M - 0.5 * t],
        size_m: [x1 - x0, 2.0 * half_w, t],
        color: top_color,
    }];
    let leg = 0.04f32;
    let inset = 0.05f32;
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
        v.push(BoxProp {
            name: format!("table leg {}", i + 1),
            center_m: [x, y, 0.5 * h],
            size_m: [leg, leg, h],
            color: leg_color,
        });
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
            problem: optim::scene::Scene {
                targets: vec![heel("r_heel"), heel("l_heel")],
                frozen: vec!["hands".to_owned()],
                ..optim::scene::Scene::default()
            },
            camera: None,
            props: default_props(),
            display: DisplayOptions::default(),
            app: AppSettings::default(),
            kept: Map::new(),
        }
    }

    /// Parses scene JSON. `origin` names the source in error messages.
    pub fn from_json(text: &str, origin: &Path) -> Result<Scene, StageError> {
        let parse_error = |source| StageError::SceneParse {
            path: origin.to_path_buf(),
            source,
        };
        let value: Value = serde_json::from_str(text).map_err(parse_error)?;
        let Value::Object(mut map) = value else {
            return Err(StageError::InvalidScene(format!(
                "{}: a scene is a JSON object",
                origin.display()
            )));
        };
        // The older names of the render scene format.
        if let Some(p) = map.remove("posture") {
            if map.contains_key("initial_posture") {
                return Err(StageError::InvalidScene(format!(
                    "{}: give \"initial_posture\" or its older name \"posture\", not both",
                    origin.display()
                )));
            }
            map.insert("initial_posture".into(), p);
        }
        if let Some(Value::String(name)) = map.get("anthropometry") {
            let spec = serde_json::json!({ "preset": name });
            map.insert("anthropometry".into(), spec);
        }
        crate::props::expand_obj_obstacles(&mut map, origin)?;
        let camera = take(&mut map, "camera").map_err(parse_error)?;
        let props: Option<Vec<BoxProp>> = take(&mut map, "props").map_err(parse_error)?;
        let display = take(&mut map, "display").map_err(parse_error)?;
        let app = take(&mut map, "app").map_err(parse_error)?;
        let kept: Map<String, Value> = KEPT_KEYS
            .iter()
            .filter_map(|k| map.remove(*k).map(|v| ((*k).to_owned(), v)))
            .collect();
        let problem: optim::scene::Scene =
            serde_json::from_value(Value::Object(map)).map_err(parse_error)?;
        let props = props.unwrap_or_else(|| {
            if problem.obstacles.is_empty() {
                default_props()
            } else {
                Vec::new()
            }
        });
        let scene = Scene {
            problem,
            camera,
            props,
            display: display.unwrap_or_default(),
            app: app.unwrap_or_default(),
            kept,
        };
        scene.validate()?;
        Ok(scene)
    }

    /// Reads and parses a scene file.
    pub fn load(path: &Path) -> Result<Scene, StageError> {
        let text = std::fs::read_to_string(path).map_err(|source| StageError::SceneRead {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_json(&text, path)
    }

    /// The scene as pretty JSON (empty lists and maps of the CLI's keys left out).
    pub fn to_json(&self) -> String {
        let mut map = match serde_json::to_value(&self.problem) {
            Ok(Value::Object(m)) => m,
            Ok(_) => Map::new(),
            Err(e) => return format!("{{\"error\": \"{e}\"}}"),
        };
        map.retain(|_, v| match v {
            Value::Null => false,
            Value::Array(a) => !a.is_empty(),
            Value::Object(o) => !o.is_empty(),
            _ => true,
        });
        let extras = [
            ("camera", serde_json::to_value(self.camera)),
            ("props", serde_json::to_value(&self.props)),
            ("display", serde_json::to_value(self.display)),
            ("app", serde_json::to_value(self.app)),
        ];
        for (key, value) in extras {
            match value {
                Ok(Value::Null) => {}
                Ok(v) => {
                    map.insert(key.into(), v);
                }
                Err(e) => return format!("{{\"error\": \"{e}\"}}"),
            }
        }
        for (k, v) in &self.kept {
            map.insert(k.clone(), v.clone());
        }
        serde_json::to_string_pretty(&Value::Object(map))
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// The preset the scene's body names, if it names one (a custom body names none).
    pub fn preset(&self) -> Option<Preset> {
        match &self.problem.anthropometry {
            optim::scene::BodySpec::Preset { preset } => Preset::from_name(preset).ok(),
            optim::scene::BodySpec::Custom { .. } => None,
        }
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
    /// posture values, the camera, positive prop sizes, the frame budget. Names are checked
    /// against the model by [`crate::session::Session::from_scene`].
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
        for p in &self.props {
            let ok_size = p
                .size_m
                .iter()
                .all(|s| s.is_finite() && *s > 0.0 && *s < 100.0);
            let ok_center = p.center_m.iter().all(|c| c.is_finite() && c.abs() < 1000.0);
            if !(ok_size && ok_center) {
                return Err(StageError::InvalidScene(format!(
                    "prop {:?}: centre must be finite and each size within 0..100 m",
                    p.name
                )));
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

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Scene, StageError> {
        Scene::from_json(s, Path::new("test.json"))
    }

    #[test]
    fn empty_object_is_the_cli_default_with_the_table() {
        let s = parse("{}").unwrap();
        assert_eq!(s.problem, optim::scene::Scene::default());
        assert_eq!(s.props, default_props());
        assert_eq!(s.app, AppSettings::default());
        assert!(s.camera.is_none());
    }

    #[test]
    fn ergonomics_blocks_are_kept_and_written_back() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/ergonomics/lift-box.json");
        let s = Scene::load(&path).expect("the ergo example opens in the app");
        assert!(s.kept.contains_key("lift"), "{:?}", s.kept.keys());
        let w = crate::Session::from_scene(&s).expect("world");
        let saved = w.to_scene(None, DisplayOptions::default());
        let back = Scene::from_json(&saved.to_json(), Path::new("saved")).expect("reload");
        assert_eq!(back.kept, s.kept);
        // The joystick study's grasp section survives a save from the app too.
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/joystick.json");
        let s = Scene::load(&path).expect("joystick scene");
        assert!(s.problem.grasp.is_some());
        let w = crate::Session::from_scene(&s).expect("world");
        let saved = w.to_scene(None, DisplayOptions::default());
        assert_eq!(saved.problem.grasp, s.problem.grasp);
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
        assert_eq!(parse(&s.to_json()).unwrap(), s);
        let mut bare = s.clone();
        bare.props.clear();
        assert_eq!(parse(&bare.to_json()).unwrap(), bare);
    }

    #[test]
    fn reads_the_older_render_format_and_every_cli_scene() {
        let s = parse(r#"{"anthropometry": "P5F", "posture": {"r_elbow_flexion": 1.4}}"#).unwrap();
        assert_eq!(s.preset(), Some(Preset::P5F));
        assert_eq!(s.problem.initial_posture["r_elbow_flexion"], 1.4);
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            // Motion scenes (lift-9kg.json) are for `mannequin motion`, not posture scenes.
            if text.contains("\"duration_s\"") {
                continue;
            }
            let s = Scene::from_json(&text, &path).unwrap();
            // The CLI reads the same file into the same problem.
            assert_eq!(
                s.problem,
                optim::scene::Scene::from_json(&text).unwrap(),
                "{}",
                path.display()
            );
            if !s.problem.obstacles.is_empty() {
                assert!(
                    s.props.is_empty(),
                    "{}: obstacles replace the table",
                    path.display()
                );
            }
            n += 1;
        }
        assert!(n >= 6);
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
        assert!(parse("{\"props\": [{\"center_m\": [0,0,0], \"size_m\": [1,-1,1]}]}").is_err());
        assert!(parse("{\"camera\": {\"target\": [0,0,0], \"distance_m\": 0, \"yaw_deg\": 0, \"pitch_deg\": 0}}").is_err());
        assert!(parse("{\"app\": {\"frame_budget_us\": 0}}").is_err());
        assert!(parse("{\"app\": {\"solver\": \"magic\"}}").is_err());
        assert!(parse("{\"posture\": {}, \"initial_posture\": {}}").is_err());
        assert!(parse("[1, 2]").is_err());
        assert!(parse("not json").is_err());
    }

    #[test]
    fn missing_file_names_the_path() {
        let e = Scene::load(Path::new("/nonexistent/scene.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/scene.json"), "{e}");
    }

    #[test]
    fn props_can_be_removed_and_become_obstacles() {
        assert!(parse("{\"props\": []}").unwrap().props.is_empty());
        assert_eq!(default_props().len(), 5);
        match default_props()[0].obstacle() {
            optim::geometry::Obstacle::Box {
                center,
                half_extents,
                ..
            } => {
                assert!((center.z + half_extents.z - f64::from(TABLE_HEIGHT_M)).abs() < 1e-6);
            }
            other => panic!("{other:?}"),
        }
    }
}
