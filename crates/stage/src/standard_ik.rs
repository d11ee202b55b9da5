//! `standard_ik`: a standard damped-least-squares (Levenberg-Marquardt) inverse kinematics on
//! the skeleton's point Jacobians, with no joint ranges and no performance measures.
//!
//! It is the "standard IK" the app offers beside the optimization-based "advanced IK" of the
//! `optim` crate, for comparison as in the founding paper: it meets the targets but knows
//! nothing of joint ranges, comfort or collisions. One iteration:
//!
//! ```text
//! e  = stacked (target_k - p_k(q)), each clamped to max_step_m
//! J  = stacked point Jacobians d p_k / d q        (3m x n)
//! dq = J^T (J J^T + lambda^2 I)^-1 e              (scaled so |dq_i| <= max_joint_step)
//! q += dq
//! ```

use std::time::Instant;

use glam::DVec3;
use optim::posture::PointRef;
use skeleton::jacobian::point_jacobian;
use skeleton::kinematics::forward_kinematics;
use skeleton::{Data, Model};

use crate::error::StageError;

/// Options of [`StandardIk::solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Damping `lambda` (m): larger is steadier near singularities, slower to converge.
    pub damping: f64,
    /// Iterations per solve (one solve runs per frame while a target moves).
    pub max_iterations: usize,
    /// Converged when every point is within this distance of its target (m).
    pub tolerance_m: f64,
    /// Longest error step taken towards a target in one iteration (m).
    pub max_step_m: f64,
    /// Largest change of one joint in one iteration (rad or m).
    pub max_joint_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            damping: 0.04,
            max_iterations: 12,
            tolerance_m: 5e-4,
            max_step_m: 0.1,
            max_joint_step: 0.25,
        }
    }
}

/// A body point that should reach a world position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkTarget {
    /// The body point.
    pub point: PointRef,
    /// Target position (world, m).
    pub target: DVec3,
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkStatus {
    /// Every point is within the tolerance of its target.
    Converged,
    /// The iteration budget ran out first (the posture is the best one so far).
    MaxIterations,
    /// There were no targets; the posture is unchanged.
    NoTargets,
}

/// The outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    /// How it ended.
    pub status: IkStatus,
    /// Iterations taken.
    pub iterations: usize,
    /// Largest distance of a point from its target after the solve (m).
    pub max_residual_m: f64,
    /// Wall time of the solve (s).
    pub solve_secs: f64,
}

/// Buffers of the damped-least-squares solver, allocated once per model and target count.
#[derive(Debug, Clone, Default)]
pub struct StandardIk {
    columns: Vec<DVec3>,
    jac: Vec<f64>,
    normal: Vec<f64>,
    error: Vec<f64>,
    dual: Vec<f64>,
    step: Vec<f64>,
}

