//! Dense strictly convex quadratic programming.
//!
//! Solves
//!
//! ```text
//!   minimise    0.5 x^T H x + g^T x
//!   subject to  A_E x  = b_E          (m_eq rows)
//!               A_I x >= b_I          (m_ineq rows)
//!               l <= x <= u           (entries may be -inf / +inf)
//! ```
//!
//! with `H` symmetric positive definite, by the **dual active-set method of Goldfarb and
//! Idnani** (D. Goldfarb, A. Idnani, "A numerically stable dual method for solving strictly
//! convex quadratic programs", *Math. Programming* 27, 1983; see also Nocedal & Wright,
//! *Numerical Optimization*, 2nd ed., §16.8). The method starts from the unconstrained minimum
//! `-H^{-1} g`, which is dual feasible, and repeatedly adds the most violated constraint,
//! dropping active inequalities whose multiplier would turn negative, so every iterate is the
//! minimiser of the QP restricted to its active set. It needs no feasible starting point, it
//! detects infeasibility naturally, and a warm start is simply a guessed active set.
//!
//! # Linear algebra
//! Instead of the `J = L^{-T} Q` factorisation of the original paper this implementation uses
//! the **range-space (Schur-complement) form**: it keeps `H^{-1}` explicitly, the columns
//! `W = H^{-1} N` for the active normals `N`, and a Cholesky factor of the Schur complement
//! `M = N^T H^{-1} N` that is updated by appending a row (adding a constraint) or by Givens
//! rotations (dropping one). A bound `x_i >= l_i` has normal `e_i`, so its column of `W` is
//! simply column `i` of `H^{-1}` and its entries of `M` are entries of `W`: adding or dropping
//! a bound costs `O(n q + q^2)` for `q` active constraints, against `O(n^2)` for a general
//! row. Bounds are the majority of the constraints in the posture problem, so this matters.
//! The SQP solver keeps an inverse (BFGS) Hessian approximation and passes it through
//! [`QpHessian::Inverse`], so it never factorises anything.
//!
//! Squaring into `M` costs some accuracy on badly conditioned active sets compared with the
//! orthogonal factorisation; near-dependent constraints are detected by a relative pivot test
//! ([`QpOptions::dependence_tol`]) and treated as dependent, as in the paper.
//!
//! # Conventions
//! - All matrices are dense **row-major**: `A_E` is `m_eq x n` with element `(i, j)` at
//!   `a_eq[i * n + j]`; `H` and `H^{-1}` are `n x n`.
//! - Multipliers satisfy the stationarity condition
//!   `H x + g = A_E^T λ_E + A_I^T λ_I + λ_l - λ_u` with `λ_I, λ_l, λ_u >= 0`.
//! - Constraints are identified by a single `usize` (see [`ConstraintRef`]): equality `i` is
//!   `i`, inequality `j` is `m_eq + j`, the lower bound of variable `k` is
//!   `m_eq + m_ineq + 2 k` and its upper bound `m_eq + m_ineq + 2 k + 1`. The identifiers of
//!   bounds do not depend on `n`, so a working set stays meaningful when variables are
//!   appended (the SQP's elastic mode relies on this).
//!
//! # Allocation
//! [`QpSolver::new`] allocates every buffer for the given capacities; [`QpSolver::solve`]
//! never allocates.

use std::time::Instant;

use crate::linalg::{
    axpy, backward_subst_t, cholesky_in_place, dot, forward_subst, givens, inverse_from_cholesky,
};

/// How the Hessian of a [`QpProblem`] is supplied.
#[derive(Debug, Clone, Copy)]
pub enum QpHessian<'a> {
    /// `H` itself, `n x n` row-major, symmetric positive definite (only the lower triangle is
    /// read). It is factorised (Cholesky, then `H^{-1}`) at each solve: about `n^3 / 2`
    /// multiply-adds, which dominates a small solve.
    Dense(&'a [f64]),
    /// `H^{-1}`, `n x n` row-major, symmetric positive definite. Used as is (no copy).
    Inverse(&'a [f64]),
    /// Reuse the `H^{-1}` computed by the previous [`QpHessian::Dense`] solve of this solver
    /// (for a sequence of QPs that share `H` but differ in `g`, the constraints or the
    /// bounds). Solving with `Reuse` when no such factorisation exists gives
    /// [`QpStatus::InvalidInput`].
    Reuse,
}

/// A dense convex QP (see the [module documentation](self) for the formulation).
///
/// Dimensions are taken from the slices: `n = g.len()`, `m_eq = b_eq.len()`,
/// `m_ineq = b_ineq.len()`; `a_eq` must have `m_eq * n` entries, `a_ineq` `m_ineq * n`, `lb`
/// and `ub` `n` each.
#[derive(Debug, Clone, Copy)]
pub struct QpProblem<'a> {
    /// The Hessian `H` or its inverse.
    pub hessian: QpHessian<'a>,
    /// Linear term `g`, length `n`.
    pub g: &'a [f64],
    /// Equality matrix `A_E`, `m_eq x n` row-major.
    pub a_eq: &'a [f64],
    /// Equality right-hand side `b_E`, length `m_eq`.
    pub b_eq: &'a [f64],
    /// Inequality matrix `A_I` (rows constrain `A_I x >= b_I`), `m_ineq x n` row-major.
    pub a_ineq: &'a [f64],
    /// Inequality right-hand side `b_I`, length `m_ineq`.
    pub b_ineq: &'a [f64],
    /// Lower bounds `l`, length `n` (`-inf` for none).
    pub lb: &'a [f64],
    /// Upper bounds `u`, length `n` (`+inf` for none).
    pub ub: &'a [f64],
}

