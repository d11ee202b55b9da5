//! The fibre-bundle prediction of a muscle solid's state against the uniaxial stress of the
//! Blemker material written out here from its published form, and the pointwise-penalty
//! solve started from it against the bundle and the mean-dilatation solve.

use muscle::fem::force_length::MuscleProblem;
use muscle::fem::fusiform::{MuscleEntry, build_fusiform};
use muscle::fem::output::sample_stress;
use muscle::fem::{FemOptions, FemWorkspace, MuscleMaterial, Quadrature, SolveStatus, Volumetric};

/// Nominal stress (Pa) of incompressible uniaxial tension along the fibres, lateral stretch
/// `lambda^(-1/2)`: the neo-Hookean matrix `mu (lambda - lambda^-2)` and the fibre term
/// `sigma_max (f_p + alpha f_a)` (`lambda_ofl = 1`), with Blemker's passive exponential
/// `f_p = P1 (exp(P2 (lambda - 1)) - 1)` for `1 < lambda < lambda*`, continued linearly
/// (`P3 lambda + P4`) beyond `lambda* = 1.4`, and active parabolas
/// `f_a = 1 - 4 (1 - lambda)^2` for `0.6 < lambda < 1.4`, `9 (lambda - 1.6)^2` up to 1.6 (the
/// project's reference file `data/muscle_fe_blemker2005.toml`, with
/// `sigma_max = 3e5 Pa`, `P1 = 0.05`, `P2 = 6.6`, and `mu = 500 Pa`). Only for stretches in
/// (0.6, 1.6).
fn uniaxial_nominal_stress(lambda: f64, alpha: f64) -> f64 {
    assert!(lambda > 0.6 && lambda < 1.6, "outside the formula's range");
    let (p1, p2, star) = (0.05, 6.6, 1.4);
    let fp = if lambda <= 1.0 {
        0.0
    } else if lambda < star {
        p1 * ((p2 * (lambda - 1.0)).exp() - 1.0)
    } else {
        let p3 = p1 * p2 * (p2 * (star - 1.0)).exp();
        let p4 = p1 * ((p2 * (star - 1.0)).exp() - 1.0) - p3 * star;
        p3 * lambda + p4
    };
    let fa = if lambda < 1.4 {
        1.0 - 4.0 * (1.0 - lambda).powi(2)
    } else {
        9.0 * (lambda - 1.6).powi(2)
    };
    500.0 * (lambda - 1.0 / (lambda * lambda)) + 3.0e5 * (fp + alpha * fa)
}

fn problem(cross: usize, axial: usize, cylinder: bool, volumetric: Volumetric) -> MuscleProblem {
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let mut spec = entry.spec(cross, axial);
    if cylinder {
        spec.end_radius_m = spec.belly_radius_m;
    }
    let muscle = build_fusiform(&spec).expect("solid");
    let options = FemOptions {
        volumetric,
        quadrature: Quadrature::Reduced,
        ..FemOptions::default()
    };
    MuscleProblem::new(muscle, MuscleMaterial::default(), options).expect("model")
}