impl StandardIk {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        StandardIk {
            columns: vec![DVec3::ZERO; model.nv()],
            step: vec![0.0; model.nv()],
            ..Self::default()
        }
    }

    /// Moves `q` (length `nv`) so the target points approach their targets; leaves the
    /// forward kinematics of the final `q` in `data`. DOF marked in `frozen` (length `nv`, or
    /// empty for none) do not move.
    ///
    /// Errors: a wrong `q` length, a joint index out of range, a non-finite target.
    pub fn solve(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &mut [f64],
        targets: &[IkTarget],
        frozen: &[bool],
        options: &IkOptions,
    ) -> Result<IkReport, StageError> {
        let start = Instant::now();
        let n = model.nv();
        for t in targets {
            if t.point.joint >= n {
                return Err(StageError::InvalidTarget(format!(
                    "joint index {} out of range",
                    t.point.joint
                )));
            }
            if !t.target.is_finite() || !t.point.point_in_joint.is_finite() {
                return Err(StageError::InvalidTarget(
                    "the target position is not finite".to_owned(),
                ));
            }
        }
        forward_kinematics(model, data, q)?;
        if targets.is_empty() {
            return Ok(IkReport {
                status: IkStatus::NoTargets,
                iterations: 0,
                max_residual_m: 0.0,
                solve_secs: start.elapsed().as_secs_f64(),
            });
        }
        let m = 3 * targets.len();
        self.columns.resize(n, DVec3::ZERO);
        self.step.resize(n, 0.0);
        self.jac.resize(m * n, 0.0);
        self.normal.resize(m * m, 0.0);
        self.error.resize(m, 0.0);
        self.dual.resize(m, 0.0);
        let lambda2 = options.damping * options.damping;
        let mut iterations = 0;
        let mut status = IkStatus::MaxIterations;
        loop {
            // Errors and Jacobian rows at the current posture.
            let mut worst: f64 = 0.0;
            for (k, t) in targets.iter().enumerate() {
                let p = point_jacobian(
                    model,
                    data,
                    t.point.joint,
                    t.point.point_in_joint,
                    &mut self.columns,
                );
                let mut e = t.target - p;
                worst = worst.max(e.length());
                let len = e.length();
                if len > options.max_step_m {
                    e *= options.max_step_m / len;
                }
                for (r, ev) in [e.x, e.y, e.z].into_iter().enumerate() {
                    self.error[3 * k + r] = ev;
                    let row = &mut self.jac[(3 * k + r) * n..(3 * k + r + 1) * n];
                    for (j, (dst, col)) in row.iter_mut().zip(&self.columns).enumerate() {
                        *dst = if frozen.get(j).copied().unwrap_or(false) {
                            0.0
                        } else {
                            col[r]
                        };
                    }
                }
            }
            if worst <= options.tolerance_m {
                status = IkStatus::Converged;
                break;
            }
            if iterations >= options.max_iterations {
                break;
            }
            // A = J J^T + lambda^2 I (symmetric, positive definite for lambda > 0).
            for r in 0..m {
                let jr = &self.jac[r * n..(r + 1) * n];
                for c in 0..=r {
                    let jc = &self.jac[c * n..(c + 1) * n];
                    let v: f64 = jr.iter().zip(jc).map(|(a, b)| a * b).sum();
                    self.normal[r * m + c] = v;
                    self.normal[c * m + r] = v;
                }
                self.normal[r * m + r] += lambda2.max(1e-12);
            }
            self.dual.copy_from_slice(&self.error);
            if !cholesky_solve(&mut self.normal, m, &mut self.dual) {
                break;
            }
            // dq = J^T y, scaled to the joint step limit.
            self.step.iter_mut().for_each(|s| *s = 0.0);
            for r in 0..m {
                let y = self.dual[r];
                if y == 0.0 {
                    continue;
                }
                for (s, j) in self.step.iter_mut().zip(&self.jac[r * n..(r + 1) * n]) {
                    *s += j * y;
                }
            }
            let biggest = self.step.iter().fold(0.0f64, |a, s| a.max(s.abs()));
            let scale = if biggest > options.max_joint_step {
                options.max_joint_step / biggest
            } else {
                1.0
            };
            if !biggest.is_finite() {
                break;
            }
            for (qi, s) in q.iter_mut().zip(&self.step) {
                *qi += s * scale;
            }
            forward_kinematics(model, data, q)?;
            iterations += 1;
        }
        let max_residual_m = targets
            .iter()
            .map(|t| {
                let x =
                    data.world_from_joint[t.point.joint].transform_point3(t.point.point_in_joint);
                (x - t.target).length()
            })
            .fold(0.0, f64::max);
        Ok(IkReport {
            status,
            iterations,
            max_residual_m,
            solve_secs: start.elapsed().as_secs_f64(),
        })
    }
}

