//! Grasp prediction: the posture problem of the founding paper (its equation (1)) restricted to
//! the 25-DOF hand (optionally with the wrist, forearm or whole arm), with contact, closure,
//! opposition and non-penetration constraints against one object.
//!
//! The paper introduces its 25-DOF hand as "the first step to study hand grasping". A grasp
//! here is the posture that minimises the hand's joint displacement and discomfort
//! ([`crate::measures`], restricted to the free DOF) subject to:
//!
//! - **contact** (equalities): each contact digit's pad, a sphere of the digit's radius at the
//!   end of its distal phalanx, touches the object: `d(p_pad) - r = 0`, with `d` the signed
//!   distance to the object's surface ([`Obstacle::signed_distance`]); in a power grasp the
//!   palm point touches it too, `d(p_palm) = 0`, when the wrist can move (with the hand alone
//!   the object is placed against the palm);
//! - **no penetration** (inequalities): every other sphere of the phalanges stays outside,
//!   `d(c_k) - r >= 0`: finger spheres of this module ([`FingerSphere`], radius
//!   [`FINGER_RADIUS_PER_HB`] times hand breadth, centres at most 1.5 radii apart along each
//!   phalanx; the thumb metacarpal, in the thenar eminence, has none), kept apart from the
//!   model's self-collision spheres (whose pairs they do not change);
//! - **closure** of a power grasp (inequalities): each fingertip pad wraps at least
//!   [`GraspSpec::close_angle_rad`] around the object from the palm, measured in the plane of
//!   the palmar and distal directions ([`wrap_angle`]); the default, [`closing_angle`] of a
//!   friction coefficient of 0.3 (146.6 degrees), is where the palm and the fingertip can
//!   squeeze the object by friction (force closure of two contacts);
//! - **thumb opposition** (inequality, pinch and tripod): the thumb pad lies on the opposite
//!   side of the object's centre from the index pad, `-(u . v) >= 0` with `u`, `v` the pads'
//!   offsets from the centre (perpendicular to the object's axis, if it has one). In a power
//!   grasp the thumb's pad only has to touch the object: on a handle across the palm the
//!   model's thumb, whose flexion axes lie nearly along the palmar direction, rests on the
//!   handle's radial end (the top of a joystick) rather than wrapping around it;
//! - optionally **DIP-PIP coupling** (equalities): `q_DIP = k q_PIP` per finger, `k = 2/3`
//!   after Rijpkema & Girard, "Computer animation of knowledge-based human grasping",
//!   SIGGRAPH 1991;
//! - the joint ranges of the model (the hand's from `data/hand_joint_rom.csv`).
//!
//! The problem is solved on a [`reduced_model`] (only the hand's DOF, or the arm's too), so a
//! grasp has 25 to 32 variables; [`GraspSession`] keeps the problem and the SQP solver for
//! repeated solves, [`solve_grasp`] is the one-call form. An object the fingers cannot close
//! around gives [`GraspStatus::Unreachable`] with each digit's residuals: the closure of each
//! digit that misses it is given up and the grasp solved again ([`GraspSession::solve`]), so
//! the pads still touch the object where they can (contacts and closures give way in the SQP's
//! elastic mode before non-penetration does). Fingers do not collide with each other here.

use glam::{DAffine3, DMat3, DVec3};
use serde::{Deserialize, Serialize};
use skeleton::kinematics::forward_kinematics;
use skeleton::model::NO_PARENT;
use skeleton::reduce::reduced_model;
use skeleton::{Data, JointKind, Model, SkeletonError};

use crate::geometry::{Obstacle, TriMesh};
use crate::measures;
use crate::sqp::{NlpProblem, SolveReport, SqpOptions, SqpSolver, SqpStart, SqpStatus};

/// Errors of setting up a grasp.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// The model lacks a hand DOF or point, or a posture has the wrong length.
    #[error("{0}")]
    Model(#[from] SkeletonError),
    /// A value of the spec is out of range.
    #[error("invalid grasp: {0}")]
    Invalid(String),
}

/// Which hand (the body's [`skeleton::Side`], re-exported here for the grasp API).
pub use skeleton::Side;

/// The grasp type (Napier 1956: power and precision grips).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspKind {
    /// All five pads and the palm on the object, the fingers closed around it.
    #[default]
    Power,
    /// Thumb and index pads (pinch), the thumb opposing the index.
    Pinch,
    /// Thumb, index and middle pads (tripod), the thumb opposing the index.
    Tripod,
}

/// Which DOF the grasp may move; the rest of the body stays at the initial posture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mobility {
    /// The hand's 25 DOF.
    #[default]
    Hand,
    /// The hand, the wrist and the forearm's pronation.
    Wrist,
    /// The hand and the whole arm (the shoulder joint centre stays where it is).
    Arm,
}

/// The object to grasp, in the frame given by [`GraspSpec::frame`]: any obstacle shape (a
/// cylinder, ball, box, capsule or closed mesh), with its signed distance and gradient.
pub type GraspObject = Obstacle;

fn identity() -> DMat3 {
    DMat3::IDENTITY
}

/// A handle (cylinder) of `diameter_m` and `height_m` across the palm of `side`, in the
/// palm frame ([`ObjectFrame::Palm`]): it touches the palm point, and its radial end (the
/// top of a joystick held with the thumb up) lies `top_radial_m` radially from it, so
/// that the thumb can rest on the end. `top_radial_m = height_m / 2` centres it on the
/// palm point.
pub fn handle_across_palm(
    side: Side,
    diameter_m: f64,
    height_m: f64,
    top_radial_m: f64,
) -> Obstacle {
    // The palm frame's x (distal x palmar) is radial on the right hand, ulnar on the left.
    let radial = match side {
        Side::Right => 1.0,
        Side::Left => -1.0,
    };
    Obstacle::Cylinder {
        center: DVec3::new(
            radial * (top_radial_m - 0.5 * height_m),
            0.0,
            0.5 * diameter_m,
        ),
        axis: DVec3::X,
        radius: 0.5 * diameter_m,
        height: height_m,
    }
}

