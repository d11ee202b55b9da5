//! Thelen (2003) curves: their defining identities, and the isometric equilibrium balances
//! fiber and tendon.

use muscle::hill::{Thelen2003, ThelenForceVelocity, force_velocity_sigmoid};

fn muscle() -> Thelen2003 {
    Thelen2003 {
        max_isometric_force: 800.0,
        optimal_fiber_length: 0.13,
        tendon_slack_length: 0.14,
        pennation_angle_at_optimal: 0.2,
        max_contraction_velocity: 10.0,
        fmax_tendon_strain: 0.033,
        fmax_muscle_strain: 0.6,
        kshape_active: 0.5,
        kshape_passive: 4.0,
    }
}

#[test]
fn curves_have_their_defining_values() {
    let m = muscle();
    assert_eq!(m.active_force_length(1.0), 1.0);
    assert!((m.active_force_length(1.5) - (-0.25f64 / 0.5).exp()).abs() < 1e-15);
    // Passive: exp(k (l - 1) / e0) / exp(k) reaches 1 at l = 1 + e0, then continues linearly.
    assert!((m.passive_force_length(1.6) - 1.0).abs() < 1e-12);
    let slope = (m.passive_force_length(1.7) - m.passive_force_length(1.65)) / 0.05;
    assert!((slope - 4.0 / 0.6).abs() < 1e-9);
    // Tendon: 0.001 (1 + e) when slack, F_toe + 0.001 (1 + e) at the end of the toe region,
    // continuous there.
    assert!((m.tendon_force_strain(-0.01) - 0.001 * 0.99).abs() < 1e-15);
    let e_toe = 0.609 * 0.033;
    let below = m.tendon_force_strain(e_toe - 1e-12);
    let above = m.tendon_force_strain(e_toe + 1e-12);
    assert!(
        (below - above).abs() < 1e-9 && (below - (0.333333 + 0.001 * (1.0 + e_toe))).abs() < 1e-9
    );
    // Pennation at constant thickness: l sin(a) = l_o sin(a_o).
    let a = m.pennation(0.11);
    assert!((0.11 * a.sin() - 0.13 * 0.2f64.sin()).abs() < 1e-15);
    assert_eq!(force_velocity_sigmoid(0.04), 0.9);
}

#[test]
fn the_isometric_equilibrium_balances_fiber_and_tendon() {
    let m = muscle();
    for l_mt in [0.2, 0.25, 0.27, 0.3, 0.33] {
        for a in [0.0, 0.3, 1.0] {
            let e = m.isometric_equilibrium(a, l_mt);
            let n = e.fiber_length / m.optimal_fiber_length;
            let fiber = 800.0
                * (a * m.active_force_length(n) + m.passive_force_length(n))
                * e.pennation.cos();
            assert!(
                (fiber - e.tendon_force).abs() < 1e-6,
                "l_mt {l_mt} a {a}: fiber {fiber} tendon {}",
                e.tendon_force
            );
            let l_t = l_mt - e.fiber_length * e.pennation.cos();
            assert!(l_t >= m.tendon_slack_length - 1e-12);
        }
    }
    assert_eq!(
        m.isometric_equilibrium(1.0, 0.1).tendon_force,
        0.0,
        "shorter than the slack tendon"
    );
    assert_eq!(m.isometric_equilibrium(1.0, f64::NAN).tendon_force, 0.0);
    // The capacity is the full-activation equilibrium times the velocity factor.
    let iso = m.isometric_equilibrium(1.0, 0.27).tendon_force;
    let v = -0.2f64.cos() * 0.1 / (10.0 * 0.13);
    assert!((m.capacity(0.27, 0.1) - iso * force_velocity_sigmoid(v)).abs() < 1e-9);
}

