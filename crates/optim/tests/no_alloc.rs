//! The solvers must not allocate inside `solve` once built (they run inside a frame loop).
//! A counting global allocator checks it. It counts only the allocations of the thread that
//! switched counting on, so the test harness's own threads cannot disturb the count.
#![allow(clippy::unwrap_used)]

// The random QPs of the nlp crate's tests (the solvers live there; this test also checks the
// posture problem and the IK session, hence it stays here with its counting allocator).
#[path = "../../nlp/tests/it/common/mod.rs"]
mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{Lcg, random_qp};
use optim::qp::{QpHessian, QpProblem, QpSolver, QpStart, QpStatus};
use optim::sqp::{NlpProblem, SqpSolver, SqpStart, SqpStatus};

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// Allocations (and reallocations) this thread made while counting: per thread, so
    /// that tests running side by side (each counting on its own thread) do not see each
    /// other's.
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

struct CountingAlloc;

// SAFETY: every call is forwarded unchanged to the system allocator; the counter has no
// effect on the memory handed out.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

/// Counts the allocations this thread makes while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = COUNT.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(Cell::get) - before
}

/// Equality outside the box when `unreachable`, else a reachable circle constraint.
struct Circle {
    unreachable: bool,
}

impl NlpProblem for Circle {
    fn dims(&self) -> (usize, usize, usize) {
        (3, 1, 1)
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(-2.0);
        ub.fill(2.0);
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
        let r = if self.unreachable { 10.0 } else { 1.0 };
        *f = (x[0] - 1.0).powi(2) + x[1].powi(2) + 0.5 * x[2].powi(2);
        c_eq[0] = x[0] * x[0] + x[1] * x[1] - r;
        c_ineq[0] = x[1] + x[2] - 0.1;
        if want_derivatives {
            grad.copy_from_slice(&[2.0 * (x[0] - 1.0), 2.0 * x[1], x[2]]);
            jac_eq.copy_from_slice(&[2.0 * x[0], 2.0 * x[1], 0.0]);
            jac_ineq.copy_from_slice(&[0.0, 1.0, 1.0]);
        }
    }
}

#[test]
fn solve_does_not_allocate() {
    // The counter sees this thread's allocations.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))),
        1
    );
    // QP, dense and inverse Hessian, cold and warm.
    let mut rng = Lcg::new(11);
    let qp = random_qp(&mut rng, 40, 4, 10);
    let mut solver = QpSolver::new(40, 4, 10);
    assert_eq!(
        solver.solve(&qp.problem(), QpStart::Cold),
        QpStatus::Optimal
    );
    let hinv = solver.inverse_hessian().unwrap().to_vec();
    let inverse = QpProblem {
        hessian: QpHessian::Inverse(&hinv),
        ..qp.problem()
    };
    let mut statuses = [QpStatus::InvalidInput; 4];
    let n = allocations_in(|| {
        statuses = [
            solver.solve(&qp.problem(), QpStart::Cold),
            solver.solve(&qp.problem(), QpStart::Previous),
            solver.solve(&inverse, QpStart::Cold),
            solver.solve(&inverse, QpStart::Previous),
        ];
    });
    assert_eq!(n, 0, "QP allocated {n} times");
    assert!(
        statuses.iter().all(|s| *s == QpStatus::Optimal),
        "{statuses:?}"
    );

    // SQP: normal mode, warm starts, elastic mode and back.
    let mut p = Circle { unreachable: false };
    let mut sqp = SqpSolver::new(3, 1, 1);
    let mut x = [0.3, 0.2, 0.1];
    let mut reports = Vec::with_capacity(5);
    let n = allocations_in(|| {
        let r1 = sqp.solve(&mut p, &mut x, SqpStart::Cold);
        let r2 = sqp.solve(&mut p, &mut x, SqpStart::WarmWithHessian);
        p.unreachable = true;
        let r3 = sqp.solve(&mut p, &mut x, SqpStart::Warm);
        let r4 = sqp.solve(&mut p, &mut x, SqpStart::WarmWithHessian);
        p.unreachable = false;
        let r5 = sqp.solve(&mut p, &mut x, SqpStart::Warm);
        // Capacity reserved above: pushing does not allocate.
        reports.extend([r1, r2, r3, r4, r5]);
    });
    assert_eq!(n, 0, "SQP allocated {n} times");
    let [r1, r2, r3, r4, r5] = [reports[0], reports[1], reports[2], reports[3], reports[4]];
    assert_eq!(r1.status, SqpStatus::Converged, "{r1:?}");
    assert_eq!(r2.status, SqpStatus::Converged, "{r2:?}");
    assert_eq!(r3.status, SqpStatus::Unreachable, "{r3:?}");
    assert_eq!(r4.status, SqpStatus::Unreachable, "{r4:?}");
    assert_eq!(r5.status, SqpStatus::Converged, "{r5:?}");
}

