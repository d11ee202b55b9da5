//! What the viewer shows and edits, independent of any window or GPU: the model, its posture,
//! the skinned avatar, the hot points and their targets, the look-at target, the props and
//! obstacles, and the posture solver's settings.
//!
//! The one place where "targets changed -> new posture" happens is [`Session::solve_posture`].
//! By default it runs the founding paper's "advanced IK": an [`optim::ik::IkSession`] whose
//! constraints are the pinned hot points (a pinned foot also keeps the ball of the foot on the
//! floor), warm-started from the last frame and time-boxed to [`AppSettings::frame_budget_us`],
//! so the UI never waits on it and the posture is always the best one found so far. The
//! standard damped-least-squares IK ([`crate::standard_ik`]) stays selectable for comparison.

use std::sync::Arc;
use std::time::Instant;

use glam::{Affine3A, DVec3, Vec3};
use optim::geometry::{Obstacle, signed_distance};
use optim::ik::IkSession;
use optim::posture::{
    Balance, MeasureValues, MeasureWeights, PlaneSide, PointRef, PostureConstraint, PostureOptions,
    PostureProblem,
};
use optim::scene::{BodySpec, LoadSpec, OrientationSpec, PlaneSpec, PointSpec, TargetSpec};
use optim::sqp::{SqpOptions, SqpStatus};
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::{PointLoad, static_torques};
use skeleton::support::{MAX_SUPPORTS, Support as BodySupport, supported_static_torques};
use skeleton::{Data, Model, Preset};

use crate::avatar::{AvatarMesh, build_avatar};
use crate::camera::OrbitCamera;
use crate::error::StageError;
use crate::joint_groups::JointGroups;
use crate::scene::{AppSettings, BoxProp, DisplayOptions, Scene, SolverKind};
use crate::skinning::{skin_mesh, skinning_transforms};
use crate::standard_ik::{IkOptions, IkStatus, IkTarget, StandardIk};

/// A hot point the viewer offers as a handle: a body point name, a label, and for a foot the
/// point that a pinned foot keeps on the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HotPointSpec {
    /// Body point name in the model.
    pub point: &'static str,
    /// Label shown in the UI.
    pub label: &'static str,
    /// For a foot: the ball of the foot, which stays on the floor while the foot is pinned
    /// (with [`AppSettings::feet_flat`]).
    pub floor_point: Option<&'static str>,
}

const fn hot(point: &'static str, label: &'static str) -> HotPointSpec {
    HotPointSpec {
        point,
        label,
        floor_point: None,
    }
}

/// The default hot points: hands, feet (at the heels), head, elbows, knees and pelvis.
pub const HOT_POINTS: [HotPointSpec; 10] = [
    hot("r_palm", "right hand"),
    hot("l_palm", "left hand"),
    HotPointSpec {
        point: "r_heel",
        label: "right foot",
        floor_point: Some("r_ball"),
    },
    HotPointSpec {
        point: "l_heel",
        label: "left foot",
        floor_point: Some("l_ball"),
    },
    hot("head_top", "head"),
    hot("r_elbow", "right elbow"),
    hot("l_elbow", "left elbow"),
    hot("r_knee", "right knee"),
    hot("l_knee", "left knee"),
    hot("pelvis", "pelvis"),
];

/// The point a pinned foot keeps on the floor, and where it sits relative to the foot's
/// target (world, m), fixed when the foot is pinned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorContact {
    /// The ball of the foot.
    pub at: PointRef,
    /// Its position minus the foot's target when the foot was pinned.
    pub offset: DVec3,
}

/// A handle on a body point, with the target the solver pulls it to while pinned.
#[derive(Debug, Clone, PartialEq)]
pub struct HotPoint {
    /// The body point.
    pub at: PointRef,
    /// How a scene names it: a body point name, or a segment and an offset.
    pub spec: PointSpec,
    /// Body point name (or `segment+[x, y, z]`).
    pub name: String,
    /// Label shown in the UI.
    pub label: String,
    /// Whether the solver holds this point at [`HotPoint::target`] (a constraint); free hot
    /// points are no constraints.
    pub pinned: bool,
    /// Target position (world, m).
    pub target: DVec3,
    /// For a foot: the point kept on the floor while pinned.
    pub floor: Option<FloorContact>,
    /// How far the target stays from obstacles (m): the clearance the collision spheres of the
    /// point's segment need ([`Session::solve_posture`] moves targets out of obstacles by it).
    pub clearance_m: f64,
}

/// The clearance of a body point: the largest `radius + distance to the point` over the
/// collision spheres of its segment (0 without spheres).
pub(crate) fn clearance(model: &Model, at: &PointRef) -> f64 {
    model
        .spheres
        .iter()
        .filter(|s| s.joint == at.joint)
        .map(|s| s.radius_m + (s.center_in_joint - at.point_in_joint).length())
        .fold(0.0, f64::max)
}

/// The end effectors the presets make constraints (the other hot points become free).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EffectorPreset {
    /// The right hand, feet pinned.
    OneArm,
    /// Both hands, feet pinned.
    TwoArms,
    /// Both hands, the head and both feet.
    ArmsHeadLegs,
}

impl EffectorPreset {
    /// Every preset, in the order the UI lists them.
    pub const ALL: [EffectorPreset; 3] = [
        EffectorPreset::OneArm,
        EffectorPreset::TwoArms,
        EffectorPreset::ArmsHeadLegs,
    ];

    /// Button label.
    pub fn label(self) -> &'static str {
        match self {
            EffectorPreset::OneArm => "One arm",
            EffectorPreset::TwoArms => "Two arms",
            EffectorPreset::ArmsHeadLegs => "Arms, head, legs",
        }
    }

    /// The body points it pins.
    pub fn points(self) -> &'static [&'static str] {
        match self {
            EffectorPreset::OneArm => &["r_palm", "r_heel", "l_heel"],
            EffectorPreset::TwoArms => &["r_palm", "l_palm", "r_heel", "l_heel"],
            EffectorPreset::ArmsHeadLegs => &["r_palm", "l_palm", "head_top", "r_heel", "l_heel"],
        }
    }
}

/// Settings of the posture solvers, edited in the side panel.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    /// Which solver runs, feet, environment collision and the frame budget.
    pub app: AppSettings,
    /// Weights of the performance measures (advanced IK). The vision weight applies while
    /// [`SolverSettings::vision`] is on.
    pub weights: MeasureWeights,
    /// The vision objective: look at [`SolverSettings::look_at`].
    pub vision: bool,
    /// The look-at target (world, m).
    pub look_at: DVec3,
    /// Joint ranges, self-collision and collision margins (advanced IK).
    pub options: PostureOptions,
    /// The standard IK's options.
    pub standard: IkOptions,
}

/// The most a frame's budget grows to when frames make no progress (us).
pub const MAX_FRAME_BUDGET_US: u64 = 100_000;

/// The default look-at target: the middle of the default table top.
pub const DEFAULT_LOOK_AT: DVec3 = DVec3::new(0.6, 0.0, 0.75);

/// How the last solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Optimal (advanced) or every target met (standard).
    Converged,
    /// The frame's budget ran out first; later frames go on from the best posture so far.
    Working,
    /// The targets cannot all be met; the posture is the closest one.
    Unreachable,
    /// Numerical trouble; the posture is the best one so far.
    Failed,
    /// Nothing to solve for (standard IK without pinned points).
    NoTargets,
}

impl SolveStatus {
    /// Whether solving more frames with the same targets can still change the posture.
    pub fn finished(self) -> bool {
        !matches!(self, SolveStatus::Working)
    }

    /// Shown in the UI.
    pub fn label(self) -> &'static str {
        match self {
            SolveStatus::Converged => "converged",
            SolveStatus::Working => "working (frame budget used)",
            SolveStatus::Unreachable => "unreachable: closest posture",
            SolveStatus::Failed => "numerical failure: best so far",
            SolveStatus::NoTargets => "no pinned points",
        }
    }
}

/// The residual of one constraint after a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual {
    /// What it constrains ("right hand", "left foot on the floor", a scene plane).
    pub label: String,
    /// Hot point it belongs to, if any.
    pub hot_point: Option<usize>,
    /// Distance from the target or plane (m), or angle from the direction (rad) for a scene
    /// orientation.
    pub value: f64,
}

/// The outcome of one frame's solve.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveSummary {
    /// The solver that ran.
    pub solver: SolverKind,
    /// How it ended.
    pub status: SolveStatus,
    /// Iterations (SQP major iterations, or damped-least-squares steps).
    pub iterations: usize,
    /// Wall time of the frame's solve (s).
    pub secs: f64,
    /// Objective value (advanced IK; NaN for the standard IK).
    pub objective: f64,
    /// Largest violation of any constraint, collisions included (advanced), or largest
    /// target distance (standard), in m (m^2 for sphere pairs).
    pub max_violation: f64,
    /// Residual of each constraint of the pinned points and of the scene.
    pub residuals: Vec<Residual>,
}

impl SolveSummary {
    /// The largest residual of a pinned point's target (m).
    pub fn max_target_residual_m(&self) -> f64 {
        self.residuals
            .iter()
            .filter(|r| r.hot_point.is_some())
            .map(|r| r.value)
            .fold(0.0, f64::max)
    }
}

