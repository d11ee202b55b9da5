//! Posture prediction for mannequin: the performance measures and constraints of the posture
//! problem, the scene format, and the posture, grasp and motion problems as small dense
//! nonlinear programs (about 110 variables, up to a few tens of constraints, re-solved every
//! frame from a warm start) for the solvers of the [`nlp`] crate.
//!
//! - [`posture`]: the posture problem (objective, constraints, Jacobians); [`measures`]: the
//!   performance measures; [`geometry`]: obstacle distances; [`scene`]: the JSON scene format.
//! - [`qp`], [`sqp`], [`linalg`]: the solvers, re-exported from the std-only [`nlp`] crate
//!   ([`QpSolver`]: Goldfarb-Idnani dual active-set QP; [`SqpSolver`]: damped-BFGS SQP with
//!   warm starts, a time budget and an elastic mode, through the [`NlpProblem`] trait). The
//!   conventions of matrices, multipliers and outcomes are stated in [`nlp`]'s crate
//!   documentation: row-major dense matrices, inequalities `>= 0`, outcomes as data, no
//!   allocation in `solve`.
//! - [`ik`]: cold posture solves ([`ik::solve_posture`], which also finds the closest
//!   posture when soft targets are out of reach) and the real-time [`ik::IkSession`].
//! - [`grasp`]: grasp prediction on the 25-DOF hand ([`grasp::solve_grasp`]): pad contacts,
//!   closure and opposition, finger spheres outside the object, on the reduced hand model.
//! - [`benchmarks`]: the standard cold-solve and per-frame drag workloads, timed by
//!   `cargo bench -p optim --bench posture`, `mannequin bench ik` and the `posture_sweep`,
//!   `ik_drag` and `unreachable_sweep` examples.

pub mod benchmarks;
pub mod geometry;
pub mod grasp;
pub mod ik;
pub mod measures;
pub mod motion;
pub mod posture;
pub mod scene;

pub use nlp::{linalg, qp, sqp};
pub use qp::{ConstraintRef, QpHessian, QpOptions, QpProblem, QpSolver, QpStart, QpStatus};
pub use sqp::{IterationInfo, NlpProblem, SolveReport, SqpOptions, SqpSolver, SqpStart, SqpStatus};
