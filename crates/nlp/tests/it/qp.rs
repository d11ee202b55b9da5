//! Tests of the dense Goldfarb-Idnani QP solver.
#![allow(clippy::unwrap_used)]

use crate::common;

use common::{Lcg, qp_kkt_error, random_qp};
use nlp::qp::{ConstraintRef, QpHessian, QpOptions, QpProblem, QpSolver, QpStart, QpStatus};

const INF: f64 = f64::INFINITY;

fn spd(rng: &mut Lcg, n: usize) -> Vec<f64> {
    common::random_qp(rng, n, 0, 0).h
}

/// Solves `A x = b` by Gaussian elimination with partial pivoting (test oracle).
fn gauss_solve(mut a: Vec<f64>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i * n + c].abs().total_cmp(&a[j * n + c].abs()))
            .unwrap();
        for k in 0..n {
            a.swap(c * n + k, p * n + k);
        }
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r * n + c] / a[c * n + c];
            for k in c..n {
                a[r * n + k] -= f * a[c * n + k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r * n + k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r * n + r];
    }
    x
}

#[test]
fn unconstrained_is_minus_hinv_g() {
    let mut rng = Lcg::new(1);
    let n = 12;
    let h = spd(&mut rng, n);
    let g: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
    let lb = vec![-INF; n];
    let ub = vec![INF; n];
    let qp = QpProblem {
        hessian: QpHessian::Dense(&h),
        g: &g,
        a_eq: &[],
        b_eq: &[],
        a_ineq: &[],
        b_ineq: &[],
        lb: &lb,
        ub: &ub,
    };
    let mut s = QpSolver::new(n, 0, 0);
    assert_eq!(s.solve(&qp, QpStart::Cold), QpStatus::Optimal);
    let minus_g: Vec<f64> = g.iter().map(|v| -v).collect();
    let expect = gauss_solve(h.clone(), minus_g);
    for i in 0..n {
        assert!(
            (s.x()[i] - expect[i]).abs() < 1e-11,
            "{i}: {} vs {}",
            s.x()[i],
            expect[i]
        );
    }
    assert!(s.active_set().is_empty());
    let f: f64 = 0.5 * (0..n).map(|i| s.x()[i] * g[i]).sum::<f64>();
    assert!((s.objective() - f).abs() < 1e-11);
}

#[test]
fn diagonal_box_qp_is_clamped_newton_point() {
    // With diagonal H the box QP separates: x_i = clamp(-g_i / h_i, l_i, u_i).
    let mut rng = Lcg::new(2);
    let n = 30;
    let mut h = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    let mut lb = vec![0.0; n];
    let mut ub = vec![0.0; n];
    for i in 0..n {
        h[i * n + i] = rng.range(0.5, 3.0);
        g[i] = rng.range(-4.0, 4.0);
        lb[i] = rng.range(-1.0, 0.0);
        ub[i] = rng.range(0.0, 1.0);
    }
    let qp = QpProblem {
        hessian: QpHessian::Dense(&h),
        g: &g,
        a_eq: &[],
        b_eq: &[],
        a_ineq: &[],
        b_ineq: &[],
        lb: &lb,
        ub: &ub,
    };
    let mut s = QpSolver::new(n, 0, 0);
    assert_eq!(s.solve(&qp, QpStart::Cold), QpStatus::Optimal);
    for i in 0..n {
        let e = (-g[i] / h[i * n + i]).clamp(lb[i], ub[i]);
        assert!((s.x()[i] - e).abs() < 1e-13, "{i}");
        // Multiplier of an active lower bound: h x + g = lambda_l.
        if e == lb[i] {
            assert!((s.lambda_lower()[i] - (h[i * n + i] * e + g[i])).abs() < 1e-12);
        }
    }
}

#[test]
fn dense_box_qp_satisfies_kkt() {
    let mut rng = Lcg::new(3);
    let qp = random_qp(&mut rng, 40, 0, 0);
    let mut s = QpSolver::new(40, 0, 0);
    assert_eq!(s.solve(&qp.problem(), QpStart::Cold), QpStatus::Optimal);
    let (st, fe, du, co) = qp_kkt_error(
        &qp,
        s.x(),
        s.lambda_eq(),
        s.lambda_ineq(),
        s.lambda_lower(),
        s.lambda_upper(),
    );
    assert!(
        st < 1e-10 && fe < 1e-10 && du <= 0.0 && co < 1e-10,
        "{st} {fe} {du} {co}"
    );
    assert!(!s.active_set().is_empty());
}

