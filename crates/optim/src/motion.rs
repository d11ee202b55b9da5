//! Dynamic motion prediction (founding paper, section DYNAMIC MOTION PREDICTION): the joint
//! profiles of a task are found by minimising metabolic energy subject to joint ranges,
//! torque limits, path constraints and the equations of motion.
//!
//! # Formulation
//! - **Design variables.** Each joint profile `q_i(t)`, `t in [0, T]`, is a clamped uniform
//!   cubic B-spline of time ([`bspline`]); its control points are the design variables, as in
//!   the paper ("Find: control points P_ij"). The end postures `q(0)`, `q(T)` are given
//!   (angles, or the result of posture prediction for a hand position, see [`scene`]). The
//!   motion starts and ends at rest and, by default ([`MotionSpec::static_ends`]), in static
//!   equilibrium (zero accelerations too, so that the end torques are the static holding
//!   torques of the end postures): per joint the first three control points equal `q_i(0)` and
//!   the last three `q_i(T)` (two each without static ends), and the others are free:
//!   `21 (n - 6)` variables for the paper's 21-DOF upper body (84 with the example's 10
//!   control points). Without zero end accelerations the optimiser lets the arm arrive
//!   decelerating hard, which hides the holding torques of the final posture.
//! - **Equations of motion.** On the time grid `t_k = k dt` (the paper's 0.04 s) the torques
//!   are `tau(t_k) = RNEA(q, qd, qdd)` of the model ([`skeleton::rnea::rnea`]): inertia,
//!   Coriolis and centrifugal terms, gravity and the stiffness term `K (q - q_N)`
//!   (`model.stiffness`, `model.neutral`).
//! - **The load in the hand** is a point mass added to the hand's body with
//!   [`skeleton::Model::with_point_mass`], not a [`skeleton::PointLoad`]: a `PointLoad` is a
//!   constant force (the weight `m g`) and would miss the load's inertial force `-m a`, which
//!   for 9 kg moved half a metre in 2 s is 10 to 20 % of its weight. The point mass gives both
//!   (its own rotational inertia about its centre is neglected).
//! - **Objective** ([`MotionObjective::MetabolicEnergy`], the paper's):
//!   `E = int_0^T (sum_i |tau_i qd_i| + sum_i h_mi |tau_i| + B) dt`, with the basal rate
//!   `B = 0.685 W + 29.8` W of the body mass `W` (kg). Negative work is not recovered, so the
//!   mechanical power is taken as `|tau_i qd_i|`; both absolute values are smoothed as
//!   `|x|_e = sqrt(x^2 + e^2) - e` (`e` = [`MetabolicParams::power_smoothing_w`] and
//!   [`MetabolicParams::torque_smoothing_nm`]) so that the objective is differentiable. The
//!   paper gives no value of the heat-rate coefficients `h_mi`: one coefficient for every
//!   joint, [`MetabolicParams::heat_rate`], default 0 (no published value; see there why it
//!   matters). The
//!   integral is the composite Simpson rule on the grid (trapezoid rule when the number of
//!   intervals is odd). [`MotionObjective::TorqueSquared`] (`int sum_i tau_i^2 dt`) is the
//!   alternative dynamic-effort objective (used by the analytic test).
//! - **Joint ranges** are bounds on the free control points: by the convex-hull property of
//!   B-splines (non-negative basis functions summing to one) they bound the whole profile, not
//!   only the grid.
//! - **Torque limits** `tau_L <= tau_i(t_k) <= tau_U` on the full grid are aggregated into one
//!   inequality per joint, `1 - smax_k r_ik >= 0`, with `r_ik = (tau_ik / tau_U)^2` for
//!   positive and `(tau_ik / tau_L)^2` for negative torques and the smooth maximum
//!   `smax_k r_k = (1/beta) ln sum_k exp(beta r_k)`, which is never below the true maximum: the
//!   constraint is conservative (by at most `ln(n_grid) / beta` in `r`) and keeps the QP at 21
//!   rows. [`MotionSolution::max_torque_ratio`] verifies the limits on the full grid, and on a
//!   grid four times finer.
//! - **Path constraints**: the end postures (fixed, see above) and hand positions at given
//!   times ([`ViaPoint`], three equalities each).
//! - **Self-collision** ([`MotionSpec::spheres`], [`MotionSpec::collision_pairs`], built by
//!   [`reduced_collision_set`]): the collision spheres of the full body, moving with the
//!   reduced model's joints or fixed in the world (pelvis, legs), must stay apart by the sum
//!   of their radii plus a margin ([`MotionSpec::collision_margin_m`], 5 mm) on the time grid
//!   and its midpoints: per pair one inequality `1 - smax_k (R / |d_k|)^2 >= 0` (the smooth
//!   maximum as for the torque limits, [`MotionSpec::collision_sharpness`]), with analytic
//!   derivatives from the point Jacobians of the sphere centres. Only pairs that come within
//!   [`MotionSpec::collision_activation_m`] (20 cm) at the initial guess are constrained at
//!   first; each converged solution is checked against all candidates, and pairs it brought
//!   close are added before the solve resumes (warm, see [`solve_motion_cancellable`]). On
//!   the 9 kg lift the unconstrained optimum passes the right forearm 8 cm into the pelvis
//!   sphere at about 1.4 s; with the constraint it goes round it (about 4 % more energy).
//!
//! # Derivatives
//! Chain rule through the spline (exact: `q`, `qd`, `qdd` are linear in the control points)
//! and, at each grid point, the partial derivatives of RNEA's torques, all analytic by
//! default:
//! - `d tau / d qdd = M(q)`, the mass matrix from [`skeleton::crba::crba`] (exact);
//! - `d tau / d q` and `d tau / d qd` from [`skeleton::rnea_derivatives`] (hand-written
//!   forward-mode tangents of the RNEA recursion, exact up to rounding).
//!
//! [`MotionProblem::derivatives`] ([`TorqueDerivatives`]) can switch the last two to finite
//! differences of RNEA, for comparisons: forward differences with steps `1e-6` rad/s and
//! `1e-7` rad (21 forward-kinematics and 42 RNEA passes per grid point, relative errors
//! about `1e-7`), or central differences with a step of 1 rad/s in `qd` (exact up to
//! rounding, since the torques are quadratic in the velocities) and `2e-5` rad in `q`, at
//! twice the cost. The via-point Jacobians are analytic ([`skeleton::jacobian`]), the
//! smooth-maximum and objective derivatives are analytic. The tests check the spline
//! derivatives, the objective gradient and the constraint Jacobians (in every mode) against
//! finite differences of the whole problem.
//!
//! The solver's initial quasi-Newton matrix is a Gauss-Newton diagonal
//! ([`MotionProblem::gauss_newton_diagonal`]): it cuts the iterations of the example from
//! more than 300 (not converged) to 140.
//!
//! # Progress
//! [`solve_motion`] calls a progress callback after every SQP iteration ([`MotionProgress`]:
//! iteration, energy, violation, step, time), through [`SqpSolver::solve_with_progress`];
//! [`solve_motion_cancellable`]'s callback can stop the solve (the app runs it on a worker
//! thread for its progress bar and cancel button). A solve ends at the iteration limit and the time
//! budget of its [`SqpOptions`] (`max_iterations`, `time_budget_us`; motion scenes set them
//! with `max_iterations` and `time_limit_s`) with the best trajectory found.

pub mod bspline;
pub mod scene;
pub mod stance;

use std::ops::ControlFlow;
use std::time::Instant;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use skeleton::crba::crba;
use skeleton::jacobian::point_jacobian;
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::rnea;
use skeleton::rnea_derivatives::{RneaDerivatives, rnea_derivatives};
use skeleton::{Data, Model, SkeletonError};

pub use bspline::{BSpline, BasisAt};
pub use stance::StanceSpec;
use stance::{Closure, ClosureDerivatives, Stance};

use crate::sqp::{IterationInfo, NlpProblem, SolveReport, SqpOptions, SqpSolver, SqpStart};

/// Errors of setting up a motion problem.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MotionError {
    /// A model operation failed (e.g. a bad joint index).
    #[error("{0}")]
    Model(#[from] SkeletonError),
    /// A value is out of range or inconsistent.
    #[error("invalid motion problem: {0}")]
    Invalid(String),
}

fn invalid<T>(msg: impl Into<String>) -> Result<T, MotionError> {
    Err(MotionError::Invalid(msg.into()))
}

/// The basal metabolic rate `B = 0.685 W + 29.8` (W) of a body of mass `body_mass_kg` (the
/// founding paper's formula).
pub fn basal_rate_w(body_mass_kg: f64) -> f64 {
    0.685 * body_mass_kg + 29.8
}

/// `|x|_e = sqrt(x^2 + e^2) - e` and its derivative (`|x|` for `e = 0`).
#[inline]
fn smooth_abs(x: f64, e: f64) -> (f64, f64) {
    if e <= 0.0 {
        return (x.abs(), x.signum());
    }
    let r = (x * x + e * e).sqrt();
    (r - e, x / r)
}

/// Parameters of the metabolic-energy objective.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetabolicParams {
    /// Heat-rate coefficient `h_m` of every joint (W per N m of torque magnitude). The paper
    /// gives no value, and no published per-joint value of a joint-torque heat rate is used
    /// here: default 0, the heat term off (a scene sets it). It matters: with one coefficient
    /// of 0.1 W per N m or more for every joint, the optimum of the paper's 9 kg lift is a
    /// pendulum wind-up that swings the loaded hand behind the back (the heat term pays for
    /// holding torque, and the swing keeps the torques low until a fast final raise); without
    /// it the hand passes in front of the trunk, as the paper's subjects moved.
    pub heat_rate: f64,
    /// Smoothing `e` of `|tau_i qd_i|` (W). Default 1.
    pub power_smoothing_w: f64,
    /// Smoothing `e` of `|tau_i|` (N m). Default 1.
    pub torque_smoothing_nm: f64,
    /// Basal metabolic rate `B` (W); `None`: `0.685 W + 29.8` of the body mass.
    pub basal_rate_w: Option<f64>,
}

impl Default for MetabolicParams {
    fn default() -> Self {
        Self {
            heat_rate: 0.0,
            power_smoothing_w: 1.0,
            torque_smoothing_nm: 1.0,
            basal_rate_w: None,
        }
    }
}

/// What the motion minimises.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MotionObjective {
    /// The paper's metabolic energy (J): mechanical power, heat and basal rate.
    MetabolicEnergy(MetabolicParams),
    /// Dynamic effort `int sum_i tau_i^2 dt` (N² m² s).
    TorqueSquared,
}

impl Default for MotionObjective {
    fn default() -> Self {
        MotionObjective::MetabolicEnergy(MetabolicParams::default())
    }
}

/// Torque limits of one joint: `lower_nm <= tau <= upper_nm`, `lower_nm < 0 < upper_nm`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueLimit {
    /// Most negative torque (N m).
    pub lower_nm: f64,
    /// Most positive torque (N m).
    pub upper_nm: f64,
}

impl TorqueLimit {
    /// Symmetric limits `-limit_nm <= tau <= limit_nm`.
    pub fn symmetric(limit_nm: f64) -> Self {
        Self {
            lower_nm: -limit_nm,
            upper_nm: limit_nm,
        }
    }

    /// `(r, dr/dtau)` with `r = (tau / upper)^2` for `tau >= 0`, `(tau / lower)^2` otherwise:
    /// `r <= 1` exactly when the torque is within the limits.
    #[inline]
    fn ratio_sq(&self, tau: f64) -> (f64, f64) {
        let l = if tau >= 0.0 {
            self.upper_nm
        } else {
            self.lower_nm
        };
        let inv = 1.0 / (l * l);
        (tau * tau * inv, 2.0 * tau * inv)
    }

    /// `|tau|` relative to the limit on its side (1 at the limit).
    pub fn ratio(&self, tau: f64) -> f64 {
        self.ratio_sq(tau).0.sqrt()
    }
}

/// Nominal torque limits by DOF name (N m), symmetric: rounded magnitudes of the maximal
/// voluntary isometric strengths of adult men as found in the ergonomics literature (e.g. D. B.
/// Chaffin, G. B. J. Andersson, B. J. Martin, *Occupational Biomechanics*, Wiley): trunk
/// flexion/extension 250, lateral bending 200, axial rotation 100, clavicle 100, shoulder
/// flexion 110, abduction 100, rotation 60, elbow 80, forearm 12, wrist 20, others 100. They
/// are not population data: they stand where [`population_torque_limits`] has none, and are
/// reported as nominal ([`NOMINAL_TORQUE_LIMIT`]); a scene overrides them per joint.
pub fn default_torque_limit(dof_name: &str) -> TorqueLimit {
    let n = dof_name;
    let spine = [
        "l4l5_", "t12l1_", "t6t7_", "t1t2_", "l1l2_", "l2l3_", "l3l4_", "l5s1_",
    ]
    .iter()
    .any(|s| n.starts_with(s));
    let table: [(bool, f64); 10] = [
        (spine && n.ends_with("_flexion"), 250.0),
        (spine && n.ends_with("_lateral_bending"), 200.0),
        (spine && n.ends_with("_axial_rotation"), 100.0),
        (n.contains("clavicle"), 100.0),
        (n.ends_with("shoulder_flexion"), 110.0),
        (n.ends_with("shoulder_abduction"), 100.0),
        (n.ends_with("shoulder_internal_rotation"), 60.0),
        (n.ends_with("elbow_flexion"), 80.0),
        (n.ends_with("forearm_pronation"), 12.0),
        (n.contains("wrist"), 20.0),
    ];
    let v = table
        .iter()
        .find(|(hit, _)| *hit)
        .map_or(100.0, |(_, v)| *v);
    TorqueLimit::symmetric(v)
}

/// The source a torque limit reports where no population strength is used.
pub const NOMINAL_TORQUE_LIMIT: &str = "nominal (no population strength data)";

