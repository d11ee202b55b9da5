//! The revised NIOSH lifting equation (Waters, Putz-Anderson, Garg & Fine 1993, Ergonomics
//! 36(7) 749-776; Waters, Putz-Anderson & Garg 1994, Applications Manual for the Revised NIOSH
//! Lifting Equation, DHHS (NIOSH) Publication 94-110):
//!
//! `RWL = LC x HM x VM x DM x AM x FM x CM`, `LI = load / RWL`,
//!
//! metric: `LC = 23 kg`, `HM = 25/H` (H in cm, 25 <= H; 0 beyond 63 cm), `VM = 1 - 0.003 |V -
//! 75|` (0 beyond 175 cm), `DM = 0.82 + 4.5/D` (D >= 25 cm; 0 beyond 175 cm), `AM = 1 - 0.0032
//! A` (A in degrees; 0 beyond 135), `FM` from the frequency table (Table 5 of Waters 1993 /
//! Table 5 of the manual), `CM` from the coupling table (Table 7). The US customary form (LC 51
//! lb, H, V, D in inches) is [`Units::UsCustomary`].
//!
//! A lift is evaluated at its origin and, when significant control is needed there, at its
//! destination; the task's RWL is the smaller.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::ErgoError;

/// The published source.
pub const SOURCE: &str = "revised NIOSH lifting equation: Waters, Putz-Anderson, Garg & Fine 1993, \
Ergonomics 36(7) 749-776; Applications Manual for the Revised NIOSH Lifting Equation, DHHS \
(NIOSH) Pub. 94-110 (1994): LC 23 kg, HM 25/H, VM 1-0.003|V-75|, DM 0.82+4.5/D, AM 1-0.0032A, \
FM Table 5, CM Table 7";

/// Units of the task's distances and load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// Centimetres and kilograms (LC 23 kg).
    #[default]
    Metric,
    /// Inches and pounds (LC 51 lb).
    UsCustomary,
}

/// Lifting duration category (the manual's section 1.3.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Duration {
    /// Up to 1 hour, followed by a recovery time at least as long (1.0 times the work time in
    /// the manual's 2021 revision; 1.2 in the 1994 edition).
    #[default]
    Short,
    /// 1 to 2 hours, followed by a recovery time at least 0.3 times as long.
    Moderate,
    /// 2 to 8 hours.
    Long,
}

/// Hand-to-object coupling (the manual's Table 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// Good.
    #[default]
    Good,
    /// Fair.
    Fair,
    /// Poor.
    Poor,
}

/// Where the hands are at one end of the lift.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftPoint {
    /// Horizontal distance of the hands from the midpoint between the ankles (cm or in).
    pub h: f64,
    /// Height of the hands above the floor (cm or in).
    pub v: f64,
    /// Asymmetry angle (degrees).
    #[serde(default)]
    pub asymmetry_deg: f64,
}

/// A lift task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftTask {
    /// Load lifted (kg or lb).
    pub load: f64,
    /// Hands at the origin.
    pub origin: LiftPoint,
    /// Hands at the destination.
    pub destination: LiftPoint,
    /// Lifts per minute (averaged over 15 minutes).
    pub frequency_per_min: f64,
    /// Duration category.
    #[serde(default)]
    pub duration: Duration,
    /// Coupling.
    #[serde(default)]
    pub coupling: Coupling,
    /// Significant control of the object at the destination (then the destination is
    /// evaluated too).
    #[serde(default)]
    pub control_at_destination: bool,
    /// Units of `load`, `h` and `v`.
    #[serde(default)]
    pub units: Units,
}

/// Every multiplier at one end of the lift.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Multipliers {
    /// Load constant (kg or lb).
    pub lc: f64,
    /// Horizontal multiplier.
    pub hm: f64,
    /// Vertical multiplier.
    pub vm: f64,
    /// Distance multiplier.
    pub dm: f64,
    /// Asymmetric multiplier.
    pub am: f64,
    /// Frequency multiplier.
    pub fm: f64,
    /// Coupling multiplier.
    pub cm: f64,
    /// Recommended weight limit (kg or lb).
    pub rwl: f64,
    /// Lifting index (infinite, and left out of JSON, when the RWL here is 0).
    #[serde(skip_serializing_if = "is_unbounded")]
    pub li: f64,
}

