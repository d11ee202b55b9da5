//! Tests of the SQP solver: Hock-Schittkowski problems, KKT conditions, warm starts, elastic
//! mode, time budget and bad input.
//!
//! Reference optima of the HS problems are from W. Hock, K. Schittkowski, *Test Examples for
//! Nonlinear Programming Codes*, Lecture Notes in Economics and Mathematical Systems 187,
//! Springer, 1981.
#![allow(clippy::unwrap_used)]

use crate::common;

use common::Lcg;
use std::ops::ControlFlow;

use nlp::sqp::{
    IterationInfo, NlpProblem, SolveReport, SqpOptions, SqpSolver, SqpStart, SqpStatus,
};

const INF: f64 = f64::INFINITY;

/// A problem given by closures over dense outputs (tests only; allocates freely).
struct Closure<F> {
    n: usize,
    me: usize,
    mi: usize,
    lb: Vec<f64>,
    ub: Vec<f64>,
    eval: F,
    calls: usize,
    derivative_calls: usize,
}

/// Output of a closure problem: f, grad, c_eq, jac_eq, c_ineq, jac_ineq (all dense).
type Out<'a> = (
    &'a mut f64,
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
);

impl<F: FnMut(&[f64], Out<'_>)> Closure<F> {
    fn new(n: usize, me: usize, mi: usize, lb: Vec<f64>, ub: Vec<f64>, eval: F) -> Self {
        Self {
            n,
            me,
            mi,
            lb,
            ub,
            eval,
            calls: 0,
            derivative_calls: 0,
        }
    }
}

impl<F: FnMut(&[f64], Out<'_>)> NlpProblem for Closure<F> {
    fn dims(&self) -> (usize, usize, usize) {
        (self.n, self.me, self.mi)
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.copy_from_slice(&self.lb);
        ub.copy_from_slice(&self.ub);
    }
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
    ) {
        self.calls += 1;
        if want_derivatives {
            self.derivative_calls += 1;
        }
        // The closures always compute derivatives; the solver must not rely on them when it
        // did not ask, so scribble over them in that case.
        (self.eval)(x, (f, grad, c_eq, jac_eq, c_ineq, jac_ineq));
        if !want_derivatives {
            grad.fill(f64::NAN);
            jac_eq.fill(f64::NAN);
            jac_ineq.fill(f64::NAN);
        }
    }
}

/// Checks the KKT conditions of `problem` at `x` with the solver's multipliers.
fn assert_kkt<P: NlpProblem>(problem: &mut P, solver: &SqpSolver, x: &[f64], tol: f64) {
    let (n, me, mi) = problem.dims();
    let mut lb = vec![0.0; n];
    let mut ub = vec![0.0; n];
    problem.bounds(&mut lb, &mut ub);
    let mut f = 0.0;
    let mut g = vec![0.0; n];
    let mut ce = vec![0.0; me];
    let mut je = vec![0.0; me * n];
    let mut ci = vec![0.0; mi];
    let mut ji = vec![0.0; mi * n];
    problem.eval(x, true, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji);
    let (le, li, zl, zu) = (
        solver.lambda_eq(),
        solver.lambda_ineq(),
        solver.lambda_lower(),
        solver.lambda_upper(),
    );
    for i in 0..n {
        let mut r = g[i] - zl[i] + zu[i];
        for j in 0..me {
            r -= je[j * n + i] * le[j];
        }
        for j in 0..mi {
            r -= ji[j * n + i] * li[j];
        }
        assert!(r.abs() <= tol, "stationarity {i}: {r}");
        assert!(x[i] >= lb[i] && x[i] <= ub[i], "bounds {i}");
        assert!(zl[i] >= 0.0 && zu[i] >= 0.0, "bound multiplier sign {i}");
        if lb[i].is_finite() {
            assert!(
                (zl[i] * (x[i] - lb[i])).abs() <= tol,
                "complementarity lb {i}"
            );
        }
        if ub[i].is_finite() {
            assert!(
                (zu[i] * (ub[i] - x[i])).abs() <= tol,
                "complementarity ub {i}"
            );
        }
    }
    for j in 0..me {
        assert!(ce[j].abs() <= tol, "equality {j}: {}", ce[j]);
    }
    for j in 0..mi {
        assert!(ci[j] >= -tol, "inequality {j}: {}", ci[j]);
        assert!(li[j] >= 0.0, "inequality multiplier sign {j}");
        assert!((li[j] * ci[j]).abs() <= tol, "complementarity {j}");
    }
}

fn tight() -> SqpOptions {
    SqpOptions {
        opt_tol: 1e-9,
        feas_tol: 1e-10,
        ..SqpOptions::default()
    }
}

fn solve_and_check<P: NlpProblem>(
    problem: &mut P,
    x0: &[f64],
    f_star: f64,
    x_star: Option<&[f64]>,
    tol_x: f64,
) -> usize {
    let mut solver = SqpSolver::for_problem(problem, tight());
    let mut x = x0.to_vec();
    let report = solver.solve(problem, &mut x, SqpStart::Cold);
    assert_eq!(report.status, SqpStatus::Converged, "{report:?}");
    eprintln!("{report:?}");
    assert!(
        (report.objective - f_star).abs() <= 1e-7 * (1.0 + f_star.abs()),
        "f = {} vs {f_star}",
        report.objective
    );
    if let Some(xs) = x_star {
        for i in 0..xs.len() {
            assert!(
                (x[i] - xs[i]).abs() <= tol_x,
                "x[{i}] = {} vs {}",
                x[i],
                xs[i]
            );
        }
    }
    assert!(report.kkt_residual <= 1e-9 && report.max_violation <= 1e-10);
    assert_kkt(problem, &solver, &x, 1e-7);
    report.iterations
}

#[test]
fn hs6() {
    // min (1 - x1)^2  s.t.  10 (x2 - x1^2) = 0;  x0 = (-1.2, 1);  f* = 0 at (1, 1).
    let mut p = Closure::new(
        2,
        1,
        0,
        vec![-INF; 2],
        vec![INF; 2],
        |x: &[f64], (f, g, ce, je, _, _): Out<'_>| {
            *f = (1.0 - x[0]).powi(2);
            g[0] = -2.0 * (1.0 - x[0]);
            g[1] = 0.0;
            ce[0] = 10.0 * (x[1] - x[0] * x[0]);
            je[0] = -20.0 * x[0];
            je[1] = 10.0;
        },
    );
    solve_and_check(&mut p, &[-1.2, 1.0], 0.0, Some(&[1.0, 1.0]), 1e-6);
}