/// Torque limits from population strength where published data exist
/// ([`skeleton::strength::population_strengths`], the table the ergonomic assessment uses):
/// per DOF, the upper limit is the strength in the direction of positive torque and the
/// lower limit minus that in the negative direction (an angle-dependent strength at its
/// best angle: the limits are constant along the motion); a direction without data keeps
/// [`default_torque_limit`]'s nominal value. Returns the limits and, per DOF, their source
/// (positive direction first when the two differ).
pub fn population_torque_limits(
    dof_names: &[String],
    sex: skeleton::Sex,
    mass_kg: f64,
    stature_m: f64,
) -> (Vec<TorqueLimit>, Vec<String>) {
    let rows = skeleton::strength::population_strengths(sex, mass_kg, stature_m);
    let mut limits = Vec::with_capacity(dof_names.len());
    let mut sources = Vec::with_capacity(dof_names.len());
    for name in dof_names {
        let mut limit = default_torque_limit(name);
        let mut source = NOMINAL_TORQUE_LIMIT.to_string();
        if let Some(r) = rows.iter().find(|r| r.dof == name.as_str()) {
            let pos = r.positive_strength.map(|l| l.peak()).filter(|v| *v > 0.0);
            let neg = r.negative_strength.map(|l| l.peak()).filter(|v| *v > 0.0);
            if let Some(v) = pos {
                limit.upper_nm = v;
            }
            if let Some(v) = neg {
                limit.lower_nm = -v;
            }
            let side = |dir: &str, has: bool| {
                if has {
                    format!("{dir}: {}", r.source)
                } else {
                    format!("{dir}: {NOMINAL_TORQUE_LIMIT}")
                }
            };
            if pos.is_some() && neg.is_some() {
                source = r.source.to_string();
            } else if pos.is_some() || neg.is_some() {
                source = format!(
                    "{}; {}",
                    side(r.positive, pos.is_some()),
                    side(r.negative, neg.is_some())
                );
            }
        }
        limits.push(limit);
        sources.push(source);
    }
    (limits, sources)
}

/// A carried load: a point mass rigidly held at a point of a body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandLoad {
    /// The joint whose body holds it.
    pub joint: usize,
    /// Where, in that joint's frame (m).
    pub point_in_joint: DVec3,
    /// Its mass (kg).
    pub mass_kg: f64,
}

/// A path constraint: a body point at a world position at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViaPoint {
    /// Time (s), within `[0, T]`.
    pub time_s: f64,
    /// The body point's joint.
    pub joint: usize,
    /// The point in that joint's frame (m).
    pub point_in_joint: DVec3,
    /// Where it must be (world, m).
    pub target: DVec3,
}

/// A collision sphere of a motion problem, moving with a joint of the model or fixed in the
/// world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSphere {
    /// The joint it moves with; `None`: fixed in the world (a body part that the motion's DOF
    /// do not move, e.g. the pelvis and thighs of the upper-body model).
    pub joint: Option<usize>,
    /// Centre in that joint's frame, or in the world when fixed (m).
    pub center: DVec3,
    /// Radius (m).
    pub radius_m: f64,
}

/// Collision spheres and the pairs of them (indices) to keep apart.
pub type CollisionSet = (Vec<MotionSphere>, Vec<(usize, usize)>);

/// The self-collision spheres and pairs of a reduced model (e.g.
/// [`skeleton::sample_models::upper_body_21`]) built from `full` with every DOF not in
/// `reduced` locked at `q_locked`: every sphere of `full` either moves with the nearest kept
/// joint at or above it, or is fixed in the world when no kept joint lies above it (the
/// pelvis and legs of the upper body); the pairs are `full`'s self-collision pairs (spheres
/// on segments more than two steps apart) whose spheres can move relative to each other (not
/// carried by the same kept joint, not both fixed) and of which at least one sits on a body
/// that a kept DOF moves directly (the sphere's joint in `full` is a kept DOF: the trunk and
/// the right arm of the upper body). Pairs between two bodies whose own DOF are locked (the
/// left hand against the left thigh, which a real left arm would move out of the way) are
/// left out: the reduction, not the task, would make them collide.
///
/// Errors: `q_locked` does not fit `full`, or a DOF of `reduced` is not in `full`.
pub fn reduced_collision_set(
    full: &Model,
    reduced: &Model,
    q_locked: &[f64],
) -> Result<CollisionSet, MotionError> {
    let mut data = Data::new(full);
    forward_kinematics(full, &mut data, q_locked)?;
    let mut owner: Vec<Option<usize>> = vec![None; full.nv()];
    for i in 0..full.nv() {
        owner[i] = match reduced.dof_index(&full.dof_names[i]) {
            Ok(r) => Some(r),
            Err(_) => {
                let p = full.parents[i];
                if p == skeleton::model::NO_PARENT {
                    None
                } else {
                    owner[p]
                }
            }
        };
    }
    for name in &reduced.dof_names {
        full.dof_index(name)?;
    }
    let mut rdata = Data::new(reduced);
    forward_kinematics(reduced, &mut rdata, &vec![0.0; reduced.nv()])?;
    let spheres: Vec<MotionSphere> = full
        .spheres
        .iter()
        .map(|sp| {
            let world = data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint);
            let joint = owner[sp.joint];
            MotionSphere {
                joint,
                center: match joint {
                    Some(r) => rdata.world_from_joint[r].inverse().transform_point3(world),
                    None => world,
                },
                radius_m: sp.radius_m,
            }
        })
        .collect();
    let pairs = full
        .collision_pairs
        .iter()
        .map(|&(a, b)| (a as usize, b as usize))
        .filter(|&(a, b)| {
            let (ja, jb) = (spheres[a].joint, spheres[b].joint);
            let own = |s: usize| {
                reduced
                    .dof_index(&full.dof_names[full.spheres[s].joint])
                    .is_ok()
            };
            !(ja.is_none() && jb.is_none()) && ja != jb && (own(a) || own(b))
        })
        .collect();
    Ok((spheres, pairs))
}

/// Most control points per joint of a motion: with the 21-DOF upper body the SQP's dense
/// matrices stay under about 20 MB.
pub const MAX_CONTROL_POINTS: usize = 60;

/// Most intervals of a motion's time grid (duration / time step).
pub const MAX_GRID_INTERVALS: usize = 2000;

/// Everything that defines a motion problem.
#[derive(Debug, Clone)]
pub struct MotionSpec {
    /// The model (without the load; its stiffness and neutral posture enter the torques).
    pub model: Model,
    /// The carried load, added to the model as a point mass.
    pub load: Option<HandLoad>,
    /// Body mass `W` for the basal rate (kg): the whole body's, not the model's.
    pub body_mass_kg: f64,
    /// Duration `T` (s).
    pub duration_s: f64,
    /// Grid step (s); `T / dt` must be a whole number.
    pub time_step_s: f64,
    /// Control points per joint: at least 5 (or 7 with `static_ends`), since the end
    /// postures fix two (three) at each end.
    pub control_points: usize,
    /// Start and end in static equilibrium: zero end accelerations as well as velocities
    /// (three tied control points at each end instead of two), so that the end torques are
    /// the static holding torques of the end postures. Default true.
    pub static_ends: bool,
    /// Posture at `t = 0` (length `nv`, within the ranges).
    pub q_initial: Vec<f64>,
    /// Posture at `t = T`.
    pub q_final: Vec<f64>,
    /// Hand (or other point) positions at given times.
    pub via: Vec<ViaPoint>,
    /// Torque limits per DOF (length `nv`).
    pub torque_limits: Vec<TorqueLimit>,
    /// Where each torque limit comes from (length `nv`): a population-strength source, the
    /// scene, or [`NOMINAL_TORQUE_LIMIT`].
    pub torque_limit_sources: Vec<String>,
    /// Sharpness `beta` of the smooth maximum of the torque-limit constraints. Default 100.
    pub torque_limit_sharpness: f64,
    /// The objective.
    pub objective: MotionObjective,
    /// Collision spheres for self-collision (see [`reduced_collision_set`]); empty: none.
    pub spheres: Vec<MotionSphere>,
    /// Sphere pairs (indices into `spheres`) that must not interpenetrate at the grid times.
    /// Pairs that touch at an end posture (distance below 1.03 times the sum of the radii)
    /// are left out, since the end postures are given.
    pub collision_pairs: Vec<(usize, usize)>,
    /// Sharpness `beta` of the smooth maximum of the collision constraints. Default 300 (on
    /// the 9 kg lift 20 % faster than 100, with the same motion to 0.1 % in energy).
    pub collision_sharpness: f64,
    /// Clearance required between the spheres of a pair at the grid times, on top of the sum
    /// of their radii (m): the margin keeps the spheres apart between the grid points too.
    /// Default 0.005.
    pub collision_margin_m: f64,
    /// A pair is constrained once its clearance comes within this distance (m) somewhere on
    /// the grid, at the initial guess or at a solution (see [`solve_motion`]). Default 0.2:
    /// on the 9 kg lift 10 cm left out the forearm-pelvis pair that the solution then hit,
    /// and the second round doubled the solve time.
    pub collision_activation_m: f64,
    /// Double support ([`stance`]): both feet pinned where the initial posture puts them, the
    /// legs following the pelvis, the ground's reaction balanced over the feet. `None`: the
    /// model's root is fixed in the world (the upper body). Default `None`.
    pub stance: Option<StanceSpec>,
}

impl MotionSpec {
    /// A spec for `model` with default objective and torque limits ([`default_torque_limit`]),
    /// no load and no via points.
    pub fn new(
        model: Model,
        body_mass_kg: f64,
        duration_s: f64,
        time_step_s: f64,
        control_points: usize,
        q_initial: Vec<f64>,
        q_final: Vec<f64>,
    ) -> Self {
        let torque_limits = model
            .dof_names
            .iter()
            .map(|n| default_torque_limit(n))
            .collect();
        let torque_limit_sources = vec![NOMINAL_TORQUE_LIMIT.to_string(); model.nv()];
        Self {
            model,
            load: None,
            body_mass_kg,
            duration_s,
            time_step_s,
            control_points,
            static_ends: true,
            q_initial,
            q_final,
            via: Vec::new(),
            torque_limits,
            torque_limit_sources,
            torque_limit_sharpness: 100.0,
            objective: MotionObjective::default(),
            spheres: Vec::new(),
            collision_pairs: Vec::new(),
            collision_sharpness: 300.0,
            collision_margin_m: 0.005,
            collision_activation_m: 0.2,
            stance: None,
        }
    }
}

/// Step of the central differences in `q` (rad).
const FD_STEP_Q: f64 = 2e-5;
/// Step of the (exact) central differences in `qd` (rad/s).
const FD_STEP_QD: f64 = 1.0;
/// Step of the forward differences in `q` (rad).
const FD_STEP_Q_FORWARD: f64 = 1e-7;
/// Step of the forward differences in `qd` (rad/s).
const FD_STEP_QD_FORWARD: f64 = 1e-6;

/// The motion-prediction NLP for [`SqpSolver`] (see the module documentation).
#[derive(Debug, Clone)]
pub struct MotionProblem {
    model: Model,
    spec: MotionSpec,
    spline: BSpline,
    n: usize,
    nc: usize,
    /// Control points tied to each end posture (2, or 3 with static ends).
    tie: usize,
    nf: usize,
    times: Vec<f64>,
    weights: Vec<f64>,
    basis: Vec<BasisAt>,
    via_basis: Vec<BasisAt>,
    basal_w: f64,
    f_scale: f64,
    data: Data,
    ctrl: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    tau: Vec<f64>,
    lse: Vec<f64>,
    qbuf: Vec<f64>,
    /// The partial derivatives of the torques at one grid point, and their workspace.
    partials: Partials,
    phi_tau: Vec<f64>,
    phi_qd: Vec<f64>,
    jac3: Vec<DVec3>,
    /// The torque-limit rows of the inequality Jacobian, transposed (`nx x nv`).
    jac_tau_t: Vec<f64>,
    /// The spec's self-collision pairs ([`MotionSpec::collision_pairs`]): each has a row
    /// (`nv + p`) of the inequalities, constant 1 until it is constrained, so that the
    /// dimensions never change, not even when the end postures do.
    candidates: Vec<(usize, usize)>,
    /// The DOF that move one sphere of pair `p` and not the other (a DOF that moves both
    /// moves them rigidly together and leaves their distance): `pair_dofs[pair_dof_start[p]..
    /// pair_dof_start[p + 1]]`.
    pair_dofs: Vec<usize>,
    pair_dof_start: Vec<usize>,
    /// Whether each pair is apart at both end postures (only those can be constrained).
    eligible: Vec<bool>,
    /// Whether each pair is constrained (only eligible ones are).
    active: Vec<bool>,
    /// The collision grid: the time grid and its midpoints (the spheres move fast enough
    /// that the time grid alone lets them pass through each other between grid points).
    collision_basis: Vec<BasisAt>,
    /// Sphere centres on the collision grid (world), `n_collision_grid x n_spheres`.
    sphere_pos: Vec<DVec3>,
    /// The collision rows' workspace (its own, so that they are built beside the torques').
    coll: CollisionScratch,
    /// Softmax weight times `d r / d |d|^2` of every pair and grid point, `n_grid x n_pairs`.
    col_w: Vec<f64>,
    last_energy: EnergyBreakdown,
    /// The double support, when the spec asks for it.
    stance: Option<Stance>,
    /// First variable of each DOF's free control points (`usize::MAX` for a leg DOF of the
    /// double support, which is not a variable).
    var0: Vec<usize>,
    /// Number of DOF with variables.
    n_spline: usize,
    /// RNEA's torques on the grid, before the ground's reaction (`n_grid x nv`).
    tau_raw: Vec<f64>,
    /// With double support, per grid point: the closure and the ground wrench.
    closures: Vec<Closure>,
    wrench: Vec<[f64; 6]>,
    /// Softmax weights of the double support's rows, `n_grid x rows`.
    stance_w: Vec<f64>,
    /// Postures on the collision grid (`n_collision_grid x nv`), and their closures.
    coll_q: Vec<f64>,
    /// With double support, the grid's and the collision grid's postures of the last
    /// evaluation that succeeded: each evaluation starts the legs' inverse kinematics from
    /// them, so that a failed trial point (legs out of reach) cannot lead the next one astray.
    legs_start: Vec<f64>,
    coll_legs_start: Vec<f64>,
    coll_closures: Vec<Closure>,
    /// The control points of the grid's values (postures, rates, torques, closures, sphere
    /// centres) when they are current: a derivative evaluation at the point the line search
    /// took reuses the values its trial computed.
    values_ctrl: Vec<f64>,
    values_current: bool,
    /// Supply [`MotionProblem::gauss_newton_diagonal`] as the initial Hessian. Default true.
    pub use_diagonal: bool,
    /// How `d tau / d q` and `d tau / d qd` are computed. Default analytic.
    pub derivatives: TorqueDerivatives,
}