/// Checks the object's sizes and finiteness.
fn validate_object(object: &Obstacle) -> Result<(), GraspError> {
    let bad = |w: &str| Err(GraspError::Invalid(w.to_owned()));
    match object {
        Obstacle::Cylinder {
            center,
            axis,
            radius,
            height,
        } => {
            if !center.is_finite() || !axis.is_finite() || axis.length() < 1e-9 {
                return bad("cylinder centre and axis must be finite, the axis nonzero");
            }
            if !(radius.is_finite() && *radius > 0.0 && height.is_finite() && *height > 0.0) {
                return bad("cylinder radius and height must be positive");
            }
        }
        Obstacle::Sphere { center, radius } => {
            if !(center.is_finite() && radius.is_finite() && *radius > 0.0) {
                return bad("sphere centre must be finite and its radius positive");
            }
        }
        Obstacle::Box {
            center,
            half_extents,
            rotation,
        } => {
            if !(center.is_finite()
                && rotation.is_finite()
                && half_extents.is_finite()
                && half_extents.min_element() > 0.0)
            {
                return bad("box centre, rotation and half extents must be finite, positive");
            }
        }
        Obstacle::Capsule { a, b, radius } => {
            if !(a.is_finite() && b.is_finite() && radius.is_finite() && *radius > 0.0) {
                return bad("capsule ends must be finite and its radius positive");
            }
        }
        Obstacle::Mesh(m) => {
            if m.triangles.is_empty() {
                return bad("mesh has no triangles");
            }
        }
    }
    Ok(())
}

/// The frame [`GraspSpec::object`] is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectFrame {
    /// The palm frame at the initial posture ([`PalmFrame`]): origin at the palm point, +y
    /// distal (wrist to middle MCP), +z palmar (out of the palm), +x = y x z.
    #[default]
    Palm,
    /// The world.
    World,
}

/// The palm frame of one hand at a posture: origin at the palm point (on the palm's skin),
/// `distal` from the wrist joint centre to the middle finger's MCP, `palmar` out of the palm
/// (perpendicular to `distal`), `across = distal x palmar`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PalmFrame {
    /// The palm point (m, world).
    pub origin: DVec3,
    /// Unit distal direction.
    pub distal: DVec3,
    /// Unit palmar direction.
    pub palmar: DVec3,
    /// Unit `distal x palmar` (radial on the left hand, ulnar on the right).
    pub across: DVec3,
}

impl PalmFrame {
    /// The palm frame of `side` at posture `q` of the full body model.
    pub fn at(model: &Model, side: Side, q: &[f64]) -> Result<PalmFrame, GraspError> {
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, q)?;
        Self::from_data(model, &data, side)
    }

    /// The palm frame of `side` for the posture whose forward kinematics is in `data`.
    pub fn from_data(model: &Model, data: &Data, side: Side) -> Result<PalmFrame, GraspError> {
        if data.world_from_joint.len() != model.nv() {
            return Err(GraspError::Invalid(
                "the kinematics are of another model".to_owned(),
            ));
        }
        let s = side.prefix();
        let pt = |name: &str| -> Result<DVec3, GraspError> {
            let p = &model.points[model.point_index(name)?];
            Ok(data.world_from_joint[p.joint].transform_point3(p.point_in_joint))
        };
        let wrist = pt(&format!("{s}_wrist"))?;
        let palm = pt(&format!("{s}_palm"))?;
        let met3 =
            data.world_from_joint[model.dof_index(&format!("{s}_middle_mcp_flexion"))?].translation;
        let distal = (met3 - wrist).normalize();
        let off = palm - wrist;
        let palmar = (off - distal * off.dot(distal)).normalize();
        if !distal.is_finite() || !palmar.is_finite() {
            return Err(GraspError::Invalid("degenerate palm frame".to_owned()));
        }
        Ok(PalmFrame {
            origin: palm,
            distal,
            palmar,
            across: distal.cross(palmar),
        })
    }

    /// World from palm-frame coordinates `(across, distal, palmar)`.
    pub fn world_from_palm(&self) -> DAffine3 {
        DAffine3::from_mat3_translation(
            DMat3::from_cols(self.across, self.distal, self.palmar),
            self.origin,
        )
    }
}

/// What to grasp and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GraspSpec {
    /// Which hand.
    pub side: Side,
    /// Power, pinch or tripod.
    pub kind: GraspKind,
    /// The object, in `frame`.
    pub object: Obstacle,
    /// The frame of `object`.
    pub frame: ObjectFrame,
    /// Which DOF move.
    pub mobility: Mobility,
    /// Couple each finger's DIP flexion to its PIP flexion, `q_DIP = k q_PIP` (Rijpkema &
    /// Girard 1991 use `k = 2/3`); `None` leaves the DIP free.
    pub couple_dip: Option<f64>,
    /// Least wrap of each fingertip pad around the object from the palm, in a power grasp
    /// (rad; [`wrap_angle`]). Default [`closing_angle`] of [`DEFAULT_FRICTION`] (146.6
    /// degrees): the palm and each fingertip squeeze the object by friction.
    pub close_angle_rad: f64,
    /// Weight of the joint displacement of the free DOF.
    pub joint_displacement: f64,
    /// Weight of the discomfort of the free DOF.
    pub discomfort: f64,
    /// A contact counts as reached within this distance (m). Default 0.5 mm.
    pub tolerance_m: f64,
}

impl Default for GraspSpec {
    fn default() -> Self {
        Self {
            side: Side::Right,
            kind: GraspKind::Power,
            object: handle_across_palm(Side::Right, 0.04, 0.12, 0.02),
            frame: ObjectFrame::Palm,
            mobility: Mobility::Hand,
            couple_dip: None,
            close_angle_rad: closing_angle(DEFAULT_FRICTION),
            joint_displacement: 1.0,
            discomfort: 1.0,
            tolerance_m: 5e-4,
        }
    }
}

/// Friction coefficient of skin on a handle for the default closing angle: 0.3, the low end of
/// the coefficients measured for the finger pad on smooth handle materials (about 0.3 to 1),
/// so that the default asks for a grip that holds on a slippery handle.
pub const DEFAULT_FRICTION: f64 = 0.3;

