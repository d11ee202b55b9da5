//! Sequential quadratic programming for small dense nonlinear programs.
//!
//! Solves
//!
//! ```text
//!   minimise    f(x)
//!   subject to  c_E(x)  = 0      (m_eq functions)
//!               c_I(x) >= 0      (m_ineq functions)
//!               lb <= x <= ub
//! ```
//!
//! with a line-search SQP method (Nocedal & Wright, *Numerical Optimization*, 2nd ed.,
//! Algorithm 18.3):
//!
//! - **Subproblem**: at `x_k` the QP `min 0.5 p^T B p + ∇f^T p` s.t. `J_E p = -c_E`,
//!   `J_I p >= -c_I`, `lb - x_k <= p <= ub - x_k` is solved by the dual active-set method of
//!   [`crate::qp`], warm-started from the previous working set and stopped at the time
//!   budget's deadline. Iterates always satisfy the bounds.
//! - **Hessian**: `B` approximates the Hessian of the Lagrangian by BFGS with Powell's damping
//!   (M. J. D. Powell, "A fast algorithm for nonlinearly constrained optimization
//!   calculations", *Numerical Analysis Dundee 1977*, LNM 630, 1978; N&W Procedure 18.2).
//!   The solver stores `B^{-1}` and updates it in inverse form, so the QP never factorises
//!   anything: an iteration costs `O(n^2)` plus the QP. The initial matrix is the problem's
//!   diagonal ([`NlpProblem::initial_hessian_diagonal`]) or the identity rescaled after the
//!   first step by `|y| / |s|` (a safer variant of N&W eq. 6.20 for non-convex
//!   Lagrangians), with a floor on its eigenvalues ([`SqpOptions::hessian_floor`]). `B s`,
//!   needed by the damping, comes for free from the QP's stationarity condition
//!   `B p = -∇f + A^T λ`. A problem that knows the diagonal curvature of part of its
//!   objective ([`NlpProblem::known_curvature`]) gets a structured matrix: the known part at
//!   the new point enters `B` before each update (`O(n^2)` per entry that changed), the update
//!   learns the rest.
//! - **Globalisation**: backtracking (Armijo) line search on the weighted l1 exact penalty
//!   `φ(x) = f(x) + Σ_i μ_i |c_E,i(x)| + Σ_j μ_j max(0, -c_I,j(x))`, one weight per
//!   constraint updated by Powell's rule `μ_i = max(m |λ_i|, (μ_i + m |λ_i|) / 2)` (as in
//!   SLSQP; `m = 1.1`), so that the weights follow the multipliers down as well as up, plus
//!   a second-order correction step against the Maratos effect (N&W §18.3), whose QP differs
//!   from the step's only in its constants and restarts from its factorisation
//!   ([`QpStart::Resolve`]). The weights are
//!   capped at [`SqpOptions::penalty_cap`] times `max(1, ‖∇f‖_∞)` while the step stays a
//!   descent direction of the capped merit (multipliers of a nearly dependent working set
//!   can be ten orders above the optimal ones). Trial points are
//!   evaluated with `want_derivatives = false`, and the derivatives only at the point taken,
//!   except the full step after a line search that took its full step: its derivatives come
//!   with its values, one evaluation when it is taken again. After a backtrack the full step
//!   is evaluated values first (a rejected full step's derivatives were a quarter of the
//!   derivative evaluations of the full-body motion). (A single weight that only grows, N&W
//!   eq. 18.36, kept an early overestimate from a poor first QP for the whole solve and made
//!   the line search reject nearly every full step on the 105-DOF posture benchmark.)
//! - **Elastic mode** (as in SNOPT: P. E. Gill, W. Murray, M. A. Saunders, *SIAM J. Optim.*
//!   12, 2002): when the linearised constraints are inconsistent (QP infeasible) or the line
//!   search cannot reduce an infeasibility, the solver switches to
//!   `min f(x) + ρ (Σ v + Σ w + Σ t)` s.t. `c_E(x) - v + w = 0`, `c_I(x) + t >= 0`,
//!   `v, w, t >= 0`, which is always feasible, each constraint's slacks costing
//!   `ρ w_i` with the problem's relative weights [`NlpProblem::elastic_weights`] (pins before
//!   dragged points). Its solution minimises the weighted l1 norm of the violations (for `ρ`
//!   large enough) and is reported as [`SqpStatus::Unreachable`] with the per-constraint
//!   residuals in [`SqpSolver::residual_eq`] / [`SqpSolver::residual_ineq`]. The slack block
//!   of the QP Hessian is a small proximal term `δ_i`, `δ_i = elastic_proximal * ρ w_i`,
//!   which keeps the QP strictly convex without biasing its fixed point. The first elastic
//!   QP's working set holds every slack at its lower bound beside the last working set, so
//!   that the dual method drops the few slacks that must grow instead of adding every other
//!   one. Each elastic QP carries only the slacks that can move: those above zero and those
//!   the last working set left free. The others are held at zero while their bound
//!   multipliers `ρ w_i - (A^T λ)_i` stay non-negative, which makes its solution the one over
//!   every slack (the KKT conditions of the convex QP hold); a held slack whose multiplier
//!   turns negative is freed and the QP solved again, and a QP that fails is solved over every
//!   slack ([`SqpOptions::elastic_slack_selection`]). Callers that relax infeasible problems
//!   their own way can turn elastic mode off ([`SqpOptions::elastic_mode`]).
//!
//! # Multiplier convention
//! The Lagrangian is `L = f - λ_E^T c_E - λ_I^T c_I - z_l^T (x - lb) - z_u^T (ub - x)` with
//! `λ_I, z_l, z_u >= 0`; at a KKT point `∇f = J_E^T λ_E + J_I^T λ_I + z_l - z_u`.
//!
//! # Progress and cancelling
//! [`SqpSolver::solve_with_progress`] calls a callback ([`ProgressFn`]) at the starting point
//! and after every accepted step with an [`IterationInfo`] (iteration, objective, violation,
//! step, KKT residual, elapsed time); returning [`ControlFlow::Break`] stops the solve with
//! [`SqpStatus::Cancelled`] and the best iterate. [`SqpSolver::solve`] is the same solve
//! without a callback (one branch per iteration: the per-frame IK pays nothing for it).
//!
//! # Allocation
//! [`SqpSolver::new`] allocates everything; [`SqpSolver::solve`] and
//! [`SqpSolver::solve_with_progress`] never allocate (as long as the problem's `eval` and
//! the callback do not).

use std::ops::ControlFlow;
use std::time::Instant;

use crate::linalg::{
    axpy, cholesky_in_place, dot, inverse_from_cholesky, matvec, matvec_t, norm_inf,
};
use crate::qp::{QpHessian, QpOptions, QpProblem, QpSolver, QpStart, QpStatus};

/// Margin of the l1 penalty weights over the multipliers' magnitudes.
const PENALTY_MARGIN: f64 = 1.1;

/// A smooth nonlinear program for [`SqpSolver`].
///
/// All matrices are dense **row-major**: the Jacobian of `c_E` is `m_eq x n` with
/// `∂c_E[i]/∂x[j]` at `jac_eq[i * n + j]`.
pub trait NlpProblem {
    /// Problem dimensions `(n, m_eq, m_ineq)`: variables, equality and inequality functions.
    fn dims(&self) -> (usize, usize, usize);

    /// Writes the variable bounds (length `n` each; use `f64::NEG_INFINITY` /
    /// `f64::INFINITY` for none). Called once per solve.
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]);

    /// Evaluates the problem at `x` (length `n`, always within the bounds).
    ///
    /// Always write `f`, `c_eq` (length `m_eq`) and `c_ineq` (length `m_ineq`, feasible when
    /// `>= 0`). When `want_derivatives` is true also write `grad` (length `n`), `jac_eq`
    /// (`m_eq x n` row-major) and `jac_ineq` (`m_ineq x n` row-major); these arrive zeroed,
    /// so a sparse Jacobian only needs its nonzeros. When it is false (line-search trial
    /// points) the derivative slices may be left untouched and should not be computed.
    ///
    /// Non-finite values are allowed (they make the solver backtrack, or stop with
    /// [`SqpStatus::NumericalFailure`] at the starting point); panicking is not.
    fn eval(
        &mut self,
        x: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    );

    /// Optionally supplies relative elastic weights (finite, positive) for the equality
    /// functions (`w_eq`, length `m_eq`) and the inequality functions (`w_ineq`, length
    /// `m_ineq`): in elastic mode a unit violation of constraint `i` costs `w_i ρ`, so when the
    /// constraints cannot all be met, those with larger weights are kept first (pins before
    /// dragged points). Return `false` (the default) for equal weights. Called once per solve.
    fn elastic_weights(&mut self, w_eq: &mut [f64], w_ineq: &mut [f64]) -> bool {
        let _ = (w_eq, w_ineq);
        false
    }

    /// Optionally supplies a positive diagonal `diag` (length `n`) as initial Hessian
    /// approximation of the Lagrangian at `x`, used whenever the quasi-Newton matrix is
    /// (re)initialised. Return `false` (the default) to use a scaled identity instead.
    fn initial_hessian_diagonal(&mut self, x: &[f64], diag: &mut [f64]) -> bool {
        let _ = (x, diag);
        false
    }

    /// Optionally supplies a full symmetric positive definite matrix `h` (`n x n`
    /// row-major, arriving zeroed) as initial Hessian approximation of the Lagrangian at
    /// `x`; when it does (returns `true` and `h` factorises), it is used instead of
    /// [`NlpProblem::initial_hessian_diagonal`]. Default `false`.
    fn initial_hessian(&mut self, x: &[f64], h: &mut [f64]) -> bool {
        let _ = (x, h);
        false
    }

    /// Optionally supplies the curvature of the part of the objective that is known exactly
    /// and is diagonal (separable terms such as a joint-range penalty): adds it at `x` to
    /// `diag` (length `n`, arriving zeroed; each entry finite and `>= 0`). When it does
    /// (returns `true`), the Hessian approximation is structured, `B_k = A_k + diag(d(x_k))`
    /// with a quasi-Newton matrix `A_k` that is never formed: before each update the change
    /// `d(x_{k+1}) - d(x_k)` is added to `B` (a rank-one correction of `B^{-1}` per entry that
    /// changed), then the damped BFGS update makes `B_{k+1} s = y` (the structured secant
    /// method of Dennis, Martínez & Tapia, JOTA 61, 1989, with the exact part at the new
    /// point). Curvature that appears within a step, such as a joint entering the wall of a
    /// limit penalty, is then in the next step's model in every direction, not only along the
    /// last step. Called once per iterate; returning `false` turns the structure off for the
    /// rest of the solve. Default `false`.
    fn known_curvature(&mut self, x: &[f64], diag: &mut [f64]) -> bool {
        let _ = (x, diag);
        false
    }
}