/// The partial derivatives of RNEA at one grid point (`mass = d tau/d qdd`,
/// `dqd = d tau/d qd`, `dq = d tau/d q`, column-major by input: `d[j * n + i] = d tau_i / d x_j`)
/// and their workspace.
#[derive(Debug, Clone)]
struct Partials {
    data: Data,
    der: RneaDerivatives,
    mass: Vec<f64>,
    dq: Vec<f64>,
    dqd: Vec<f64>,
    tp: Vec<f64>,
    tm: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// With double support: the closure's derivatives, the ground wrench's derivatives
    /// (`dw[x][j * 6 + r]`, x = q, qd, qdd), the objective's extra `d phi / d q` through the
    /// legs' velocities, and workspaces.
    kd: ClosureDerivatives,
    dw: [Vec<f64>; 3],
    phi_q: Vec<f64>,
    work: Data,
    scratch: Vec<f64>,
}

/// The workspace of the collision rows of the inequality Jacobian.
#[derive(Debug, Clone)]
struct CollisionScratch {
    data: Data,
    q: Vec<f64>,
    /// Jacobians of the sphere centres at one grid point, `n_spheres x nv`.
    jac: Vec<DVec3>,
    used: Vec<bool>,
}

/// The sizes of a motion problem: DOF, control points per joint, free ones, tied ones.
#[derive(Debug, Clone, Copy)]
struct Dims {
    n: usize,
    nc: usize,
    nf: usize,
    tie: usize,
}

/// The free control points a basis at a grid point weighs: (column offset, the basis
/// values and its two derivatives), at most four.
fn free_points(b: &BasisAt, d: Dims) -> ([(usize, [f64; 3]); 4], usize) {
    let mut free = [(0usize, [0.0f64; 3]); 4];
    let mut nfree = 0;
    for c in 0..4 {
        let cc = b.first + c;
        if (d.tie..d.nc - d.tie).contains(&cc) {
            free[nfree] = (cc - d.tie, [b.n[0][c], b.n[1][c], b.n[2][c]]);
            nfree += 1;
        }
    }
    (free, nfree)
}

/// How [`MotionProblem`] computes the partial derivatives `d tau / d q` and `d tau / d qd` of
/// the torques (`d tau / d qdd` is always the exact mass matrix).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TorqueDerivatives {
    /// Analytic ([`skeleton::rnea_derivatives`]): one RNEA pass and one tangent pass per
    /// input over its subtree.
    #[default]
    Analytic,
    /// Forward differences of RNEA: `nv` forward-kinematics and `2 nv` RNEA passes.
    ForwardDifferences,
    /// Central differences of RNEA: twice the cost of forward differences.
    CentralDifferences,
}

/// The parts of the metabolic energy of a trajectory (J), integrated on the grid with the
/// exact absolute values; `objective_j` is the smoothed total that is minimised.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyBreakdown {
    /// `int sum_i |tau_i qd_i| dt`.
    pub mechanical_j: f64,
    /// `int sum_i h_mi |tau_i| dt`.
    pub heat_j: f64,
    /// `B T`.
    pub basal_j: f64,
    /// The sum of the three.
    pub total_j: f64,
    /// The same with the smoothed absolute values (the objective).
    pub objective_j: f64,
    /// `int sum_i tau_i^2 dt` (N² m² s), whatever the objective.
    pub torque_squared: f64,
}

impl MotionProblem {
    /// Checks `spec` and lays out the problem (allocates).
    ///
    /// Errors: dimensions that do not fit the model, end postures outside the ranges, a grid
    /// step that does not divide the duration, fewer than 5 control points, torque limits that
    /// do not bracket zero, via points outside `[0, T]`, a bad load.
    pub fn new(spec: MotionSpec) -> Result<MotionProblem, MotionError> {
        let base = &spec.model;
        let n = base.nv();
        if n == 0 {
            return invalid("the model has no DOF");
        }
        for (what, v) in [("q_initial", &spec.q_initial), ("q_final", &spec.q_final)] {
            check_end_posture(base, what, v)?;
        }
        if spec.torque_limits.len() != n {
            return invalid(format!(
                "{} torque limits for {n} DOF",
                spec.torque_limits.len()
            ));
        }
        if let Some((i, _)) = spec.torque_limits.iter().enumerate().find(|(_, l)| {
            !(l.lower_nm.is_finite() && l.upper_nm.is_finite() && l.lower_nm < 0.0)
                || l.upper_nm <= 0.0
        }) {
            return invalid(format!(
                "torque limits of {} must be finite with lower < 0 < upper",
                base.dof_names[i]
            ));
        }
        if !(spec.torque_limit_sharpness.is_finite() && spec.torque_limit_sharpness > 0.0) {
            return invalid("torque_limit_sharpness must be positive");
        }
        if !(spec.body_mass_kg.is_finite() && spec.body_mass_kg > 0.0) {
            return invalid("body mass must be positive");
        }
        let tie = if spec.static_ends { 3 } else { 2 };
        if spec.control_points < 2 * tie + 1 {
            return invalid(format!(
                "at least {} control points per joint are needed",
                2 * tie + 1
            ));
        }
        if spec.control_points > MAX_CONTROL_POINTS {
            return invalid(format!(
                "{} control points per joint: at most {MAX_CONTROL_POINTS} (the dense SQP's \
                 memory grows with the square of their number)",
                spec.control_points
            ));
        }
        let spline = BSpline::new(spec.control_points, spec.duration_s)
            .ok_or_else(|| MotionError::Invalid("duration must be finite and positive".into()))?;
        let dt = spec.time_step_s;
        if !(dt.is_finite() && dt > 0.0) {
            return invalid("time step must be positive");
        }
        let intervals_f = spec.duration_s / dt;
        let intervals = intervals_f.round();
        if intervals < 1.0 || (intervals_f - intervals).abs() > 1e-6 * intervals.max(1.0) {
            return invalid(format!(
                "the time step {dt} s does not divide the duration {} s",
                spec.duration_s
            ));
        }
        if intervals > MAX_GRID_INTERVALS as f64 {
            return invalid(format!(
                "{intervals} grid intervals (duration / time step): at most {MAX_GRID_INTERVALS}"
            ));
        }
        let intervals = intervals as usize;
        let nk = intervals + 1;
        let h = spec.duration_s / intervals as f64;
        let times: Vec<f64> = (0..nk)
            .map(|k| {
                if k == intervals {
                    spec.duration_s
                } else {
                    k as f64 * h
                }
            })
            .collect();
        let weights = quadrature_weights(nk, h);
        let basis = times.iter().map(|&t| spline.basis(t)).collect();
        for v in &spec.via {
            if !(v.time_s.is_finite() && (0.0..=spec.duration_s).contains(&v.time_s)) {
                return invalid(format!(
                    "a via point's time {} s is outside [0, T]",
                    v.time_s
                ));
            }
            if v.joint >= n || !v.point_in_joint.is_finite() || !v.target.is_finite() {
                return invalid("a via point has a bad joint or a non-finite point");
            }
        }
        let via_basis = spec.via.iter().map(|v| spline.basis(v.time_s)).collect();
        for sp in &spec.spheres {
            if sp.joint.is_some_and(|j| j >= n)
                || !sp.center.is_finite()
                || !(sp.radius_m.is_finite() && sp.radius_m > 0.0)
            {
                return invalid("a collision sphere has a bad joint, centre or radius");
            }
        }
        if spec
            .collision_pairs
            .iter()
            .any(|&(a, b)| a >= spec.spheres.len() || b >= spec.spheres.len() || a == b)
        {
            return invalid("a collision pair names a missing sphere (or one sphere twice)");
        }
        if !(spec.collision_sharpness.is_finite() && spec.collision_sharpness > 0.0) {
            return invalid("collision_sharpness must be positive");
        }
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if !non_negative(spec.collision_margin_m) || !non_negative(spec.collision_activation_m) {
            return invalid("collision_margin_m and collision_activation_m must be non-negative");
        }
        let model = match spec.load {
            Some(l) => base.with_point_mass(l.joint, l.point_in_joint, l.mass_kg)?,
            None => base.clone(),
        };
        let basal_w = match spec.objective {
            MotionObjective::MetabolicEnergy(p) => {
                for (what, v) in [
                    ("heat_rate", p.heat_rate),
                    ("power_smoothing_w", p.power_smoothing_w),
                    ("torque_smoothing_nm", p.torque_smoothing_nm),
                ] {
                    if !(v.is_finite() && v >= 0.0) {
                        return invalid(format!("{what} must be finite and non-negative"));
                    }
                }
                match p.basal_rate_w {
                    Some(b) if b.is_finite() && b >= 0.0 => b,
                    Some(_) => return invalid("basal_rate_w must be finite and non-negative"),
                    None => basal_rate_w(spec.body_mass_kg),
                }
            }
            MotionObjective::TorqueSquared => 0.0,
        };
        let nc = spec.control_points;
        let data = Data::new(&model);
        let stance = match spec.stance {
            Some(st) => Some(Stance::new(&model, st, &spec.q_initial, &spec.q_final)?),
            None => None,
        };
        let mut var0 = vec![0usize; n];
        let mut n_spline = 0;
        for (j, v) in var0.iter_mut().enumerate() {
            if stance.as_ref().is_some_and(|st| st.dependent[j]) {
                *v = usize::MAX;
            } else {
                *v = n_spline * (nc - 2 * tie);
                n_spline += 1;
            }
        }
        if let Some(st) = &stance {
            for v in &spec.via {
                if (0..n).any(|j| st.dependent[j] && model.is_ancestor_or_self(j, v.joint)) {
                    return invalid(
                        "a via point on a leg: the double support moves the legs, not the path",
                    );
                }
            }
        }
        let nkc = 2 * nk - 1;
        let n_stance_rows = stance.as_ref().map_or(0, Stance::n_rows);
        let mut q_grid = vec![0.0; nk * n];
        let mut coll_q = vec![0.0; nkc * n];
        for row in q_grid.chunks_mut(n).chain(coll_q.chunks_mut(n)) {
            row.copy_from_slice(&spec.q_initial);
        }
        let mut p = MotionProblem {
            legs_start: q_grid.clone(),
            coll_legs_start: coll_q.clone(),
            stance,
            var0,
            n_spline,
            tau_raw: vec![0.0; nk * n],
            closures: vec![Closure::default(); nk],
            wrench: vec![[0.0; 6]; nk],
            stance_w: vec![0.0; nk * n_stance_rows],
            coll_q,
            coll_closures: vec![Closure::default(); nkc],
            n,
            nc,
            tie,
            nf: nc - 2 * tie,
            times,
            weights,
            basis,
            via_basis,
            basal_w,
            f_scale: 1.0,
            data,
            ctrl: vec![0.0; n * nc],
            values_ctrl: vec![0.0; n * nc],
            values_current: false,
            q: q_grid,
            qd: vec![0.0; nk * n],
            qdd: vec![0.0; nk * n],
            tau: vec![0.0; nk * n],
            lse: vec![0.0; nk * n],
            qbuf: vec![0.0; n],
            partials: Partials {
                data: Data::new(&model),
                der: RneaDerivatives::new(&model),
                mass: vec![0.0; n * n],
                dq: vec![0.0; n * n],
                dqd: vec![0.0; n * n],
                tp: vec![0.0; n],
                tm: vec![0.0; n],
                q: vec![0.0; n],
                qd: vec![0.0; n],
                kd: ClosureDerivatives::default(),
                dw: [vec![0.0; 6 * n], vec![0.0; 6 * n], vec![0.0; 6 * n]],
                phi_q: vec![0.0; n],
                work: Data::new(&model),
                scratch: vec![0.0; n],
            },
            phi_tau: vec![0.0; n],
            phi_qd: vec![0.0; n],
            jac3: vec![DVec3::ZERO; n],
            jac_tau_t: vec![0.0; n * n_spline * (nc - 2 * tie)],
            candidates: Vec::new(),
            pair_dofs: Vec::new(),
            pair_dof_start: Vec::new(),
            eligible: Vec::new(),
            active: Vec::new(),
            collision_basis: (0..nkc)
                .map(|i| spline.basis(spec.duration_s * i as f64 / (2 * nk - 2).max(1) as f64))
                .collect(),
            sphere_pos: vec![DVec3::ZERO; nkc * spec.spheres.len()],
            coll: CollisionScratch {
                data: Data::new(&model),
                q: vec![0.0; n],
                jac: vec![DVec3::ZERO; n * spec.spheres.len()],
                used: vec![false; spec.spheres.len()],
            },
            col_w: Vec::new(),
            last_energy: EnergyBreakdown::default(),
            use_diagonal: true,
            derivatives: TorqueDerivatives::Analytic,
            spline,
            model,
            spec,
        };
        p.select_collision_pairs()?;
        if p.stance.is_some() && p.spec.static_ends {
            // The end postures are given, at rest: they must stand in balance.
            p.set_control_points(&p.initial_guess());
            p.evaluate_values()?;
            if let Some(st) = &p.stance {
                for (what, k) in [("initial", 0), ("final", p.times.len() - 1)] {
                    let (cop, _) = st.centre_of_pressure(&p.wrench[k]);
                    let inside = st.inside_distance(cop);
                    if inside < st.spec.cop_margin_m - 1e-9 {
                        return invalid(format!(
                            "the {what} posture is out of balance: its centre of pressure \
                             ({:.3}, {:.3}) m is {:.1} mm inside the support polygon, less than \
                             the margin of {:.1} mm",
                            cop[0],
                            cop[1],
                            inside * 1e3,
                            st.spec.cop_margin_m * 1e3
                        ));
                    }
                }
            }
        }
        // Scale the objective to about 1 at the initial guess.
        let x0 = p.initial_guess();
        p.activate_collision_pairs(&x0)?;
        if p.evaluate_values().is_ok() {
            let f = p.objective_value();
            if f.is_finite() && f.abs() > 1e-12 {
                p.f_scale = 1.0 / f.abs();
            }
        }
        Ok(p)
    }