/// What one constraint of the advanced IK's problem stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    /// Hot point `i` at its target.
    Target(usize),
    /// The floor point of hot point `i` at its height.
    FloorHeight(usize),
    /// The floor point of hot point `i` on the vertical plane through the heel-to-ball line
    /// (no turning about the heel).
    FloorSide(usize),
    /// Constraint `k` of the scene's planes and orientations.
    Scene(usize),
    /// Balance row `k` of [`BALANCE_ROWS`].
    Balance(usize),
}

/// The balance rows ([`AppSettings::balance`]): body point, direction in the support frame
/// (forward along the feet, left, or their opposites) and what the bound is.
#[derive(Debug, Clone, Copy)]
enum Bound {
    /// Not behind the heels (forward coordinate >= 0).
    Heels,
    /// Not in front of the balls of the feet.
    Balls,
    /// Not right of the right foot.
    Right,
    /// Not left of the left foot.
    Left,
    /// The upper back: not behind the heels by more than standing, plus a margin.
    Back,
}

const BALANCE_ROWS: [(&str, Bound, &str); 7] = [
    (
        "pelvis",
        Bound::Heels,
        "balance: pelvis not behind the heels",
    ),
    (
        "pelvis",
        Bound::Balls,
        "balance: pelvis not past the balls of the feet",
    ),
    (
        "pelvis",
        Bound::Right,
        "balance: pelvis not right of the feet",
    ),
    (
        "pelvis",
        Bound::Left,
        "balance: pelvis not left of the feet",
    ),
    ("c7", Bound::Back, "balance: upper back not leaning back"),
    (
        "c7",
        Bound::Right,
        "balance: upper back not right of the feet",
    ),
    (
        "c7",
        Bound::Left,
        "balance: upper back not left of the feet",
    ),
];

/// The rows of [`BALANCE_ROWS`] kept beside the centre-of-pressure rows: the upper back
/// (`c7`) not leaning back beyond standing and not beside the feet. The centre of pressure
/// bounds only the weighted mean of the body and the loads; since the root DOF cost nothing,
/// the optimum would otherwise lean the trunk back or sideways with the hips shifted the other
/// way at equal balance (a hand dragged up and to the right leant the head 18 cm to the left,
/// beside the left foot).
const UPPER_BACK_ROWS: [usize; 3] = [4, 5, 6];

/// How far the upper back may lean back beyond standing (m).
const BACK_MARGIN_M: f64 = 0.03;

/// The support of the pinned feet: the heels' midpoint, the horizontal forward and left unit
/// directions, the half width between the heels and the distance to the balls of the feet.
#[derive(Debug, Clone, Copy)]
struct Support {
    origin: DVec3,
    forward: DVec3,
    left: DVec3,
    half_width: f64,
    length: f64,
}

/// Everything that, when it changes, rebuilds the advanced IK's problem.
#[derive(Debug, Clone, PartialEq)]
struct StructureKey {
    slots: Vec<Slot>,
    weights: MeasureWeights,
    vision: bool,
    options: PostureOptions,
    obstacles: Vec<Obstacle>,
    frozen: Vec<bool>,
    frozen_values: Vec<f64>,
    /// Edges of the balance's support polygon (0: no centre-of-pressure rows).
    balance_edges: usize,
}

/// The advanced IK's per-frame state.
#[derive(Debug)]
struct Advanced {
    session: IkSession,
    key: StructureKey,
    /// The posture the session last produced or was given.
    synced_q: Vec<f64>,
}

/// Constraints and loads of a scene that are not hot points, kept for solving and saving.
#[derive(Debug, Clone, Default)]
struct SceneExtras {
    planes: Vec<PlaneSpec>,
    orientations: Vec<OrientationSpec>,
    loads: Vec<LoadSpec>,
    /// The planes and orientations compiled onto the model, with labels.
    constraints: Vec<(String, PostureConstraint)>,
    /// The blocks the app keeps unread ([`Scene::kept`]).
    kept: serde_json::Map<String, serde_json::Value>,
    /// The scene's grasp study (`mannequin grasp`), kept for saving.
    grasp: Option<optim::grasp::GraspStudy>,
    /// The scene's `"balance"` key of the CLI's solve, kept for saving (the app's own switch
    /// is [`AppSettings::balance`]).
    balance: Option<bool>,
}

/// What one undo step restores ([`Session::snapshot`], [`Session::restore`]): the posture, the
/// hot points with their pins and targets, the solver settings (look-at, vision, weights,
/// toggles) and the frozen DOF. The body itself is not part of it: a new body starts a new
/// history.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseState {
    q: Vec<f64>,
    hot_points: Vec<HotPoint>,
    settings: SolverSettings,
    frozen: Vec<bool>,
    frozen_values: Vec<f64>,
}

impl PoseState {
    /// The posture of this state.
    pub fn q(&self) -> &[f64] {
        &self.q
    }
}

/// The posed avatar and its surroundings.
#[derive(Debug)]
pub struct Session {
    /// The body the model was built from.
    pub body: BodySpec,
    /// The human model (immutable; a new body builds a new one).
    pub model: Arc<Model>,
    /// Kinematics buffers; `data.world_from_joint` is the forward kinematics of `q`.
    pub data: Data,
    /// The posture (length `nv`).
    pub q: Vec<f64>,
    /// The avatar surface in its bind pose.
    pub avatar: AvatarMesh,
    /// Skinned vertex positions for `q` (world, m).
    pub skinned_positions: Vec<Vec3>,
    /// Skinned unit normals for `q`.
    pub skinned_normals: Vec<Vec3>,
    /// Hot points (handles).
    pub hot_points: Vec<HotPoint>,
    /// Environment boxes (drawn; obstacles with environment collision on).
    pub props: Vec<BoxProp>,
    /// Obstacles of the scene (drawn; obstacles with environment collision on).
    pub obstacles: Vec<Obstacle>,
    /// DOF held fixed by both solvers (the fingers by default).
    pub frozen: Vec<bool>,
    /// Values the frozen DOF are held at.
    pub frozen_values: Vec<f64>,
    /// Solver settings.
    pub settings: SolverSettings,
    /// The latest solve, if any.
    pub last_solve: Option<SolveSummary>,
    /// Every performance measure at `q` (whatever the weights; acuity of the look-at target
    /// even with vision off).
    pub measures: MeasureValues,
    /// DOF outside their joint range at `q`.
    pub out_of_range: Vec<usize>,
    /// The scene's external loads (a mass held in a hand, a push), for the static torques.
    pub loads: Vec<PointLoad>,
    /// Static joint torques at `q` per DOF (N m): gravity, the loads and the joint stiffness
    /// (`skeleton::rnea::static_torques`).
    pub torques: Vec<f64>,
    /// The model's DOF grouped by anatomical joint (for the torque overlay).
    pub joint_groups: JointGroups,
    /// Torque magnitude per joint of [`Session::joint_groups`] at `q` (N m).
    pub joint_torques: Vec<f64>,
    /// Muscle activations of the posture (while the muscle overlay is shown).
    pub muscles: Option<crate::muscle_overlay::MuscleOverlay>,
    /// Ergonomic assessment of `q` under the loads (RULA, L4/L5, strength), when the model
    /// has the joints it reads (the full body).
    pub assessment: Option<ergonomics::Assessment>,
    /// The scene's NIOSH lift evaluated on `q` (its `"posture"` ends measured on it), or why
    /// it could not be; `None` without a `lift` block.
    pub lift: Option<Result<ergonomics::niosh::LiftOutput, String>>,
    /// The scene's `lift` block.
    lift_spec: Option<ergonomics::niosh::LiftSpec>,
    assessor: Option<ergonomics::Assessor>,
    extras: SceneExtras,
    /// Balance points (pelvis, c7) and the c7's forward offset from the heels standing.
    balance_points: Option<(PointRef, PointRef, f64)>,
    advanced: Option<Advanced>,
    /// The frame budget is doubled this many times (see [`Session::solve_posture`]).
    budget_doublings: u32,
    standard: StandardIk,
    targets: Vec<IkTarget>,
    measure_problem: PostureProblem,
    grad: Vec<f64>,
    skin_transforms: Vec<Affine3A>,
}

fn invalid(e: impl std::fmt::Display) -> StageError {
    StageError::InvalidScene(e.to_string())
}

fn point_label(spec: &PointSpec) -> String {
    match (&spec.point, &spec.segment) {
        (Some(p), _) => p.clone(),
        (None, Some(s)) => {
            let o = spec.offset.unwrap_or(DVec3::ZERO);
            format!("{s}+[{:.3}, {:.3}, {:.3}]", o.x, o.y, o.z)
        }
        (None, None) => "?".into(),
    }
}

impl Session {
    /// A standing avatar of `preset` in its neutral posture, with the default props.
    pub fn new(preset: Preset) -> Result<Session, StageError> {
        let mut s = Scene::default_scene();
        s.problem.anthropometry = BodySpec::Preset {
            preset: preset.name().to_owned(),
        };
        Session::from_scene(&s)
    }