#[test]
fn hs7() {
    // min ln(1 + x1^2) - x2  s.t.  (1 + x1^2)^2 + x2^2 - 4 = 0;  x0 = (2, 2);
    // f* = -sqrt(3) at (0, sqrt(3)).
    let mut p = Closure::new(
        2,
        1,
        0,
        vec![-INF; 2],
        vec![INF; 2],
        |x: &[f64], (f, g, ce, je, _, _): Out<'_>| {
            let a = 1.0 + x[0] * x[0];
            *f = a.ln() - x[1];
            g[0] = 2.0 * x[0] / a;
            g[1] = -1.0;
            ce[0] = a * a + x[1] * x[1] - 4.0;
            je[0] = 4.0 * a * x[0];
            je[1] = 2.0 * x[1];
        },
    );
    solve_and_check(
        &mut p,
        &[2.0, 2.0],
        -(3.0f64).sqrt(),
        Some(&[0.0, 3.0f64.sqrt()]),
        1e-6,
    );
}

#[test]
fn hs21() {
    // min 0.01 x1^2 + x2^2 - 100  s.t.  10 x1 - x2 - 10 >= 0, 2 <= x1 <= 50, -50 <= x2 <= 50;
    // x0 = (-1, -1) (outside the bounds: projected);  f* = -99.96 at (2, 0).
    let mut p = Closure::new(
        2,
        0,
        1,
        vec![2.0, -50.0],
        vec![50.0, 50.0],
        |x: &[f64], (f, g, _, _, ci, ji): Out<'_>| {
            *f = 0.01 * x[0] * x[0] + x[1] * x[1] - 100.0;
            g[0] = 0.02 * x[0];
            g[1] = 2.0 * x[1];
            ci[0] = 10.0 * x[0] - x[1] - 10.0;
            ji[0] = 10.0;
            ji[1] = -1.0;
        },
    );
    solve_and_check(&mut p, &[-1.0, -1.0], -99.96, Some(&[2.0, 0.0]), 1e-7);
}

#[test]
fn hs35() {
    // min 9 - 8x1 - 6x2 - 4x3 + 2x1^2 + 2x2^2 + x3^2 + 2x1x2 + 2x1x3
    // s.t. 3 - x1 - x2 - 2x3 >= 0, x >= 0;  x0 = (0.5, 0.5, 0.5);  f* = 1/9 at (4/3, 7/9, 4/9).
    let mut p = Closure::new(
        3,
        0,
        1,
        vec![0.0; 3],
        vec![INF; 3],
        |x: &[f64], (f, g, _, _, ci, ji): Out<'_>| {
            let (a, b, c) = (x[0], x[1], x[2]);
            *f = 9.0 - 8.0 * a - 6.0 * b - 4.0 * c
                + 2.0 * a * a
                + 2.0 * b * b
                + c * c
                + 2.0 * a * b
                + 2.0 * a * c;
            g[0] = -8.0 + 4.0 * a + 2.0 * b + 2.0 * c;
            g[1] = -6.0 + 4.0 * b + 2.0 * a;
            g[2] = -4.0 + 2.0 * c + 2.0 * a;
            ci[0] = 3.0 - a - b - 2.0 * c;
            ji.copy_from_slice(&[-1.0, -1.0, -2.0]);
        },
    );
    solve_and_check(
        &mut p,
        &[0.5, 0.5, 0.5],
        1.0 / 9.0,
        Some(&[4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0]),
        1e-6,
    );
}

fn hs71_problem() -> Closure<impl FnMut(&[f64], Out<'_>)> {
    // min x1 x4 (x1 + x2 + x3) + x3  s.t.  x1 x2 x3 x4 - 25 >= 0,
    // x1^2 + x2^2 + x3^2 + x4^2 - 40 = 0, 1 <= x <= 5;  x0 = (1, 5, 5, 1);
    // f* = 17.0140173 at (1, 4.7429994, 3.8211503, 1.3794082).
    Closure::new(
        4,
        1,
        1,
        vec![1.0; 4],
        vec![5.0; 4],
        |x: &[f64], (f, g, ce, je, ci, ji): Out<'_>| {
            let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
            let s = a + b + c;
            *f = a * d * s + c;
            g[0] = d * s + a * d;
            g[1] = a * d;
            g[2] = a * d + 1.0;
            g[3] = a * s;
            ce[0] = a * a + b * b + c * c + d * d - 40.0;
            je.copy_from_slice(&[2.0 * a, 2.0 * b, 2.0 * c, 2.0 * d]);
            ci[0] = a * b * c * d - 25.0;
            ji.copy_from_slice(&[b * c * d, a * c * d, a * b * d, a * b * c]);
        },
    )
}

#[test]
fn hs71() {
    let mut p = hs71_problem();
    solve_and_check(
        &mut p,
        &[1.0, 5.0, 5.0, 1.0],
        17.0140173,
        Some(&[1.0, 4.7429994, 3.8211503, 1.3794082]),
        1e-6,
    );
}

fn rosenbrock(lb: Vec<f64>, ub: Vec<f64>) -> Closure<impl FnMut(&[f64], Out<'_>)> {
    Closure::new(2, 0, 0, lb, ub, |x: &[f64], (f, g, _, _, _, _): Out<'_>| {
        let (a, b) = (x[0], x[1]);
        *f = 100.0 * (b - a * a).powi(2) + (1.0 - a).powi(2);
        g[0] = -400.0 * a * (b - a * a) - 2.0 * (1.0 - a);
        g[1] = 200.0 * (b - a * a);
    })
}

#[test]
fn rosenbrock_with_bounds() {
    // Inactive box: the unconstrained minimum (1, 1).
    let mut p = rosenbrock(vec![-2.0; 2], vec![2.0; 2]);
    solve_and_check(&mut p, &[-1.2, 1.0], 0.0, Some(&[1.0, 1.0]), 1e-5);
    // x1 <= 0.5 active: minimum 0.25 at (0.5, 0.25).
    let mut p = rosenbrock(vec![-1.5, -1.5], vec![0.5, 1.5]);
    solve_and_check(&mut p, &[-1.2, 1.0], 0.25, Some(&[0.5, 0.25]), 1e-7);
}