/// Where a solve starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStart<'a> {
    /// From the unconstrained minimum with only the equalities active.
    Cold,
    /// From the active set at the end of the previous solve of this solver.
    Previous,
    /// From the given working set of constraint identifiers (see [`ConstraintRef`]).
    /// Equalities are always active; identifiers of equalities, unknown or duplicated
    /// identifiers and infinite bounds are ignored, and inequalities whose multiplier would be
    /// negative are dropped, so any list is acceptable (entries beyond the solver's `n`
    /// capacity are ignored).
    WorkingSet(&'a [usize]),
    /// From the previous solve's final factorisation, for a QP that differs from the previous
    /// one only in its right-hand sides `b_E` and `b_I`: the same `H^{-1}`, `g`, `A_E`, `A_I`,
    /// bounds and dimensions (the caller's promise; e.g. the SQP's second-order correction).
    /// Skips rebuilding the factorisation of the working set, the warm start's main cost (and,
    /// with [`QpHessian::Dense`], the factorisation of `H`, which is the last one's). When the
    /// previous solve did not end [`QpStatus::Optimal`] or had other dimensions it is
    /// [`QpStart::Previous`].
    Resolve,
}

/// Outcome of a QP solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// The KKT conditions hold (within [`QpOptions::feas_tol`]).
    Optimal,
    /// The constraints are inconsistent: a violated constraint is a non-negative combination
    /// of active ones (Goldfarb & Idnani, step 2(c)), or dependent equalities disagree.
    Infeasible,
    /// [`QpOptions::max_iterations`] active-set changes were made without reaching
    /// optimality; the iterate is dual feasible but not primal feasible.
    MaxIterations,
    /// The deadline of [`QpSolver::solve_with_deadline`] passed before optimality; the
    /// iterate is dual feasible but not primal feasible.
    TimeLimit,
    /// `H` (or the supplied `H^{-1}`) is not numerically positive definite.
    NotConvex,
    /// Slice lengths disagree, the problem exceeds the solver's capacity, an input contains
    /// NaN (infinite values are only allowed in the bounds), or `Reuse` without a
    /// factorisation.
    InvalidInput,
    /// A non-finite value appeared during the solve (e.g. from huge inputs); the iterate and
    /// the multipliers are then zeroed rather than left NaN.
    NumericalFailure,
}

/// Options of [`QpSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpOptions {
    /// Maximum number of active-set changes (additions, drops) per solve. Default 1000.
    pub max_iterations: usize,
    /// A constraint counts as violated when its residual, divided by the Euclidean norm of
    /// its row (1 for bounds), is below `-feas_tol`. Default `1e-9`.
    pub feas_tol: f64,
    /// A constraint is treated as linearly dependent on the active ones when the new Schur
    /// pivot `n^T (H^{-1} - W M^{-1} W^T) n` is at most `dependence_tol * n^T H^{-1} n`
    /// (the squared sine of its `H^{-1}`-angle to the active normals). Default `1e-11`.
    pub dependence_tol: f64,
}

impl Default for QpOptions {
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            feas_tol: 1e-9,
            dependence_tol: 1e-11,
        }
    }
}

/// A decoded constraint identifier (see the [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintRef {
    /// Equality row `i` of `A_E`.
    Eq(usize),
    /// Inequality row `j` of `A_I`.
    Ineq(usize),
    /// Lower bound of variable `k`.
    Lower(usize),
    /// Upper bound of variable `k`.
    Upper(usize),
}

impl ConstraintRef {
    /// The `usize` identifier of this constraint for a problem with `m_eq` equalities and
    /// `m_ineq` inequalities.
    pub fn encode(self, m_eq: usize, m_ineq: usize) -> usize {
        match self {
            Self::Eq(i) => i,
            Self::Ineq(j) => m_eq + j,
            Self::Lower(k) => m_eq + m_ineq + 2 * k,
            Self::Upper(k) => m_eq + m_ineq + 2 * k + 1,
        }
    }

    /// Decodes an identifier (no range check on the variable index of bounds).
    pub fn decode(id: usize, m_eq: usize, m_ineq: usize) -> Self {
        if id < m_eq {
            Self::Eq(id)
        } else if id < m_eq + m_ineq {
            Self::Ineq(id - m_eq)
        } else {
            let k = id - m_eq - m_ineq;
            if k.is_multiple_of(2) {
                Self::Lower(k / 2)
            } else {
                Self::Upper(k / 2)
            }
        }
    }
}