    /// The world a scene describes: its targets become pinned hot points (points that are
    /// not among [`HOT_POINTS`] become new hot points), its planes and orientations fixed
    /// constraints, its obstacles and props the environment.
    ///
    /// Errors: an unknown preset, DOF, point or segment name, a non-finite value (see
    /// [`Scene::validate`] and [`optim::scene::Scene::compile`]).
    pub fn from_scene(scene: &Scene) -> Result<Session, StageError> {
        scene.validate()?;
        let assess_options = scene.assess_options()?;
        let lift_spec = scene.lift_spec()?;
        let p = &scene.problem;
        let model = Arc::new(p.build_model().map_err(invalid)?);
        let compiled = p.compile(model.clone()).map_err(invalid)?;
        let m = &*model;
        let q = compiled.q0.clone();
        let mut data = Data::new(m);
        forward_kinematics(m, &mut data, &q)?;
        let at_world =
            |r: &PointRef| data.world_from_joint[r.joint].transform_point3(r.point_in_joint);

        let mut hot_points = Vec::with_capacity(HOT_POINTS.len() + p.targets.len());
        for spec in HOT_POINTS {
            let at = PointRef::named(m, spec.point)?;
            let floor = match spec.floor_point {
                Some(f) => Some(FloorContact {
                    at: PointRef::named(m, f)?,
                    offset: DVec3::ZERO,
                }),
                None => None,
            };
            hot_points.push(HotPoint {
                at,
                spec: PointSpec {
                    point: Some(spec.point.to_owned()),
                    ..PointSpec::default()
                },
                name: spec.point.to_owned(),
                label: spec.label.to_owned(),
                pinned: false,
                target: at_world(&at),
                floor,
                clearance_m: clearance(m, &at),
            });
        }
        // Targets: the first constraints of the compiled problem, in the scene's order.
        for (k, t) in p.targets.iter().enumerate() {
            let Some(PostureConstraint::Target { point, target, .. }) =
                compiled.problem.constraints.get(k)
            else {
                return Err(invalid("a scene target did not compile to a target"));
            };
            let i = match hot_points.iter().position(|h| h.at == *point) {
                Some(i) => i,
                None => {
                    let name = point_label(&t.at);
                    hot_points.push(HotPoint {
                        at: *point,
                        spec: t.at.clone(),
                        label: name.replace('_', " "),
                        name,
                        pinned: false,
                        target: *target,
                        floor: None,
                        clearance_m: clearance(m, point),
                    });
                    hot_points.len() - 1
                }
            };
            hot_points[i].pinned = true;
            hot_points[i].target = *target;
        }
        let mut extras = SceneExtras {
            planes: p.planes.clone(),
            orientations: p.orientations.clone(),
            loads: p.loads.clone(),
            constraints: Vec::new(),
            kept: scene.kept.clone(),
            grasp: p.grasp.clone(),
            balance: p.balance,
        };
        let rest = &compiled.problem.constraints
            [p.targets.len().min(compiled.problem.constraints.len())..];
        for (k, c) in rest.iter().enumerate() {
            let label = if k < p.planes.len() {
                format!("plane: {}", point_label(&p.planes[k].at))
            } else {
                let o = &p.orientations[k - p.planes.len()];
                format!("orientation: {}", o.segment)
            };
            extras.constraints.push((label, c.clone()));
        }

        let n = m.nv();
        let mut frozen_values = q.clone();
        for i in 0..n {
            if compiled.problem.frozen[i] {
                frozen_values[i] = compiled.problem.frozen_values[i];
            }
        }
        let vision = p.look_at.is_some() && p.objectives.vision > 0.0;
        let mut weights = p.objectives.clone();
        if !vision {
            weights.vision = 1.0;
        }
        let settings = SolverSettings {
            app: scene.app,
            weights,
            vision,
            look_at: p.look_at.unwrap_or(DEFAULT_LOOK_AT),
            options: p.options.clone(),
            standard: IkOptions::default(),
        };
        let mut measure_problem = PostureProblem::new(model.clone());
        measure_problem.options.self_collision = false;
        measure_problem.weights = MeasureWeights {
            joint_displacement: 1.0,
            discomfort: 1.0,
            potential_energy: 1.0,
            vision: 1.0,
            head_tilt: 1.0,
        };
        let balance_points = {
            let mut d = Data::new(m);
            forward_kinematics(m, &mut d, &m.neutral)?;
            let at = |name: &str| -> Result<(PointRef, DVec3), StageError> {
                let r = PointRef::named(m, name)?;
                Ok((
                    r,
                    d.world_from_joint[r.joint].transform_point3(r.point_in_joint),
                ))
            };
            let (pelvis, _) = at("pelvis")?;
            let (c7, c7_x) = at("c7")?;
            let (_, rh) = at("r_heel")?;
            let (_, lh) = at("l_heel")?;
            Some((pelvis, c7, c7_x.x - 0.5 * (rh.x + lh.x)))
        };
        let avatar = build_avatar(m)?;
        let mut w = Session {
            balance_points,
            body: p.anthropometry.clone(),
            standard: StandardIk::new(m),
            data,
            q,
            avatar,
            skinned_positions: Vec::new(),
            skinned_normals: Vec::new(),
            hot_points,
            props: scene.props.clone(),
            obstacles: p.obstacles.clone(),
            frozen: compiled.problem.frozen.clone(),
            frozen_values,
            settings,
            last_solve: None,
            measures: MeasureValues::default(),
            out_of_range: Vec::new(),
            loads: compiled.point_loads(),
            torques: vec![0.0; n],
            joint_groups: JointGroups::new(m),
            joint_torques: Vec::new(),
            muscles: None,
            assessment: None,
            lift: None,
            lift_spec,
            assessor: ergonomics::Assessor::new(m, assess_options).ok(),
            extras,
            advanced: None,
            budget_doublings: 0,
            targets: Vec::with_capacity(2 * HOT_POINTS.len()),
            measure_problem,
            grad: vec![0.0; n],
            skin_transforms: Vec::new(),
            model,
        };
        w.update_kinematics()?;
        for i in 0..w.hot_points.len() {
            w.refresh_floor_offset(i);
        }
        Ok(w)
    }

    /// The scene of this world: body, posture, pinned hot points as targets, the scene's
    /// planes, orientations and loads, look-at, weights, options, frozen DOF, obstacles and
    /// props, with the given camera and display layers.
    pub fn to_scene(&self, camera: Option<OrbitCamera>, display: DisplayOptions) -> Scene {
        let m = &*self.model;
        let initial_posture = (0..m.nv())
            .filter(|&i| (self.q[i] - m.neutral[i]).abs() > 1e-12)
            .map(|i| (m.dof_names[i].clone(), self.q[i]))
            .collect();
        let targets = self
            .hot_points
            .iter()
            .filter(|h| h.pinned)
            .map(|h| TargetSpec {
                at: h.spec.clone(),
                target: Some(h.target),
                pin: false,
            })
            .collect();
        let mut weights = self.settings.weights.clone();
        if !self.settings.vision {
            weights.vision = 0.0;
        }
        let mut frozen = Vec::new();
        let finger = |i: usize| optim::scene::dof_in_group(m, i, "hands");
        let hands = (0..m.nv()).filter(|&i| finger(i)).all(|i| self.frozen[i]);
        if hands {
            frozen.push("hands".to_owned());
        }
        for i in 0..m.nv() {
            if self.frozen[i] && !(hands && finger(i)) {
                frozen.push(m.dof_names[i].clone());
            }
        }
        Scene {
            problem: optim::scene::Scene {
                anthropometry: self.body.clone(),
                initial_posture,
                targets,
                planes: self.extras.planes.clone(),
                orientations: self.extras.orientations.clone(),
                look_at: Some(self.settings.look_at),
                objectives: weights,
                options: self.settings.options.clone(),
                frozen,
                obstacles: self.obstacles.clone(),
                loads: self.extras.loads.clone(),
                grasp: self.extras.grasp.clone(),
                balance: self.extras.balance,
            },
            camera,
            props: self.props.clone(),
            display,
            app: self.settings.app,
            kept: self.extras.kept.clone(),
        }
    }

    /// The preset the body is, if it is one.
    pub fn preset(&self) -> Option<Preset> {
        match &self.body {
            BodySpec::Preset { preset } => Preset::from_name(preset).ok(),
            BodySpec::Custom { .. } => None,
        }
    }

    /// Rebuilds the model and avatar for another body, keeping the posture (by DOF name),
    /// the settings and which points are pinned; targets move to where the points now are.
    pub fn set_body(&mut self, body: BodySpec) -> Result<(), StageError> {
        let mut scene = self.to_scene(None, DisplayOptions::default());
        scene.problem.anthropometry = body;
        let mut w = Session::from_scene(&scene)?;
        w.settings = self.settings.clone();
        // Frozen DOF keep their values by name.
        w.frozen_values.clone_from(&w.q);
        w.pin_targets_here();
        *self = w;
        Ok(())
    }

    /// [`Session::set_body`] for a preset.
    pub fn set_preset(&mut self, preset: Preset) -> Result<(), StageError> {
        self.set_body(BodySpec::Preset {
            preset: preset.name().to_owned(),
        })
    }

    /// Shows one frame of a motion of a reduced model (e.g. the 21-DOF upper body): its DOF
    /// by name at `q_motion`, every other DOF at zero (where the reduction locks them); the
    /// overlay shows the motion's torques `tau_motion` on its DOF and the static torques on
    /// the others. Targets move to the new point positions so the solver does not pull the
    /// body back. Names the model lacks are skipped.
    pub fn show_motion_frame(
        &mut self,
        names: &[String],
        q_motion: &[f64],
        tau_motion: &[f64],
    ) -> Result<(), StageError> {
        self.q.iter_mut().for_each(|v| *v = 0.0);
        let mut found = Vec::with_capacity(names.len());
        for (k, name) in names.iter().enumerate() {
            if let (Ok(i), Some(&v)) = (self.model.dof_index(name), q_motion.get(k))
                && v.is_finite()
            {
                self.q[i] = v;
                found.push((i, k));
            }
        }
        self.update_kinematics()?;
        for (i, k) in found {
            if let Some(&t) = tau_motion.get(k) {
                self.torques[i] = t;
            }
        }
        self.joint_groups
            .magnitudes(&self.torques, &mut self.joint_torques);
        self.pin_targets_here();
        self.last_solve = None;
        Ok(())
    }