/// Why [`SqpSolver::solve`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SqpStatus {
    /// KKT residual `<= opt_tol` and constraint violation `<= feas_tol`.
    Converged,
    /// The constraints cannot be satisfied: the elastic problem converged to a point with
    /// violation `> feas_tol`, which is returned (the closest point in the l1 sense,
    /// weighted by [`NlpProblem::elastic_weights`]). With [`SqpOptions::elastic_mode`] off:
    /// the linearised constraints were inconsistent, and the best iterate is returned.
    Unreachable,
    /// [`SqpOptions::max_iterations`] reached; the best iterate is returned.
    MaxIterations,
    /// [`SqpOptions::time_budget_us`] exhausted; the best iterate is returned.
    TimeLimit,
    /// The progress callback of [`SqpSolver::solve_with_progress`] asked to stop (e.g. a
    /// cancel button); the best iterate is returned.
    Cancelled,
    /// The problem produced non-finite values at the starting point, or the line search or
    /// the QP failed even after resetting the Hessian; the best iterate is returned.
    NumericalFailure,
    /// Dimensions disagree with the solver, `x` contains NaN or infinities, or the bounds are
    /// NaN or crossed (`lb > ub`). `x` is left untouched.
    InvalidInput,
}

/// How much of the previous solve of the same [`SqpSolver`] to reuse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SqpStart {
    /// Fresh Hessian, zero multipliers, empty QP working set. Only `x` is used.
    Cold,
    /// Reuse the multipliers (they seed the merit penalty), the final QP working set and the
    /// mode (elastic if the last solve was [`SqpStatus::Unreachable`]); fresh Hessian.
    Warm,
    /// As [`SqpStart::Warm`] and also keep the quasi-Newton Hessian approximation.
    WarmWithHessian,
}

/// Changes of the known curvature ([`NlpProblem::known_curvature`]) smaller than this
/// fraction of `B`'s curvature along the variable (`|δ| (B^{-1})_ii`) are not applied: each
/// costs `O(n^2)`, and a joint far inside its range changes its wall's curvature by amounts
/// that do not move a step.
const SHIFT_NEGLIGIBLE: f64 = 1e-3;

/// Options of [`SqpSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpOptions {
    /// Maximum number of major (QP + line search) iterations. Default 200.
    pub max_iterations: usize,
    /// Tolerance on the KKT residual: the infinity norm of the gradient of the Lagrangian and
    /// of the complementarity products (absolute, in units of `f`). Default `1e-6`.
    pub opt_tol: f64,
    /// Tolerance on the constraint violation `max(|c_E|, max(0, -c_I))` (absolute, in units of
    /// the constraints). Default `1e-8`.
    pub feas_tol: f64,
    /// Wall-clock budget of one solve in microseconds (`None`: unlimited). When it runs out
    /// the best iterate found so far is returned with [`SqpStatus::TimeLimit`]. It is checked
    /// between evaluations and inside the QP solves (every
    /// [`crate::qp::DEADLINE_CHECK_EVERY`] active-set changes), so a solve overruns it by at
    /// most one evaluation or a few active-set changes. Default `None`.
    pub time_budget_us: Option<u64>,
    /// Elastic penalty `ρ` per unit of constraint violation, multiplied by
    /// `max(1, ‖∇f‖_∞)` at the point where elastic mode starts. The elastic solution is the
    /// l1-closest point where the violation grows linearly away from it (e.g. against bounds)
    /// once `ρ` exceeds the multipliers; where it grows only quadratically (a chain stretched
    /// towards an unreachable target: bending shortens the reach to second order) the point
    /// trades a violation excess of order `(‖∇f‖ / ρ)^2` for objective. Larger values are
    /// closer to the exact closest point but make the elastic Lagrangian, whose multipliers
    /// are `±ρ`, much stiffer for the quasi-Newton matrix: on the 110-joint chain of the
    /// `sqp` bench a warm unreachable frame costs about 0.4 ms at 10 and 15 ms at 1000.
    /// Default `10`.
    pub elastic_weight: f64,
    /// Proximal weight of the elastic slacks in the QP Hessian, relative to `ρ`. Default
    /// `1e-4`.
    pub elastic_proximal: f64,
    /// Enter elastic mode when the linearised constraints are inconsistent. When `false` the
    /// solve stops there instead, with [`SqpStatus::Unreachable`], the best iterate and
    /// `elastic == false` in the report: for callers that relax the problem their own way
    /// (e.g. `optim::ik::solve_posture` turns unreachable targets into distances to
    /// minimise). Default `true`.
    pub elastic_mode: bool,
    /// Most iterations a solve takes in elastic mode; then it stops with
    /// [`SqpStatus::Unreachable`] and the best iterate, as with [`SqpOptions::elastic_mode`]
    /// off (for callers that relax an unreachable problem their own way but let the solve pass
    /// through inconsistent linearisations on its way to a feasible point). Default
    /// `usize::MAX`.
    pub elastic_iterations: usize,
    /// Solve each elastic QP over the slacks that can move (those above zero and those the
    /// last working set left free) and hold the others at zero while their bound multipliers
    /// stay non-negative: the same solution as over every slack (the KKT conditions of the
    /// convex QP hold), from a QP with a fraction of the variables and working set. `false`
    /// solves over every slack. Default `true`.
    pub elastic_slack_selection: bool,
    /// Self-scaling of the damped BFGS update (Oren and Luenberger, *Management Sci.* 20,
    /// 1974): where `B` is more curved along the step than the problem (`s^T y < s^T B s`),
    /// `B` is scaled by `max(s^T y / s^T B s, 1/2)` before the update. For problems whose
    /// first matrix overestimates the curvature of a long valley (the grasp's scaled
    /// identity: full steps of a hundredth of a radian for a hundred iterations); not applied
    /// to a structured `B` ([`NlpProblem::known_curvature`]), whose known part is exact.
    /// Default `false`.
    pub self_scaling: bool,
    /// Armijo sufficient-decrease constant of the line search. Default `1e-4`.
    pub armijo: f64,
    /// Smallest step length tried by the line search before it is declared failed. Default
    /// `1e-10`.
    pub min_step: f64,
    /// Try a second-order correction when the full step is rejected. Default `true`.
    pub second_order_correction: bool,
    /// Lower bound on the eigenvalues of the BFGS matrix `B`, relative to the scale of the
    /// initial Hessian (its mean diagonal). Where the Lagrangian is not convex, Powell's
    /// damping keeps `B` positive definite but lets it lose curvature update after update;
    /// over many warm-started frames `B` would become nearly singular and the dual QP would
    /// lose its accuracy to cancellation. Each update keeps at least this curvature along its
    /// step, and `B` is reset to its initial matrix when a diagonal entry of `B^{-1}` exceeds
    /// `1 / (hessian_floor * scale)`. Default `1e-3`.
    pub hessian_floor: f64,
    /// Largest weight of the l1 merit function, relative to `max(1, ‖∇f‖_∞)` at the
    /// iterate. Powell's rule sets each weight from its constraint's multiplier; a nearly
    /// dependent working set gives multipliers many orders above the optimal ones, and
    /// weights that large let the line search trade any rise of `f` for a fall of the
    /// violation. The cap holds only while the step remains a descent direction of the
    /// capped merit (half the decrease the uncapped weights promise); otherwise the weights
    /// are Powell's. `f64::INFINITY` turns it off. Default `100`.
    pub penalty_cap: f64,
    /// Options of the QP subproblem solver.
    pub qp: QpOptions,
}

impl Default for SqpOptions {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            opt_tol: 1e-6,
            feas_tol: 1e-8,
            time_budget_us: None,
            elastic_weight: 10.0,
            elastic_proximal: 1e-4,
            elastic_mode: true,
            elastic_iterations: usize::MAX,
            elastic_slack_selection: true,
            self_scaling: false,
            armijo: 1e-4,
            min_step: 1e-10,
            second_order_correction: true,
            hessian_floor: 1e-3,
            penalty_cap: 100.0,
            qp: QpOptions::default(),
        }
    }
}

/// One iteration of a solve, as reported to the callback of
/// [`SqpSolver::solve_with_progress`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationInfo {
    /// Major iterations done: 0 at the starting point, then once per accepted step.
    pub iteration: usize,
    /// `f` at the current iterate.
    pub objective: f64,
    /// `max(|c_E|, max(0, -c_I))` at the current iterate.
    pub max_violation: f64,
    /// Infinity norm of the accepted step `x_k - x_{k-1}` (0 at the starting point).
    pub step: f64,
    /// KKT residual at the current iterate with the QP multipliers (`+inf` at the start).
    pub kkt_residual: f64,
    /// Whether the solver is in elastic mode.
    pub elastic: bool,
    /// Seconds since the start of the solve.
    pub elapsed_s: f64,
}

/// The progress callback of [`SqpSolver::solve_with_progress`]: called at the starting point
/// and after every accepted step; [`ControlFlow::Break`] stops the solve with
/// [`SqpStatus::Cancelled`].
pub type ProgressFn<'a> = dyn FnMut(&IterationInfo) -> ControlFlow<()> + 'a;

/// Summary of one [`SqpSolver::solve`]; vectors (multipliers, residuals) are read from the
/// solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Why the solve stopped.
    pub status: SqpStatus,
    /// Major iterations performed.
    pub iterations: usize,
    /// `f` at the returned point.
    pub objective: f64,
    /// `max(|c_E|, max(0, -c_I))` at the returned point (bounds always hold).
    pub max_violation: f64,
    /// KKT residual at the returned point with the returned multipliers (`+inf` when the
    /// returned point was never checked, e.g. a time limit right after a step).
    pub kkt_residual: f64,
    /// Wall-clock time of the solve in seconds.
    pub secs: f64,
    /// Total QP active-set iterations.
    pub qp_iterations: usize,
    /// Problem evaluations (with or without derivatives).
    pub evaluations: usize,
    /// Whether the solve ended in elastic mode.
    pub elastic: bool,
}

impl SolveReport {
    fn invalid() -> Self {
        Self {
            status: SqpStatus::InvalidInput,
            iterations: 0,
            objective: f64::INFINITY,
            max_violation: f64::INFINITY,
            kkt_residual: f64::INFINITY,
            secs: 0.0,
            qp_iterations: 0,
            evaluations: 0,
            elastic: false,
        }
    }
}

/// Values (and derivatives) of the problem at one point.
#[derive(Debug, Clone)]
struct Eval {
    f: f64,
    grad: Vec<f64>,
    ce: Vec<f64>,
    je: Vec<f64>,
    ci: Vec<f64>,
    ji: Vec<f64>,
}

impl Eval {
    fn new(n: usize, me: usize, mi: usize) -> Self {
        Self {
            f: 0.0,
            grad: vec![0.0; n],
            ce: vec![0.0; me],
            je: vec![0.0; me * n],
            ci: vec![0.0; mi],
            ji: vec![0.0; mi * n],
        }
    }

    fn values_finite(&self) -> bool {
        self.f.is_finite()
            && self.ce.iter().all(|v| v.is_finite())
            && self.ci.iter().all(|v| v.is_finite())
    }

    fn derivatives_finite(&self) -> bool {
        self.grad.iter().all(|v| v.is_finite())
            && self.je.iter().all(|v| v.is_finite())
            && self.ji.iter().all(|v| v.is_finite())
    }
}