/// The least wrap angle of a fingertip around a round object, from the palm contact, for the
/// palm and the fingertip to squeeze the object with friction coefficient `mu`: two contacts
/// hold an object by friction (force closure) when the segment between them lies inside both
/// friction cones (V.-D. Nguyen, "Constructing force-closure grasps", Int. J. Robotics
/// Research 7(3), 1988); on a circle the segment from the palm contact to a contact at wrap
/// `theta` makes `(pi - theta) / 2` with each normal, so `theta >= pi - 2 atan(mu)`
/// (146.6 degrees at `mu = 0.3`).
pub fn closing_angle(mu: f64) -> f64 {
    std::f64::consts::PI - 2.0 * mu.max(0.0).atan()
}

/// Ratio of DIP to PIP flexion in natural finger motion, Rijpkema & Girard (1991).
pub const DIP_PIP_RATIO: f64 = 2.0 / 3.0;

/// Radius of the finger spheres as a fraction of hand breadth: the model's digit radius
/// (`skeleton::body`, 0.09 HB, a finger breadth of 0.18 HB: 13 mm for the 5th-percentile
/// female hand of 72 mm, 17 mm for the 95th-percentile male's 96 mm).
pub const FINGER_RADIUS_PER_HB: f64 = 0.09;

/// The five digits, thumb first.
pub const DIGITS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// Wrap angle of `p` around the centre `c` from the palm (rad, in `[0, 2 pi)`), measured in the
/// plane of `palmar` and `distal`: 0 on the palm side, pi/2 on the distal side, pi on the far
/// side, 3 pi/2 on the proximal side. `theta = pi - atan2((p-c).distal, (p-c).palmar)`.
pub fn wrap_angle(p: DVec3, c: DVec3, palmar: DVec3, distal: DVec3) -> f64 {
    let v = p - c;
    std::f64::consts::PI - v.dot(distal).atan2(v.dot(palmar))
}

/// Gradient of [`wrap_angle`] with respect to `p`.
pub fn wrap_angle_gradient(p: DVec3, c: DVec3, palmar: DVec3, distal: DVec3) -> DVec3 {
    let v = p - c;
    let (x, y) = (v.dot(palmar), v.dot(distal));
    let r2 = (x * x + y * y).max(1e-18);
    -(distal * x - palmar * y) / r2
}

/// A sphere on a phalanx of the reduced hand model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FingerSphere {
    /// Digit index in [`DIGITS`].
    pub digit: usize,
    /// Joint (of the reduced model) the sphere moves with.
    pub joint: usize,
    /// Centre in that joint's frame (m).
    pub center_in_joint: DVec3,
    /// Radius (m).
    pub radius_m: f64,
}

/// One row of the problem, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Row {
    /// Pad of digit `d` on the surface.
    Contact(usize),
    /// The palm point on the surface.
    Palm,
    /// DIP of finger `d` coupled to its PIP (reduced DOF indices).
    Couple(usize, usize),
    /// Sphere `k` outside the object.
    Clear(usize),
    /// Digit `d`'s pad wrapped at least the closing angle.
    Close(usize),
    /// Thumb opposition.
    Oppose,
}

/// The grasp NLP on the reduced hand model ([`NlpProblem`]).
#[derive(Debug, Clone)]
pub struct GraspProblem {
    /// The reduced model (the free DOF only).
    pub model: Model,
    /// Its buffers.
    pub data: Data,
    /// The object in the world.
    pub object: Obstacle,
    /// The palm frame at the initial posture.
    pub palm: PalmFrame,
    /// The finger spheres (pads are the last sphere of each digit: `pads[d]`).
    pub spheres: Vec<FingerSphere>,
    /// Index in `spheres` of each digit's pad.
    pub pads: [usize; 5],
    /// Full-model index of each reduced DOF.
    pub full_index: Vec<usize>,
    /// The full posture the grasp starts from (the DOF not in the reduced model keep it).
    pub q_full0: Vec<f64>,
    /// Per reduced DOF weight of the measures.
    pub dof_weights: Vec<f64>,
    /// The spec.
    pub spec: GraspSpec,
    /// Reduced-model index of the palm point when the wrist moves (with the hand alone the palm
    /// stays at `palm.origin`).
    palm_point: Option<usize>,
    eq_rows: Vec<Row>,
    ineq_rows: Vec<Row>,
    grad_scratch: Vec<f64>,
    /// Digits whose closure row is given up (identically satisfied): see
    /// [`GraspSession::solve`].
    pub released: [bool; 5],
}