    /// Shows or hides the muscle overlay: the muscle sets are attached on first use and their
    /// activations follow every posture while shown.
    pub fn set_muscles_shown(&mut self, shown: bool) {
        match (shown, self.muscles.is_some()) {
            (true, false) => {
                self.muscles = crate::muscle_overlay::MuscleOverlay::new(&self.model);
                if let Some(m) = &mut self.muscles {
                    m.update(&self.model, &self.q, &self.torques);
                }
            }
            (false, true) => self.muscles = None,
            _ => {}
        }
    }

    /// The scene's grasp study (`"grasp"` block), if any.
    pub fn grasp_study(&self) -> Option<&optim::grasp::GraspStudy> {
        self.extras.grasp.as_ref()
    }

    /// The state an undo step returns to.
    pub fn snapshot(&self) -> PoseState {
        PoseState {
            q: self.q.clone(),
            hot_points: self.hot_points.clone(),
            settings: self.settings.clone(),
            frozen: self.frozen.clone(),
            frozen_values: self.frozen_values.clone(),
        }
    }

    /// Goes back to `state` (posture, hot points, settings, frozen DOF) as it was, without
    /// solving. A state of another body (other DOF count or hot points on joints this model
    /// lacks) is refused and the world is unchanged.
    pub fn restore(&mut self, state: &PoseState) -> Result<(), StageError> {
        let n = self.model.nv();
        if state.q.len() != n
            || state.frozen.len() != n
            || state.frozen_values.len() != n
            || state.hot_points.iter().any(|h| h.at.joint >= n)
        {
            return Err(StageError::InvalidScene(
                "the undo step belongs to another body".into(),
            ));
        }
        self.q.clone_from(&state.q);
        self.hot_points.clone_from(&state.hot_points);
        self.settings = state.settings.clone();
        self.frozen.clone_from(&state.frozen);
        self.frozen_values.clone_from(&state.frozen_values);
        self.last_solve = None;
        self.update_kinematics()
    }

    /// Forward kinematics, skinning and the measures for the current `q`.
    pub fn update_kinematics(&mut self) -> Result<(), StageError> {
        forward_kinematics(&self.model, &mut self.data, &self.q)?;
        // The body stands on its pinned feet (heel and ball of each): their contact forces
        // take the floating base's wrench, so the legs carry the body ([`skeleton::support`]).
        let mut supports = [BodySupport {
            joint: 0,
            point_in_joint: DVec3::ZERO,
        }; MAX_SUPPORTS];
        let mut n = 0;
        for h in self.hot_points.iter().filter(|h| h.pinned) {
            if let Some(f) = h.floor
                && n + 2 <= MAX_SUPPORTS
            {
                for at in [h.at, f.at] {
                    supports[n] = BodySupport {
                        joint: at.joint,
                        point_in_joint: at.point_in_joint,
                    };
                    n += 1;
                }
            }
        }
        let mut forces = [DVec3::ZERO; MAX_SUPPORTS];
        if supported_static_torques(
            &self.model,
            &mut self.data,
            &self.q,
            &self.loads,
            &supports[..n],
            &mut forces,
            &mut self.torques,
        )
        .is_err()
        {
            // Supports that cannot hold the body (degenerate): the floating-base torques.
            static_torques(
                &self.model,
                &mut self.data,
                &self.q,
                &self.loads,
                &mut self.torques,
            )?;
        }
        self.joint_groups
            .magnitudes(&self.torques, &mut self.joint_torques);
        if let Some(m) = &mut self.muscles {
            m.update(&self.model, &self.q, &self.torques);
        }
        if let Some(a) = &mut self.assessor {
            a.set_supports(&supports[..n]);
            match a.assess(&self.model, &self.q, &self.loads) {
                Ok(r) => match &mut self.assessment {
                    Some(dst) => dst.clone_from(r),
                    None => self.assessment = Some(r.clone()),
                },
                Err(_) => self.assessment = None,
            }
        }
        if let Some(spec) = &self.lift_spec {
            self.lift = Some(
                ergonomics::niosh::lift_point_of_posture(&self.model, &self.data)
                    .and_then(|here| spec.evaluate(here))
                    .map_err(|e| e.to_string()),
            );
        }
        self.skin();
        self.evaluate_measures();
        Ok(())
    }

    fn evaluate_measures(&mut self) {
        let p = &mut self.measure_problem;
        p.look_at = Some(self.settings.look_at);
        let mut f = 0.0;
        if p.prepare(&self.q).is_ok()
            && p.evaluate(
                &self.q,
                false,
                &mut f,
                &mut self.grad,
                &mut [],
                &mut [],
                &mut [],
                &mut [],
            )
            .is_ok()
        {
            self.measures = p.measures;
        }
        let m = &*self.model;
        self.out_of_range.clear();
        self.out_of_range.extend(
            (0..m.nv()).filter(|&i| self.q[i] < m.lower[i] - 1e-6 || self.q[i] > m.upper[i] + 1e-6),
        );
    }

    fn skin(&mut self) {
        skinning_transforms(
            &self.model,
            &self.data,
            &self.avatar,
            &mut self.skin_transforms,
        );
        skin_mesh(
            &self.avatar,
            &self.skin_transforms,
            &mut self.skinned_positions,
            &mut self.skinned_normals,
        );
    }

    fn point_position(&self, p: &PointRef) -> DVec3 {
        self.data
            .world_from_joint
            .get(p.joint)
            .map(|t| t.transform_point3(p.point_in_joint))
            .unwrap_or(DVec3::ZERO)
    }

    /// World position of hot point `i` for the current posture.
    pub fn hot_point_position(&self, i: usize) -> DVec3 {
        self.hot_points
            .get(i)
            .map(|h| self.point_position(&h.at))
            .unwrap_or(DVec3::ZERO)
    }

    /// Index of the hot point on the named body point.
    pub fn hot_point_index(&self, name: &str) -> Option<usize> {
        self.hot_points.iter().position(|h| h.name == name)
    }

    /// Largest distance of a pinned point from its target (m; 0 when none is pinned).
    pub fn max_target_distance(&self) -> f64 {
        (0..self.hot_points.len())
            .filter(|&i| self.hot_points[i].pinned)
            .map(|i| (self.hot_point_position(i) - self.hot_points[i].target).length())
            .fold(0.0, f64::max)
    }

    /// Whether the posture is not yet solved for: a pinned point is off its target, or the
    /// scene has planes or orientations.
    pub fn needs_solve(&self) -> bool {
        self.max_target_distance() > 1e-4 || !self.extras.constraints.is_empty()
    }

    /// The point between the eyes (world, m).
    pub fn eyes_position(&self) -> Option<DVec3> {
        let i = self.model.point_index("eyes").ok()?;
        let p = &self.model.points[i];
        Some(self.data.world_from_joint[p.joint].transform_point3(p.point_in_joint))
    }

    fn refresh_floor_offset(&mut self, i: usize) {
        let Some(f) = self.hot_points[i].floor else {
            return;
        };
        let ball = self.point_position(&f.at);
        let h = &mut self.hot_points[i];
        if let Some(fl) = &mut h.floor {
            fl.offset = ball - h.target;
        }
    }

    /// Pins hot point `i` where it is now (or frees it). A pinned foot keeps its ball on the
    /// floor where it is now.
    pub fn set_pinned(&mut self, i: usize, pinned: bool) {
        if i >= self.hot_points.len() {
            return;
        }
        let p = self.hot_point_position(i);
        let h = &mut self.hot_points[i];
        h.pinned = pinned;
        h.target = p;
        self.refresh_floor_offset(i);
    }

    /// Moves every target to where its point is now (after a slider edit or a reset).
    pub fn pin_targets_here(&mut self) {
        for i in 0..self.hot_points.len() {
            let p = self.hot_point_position(i);
            self.hot_points[i].target = p;
            self.refresh_floor_offset(i);
        }
    }

    /// Pins exactly the preset's end effectors where they are now; the other hot points
    /// become free (no constraints).
    pub fn apply_effector_preset(&mut self, preset: EffectorPreset) {
        for i in 0..self.hot_points.len() {
            let pin = preset.points().contains(&self.hot_points[i].name.as_str());
            self.set_pinned(i, pin);
        }
    }

    /// Whether every finger DOF is frozen.
    pub fn hands_frozen(&self) -> bool {
        let m = &*self.model;
        (0..m.nv())
            .filter(|&i| optim::scene::dof_in_group(m, i, "hands"))
            .all(|i| self.frozen[i])
    }

    /// Freezes (at their current values) or frees every finger DOF.
    pub fn set_hands_frozen(&mut self, frozen: bool) {
        for i in 0..self.model.nv() {
            if optim::scene::dof_in_group(&self.model, i, "hands") {
                self.frozen[i] = frozen;
                self.frozen_values[i] = self.q[i];
            }
        }
    }

    /// Neutral posture, targets moved to the new point positions.
    pub fn reset_posture(&mut self) -> Result<(), StageError> {
        self.q.clone_from(&self.model.neutral);
        self.frozen_values.clone_from(&self.model.neutral);
        self.update_kinematics()?;
        self.pin_targets_here();
        self.last_solve = None;
        Ok(())
    }

