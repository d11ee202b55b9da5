//! Inverse dynamics and static optimization over a motion, as OpenSim's analyze tool runs
//! them on a coordinates file.
//!
//! Coordinates ([`CoordinateMotion::from_storage`]): each free coordinate's column (a column
//! of a coordinate that a coordinate coupler sets is not read: the coupler gives it), padded by
//! half the row count and low-pass filtered when a cut-off is given (resampled first onto a
//! uniform grid when the times are not uniform), in radians; speeds are the knot slopes of
//! the natural quintic spline through the coordinates and accelerations those of the spline
//! through the speeds (see [`crate::signal`]). The analysed rows are those from the last
//! row at or before the start time to the last row at or before the end time.
//!
//! Static optimization per row: inverse dynamics `tau = M qdd + C qd + g` (the skeleton's
//! RNEA with the document's gravity, over the free coordinates through the coupled axes: see
//! [`crate::model`]), each muscle's path length `L`, its derivative and its
//! lengthening speed `dL/dt = (dL/dq) qd`; the force per unit activation `F0` is `F_max`, or
//! with muscle physiology the muscle model's capacity ([`muscle::hill::Thelen2003::capacity`]
//! for `Thelen2003Muscle_Deprecated`, [`muscle::hill::thelen_rigid_tendon_capacity`] for
//! `Thelen2003Muscle`, [`muscle::hill::Millard2012::capacity`] for
//! `Millard2012EquilibriumMuscle`); then `min sum a^2` s.t.
//! `sum_i (-dL_i/dq_j) F0_i a_i = tau_j` for every coordinate `j` and
//! `min_control <= a <= max_control`, solved exactly by the nlp crate's active-set QP. The
//! reported force of a muscle is `a F0`. Only the exponent 2 is offered.

use muscle::hill::{Millard2012, Thelen2003, ThelenForceVelocity, thelen_rigid_tendon_capacity};
use nlp::qp::{QpHessian, QpProblem, QpSolver, QpStart, QpStatus};
use skeleton::Data;

use crate::document::MuscleClass;
use crate::error::{OsimError, Result};
use crate::model::OsimModel;
use crate::paths::{PathEvaluator, PathSet};
use crate::signal::{QuinticSpline, lowpass_butterworth, pad, uniform_grid};
use crate::storage::Storage;

/// Coordinates, speeds and accelerations per row, in DOF order.
#[derive(Debug, Clone)]
pub struct CoordinateMotion {
    /// Row times (s).
    pub times: Vec<f64>,
    /// `q`, row-major `rows x nv` (rad or m).
    pub q: Vec<f64>,
    /// `qd`, same layout.
    pub qd: Vec<f64>,
    /// `qdd`, same layout.
    pub qdd: Vec<f64>,
    /// Number of DOF.
    pub nv: usize,
}