impl GraspProblem {
    /// Sets up the grasp of `spec` for the full body `model` starting at the full posture
    /// `q0` (length `model.nv()`).
    pub fn new(model: &Model, spec: &GraspSpec, q0: &[f64]) -> Result<GraspProblem, GraspError> {
        validate_object(&spec.object)?;
        if q0.len() != model.nv() || q0.iter().any(|v| !v.is_finite()) {
            return Err(GraspError::Invalid(format!(
                "initial posture needs {} finite values, got {}",
                model.nv(),
                q0.len()
            )));
        }
        if !(spec.close_angle_rad.is_finite()
            && spec.tolerance_m.is_finite()
            && spec.tolerance_m > 0.0
            && spec.joint_displacement.is_finite()
            && spec.discomfort.is_finite())
        {
            return Err(GraspError::Invalid(
                "closing angle, tolerance and weights must be finite".to_owned(),
            ));
        }
        if let Some(k) = spec.couple_dip
            && !(k.is_finite() && (0.0..=2.0).contains(&k))
        {
            return Err(GraspError::Invalid(format!(
                "DIP-PIP ratio {k} outside 0..2"
            )));
        }
        let s = spec.side.prefix();
        let mut keep: Vec<String> = Vec::new();
        match spec.mobility {
            Mobility::Hand => {}
            Mobility::Wrist => keep.extend(
                [
                    "forearm_pronation",
                    "wrist_flexion",
                    "wrist_radial_deviation",
                ]
                .map(|n| format!("{s}_{n}")),
            ),
            Mobility::Arm => keep.extend(
                [
                    "shoulder_flexion",
                    "shoulder_abduction",
                    "shoulder_internal_rotation",
                    "elbow_flexion",
                    "forearm_pronation",
                    "wrist_flexion",
                    "wrist_radial_deviation",
                ]
                .map(|n| format!("{s}_{n}")),
            ),
        }
        let hand_prefixes: Vec<String> = DIGITS.iter().map(|d| format!("{s}_{d}_")).collect();
        keep.extend(
            model
                .dof_names
                .iter()
                .filter(|n| hand_prefixes.iter().any(|p| n.starts_with(p)))
                .cloned(),
        );
        if keep.len() < 25 {
            return Err(GraspError::Invalid(format!(
                "the model has no 25-DOF {s} hand"
            )));
        }
        let names: Vec<&str> = keep.iter().map(String::as_str).collect();
        let reduced = reduced_model(model, &names, q0)?;
        let full_index = reduced
            .dof_names
            .iter()
            .map(|n| model.dof_index(n))
            .collect::<Result<Vec<_>, _>>()?;
        let palm = PalmFrame::at(model, spec.side, q0)?;
        let object = match spec.frame {
            ObjectFrame::Palm => spec.object.transformed(&palm.world_from_palm()),
            ObjectFrame::World => spec.object.clone(),
        };
        let hb = model
            .anthropometry
            .as_ref()
            .map(|a| a.hand_breadth_m)
            .unwrap_or(0.088);
        let radius = FINGER_RADIUS_PER_HB * hb;
        // Reduced posture equal to q0 on the kept DOF.
        let x0: Vec<f64> = full_index.iter().map(|&i| q0[i]).collect();
        let mut data = Data::new(&reduced);
        forward_kinematics(&reduced, &mut data, &x0)?;
        let origin = |name: &str| -> Result<(usize, DVec3), GraspError> {
            let j = reduced.dof_index(name)?;
            Ok((j, data.world_from_joint[j].translation))
        };
        let mut spheres = Vec::new();
        let mut pads = [0usize; 5];
        for (d, digit) in DIGITS.iter().enumerate() {
            // Joints at the proximal end of each phalanx, and the joint each phalanx moves with.
            let (ends, carriers): (Vec<&str>, Vec<&str>) = if *digit == "thumb" {
                (
                    vec!["cmc_flexion", "mcp_flexion", "ip_flexion"],
                    vec!["cmc_abduction", "mcp_abduction", "ip_flexion"],
                )
            } else {
                (
                    vec!["mcp_flexion", "pip_flexion", "dip_flexion"],
                    vec!["mcp_abduction", "pip_flexion", "dip_flexion"],
                )
            };
            let mut joints_at = Vec::new();
            for e in &ends {
                joints_at.push(origin(&format!("{s}_{digit}_{e}"))?.1);
            }
            let tip = {
                let p = &reduced.points[reduced.point_index(&format!("{s}_{digit}_tip"))?];
                data.world_from_joint[p.joint].transform_point3(p.point_in_joint)
            };
            joints_at.push(tip);
            for k in 0..3 {
                let carrier = reduced.dof_index(&format!("{s}_{digit}_{}", carriers[k]))?;
                let a = joints_at[k];
                let mut b = joints_at[k + 1];
                if k == 2 {
                    // The pad sphere ends at the fingertip.
                    let dir = (b - a).normalize_or_zero();
                    b -= dir * radius;
                }
                let len = (b - a).length();
                // Centres at most 1.5 radii apart: the chain of spheres dips between two by
                // under 0.35 radius (2.3 mm for the large hand).
                let count = (len / (1.5 * radius)).ceil().max(1.0) as usize;
                // The thumb metacarpal lies in the thenar eminence (soft tissue that gives way
                // in a power grip): palm, not finger, and without spheres; a finger's MCP
                // knuckle has one.
                if k == 0 && *digit == "thumb" {
                    continue;
                }
                let first = usize::from(k != 0);
                let inv = data.world_from_joint[carrier].inverse();
                for i in first..=count {
                    let c = a.lerp(b, i as f64 / count as f64);
                    spheres.push(FingerSphere {
                        digit: d,
                        joint: carrier,
                        center_in_joint: inv.transform_point3(c),
                        radius_m: radius,
                    });
                }
            }
            pads[d] = spheres.len() - 1;
        }
        let mut dof_weights = vec![1.0; reduced.nv()];
        for (w, n) in dof_weights.iter_mut().zip(&reduced.dof_names) {
            if !hand_prefixes.iter().any(|p| n.starts_with(p)) && spec.mobility == Mobility::Hand {
                *w = 0.0;
            }
        }
        let contacts: &[usize] = match spec.kind {
            GraspKind::Power => &[0, 1, 2, 3, 4],
            GraspKind::Pinch => &[0, 1],
            GraspKind::Tripod => &[0, 1, 2],
        };
        let mut eq_rows: Vec<Row> = contacts.iter().map(|&d| Row::Contact(d)).collect();
        let palm_point = if spec.mobility == Mobility::Hand {
            None
        } else {
            if spec.kind == GraspKind::Power {
                eq_rows.push(Row::Palm);
            }
            Some(reduced.point_index(&format!("{s}_palm"))?)
        };
        if let Some(_k) = spec.couple_dip {
            for digit in &DIGITS[1..] {
                eq_rows.push(Row::Couple(
                    reduced.dof_index(&format!("{s}_{digit}_dip_flexion"))?,
                    reduced.dof_index(&format!("{s}_{digit}_pip_flexion"))?,
                ));
            }
        }
        let mut ineq_rows: Vec<Row> = (0..spheres.len())
            .filter(|k| !contacts.iter().any(|&d| pads[d] == *k))
            .map(Row::Clear)
            .collect();
        match spec.kind {
            GraspKind::Power => {
                ineq_rows.extend((1..5).map(Row::Close));
            }
            GraspKind::Pinch | GraspKind::Tripod => ineq_rows.push(Row::Oppose),
        }
        let n = reduced.nv();
        Ok(GraspProblem {
            data,
            object,
            palm,
            spheres,
            pads,
            full_index,
            q_full0: q0.to_vec(),
            dof_weights,
            spec: spec.clone(),
            palm_point,
            eq_rows,
            ineq_rows,
            grad_scratch: vec![0.0; n],
            released: [false; 5],
            model: reduced,
        })
    }