    /// Sets one DOF (clamped to its range), updates the kinematics and moves the targets to
    /// the new point positions so the solver does not pull the joint back.
    pub fn set_dof(&mut self, dof: usize, value: f64) -> Result<(), StageError> {
        if dof < self.q.len() && value.is_finite() {
            self.q[dof] = value.clamp(self.model.lower[dof], self.model.upper[dof]);
            self.frozen_values[dof] = self.q[dof];
            self.update_kinematics()?;
            self.pin_targets_here();
        }
        Ok(())
    }

    /// The obstacles the advanced IK avoids: with environment collision on, the scene's
    /// obstacles and every prop as a box.
    pub fn solver_obstacles(&self) -> Vec<Obstacle> {
        if !self.settings.app.environment_collision {
            return Vec::new();
        }
        let mut v = self.obstacles.clone();
        v.extend(self.props.iter().map(BoxProp::obstacle));
        v
    }

    fn slots(&self) -> Vec<Slot> {
        let mut slots =
            Vec::with_capacity(3 * self.hot_points.len() + self.extras.constraints.len());
        for (i, h) in self.hot_points.iter().enumerate() {
            if !h.pinned {
                continue;
            }
            slots.push(Slot::Target(i));
            if let (true, Some(f)) = (self.settings.app.feet_flat, h.floor) {
                slots.push(Slot::FloorHeight(i));
                if f.offset.truncate().length() > 1e-3 {
                    slots.push(Slot::FloorSide(i));
                }
            }
        }
        slots.extend((0..self.extras.constraints.len()).map(Slot::Scene));
        if self.settings.app.balance && self.balance_points.is_some() && self.support().is_some() {
            if self.support_balance().is_some() {
                // Both feet pinned: the centre-of-pressure rows hold the balance
                // ([`Session::support_balance`]); the upper back's lean rows stay planes.
                slots.extend(UPPER_BACK_ROWS.map(Slot::Balance));
            } else {
                slots.extend((0..BALANCE_ROWS.len()).map(Slot::Balance));
            }
        }
        slots
    }

    /// The static balance of the advanced IK when [`AppSettings::balance`] is on and the
    /// pinned feet span an area: the centre of pressure of the body weight and the scene's
    /// loads inside the hull of the pinned heels and balls of the feet (where they are at
    /// `q`; the pins and the feet-flat planes hold them),
    /// shrunk by [`optim::posture::BALANCE_MARGIN_M`]. `None` otherwise (one foot pinned: the
    /// plane rows of [`BALANCE_ROWS`] approximate it).
    fn support_balance(&self) -> Option<Balance> {
        if !self.settings.app.balance {
            return None;
        }
        let mut points = Vec::with_capacity(4);
        for h in self.hot_points.iter().filter(|h| h.pinned) {
            if let Some(f) = h.floor {
                points.push(h.at);
                points.push(f.at);
            }
        }
        let loads = self
            .loads
            .iter()
            .map(|l| {
                (
                    PointRef {
                        joint: l.joint,
                        point_in_joint: l.point_in_joint,
                    },
                    l.force_in_world,
                )
            })
            .collect();
        Balance::on_supports(&self.data, &points, optim::posture::BALANCE_MARGIN_M, loads)
    }

    /// The support of the pinned feet (hot points with a floor contact), if any is pinned.
    fn support(&self) -> Option<Support> {
        let feet: Vec<(DVec3, DVec3)> = self
            .hot_points
            .iter()
            .filter(|h| h.pinned)
            .filter_map(|h| h.floor.map(|f| (h.target, h.target + f.offset)))
            .collect();
        if feet.is_empty() {
            return None;
        }
        let k = feet.len() as f64;
        let heel = feet.iter().map(|f| f.0).sum::<DVec3>() / k;
        let ball = feet.iter().map(|f| f.1).sum::<DVec3>() / k;
        let forward = (ball - heel).with_z(0.0).try_normalize()?;
        let left = DVec3::Z.cross(forward);
        let half_width = feet
            .iter()
            .map(|f| (f.0 - heel).dot(left).abs())
            .fold(0.0, f64::max);
        Some(Support {
            origin: heel,
            forward,
            left,
            half_width,
            length: (ball - heel).dot(forward),
        })
    }

    /// The constraint a slot stands for, at the current targets.
    fn constraint(&self, slot: Slot) -> PostureConstraint {
        let floor = |i: usize| {
            let h = &self.hot_points[i];
            let f = h.floor.unwrap_or(FloorContact {
                at: h.at,
                offset: DVec3::ZERO,
            });
            (f.at, h.target + f.offset, f.offset)
        };
        match slot {
            Slot::Target(i) => PostureConstraint::Target {
                point: self.hot_points[i].at,
                target: self.hot_points[i].target,
                // Pinned points hold at the expense of the dragged one when both cannot be met.
                priority: if self.hot_points[i].pinned {
                    optim::posture::Priority::Hard
                } else {
                    optim::posture::Priority::Soft
                },
            },
            Slot::FloorHeight(i) => {
                let (point, x, _) = floor(i);
                PostureConstraint::Plane {
                    point,
                    normal: DVec3::Z,
                    offset: x.z,
                    side: PlaneSide::On,
                }
            }
            Slot::FloorSide(i) => {
                let (point, x, offset) = floor(i);
                let normal = DVec3::Z
                    .cross(offset.with_z(0.0))
                    .try_normalize()
                    .unwrap_or(DVec3::Y);
                PostureConstraint::Plane {
                    point,
                    normal,
                    offset: normal.dot(x),
                    side: PlaneSide::On,
                }
            }
            Slot::Scene(k) => self.extras.constraints[k].1.clone(),
            Slot::Balance(k) => {
                let (name, bound, _) = BALANCE_ROWS[k % BALANCE_ROWS.len()];
                let (pelvis, c7, back) = self.balance_points.unwrap_or((
                    self.hot_points[0].at,
                    self.hot_points[0].at,
                    0.0,
                ));
                let point = if name == "pelvis" { pelvis } else { c7 };
                let s = self.support().unwrap_or(Support {
                    origin: DVec3::ZERO,
                    forward: DVec3::X,
                    left: DVec3::Y,
                    half_width: 0.0,
                    length: 0.0,
                });
                // In the half-space normal . x >= normal . origin + bound.
                let (normal, bound) = match bound {
                    Bound::Heels => (s.forward, 0.0),
                    Bound::Balls => (-s.forward, -s.length),
                    Bound::Right => (s.left, -s.half_width),
                    Bound::Left => (-s.left, -s.half_width),
                    Bound::Back => (s.forward, back - BACK_MARGIN_M),
                };
                PostureConstraint::Plane {
                    point,
                    normal,
                    offset: normal.dot(s.origin) + bound,
                    side: PlaneSide::Above,
                }
            }
        }
    }

    fn slot_label(&self, slot: Slot) -> (String, Option<usize>) {
        match slot {
            Slot::Target(i) => (self.hot_points[i].label.clone(), Some(i)),
            Slot::FloorHeight(i) => (
                format!("{}: ball on the floor", self.hot_points[i].label),
                None,
            ),
            Slot::FloorSide(i) => (format!("{}: not turned", self.hot_points[i].label), None),
            Slot::Scene(k) => (self.extras.constraints[k].0.clone(), None),
            Slot::Balance(k) => (BALANCE_ROWS[k % BALANCE_ROWS.len()].2.to_owned(), None),
        }
    }

    fn structure_key(&self) -> StructureKey {
        let s = &self.settings;
        StructureKey {
            slots: self.slots(),
            weights: s.weights.clone(),
            vision: s.vision,
            options: s.options.clone(),
            obstacles: self.solver_obstacles(),
            frozen: self.frozen.clone(),
            frozen_values: self.frozen_values.clone(),
            balance_edges: self.support_balance().map_or(0, |b| b.rows()),
        }
    }

    fn build_problem(&self, key: &StructureKey) -> PostureProblem {
        let mut p = PostureProblem::new(self.model.clone());
        p.constraints = key.slots.iter().map(|&s| self.constraint(s)).collect();
        p.obstacles.clone_from(&key.obstacles);
        p.look_at = key.vision.then_some(self.settings.look_at);
        p.weights = key.weights.clone();
        if !key.vision {
            p.weights.vision = 0.0;
        }
        p.options = key.options.clone();
        p.frozen.clone_from(&key.frozen);
        p.frozen_values.clone_from(&key.frozen_values);
        if key.balance_edges > 0 {
            p.balance = self.support_balance();
        }
        p
    }

    /// Targets changed -> new posture: one frame of the selected solver from the current
    /// posture towards the pinned hot points' targets, then the avatar is re-skinned. The
    /// advanced IK's solve is warm-started and stops at the frame budget; call it again on
    /// later frames while [`SolveStatus::finished`] is false. When a frame cut short leaves
    /// the posture unchanged (the solver keeps a feasible start over the infeasible iterates
    /// it had time for), the next frame's budget doubles, up to [`MAX_FRAME_BUDGET_US`]; it
    /// returns to the setting once a frame finishes.
    pub fn solve_posture(&mut self) -> Result<SolveSummary, StageError> {
        let summary = match self.settings.app.solver {
            SolverKind::Advanced => self.solve_advanced(),
            SolverKind::Standard => self.solve_standard()?,
        };
        self.update_kinematics()?;
        self.last_solve = Some(summary.clone());
        Ok(summary)
    }

