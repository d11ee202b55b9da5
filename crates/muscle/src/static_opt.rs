//! Static optimization: the muscle activations that produce given joint torques.
//!
//! The founding paper's equation (4): find `a_1..a_n` minimizing `J = sum a_i^2` subject to
//! `sum_i r_ij x_ij a_i Fmax_i = T_j` for every joint axis `j` and `0 <= a_i <= 1`, where `r` is
//! a moment arm, `x` the rotational component of the muscle's unit line of action and `Fmax`
//! the maximum isometric force. The problem is a small strictly convex QP, solved exactly by
//! the active-set QP of the nlp crate. When the torques exceed what the muscles can produce,
//! the closest torques are found instead (a weighted least-squares relaxation), and the
//! joints over capacity are reported with their residuals.

use nlp::qp::{QpHessian, QpProblem, QpSolver, QpStart, QpStatus};
use serde::Serialize;

/// Maximum muscle stress used for `Fmax = stress x PCSA` (Pa): 600 kPa, as in the founding
/// paper (after Berme et al. 1987).
pub const SPECIFIC_TENSION_PA: f64 = 600.0e3;

/// Torque coefficients of a set of muscles about a set of joint axes.
#[derive(Debug, Clone, PartialEq)]
pub struct ActivationProblem {
    /// Muscle names (length `n`).
    pub muscles: Vec<String>,
    /// Joint axis names (length `m`).
    pub axes: Vec<String>,
    /// `coefficients[j * n + i] = r_ij x_ij Fmax_i` (N·m per unit activation), row-major
    /// `m x n`: the torque muscle `i` produces about axis `j` when fully activated.
    pub coefficients: Vec<f64>,
}

/// How the solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ActivationStatus {
    /// The torques are met exactly with activations in [0, 1].
    Solved,
    /// Some torque exceeds what the muscles can produce; the closest torques were produced.
    OverCapacity,
    /// The input was malformed (lengths, NaN); nothing was solved.
    InvalidInput,
}

/// Activations, forces and torque residuals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActivationResult {
    /// Outcome.
    pub status: ActivationStatus,
    /// Activation of each muscle, in [0, 1].
    pub activations: Vec<f64>,
    /// Torque produced about each axis (N·m).
    pub produced_torques_nm: Vec<f64>,
    /// Required minus produced torque per axis (N·m); non-zero only when over capacity.
    pub residuals_nm: Vec<f64>,
    /// Axes whose torque could not be produced (|residual| > [`OVER_CAPACITY_TOL_NM`]).
    pub over_capacity_axes: Vec<String>,
    /// The objective `sum a_i^2`.
    pub sum_squared_activation: f64,
    /// Multiplier of each torque equation at the solution: the marginal increase of
    /// `sum a_i^2` per N·m of required torque (zero when over capacity).
    pub torque_multipliers: Vec<f64>,
}

impl ActivationProblem {
    /// Number of muscles.
    pub fn n(&self) -> usize {
        self.muscles.len()
    }

    /// Solves for the activations that produce `torques_nm` (length `m`). Allocates its
    /// workspace; for repeated solves use an [`ActivationSolver`].
    pub fn solve(&self, torques_nm: &[f64]) -> ActivationResult {
        let (n, m) = (self.muscles.len(), self.axes.len());
        let mut solver = ActivationSolver::new(n, m);
        let status = if self.coefficients.len() == n * m && torques_nm.len() == m {
            solver.solve(&self.coefficients, torques_nm)
        } else {
            ActivationStatus::InvalidInput
        };
        if status == ActivationStatus::InvalidInput {
            return ActivationResult {
                status,
                activations: vec![0.0; n],
                produced_torques_nm: vec![0.0; m],
                residuals_nm: torques_nm.to_vec(),
                over_capacity_axes: Vec::new(),
                sum_squared_activation: 0.0,
                torque_multipliers: vec![0.0; m],
            };
        }
        ActivationResult {
            status,
            activations: solver.activations.clone(),
            produced_torques_nm: solver.produced_torques_nm.clone(),
            residuals_nm: solver.residuals_nm.clone(),
            over_capacity_axes: (0..m)
                .filter(|&j| solver.is_over_capacity(j))
                .map(|j| self.axes[j].clone())
                .collect(),
            sum_squared_activation: solver.sum_squared_activation(),
            torque_multipliers: solver.torque_multipliers.clone(),
        }
    }
}