    /// The reduced posture of the full posture `q` (length of the full model).
    pub fn variables(&self, q: &[f64]) -> Vec<f64> {
        self.full_index
            .iter()
            .map(|&i| q.get(i).copied().unwrap_or(0.0))
            .collect()
    }

    /// The full posture for reduced variables `x`.
    pub fn full_posture(&self, x: &[f64]) -> Vec<f64> {
        let mut q = self.q_full0.clone();
        for (&i, v) in self.full_index.iter().zip(x) {
            q[i] = *v;
        }
        q
    }

    /// World centre of sphere `k` (after forward kinematics of `self.data`).
    fn centre(&self, k: usize) -> DVec3 {
        let sp = &self.spheres[k];
        self.data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint)
    }

    /// Contact residual of digit `d` at the last evaluated posture: signed distance of the
    /// pad's surface to the object's (m; 0 in contact, negative when it penetrates).
    fn pad_gap(&self, d: usize) -> f64 {
        let k = self.pads[d];
        self.object.signed_distance(self.centre(k)).0 - self.spheres[k].radius_m
    }

    fn row_value(&self, row: Row, x: &[f64]) -> f64 {
        let c = self.object.center();
        let scale = self.object.size_m();
        match row {
            Row::Contact(d) => self.pad_gap(d),
            Row::Palm => match self.palm_point {
                Some(p) => {
                    let bp = &self.model.points[p];
                    let w =
                        self.data.world_from_joint[bp.joint].transform_point3(bp.point_in_joint);
                    self.object.signed_distance(w).0
                }
                None => 0.0,
            },
            Row::Couple(dip, pip) => {
                x[dip] - self.spec.couple_dip.unwrap_or(DIP_PIP_RATIO) * x[pip]
            }
            Row::Clear(k) => {
                self.object.signed_distance(self.centre(k)).0 - self.spheres[k].radius_m
            }
            Row::Close(d) if self.released[d] => 1.0,
            Row::Close(d) => {
                wrap_angle(
                    self.centre(self.pads[d]),
                    c,
                    self.palm.palmar,
                    self.palm.distal,
                ) - self.spec.close_angle_rad
            }
            Row::Oppose => {
                let t = self.centre(self.pads[0]) - c;
                let i = self.centre(self.pads[1]) - c;
                let (t, i) = match self.object.axis() {
                    Some(a) => (t - a * t.dot(a), i - a * i.dot(a)),
                    None => (t, i),
                };
                -t.dot(i) / (scale * scale)
            }
        }
    }

    /// Value of row `row` and its gradient into `out` (length n, zeroed), the signed distance
    /// of a sphere row evaluated once for both.
    fn row_value_gradient(&mut self, row: Row, x: &[f64], out: &mut [f64]) -> f64 {
        let k = match row {
            Row::Clear(k) => k,
            Row::Contact(d) => self.pads[d],
            _ => {
                self.row_gradient(row, out);
                return self.row_value(row, x);
            }
        };
        let sp = self.spheres[k];
        let p = self.data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint);
        let (dist, dir) = self.object.signed_distance(p);
        let mut j = sp.joint;
        while j != NO_PARENT {
            let w = &self.data.world_from_joint[j];
            let z = w.matrix3.z_axis;
            out[j] += dir.dot(match self.model.kinds[j] {
                JointKind::Revolute => z.cross(p - w.translation),
                JointKind::Prismatic => z,
            });
            j = self.model.parents[j];
        }
        dist - sp.radius_m
    }

    /// Writes row `row`'s gradient into `out` (length n, zeroed).
    fn row_gradient(&mut self, row: Row, out: &mut [f64]) {
        let c = self.object.center();
        let scale = self.object.size_m();
        let model = &self.model;
        let data = &self.data;
        // Adds dir . dp/dq for the sphere/point (joint, p_world).
        let chain = |joint: usize, p: DVec3, dir: DVec3, out: &mut [f64]| {
            let mut j = joint;
            while j != NO_PARENT {
                let w = &data.world_from_joint[j];
                let z = w.matrix3.z_axis;
                let col = match model.kinds[j] {
                    JointKind::Revolute => z.cross(p - w.translation),
                    JointKind::Prismatic => z,
                };
                out[j] += dir.dot(col);
                j = model.parents[j];
            }
        };
        let sphere = |k: usize| {
            let sp = &self.spheres[k];
            (
                sp.joint,
                data.world_from_joint[sp.joint].transform_point3(sp.center_in_joint),
            )
        };
        match row {
            Row::Contact(d) => {
                let (j, p) = sphere(self.pads[d]);
                chain(j, p, self.object.signed_distance(p).1, out);
            }
            Row::Clear(k) => {
                let (j, p) = sphere(k);
                chain(j, p, self.object.signed_distance(p).1, out);
            }
            Row::Palm => {
                if let Some(pi) = self.palm_point {
                    let bp = &model.points[pi];
                    let p = data.world_from_joint[bp.joint].transform_point3(bp.point_in_joint);
                    chain(bp.joint, p, self.object.signed_distance(p).1, out);
                }
            }
            Row::Couple(dip, pip) => {
                out[dip] = 1.0;
                out[pip] = -self.spec.couple_dip.unwrap_or(DIP_PIP_RATIO);
            }
            Row::Close(d) if self.released[d] => {}
            Row::Close(d) => {
                let (j, p) = sphere(self.pads[d]);
                let g = wrap_angle_gradient(p, c, self.palm.palmar, self.palm.distal);
                chain(j, p, g, out);
            }
            Row::Oppose => {
                let (jt, pt) = sphere(self.pads[0]);
                let (ji, pi) = sphere(self.pads[1]);
                let (t, i) = (pt - c, pi - c);
                let (t, i) = match self.object.axis() {
                    Some(a) => (t - a * t.dot(a), i - a * i.dot(a)),
                    None => (t, i),
                };
                let s2 = scale * scale;
                chain(jt, pt, -i / s2, out);
                chain(ji, pi, -t / s2, out);
            }
        }
    }

    /// Evaluates the objective (joint displacement and discomfort of the weighted DOF) at `x`
    /// and adds its gradient to `grad`; returns `(f, joint displacement, discomfort)`.
    fn objective(&self, x: &[f64], grad: &mut [f64]) -> (f64, f64, f64) {
        let w = &self.spec;
        let jd = measures::joint_displacement(
            &self.model,
            x,
            &self.dof_weights,
            w.joint_displacement,
            grad,
        );
        let dc = measures::discomfort(&self.model, x, &self.dof_weights, w.discomfort, grad);
        (w.joint_displacement * jd + w.discomfort * dc, jd, dc)
    }
}