#[test]
fn equality_constrained_matches_kkt_system() {
    let mut rng = Lcg::new(4);
    let (n, me) = (10, 4);
    let qp = random_qp(&mut rng, n, me, 0);
    let lb = vec![-INF; n];
    let ub = vec![INF; n];
    let p = QpProblem {
        lb: &lb,
        ub: &ub,
        ..qp.problem()
    };
    let mut s = QpSolver::new(n, me, 0);
    assert_eq!(s.solve(&p, QpStart::Cold), QpStatus::Optimal);
    // KKT system [H -A^T; A 0] [x; l] = [-g; b].
    let m = n + me;
    let mut k = vec![0.0; m * m];
    let mut rhs = vec![0.0; m];
    for i in 0..n {
        for j in 0..n {
            k[i * m + j] = qp.h[i * n + j];
        }
        for e in 0..me {
            k[i * m + n + e] = -qp.a_eq[e * n + i];
            k[(n + e) * m + i] = qp.a_eq[e * n + i];
        }
        rhs[i] = -qp.g[i];
    }
    rhs[n..n + me].copy_from_slice(&qp.b_eq);
    let sol = gauss_solve(k, rhs);
    for i in 0..n {
        assert!((s.x()[i] - sol[i]).abs() < 1e-10);
    }
    for e in 0..me {
        assert!((s.lambda_eq()[e] - sol[n + e]).abs() < 1e-9);
    }
}

#[test]
fn random_qps_satisfy_kkt_conditions() {
    let mut rng = Lcg::new(5);
    let mut solver = QpSolver::new(60, 8, 20);
    for trial in 0..40 {
        let n = 5 + (rng.next_u64() % 56) as usize;
        let me = (rng.next_u64() % 9) as usize;
        let mi = (rng.next_u64() % 21) as usize;
        let qp = random_qp(&mut rng, n, me.min(n - 1), mi);
        let status = solver.solve(&qp.problem(), QpStart::Cold);
        assert_eq!(status, QpStatus::Optimal, "trial {trial}");
        let (st, fe, du, co) = qp_kkt_error(
            &qp,
            solver.x(),
            solver.lambda_eq(),
            solver.lambda_ineq(),
            solver.lambda_lower(),
            solver.lambda_upper(),
        );
        assert!(
            st < 1e-9 && fe < 1e-9 && du <= 0.0 && co < 1e-9,
            "trial {trial}: {st} {fe} {du} {co}"
        );
        // Objective consistency.
        let x = solver.x();
        let mut f = 0.0;
        for i in 0..qp.n {
            f += qp.g[i] * x[i];
            for j in 0..qp.n {
                f += 0.5 * x[i] * qp.h[i * qp.n + j] * x[j];
            }
        }
        assert!(
            (f - solver.objective()).abs() < 1e-8 * (1.0 + f.abs()),
            "trial {trial}"
        );
    }
}

#[test]
fn warm_start_reproduces_solution_in_fewer_iterations() {
    let mut rng = Lcg::new(6);
    let qp = random_qp(&mut rng, 50, 5, 15);
    let mut s = QpSolver::new(50, 5, 15);
    assert_eq!(s.solve(&qp.problem(), QpStart::Cold), QpStatus::Optimal);
    let cold_iters = s.iterations();
    let x_cold = s.x().to_vec();
    assert!(cold_iters > 5);
    // Same problem from the previous active set: no iteration at all.
    assert_eq!(s.solve(&qp.problem(), QpStart::Previous), QpStatus::Optimal);
    assert_eq!(s.iterations(), 0);
    for i in 0..50 {
        assert!((s.x()[i] - x_cold[i]).abs() < 1e-10);
    }
    // Slightly perturbed linear term, reusing the factorisation.
    let ws = s.active_set().to_vec();
    let g2: Vec<f64> = qp.g.iter().map(|v| v + 0.01).collect();
    let p2 = QpProblem {
        hessian: QpHessian::Reuse,
        g: &g2,
        ..qp.problem()
    };
    assert_eq!(s.solve(&p2, QpStart::WorkingSet(&ws)), QpStatus::Optimal);
    let warm_iters = s.iterations();
    let x_warm = s.x().to_vec();
    assert_eq!(s.solve(&p2, QpStart::Cold), QpStatus::Optimal);
    assert!(
        warm_iters < s.iterations(),
        "{warm_iters} vs {}",
        s.iterations()
    );
    for i in 0..50 {
        assert!((s.x()[i] - x_warm[i]).abs() < 1e-9);
    }
}

