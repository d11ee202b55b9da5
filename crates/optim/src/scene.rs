//! The scene format shared by the CLI and the app: a body, its constraints and objectives,
//! the environment and the loads, as JSON. Examples for each feature are in `assets/scenes/`.
//!
//! ```json
//! {
//!   "anthropometry": { "preset": "P50M" },
//!   "targets": [ { "point": "r_palm", "target": [0.45, -0.25, 1.05] },
//!                { "point": "l_heel", "pin": true } ],
//!   "planes": [ { "point": "r_elbow", "normal": [0, 0, 1], "offset": 0.75, "side": "on" } ],
//!   "orientations": [ { "segment": "r_hand", "axis": [0, 1, 0], "direction": [0, 0, -1] } ],
//!   "look_at": [1.0, 0.2, 1.2],
//!   "objectives": { "joint_displacement": 1, "discomfort": 1, "vision": 1 },
//!   "options": { "joint_ranges": true, "self_collision": true },
//!   "frozen": ["hands"],
//!   "obstacles": [ { "shape": "box", "center": [0.6, 0, 0.7], "half_extents": [0.3, 0.6, 0.02] } ],
//!   "loads": [ { "point": "r_palm", "mass_kg": 9.0 } ]
//! }
//! ```
//!
//! How a body stands on its pinned feet (floor, balance, supports) is the scene compiler's of
//! the `stage` crate, which every face uses; [`Scene::compile`] compiles the problem without
//! it.
//!
//! A body point is either a named point (`"point": "r_palm"`) or a segment and an offset in the
//! segment's frame (`"segment": "r_hand", "offset": [0, 0, -0.05]`). A target with
//! `"pin": true` and no `"target"` holds the point where it is in the initial posture; with
//! both, the point is held at the target as firmly.

use std::collections::BTreeMap;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use skeleton::kinematics::forward_kinematics;
use skeleton::{Anthropometry, Data, Model, Preset, Sex};

use crate::geometry::Obstacle;
use crate::posture::{
    MeasureWeights, PlaneSide, PointRef, PostureConstraint, PostureOptions, PostureProblem,
    Priority,
};

/// Errors of reading a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The JSON is malformed or has unknown fields.
    #[error("malformed scene: {0}")]
    Json(#[from] serde_json::Error),
    /// The body or a name in the scene is invalid.
    #[error("{0}")]
    Model(#[from] skeleton::SkeletonError),
    /// A value is out of range or missing.
    #[error("invalid scene: {0}")]
    Invalid(String),
}

/// Which body: a preset or custom measures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum BodySpec {
    /// A percentile preset (`P5F` .. `P95M`).
    Preset {
        /// Preset name.
        preset: String,
    },
    /// Custom measures; the hand is scaled from the 50th percentile when not given.
    Custom {
        /// Stature (m).
        stature_m: f64,
        /// Mass (kg).
        mass_kg: f64,
        /// `F` or `M`.
        sex: String,
        /// Hand length (m).
        #[serde(default)]
        hand_length_m: Option<f64>,
        /// Hand breadth (m).
        #[serde(default)]
        hand_breadth_m: Option<f64>,
    },
}

impl Default for BodySpec {
    fn default() -> Self {
        BodySpec::Preset {
            preset: "P50M".into(),
        }
    }
}

impl BodySpec {
    /// The anthropometry it names.
    pub fn anthropometry(&self) -> Result<Anthropometry, SceneError> {
        let a = match self {
            BodySpec::Preset { preset } => Preset::from_name(preset)?.anthropometry(),
            BodySpec::Custom {
                stature_m,
                mass_kg,
                sex,
                hand_length_m,
                hand_breadth_m,
            } => {
                let sex: Sex = sex.parse()?;
                let mut a = Anthropometry::custom(*stature_m, *mass_kg, sex)?;
                if let Some(hl) = hand_length_m {
                    a.hand_length_m = *hl;
                }
                if let Some(hb) = hand_breadth_m {
                    a.hand_breadth_m = *hb;
                }
                a.validate()?;
                a
            }
        };
        Ok(a)
    }
}

