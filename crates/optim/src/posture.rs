//! The posture prediction problem of the founding paper (its equation (1)): find the joint
//! angles `q` that minimize weighted human performance measures subject to distance
//! constraints of body points to targets, planes, segment orientations, joint ranges,
//! self-collision between the body's spheres (equation (3)) and environment obstacles, and,
//! for a body standing on its feet, static balance ([`Balance`]: the centre of pressure inside
//! the support polygon).
//!
//! [`PostureProblem`] evaluates the objective, the constraints and their analytic Jacobians into
//! caller-provided buffers; it allocates only when built or when its structure changes
//! ([`PostureProblem::prepare`]), never in [`PostureProblem::evaluate`].

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};
use skeleton::com::{center_of_mass, com_jacobian, potential_energy};
use skeleton::jacobian::{frame_angular_jacobian, point_jacobian};
use skeleton::kinematics::forward_kinematics;
use skeleton::{Data, GRAVITY_MPS2, JointKind, Model, SkeletonError};

use crate::geometry::{Obstacle, bound_distance, signed_distance};
use crate::measures::{self, Gaze, VisionScratch};

/// A point on the body: a joint (segment) frame and a position in it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PointRef {
    /// Joint frame index.
    pub joint: usize,
    /// Position in that frame (m).
    pub point_in_joint: DVec3,
}

impl PointRef {
    /// A named body point of the model.
    pub fn named(model: &Model, name: &str) -> Result<PointRef, SkeletonError> {
        let p = &model.points[model.point_index(name)?];
        Ok(PointRef {
            joint: p.joint,
            point_in_joint: p.point_in_joint,
        })
    }

    /// A point on a named segment, given by its offset in the segment's frame.
    pub fn on_segment(
        model: &Model,
        segment: &str,
        offset_in_segment: DVec3,
    ) -> Result<PointRef, SkeletonError> {
        let s = &model.segments[model.segment_index(segment)?];
        Ok(PointRef {
            joint: s.joint,
            point_in_joint: offset_in_segment,
        })
    }

    /// A point on a segment given by its position in the world at posture `q` (e.g. a picked
    /// surface point): stored in the segment's frame so it moves with the segment.
    pub fn from_world(data: &Data, joint: usize, point_in_world: DVec3) -> PointRef {
        PointRef {
            joint,
            point_in_joint: data.world_from_joint[joint]
                .inverse()
                .transform_point3(point_in_world),
        }
    }
}

/// Which side of a plane a point must lie on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaneSide {
    /// On the plane: `n . x = offset` (an elbow on an armrest, a back against a seat back).
    On,
    /// In the half-space `n . x >= offset` (above a table top, in front of a wall).
    Above,
}

/// How firmly a target holds when the constraints cannot all be met.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Priority {
    /// Given up first, and then approached as closely as possible: a dragged hot point, a
    /// reach target.
    #[default]
    Soft,
    /// Kept at the expense of soft targets: a pinned point, a foot on the floor.
    Hard,
}

impl Priority {
    /// Relative weight of a unit violation when the constraints cannot all be met (the SQP's
    /// elastic weight): [`HARD_WEIGHT`] for hard constraints, 1 for soft ones.
    pub fn weight(self) -> f64 {
        match self {
            Priority::Soft => 1.0,
            Priority::Hard => HARD_WEIGHT,
        }
    }
}

/// Elastic weight of hard constraints relative to soft targets: a hard constraint gives way
/// only where a unit of its violation buys more than this many units of soft-target
/// distance. Planes, axes, self-collision and obstacles are hard.
pub const HARD_WEIGHT: f64 = 100.0;

/// Default weight (objective units per metre) of the distance of a released target in the
/// objective (see [`PostureProblem::released`]). The closest posture trades this much
/// objective for a metre of distance: with 3, a far reach stretches the body towards the
/// target without driving every joint of the chain onto its limit (where each costs up to 1 of
/// discomfort), and the SQP converges in tens of iterations; with 10 and above the hand gets a
/// few centimetres closer but a cold solve often needs hundreds (measured on 30 random far
/// targets, `unreachable_sweep` example).
pub const RELEASE_WEIGHT: f64 = 3.0;

/// The distance of a released target is smoothed within this radius (m),
/// `sqrt(|r|^2 + e^2) - e`, so that a target released but reachable after all is approached
/// smoothly instead of at the kink of `|r|`.
pub const RELEASE_SMOOTHING_M: f64 = 0.01;

/// One constraint of the posture problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PostureConstraint {
    /// The point reaches the target: `x(q) - target = 0` (3 equalities; the paper's distance
    /// constraint with epsilon = 0). A pinned point is a hard target at its current position.
    Target {
        /// The body point.
        point: PointRef,
        /// Target in the world (m).
        target: DVec3,
        /// Soft (a dragged or reach target) or hard (a pin); soft when omitted in a scene.
        #[serde(default)]
        priority: Priority,
    },
    /// The point on or above a plane `normal . x = offset`.
    Plane {
        /// The body point.
        point: PointRef,
        /// Unit plane normal (world).
        normal: DVec3,
        /// Plane offset along the normal (m).
        offset: f64,
        /// On the plane or in the half-space in front of it.
        side: PlaneSide,
    },
    /// A segment axis points along a world direction: the rotation from the axis to
    /// `direction` vanishes (2 equalities: its Gibbs vector's components in the plane
    /// perpendicular to `direction`) and the axis has a positive component along it (1
    /// inequality).
    Axis {
        /// Joint (segment) frame.
        joint: usize,
        /// Unit axis in that frame.
        axis_in_joint: DVec3,
        /// Unit direction in the world.
        direction: DVec3,
    },
}

impl PostureConstraint {
    /// A soft target: `point` reaches `target`, given up first when the constraints cannot all
    /// be met.
    pub fn target(point: PointRef, target: DVec3) -> PostureConstraint {
        PostureConstraint::Target {
            point,
            target,
            priority: Priority::Soft,
        }
    }

    /// A pin: `point` held at `target` (a hard target).
    pub fn pin(point: PointRef, target: DVec3) -> PostureConstraint {
        PostureConstraint::Target {
            point,
            target,
            priority: Priority::Hard,
        }
    }

    fn eq_rows(&self) -> usize {
        match self {
            PostureConstraint::Target { .. } => 3,
            PostureConstraint::Plane {
                side: PlaneSide::On,
                ..
            } => 1,
            PostureConstraint::Plane {
                side: PlaneSide::Above,
                ..
            } => 0,
            PostureConstraint::Axis { .. } => 2,
        }
    }
    fn ineq_rows(&self) -> usize {
        match self {
            PostureConstraint::Target { .. } => 0,
            PostureConstraint::Plane {
                side: PlaneSide::On,
                ..
            } => 0,
            PostureConstraint::Plane {
                side: PlaneSide::Above,
                ..
            } => 1,
            PostureConstraint::Axis { .. } => 1,
        }
    }
}