/// Planar arm of `links.len()` revolute joints reaching `target` with its tip, staying close
/// to a neutral posture, with joint limits and a keep-out inequality `|elbow|^2 >= r^2`.
struct Arm {
    links: Vec<f64>,
    target: [f64; 2],
    neutral: Vec<f64>,
    limit: f64,
    keep_out: f64,
}

impl Arm {
    fn new(n: usize) -> Self {
        Self {
            links: (0..n).map(|i| 1.0 / (1.0 + 0.1 * i as f64)).collect(),
            target: [2.0, 3.0],
            neutral: (0..n).map(|i| 0.1 * (i as f64 - n as f64 / 2.0)).collect(),
            limit: 1.6,
            keep_out: 0.8,
        }
    }
    fn reach(&self) -> f64 {
        self.links.iter().sum()
    }
}

impl NlpProblem for Arm {
    fn dims(&self) -> (usize, usize, usize) {
        (self.links.len(), 2, 1)
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(-self.limit);
        ub.fill(self.limit);
    }
    fn eval(
        &mut self,
        q: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) {
        let n = q.len();
        let mid = n / 2;
        let mut theta = 0.0;
        let (mut px, mut py) = (0.0, 0.0);
        let (mut ex, mut ey) = (0.0, 0.0);
        let mut thetas = [0.0; 64];
        for i in 0..n {
            theta += q[i];
            thetas[i] = theta;
            px += self.links[i] * theta.cos();
            py += self.links[i] * theta.sin();
            if i < mid {
                ex = px;
                ey = py;
            }
        }
        *f = 0.0;
        for i in 0..n {
            let d = q[i] - self.neutral[i];
            *f += 0.5 * d * d;
        }
        c_eq[0] = px - self.target[0];
        c_eq[1] = py - self.target[1];
        c_ineq[0] = ex * ex + ey * ey - self.keep_out * self.keep_out;
        if want_derivatives {
            for i in 0..n {
                grad[i] = q[i] - self.neutral[i];
            }
            // d tip / d q_k = sum_{i >= k} l_i (-sin θ_i, cos θ_i).
            for k in 0..n {
                let (mut dx, mut dy) = (0.0, 0.0);
                let (mut edx, mut edy) = (0.0, 0.0);
                for i in k..n {
                    dx -= self.links[i] * thetas[i].sin();
                    dy += self.links[i] * thetas[i].cos();
                    if i < mid {
                        edx = dx;
                        edy = dy;
                    }
                }
                jac_eq[k] = dx;
                jac_eq[n + k] = dy;
                jac_ineq[k] = 2.0 * (ex * edx + ey * edy);
            }
        }
    }
}

#[test]
fn arm_reaching_satisfies_kkt() {
    let mut arm = Arm::new(12);
    let mut solver = SqpSolver::for_problem(&arm, tight());
    let mut x = vec![0.0; 12];
    let r = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
    assert_kkt(&mut arm, &solver, &x, 1e-7);
}

#[test]
fn warm_start_after_small_perturbation_is_faster() {
    let mut arm = Arm::new(20);
    let mut solver = SqpSolver::for_problem(&arm, SqpOptions::default());
    let x0 = vec![0.0; 20];
    let mut x = x0.clone();
    let first = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert_eq!(first.status, SqpStatus::Converged);
    // Move the target a little (one frame of dragging).
    arm.target = [2.02, 2.99];
    let mut x_cold = x0.clone();
    let cold = solver.clone().solve(&mut arm, &mut x_cold, SqpStart::Cold);
    let mut x_cold_prev = x.clone();
    let cold_prev = solver
        .clone()
        .solve(&mut arm, &mut x_cold_prev, SqpStart::Cold);
    let mut x_warm = x.clone();
    let warm = solver.solve(&mut arm, &mut x_warm, SqpStart::WarmWithHessian);
    eprintln!("cold from x0: {cold:?}\ncold from previous x: {cold_prev:?}\nwarm: {warm:?}");
    assert_eq!(cold.status, SqpStatus::Converged);
    assert_eq!(warm.status, SqpStatus::Converged);
    assert!(
        warm.iterations < cold.iterations,
        "warm {} cold {}",
        warm.iterations,
        cold.iterations
    );
    assert!(
        warm.iterations <= cold_prev.iterations,
        "warm {} cold from previous x {}",
        warm.iterations,
        cold_prev.iterations
    );
    assert!((warm.objective - cold.objective).abs() < 1e-6);
    assert_kkt(&mut arm, &solver, &x_warm, 1e-5);
}