enum LineSearch {
    Accepted,
    Failed,
    OutOfTime,
}

/// SQP solver with all its storage, built once per problem size and reused every frame.
///
/// ```
/// use nlp::sqp::{NlpProblem, SqpSolver, SqpStart, SqpStatus};
/// // min (x0 - 1)^2 + (x1 - 2)^2  s.t.  x0 + x1 = 1
/// struct P;
/// impl NlpProblem for P {
///     fn dims(&self) -> (usize, usize, usize) { (2, 1, 0) }
///     fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
///         lb.fill(f64::NEG_INFINITY);
///         ub.fill(f64::INFINITY);
///     }
///     fn eval(&mut self, x: &[f64], d: bool, f: &mut f64, g: &mut [f64], ce: &mut [f64],
///             je: &mut [f64], _ci: &mut [f64], _ji: &mut [f64]) {
///         *f = (x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2);
///         ce[0] = x[0] + x[1] - 1.0;
///         if d {
///             g[0] = 2.0 * (x[0] - 1.0);
///             g[1] = 2.0 * (x[1] - 2.0);
///             je.copy_from_slice(&[1.0, 1.0]);
///         }
///     }
/// }
/// let mut solver = SqpSolver::new(2, 1, 0);
/// let mut x = [0.0, 0.0];
/// let report = solver.solve(&mut P, &mut x, SqpStart::Cold);
/// assert_eq!(report.status, SqpStatus::Converged);
/// assert!((x[0] - 0.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6);
/// ```
#[derive(Debug, Clone)]
pub struct SqpSolver {
    /// Options used by every solve; may be changed between solves.
    pub options: SqpOptions,
    n: usize,
    me: usize,
    mi: usize,
    ns: usize,
    lb: Vec<f64>,
    ub: Vec<f64>,
    cur: Eval,
    trial: Eval,
    x: Vec<f64>,
    xt: Vec<f64>,
    sl: Vec<f64>,
    slt: Vec<f64>,
    /// `B^{-1}`, `n x n` row-major.
    hinv: Vec<f64>,
    /// The elastic QP's `H^{-1}`, `n_c x n_c` for its `n_c = n + sel.len()` variables.
    hinv_el: Vec<f64>,
    hess_fresh: bool,
    needs_scaling: bool,
    /// Mean diagonal of the initial Hessian (scale for `hessian_floor`).
    hess_scale: f64,
    hess_valid: bool,
    /// Whether `B = A + diag(kd)` is structured ([`NlpProblem::known_curvature`]); `kd` is
    /// the known curvature that `B` holds, `kd_new` the problem's at the next point.
    structured: bool,
    kd: Vec<f64>,
    kd_new: Vec<f64>,
    qp: QpSolver,
    /// The QP's gradient and step bounds over every variable of the mode (`nq`).
    qg: Vec<f64>,
    qbe: Vec<f64>,
    qbi: Vec<f64>,
    qlb: Vec<f64>,
    qub: Vec<f64>,
    /// The elastic QP that is solved: its rows (`m_eq x n_c`, `m_ineq x n_c`), gradient and
    /// bounds over the variables and the selected slacks `sel` (see
    /// [`solve_qp`](Self::solve_qp)); `pos[k]` is slack `k`'s column after `n`, or `NONE`.
    qae: Vec<f64>,
    qai: Vec<f64>,
    cg: Vec<f64>,
    clb: Vec<f64>,
    cub: Vec<f64>,
    sel: Vec<usize>,
    pos: Vec<usize>,
    slack_at_bound: Vec<bool>,
    /// The elastic QP's working set in its own numbering.
    cws: Vec<usize>,
    /// The QP's solution over every variable of the mode: the step, the bound multipliers
    /// and the working set (in the numbering of [`ConstraintRef`](crate::qp::ConstraintRef)).
    qx: Vec<f64>,
    qzl: Vec<f64>,
    qzu: Vec<f64>,
    qactive: Vec<usize>,
    p: Vec<f64>,
    psoc: Vec<f64>,
    bp: Vec<f64>,
    bp_soc: Vec<f64>,
    stat: Vec<f64>,
    // Current multipliers (returned) and QP estimates.
    lam_e: Vec<f64>,
    lam_i: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
    lhe: Vec<f64>,
    lhi: Vec<f64>,
    lhzl: Vec<f64>,
    lhzu: Vec<f64>,
    gl_old: Vec<f64>,
    y: Vec<f64>,
    svec: Vec<f64>,
    rvec: Vec<f64>,
    hr: Vec<f64>,
    diag: Vec<f64>,
    /// A full initial Hessian ([`NlpProblem::initial_hessian`]) and the workspace of its
    /// inverse (`n x n` each).
    hfull: Vec<f64>,
    hfull_work: Vec<f64>,
    tmp_e: Vec<f64>,
    tmp_i: Vec<f64>,
    best_x: Vec<f64>,
    best_ce: Vec<f64>,
    best_ci: Vec<f64>,
    best_f: f64,
    best_viol: f64,
    best_viol1: f64,
    best_kkt: f64,
    has_best: bool,
    best_is_current: bool,
    res_e: Vec<f64>,
    res_i: Vec<f64>,
    active: Vec<usize>,
    elastic: bool,
    rho: f64,
    /// Relative elastic weights of the constraints (equalities, then inequalities).
    elastic_w: Vec<f64>,
    /// `ρ w_i` per elastic variable (`v`, then `w`, then `t`).
    rho_s: Vec<f64>,
    /// Largest entry of `mu_w`.
    mu: f64,
    /// Per-constraint l1 penalty weights (equalities, then inequalities).
    mu_w: Vec<f64>,
    /// This iteration's weights by Powell's rule before the cap (the fallback from the capped
    /// ones).
    mu_powell: Vec<f64>,
    last_kkt: f64,
    last_unreachable: bool,
    evals: usize,
    /// Whether the last line search took its full step: the next one then evaluates the
    /// derivatives with the full step's values (one evaluation when it is taken again);
    /// otherwise values first and the derivatives only at the point it takes.
    full_step_taken: bool,
    qp_iters: usize,
    report: SolveReport,
    /// Start of the current solve (for the QP's deadline).
    t0: Instant,
}

/// Smallest factor of one self-scaling step ([`SqpOptions::self_scaling`]).
const SELF_SCALING_FLOOR: f64 = 0.5;

/// No column (a slack left out of the elastic QP).
const NONE: usize = usize::MAX;

/// The slack (`k`, the variable `n + k`) whose bound `id` is in the QP numbering with `m`
/// rows before the bounds, or `None` for a row or a bound of `x`.
#[inline]
fn slack_of_bound(id: usize, n: usize, m: usize) -> Option<usize> {
    if id < m {
        return None;
    }
    let var = (id - m) / 2;
    if var < n { None } else { Some(var - n) }
}

impl SqpSolver {
    /// Allocates a solver for problems of dimensions `(n, m_eq, m_ineq)` (see
    /// [`NlpProblem::dims`]). Memory is about `n^2 + 5 n_e^2` doubles with
    /// `n_e = n + 2 m_eq + m_ineq` (the elastic QP dimension), e.g. 130k doubles for `n = 110`,
    /// `m_eq = 12`, `m_ineq = 20` (about 1 MB).
    pub fn new(n: usize, m_eq: usize, m_ineq: usize) -> Self {
        Self::with_options(n, m_eq, m_ineq, SqpOptions::default())
    }

    /// As [`SqpSolver::new`] for the dimensions of `problem`.
    pub fn for_problem<P: NlpProblem + ?Sized>(problem: &P, options: SqpOptions) -> Self {
        let (n, me, mi) = problem.dims();
        Self::with_options(n, me, mi, options)
    }

    /// As [`SqpSolver::new`] with explicit options.
    pub fn with_options(n: usize, m_eq: usize, m_ineq: usize, options: SqpOptions) -> Self {
        let (me, mi) = (m_eq, m_ineq);
        let ns = 2 * me + mi;
        let nel = n + ns;
        let mut hinv = vec![0.0; n * n];
        for i in 0..n {
            hinv[i * n + i] = 1.0;
        }
        Self {
            options,
            n,
            me,
            mi,
            ns,
            lb: vec![0.0; n],
            ub: vec![0.0; n],
            cur: Eval::new(n, me, mi),
            trial: Eval::new(n, me, mi),
            x: vec![0.0; n],
            xt: vec![0.0; n],
            sl: vec![0.0; ns],
            slt: vec![0.0; ns],
            hinv,
            hinv_el: vec![0.0; nel * nel],
            hess_fresh: true,
            needs_scaling: true,
            hess_scale: 1.0,
            hess_valid: false,
            structured: false,
            kd: vec![0.0; n],
            kd_new: vec![0.0; n],
            qp: QpSolver::with_options(nel, me, mi, options.qp),
            qg: vec![0.0; nel],
            qbe: vec![0.0; me],
            qbi: vec![0.0; mi],
            qlb: vec![0.0; nel],
            qub: vec![0.0; nel],
            qae: vec![0.0; me * nel],
            qai: vec![0.0; mi * nel],
            cg: vec![0.0; nel],
            clb: vec![0.0; nel],
            cub: vec![0.0; nel],
            sel: Vec::with_capacity(ns),
            pos: vec![NONE; ns],
            slack_at_bound: vec![false; ns],
            cws: Vec::with_capacity(nel + me + mi),
            qx: vec![0.0; nel],
            qzl: vec![0.0; nel],
            qzu: vec![0.0; nel],
            qactive: Vec::with_capacity(nel + me + mi),
            p: vec![0.0; nel],
            psoc: vec![0.0; nel],
            bp: vec![0.0; n],
            bp_soc: vec![0.0; n],
            stat: vec![0.0; nel],
            lam_e: vec![0.0; me],
            lam_i: vec![0.0; mi],
            zl: vec![0.0; nel],
            zu: vec![0.0; nel],
            lhe: vec![0.0; me],
            lhi: vec![0.0; mi],
            lhzl: vec![0.0; nel],
            lhzu: vec![0.0; nel],
            gl_old: vec![0.0; n],
            y: vec![0.0; n],
            svec: vec![0.0; n],
            rvec: vec![0.0; n],
            hr: vec![0.0; n],
            diag: vec![0.0; n],
            hfull: vec![0.0; n * n],
            hfull_work: vec![0.0; n * n],
            tmp_e: vec![0.0; me],
            tmp_i: vec![0.0; mi],
            best_x: vec![0.0; n],
            best_ce: vec![0.0; me],
            best_ci: vec![0.0; mi],
            best_f: f64::INFINITY,
            best_viol: f64::INFINITY,
            best_viol1: f64::INFINITY,
            best_kkt: f64::INFINITY,
            has_best: false,
            best_is_current: false,
            res_e: vec![0.0; me],
            res_i: vec![0.0; mi],
            active: Vec::with_capacity(nel + me + mi),
            elastic: false,
            rho: 0.0,
            elastic_w: vec![1.0; me + mi],
            rho_s: vec![0.0; ns],
            mu: 0.0,
            mu_w: vec![0.0; me + mi],
            mu_powell: vec![0.0; me + mi],
            last_kkt: f64::INFINITY,
            last_unreachable: false,
            evals: 0,
            full_step_taken: true,
            qp_iters: 0,
            report: SolveReport::invalid(),
            t0: Instant::now(),
        }
    }

