//! The motion-scene JSON format of `mannequin motion` (example:
//! `assets/scenes/lift-9kg.json`, the founding paper's 9 kg lifting task).
//!
//! ```json
//! {
//!   "anthropometry": { "preset": "P50M" },
//!   "model": "upper_body_21",
//!   "duration_s": 2.0,
//!   "time_step_s": 0.04,
//!   "control_points": 8,
//!   "load": { "point": "r_palm", "mass_kg": 9.0 },
//!   "initial": { "hand": { "point": "r_palm", "target": [0.02, -0.33, 0.74] } },
//!   "final": { "posture": { "r_shoulder_flexion": 1.2, "r_elbow_flexion": 0.6 } },
//!   "via": [ { "time_s": 1.0, "point": "r_palm", "target": [0.3, -0.3, 1.0] } ],
//!   "objective": { "kind": "metabolic_energy", "heat_rate": 0.5 },
//!   "torque_limits_nm": { "r_wrist_flexion": 25, "l4l5_flexion": [-300, 200] },
//!   "stiffness_nm_per_rad": { "l4l5_flexion": 5 }
//! }
//! ```
//!
//! - `model`: `upper_body_21` (the paper's 21-DOF upper body, waist to right hand, pelvis
//!   fixed: [`skeleton::sample_models::upper_body_21`], the default) or `full_body` (the
//!   whole body but the fingers and toes, 53 DOF: [`skeleton::sample_models::full_body_53`])
//!   standing on both feet: the double support of [`super::stance`] (feet pinned where the
//!   standing reference posture puts them, the legs following the pelvis, the ground's
//!   reaction balanced over the feet). Its end postures are given by angles (`posture`;
//!   the legs' angles are the starting point of their inverse kinematics onto the feet) and
//!   optionally a `hand` target, reached by posture prediction of the whole body with both
//!   feet held in place.
//! - `stance` (`full_body` only): the options of the double support
//!   ([`super::StanceSpec`]: `min_knee_flexion_rad`, `cop_margin_m`, `balance_sharpness`,
//!   `leg_range_sharpness`).
//! - `initial` / `final`: a `posture` (angles by DOF name, rad; missing DOF at neutral),
//!   and/or a `hand` target: the posture is then predicted by posture prediction
//!   ([`crate::ik::solve_posture`]: joint displacement and discomfort, joint ranges, the point
//!   on its target), starting from the given posture.
//! - `load`: a mass carried at a body point (a point mass on that body: weight and inertia).
//! - `via`: a body point at a target at a time (path constraints).
//! - `objective`: `{"kind": "metabolic_energy", ...}` with the fields of
//!   [`super::MetabolicParams`] (all optional), or `{"kind": "torque_squared"}`.
//! - `torque_limits_nm`: overrides of [`super::population_torque_limits`], a symmetric limit or
//!   `[lower, upper]`.
//! - `stiffness_nm_per_rad`: the stiffness `K` of the term `K (q - q_N)`, by DOF name
//!   (default 0: the paper gives no values).
//! - `derivatives`: `"analytic"` (default), `"forward_differences"` or
//!   `"central_differences"`: how `d tau / d q` and `d tau / d qd` are computed
//!   ([`super::TorqueDerivatives`]; the finite differences are kept for comparisons).
//! - `self_collision` (default true): the spheres of the arm, trunk, head, pelvis and legs
//!   must not interpenetrate at the grid times ([`super::reduced_collision_set`]; the pelvis
//!   and legs are fixed in the world for the upper body).
//! - `max_iterations` (default 300) and `time_limit_s` (default none): limits of the solve;
//!   at a limit the solve ends with the best trajectory found and status `MaxIterations` or
//!   `TimeLimit`.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use skeleton::Model;
use skeleton::sample_models::{full_body_53, upper_body_21};

use super::{HandLoad, MotionObjective, MotionProblem, MotionSpec, TorqueDerivatives, TorqueLimit};
use super::{MotionError, MotionPlanner, MotionProgress, MotionSolution, ViaPoint};
use super::{StanceSpec, stance::close_legs};
use super::{default_sqp_options, population_torque_limits, reduced_collision_set};
use crate::ik::solve_posture;
use crate::posture::{PointRef, PostureConstraint, PostureProblem};
use crate::scene::{BodySpec, PointSpec, SceneError};
use crate::sqp::{SolveReport, SqpOptions, SqpStatus};
use skeleton::body::build_body;
use std::ops::ControlFlow;