impl CoordinateMotion {
    /// Processes a coordinates storage for `model` (see the module's documentation).
    /// `lowpass_hz`: the filter's cut-off, or `None` for no filtering.
    ///
    /// Errors: a free coordinate with no column, fewer than four rows, repeated times, or a
    /// cut-off that is not positive and finite.
    pub fn from_storage(
        model: &OsimModel,
        storage: &Storage,
        lowpass_hz: Option<f64>,
    ) -> Result<CoordinateMotion> {
        let nv = model.nq();
        if storage.rows() < 4 {
            return Err(OsimError::Storage(format!(
                "{} rows; four or more are needed",
                storage.rows()
            )));
        }
        if let Some(f) = lowpass_hz
            && !(f > 0.0 && f.is_finite())
        {
            return Err(OsimError::Invalid(format!(
                "low-pass cut-off {f} Hz is not positive"
            )));
        }
        let mut columns = Vec::with_capacity(nv);
        for name in &model.coordinates {
            let c = storage.column(name).ok_or_else(|| {
                OsimError::Storage(format!("no column for the coordinate {name:?}"))
            })?;
            columns.push(storage.column_values(c));
        }
        let mut times = storage.times.clone();
        if let Some(fc) = lowpass_hz {
            let n = times.len() / 2;
            times = pad(&times, n);
            for col in &mut columns {
                *col = pad(col, n);
            }
            let dt = match uniform_grid(&times) {
                Some((grid, dt)) => {
                    for col in &mut columns {
                        let s = QuinticSpline::new(&times, col)?;
                        *col = grid.iter().map(|&t| s.value(t)).collect();
                    }
                    times = grid;
                    dt
                }
                None => (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64,
            };
            for col in &mut columns {
                *col = lowpass_butterworth(col, dt, fc);
            }
        }
        if storage.in_degrees {
            for (k, col) in columns.iter_mut().enumerate() {
                if model.coordinate_rotational[k] {
                    for v in col.iter_mut() {
                        *v = v.to_radians();
                    }
                }
            }
        }
        let rows = times.len();
        let mut q = vec![0.0; rows * nv];
        let mut qd = vec![0.0; rows * nv];
        let mut qdd = vec![0.0; rows * nv];
        for (k, col) in columns.iter().enumerate() {
            let speeds = QuinticSpline::new(&times, col)?.knot_slopes().to_vec();
            let acc = QuinticSpline::new(&times, &speeds)?.knot_slopes().to_vec();
            for r in 0..rows {
                q[r * nv + k] = col[r];
                qd[r * nv + k] = speeds[r];
                qdd[r * nv + k] = acc[r];
            }
        }
        Ok(CoordinateMotion {
            times,
            q,
            qd,
            qdd,
            nv,
        })
    }

    /// Rows from the last one at or before `t0` to the last one at or before `t1`.
    pub fn rows_between(&self, t0: f64, t1: f64) -> std::ops::Range<usize> {
        let last_at_or_before = |t: f64| self.times.partition_point(|&x| x <= t).saturating_sub(1);
        let (a, b) = (last_at_or_before(t0), last_at_or_before(t1));
        a..(b + 1).max(a + 1).min(self.times.len())
    }

    /// `(q, qd, qdd)` of row `r`.
    pub fn row(&self, r: usize) -> (&[f64], &[f64], &[f64]) {
        let s = r * self.nv..(r + 1) * self.nv;
        (&self.q[s.clone()], &self.qd[s.clone()], &self.qdd[s])
    }
}

/// Static optimization's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticOptimizationOptions {
    /// Scale muscle forces by their force-length-velocity capacity (OpenSim's
    /// `use_muscle_physiology`).
    pub muscle_physiology: bool,
}

/// Static optimization of every analysed row.
#[derive(Debug, Clone)]
pub struct StaticOptimizationResult {
    /// Muscle names, in document order.
    pub muscles: Vec<String>,
    /// Coordinate names, in DOF order.
    pub coordinates: Vec<String>,
    /// Row times (s).
    pub times: Vec<f64>,
    /// Activations, `rows x muscles`.
    pub activations: Vec<f64>,
    /// Forces `a F0` (N), `rows x muscles`.
    pub forces: Vec<f64>,
    /// Inverse-dynamics generalized forces, `rows x nv`.
    pub torques: Vec<f64>,
    /// Required minus produced generalized forces, `rows x nv` (zero when solved).
    pub residuals: Vec<f64>,
    /// Rows where the muscles cannot produce the torques within their bounds.
    pub infeasible_rows: Vec<usize>,
}

/// The force per unit activation of one muscle.
#[derive(Debug, Clone)]
enum Capacity {
    /// `F_max` (no muscle physiology).
    MaxIsometric,
    /// `Thelen2003Muscle_Deprecated`'s capacity.
    Thelen(Thelen2003),
    /// `Thelen2003Muscle`'s capacity: rigid tendon, Thelen's force-velocity law, the largest
    /// pennation angle (rad).
    ThelenRigid(Thelen2003, ThelenForceVelocity, f64),
    /// `Millard2012EquilibriumMuscle`'s capacity.
    Millard(Box<Millard2012>),
}

/// Per-frame static optimization on an imported model: buffers allocated once, so
/// [`StaticOptimizer::solve_frame`] allocates nothing.
#[derive(Debug, Clone)]
pub struct StaticOptimizer {
    paths: PathSet,
    eval: PathEvaluator,
    data: Data,
    /// The skeleton's DOF values at the frame's coordinates.
    q_axes: Vec<f64>,
    models: Vec<Capacity>,
    fmax: Vec<f64>,
    lb: Vec<f64>,
    ub: Vec<f64>,
    dl: Vec<f64>,
    coefficients: Vec<f64>,
    hinv: Vec<f64>,
    zeros: Vec<f64>,
    scratch: Vec<f64>,
    /// Generalized forces of the last frame (length `nv`).
    pub torques: Vec<f64>,
    /// Force per unit activation of each muscle in the last frame (N).
    pub capacity: Vec<f64>,
    /// Muscle-tendon lengths of the last frame (m).
    pub lengths: Vec<f64>,
    qp: QpSolver,
}