/// A body point in a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// A named body point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<String>,
    /// Or a segment ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment: Option<String>,
    /// ... and an offset in its frame (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<DVec3>,
}

impl PointSpec {
    /// Resolves the point on a model.
    pub fn resolve(&self, model: &Model) -> Result<PointRef, SceneError> {
        match (&self.point, &self.segment) {
            (Some(p), None) => Ok(PointRef::named(model, p)?),
            (None, Some(s)) => Ok(PointRef::on_segment(
                model,
                s,
                self.offset.unwrap_or(DVec3::ZERO),
            )?),
            _ => Err(SceneError::Invalid(
                "a body point needs exactly one of \"point\" or \"segment\"".into(),
            )),
        }
    }
}

/// A point-to-target constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// The body point.
    #[serde(flatten)]
    pub at: PointSpec,
    /// Target position in the world (m); omit with `pin` to hold the current position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<DVec3>,
    /// A hard target (kept at the expense of the soft ones when not all can be met): at
    /// `target`, or without one where the point is in the initial posture. Without it the
    /// target is soft.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub pin: bool,
}

/// A plane constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// The body point.
    #[serde(flatten)]
    pub at: PointSpec,
    /// Plane normal (normalized on load).
    pub normal: DVec3,
    /// Offset along the normal (m).
    pub offset: f64,
    /// `on` (default) or `above`.
    #[serde(default = "default_side")]
    pub side: PlaneSide,
}

fn default_side() -> PlaneSide {
    PlaneSide::On
}

/// A segment-axis orientation constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientationSpec {
    /// Segment name.
    pub segment: String,
    /// Axis of the segment, given as its direction in the standing reference posture
    /// (`q = 0`: +X forward, +Y left, +Z up). For the right hand, `[0, 1, 0]` is the palm's
    /// normal (the palm faces the thigh) and `[0, 0, -1]` points to the fingertips.
    pub axis: DVec3,
    /// World direction it must point along.
    pub direction: DVec3,
}

/// An external load on the body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// Where it acts.
    #[serde(flatten)]
    pub at: PointSpec,
    /// A force in the world (N) ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<DVec3>,
    /// ... or a carried mass (kg), whose weight acts at the point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
}

impl LoadSpec {
    /// The force this load applies (N, world).
    pub fn force_n(&self) -> Result<DVec3, SceneError> {
        let f = match (self.force, self.mass_kg) {
            (Some(f), None) => f,
            (None, Some(m)) if m.is_finite() && m >= 0.0 => skeleton::GRAVITY * m,
            _ => {
                return Err(SceneError::Invalid(
                    "a load needs exactly one of \"force\" or a non-negative \"mass_kg\"".into(),
                ));
            }
        };
        if !(f.is_finite() && f.length() <= MAX_LOAD_N) {
            return Err(SceneError::Invalid(format!(
                "a load ({f} N) must be finite and at most {MAX_LOAD_N} N (1,000 kg)"
            )));
        }
        Ok(f)
    }
}

/// A posture-prediction scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// The body.
    pub anthropometry: BodySpec,
    /// Initial posture, by DOF name (rad or m); missing DOF start at neutral.
    pub initial_posture: BTreeMap<String, f64>,
    /// Point targets and pins.
    pub targets: Vec<TargetSpec>,
    /// Plane constraints.
    pub planes: Vec<PlaneSpec>,
    /// Orientation constraints.
    pub orientations: Vec<OrientationSpec>,
    /// Look-at point for the vision measure.
    pub look_at: Option<DVec3>,
    /// Measure weights.
    pub objectives: MeasureWeights,
    /// Problem options.
    pub options: PostureOptions,
    /// DOF held at their initial value: names, or the groups `hands`, `left_hand`,
    /// `right_hand`, `root`.
    pub frozen: Vec<String>,
    /// Environment obstacles.
    pub obstacles: Vec<Obstacle>,
    /// External loads (for the static joint torques).
    pub loads: Vec<LoadSpec>,
    /// A grasp study (`mannequin grasp`; [`crate::grasp::GraspStudy`]); posture solves
    /// ignore it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grasp: Option<crate::grasp::GraspStudy>,
}