#[test]
fn resolve_with_new_constants_equals_a_cold_solve() {
    // A QP that differs from the last one only in b_E and b_I (a second-order correction)
    // restarts from the last factorisation: the same solution as a cold solve of it, KKT to
    // rounding; after a solve that did not end Optimal it is a Previous start.
    let mut rng = Lcg::new(11);
    let mut hot = QpSolver::new(40, 6, 20);
    let mut cold = QpSolver::new(40, 6, 20);
    let (mut hot_iterations, mut cold_iterations, mut optimal) = (0, 0, 0);
    for trial in 0..30 {
        let n = 6 + (rng.next_u64() % 35) as usize;
        let me = (rng.next_u64() % 7) as usize;
        let mi = (rng.next_u64() % 21) as usize;
        let mut qp = random_qp(&mut rng, n, me.min(n - 1), mi);
        assert_eq!(hot.solve(&qp.problem(), QpStart::Cold), QpStatus::Optimal);
        for v in qp.b_eq.iter_mut().chain(qp.b_in.iter_mut()) {
            *v += rng.range(-0.05, 0.05);
        }
        let status = hot.solve(&qp.problem(), QpStart::Resolve);
        assert_eq!(
            status,
            cold.solve(&qp.problem(), QpStart::Cold),
            "trial {trial}"
        );
        if status != QpStatus::Optimal {
            continue;
        }
        optimal += 1;
        hot_iterations += hot.iterations();
        cold_iterations += cold.iterations();
        let (st, fe, du, co) = qp_kkt_error(
            &qp,
            hot.x(),
            hot.lambda_eq(),
            hot.lambda_ineq(),
            hot.lambda_lower(),
            hot.lambda_upper(),
        );
        assert!(
            st < 1e-9 && fe < 1e-9 && du <= 0.0 && co < 1e-9,
            "trial {trial}: {st} {fe} {du} {co}"
        );
        for i in 0..n {
            assert!(
                (hot.x()[i] - cold.x()[i]).abs() < 1e-8,
                "trial {trial}: x[{i}] {} against {}",
                hot.x()[i],
                cold.x()[i]
            );
        }
        assert!((hot.objective() - cold.objective()).abs() < 1e-8 * (1.0 + cold.objective().abs()));
    }
    assert!(optimal >= 20, "{optimal} of 30 optimal");
    assert!(
        2 * hot_iterations < cold_iterations,
        "{hot_iterations} against {cold_iterations}"
    );
    // After an infeasible solve the factorisation is not reused.
    let qp = random_qp(&mut rng, 4, 0, 0);
    let (lb, ub) = (vec![1.0, -INF, -INF, -INF], vec![INF; 4]);
    let a = [1.0, 0.0, 0.0, 0.0];
    let bad = QpProblem {
        a_ineq: &a,
        b_ineq: &[2.0],
        lb: &lb,
        ub: &ub,
        ..qp.problem()
    };
    let ub_bad = [1.5, INF, INF, INF];
    let bad = QpProblem { ub: &ub_bad, ..bad };
    let mut s = QpSolver::new(4, 0, 1);
    assert_eq!(s.solve(&bad, QpStart::Cold), QpStatus::Infeasible);
    let good = QpProblem {
        b_ineq: &[1.2],
        ..bad
    };
    assert_eq!(s.solve(&good, QpStart::Resolve), QpStatus::Optimal);
    assert!(
        s.x()[0] >= 1.2 - 1e-12 && s.x()[0] <= 1.5 + 1e-12,
        "{:?}",
        s.x()
    );
}

#[test]
fn arbitrary_working_sets_are_repaired() {
    // A warm start with wrong constraints (negative multipliers) still ends optimal.
    let mut rng = Lcg::new(7);
    let qp = random_qp(&mut rng, 20, 2, 8);
    let mut s = QpSolver::new(20, 2, 8);
    assert_eq!(s.solve(&qp.problem(), QpStart::Cold), QpStatus::Optimal);
    let x_ref = s.x().to_vec();
    let mut ws: Vec<usize> = (0..20)
        .map(|k| ConstraintRef::Upper(k).encode(2, 8))
        .collect();
    ws.extend((0..8).map(|j| ConstraintRef::Ineq(j).encode(2, 8)));
    ws.push(9999);
    ws.push(0);
    assert_eq!(
        s.solve(&qp.problem(), QpStart::WorkingSet(&ws)),
        QpStatus::Optimal
    );
    for i in 0..20 {
        assert!((s.x()[i] - x_ref[i]).abs() < 1e-9);
    }
}

