//! Property test: the QP solver never hands out NaN, whatever the (finite) random problem,
//! including badly scaled, degenerate and infeasible ones, and its optimal points satisfy
//! the KKT conditions on well-scaled problems.
#![allow(clippy::unwrap_used)]

use crate::common;

use common::{Lcg, qp_kkt_error, random_qp};
use nlp::qp::{QpSolver, QpStart, QpStatus};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn random_qps_never_give_nan(
        seed in any::<u64>(),
        n in 1usize..24,
        me in 0usize..5,
        mi in 0usize..10,
        h_exp in -6i32..7,
        g_exp in -6i32..7,
        duplicate_rows in any::<bool>(),
        zero_row in any::<bool>(),
        crossed_box in any::<bool>(),
        warm in any::<bool>(),
    ) {
        let mut rng = Lcg::new(seed);
        let me = me.min(n);
        let mut qp = random_qp(&mut rng, n, me, mi);
        let (hs, gs) = (10f64.powi(h_exp), 10f64.powi(g_exp));
        qp.h.iter_mut().for_each(|v| *v *= hs);
        qp.g.iter_mut().for_each(|v| *v *= gs);
        if duplicate_rows && mi >= 2 {
            let row: Vec<f64> = qp.a_in[..n].to_vec();
            qp.a_in[n..2 * n].copy_from_slice(&row);
            qp.b_in[1] = qp.b_in[0] + rng.range(-1.0, 1.0);
        }
        if zero_row && me >= 1 {
            qp.a_eq[..n].fill(0.0);
            qp.b_eq[0] = if rng.uniform() < 0.5 { 0.0 } else { 1.0 };
        }
        if crossed_box && n >= 1 {
            qp.lb[0] = 1.0;
            qp.ub[0] = 0.0;
        }
        let mut solver = QpSolver::new(24, 5, 10);
        let status = solver.solve(&qp.problem(), QpStart::Cold);
        let check = |solver: &QpSolver| {
            prop_assert!(solver.x().iter().all(|v| v.is_finite()));
            prop_assert!(!solver.objective().is_nan());
            for l in [solver.lambda_eq(), solver.lambda_ineq(), solver.lambda_lower(), solver.lambda_upper()] {
                prop_assert!(l.iter().all(|v| v.is_finite()));
            }
            Ok(())
        };
        check(&solver)?;
        if crossed_box {
            prop_assert_eq!(status, QpStatus::Infeasible);
        }
        if warm {
            let again = solver.solve(&qp.problem(), QpStart::Previous);
            check(&solver)?;
            if status == QpStatus::Optimal {
                prop_assert_eq!(again, QpStatus::Optimal);
            }
        }
        // Well-scaled, non-degenerate instances are feasible by construction: they must be
        // solved to KKT accuracy.
        if h_exp.abs() <= 2 && g_exp.abs() <= 2 && !duplicate_rows && !zero_row && !crossed_box {
            prop_assert_eq!(status, QpStatus::Optimal);
            let (st, fe, du, co) = qp_kkt_error(
                &qp, solver.x(), solver.lambda_eq(), solver.lambda_ineq(), solver.lambda_lower(), solver.lambda_upper());
            let scale = 1.0 + 100.0 * hs.max(gs);
            prop_assert!(st < 1e-8 * scale && fe < 1e-8 && du <= 0.0 && co < 1e-8 * scale, "{} {} {} {}", st, fe, du, co);
        }
    }
}