/// A scene compiled onto a model.
#[derive(Debug, Clone)]
pub struct CompiledScene {
    /// The posture problem.
    pub problem: PostureProblem,
    /// Initial posture.
    pub q0: Vec<f64>,
    /// Loads as point forces.
    pub loads: Vec<(PointRef, DVec3)>,
}

impl CompiledScene {
    /// The loads as the point loads of `skeleton::rnea` (static torques, assessments).
    pub fn point_loads(&self) -> Vec<skeleton::rnea::PointLoad> {
        self.loads
            .iter()
            .map(|(p, f)| skeleton::rnea::PointLoad {
                joint: p.joint,
                point_in_joint: p.point_in_joint,
                force_in_world: *f,
            })
            .collect()
    }
}

/// Largest coordinate of a target, a look-at point or a plane offset (m): 1 km.
pub const MAX_COORDINATE_M: f64 = 1000.0;

/// Largest external load (N): the weight of 1,000 kg.
pub const MAX_LOAD_N: f64 = 1000.0 * 9.81;

/// Largest measure weight.
pub const MAX_WEIGHT: f64 = 1e6;

/// Most collision constraints of each kind (`max_self_collision`, `max_obstacle`).
pub const MAX_COLLISION_ROWS: usize = 512;

/// Largest collision margin (m).
pub const MAX_COLLISION_MARGIN_M: f64 = 10.0;

fn finite(v: DVec3, what: &str) -> Result<DVec3, SceneError> {
    if v.is_finite() && v.abs().max_element() <= MAX_COORDINATE_M {
        Ok(v)
    } else {
        Err(SceneError::Invalid(format!(
            // `{:?}` of an f64 is its shortest form (1e308, not 309 digits).
            "{what} [{:?}, {:?}, {:?}] must be finite and within {MAX_COORDINATE_M} m",
            v.x, v.y, v.z
        )))
    }
}

fn unit(v: DVec3, what: &str) -> Result<DVec3, SceneError> {
    let v = finite(v, what)?;
    v.try_normalize()
        .ok_or_else(|| SceneError::Invalid(format!("{what} has zero length")))
}

