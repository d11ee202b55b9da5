//! Joint torques as a percentage of population strength, where a published strength model is
//! available.
//!
//! # Data
//! - **Hip, knee, ankle** (flexion and extension, men and women): the peak isometric torques of
//!   Anderson, Madigan & Nussbaum 2007, "Maximum voluntary joint torque as a function of joint
//!   angle and angular velocity: model development and application to the lower limb",
//!   Journal of Biomechanics 40(14) 3105-3113, Table 3, coefficient `C1` of the 18-25 year
//!   group, which is normalised by body weight times stature: `peak = C1 m g H`. Only the peak
//!   is used (the torque-angle factor `cos(C2 (theta - C3)) <= 1` is not applied, its
//!   coefficients not having been read from the paper), so the percentage is of the joint's
//!   best-angle strength: a lower bound on the demand at other angles.
//! - **Shoulder flexion**, as a function of the flexion angle: the mean static flexion torques
//!   of 26 young men seated upright, 89.9 N m at 0 degrees (anatomical position) and 68.6 N m
//!   at 45 degrees of flexion ("Dynamic shoulder flexion strength for use in occupational risk
//!   analysis and clinical assessment", abstract: 25 women and 26 men, KIN-COM dynamometer),
//!   linear between the two angles and held at the end values outside them (the study
//!   measured no other static angle). Women: the same study reports that "female subjects
//!   produced, on average, half of the torque output of males", so half the men's values.
//! - **Elbow flexion and extension** (men only): Lategan & Kruger 2003, "Normative isokinetic
//!   peak torque values for elbow flexion and extension in young South African men", African
//!   Journal for Physical, Health Education, Recreation and Dance, special edition 165-172
//!   (abstract: 199 men, Cybex 340, concentric peak torque of the non-dominant elbow): flexion
//!   78 % and extension 67 % of body mass, i.e. 0.78 and 0.67 N m per kg. These are concentric
//!   (moving) peaks, lower than isometric strength, so the percentage errs high (on the safe
//!   side).
//! - **No data** (reported as such, never guessed): see [`NO_DATA`].
//!
//! Signs: a positive torque of a DOF (`skeleton::rnea::static_torques`) is a demand in the
//! direction of positive motion: flexion for `hip_flexion`, `knee_flexion`, `shoulder_flexion`
//! and `elbow_flexion`, dorsiflexion (Anderson's ankle "flexion") for `ankle_dorsiflexion`.

use serde::Serialize;
use skeleton::{GRAVITY_MPS2, Model, Sex};

use crate::ErgoError;

/// Source of the lower-limb strengths.
pub const ANDERSON_2007: &str = "Anderson, Madigan & Nussbaum 2007, J Biomech 40(14) 3105-3113, \
Table 3 (C1 x body weight x stature, age 18-25, peak isometric)";
/// Source of the shoulder flexion strength.
pub const SHOULDER_FLEXION_SOURCE: &str = "Dynamic shoulder flexion strength for use in \
occupational risk analysis and clinical assessment (26 men, static flexion 89.9 N m at 0 deg and \
68.6 N m at 45 deg, linear between; women half, as the study reports)";
/// Source of the elbow strengths.
pub const ELBOW_SOURCE: &str = "Lategan & Kruger 2003, Normative isokinetic peak torque values \
for elbow flexion and extension in young South African men (199 men, concentric: flexion 0.78, \
extension 0.67 N m per kg body mass)";

/// The joints without a strength model, by name.
pub const NO_DATA: &str = "no population strength data used for: shoulder extension, abduction \
and rotation; elbow of women; forearm; wrist; trunk (spine); neck; hands; ankle inversion";

/// One joint's torque against its strength.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointStrength {
    /// Joint and side, e.g. "right knee".
    pub joint: &'static str,
    /// DOF index in the model.
    pub dof: usize,
    /// Direction of the demand: "flexion", "extension", "dorsiflexion", "plantarflexion".
    pub direction: &'static str,
    /// Torque demand (N m, magnitude).
    pub torque_nm: f64,
    /// Population mean strength in that direction (N m); `None` without data.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strength_nm: Option<f64>,
    /// Demand as a percentage of the strength; `None` without data.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub percent: Option<f64>,
    /// Source of the strength.
    pub source: &'static str,
}

/// A strength law: how a joint's strength in one direction follows from the body and the
/// joint angle.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Law {
    /// `c x body weight x stature` (N m).
    WeightStature(f64),
    /// `k x body mass` (N m per kg).
    PerKg(f64),
    /// Linear in the DOF angle between two measured points (degrees, N m), held at the end
    /// values outside them.
    Linear {
        /// First angle (deg) and strength (N m).
        a0: (f64, f64),
        /// Second angle (deg) and strength (N m).
        a1: (f64, f64),
    },
}

/// One entry of the strength table: (label, DOF name, positive direction, negative direction,
/// law of the positive direction (male, female), law of the negative one, source).
struct Entry {
    label: &'static str,
    dof: &'static str,
    pos: &'static str,
    neg: &'static str,
    pos_law: [Option<Law>; 2],
    neg_law: [Option<Law>; 2],
    source: &'static str,
}