impl NlpProblem for GraspProblem {
    fn dims(&self) -> (usize, usize, usize) {
        (self.model.nv(), self.eq_rows.len(), self.ineq_rows.len())
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.copy_from_slice(&self.model.lower);
        ub.copy_from_slice(&self.model.upper);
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
        let n = self.model.nv();
        if forward_kinematics(&self.model, &mut self.data, x).is_err() {
            *f = f64::NAN;
            return;
        }
        *f = if want_derivatives {
            self.objective(x, grad).0
        } else {
            let mut g = std::mem::take(&mut self.grad_scratch);
            g.fill(0.0);
            let v = self.objective(x, &mut g).0;
            self.grad_scratch = g;
            v
        };
        if want_derivatives {
            for r in 0..self.eq_rows.len() {
                let row = self.eq_rows[r];
                c_eq[r] = self.row_value_gradient(row, x, &mut jac_eq[r * n..(r + 1) * n]);
            }
            for r in 0..self.ineq_rows.len() {
                let row = self.ineq_rows[r];
                c_ineq[r] = self.row_value_gradient(row, x, &mut jac_ineq[r * n..(r + 1) * n]);
            }
        } else {
            for r in 0..self.eq_rows.len() {
                c_eq[r] = self.row_value(self.eq_rows[r], x);
            }
            for r in 0..self.ineq_rows.len() {
                c_ineq[r] = self.row_value(self.ineq_rows[r], x);
            }
        }
    }

    fn elastic_weights(&mut self, w_eq: &mut [f64], w_ineq: &mut [f64]) -> bool {
        // The rows are in metres (contacts, clearances), radians (closure) and multiples of
        // the object's size squared (opposition); the weights make a millimetre of contact
        // gap cost one unit, a radian of wrap as much as the arc it spans on the object, and
        // a clearance a hundred times a contact.
        let per_m = 1000.0;
        let size = self.object.size_m();
        for (w, r) in w_eq.iter_mut().zip(&self.eq_rows) {
            *w = match r {
                Row::Couple(..) => crate::posture::HARD_WEIGHT * per_m * 0.01,
                _ => per_m,
            };
        }
        for (w, r) in w_ineq.iter_mut().zip(&self.ineq_rows) {
            *w = match r {
                Row::Clear(_) => crate::posture::HARD_WEIGHT * per_m,
                Row::Close(_) => per_m * size,
                _ => per_m * size,
            };
        }
        true
    }
}

/// The outcome of a grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GraspStatus {
    /// Every contact within tolerance, the fingers closed, the thumb opposed, no finger
    /// sphere inside the object.
    Grasped,
    /// Some digits cannot reach or close ([`DigitReport::reached`] false): the posture is the
    /// closest one.
    Unreachable,
    /// The solver stopped early (iterations, time, numerical failure); the best posture found.
    NotConverged,
}

/// One digit of a grasp report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DigitReport {
    /// `thumb`, `index`, `middle`, `ring` or `little`.
    pub digit: String,
    /// Whether the grasp asks this digit's pad to touch the object.
    pub contact: bool,
    /// Contact residual: gap between the pad's surface and the object's (m; negative inside).
    pub gap_m: f64,
    /// Wrap angle of the pad around the object from the palm ([`wrap_angle`], degrees).
    pub wrap_deg: f64,
    /// How far the closure (fingers of a power grasp) or the opposition (thumb) constraint is
    /// violated (degrees of wrap for fingers; 0 when met or not asked).
    pub closure_residual: f64,
    /// Whether the digit meets its contact (within the tolerance) and closure or opposition.
    pub reached: bool,
}

/// The result of [`solve_grasp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspReport {
    /// Grasped, Unreachable or NotConverged.
    pub status: GraspStatus,
    /// The SQP's status (`Converged`, `Unreachable`, ...).
    pub solver_status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Solve time (s).
    pub solve_secs: f64,
    /// The five digits, thumb first.
    pub digits: Vec<DigitReport>,
    /// Signed distance of the palm point to the object (m).
    pub palm_gap_m: f64,
    /// Smallest clearance of a finger sphere (not a contact pad) from the object (m; negative
    /// when one penetrates).
    pub min_clearance_m: f64,
    /// Range-normalised joint displacement of the free DOF.
    pub joint_displacement: f64,
    /// Marler discomfort of the free DOF.
    pub discomfort: f64,
    /// Angles of the free DOF by name (degrees).
    pub angles_deg: Vec<(String, f64)>,
    /// The full-body posture (rad; m for root translations).
    pub q: Vec<f64>,
}

/// A grasp problem with its SQP solver, for repeated solves (benchmarks, a viewer button).
#[derive(Debug, Clone)]
pub struct GraspSession {
    /// The problem.
    pub problem: GraspProblem,
    /// The solver, sized for the problem.
    pub solver: SqpSolver,
    x0: Vec<f64>,
}

impl GraspSession {
    /// Sets up the grasp of `spec` on the full body `model` from the full posture `q0`.
    pub fn new(
        model: &Model,
        spec: &GraspSpec,
        q0: &[f64],
        options: SqpOptions,
    ) -> Result<GraspSession, GraspError> {
        let problem = GraspProblem::new(model, spec, q0)?;
        let solver = SqpSolver::for_problem(&problem, options);
        let x0 = problem.variables(q0);
        Ok(GraspSession {
            problem,
            solver,
            x0,
        })
    }

    /// The reduced initial posture.
    pub fn initial(&self) -> &[f64] {
        &self.x0
    }