impl Scene {
    /// Parses a scene from JSON text.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        Ok(serde_json::from_str(text)?)
    }

    /// Builds the model this scene names.
    pub fn build_model(&self) -> Result<Model, SceneError> {
        Ok(skeleton::body::build_body(
            &self.anthropometry.anthropometry()?,
        )?)
    }

    /// Compiles the scene's constraints, objectives, frozen DOF, obstacles and loads onto
    /// `model` (which must be the one from [`Scene::build_model`] or another model with the
    /// same names), without a stance: the `stage` crate's compiler adds the feet's floor,
    /// balance and supports.
    pub fn compile(&self, model: std::sync::Arc<Model>) -> Result<CompiledScene, SceneError> {
        let m = &*model;
        let mut q0 = m.neutral.clone();
        for (name, v) in &self.initial_posture {
            let i = m.dof_index(name)?;
            if !v.is_finite() {
                return Err(SceneError::Invalid(format!(
                    "initial value of {name} is not finite"
                )));
            }
            q0[i] = v.clamp(m.lower[i], m.upper[i]);
        }
        let mut data = Data::new(m);
        forward_kinematics(m, &mut data, &q0)?;
        let mut problem = PostureProblem::new(model.clone());
        for t in &self.targets {
            let point = t.at.resolve(m)?;
            let target = match (t.target, t.pin) {
                (Some(x), _) => finite(x, "a target")?,
                (None, true) => {
                    data.world_from_joint[point.joint].transform_point3(point.point_in_joint)
                }
                (None, false) => {
                    return Err(SceneError::Invalid(
                        "a target needs \"target\", \"pin\": true or both".into(),
                    ));
                }
            };
            let priority = if t.pin {
                Priority::Hard
            } else {
                Priority::Soft
            };
            problem.constraints.push(PostureConstraint::Target {
                point,
                target,
                priority,
            });
        }
        for p in &self.planes {
            if !(p.offset.is_finite() && p.offset.abs() <= MAX_COORDINATE_M) {
                return Err(SceneError::Invalid(format!(
                    "a plane offset ({}) must be finite and within {MAX_COORDINATE_M} m",
                    p.offset
                )));
            }
            problem.constraints.push(PostureConstraint::Plane {
                point: p.at.resolve(m)?,
                normal: unit(p.normal, "a plane normal")?,
                offset: p.offset,
                side: p.side,
            });
        }
        for o in &self.orientations {
            let joint = m.segments[m.segment_index(&o.segment)?].joint;
            let axis_zero = unit(o.axis, "an orientation axis")?;
            problem.constraints.push(PostureConstraint::Axis {
                joint,
                axis_in_joint: m.world_from_joint_zero[joint].matrix3.transpose() * axis_zero,
                direction: unit(o.direction, "an orientation direction")?,
            });
        }
        if let Some(l) = self.look_at {
            problem.look_at = Some(finite(l, "look_at")?);
        }
        let w = &self.objectives;
        for (v, name) in [
            (w.joint_displacement, "joint_displacement"),
            (w.discomfort, "discomfort"),
            (w.potential_energy, "potential_energy"),
            (w.vision, "vision"),
            (w.head_tilt, "head_tilt"),
        ] {
            if !(v.is_finite() && (0.0..=MAX_WEIGHT).contains(&v)) {
                return Err(SceneError::Invalid(format!(
                    "objective weight {name} ({v}) must be within 0..={MAX_WEIGHT}"
                )));
            }
        }
        let o = &self.options;
        if !(o.collision_margin_m.is_finite()
            && (0.0..=MAX_COLLISION_MARGIN_M).contains(&o.collision_margin_m))
        {
            return Err(SceneError::Invalid(format!(
                "options.collision_margin_m ({}) must be within 0..={MAX_COLLISION_MARGIN_M} m",
                o.collision_margin_m
            )));
        }
        for (v, name) in [
            (o.max_self_collision, "max_self_collision"),
            (o.max_obstacle, "max_obstacle"),
        ] {
            if v > MAX_COLLISION_ROWS {
                return Err(SceneError::Invalid(format!(
                    "options.{name} ({v}) must be at most {MAX_COLLISION_ROWS}"
                )));
            }
        }
        problem.weights = w.clone();
        problem.options = self.options.clone();
        for name in &self.frozen {
            let matches: Vec<usize> = (0..m.nv()).filter(|&i| dof_in_group(m, i, name)).collect();
            if matches.is_empty() {
                return Err(SceneError::Invalid(format!(
                    "frozen: no DOF or group named '{name}'"
                )));
            }
            for i in matches {
                problem.frozen[i] = true;
                problem.frozen_values[i] = q0[i];
            }
        }
        problem.obstacles = self.obstacles.clone();
        let mut loads = Vec::new();
        for l in &self.loads {
            loads.push((l.at.resolve(m)?, l.force_n()?));
        }
        problem.prepare(&q0)?;
        Ok(CompiledScene { problem, q0, loads })
    }
}

/// Whether DOF `i` is `name` or belongs to the group `name`.
pub fn dof_in_group(model: &Model, i: usize, name: &str) -> bool {
    let dof = &model.dof_names[i];
    let finger = ["thumb", "index", "middle", "ring", "little"]
        .iter()
        .any(|f| dof.contains(f));
    match name {
        "hands" => finger,
        "left_hand" => finger && dof.starts_with("l_"),
        "right_hand" => finger && dof.starts_with("r_"),
        "root" => i < model.floating_base_dofs,
        _ => dof == name,
    }
}