    /// Variables of the last QP solved: `n`, and in elastic mode the slacks it carried (see
    /// [`SqpOptions::elastic_slack_selection`]).
    pub fn last_qp_variables(&self) -> usize {
        if self.elastic {
            self.n + self.sel.len()
        } else {
            self.n
        }
    }

    /// Dimensions `(n, m_eq, m_ineq)` this solver was built for.
    pub fn dims(&self) -> (usize, usize, usize) {
        (self.n, self.me, self.mi)
    }

    /// Report of the last solve.
    pub fn report(&self) -> &SolveReport {
        &self.report
    }

    /// Multipliers of the equality constraints at the returned point (length `m_eq`).
    pub fn lambda_eq(&self) -> &[f64] {
        &self.lam_e
    }

    /// Multipliers of the inequality constraints (length `m_ineq`, `>= 0`).
    pub fn lambda_ineq(&self) -> &[f64] {
        &self.lam_i
    }

    /// Multipliers of the lower bounds (length `n`, `>= 0`).
    pub fn lambda_lower(&self) -> &[f64] {
        &self.zl[..self.n]
    }

    /// Multipliers of the upper bounds (length `n`, `>= 0`).
    pub fn lambda_upper(&self) -> &[f64] {
        &self.zu[..self.n]
    }

    /// Sets the multiplier estimates used by the next [`SqpStart::Warm`] solve.
    /// Slices of the wrong length are ignored.
    pub fn set_multipliers(&mut self, lambda_eq: &[f64], lambda_ineq: &[f64]) {
        if lambda_eq.len() == self.me && lambda_ineq.len() == self.mi {
            self.lam_e.copy_from_slice(lambda_eq);
            self.lam_i.copy_from_slice(lambda_ineq);
        }
    }

    /// Per-equality residuals `c_E(x)` at the returned point (length `m_eq`).
    pub fn residual_eq(&self) -> &[f64] {
        &self.res_e
    }

    /// Per-inequality residuals `min(0, c_I(x))` at the returned point (length `m_ineq`;
    /// zero where satisfied, negative by the amount of violation).
    pub fn residual_ineq(&self) -> &[f64] {
        &self.res_i
    }

    /// The current inverse Hessian approximation `B^{-1}` (`n x n` row-major).
    pub fn inverse_hessian(&self) -> &[f64] {
        &self.hinv
    }

    /// The QP working set of the last iteration (constraint identifiers of [`crate::qp`]).
    pub fn working_set(&self) -> &[usize] {
        &self.active
    }