/// The equality rows of [`PostureConstraint::Axis`] at the world axis `a` (unit): the
/// rotation that takes `a` onto `direction` (`d`) as a Gibbs vector, `2 tan(θ/2) n` with `θ`
/// the angle between them and `n` the axis of that rotation, in the coordinates `u1`, `u2`
/// of the plane perpendicular to `d` (`u2 = d x u1`); and the rows' gradients with respect to
/// an angular velocity of the segment.
///
/// With `b_k = a . u_k` the rows are `2 b_k / (1 + a . d)`: the sine's components `b`
/// rescaled by `1 / cos²(θ/2)`. Both vanish at the same postures (`a = d`) and agree to
/// second order there, but the sine's rows linearise inconsistently far from it: `b` is at a
/// maximum along every rotation when `a` is perpendicular to `d` (its gradient `a x u` is
/// zero for `u` along `a`), so a hand to be turned 90 degrees sent the SQP into elastic mode
/// at the first step. The Gibbs rows have a full-rank gradient for every `θ < π`, and their
/// linearisation asks for a turn of `sin θ` (at most 1 rad) along `n` where the sine's asks
/// for `tan θ`; the rotation vector (`θ n`, which asks for all of `θ`) took steps too long
/// for the rest of the linearised posture. Near `θ = π` the denominator is held finite.
struct AxisRows {
    value: [f64; 2],
    omega: [DVec3; 2],
}

impl AxisRows {
    fn new(a: DVec3, d: DVec3, u1: DVec3, u2: DVec3) -> AxisRows {
        let b = [a.dot(u1), a.dot(u2)];
        let db = [a.cross(u1), a.cross(u2)];
        let e = (1.0 + a.dot(d)).max(1e-3);
        // d(a . d) = ω . (a x d).
        let de = a.cross(d);
        AxisRows {
            value: [2.0 * b[0] / e, 2.0 * b[1] / e],
            omega: [
                (db[0] - de * (b[0] / e)) * (2.0 / e),
                (db[1] - de * (b[1] / e)) * (2.0 / e),
            ],
        }
    }
}

/// Default margin (m) by which [`Balance::on_supports`] shrinks the support polygon: the
/// centre of pressure is kept this far inside the hull of the supports.
pub const BALANCE_MARGIN_M: f64 = 0.01;

/// Static balance of a standing body: the centre of pressure of the body's weight and the
/// external loads on the floor lies inside the support polygon (the base of support), the
/// convex hull of support points on the body (the heels and balls of the feet), shrunk by a
/// margin.
///
/// With the body weight `W_b = M g` at the centre of mass `c`, loads `f_k` (force on the body,
/// N, world) at points `p_k`, their downward parts `w_k = -f_k,z`, and the floor at height
/// `z_0`, the moment balance about the centre of pressure `p` on the floor (the horizontal
/// moment components vanish; the floor takes the free vertical moment) gives
///
/// `p_xy = (W_b c_xy + sum_k [w_k p_k,xy + (p_k,z - z_0) f_k,xy]) / (W_b + sum_k w_k)`,
///
/// the weighted mean of the vertical forces' points plus the tipping moment of the horizontal
/// load parts about the floor (a push forward at hand height moves the centre of pressure
/// forward). For vertical loads it is the usual `(M g c + sum F_k p_k) / (M g + sum F_k)`
/// (Chaffin, Andersson & Martin, Occupational Biomechanics: the static balance condition of
/// 3DSSPP-style models).
///
/// Each edge `a -> b` of the polygon (its vertices the support points where they are at `q`,
/// in the counter-clockwise order of their hull when the balance was built) is one inequality
/// row of the posture problem: the signed distance of `p` inside the edge minus the margin,
/// `n . (p - a) - margin >= 0` with `n` the inward unit normal. Its exact Jacobian combines
/// `∂p/∂q = (W_b ∂c_xy/∂q + sum_k [w_k ∂p_k,xy/∂q + f_k,xy ∂p_k,z/∂q]) / W` (the centre-of-mass
/// Jacobian, [`com_jacobian`], and the load points' Jacobians) with the support points'
/// Jacobians (feet that turn on the floor move the polygon). When the loads pull the body up
/// by more than its weight (`W <= 0`) there is no centre of pressure and the rows are left
/// satisfied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Balance {
    /// The support points that span the polygon, in counter-clockwise order (at least three).
    pub hull: Vec<PointRef>,
    /// How far inside the polygon the centre of pressure must stay (m).
    pub margin_m: f64,
    /// Height of the floor (m), about which horizontal load parts tip the body.
    pub floor_z: f64,
    /// External loads: body point and force on the body (N, world).
    pub loads: Vec<(PointRef, DVec3)>,
}

impl Balance {
    /// The balance on the support points `supports` at the posture held in `data` (after
    /// forward kinematics): their convex hull on the floor (x, y), shrunk by `margin_m`, the
    /// floor at their mean height. `None` when the hull has no area (fewer than three points
    /// not on a line) or an input is not finite. The shrunk polygon may be empty (a margin
    /// wider than the feet): the constraint then cannot be met and the solver reports it.
    pub fn on_supports(
        data: &Data,
        supports: &[PointRef],
        margin_m: f64,
        loads: Vec<(PointRef, DVec3)>,
    ) -> Option<Balance> {
        if supports.len() < 3
            || !margin_m.is_finite()
            || supports
                .iter()
                .any(|s| s.joint >= data.world_from_joint.len())
            || loads.iter().any(|(_, f)| !f.is_finite())
        {
            return None;
        }
        let world: Vec<DVec3> = supports.iter().map(|s| world_point(data, s)).collect();
        if world.iter().any(|p| !p.is_finite()) {
            return None;
        }
        let hull = convex_hull(&world);
        let h = hull.len();
        if h < 3 {
            return None;
        }
        let at = |k: usize| world[hull[k]].truncate();
        let area: f64 = (0..h).map(|k| at(k).perp_dot(at((k + 1) % h))).sum::<f64>() * 0.5;
        if area < 1e-6 {
            return None;
        }
        let floor_z = world.iter().map(|p| p.z).sum::<f64>() / world.len() as f64;
        Some(Balance {
            hull: hull.iter().map(|&i| supports[i]).collect(),
            margin_m,
            floor_z,
            loads,
        })
    }

    /// Number of rows (edges of the polygon).
    pub fn rows(&self) -> usize {
        self.hull.len()
    }

    /// The centre of pressure (world x, y) at the posture held in `data` (after forward
    /// kinematics), or `None` when the loads leave no downward force.
    pub fn centre_of_pressure(&self, model: &Model, data: &Data) -> Option<DVec2> {
        let (num, w) = self.moments(model, data, center_of_mass(model, data));
        (w > 0.0).then(|| num / w)
    }