/// The lifting-equation result.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LiftResult {
    /// At the origin.
    pub origin: Multipliers,
    /// At the destination (when significant control is needed there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub destination: Option<Multipliers>,
    /// Vertical travel distance D (cm or in).
    pub travel: f64,
    /// The task's RWL: the smaller of origin and destination.
    pub rwl: f64,
    /// The task's lifting index; unbounded (infinite, and left out of JSON, which has no
    /// number for it) when the RWL is 0: see [`LiftResult::unbounded`].
    #[serde(skip_serializing_if = "is_unbounded")]
    pub li: f64,
    /// Why the lifting index is unbounded, when it is: a multiplier of 0 (H, V or D beyond
    /// the equation's range, an asymmetry over 135 degrees, a frequency beyond the table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unbounded: Option<&'static str>,
    /// The source.
    pub source: &'static str,
}

/// Why a lifting index is unbounded ([`LiftResult::unbounded`]).
pub const UNBOUNDED_LI: &str = "the recommended weight limit is 0: a multiplier is 0 (the \
horizontal distance, the height, the travel or the asymmetry beyond the equation's range, or a \
frequency beyond its table), so every load exceeds it";

fn is_unbounded(li: &f64) -> bool {
    !li.is_finite()
}

/// Frequency multiplier table (Waters et al. 1993, Table 5): rows by lifts/min (0.2, 0.5, 1,
/// 2, ..., 15), columns short/moderate/long duration x V below/at-or-above 75 cm (30 in).
const FM_TABLE: [(f64, [f64; 6]); 18] = [
    (0.2, [1.00, 1.00, 0.95, 0.95, 0.85, 0.85]),
    (0.5, [0.97, 0.97, 0.92, 0.92, 0.81, 0.81]),
    (1.0, [0.94, 0.94, 0.88, 0.88, 0.75, 0.75]),
    (2.0, [0.91, 0.91, 0.84, 0.84, 0.65, 0.65]),
    (3.0, [0.88, 0.88, 0.79, 0.79, 0.55, 0.55]),
    (4.0, [0.84, 0.84, 0.72, 0.72, 0.45, 0.45]),
    (5.0, [0.80, 0.80, 0.60, 0.60, 0.35, 0.35]),
    (6.0, [0.75, 0.75, 0.50, 0.50, 0.27, 0.27]),
    (7.0, [0.70, 0.70, 0.42, 0.42, 0.22, 0.22]),
    (8.0, [0.60, 0.60, 0.35, 0.35, 0.18, 0.18]),
    (9.0, [0.52, 0.52, 0.30, 0.30, 0.00, 0.15]),
    (10.0, [0.45, 0.45, 0.26, 0.26, 0.00, 0.13]),
    (11.0, [0.41, 0.41, 0.00, 0.23, 0.00, 0.00]),
    (12.0, [0.37, 0.37, 0.00, 0.21, 0.00, 0.00]),
    (13.0, [0.00, 0.34, 0.00, 0.00, 0.00, 0.00]),
    (14.0, [0.00, 0.31, 0.00, 0.00, 0.00, 0.00]),
    (15.0, [0.00, 0.28, 0.00, 0.00, 0.00, 0.00]),
    (f64::INFINITY, [0.0; 6]),
];

/// Frequency multiplier. Frequencies below 0.2 lifts/min read the 0.2 row; between rows the
/// value is interpolated linearly (as the manual allows); above 15 lifts/min it is 0.
pub fn frequency_multiplier(lifts_per_min: f64, duration: Duration, v_low: bool) -> f64 {
    let col = match duration {
        Duration::Short => 0,
        Duration::Moderate => 2,
        Duration::Long => 4,
    } + usize::from(!v_low);
    let f = lifts_per_min.max(0.2);
    if f > 15.0 {
        return 0.0;
    }
    for k in 0..FM_TABLE.len() - 1 {
        let (f0, r0) = FM_TABLE[k];
        let (f1, r1) = FM_TABLE[k + 1];
        if f <= f0 {
            return r0[col];
        }
        if f < f1 {
            let t = (f - f0) / (f1 - f0);
            return r0[col] + t * (r1[col] - r0[col]);
        }
    }
    0.0
}