#[test]
fn degenerate_and_dependent_constraints() {
    // Duplicated equality, an equality equal to a sum of others, a duplicated inequality,
    // bounds that coincide with an inequality, and a fixed variable.
    let n = 4;
    let h: Vec<f64> = (0..n * n)
        .map(|k| if k % (n + 1) == 0 { 2.0 } else { 0.0 })
        .collect();
    let g = [-10.0, -10.0, -10.0, -10.0];
    let a_eq = [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 2.0, 2.0, 0.0, 0.0];
    let b_eq = [1.0, 1.0, 2.0];
    let a_in = [
        -1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0,
    ];
    let b_in = [-0.25, -0.25, -0.5]; // x0 <= 0.25 (twice), x2 <= 0.5
    let lb = [-INF, -INF, -INF, 1.5];
    let ub = [INF, INF, 0.5, 1.5];
    let qp = QpProblem {
        hessian: QpHessian::Dense(&h),
        g: &g,
        a_eq: &a_eq,
        b_eq: &b_eq,
        a_ineq: &a_in,
        b_ineq: &b_in,
        lb: &lb,
        ub: &ub,
    };
    let mut s = QpSolver::new(n, 3, 3);
    assert_eq!(s.solve(&qp, QpStart::Cold), QpStatus::Optimal);
    let x = s.x();
    assert!((x[0] - 0.25).abs() < 1e-12 && (x[1] - 0.75).abs() < 1e-12);
    assert!((x[2] - 0.5).abs() < 1e-12 && (x[3] - 1.5).abs() < 1e-12);
    // Stationarity with the reported multipliers.
    let (le, li, ll, lu) = (
        s.lambda_eq(),
        s.lambda_ineq(),
        s.lambda_lower(),
        s.lambda_upper(),
    );
    for i in 0..n {
        let mut r = 2.0 * x[i] + g[i];
        for e in 0..3 {
            r -= a_eq[e * n + i] * le[e];
        }
        for k in 0..3 {
            r -= a_in[k * n + i] * li[k];
        }
        r -= ll[i] - lu[i];
        assert!(r.abs() < 1e-10, "{i}: {r}");
    }
    // Inconsistent dependent equalities are infeasible.
    let b_bad = [1.0, 1.0, 3.0];
    let bad = QpProblem { b_eq: &b_bad, ..qp };
    assert_eq!(s.solve(&bad, QpStart::Cold), QpStatus::Infeasible);
}

#[test]
fn infeasible_problems_are_detected() {
    let n = 3;
    let h = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let g = [0.0; 3];
    let lb = [-1.0; 3];
    let ub = [1.0; 3];
    // x0 + x1 >= 3 with x in [-1, 1]^3.
    let a_in = [1.0, 1.0, 0.0];
    let qp = QpProblem {
        hessian: QpHessian::Dense(&h),
        g: &g,
        a_eq: &[],
        b_eq: &[],
        a_ineq: &a_in,
        b_ineq: &[3.0],
        lb: &lb,
        ub: &ub,
    };
    let mut s = QpSolver::new(n, 1, 1);
    assert_eq!(s.solve(&qp, QpStart::Cold), QpStatus::Infeasible);
    // Equality outside the box.
    let qp2 = QpProblem {
        a_eq: &[1.0, 0.0, 0.0],
        b_eq: &[10.0],
        a_ineq: &[],
        b_ineq: &[],
        ..qp
    };
    assert_eq!(s.solve(&qp2, QpStart::Cold), QpStatus::Infeasible);
    // Crossed bounds.
    let qp3 = QpProblem {
        lb: &[0.0, 2.0, 0.0],
        ub: &[1.0, 1.0, 1.0],
        a_eq: &[],
        b_eq: &[],
        a_ineq: &[],
        b_ineq: &[],
        ..qp
    };
    assert_eq!(s.solve(&qp3, QpStart::Cold), QpStatus::Infeasible);
}