/// [`QpSolver::solve_with_deadline`] reads the clock every this many active-set changes (each
/// costs about a microsecond at the size of the posture problem; reading the clock, tens of
/// nanoseconds).
pub const DEADLINE_CHECK_EVERY: usize = 4;

const NOT_ACTIVE: usize = usize::MAX;
const SKIPPED: usize = usize::MAX - 1;

/// Borrowed problem data with the resolved inverse Hessian.
struct Data<'a> {
    n: usize,
    me: usize,
    mi: usize,
    hinv: &'a [f64],
    g: &'a [f64],
    a_eq: &'a [f64],
    b_eq: &'a [f64],
    a_in: &'a [f64],
    b_in: &'a [f64],
    lb: &'a [f64],
    ub: &'a [f64],
}

impl Data<'_> {
    #[inline]
    fn total(&self) -> usize {
        self.me + self.mi + 2 * self.n
    }

    #[inline]
    fn row(&self, id: usize) -> Option<&[f64]> {
        let n = self.n;
        if id < self.me {
            Some(&self.a_eq[id * n..id * n + n])
        } else if id < self.me + self.mi {
            let j = id - self.me;
            Some(&self.a_in[j * n..j * n + n])
        } else {
            None
        }
    }

    /// For a bound identifier: (variable, sign of the normal).
    #[inline]
    fn bound(&self, id: usize) -> (usize, f64) {
        let k = id - self.me - self.mi;
        (k / 2, if k.is_multiple_of(2) { 1.0 } else { -1.0 })
    }

    /// `n_id^T v`.
    #[inline]
    fn normal_dot(&self, id: usize, v: &[f64]) -> f64 {
        match self.row(id) {
            Some(a) => dot(a, &v[..self.n]),
            None => {
                let (k, s) = self.bound(id);
                s * v[k]
            }
        }
    }

    /// Right-hand side `b_id` of `n_id^T x >= b_id` (or `= b_id`).
    #[inline]
    fn rhs(&self, id: usize) -> f64 {
        if id < self.me {
            self.b_eq[id]
        } else if id < self.me + self.mi {
            self.b_in[id - self.me]
        } else {
            let (k, s) = self.bound(id);
            if s > 0.0 { self.lb[k] } else { -self.ub[k] }
        }
    }

    /// `out = H^{-1} n_id`; returns `n_id^T H^{-1} n_id`.
    #[inline]
    fn hinv_normal(&self, id: usize, out: &mut [f64]) -> f64 {
        let n = self.n;
        match self.row(id) {
            Some(a) => {
                // Jacobian rows are often sparse (a body point depends on its chain only): sum
                // the rows of the symmetric H^{-1} for the nonzeros of `a` when that saves at
                // least a fifth of the work.
                let nnz = a.iter().filter(|&&v| v != 0.0).count();
                if 5 * nnz < 4 * n {
                    out[..n].fill(0.0);
                    for (k, &ak) in a.iter().enumerate() {
                        if ak != 0.0 {
                            axpy(ak, &self.hinv[k * n..k * n + n], &mut out[..n]);
                        }
                    }
                } else {
                    for (i, o) in out[..n].iter_mut().enumerate() {
                        *o = dot(&self.hinv[i * n..i * n + n], a);
                    }
                }
                dot(a, &out[..n])
            }
            None => {
                let (k, s) = self.bound(id);
                let row = &self.hinv[k * n..k * n + n];
                if s > 0.0 {
                    out[..n].copy_from_slice(row);
                } else {
                    for (o, r) in out[..n].iter_mut().zip(row) {
                        *o = -r;
                    }
                }
                self.hinv[k * n + k]
            }
        }
    }

    /// Whether the bound `id` is finite (general rows always are).
    #[inline]
    fn is_finite_constraint(&self, id: usize) -> bool {
        self.rhs(id).is_finite()
    }
}

/// Result of trying to append a constraint to the factorisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Add {
    Added,
    Dependent,
    NotConvex,
}

/// The working storage of the active-set iteration.
#[derive(Debug, Clone)]
struct Core {
    cap_n: usize,
    n: usize,
    me: usize,
    mi: usize,
    x: Vec<f64>,
    x0: Vec<f64>,
    /// `W = H^{-1} N`, column `j` at `w[j * n .. j * n + n]`.
    w: Vec<f64>,
    /// Cholesky factor of `M = N^T H^{-1} N`, lower triangular, row stride `cap_n`.
    lm: Vec<f64>,
    /// Multipliers of the active constraints.
    u: Vec<f64>,
    /// Active constraint identifiers, `active[..q]`.
    active: Vec<usize>,
    q: usize,
    /// Position in `active` of each constraint, `NOT_ACTIVE`, or `SKIPPED` (dependent eq).
    pos: Vec<usize>,
    // Candidate direction data.
    wp: Vec<f64>,
    mp: Vec<f64>,
    lp: Vec<f64>,
    rp: Vec<f64>,
    z: Vec<f64>,
    /// Norms of the general rows (equalities then inequalities).
    row_norm: Vec<f64>,
    /// Copy of a warm-start working set.
    warm: Vec<usize>,
    warm_len: usize,
    lam_eq: Vec<f64>,
    lam_in: Vec<f64>,
    lam_lb: Vec<f64>,
    lam_ub: Vec<f64>,
}