    /// The spec it was built from, with the edits since ([`MotionProblem::set_via_target`],
    /// [`MotionProblem::set_end_postures`]).
    pub fn spec(&self) -> &MotionSpec {
        &self.spec
    }

    /// Moves via point `i` to `target` (world, m). The problem keeps its dimensions and its
    /// objective scale, so a solver's state stays valid for a warm re-plan
    /// ([`MotionPlanner`]).
    ///
    /// Errors: no via point `i`, a non-finite target.
    pub fn set_via_target(&mut self, i: usize, target: DVec3) -> Result<(), MotionError> {
        if !target.is_finite() {
            return invalid("a via point's target must be finite");
        }
        self.values_current = false;
        let Some(v) = self.spec.via.get_mut(i) else {
            return invalid(format!(
                "no via point {i} (the motion has {})",
                self.spec.via.len()
            ));
        };
        v.target = target;
        Ok(())
    }

    /// Replaces the end postures (the control points tied to each end). The dimensions stay:
    /// self-collision pairs that touch at a new end posture are no longer constrained, and
    /// pairs apart at both may be constrained again by the next solve. The objective scale
    /// stays (it scales, it does not move, the optimum).
    ///
    /// Errors: postures of the wrong length, non-finite or outside the ranges (nothing is
    /// changed then).
    pub fn set_end_postures(
        &mut self,
        q_initial: &[f64],
        q_final: &[f64],
    ) -> Result<(), MotionError> {
        check_end_posture(&self.spec.model, "q_initial", q_initial)?;
        check_end_posture(&self.spec.model, "q_final", q_final)?;
        self.values_current = false;
        if let (Some(old), Some(spec)) = (&self.stance, self.spec.stance) {
            let st = Stance::new(&self.model, spec, q_initial, q_final)?;
            let moved = old
                .legs
                .iter()
                .zip(&st.legs)
                .any(|(a, b)| (a.target.translation - b.target.translation).length() > 1e-9);
            if moved || st.rows.len() != old.rows.len() {
                return invalid("an end posture moves the pinned feet");
            }
            self.stance = Some(st);
        }
        self.spec.q_initial.copy_from_slice(q_initial);
        self.spec.q_final.copy_from_slice(q_final);
        self.select_collision_pairs()
    }

    /// Moves the free control points `x` of a motion between the end postures `old` (initial,
    /// final) to the current end postures, as the initial guess moves them: each joint's
    /// control point shifts by the change of its initial angle times `1 - s` and of its final
    /// angle times `s`, with the smoothstep `s` of its Greville abscissa; clamped to the
    /// ranges. The warm start of a re-plan after an end posture moved.
    pub fn shift_to_end_postures(&self, x: &mut [f64], old_initial: &[f64], old_final: &[f64]) {
        let t_end = self.spline.duration();
        for j in 0..self.n.min(old_initial.len()).min(old_final.len()) {
            let da = self.spec.q_initial[j] - old_initial[j];
            let db = self.spec.q_final[j] - old_final[j];
            for c in self.tie..self.nc - self.tie {
                let s = self.spline.greville(c) / t_end;
                let s = s * s * (3.0 - 2.0 * s);
                if self.var0[j] == usize::MAX {
                    continue;
                }
                if let Some(v) = x.get_mut(self.var0[j] + c - self.tie) {
                    *v = (*v + da * (1.0 - s) + db * s)
                        .clamp(self.spec.model.lower[j], self.spec.model.upper[j]);
                }
            }
        }
    }

    /// The self-collision pairs constrained now (indices into [`MotionSpec::spheres`]): the
    /// candidates that came within [`MotionSpec::collision_activation_m`] at the initial guess
    /// or at a solution of [`solve_motion`].
    pub fn collision_pairs(&self) -> Vec<(usize, usize)> {
        self.candidates
            .iter()
            .zip(&self.active)
            .filter_map(|(p, a)| a.then_some(*p))
            .collect()
    }

    /// The candidate pairs: those of the spec that do not touch at an end posture.
    pub fn collision_candidates(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.candidates
            .iter()
            .zip(&self.eligible)
            .filter_map(|(p, e)| e.then_some(*p))
    }

    /// Adds to the constrained pairs every candidate whose clearance comes within
    /// [`MotionSpec::collision_activation_m`] somewhere on the grid of the trajectory of `x`,
    /// and returns how many were added (the dimensions stay: each candidate has its row).
    pub fn activate_collision_pairs(&mut self, x: &[f64]) -> Result<usize, MotionError> {
        if x.len() != self.n_variables() || !x.iter().all(|v| v.is_finite()) {
            return invalid("the variables have the wrong length or are not finite");
        }
        self.set_control_points(x);
        self.evaluate_values()?;
        let ns = self.spec.spheres.len();
        let nk = self.collision_basis.len();
        let reach = self.spec.collision_activation_m + self.spec.collision_margin_m;
        let mut added = 0;
        for i in 0..self.candidates.len() {
            let (a, b) = self.candidates[i];
            if self.active[i] || !self.eligible[i] {
                continue;
            }
            let rr = self.spec.spheres[a].radius_m + self.spec.spheres[b].radius_m;
            let near = (0..nk).any(|k| {
                (self.sphere_pos[k * ns + a] - self.sphere_pos[k * ns + b]).length() - rr < reach
            });
            if near {
                self.active[i] = true;
                added += 1;
            }
        }
        Ok(added)
    }

    /// Marks the spec's pairs that are apart at both end postures as eligible (a pair that
    /// touches at an end is no longer constrained); the first call lays out one row per pair.
    fn select_collision_pairs(&mut self) -> Result<(), MotionError> {
        let ns = self.spec.spheres.len();
        let mut ends = vec![DVec3::ZERO; 2 * ns];
        for (e, q) in [&self.spec.q_initial, &self.spec.q_final]
            .into_iter()
            .enumerate()
        {
            forward_kinematics(&self.model, &mut self.data, q)?;
            for (s, sp) in self.spec.spheres.iter().enumerate() {
                ends[e * ns + s] = self.sphere_center(sp);
            }
        }
        if self.candidates.len() != self.spec.collision_pairs.len() {
            self.candidates = self.spec.collision_pairs.clone();
            self.active = vec![false; self.candidates.len()];
            self.col_w = vec![0.0; self.collision_basis.len() * self.candidates.len()];
            let moves = |sphere: usize, dof: usize| {
                self.spec.spheres[sphere]
                    .joint
                    .is_some_and(|j| self.model.is_ancestor_or_self(dof, j))
            };
            // With double support the root moves the legs through the closure, not rigidly;
            // the legs' own DOF are not variables.
            let root = |dof: usize| {
                self.stance
                    .as_ref()
                    .is_some_and(|st| st.root.contains(&dof))
            };
            self.pair_dofs.clear();
            self.pair_dof_start = vec![0];
            for &(a, b) in &self.candidates {
                for dof in 0..self.n {
                    if self.var0[dof] == usize::MAX {
                        continue;
                    }
                    if moves(a, dof) != moves(b, dof) || root(dof) {
                        self.pair_dofs.push(dof);
                    }
                }
                self.pair_dof_start.push(self.pair_dofs.len());
            }
        }
        let margin = self.spec.collision_margin_m;
        self.eligible = self
            .candidates
            .iter()
            .map(|&(a, b)| {
                let rr = self.spec.spheres[a].radius_m + self.spec.spheres[b].radius_m + margin;
                (0..2).all(|e| (ends[e * ns + a] - ends[e * ns + b]).length() >= 1.03 * rr)
            })
            .collect();
        for (a, e) in self.active.iter_mut().zip(&self.eligible) {
            *a &= *e;
        }
        Ok(())
    }

    /// A sphere's centre in the world at the last forward kinematics.
    #[inline]
    fn sphere_center(&self, sp: &MotionSphere) -> DVec3 {
        match sp.joint {
            Some(j) => self.data.world_from_joint[j].transform_point3(sp.center),
            None => sp.center,
        }
    }

    /// Collision constraint values `1 - smax_k (R / |d_k|)^2` per pair from the last
    /// evaluation (the squared ratio of the sum of the radii and the margin `R` to the
    /// distance of the centres, below 1 when apart); leaves the softmax weights times `d r / d |d|^2` in
    /// `col_w`.
    fn collision_constraints(&mut self, out: &mut [f64]) {
        let ns = self.spec.spheres.len();
        let np = self.candidates.len();
        let nk = self.collision_basis.len();
        let beta = self.spec.collision_sharpness;
        for (p, &(a, b)) in self.candidates.iter().enumerate() {
            if !self.active[p] {
                out[p] = 1.0;
                for k in 0..nk {
                    self.col_w[k * np + p] = 0.0;
                }
                continue;
            }
            let rr = self.spec.spheres[a].radius_m
                + self.spec.spheres[b].radius_m
                + self.spec.collision_margin_m;
            let rr2 = rr * rr;
            let ratio = |k: usize| {
                let d2 = (self.sphere_pos[k * ns + a] - self.sphere_pos[k * ns + b])
                    .length_squared()
                    .max(1e-12);
                (rr2 / d2, -rr2 / (d2 * d2))
            };
            let mut rmax = f64::NEG_INFINITY;
            for k in 0..nk {
                rmax = rmax.max(ratio(k).0);
            }
            let mut sum = 0.0;
            for k in 0..nk {
                let e = (beta * (ratio(k).0 - rmax)).exp();
                sum += e;
                self.col_w[k * np + p] = e;
            }
            for k in 0..nk {
                let sigma = self.col_w[k * np + p] / sum;
                // Grid points far from the maximum carry no weight: skip their Jacobians.
                self.col_w[k * np + p] = if sigma < 1e-12 {
                    0.0
                } else {
                    sigma * ratio(k).1
                };
            }
            out[p] = 1.0 - (rmax + sum.ln() / beta);
        }
    }

    /// The model with the load added (the one whose torques are computed).
    pub fn loaded_model(&self) -> &Model {
        &self.model
    }

    /// The spline basis of the profiles.
    pub fn spline(&self) -> &BSpline {
        &self.spline
    }

    /// Grid times (s).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Quadrature weights of the grid (s): composite Simpson (trapezoid for an odd number of
    /// intervals).
    pub fn quadrature_weights(&self) -> &[f64] {
        &self.weights
    }

    /// Number of design variables, `nv (control_points - 4)` (`- 6` with static ends).
    pub fn n_variables(&self) -> usize {
        self.n_spline * self.nf
    }

    /// Objective scale: the solver minimises `f_scale * objective` (about 1 at the initial
    /// guess).
    pub fn objective_scale(&self) -> f64 {
        self.f_scale
    }