/// Residual (N·m) above which an axis counts as over capacity: 1 mN·m, far below any torque
/// that matters and far above the residual the relaxation leaves on axes within capacity
/// (about `lambda / w`, 1e-5 N·m or less).
pub const OVER_CAPACITY_TOL_NM: f64 = 1e-3;

/// Weight of the torque residuals in the over-capacity relaxation (see [`ActivationSolver`]).
const RELAXATION_WEIGHT: f64 = 1.0e8;

/// Static optimization for `n` muscles and `m` joint axes with every buffer allocated once:
/// [`ActivationSolver::solve`] allocates nothing, so it can run per posture or per frame.
///
/// Exact problem (founding paper eq. (4)): `min sum a_i^2` s.t. `C a = T`, `0 <= a <= 1`,
/// solved by a semismooth Newton method on its `m`-variable dual (see `dual_newton`; warm
/// started from the previous multipliers with [`ActivationSolver::set_warm_start`]), with
/// nlp's Goldfarb-Idnani active-set QP (`H = 2 I`, so `H^{-1}` is known) as the fallback
/// when that does not converge. When the QP is infeasible (torques beyond capacity), the closest torques are produced instead:
/// `min sum a_i^2 + w sum t_j^2` s.t. `C a + t = T`, `0 <= a <= 1`, `t` free, with `w = 1e8`,
/// which makes `C a` the least-squares closest achievable torques and `t` the residuals
/// (torques beyond ten times an axis's total capacity `sum_i |C_ji|` are clipped to it in this
/// relaxation).
#[derive(Debug, Clone)]
pub struct ActivationSolver {
    n: usize,
    m: usize,
    exact: QpSolver,
    relaxed: QpSolver,
    hinv: Vec<f64>,
    hinv_relaxed: Vec<f64>,
    a_relaxed: Vec<f64>,
    zeros: Vec<f64>,
    ones: Vec<f64>,
    lb_relaxed: Vec<f64>,
    ub_relaxed: Vec<f64>,
    clipped_nm: Vec<f64>,
    lambda: Vec<f64>,
    ct: Vec<f64>,
    y: Vec<f64>,
    y_trial: Vec<f64>,
    /// Whether each muscle's column of `C` has a nonzero coefficient.
    acts: Vec<bool>,
    z: Vec<f64>,
    grad: Vec<f64>,
    dir: Vec<f64>,
    jac: Vec<f64>,
    warm: bool,
    dual: bool,
    dual_iterations: usize,
    /// Activations of the last solve (length `n`, in [0, 1]).
    pub activations: Vec<f64>,
    /// Torques produced by them, `C a` (length `m`, N·m).
    pub produced_torques_nm: Vec<f64>,
    /// Required minus produced torques (length `m`, N·m; zero unless over capacity).
    pub residuals_nm: Vec<f64>,
    /// Multipliers of the torque equations (length `m`; zero when over capacity).
    pub torque_multipliers: Vec<f64>,
    status: ActivationStatus,
}

impl ActivationSolver {
    /// Allocates a solver for `n` muscles and `m` axes.
    pub fn new(n: usize, m: usize) -> ActivationSolver {
        let nn = n + m;
        let mut hinv = vec![0.0; n * n];
        let mut hinv_relaxed = vec![0.0; nn * nn];
        for i in 0..n {
            hinv[i * n + i] = 0.5;
            hinv_relaxed[i * nn + i] = 0.5;
        }
        for j in 0..m {
            hinv_relaxed[(n + j) * nn + n + j] = 0.5 / RELAXATION_WEIGHT;
        }
        let mut a_relaxed = vec![0.0; m * nn];
        for j in 0..m {
            a_relaxed[j * nn + n + j] = 1.0;
        }
        let mut lb_relaxed = vec![0.0; nn];
        let mut ub_relaxed = vec![1.0; nn];
        for j in 0..m {
            lb_relaxed[n + j] = f64::NEG_INFINITY;
            ub_relaxed[n + j] = f64::INFINITY;
        }
        ActivationSolver {
            n,
            m,
            exact: QpSolver::new(n, m, 0),
            relaxed: QpSolver::new(nn, m, 0),
            hinv,
            hinv_relaxed,
            a_relaxed,
            zeros: vec![0.0; nn],
            ones: vec![1.0; n],
            lb_relaxed,
            ub_relaxed,
            clipped_nm: vec![0.0; m],
            lambda: vec![0.0; m],
            ct: vec![0.0; n * m],
            y: vec![0.0; n],
            y_trial: vec![0.0; n],
            acts: vec![false; n],
            z: vec![0.0; n],
            grad: vec![0.0; m],
            dir: vec![0.0; m],
            jac: vec![0.0; m * m],
            warm: false,
            dual: true,
            dual_iterations: 0,
            activations: vec![0.0; n],
            produced_torques_nm: vec![0.0; m],
            residuals_nm: vec![0.0; m],
            torque_multipliers: vec![0.0; m],
            status: ActivationStatus::InvalidInput,
        }
    }