/// Dense dual active-set QP solver with a workspace allocated once.
///
/// ```
/// use nlp::qp::{QpHessian, QpProblem, QpSolver, QpStart, QpStatus};
/// // min 0.5 |x|^2 - x0 - x1  s.t.  x0 + x1 = 1, 0 <= x <= 1
/// let h = [1.0, 0.0, 0.0, 1.0];
/// let qp = QpProblem {
///     hessian: QpHessian::Dense(&h),
///     g: &[-1.0, -1.0],
///     a_eq: &[1.0, 1.0],
///     b_eq: &[1.0],
///     a_ineq: &[],
///     b_ineq: &[],
///     lb: &[0.0, 0.0],
///     ub: &[1.0, 1.0],
/// };
/// let mut solver = QpSolver::new(2, 1, 0);
/// assert_eq!(solver.solve(&qp, QpStart::Cold), QpStatus::Optimal);
/// assert!((solver.x()[0] - 0.5).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct QpSolver {
    /// Options used by every solve; may be changed between solves.
    pub options: QpOptions,
    cap_me: usize,
    cap_mi: usize,
    hinv: Vec<f64>,
    chol: Vec<f64>,
    /// `n` of the stored `H^{-1}` (for [`QpHessian::Reuse`]).
    hinv_n: Option<usize>,
    core: Core,
    status: QpStatus,
    iterations: usize,
    objective: f64,
    deadline: Option<Instant>,
}

impl QpSolver {
    /// Allocates a solver for problems with at most `n` variables, `m_eq` equalities and
    /// `m_ineq` inequalities. Memory is about `4 n^2 + O(n + m)` doubles.
    pub fn new(n: usize, m_eq: usize, m_ineq: usize) -> Self {
        Self::with_options(n, m_eq, m_ineq, QpOptions::default())
    }

    /// As [`QpSolver::new`] with explicit options.
    pub fn with_options(n: usize, m_eq: usize, m_ineq: usize, options: QpOptions) -> Self {
        let nn = n * n;
        let total = m_eq + m_ineq + 2 * n;
        Self {
            options,
            cap_me: m_eq,
            cap_mi: m_ineq,
            hinv: vec![0.0; nn],
            chol: vec![0.0; nn],
            hinv_n: None,
            core: Core {
                cap_n: n,
                n: 0,
                me: 0,
                mi: 0,
                x: vec![0.0; n],
                x0: vec![0.0; n],
                w: vec![0.0; nn],
                lm: vec![0.0; nn],
                u: vec![0.0; n],
                active: vec![0; n],
                q: 0,
                pos: vec![NOT_ACTIVE; total],
                wp: vec![0.0; n],
                mp: vec![0.0; n],
                lp: vec![0.0; n],
                rp: vec![0.0; n],
                z: vec![0.0; n],
                row_norm: vec![0.0; m_eq + m_ineq],
                warm: vec![0; n],
                warm_len: 0,
                lam_eq: vec![0.0; m_eq],
                lam_in: vec![0.0; m_ineq],
                lam_lb: vec![0.0; n],
                lam_ub: vec![0.0; n],
            },
            status: QpStatus::InvalidInput,
            iterations: 0,
            objective: 0.0,
            deadline: None,
        }
    }

    /// Capacities `(n, m_eq, m_ineq)` given at construction.
    pub fn capacity(&self) -> (usize, usize, usize) {
        (self.core.cap_n, self.cap_me, self.cap_mi)
    }

    /// Solves `qp` from `start`. Never allocates and never panics on bad input (it returns
    /// [`QpStatus::InvalidInput`]). After the call, [`x`](Self::x), the multipliers and
    /// [`active_set`](Self::active_set) describe the final iterate whatever the status
    /// (for `Infeasible` / `MaxIterations` it is the last dual-feasible iterate).
    pub fn solve(&mut self, qp: &QpProblem<'_>, start: QpStart<'_>) -> QpStatus {
        self.solve_with_deadline(qp, start, None)
    }

    /// As [`solve`](Self::solve), but gives up with [`QpStatus::TimeLimit`] once `deadline`
    /// has passed (checked every [`DEADLINE_CHECK_EVERY`] active-set changes, so a solve
    /// overruns it by at most that many; `None`: no deadline).
    pub fn solve_with_deadline(
        &mut self,
        qp: &QpProblem<'_>,
        start: QpStart<'_>,
        deadline: Option<Instant>,
    ) -> QpStatus {
        self.deadline = deadline;
        self.iterations = 0;
        self.objective = f64::INFINITY;
        let mut status = self.solve_inner(qp, start);
        let c = &mut self.core;
        let n = c.n;
        let finite = c.x[..n].iter().all(|v| v.is_finite())
            && c.lam_eq[..c.me]
                .iter()
                .chain(&c.lam_in[..c.mi])
                .all(|v| v.is_finite())
            && c.lam_lb[..n]
                .iter()
                .chain(&c.lam_ub[..n])
                .all(|v| v.is_finite());
        if !finite {
            // Never hand out NaN: zero the iterate and the multipliers.
            c.x[..n].fill(0.0);
            c.lam_eq[..c.me].fill(0.0);
            c.lam_in[..c.mi].fill(0.0);
            c.lam_lb[..n].fill(0.0);
            c.lam_ub[..n].fill(0.0);
            c.q = 0;
            self.objective = f64::INFINITY;
            status = QpStatus::NumericalFailure;
        }
        if self.objective.is_nan() {
            self.objective = f64::INFINITY;
        }
        self.status = status;
        status
    }