    /// The smallest row value at `cop` and the posture in `data`: the distance of `cop` inside
    /// the polygon shrunk by the margin (m, positive inside; outside, minus the largest
    /// violation of an edge).
    pub fn margin(&self, data: &Data, cop: DVec2) -> f64 {
        let h = self.hull.len();
        (0..h)
            .map(|k| {
                let a = world_point(data, &self.hull[k]).truncate();
                let b = world_point(data, &self.hull[(k + 1) % h]).truncate();
                let e = b - a;
                e.perp().dot(cop - a) / e.length().max(1e-12) - self.margin_m
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The numerator of the centre of pressure and its denominator, the total downward force
    /// (N), given the centre of mass `com`.
    fn moments(&self, model: &Model, data: &Data, com: DVec3) -> (DVec2, f64) {
        let wb = model.total_mass_kg() * GRAVITY_MPS2;
        let mut num = com.truncate() * wb;
        let mut w = wb;
        for (p, f) in &self.loads {
            let x = world_point(data, p);
            let wk = -f.z;
            w += wk;
            num += x.truncate() * wk + f.truncate() * (x.z - self.floor_z);
        }
        // A vanishing downward force (to 1e-9 of the body weight) leaves no centre of pressure.
        if w > 1e-9 * wb.max(1e-9) && num.is_finite() {
            (num, w)
        } else {
            (DVec2::ZERO, 0.0)
        }
    }
}

/// Indices into `pts` of their convex hull on the floor (x, y; Andrew's monotone chain),
/// counter-clockwise, collinear and repeated points dropped.
fn convex_hull(pts: &[DVec3]) -> Vec<usize> {
    let xy = |i: usize| pts[i].truncate();
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&a, &b| {
        xy(a)
            .x
            .total_cmp(&xy(b).x)
            .then(xy(a).y.total_cmp(&xy(b).y))
    });
    order.dedup_by(|a, b| xy(*a) == xy(*b));
    if order.len() < 3 {
        return order;
    }
    let cross = |o: usize, a: usize, b: usize| (xy(a) - xy(o)).perp_dot(xy(b) - xy(o));
    let m = order.len();
    let mut hull: Vec<usize> = Vec::with_capacity(2 * m);
    // The lower chain left to right, then the upper chain right to left.
    let mut start = 0;
    for (k, &i) in order.iter().chain(order.iter().rev()).enumerate() {
        if k == m {
            hull.pop();
            start = hull.len();
        }
        while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], i) <= 0.0
        {
            hull.pop();
        }
        hull.push(i);
    }
    hull.pop();
    hull
}

/// Weights of the performance measures in the objective; a zero weight switches a measure off
/// (in a scene's `objectives`; a misspelt field is an error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeasureWeights {
    /// Range-normalized joint displacement from neutral ([`measures::joint_displacement`]).
    pub joint_displacement: f64,
    /// Marler discomfort ([`measures::discomfort`]).
    pub discomfort: f64,
    /// Change of potential energy, divided by `M g stature` to make it dimensionless.
    pub potential_energy: f64,
    /// Vision: `1 - acuity` for the look-at target ([`measures::vision`]); needs a look-at point.
    pub vision: f64,
    /// Weight of the head-tilt term inside the vision measure.
    pub head_tilt: f64,
}

impl Default for MeasureWeights {
    fn default() -> Self {
        Self {
            joint_displacement: 1.0,
            discomfort: 1.0,
            potential_energy: 0.0,
            vision: 0.0,
            head_tilt: 1.0,
        }
    }
}

/// Options of the posture problem (in a scene's `options`; a misspelt field is an error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PostureOptions {
    /// Enforce the joint ranges (advanced IK); when false only a wide sanity box remains.
    pub joint_ranges: bool,
    /// Self-collision constraints between the body's spheres (paper, equation (3)).
    pub self_collision: bool,
    /// Sphere pairs (or sphere-obstacle pairs) closer than this clearance (m) at
    /// [`PostureProblem::prepare`] become constraints.
    pub collision_margin_m: f64,
    /// At most this many self-collision constraints (the closest pairs).
    pub max_self_collision: usize,
    /// At most this many obstacle constraints (the closest sphere-obstacle pairs).
    pub max_obstacle: usize,
}

impl Default for PostureOptions {
    fn default() -> Self {
        Self {
            joint_ranges: true,
            self_collision: true,
            collision_margin_m: 0.06,
            max_self_collision: 24,
            max_obstacle: 16,
        }
    }
}

/// Values of each measure at the last evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MeasureValues {
    /// Range-normalized joint displacement.
    pub joint_displacement: f64,
    /// Marler discomfort.
    pub discomfort: f64,
    /// Change of potential energy from the neutral posture (J).
    pub delta_potential_energy_j: f64,
    /// Visual acuity of the look-at target (1 when none is set).
    pub visual_acuity: f64,
    /// Angle between the eyes' line of sight and the target (rad): what the eyes, turned
    /// within their range, leave uncovered ([`crate::measures::vision`]).
    pub gaze_angle_rad: f64,
    /// Head tilt (sine of the roll of the head).
    pub head_tilt: f64,
    /// The eyes' yaw in the head (rad, + to the left).
    #[serde(default)]
    pub eye_yaw_rad: f64,
    /// The eyes' pitch in the head (rad, + up).
    #[serde(default)]
    pub eye_pitch_rad: f64,
}

/// Every performance measure of a posture whose forward kinematics is already in a [`Data`]
/// (the values [`PostureProblem::evaluate`] records, with every measure's unit weight, the
/// root DOF weighing nothing): for faces that read the measures of the posture they show
/// without a solve's own forward kinematics. Allocates nothing after [`MeasureEvaluator::new`].
#[derive(Debug, Clone)]
pub struct MeasureEvaluator {
    dof_weights: Vec<f64>,
    gaze: Option<Gaze>,
    v_neutral_j: f64,
    grad: Vec<f64>,
    vision_scratch: VisionScratch,
}

impl MeasureEvaluator {
    /// The evaluator of `model`'s measures.
    pub fn new(model: &Model) -> MeasureEvaluator {
        let n = model.nv();
        let mut data = Data::new(model);
        let _ = forward_kinematics(model, &mut data, &model.neutral);
        MeasureEvaluator {
            dof_weights: (0..n)
                .map(|i| if is_root_dof(model, i) { 0.0 } else { 1.0 })
                .collect(),
            gaze: Gaze::of_body(model),
            v_neutral_j: potential_energy(model, &data),
            grad: vec![0.0; n],
            vision_scratch: VisionScratch::new(n),
        }
    }

    /// The measures at posture `q` (length `nv`), `data` holding its forward kinematics;
    /// the acuity of `look_at` (1 without one). A `q` of the wrong length gives the default
    /// values.
    pub fn evaluate(
        &mut self,
        model: &Model,
        data: &Data,
        q: &[f64],
        look_at: Option<DVec3>,
    ) -> MeasureValues {
        let mut mv = MeasureValues {
            visual_acuity: 1.0,
            ..MeasureValues::default()
        };
        if q.len() != model.nv() || self.grad.len() != model.nv() {
            return mv;
        }
        let g = &mut self.grad;
        mv.joint_displacement = measures::joint_displacement(model, q, &self.dof_weights, 0.0, g);
        mv.discomfort = measures::discomfort(model, q, &self.dof_weights, 0.0, g);
        mv.delta_potential_energy_j = potential_energy(model, data) - self.v_neutral_j;
        if let (Some(target), Some(gaze)) = (look_at, self.gaze.as_ref()) {
            let v = measures::vision(
                model,
                data,
                gaze,
                target,
                1.0,
                0.0,
                &mut self.vision_scratch,
                g,
            );
            mv.visual_acuity = v.acuity;
            mv.gaze_angle_rad = v.angle_rad;
            mv.head_tilt = v.head_tilt;
            mv.eye_yaw_rad = v.eye_yaw_rad;
            mv.eye_pitch_rad = v.eye_pitch_rad;
        }
        mv
    }
}

/// A constraint row kind, for reporting residuals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RowOwner {
    /// Row of user constraint `k`.
    Constraint(usize),
    /// Self-collision of spheres `a` and `b`.
    SelfCollision(u16, u16),
    /// Sphere `s` against obstacle `o`.
    Obstacle(u16, u16),
    /// Edge `k` of the balance's support polygon ([`PostureProblem::balance`]).
    Balance(u16),
    /// An unused slot (always satisfied).
    Unused,
}

