//! Muscle activations at a posture: forward kinematics, moment arms from the geometry
//! ([`crate::geometry::MomentArms`]) and static optimization
//! ([`crate::static_opt::ActivationSolver`]) for the torques of any set of DOF at once.

use skeleton::kinematics::{chains_to, forward_kinematics_subset};
use skeleton::{Data, Model};

use crate::error::MuscleError;
use crate::geometry::{MomentArms, MuscleSet};
use crate::hill::Millard2012;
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
    /// Muscle physiology, when on: each muscle's Millard (2012) unit and the moment arms
    /// about every DOF the set spans (for the lengthening speed).
    physiology: Option<Physiology>,
    /// Force per unit activation of each muscle at the last solve (N): `F_max`, or with
    /// physiology the capacity.
    capacity_n: Vec<f64>,
    coefficients: Vec<f64>,
}

/// What muscle physiology needs per solve.
#[derive(Debug, Clone)]
struct Physiology {
    units: Vec<Millard2012>,
    all_arms: MomentArms,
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
                .chain(set.wraps.iter().map(|w| w.joint))
                .chain(set.moving.iter().map(|mp| mp.dof))
                .chain(dofs.iter().copied()),
        )?;
        let capacity_n = set.muscles.iter().map(|m| m.fmax_n).collect();
        let coefficients = vec![0.0; set.len() * dofs.len()];
        Ok(PostureActivations {
            set,
            arms,
            solver,
            data: Data::new(model),
            needed,
            torques_nm: vec![0.0; dofs.len()],
            physiology: None,
            capacity_n,
            coefficients,
        })
    }

    /// The shipped muscle sets ([`MuscleSet::standard`]) on the body `model`, prepared for
    /// every DOF they span: the limbs, the clavicle (the shoulder-girdle muscles: trapezius,
    /// levator scapulae, rhomboids, serratus anterior, pectoralis minor, with latissimus
    /// dorsi, pectoralis major and the clavicular deltoid) and the lumbar spine (erector
    /// spinae and the obliques). The DOF they do not span keep torques without muscles
    /// ([`PostureActivations::dofs_without_muscles`]: the neck has no muscle data), and so do
    /// those the asset leaves without muscles although some line spans them
    /// ([`crate::geometry::standard_without_muscles`]: T12/L1, whose torques the three trunk
    /// lines a side, gait2392's one lumbar joint, cannot balance together with L4/L5's).
    /// `keep_dof` narrows the DOF further (by name).
    pub fn standard_body(
        model: &Model,
        keep_dof: impl Fn(&str) -> bool,
    ) -> Result<PostureActivations, MuscleError> {
        let set = MuscleSet::standard(model)?;
        let dofs: Vec<usize> = set
            .all_spanned_dofs(model)
            .into_iter()
            .filter(|&j| {
                let name = &model.dof_names[j];
                keep_dof(name) && crate::geometry::standard_without_muscles_reason(name).is_none()
            })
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

    /// Turns muscle physiology on or off (off by default). On, each muscle's force per unit
    /// activation is its capacity as a Millard (2012) equilibrium muscle with an inextensible
    /// tendon ([`Millard2012::capacity`]: `F_max f_L f_V cos(a)`) at its path length and
    /// lengthening speed, from its optimal fibre length, tendon slack length and pennation, a
    /// maximum contraction velocity of 10 optimal lengths per second and a damped fibre;
    /// off, it is `F_max` (the founding paper's eq. (4)).
    pub fn set_physiology(&mut self, model: &Model, on: bool) -> Result<(), MuscleError> {
        self.physiology = if on {
            let all = self.set.all_spanned_dofs(model);
            let mut needed = self.needed.clone();
            needed.extend(chains_to(model, all.iter().copied())?);
            needed.sort_unstable();
            needed.dedup();
            self.needed = needed;
            Some(Physiology {
                units: self
                    .set
                    .muscles
                    .iter()
                    .map(|m| {
                        Millard2012::new(
                            m.fmax_n,
                            m.optimal_fibre_length_m,
                            m.tendon_slack_length_m,
                            m.pennation_rad,
                            10.0,
                            0.1,
                        )
                    })
                    .collect(),
                all_arms: MomentArms::new(model, &self.set, &all)?,
            })
        } else {
            None
        };
        Ok(())
    }

    /// Force per unit activation of each muscle at the last solve (N): `F_max`, or with
    /// physiology its capacity; a muscle's force is its activation times this.
    pub fn capacity_n(&self) -> &[f64] {
        &self.capacity_n
    }

    /// The body's DOF outside the problem (after the floating base), whose torques no muscle
    /// carries here, each with the reason the shipped sets give for leaving it without
    /// muscles ([`crate::geometry::standard_without_muscles_reason`]: `"neck: no muscle
    /// data (...)"` for the neck and head), or `None` (a DOF the problem leaves out although
    /// some muscle may span it, or one of a set other than the shipped one).
    pub fn dofs_without_muscles(&self, model: &Model) -> Vec<(usize, Option<&'static str>)> {
        (model.floating_base_dofs..model.nv())
            .filter(|j| !self.dofs().contains(j))
            .map(|j| {
                (
                    j,
                    crate::geometry::standard_without_muscles_reason(&model.dof_names[j]),
                )
            })
            .collect()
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
        self.update_capacities(None);
        Ok(self.solver.solve(&self.coefficients, &self.torques_nm))
    }

    /// [`PostureActivations::solve`] for a moving posture: with physiology, the muscles'
    /// lengthening speeds `dL/dt = -sum_j r_j qd_j` from the joint velocities `qd` (length
    /// `nv`) enter their force-velocity factor. Allocates nothing.
    pub fn solve_moving(
        &mut self,
        model: &Model,
        q: &[f64],
        qd: &[f64],
        torques_nm: &[f64],
    ) -> Result<ActivationStatus, MuscleError> {
        if qd.len() != model.nv() {
            return Err(MuscleError::DimensionMismatch {
                what: "qd",
                got: qd.len(),
                expected: model.nv(),
            });
        }
        if torques_nm.len() != model.nv() || q.len() != model.nv() {
            return self.solve(model, q, torques_nm);
        }
        forward_kinematics_subset(model, &mut self.data, q, &self.needed)?;
        self.arms.update(&self.set, &self.data);
        for (t, &j) in self.torques_nm.iter_mut().zip(self.arms.dofs()) {
            *t = torques_nm[j];
        }
        self.update_capacities(Some(qd));
        Ok(self.solver.solve(&self.coefficients, &self.torques_nm))
    }

    /// Fills `capacity_n` and the coefficients `C[j][i] = r_ji F0_i` from the moment arms of
    /// the posture in `self.data`.
    fn update_capacities(&mut self, qd: Option<&[f64]>) {
        let n = self.set.len();
        if self.physiology.is_none() {
            for (c, m) in self.capacity_n.iter_mut().zip(&self.set.muscles) {
                *c = m.fmax_n;
            }
        }
        if let Some(ph) = &mut self.physiology {
            ph.all_arms.update(&self.set, &self.data);
            let dofs = ph.all_arms.dofs();
            for i in 0..n {
                // The wrapped lines' paths were just built for their moment arms.
                let length = ph
                    .all_arms
                    .built_length(i)
                    .unwrap_or_else(|| self.set.path_length(&self.data, i));
                let speed = match qd {
                    Some(qd) => -dofs
                        .iter()
                        .enumerate()
                        .map(|(row, &j)| ph.all_arms.moment_arms_m[row * n + i] * qd[j])
                        .sum::<f64>(),
                    None => 0.0,
                };
                self.capacity_n[i] = ph.units[i].capacity(length, speed);
            }
        }
        for (row, chunk) in self.arms.moment_arms_m.chunks_exact(n.max(1)).enumerate() {
            let c = &mut self.coefficients[row * n..(row + 1) * n];
            for ((ci, ri), f) in c.iter_mut().zip(chunk).zip(&self.capacity_n) {
                *ci = ri * f;
            }
        }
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
        if self.physiology.is_some() {
            // The lengths need the posture in this solver's own buffers.
            self.data
                .world_from_joint
                .copy_from_slice(&data.world_from_joint);
        }
        self.update_capacities(None);
        Ok(self.solver.solve(&self.coefficients, &self.torques_nm))
    }
}
