//! Ergonomic assessments of mannequin postures, computed from the model itself: RULA with
//! every sub-score ([`rula`]), L4/L5 compression and shear against the NIOSH limits
//! ([`lumbar`]), the revised NIOSH lifting equation ([`niosh`]), joint torques as a percentage
//! of population strength ([`strength`]) and reach envelopes by the posture solver
//! ([`reach`]). Each figure carries the source of its formula (`source` fields).
//!
//! Per frame: build an [`Assessor`] once per model, then call [`Assessor::assess`] with the
//! posture and the loads; it runs forward kinematics and one static Newton-Euler pass and
//! allocates nothing. [`assess`] is the one-call form that allocates its buffers.
//!
//! Conventions are the skeleton crate's (SI units, radians inside, +Z up, +X forward); the
//! RULA angles are reported in degrees, the lifting equation in its own units (cm, kg).

pub mod lumbar;
pub mod niosh;
pub mod reach;
pub mod rula;
pub mod strength;

use serde::{Deserialize, Serialize};
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::PointLoad;
use skeleton::support::{MAX_SUPPORTS, Support, supported_static_torques};
use skeleton::{Data, GRAVITY_MPS2, Model, SkeletonError};
use thiserror::Error;

pub use lumbar::LumbarLoad;
pub use rula::{RulaAssessment, RulaOptions};
pub use strength::JointStrength;

/// What can go wrong in an assessment.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ErgoError {
    /// The model lacks a DOF or point the assessment reads, or an input has the wrong length.
    #[error(transparent)]
    Model(#[from] SkeletonError),
    /// An input is not finite or out of its domain.
    #[error("invalid input: {0}")]
    Invalid(String),
}

/// A side of the body (the body's [`skeleton::Side`], re-exported here).
pub use skeleton::Side;

/// Options of an assessment.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AssessOptions {
    /// RULA inputs a static posture does not show, and its thresholds.
    pub rula: RulaOptions,
}

/// Everything assessed about one posture. Its `clone_from` reuses the strength rows' buffer,
/// so that copying each frame's assessment allocates nothing.
#[derive(Debug, PartialEq, Serialize)]
pub struct Assessment {
    /// RULA, both sides.
    pub rula: RulaAssessment,
    /// L4/L5 compression and shear.
    pub lumbar: LumbarLoad,
    /// Joint torques against population strength (rows with and without data).
    pub strength: Vec<JointStrength>,
    /// The row with the largest percentage of strength (the joint that limits the task).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limiting_joint: Option<JointStrength>,
    /// Joints without strength data.
    pub strength_no_data: &'static str,
    /// Whether the supports ([`Assessor::set_supports`]) hold the posture by pushing on the
    /// floor; `None` with fewer than three supports not on a line.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balance: Option<SupportBalance>,
}

impl Clone for Assessment {
    fn clone(&self) -> Self {
        Assessment {
            rula: self.rula,
            lumbar: self.lumbar,
            strength: self.strength.clone(),
            limiting_joint: self.limiting_joint,
            strength_no_data: self.strength_no_data,
            balance: self.balance,
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.rula = source.rula;
        self.lumbar = source.lumbar;
        self.strength.clone_from(&source.strength);
        self.limiting_joint = source.limiting_joint;
        self.strength_no_data = source.strength_no_data;
        self.balance = source.balance;
    }
}

/// How the floor holds a posture on its supports (the heels and balls of the feet): the
/// centre of pressure of the support forces against the supports' convex hull on the floor.
/// A static posture stands only when that point lies inside the hull and no support pulls;
/// otherwise it would tip, and the joint torques (the ankles' first) hold a body the floor
/// cannot hold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SupportBalance {
    /// Centre of pressure of the support forces (m, world x and y): the vertical forces'
    /// weighted mean of the support points.
    pub centre_of_pressure_m: [f64; 2],
    /// Its signed distance from the boundary of the supports' convex hull on the floor (m):
    /// positive inside, negative outside.
    pub margin_m: f64,
    /// Supports whose vertical force pulls the body down (the floor cannot pull).
    pub pulling_supports: usize,
    /// The centre of pressure inside the hull and no support pulling.
    pub stands: bool,
    /// The condition's source.
    pub source: &'static str,
}

/// Source of [`SupportBalance`].
pub const BALANCE_SOURCE: &str = "static equilibrium on a floor: the centre of pressure of the \
support forces inside the convex hull of the contact points (the base of support), each contact \
pushing (Chaffin, Andersson & Martin, Occupational Biomechanics)";