    fn solve_inner(&mut self, qp: &QpProblem<'_>, start: QpStart<'_>) -> QpStatus {
        let n = qp.g.len();
        let me = qp.b_eq.len();
        let mi = qp.b_ineq.len();
        if n > self.core.cap_n
            || me > self.cap_me
            || mi > self.cap_mi
            || qp.a_eq.len() != me * n
            || qp.a_ineq.len() != mi * n
            || qp.lb.len() != n
            || qp.ub.len() != n
        {
            self.core.reset_dims(0, 0, 0);
            return QpStatus::InvalidInput;
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(qp.g)
            || !finite(qp.a_eq)
            || !finite(qp.b_eq)
            || !finite(qp.a_ineq)
            || !finite(qp.b_ineq)
            || qp.lb.iter().any(|x| x.is_nan() || *x == f64::INFINITY)
            || qp.ub.iter().any(|x| x.is_nan() || *x == f64::NEG_INFINITY)
        {
            self.core.reset_dims(0, 0, 0);
            return QpStatus::InvalidInput;
        }
        let c = &self.core;
        let mut hot = start == QpStart::Resolve
            && self.status == QpStatus::Optimal
            && (c.n, c.me, c.mi) == (n, me, mi);
        // A dense H is the one factorised last time (the caller's promise): its inverse is
        // kept, and factorising it again would overwrite the working set's columns (`w` is
        // the inversion's workspace).
        let mut hessian = qp.hessian;
        if hot && matches!(hessian, QpHessian::Dense(_)) {
            if self.hinv_n == Some(n) {
                hessian = QpHessian::Reuse;
            } else {
                hot = false;
            }
        }
        // Save the warm-start set before the core is reset (Previous refers to it).
        let warm_len = match start {
            QpStart::Cold => 0,
            QpStart::Previous | QpStart::Resolve => {
                let c = &mut self.core;
                let q = c.q.min(c.cap_n);
                c.warm[..q].copy_from_slice(&c.active[..q]);
                q
            }
            QpStart::WorkingSet(ws) => {
                let c = &mut self.core;
                let len = ws.len().min(c.cap_n);
                c.warm[..len].copy_from_slice(&ws[..len]);
                len
            }
        };
        self.core.warm_len = warm_len;
        if !hot {
            self.core.reset_dims(n, me, mi);
        }

        // Resolve H^{-1}.
        let hinv: &[f64] = match hessian {
            QpHessian::Dense(h) => {
                if h.len() != n * n {
                    return QpStatus::InvalidInput;
                }
                self.hinv_n = None;
                let l = &mut self.chol[..n * n];
                l.copy_from_slice(h);
                if !cholesky_in_place(l, n) {
                    return QpStatus::NotConvex;
                }
                inverse_from_cholesky(
                    &self.chol[..n * n],
                    n,
                    &mut self.core.w,
                    &mut self.hinv[..n * n],
                );
                self.hinv_n = Some(n);
                &self.hinv[..n * n]
            }
            QpHessian::Reuse => {
                if self.hinv_n != Some(n) {
                    return QpStatus::InvalidInput;
                }
                &self.hinv[..n * n]
            }
            QpHessian::Inverse(hinv) => {
                if hinv.len() != n * n {
                    return QpStatus::InvalidInput;
                }
                hinv
            }
        };
        let data = Data {
            n,
            me,
            mi,
            hinv,
            g: qp.g,
            a_eq: qp.a_eq,
            b_eq: qp.b_eq,
            a_in: qp.a_ineq,
            b_in: qp.b_ineq,
            lb: qp.lb,
            ub: qp.ub,
        };
        self.core.run(
            &data,
            &self.options,
            &mut self.iterations,
            &mut self.objective,
            self.deadline,
            hot,
        )
    }

    /// Status of the last solve.
    pub fn status(&self) -> QpStatus {
        self.status
    }

    /// Primal solution (length `n` of the last problem).
    pub fn x(&self) -> &[f64] {
        &self.core.x[..self.core.n]
    }

    /// Objective `0.5 x^T H x + g^T x` at [`x`](Self::x) (exact at an optimum, computed as
    /// `0.5 (g^T x + b_A^T u)` from the active constraints; `+inf` when the solve stopped
    /// before an iterate existed or failed numerically).
    pub fn objective(&self) -> f64 {
        self.objective
    }

    /// Active-set changes made by the last solve (warm-start additions not counted).
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Multipliers of the equalities (length `m_eq`, any sign).
    pub fn lambda_eq(&self) -> &[f64] {
        &self.core.lam_eq[..self.core.me]
    }

    /// Multipliers of the inequalities (length `m_ineq`, `>= 0`).
    pub fn lambda_ineq(&self) -> &[f64] {
        &self.core.lam_in[..self.core.mi]
    }

    /// Multipliers of the lower bounds (length `n`, `>= 0`).
    pub fn lambda_lower(&self) -> &[f64] {
        &self.core.lam_lb[..self.core.n]
    }

    /// Multipliers of the upper bounds (length `n`, `>= 0`).
    pub fn lambda_upper(&self) -> &[f64] {
        &self.core.lam_ub[..self.core.n]
    }

    /// Identifiers of the active constraints at the end of the last solve (equalities
    /// included), in the order they were added. Usable as [`QpStart::WorkingSet`].
    pub fn active_set(&self) -> &[usize] {
        &self.core.active[..self.core.q]
    }

    /// The `H^{-1}` computed by the last [`QpHessian::Dense`] solve (`n x n` row-major), if
    /// any.
    pub fn inverse_hessian(&self) -> Option<&[f64]> {
        self.hinv_n.map(|n| &self.hinv[..n * n])
    }
}

impl Core {
    fn reset_dims(&mut self, n: usize, me: usize, mi: usize) {
        self.n = n;
        self.me = me;
        self.mi = mi;
        self.q = 0;
        self.pos[..me + mi + 2 * n].fill(NOT_ACTIVE);
        self.x[..n].fill(0.0);
        self.lam_eq[..me].fill(0.0);
        self.lam_in[..mi].fill(0.0);
        self.lam_lb[..n].fill(0.0);
        self.lam_ub[..n].fill(0.0);
    }