/// The posture prediction problem for one model.
#[derive(Debug, Clone)]
pub struct PostureProblem {
    /// The model (immutable; shared).
    pub model: std::sync::Arc<Model>,
    /// Scratch buffers of the model algorithms.
    pub data: Data,
    /// User constraints.
    pub constraints: Vec<PostureConstraint>,
    /// Environment obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Look-at target for the vision measure.
    pub look_at: Option<DVec3>,
    /// Static balance on the feet: the centre of pressure inside the support polygon, one
    /// inequality row per edge ([`Balance`]).
    pub balance: Option<Balance>,
    /// Measure weights.
    pub weights: MeasureWeights,
    /// Per-DOF weights of joint displacement and discomfort (0 for the root by default).
    pub dof_weights: Vec<f64>,
    /// DOF held fixed at the value in `frozen_values`.
    pub frozen: Vec<bool>,
    /// Values of frozen DOF.
    pub frozen_values: Vec<f64>,
    /// Options.
    pub options: PostureOptions,
    /// Values of the measures at the last evaluation.
    pub measures: MeasureValues,
    /// Targets given up as constraints (indexed like `constraints`; missing entries are
    /// false): a released target `k` adds `release_weight · |x − target|` (its Euclidean
    /// distance, smoothed within [`RELEASE_SMOOTHING_M`]) to the objective and its three rows
    /// are identically zero. [`crate::ik::solve_posture`]
    /// releases the soft targets it cannot reach, to find the closest posture.
    pub released: Vec<bool>,
    /// Weight of the distance of each released target in the objective (per m; default
    /// [`RELEASE_WEIGHT`]).
    pub release_weight: f64,
    gaze: Option<Gaze>,
    v_neutral_j: f64,
    pe_scale: f64,
    /// Self-collision pair of each slot (row); a pair keeps its slot while it stays chosen.
    collision_pairs: Vec<Option<(u16, u16)>>,
    /// Sphere-obstacle pair of each slot, likewise.
    obstacle_pairs: Vec<Option<(u16, u16)>>,
    candidates: Vec<(f64, (u16, u16))>,
    /// Self-collision pairs kept as constraints at any distance ([`PostureProblem::require_pairs`]).
    required_self: Vec<(u16, u16)>,
    /// Sphere-obstacle pairs kept as constraints at any distance.
    required_obstacle: Vec<(u16, u16)>,
    row_owner_eq: Vec<RowOwner>,
    row_owner_ineq: Vec<RowOwner>,
    jac_a: Vec<DVec3>,
    /// Centre-of-mass Jacobian and centre-of-pressure Jacobian (scratch of the balance rows).
    com_jac: Vec<DVec3>,
    cop_jac: Vec<DVec2>,
    /// World centres of the collision spheres (scratch of `prepare`).
    centres: Vec<DVec3>,
    /// DOF whose joint displacement and discomfort terms are taken as constants.
    held: Option<Held>,
    tmp: Vec<f64>,
    vision_scratch: VisionScratch,
}

impl PostureProblem {
    /// A problem for `model` with no constraints, default weights and options.
    pub fn new(model: std::sync::Arc<Model>) -> Self {
        let n = model.nv();
        let mut data = Data::new(&model);
        let _ = forward_kinematics(&model, &mut data, &model.neutral);
        let v_neutral_j = potential_energy(&model, &data);
        let pe_scale =
            1.0 / (model.total_mass_kg() * GRAVITY_MPS2 * model.stature_m.max(0.1)).max(1e-9);
        let dof_weights = (0..n)
            .map(|i| if is_root_dof(&model, i) { 0.0 } else { 1.0 })
            .collect();
        let gaze = Gaze::of_body(&model);
        PostureProblem {
            data,
            constraints: Vec::new(),
            obstacles: Vec::new(),
            look_at: None,
            balance: None,
            weights: MeasureWeights::default(),
            dof_weights,
            frozen: vec![false; n],
            frozen_values: vec![0.0; n],
            options: PostureOptions::default(),
            measures: MeasureValues::default(),
            released: Vec::new(),
            release_weight: RELEASE_WEIGHT,
            gaze,
            v_neutral_j,
            pe_scale,
            collision_pairs: Vec::new(),
            obstacle_pairs: Vec::new(),
            candidates: Vec::new(),
            required_self: Vec::new(),
            required_obstacle: Vec::new(),
            row_owner_eq: Vec::new(),
            row_owner_ineq: Vec::new(),
            jac_a: vec![DVec3::ZERO; n],
            com_jac: vec![DVec3::ZERO; n],
            cop_jac: vec![DVec2::ZERO; n],
            centres: Vec::new(),
            held: None,
            tmp: vec![0.0; n],
            vision_scratch: VisionScratch::new(n),
            model,
        }
    }

    /// The gaze the vision measure uses ([`Gaze::of_body`] of the model), if the body has eyes.
    pub fn gaze(&self) -> Option<&Gaze> {
        self.gaze.as_ref()
    }

    /// The potential energy's reference and scale in the objective: `(V(q_N), 1 / (M g h))`,
    /// the energy at the neutral posture (J) and the factor (1/J) that makes
    /// `w_pe (V(q) - V(q_N))` dimensionless (`h` the stature, at least 0.1 m).
    pub fn potential_energy_reference(&self) -> (f64, f64) {
        (self.v_neutral_j, self.pe_scale)
    }

    /// Number of variables (the model's DOF).
    pub fn n(&self) -> usize {
        self.model.nv()
    }

    /// Number of equality rows.
    pub fn m_eq(&self) -> usize {
        self.constraints
            .iter()
            .map(PostureConstraint::eq_rows)
            .sum()
    }

    /// Number of inequality rows (fixed after [`PostureProblem::prepare`]).
    pub fn m_ineq(&self) -> usize {
        self.constraints
            .iter()
            .map(PostureConstraint::ineq_rows)
            .sum::<usize>()
            + self.balance.as_ref().map_or(0, Balance::rows)
            + if self.options.self_collision {
                self.options.max_self_collision
            } else {
                0
            }
            + if self.obstacles.is_empty() {
                0
            } else {
                self.options.max_obstacle
            }
    }

    /// Who owns each equality row, then each inequality row (after `prepare`).
    pub fn row_owners(&self) -> (&[RowOwner], &[RowOwner]) {
        (&self.row_owner_eq, &self.row_owner_ineq)
    }