#[test]
fn random_nlps_satisfy_kkt() {
    // Convex quadratic objective + random quadratic constraints around a feasible point.
    let mut rng = Lcg::new(77);
    for trial in 0..10 {
        let n = 6 + (rng.next_u64() % 10) as usize;
        let me = (rng.next_u64() % 3) as usize;
        let mi = (rng.next_u64() % 4) as usize;
        let c: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let w: Vec<f64> = (0..n).map(|_| rng.range(0.5, 2.0)).collect();
        let a_e: Vec<f64> = (0..me * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let a_i: Vec<f64> = (0..mi * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let r_i: Vec<f64> = (0..mi).map(|_| rng.range(0.3, 1.0)).collect();
        let b_e: Vec<f64> = (0..me).map(|_| rng.range(-0.3, 0.3)).collect();
        let (c2, w2) = (c.clone(), w.clone());
        let mut p = Closure::new(
            n,
            me,
            mi,
            vec![-1.0; n],
            vec![1.0; n],
            move |x: &[f64], (f, g, ce, je, ci, ji): Out<'_>| {
                *f = 0.0;
                for i in 0..n {
                    *f += 0.5 * w2[i] * (x[i] - c2[i]).powi(2) + 0.1 * x[i].powi(4);
                    g[i] = w2[i] * (x[i] - c2[i]) + 0.4 * x[i].powi(3);
                }
                // Equalities: a_e . x + 0.2 |x|^2 = b_e.
                let xx: f64 = x.iter().map(|v| v * v).sum();
                for j in 0..me {
                    ce[j] = (0..n).map(|i| a_e[j * n + i] * x[i]).sum::<f64>() + 0.2 * xx - b_e[j];
                    for i in 0..n {
                        je[j * n + i] = a_e[j * n + i] + 0.4 * x[i];
                    }
                }
                // Inequalities: r^2 - |x - a_i|^2 >= 0 (balls).
                for j in 0..mi {
                    let mut s = r_i[j] * r_i[j];
                    for i in 0..n {
                        let d = x[i] - 0.3 * a_i[j * n + i];
                        s -= d * d;
                        ji[j * n + i] = -2.0 * d;
                    }
                    ci[j] = s;
                }
            },
        );
        let mut solver = SqpSolver::for_problem(&p, tight());
        let mut x: Vec<f64> = (0..n).map(|_| rng.range(-0.5, 0.5)).collect();
        let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
        if r.status == SqpStatus::Unreachable {
            // Random constraints can be inconsistent: then the point must still be finite
            // and the residuals consistent with the report.
            assert!(r.max_violation > 0.0 && x.iter().all(|v| v.is_finite()));
            continue;
        }
        assert_eq!(r.status, SqpStatus::Converged, "trial {trial}: {r:?}");
        assert_kkt(&mut p, &solver, &x, 1e-7);
    }
}

#[test]
fn equality_outside_the_box_is_unreachable_with_closest_point() {
    // min x0^2 + (x1 - 0.5)^2  s.t.  x0 - 10 = 0,  x in [-1, 1]^2.
    let mut p = Closure::new(
        2,
        1,
        0,
        vec![-1.0; 2],
        vec![1.0; 2],
        |x: &[f64], (f, g, ce, je, _, _): Out<'_>| {
            *f = x[0] * x[0] + (x[1] - 0.5).powi(2);
            g[0] = 2.0 * x[0];
            g[1] = 2.0 * (x[1] - 0.5);
            ce[0] = x[0] - 10.0;
            je[0] = 1.0;
            je[1] = 0.0;
        },
    );
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![0.0, 0.0];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    assert!(r.elastic);
    assert!(
        (x[0] - 1.0).abs() < 1e-9 && (x[1] - 0.5).abs() < 1e-6,
        "{x:?}"
    );
    assert!((solver.residual_eq()[0] + 9.0).abs() < 1e-9);
    assert!((r.max_violation - 9.0).abs() < 1e-9);
}

#[test]
fn unreachable_arm_target_stretches_towards_it() {
    let mut arm = Arm::new(8);
    arm.neutral.fill(0.0);
    arm.keep_out = 0.0;
    let reach = arm.reach();
    arm.target = [1.5 * reach, 0.0];
    let mut solver = SqpSolver::for_problem(&arm, SqpOptions::default());
    let mut x = vec![0.3; 8];
    let r = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    // Fully stretched along +x: tip at (reach, 0).
    assert!(
        (solver.residual_eq()[0] + 0.5 * reach).abs() < 1e-6,
        "{:?}",
        solver.residual_eq()
    );
    assert!(solver.residual_eq()[1].abs() < 1e-6);
    // A warm re-solve of the same unreachable target starts in elastic mode and is quick.
    let again = solver.solve(&mut arm, &mut x, SqpStart::WarmWithHessian);
    assert_eq!(again.status, SqpStatus::Unreachable);
    assert!(again.iterations <= 2, "{again:?}");
    // Move the target back within reach: the warm start recovers.
    arm.target = [0.5 * reach, 0.2];
    let back = solver.solve(&mut arm, &mut x, SqpStart::Warm);
    assert_eq!(back.status, SqpStatus::Converged, "{back:?}");
    assert!(back.max_violation < 1e-8);
}

#[test]
fn the_elastic_iterations_are_bounded() {
    // The unreachable target of the test above, with at most 3 iterations in elastic mode:
    // the solve stops there, Unreachable, with the best iterate; without the bound it goes on
    // to the stretched arm in more.
    let mut arm = Arm::new(8);
    arm.neutral.fill(0.0);
    arm.keep_out = 0.0;
    let reach = arm.reach();
    arm.target = [1.5 * reach, 0.0];
    let free = {
        let mut solver = SqpSolver::for_problem(&arm, SqpOptions::default());
        let mut x = vec![0.3; 8];
        solver.solve(&mut arm, &mut x, SqpStart::Cold)
    };
    assert_eq!(free.status, SqpStatus::Unreachable, "{free:?}");
    let options = SqpOptions {
        elastic_iterations: 3,
        ..SqpOptions::default()
    };
    let mut solver = SqpSolver::for_problem(&arm, options);
    let mut x = vec![0.3; 8];
    let r = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    assert!(r.elastic);
    assert!(
        r.iterations < free.iterations,
        "{} vs {}",
        r.iterations,
        free.iterations
    );
    assert!(x.iter().all(|v| v.is_finite()));
    // A reachable target never enters elastic mode: the bound changes nothing.
    arm.target = [0.5 * reach, 0.2];
    let mut x = vec![0.3; 8];
    let ok = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert_eq!(ok.status, SqpStatus::Converged, "{ok:?}");
}

/// `min 0.5 |x|^2` on `[-5, 5]^2` with the inconsistent pair `x0 + x1 >= 3`, `x0 + x1 <= 1`,
/// then `m - 2` inequalities `x0 + t_k x1 >= -8` that hold with room to spare wherever
/// `|x| <= 5` (`|t_k| < 0.6`).
fn inconsistent_pair(m: usize) -> Closure<impl FnMut(&[f64], Out<'_>)> {
    Closure::new(
        2,
        0,
        m,
        vec![-5.0; 2],
        vec![5.0; 2],
        move |x: &[f64], (f, g, _, _, ci, ji): Out<'_>| {
            *f = 0.5 * (x[0] * x[0] + x[1] * x[1]);
            g[0] = x[0];
            g[1] = x[1];
            ci[0] = x[0] + x[1] - 3.0;
            ci[1] = 1.0 - x[0] - x[1];
            ji[..4].copy_from_slice(&[1.0, 1.0, -1.0, -1.0]);
            for k in 2..m {
                let t = (k as f64 - 17.0) / 30.0;
                ci[k] = x[0] + t * x[1] + 8.0;
                ji[2 * k] = 1.0;
                ji[2 * k + 1] = t;
            }
        },
    )
}