#[test]
fn bundle_prediction_of_a_cylinder_is_homogeneous_uniaxial_tension() {
    // A cylinder's sections are all alike, so every fibre takes the muscle's stretch, the
    // tension is the area times the uniaxial nominal stress, and the control points move
    // by the homogeneous map (axial stretch lambda, lateral lambda^(-1/2)).
    let p = problem(2, 10, true, Volumetric::Pointwise);
    let spec = p.muscle.spec;
    let area = std::f64::consts::PI * spec.belly_radius_m.powi(2);
    for (stretch, alpha) in [(1.2, 0.0), (1.1, 0.5), (0.9, 0.5), (1.05, 1.0)] {
        let b = p.predict(stretch, alpha).expect("a prediction");
        let expected = area * uniaxial_nominal_stress(stretch, alpha);
        assert!(
            (b.tension_n - expected).abs() < 1e-4 * expected.abs(),
            "stretch {stretch}, activation {alpha}: {} N against {expected} N",
            b.tension_n
        );
        assert!((b.belly_fibre_stretch - stretch).abs() < 1e-6, "{b:?}");
        assert!((b.end_fibre_stretch - stretch).abs() < 1e-6, "{b:?}");
        let solid = &p.model.solid;
        let [nu, nv, nw] = solid.counts;
        let axis = p.muscle.axis;
        for k in 0..nw {
            for j in 0..nv {
                for i in 0..nu {
                    let a = solid.index([i, j, k]);
                    let x = solid.point(a);
                    let z: f64 = (0..3).map(|c| x[c] * axis[c]).sum();
                    // The end faces keep their sections (clamped), the others contract.
                    let lateral = if k == 0 || k == nw - 1 {
                        1.0
                    } else {
                        stretch.powf(-0.5)
                    };
                    for c in 0..3 {
                        let offset = x[c] - z * axis[c];
                        let want = (stretch - 1.0) * z * axis[c] + (lateral - 1.0) * offset;
                        assert!(
                            (b.u[3 * a + c] - want).abs() < 1e-6 * p.muscle.rest_length_m,
                            "point {a} component {c}: {} against {want}",
                            b.u[3 * a + c]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn bundle_prediction_balances_the_tension_across_the_fusiform_sections() {
    // The biceps' ends have half the belly's area, so at one tension they stretch more;
    // each section's area times its nominal stress is the one tension.
    let p = problem(2, 10, false, Volumetric::Pointwise);
    let spec = p.muscle.spec;
    let area = |r: f64| std::f64::consts::PI * r * r;
    let b = p.predict(1.1, 0.5).expect("a prediction");
    assert!(
        b.end_fibre_stretch > 1.1 && b.belly_fibre_stretch < 1.1,
        "stretched ends, shortened belly: {b:?}"
    );
    for (r, lambda) in [
        (spec.belly_radius_m, b.belly_fibre_stretch),
        (spec.end_radius_m, b.end_fibre_stretch),
    ] {
        let t = area(r) * uniaxial_nominal_stress(lambda, 0.5);
        assert!(
            (t - b.tension_n).abs() < 1e-3 * b.tension_n,
            "section of radius {r} m at stretch {lambda}: {t} N against {} N",
            b.tension_n
        );
    }
    // Out of the stretches the bundle's sections can take, or bad inputs: no prediction.
    assert!(p.predict(3.0, 0.5).is_none());
    assert!(p.predict(f64::NAN, 0.5).is_none());
    assert!(p.predict(1.1, 1.5).is_none());
}

#[test]
fn pointwise_solve_from_the_prediction_keeps_the_volume_and_agrees_with_mean_dilatation() {
    // 110 % stretch, 50 % activation, on a solid of 4 x 4 x 26 control points. The
    // pointwise penalty solved from the bundle prediction converges, its tension agrees
    // with the mean dilatation's (solved from rest) and with the bundle's, and it keeps the
    // volume where the element-constant pressure does not: the largest |det F - 1| over the
    // samples is less than half the mean dilatation's. (The samples at the section's four
    // corners are left out: the rational disk's map is singular there.)
    let pw = problem(2, 24, false, Volumetric::Pointwise);
    let mut ws = FemWorkspace::new(&pw.model);
    let prediction = pw.predict(1.1, 0.5).expect("a prediction");
    let report = pw
        .solve_from_prediction(&mut ws, 1.1, 0.5)
        .expect("the prediction inverts no element");
    assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
    assert_eq!(report.load_steps, 1, "{report:?}");
    let t_pw = pw.tension_n(&ws);
    let grid = [5, 5, 13];
    let volume_error = |field: &muscle::fem::output::StressField| {
        field
            .interior
            .iter()
            .filter(|s| {
                let edge = |x: f64| !(0.05..=0.95).contains(&x);
                !(edge(s.xi[0]) && edge(s.xi[1]))
            })
            .map(|s| (s.j - 1.0).abs())
            .fold(0.0f64, f64::max)
    };
    let err_pw = volume_error(&sample_stress(&pw.model, &ws, grid));
    // The workspace's external forces are its own again (zero here).
    assert!(ws.f_ext.iter().all(|&f| f == 0.0));
    assert_eq!(ws.load_factor, 0.0);

    let md = problem(2, 24, false, Volumetric::MeanDilatation);
    let mut ws_md = FemWorkspace::new(&md.model);
    let report_md = md.solve_state(&mut ws_md, 1.1, 0.5);
    assert_eq!(report_md.status, SolveStatus::Converged, "{report_md:?}");
    let t_md = md.tension_n(&ws_md);
    let err_md = volume_error(&sample_stress(&md.model, &ws_md, grid));
    assert!(
        err_pw < 0.5 * err_md && err_pw < 0.1,
        "largest |det F - 1|: pointwise {err_pw}, mean dilatation {err_md}"
    );
    assert!(
        (t_pw - t_md).abs() < 0.01 * t_md,
        "pointwise {t_pw} N, mean dilatation {t_md} N"
    );
    assert!(
        (t_pw - prediction.tension_n).abs() < 0.02 * t_pw,
        "pointwise {t_pw} N, bundle {} N",
        prediction.tension_n
    );

    // `solve_state` takes the same path for the pointwise penalty, from any workspace.
    ws.u.iter_mut().for_each(|u| *u = 1e-3);
    let again = pw.solve_state(&mut ws, 1.1, 0.5);
    assert_eq!(again.status, SolveStatus::Converged, "{again:?}");
    assert!((pw.tension_n(&ws) - t_pw).abs() < 1e-6 * t_pw);
}