    /// Computes `mp = N^T H^{-1} n_p`, `lp = L^{-1} mp` and returns the Schur pivot
    /// `npwp - |lp|^2` for the candidate constraint `p` (whose `wp = H^{-1} n_p` is current).
    ///
    /// `mp[j]` is evaluated as `n_p^T w_j` (`H^{-1}` is symmetric), which is a single entry of
    /// `w_j` when `p` is a bound, whatever the kind of constraint `j`.
    fn schur(&mut self, d: &Data<'_>, p: usize, npwp: f64) -> f64 {
        let (n, q) = (self.n, self.q);
        for j in 0..q {
            self.mp[j] = d.normal_dot(p, &self.w[j * n..j * n + n]);
        }
        self.lp[..q].copy_from_slice(&self.mp[..q]);
        forward_subst(&self.lm, self.cap_n, q, &mut self.lp);
        npwp - dot(&self.lp[..q], &self.lp[..q])
    }

    /// After [`schur`](Self::schur): `rp = M^{-1} mp` and `z = wp - W rp`.
    fn direction(&mut self) {
        let (n, q) = (self.n, self.q);
        self.rp[..q].copy_from_slice(&self.lp[..q]);
        backward_subst_t(&self.lm, self.cap_n, q, &mut self.rp);
        self.z[..n].copy_from_slice(&self.wp[..n]);
        for j in 0..q {
            let r = self.rp[j];
            if r != 0.0 {
                axpy(-r, &self.w[j * n..j * n + n], &mut self.z[..n]);
            }
        }
    }

    /// Appends constraint `id` (whose `wp`, `lp` and `pivot` are current) with multiplier `u`.
    fn append(&mut self, id: usize, pivot: f64, u: f64) {
        let (n, q, s) = (self.n, self.q, self.cap_n);
        self.lm[q * s..q * s + q].copy_from_slice(&self.lp[..q]);
        self.lm[q * s + q] = pivot.sqrt();
        self.w[q * n..q * n + n].copy_from_slice(&self.wp[..n]);
        self.active[q] = id;
        self.u[q] = u;
        self.pos[id] = q;
        self.q = q + 1;
    }

    /// Computes `wp` for `id` and tries to append it (factorisation only).
    fn try_add(&mut self, d: &Data<'_>, id: usize, dep_tol: f64, u: f64) -> Add {
        let npwp = d.hinv_normal(id, &mut self.wp);
        if !npwp.is_finite() {
            return Add::NotConvex;
        }
        if npwp <= 0.0 {
            // A zero row is dependent; a nonzero one with n^T H^{-1} n <= 0 means H^{-1} is
            // not positive definite.
            let nz = match d.row(id) {
                Some(a) => a.iter().any(|&v| v != 0.0),
                None => true,
            };
            return if nz { Add::NotConvex } else { Add::Dependent };
        }
        if self.q >= self.n {
            return Add::Dependent;
        }
        let pivot = self.schur(d, id, npwp);
        if pivot.is_nan() {
            return Add::NotConvex;
        }
        if pivot <= dep_tol * npwp {
            return Add::Dependent;
        }
        self.append(id, pivot, u);
        Add::Added
    }