#[test]
fn inconsistent_inequalities_are_unreachable() {
    // x0 + x1 >= 3 and x0 + x1 <= 1: the closest points minimise the sum of violations (= 2).
    let mut p = inconsistent_pair(2);
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![0.0, 0.0];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    let total: f64 = solver.residual_ineq().iter().map(|v| -v).sum();
    assert!((total - 2.0).abs() < 1e-6, "{:?}", solver.residual_ineq());
    // Among the l1-closest points (1 <= x0 + x1 <= 3) the objective picks x0 = x1 = 0.5.
    assert!(
        (x[0] - 0.5).abs() < 1e-5 && (x[1] - 0.5).abs() < 1e-5,
        "{x:?}"
    );
}

#[test]
fn the_elastic_qp_starts_with_its_slacks_at_zero() {
    // The inconsistent pair of the test above beside 30 inequalities that hold with room to
    // spare: in elastic mode each of the 32 rows has a slack, and nearly all of them are zero
    // at the elastic QP's solution. Its working set starts with every slack at its bound, so
    // the dual method drops the two that must grow instead of adding thirty-odd bounds one
    // per iteration: the whole solve takes fewer QP iterations than there are slacks.
    const M: usize = 32;
    let mut p = inconsistent_pair(M);
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![0.0, 0.0];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    assert!(r.elastic);
    assert!(
        (x[0] - 0.5).abs() < 1e-5 && (x[1] - 0.5).abs() < 1e-5,
        "{x:?}"
    );
    assert!(r.qp_iterations < M, "{} QP iterations", r.qp_iterations);
}

#[test]
fn nan_input_gives_a_status() {
    let mut p = hs71_problem();
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![1.0, f64::NAN, 5.0, 1.0];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::InvalidInput);
    assert!(x[1].is_nan(), "x untouched");
    // Wrong length.
    let mut short = vec![1.0; 3];
    assert_eq!(
        solver.solve(&mut p, &mut short, SqpStart::Cold).status,
        SqpStatus::InvalidInput
    );
    // NaN bounds.
    let mut q = hs71_problem();
    q.lb[2] = f64::NAN;
    let mut x = vec![1.0, 5.0, 5.0, 1.0];
    assert_eq!(
        solver.solve(&mut q, &mut x, SqpStart::Cold).status,
        SqpStatus::InvalidInput
    );
    // Crossed bounds.
    q.lb[2] = 6.0;
    assert_eq!(
        solver.solve(&mut q, &mut x, SqpStart::Cold).status,
        SqpStatus::InvalidInput
    );
}

#[test]
fn nan_from_the_problem_gives_a_status() {
    // NaN everywhere: NumericalFailure at the starting point, finite report.
    let mut p = Closure::new(
        2,
        0,
        0,
        vec![-1.0; 2],
        vec![1.0; 2],
        |_x: &[f64], (f, g, _, _, _, _): Out<'_>| {
            *f = f64::NAN;
            g.fill(f64::NAN);
        },
    );
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![0.5, 0.5];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::NumericalFailure);
    assert!(x.iter().all(|v| v.is_finite()) && !r.objective.is_nan() && !r.kkt_residual.is_nan());
    // NaN only in part of the domain (x0 > 0.6): the line search backs off and converges.
    let mut q = Closure::new(
        2,
        0,
        0,
        vec![-2.0; 2],
        vec![2.0; 2],
        |x: &[f64], (f, g, _, _, _, _): Out<'_>| {
            if x[0] > 0.6 {
                *f = f64::NAN;
                g.fill(f64::NAN);
                return;
            }
            *f = (x[0] - 0.5).powi(2) + (x[1] + 0.25).powi(2);
            g[0] = 2.0 * (x[0] - 0.5);
            g[1] = 2.0 * (x[1] + 0.25);
        },
    );
    let mut solver = SqpSolver::for_problem(&q, SqpOptions::default());
    let mut x = vec![-2.0, 1.0];
    let r = solver.solve(&mut q, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
    assert!((x[0] - 0.5).abs() < 1e-6 && (x[1] + 0.25).abs() < 1e-6);
}

#[test]
fn time_budget_returns_best_iterate() {
    let mut arm = Arm::new(30);
    let mut opts = SqpOptions {
        time_budget_us: Some(0),
        ..SqpOptions::default()
    };
    let mut solver = SqpSolver::for_problem(&arm, opts);
    let mut x = vec![0.0; 30];
    let r = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::TimeLimit);
    assert!(x.iter().all(|v| v.is_finite()) && !r.objective.is_nan());
    // A budget that allows a few iterations: the best feasible-or-least-violating iterate
    // so far, never worse than the start.
    opts.time_budget_us = Some(300);
    solver.options = opts;
    let mut x = vec![0.0; 30];
    let start_violation = {
        let mut s = SqpSolver::for_problem(
            &arm,
            SqpOptions {
                max_iterations: 0,
                ..opts
            },
        );
        let mut x0 = x.clone();
        s.solve(&mut arm, &mut x0, SqpStart::Cold).max_violation
    };
    let r = solver.solve(&mut arm, &mut x, SqpStart::Cold);
    assert!(
        matches!(r.status, SqpStatus::TimeLimit | SqpStatus::Converged),
        "{r:?}"
    );
    assert!(r.max_violation <= start_violation);
}

#[test]
fn iteration_limit_is_reported() {
    let mut p = hs71_problem();
    let mut solver = SqpSolver::for_problem(
        &p,
        SqpOptions {
            max_iterations: 1,
            ..SqpOptions::default()
        },
    );
    let mut x = vec![1.0, 5.0, 5.0, 1.0];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::MaxIterations);
    assert_eq!(r.iterations, 1);
    assert!(x.iter().all(|v| v.is_finite()));
}

#[test]
fn line_search_does_not_request_derivatives_for_rejected_points() {
    let mut p = rosenbrock(vec![-2.0; 2], vec![2.0; 2]);
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![-1.2, 1.0];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Converged);
    assert_eq!(r.evaluations, p.calls);
    // One derivative evaluation per accepted point (plus the start), a few more for
    // second-order corrections / re-evaluations.
    assert!(
        p.derivative_calls < p.calls,
        "{} vs {}",
        p.derivative_calls,
        p.calls
    );
}