#[test]
fn millard_curves_pass_through_their_knots() {
    use muscle::hill::Millard2012;
    let m = Millard2012::new(600.0, 0.12, 0.2, 0.1, 10.0, 0.1);
    assert!((m.active_force_length(1.0) - 1.0).abs() < 1e-12);
    for x in [0.4441, 1.8123, 0.3, 2.0] {
        assert!(
            m.active_force_length(x).abs() < 1e-12,
            "f_L({x}) = {}",
            m.active_force_length(x)
        );
    }
    assert!((m.force_velocity(0.0) - 1.0).abs() < 1e-12);
    assert!(
        (m.force_velocity(1.0) - 1.4).abs() < 1e-12 && (m.force_velocity(2.0) - 1.4).abs() < 1e-12
    );
    assert!(m.force_velocity(-1.0).abs() < 1e-12);
    // Smooth and increasing through the isometric point, slope 5 there.
    let h = 1e-6;
    let slope = (m.force_velocity(h) - m.force_velocity(-h)) / (2.0 * h);
    assert!((slope - 5.0).abs() < 1e-4, "slope {slope}");
    let mut prev = m.force_velocity(-1.0);
    for k in 1..=200 {
        let v = -1.0 + k as f64 / 100.0;
        let f = m.force_velocity(v);
        assert!(f >= prev - 1e-12, "f_V decreases at {v}");
        prev = f;
    }
    // Undamped fibers keep the curve's floor of 0.1.
    let undamped = Millard2012::new(600.0, 0.12, 0.2, 0.1, 10.0, 0.0);
    assert!((undamped.active_force_length(0.3) - 0.1).abs() < 1e-12);
    // The capacity: F_max f_L f_V cos(a) with the constant-thickness fiber.
    let (l_mt, v_mt) = (0.33, 0.05);
    let h = 0.12 * 0.1f64.sin();
    let l_m = (h * h + (l_mt - 0.2f64).powi(2)).sqrt();
    let cos_a = (1.0 - (h / l_m).powi(2)).sqrt();
    let expected =
        600.0 * m.active_force_length(l_m / 0.12) * m.force_velocity(v_mt * cos_a / 1.2) * cos_a;
    assert!((m.capacity(l_mt, v_mt) - expected).abs() < 1e-9);
}

/// Thelen (2003) eqs. (6) and (7) written forwards: the lengthening speed of a fiber force
/// `x = f_V` at activation `a`, continued linearly beyond `threshold F_len`.
fn thelen_speed(fv: &ThelenForceVelocity, a: f64, x: f64) -> f64 {
    let c = 0.25 + 0.75 * a;
    let b = |x: f64| {
        if x <= 1.0 {
            1.0 + x / fv.af
        } else {
            (2.0 + 2.0 / fv.af) * (fv.flen - x) / (fv.flen - 1.0)
        }
    };
    let x0 = fv.extrapolation_threshold * fv.flen;
    if x < x0 {
        c * (x - 1.0) / b(x)
    } else {
        let h = 1e-7;
        let u0 = c * (x0 - 1.0) / b(x0);
        let slope = (u0 - c * (x0 - h - 1.0) / b(x0 - h)) / h;
        u0 + slope * (x - x0)
    }
}

#[test]
fn thelen_force_velocity_inverts_thelens_equations() {
    let fv = ThelenForceVelocity {
        af: 0.3,
        flen: 1.8,
        extrapolation_threshold: 0.95,
    };
    for a in [0.05, 0.5, 1.0] {
        assert!((fv.multiplier(a, 0.0) - 1.0).abs() < 1e-15);
        let c = 0.25 + 0.75 * a;
        assert_eq!(fv.multiplier(a, -c), 0.0, "no force at v = -c");
        assert_eq!(fv.multiplier(a, -2.0 * c), 0.0);
        // Shortening, lengthening and the extrapolated lengthening branch.
        for x in [0.02, 0.3, 0.9, 1.0, 1.2, 1.6, 1.70, 1.72, 1.9, 2.5] {
            let v = thelen_speed(&fv, a, x);
            let back = fv.multiplier(a, v);
            assert!(
                (back - x).abs() < 1e-6 * x.max(1.0),
                "a {a}, f_V {x}: speed {v} gives back {back}"
            );
        }
        // Increasing and continuous (the steepest slope, at v = 0+ and a = 0.05, is 30).
        let mut last = 0.0;
        for k in 0..=4000 {
            let v = -1.2 + k as f64 * 0.001;
            let f = fv.multiplier(a, v);
            assert!(
                f >= last - 1e-12 && f - last < 0.05,
                "a {a}, v {v}: {last} -> {f}"
            );
            last = f;
        }
    }
}