fn default_model() -> String {
    "upper_body_21".into()
}

fn default_sharpness() -> f64 {
    100.0
}

fn default_true() -> bool {
    true
}

/// A body point and where it must be.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandTarget {
    /// The body point.
    #[serde(flatten)]
    pub at: PointSpec,
    /// World position (m).
    pub target: DVec3,
}

/// An end posture: given angles, and optionally a hand target for posture prediction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct EndpointSpec {
    /// Angles by DOF name (rad); missing DOF at neutral. With a `hand` target this is the
    /// starting point of posture prediction.
    pub posture: BTreeMap<String, f64>,
    /// Predict the posture that puts this point on its target.
    pub hand: Option<HandTarget>,
}

/// A via point: a body point at a target at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViaSpec {
    /// Time (s).
    pub time_s: f64,
    /// The point and its target.
    #[serde(flatten)]
    pub at: HandTarget,
}

/// A carried load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionLoadSpec {
    /// Where it is held.
    #[serde(flatten)]
    pub at: PointSpec,
    /// Its mass (kg).
    pub mass_kg: f64,
}

/// A torque limit in a scene: symmetric, or `[lower, upper]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TorqueLimitSpec {
    /// `-v <= tau <= v`.
    Symmetric(f64),
    /// `lower <= tau <= upper`.
    Range([f64; 2]),
}

/// A motion-prediction scene (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionScene {
    /// The body.
    #[serde(default)]
    pub anthropometry: BodySpec,
    /// The model: `upper_body_21` or `full_body`.
    #[serde(default = "default_model")]
    pub model: String,
    /// Options of the double support (`full_body` only; defaults when omitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stance: Option<StanceSpec>,
    /// Duration `T` (s).
    pub duration_s: f64,
    /// Grid step (s).
    pub time_step_s: f64,
    /// Control points per joint (>= 7 with static ends, >= 5 without).
    pub control_points: usize,
    /// Zero accelerations at both ends as well as zero velocities (default true).
    #[serde(default = "default_true")]
    pub static_ends: bool,
    /// The carried load.
    #[serde(default)]
    pub load: Option<MotionLoadSpec>,
    /// Posture at `t = 0`.
    pub initial: EndpointSpec,
    /// Posture at `t = T`.
    #[serde(rename = "final")]
    pub final_: EndpointSpec,
    /// Path constraints.
    #[serde(default)]
    pub via: Vec<ViaSpec>,
    /// The objective.
    #[serde(default)]
    pub objective: MotionObjective,
    /// Torque-limit overrides by DOF name (N m).
    #[serde(default)]
    pub torque_limits_nm: BTreeMap<String, TorqueLimitSpec>,
    /// Stiffness by DOF name (N m/rad).
    #[serde(default)]
    pub stiffness_nm_per_rad: BTreeMap<String, f64>,
    /// Sharpness of the smooth maximum of the torque-limit constraints.
    #[serde(default = "default_sharpness")]
    pub torque_limit_sharpness: f64,
    /// How the torque derivatives are computed: `"analytic"` (default),
    /// `"forward_differences"` or `"central_differences"` (for comparisons).
    #[serde(default)]
    pub derivatives: TorqueDerivatives,
    /// Self-collision of the moving spheres (default true): see
    /// [`super::reduced_collision_set`].
    #[serde(default = "default_true")]
    pub self_collision: bool,
    /// Iteration limit of the solve (default 300, [`super::default_sqp_options`]).
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// Time limit of the solve (s; default none). A solve that reaches a limit ends with
    /// the best trajectory found and status `MaxIterations` or `TimeLimit`.
    #[serde(default)]
    pub time_limit_s: Option<f64>,
}

