//! Muscle activations at a posture: forward kinematics, moment arms from the geometry
//! ([`crate::geometry::MomentArms`]) and static optimization
//! ([`crate::static_opt::ActivationSolver`]) for the torques of any set of DOF at once.

use skeleton::kinematics::{chains_to, forward_kinematics_subset};
use skeleton::{Data, Model};

use crate::error::MuscleError;
use crate::geometry::{MomentArms, MuscleSet};
use crate::static_opt::{ActivationSolver, ActivationStatus};

/// Everything the per-posture solve needs, allocated once by [`PostureActivations::new`].
#[derive(Debug, Clone)]
pub struct PostureActivations {
    /// The muscles.
    pub set: MuscleSet,
    /// Their moment arms about the chosen DOF, at the last posture.
    pub arms: MomentArms,
    /// The static optimization, with the activations of the last solve.
    pub solver: ActivationSolver,
    data: Data,
    /// The joints whose frames the paths and the problem DOF need: every ancestor-or-self of
    /// a path point's joint or a problem DOF, in topological order ([`chains_to`]), for
    /// [`forward_kinematics_subset`].
    needed: Vec<usize>,
    torques_nm: Vec<f64>,
}

impl PostureActivations {
    /// Prepares the activations of `set` for the torques about `dofs` (model DOF indices:
    /// the joint axes of the problem, the rows of `C`).
    pub fn new(
        model: &Model,
        set: MuscleSet,
        dofs: &[usize],
    ) -> Result<PostureActivations, MuscleError> {
        let arms = MomentArms::new(model, &set, dofs)?;
        let solver = ActivationSolver::new(set.len(), dofs.len());
        let needed = chains_to(
            model,
            set.points
                .iter()
                .map(|p| p.joint)
                .chain(dofs.iter().copied()),
        )?;
        Ok(PostureActivations {
            set,
            arms,
            solver,
            data: Data::new(model),
            needed,
            torques_nm: vec![0.0; dofs.len()],
        })
    }

    /// The shipped muscle sets ([`MuscleSet::standard`]) on the body `model`, prepared for
    /// every DOF they span except the clavicle's: the sets have no shoulder-girdle muscles
    /// (trapezius, rhomboids, serratus anterior, levator scapulae, pectoralis minor), so the
    /// clavicle torques are left to the torques without muscles rather than forced onto
    /// latissimus dorsi and pectoralis major. `keep_dof` narrows the DOF further (by name).
    pub fn standard_body(
        model: &Model,
        keep_dof: impl Fn(&str) -> bool,
    ) -> Result<PostureActivations, MuscleError> {
        let set = MuscleSet::standard(model)?;
        let dofs: Vec<usize> = set
            .all_spanned_dofs(model)
            .into_iter()
            .filter(|&j| keep_dof(&model.dof_names[j]) && !model.dof_names[j].contains("clavicle"))
            .collect();
        let set = set.filter(|m| {
            let i = set.index(&m.name).unwrap_or(usize::MAX);
            i != usize::MAX && set.spanned_dofs(model, i).iter().any(|j| dofs.contains(j))
        });
        PostureActivations::new(model, set, &dofs)
    }

    /// As [`PostureActivations::new`] about every DOF the set spans.
    pub fn spanning(model: &Model, set: MuscleSet) -> Result<PostureActivations, MuscleError> {
        let dofs = set.all_spanned_dofs(model);
        PostureActivations::new(model, set, &dofs)
    }

    /// The DOF of the problem (model indices).
    pub fn dofs(&self) -> &[usize] {
        self.arms.dofs()
    }

    /// The required torques of the last solve, per problem DOF (N·m).
    pub fn required_torques_nm(&self) -> &[f64] {
        &self.torques_nm
    }

    /// Solves for posture `q` (length `nv`) and joint torques `torques_nm` (length `nv`, the
    /// torques the joints must supply, e.g. `skeleton::rnea::static_torques`; only the
    /// problem's DOF are read). Forward kinematics runs over the joints the muscles need only.
    /// Allocates nothing; a non-finite `q` or torque gives
    /// [`ActivationStatus::InvalidInput`].
    pub fn solve(
        &mut self,
        model: &Model,
        q: &[f64],
        torques_nm: &[f64],
    ) -> Result<ActivationStatus, MuscleError> {
        if torques_nm.len() != model.nv() {
            return Err(MuscleError::DimensionMismatch {
                what: "torques_nm",
                got: torques_nm.len(),
                expected: model.nv(),
            });
        }
        if q.len() != model.nv() {
            return Err(MuscleError::DimensionMismatch {
                what: "q",
                got: q.len(),
                expected: model.nv(),
            });
        }
        forward_kinematics_subset(model, &mut self.data, q, &self.needed)?;
        self.arms.update(&self.set, &self.data);
        for (t, &j) in self.torques_nm.iter_mut().zip(self.arms.dofs()) {
            *t = torques_nm[j];
        }
        Ok(self.solver.solve(&self.arms.coefficients, &self.torques_nm))
    }

    /// [`PostureActivations::solve`] for the posture whose forward kinematics `data` already
    /// holds (the caller's one pass, e.g. the posing session's): no kinematics of its own.
    ///
    /// Errors: a `data` or `torques_nm` not of `model`'s size.
    pub fn solve_posed(
        &mut self,
        model: &Model,
        data: &Data,
        torques_nm: &[f64],
    ) -> Result<ActivationStatus, MuscleError> {
        for (what, got) in [
            ("torques_nm", torques_nm.len()),
            ("data", data.world_from_joint.len()),
        ] {
            if got != model.nv() {
                return Err(MuscleError::DimensionMismatch {
                    what,
                    got,
                    expected: model.nv(),
                });
            }
        }
        self.arms.update(&self.set, data);
        for (t, &j) in self.torques_nm.iter_mut().zip(self.arms.dofs()) {
            *t = torques_nm[j];
        }
        Ok(self.solver.solve(&self.arms.coefficients, &self.torques_nm))
    }
}