/// The balance of support forces `forces` at `points` (world), or `None` with fewer than three
/// points spanning an area or no upward force. Allocates nothing.
pub fn support_balance(points: &[glam::DVec3], forces: &[glam::DVec3]) -> Option<SupportBalance> {
    let n = points.len().min(forces.len()).min(MAX_SUPPORTS);
    if n < 3 {
        return None;
    }
    let fz: f64 = forces[..n].iter().map(|f| f.z).sum();
    if fz <= 1e-9 {
        return None;
    }
    let mut cop = glam::DVec2::ZERO;
    for k in 0..n {
        cop += points[k].truncate() * forces[k].z;
    }
    let cop = cop / fz;
    let pulling = forces[..n].iter().filter(|f| f.z < -1e-6).count();
    // Convex hull (Andrew's monotone chain) of the points on the floor, counter-clockwise.
    let mut pts = [glam::DVec2::ZERO; MAX_SUPPORTS];
    for k in 0..n {
        pts[k] = points[k].truncate();
    }
    let pts = &mut pts[..n];
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: glam::DVec2, a: glam::DVec2, b: glam::DVec2| (a - o).perp_dot(b - o);
    let mut hull = [glam::DVec2::ZERO; 2 * MAX_SUPPORTS];
    let mut h = 0;
    for pass in 0..2 {
        let start = h;
        for k in 0..n {
            let p = if pass == 0 { pts[k] } else { pts[n - 1 - k] };
            while h >= start + 2 && cross(hull[h - 2], hull[h - 1], p) <= 0.0 {
                h -= 1;
            }
            hull[h] = p;
            h += 1;
        }
        h -= 1;
    }
    let hull = &hull[..h];
    let area: f64 = (0..h)
        .map(|k| hull[k].perp_dot(hull[(k + 1) % h]))
        .sum::<f64>()
        * 0.5;
    if h < 3 || area < 1e-6 {
        return None;
    }
    let mut inside = true;
    let mut nearest = f64::INFINITY;
    for k in 0..h {
        let (a, b) = (hull[k], hull[(k + 1) % h]);
        let e = b - a;
        if e.perp_dot(cop - a) < 0.0 {
            inside = false;
        }
        let t = ((cop - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
        nearest = nearest.min((a + e * t).distance(cop));
    }
    let margin_m = if inside { nearest } else { -nearest };
    Some(SupportBalance {
        centre_of_pressure_m: cop.to_array(),
        margin_m,
        pulling_supports: pulling,
        stands: inside && pulling == 0,
        source: BALANCE_SOURCE,
    })
}

/// Assesses postures of one model; holds every buffer, so [`Assessor::assess`] allocates
/// nothing.
#[derive(Debug, Clone)]
pub struct Assessor {
    data: Data,
    tau: Vec<f64>,
    supports: Vec<Support>,
    support_forces: [glam::DVec3; MAX_SUPPORTS],
    rula: rula::RulaIndices,
    lumbar: lumbar::LumbarIndices,
    strength: strength::StrengthModel,
    arm_root: [usize; 2],
    /// Options used by every assessment.
    pub options: AssessOptions,
    out: Assessment,
}

impl Assessor {
    /// Resolves the DOF and points the assessments read on `model` (the 105-DOF body or a
    /// model with the same names).
    ///
    /// Errors: a missing DOF or point ([`ErgoError::Model`]).
    pub fn new(model: &Model, options: AssessOptions) -> Result<Self, ErgoError> {
        let strength = strength::StrengthModel::new(model)?;
        let out = Assessment {
            rula: RulaAssessment::default(),
            lumbar: LumbarLoad::default(),
            strength: strength.initial(),
            limiting_joint: None,
            strength_no_data: strength::NO_DATA,
            balance: None,
        };
        Ok(Self {
            data: Data::new(model),
            tau: vec![0.0; model.nv()],
            supports: Vec::with_capacity(MAX_SUPPORTS),
            support_forces: [glam::DVec3::ZERO; MAX_SUPPORTS],
            rula: rula::RulaIndices::new(model)?,
            lumbar: lumbar::LumbarIndices::new(model)?,
            arm_root: [
                model.dof_index("l_shoulder_flexion")?,
                model.dof_index("r_shoulder_flexion")?,
            ],
            strength,
            options,
            out,
        })
    }

    /// Assesses posture `q` (length `nv`) under `loads` (e.g. the weight of an object held in
    /// the hands, `PointLoad::weight`). The returned reference is valid until the next call.
    ///
    /// RULA's force score uses, per side, the mass whose weight the loads on that arm's
    /// segments carry (vertical force / g).
    ///
    /// Errors: wrong lengths, non-finite posture, bad load indices ([`ErgoError`]).
    pub fn assess(
        &mut self,
        model: &Model,
        q: &[f64],
        loads: &[PointLoad],
    ) -> Result<&Assessment, ErgoError> {
        if q.iter().any(|v| !v.is_finite()) {
            return Err(ErgoError::Invalid("posture has non-finite values".into()));
        }
        if loads.iter().any(|l| !l.force_in_world.is_finite()) {
            return Err(ErgoError::Invalid("a load force is not finite".into()));
        }
        forward_kinematics(model, &mut self.data, q)?;
        supported_static_torques(
            model,
            &mut self.data,
            q,
            loads,
            &self.supports,
            &mut self.support_forces,
            &mut self.tau,
        )?;
        let n = self.supports.len();
        let forces = self.support_forces;
        self.score(model, None, q, loads, None, &forces[..n]);
        Ok(&self.out)
    }

    /// Assesses the posture whose forward kinematics and static pass `data` already holds
    /// (the caller's one pass: `skeleton::support::supported_static_torques` on the supports
    /// of [`Assessor::set_supports`], or `skeleton::rnea::static_torques` with none), `tau`
    /// being that pass's joint torques and `support_forces` its forces (one per support).
    /// Nothing is computed twice; allocates nothing.
    ///
    /// Errors: as [`Assessor::assess`], and a `data`, `tau` or `support_forces` of the wrong
    /// size.
    pub fn assess_posed(
        &mut self,
        model: &Model,
        data: &Data,
        q: &[f64],
        loads: &[PointLoad],
        tau: &[f64],
        support_forces: &[glam::DVec3],
    ) -> Result<&Assessment, ErgoError> {
        if q.iter().any(|v| !v.is_finite()) || q.len() != model.nv() {
            return Err(ErgoError::Invalid(
                "posture has non-finite values or the wrong length".into(),
            ));
        }
        if loads.iter().any(|l| !l.force_in_world.is_finite()) {
            return Err(ErgoError::Invalid("a load force is not finite".into()));
        }
        if tau.len() != model.nv()
            || data.world_from_joint.len() != model.nv()
            || support_forces.len() != self.supports.len()
        {
            return Err(ErgoError::Invalid(
                "the posed data, torques or support forces do not fit the model".into(),
            ));
        }
        self.score(model, Some(data), q, loads, Some(tau), support_forces);
        Ok(&self.out)
    }

    /// Scores the posture in `data` (this assessor's own when `None`) with torques `tau`
    /// (its own when `None`) into `self.out`.
    fn score(
        &mut self,
        model: &Model,
        data: Option<&Data>,
        q: &[f64],
        loads: &[PointLoad],
        tau: Option<&[f64]>,
        support_forces: &[glam::DVec3],
    ) {
        let data = data.unwrap_or(&self.data);
        let tau = tau.unwrap_or(&self.tau);
        // Lumbar from the transmitted force and moment the static pass leaves in Data.
        self.out.lumbar = lumbar::after_static_pass(model, data, &self.lumbar);
        // RULA, both sides.
        let o = &self.options.rula;
        let mut sides = [rula::RulaSide::default(); 2];
        for side in [Side::Left, Side::Right] {
            let root = self.arm_root[side.index()];
            let load_kg: f64 = loads
                .iter()
                .filter(|l| model.is_ancestor_or_self(root, l.joint))
                .map(|l| (-l.force_in_world.z).max(0.0) / GRAVITY_MPS2)
                .sum();
            let angles = rula::RulaAngles::measure(model, data, q, &self.rula, side);
            sides[side.index()] = rula::RulaSide {
                side,
                angles,
                scores: rula::score(&angles, load_kg, o),
            };
        }
        let grand = sides[0].scores.grand.max(sides[1].scores.grand);
        self.out.rula = RulaAssessment {
            left: sides[0],
            right: sides[1],
            grand,
            action_level: rula::action_level(grand),
            source: rula::SOURCE,
        };
        // Strength.
        self.strength.evaluate(q, tau, &mut self.out.strength);
        self.out.limiting_joint = self
            .out
            .strength
            .iter()
            .filter(|s| s.percent.is_some())
            .max_by(|a, b| {
                a.percent
                    .unwrap_or(0.0)
                    .total_cmp(&b.percent.unwrap_or(0.0))
            })
            .copied();
        // Balance on the supports.
        let mut points = [glam::DVec3::ZERO; MAX_SUPPORTS];
        let n = self.supports.len();
        for (p, s) in points.iter_mut().zip(&self.supports) {
            *p = data.world_from_joint[s.joint].transform_point3(s.point_in_joint);
        }
        self.out.balance =
            support_balance(&points[..n], &support_forces[..n.min(support_forces.len())]);
    }

    /// The points the body stands on (heels and balls of the feet on the floor, ...): the
    /// joint torques (strength percentages) are then those of a body held by them rather than
    /// hanging from its pelvis ([`skeleton::support`]). At most [`MAX_SUPPORTS`] are kept; none
    /// (the default) holds the body at its floating base. The lumbar load, computed on the
    /// body above L4/L5, is the same either way.
    pub fn set_supports(&mut self, supports: &[Support]) {
        self.supports.clear();
        self.supports
            .extend(supports.iter().take(MAX_SUPPORTS).copied());
    }

    /// The static joint torques of the last assessment (N m, by DOF).
    pub fn torques(&self) -> &[f64] {
        &self.tau
    }

    /// The kinematics buffers of the last assessment (its posed frames).
    pub fn data(&self) -> &Data {
        &self.data
    }
}

/// One-call assessment (allocates an [`Assessor`]).
pub fn assess(
    model: &Model,
    q: &[f64],
    loads: &[PointLoad],
    options: AssessOptions,
) -> Result<Assessment, ErgoError> {
    let mut a = Assessor::new(model, options)?;
    a.assess(model, q, loads).cloned()
}

#[cfg(test)]
mod balance_tests {
    use super::*;
    use glam::DVec3;
    use skeleton::sample_models::human_p50m;

    fn square() -> [DVec3; 4] {
        [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn equal_pushes_on_a_square_centre_the_pressure() {
        let f = [DVec3::Z * 10.0; 4];
        let b = support_balance(&square(), &f).expect("balance");
        assert!((b.centre_of_pressure_m[0] - 0.5).abs() < 1e-12);
        assert!((b.centre_of_pressure_m[1] - 0.5).abs() < 1e-12);
        assert!((b.margin_m - 0.5).abs() < 1e-12);
        assert!(b.stands && b.pulling_supports == 0);
    }

    #[test]
    fn pulling_supports_put_the_pressure_outside() {
        // x: (0 * 2 + 1 * -1 + 1 * -1 + 0 * 2) / (2 - 1 - 1 + 2) = -1: 1 m behind the edge x = 0.
        let f = [
            DVec3::Z * 2.0,
            DVec3::Z * -1.0,
            DVec3::Z * -1.0,
            DVec3::Z * 2.0,
        ];
        let b = support_balance(&square(), &f).expect("balance");
        assert!((b.centre_of_pressure_m[0] + 1.0).abs() < 1e-12);
        assert!((b.margin_m + 1.0).abs() < 1e-12, "{}", b.margin_m);
        assert_eq!(b.pulling_supports, 2);
        assert!(!b.stands);
        // Collinear points span no area; no upward force has no centre of pressure.
        let line = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        assert!(support_balance(&line, &[DVec3::Z; 3]).is_none());
        assert!(support_balance(&square(), &[-DVec3::Z; 4]).is_none());
    }

    fn feet(model: &Model) -> Vec<Support> {
        ["l_heel", "l_ball", "r_heel", "r_ball"]
            .iter()
            .map(|n| {
                let p = &model.points[model.point_index(n).expect("point")];
                Support {
                    joint: p.joint,
                    point_in_joint: p.point_in_joint,
                }
            })
            .collect()
    }

    /// Standing upright the body stands on its feet; a 100 kg weight hung 1 m in front of the
    /// right palm moves the centre of pressure to about (0.83 x 0 + 0.98 x 1) / 1.81 ≈ 0.5 m
    /// ahead, past the balls of the feet: the posture would tip.
    #[test]
    fn upright_stands_and_a_weight_far_ahead_tips() {
        let model = human_p50m();
        let q = vec![0.0; model.nv()];
        let mut a = Assessor::new(&model, AssessOptions::default()).expect("assessor");
        a.set_supports(&feet(&model));
        let b = a
            .assess(&model, &q, &[])
            .expect("assess")
            .balance
            .expect("balance");
        assert!(b.stands && b.margin_m > 0.02, "{b:?}");
        let palm = &model.points[model.point_index("r_palm").expect("palm")];
        let far = PointLoad::weight(palm.joint, palm.point_in_joint + DVec3::X, 100.0);
        let b = a
            .assess(&model, &q, &[far])
            .expect("assess")
            .balance
            .expect("balance");
        assert!(!b.stands, "{b:?}");
        assert!(b.centre_of_pressure_m[0] > 0.4, "{b:?}");
        assert!(b.margin_m < -0.2, "{b:?}");
    }
}