/// A compiled motion scene.
#[derive(Debug, Clone)]
pub struct CompiledMotion {
    /// The problem, ready for [`super::solve_motion`].
    pub problem: MotionProblem,
    /// Reports of the posture predictions of the end postures (`initial`, `final`), when
    /// hand targets were given.
    pub endpoint_reports: Vec<(String, SolveReport)>,
    /// Solver options: [`super::default_sqp_options`] with the scene's limits.
    pub options: SqpOptions,
}

/// An end posture of `spec` on `model`: its angles (clamped to the ranges), and with a
/// `hand` target the posture prediction from them that puts the point on it, with its
/// report. Deterministic: the compile and every re-plan of an edited target
/// ([`MotionSession::apply`]) get the same posture for the same target.
fn end_posture(
    model: &Model,
    spec: &EndpointSpec,
    what: &str,
) -> Result<(Vec<f64>, Option<SolveReport>), SceneError> {
    let mut q = model.neutral.clone();
    for (name, v) in &spec.posture {
        let i = model.dof_index(name)?;
        if !v.is_finite() {
            return invalid(format!("{what} posture: {name} is not finite"));
        }
        q[i] = v.clamp(model.lower[i], model.upper[i]);
    }
    let Some(hand) = &spec.hand else {
        return Ok((q, None));
    };
    if !hand.target.is_finite() {
        return invalid(format!("{what} hand target is not finite"));
    }
    let problem = PostureProblem::new(Arc::new(model.clone()));
    let (q, report) = reach(model, problem, hand, &q, what, "")?;
    Ok((q, Some(report)))
}

/// Posture prediction from `q` that puts `hand`'s point on its target with `problem`'s
/// constraints besides; an error when the target is missed by more than 1 mm (`how` says
/// under what conditions, for the message).
fn reach(
    model: &Model,
    mut problem: PostureProblem,
    hand: &HandTarget,
    q: &[f64],
    what: &str,
    how: &str,
) -> Result<(Vec<f64>, SolveReport), SceneError> {
    problem.constraints.push(PostureConstraint::Target {
        point: hand.at.resolve(model)?,
        target: hand.target,
        priority: crate::posture::Priority::Soft,
    });
    let (sol, _) = solve_posture(problem, q, SqpOptions::default());
    let residual = sol.residuals.iter().map(|r| r.residual).fold(0.0, f64::max);
    if sol.report.status != SqpStatus::Converged && residual > 1e-3 {
        return invalid(format!(
            "{what} hand target {} cannot be reached{how} (posture prediction {:?}, \
             residual {residual:.3} m)",
            hand.target, sol.report.status
        ));
    }
    Ok((sol.q, sol.report))
}

/// An end posture of a `full_body` scene on `model`: its angles with the legs closed onto the
/// feet of the standing reference posture, and with a `hand` target the posture prediction
/// of the whole body from there that puts the point on it with both feet held where they are
/// (each heel pinned, the heel-to-ball axis along its direction, the lateral ball point on the
/// floor: six equalities per foot), the legs then closed exactly. Deterministic, as
/// [`end_posture`].
fn standing_end_posture(
    model: &Model,
    spec: &EndpointSpec,
    what: &str,
) -> Result<(Vec<f64>, Option<SolveReport>), SceneError> {
    let no_hand = EndpointSpec {
        posture: spec.posture.clone(),
        hand: None,
    };
    let (mut q, _) = end_posture(model, &no_hand, what)?;
    let feet = model.zero_posture();
    let closed = |q: &mut Vec<f64>| {
        close_legs(model, &feet, q)
            .map_err(|e| SceneError::Invalid(format!("the {what} posture: {e}")))
    };
    closed(&mut q)?;
    let Some(hand) = &spec.hand else {
        return Ok((q, None));
    };
    if !hand.target.is_finite() {
        return invalid(format!("{what} hand target is not finite"));
    }
    let mut data = skeleton::Data::new(model);
    skeleton::kinematics::forward_kinematics(model, &mut data, &feet)?;
    let mut problem = PostureProblem::new(Arc::new(model.clone()));
    for side in ["l", "r"] {
        let at = |name: &str| -> Result<(PointRef, DVec3), SceneError> {
            let p = PointRef::named(model, &format!("{side}_{name}"))?;
            let w = data.world_from_joint[p.joint].transform_point3(p.point_in_joint);
            Ok((p, w))
        };
        let (heel, heel_w) = at("heel")?;
        let (ball, ball_w) = at("ball_medial")?;
        let (lateral, lateral_w) = at("ball_lateral")?;
        let foot = heel.joint;
        if ball.joint != foot || lateral.joint != foot {
            return invalid("the sole's points are not on one foot");
        }
        let axis = (ball.point_in_joint - heel.point_in_joint).normalize();
        problem
            .constraints
            .push(PostureConstraint::pin(heel, heel_w));
        problem.constraints.push(PostureConstraint::Axis {
            joint: foot,
            axis_in_joint: axis,
            direction: (ball_w - heel_w).normalize(),
        });
        problem.constraints.push(PostureConstraint::Plane {
            point: lateral,
            normal: DVec3::Z,
            offset: lateral_w.z,
            side: crate::posture::PlaneSide::On,
        });
    }
    let (mut q, report) = reach(model, problem, hand, &q, what, " standing on both feet")?;
    closed(&mut q)?;
    Ok((q, Some(report)))
}