    /// Whether each solve starts from the active set of the previous one (for a sequence of
    /// nearby postures, e.g. the frames of a motion). Off by default.
    pub fn set_warm_start(&mut self, warm: bool) {
        self.warm = warm;
    }

    /// Whether the dual Newton method is tried first (the default); with `false` every solve
    /// goes to the active-set QP (to compare the two).
    pub fn set_dual_newton(&mut self, on: bool) {
        self.dual = on;
    }

    /// Status of the last solve.
    pub fn status(&self) -> ActivationStatus {
        self.status
    }

    /// Whether axis `j` was over capacity in the last solve.
    pub fn is_over_capacity(&self, j: usize) -> bool {
        self.status != ActivationStatus::InvalidInput
            && self.residuals_nm[j].abs() > OVER_CAPACITY_TOL_NM
    }

    /// `sum a_i^2` of the last solve.
    pub fn sum_squared_activation(&self) -> f64 {
        self.activations.iter().map(|a| a * a).sum()
    }

    /// Solves `min sum a^2` s.t. `C a = T`, `0 <= a <= 1` for `coefficients` (`C`, `m x n`
    /// row-major, N·m per unit activation) and `torques_nm` (`T`, length `m`). Never
    /// allocates, never panics, never returns NaN: malformed input (lengths, non-finite
    /// values) gives [`ActivationStatus::InvalidInput`] with zero activations.
    pub fn solve(&mut self, coefficients: &[f64], torques_nm: &[f64]) -> ActivationStatus {
        let (n, m) = (self.n, self.m);
        self.status = self.solve_inner(coefficients, torques_nm);
        if self.status == ActivationStatus::InvalidInput {
            self.activations.fill(0.0);
            self.produced_torques_nm.fill(0.0);
            self.torque_multipliers.fill(0.0);
            if torques_nm.len() == m {
                self.residuals_nm.copy_from_slice(torques_nm);
            } else {
                self.residuals_nm.fill(0.0);
            }
            return self.status;
        }
        for j in 0..m {
            let row = &coefficients[j * n..(j + 1) * n];
            let t: f64 = row.iter().zip(&self.activations).map(|(c, a)| c * a).sum();
            self.produced_torques_nm[j] = t;
            self.residuals_nm[j] = torques_nm[j] - t;
        }
        if (0..m).any(|j| self.is_over_capacity(j)) {
            self.status = ActivationStatus::OverCapacity;
        }
        self.status
    }

    /// Newton iterations of the last solve's dual method (0 when it fell back to the QP).
    pub fn dual_iterations(&self) -> usize {
        self.dual_iterations
    }

    /// Value of the dual function `g(lambda) = lambda.T + sum_i min_{a in [0,1]} (a^2 - a y_i)`
    /// from `lambda.T` and `y = C^T lambda`.
    fn dual_value(lambda_t: f64, y: &[f64]) -> f64 {
        let mut g = lambda_t;
        for &y in y {
            g += if y <= 0.0 {
                0.0
            } else if y < 2.0 {
                -0.25 * y * y
            } else {
                1.0 - y
            };
        }
        g
    }