#[test]
fn derivatives_are_evaluated_with_a_trial_only_after_a_full_step() {
    use std::cell::RefCell;
    // Each evaluation (derivatives asked or not), and a mark at every accepted step.
    let log: RefCell<Vec<Option<bool>>> = RefCell::new(Vec::new());
    let mut p = rosenbrock(vec![-2.0; 2], vec![2.0; 2]);
    let mut solver = SqpSolver::for_problem(&p, SqpOptions::default());
    let mut x = vec![-1.2, 1.0];
    let mut recorder = |_: &IterationInfo| {
        log.borrow_mut().push(None);
        ControlFlow::Continue(())
    };
    // Wrap the problem so that each evaluation is logged.
    struct Logged<'a, P> {
        inner: &'a mut P,
        log: &'a RefCell<Vec<Option<bool>>>,
    }
    impl<P: NlpProblem> NlpProblem for Logged<'_, P> {
        fn dims(&self) -> (usize, usize, usize) {
            self.inner.dims()
        }
        fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
            self.inner.bounds(lb, ub)
        }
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
        ) {
            self.log.borrow_mut().push(Some(want_derivatives));
            self.inner
                .eval(x, want_derivatives, f, grad, c_eq, jac_eq, c_ineq, jac_ineq);
        }
    }
    let r = {
        let mut logged = Logged {
            inner: &mut p,
            log: &log,
        };
        solver.solve_with_progress(&mut logged, &mut x, SqpStart::Cold, &mut recorder)
    };
    assert_eq!(r.status, SqpStatus::Converged);
    // Split the log into line searches: the evaluations between two accepted steps.
    let log = log.into_inner();
    let mut searches: Vec<Vec<bool>> = Vec::new();
    let mut cur = Vec::new();
    for e in log {
        match e {
            Some(d) => cur.push(d),
            None => searches.push(std::mem::take(&mut cur)),
        }
    }
    // The first holds the starting point's evaluation only.
    assert_eq!(searches[0], vec![true]);
    let (mut backtracked, mut wasted) = (0, 0);
    for k in 1..searches.len() {
        let s = &searches[k];
        assert!(
            !s.is_empty() && s[s.len() - 1],
            "derivatives at the point taken: {s:?}"
        );
        // The full step was taken: evaluated with its derivatives, or values first and then
        // the derivatives at that same point.
        let prev = &searches[k - 1];
        let after_full_step = *prev == [true] || *prev == [false, true];
        for (i, &d) in s[..s.len() - 1].iter().enumerate() {
            if d {
                assert!(
                    i == 0 && after_full_step,
                    "derivatives at a rejected trial of search {k}: {s:?}"
                );
                wasted += 1;
            }
        }
        if s.len() > 1 {
            backtracked += 1;
        }
        if !after_full_step {
            assert!(!s[0], "values first after a backtrack: {s:?}");
        }
    }
    assert!(
        backtracked > 0,
        "the test needs line searches that backtrack"
    );
    assert!(wasted < backtracked, "{wasted} wasted of {backtracked}");
    assert_eq!(p.derivative_calls, searches.len() + wasted);
}

#[test]
fn initial_hessian_diagonal_is_used() {
    // A badly scaled quadratic: the exact diagonal Hessian converges in one step.
    struct Scaled;
    impl NlpProblem for Scaled {
        fn dims(&self) -> (usize, usize, usize) {
            (3, 0, 0)
        }
        fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
            lb.fill(-INF);
            ub.fill(INF);
        }
        fn eval(
            &mut self,
            x: &[f64],
            d: bool,
            f: &mut f64,
            g: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
        ) {
            let h = [1e4, 1.0, 1e-2];
            *f = (0..3).map(|i| 0.5 * h[i] * (x[i] - 1.0).powi(2)).sum();
            if d {
                for i in 0..3 {
                    g[i] = h[i] * (x[i] - 1.0);
                }
            }
        }
        fn initial_hessian_diagonal(&mut self, _x: &[f64], diag: &mut [f64]) -> bool {
            diag.copy_from_slice(&[1e4, 1.0, 1e-2]);
            true
        }
    }
    let mut solver = SqpSolver::for_problem(&Scaled, tight());
    let mut x = vec![0.0; 3];
    let r = solver.solve(&mut Scaled, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Converged);
    assert!(r.iterations <= 1, "{r:?}");
}

#[test]
fn a_full_initial_hessian_is_used_and_a_failed_one_falls_back_to_the_diagonal() {
    // A coupled, badly conditioned quadratic: with its exact Hessian as the initial matrix
    // one step reaches the minimum; a matrix that does not factorise leaves the diagonal.
    struct Coupled {
        full_ok: bool,
    }
    // Positive definite: leading minors 1e4, 199, 1.74.
    const H: [[f64; 3]; 3] = [[1e4, 99.0, 0.0], [99.0, 1.0, 0.005], [0.0, 0.005, 1e-2]];
    impl NlpProblem for Coupled {
        fn dims(&self) -> (usize, usize, usize) {
            (3, 0, 0)
        }
        fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
            lb.fill(-INF);
            ub.fill(INF);
        }
        fn eval(
            &mut self,
            x: &[f64],
            d: bool,
            f: &mut f64,
            g: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
        ) {
            let e: Vec<f64> = x.iter().map(|v| v - 1.0).collect();
            *f = 0.0;
            for i in 0..3 {
                let hi: f64 = (0..3).map(|j| H[i][j] * e[j]).sum();
                *f += 0.5 * e[i] * hi;
                if d {
                    g[i] = hi;
                }
            }
        }
        fn initial_hessian_diagonal(&mut self, _x: &[f64], diag: &mut [f64]) -> bool {
            diag.copy_from_slice(&[1e4, 1.0, 1e-2]);
            true
        }
        fn initial_hessian(&mut self, _x: &[f64], h: &mut [f64]) -> bool {
            for i in 0..3 {
                for j in 0..3 {
                    h[i * 3 + j] = if self.full_ok { H[i][j] } else { -1.0 };
                }
            }
            true
        }
    }
    let mut p = Coupled { full_ok: true };
    let mut solver = SqpSolver::for_problem(&p, tight());
    let mut x = vec![0.0; 3];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    assert_eq!(r.status, SqpStatus::Converged);
    assert!(r.iterations <= 1, "{r:?}");
    assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-6), "{x:?}");

    let mut p = Coupled { full_ok: false };
    let mut solver = SqpSolver::for_problem(&p, tight());
    let mut x = vec![0.0; 3];
    let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
    // The diagonal misses the coupling: many more steps (this quadratic's condition number
    // is about 1e8), the objective going down.
    assert!(
        r.iterations > 10,
        "the diagonal start needs more steps: {r:?}"
    );
    assert!(r.objective < 0.5 * 5099.555, "{r:?}");
}