    /// The initial guess: each joint moves from its initial to its final angle along the
    /// smoothstep `3 s^2 - 2 s^3`, `s = t / T`, sampled at the Greville abscissae of the free
    /// control points.
    pub fn initial_guess(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.n_variables()];
        let t_end = self.spline.duration();
        for j in 0..self.n {
            if self.var0[j] == usize::MAX {
                continue;
            }
            let (a, b) = (self.spec.q_initial[j], self.spec.q_final[j]);
            for c in self.tie..self.nc - self.tie {
                let s = self.spline.greville(c) / t_end;
                let v = a + (b - a) * s * s * (3.0 - 2.0 * s);
                x[self.var0[j] + c - self.tie] =
                    v.clamp(self.spec.model.lower[j], self.spec.model.upper[j]);
            }
        }
        x
    }

    /// Whether the motion of variables `x` can be evaluated (with double support: the legs
    /// reach the feet at every grid time).
    pub fn evaluates(&mut self, x: &[f64]) -> bool {
        if x.len() != self.n_variables() || !x.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.set_control_points(x);
        self.evaluate_values().is_ok()
    }

    /// The full control points (joint-major, `nv x control_points`) for variables `x`.
    pub fn control_points(&mut self, x: &[f64]) -> &[f64] {
        self.set_control_points(x);
        &self.ctrl
    }

    fn set_control_points(&mut self, x: &[f64]) {
        let (nc, tie) = (self.nc, self.tie);
        for j in 0..self.n {
            let row = &mut self.ctrl[j * nc..(j + 1) * nc];
            let (a, b) = (self.spec.q_initial[j], self.spec.q_final[j]);
            row[..tie].fill(a);
            row[nc - tie..].fill(b);
            if self.var0[j] == usize::MAX {
                // A leg of the double support: no profile of its own (the legs follow the
                // pelvis); its control points are its end values.
                let s = nc / 2;
                row[..s].fill(a);
                row[s..].fill(b);
                continue;
            }
            for c in tie..nc - tie {
                row[c] = x.get(self.var0[j] + c - tie).copied().unwrap_or(f64::NAN);
            }
        }
    }

    /// Fills `q`, `qd`, `qdd`, `tau` on the grid from the current control points (with
    /// double support: the legs solved, the ground's reaction taken off the torques), and
    /// the postures and sphere centres on the collision grid.
    fn evaluate_values(&mut self) -> Result<(), SkeletonError> {
        if self.values_current && self.values_ctrl == self.ctrl {
            return Ok(());
        }
        // Partly overwritten until it succeeds.
        self.values_current = false;
        let (n, nc) = (self.n, self.nc);
        if self.stance.is_some() {
            self.q.copy_from_slice(&self.legs_start);
            self.coll_q.copy_from_slice(&self.coll_legs_start);
        }
        let MotionProblem {
            ref model,
            ref mut data,
            ref stance,
            ref basis,
            ref ctrl,
            ref var0,
            ref mut q,
            ref mut qd,
            ref mut qdd,
            ref mut tau,
            ref mut tau_raw,
            ref mut closures,
            ref mut wrench,
            ..
        } = *self;
        for (k, b) in basis.iter().enumerate() {
            let r = k * n..(k + 1) * n;
            for j in 0..n {
                if var0[j] == usize::MAX {
                    continue;
                }
                let [v, d, dd] = b.apply(&ctrl[j * nc..(j + 1) * nc]);
                q[k * n + j] = v;
                qd[k * n + j] = d;
                qdd[k * n + j] = dd;
            }
            match stance {
                Some(st) => {
                    // The legs start from their last solution at this time.
                    st.solve_legs(model, data, &mut q[r.clone()])?;
                    closures[k] =
                        st.leg_rates(model, data, &mut qd[r.clone()], &mut qdd[r.clone()])?;
                }
                None => forward_kinematics(model, data, &q[r.clone()])?,
            }
            rnea(
                model,
                data,
                &q[r.clone()],
                &qd[r.clone()],
                &qdd[r.clone()],
                &[],
                &mut tau_raw[r.clone()],
            )?;
            tau[r.clone()].copy_from_slice(&tau_raw[r.clone()]);
            if let Some(st) = stance {
                wrench[k] = st.apply_contact(&closures[k], &mut tau[r]);
            }
        }
        let ns = self.spec.spheres.len();
        if ns > 0 {
            for k in 0..self.collision_basis.len() {
                let b = self.collision_basis[k];
                let row = &mut self.coll_q[k * n..(k + 1) * n];
                for j in 0..n {
                    if self.var0[j] != usize::MAX {
                        row[j] = b.apply(&self.ctrl[j * nc..(j + 1) * nc])[0];
                    }
                }
                match &self.stance {
                    Some(st) => {
                        st.solve_legs(&self.model, &mut self.data, row)?;
                        self.coll_closures[k] = st.closure_legs(&self.model, &self.data)?;
                    }
                    None => forward_kinematics(&self.model, &mut self.data, row)?,
                }
                for s in 0..ns {
                    self.sphere_pos[k * ns + s] = self.sphere_center(&self.spec.spheres[s]);
                }
            }
        }
        self.last_energy = self.energy_of_grid();
        if self.stance.is_some() {
            self.legs_start.copy_from_slice(&self.q);
            self.coll_legs_start.copy_from_slice(&self.coll_q);
        }
        self.values_ctrl.copy_from_slice(&self.ctrl);
        self.values_current = true;
        Ok(())
    }

    /// The double support's rows (leg ranges, then balance) from the last evaluation; leaves
    /// their softmax weights (times `d r / d q` for the ranges) in `stance_w`.
    fn stance_constraints(&mut self, out: &mut [f64]) {
        let Some(st) = &self.stance else {
            return;
        };
        let n = self.n;
        let nk = self.times.len();
        let nr = st.n_rows();
        let beta = st.spec.leg_range_sharpness;
        for li in 0..12 {
            let dof = st.legs[li / 6].dofs[li % 6];
            let mid = 0.5 * (st.leg_upper[li] + st.leg_lower[li]);
            let half = 0.5 * (st.leg_upper[li] - st.leg_lower[li]);
            let ratio = |k: usize| {
                let u = (self.q[k * n + dof] - mid) / half;
                (u * u, 2.0 * u / half)
            };
            out[li] = 1.0 - smooth_max(beta, nk, ratio, (&mut self.stance_w, nr, li));
        }
        let beta = st.spec.balance_sharpness;
        for (e, row) in st.rows.iter().enumerate() {
            let g = |k: usize| {
                let w = &self.wrench[k];
                (0..6).map(|i| row.l[i] * w[i]).sum::<f64>() + row.offset
            };
            let gmin = (0..nk).map(g).fold(f64::INFINITY, f64::min);
            let mut sum = 0.0;
            for k in 0..nk {
                let v = (-beta * (g(k) - gmin)).exp();
                sum += v;
                self.stance_w[k * nr + 12 + e] = v;
            }
            for k in 0..nk {
                self.stance_w[k * nr + 12 + e] /= sum;
            }
            out[12 + e] = gmin - sum.ln() / beta;
        }
    }

    fn energy_of_grid(&self) -> EnergyBreakdown {
        let n = self.n;
        let mut e = EnergyBreakdown {
            basal_j: self.basal_w * self.spline.duration(),
            ..EnergyBreakdown::default()
        };
        let params = match self.spec.objective {
            MotionObjective::MetabolicEnergy(p) => p,
            MotionObjective::TorqueSquared => MetabolicParams {
                basal_rate_w: Some(0.0),
                ..MetabolicParams::default()
            },
        };
        let mut smooth = e.basal_j;
        for (k, w) in self.weights.iter().enumerate() {
            for i in 0..n {
                let t = self.tau[k * n + i];
                let v = self.qd[k * n + i];
                e.mechanical_j += w * (t * v).abs();
                e.heat_j += w * params.heat_rate * t.abs();
                smooth += w
                    * (smooth_abs(t * v, params.power_smoothing_w).0
                        + params.heat_rate * smooth_abs(t, params.torque_smoothing_nm).0);
                e.torque_squared += w * t * t;
            }
        }
        e.total_j = e.mechanical_j + e.heat_j + e.basal_j;
        e.objective_j = smooth;
        e
    }

    /// The objective (J or N² m² s, unscaled) of the last evaluation.
    fn objective_value(&self) -> f64 {
        match self.spec.objective {
            MotionObjective::MetabolicEnergy(_) => self.last_energy.objective_j,
            MotionObjective::TorqueSquared => self.last_energy.torque_squared,
        }
    }

    /// Torque-limit constraint values `1 - smax_k r_ik` (length `nv`) from the last
    /// evaluation; leaves the softmax weights times `dr/dtau` in `lse`.
    fn torque_limit_constraints(&mut self, out: &mut [f64]) {
        let n = self.n;
        let nk = self.times.len();
        let beta = self.spec.torque_limit_sharpness;
        for i in 0..n {
            let lim = self.spec.torque_limits[i];
            let ratio = |k: usize| lim.ratio_sq(self.tau[k * n + i]);
            out[i] = 1.0 - smooth_max(beta, nk, ratio, (&mut self.lse, n, i));
        }
    }

    /// Evaluates everything; `Err` leaves non-finite values for the solver.
    #[allow(clippy::too_many_arguments)]
    fn eval_inner(
        &mut self,
        x: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), SkeletonError> {
        let (n, nc, nf, tie) = (self.n, self.nc, self.nf, self.tie);
        let nx = self.n_variables();
        let nsr = self.stance.as_ref().map_or(0, Stance::n_rows);
        self.set_control_points(x);
        self.evaluate_values()?;
        *f = self.f_scale * self.objective_value();
        let (c_torque, c_rest) = c_ineq.split_at_mut(n);
        let (c_stance, c_collision) = c_rest.split_at_mut(nsr);
        self.torque_limit_constraints(c_torque);
        self.stance_constraints(c_stance);
        self.collision_constraints(c_collision);
        // Via points.
        for v in 0..self.spec.via.len() {
            let via = self.spec.via[v];
            let b = self.via_basis[v];
            for j in 0..n {
                // A via point is never on a leg of the double support, whose angles
                // (left at the initial posture's) do not move it.
                self.qbuf[j] = if self.var0[j] == usize::MAX {
                    self.spec.q_initial[j]
                } else {
                    b.apply(&self.ctrl[j * nc..(j + 1) * nc])[0]
                };
            }
            forward_kinematics(&self.model, &mut self.data, &self.qbuf)?;
            let p = point_jacobian(
                &self.model,
                &self.data,
                via.joint,
                via.point_in_joint,
                &mut self.jac3,
            );
            let d = p - via.target;
            c_eq[3 * v] = d.x;
            c_eq[3 * v + 1] = d.y;
            c_eq[3 * v + 2] = d.z;
            if want_derivatives {
                for j in 0..n {
                    if self.var0[j] == usize::MAX {
                        continue;
                    }
                    let col = self.jac3[j];
                    for c in 0..4 {
                        let cc = b.first + c;
                        if !(tie..nc - tie).contains(&cc) {
                            continue;
                        }
                        let xi = self.var0[j] + cc - tie;
                        let w = b.n[0][c];
                        jac_eq[(3 * v) * nx + xi] += col.x * w;
                        jac_eq[(3 * v + 1) * nx + xi] += col.y * w;
                        jac_eq[(3 * v + 2) * nx + xi] += col.z * w;
                    }
                }
            }
        }
        if !want_derivatives {
            return Ok(());
        }
        let d = Dims { n, nc, nf, tie };
        let MotionProblem {
            ref model,
            ref spec,
            ref basis,
            ref weights,
            f_scale,
            ref q,
            ref qd,
            ref qdd,
            ref tau,
            ref tau_raw,
            ref stance,
            ref closures,
            ref wrench,
            ref stance_w,
            ref var0,
            ref coll_q,
            ref coll_closures,
            ref lse,
            ref mut partials,
            ref mut phi_tau,
            ref mut phi_qd,
            ref mut jac_tau_t,
            ref candidates,
            ref pair_dofs,
            ref pair_dof_start,
            ref collision_basis,
            ref col_w,
            ref sphere_pos,
            ref mut coll,
            derivatives,
            ..
        } = *self;
        let (torque_jac, rest) = jac_ineq.split_at_mut(n * nx);
        let (stance_rows, collision_rows) = rest.split_at_mut(nsr * nx);
        let support = stance.as_ref().map(|st| StanceGrid {
            stance: st,
            closures,
            wrench,
            weights: stance_w,
            rows: stance_rows,
        });
        torque_rows(
            model,
            derivatives,
            spec.objective,
            basis,
            weights,
            f_scale,
            [q, qd, qdd, tau, tau_raw],
            lse,
            (d, var0),
            partials,
            (phi_tau, phi_qd),
            jac_tau_t,
            grad,
            support,
        )?;
        collision_jacobian(
            model,
            &spec.spheres,
            candidates,
            (pair_dofs, pair_dof_start),
            col_w,
            sphere_pos,
            (
                collision_basis,
                coll_q,
                stance.as_ref().map(|st| (st, &coll_closures[..])),
            ),
            (d, var0),
            coll,
            collision_rows,
        )?;
        for xi in 0..nx {
            for i in 0..n {
                torque_jac[i * nx + xi] += jac_tau_t[xi * n + i];
            }
        }
        Ok(())
    }

    /// The posture, velocities and accelerations at time `t` (clamped to `[0, T]`) of the
    /// motion of variables `x`; with double support the legs solved onto the feet (from the
    /// nearest grid point's legs of the last evaluation). Allocates.
    pub fn state_at(&mut self, x: &[f64], t: f64) -> Result<State, MotionError> {
        if x.len() != self.n_variables() || !x.iter().all(|v| v.is_finite()) || !t.is_finite() {
            return invalid("the variables have the wrong length or are not finite");
        }
        self.set_control_points(x);
        let n = self.n;
        let t = t.clamp(0.0, self.spline.duration());
        let b = self.spline.basis(t);
        let k = ((t / self.spline.duration()) * (self.times.len() - 1) as f64).round() as usize;
        let k = k.min(self.times.len() - 1);
        let mut q = self.q[k * n..(k + 1) * n].to_vec();
        let mut qd = vec![0.0; n];
        let mut qdd = vec![0.0; n];
        for j in 0..n {
            if self.var0[j] == usize::MAX {
                continue;
            }
            [q[j], qd[j], qdd[j]] = b.apply(&self.ctrl[j * self.nc..(j + 1) * self.nc]);
        }
        if let Some(st) = &self.stance {
            st.solve_legs(&self.model, &mut self.data, &mut q)?;
            st.leg_rates(&self.model, &self.data, &mut qd, &mut qdd)?;
        }
        Ok((q, qd, qdd))
    }

    /// The trajectory and its torques for variables `x` (e.g. the solution): grid times,
    /// `q`, `qd`, `qdd`, torques, energy and the torque-limit check on the grid and on a grid
    /// four times finer.
    pub fn trajectory(&mut self, x: &[f64]) -> Result<Trajectory, MotionError> {
        if x.len() != self.n_variables() || !x.iter().all(|v| v.is_finite()) {
            return invalid("the variables have the wrong length or are not finite");
        }
        self.set_control_points(x);
        self.evaluate_values()?;
        let n = self.n;
        let nk = self.times.len();
        let mut max_ratio = vec![0.0f64; n];
        for k in 0..nk {
            for i in 0..n {
                let r = self.spec.torque_limits[i].ratio(self.tau[k * n + i]);
                max_ratio[i] = max_ratio[i].max(r);
            }
        }
        let ns = self.spec.spheres.len();
        let mut min_grid = f64::INFINITY;
        for k in 0..self.collision_basis.len() {
            for (&(a, b), _) in self.candidates.iter().zip(&self.eligible).filter(|p| *p.1) {
                let (sa, sb) = (&self.spec.spheres[a], &self.spec.spheres[b]);
                let c = (self.sphere_pos[k * ns + a] - self.sphere_pos[k * ns + b]).length()
                    - sa.radius_m
                    - sb.radius_m;
                min_grid = min_grid.min(c);
            }
        }
        let mut min_fine = min_grid;
        let mut cop_m = Vec::new();
        let mut cop_margin = f64::INFINITY;
        if let Some(st) = &self.stance {
            for w in &self.wrench {
                let (p, _) = st.centre_of_pressure(w);
                cop_m.push(p);
                cop_margin = cop_margin.min(st.inside_distance(p));
            }
        }
        let mut cop_margin_fine = cop_margin;
        let mut feet_off = 0.0f64;
        // Between the grid points.
        let mut max_ratio_fine = max_ratio.clone();
        let fine = 4 * (nk - 1);
        let mut qf = self.spec.q_initial.clone();
        let mut qdf = vec![0.0; n];
        let mut qddf = vec![0.0; n];
        let mut tf = vec![0.0; n];
        for s in 0..=fine {
            let t = self.spline.duration() * s as f64 / fine as f64;
            let b = self.spline.basis(t);
            for j in 0..n {
                if self.var0[j] == usize::MAX {
                    continue;
                }
                let [v, d, dd] = b.apply(&self.ctrl[j * self.nc..(j + 1) * self.nc]);
                qf[j] = v;
                qdf[j] = d;
                qddf[j] = dd;
            }
            match &self.stance {
                Some(st) => {
                    // Between the grid points the pelvis may ask the legs for more than they
                    // reach: report how far the feet come off then, and skip the torques.
                    let closed = st.solve_legs(&self.model, &mut self.data, &mut qf).is_ok();
                    forward_kinematics(&self.model, &mut self.data, &qf)?;
                    feet_off = feet_off.max(st.feet_error(&self.data));
                    if !closed {
                        continue;
                    }
                    let cl = st.leg_rates(&self.model, &self.data, &mut qdf, &mut qddf)?;
                    rnea(&self.model, &mut self.data, &qf, &qdf, &qddf, &[], &mut tf)?;
                    let w = st.apply_contact(&cl, &mut tf);
                    let (p, _) = st.centre_of_pressure(&w);
                    cop_margin_fine = cop_margin_fine.min(st.inside_distance(p));
                }
                None => {
                    forward_kinematics(&self.model, &mut self.data, &qf)?;
                    rnea(&self.model, &mut self.data, &qf, &qdf, &qddf, &[], &mut tf)?;
                }
            }
            for i in 0..n {
                max_ratio_fine[i] = max_ratio_fine[i].max(self.spec.torque_limits[i].ratio(tf[i]));
            }
            for (&(a, b), _) in self.candidates.iter().zip(&self.eligible).filter(|p| *p.1) {
                let (sa, sb) = (&self.spec.spheres[a], &self.spec.spheres[b]);
                let c = (self.sphere_center(sa) - self.sphere_center(sb)).length()
                    - sa.radius_m
                    - sb.radius_m;
                min_fine = min_fine.min(c);
            }
        }
        let (min_clearance_m, min_clearance_fine_m) = if !self.eligible.contains(&true) {
            (None, None)
        } else {
            (Some(min_grid), Some(min_fine))
        };
        let mut via_error_m = 0.0f64;
        for (v, b) in self.spec.via.iter().zip(&self.via_basis) {
            for j in 0..n {
                qf[j] = if self.var0[j] == usize::MAX {
                    self.spec.q_initial[j]
                } else {
                    b.apply(&self.ctrl[j * self.nc..(j + 1) * self.nc])[0]
                };
            }
            forward_kinematics(&self.model, &mut self.data, &qf)?;
            let p = self.data.world_from_joint[v.joint].transform_point3(v.point_in_joint);
            via_error_m = via_error_m.max((p - v.target).length());
        }
        Ok(Trajectory {
            dof_names: self.model.dof_names.clone(),
            times_s: self.times.clone(),
            q: self.q.clone(),
            qd: self.qd.clone(),
            qdd: self.qdd.clone(),
            torques_nm: self.tau.clone(),
            energy: self.last_energy,
            max_torque_ratio: max_ratio,
            max_torque_ratio_fine: max_ratio_fine,
            via_error_m,
            min_clearance_m,
            min_clearance_fine_m,
            control_points: self.ctrl.clone(),
            cop_m,
            ground_wrench: if self.stance.is_some() {
                self.wrench.clone()
            } else {
                Vec::new()
            },
            cop_margin_m: self.stance.is_some().then_some(cop_margin),
            cop_margin_fine_m: self.stance.is_some().then_some(cop_margin_fine),
            feet_off_fine_m: self.stance.is_some().then_some(feet_off),
        })
    }
}