impl StaticOptimizer {
    /// Prepares static optimization of `model`'s muscles.
    ///
    /// Errors: the paths of the model's muscles cannot be evaluated, or it has no muscles.
    pub fn new(model: &OsimModel, options: StaticOptimizationOptions) -> Result<StaticOptimizer> {
        let paths = PathSet::new(model)?;
        let (nm, nv) = (model.document.muscles.len(), model.nq());
        if nm == 0 {
            return Err(OsimError::Invalid("the model has no muscles".into()));
        }
        let mut models = Vec::with_capacity(nm);
        for m in &model.document.muscles {
            let t = Thelen2003 {
                max_isometric_force: m.max_isometric_force,
                optimal_fiber_length: m.optimal_fiber_length,
                tendon_slack_length: m.tendon_slack_length,
                pennation_angle_at_optimal: m.pennation_angle_at_optimal,
                max_contraction_velocity: m.max_contraction_velocity,
                fmax_tendon_strain: m.fmax_tendon_strain,
                fmax_muscle_strain: m.fmax_muscle_strain,
                kshape_active: m.kshape_active,
                kshape_passive: m.kshape_passive,
            };
            models.push(match (options.muscle_physiology, m.class) {
                (false, _) => Capacity::MaxIsometric,
                (true, MuscleClass::Thelen2003Deprecated) => Capacity::Thelen(t),
                (true, MuscleClass::Thelen2003) => Capacity::ThelenRigid(
                    t,
                    ThelenForceVelocity {
                        af: m.af,
                        flen: m.flen,
                        extrapolation_threshold: m.fv_extrapolation_threshold,
                    },
                    m.maximum_pennation_angle,
                ),
                (true, MuscleClass::Millard2012Equilibrium) => {
                    Capacity::Millard(Box::new(Millard2012::new(
                        m.max_isometric_force,
                        m.optimal_fiber_length,
                        m.tendon_slack_length,
                        m.pennation_angle_at_optimal,
                        m.max_contraction_velocity,
                        m.fiber_damping,
                    )))
                }
            });
        }
        let mut hinv = vec![0.0; nm * nm];
        for i in 0..nm {
            hinv[i * nm + i] = 0.5;
        }
        Ok(StaticOptimizer {
            paths,
            eval: PathEvaluator::default(),
            data: Data::new(&model.model),
            q_axes: vec![0.0; model.model.nv()],
            models,
            fmax: model
                .document
                .muscles
                .iter()
                .map(|m| m.max_isometric_force)
                .collect(),
            lb: model
                .document
                .muscles
                .iter()
                .map(|m| m.min_control)
                .collect(),
            ub: model
                .document
                .muscles
                .iter()
                .map(|m| m.max_control)
                .collect(),
            dl: vec![0.0; nv],
            coefficients: vec![0.0; nv * nm],
            hinv,
            zeros: vec![0.0; nm],
            scratch: vec![0.0; model.scratch_len()],
            torques: vec![0.0; nv],
            capacity: vec![0.0; nm],
            lengths: vec![0.0; nm],
            qp: QpSolver::new(nm, nv, 0),
        })
    }

    /// Static optimization at one state: writes the activations into `activations` (length
    /// = muscles) and returns the QP's status.
    pub fn solve_frame(
        &mut self,
        model: &OsimModel,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        activations: &mut [f64],
    ) -> Result<QpStatus> {
        let (nm, nv) = (self.fmax.len(), model.nq());
        model.forward_kinematics(&mut self.data, q, &mut self.q_axes)?;
        model.inverse_dynamics(
            &mut self.data,
            q,
            qd,
            qdd,
            &mut self.scratch,
            &mut self.torques,
        )?;
        for i in 0..nm {
            let l = self
                .eval
                .evaluate(model, &self.paths, i, &self.data, q, &mut self.dl);
            let speed: f64 = self.dl.iter().zip(qd).map(|(d, v)| d * v).sum();
            self.lengths[i] = l;
            self.capacity[i] = match &self.models[i] {
                Capacity::Thelen(t) => t.capacity(l, speed),
                Capacity::ThelenRigid(t, fv, max_pennation) => {
                    thelen_rigid_tendon_capacity(t, fv, *max_pennation, l, speed)
                }
                Capacity::Millard(m) => m.capacity(l, speed),
                Capacity::MaxIsometric => self.fmax[i],
            };
            for j in 0..nv {
                self.coefficients[j * nm + i] = -self.dl[j] * self.capacity[i];
            }
        }
        let status = self.qp.solve(
            &QpProblem {
                hessian: QpHessian::Inverse(&self.hinv),
                g: &self.zeros,
                a_eq: &self.coefficients,
                b_eq: &self.torques,
                a_ineq: &[],
                b_ineq: &[],
                lb: &self.lb,
                ub: &self.ub,
            },
            QpStart::Cold,
        );
        activations.copy_from_slice(&self.qp.x()[..nm]);
        Ok(status)
    }