    /// Variable bounds: the joint ranges (or a wide box when ranges are off), and frozen DOF
    /// pinned to their value.
    pub fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        let m = &self.model;
        for i in 0..m.nv().min(lb.len()).min(ub.len()) {
            if self.frozen[i] {
                lb[i] = self.frozen_values[i];
                ub[i] = self.frozen_values[i];
            } else if self.options.joint_ranges || is_root_dof(m, i) {
                lb[i] = m.lower[i];
                ub[i] = m.upper[i];
            } else {
                let wide = match m.kinds[i] {
                    JointKind::Revolute => 2.0 * std::f64::consts::PI,
                    JointKind::Prismatic => 20.0,
                };
                lb[i] = -wide;
                ub[i] = wide;
            }
        }
    }

    /// Keeps these self-collision pairs (sphere indices) and sphere-obstacle pairs (sphere,
    /// obstacle index) as constraints at every [`PostureProblem::prepare`], whatever their
    /// distance, ahead of the pairs near the posture (up to the limits of
    /// [`PostureOptions`]): the pairs a solve found it must not cross. Replaces the earlier
    /// set (allocates).
    pub fn require_pairs(&mut self, self_pairs: &[(u16, u16)], obstacle_pairs: &[(u16, u16)]) {
        self.required_self.clear();
        self.required_self.extend_from_slice(self_pairs);
        self.required_obstacle.clear();
        self.required_obstacle.extend_from_slice(obstacle_pairs);
    }

    /// Calls `f` with each pair that overlaps at posture `q` (self-collision pairs with
    /// self-collision on, then sphere-obstacle pairs whose gap is below zero) until `f`
    /// returns `true`; returns whether it did. Runs forward kinematics into
    /// [`PostureProblem::data`] and fills the centre buffer `prepare` sized (no allocation).
    fn find_overlap(
        &mut self,
        q: &[f64],
        mut f: impl FnMut(RowOwner) -> bool,
    ) -> Result<bool, SkeletonError> {
        forward_kinematics(&self.model, &mut self.data, q)?;
        let m = &*self.model;
        self.centres.clear();
        self.centres.extend(
            m.spheres.iter().map(|sp| {
                self.data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint)
            }),
        );
        let centres = &self.centres;
        if self.options.self_collision {
            for &(a, b) in &m.collision_pairs {
                let (a_, b_) = (a as usize, b as usize);
                let reach = m.spheres[a_].radius_m + m.spheres[b_].radius_m;
                if centres[a_].distance_squared(centres[b_]) < reach * reach
                    && f(RowOwner::SelfCollision(a, b))
                {
                    return Ok(true);
                }
            }
        }
        for (oi, o) in self.obstacles.iter().enumerate().take(u16::MAX as usize) {
            for (s, &c) in centres.iter().enumerate().take(u16::MAX as usize) {
                let r = m.spheres[s].radius_m;
                if bound_distance(o, c) < r
                    && signed_distance(o, c).0 < r
                    && f(RowOwner::Obstacle(s as u16, oi as u16))
                {
                    return Ok(true);
                }
            }
        }
        Ok(false)
    }

    /// The pairs that overlap at posture `q`: self-collision pairs (with self-collision on) and
    /// sphere-obstacle pairs whose gap is below zero, appended to `self_out` and
    /// `obstacle_out` when not there yet. Runs forward kinematics into [`PostureProblem::data`].
    pub fn overlapping_pairs(
        &mut self,
        q: &[f64],
        self_out: &mut Vec<(u16, u16)>,
        obstacle_out: &mut Vec<(u16, u16)>,
    ) -> Result<(), SkeletonError> {
        self.find_overlap(q, |pair| {
            let (out, p) = match pair {
                RowOwner::SelfCollision(a, b) => (&mut *self_out, (a, b)),
                RowOwner::Obstacle(s, o) => (&mut *obstacle_out, (s, o)),
                _ => return false,
            };
            if !out.contains(&p) {
                out.push(p);
            }
            false
        })
        .map(|_| ())
    }

    /// Whether posture `q` overlaps a pair that is not one of the problem's rows: a
    /// self-collision pair (with self-collision on) or a sphere inside an obstacle, which the
    /// pairs chosen by the last [`PostureProblem::prepare`] did not constrain. Runs forward
    /// kinematics into [`PostureProblem::data`]; allocates nothing.
    pub fn overlaps_uncovered_pair(&mut self, q: &[f64]) -> Result<bool, SkeletonError> {
        let rows = std::mem::take(&mut self.row_owner_ineq);
        let found = self.find_overlap(q, |pair| !rows.contains(&pair));
        self.row_owner_ineq = rows;
        found
    }

    /// Chooses the collision and obstacle pairs that become constraints, from the posture
    /// `q` (the pairs closer than the margin, closest first, up to the limits), and lays out
    /// the rows. Call it before each solve (per frame in the IK session).
    pub fn prepare(&mut self, q: &[f64]) -> Result<(), SkeletonError> {
        forward_kinematics(&self.model, &mut self.data, q)?;
        let m = &self.model;
        self.centres.clear();
        self.centres.extend(
            m.spheres.iter().map(|sp| {
                self.data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint)
            }),
        );
        let centres = &self.centres;
        if self.options.self_collision {
            let close = &mut self.candidates;
            close.clear();
            let margin = self.options.collision_margin_m;
            close.extend(m.collision_pairs.iter().filter_map(|&(a, b)| {
                let (a_, b_) = (a as usize, b as usize);
                let reach = m.spheres[a_].radius_m + m.spheres[b_].radius_m + margin;
                let d2 = centres[a_].distance_squared(centres[b_]);
                if d2 >= reach * reach {
                    return None;
                }
                let gap = d2.sqrt() - m.spheres[a_].radius_m - m.spheres[b_].radius_m;
                (gap < margin).then_some((gap, (a, b)))
            }));
            // Required pairs come first, wherever they are.
            for &p in &self.required_self {
                if let Some(c) = close.iter_mut().find(|c| c.1 == p) {
                    c.0 = f64::NEG_INFINITY;
                } else if (p.0 as usize) < m.spheres.len() && (p.1 as usize) < m.spheres.len() {
                    close.push((f64::NEG_INFINITY, p));
                }
            }
            close.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
            let k = self.options.max_self_collision;
            assign_slots(&mut self.collision_pairs, &close[..close.len().min(k)], k);
        } else {
            self.collision_pairs.clear();
        }
        if !self.obstacles.is_empty() {
            let close = &mut self.candidates;
            close.clear();
            // Obstacle indices are 16 bits: the scene formats allow far fewer.
            for (oi, o) in self.obstacles.iter().enumerate().take(u16::MAX as usize) {
                for s in 0..m.spheres.len() {
                    let c = centres[s];
                    let r = m.spheres[s].radius_m;
                    if bound_distance(o, c) - r < self.options.collision_margin_m {
                        let gap = signed_distance(o, c).0 - r;
                        if gap < self.options.collision_margin_m {
                            close.push((gap, (s as u16, oi as u16)));
                        }
                    }
                }
            }
            for &p in &self.required_obstacle {
                if let Some(c) = close.iter_mut().find(|c| c.1 == p) {
                    c.0 = f64::NEG_INFINITY;
                } else if (p.0 as usize) < m.spheres.len() && (p.1 as usize) < self.obstacles.len()
                {
                    close.push((f64::NEG_INFINITY, p));
                }
            }
            close.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
            let k = self.options.max_obstacle;
            assign_slots(&mut self.obstacle_pairs, &close[..close.len().min(k)], k);
        } else {
            self.obstacle_pairs.clear();
        }
        self.row_owner_eq.clear();
        self.row_owner_ineq.clear();
        for (k, c) in self.constraints.iter().enumerate() {
            self.row_owner_eq
                .extend(std::iter::repeat_n(RowOwner::Constraint(k), c.eq_rows()));
            self.row_owner_ineq
                .extend(std::iter::repeat_n(RowOwner::Constraint(k), c.ineq_rows()));
        }
        if let Some(b) = &self.balance {
            self.row_owner_ineq
                .extend((0..b.rows()).map(|k| RowOwner::Balance(k as u16)));
        }
        if self.options.self_collision {
            for s in 0..self.options.max_self_collision {
                self.row_owner_ineq
                    .push(match self.collision_pairs.get(s).copied().flatten() {
                        Some((a, b)) => RowOwner::SelfCollision(a, b),
                        None => RowOwner::Unused,
                    });
            }
        }
        if !self.obstacles.is_empty() {
            for s in 0..self.options.max_obstacle {
                self.row_owner_ineq
                    .push(match self.obstacle_pairs.get(s).copied().flatten() {
                        Some((sp, o)) => RowOwner::Obstacle(sp, o),
                        None => RowOwner::Unused,
                    });
            }
        }
        Ok(())
    }

    /// Evaluates the objective, its gradient, the constraints `c_eq(q) = 0`, `c_ineq(q) >= 0`
    /// and their Jacobians (row-major, `m x n`) at `q`. With `derivatives == false` only the
    /// values are computed (for line searches). Also updates [`PostureProblem::measures`].
    ///
    /// Buffers: `grad` length `n`, `c_eq` length `m_eq`, `jac_eq` `m_eq * n`, `c_ineq` `m_ineq`,
    /// `jac_ineq` `m_ineq * n`. Precondition: [`PostureProblem::prepare`] has been called since
    /// the constraints, obstacles or options last changed.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        q: &[f64],
        derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), SkeletonError> {
        let n = self.n();
        forward_kinematics(&self.model, &mut self.data, q)?;
        let model = &*self.model;
        let data = &mut self.data;
        let w = &self.weights;
        // Objective.
        if derivatives {
            grad.iter_mut().for_each(|g| *g = 0.0);
        }
        let s = if derivatives { 1.0 } else { 0.0 };
        let mut obj = 0.0;
        let mut mv = MeasureValues {
            visual_acuity: 1.0,
            ..MeasureValues::default()
        };
        {
            let g = &mut *grad;
            // DOF held constant (see `hold_constant`) enter with their recorded values.
            let (dof_weights, held_jd, held_dc) = match &self.held {
                Some(h) if h.applies(&self.dof_weights, q) => (&h.weights[..], h.jd, h.dc),
                _ => (&self.dof_weights[..], 0.0, 0.0),
            };
            mv.joint_displacement = held_jd
                + measures::joint_displacement(model, q, dof_weights, s * w.joint_displacement, g);
            obj += w.joint_displacement * mv.joint_displacement;
            if w.discomfort != 0.0 {
                mv.discomfort =
                    held_dc + measures::discomfort(model, q, dof_weights, s * w.discomfort, g);
                obj += w.discomfort * mv.discomfort;
            }
            if w.potential_energy != 0.0 && derivatives {
                mv.delta_potential_energy_j = measures::delta_potential_energy(
                    model,
                    data,
                    self.v_neutral_j,
                    w.potential_energy * self.pe_scale,
                    &mut self.tmp,
                    g,
                );
            } else {
                mv.delta_potential_energy_j = potential_energy(model, data) - self.v_neutral_j;
            }
            obj += w.potential_energy * self.pe_scale * mv.delta_potential_energy_j;
            if let (Some(target), Some(gaze)) = (self.look_at, self.gaze.as_ref()) {
                let v = measures::vision(
                    model,
                    data,
                    gaze,
                    target,
                    w.head_tilt,
                    s * w.vision,
                    &mut self.vision_scratch,
                    g,
                );
                mv.visual_acuity = v.acuity;
                mv.gaze_angle_rad = v.angle_rad;
                mv.head_tilt = v.head_tilt;
                mv.eye_yaw_rad = v.eye_yaw_rad;
                mv.eye_pitch_rad = v.eye_pitch_rad;
                obj += w.vision * v.objective;
            }
        }
        *f = obj;
        self.measures = mv;
        // Constraints.
        let (mut ie, mut ii) = (0usize, 0usize);
        let ja = &mut self.jac_a;
        let put = |jac: &mut [f64], row: usize, cols: &[DVec3], dir: DVec3, scale: f64| {
            for (j, c) in cols.iter().enumerate().take(n) {
                jac[row * n + j] = scale * c.dot(dir);
            }
        };
        let mut released_obj = 0.0;
        for (ci, c) in self.constraints.iter().enumerate() {
            match c {
                PostureConstraint::Target { point, target, .. } => {
                    let x = world_point(data, point);
                    let r = x - *target;
                    if self.released.get(ci).copied().unwrap_or(false) {
                        // Released: w (sqrt(|r|^2 + e^2) - e) in the objective, rows identically
                        // zero.
                        let wr = self.release_weight;
                        let e = RELEASE_SMOOTHING_M;
                        let sd = (r.length_squared() + e * e).sqrt();
                        released_obj += wr * (sd - e);
                        let gdir = r * (wr / sd);
                        for k in 0..3 {
                            c_eq[ie + k] = 0.0;
                            if derivatives {
                                jac_eq[(ie + k) * n..(ie + k + 1) * n].fill(0.0);
                            }
                        }
                        if derivatives {
                            for_chain(model, data, point.joint, x, |j, col| {
                                grad[j] += gdir.dot(col);
                            });
                        }
                        ie += 3;
                        continue;
                    }
                    for k in 0..3 {
                        c_eq[ie + k] = r[k];
                    }
                    if derivatives {
                        let rows = &mut jac_eq[ie * n..(ie + 3) * n];
                        rows.fill(0.0);
                        let (rx, rest) = rows.split_at_mut(n);
                        let (ry, rz) = rest.split_at_mut(n);
                        for_chain(model, data, point.joint, x, |j, col| {
                            rx[j] = col.x;
                            ry[j] = col.y;
                            rz[j] = col.z;
                        });
                    }
                    ie += 3;
                }
                PostureConstraint::Plane {
                    point,
                    normal,
                    offset,
                    side,
                } => {
                    let x = world_point(data, point);
                    let v = normal.dot(x) - offset;
                    let (c, jac, row) = match side {
                        PlaneSide::On => {
                            ie += 1;
                            (&mut *c_eq, &mut *jac_eq, ie - 1)
                        }
                        PlaneSide::Above => {
                            ii += 1;
                            (&mut *c_ineq, &mut *jac_ineq, ii - 1)
                        }
                    };
                    c[row] = v;
                    if derivatives {
                        let r = &mut jac[row * n..(row + 1) * n];
                        r.fill(0.0);
                        for_chain(model, data, point.joint, x, |j, col| r[j] = normal.dot(col));
                    }
                }
                PostureConstraint::Axis {
                    joint,
                    axis_in_joint,
                    direction,
                } => {
                    frame_angular_jacobian(model, data, *joint, ja);
                    let a = data.world_from_joint[*joint].matrix3 * *axis_in_joint;
                    let u1 = direction.any_orthonormal_vector();
                    let u2 = direction.cross(u1);
                    let rows = AxisRows::new(a, *direction, u1, u2);
                    c_eq[ie] = rows.value[0];
                    c_eq[ie + 1] = rows.value[1];
                    if derivatives {
                        put(jac_eq, ie, ja, rows.omega[0], 1.0);
                        put(jac_eq, ie + 1, ja, rows.omega[1], 1.0);
                    }
                    ie += 2;
                    c_ineq[ii] = a.dot(*direction);
                    if derivatives {
                        put(jac_ineq, ii, ja, a.cross(*direction), 1.0);
                    }
                    ii += 1;
                }
            }
        }
        if let Some(b) = &self.balance {
            // Centre of pressure and its Jacobian (see `Balance`).
            let com = if derivatives {
                com_jacobian(model, data, &mut self.com_jac)
            } else {
                center_of_mass(model, data)
            };
            let (num, w) = b.moments(model, data, com);
            if w > 0.0 {
                let cop = num / w;
                if derivatives {
                    let wb = model.total_mass_kg() * GRAVITY_MPS2;
                    for (cj, c) in self.cop_jac.iter_mut().zip(&self.com_jac) {
                        *cj = c.truncate() * wb;
                    }
                    let cj = &mut self.cop_jac;
                    for (p, f) in &b.loads {
                        let x = world_point(data, p);
                        let (wk, fh) = (-f.z, f.truncate());
                        for_chain(model, data, p.joint, x, |j, col| {
                            cj[j] += col.truncate() * wk + fh * col.z;
                        });
                    }
                    cj.iter_mut().for_each(|v| *v /= w);
                }
                let h = b.hull.len();
                for k in 0..h {
                    let (pa, pb) = (&b.hull[k], &b.hull[(k + 1) % h]);
                    let (xa, xb) = (world_point(data, pa), world_point(data, pb));
                    let e = (xb - xa).truncate();
                    let len = e.length().max(1e-12);
                    let nrm = e.perp() / len;
                    let r = cop - xa.truncate();
                    let dist = nrm.dot(r);
                    c_ineq[ii] = dist - b.margin_m;
                    if derivatives {
                        // d(n . r) = n . dcop + g_a . da + g_b . db, with
                        // g_b = -perp(r) / L - s e / L^2 and g_a = perp(r) / L - n + s e / L^2.
                        let gb = -r.perp() / len - e * (dist / (len * len));
                        let ga = r.perp() / len - nrm + e * (dist / (len * len));
                        let row = &mut jac_ineq[ii * n..(ii + 1) * n];
                        for (v, cj) in row.iter_mut().zip(&self.cop_jac) {
                            *v = nrm.dot(*cj);
                        }
                        for_chain(model, data, pa.joint, xa, |j, col| {
                            row[j] += ga.dot(col.truncate());
                        });
                        for_chain(model, data, pb.joint, xb, |j, col| {
                            row[j] += gb.dot(col.truncate());
                        });
                    }
                    ii += 1;
                }
            } else {
                for _ in 0..b.rows() {
                    c_ineq[ii] = 1.0;
                    if derivatives {
                        jac_ineq[ii * n..(ii + 1) * n].fill(0.0);
                    }
                    ii += 1;
                }
            }
        }
        if self.options.self_collision {
            for slot in 0..self.options.max_self_collision {
                match self.collision_pairs.get(slot).copied().flatten() {
                    Some((a, b)) => {
                        let (sa, sb) = (&model.spheres[a as usize], &model.spheres[b as usize]);
                        let xa =
                            data.world_from_joint[sa.joint].transform_point3(sa.center_in_joint);
                        let xb =
                            data.world_from_joint[sb.joint].transform_point3(sb.center_in_joint);
                        let d = xa - xb;
                        let rr = sa.radius_m + sb.radius_m;
                        // Founding paper, equation (3): |x_i - x_j|^2 >= (R_i + R_j)^2.
                        c_ineq[ii] = d.length_squared() - rr * rr;
                        if derivatives {
                            // 2 d . (J_a - J_b), the shared part of the chains cancelling.
                            let r = &mut jac_ineq[ii * n..(ii + 1) * n];
                            r.fill(0.0);
                            let d2 = 2.0 * d;
                            for_chain(model, data, sa.joint, xa, |j, col| r[j] += d2.dot(col));
                            for_chain(model, data, sb.joint, xb, |j, col| r[j] -= d2.dot(col));
                        }
                    }
                    None => {
                        c_ineq[ii] = 1.0;
                        if derivatives {
                            jac_ineq[ii * n..(ii + 1) * n]
                                .iter_mut()
                                .for_each(|v| *v = 0.0);
                        }
                    }
                }
                ii += 1;
            }
        }
        if !self.obstacles.is_empty() {
            for slot in 0..self.options.max_obstacle {
                match self.obstacle_pairs.get(slot).copied().flatten() {
                    Some((s_idx, o)) => {
                        let sp = &model.spheres[s_idx as usize];
                        let x =
                            data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint);
                        let (dist, normal) = signed_distance(&self.obstacles[o as usize], x);
                        c_ineq[ii] = dist - sp.radius_m;
                        if derivatives {
                            let r = &mut jac_ineq[ii * n..(ii + 1) * n];
                            r.fill(0.0);
                            for_chain(model, data, sp.joint, x, |j, col| r[j] = normal.dot(col));
                        }
                    }
                    None => {
                        c_ineq[ii] = 1.0;
                        if derivatives {
                            jac_ineq[ii * n..(ii + 1) * n]
                                .iter_mut()
                                .for_each(|v| *v = 0.0);
                        }
                    }
                }
                ii += 1;
            }
        }
        *f += released_obj;
        Ok(())
    }
}