/// Adds the collision rows of the inequality Jacobian (`rows`: the rows after the torque
/// limits and the double support's, pair after pair), from the postures of the collision
/// grid (`postures`, with double support their closures) where a pair has weight (`col_w`,
/// from [`MotionProblem::collision_constraints`]).
#[allow(clippy::too_many_arguments)]
fn collision_jacobian(
    model: &Model,
    spheres: &[MotionSphere],
    candidates: &[(usize, usize)],
    pair_dofs: (&[usize], &[usize]),
    col_w: &[f64],
    sphere_pos: &[DVec3],
    postures: CollisionPostures<'_>,
    layout: (Dims, &[usize]),
    w: &mut CollisionScratch,
    rows: &mut [f64],
) -> Result<(), SkeletonError> {
    let (d, var0) = layout;
    let (n, nf) = (d.n, d.nf);
    let nx = rows.len() / candidates.len().max(1);
    let ns = spheres.len();
    let np = candidates.len();
    let (collision_basis, coll_q, support) = postures;
    for (k, b) in collision_basis.iter().enumerate() {
        let weights = &col_w[k * np..(k + 1) * np];
        if weights.iter().all(|v| *v == 0.0) {
            continue;
        }
        let (free, nfree) = free_points(b, d);
        let free = &free[..nfree];
        if free.is_empty() {
            continue;
        }
        w.used.fill(false);
        for (p, &(a, b)) in candidates.iter().enumerate() {
            if weights[p] != 0.0 {
                w.used[a] = true;
                w.used[b] = true;
            }
        }
        w.q.copy_from_slice(&coll_q[k * n..(k + 1) * n]);
        forward_kinematics(model, &mut w.data, &w.q)?;
        for (s, sp) in spheres.iter().enumerate() {
            if !w.used[s] {
                continue;
            }
            let cols = &mut w.jac[s * n..(s + 1) * n];
            match sp.joint {
                Some(j) => {
                    point_jacobian(model, &w.data, j, sp.center, cols);
                }
                None => cols.fill(DVec3::ZERO),
            }
            if let Some((st, closures)) = support {
                // The legs move with the root through the closure.
                let cl = &closures[k];
                for s2 in 0..2 {
                    for r in 0..6 {
                        let l = st.legs[s2].dofs[r];
                        let cl_col = cols[l];
                        if cl_col == DVec3::ZERO {
                            continue;
                        }
                        for (jj, &j) in st.root.iter().enumerate() {
                            cols[j] += cl_col * cl.g[s2][r][jj];
                        }
                        cols[l] = DVec3::ZERO;
                    }
                }
            }
        }
        for (p, &(sa, sb)) in candidates.iter().enumerate() {
            let wp = weights[p];
            if wp == 0.0 {
                continue;
            }
            // d c_p = -w d|d|^2, d|d|^2 / d q_j = 2 d . (J_a - J_b).
            let d2 = 2.0 * wp * (sphere_pos[k * ns + sa] - sphere_pos[k * ns + sb]);
            let row = &mut rows[p * nx..(p + 1) * nx];
            let ja = &w.jac[sa * n..(sa + 1) * n];
            let jb = &w.jac[sb * n..(sb + 1) * n];
            let (dofs, start) = pair_dofs;
            for &j in &dofs[start[p]..start[p + 1]] {
                let g = d2.dot(ja[j] - jb[j]);
                let cols = &mut row[var0[j]..var0[j] + nf];
                for &(off, [n0, _, _]) in free {
                    cols[off] -= g * n0;
                }
            }
        }
    }
    Ok(())
}

/// The double support's part of the derivative pass: its compiled stance, the closures and
/// ground wrenches of the grid, its rows' softmax weights and its rows of the inequality
/// Jacobian.
struct StanceGrid<'a> {
    stance: &'a Stance,
    closures: &'a [Closure],
    wrench: &'a [[f64; 6]],
    weights: &'a [f64],
    rows: &'a mut [f64],
}

/// Partial derivatives of the integrand of `objective` at a grid point with torques `tau`
/// and velocities `qd` into `phi_tau`, `phi_qd`.
fn integrand_partials(
    objective: MotionObjective,
    tau: &[f64],
    qd: &[f64],
    phi_tau: &mut [f64],
    phi_qd: &mut [f64],
) {
    match objective {
        MotionObjective::MetabolicEnergy(p) => {
            for i in 0..tau.len() {
                let (t, v) = (tau[i], qd[i]);
                let (_, dp) = smooth_abs(t * v, p.power_smoothing_w);
                let (_, dh) = smooth_abs(t, p.torque_smoothing_nm);
                phi_tau[i] = dp * v + p.heat_rate * dh;
                phi_qd[i] = dp * t;
            }
        }
        MotionObjective::TorqueSquared => {
            for i in 0..tau.len() {
                phi_tau[i] = 2.0 * tau[i];
                phi_qd[i] = 0.0;
            }
        }
    }
}

impl Partials {
    /// The partial derivatives of RNEA at `(q, qd, qdd)` with torques `tau0` (forward
    /// kinematics is redone), as `mode` computes them.
    fn compute(
        &mut self,
        model: &Model,
        mode: TorqueDerivatives,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau0: &[f64],
    ) -> Result<(), SkeletonError> {
        let n = q.len();
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        let data = &mut self.data;
        forward_kinematics(model, data, &self.q)?;
        // M is symmetric: row-major and column-major agree.
        crba(model, data, &mut self.mass)?;
        if mode == TorqueDerivatives::Analytic {
            rnea_derivatives(
                model,
                data,
                &self.q,
                &self.qd,
                qdd,
                &[],
                &mut self.tp,
                &mut self.der,
            )?;
            // Every column is written by each call: swapping moves them without a copy.
            std::mem::swap(&mut self.dq, &mut self.der.dtau_dq);
            std::mem::swap(&mut self.dqd, &mut self.der.dtau_dqd);
            return Ok(());
        }
        if mode == TorqueDerivatives::CentralDifferences {
            for j in 0..n {
                let v = self.qd[j];
                self.qd[j] = v + FD_STEP_QD;
                rnea(model, data, &self.q, &self.qd, qdd, &[], &mut self.tp)?;
                self.qd[j] = v - FD_STEP_QD;
                rnea(model, data, &self.q, &self.qd, qdd, &[], &mut self.tm)?;
                self.qd[j] = v;
                for i in 0..n {
                    self.dqd[j * n + i] = (self.tp[i] - self.tm[i]) / (2.0 * FD_STEP_QD);
                }
            }
            for j in 0..n {
                let v = self.q[j];
                self.q[j] = v + FD_STEP_Q;
                forward_kinematics(model, data, &self.q)?;
                rnea(model, data, &self.q, &self.qd, qdd, &[], &mut self.tp)?;
                self.q[j] = v - FD_STEP_Q;
                forward_kinematics(model, data, &self.q)?;
                rnea(model, data, &self.q, &self.qd, qdd, &[], &mut self.tm)?;
                self.q[j] = v;
                let step = (v + FD_STEP_Q) - (v - FD_STEP_Q);
                for i in 0..n {
                    self.dq[j * n + i] = (self.tp[i] - self.tm[i]) / step;
                }
            }
            return Ok(());
        }
        // Forward differences from the torques of the grid point.
        for j in 0..n {
            let v = self.qd[j];
            self.qd[j] = v + FD_STEP_QD_FORWARD;
            rnea(model, data, &self.q, &self.qd, qdd, &[], &mut self.tp)?;
            let step = (v + FD_STEP_QD_FORWARD) - v;
            self.qd[j] = v;
            for i in 0..n {
                self.dqd[j * n + i] = (self.tp[i] - tau0[i]) / step;
            }
        }
        for j in 0..n {
            let v = self.q[j];
            self.q[j] = v + FD_STEP_Q_FORWARD;
            let step = (v + FD_STEP_Q_FORWARD) - v;
            forward_kinematics(model, data, &self.q)?;
            rnea(model, data, &self.q, &self.qd, qdd, &[], &mut self.tp)?;
            self.q[j] = v;
            for i in 0..n {
                self.dq[j * n + i] = (self.tp[i] - tau0[i]) / step;
            }
        }
        Ok(())
    }
}

/// The objective's gradient and the torque-limit rows (transposed, `jac_tau_t[xi * n + i]`,
/// so that the inner loop runs over the joints `i` with unit stride) over the time grid,
/// from the partial derivatives of RNEA at each grid point; with double support also its
/// rows (`support`).
#[allow(clippy::too_many_arguments)]
fn torque_rows(
    model: &Model,
    mode: TorqueDerivatives,
    objective: MotionObjective,
    basis: &[BasisAt],
    weights: &[f64],
    f_scale: f64,
    grid: [&[f64]; 5],
    lse: &[f64],
    layout: (Dims, &[usize]),
    partials: &mut Partials,
    phi: (&mut [f64], &mut [f64]),
    jac_tau_t: &mut [f64],
    grad: &mut [f64],
    mut support: Option<StanceGrid<'_>>,
) -> Result<(), SkeletonError> {
    let [q, qd, qdd, tau, tau_raw] = grid;
    let (d, var0) = layout;
    let (phi_tau, phi_qd) = phi;
    let n = d.n;
    let nx = grad.len();
    jac_tau_t.fill(0.0);
    for (k, b) in basis.iter().enumerate() {
        let (free, nfree) = free_points(b, d);
        if nfree == 0 {
            continue;
        }
        let free = &free[..nfree];
        let r = k * n..(k + 1) * n;
        partials.compute(
            model,
            mode,
            &q[r.clone()],
            &qd[r.clone()],
            &qdd[r.clone()],
            &tau_raw[r.clone()],
        )?;
        integrand_partials(objective, &tau[r.clone()], &qd[r.clone()], phi_tau, phi_qd);
        if let Some(sg) = &support {
            let cl = &sg.closures[k];
            partials.fold(
                model,
                sg.stance,
                cl,
                [&q[r.clone()], &qd[r.clone()], &qdd[r.clone()]],
                &tau_raw[r.clone()],
                &sg.wrench[k],
            )?;
            // The objective sees the legs' velocities, which follow the root's.
            let st = sg.stance;
            for (jj, &j) in st.root.iter().enumerate() {
                let (mut extra_q, mut extra_qd) = (0.0, 0.0);
                for s in 0..2 {
                    for rr in 0..6 {
                        let l = st.legs[s].dofs[rr];
                        extra_q += phi_qd[l] * partials.kd.k1[6 * s + rr][jj];
                        extra_qd += phi_qd[l] * cl.g[s][rr][jj];
                    }
                }
                partials.phi_q[j] = extra_q;
                phi_qd[j] += extra_qd;
            }
        }
        let w = weights[k] * f_scale;
        let lse = &lse[r];
        for j in 0..n {
            if var0[j] == usize::MAX {
                continue;
            }
            let dq = &partials.dq[j * n..(j + 1) * n];
            let dqd = &partials.dqd[j * n..(j + 1) * n];
            let mass = &partials.mass[j * n..(j + 1) * n];
            // Objective: d phi / d (q_j, qd_j, qdd_j).
            let (mut gq, mut gqd, mut gqdd) = (partials.phi_q[j], phi_qd[j], 0.0);
            for i in 0..n {
                let pt = phi_tau[i];
                gq += pt * dq[i];
                gqd += pt * dqd[i];
                gqdd += pt * mass[i];
            }
            for &(off, [n0, n1, n2]) in free {
                let xi = var0[j] + off;
                grad[xi] += w * (gq * n0 + gqd * n1 + gqdd * n2);
                // Torque limits: d c_i = -sigma_ik d tau_ik.
                let col = &mut jac_tau_t[xi * n..(xi + 1) * n];
                for i in 0..n {
                    col[i] -= lse[i] * (dq[i] * n0 + dqd[i] * n1 + mass[i] * n2);
                }
            }
        }
        if let Some(sg) = &mut support {
            let st = sg.stance;
            let nr = st.n_rows();
            let wk = &sg.weights[k * nr..(k + 1) * nr];
            let cl = &sg.closures[k];
            // Leg ranges: d c = -sigma dr/dq_l, q_l moved by the root through G.
            for li in 0..12 {
                let row = &mut sg.rows[li * nx..(li + 1) * nx];
                for (jj, &j) in st.root.iter().enumerate() {
                    let g = -wk[li] * cl.g[li / 6][li % 6][jj];
                    for &(off, [n0, _, _]) in free {
                        row[var0[j] + off] += g * n0;
                    }
                }
            }
            // Balance: d c = sigma l . dW.
            for (e, brow) in st.rows.iter().enumerate() {
                let sigma = wk[12 + e];
                if sigma < 1e-14 {
                    continue;
                }
                let row = &mut sg.rows[(12 + e) * nx..(13 + e) * nx];
                for j in 0..n {
                    if var0[j] == usize::MAX {
                        continue;
                    }
                    let dot = |x: usize| -> f64 {
                        let dw = &partials.dw[x][j * 6..j * 6 + 6];
                        (0..6).map(|i| brow.l[i] * dw[i]).sum()
                    };
                    let (aq, aqd, aqdd) = (dot(0), dot(1), dot(2));
                    for &(off, [n0, n1, n2]) in free {
                        row[var0[j] + off] += sigma * (aq * n0 + aqd * n1 + aqdd * n2);
                    }
                }
            }
        }
    }
    Ok(())
}