#[test]
fn bad_input_gives_a_status() {
    let h = [1.0, 0.0, 0.0, 1.0];
    let lb = [-1.0; 2];
    let ub = [1.0; 2];
    let mut s = QpSolver::new(2, 0, 0);
    let nan_g = QpProblem {
        hessian: QpHessian::Dense(&h),
        g: &[f64::NAN, 0.0],
        a_eq: &[],
        b_eq: &[],
        a_ineq: &[],
        b_ineq: &[],
        lb: &lb,
        ub: &ub,
    };
    assert_eq!(s.solve(&nan_g, QpStart::Cold), QpStatus::InvalidInput);
    let hn = [f64::NAN, 0.0, 0.0, 1.0];
    let nan_h = QpProblem {
        hessian: QpHessian::Dense(&hn),
        g: &[0.0, 0.0],
        ..nan_g
    };
    assert_eq!(s.solve(&nan_h, QpStart::Cold), QpStatus::NotConvex);
    let indef = [1.0, 2.0, 2.0, 1.0];
    let ind = QpProblem {
        hessian: QpHessian::Dense(&indef),
        ..nan_h
    };
    assert_eq!(s.solve(&ind, QpStart::Cold), QpStatus::NotConvex);
    let wrong_len = QpProblem {
        g: &[0.0, 0.0, 0.0],
        hessian: QpHessian::Dense(&h),
        ..nan_h
    };
    assert_eq!(s.solve(&wrong_len, QpStart::Cold), QpStatus::InvalidInput);
    let mut fresh = QpSolver::new(2, 0, 0);
    let reuse = QpProblem {
        hessian: QpHessian::Reuse,
        ..ind
    };
    assert_eq!(fresh.solve(&reuse, QpStart::Cold), QpStatus::InvalidInput);
    assert!(s.x().iter().all(|v| v.is_finite()));
}

#[test]
fn inverse_hessian_input_matches_dense() {
    let mut rng = Lcg::new(8);
    let qp = random_qp(&mut rng, 25, 3, 6);
    let mut s = QpSolver::new(25, 3, 6);
    assert_eq!(s.solve(&qp.problem(), QpStart::Cold), QpStatus::Optimal);
    let x = s.x().to_vec();
    let hinv = s.inverse_hessian().unwrap().to_vec();
    let p = QpProblem {
        hessian: QpHessian::Inverse(&hinv),
        ..qp.problem()
    };
    let mut s2 = QpSolver::with_options(25, 3, 6, QpOptions::default());
    assert_eq!(s2.solve(&p, QpStart::Cold), QpStatus::Optimal);
    for i in 0..25 {
        assert!((s2.x()[i] - x[i]).abs() < 1e-11);
    }
}

#[test]
fn iteration_limit_is_reported() {
    let mut rng = Lcg::new(9);
    let qp = random_qp(&mut rng, 30, 0, 10);
    let mut s = QpSolver::with_options(
        30,
        0,
        10,
        QpOptions {
            max_iterations: 2,
            ..QpOptions::default()
        },
    );
    assert_eq!(
        s.solve(&qp.problem(), QpStart::Cold),
        QpStatus::MaxIterations
    );
    assert!(s.x().iter().all(|v| v.is_finite()));
}

#[test]
fn passed_deadline_stops_the_solve() {
    let mut rng = Lcg::new(9);
    let qp = random_qp(&mut rng, 30, 0, 10);
    let mut s = QpSolver::new(30, 0, 10);
    assert_eq!(s.solve(&qp.problem(), QpStart::Cold), QpStatus::Optimal);
    let needed = s.iterations();
    assert!(
        needed > nlp::qp::DEADLINE_CHECK_EVERY,
        "the test needs a longer solve ({needed} iterations)"
    );
    let past = std::time::Instant::now();
    assert_eq!(
        s.solve_with_deadline(&qp.problem(), QpStart::Cold, Some(past)),
        QpStatus::TimeLimit
    );
    assert_eq!(s.iterations(), nlp::qp::DEADLINE_CHECK_EVERY);
    assert!(s.x().iter().all(|v| v.is_finite()));
    // A deadline far away changes nothing.
    let later = past + std::time::Duration::from_secs(3600);
    assert_eq!(
        s.solve_with_deadline(&qp.problem(), QpStart::Cold, Some(later)),
        QpStatus::Optimal
    );
    assert_eq!(s.iterations(), needed);
}

#[test]
fn smaller_problems_fit_a_larger_workspace() {
    let mut rng = Lcg::new(10);
    let mut s = QpSolver::new(30, 4, 4);
    for n in [3, 30, 7] {
        let qp = random_qp(&mut rng, n, 2, 4);
        assert_eq!(s.solve(&qp.problem(), QpStart::Previous), QpStatus::Optimal);
        let (st, fe, _, co) = qp_kkt_error(
            &qp,
            s.x(),
            s.lambda_eq(),
            s.lambda_ineq(),
            s.lambda_lower(),
            s.lambda_upper(),
        );
        assert!(st < 1e-9 && fe < 1e-9 && co < 1e-9);
    }
}