/// Coupling multiplier (Waters et al. 1993, Table 7): good 1.00; fair 0.95 below 75 cm (30 in)
/// and 1.00 at or above; poor 0.90.
pub fn coupling_multiplier(c: Coupling, v_low: bool) -> f64 {
    match (c, v_low) {
        (Coupling::Good, _) => 1.0,
        (Coupling::Fair, true) => 0.95,
        (Coupling::Fair, false) => 1.0,
        (Coupling::Poor, _) => 0.90,
    }
}

/// How the multipliers are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rounding {
    /// Each multiplier from its formula, unrounded (the manual: "each multiplier should be
    /// computed from the appropriate formula").
    #[default]
    Exact,
    /// HM, VM, DM, AM and FM rounded to two decimals before the product, as the manual's
    /// multiplier tables (Tables 1-5) print them and its worked-example worksheets use them
    /// (chapter 3). RWL and LI are not rounded.
    Worksheet,
}

/// Two decimals, halves up (the manual's tables round every value ending in 5 up, e.g. VM
/// .93 at V 20 in for 0.925); the 1e-9 keeps a product like 1 - 0.0075 x 10 from falling
/// just below its half.
fn round2(x: f64) -> f64 {
    (x * 100.0 + 1e-9).round() / 100.0
}

/// The manual's Table 1, US customary column: HM at H = 10, 11, ..., 25 in, as printed. Two
/// cells are not `10/H` rounded: H 22 in prints .46 (10/22 = .455) and H 23 in prints .44
/// (10/23 = .435); the worked examples use the printed cells (Example 1: H 23 in, HM .44).
const HM_TABLE_US: [f64; 16] = [
    1.00, 0.91, 0.83, 0.77, 0.71, 0.67, 0.63, 0.59, 0.56, 0.53, 0.50, 0.48, 0.46, 0.44, 0.42, 0.40,
];

/// The manual's Table 3, metric column: the one cell that is not `0.82 + 4.5/D` rounded,
/// D = 130 cm printed .86 (the formula gives .8546).
const DM_TABLE_METRIC_130: f64 = 0.86;

/// DM as a worksheet takes it: the printed cell at D = 130 cm (metric), otherwise the formula
/// rounded to two decimals.
fn worksheet_dm(units: Units, d: f64, dm: f64) -> f64 {
    if units == Units::Metric && d == 130.0 {
        DM_TABLE_METRIC_130
    } else {
        round2(dm)
    }
}

/// HM as a worksheet takes it: the printed cell of Table 1 at a tabulated H, otherwise the
/// formula rounded to two decimals (the metric column is `25/H` rounded at every cell).
fn worksheet_hm(units: Units, h: f64, hm: f64) -> f64 {
    if units == Units::UsCustomary && h.fract() == 0.0 && (10.0..=25.0).contains(&h) {
        HM_TABLE_US[h as usize - 10]
    } else {
        round2(hm)
    }
}

fn multipliers(t: &LiftTask, p: &LiftPoint, d: f64, rounding: Rounding) -> Multipliers {
    // (LC, H min, H max, V optimum, V coefficient, V max, D min, D coefficient, D max).
    let (lc, hmin, hmax, v0, kv, vmax, dmin, kd, dmax) = match t.units {
        Units::Metric => (23.0, 25.0, 63.0, 75.0, 0.003, 175.0, 25.0, 4.5, 175.0),
        Units::UsCustomary => (51.0, 10.0, 25.0, 30.0, 0.0075, 70.0, 10.0, 1.8, 70.0),
    };
    let h = p.h.max(hmin);
    let hm = if h > hmax { 0.0 } else { hmin / h };
    let vm = if p.v > vmax || p.v < 0.0 {
        0.0
    } else {
        1.0 - kv * (p.v - v0).abs()
    };
    let d = d.max(dmin);
    let dm = if d > dmax {
        0.0
    } else {
        (0.82 + kd / d).min(1.0)
    };
    let a = p.asymmetry_deg.abs();
    let am = if a > 135.0 { 0.0 } else { 1.0 - 0.0032 * a };
    // FM reads the column of V at the origin, also at the destination (the manual, p. 15:
    // "the vertical location (V) of the hands at the origin"; glossary p. 74); CM the V of the
    // end evaluated (its Example 4 worksheet: fair coupling .95 at V 22 in, 1.0 at V 59 in).
    let fm = frequency_multiplier(t.frequency_per_min, t.duration, t.origin.v < v0);
    let cm = coupling_multiplier(t.coupling, p.v < v0);
    let (hm, vm, dm, am, fm) = match rounding {
        Rounding::Exact => (hm, vm, dm, am, fm),
        Rounding::Worksheet => (
            worksheet_hm(t.units, p.h, hm),
            round2(vm),
            worksheet_dm(t.units, d, dm),
            round2(am),
            round2(fm),
        ),
    };
    let rwl = lc * hm * vm * dm * am * fm * cm;
    let li = if rwl > 0.0 {
        t.load / rwl
    } else {
        f64::INFINITY
    };
    Multipliers {
        lc,
        hm,
        vm,
        dm,
        am,
        fm,
        cm,
        rwl,
        li,
    }
}