/// An end posture of `scene`'s model: [`standing_end_posture`] for `full_body`,
/// [`end_posture`] otherwise.
fn scene_end_posture(
    scene: &MotionScene,
    model: &Model,
    spec: &EndpointSpec,
    what: &str,
) -> Result<(Vec<f64>, Option<SolveReport>), SceneError> {
    if scene.model == "full_body" {
        standing_end_posture(model, spec, what)
    } else {
        end_posture(model, spec, what)
    }
}

fn invalid<T>(msg: impl Into<String>) -> Result<T, SceneError> {
    Err(SceneError::Invalid(msg.into()))
}

impl MotionScene {
    /// Parses a motion scene from JSON text.
    pub fn from_json(text: &str) -> Result<MotionScene, SceneError> {
        Ok(serde_json::from_str(text)?)
    }

    /// Builds the (unloaded) model the scene names, with its stiffness.
    pub fn build_model(&self) -> Result<Model, SceneError> {
        let a = self.anthropometry.anthropometry()?;
        let model = match self.model.as_str() {
            "upper_body_21" => upper_body_21(&a)?,
            "full_body" => full_body_53(&a)?,
            other => {
                return invalid(format!(
                    "unknown model '{other}' (\"upper_body_21\" or \"full_body\")"
                ));
            }
        };
        let mut k = model.stiffness.clone();
        for (name, v) in &self.stiffness_nm_per_rad {
            k[model.dof_index(name)?] = *v;
        }
        Ok(model.with_stiffness(&k)?)
    }