impl Partials {
    /// Turns RNEA's partial derivatives at a grid point of a double support into those of its
    /// joint torques with respect to the variables' DOF: the legs' columns folded into the
    /// root's through the closure (then zero), the ground wrench's derivatives in `dw`, the
    /// feet's wrenches taken off the legs' rows, the root's rows zero. `data` holds the
    /// forward kinematics at `q` ([`Partials::compute`]).
    fn fold(
        &mut self,
        model: &Model,
        st: &Stance,
        cl: &Closure,
        state: [&[f64]; 3],
        tau_raw: &[f64],
        w: &[f64; 6],
    ) -> Result<(), SkeletonError> {
        let [q, qd, qdd] = state;
        let n = q.len();
        self.kd = st.derivatives(
            model,
            &self.data,
            &mut self.work,
            cl,
            q,
            qd,
            qdd,
            tau_raw,
            w,
            &mut self.scratch,
        )?;
        let kd = &self.kd;
        for (jj, &j) in st.root.iter().enumerate() {
            for s in 0..2 {
                for r in 0..6 {
                    let l = st.legs[s].dofs[r];
                    let li = 6 * s + r;
                    let (g, k1, k2, k3) =
                        (cl.g[s][r][jj], kd.k1[li][jj], kd.k2[li][jj], kd.k3[li][jj]);
                    let (dq_j, dq_l) = two_columns(&mut self.dq, j, l, n);
                    let (dqd_j, dqd_l) = two_columns(&mut self.dqd, j, l, n);
                    let (m_j, m_l) = two_columns(&mut self.mass, j, l, n);
                    for i in 0..n {
                        let (tq, tqd, m) = (dq_l[i], dqd_l[i], m_l[i]);
                        dq_j[i] += tq * g + tqd * k1 + m * k2;
                        dqd_j[i] += tqd * g + m * k3;
                        m_j[i] += m * g;
                    }
                }
            }
        }
        for leg in &st.legs {
            for &l in &leg.dofs {
                self.dq[l * n..(l + 1) * n].fill(0.0);
                self.dqd[l * n..(l + 1) * n].fill(0.0);
                self.mass[l * n..(l + 1) * n].fill(0.0);
            }
        }
        let mut arrays = [&mut self.dq, &mut self.dqd, &mut self.mass];
        for (x, arr) in arrays.iter_mut().enumerate() {
            let dw = &mut self.dw[x];
            for j in 0..n {
                let mut b: [f64; 6] = std::array::from_fn(|i| arr[j * n + st.root[i]]);
                st.root_solve(cl, &mut b);
                if x == 0
                    && let Some(jj) = st.root.iter().position(|&r| r == j)
                {
                    for (r, v) in b.iter_mut().enumerate() {
                        *v += kd.k5[r][jj];
                    }
                }
                dw[j * 6..j * 6 + 6].copy_from_slice(&b);
                for li in 0..12 {
                    let l = st.legs[li / 6].dofs[li % 6];
                    let mut v = 0.0;
                    for kk in 0..6 {
                        v += kd.hc[li][kk] * b[kk];
                    }
                    arr[j * n + l] -= v;
                }
                if x == 0
                    && let Some(jj) = st.root.iter().position(|&r| r == j)
                {
                    for li in 0..12 {
                        let l = st.legs[li / 6].dofs[li % 6];
                        arr[j * n + l] -= kd.k6[li][jj];
                    }
                }
                for &i in &st.root {
                    arr[j * n + i] = 0.0;
                }
            }
        }
        Ok(())
    }
}

/// Columns `j` and `l > j` of the column-major `n x n` matrix `a`, the first writable.
fn two_columns(a: &mut [f64], j: usize, l: usize, n: usize) -> (&mut [f64], &[f64]) {
    debug_assert!(
        j < l,
        "a root column comes before the legs' (topological order)"
    );
    let (head, tail) = a.split_at_mut(l * n);
    (&mut head[j * n..(j + 1) * n], &tail[..n])
}

/// The smooth maximum `(1/beta) ln sum_k exp(beta r_k)` (never below the true maximum) of
/// the `nk` values `ratio(k) = (r_k, dr_k)`; writes the softmax weight of each `k` times its
/// `dr_k` into `w[k * stride + offset]` (`weights = (w, stride, offset)`).
fn smooth_max(
    beta: f64,
    nk: usize,
    ratio: impl Fn(usize) -> (f64, f64),
    weights: (&mut [f64], usize, usize),
) -> f64 {
    let (w, stride, offset) = weights;
    let mut rmax = f64::NEG_INFINITY;
    for k in 0..nk {
        rmax = rmax.max(ratio(k).0);
    }
    let mut sum = 0.0;
    for k in 0..nk {
        let (r, dr) = ratio(k);
        let e = (beta * (r - rmax)).exp();
        sum += e;
        w[k * stride + offset] = e * dr;
    }
    for k in 0..nk {
        w[k * stride + offset] /= sum;
    }
    rmax + sum.ln() / beta
}

/// Checks an end posture: one finite value per DOF of `model`, within its range.
fn check_end_posture(model: &Model, what: &str, v: &[f64]) -> Result<(), MotionError> {
    let n = model.nv();
    if v.len() != n {
        return invalid(format!("{what} has {} values, the model {n} DOF", v.len()));
    }
    for i in 0..n {
        let tol = 1e-9;
        if !v[i].is_finite() || v[i] < model.lower[i] - tol || v[i] > model.upper[i] + tol {
            return invalid(format!(
                "{what}: {} = {} is outside its range [{}, {}]",
                model.dof_names[i], v[i], model.lower[i], model.upper[i]
            ));
        }
    }
    Ok(())
}

/// Composite Simpson weights on `nk` equally spaced points of spacing `h` (trapezoid rule
/// when the number of intervals is odd).
fn quadrature_weights(nk: usize, h: f64) -> Vec<f64> {
    let m = nk - 1;
    let mut w = vec![0.0; nk];
    if m.is_multiple_of(2) && m >= 2 {
        for (k, wk) in w.iter_mut().enumerate() {
            *wk = h / 3.0
                * if k == 0 || k == m {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
        }
    } else {
        for (k, wk) in w.iter_mut().enumerate() {
            *wk = if k == 0 || k == m { 0.5 * h } else { h };
        }
    }
    w
}

impl MotionProblem {
    /// A diagonal Gauss-Newton estimate of the objective's Hessian for the solver's initial
    /// quasi-Newton matrix: `sum_k w_k sum_i c_i (d tau_ik / d x_j)^2`, with `c_i = 2` for
    /// torque squared and `c_i = h_m / max(rms tau_i, 1 N m)` for metabolic energy (the
    /// heat term `h |tau|` seen as `h tau^2 / (2 tau_rms)` near the typical torque). It gives
    /// the variables their very different scales (a spine control point moves the torques of
    /// every joint, a wrist control point almost none).
    pub fn gauss_newton_diagonal(
        &mut self,
        x: &[f64],
        diag: &mut [f64],
    ) -> Result<(), SkeletonError> {
        self.gauss_newton(x, GaussNewton::Diagonal(&mut *diag))?;
        // Keep it positive for variables that move (almost) nothing. The solver restarts its
        // quasi-Newton matrix whenever a diagonal entry of the inverse exceeds a thousand
        // times the mean's inverse (`SqpOptions::hessian_floor`): on both feet the head, the
        // neck and the free arm barely move the torques, and a floor below that threshold
        // restarted the matrix at every iteration (a hundredth of the mean keeps it; on the
        // upper body no variable comes near the threshold, and its floor stays 1e-6).
        let mean = diag.iter().sum::<f64>() / diag.len().max(1) as f64;
        let floor = if self.stance.is_some() { 1e-2 } else { 1e-6 };
        for d in diag.iter_mut() {
            *d = d.max(floor * mean).max(1e-12);
        }
        Ok(())
    }
}

impl MotionProblem {
    /// The full Gauss-Newton estimate of the objective's Hessian (`nx x nx` row-major, into
    /// `h`): `sum_k w_k sum_i c_i g_ik g_ik^T` with `g_ik = d tau_ik / d x` and the weights
    /// `c_i` of [`MotionProblem::gauss_newton_diagonal`], plus a hundredth of its mean
    /// diagonal on the diagonal. With double support the root's variables couple strongly
    /// with the spine's and each other (they move the legs through the closure), which a
    /// diagonal misses.
    pub fn gauss_newton_matrix(&mut self, x: &[f64], h: &mut [f64]) -> Result<(), SkeletonError> {
        let nx = self.n_variables();
        self.gauss_newton(x, GaussNewton::Full(&mut *h))?;
        let mean = (0..nx).map(|i| h[i * nx + i]).sum::<f64>() / nx.max(1) as f64;
        for i in 0..nx {
            h[i * nx + i] += (1e-2 * mean).max(1e-12);
        }
        Ok(())
    }
}

/// Where [`MotionProblem::gauss_newton`] writes: the diagonal (length `nx`) or the full
/// matrix (`nx x nx` row-major).
enum GaussNewton<'a> {
    Diagonal(&'a mut [f64]),
    Full(&'a mut [f64]),
}

impl MotionProblem {
    /// `sum_k w_k sum_i c_i g_ik g_ik^T` (`g_ik = d tau_ik / d x`; the weights `c_i` of
    /// [`MotionProblem::gauss_newton_diagonal`]) at `x`, its diagonal or all of it, into a
    /// zeroed `out`.
    fn gauss_newton(&mut self, x: &[f64], out: GaussNewton<'_>) -> Result<(), SkeletonError> {
        let (n, nc, tie) = (self.n, self.nc, self.tie);
        let nx = self.n_variables();
        self.set_control_points(x);
        self.evaluate_values()?;
        let nk = self.times.len();
        let mut c = vec![0.0; n];
        for (i, ci) in c.iter_mut().enumerate() {
            *ci = match self.spec.objective {
                MotionObjective::TorqueSquared => 2.0,
                MotionObjective::MetabolicEnergy(p) => {
                    let ms = (0..nk)
                        .map(|k| self.weights[k] * self.tau[k * n + i].powi(2))
                        .sum::<f64>()
                        / self.spline.duration();
                    p.heat_rate.max(0.05) / ms.sqrt().max(1.0)
                }
            };
        }
        let (mut diag, mut full) = match out {
            GaussNewton::Diagonal(d) => (Some(d), None),
            GaussNewton::Full(h) => (None, Some(h)),
        };
        if let Some(d) = diag.as_deref_mut() {
            d.fill(0.0);
        }
        if let Some(h) = full.as_deref_mut() {
            h.fill(0.0);
        }
        // The columns `d tau / d x_xi` of the variables a grid point weighs.
        let mut cols: Vec<(usize, Vec<f64>)> = Vec::new();
        for k in 0..nk {
            let r = k * n..(k + 1) * n;
            self.partials.compute(
                &self.model,
                self.derivatives,
                &self.q[r.clone()],
                &self.qd[r.clone()],
                &self.qdd[r.clone()],
                &self.tau_raw[r.clone()],
            )?;
            if let Some(st) = &self.stance {
                self.partials.fold(
                    &self.model,
                    st,
                    &self.closures[k],
                    [
                        &self.q[r.clone()],
                        &self.qd[r.clone()],
                        &self.qdd[r.clone()],
                    ],
                    &self.tau_raw[r],
                    &self.wrench[k],
                )?;
            }
            let w = self.weights[k] * self.f_scale;
            let b = self.basis[k];
            cols.clear();
            for j in 0..n {
                if self.var0[j] == usize::MAX {
                    continue;
                }
                for cpt in 0..4 {
                    let cc = b.first + cpt;
                    if !(tie..nc - tie).contains(&cc) {
                        continue;
                    }
                    let (n0, n1, n2) = (b.n[0][cpt], b.n[1][cpt], b.n[2][cpt]);
                    let p = &self.partials;
                    let v: Vec<f64> = (0..n)
                        .map(|i| {
                            p.dq[j * n + i] * n0 + p.dqd[j * n + i] * n1 + p.mass[j * n + i] * n2
                        })
                        .collect();
                    cols.push((self.var0[j] + cc - tie, v));
                }
            }
            if let Some(d) = diag.as_deref_mut() {
                for (xi, v) in &cols {
                    let mut s = 0.0;
                    for i in 0..n {
                        s += c[i] * v[i] * v[i];
                    }
                    d[*xi] += w * s;
                }
            }
            if let Some(h) = full.as_deref_mut() {
                for (a, va) in &cols {
                    for (bb, vb) in &cols {
                        let mut s = 0.0;
                        for i in 0..n {
                            s += c[i] * va[i] * vb[i];
                        }
                        h[a * nx + bb] += w * s;
                    }
                }
            }
        }
        Ok(())
    }
}

impl NlpProblem for MotionProblem {
    fn initial_hessian_diagonal(&mut self, x: &[f64], diag: &mut [f64]) -> bool {
        self.use_diagonal && self.gauss_newton_diagonal(x, diag).is_ok()
    }

    /// With double support, the full Gauss-Newton matrix
    /// ([`MotionProblem::gauss_newton_matrix`]): from its diagonal alone the shipped lift on
    /// both feet did not converge in 300 iterations (the root's coupling), from the full
    /// matrix it converges in about a hundred. On the upper body the diagonal is kept: the
    /// full matrix gave the same iterations, more QP iterations and, on the 9 kg lift, a
    /// slightly higher optimum.
    fn initial_hessian(&mut self, x: &[f64], h: &mut [f64]) -> bool {
        self.stance.is_some() && self.use_diagonal && self.gauss_newton_matrix(x, h).is_ok()
    }

    fn dims(&self) -> (usize, usize, usize) {
        (
            self.n_variables(),
            3 * self.spec.via.len(),
            self.n + self.stance.as_ref().map_or(0, Stance::n_rows) + self.candidates.len(),
        )
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        for j in 0..self.n {
            if self.var0[j] == usize::MAX {
                continue;
            }
            for c in 0..self.nf {
                lb[self.var0[j] + c] = self.spec.model.lower[j];
                ub[self.var0[j] + c] = self.spec.model.upper[j];
            }
        }
    }

    fn eval(
        &mut self,
        x: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) {
        if self
            .eval_inner(x, want_derivatives, f, grad, c_eq, jac_eq, c_ineq, jac_ineq)
            .is_err()
        {
            *f = f64::NAN;
        }
    }
}

/// A posture with its velocities and accelerations (`q`, `qd`, `qdd`).
pub type State = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The postures of the collision grid for its Jacobian: the grid's bases, the postures
/// (`n_collision_grid x nv`) and, with double support, its closures.
type CollisionPostures<'a> = (
    &'a [BasisAt],
    &'a [f64],
    Option<(&'a Stance, &'a [Closure])>,
);

/// A trajectory on the grid with its torques (row-major by time: `q[k * nv + i]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// DOF names (columns).
    pub dof_names: Vec<String>,
    /// Grid times (s).
    pub times_s: Vec<f64>,
    /// Joint angles (rad), `n_grid x nv`.
    pub q: Vec<f64>,
    /// Joint velocities (rad/s).
    pub qd: Vec<f64>,
    /// Joint accelerations (rad/s²).
    pub qdd: Vec<f64>,
    /// Joint torques from the equations of motion (N m), load and stiffness included.
    pub torques_nm: Vec<f64>,
    /// Energy of the trajectory.
    pub energy: EnergyBreakdown,
    /// Per DOF, the largest `|tau| / limit` on the grid (`<= 1`: within the limits).
    pub max_torque_ratio: Vec<f64>,
    /// The same on a grid four times finer (the limits are imposed on the grid only).
    pub max_torque_ratio_fine: Vec<f64>,
    /// Largest distance of a via point from its target (m).
    pub via_error_m: f64,
    /// Smallest clearance `|c_a - c_b| - (r_a + r_b)` of the self-collision candidate pairs
    /// (all pairs apart at the ends, constrained or not) on the collision grid (the time grid
    /// and its midpoints) (m; negative: interpenetration); `None` without pairs.
    pub min_clearance_m: Option<f64>,
    /// The same on a grid four times finer than the time grid.
    pub min_clearance_fine_m: Option<f64>,
    /// Control points, `nv x control_points` row-major (with double support the legs' rows
    /// are their end values: the legs follow the pelvis, see [`stance`]).
    pub control_points: Vec<f64>,
    /// With double support, the centre of pressure of the ground's reaction on the floor at
    /// each grid time (world x, y; m); empty otherwise.
    pub cop_m: Vec<[f64; 2]>,
    /// With double support, the ground's reaction on both feet together at each grid time:
    /// force (N) and moment about the world origin (N m), world axes; empty otherwise.
    pub ground_wrench: Vec<[f64; 6]>,
    /// With double support, the smallest distance of the centre of pressure inside the
    /// support polygon on the grid (m; negative: outside).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cop_margin_m: Option<f64>,
    /// The same on a grid four times finer (over the times where the legs reach the feet).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cop_margin_fine_m: Option<f64>,
    /// With double support, the largest distance of a foot from where it is pinned on the
    /// grid four times finer (m): rounding (about 1e-12) where the legs close, more where
    /// the pelvis between two grid points asks the legs for more than they reach (the torques
    /// and balance there are then not checked).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feet_off_fine_m: Option<f64>,
}