    /// Solves the posture to the end, as the app does over its frames: repeated
    /// [`Session::solve_posture`] calls with a generous time budget until the solver finishes
    /// (converged, unreachable, failed) or `max_rounds` rounds have run. Nothing to solve
    /// (every pinned point on its target, no scene constraints) returns `None`; otherwise the
    /// last round's summary with the iterations and seconds of all rounds.
    pub fn solve_fully(&mut self, max_rounds: usize) -> Result<Option<SolveSummary>, StageError> {
        if !self.needs_solve() {
            return Ok(None);
        }
        let budget = self.settings.app.frame_budget_us;
        self.settings.app.frame_budget_us = 500_000;
        let mut last: Option<SolveSummary> = None;
        let mut best = f64::MAX;
        let (mut iterations, mut secs) = (0, 0.0);
        for _ in 0..max_rounds.max(1) {
            let r = match self.solve_posture() {
                Ok(r) => r,
                Err(e) => {
                    self.settings.app.frame_budget_us = budget;
                    return Err(e);
                }
            };
            let done = r.status.finished()
                || (r.solver == SolverKind::Standard && r.max_target_residual_m() >= best - 1e-6);
            best = best.min(r.max_target_residual_m());
            iterations += r.iterations;
            secs += r.secs;
            last = Some(r);
            if done {
                break;
            }
        }
        self.settings.app.frame_budget_us = budget;
        // The summary of the last round with the iterations and time of all of them.
        Ok(last.map(|r| SolveSummary {
            iterations,
            secs,
            ..r
        }))
    }

    /// Moves hot point `i`'s target to `target` as a drag does. With environment collision on,
    /// the target does not pass through an obstacle: it stops at the obstacle's surface (kept
    /// at the point's clearance) and slides along it.
    pub fn drag_target(&mut self, i: usize, target: DVec3) {
        if i >= self.hot_points.len() || !target.is_finite() {
            return;
        }
        let c = self.hot_points[i].clearance_m;
        let from = self.hot_points[i].target;
        let obstacles = self.solver_obstacles();
        let blocking = |p: DVec3| {
            obstacles
                .iter()
                .map(|o| signed_distance(o, p))
                .find(|(d, _)| *d < c)
        };
        // The last free point on the way from `a` to `b` and the normal of what blocks it.
        let first_block = |a: DVec3, b: DVec3| -> Option<(DVec3, DVec3)> {
            let steps = ((b - a).length() / 0.005).ceil().clamp(1.0, 1000.0) as usize;
            let mut last = a;
            for k in 1..=steps {
                let p = a.lerp(b, k as f64 / steps as f64);
                if let Some((_, n)) = blocking(p) {
                    return Some((last, n));
                }
                last = p;
            }
            None
        };
        let t = if c <= 0.0 || obstacles.is_empty() || blocking(from).is_some() {
            target
        } else {
            match first_block(from, target) {
                None => target,
                Some((stop, n)) => {
                    let slide = target - n * (target - stop).dot(n);
                    first_block(stop, slide).map_or(slide, |(b, _)| b)
                }
            }
        };
        self.hot_points[i].target = t;
    }

    /// Moves the pinned targets out of the solver's obstacles by their clearance, so that a
    /// hand dragged into the table rests on it instead of asking for the impossible.
    fn keep_targets_outside_obstacles(&mut self) {
        let obstacles = self.solver_obstacles();
        if obstacles.is_empty() {
            return;
        }
        for h in self
            .hot_points
            .iter_mut()
            .filter(|h| h.pinned && h.clearance_m > 0.0)
        {
            for _ in 0..3 {
                let mut moved = false;
                for o in &obstacles {
                    let (d, n) = signed_distance(o, h.target);
                    if d < h.clearance_m && n.is_finite() {
                        h.target += n * (h.clearance_m - d + 1e-4);
                        moved = true;
                    }
                }
                if !moved {
                    break;
                }
            }
        }
    }

    fn solve_advanced(&mut self) -> SolveSummary {
        self.keep_targets_outside_obstacles();
        let key = self.structure_key();
        let budget = (self.settings.app.frame_budget_us.max(1) << self.budget_doublings)
            .min(MAX_FRAME_BUDGET_US.max(self.settings.app.frame_budget_us));
        let rebuild = match &self.advanced {
            Some(a) => a.key != key,
            None => true,
        };
        if rebuild {
            let p = self.build_problem(&key);
            match &mut self.advanced {
                Some(a) => {
                    *a.session.problem_mut() = p;
                    a.session.structure_changed();
                    a.session.set_posture(&self.q);
                    a.synced_q.clone_from(&self.q);
                    a.key = key;
                }
                None => {
                    let session = IkSession::new(
                        p,
                        &self.q,
                        SqpOptions {
                            time_budget_us: Some(budget),
                            ..SqpOptions::default()
                        },
                    );
                    self.advanced = Some(Advanced {
                        session,
                        key,
                        synced_q: self.q.clone(),
                    });
                }
            }
        }
        let constraints: Vec<PostureConstraint> = match &self.advanced {
            Some(a) => a.key.slots.iter().map(|&s| self.constraint(s)).collect(),
            None => Vec::new(),
        };
        let (labels, owners): (Vec<String>, Vec<Option<usize>>) = match &self.advanced {
            Some(a) => a.key.slots.iter().map(|&s| self.slot_label(s)).unzip(),
            None => (Vec::new(), Vec::new()),
        };
        let look_at = self.settings.vision.then_some(self.settings.look_at);
        let balance = self.support_balance();
        let Some(a) = self.advanced.as_mut() else {
            return SolveSummary {
                solver: SolverKind::Advanced,
                status: SolveStatus::Failed,
                iterations: 0,
                secs: 0.0,
                objective: f64::NAN,
                max_violation: f64::NAN,
                residuals: Vec::new(),
            };
        };
        // The posture was changed elsewhere (sliders, reset, the standard IK): start from it.
        if a.synced_q != self.q {
            a.session.set_posture(&self.q);
        }
        a.session.set_budget_us(budget);
        {
            // Moving targets, plane offsets and the look-at point change no structure.
            let p = a.session.problem_mut();
            for (dst, c) in p.constraints.iter_mut().zip(constraints) {
                *dst = c;
            }
            p.look_at = look_at;
            // The feet's targets and the loads move the support polygon, not its edge count
            // (in the structure key).
            if let (Some(dst), Some(b)) = (p.balance.as_mut(), balance)
                && dst.rows() == b.rows()
            {
                *dst = b;
            }
        }
        let report = a.session.solve_frame();
        // A frame cut short before it reached a feasible point better than its start returns
        // the start: on a slow machine every frame would. Then the next frames get more time.
        let stuck = report.status == SqpStatus::TimeLimit && a.session.posture() == self.q;
        self.budget_doublings = if stuck {
            (self.budget_doublings + 1).min(8)
        } else if report.status == SqpStatus::TimeLimit {
            self.budget_doublings
        } else {
            0
        };
        self.q.copy_from_slice(a.session.posture());
        a.synced_q.clone_from(&self.q);
        let residuals = a
            .session
            .residuals()
            .into_iter()
            .map(|r| Residual {
                label: labels.get(r.constraint).cloned().unwrap_or_default(),
                hot_point: owners.get(r.constraint).copied().flatten(),
                value: r.residual,
            })
            .collect();
        let status = match report.status {
            SqpStatus::Converged => SolveStatus::Converged,
            SqpStatus::TimeLimit | SqpStatus::MaxIterations | SqpStatus::Cancelled => {
                SolveStatus::Working
            }
            SqpStatus::Unreachable => SolveStatus::Unreachable,
            SqpStatus::NumericalFailure | SqpStatus::InvalidInput => SolveStatus::Failed,
        };
        SolveSummary {
            solver: SolverKind::Advanced,
            status,
            iterations: report.iterations,
            secs: report.secs,
            objective: report.objective,
            max_violation: report.max_violation,
            residuals,
        }
    }

    fn solve_standard(&mut self) -> Result<SolveSummary, StageError> {
        let start = Instant::now();
        self.targets.clear();
        let mut owners = Vec::with_capacity(self.hot_points.len());
        for (i, h) in self.hot_points.iter().enumerate() {
            if !h.pinned {
                continue;
            }
            self.targets.push(IkTarget {
                point: h.at,
                target: h.target,
            });
            owners.push((h.label.clone(), Some(i)));
            if let (true, Some(f)) = (self.settings.app.feet_flat, h.floor) {
                self.targets.push(IkTarget {
                    point: f.at,
                    target: h.target + f.offset,
                });
                owners.push((format!("{}: ball on the floor", h.label), None));
            }
        }
        // Frozen DOF start at their values.
        for i in 0..self.q.len() {
            if self.frozen[i] {
                self.q[i] = self.frozen_values[i];
            }
        }
        let report = self.standard.solve(
            &self.model,
            &mut self.data,
            &mut self.q,
            &self.targets,
            &self.frozen,
            &self.settings.standard,
        )?;
        let residuals: Vec<Residual> = self
            .targets
            .iter()
            .zip(owners)
            .map(|(t, (label, hot_point))| Residual {
                label,
                hot_point,
                value: (self.point_position(&t.point) - t.target).length(),
            })
            .collect();
        let status = match report.status {
            IkStatus::Converged => SolveStatus::Converged,
            IkStatus::MaxIterations => SolveStatus::Working,
            IkStatus::NoTargets => SolveStatus::NoTargets,
        };
        Ok(SolveSummary {
            solver: SolverKind::Standard,
            status,
            iterations: report.iterations,
            secs: start.elapsed().as_secs_f64(),
            objective: f64::NAN,
            max_violation: report.max_residual_m,
            residuals,
        })
    }