#[test]
fn progress_reports_every_iteration_and_does_not_change_the_solve() {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let mut p = hs71_problem();
    let mut plain = SqpSolver::for_problem(&p, tight());
    let mut xa = x0;
    let ra = plain.solve(&mut p, &mut xa, SqpStart::Cold);
    assert_eq!(ra.status, SqpStatus::Converged);

    let mut seen: Vec<IterationInfo> = Vec::new();
    let mut observed = SqpSolver::for_problem(&p, tight());
    let mut xb = x0;
    let rb = observed.solve_with_progress(&mut p, &mut xb, SqpStart::Cold, &mut |it| {
        seen.push(*it);
        ControlFlow::Continue(())
    });
    // The same iterates: the callback only watches.
    assert_eq!(xa, xb);
    assert_eq!(
        (ra.iterations, ra.evaluations),
        (rb.iterations, rb.evaluations)
    );
    // The starting point, then one report per accepted step, in order.
    assert_eq!(seen.len(), rb.iterations + 1);
    for (k, it) in seen.iter().enumerate() {
        assert_eq!(it.iteration, k);
        assert!(it.objective.is_finite() && it.max_violation >= 0.0);
        assert!(k == 0 || it.step > 0.0, "iteration {k} took a step");
        assert!(k == 0 || it.elapsed_s >= seen[k - 1].elapsed_s);
    }
    assert_eq!(seen[0].step, 0.0);
    // x0 violates the equality (1 + 25 + 25 + 1 - 40 = 12).
    assert!((seen[0].max_violation - 12.0).abs() < 1e-12);
    let last = seen.last().unwrap();
    assert!((last.objective - rb.objective).abs() < 1e-12);
}