/// Anderson 2007 Table 3, C1 (18-25 years): [male, female].
const HIP_FLEX: [f64; 2] = [0.113, 0.127];
const HIP_EXT: [f64; 2] = [0.161, 0.181];
const KNEE_FLEX: [f64; 2] = [0.087, 0.080];
const KNEE_EXT: [f64; 2] = [0.163, 0.159];
const ANKLE_DORSI: [f64; 2] = [0.033, 0.027];
const ANKLE_PLANTAR: [f64; 2] = [0.095, 0.104];

/// Shoulder flexion, men: static torque (N m) at 0 and 45 degrees of flexion.
const SHOULDER_FLEX_MALE: [(f64, f64); 2] = [(0.0, 89.9), (45.0, 68.6)];
/// Women's shoulder flexion as a fraction of men's ("on average, half").
const SHOULDER_FEMALE_FRACTION: f64 = 0.5;
/// Elbow flexion and extension, men (N m per kg body mass).
const ELBOW_FLEX_PER_KG: f64 = 0.78;
const ELBOW_EXT_PER_KG: f64 = 0.67;

fn anderson(v: [f64; 2]) -> [Option<Law>; 2] {
    [
        Some(Law::WeightStature(v[0])),
        Some(Law::WeightStature(v[1])),
    ]
}

fn shoulder_flexion() -> [Option<Law>; 2] {
    let [(x0, y0), (x1, y1)] = SHOULDER_FLEX_MALE;
    let f = SHOULDER_FEMALE_FRACTION;
    [
        Some(Law::Linear {
            a0: (x0, y0),
            a1: (x1, y1),
        }),
        Some(Law::Linear {
            a0: (x0, f * y0),
            a1: (x1, f * y1),
        }),
    ]
}

/// Per side: the labels and DOF of hip, knee, ankle, shoulder and elbow.
const SIDES: [([&str; 5], [&str; 5]); 2] = [
    (
        [
            "left hip",
            "left knee",
            "left ankle",
            "left shoulder",
            "left elbow",
        ],
        [
            "l_hip_flexion",
            "l_knee_flexion",
            "l_ankle_dorsiflexion",
            "l_shoulder_flexion",
            "l_elbow_flexion",
        ],
    ),
    (
        [
            "right hip",
            "right knee",
            "right ankle",
            "right shoulder",
            "right elbow",
        ],
        [
            "r_hip_flexion",
            "r_knee_flexion",
            "r_ankle_dorsiflexion",
            "r_shoulder_flexion",
            "r_elbow_flexion",
        ],
    ),
];

fn table() -> Vec<Entry> {
    let mut v = Vec::new();
    for (labels, dofs) in SIDES {
        let [hip, knee, ankle, shoulder, elbow] = labels;
        let [hip_dof, knee_dof, ankle_dof, shoulder_dof, elbow_dof] = dofs;
        v.push(Entry {
            label: hip,
            dof: hip_dof,
            pos: "flexion",
            neg: "extension",
            pos_law: anderson(HIP_FLEX),
            neg_law: anderson(HIP_EXT),
            source: ANDERSON_2007,
        });
        v.push(Entry {
            label: knee,
            dof: knee_dof,
            pos: "flexion",
            neg: "extension",
            pos_law: anderson(KNEE_FLEX),
            neg_law: anderson(KNEE_EXT),
            source: ANDERSON_2007,
        });
        v.push(Entry {
            label: ankle,
            dof: ankle_dof,
            pos: "dorsiflexion",
            neg: "plantarflexion",
            pos_law: anderson(ANKLE_DORSI),
            neg_law: anderson(ANKLE_PLANTAR),
            source: ANDERSON_2007,
        });
        v.push(Entry {
            label: shoulder,
            dof: shoulder_dof,
            pos: "flexion",
            neg: "extension",
            pos_law: shoulder_flexion(),
            neg_law: [None, None],
            source: SHOULDER_FLEXION_SOURCE,
        });
        v.push(Entry {
            label: elbow,
            dof: elbow_dof,
            pos: "flexion",
            neg: "extension",
            pos_law: [Some(Law::PerKg(ELBOW_FLEX_PER_KG)), None],
            neg_law: [Some(Law::PerKg(ELBOW_EXT_PER_KG)), None],
            source: ELBOW_SOURCE,
        });
    }
    v
}

/// A law resolved on a body: constant (N m) or linear in the angle.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Resolved {
    Constant(f64),
    Linear { a0: (f64, f64), a1: (f64, f64) },
}

impl Resolved {
    fn at(self, angle_rad: f64) -> f64 {
        match self {
            Resolved::Constant(v) => v,
            Resolved::Linear {
                a0: (x0, y0),
                a1: (x1, y1),
            } => {
                let x = angle_rad.to_degrees().clamp(x0.min(x1), x0.max(x1));
                y0 + (y1 - y0) * (x - x0) / (x1 - x0)
            }
        }
    }
}