impl PostureProblem {
    /// Adds to `diag` (length `n`) the curvature of the released targets' distances
    /// ([`PostureProblem::released`]) at `q`, for the initial quasi-Newton matrix of the
    /// SQP: for `w (s - e)` with `s = sqrt(|r|^2 + e^2)`, `(w / s) (|J_j|^2 - (r . J_j)^2 / s^2)`
    /// plus `|w r/s . ∂²p/∂q_j²|`, where a
    /// revolute joint `j` with world axis `z` and origin `o` has
    /// `∂²p/∂q_j² = z × (z × (p - o))`. Adds nothing when no target is released.
    pub fn released_curvature(&mut self, q: &[f64], diag: &mut [f64]) -> Result<(), SkeletonError> {
        if !self.released.iter().any(|&r| r) {
            return Ok(());
        }
        let n = self.n();
        forward_kinematics(&self.model, &mut self.data, q)?;
        let m = &*self.model;
        let d = &self.data;
        let w = self.release_weight;
        for (ci, c) in self.constraints.iter().enumerate() {
            let PostureConstraint::Target { point, target, .. } = c else {
                continue;
            };
            if !self.released.get(ci).copied().unwrap_or(false) {
                continue;
            }
            let p = point_jacobian(m, d, point.joint, point.point_in_joint, &mut self.jac_a);
            let r = p - *target;
            let e = RELEASE_SMOOTHING_M;
            let sd = (r.length_squared() + e * e).sqrt();
            let u = r / sd;
            for j in 0..n.min(diag.len()) {
                let jj = self.jac_a[j];
                diag[j] += w / sd * (jj.length_squared() - u.dot(jj).powi(2));
            }
            let mut j = point.joint;
            while j != skeleton::model::NO_PARENT {
                if m.kinds[j] == JointKind::Revolute
                    && let Some(dj) = diag.get_mut(j)
                {
                    let wj = &d.world_from_joint[j];
                    let z = wj.matrix3.z_axis;
                    *dj += w * u.dot(z.cross(z.cross(p - wj.translation))).abs();
                }
                j = m.parents[j];
            }
        }
        Ok(())
    }