    /// Removes the active constraint at position `k` and restores the Cholesky factor of
    /// `M` by Givens rotations on column pairs.
    fn drop_at(&mut self, k: usize) {
        let (n, q, s) = (self.n, self.q, self.cap_n);
        let id = self.active[k];
        self.pos[id] = NOT_ACTIVE;
        for j in k..q - 1 {
            self.active[j] = self.active[j + 1];
            self.pos[self.active[j]] = j;
            self.u[j] = self.u[j + 1];
        }
        self.w.copy_within((k + 1) * n..q * n, k * n);
        // Delete row k of L: rows k+1..q move up (each keeps its q columns).
        for i in k..q - 1 {
            self.lm.copy_within((i + 1) * s..(i + 1) * s + i + 2, i * s);
        }
        // Rows i >= k now have a nonzero at column i+1: rotate columns (j, j+1).
        for j in k..q - 1 {
            let a = self.lm[j * s + j];
            let b = self.lm[j * s + j + 1];
            let (c, sn, r) = givens(a, b);
            self.lm[j * s + j] = r;
            self.lm[j * s + j + 1] = 0.0;
            for i in j + 1..q - 1 {
                let x = self.lm[i * s + j];
                let y = self.lm[i * s + j + 1];
                self.lm[i * s + j] = c * x + sn * y;
                self.lm[i * s + j + 1] = -sn * x + c * y;
            }
        }
        self.q = q - 1;
    }

    /// Solves for the multipliers and the primal point of the current active set:
    /// `M u = b_A - N^T x0`, `x = x0 + W u`.
    fn primal_dual(&mut self, d: &Data<'_>) {
        let (n, q) = (self.n, self.q);
        for j in 0..q {
            let id = self.active[j];
            self.u[j] = d.rhs(id) - d.normal_dot(id, &self.x0);
        }
        forward_subst(&self.lm, self.cap_n, q, &mut self.u);
        backward_subst_t(&self.lm, self.cap_n, q, &mut self.u);
        self.x[..n].copy_from_slice(&self.x0[..n]);
        for j in 0..q {
            let uj = self.u[j];
            if uj != 0.0 {
                axpy(uj, &self.w[j * n..j * n + n], &mut self.x[..n]);
            }
        }
    }

    /// Most violated (normalised) inactive inequality, if any beyond `tol`.
    fn most_violated(&self, d: &Data<'_>, tol: f64) -> Option<usize> {
        let (n, me, mi) = (self.n, self.me, self.mi);
        let mut best = tol;
        let mut arg = None;
        for j in 0..mi {
            let id = me + j;
            if self.pos[id] != NOT_ACTIVE {
                continue;
            }
            let s = dot(&d.a_in[j * n..j * n + n], &self.x[..n]) - d.b_in[j];
            let v = -s / self.row_norm[me + j];
            if v > best {
                best = v;
                arg = Some(id);
            }
        }
        let base = me + mi;
        for k in 0..n {
            let xk = self.x[k];
            let vl = d.lb[k] - xk;
            if vl > best && self.pos[base + 2 * k] == NOT_ACTIVE {
                best = vl;
                arg = Some(base + 2 * k);
            }
            let vu = xk - d.ub[k];
            if vu > best && self.pos[base + 2 * k + 1] == NOT_ACTIVE {
                best = vu;
                arg = Some(base + 2 * k + 1);
            }
        }
        arg
    }

