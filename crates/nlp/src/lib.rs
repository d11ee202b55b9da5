//! Solvers for small dense nonlinear programs, with nothing but the standard library: a
//! dense strictly convex QP solver and an SQP solver built on it, sized for problems of
//! about a hundred variables and up to a few tens of constraints that are re-solved every
//! frame from a warm start (mannequin's posture, grasp and motion problems, and the QP
//! fallback of its muscle activations).
//!
//! - [`qp`]: [`QpSolver`], the dual active-set method of Goldfarb & Idnani (1983) for
//!   `min 0.5 x^T H x + g^T x` s.t. `A_E x = b_E`, `A_I x >= b_I`, `l <= x <= u` with `H`
//!   positive definite, in range-space form with cheap bound constraints.
//! - [`sqp`]: [`SqpSolver`] for `min f(x)` s.t. `c_E(x) = 0`, `c_I(x) >= 0`,
//!   `lb <= x <= ub` through the [`NlpProblem`] trait: damped-BFGS SQP (Powell 1978) with an
//!   l1-merit line search, second-order correction, warm starts, a time budget and an
//!   elastic mode that returns the closest point when the constraints cannot be met.
//! - [`linalg`]: the small dense kernels both use.
//!
//! # Conventions
//! - Matrices are dense `f64` slices in **row-major** order (`a[i * cols + j]`).
//! - Inequalities are `>= 0` (`A_I x >= b_I`, `c_I(x) >= 0`). Multipliers of inequalities and
//!   bounds are non-negative, and at a solution `∇f = J_E^T λ_E + J_I^T λ_I + z_l - z_u`.
//! - Outcomes are data ([`QpStatus`], [`SqpStatus`]), not errors: solvers never panic on bad
//!   input and never return NaN in place of a status.
//! - Solvers are built once for given dimensions and then **never allocate** in `solve`, so
//!   they can run inside a real-time frame loop.

pub mod linalg;
pub mod qp;
pub mod sqp;

pub use qp::{ConstraintRef, QpHessian, QpOptions, QpProblem, QpSolver, QpStart, QpStatus};
pub use sqp::{IterationInfo, NlpProblem, SolveReport, SqpOptions, SqpSolver, SqpStart, SqpStatus};