/// Evaluates the lifting equation for a task, each multiplier from its formula.
///
/// Errors: a non-finite or negative input ([`ErgoError::Invalid`]).
pub fn evaluate(t: &LiftTask) -> Result<LiftResult, ErgoError> {
    evaluate_rounded(t, Rounding::Exact)
}

/// Evaluates the lifting equation with the multipliers taken as `rounding` says
/// ([`Rounding::Worksheet`] reproduces the manual's worksheets to their printed digits).
///
/// Errors: a non-finite or negative input ([`ErgoError::Invalid`]).
pub fn evaluate_rounded(t: &LiftTask, rounding: Rounding) -> Result<LiftResult, ErgoError> {
    let vals = [
        t.load,
        t.origin.h,
        t.origin.v,
        t.destination.h,
        t.destination.v,
        t.frequency_per_min,
    ];
    if vals.iter().any(|v| !v.is_finite() || *v < 0.0)
        || !t.origin.asymmetry_deg.is_finite()
        || !t.destination.asymmetry_deg.is_finite()
    {
        return Err(ErgoError::Invalid(
            "lift: load, H, V and frequency must be finite and non-negative".into(),
        ));
    }
    let d = (t.destination.v - t.origin.v).abs();
    let origin = multipliers(t, &t.origin, d, rounding);
    let destination = t
        .control_at_destination
        .then(|| multipliers(t, &t.destination, d, rounding));
    let rwl = destination.map_or(origin.rwl, |m| m.rwl.min(origin.rwl));
    let li = if rwl > 0.0 {
        t.load / rwl
    } else {
        f64::INFINITY
    };
    Ok(LiftResult {
        origin,
        destination,
        travel: d,
        rwl,
        li,
        unbounded: (!li.is_finite()).then_some(UNBOUNDED_LI),
        source: SOURCE,
    })
}

/// The lift geometry of a posture (metric): H is the horizontal distance from the midpoint
/// between the ankles to the midpoint between the hands, V the hands' height above the floor
/// plane `z = floor_z_m`, and the asymmetry angle the angle between the horizontal line from
/// the ankles' midpoint to the hands and the body's forward direction (the pelvis's forward
/// axis projected on the floor), as the manual defines them (section 1.1.2). Lengths in m in,
/// cm out.
pub fn lift_point_from_positions(
    left_hand: DVec3,
    right_hand: DVec3,
    left_ankle: DVec3,
    right_ankle: DVec3,
    forward: DVec3,
    floor_z_m: f64,
) -> LiftPoint {
    let hands = (left_hand + right_hand) * 0.5;
    let ankles = (left_ankle + right_ankle) * 0.5;
    let mut d = hands - ankles;
    d.z = 0.0;
    let mut fwd = forward;
    fwd.z = 0.0;
    let fwd = fwd.normalize_or_zero();
    let asym = if d.length() < 1e-9 || fwd == DVec3::ZERO {
        0.0
    } else {
        let c = d.normalize().dot(fwd).clamp(-1.0, 1.0);
        c.acos().to_degrees()
    };
    LiftPoint {
        h: d.length() * 100.0,
        v: (hands.z - floor_z_m) * 100.0,
        asymmetry_deg: asym,
    }
}

