//! Static optimization: the founding paper's table, the KKT conditions of the QP, torque
//! equality at the solution, over-capacity torques and bad input.

use muscle::static_opt::{
    ActivationProblem, ActivationStatus, PAPER_EXAMPLE_TORQUES_NM, paper_example,
};

#[test]
fn paper_example_matches_the_published_activations() {
    // Founding paper: "Bracialis 0.303, Brachioradialis 0.186, Bicep Long 0.445, Bicep Short
    // 0.384, Tricep Lateral 0, Tricep Long 0, Tricep Medial 0, Pronator Teres 0, Supinator
    // 0.093, Anconeus 0."
    let published = [0.303, 0.186, 0.445, 0.384, 0.0, 0.0, 0.0, 0.0, 0.093, 0.0];
    let r = paper_example().solve(&PAPER_EXAMPLE_TORQUES_NM);
    assert_eq!(r.status, ActivationStatus::Solved);
    for (i, (a, p)) in r.activations.iter().zip(published).enumerate() {
        assert!(
            (a - p).abs() <= 0.005,
            "muscle {i}: {a:.4} vs published {p}"
        );
    }
}

/// Checks the KKT conditions of min sum a^2 s.t. C a = T, 0 <= a <= 1 at `a` with the
/// multipliers `lambda` of the torque equations: the reduced gradient
/// `g_i = 2 a_i - (C^T lambda)_i` vanishes for free muscles, is >= 0 at a_i = 0 and <= 0 at
/// a_i = 1; and the torques are met.
fn check_kkt(p: &ActivationProblem, a: &[f64], lambda: &[f64], torques: &[f64]) {
    let (n, m) = (p.n(), p.axes.len());
    for j in 0..m {
        let t: f64 = (0..n).map(|i| p.coefficients[j * n + i] * a[i]).sum();
        assert!(
            (t - torques[j]).abs() < 1e-9,
            "axis {j}: produced {t} vs {}",
            torques[j]
        );
    }
    for i in 0..n {
        assert!((0.0..=1.0).contains(&a[i]));
        let g = 2.0 * a[i]
            - (0..m)
                .map(|j| p.coefficients[j * n + i] * lambda[j])
                .sum::<f64>();
        if a[i] > 1e-9 && a[i] < 1.0 - 1e-9 {
            assert!(g.abs() < 1e-8, "stationarity at muscle {i}: {g}");
        } else if a[i] <= 1e-9 {
            assert!(
                g >= -1e-8,
                "dual feasibility at the lower bound, muscle {i}: {g}"
            );
        } else {
            assert!(
                g <= 1e-8,
                "dual feasibility at the upper bound, muscle {i}: {g}"
            );
        }
    }
}

#[test]
fn kkt_conditions_hold_on_the_paper_example_and_random_torques() {
    let p = paper_example();
    let r = p.solve(&PAPER_EXAMPLE_TORQUES_NM);
    check_kkt(
        &p,
        &r.activations,
        &r.torque_multipliers,
        &PAPER_EXAMPLE_TORQUES_NM,
    );
    for (w, e) in [
        (0.5, 5.0),
        (0.0, 20.0),
        (-0.5, 3.0),
        (0.3, -2.0),
        (0.2, 25.0),
    ] {
        let r = p.solve(&[w, e]);
        assert_eq!(r.status, ActivationStatus::Solved, "{w} {e}");
        check_kkt(&p, &r.activations, &r.torque_multipliers, &[w, e]);
    }
}

#[test]
fn over_capacity_reports_the_joint_and_its_residual() {
    let p = paper_example();
    // The elbow flexors together give at most about 40 N·m here; ask for 100.
    let r = p.solve(&[0.0, 100.0]);
    assert_eq!(r.status, ActivationStatus::OverCapacity);
    assert!(r.over_capacity_axes.contains(&"elbow".to_owned()));
    assert!(
        r.activations
            .iter()
            .all(|a| a.is_finite() && (0.0..=1.0).contains(a))
    );
    let elbow_max: f64 = (0..10).map(|i| p.coefficients[10 + i].max(0.0)).sum();
    assert!(
        (r.residuals_nm[1] - (100.0 - elbow_max)).abs() < 1e-3,
        "residual {}",
        r.residuals_nm[1]
    );
}

#[test]
fn bad_input_is_a_status() {
    let p = paper_example();
    assert_eq!(p.solve(&[1.0]).status, ActivationStatus::InvalidInput);
    assert_eq!(
        p.solve(&[f64::NAN, 1.0]).status,
        ActivationStatus::InvalidInput
    );
}