    /// The specialised exact method: semismooth Newton on the dual of `min sum a^2` s.t.
    /// `C a = T`, `0 <= a <= 1`, whose variables are the `m` torque multipliers. At `lambda`
    /// the minimising activations are `a_i = clamp((C^T lambda)_i / 2, 0, 1)`, the dual
    /// gradient is `T - C a` and its generalised Hessian is `-C_F C_F^T / 2` over the free
    /// muscles `F`; the Newton step solves that `m x m` system (Cholesky, regularised by
    /// 1e-12 of its diagonal) and an Armijo search on the dual keeps the ascent global. The
    /// dual is piecewise quadratic, so once the free set settles one step is exact. Returns
    /// false (and the caller falls back to the active-set QP) when it has not converged in 60
    /// steps, which is what happens when the torques are beyond capacity (the dual is then
    /// unbounded above). Cost per step: about `2 n m + |F| m^2 / 2` multiply-adds.
    fn dual_newton(&mut self, c: &[f64], t: &[f64]) -> bool {
        let (n, m) = (self.n, self.m);
        let tol = 1e-11 * (1.0 + t.iter().fold(0.0f64, |a, v| a.max(v.abs())));
        self.dual_iterations = 0;
        // C^T (muscle-major) for contiguous access, and y = C^T lambda.
        for j in 0..m {
            for i in 0..n {
                self.ct[i * m + j] = c[j * n + i];
            }
        }
        // Muscles whose column is zero (no DOF of the problem moves them) add nothing to
        // the gradient or the Jacobian.
        for i in 0..n {
            self.acts[i] = self.ct[i * m..(i + 1) * m].iter().any(|&c| c != 0.0);
        }
        for i in 0..n {
            let col = &self.ct[i * m..(i + 1) * m];
            self.y[i] = col.iter().zip(&self.lambda).map(|(c, l)| c * l).sum();
        }
        for it in 0..60 {
            // Activations and the gradient T - C a.
            self.grad.copy_from_slice(t);
            for i in 0..n {
                let a = (0.5 * self.y[i]).clamp(0.0, 1.0);
                self.activations[i] = a;
                if !self.acts[i] {
                    continue;
                }
                let col = &self.ct[i * m..(i + 1) * m];
                for (g, c) in self.grad.iter_mut().zip(col) {
                    *g -= c * a;
                }
            }
            let gnorm = self.grad.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if gnorm <= tol {
                self.dual_iterations = it;
                self.torque_multipliers.copy_from_slice(&self.lambda);
                return true;
            }
            // The Jacobian C_F C_F^T / 2 (lower triangle), only when a step follows.
            self.jac.fill(0.0);
            for i in 0..n {
                if self.acts[i] && (0.0..2.0).contains(&self.y[i]) {
                    let col = &self.ct[i * m..(i + 1) * m];
                    for j in 0..m {
                        let cj = 0.5 * col[j];
                        let row = &mut self.jac[j * m..j * m + j + 1];
                        for (r, ck) in row.iter_mut().zip(col) {
                            *r += cj * ck;
                        }
                    }
                }
            }
            // Cholesky of the Jacobian, in place, with a small regularisation.
            let diag = (0..m).fold(0.0f64, |a, j| a.max(self.jac[j * m + j]));
            let mu = 1e-12 * diag + 1e-300;
            for j in 0..m {
                self.jac[j * m + j] += mu;
            }
            for j in 0..m {
                let mut d = self.jac[j * m + j];
                for k in 0..j {
                    d -= self.jac[j * m + k] * self.jac[j * m + k];
                }
                if d <= 0.0 || !d.is_finite() {
                    return false;
                }
                let d = d.sqrt();
                self.jac[j * m + j] = d;
                for r in j + 1..m {
                    let mut v = self.jac[r * m + j];
                    for k in 0..j {
                        v -= self.jac[r * m + k] * self.jac[j * m + k];
                    }
                    self.jac[r * m + j] = v / d;
                }
            }
            // Solve L L^T d = grad.
            for j in 0..m {
                let mut v = self.grad[j];
                for k in 0..j {
                    v -= self.jac[j * m + k] * self.dir[k];
                }
                self.dir[j] = v / self.jac[j * m + j];
            }
            for j in (0..m).rev() {
                let mut v = self.dir[j];
                for k in j + 1..m {
                    v -= self.jac[k * m + j] * self.dir[k];
                }
                self.dir[j] = v / self.jac[j * m + j];
            }
            // Armijo backtracking on the (concave) dual along lambda + alpha d, with
            // y + alpha z, z = C^T d.
            for i in 0..n {
                let col = &self.ct[i * m..(i + 1) * m];
                self.z[i] = col.iter().zip(&self.dir).map(|(c, d)| c * d).sum();
            }
            let slope: f64 = self.grad.iter().zip(&self.dir).map(|(g, d)| g * d).sum();
            let lt: f64 = self.lambda.iter().zip(t).map(|(l, t)| l * t).sum();
            let dt: f64 = self.dir.iter().zip(t).map(|(d, t)| d * t).sum();
            let g0 = Self::dual_value(lt, &self.y);
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                for i in 0..n {
                    self.y_trial[i] = self.y[i] + alpha * self.z[i];
                }
                if Self::dual_value(lt + alpha * dt, &self.y_trial) >= g0 + 1e-4 * alpha * slope {
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted || !self.y_trial.iter().all(|v| v.is_finite()) {
                return false;
            }
            for (l, d) in self.lambda.iter_mut().zip(&self.dir) {
                *l += alpha * d;
            }
            std::mem::swap(&mut self.y, &mut self.y_trial);
        }
        false
    }

    fn solve_inner(&mut self, coefficients: &[f64], torques_nm: &[f64]) -> ActivationStatus {
        let (n, m) = (self.n, self.m);
        if coefficients.len() != n * m
            || torques_nm.len() != m
            || n == 0
            || !coefficients.iter().chain(torques_nm).all(|v| v.is_finite())
        {
            return ActivationStatus::InvalidInput;
        }
        if !self.warm {
            self.lambda.fill(0.0);
        }
        if self.dual && self.dual_newton(coefficients, torques_nm) {
            return ActivationStatus::Solved;
        }
        self.lambda.fill(0.0);
        let start = QpStart::Cold;
        let status = self.exact.solve(
            &QpProblem {
                hessian: QpHessian::Inverse(&self.hinv),
                g: &self.zeros[..n],
                a_eq: coefficients,
                b_eq: torques_nm,
                a_ineq: &[],
                b_ineq: &[],
                lb: &self.zeros[..n],
                ub: &self.ones,
            },
            start,
        );
        if status == QpStatus::Optimal {
            // The QP's objective is 0.5 a^T (2 I) a = sum a^2, so its equality multipliers
            // are those of the paper's problem.
            self.torque_multipliers
                .copy_from_slice(self.exact.lambda_eq());
            for (a, x) in self.activations.iter_mut().zip(self.exact.x()) {
                *a = x.clamp(0.0, 1.0);
            }
            return ActivationStatus::Solved;
        }
        let nn = n + m;
        for j in 0..m {
            let row = &coefficients[j * n..(j + 1) * n];
            self.a_relaxed[j * nn..j * nn + n].copy_from_slice(row);
            // Torques far beyond an axis's capacity are clipped to ten times it (plus 1 N·m)
            // for the relaxation, which keeps its numbers moderate; the residuals are still
            // taken against the torques asked for.
            let capacity: f64 = row.iter().map(|c| c.abs()).sum::<f64>() * 10.0 + 1.0;
            self.clipped_nm[j] = torques_nm[j].clamp(-capacity, capacity);
        }
        let st = self.relaxed.solve(
            &QpProblem {
                hessian: QpHessian::Inverse(&self.hinv_relaxed),
                g: &self.zeros,
                a_eq: &self.a_relaxed,
                b_eq: &self.clipped_nm,
                a_ineq: &[],
                b_ineq: &[],
                lb: &self.lb_relaxed,
                ub: &self.ub_relaxed,
            },
            QpStart::Cold,
        );
        if st != QpStatus::Optimal {
            return ActivationStatus::InvalidInput;
        }
        self.torque_multipliers.fill(0.0);
        for (a, x) in self.activations.iter_mut().zip(self.relaxed.x()) {
            *a = x.clamp(0.0, 1.0);
        }
        ActivationStatus::OverCapacity
    }
}

/// The founding paper's worked example: ten elbow and forearm muscles (brachialis,
/// brachioradialis, biceps long and short heads, triceps lateral, long and medial heads,
/// pronator teres, supinator, anconeus) about the pronation axis of the wrist and the elbow
/// flexion axis, with the torque coefficients printed in the paper (its constraint equations
/// after equation (4), e.g. brachialis at the elbow 0.0662 m x 0.424 x 4.70 cm^2 x 600 kPa =
/// 14.149 N·m).
pub fn paper_example() -> ActivationProblem {
    let muscles = [
        "brachialis",
        "brachioradialis",
        "biceps_long",
        "biceps_short",
        "triceps_lateral",
        "triceps_long",
        "triceps_medial",
        "pronator_teres",
        "supinator",
        "anconeus",
    ];
    #[rustfmt::skip]
    let coefficients = vec![
        // wrist (pronation axis)
        0.0, 0.002, 1.281, 1.112, 0.0, 0.0, 0.0, -0.724, 0.025, 0.0,
        // elbow (flexion axis)
        14.149, 8.670, 4.833, 4.228, -2.640, -2.617, -2.636, 1.230, 4.012, 0.0112,
    ];
    ActivationProblem {
        muscles: muscles.iter().map(|s| (*s).to_owned()).collect(),
        axes: vec!["wrist".into(), "elbow".into()],
        coefficients,
    }
}

/// The torques of the paper's worked example: 1 N·m about the wrist, 10 N·m about the elbow.
pub const PAPER_EXAMPLE_TORQUES_NM: [f64; 2] = [1.0, 10.0];