    /// Generalized forces the activations produce, per DOF, at the last frame.
    pub fn produced(&self, activations: &[f64], out: &mut [f64]) {
        let nm = self.fmax.len();
        for (j, o) in out.iter_mut().enumerate() {
            *o = (0..nm)
                .map(|i| self.coefficients[j * nm + i] * activations[i])
                .sum();
        }
    }
}

/// Static optimization over the rows of `motion` between `t0` and `t1`.
pub fn static_optimization(
    model: &OsimModel,
    motion: &CoordinateMotion,
    t0: f64,
    t1: f64,
    options: StaticOptimizationOptions,
) -> Result<StaticOptimizationResult> {
    if !(t0 <= t1) {
        return Err(OsimError::Invalid(format!(
            "the time range {t0}..{t1} is not ordered"
        )));
    }
    let mut so = StaticOptimizer::new(model, options)?;
    let (nm, nv) = (model.document.muscles.len(), model.nq());
    if motion.nv != nv {
        return Err(OsimError::Invalid(format!(
            "the motion has {} coordinates, the model {nv}",
            motion.nv
        )));
    }
    let rows = motion.rows_between(t0, t1);
    let mut out = StaticOptimizationResult {
        muscles: model
            .document
            .muscles
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        coordinates: model.coordinates.clone(),
        times: Vec::with_capacity(rows.len()),
        activations: Vec::with_capacity(rows.len() * nm),
        forces: Vec::with_capacity(rows.len() * nm),
        torques: Vec::with_capacity(rows.len() * nv),
        residuals: Vec::with_capacity(rows.len() * nv),
        infeasible_rows: Vec::new(),
    };
    let mut a = vec![0.0; nm];
    let mut produced = vec![0.0; nv];
    for (k, r) in rows.enumerate() {
        let (q, qd, qdd) = motion.row(r);
        let status = so.solve_frame(model, q, qd, qdd, &mut a)?;
        if status != QpStatus::Optimal {
            out.infeasible_rows.push(k);
        }
        so.produced(&a, &mut produced);
        out.times.push(motion.times[r]);
        out.activations.extend_from_slice(&a);
        out.forces
            .extend(a.iter().zip(&so.capacity).map(|(a, c)| a * c));
        out.torques.extend_from_slice(&so.torques);
        out.residuals
            .extend(so.torques.iter().zip(&produced).map(|(t, p)| t - p));
    }
    Ok(out)
}

impl StaticOptimizationResult {
    /// The activations as OpenSim's `_StaticOptimization_activation.sto`.
    pub fn activation_storage(&self) -> Storage {
        Storage {
            name: "Static Optimization".into(),
            labels: self.muscles.clone(),
            times: self.times.clone(),
            values: self.activations.clone(),
            in_degrees: false,
        }
    }

    /// The forces as OpenSim's `_StaticOptimization_force.sto`.
    pub fn force_storage(&self) -> Storage {
        Storage {
            name: "Static Optimization".into(),
            labels: self.muscles.clone(),
            times: self.times.clone(),
            values: self.forces.clone(),
            in_degrees: false,
        }
    }

    /// The inverse-dynamics generalized forces as OpenSim's `_InverseDynamics.sto` labels
    /// them (`<coordinate>_moment`, `<coordinate>_force` for translations).
    pub fn torque_storage(&self, model: &OsimModel) -> Storage {
        Storage {
            name: "Inverse Dynamics".into(),
            labels: self
                .coordinates
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    if model.coordinate_rotational.get(k).copied().unwrap_or(true) {
                        format!("{c}_moment")
                    } else {
                        format!("{c}_force")
                    }
                })
                .collect(),
            times: self.times.clone(),
            values: self.torques.clone(),
            in_degrees: false,
        }
    }
}