/// The lift geometry of `model` posed as in `data` (after forward kinematics): the palms,
/// the ankles and the pelvis's forward axis ([`lift_point_from_positions`], floor `z = 0`).
///
/// Errors: a model without the palm or ankle points or the pelvis DOF.
pub fn lift_point_of_posture(
    model: &skeleton::Model,
    data: &skeleton::Data,
) -> Result<LiftPoint, ErgoError> {
    use skeleton::kinematics::body_point_in_world;
    let p = |n: &str| -> Result<DVec3, ErgoError> {
        Ok(body_point_in_world(model, data, model.point_index(n)?))
    };
    let pelvis = model.dof_index("pelvis_rx")?;
    let fwd = data.world_from_joint[pelvis].matrix3
        * model.world_from_joint_zero[pelvis].matrix3.transpose()
        * DVec3::X;
    Ok(lift_point_from_positions(
        p("l_palm")?,
        p("r_palm")?,
        p("l_ankle")?,
        p("r_ankle")?,
        fwd,
        0.0,
    ))
}

/// One end of a lift in a scene file's `lift` block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LiftEnd {
    /// `"posture"`: measured on the assessed posture ([`lift_point_of_posture`]).
    Named(String),
    /// Given explicitly (cm, degrees).
    Point(LiftPoint),
}

/// A scene file's `lift` block (metric: kg, cm, degrees), read by `mannequin ergo` and the
/// app's ergonomics panel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftSpec {
    /// Load (kg).
    pub load_kg: f64,
    /// Where the lift starts.
    pub origin: LiftEnd,
    /// Where it ends.
    pub destination: LiftEnd,
    /// Lifts per minute.
    pub frequency_per_min: f64,
    /// Work duration.
    #[serde(default)]
    pub duration: Duration,
    /// Hand-to-object coupling.
    #[serde(default)]
    pub coupling: Coupling,
    /// Significant control at the destination (evaluate there too).
    #[serde(default)]
    pub control_at_destination: bool,
    /// `"exact"` (default) or `"worksheet"` (multipliers to two decimals, as the manual's
    /// worksheets).
    #[serde(default)]
    pub rounding: Rounding,
}

/// A lift evaluated: the task with its ends filled in, the rounding and the result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiftOutput {
    /// The task as evaluated (ends measured on the posture filled in).
    pub task: LiftTask,
    /// How the multipliers were taken.
    pub rounding: Rounding,
    /// Multipliers, RWL and LI.
    pub result: LiftResult,
}