    /// The curvature of the separable part of the objective at `q` (length `nv`), the
    /// weighted joint displacement and discomfort with the weights
    /// [`PostureProblem::evaluate`] uses ([`measures::separable_curvature`]), of the DOF
    /// `dofs` into `diag` (`diag[k]` for DOF `dofs[k]`).
    pub fn separable_curvature(&self, q: &[f64], dofs: &[usize], diag: &mut [f64]) {
        let weights = match &self.held {
            Some(h) if h.applies(&self.dof_weights, q) => &h.weights[..],
            _ => &self.dof_weights[..],
        };
        let w = &self.weights;
        for (d, &i) in diag.iter_mut().zip(dofs) {
            let (Some(&qi), Some(&wi)) = (q.get(i), weights.get(i)) else {
                *d = 0.0;
                continue;
            };
            *d = measures::separable_curvature_of(
                &self.model,
                i,
                qi,
                wi * w.joint_displacement,
                wi,
                w.discomfort,
            );
        }
    }
}

/// DOF held at fixed values whose separable measure terms are recorded once (see
/// [`PostureProblem::hold_constant`]).
#[derive(Debug, Clone)]
struct Held {
    /// `dof_weights` with the held DOF zeroed (the measures skip DOF of zero weight).
    weights: Vec<f64>,
    /// The `dof_weights` the record was made with.
    source: Vec<f64>,
    /// Index and value of each held DOF.
    values: Vec<(usize, f64)>,
    /// Joint displacement and discomfort of the held DOF.
    jd: f64,
    dc: f64,
}