    /// Solves from the reduced posture `x` (overwritten with the result).
    pub fn solve_from(&mut self, x: &mut [f64], start: SqpStart) -> SolveReport {
        self.solver.solve(&mut self.problem, x, start)
    }

    /// A cold solve from the initial posture, with its report. When it does not converge
    /// (a digit cannot close around the object: the constraints are inconsistent), the
    /// closure of each digit that missed it is given up and the grasp solved again from the
    /// initial posture, so that the pads still touch the object where they can and the
    /// report gives those digits as not reached with their closure residuals.
    pub fn solve(&mut self) -> GraspReport {
        self.problem.released = [false; 5];
        let mut x = self.x0.clone();
        let r = self.solve_from(&mut x, SqpStart::Cold);
        if r.status == SqpStatus::Converged {
            return self.report(&x, &r);
        }
        let first = self.report(&x, &r);
        let mut released = [false; 5];
        for (d, digit) in first.digits.iter().enumerate() {
            released[d] = d > 0 && !digit.reached;
        }
        if !released.iter().any(|&v| v) {
            return first;
        }
        self.problem.released = released;
        let mut x2 = self.x0.clone();
        let mut r2 = self.solve_from(&mut x2, SqpStart::Cold);
        self.problem.released = [false; 5];
        r2.iterations += r.iterations;
        r2.secs += r.secs;
        let report = self.report(&x2, &r2);
        if report.digits.iter().filter(|d| !d.reached).count()
            <= first.digits.iter().filter(|d| !d.reached).count()
        {
            report
        } else {
            first
        }
    }

    /// The report of the reduced posture `x` reached by `solve`.
    pub fn report(&mut self, x: &[f64], solve: &SolveReport) -> GraspReport {
        let p = &mut self.problem;
        let n = p.model.nv();
        let mut g = vec![0.0; n];
        let (_, jd, dc) = p.objective(x, &mut g);
        let _ = forward_kinematics(&p.model, &mut p.data, x);
        let tol = p.spec.tolerance_m;
        let c = p.object.center();
        let contacts: Vec<usize> = p
            .eq_rows
            .iter()
            .filter_map(|r| match r {
                Row::Contact(d) => Some(*d),
                _ => None,
            })
            .collect();
        let mut digits = Vec::new();
        for (d, name) in DIGITS.iter().enumerate() {
            let contact = contacts.contains(&d);
            let gap = p.pad_gap(d);
            let wrap = wrap_angle(p.centre(p.pads[d]), c, p.palm.palmar, p.palm.distal);
            let closure = if d > 0 && p.ineq_rows.contains(&Row::Close(d)) {
                (p.spec.close_angle_rad - wrap).max(0.0).to_degrees()
            } else if d == 0 && p.ineq_rows.contains(&Row::Oppose) {
                (-p.row_value(Row::Oppose, x)).max(0.0)
            } else {
                0.0
            };
            // Closure within the angle the tolerance subtends at the object's size.
            let closure_tol = if d > 0 {
                (tol / p.object.size_m()).to_degrees()
            } else {
                tol / p.object.size_m()
            };
            digits.push(DigitReport {
                digit: (*name).to_owned(),
                contact,
                gap_m: gap,
                wrap_deg: wrap.to_degrees(),
                closure_residual: closure,
                reached: !contact || (gap.abs() <= tol && closure <= closure_tol),
            });
        }
        let palm_gap_m = match p.palm_point {
            Some(_) => p.row_value(Row::Palm, x),
            None => p.object.signed_distance(p.palm.origin).0,
        };
        let min_clearance_m = p
            .ineq_rows
            .iter()
            .filter(|r| matches!(r, Row::Clear(_)))
            .map(|&r| p.row_value(r, x))
            .fold(f64::INFINITY, f64::min);
        let coupled_ok = p
            .eq_rows
            .iter()
            .filter(|r| matches!(r, Row::Couple(..)))
            .all(|&r| p.row_value(r, x).abs() <= 1e-6);
        let all = digits.iter().all(|d| d.reached) && min_clearance_m >= -tol && coupled_ok;
        let status = match solve.status {
            _ if all => GraspStatus::Grasped,
            SqpStatus::Converged | SqpStatus::Unreachable => GraspStatus::Unreachable,
            _ => GraspStatus::NotConverged,
        };
        GraspReport {
            status,
            solver_status: format!("{:?}", solve.status),
            iterations: solve.iterations,
            solve_secs: solve.secs,
            digits,
            palm_gap_m,
            min_clearance_m,
            joint_displacement: jd,
            discomfort: dc,
            angles_deg: p
                .model
                .dof_names
                .iter()
                .zip(x)
                .map(|(n, v)| (n.clone(), v.to_degrees()))
                .collect(),
            q: p.full_posture(x),
        }
    }
}

/// Predicts the grasp of `spec` for the full body `model` from the full posture `q0`
/// (default SQP options): the one-call form of [`GraspSession`].
pub fn solve_grasp(model: &Model, spec: &GraspSpec, q0: &[f64]) -> Result<GraspReport, GraspError> {
    let mut s = GraspSession::new(model, spec, q0, grasp_sqp_options())?;
    Ok(s.solve())
}

/// SQP options for grasps: the defaults with a KKT tolerance of 1e-4 (the objective is of order
/// 0.01 to 1), a feasibility tolerance of a micrometre, at most 150 iterations and the
/// self-scaled BFGS update ([`SqpOptions::self_scaling`]: the grasp starts from a scaled
/// identity, and without it the 40 mm power grasp of the P5F hand takes 128 iterations, 100 of
/// them down one valley with steps of a hundredth of a radian; with it 38).
pub fn grasp_sqp_options() -> SqpOptions {
    SqpOptions {
        max_iterations: 150,
        opt_tol: 1e-4,
        feas_tol: 1e-6,
        self_scaling: true,
        ..SqpOptions::default()
    }
}