    /// Adds a free hot point at `position` (world, m) on the body of `joint` (a picked surface
    /// point: the joint with the largest skin weight there), at its offset in that segment's
    /// frame. Returns its index, or `None` when the joint has no segment or the position is
    /// not finite.
    pub fn add_hot_point_on_joint(&mut self, joint: usize, position: DVec3) -> Option<usize> {
        if !position.is_finite() {
            return None;
        }
        let m = &*self.model;
        let segment = m.segments.iter().find(|s| s.joint == joint)?;
        let world_from_joint = self.data.world_from_joint.get(joint)?;
        let offset = world_from_joint.inverse().transform_point3(position);
        let at = PointRef {
            joint,
            point_in_joint: offset,
        };
        let name = format!(
            "{}+[{:.3}, {:.3}, {:.3}]",
            segment.name, offset.x, offset.y, offset.z
        );
        let label = format!("{} (picked)", segment.name.replace('_', " "));
        self.hot_points.push(HotPoint {
            at,
            spec: PointSpec {
                point: None,
                segment: Some(segment.name.clone()),
                offset: Some(offset),
            },
            name,
            label,
            pinned: false,
            target: position,
            floor: None,
            clearance_m: clearance(m, &at),
        });
        Some(self.hot_points.len() - 1)
    }

    /// Removes hot point `i` (its target constraint goes with it). Returns whether it
    /// existed.
    pub fn remove_hot_point(&mut self, i: usize) -> bool {
        if i >= self.hot_points.len() {
            return false;
        }
        self.hot_points.remove(i);
        true
    }

    /// Bounding sphere (centre, radius) of the skinned avatar.
    pub fn avatar_bounds(&self) -> (Vec3, f32) {
        bounding_sphere(&self.skinned_positions)
    }
}