#[test]
fn balance_rows_and_ik_frames_do_not_allocate() {
    use glam::DVec3;
    use optim::ik::IkSession;
    use optim::posture::{BALANCE_MARGIN_M, Balance, PointRef, PostureConstraint, PostureProblem};
    use optim::sqp::SqpOptions;
    use skeleton::kinematics::forward_kinematics;
    use std::sync::Arc;

    let model = Arc::new(skeleton::sample_models::human_p50m());
    let m = &*model;
    let mut d = skeleton::Data::new(m);
    forward_kinematics(m, &mut d, &m.neutral).unwrap();
    let at = |n: &str| {
        let p = PointRef::named(m, n).unwrap();
        (
            p,
            d.world_from_joint[p.joint].transform_point3(p.point_in_joint),
        )
    };
    let mut p = PostureProblem::new(model.clone());
    for n in ["l_heel", "r_heel"] {
        let (pt, x) = at(n);
        p.constraints.push(PostureConstraint::pin(pt, x));
    }
    let (palm, x) = at("r_palm");
    p.constraints.push(PostureConstraint::target(
        palm,
        x + DVec3::new(0.3, 0.0, 0.2),
    ));
    let feet: Vec<PointRef> = ["l_heel", "l_ball", "r_heel", "r_ball"]
        .iter()
        .map(|n| at(n).0)
        .collect();
    p.balance = Balance::on_supports(
        &d,
        &feet,
        BALANCE_MARGIN_M,
        vec![(palm, DVec3::new(5.0, 0.0, -80.0))],
    );
    assert!(p.balance.is_some());
    p.prepare(&m.neutral).unwrap();
    let (n, me, mi) = (p.n(), p.m_eq(), p.m_ineq());
    let (mut f, mut g) = (0.0, vec![0.0; n]);
    let (mut ce, mut je) = (vec![0.0; me], vec![0.0; me * n]);
    let (mut ci, mut ji) = (vec![0.0; mi], vec![0.0; mi * n]);
    let q = m.neutral.clone();
    let count = allocations_in(|| {
        p.evaluate(&q, true, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji)
            .unwrap();
        p.evaluate(
            &q, false, &mut f, &mut g, &mut ce, &mut je, &mut ci, &mut ji,
        )
        .unwrap();
    });
    assert_eq!(
        count, 0,
        "evaluate with balance rows allocated {count} times"
    );
    // The IK session's frames, the target moving each frame.
    let mut s = IkSession::new(p, &q, SqpOptions::default());
    s.set_budget_us(1_000_000);
    let _ = s.solve_frame();
    let mut frames = 0;
    let count = allocations_in(|| {
        for k in 0..5 {
            s.set_target(2, x + DVec3::new(0.3 + 0.01 * k as f64, 0.0, 0.2));
            let _ = s.solve_frame();
            frames += 1;
        }
    });
    assert_eq!(frames, 5);
    assert_eq!(
        count, 0,
        "IK frames with balance rows allocated {count} times"
    );
}