    /// Solves `problem` starting from `x` (length `n`), which is overwritten by the returned
    /// point. Never panics and never allocates.
    pub fn solve<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &mut [f64],
        start: SqpStart,
    ) -> SolveReport {
        self.solve_observed(problem, x, start, None)
    }

    /// As [`SqpSolver::solve`], calling `progress` at the starting point and after every
    /// accepted step with an [`IterationInfo`]; when it returns [`ControlFlow::Break`] the
    /// solve stops at once with [`SqpStatus::Cancelled`] and the best iterate so far. The
    /// callback runs on the solver's thread (to report to another thread, send the
    /// `IterationInfo` over a channel: it is `Copy`). Never allocates.
    pub fn solve_with_progress<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &mut [f64],
        start: SqpStart,
        progress: &mut ProgressFn<'_>,
    ) -> SolveReport {
        self.solve_observed(problem, x, start, Some(progress))
    }

    fn solve_observed<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &mut [f64],
        start: SqpStart,
        progress: Option<&mut ProgressFn<'_>>,
    ) -> SolveReport {
        let t0 = Instant::now();
        self.t0 = t0;
        self.evals = 0;
        self.full_step_taken = true;
        self.qp_iters = 0;
        self.has_best = false;
        self.best_is_current = false;
        self.last_kkt = f64::INFINITY;
        let report = self.solve_inner(problem, x, start, t0, progress);
        self.report = report;
        report
    }

    fn invalid(&mut self, t0: Instant) -> SolveReport {
        SolveReport {
            secs: t0.elapsed().as_secs_f64(),
            ..SolveReport::invalid()
        }
    }

    fn solve_inner<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &mut [f64],
        start: SqpStart,
        t0: Instant,
        mut progress: Option<&mut ProgressFn<'_>>,
    ) -> SolveReport {
        let (n, me, mi) = (self.n, self.me, self.mi);
        if problem.dims() != (n, me, mi) || x.len() != n || !x.iter().all(|v| v.is_finite()) {
            return self.invalid(t0);
        }
        problem.bounds(&mut self.lb, &mut self.ub);
        for i in 0..n {
            let (l, u) = (self.lb[i], self.ub[i]);
            if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
                return self.invalid(t0);
            }
        }
        for i in 0..n {
            self.x[i] = x[i].clamp(self.lb[i], self.ub[i]);
        }
        {
            let (we, wi) = self.elastic_w.split_at_mut(me);
            if !problem.elastic_weights(we, wi)
                || !self.elastic_w.iter().all(|w| w.is_finite() && *w > 0.0)
            {
                self.elastic_w.fill(1.0);
            }
        }
        self.qp.options = self.options.qp;

        // Warm-start state.
        match start {
            SqpStart::Cold => {
                self.lam_e.fill(0.0);
                self.lam_i.fill(0.0);
                self.active.clear();
                self.elastic = false;
                self.hess_valid = false;
            }
            SqpStart::Warm => {
                self.elastic = self.last_unreachable;
                self.hess_valid = false;
            }
            SqpStart::WarmWithHessian => {
                self.elastic = self.last_unreachable;
            }
        }
        self.zl.fill(0.0);
        self.zu.fill(0.0);
        for (w, l) in self
            .mu_w
            .iter_mut()
            .zip(self.lam_e.iter().chain(&self.lam_i))
        {
            *w = if l.is_finite() { l.abs() } else { 0.0 };
        }
        self.mu = norm_inf(&self.mu_w);

        // First evaluation.
        self.xt.copy_from_slice(&self.x);
        if !self.evaluate(problem, true) {
            x.copy_from_slice(&self.x);
            self.res_e.fill(f64::INFINITY);
            self.res_i.fill(f64::NEG_INFINITY);
            self.last_unreachable = false;
            return SolveReport {
                status: SqpStatus::NumericalFailure,
                evaluations: self.evals,
                secs: t0.elapsed().as_secs_f64(),
                ..SolveReport::invalid()
            };
        }
        std::mem::swap(&mut self.cur, &mut self.trial);
        if self.hess_valid && self.structured {
            // B kept from the last solve: its known curvature moves to the new start's.
            if self.known_curvature_at_x(problem) {
                self.shift_known_curvature(false);
            } else {
                self.hess_valid = false;
            }
        }
        if !self.hess_valid {
            self.reset_hessian(problem);
        }
        if self.elastic {
            self.enter_elastic();
        }
        self.consider_best();
        if self.report_progress(&mut progress, 0, 0.0, t0).is_break() {
            return self.finish(SqpStatus::Cancelled, true, x, t0, 0);
        }

        let max_attempts = 3 * self.options.max_iterations + 10;
        let mut k = 0;
        let mut attempts = 0;
        let mut elastic_exits = 0;
        let mut elastic_k = 0;
        loop {
            attempts += 1;
            if k >= self.options.max_iterations || attempts > max_attempts {
                return self.finish(SqpStatus::MaxIterations, true, x, t0, k);
            }
            if self.elastic && elastic_k >= self.options.elastic_iterations {
                return self.finish(SqpStatus::Unreachable, true, x, t0, k);
            }
            if self.out_of_time(t0) {
                return self.finish(SqpStatus::TimeLimit, true, x, t0, k);
            }
            self.build_qp();
            let status = self.solve_qp(false);
            match status {
                QpStatus::Optimal => {}
                QpStatus::TimeLimit => return self.finish(SqpStatus::TimeLimit, true, x, t0, k),
                QpStatus::NotConvex | QpStatus::NumericalFailure => {
                    if !self.hess_fresh {
                        self.reset_hessian(problem);
                        continue;
                    }
                    return self.finish(SqpStatus::NumericalFailure, true, x, t0, k);
                }
                QpStatus::Infeasible | QpStatus::MaxIterations | QpStatus::InvalidInput => {
                    if !self.elastic {
                        if !self.options.elastic_mode {
                            return self.finish(SqpStatus::Unreachable, true, x, t0, k);
                        }
                        self.enter_elastic();
                        // The elastic Lagrangian has multipliers ±ρ: relearn its curvature.
                        self.reset_hessian(problem);
                        continue;
                    }
                    if !self.hess_fresh {
                        self.reset_hessian(problem);
                        continue;
                    }
                    return self.finish(SqpStatus::NumericalFailure, true, x, t0, k);
                }
            }
            let nq = self.nq();
            self.p[..nq].copy_from_slice(&self.qx[..nq]);
            self.lhe.copy_from_slice(self.qp.lambda_eq());
            self.lhi.copy_from_slice(self.qp.lambda_ineq());
            self.lhzl[..nq].copy_from_slice(&self.qzl[..nq]);
            self.lhzu[..nq].copy_from_slice(&self.qzu[..nq]);
            self.active.clear();
            self.active.extend_from_slice(&self.qactive);

            // Leave elastic mode once the linearised constraints are consistent again (all
            // elastic variables zero at the QP solution), as SNOPT does; a few times at most
            // so that the modes cannot alternate forever.
            if self.elastic && elastic_exits < 3 {
                let ns = self.ns;
                let tol = self.options.feas_tol;
                if (0..ns).all(|k| self.sl[k] + self.p[n + k] <= tol) {
                    self.elastic = false;
                    // The elastic phase inflates μ (its multipliers are ±ρ); start afresh.
                    self.mu = 0.0;
                    self.mu_w.fill(0.0);
                    // Curvature learnt with elastic multipliers (±ρ) would mislead the normal
                    // phase.
                    if !self.hess_fresh {
                        self.reset_hessian(problem);
                    }
                    elastic_exits += 1;
                    continue;
                }
            }

            // KKT test at the current point with the QP multipliers.
            let kkt = self.kkt_residual();
            let viol = self.model_violation_inf(false);
            self.last_kkt = kkt;
            if self.best_is_current {
                self.best_kkt = kkt;
            }
            // B p = -(gradient of the Lagrangian) from the QP stationarity condition.
            for i in 0..n {
                self.bp[i] = -self.stat[i];
            }
            if kkt <= self.options.opt_tol && viol <= self.options.feas_tol {
                self.accept_multipliers();
                let status = if self.elastic
                    && violation_inf(&self.cur.ce, &self.cur.ci) > self.options.feas_tol
                {
                    SqpStatus::Unreachable
                } else {
                    SqpStatus::Converged
                };
                return self.finish(status, false, x, t0, k);
            }

            // Penalty weights, one per constraint (Powell 1978, as in SLSQP):
            // μ_i = max(m |λ_i|, (μ_i + m |λ_i|) / 2) with a margin m = PENALTY_MARGIN. They
            // follow the multipliers down as well as up, so an early overestimate does not make
            // the merit reject every step with a second-order constraint error (the Maratos
            // effect) for the rest of the solve; μ_i >= |λ_i| makes the QP step a descent
            // direction, D φ <= -p^T B p, and the margin keeps that strict when the
            // multipliers sit at their elastic bound.
            //
            // They are capped at `penalty_cap * max(1, ‖∇f‖_∞)` as long as the step stays a
            // descent direction with at least half the decrease p^T B p that the uncapped
            // weights promise: a nearly dependent working set (the standing start of a posture
            // with both feet pinned) gives multipliers of 1e10, and weights that large made
            // the merit ignore the objective for dozens of iterations, which led the solve
            // into a worse local optimum.
            let cap = self.options.penalty_cap * norm_inf(&self.cur.grad).max(1.0);
            let mut capped = false;
            let lams = self.lhe.iter().chain(&self.lhi);
            for ((w, powell), l) in self.mu_w.iter_mut().zip(&mut self.mu_powell).zip(lams) {
                let l = PENALTY_MARGIN * l.abs();
                if l.is_finite() {
                    *powell = l.max(0.5 * (*w + l));
                    capped |= *powell > cap;
                    *w = powell.min(cap);
                } else {
                    *powell = *w;
                }
            }
            self.mu = norm_inf(&self.mu_w);
            let dir = dot(&self.qg[..nq], &self.p[..nq]);
            let mut ddir = dir - self.model_violation_weighted(false);
            if capped {
                let pbp = dot(&self.p[..n], &self.bp[..n]);
                // Also when either is NaN.
                let descent = ddir <= -0.5 * pbp;
                if !descent {
                    self.mu_w.copy_from_slice(&self.mu_powell);
                    self.mu = norm_inf(&self.mu_w);
                    ddir = dir - self.model_violation_weighted(false);
                }
            }

            // Gradient of the Lagrangian at x_k with the new multipliers (bounds cancel).
            self.lagrangian_gradient_cur();

            match self.line_search(problem, ddir, t0) {
                LineSearch::Accepted => {}
                LineSearch::OutOfTime => return self.finish(SqpStatus::TimeLimit, true, x, t0, k),
                LineSearch::Failed => {
                    if !self.hess_fresh {
                        self.reset_hessian(problem);
                        continue;
                    }
                    if !self.elastic && viol > self.options.feas_tol {
                        if !self.options.elastic_mode {
                            return self.finish(SqpStatus::Unreachable, true, x, t0, k);
                        }
                        self.enter_elastic();
                        // The elastic Lagrangian has multipliers ±ρ: relearn its curvature.
                        self.reset_hessian(problem);
                        continue;
                    }
                    return self.finish(SqpStatus::NumericalFailure, true, x, t0, k);
                }
            }
            self.accept_multipliers();
            k += 1;
            if self.elastic {
                elastic_k += 1;
            }
            // KKT test at the new point with the QP multipliers (N&W: λ_{k+1} = λ̂), which
            // saves the QP solve that would otherwise only confirm convergence.
            let kkt = self.kkt_residual();
            self.last_kkt = kkt;
            self.consider_best();
            if self.best_is_current {
                self.best_kkt = kkt;
            }
            if progress.is_some() {
                let step = norm_inf(&self.svec[..n]);
                if self.report_progress(&mut progress, k, step, t0).is_break() {
                    return self.finish(SqpStatus::Cancelled, true, x, t0, k);
                }
            }
            if kkt <= self.options.opt_tol
                && self.model_violation_inf(false) <= self.options.feas_tol
            {
                let status = if self.elastic
                    && violation_inf(&self.cur.ce, &self.cur.ci) > self.options.feas_tol
                {
                    SqpStatus::Unreachable
                } else {
                    SqpStatus::Converged
                };
                return self.finish(status, false, x, t0, k);
            }
            self.bfgs_update(problem);
        }
    }

    /// Calls the progress callback, if any, at the current iterate.
    fn report_progress(
        &self,
        progress: &mut Option<&mut ProgressFn<'_>>,
        iteration: usize,
        step: f64,
        t0: Instant,
    ) -> ControlFlow<()> {
        match progress {
            Some(f) => f(&IterationInfo {
                iteration,
                objective: self.cur.f,
                max_violation: violation_inf(&self.cur.ce, &self.cur.ci),
                step,
                kkt_residual: if iteration == 0 {
                    f64::INFINITY
                } else {
                    self.last_kkt
                },
                elastic: self.elastic,
                elapsed_s: t0.elapsed().as_secs_f64(),
            }),
            None => ControlFlow::Continue(()),
        }
    }

    /// QP dimension in the current mode.
    #[inline]
    fn nq(&self) -> usize {
        if self.elastic {
            self.n + self.ns
        } else {
            self.n
        }
    }

    fn out_of_time(&self, t0: Instant) -> bool {
        match self.options.time_budget_us {
            Some(us) => t0.elapsed().as_micros() >= u128::from(us),
            None => false,
        }
    }

    /// Evaluates the problem at `self.xt` into `self.trial`. Returns whether everything
    /// requested is finite.
    fn evaluate<P: NlpProblem + ?Sized>(&mut self, problem: &mut P, derivatives: bool) -> bool {
        self.evals += 1;
        let t = &mut self.trial;
        if derivatives {
            t.grad.fill(0.0);
            t.je.fill(0.0);
            t.ji.fill(0.0);
        }
        t.f = f64::NAN;
        problem.eval(
            &self.xt,
            derivatives,
            &mut t.f,
            &mut t.grad,
            &mut t.ce,
            &mut t.je,
            &mut t.ci,
            &mut t.ji,
        );
        t.values_finite() && (!derivatives || t.derivatives_finite())
    }

    fn reset_hessian<P: NlpProblem + ?Sized>(&mut self, problem: &mut P) {
        let n = self.n;
        self.hfull.fill(0.0);
        if problem.initial_hessian(&self.x, &mut self.hfull) && n > 0 {
            let scale = (0..n).map(|i| self.hfull[i * n + i]).sum::<f64>();
            if cholesky_in_place(&mut self.hfull, n) && positive_finite(scale) {
                inverse_from_cholesky(&self.hfull, n, &mut self.hfull_work, &mut self.hinv);
                let max_inv = (0..n).map(|i| self.hinv[i * n + i]).fold(0.0f64, f64::max);
                if self.hinv.iter().all(|v| v.is_finite()) && positive_finite(max_inv) {
                    // The scale of the restart test and the curvature floor: the smallest
                    // curvature the matrix shows along a variable (a full matrix may be far
                    // less curved along some combination than its diagonal says).
                    self.hess_scale = 1.0 / max_inv;
                    self.needs_scaling = false;
                    self.structured = false;
                    self.hess_fresh = true;
                    self.hess_valid = true;
                    return;
                }
            }
        }
        self.hinv.fill(0.0);
        let mut ok = problem.initial_hessian_diagonal(&self.x, &mut self.diag)
            && self.diag.iter().all(|d| d.is_finite() && *d > 0.0);
        // Structured (without an initial diagonal, the known curvature is the first matrix).
        self.structured = self.known_curvature_at_x(problem);
        if self.structured && !ok {
            let mean = self.kd_new.iter().sum::<f64>() / n.max(1) as f64;
            if positive_finite(mean) {
                self.diag.copy_from_slice(&self.kd_new);
                ok = true;
            } else {
                self.structured = false;
            }
        }
        self.hess_scale = if ok && n > 0 {
            self.diag.iter().sum::<f64>() / n as f64
        } else {
            1.0
        };
        if self.structured {
            // The first matrix is the initial diagonal, which holds the known curvature up
            // to its own value: the rest (a joint that starts inside the wall of a limit
            // penalty) enters with the first update. With the whole known curvature in the
            // first matrix the first steps were short and held such joints in their walls:
            // 12 of 500 random postures ended in worse optima than IPOPT's instead of 6.
            for i in 0..n {
                self.kd[i] = self.kd_new[i].min(self.diag[i]);
            }
        }
        for i in 0..n {
            self.hinv[i * n + i] = if ok { 1.0 / self.diag[i] } else { 1.0 };
        }
        self.needs_scaling = !ok;
        self.hess_fresh = true;
        self.hess_valid = true;
    }

    /// The problem's known curvature at `x` into `kd_new`; whether it supplied it (finite,
    /// `>= 0`).
    fn known_curvature_at_x<P: NlpProblem + ?Sized>(&mut self, problem: &mut P) -> bool {
        self.kd_new.fill(0.0);
        problem.known_curvature(&self.x, &mut self.kd_new)
            && self.kd_new.iter().all(|d| d.is_finite() && *d >= 0.0)
    }

    /// Moves the known curvature that `B` holds from `kd` to `kd_new`: for each entry that
    /// changed, `B += δ e_i e_i^T`, i.e. `B^{-1} -= δ (B^{-1} e_i)(B^{-1} e_i)^T / (1 + δ
    /// B^{-1}_ii)` (Sherman-Morrison), `O(n^2)` each. An entry with `|δ| B^{-1}_ii` at most
    /// [`SHIFT_NEGLIGIBLE`] is left (`kd` keeps what `B` holds), and a decrease is limited so
    /// that `1 / B^{-1}_ii` (the curvature along `e_i` with the other variables free) falls at
    /// most tenfold. With `update_bs`, adds `δ_i s_i` to `bp` (which becomes `B s` for the new
    /// matrix).
    fn shift_known_curvature(&mut self, update_bs: bool) {
        let n = self.n;
        for i in 0..n {
            let mut delta = self.kd_new[i] - self.kd[i];
            if delta == 0.0 {
                continue;
            }
            let hii = self.hinv[i * n + i];
            if !positive_finite(hii) || (delta * hii).abs() <= SHIFT_NEGLIGIBLE {
                continue;
            }
            // 1 + δ h_ii >= 0.1: 1 / h_ii falls at most tenfold.
            if 1.0 + delta * hii < 0.1 {
                delta = -0.9 / hii;
            }
            let c = delta / (1.0 + delta * hii);
            self.hr[..n].copy_from_slice(&self.hinv[i * n..i * n + n]);
            let h = &self.hr[..n];
            for (row, &hk) in self.hinv.chunks_exact_mut(n).zip(h) {
                let a = c * hk;
                if a != 0.0 {
                    axpy(-a, h, row);
                }
            }
            self.kd[i] += delta;
            if update_bs {
                self.bp[i] += delta * self.svec[i];
            }
        }
    }

    fn enter_elastic(&mut self) {
        let (me, mi) = (self.me, self.mi);
        self.elastic = true;
        let gscale = norm_inf(&self.cur.grad);
        self.rho = self.options.elastic_weight.abs().max(f64::MIN_POSITIVE) * gscale.max(1.0);
        if !self.rho.is_finite() {
            self.rho = 1e3;
        }
        for j in 0..me {
            let r = self.rho * self.elastic_w[j];
            self.rho_s[j] = r;
            self.rho_s[me + j] = r;
        }
        for j in 0..mi {
            self.rho_s[2 * me + j] = self.rho * self.elastic_w[me + j];
        }
        // The elastic multipliers are bounded by ρ w_i, so larger penalty weights only make
        // the merit stiffer (they are left over from nearly inconsistent QPs).
        for j in 0..me + mi {
            let cap = PENALTY_MARGIN * self.rho * self.elastic_w[j];
            self.mu_w[j] = self.mu_w[j].min(cap);
        }
        self.mu = norm_inf(&self.mu_w);
        for j in 0..me {
            let c = self.cur.ce[j];
            self.sl[j] = c.max(0.0);
            self.sl[me + j] = (-c).max(0.0);
        }
        for j in 0..mi {
            self.sl[2 * me + j] = (-self.cur.ci[j]).max(0.0);
        }
        // The elastic QP's working set starts with every slack at its lower bound (zero after
        // the step) beside the last working set: at the elastic solution nearly all slacks
        // are zero, and the dual method only drops those that must grow instead of adding
        // each of them (273 QP iterations for the first elastic QP of a 55-DOF posture).
        let (n, ns) = (self.n, self.ns);
        for k in 0..ns {
            let id = me + mi + 2 * (n + k);
            if !self.active.contains(&id) {
                self.active.push(id);
            }
        }
    }

    /// Fills the QP data for the current point and mode.
    fn build_qp(&mut self) {
        let (n, me, mi, ns) = (self.n, self.me, self.mi, self.ns);
        self.qg[..n].copy_from_slice(&self.cur.grad);
        for i in 0..n {
            self.qlb[i] = self.lb[i] - self.x[i];
            self.qub[i] = self.ub[i] - self.x[i];
            // -inf - x and inf - x stay infinite; guard against x at a finite bound.
            if self.qlb[i] > 0.0 {
                self.qlb[i] = 0.0;
            }
            if self.qub[i] < 0.0 {
                self.qub[i] = 0.0;
            }
        }
        if !self.elastic {
            for j in 0..me {
                self.qbe[j] = -self.cur.ce[j];
            }
            for j in 0..mi {
                self.qbi[j] = -self.cur.ci[j];
            }
            return;
        }
        let nel = n + ns;
        self.qg[n..nel].copy_from_slice(&self.rho_s);
        for k in 0..ns {
            self.qlb[n + k] = -self.sl[k];
            self.qub[n + k] = f64::INFINITY;
        }
        for j in 0..me {
            self.qbe[j] = -(self.cur.ce[j] - self.sl[j] + self.sl[me + j]);
        }
        for j in 0..mi {
            self.qbi[j] = -(self.cur.ci[j] + self.sl[2 * me + j]);
        }
        // The rows and H^{-1} are built for the slacks solve_qp selects.
    }

    /// Chooses the slacks of the elastic QP: those above zero now, and those the last
    /// working set did not hold at their lower bound.
    fn select_slacks(&mut self) {
        let (n, me, mi, ns) = (self.n, self.me, self.mi, self.ns);
        self.slack_at_bound.fill(false);
        for &id in &self.active {
            if let Some(k) = slack_of_bound(id, n, me + mi)
                && k < ns
                && (id - (me + mi)) % 2 == 0
            {
                self.slack_at_bound[k] = true;
            }
        }
        self.sel.clear();
        for k in 0..ns {
            if self.sl[k] > 0.0 || !self.slack_at_bound[k] {
                self.pos[k] = self.sel.len();
                self.sel.push(k);
            } else {
                self.pos[k] = NONE;
            }
        }
    }

    /// Selects every slack (the full elastic QP).
    fn select_all_slacks(&mut self) {
        self.sel.clear();
        for k in 0..self.ns {
            self.pos[k] = k;
            self.sel.push(k);
        }
    }

    /// The elastic QP's rows, gradient, bounds and `H^{-1}` over `x` and the selected slacks.
    fn build_compact(&mut self) {
        let (n, me, mi) = (self.n, self.me, self.mi);
        let nc = n + self.sel.len();
        self.cg[..n].copy_from_slice(&self.qg[..n]);
        self.clb[..n].copy_from_slice(&self.qlb[..n]);
        self.cub[..n].copy_from_slice(&self.qub[..n]);
        for (j, &k) in self.sel.iter().enumerate() {
            self.cg[n + j] = self.qg[n + k];
            self.clb[n + j] = self.qlb[n + k];
            self.cub[n + j] = self.qub[n + k];
        }
        for r in 0..me {
            let row = &mut self.qae[r * nc..(r + 1) * nc];
            row[..n].copy_from_slice(&self.cur.je[r * n..(r + 1) * n]);
            row[n..].fill(0.0);
        }
        for r in 0..mi {
            let row = &mut self.qai[r * nc..(r + 1) * nc];
            row[..n].copy_from_slice(&self.cur.ji[r * n..(r + 1) * n]);
            row[n..].fill(0.0);
        }
        for (j, &k) in self.sel.iter().enumerate() {
            // v_k enters equality k with -1, w_k equality k - m_eq with +1, t_k inequality
            // k - 2 m_eq with +1.
            if k < me {
                self.qae[k * nc + n + j] = -1.0;
            } else if k < 2 * me {
                self.qae[(k - me) * nc + n + j] = 1.0;
            } else {
                self.qai[(k - 2 * me) * nc + n + j] = 1.0;
            }
        }
        let h = &mut self.hinv_el[..nc * nc];
        h.fill(0.0);
        for i in 0..n {
            h[i * nc..i * nc + n].copy_from_slice(&self.hinv[i * n..(i + 1) * n]);
        }
        for (j, &k) in self.sel.iter().enumerate() {
            let delta = (self.options.elastic_proximal.abs() * self.rho_s[k]).max(1e-12);
            h[(n + j) * nc + n + j] = 1.0 / delta;
        }
    }

    /// `cws` = the working set `src` (full numbering) in the elastic QP's numbering, without
    /// the bounds of slacks left out.
    fn map_working_set(cws: &mut Vec<usize>, src: &[usize], pos: &[usize], n: usize, m: usize) {
        cws.clear();
        for &id in src {
            match slack_of_bound(id, n, m) {
                None => cws.push(id),
                Some(k) => {
                    if k < pos.len() && pos[k] != NONE {
                        cws.push(m + 2 * (n + pos[k]) + (id - m) % 2);
                    }
                }
            }
        }
    }

    /// Solves the QP built by [`build_qp`](Self::build_qp) (with `qbe`/`qbi` possibly
    /// replaced for a second-order correction), warm-started from the working set.
    /// Solves the QP of the current point and mode from the working set `active` or, with
    /// `resolve`, from the last QP solve's factorisation ([`QpStart::Resolve`]: only the
    /// constants `qbe`, `qbi` changed since).
    fn solve_qp(&mut self, resolve: bool) -> QpStatus {
        let (n, me, mi) = (self.n, self.me, self.mi);
        let deadline = self
            .options
            .time_budget_us
            .and_then(|us| self.t0.checked_add(std::time::Duration::from_micros(us)));
        if !self.elastic {
            let qp = QpProblem {
                hessian: QpHessian::Inverse(&self.hinv[..n * n]),
                g: &self.qg[..n],
                a_eq: &self.cur.je,
                b_eq: &self.qbe,
                a_ineq: &self.cur.ji,
                b_ineq: &self.qbi,
                lb: &self.qlb[..n],
                ub: &self.qub[..n],
            };
            let start = if resolve {
                QpStart::Resolve
            } else {
                QpStart::WorkingSet(&self.active)
            };
            let status = self.qp.solve_with_deadline(&qp, start, deadline);
            self.qp_iters += self.qp.iterations();
            if status == QpStatus::Optimal {
                self.qx[..n].copy_from_slice(self.qp.x());
                self.qzl[..n].copy_from_slice(self.qp.lambda_lower());
                self.qzu[..n].copy_from_slice(self.qp.lambda_upper());
                self.qactive.clear();
                self.qactive.extend_from_slice(self.qp.active_set());
            }
            return status;
        }
        // The elastic QP over every slack has the solution of the QP over the slacks that
        // are above zero or were free in the last working set, with the others held at zero,
        // when each held slack's bound multiplier is not negative (the KKT conditions of the
        // convex QP then hold with it at its bound). Held slacks with a negative multiplier
        // are freed and the QP solved again; a failed QP is solved over every slack.
        let m = me + mi;
        let mut resolve = resolve;
        if !resolve {
            if self.options.elastic_slack_selection {
                self.select_slacks();
            } else {
                self.select_all_slacks();
            }
            Self::map_working_set(&mut self.cws, &self.active, &self.pos, n, m);
        }
        loop {
            if !resolve {
                self.build_compact();
            }
            let nc = n + self.sel.len();
            let qp = QpProblem {
                hessian: QpHessian::Inverse(&self.hinv_el[..nc * nc]),
                g: &self.cg[..nc],
                a_eq: &self.qae[..me * nc],
                b_eq: &self.qbe,
                a_ineq: &self.qai[..mi * nc],
                b_ineq: &self.qbi,
                lb: &self.clb[..nc],
                ub: &self.cub[..nc],
            };
            let start = if resolve {
                QpStart::Resolve
            } else {
                QpStart::WorkingSet(&self.cws)
            };
            let status = self.qp.solve_with_deadline(&qp, start, deadline);
            self.qp_iters += self.qp.iterations();
            resolve = false;
            if status != QpStatus::Optimal {
                if status != QpStatus::TimeLimit && self.sel.len() < self.ns {
                    self.select_all_slacks();
                    Self::map_working_set(&mut self.cws, &self.active, &self.pos, n, m);
                    continue;
                }
                return status;
            }
            // Back to every slack: the held ones at zero on their lower bounds, with the bound
            // multipliers of the stationarity condition, ρ_k - (A^T λ)_k.
            let ns = self.ns;
            let (x, zl, zu) = (self.qp.x(), self.qp.lambda_lower(), self.qp.lambda_upper());
            let (le, li) = (self.qp.lambda_eq(), self.qp.lambda_ineq());
            self.qx[..n].copy_from_slice(&x[..n]);
            self.qzl[..n].copy_from_slice(&zl[..n]);
            self.qzu[..n].copy_from_slice(&zu[..n]);
            let mut freed = false;
            for k in 0..ns {
                let j = self.pos[k];
                if j != NONE {
                    self.qx[n + k] = x[n + j];
                    self.qzl[n + k] = zl[n + j];
                    self.qzu[n + k] = zu[n + j];
                } else {
                    let at = if k < me {
                        le[k]
                    } else if k < 2 * me {
                        -le[k - me]
                    } else {
                        -li[k - 2 * me]
                    };
                    let z = self.qg[n + k] + at;
                    self.qx[n + k] = 0.0;
                    self.qzl[n + k] = z;
                    self.qzu[n + k] = 0.0;
                    freed |= z < 0.0;
                }
            }
            self.qactive.clear();
            for &id in self.qp.active_set() {
                match slack_of_bound(id, n, m) {
                    None => self.qactive.push(id),
                    Some(j) => self.qactive.push(m + 2 * (n + self.sel[j]) + (id - m) % 2),
                }
            }
            for k in 0..ns {
                if self.pos[k] == NONE {
                    self.qactive.push(m + 2 * (n + k));
                }
            }
            if !freed {
                return QpStatus::Optimal;
            }
            self.sel.clear();
            for k in 0..ns {
                if self.pos[k] != NONE || self.qzl[n + k] < 0.0 {
                    self.pos[k] = self.sel.len();
                    self.sel.push(k);
                }
            }
            Self::map_working_set(&mut self.cws, &self.qactive, &self.pos, n, m);
        }
    }

    /// Gradient of the Lagrangian of the (model) problem at the current point with the QP
    /// multipliers `lh*`, into `stat` (length `nq`); returns the KKT residual (stationarity
    /// and complementarity, infinity norm).
    fn kkt_residual(&mut self) -> f64 {
        let (n, me, mi) = (self.n, self.me, self.mi);
        let nq = self.nq();
        // x part: ∇f - J_E^T λ_E - J_I^T λ_I - z_l + z_u.
        self.stat[..n].copy_from_slice(&self.cur.grad);
        for j in 0..me {
            let l = self.lhe[j];
            if l != 0.0 {
                axpy(-l, &self.cur.je[j * n..(j + 1) * n], &mut self.stat[..n]);
            }
        }
        for j in 0..mi {
            let l = self.lhi[j];
            if l != 0.0 {
                axpy(-l, &self.cur.ji[j * n..(j + 1) * n], &mut self.stat[..n]);
            }
        }
        for i in 0..n {
            self.stat[i] += -self.lhzl[i] + self.lhzu[i];
        }
        let mut comp: f64 = 0.0;
        if self.elastic {
            let r = &self.rho_s;
            for j in 0..me {
                self.stat[n + j] = r[j] + self.lhe[j] - self.lhzl[n + j];
                self.stat[n + me + j] = r[me + j] - self.lhe[j] - self.lhzl[n + me + j];
            }
            for j in 0..mi {
                self.stat[n + 2 * me + j] = r[2 * me + j] - self.lhi[j] - self.lhzl[n + 2 * me + j];
            }
            for k in 0..self.ns {
                comp = comp.max((self.lhzl[n + k] * self.sl[k]).abs());
            }
        }
        for j in 0..mi {
            let c = self.cur.ci[j]
                + if self.elastic {
                    self.sl[2 * me + j]
                } else {
                    0.0
                };
            comp = comp.max((self.lhi[j] * c).abs());
        }
        for i in 0..n {
            if self.lhzl[i] != 0.0 {
                comp = comp.max((self.lhzl[i] * (self.x[i] - self.lb[i])).abs());
            }
            if self.lhzu[i] != 0.0 {
                comp = comp.max((self.lhzu[i] * (self.ub[i] - self.x[i])).abs());
            }
        }
        let st = norm_inf(&self.stat[..nq]);
        let r = st.max(comp);
        if r.is_nan() { f64::INFINITY } else { r }
    }

    /// `gl_old = ∇f - J_E^T λ̂_E - J_I^T λ̂_I` at the current point.
    fn lagrangian_gradient_cur(&mut self) {
        let n = self.n;
        matvec_t(&self.cur.je, self.me, n, &self.lhe, &mut self.gl_old);
        matvec_t(&self.cur.ji, self.mi, n, &self.lhi, &mut self.y);
        for i in 0..n {
            self.gl_old[i] = self.cur.grad[i] - self.gl_old[i] - self.y[i];
        }
    }

    /// Violation (infinity norm) of the constraints of the current mode at the current or
    /// trial point.
    fn model_violation_inf(&self, trial: bool) -> f64 {
        let (e, sl) = if trial {
            (&self.trial, &self.slt)
        } else {
            (&self.cur, &self.sl)
        };
        let me = self.me;
        let mut v: f64 = 0.0;
        for j in 0..me {
            let c = if self.elastic {
                e.ce[j] - sl[j] + sl[me + j]
            } else {
                e.ce[j]
            };
            v = v.max(c.abs());
        }
        for j in 0..self.mi {
            let c = if self.elastic {
                e.ci[j] + sl[2 * me + j]
            } else {
                e.ci[j]
            };
            v = v.max(-c);
        }
        v
    }

    /// Violation (l1 norm) of the constraints of the current mode.
    fn model_violation_l1(&self, trial: bool) -> f64 {
        let (e, sl) = if trial {
            (&self.trial, &self.slt)
        } else {
            (&self.cur, &self.sl)
        };
        let me = self.me;
        let mut v = 0.0;
        for j in 0..me {
            let c = if self.elastic {
                e.ce[j] - sl[j] + sl[me + j]
            } else {
                e.ce[j]
            };
            v += c.abs();
        }
        for j in 0..self.mi {
            let c = if self.elastic {
                e.ci[j] + sl[2 * me + j]
            } else {
                e.ci[j]
            };
            v += (-c).max(0.0);
        }
        v
    }

    /// Weighted l1 violation `Σ μ_i |c̃_i|` of the constraints `c̃` of the current mode.
    fn model_violation_weighted(&self, trial: bool) -> f64 {
        let (e, sl) = if trial {
            (&self.trial, &self.slt)
        } else {
            (&self.cur, &self.sl)
        };
        let me = self.me;
        let mut v = 0.0;
        for j in 0..me {
            let c = if self.elastic {
                e.ce[j] - sl[j] + sl[me + j]
            } else {
                e.ce[j]
            };
            v += self.mu_w[j] * c.abs();
        }
        for j in 0..self.mi {
            let c = if self.elastic {
                e.ci[j] + sl[2 * me + j]
            } else {
                e.ci[j]
            };
            v += self.mu_w[me + j] * (-c).max(0.0);
        }
        v
    }

    /// l1 merit function of the current mode.
    fn merit(&self, trial: bool) -> f64 {
        let (e, sl) = if trial {
            (&self.trial, &self.slt)
        } else {
            (&self.cur, &self.sl)
        };
        let mut m = e.f + self.model_violation_weighted(trial);
        if self.elastic {
            m += dot(&self.rho_s, sl);
        }
        if m.is_nan() { f64::INFINITY } else { m }
    }

    fn set_trial_point(&mut self, step: &[f64], alpha: f64) {
        let n = self.n;
        for i in 0..n {
            self.xt[i] = (self.x[i] + alpha * step[i]).clamp(self.lb[i], self.ub[i]);
        }
        if self.elastic {
            for k in 0..self.ns {
                self.slt[k] = (self.sl[k] + alpha * step[n + k]).max(0.0);
            }
        }
    }

    /// Backtracking Armijo line search on the merit function along `p`, with a second-order
    /// correction after a rejected full step. On acceptance `cur`, `x`, `sl` hold the new
    /// point (with derivatives), `svec` the step and `bp` the product `B s`.
    fn line_search<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        ddir: f64,
        t0: Instant,
    ) -> LineSearch {
        let n = self.n;
        let phi0 = self.merit(false);
        let ddir = ddir.min(0.0);
        // Allowance for rounding errors in φ: near a solution the predicted decrease is below
        // the noise of f and of μ |c| and the Armijo test would reject good steps at random.
        let f0 = if self.elastic {
            phi0 - self.model_violation_weighted(false)
        } else {
            self.cur.f
        };
        let slack = 1e2
            * f64::EPSILON
            * (1.0 + f0.abs() + self.mu * (1.0 + self.model_violation_l1(false)));
        let eta = self.options.armijo;
        let mut alpha = 1.0;
        let mut first = true;
        // Take p out so that set_trial_point can borrow self mutably.
        let p = std::mem::take(&mut self.p);
        let result = loop {
            self.set_trial_point(&p, alpha);
            if self.xt == self.x && (!self.elastic || self.slt == self.sl) {
                // The step no longer changes the iterate: no progress is possible.
                break LineSearch::Failed;
            }
            let with_derivatives = first && self.full_step_taken;
            let ok = self.evaluate(problem, with_derivatives);
            let phi = if ok { self.merit(true) } else { f64::INFINITY };
            if phi <= phi0 + eta * alpha * ddir + slack {
                self.full_step_taken = first;
                if !with_derivatives && !self.evaluate(problem, true) {
                    // Derivatives failed at an acceptable point: keep backtracking.
                    alpha *= 0.5;
                    if alpha < self.options.min_step {
                        break LineSearch::Failed;
                    }
                    continue;
                }
                for i in 0..n {
                    self.svec[i] = self.xt[i] - self.x[i];
                    self.bp[i] *= alpha;
                }
                break LineSearch::Accepted;
            }
            if first
                && ok
                && self.options.second_order_correction
                && self.model_violation_l1(true) > 0.0
            {
                if self.out_of_time(t0) {
                    break LineSearch::OutOfTime;
                }
                if self.second_order_correction(problem, &p, phi0, eta * ddir + slack) == Some(true)
                {
                    self.full_step_taken = true;
                    break LineSearch::Accepted;
                }
            }
            first = false;
            self.full_step_taken = false;
            // Safeguarded quadratic interpolation of φ along p.
            let denom = phi - phi0 - ddir * alpha;
            let mut next = if phi.is_finite() && denom > 0.0 {
                -ddir * alpha * alpha / (2.0 * denom)
            } else {
                0.25 * alpha
            };
            next = next.clamp(0.1 * alpha, 0.5 * alpha);
            alpha = next;
            if alpha < self.options.min_step {
                break LineSearch::Failed;
            }
            if self.out_of_time(t0) {
                break LineSearch::OutOfTime;
            }
        };
        self.p = p;
        if let LineSearch::Accepted = result {
            std::mem::swap(&mut self.cur, &mut self.trial);
            std::mem::swap(&mut self.x, &mut self.xt);
            if self.elastic {
                std::mem::swap(&mut self.sl, &mut self.slt);
            }
        }
        result
    }

    /// Second-order correction (N&W §18.3): re-solves the QP with the constraint constants
    /// `c(x + p) - A p` and tries the corrected full step. `None` when the correction QP
    /// failed, `Some(accepted)` otherwise. On acceptance `svec`/`bp` are set.
    fn second_order_correction<P: NlpProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        p: &[f64],
        phi0: f64,
        decrease: f64,
    ) -> Option<bool> {
        let (n, me, mi) = (self.n, self.me, self.mi);
        let nq = self.nq();
        // b = -(c~(x + p) - A p), with c~ the constraints of the current mode at the trial.
        if self.elastic {
            // The elastic rows' products with p: J_E p - p_v + p_w and J_I p + p_t.
            matvec(&self.cur.je, me, n, &p[..n], &mut self.tmp_e);
            matvec(&self.cur.ji, mi, n, &p[..n], &mut self.tmp_i);
            for j in 0..me {
                self.tmp_e[j] += p[n + me + j] - p[n + j];
            }
            for j in 0..mi {
                self.tmp_i[j] += p[n + 2 * me + j];
            }
            for j in 0..me {
                let c = self.trial.ce[j] - self.slt[j] + self.slt[me + j];
                self.qbe[j] = -(c - self.tmp_e[j]);
            }
            for j in 0..mi {
                let c = self.trial.ci[j] + self.slt[2 * me + j];
                self.qbi[j] = -(c - self.tmp_i[j]);
            }
        } else {
            matvec(&self.cur.je, me, n, p, &mut self.tmp_e);
            matvec(&self.cur.ji, mi, n, p, &mut self.tmp_i);
            for j in 0..me {
                self.qbe[j] = -(self.trial.ce[j] - self.tmp_e[j]);
            }
            for j in 0..mi {
                self.qbi[j] = -(self.trial.ci[j] - self.tmp_i[j]);
            }
        }
        if !self
            .qbe
            .iter()
            .chain(self.qbi.iter())
            .all(|v| v.is_finite())
        {
            return None;
        }
        // Only the constants changed: the QP reuses the last solve's factorisation.
        if self.solve_qp(true) != QpStatus::Optimal {
            return None;
        }
        self.psoc[..nq].copy_from_slice(&self.qx[..nq]);
        // B p_soc = -(∇f - A^T λ_soc - z_l + z_u) (x part).
        let (le, li, zl, zu) = (
            self.qp.lambda_eq(),
            self.qp.lambda_ineq(),
            &self.qzl[..n],
            &self.qzu[..n],
        );
        for i in 0..n {
            self.bp_soc[i] = -self.cur.grad[i] + zl[i] - zu[i];
        }
        for j in 0..me {
            if le[j] != 0.0 {
                axpy(le[j], &self.cur.je[j * n..(j + 1) * n], &mut self.bp_soc);
            }
        }
        for j in 0..mi {
            if li[j] != 0.0 {
                axpy(li[j], &self.cur.ji[j * n..(j + 1) * n], &mut self.bp_soc);
            }
        }
        let psoc = std::mem::take(&mut self.psoc);
        self.set_trial_point(&psoc, 1.0);
        self.psoc = psoc;
        if !self.evaluate(problem, false) {
            return Some(false);
        }
        let phi = self.merit(true);
        if phi <= phi0 + decrease {
            // The derivatives only at the point taken.
            if !self.evaluate(problem, true) {
                return Some(false);
            }
            for i in 0..n {
                self.svec[i] = self.xt[i] - self.x[i];
            }
            self.bp.copy_from_slice(&self.bp_soc);
            return Some(true);
        }
        Some(false)
    }

    fn accept_multipliers(&mut self) {
        let nq = self.nq();
        self.lam_e.copy_from_slice(&self.lhe);
        self.lam_i.copy_from_slice(&self.lhi);
        self.zl.fill(0.0);
        self.zu.fill(0.0);
        self.zl[..nq].copy_from_slice(&self.lhzl[..nq]);
        self.zu[..nq].copy_from_slice(&self.lhzu[..nq]);
    }

    /// Damped BFGS update of `B^{-1}` (Powell 1978) with `s = svec`, `B s = bp` and
    /// `y = ∇L(x_{k+1}, λ̂) - ∇L(x_k, λ̂)`.
    fn bfgs_update<P: NlpProblem + ?Sized>(&mut self, problem: &mut P) {
        let n = self.n;
        // y = gl_new - gl_old.
        matvec_t(&self.cur.je, self.me, n, &self.lam_e, &mut self.y);
        matvec_t(&self.cur.ji, self.mi, n, &self.lam_i, &mut self.rvec);
        for i in 0..n {
            self.y[i] = self.cur.grad[i] - self.y[i] - self.rvec[i] - self.gl_old[i];
        }
        let ss = dot(&self.svec, &self.svec);
        if !positive_finite(ss) {
            return;
        }
        if self.structured {
            // B~ = B + diag(d(x_{k+1}) - kd), and bp = B~ s; then the update below.
            if self.known_curvature_at_x(problem) {
                self.shift_known_curvature(true);
            } else {
                self.structured = false;
            }
        }
        let sy = dot(&self.svec, &self.y);
        let mut sbs = dot(&self.svec, &self.bp);
        if self.needs_scaling && sy > 0.0 {
            // Scale the identity by |y| / |s|, the geometric mean of the Rayleigh estimates
            // s^T y / s^T s and y^T y / s^T y (N&W eq. 6.20 uses the latter, which explodes
            // when s^T y is small, as it is near negative Lagrangian curvature).
            let yy = dot(&self.y, &self.y);
            let gamma = (yy / ss).sqrt();
            if gamma.is_finite() && gamma > 0.0 {
                self.hinv.fill(0.0);
                for i in 0..n {
                    self.hinv[i * n + i] = 1.0 / gamma;
                    self.bp[i] = gamma * self.svec[i];
                }
                sbs = gamma * ss;
                self.hess_scale = gamma;
                self.needs_scaling = false;
            }
        }
        if !positive_finite(sbs) || !sy.is_finite() {
            return;
        }
        if self.options.self_scaling && !self.structured && sy > 0.0 && sy < sbs {
            // Oren-Luenberger: B has more curvature along s than the step found; scale it
            // down (by half at most per update) before the update, so that the directions
            // the updates have not reached yet shrink with it.
            let tau = (sy / sbs).max(SELF_SCALING_FLOOR);
            let inv = 1.0 / tau;
            for v in self.hinv.iter_mut() {
                *v *= inv;
            }
            for v in self.bp[..n].iter_mut() {
                *v *= tau;
            }
            sbs *= tau;
        }
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        for i in 0..n {
            self.rvec[i] = theta * self.y[i] + (1.0 - theta) * self.bp[i];
        }
        let mut sr = dot(&self.svec, &self.rvec);
        // Curvature floor along s (see SqpOptions::hessian_floor): r += c s.
        let floor = self.options.hessian_floor.max(0.0) * self.hess_scale * ss;
        if sr < floor {
            let c = (floor - sr) / ss;
            axpy(c, &self.svec, &mut self.rvec);
            sr = floor;
        }
        if !positive_finite(sr) {
            return;
        }
        matvec(&self.hinv, n, n, &self.rvec, &mut self.hr);
        let rhr = dot(&self.rvec, &self.hr);
        let rho = 1.0 / sr;
        let c = rho * rho * rhr + rho;
        // H += s (c s - ρ Hr)^T - ρ Hr s^T, row by row over contiguous slices.
        let (sv, hr) = (&self.svec[..n], &self.hr[..n]);
        for (i, row) in self.hinv.chunks_exact_mut(n).enumerate() {
            let a = c * sv[i] - rho * hr[i];
            let b = -rho * sv[i];
            for ((h, sj), hj) in row.iter_mut().zip(sv).zip(hr) {
                *h += a * sj + b * hj;
            }
        }
        self.hess_fresh = false;
        // Restart when B^{-1} has grown beyond 1 / (hessian_floor * scale) on its diagonal
        // (then B has an eigenvalue below the floor: the damped updates have nearly emptied
        // a direction of negative Lagrangian curvature), or lost positivity.
        let floor = self.options.hessian_floor.max(0.0) * self.hess_scale;
        let max_diag = if floor > 0.0 {
            1.0 / floor
        } else {
            f64::INFINITY
        };
        if !(0..n).all(|i| {
            let d = self.hinv[i * n + i];
            d > 0.0 && d <= max_diag
        }) {
            self.reset_hessian(problem);
        }
    }

    fn consider_best(&mut self) {
        let viol = violation_inf(&self.cur.ce, &self.cur.ci);
        // Infeasible iterates are ranked by their weighted l1 violation, the measure elastic
        // mode minimises.
        let viol1 = violation_l1_weighted(&self.cur.ce, &self.cur.ci, &self.elastic_w);
        let f = self.cur.f;
        let tol = self.options.feas_tol;
        let better = if !self.has_best {
            true
        } else {
            match (viol <= tol, self.best_viol <= tol) {
                (true, false) => true,
                (false, true) => false,
                (true, true) => f < self.best_f,
                (false, false) => viol1 < self.best_viol1,
            }
        };
        self.best_is_current = better;
        if better {
            self.has_best = true;
            self.best_x.copy_from_slice(&self.x);
            self.best_ce.copy_from_slice(&self.cur.ce);
            self.best_ci.copy_from_slice(&self.cur.ci);
            self.best_f = f;
            self.best_viol = viol;
            self.best_viol1 = viol1;
            self.best_kkt = f64::INFINITY;
        }
    }

    fn finish(
        &mut self,
        status: SqpStatus,
        use_best: bool,
        x: &mut [f64],
        t0: Instant,
        iterations: usize,
    ) -> SolveReport {
        let (objective, max_violation, kkt) = if use_best && self.has_best && !self.best_is_current
        {
            x.copy_from_slice(&self.best_x);
            self.res_e.copy_from_slice(&self.best_ce);
            for (r, c) in self.res_i.iter_mut().zip(&self.best_ci) {
                *r = c.min(0.0);
            }
            (self.best_f, self.best_viol, self.best_kkt)
        } else {
            x.copy_from_slice(&self.x);
            self.res_e.copy_from_slice(&self.cur.ce);
            for (r, c) in self.res_i.iter_mut().zip(&self.cur.ci) {
                *r = c.min(0.0);
            }
            (
                self.cur.f,
                violation_inf(&self.cur.ce, &self.cur.ci),
                self.last_kkt,
            )
        };
        // A warm start resumes elastic mode after an unreachable result, and after a solve
        // cut short while in elastic mode (e.g. a frame out of time beyond reach), so that
        // the next frame does not relearn the elastic curvature from scratch.
        self.last_unreachable = status == SqpStatus::Unreachable
            || (self.elastic
                && matches!(
                    status,
                    SqpStatus::TimeLimit | SqpStatus::MaxIterations | SqpStatus::Cancelled
                ));
        SolveReport {
            status,
            iterations,
            objective,
            max_violation,
            kkt_residual: kkt,
            secs: t0.elapsed().as_secs_f64(),
            qp_iterations: self.qp_iters,
            evaluations: self.evals,
            elastic: self.elastic,
        }
    }
}

/// `Σ w_i |c_E,i| + Σ w_j max(0, -c_I,j)` with `w` the elastic weights (equalities first).
fn violation_l1_weighted(ce: &[f64], ci: &[f64], w: &[f64]) -> f64 {
    let (we, wi) = w.split_at(ce.len());
    ce.iter().zip(we).map(|(c, w)| w * c.abs()).sum::<f64>()
        + ci.iter()
            .zip(wi)
            .map(|(c, w)| w * (-c).max(0.0))
            .sum::<f64>()
}

/// `v > 0` and finite.
#[inline]
fn positive_finite(v: f64) -> bool {
    v > 0.0 && v.is_finite()
}

/// `max(|c_E|, max(0, -c_I))`.
fn violation_inf(ce: &[f64], ci: &[f64]) -> f64 {
    let mut v: f64 = 0.0;
    for &c in ce {
        v = v.max(c.abs());
    }
    for &c in ci {
        v = v.max(-c);
    }
    v
}
