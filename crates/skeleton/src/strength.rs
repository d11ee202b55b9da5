//! Population joint strengths: the maximal voluntary torques of a joint in each direction,
//! where a published strength model is available. One table serves the ergonomic assessment
//! (`ergonomics::strength`: torques as a percentage of strength) and the torque limits of
//! motion prediction (`optim::motion::population_torque_limits`).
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

use crate::{GRAVITY_MPS2, Sex};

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

/// A strength resolved on a body (N m): constant, or linear in the DOF angle between two
/// measured angles and held at the end values outside them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StrengthLaw {
    /// The same strength at every angle (N m).
    Constant(f64),
    /// Linear between `(angle_deg, strength_nm)` points `a0` and `a1`.
    Linear {
        /// First angle (deg) and strength (N m).
        a0: (f64, f64),
        /// Second angle (deg) and strength (N m).
        a1: (f64, f64),
    },
}

impl StrengthLaw {
    /// The strength at DOF angle `angle_rad` (N m).
    pub fn at(self, angle_rad: f64) -> f64 {
        match self {
            StrengthLaw::Constant(v) => v,
            StrengthLaw::Linear {
                a0: (x0, y0),
                a1: (x1, y1),
            } => {
                let x = angle_rad.to_degrees().clamp(x0.min(x1), x0.max(x1));
                y0 + (y1 - y0) * (x - x0) / (x1 - x0)
            }
        }
    }

    /// The largest strength over all angles (N m).
    pub fn peak(self) -> f64 {
        match self {
            StrengthLaw::Constant(v) => v,
            StrengthLaw::Linear { a0, a1 } => a0.1.max(a1.1),
        }
    }
}

/// One row of the strength table on a body: a DOF and its strengths in the directions of
/// positive and negative torque (`None` where no published data is used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStrengthRow {
    /// Joint and side, e.g. "right knee".
    pub label: &'static str,
    /// DOF name.
    pub dof: &'static str,
    /// Direction of a positive torque, e.g. "flexion".
    pub positive: &'static str,
    /// Direction of a negative torque, e.g. "extension".
    pub negative: &'static str,
    /// Strength against which a positive torque is measured.
    pub positive_strength: Option<StrengthLaw>,
    /// Strength against which a negative torque is measured (a magnitude).
    pub negative_strength: Option<StrengthLaw>,
    /// Source of the data.
    pub source: &'static str,
}

/// The strength table for a body of `sex`, `mass_kg` and `stature_m`: hip, knee, ankle,
/// shoulder flexion and elbow of both sides.
pub fn population_strengths(sex: Sex, mass_kg: f64, stature_m: f64) -> Vec<JointStrengthRow> {
    let k = match sex {
        Sex::Male => 0,
        Sex::Female => 1,
    };
    let scale = mass_kg * GRAVITY_MPS2 * stature_m;
    let resolve = |l: Option<Law>| {
        l.map(|l| match l {
            Law::WeightStature(c) => StrengthLaw::Constant(c * scale),
            Law::PerKg(c) => StrengthLaw::Constant(c * mass_kg),
            Law::Linear { a0, a1 } => StrengthLaw::Linear { a0, a1 },
        })
    };
    table()
        .into_iter()
        .map(|e| JointStrengthRow {
            label: e.label,
            dof: e.dof,
            positive: e.pos,
            negative: e.neg,
            positive_strength: resolve(e.pos_law[k]),
            negative_strength: resolve(e.neg_law[k]),
            source: e.source,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Preset;

    #[test]
    fn strengths_scale_with_body_weight_and_stature() {
        let a = Preset::P50M.anthropometry();
        let rows = population_strengths(a.sex, a.mass_kg, a.stature_m);
        let scale = a.mass_kg * GRAVITY_MPS2 * a.stature_m;
        let knee = rows.iter().find(|r| r.label == "right knee").expect("row");
        let ext = knee.negative_strength.expect("knee extension data").at(0.0);
        assert!((ext - 0.163 * scale).abs() < 1e-9);
        // A P50 man (about 85 kg, 1.75 m): about 237 N m of knee extension.
        assert!((200.0..280.0).contains(&ext), "{ext}");
    }

    #[test]
    fn women_read_their_own_columns() {
        let a = Preset::P50F.anthropometry();
        let rows = population_strengths(a.sex, a.mass_kg, a.stature_m);
        let scale = a.mass_kg * GRAVITY_MPS2 * a.stature_m;
        let get = |label: &str| rows.iter().find(|r| r.label == label).expect("row");
        // Anderson 2007 Table 3, women 18-25: knee extension 0.159, hip extension 0.181,
        // ankle plantarflexion 0.104.
        let at0 = |l: Option<StrengthLaw>| l.expect("data").at(0.0);
        assert!((at0(get("left knee").negative_strength) - 0.159 * scale).abs() < 1e-9);
        assert!((at0(get("left hip").negative_strength) - 0.181 * scale).abs() < 1e-9);
        assert!((at0(get("left ankle").negative_strength) - 0.104 * scale).abs() < 1e-9);
        // Shoulder flexion half the men's; no elbow data for women.
        let sh = get("right shoulder").positive_strength.expect("data");
        assert!((sh.at(0.0) - 44.95).abs() < 1e-9);
        assert!((sh.at(45f64.to_radians()) - 34.3).abs() < 1e-9);
        assert!((sh.peak() - 44.95).abs() < 1e-9);
        assert!(get("right elbow").positive_strength.is_none());
        assert!(get("right elbow").negative_strength.is_none());
    }
}