impl Held {
    /// Whether the record still describes the problem at `q`.
    fn applies(&self, dof_weights: &[f64], q: &[f64]) -> bool {
        self.source == dof_weights && self.values.iter().all(|&(i, v)| q.get(i) == Some(&v))
    }
}

impl PostureProblem {
    /// Records the joint displacement and discomfort of the DOF with `held[i]` at their values
    /// in `q`, so that [`PostureProblem::evaluate`] adds them as constants instead of
    /// evaluating their terms (the reduced problem of [`crate::ik`] holds the DOF no
    /// constraint depends on at fixed values). The record is ignored at any posture where a
    /// held DOF has another value, or once `dof_weights` change; `held` of the wrong length
    /// clears it.
    pub fn hold_constant(&mut self, held: &[bool], q: &[f64]) {
        let n = self.n();
        self.held = None;
        if held.len() != n || q.len() != n || !held.iter().any(|&h| h) {
            return;
        }
        let only: Vec<f64> = (0..n)
            .map(|i| if held[i] { self.dof_weights[i] } else { 0.0 })
            .collect();
        let mut g = vec![0.0; n];
        let m = &*self.model;
        let jd = measures::joint_displacement(m, q, &only, 0.0, &mut g);
        let dc = measures::discomfort(m, q, &only, 0.0, &mut g);
        self.held = Some(Held {
            weights: (0..n)
                .map(|i| if held[i] { 0.0 } else { self.dof_weights[i] })
                .collect(),
            source: self.dof_weights.clone(),
            values: (0..n).filter(|&i| held[i]).map(|i| (i, q[i])).collect(),
            jd,
            dc,
        });
    }
}

/// World position of a body point (after forward kinematics).
#[inline]
fn world_point(data: &Data, p: &PointRef) -> DVec3 {
    data.world_from_joint[p.joint].transform_point3(p.point_in_joint)
}

/// Calls `f(j, column)` for every DOF `j` on the chain from `joint` to the root, with the
/// column `∂p/∂q_j` of the world point `p` rigidly attached to `joint`: `z_j × (p - o_j)` for
/// a revolute joint, `z_j` for a prismatic one (as [`point_jacobian`], without touching the
/// DOF off the chain).
#[inline]
fn for_chain(model: &Model, data: &Data, joint: usize, p: DVec3, mut f: impl FnMut(usize, DVec3)) {
    let mut j = joint;
    while j != skeleton::model::NO_PARENT {
        let w = &data.world_from_joint[j];
        let z = w.matrix3.z_axis;
        f(
            j,
            match model.kinds[j] {
                JointKind::Revolute => z.cross(p - w.translation),
                JointKind::Prismatic => z,
            },
        );
        j = model.parents[j];
    }
}

/// Puts the `chosen` pairs (closest first) into `slots` (resized to `k`): a pair already in a
/// slot keeps it, so the rows of pairs that stay chosen keep their meaning from one frame to
/// the next; new pairs take the free slots in order. `O(k^2)`, no allocation once sized.
fn assign_slots(slots: &mut Vec<Option<(u16, u16)>>, chosen: &[(f64, (u16, u16))], k: usize) {
    slots.resize(k, None);
    for slot in slots.iter_mut() {
        if let Some(p) = *slot
            && !chosen.iter().any(|c| c.1 == p)
        {
            *slot = None;
        }
    }
    for c in chosen {
        if slots.contains(&Some(c.1)) {
            continue;
        }
        if let Some(free) = slots.iter_mut().find(|s| s.is_none()) {
            *free = Some(c.1);
        }
    }
}

/// Whether DOF `i` is one of the floating base's.
fn is_root_dof(model: &Model, i: usize) -> bool {
    i < model.floating_base_dofs
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DMat3;

    /// The axis `d` turned by `theta` about the unit `about` (perpendicular to `d`).
    fn turned(d: DVec3, about: DVec3, theta: f64) -> DVec3 {
        DMat3::from_axis_angle(about, theta) * d
    }

    #[test]
    fn axis_rows_are_the_rotation_vector_and_their_gradient_is_its_derivative() {
        let d = DVec3::new(0.3, -0.5, 0.8).normalize();
        let u1 = d.any_orthonormal_vector();
        let u2 = d.cross(u1);
        let about = (u1 * 0.6 + u2 * 0.8).normalize();
        for theta in [
            0.0,
            3e-5,
            2e-4,
            0.3,
            1.2,
            std::f64::consts::FRAC_PI_2,
            2.0,
            2.9,
        ] {
            let a = turned(d, about, theta);
            let rows = AxisRows::new(a, d, u1, u2);
            // The rows' length is 2 tan(θ/2): the Gibbs vector of the rotation taking a to d.
            let len = rows.value[0].hypot(rows.value[1]);
            let want = 2.0 * (theta / 2.0).tan();
            assert!(
                (len - want).abs() < 1e-12 * (1.0 + want),
                "theta {theta}: |rows| {len}"
            );
            // Central differences along three angular velocities.
            let h = 1e-6;
            for w in [DVec3::X, DVec3::Y, DVec3::Z] {
                let ap = DMat3::from_axis_angle(w, h) * a;
                let am = DMat3::from_axis_angle(w, -h) * a;
                let (rp, rm) = (AxisRows::new(ap, d, u1, u2), AxisRows::new(am, d, u1, u2));
                for k in 0..2 {
                    let fd = (rp.value[k] - rm.value[k]) / (2.0 * h);
                    let an = rows.omega[k].dot(w);
                    assert!(
                        (fd - an).abs() < 1e-7 * (1.0 + an.abs()),
                        "theta {theta}, row {k}, omega {w}: {an} against {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn axis_rows_have_a_full_rank_gradient_where_the_sine_rows_do_not() {
        // The axis perpendicular to the direction: the sine rows' gradients (a x u1, a x u2)
        // have rank 1 there; the angle's have rank 2.
        let d = DVec3::Z;
        let (u1, u2) = (DVec3::X, DVec3::Y);
        let a = DVec3::X;
        let rows = AxisRows::new(a, d, u1, u2);
        let sine = [a.cross(u1), a.cross(u2)];
        assert!(sine[0].cross(sine[1]).length() < 1e-15);
        let area = rows.omega[0].cross(rows.omega[1]).length();
        assert!(area > 0.5, "rank-2 gradient expected, area {area}");
    }
}