    /// Compiles the scene: builds the model, predicts the end postures given by hand targets
    /// and lays out the problem.
    ///
    /// Errors: unknown names, values out of range, and end hand targets that posture
    /// prediction cannot reach (residual above 1 mm).
    pub fn compile(&self) -> Result<CompiledMotion, SceneError> {
        // The sizes first, before the end postures are solved.
        if self.control_points > crate::motion::MAX_CONTROL_POINTS {
            return invalid(format!(
                "control_points ({}) must be at most {}",
                self.control_points,
                crate::motion::MAX_CONTROL_POINTS
            ));
        }
        let intervals = self.duration_s / self.time_step_s;
        if !(intervals.is_finite() && intervals <= crate::motion::MAX_GRID_INTERVALS as f64) {
            return invalid(format!(
                "duration_s / time_step_s ({intervals}) must be finite and at most {}",
                crate::motion::MAX_GRID_INTERVALS
            ));
        }
        let model = self.build_model()?;
        let anthropometry = self.anthropometry.anthropometry()?;
        let standing = self.model == "full_body";
        if self.stance.is_some() && !standing {
            return invalid("stance is for the full_body model only");
        }
        let mut reports = Vec::new();
        let mut end = |spec: &EndpointSpec, what: &str| -> Result<Vec<f64>, SceneError> {
            let (q, report) = scene_end_posture(self, &model, spec, what)?;
            if let Some(r) = report {
                reports.push((what.to_string(), r));
            }
            Ok(q)
        };
        let q_initial = end(&self.initial, "initial")?;
        let q_final = end(&self.final_, "final")?;
        let mut spec = MotionSpec::new(
            model.clone(),
            anthropometry.mass_kg,
            self.duration_s,
            self.time_step_s,
            self.control_points,
            q_initial,
            q_final,
        );
        if let Some(l) = &self.load {
            if !(l.mass_kg.is_finite() && l.mass_kg >= 0.0) {
                return invalid("the load's mass must be finite and non-negative");
            }
            let p = l.at.resolve(&model)?;
            spec.load = Some(HandLoad {
                joint: p.joint,
                point_in_joint: p.point_in_joint,
                mass_kg: l.mass_kg,
            });
        }
        for v in &self.via {
            let p = v.at.at.resolve(&model)?;
            spec.via.push(ViaPoint {
                time_s: v.time_s,
                joint: p.joint,
                point_in_joint: p.point_in_joint,
                target: v.at.target,
            });
        }
        (spec.torque_limits, spec.torque_limit_sources) = population_torque_limits(
            &model.dof_names,
            anthropometry.sex,
            anthropometry.mass_kg,
            anthropometry.stature_m,
        );
        for (name, l) in &self.torque_limits_nm {
            let i = model.dof_index(name)?;
            spec.torque_limit_sources[i] = "the scene".to_string();
            spec.torque_limits[i] = match *l {
                TorqueLimitSpec::Symmetric(v) => TorqueLimit::symmetric(v),
                TorqueLimitSpec::Range([lo, hi]) => TorqueLimit {
                    lower_nm: lo,
                    upper_nm: hi,
                },
            };
        }
        spec.torque_limit_sharpness = self.torque_limit_sharpness;
        if self.self_collision {
            let full = build_body(&anthropometry)?;
            let (spheres, pairs) = reduced_collision_set(&full, &model, &full.zero_posture())
                .map_err(|e| SceneError::Invalid(e.to_string()))?;
            spec.spheres = spheres;
            spec.collision_pairs = pairs;
        }
        spec.static_ends = self.static_ends;
        spec.objective = self.objective;
        if standing {
            spec.stance = Some(self.stance.unwrap_or_default());
            // The whole body has more pairs that come close late (arm against thigh, the
            // legs against each other): constrained from 30 cm at the start, the shipped
            // lift on both feet converges in one round (124 iterations) instead of a second
            // round after 20 cm (265), at a lower energy.
            spec.collision_activation_m = 0.3;
        }
        let mut problem =
            MotionProblem::new(spec).map_err(|e| SceneError::Invalid(e.to_string()))?;
        problem.derivatives = self.derivatives;
        let mut options = default_sqp_options();
        if let Some(m) = self.max_iterations {
            if m == 0 {
                return invalid("max_iterations must be at least 1");
            }
            options.max_iterations = m;
        }
        if let Some(t) = self.time_limit_s {
            if !(t.is_finite() && t > 0.0) {
                return invalid("time_limit_s must be positive");
            }
            options.time_budget_us = Some((t * 1e6).min(1e15) as u64);
        }
        Ok(CompiledMotion {
            problem,
            endpoint_reports: reports,
            options,
        })
    }
}

/// Which end of a motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionEnd {
    /// The posture at `t = 0`.
    Initial,
    /// The posture at `t = T`.
    Final,
}

/// An edit of a motion scene that keeps its problem's structure: a via point's target or an
/// end's hand target moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionEdit {
    /// Via point `index` (in the scene's `via`) to `target` (world, m).
    Via {
        /// Which via point.
        index: usize,
        /// Its new target.
        target: DVec3,
    },
    /// The hand target of an end (which must have one) to `target`; the end posture is
    /// predicted again.
    EndTarget {
        /// Which end.
        end: MotionEnd,
        /// Its new target.
        target: DVec3,
    },
}

/// A motion scene being edited and re-planned: the scene (kept equal to what is solved, so
/// that saving it and solving it cold gives the same motion), its model and a
/// [`MotionPlanner`] that re-plans warm from the last motion after each edit.
#[derive(Debug, Clone)]
pub struct MotionSession {
    scene: MotionScene,
    model: Model,
    planner: MotionPlanner,
    endpoint_reports: Vec<(String, SolveReport)>,
}