/// The open hand to grasp from: the full posture `q` with the `side` hand's fingers straight
/// (their DOF at 0, the reference posture) and the thumb abducted away from the palm (CMC
/// abduction at its upper limit), the way a hand opens to take a handle. Names the hand lacks
/// are an error.
pub fn open_hand(model: &Model, side: Side, q: &[f64]) -> Result<Vec<f64>, GraspError> {
    if q.len() != model.nv() {
        return Err(GraspError::Invalid(format!(
            "posture needs {} values, got {}",
            model.nv(),
            q.len()
        )));
    }
    let s = side.prefix();
    let mut out = q.to_vec();
    let prefixes: Vec<String> = DIGITS.iter().map(|d| format!("{s}_{d}_")).collect();
    for (i, n) in model.dof_names.iter().enumerate() {
        if prefixes.iter().any(|p| n.starts_with(p)) {
            out[i] = 0.0_f64.clamp(model.lower[i], model.upper[i]);
        }
    }
    let abd = model.dof_index(&format!("{s}_thumb_cmc_abduction"))?;
    out[abd] = model.upper[abd];
    Ok(out)
}

/// The object of a [`GraspStudy`] as written in a scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum StudyObject {
    /// A handle across the palm ([`handle_across_palm`]), in the palm frame.
    Handle {
        /// Diameter (m).
        diameter_m: f64,
        /// Length (m).
        height_m: f64,
        /// How far the radial end lies radially from the palm point (m).
        top_radial_m: f64,
    },
    /// A cylinder ([`Obstacle::Cylinder`]).
    Cylinder {
        /// Centre (m).
        center: DVec3,
        /// Axis.
        axis: DVec3,
        /// Radius (m).
        radius: f64,
        /// Length (m).
        height: f64,
    },
    /// A ball.
    Sphere {
        /// Centre (m).
        center: DVec3,
        /// Radius (m).
        radius: f64,
    },
    /// An oriented box.
    Box {
        /// Centre (m).
        center: DVec3,
        /// Half extents (m).
        half_extents: DVec3,
        /// Rotation from the box frame.
        #[serde(default = "identity")]
        rotation: DMat3,
    },
    /// A triangle mesh from a Wavefront OBJ file, read by the caller (the math crate reads no
    /// files): `path` relative to the scene file, vertices scaled by `scale` then moved by
    /// `offset`.
    Obj {
        /// OBJ file, relative to the scene file.
        path: String,
        /// Scale of the file's units to metres.
        #[serde(default = "one")]
        scale: f64,
        /// Translation after scaling (m).
        #[serde(default)]
        offset: DVec3,
    },
}

fn one() -> f64 {
    1.0
}

fn default_bodies() -> Vec<String> {
    vec!["P5F".to_owned(), "P95M".to_owned()]
}

/// A grasp study: the `"grasp"` section of a scene file (`assets/scenes/joystick.json`), read
/// by `mannequin grasp`: one object grasped by each of several bodies' hands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspStudy {
    /// Percentile presets whose hands grasp the object (default P5F and P95M).
    #[serde(default = "default_bodies")]
    pub bodies: Vec<String>,
    /// Which hand.
    #[serde(default)]
    pub side: Side,
    /// Grasp type.
    #[serde(default)]
    pub kind: GraspKind,
    /// Which DOF move.
    #[serde(default)]
    pub mobility: Mobility,
    /// DIP-PIP coupling ratio ([`GraspSpec::couple_dip`]).
    #[serde(default)]
    pub couple_dip: Option<f64>,
    /// Friction coefficient for the closing angle ([`closing_angle`]); default
    /// [`DEFAULT_FRICTION`].
    #[serde(default)]
    pub friction: Option<f64>,
    /// Frame of the object (the palm frame by default; a handle is always in it).
    #[serde(default)]
    pub frame: ObjectFrame,
    /// The object.
    pub object: StudyObject,
}

impl GraspStudy {
    /// The grasp spec of the study. An [`StudyObject::Obj`] needs its triangles, loaded by the
    /// caller, as `mesh` (in the file's units; scaled and moved here).
    pub fn spec(&self, mesh: Option<TriMesh>) -> Result<GraspSpec, GraspError> {
        let (object, frame) = match &self.object {
            StudyObject::Handle {
                diameter_m,
                height_m,
                top_radial_m,
            } => (
                handle_across_palm(self.side, *diameter_m, *height_m, *top_radial_m),
                ObjectFrame::Palm,
            ),
            StudyObject::Cylinder {
                center,
                axis,
                radius,
                height,
            } => (
                Obstacle::Cylinder {
                    center: *center,
                    axis: *axis,
                    radius: *radius,
                    height: *height,
                },
                self.frame,
            ),
            StudyObject::Sphere { center, radius } => (
                Obstacle::Sphere {
                    center: *center,
                    radius: *radius,
                },
                self.frame,
            ),
            StudyObject::Box {
                center,
                half_extents,
                rotation,
            } => (
                Obstacle::Box {
                    center: *center,
                    half_extents: *half_extents,
                    rotation: *rotation,
                },
                self.frame,
            ),
            StudyObject::Obj { scale, offset, .. } => {
                let Some(m) = mesh else {
                    return Err(GraspError::Invalid(
                        "an OBJ object needs its mesh loaded".to_owned(),
                    ));
                };
                if !(scale.is_finite() && *scale > 0.0 && offset.is_finite()) {
                    return Err(GraspError::Invalid(
                        "OBJ scale must be positive and the offset finite".to_owned(),
                    ));
                }
                let v = m.vertices.iter().map(|p| *p * *scale + *offset).collect();
                let t = TriMesh::new(v, m.triangles)
                    .ok_or_else(|| GraspError::Invalid("invalid OBJ mesh".to_owned()))?;
                (Obstacle::Mesh(t), self.frame)
            }
        };
        let close_angle_rad = closing_angle(self.friction.unwrap_or(DEFAULT_FRICTION));
        if let Some(mu) = self.friction
            && !(mu.is_finite() && mu >= 0.0)
        {
            return Err(GraspError::Invalid(format!("friction {mu} must be >= 0")));
        }
        Ok(GraspSpec {
            side: self.side,
            kind: self.kind,
            object,
            frame,
            mobility: self.mobility,
            couple_dip: self.couple_dip,
            close_angle_rad,
            ..GraspSpec::default()
        })
    }
}