impl LiftSpec {
    /// Evaluates the lift with `"posture"` ends at `here` (the assessed posture's geometry).
    ///
    /// Errors: an end named other than `"posture"`, a task out of the equation's domain.
    pub fn evaluate(&self, here: LiftPoint) -> Result<LiftOutput, ErgoError> {
        let end = |e: &LiftEnd| -> Result<LiftPoint, ErgoError> {
            match e {
                LiftEnd::Point(p) => Ok(*p),
                LiftEnd::Named(n) if n == "posture" => Ok(here),
                LiftEnd::Named(n) => Err(ErgoError::Invalid(format!(
                    "lift: an end is {{\"h\", \"v\", \"asymmetry_deg\"}} or \"posture\", not \"{n}\""
                ))),
            }
        };
        let task = LiftTask {
            load: self.load_kg,
            origin: end(&self.origin)?,
            destination: end(&self.destination)?,
            frequency_per_min: self.frequency_per_min,
            duration: self.duration,
            coupling: self.coupling,
            control_at_destination: self.control_at_destination,
            units: Units::Metric,
        };
        let result = evaluate_rounded(&task, self.rounding)?;
        Ok(LiftOutput {
            task,
            rounding: self.rounding,
            result,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_lift_is_the_load_constant() {
        let p = LiftPoint {
            h: 25.0,
            v: 75.0,
            asymmetry_deg: 0.0,
        };
        let t = LiftTask {
            load: 23.0,
            origin: p,
            destination: LiftPoint { v: 100.0, ..p },
            frequency_per_min: 0.1,
            duration: Duration::Short,
            coupling: Coupling::Good,
            control_at_destination: false,
            units: Units::Metric,
        };
        let r = evaluate(&t).expect("valid");
        assert!((r.origin.dm - 1.0).abs() < 1e-12);
        assert!((r.rwl - 23.0).abs() < 1e-9);
        assert!((r.li - 1.0).abs() < 1e-9);
    }

    #[test]
    fn frequency_table_rows() {
        // Waters 1993 Table 5: F = 4/min: 0.84, 0.72, 0.45; F = 12/min, long, V >= 75: 0.
        assert_eq!(frequency_multiplier(4.0, Duration::Short, true), 0.84);
        assert_eq!(frequency_multiplier(4.0, Duration::Moderate, true), 0.72);
        assert_eq!(frequency_multiplier(4.0, Duration::Long, false), 0.45);
        assert_eq!(frequency_multiplier(12.0, Duration::Long, false), 0.0);
        assert_eq!(frequency_multiplier(10.0, Duration::Long, false), 0.13);
        assert_eq!(frequency_multiplier(0.05, Duration::Short, true), 1.0);
        assert_eq!(frequency_multiplier(16.0, Duration::Short, false), 0.0);
        // Halfway between 2 and 3 per minute, long duration: (0.65 + 0.55) / 2.
        assert!((frequency_multiplier(2.5, Duration::Long, true) - 0.60).abs() < 1e-12);
    }

    #[test]
    fn us_horizontal_table_is_the_formula_but_two_cells() {
        // Table 1 (US) agrees with 10/H rounded to two decimals except at H 22 and 23 in.
        for (k, &cell) in HM_TABLE_US.iter().enumerate() {
            let h = 10.0 + k as f64;
            let differs = (round2(10.0 / h) - cell).abs() > 1e-9;
            assert_eq!(differs, h == 22.0 || h == 23.0, "H {h}: {cell}");
        }
        assert_eq!(worksheet_hm(Units::UsCustomary, 23.0, 10.0 / 23.0), 0.44);
        assert_eq!(worksheet_hm(Units::UsCustomary, 23.5, 10.0 / 23.5), 0.43);
        assert_eq!(worksheet_hm(Units::Metric, 23.0, 1.0), 1.0);
    }

    fn origin_worksheet(units: Units, h: f64, v: f64, a: f64, v_dest: f64) -> Multipliers {
        let t = LiftTask {
            load: 10.0,
            origin: LiftPoint {
                h,
                v,
                asymmetry_deg: a,
            },
            destination: LiftPoint {
                h,
                v: v_dest,
                asymmetry_deg: a,
            },
            frequency_per_min: 1.0,
            duration: Duration::Short,
            coupling: Coupling::Good,
            control_at_destination: false,
            units,
        };
        evaluate_rounded(&t, Rounding::Worksheet)
            .expect("valid")
            .origin
    }

    /// The manual's Tables 1 (metric), 2 (both units) and 4 against the worksheet rounding of
    /// the formulas, every cell. The cells were read in reproductions of the manual's tables:
    /// Tables 1-2 on the NIOSH lifting analysis worksheet copied at solutionspile.com
    /// (question 17705356), Table 4 in Environmentally Conscious Materials Handling, Table 2.10
    /// (what-when-how.com); the D 130 cm cell of Table 3 from a reconciled transcription of the
    /// 2021 manual (p. 11).
    #[test]
    fn worksheet_rounding_reproduces_the_printed_tables() {
        use Units::{Metric, UsCustomary};
        // Table 1, metric: H (cm), HM.
        for (h, hm) in [
            (25.0, 1.00),
            (28.0, 0.89),
            (30.0, 0.83),
            (32.0, 0.78),
            (34.0, 0.74),
            (36.0, 0.69),
            (38.0, 0.66),
            (40.0, 0.63),
            (42.0, 0.60),
            (44.0, 0.57),
            (46.0, 0.54),
            (48.0, 0.52),
            (50.0, 0.50),
            (52.0, 0.48),
            (54.0, 0.46),
            (56.0, 0.45),
            (58.0, 0.43),
            (60.0, 0.42),
            (63.0, 0.40),
        ] {
            assert_eq!(
                origin_worksheet(Metric, h, 75.0, 0.0, 100.0).hm,
                hm,
                "H {h} cm"
            );
        }
        // Table 2, US customary: V (in), VM.
        for (v, vm) in [
            (0.0, 0.78),
            (5.0, 0.81),
            (10.0, 0.85),
            (15.0, 0.89),
            (20.0, 0.93),
            (25.0, 0.96),
            (30.0, 1.00),
            (35.0, 0.96),
            (40.0, 0.93),
            (45.0, 0.89),
            (50.0, 0.85),
            (55.0, 0.81),
            (60.0, 0.78),
            (65.0, 0.74),
            (70.0, 0.70),
        ] {
            assert_eq!(
                origin_worksheet(UsCustomary, 10.0, v, 0.0, v + 20.0).vm,
                vm,
                "V {v} in"
            );
        }
        // Table 2, metric: V (cm), VM.
        for (v, vm) in [
            (0.0, 0.78),
            (10.0, 0.81),
            (20.0, 0.84),
            (30.0, 0.87),
            (40.0, 0.90),
            (50.0, 0.93),
            (60.0, 0.96),
            (70.0, 0.99),
            (80.0, 0.99),
            (90.0, 0.96),
            (100.0, 0.93),
            (110.0, 0.90),
            (120.0, 0.87),
            (130.0, 0.84),
            (140.0, 0.81),
            (150.0, 0.78),
            (160.0, 0.75),
            (170.0, 0.72),
            (175.0, 0.70),
        ] {
            assert_eq!(
                origin_worksheet(Metric, 25.0, v, 0.0, v + 50.0).vm,
                vm,
                "V {v} cm"
            );
        }
        // Table 4: A (deg), AM.
        for (a, am) in [
            (0.0, 1.00),
            (15.0, 0.95),
            (30.0, 0.90),
            (45.0, 0.86),
            (60.0, 0.81),
            (75.0, 0.76),
            (90.0, 0.71),
            (105.0, 0.66),
            (120.0, 0.62),
            (135.0, 0.57),
        ] {
            assert_eq!(
                origin_worksheet(Metric, 25.0, 75.0, a, 100.0).am,
                am,
                "A {a}"
            );
        }
        // Table 3, metric, the cell that is not the formula rounded: D 130 cm prints .86
        // (V 20 to 150 cm); D 140 cm is the formula rounded.
        assert_eq!(origin_worksheet(Metric, 25.0, 20.0, 0.0, 150.0).dm, 0.86);
        assert_eq!(origin_worksheet(Metric, 25.0, 20.0, 0.0, 160.0).dm, 0.85);
    }

    /// FM reads the column of V at the origin at both ends; CM the V of each end.
    #[test]
    fn frequency_column_is_the_origins() {
        let t = LiftTask {
            load: 10.0,
            origin: LiftPoint {
                h: 30.0,
                v: 40.0,
                asymmetry_deg: 0.0,
            },
            destination: LiftPoint {
                h: 30.0,
                v: 120.0,
                asymmetry_deg: 0.0,
            },
            frequency_per_min: 9.0,
            duration: Duration::Long,
            coupling: Coupling::Fair,
            control_at_destination: true,
            units: Units::Metric,
        };
        let r = evaluate(&t).expect("valid");
        let d = r.destination.expect("destination");
        // Table 5, F 9/min over 2-8 hours: .00 for V below 75 cm (the origin), .15 above.
        assert_eq!(r.origin.fm, 0.0);
        assert_eq!(d.fm, 0.0);
        assert_eq!((r.origin.cm, d.cm), (0.95, 1.0));
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = LiftPoint {
            h: f64::NAN,
            v: 75.0,
            asymmetry_deg: 0.0,
        };
        let t = LiftTask {
            load: 10.0,
            origin: p,
            destination: p,
            frequency_per_min: 1.0,
            duration: Duration::Short,
            coupling: Coupling::Good,
            control_at_destination: true,
            units: Units::Metric,
        };
        assert!(evaluate(&t).is_err());
    }

    #[test]
    fn geometry_from_positions() {
        let p = lift_point_from_positions(
            DVec3::new(0.4, 0.2, 0.8),
            DVec3::new(0.4, 0.0, 0.8),
            DVec3::new(0.0, 0.1, 0.08),
            DVec3::new(0.0, -0.1, 0.08),
            DVec3::X,
            0.0,
        );
        assert!((p.h - (0.4f64.hypot(0.1) * 100.0)).abs() < 1e-9);
        assert!((p.v - 80.0).abs() < 1e-9);
        assert!((p.asymmetry_deg - 0.25f64.atan().to_degrees()).abs() < 1e-9);
    }
}