/// Solves `A x = b` in place for a symmetric positive definite `m x m` row-major `A`
/// (overwritten by its Cholesky factor); `b` becomes `x`. Returns false if `A` is not
/// positive definite.
fn cholesky_solve(a: &mut [f64], m: usize, b: &mut [f64]) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    // L y = b, then L^T x = y.
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * m + k] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k * m + i] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use skeleton::kinematics::body_point_in_world;
    use skeleton::sample_models::{human_p50m, planar_arm};

    #[test]
    fn cholesky_solves_a_small_system() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, 2, &mut b));
        assert!((4.0 * b[0] + 2.0 * b[1] - 2.0).abs() < 1e-12);
        assert!((2.0 * b[0] + 3.0 * b[1] - 1.0).abs() < 1e-12);
        let mut bad = vec![-1.0];
        assert!(!cholesky_solve(&mut bad, 1, &mut [1.0]));
    }

    #[test]
    fn planar_arm_reaches_a_reachable_target() {
        let model = planar_arm(3, 0.3, 1.0);
        let mut data = Data::new(&model);
        let mut q = vec![0.3, 0.4, 0.2];
        let target = DVec3::new(0.5, 0.0, 0.3);
        let mut ik = StandardIk::new(&model);
        let opts = IkOptions {
            max_iterations: 200,
            ..IkOptions::default()
        };
        let t = [IkTarget {
            point: PointRef::named(&model, "tip").unwrap(),
            target,
        }];
        let r = ik.solve(&model, &mut data, &mut q, &t, &[], &opts).unwrap();
        assert_eq!(r.status, IkStatus::Converged, "{r:?}");
        assert!(r.max_residual_m <= opts.tolerance_m);
    }

    #[test]
    fn unreachable_target_stays_finite_and_gets_closer() {
        let model = planar_arm(2, 0.3, 1.0);
        let mut data = Data::new(&model);
        let mut q = vec![0.2, 0.2];
        let t = [IkTarget {
            point: PointRef::named(&model, "tip").unwrap(),
            target: DVec3::new(3.0, 0.0, 0.0),
        }];
        let mut ik = StandardIk::new(&model);
        let r = ik
            .solve(&model, &mut data, &mut q, &t, &[], &IkOptions::default())
            .unwrap();
        assert_eq!(r.status, IkStatus::MaxIterations);
        assert!(q.iter().all(|v| v.is_finite()));
        assert!((r.max_residual_m - 2.4).abs() < 0.01, "{r:?}");
    }

    #[test]
    fn hand_moves_towards_a_target_with_feet_pinned() {
        let model = human_p50m();
        let mut data = Data::new(&model);
        let mut q = model.neutral.clone();
        forward_kinematics(&model, &mut data, &q).unwrap();
        let at = |name: &str| {
            let p = model.point_index(name).unwrap();
            (
                PointRef::named(&model, name).unwrap(),
                body_point_in_world(&model, &data, p),
            )
        };
        let (palm, start) = at("r_palm");
        let goal = start + DVec3::new(0.35, 0.0, 0.3);
        let mut targets: Vec<IkTarget> = ["r_heel", "l_heel"]
            .iter()
            .map(|n| {
                let (point, target) = at(n);
                IkTarget { point, target }
            })
            .collect();
        targets.push(IkTarget {
            point: palm,
            target: goal,
        });
        // Frozen fingers stay where they are.
        let frozen: Vec<bool> = (0..model.nv())
            .map(|i| optim::scene::dof_in_group(&model, i, "hands"))
            .collect();
        let mut ik = StandardIk::new(&model);
        let mut last = f64::MAX;
        for _ in 0..20 {
            let r = ik
                .solve(
                    &model,
                    &mut data,
                    &mut q,
                    &targets,
                    &frozen,
                    &IkOptions::default(),
                )
                .unwrap();
            assert!(r.max_residual_m <= last + 1e-9);
            last = r.max_residual_m;
        }
        assert!(last < 0.005, "residual {last}");
        for i in 0..model.nv() {
            if frozen[i] {
                assert_eq!(q[i], model.neutral[i], "{}", model.dof_names[i]);
            }
        }
    }

    #[test]
    fn bad_targets_are_errors() {
        let model = planar_arm(2, 0.3, 1.0);
        let mut data = Data::new(&model);
        let mut q = vec![0.0; 2];
        let mut ik = StandardIk::new(&model);
        let bad = [IkTarget {
            point: PointRef {
                joint: 7,
                point_in_joint: DVec3::ZERO,
            },
            target: DVec3::ZERO,
        }];
        let o = IkOptions::default();
        assert!(ik.solve(&model, &mut data, &mut q, &bad, &[], &o).is_err());
        let nan = [IkTarget {
            point: PointRef::named(&model, "tip").unwrap(),
            target: DVec3::NAN,
        }];
        assert!(ik.solve(&model, &mut data, &mut q, &nan, &[], &o).is_err());
        let r = ik
            .solve(&model, &mut data, &mut q, &[], &[], &IkOptions::default())
            .unwrap();
        assert_eq!(r.status, IkStatus::NoTargets);
    }
}