/// Centre of the axis-aligned bounds and the radius that encloses every point.
pub fn bounding_sphere(points: &[Vec3]) -> (Vec3, f32) {
    if points.is_empty() {
        return (Vec3::ZERO, 1.0);
    }
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let c = 0.5 * (lo + hi);
    let r = points
        .iter()
        .map(|p| (*p - c).length_squared())
        .fold(0.0, f32::max)
        .sqrt();
    (c, r.max(1e-3))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn index(w: &Session, name: &str) -> usize {
        w.hot_point_index(name).unwrap()
    }

    /// Solves frames until the solver reports it finished (at most `frames`).
    fn settle(w: &mut Session, frames: usize) -> SolveSummary {
        let mut last = w.solve_posture().unwrap();
        for _ in 1..frames {
            if last.status.finished() {
                break;
            }
            last = w.solve_posture().unwrap();
        }
        last
    }

    /// A generous budget: debug builds are slow, and the tests check postures, not speed.
    fn world() -> Session {
        let mut w = Session::from_scene(&Scene::default_scene()).unwrap();
        w.settings.app.frame_budget_us = 200_000;
        w
    }

    #[test]
    fn the_lift_box_posture_stands_on_the_feet() {
        // Both heels pinned, 6 kg in each hand 45 cm ahead: with the balance on, the advanced
        // IK keeps the centre of pressure of the weight and the box inside the feet (the
        // centre-of-pressure rows), so the assessment's support forces all push; switched
        // off, the body leans over the box and the feet cannot hold it.
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/ergonomics/lift-box.json");
        let text = std::fs::read_to_string(&path).expect("scene");
        let scene = Scene::from_json(&text, &path).expect("scene");
        let stands = |balance: bool| {
            let mut w = Session::from_scene(&scene).expect("world");
            w.settings.app.balance = balance;
            w.solve_fully(40).expect("solve");
            let b = w
                .assessment
                .as_ref()
                .and_then(|a| a.balance)
                .expect("the pinned feet are supports");
            (b, w.support_balance().is_some())
        };
        let (b, rows) = stands(true);
        assert!(rows, "both feet pinned: centre-of-pressure rows");
        assert!(
            b.stands && b.pulling_supports == 0 && b.margin_m > 0.005,
            "{b:?}"
        );
        let (b, rows) = stands(false);
        assert!(!rows);
        assert!(!b.stands, "{b:?}");
    }

    #[test]
    fn pinned_feet_carry_the_body_in_the_static_torques() {
        // 9 kg held in the right hand, the arm forward: the centre of mass moves in front of
        // the ankles.
        let mut scene = Scene::default_scene();
        scene.problem.loads = vec![optim::scene::LoadSpec {
            at: optim::scene::PointSpec {
                point: Some("r_palm".into()),
                ..Default::default()
            },
            mass_kg: Some(9.0),
            force: None,
        }];
        let mut w = Session::from_scene(&scene).expect("world");
        let shoulder = w.model.dof_index("r_shoulder_flexion").expect("shoulder");
        w.q[shoulder] = 1.5;
        w.update_kinematics().expect("kinematics");
        // Standing on both pinned feet: the floating base holds nothing.
        for (i, t) in w.torques.iter().take(6).enumerate() {
            assert!(t.abs() < 1e-6, "root DOF {i}: {t}");
        }
        let ankle = w.model.dof_index("r_ankle_dorsiflexion").expect("ankle");
        let standing = w.torques[ankle];
        // Freed feet: the body hangs from the pelvis and the ankle holds only the foot.
        for i in 0..w.hot_points.len() {
            w.set_pinned(i, false);
        }
        w.update_kinematics().expect("kinematics");
        assert!(
            standing.abs() > 5.0 * w.torques[ankle].abs().max(0.5),
            "ankle {standing} N m standing, {} hanging",
            w.torques[ankle]
        );
    }

    #[test]
    fn default_world_stands_with_pinned_feet_and_frozen_hands() {
        let w = world();
        assert_eq!(w.hot_points.len(), HOT_POINTS.len());
        let pinned: Vec<&str> = w
            .hot_points
            .iter()
            .filter(|h| h.pinned)
            .map(|h| h.name.as_str())
            .collect();
        assert_eq!(pinned, ["r_heel", "l_heel"]);
        assert!(w.hands_frozen());
        assert!(!w.needs_solve());
        assert_eq!(w.settings.app.solver, SolverKind::Advanced);
        let (c, r) = w.avatar_bounds();
        assert!((c.z - 0.88).abs() < 0.1 && r > 0.8 && r < 1.2, "{c} {r}");
        assert!(w.out_of_range.is_empty());
        assert!(w.measures.joint_displacement.abs() < 1e-12);
        // The table is an obstacle of the solver.
        assert_eq!(w.solver_obstacles().len(), 5);
    }

    #[test]
    fn scene_posture_is_applied_and_unknown_dof_is_an_error() {
        let mut s = Scene::default_scene();
        s.problem
            .initial_posture
            .insert("r_elbow_flexion".into(), 1.3);
        let w = Session::from_scene(&s).unwrap();
        assert_eq!(w.q[w.model.dof_index("r_elbow_flexion").unwrap()], 1.3);
        s.problem.initial_posture.insert("r_elbw".into(), 1.0);
        let e = Session::from_scene(&s).unwrap_err().to_string();
        assert!(e.contains("r_elbw"), "{e}");
    }

    fn drag_right_hand(w: &mut Session, by: DVec3, frames: usize) -> (usize, DVec3) {
        let i = index(w, "r_palm");
        w.set_pinned(i, true);
        let start = w.hot_points[i].target;
        for k in 1..=frames {
            w.hot_points[i].target = start + by * (k as f64 / frames as f64);
            w.solve_posture().unwrap();
        }
        (i, start + by)
    }

    #[test]
    fn advanced_ik_drags_the_hand_and_keeps_the_feet_flat() {
        let mut w = world();
        let feet: Vec<(DVec3, DVec3)> = ["r_heel", "l_heel"]
            .iter()
            .map(|n| {
                let i = index(&w, n);
                let ball = w.hot_points[i].floor.unwrap().at;
                (w.hot_point_position(i), w.point_position(&ball))
            })
            .collect();
        let (i, goal) = drag_right_hand(&mut w, DVec3::new(0.3, -0.05, 0.3), 20);
        let r = settle(&mut w, 50);
        assert_eq!(r.status, SolveStatus::Converged, "{r:?}");
        let end = w.hot_point_position(i);
        assert!((end - goal).length() < 1e-3, "{end} vs {goal}");
        assert!(r.max_target_residual_m() < 1e-3, "{r:?}");
        // Heels on their targets, balls of the feet where they were: flat, not turned.
        for (k, n) in ["r_heel", "l_heel"].iter().enumerate() {
            let h = index(&w, n);
            let ball = w.hot_points[h].floor.unwrap().at;
            assert!((w.hot_point_position(h) - feet[k].0).length() < 1e-3, "{n}");
            assert!((w.point_position(&ball) - feet[k].1).length() < 1e-3, "{n}");
        }
        // Upright: the head does not lean back behind the heels.
        let head = w.hot_point_position(index(&w, "head_top"));
        assert!(
            head.x > feet[0].0.x - 0.05 && head.y.abs() < 0.15,
            "head {head}"
        );
        // Fingers frozen, every joint within its range.
        assert!(w.out_of_range.is_empty(), "{:?}", w.out_of_range);
        for d in 0..w.model.nv() {
            if w.frozen[d] {
                assert_eq!(w.q[d], w.frozen_values[d], "{}", w.model.dof_names[d]);
            }
        }
        let names: Vec<&str> = r.residuals.iter().map(|r| r.label.as_str()).collect();
        assert!(names.contains(&"right hand") && names.contains(&"left foot: ball on the floor"));
    }

    #[test]
    fn standard_ik_drags_the_hand_too() {
        let mut w = world();
        w.settings.app.solver = SolverKind::Standard;
        let (i, goal) = drag_right_hand(&mut w, DVec3::new(0.3, -0.1, 0.25), 10);
        for _ in 0..10 {
            w.solve_posture().unwrap();
        }
        let end = w.hot_point_position(i);
        assert!((end - goal).length() < 0.01, "{end} vs {goal}");
        assert_eq!(w.last_solve.as_ref().unwrap().solver, SolverKind::Standard);
    }

    /// Angle between the line of sight and the eye-to-target line.
    fn gaze_angle(w: &Session) -> f64 {
        w.measures.gaze_angle_rad
    }

    #[test]
    fn vision_turns_the_head_towards_the_look_at_target() {
        let mut w = world();
        // Up and to the avatar's left.
        w.settings.look_at = DVec3::new(1.0, 0.9, 1.9);
        w.update_kinematics().unwrap();
        let head = w.model.segments[w.model.segment_index("head").unwrap()].joint;
        let before = w.data.world_from_joint[head].matrix3;
        let angle0 = gaze_angle(&w);
        settle(&mut w, 50);
        let off = gaze_angle(&w);
        w.settings.vision = true;
        let r = settle(&mut w, 80);
        assert_eq!(r.status, SolveStatus::Converged, "{r:?}");
        let on = gaze_angle(&w);
        let after = w.data.world_from_joint[head].matrix3;
        let turned = (after * DVec3::X).angle_between(before * DVec3::X);
        assert!(
            on < 0.5 * off && on < 0.5 * angle0,
            "gaze angle {angle0:.3} -> {off:.3} (vision off) -> {on:.3} (on)"
        );
        assert!(turned > 0.2, "head turned {turned} rad");
        assert!(w.measures.visual_acuity > 0.9, "{:?}", w.measures);
        // Feet stayed.
        assert!(w.max_target_distance() < 1e-3);
    }

    #[test]
    fn long_drag_advanced_stays_in_range_standard_does_not() {
        // The right hand pulled far behind the back and up, then across the body.
        let path = [
            DVec3::new(-0.6, -0.3, 0.5),
            DVec3::new(-0.3, 0.4, 0.9),
            DVec3::new(0.5, 0.6, 0.2),
        ];
        let run = |kind: SolverKind| {
            let mut w = world();
            w.settings.app.solver = kind;
            let mut worst = 0usize;
            let i = index(&w, "r_palm");
            w.set_pinned(i, true);
            let start = w.hot_points[i].target;
            let mut from = start;
            for &leg in &path {
                let to = start + leg;
                for k in 1..=15 {
                    w.hot_points[i].target = from.lerp(to, k as f64 / 15.0);
                    w.solve_posture().unwrap();
                    worst = worst.max(w.out_of_range.len());
                }
                from = to;
            }
            (worst, w)
        };
        let (advanced, w) = run(SolverKind::Advanced);
        assert_eq!(advanced, 0, "{:?}", w.out_of_range);
        let (standard, w) = run(SolverKind::Standard);
        let names: Vec<&str> = w
            .out_of_range
            .iter()
            .map(|&d| w.model.dof_names[d].as_str())
            .collect();
        eprintln!("standard IK: up to {standard} joints out of range; at the end {names:?}");
        assert!(standard > 0, "the standard IK has no joint ranges");
    }

    #[test]
    fn effector_presets_pin_exactly_their_points() {
        let mut w = world();
        for p in EffectorPreset::ALL {
            w.apply_effector_preset(p);
            let mut pinned: Vec<&str> = w
                .hot_points
                .iter()
                .filter(|h| h.pinned)
                .map(|h| h.name.as_str())
                .collect();
            pinned.sort_unstable();
            let mut want = p.points().to_vec();
            want.sort_unstable();
            assert_eq!(pinned, want, "{p:?}");
            // Pinned where they are: nothing to solve.
            assert!(w.max_target_distance() < 1e-9);
            let r = w.solve_posture().unwrap();
            let targets = r.residuals.iter().filter(|r| r.hot_point.is_some()).count();
            assert_eq!(targets, want.len(), "one target per pinned point");
        }
    }

    #[test]
    fn the_table_is_an_obstacle_with_environment_collision() {
        // The right hand pushed down through the table top (top at 0.74 m).
        let down = |collide: bool| {
            let mut w = world();
            w.settings.app.environment_collision = collide;
            let i = index(&w, "r_palm");
            w.set_pinned(i, true);
            let start = w.hot_points[i].target;
            let over = DVec3::new(0.45, -0.2, 0.85);
            for k in 1..=15 {
                w.hot_points[i].target = start.lerp(over, k as f64 / 15.0);
                w.solve_posture().unwrap();
            }
            // Dragged down through the table top.
            for k in 1..=15 {
                w.drag_target(i, over.lerp(DVec3::new(0.5, -0.2, 0.55), k as f64 / 15.0));
                w.solve_posture().unwrap();
            }
            let r = settle(&mut w, 50);
            if collide {
                // The target rests on the table top (moved out by the hand's clearance) and
                // the hand reaches it.
                let t = w.hot_points[i].target;
                assert!(t.z > 0.74 + 0.03 && t.z < 0.74 + 0.06, "target {t}");
                // It slid along the top towards the mouse.
                assert!(t.x > 0.48, "target {t}");
                assert_eq!(r.status, SolveStatus::Converged, "{r:?}");
                assert!(r.max_target_residual_m() < 1e-3, "{r:?}");
            }
            w.hot_point_position(i).z
        };
        let blocked = down(true);
        let through = down(false);
        assert!(
            blocked > 0.74,
            "hand at z = {blocked} with the table an obstacle"
        );
        assert!(through < 0.6, "hand at z = {through} without collision");
    }

    #[test]
    fn every_cli_scene_opens_with_its_targets_pinned_and_solves() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            // Motion scenes (lift-9kg.json) are for `mannequin motion`, not posture scenes.
            if std::fs::read_to_string(&path)
                .unwrap()
                .contains("\"duration_s\"")
            {
                continue;
            }
            let s = Scene::load(&path).unwrap();
            let mut w = Session::from_scene(&s).unwrap();
            w.settings.app.frame_budget_us = 200_000;
            let pinned = w.hot_points.iter().filter(|h| h.pinned).count();
            assert_eq!(pinned, s.problem.targets.len(), "{}", path.display());
            assert_eq!(w.obstacles.len(), s.problem.obstacles.len());
            assert!(w.needs_solve(), "{}", path.display());
            let r = settle(&mut w, 100);
            assert!(
                r.status == SolveStatus::Converged && r.max_target_residual_m() < 2e-3,
                "{}: {r:?}",
                path.display()
            );
        }
    }

    #[test]
    fn scene_round_trip_keeps_posture_targets_and_settings() {
        let mut w = world();
        drag_right_hand(&mut w, DVec3::new(0.2, 0.0, 0.2), 5);
        w.settings.vision = true;
        w.settings.weights.discomfort = 2.5;
        w.settings.app.solver = SolverKind::Standard;
        let s = w.to_scene(None, DisplayOptions::default());
        let text = s.to_json();
        let back = Scene::from_json(&text, std::path::Path::new("saved.json")).unwrap();
        assert_eq!(back, s);
        let w2 = Session::from_scene(&back).unwrap();
        for d in 0..w.model.nv() {
            assert!((w.q[d] - w2.q[d]).abs() < 1e-12, "{}", w.model.dof_names[d]);
        }
        let pins = |w: &Session| -> Vec<(String, DVec3)> {
            w.hot_points
                .iter()
                .filter(|h| h.pinned)
                .map(|h| (h.name.clone(), h.target))
                .collect()
        };
        assert_eq!(pins(&w), pins(&w2));
        assert_eq!(w2.settings.app.solver, SolverKind::Standard);
        assert!(w2.settings.vision && w2.settings.weights.discomfort == 2.5);
        assert!(w2.hands_frozen());
        // The CLI reads the same file.
        let cli = optim::scene::Scene::from_json(&{
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            for k in crate::scene::VIEWER_KEYS {
                v.as_object_mut().unwrap().remove(k);
            }
            v.to_string()
        })
        .unwrap();
        assert_eq!(cli, s.problem);
    }

    #[test]
    fn changing_preset_keeps_the_posture() {
        let mut w = Session::new(Preset::P50M).unwrap();
        let e = w.model.dof_index("l_elbow_flexion").unwrap();
        w.set_dof(e, 1.0).unwrap();
        w.set_preset(Preset::P5F).unwrap();
        assert_eq!(w.preset(), Some(Preset::P5F));
        assert_eq!(w.q[w.model.dof_index("l_elbow_flexion").unwrap()], 1.0);
        assert!(w.model.stature_m < 1.6);
        assert_eq!(w.skinned_positions.len(), w.avatar.positions.len());
        assert!(w.max_target_distance() < 1e-9);
    }
}
