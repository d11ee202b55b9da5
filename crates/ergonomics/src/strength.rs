//! Joint torques as a percentage of population strength, where a published strength model is
//! available.
//!
//! The data and their sources are `skeleton::strength`'s table (one table for the assessment
//! and for the torque limits of motion prediction).

use serde::Serialize;
use skeleton::strength::{JointStrengthRow, StrengthLaw, population_strengths};
use skeleton::{Model, Sex};

use crate::ErgoError;

pub use skeleton::strength::{ANDERSON_2007, ELBOW_SOURCE, NO_DATA, SHOULDER_FLEXION_SOURCE};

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

/// The strength table resolved on a model: DOF indices and strengths in N m.
#[derive(Debug, Clone)]
pub(crate) struct StrengthModel {
    rows: Vec<(usize, JointStrengthRow)>,
}

impl StrengthModel {
    /// Resolves the table for `model` (its sex, stature and mass; a model without
    /// anthropometry is treated as male of its own stature and mass).
    pub(crate) fn new(model: &Model) -> Result<Self, ErgoError> {
        let sex = model.anthropometry.as_ref().map_or(Sex::Male, |a| a.sex);
        let mut rows = Vec::new();
        for r in population_strengths(sex, model.total_mass_kg(), model.stature_m) {
            rows.push((model.dof_index(r.dof)?, r));
        }
        Ok(Self { rows })
    }

    /// Fills `out` (one entry per row) from the posture `q` (the angle of an angle-dependent
    /// strength) and the static torques `tau`.
    pub(crate) fn evaluate(&self, q: &[f64], tau: &[f64], out: &mut [JointStrength]) {
        for ((dof, r), o) in self.rows.iter().zip(out.iter_mut()) {
            let t = tau[*dof];
            let angle = q.get(*dof).copied().unwrap_or(0.0);
            let (dir, law): (&'static str, Option<StrengthLaw>) = if t >= 0.0 {
                (r.positive, r.positive_strength)
            } else {
                (r.negative, r.negative_strength)
            };
            let s = law.map(|l| l.at(angle));
            *o = JointStrength {
                joint: r.label,
                dof: *dof,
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
        let zero = vec![0.0; self.rows.iter().map(|(d, _)| d + 1).max().unwrap_or(0)];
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
    fn the_rows_are_on_the_model_dofs_with_the_model_body() {
        let model = skeleton::sample_models::human_p50m();
        let s = StrengthModel::new(&model).expect("P50M has every DOF");
        let scale = model.total_mass_kg() * skeleton::GRAVITY_MPS2 * model.stature_m;
        let (dof, knee) = s
            .rows
            .iter()
            .find(|(_, r)| r.label == "right knee")
            .expect("row");
        assert_eq!(model.dof_names[*dof], "r_knee_flexion");
        let ext = knee.negative_strength.expect("knee extension data").at(0.0);
        assert!((ext - 0.163 * scale).abs() < 1e-9);
    }
}
