//! First-order optimality of the real posture problem at the solver's solution, checked from
//! `PostureProblem::evaluate` (not from the solver's own residual): stationarity
//! `∇f = J_E^T λ_E + J_I^T λ_I + z_l - z_u`, primal feasibility, dual feasibility and
//! complementarity, with the multipliers `solve_posture` reports.

use std::sync::Arc;

use glam::DVec3;
use optim::benchmarks::cold_problem;
use optim::ik::{PostureSolution, solve_posture};
use optim::posture::{PointRef, PostureConstraint, PostureProblem, Priority};
use optim::sqp::{SqpOptions, SqpStatus};
use skeleton::kinematics::{body_point_in_world, forward_kinematics};
use skeleton::sample_models::human_p50m;
use skeleton::{Data, Model};

/// Largest stationarity, primal, dual and complementarity errors of `sol` for `problem`.
fn kkt_errors(problem: &mut PostureProblem, sol: &PostureSolution) -> [f64; 4] {
    let (n, me, mi) = (problem.n(), problem.m_eq(), problem.m_ineq());
    let q = &sol.q;
    let mut f = 0.0;
    let (mut g, mut ce, mut ci) = (vec![0.0; n], vec![0.0; me], vec![0.0; mi]);
    let (mut je, mut ji) = (vec![0.0; me * n], vec![0.0; mi * n]);
    problem
        .evaluate(q, true, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji)
        .expect("evaluate");
    let (mut lb, mut ub) = (vec![0.0; n], vec![0.0; n]);
    problem.bounds(&mut lb, &mut ub);
    let m = &sol.multipliers;
    assert_eq!(
        (m.eq.len(), m.ineq.len(), m.lower.len(), m.upper.len()),
        (me, mi, n, n)
    );
    let mut stationarity: f64 = 0.0;
    for i in 0..n {
        let mut r = g[i] - m.lower[i] + m.upper[i];
        for j in 0..me {
            r -= m.eq[j] * je[j * n + i];
        }
        for j in 0..mi {
            r -= m.ineq[j] * ji[j * n + i];
        }
        stationarity = stationarity.max(r.abs());
    }
    let mut primal: f64 = ce.iter().fold(0.0, |a, c| a.max(c.abs()));
    primal = ci.iter().fold(primal, |a, c| a.max(-c));
    for i in 0..n {
        primal = primal.max(lb[i] - q[i]).max(q[i] - ub[i]);
    }
    let dual = m
        .ineq
        .iter()
        .chain(&m.lower)
        .chain(&m.upper)
        .fold(0.0f64, |a, l| a.max(-l));
    let mut comp: f64 = 0.0;
    for j in 0..mi {
        comp = comp.max((m.ineq[j] * ci[j]).abs());
    }
    for i in 0..n {
        if m.lower[i] != 0.0 {
            comp = comp.max((m.lower[i] * (q[i] - lb[i])).abs());
        }
        if m.upper[i] != 0.0 {
            comp = comp.max((m.upper[i] * (ub[i] - q[i])).abs());
        }
    }
    [stationarity, primal, dual, comp]
}

fn assert_kkt(what: &str, problem: PostureProblem, q0: &[f64]) {
    let (sol, mut problem) = solve_posture(problem, q0, SqpOptions::default());
    assert_eq!(
        sol.report.status,
        SqpStatus::Converged,
        "{what}: {:?}",
        sol.report
    );
    let [st, pr, du, co] = kkt_errors(&mut problem, &sol);
    assert!(
        st < 1e-6 && pr < 1e-8 && du == 0.0 && co < 1e-8,
        "{what}: stationarity {st:.1e}, primal {pr:.1e}, dual {du:.1e}, complementarity {co:.1e}"
    );
}

#[test]
fn reachable_four_target_solutions_satisfy_kkt() {
    let model = Arc::new(human_p50m());
    for seed in [1, 4, 7] {
        let p = cold_problem(&model, seed, 0.25).expect("problem");
        assert_kkt(&format!("seed {seed}"), p, &model.neutral);
    }
}

fn at(m: &Model, d: &Data, name: &str) -> (PointRef, DVec3) {
    (
        PointRef::named(m, name).expect("point"),
        body_point_in_world(m, d, m.point_index(name).expect("point")),
    )
}

/// The right palm into the chest and into the belly with `pins` held where they stand and
/// collision pairs constrained from `margin_m` at the start: each solve converges to a KKT
/// point with an inequality (a self-collision pair) active.
fn assert_palm_into_trunk_kkt(pins: &[&str], margin_m: f64) {
    let model = Arc::new(human_p50m());
    let m = &*model;
    let mut d = Data::new(m);
    forward_kinematics(m, &mut d, &m.neutral).expect("fk");
    for target in [DVec3::new(0.12, 0.0, 1.21), DVec3::new(0.12, 0.05, 1.08)] {
        let mut p = PostureProblem::new(model.clone());
        for pin in pins {
            let (point, target) = at(m, &d, pin);
            p.constraints.push(PostureConstraint::Target {
                point,
                target,
                priority: Priority::Hard,
            });
        }
        let (hand, _) = at(m, &d, "r_palm");
        p.constraints.push(PostureConstraint::Target {
            point: hand,
            target,
            priority: Priority::Soft,
        });
        p.options.collision_margin_m = margin_m;
        let (sol, mut problem) = solve_posture(p, &m.neutral, SqpOptions::default());
        assert_eq!(sol.report.status, SqpStatus::Converged, "{:?}", sol.report);
        let active = sol.multipliers.ineq.iter().filter(|&&l| l > 0.0).count();
        assert!(active > 0, "{target}: no self-collision row is active");
        let [st, pr, du, co] = kkt_errors(&mut problem, &sol);
        assert!(
            st < 1e-6 && pr < 1e-8 && du == 0.0 && co < 1e-8,
            "{target}: stationarity {st:.1e}, primal {pr:.1e}, dual {du:.1e}, \
             complementarity {co:.1e}"
        );
    }
}

#[test]
fn solutions_with_active_self_collision_satisfy_kkt() {
    // Heels, head top and left palm pinned; the right palm reaches into the chest or the belly:
    // the arm meets the trunk spheres, so self-collision inequalities are active.
    assert_palm_into_trunk_kkt(&["l_heel", "r_heel", "head_top", "l_palm"], 0.1);
}

#[test]
fn solutions_after_the_hand_crossed_the_trunk_satisfy_kkt() {
    // Only the heels pinned and no pair constrained at the start (margin 0): the first
    // solution passes the arm through the trunk, the pairs it crosses are required, and the
    // later solves start from the last solution with its quasi-Newton matrix. They must end
    // at KKT points with those pairs active (a solution that still crosses a pair is not
    // Converged).
    assert_palm_into_trunk_kkt(&["l_heel", "r_heel"], 0.0);
}