/// The strength table resolved on a model: DOF indices and strengths in N m.
#[derive(Debug, Clone)]
pub(crate) struct StrengthModel {
    rows: Vec<Row>,
}

#[derive(Debug, Clone)]
struct Row {
    label: &'static str,
    dof: usize,
    pos: &'static str,
    neg: &'static str,
    pos_law: Option<Resolved>,
    neg_law: Option<Resolved>,
    source: &'static str,
}

impl StrengthModel {
    /// Resolves the table for `model` (its sex, stature and mass; a model without
    /// anthropometry is treated as male of its own stature and mass).
    pub(crate) fn new(model: &Model) -> Result<Self, ErgoError> {
        let sex = model.anthropometry.as_ref().map_or(Sex::Male, |a| a.sex);
        let k = match sex {
            Sex::Male => 0,
            Sex::Female => 1,
        };
        let mass = model.total_mass_kg();
        let scale = mass * GRAVITY_MPS2 * model.stature_m;
        let resolve = |l: Option<Law>| {
            l.map(|l| match l {
                Law::WeightStature(c) => Resolved::Constant(c * scale),
                Law::PerKg(c) => Resolved::Constant(c * mass),
                Law::Linear { a0, a1 } => Resolved::Linear { a0, a1 },
            })
        };
        let mut rows = Vec::new();
        for e in table() {
            let dof = model.dof_index(e.dof)?;
            rows.push(Row {
                label: e.label,
                dof,
                pos: e.pos,
                neg: e.neg,
                pos_law: resolve(e.pos_law[k]),
                neg_law: resolve(e.neg_law[k]),
                source: e.source,
            });
        }
        Ok(Self { rows })
    }

    /// Fills `out` (one entry per row) from the posture `q` (the angle of an angle-dependent
    /// strength) and the static torques `tau`.
    pub(crate) fn evaluate(&self, q: &[f64], tau: &[f64], out: &mut [JointStrength]) {
        for (r, o) in self.rows.iter().zip(out.iter_mut()) {
            let t = tau[r.dof];
            let angle = q.get(r.dof).copied().unwrap_or(0.0);
            let (dir, law) = if t >= 0.0 {
                (r.pos, r.pos_law)
            } else {
                (r.neg, r.neg_law)
            };
            let s = law.map(|l| l.at(angle));
            *o = JointStrength {
                joint: r.label,
                dof: r.dof,
                direction: dir,
                torque_nm: t.abs(),
                strength_nm: s,
                percent: s.map(|s| 100.0 * t.abs() / s),
                source: r.source,
            };
        }
    }

    /// The output rows at zero torque (the buffer [`StrengthModel::evaluate`] fills).
    pub(crate) fn initial(&self) -> Vec<JointStrength> {
        let zero = vec![0.0; self.rows.iter().map(|r| r.dof + 1).max().unwrap_or(0)];
        let mut out = vec![
            JointStrength {
                joint: "",
                dof: 0,
                direction: "",
                torque_nm: 0.0,
                strength_nm: None,
                percent: None,
                source: "",
            };
            self.rows.len()
        ];
        self.evaluate(&zero, &zero, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strengths_scale_with_body_weight_and_stature() {
        let model = skeleton::sample_models::human_p50m();
        let s = StrengthModel::new(&model).expect("P50M has every DOF");
        let scale = model.total_mass_kg() * GRAVITY_MPS2 * model.stature_m;
        let knee = s
            .rows
            .iter()
            .find(|r| r.label == "right knee")
            .expect("row");
        let ext = knee.neg_law.expect("knee extension data").at(0.0);
        assert!((ext - 0.163 * scale).abs() < 1e-9);
        // A P50 man (84.6 kg, 1.755 m): about 237 N m of knee extension.
        assert!((200.0..280.0).contains(&ext), "{ext}");
    }

    #[test]
    fn women_read_their_own_columns() {
        let a = skeleton::Preset::P50F.anthropometry();
        let model = skeleton::body::build_body(&a).expect("preset body");
        let s = StrengthModel::new(&model).expect("every DOF");
        let scale = model.total_mass_kg() * GRAVITY_MPS2 * model.stature_m;
        let get = |label: &str| s.rows.iter().find(|r| r.label == label).expect("row");
        // Anderson 2007 Table 3, women 18-25: knee extension 0.159, hip extension 0.181,
        // ankle plantarflexion 0.104.
        let at0 = |l: Option<Resolved>| l.expect("data").at(0.0);
        assert!((at0(get("left knee").neg_law) - 0.159 * scale).abs() < 1e-9);
        assert!((at0(get("left hip").neg_law) - 0.181 * scale).abs() < 1e-9);
        assert!((at0(get("left ankle").neg_law) - 0.104 * scale).abs() < 1e-9);
        // Shoulder flexion half the men's; no elbow data for women.
        let sh = get("right shoulder").pos_law.expect("data");
        assert!((sh.at(0.0) - 44.95).abs() < 1e-9);
        assert!((sh.at(45f64.to_radians()) - 34.3).abs() < 1e-9);
        assert!(get("right elbow").pos_law.is_none());
        assert!(get("right elbow").neg_law.is_none());
    }
}