#[test]
fn progress_callback_can_cancel_with_the_best_iterate() {
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let mut p = hs71_problem();
    let mut solver = SqpSolver::for_problem(&p, tight());
    let mut x = x0;
    let mut calls = 0;
    let r = solver.solve_with_progress(&mut p, &mut x, SqpStart::Cold, &mut |it| {
        calls += 1;
        if it.iteration == 2 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    assert_eq!(r.status, SqpStatus::Cancelled);
    assert_eq!(r.iterations, 2);
    assert_eq!(calls, 3);
    // The returned point is an iterate within the bounds, reported with its values.
    assert!(x.iter().all(|v| (1.0..=5.0).contains(v)));
    assert!(r.objective.is_finite() && r.max_violation.is_finite());
    // Cancelling at the starting point returns it.
    let mut x = x0;
    let r = solver.solve_with_progress(&mut p, &mut x, SqpStart::Cold, &mut |_| {
        ControlFlow::Break(())
    });
    assert_eq!(r.status, SqpStatus::Cancelled);
    assert_eq!(r.iterations, 0);
    assert_eq!(x, x0);
}

/// The planar [`Arm`] with a steep separable wall `(q_i / L)^20` near each joint limit added to
/// its objective, with or without telling the solver the walls' curvature
/// ([`NlpProblem::known_curvature`]), and with or without an initial diagonal.
struct WalledArm {
    arm: Arm,
    known: bool,
    diagonal: bool,
}

const WALL_POWER: i32 = 20;

impl NlpProblem for WalledArm {
    fn dims(&self) -> (usize, usize, usize) {
        self.arm.dims()
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        self.arm.bounds(lb, ub);
    }
    fn eval(
        &mut self,
        q: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) {
        self.arm
            .eval(q, want_derivatives, f, grad, c_eq, jac_eq, c_ineq, jac_ineq);
        let l = self.arm.limit;
        for (i, &qi) in q.iter().enumerate() {
            let u = qi / l;
            *f += u.powi(WALL_POWER);
            if want_derivatives {
                grad[i] += WALL_POWER as f64 * u.powi(WALL_POWER - 1) / l;
            }
        }
    }
    fn initial_hessian_diagonal(&mut self, _x: &[f64], diag: &mut [f64]) -> bool {
        // The curvature of 0.5 |q - q_N|^2.
        diag.fill(1.0);
        self.diagonal
    }
    fn known_curvature(&mut self, x: &[f64], diag: &mut [f64]) -> bool {
        if !self.known {
            return false;
        }
        let (l, p) = (self.arm.limit, WALL_POWER as f64);
        for (d, &qi) in diag.iter_mut().zip(x) {
            *d = 1.0 + p * (p - 1.0) * (qi / l).powi(WALL_POWER - 2) / (l * l);
        }
        true
    }
}

#[test]
fn known_curvature_of_the_walls_reaches_the_same_optimum_in_fewer_iterations() {
    let n = 4;
    let mut iterations = [0; 2];
    let mut optima = Vec::new();
    for (k, known) in [false, true].into_iter().enumerate() {
        let mut arm = Arm::new(n);
        // Close to the base: the arm curls up, its joints well into their walls.
        arm.target = [0.6, 0.9];
        let mut p = WalledArm {
            arm,
            known,
            diagonal: true,
        };
        let mut solver = SqpSolver::for_problem(&p, tight());
        let mut x = vec![0.0; n];
        let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
        eprintln!("known {known}: {r:?}");
        assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
        assert_kkt(&mut p, &solver, &x, 1e-7);
        let wall = x.iter().map(|q| (q / 1.6).abs()).fold(0.0, f64::max);
        assert!(wall > 0.8, "no joint in its wall: {wall}");
        iterations[k] = r.iterations;
        optima.push((r.objective, x));
    }
    let ((f0, x0), (f1, x1)) = (&optima[0], &optima[1]);
    assert!((f0 - f1).abs() <= 1e-9 * (1.0 + f0.abs()), "{f0} vs {f1}");
    for i in 0..n {
        assert!(
            (x0[i] - x1[i]).abs() <= 1e-5,
            "q[{i}] {} vs {}",
            x0[i],
            x1[i]
        );
    }
    // 12 against 17 when written; the same with the feature off.
    assert!(
        4 * iterations[1] <= 3 * iterations[0],
        "iterations: {} with the known curvature, {} without",
        iterations[1],
        iterations[0]
    );
}

#[test]
fn without_an_initial_diagonal_the_known_curvature_is_the_first_matrix() {
    // The walled arm of the test above, its problem giving the walls' curvature but no
    // initial diagonal: the known curvature starts the structured matrix, and the solve
    // reaches the optimum of the plain solve.
    let n = 4;
    let mut optima = Vec::new();
    for (known, diagonal) in [(false, true), (true, false)] {
        let mut arm = Arm::new(n);
        arm.target = [0.6, 0.9];
        let mut p = WalledArm {
            arm,
            known,
            diagonal,
        };
        let mut solver = SqpSolver::for_problem(&p, tight());
        let mut x = vec![0.0; n];
        let r = solver.solve(&mut p, &mut x, SqpStart::Cold);
        assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
        assert_kkt(&mut p, &solver, &x, 1e-7);
        optima.push((r.objective, x));
    }
    let ((f0, x0), (f1, x1)) = (&optima[0], &optima[1]);
    assert!((f0 - f1).abs() <= 1e-9 * (1.0 + f0.abs()), "{f0} vs {f1}");
    let gap = x0
        .iter()
        .zip(x1)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(gap <= 1e-5, "postures {gap:e} apart");
}

/// Solves `p` from `x0` with the elastic QP over the selected slacks and over every slack:
/// the two must take the same steps (the held slacks' bound multipliers make the smaller
/// QP's solution the larger one's), up to the rounding of the two QPs: the same objective and
/// violation over the first ten iterations to 1e-9, and the same end point to `tol`. Returns
/// the selected solve's report and the variables of its last QP.
fn both_elastic_qps<P: NlpProblem>(p: &mut P, x0: &[f64], tol: f64) -> (SolveReport, usize) {
    let run = |select: bool, p: &mut P| {
        let options = SqpOptions {
            elastic_slack_selection: select,
            ..SqpOptions::default()
        };
        let mut solver = SqpSolver::for_problem(p, options);
        let mut x = x0.to_vec();
        let mut trace = Vec::new();
        let r = solver.solve_with_progress(p, &mut x, SqpStart::Cold, &mut |i| {
            trace.push((i.objective, i.max_violation, i.elastic));
            ControlFlow::Continue(())
        });
        (r, x, trace, solver.last_qp_variables())
    };
    let (selected, xs, ts, last) = run(true, p);
    let (every, xe, te, _) = run(false, p);
    assert_eq!(selected.status, every.status, "{selected:?} {every:?}");
    assert!(ts.iter().any(|t| t.2), "never elastic");
    for (k, (a, b)) in ts.iter().zip(&te).take(10).enumerate() {
        let close = |u: f64, v: f64| (u - v).abs() <= 1e-9 * (1.0 + u.abs());
        assert!(
            close(a.0, b.0) && close(a.1, b.1) && a.2 == b.2,
            "iteration {k}: {a:?} {b:?}"
        );
    }
    let gap = xs
        .iter()
        .zip(&xe)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(gap < tol, "end points {gap:e} apart");
    (selected, last)
}

#[test]
fn the_elastic_qp_over_the_selected_slacks_takes_the_same_steps() {
    // The inconsistent pair beside 30 rows with room to spare: 34 QP variables over every
    // slack; over the selected ones the two variables and the slacks of the pair.
    const M: usize = 32;
    let mut p = inconsistent_pair(M);
    let (r, last) = both_elastic_qps(&mut p, &[0.0, 0.0], 1e-9);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    assert!(r.elastic && last <= 2 + 2, "{last} variables");
    // A steep x0 + x1 >= 3 (ten times the slope) against x0 + x1 <= 1: a unit of the first's
    // violation costs ten of the second's, so the l1-closest points violate the second
    // (x = (1.5, 1.5)), whose slack is zero at the start and held there by the first QP
    // until its bound multiplier turns negative.
    let mut steep = Closure::new(
        2,
        0,
        2,
        vec![-5.0; 2],
        vec![5.0; 2],
        |x: &[f64], (f, g, _, _, ci, ji): Out<'_>| {
            *f = 0.5 * (x[0] * x[0] + x[1] * x[1]);
            g[0] = x[0];
            g[1] = x[1];
            ci[0] = 10.0 * (x[0] + x[1] - 3.0);
            ci[1] = 1.0 - x[0] - x[1];
            ji.copy_from_slice(&[10.0, 10.0, -1.0, -1.0]);
        },
    );
    let (r, _) = both_elastic_qps(&mut steep, &[0.0, 0.0], 1e-9);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    assert!((r.max_violation - 2.0).abs() < 1e-6, "{r:?}");
    // The unreachable arm: two equality rows and four slacks, two of them held at zero.
    let mut arm = Arm::new(8);
    arm.neutral.fill(0.0);
    arm.keep_out = 0.0;
    arm.target = [1.5 * arm.reach(), 0.0];
    let (r, last) = both_elastic_qps(&mut arm, &[0.3; 8], 1e-6);
    assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
    assert!(r.elastic && last < 8 + 4, "{last} variables");
}

#[test]
fn the_self_scaled_update_takes_a_long_arm_to_the_same_optima_sooner() {
    // A 24-link arm reaching four targets from straight: many more variables than rows, a
    // null space where the scaled identity is too stiff. The self-scaled update reaches the
    // same optima in fewer iterations in total.
    let mut plain = 0;
    let mut scaled = 0;
    for target in [[2.0, 3.0], [1.0, -2.0], [-3.0, 1.0], [0.5, 0.5]] {
        let mut arm = Arm::new(24);
        arm.target = target;
        let mut run = |self_scaling: bool| {
            let options = SqpOptions {
                self_scaling,
                ..SqpOptions::default()
            };
            let mut solver = SqpSolver::for_problem(&arm, options);
            let mut x = vec![0.0; 24];
            let r = solver.solve(&mut arm, &mut x, SqpStart::Cold);
            assert_eq!(r.status, SqpStatus::Converged, "{target:?}: {r:?}");
            assert_kkt(&mut arm, &solver, &x, 1e-5);
            r
        };
        let (a, b) = (run(false), run(true));
        assert!(
            (a.objective - b.objective).abs() < 1e-8 * (1.0 + a.objective),
            "{target:?}: {} vs {}",
            a.objective,
            b.objective
        );
        plain += a.iterations;
        scaled += b.iterations;
    }
    assert!(
        5 * scaled < 4 * plain,
        "{scaled} against {plain} iterations"
    );
}