impl MotionSession {
    /// Compiles `scene` ([`MotionScene::compile`]); nothing is solved yet.
    pub fn new(scene: MotionScene) -> Result<MotionSession, SceneError> {
        let compiled = scene.compile()?;
        let model = scene.build_model()?;
        Ok(MotionSession {
            planner: MotionPlanner::new(compiled.problem, compiled.options),
            endpoint_reports: compiled.endpoint_reports,
            scene,
            model,
        })
    }

    /// The scene with its edits.
    pub fn scene(&self) -> &MotionScene {
        &self.scene
    }

    /// The planner (the problem, the last solution).
    pub fn planner(&self) -> &MotionPlanner {
        &self.planner
    }

    /// Reports of the end postures' posture predictions (the last for each end).
    pub fn endpoint_reports(&self) -> &[(String, SolveReport)] {
        &self.endpoint_reports
    }

    /// The targets an edit can move, with where they are now (world, m): every via point,
    /// and each end with a hand target.
    pub fn edit_targets(&self) -> Vec<(MotionEdit, DVec3)> {
        let mut out: Vec<(MotionEdit, DVec3)> = self
            .scene
            .via
            .iter()
            .enumerate()
            .map(|(index, v)| {
                let target = v.at.target;
                (MotionEdit::Via { index, target }, target)
            })
            .collect();
        for (end, spec) in [
            (MotionEnd::Initial, &self.scene.initial),
            (MotionEnd::Final, &self.scene.final_),
        ] {
            if let Some(h) = &spec.hand {
                let target = h.target;
                out.push((MotionEdit::EndTarget { end, target }, target));
            }
        }
        out
    }

    /// Applies `edit` to the scene and the problem (an end target's posture is predicted
    /// again, as the compile does). The next [`MotionSession::solve`] re-plans warm.
    ///
    /// Errors (nothing changes then): no such via point, an end without a hand target, a
    /// non-finite target, an end target that posture prediction cannot reach.
    pub fn apply(&mut self, edit: MotionEdit) -> Result<(), SceneError> {
        match edit {
            MotionEdit::Via { index, target } => {
                if index >= self.scene.via.len() {
                    return invalid(format!(
                        "no via point {index} (the scene has {})",
                        self.scene.via.len()
                    ));
                }
                self.planner
                    .set_via_target(index, target)
                    .map_err(|e| SceneError::Invalid(e.to_string()))?;
                self.scene.via[index].at.target = target;
            }
            MotionEdit::EndTarget { end, target } => {
                let (spec, what) = match end {
                    MotionEnd::Initial => (&self.scene.initial, "initial"),
                    MotionEnd::Final => (&self.scene.final_, "final"),
                };
                let Some(hand) = &spec.hand else {
                    return invalid(format!("the {what} posture has no hand target"));
                };
                let mut edited = spec.clone();
                edited.hand = Some(HandTarget {
                    at: hand.at.clone(),
                    target,
                });
                let (q, report) = scene_end_posture(&self.scene, &self.model, &edited, what)?;
                let p = self.planner.problem().spec();
                let (qi, qf) = match end {
                    MotionEnd::Initial => (q, p.q_final.clone()),
                    MotionEnd::Final => (p.q_initial.clone(), q),
                };
                self.planner
                    .set_end_postures(&qi, &qf)
                    .map_err(|e| SceneError::Invalid(e.to_string()))?;
                match end {
                    MotionEnd::Initial => self.scene.initial = edited,
                    MotionEnd::Final => self.scene.final_ = edited,
                }
                if let Some(r) = report {
                    self.endpoint_reports.retain(|(w, _)| w != what);
                    self.endpoint_reports.push((what.to_string(), r));
                }
            }
        }
        Ok(())
    }

    /// Solves the motion: cold the first time, then warm from the last motion
    /// ([`MotionPlanner::solve`]).
    pub fn solve(
        &mut self,
        progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
    ) -> Result<MotionSolution, MotionError> {
        self.planner.solve(progress)
    }
}