impl Trajectory {
    /// Number of DOF.
    pub fn nv(&self) -> usize {
        self.dof_names.len()
    }

    /// The row of grid point `k` of a `n_grid x nv` array of this trajectory.
    pub fn row<'a>(&self, values: &'a [f64], k: usize) -> &'a [f64] {
        let n = self.nv();
        &values[k * n..(k + 1) * n]
    }
}

/// One progress report of [`solve_motion`]: one SQP iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionProgress {
    /// SQP iterations done (0 at the initial guess).
    pub iteration: usize,
    /// The objective (J for metabolic energy) at the current iterate.
    pub objective: f64,
    /// Largest constraint violation at that point (via points in m, torque limits in the
    /// squared torque ratio).
    pub max_violation: f64,
    /// Infinity norm of the last step (rad; 0 at the initial guess).
    pub step: f64,
    /// The solver's iteration limit (for a progress bar).
    pub max_iterations: usize,
    /// Seconds since the start of the solve.
    pub elapsed_s: f64,
}

/// The result of [`solve_motion`].
#[derive(Debug, Clone)]
pub struct MotionSolution {
    /// The SQP's report (its `objective` is scaled: see [`MotionProblem::objective_scale`]).
    pub report: SolveReport,
    /// The objective at the solution, unscaled (J for metabolic energy).
    pub objective: f64,
    /// The design variables at the solution.
    pub x: Vec<f64>,
    /// The trajectory and its torques.
    pub trajectory: Trajectory,
}

impl MotionSolution {
    /// Largest `|tau| / limit` over every joint and grid point.
    pub fn max_torque_ratio(&self) -> f64 {
        self.trajectory
            .max_torque_ratio
            .iter()
            .fold(0.0, |a, b| a.max(*b))
    }
}

/// Default SQP options of motion prediction: 300 iterations, KKT tolerance `1e-6` of the
/// objective at the initial guess, violation `1e-7`.
pub fn default_sqp_options() -> SqpOptions {
    SqpOptions {
        max_iterations: 300,
        opt_tol: 1e-6,
        feas_tol: 1e-7,
        ..SqpOptions::default()
    }
}

/// Solves the motion problem from its initial guess ([`MotionProblem::initial_guess`]) with
/// the SQP solver, calling `progress` after every iteration, and returns the solution with
/// its trajectory. See [`solve_motion_cancellable`] to stop early.
///
/// Errors only when the solution cannot be evaluated (which the solver's checks exclude);
/// failures to converge are in `report.status`.
pub fn solve_motion(
    problem: &mut MotionProblem,
    options: SqpOptions,
    progress: &mut dyn FnMut(&MotionProgress),
) -> Result<MotionSolution, MotionError> {
    solve_motion_cancellable(problem, options, &mut |p| {
        progress(p);
        ControlFlow::Continue(())
    })
}

/// As [`solve_motion`], but `progress` may return [`ControlFlow::Break`] to stop the solve:
/// it then ends with [`crate::sqp::SqpStatus::Cancelled`] and the best trajectory found.
///
/// With self-collision pairs, a converged solve is checked against every candidate pair: the
/// pairs its trajectory brings within [`MotionSpec::collision_activation_m`] are added to
/// the constraints and the solve resumes from the solution with its quasi-Newton matrix and
/// multipliers (at most four rounds; the
/// iteration and time limits hold for all rounds together, and the report sums them).
pub fn solve_motion_cancellable(
    problem: &mut MotionProblem,
    options: SqpOptions,
    progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
) -> Result<MotionSolution, MotionError> {
    let mut x = problem.initial_guess();
    let mut solver = SqpSolver::for_problem(&*problem, options);
    solve_rounds(
        problem,
        &mut solver,
        &mut x,
        SqpStart::Cold,
        options,
        progress,
    )
}

/// The solve of [`solve_motion_cancellable`] from `x` with `solver` and its state as
/// `start` says: up to [`COLLISION_ROUNDS`] rounds, each later one warm with the Hessian
/// after constraining the pairs the last solution brought close. `x` ends at the solution.
fn solve_rounds(
    problem: &mut MotionProblem,
    solver: &mut SqpSolver,
    x: &mut [f64],
    start: SqpStart,
    options: SqpOptions,
    progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
) -> Result<MotionSolution, MotionError> {
    let scale = problem.f_scale;
    let t0 = Instant::now();
    let mut report: Option<SolveReport> = None;
    let mut done = 0;
    // Pairs that the start brings close are constrained from the first round.
    problem.activate_collision_pairs(x)?;
    for round in 0..COLLISION_ROUNDS {
        // The limits hold for the whole solve, all rounds together.
        let mut opts = options;
        opts.max_iterations = options.max_iterations.saturating_sub(done);
        if let Some(us) = options.time_budget_us {
            let spent = u64::try_from(t0.elapsed().as_micros()).unwrap_or(u64::MAX);
            opts.time_budget_us = Some(us.saturating_sub(spent));
        }
        solver.options = opts;
        let r = solver.solve_with_progress(
            &mut *problem,
            x,
            // Later rounds keep the quasi-Newton matrix and the multipliers.
            if round == 0 {
                start
            } else {
                SqpStart::WarmWithHessian
            },
            &mut |it: &IterationInfo| {
                progress(&MotionProgress {
                    iteration: done + it.iteration,
                    objective: it.objective / scale,
                    max_violation: it.max_violation,
                    step: it.step,
                    max_iterations: options.max_iterations,
                    elapsed_s: t0.elapsed().as_secs_f64(),
                })
            },
        );
        done += r.iterations;
        report = Some(match report {
            None => r,
            Some(prev) => SolveReport {
                iterations: done,
                qp_iterations: prev.qp_iterations + r.qp_iterations,
                evaluations: prev.evaluations + r.evaluations,
                secs: t0.elapsed().as_secs_f64(),
                ..r
            },
        });
        // Pairs that the solution brought close are constrained too, and the solve goes on
        // from there.
        if r.status != crate::sqp::SqpStatus::Converged
            || round + 1 == COLLISION_ROUNDS
            || problem.activate_collision_pairs(x)? == 0
        {
            break;
        }
    }
    let Some(report) = report else {
        return invalid("no solve was run");
    };
    let trajectory = problem.trajectory(x)?;
    let objective = problem.objective_value();
    Ok(MotionSolution {
        report,
        objective,
        x: x.to_vec(),
        trajectory,
    })
}

/// A motion problem with its solver and its last solution, for re-planning after edits:
/// the first [`MotionPlanner::solve`] is cold (as [`solve_motion_cancellable`]); after a via
/// point or an end posture moves, the next starts from the last solution (the end postures'
/// change blended in, [`MotionProblem::shift_to_end_postures`]) with the solver's
/// quasi-Newton matrix, multipliers and working set, and the self-collision pairs
/// constrained so far.
#[derive(Debug, Clone)]
pub struct MotionPlanner {
    problem: MotionProblem,
    solver: SqpSolver,
    options: SqpOptions,
    x: Vec<f64>,
    solved: bool,
}

impl MotionPlanner {
    /// A planner of `problem` solved with `options` (nothing is solved yet).
    pub fn new(problem: MotionProblem, options: SqpOptions) -> Self {
        let solver = SqpSolver::for_problem(&problem, options);
        let x = problem.initial_guess();
        MotionPlanner {
            problem,
            solver,
            options,
            x,
            solved: false,
        }
    }

    /// The problem, with its edits.
    pub fn problem(&self) -> &MotionProblem {
        &self.problem
    }

    /// The solver options.
    pub fn options(&self) -> SqpOptions {
        self.options
    }

    /// The variables: the last solution (or the best iterate of a stopped solve), or the
    /// initial guess before the first solve.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Whether the next solve is warm (a solve has run).
    pub fn warm(&self) -> bool {
        self.solved
    }

    /// Moves via point `i` ([`MotionProblem::set_via_target`]).
    pub fn set_via_target(&mut self, i: usize, target: DVec3) -> Result<(), MotionError> {
        self.problem.set_via_target(i, target)
    }

    /// Replaces the end postures ([`MotionProblem::set_end_postures`]) and shifts the last
    /// solution to them.
    pub fn set_end_postures(
        &mut self,
        q_initial: &[f64],
        q_final: &[f64],
    ) -> Result<(), MotionError> {
        let old_initial = self.problem.spec.q_initial.clone();
        let old_final = self.problem.spec.q_final.clone();
        self.problem.set_end_postures(q_initial, q_final)?;
        if self.solved {
            self.problem
                .shift_to_end_postures(&mut self.x, &old_initial, &old_final);
            // On both feet the shifted motion may ask the legs for more than they reach:
            // start cold then.
            if !self.problem.evaluates(&self.x) {
                self.x = self.problem.initial_guess();
                self.solved = false;
            }
        } else {
            self.x = self.problem.initial_guess();
        }
        Ok(())
    }

    /// Solves: cold the first time, warm from the last solution afterwards. `progress` may
    /// stop it ([`ControlFlow::Break`]): the best iterate is kept and the next solve starts
    /// from it.
    pub fn solve(
        &mut self,
        progress: &mut dyn FnMut(&MotionProgress) -> ControlFlow<()>,
    ) -> Result<MotionSolution, MotionError> {
        let start = if self.solved {
            SqpStart::WarmWithHessian
        } else {
            SqpStart::Cold
        };
        let r = solve_rounds(
            &mut self.problem,
            &mut self.solver,
            &mut self.x,
            start,
            self.options,
            progress,
        );
        // A solve that ends with non-finite variables (it cannot: the solver keeps its best
        // finite iterate) would spoil the next warm start: start cold then.
        self.solved = r.is_ok() && self.x.iter().all(|v| v.is_finite());
        if !self.solved {
            self.x = self.problem.initial_guess();
        }
        r
    }
}

/// Solves at most this many times, each time constraining the collision pairs that the last
/// solution brought close.
const COLLISION_ROUNDS: usize = 4;