    fn run(
        &mut self,
        d: &Data<'_>,
        opt: &QpOptions,
        iters: &mut usize,
        objective: &mut f64,
        deadline: Option<Instant>,
        hot: bool,
    ) -> QpStatus {
        let (n, me, mi) = (self.n, self.me, self.mi);
        let dep_tol = opt.dependence_tol.max(0.0);
        let feas_tol = opt.feas_tol.max(0.0);
        // Quick infeasibility of the box.
        if (0..n).any(|k| d.lb[k] > d.ub[k]) {
            return QpStatus::Infeasible;
        }
        // With `hot` (QpStart::Resolve) the factorisation of the previous solve's final
        // working set, x0 and the row norms are those of this QP already.
        if !hot {
            for i in 0..me + mi {
                let row = d.row(i).unwrap_or(&[]);
                self.row_norm[i] = dot(row, row).sqrt().max(f64::MIN_POSITIVE);
            }
            // x0 = -H^{-1} g.
            for i in 0..n {
                self.x0[i] = -dot(&d.hinv[i * n..i * n + n], d.g);
            }
            if !self.x0[..n].iter().all(|v| v.is_finite()) {
                return QpStatus::NumericalFailure;
            }
            // Equalities, then the warm-start working set, factorisation only.
            for i in 0..me {
                match self.try_add(d, i, dep_tol, 0.0) {
                    Add::Added => {}
                    Add::Dependent => self.pos[i] = SKIPPED,
                    Add::NotConvex => return QpStatus::NotConvex,
                }
            }
            // General rows first (their Schur column costs O(n q), so add them while q is small),
            // then bounds (O(q) each).
            for pass in 0..2 {
                for t in 0..self.warm_len {
                    let id = self.warm[t];
                    if id < me
                        || id >= d.total()
                        || (id < me + mi) != (pass == 0)
                        || self.pos[id] != NOT_ACTIVE
                        || !d.is_finite_constraint(id)
                    {
                        continue;
                    }
                    if self.try_add(d, id, dep_tol, 0.0) == Add::NotConvex {
                        return QpStatus::NotConvex;
                    }
                }
            }
        }
        // Primal-dual point of this active set; drop inequalities with negative multipliers.
        loop {
            self.primal_dual(d);
            let mut worst = 0.0;
            let mut arg = None;
            for j in 0..self.q {
                if self.active[j] >= me && self.u[j] < worst {
                    worst = self.u[j];
                    arg = Some(j);
                }
            }
            match arg {
                Some(j) => self.drop_at(j),
                None => break,
            }
        }
        // Dependent equalities must be consistent with the others.
        for i in 0..me {
            if self.pos[i] == SKIPPED {
                let r = d.normal_dot(i, &self.x) - d.b_eq[i];
                let scale = 1.0 + d.b_eq[i].abs();
                if r.abs() > 1e3 * feas_tol.max(1e-12) * scale * self.row_norm[i].max(1.0) {
                    self.finish(d, objective);
                    return QpStatus::Infeasible;
                }
            }
        }

        // Main loop of Goldfarb & Idnani.
        loop {
            let Some(p) = self.most_violated(d, feas_tol) else {
                self.primal_dual(d);
                self.finish(d, objective);
                if !self.x[..n].iter().all(|v| v.is_finite()) {
                    return QpStatus::NumericalFailure;
                }
                return QpStatus::Optimal;
            };
            let npwp = d.hinv_normal(p, &mut self.wp);
            if !npwp.is_finite() {
                return QpStatus::NumericalFailure;
            }
            let mut u_plus = 0.0;
            let bp = d.rhs(p);
            loop {
                *iters += 1;
                if *iters > opt.max_iterations {
                    self.finish(d, objective);
                    return QpStatus::MaxIterations;
                }
                if let Some(t) = deadline
                    && (*iters).is_multiple_of(DEADLINE_CHECK_EVERY)
                    && Instant::now() >= t
                {
                    self.finish(d, objective);
                    return QpStatus::TimeLimit;
                }
                let pivot = self.schur(d, p, npwp);
                if pivot.is_nan() {
                    return QpStatus::NumericalFailure;
                }
                let dependent = self.q >= n || pivot <= dep_tol * npwp;
                self.direction();
                // Partial (dual) step length t1.
                let mut t1 = f64::INFINITY;
                let mut kdrop = usize::MAX;
                for j in 0..self.q {
                    if self.active[j] >= me && self.rp[j] > 0.0 {
                        let ratio = (self.u[j] / self.rp[j]).max(0.0);
                        if ratio < t1 {
                            t1 = ratio;
                            kdrop = j;
                        }
                    }
                }
                // Full (primal) step length t2.
                let sp = d.normal_dot(p, &self.x) - bp;
                let t2 = if dependent {
                    f64::INFINITY
                } else {
                    let ztn = d.normal_dot(p, &self.z);
                    if ztn > 0.0 {
                        (-sp / ztn).max(0.0)
                    } else {
                        f64::INFINITY
                    }
                };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    self.finish(d, objective);
                    return QpStatus::Infeasible;
                }
                if t2 == f64::INFINITY {
                    // Dual step only.
                    for j in 0..self.q {
                        self.u[j] -= t * self.rp[j];
                    }
                    u_plus += t;
                    self.u[kdrop] = 0.0;
                    self.drop_at(kdrop);
                    continue;
                }
                axpy(t, &self.z[..n], &mut self.x[..n]);
                for j in 0..self.q {
                    self.u[j] -= t * self.rp[j];
                }
                u_plus += t;
                if t2 <= t1 {
                    self.append(p, pivot, u_plus);
                    break;
                }
                self.u[kdrop] = 0.0;
                self.drop_at(kdrop);
            }
        }
    }

    /// Writes the multiplier vectors and the objective from the current active set.
    fn finish(&mut self, d: &Data<'_>, objective: &mut f64) {
        let (n, me, mi) = (self.n, self.me, self.mi);
        self.lam_eq[..me].fill(0.0);
        self.lam_in[..mi].fill(0.0);
        self.lam_lb[..n].fill(0.0);
        self.lam_ub[..n].fill(0.0);
        let mut bu = 0.0;
        for j in 0..self.q {
            let id = self.active[j];
            let u = self.u[j];
            bu += d.rhs(id) * u;
            match ConstraintRef::decode(id, me, mi) {
                ConstraintRef::Eq(i) => self.lam_eq[i] = u,
                ConstraintRef::Ineq(i) => self.lam_in[i] = u.max(0.0),
                ConstraintRef::Lower(k) => self.lam_lb[k] = u.max(0.0),
                ConstraintRef::Upper(k) => self.lam_ub[k] = u.max(0.0),
            }
        }
        *objective = 0.5 * (dot(d.g, &self.x[..n]) + bu);
    }
}
