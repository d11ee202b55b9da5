//! The isogeometric muscle solver against analytic solutions and identities: uniaxial
//! stretch of a cube (analytic neo-Hookean and fibre stress), the patch test on a distorted
//! NURBS block, the convergence rate of a manufactured solution under h-refinement,
//! quadratic convergence of Newton, the tangent against finite differences of the residual,
//! and the qualitative force-extension behaviour of the founding paper's Fig. 18.

use muscle::fem::force_length::{MuscleProblem, force_length_curves};
use muscle::fem::fusiform::{FIBRE_DIRECTION, MuscleEntry, build_fusiform};
use muscle::fem::material::{FibreStretch, MuscleMaterial, piola_and_tangent};
use muscle::fem::output::{face_reaction, sample_stress};
use muscle::fem::{
    FemModel, FemOptions, FemWorkspace, LoadCase, Quadrature, SolveStatus, Volumetric, assemble,
    block, solve,
};

/// Analytic uniaxial stretch `lambda` along the fibre direction x of the penalty form
/// `W = mu/2 (I1~ - 3) + W_f(lambda_f) + kappa/2 (ln J)^2`, lateral faces traction-free:
/// `F = diag(lambda, s, s)`, `J = lambda s^2`, `I1 = lambda^2 + 2 s^2`, `h = dW_f/dlambda_f`.
/// With the full fibre stretch `lambda_f = lambda` (the default), the fibre's Cauchy stress
/// is `h lambda / J` along x only:
/// `sigma_xx = mu J^(-5/3) (lambda^2 - I1/3) + h lambda / J + kappa ln J / J`,
/// `sigma_yy = mu J^(-5/3) (s^2 - I1/3) + kappa ln J / J = 0`.
/// With the isochoric stretch `lambda_f = lambda~ = J^(-1/3) lambda`, it is deviatoric:
/// `sigma_xx = ... + 2/(3J) lambda~ h + ...`, `sigma_yy = ... - 1/(3J) lambda~ h + ... = 0`.
/// Returns `(s, sigma_xx)`.
fn analytic_uniaxial(mat: &MuscleMaterial, lambda: f64, alpha: f64) -> (f64, f64) {
    let sig = |s: f64| {
        let j = lambda * s * s;
        let i1 = lambda * lambda + 2.0 * s * s;
        let isochoric = mat.fibre_stretch == FibreStretch::Isochoric;
        let lt = if isochoric {
            j.powf(-1.0 / 3.0) * lambda
        } else {
            lambda
        };
        let h = if mat.sigma_max_pa != 0.0 {
            mat.fibre_dw(lt, alpha).0
        } else {
            0.0
        };
        let vol = mat.kappa_pa * j.ln() / j;
        let m = mat.mu_pa * j.powf(-5.0 / 3.0);
        let (fx, fy) = if isochoric {
            (2.0 / (3.0 * j) * lt * h, -lt * h / (3.0 * j))
        } else {
            (h * lambda / j, 0.0)
        };
        (
            m * (lambda * lambda - i1 / 3.0) + fx + vol,
            m * (s * s - i1 / 3.0) + fy + vol,
        )
    };
    let (mut lo, mut hi) = (0.2, 2.0);
    assert!(sig(lo).1 < 0.0 && sig(hi).1 > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if sig(mid).1 > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let s = 0.5 * (lo + hi);
    (s, sig(s).0)
}

fn uniaxial_cube(mat: MuscleMaterial, vol: Volumetric, lambda: f64, alpha: f64) {
    let l = 0.02;
    let solid = block([l; 3], 2, [2, 2, 2]).expect("block");
    let [nu, nv, nw] = solid.counts;
    let mut fixed = vec![false; 3 * solid.n_points()];
    let mut prescribed = vec![0.0; fixed.len()];
    let mut right = Vec::new();
    let mut top_y = Vec::new();
    for k in 0..nw {
        for j in 0..nv {
            for i in 0..nu {
                let a = solid.index([i, j, k]);
                if i == 0 {
                    fixed[3 * a] = true;
                }
                if i == nu - 1 {
                    fixed[3 * a] = true;
                    prescribed[3 * a] = (lambda - 1.0) * l;
                    right.push(a);
                }
                if j == 0 {
                    fixed[3 * a + 1] = true;
                }
                if k == 0 {
                    fixed[3 * a + 2] = true;
                }
                if j == nv - 1 {
                    top_y.push(a);
                }
            }
        }
    }
    let options = FemOptions {
        volumetric: vol,
        ..FemOptions::default()
    };
    let model = FemModel::with_fixed_dofs(solid, 0, mat, options, fixed).expect("model");
    let mut ws = FemWorkspace::new(&model);
    let report = solve(
        &model,
        &mut ws,
        &LoadCase {
            prescribed_m: prescribed,
            activation: alpha,
            load_factor: 0.0,
        },
    );
    assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
    let (s, sxx) = analytic_uniaxial(&mat, lambda, alpha);
    // Lateral stretch: every control point of the y = L face moved to s L.
    for &a in &top_y {
        let y = l + ws.u[3 * a + 1];
        assert!((y / l - s).abs() < 1e-9, "lateral stretch {} vs {s}", y / l);
    }
    // Reaction on the moved face over the deformed area = sigma_xx.
    let r = face_reaction(&ws, &right);
    let area = (s * l) * (s * l);
    assert!(
        (r[0] / area - sxx).abs() < 1e-7 * sxx.abs().max(1.0),
        "sigma_xx from reaction {} vs analytic {sxx}",
        r[0] / area
    );
    // Sampled Cauchy stress is uniform and equal.
    let field = sample_stress(&model, &ws, [3, 3, 3]);
    for smp in &field.interior {
        assert!((smp.cauchy_pa[0][0] - sxx).abs() < 1e-7 * sxx.abs().max(1.0));
        assert!(smp.cauchy_pa[1][1].abs() < 1e-7 * sxx.abs().max(1.0));
        // To the solver's relative tolerance (`rtol` 1e-9).
        assert!(
            (smp.fibre_stretch - lambda).abs() < 1e-9,
            "fibre stretch {} vs {lambda}",
            smp.fibre_stretch
        );
    }
}

#[test]
fn cube_in_uniaxial_stretch_matches_the_analytic_neo_hookean_stress() {
    // Compressible enough that the lateral contraction differs visibly from 1/sqrt(lambda).
    let mat = MuscleMaterial::neo_hookean(1.0e3, 4.0e3);
    for &lambda in &[1.3, 0.8] {
        uniaxial_cube(mat, Volumetric::Pointwise, lambda, 0.0);
        uniaxial_cube(mat, Volumetric::MeanDilatation, lambda, 0.0);
    }
}

#[test]
fn cube_in_uniaxial_stretch_matches_the_analytic_fibre_stress() {
    // The full muscle material, fibres along the stretch, passive and active.
    for fibre_stretch in [FibreStretch::Full, FibreStretch::Isochoric] {
        let mat = MuscleMaterial {
            kappa_pa: 2.0e6,
            fibre_stretch,
            ..MuscleMaterial::default()
        };
        uniaxial_cube(mat, Volumetric::MeanDilatation, 1.15, 0.0);
        uniaxial_cube(mat, Volumetric::MeanDilatation, 1.15, 0.7);
        uniaxial_cube(mat, Volumetric::Pointwise, 0.9, 1.0);
    }
}

/// Runs the patch test on `solid` (all boundary control points prescribed by the linear
/// field) and returns the largest control-point error relative to the largest displacement.
fn patch_error(solid: &muscle::nurbs::Solid, vol: Volumetric) -> f64 {
    patch_error_with(solid, vol, Quadrature::default())
}

/// [`patch_error`] with the quadrature rule `quadrature`.
fn patch_error_with(solid: &muscle::nurbs::Solid, vol: Volumetric, quadrature: Quadrature) -> f64 {
    let grad_u = [[0.12, -0.05, 0.03], [0.02, -0.08, 0.06], [-0.04, 0.05, 0.1]];
    let shift = [0.001, -0.002, 0.0005];
    let exact = |x: [f64; 3]| {
        let mut u = shift;
        for i in 0..3 {
            for k in 0..3 {
                u[i] += grad_u[i][k] * x[k];
            }
        }
        u
    };
    let options = FemOptions {
        volumetric: vol,
        quadrature,
        ..FemOptions::default()
    };
    let mat = MuscleMaterial::neo_hookean(800.0, 2.0e4);
    let probe = FemModel::new(solid.clone(), 2, mat, options, &[]).expect("model");
    let boundary = probe.boundary_points();
    let model = FemModel::new(solid.clone(), 2, mat, options, &boundary).expect("model");
    let mut prescribed = vec![0.0; model.n_dofs()];
    for &a in &boundary {
        let u = exact(model.solid.point(a));
        prescribed[3 * a..3 * a + 3].copy_from_slice(&u);
    }
    let mut ws = FemWorkspace::new(&model);
    let report = solve(
        &model,
        &mut ws,
        &LoadCase {
            prescribed_m: prescribed,
            activation: 0.0,
            load_factor: 0.0,
        },
    );
    assert_eq!(report.status, SolveStatus::Converged);
    let (mut err, mut size) = (0.0f64, 0.0f64);
    for a in 0..model.solid.n_points() {
        let u = exact(model.solid.point(a));
        for c in 0..3 {
            err = err.max((ws.u[3 * a + c] - u[c]).abs());
            size = size.max(u[c].abs());
        }
    }
    err / size
}

#[test]
fn patch_test_reproduces_a_linear_displacement_field_exactly_on_an_affine_patch() {
    // A sheared box with non-uniform knots (control points at the Greville abscissae, so the
    // map is affine and Gauss quadrature integrates the weak form exactly): elements of
    // different sizes and shapes; the linear field must be reproduced to round-off.
    let knots = [
        vec![0.0, 0.0, 0.0, 0.15, 0.5, 0.6, 1.0, 1.0, 1.0],
        vec![0.0, 0.0, 0.0, 0.7, 1.0, 1.0, 1.0],
        vec![0.0, 0.0, 0.0, 0.3, 0.45, 1.0, 1.0, 1.0],
    ];
    let g: Vec<Vec<f64>> = knots
        .iter()
        .map(|k| muscle::nurbs::basis::greville(2, k))
        .collect();
    let mut pts = Vec::new();
    for &z in &g[2] {
        for &y in &g[1] {
            for &x in &g[0] {
                pts.push([
                    0.03 * x + 0.01 * y,
                    0.02 * y + 0.004 * z,
                    0.04 * z + 0.006 * x,
                ]);
            }
        }
    }
    let w = vec![1.0; pts.len()];
    let solid = muscle::nurbs::Solid::new([2, 2, 2], knots, &pts, &w).expect("solid");
    for vol in [Volumetric::Pointwise, Volumetric::MeanDilatation] {
        let e = patch_error(&solid, vol);
        assert!(e < 1e-10, "{vol:?}: relative error {e}");
    }
}

#[test]
fn patch_test_on_a_curved_rational_patch_is_limited_by_quadrature_only() {
    // Interior control points moved and re-weighted: the basis is rational and the map
    // curved, so Gauss quadrature is no longer exact and the linear field is reproduced up
    // to the quadrature error, which must be small and fall under refinement.
    let distort = |spans: [usize; 3]| {
        let mut solid = block([0.03, 0.02, 0.04], 2, spans).expect("block");
        let [nu, nv, nw] = solid.counts;
        for k in 1..nw - 1 {
            for j in 1..nv - 1 {
                for i in 1..nu - 1 {
                    let a = solid.index([i, j, k]);
                    let p = solid.point(a);
                    let w = 1.0 + 0.1 * (p[0] * 200.0).sin();
                    let q = [p[0] + 0.03 * p[1] * p[2] * 20.0, p[1], p[2]];
                    solid.points_w[a] = [q[0] * w, q[1] * w, q[2] * w, w];
                }
            }
        }
        solid
    };
    // The reduced rule (2 x 2 x 2 points) integrates less exactly than the full one.
    for (rule, bound) in [(Quadrature::Full, 1e-2), (Quadrature::Reduced, 2e-2)] {
        let e1 = patch_error_with(&distort([2, 2, 2]), Volumetric::Pointwise, rule);
        let e2 = patch_error_with(&distort([4, 4, 4]), Volumetric::Pointwise, rule);
        assert!(e1 < bound && e2 < e1, "{rule:?}: errors {e1} {e2}");
    }
}

/// Manufactured solution on the unit cube, zero on the boundary.
fn mms_u(x: [f64; 3]) -> [f64; 3] {
    use std::f64::consts::PI;
    let s = 0.08 * (PI * x[0]).sin() * (PI * x[1]).sin() * (PI * x[2]).sin();
    [s, 0.5 * s * (1.0 + x[0]), -0.7 * s]
}

fn mms_f(x: [f64; 3]) -> [[f64; 3]; 3] {
    let h = 1e-6;
    let mut f = [[0.0; 3]; 3];
    for k in 0..3 {
        let (mut a, mut b) = (x, x);
        a[k] += h;
        b[k] -= h;
        let (ua, ub) = (mms_u(a), mms_u(b));
        for i in 0..3 {
            f[i][k] = (ua[i] - ub[i]) / (2.0 * h) + if i == k { 1.0 } else { 0.0 };
        }
    }
    f
}

/// L2 error of the manufactured problem with `n` spans per direction (measured with the
/// full rule, whatever the rule of the solve).
fn mms_error(n: usize, quadrature: Quadrature) -> (f64, Vec<f64>) {
    let mat = MuscleMaterial::neo_hookean(1.0, 3.0);
    let solid = block([1.0; 3], 2, [n; 3]).expect("block");
    // Plain Newton (no chord iterations), whose order of convergence the test measures.
    let options = FemOptions {
        volumetric: Volumetric::Pointwise,
        load_steps: 1,
        quadrature,
        chord_ratio: 0.0,
        ..FemOptions::default()
    };
    let probe = FemModel::new(solid.clone(), 0, mat, options, &[]).expect("model");
    let boundary = probe.boundary_points();
    let model = FemModel::new(solid, 0, mat, options, &boundary).expect("model");
    let a0 = [1.0, 0.0, 0.0];
    // Body force b0 = -Div P(F(X)), the divergence by central differences of P.
    let body = |x: [f64; 3]| {
        let h = 1e-4;
        let mut b = [0.0; 3];
        for k in 0..3 {
            let (mut xa, mut xb) = (x, x);
            xa[k] += h;
            xb[k] -= h;
            let (mut pa, mut pb) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
            assert!(piola_and_tangent(
                &mat,
                &mms_f(xa),
                &a0,
                0.0,
                true,
                &mut pa,
                None
            ));
            assert!(piola_and_tangent(
                &mat,
                &mms_f(xb),
                &a0,
                0.0,
                true,
                &mut pb,
                None
            ));
            for i in 0..3 {
                b[i] -= (pa[i][k] - pb[i][k]) / (2.0 * h);
            }
        }
        b
    };
    let mut ws = FemWorkspace::new(&model);
    ws.f_ext = model.body_force_vector(body);
    let report = solve(
        &model,
        &mut ws,
        &LoadCase {
            prescribed_m: vec![0.0; model.n_dofs()],
            activation: 0.0,
            load_factor: 1.0,
        },
    );
    assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
    let measure = FemModel::new(
        model.solid.clone(),
        0,
        mat,
        FemOptions {
            quadrature: Quadrature::Full,
            ..options
        },
        &boundary,
    )
    .expect("model");
    let d = &measure.disc;
    let mut err2 = 0.0;
    for iq in 0..d.dv.len() {
        let uh = measure.displacement_at_qp(&ws.u, iq);
        let ue = mms_u(d.x_ref[iq]);
        for c in 0..3 {
            err2 += (uh[c] - ue[c]).powi(2) * d.dv[iq];
        }
    }
    (err2.sqrt(), report.last_step_residuals.clone())
}

#[test]
fn manufactured_solution_converges_at_order_p_plus_one_and_newton_quadratically() {
    for rule in [Quadrature::Full, Quadrature::Reduced] {
        manufactured_solution_with(rule);
    }
}

fn manufactured_solution_with(rule: Quadrature) {
    let ns = [2usize, 4, 8];
    let mut errs = Vec::new();
    let mut last_hist = Vec::new();
    for &n in &ns {
        let (e, hist) = mms_error(n, rule);
        errs.push(e);
        last_hist = hist;
    }
    let rates: Vec<f64> = (1..ns.len())
        .map(|i| (errs[i - 1] / errs[i]).ln() / (ns[i] as f64 / ns[i - 1] as f64).ln())
        .collect();
    eprintln!("{rule:?}: L2 errors {errs:?}, rates {rates:?}, Newton residuals (N) {last_hist:?}");
    // Quadratic NURBS: L2 error O(h^3).
    assert!(
        rates[rates.len() - 1] > 2.7 && rates[rates.len() - 1] < 3.5,
        "errors {errs:?}, rates {rates:?}"
    );
    // Newton: the order of convergence estimated from consecutive residuals.
    let h: Vec<f64> = last_hist.iter().copied().filter(|r| *r > 1e-13).collect();
    assert!(h.len() >= 3, "history {last_hist:?}");
    let mut best = 0.0f64;
    for k in 2..h.len() {
        let q = (h[k] / h[k - 1]).ln() / (h[k - 1] / h[k - 2]).ln();
        best = best.max(q);
    }
    assert!(best > 1.8, "residuals {last_hist:?}: order {best}");
}

#[test]
fn tangent_matches_finite_differences_of_the_residual() {
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    for (vol, quadrature, spans) in [
        (Volumetric::MeanDilatation, Quadrature::Full, (1, 2)),
        (Volumetric::Pointwise, Quadrature::Full, (1, 2)),
        (Volumetric::MeanDilatation, Quadrature::Reduced, (2, 2)),
    ] {
        let m = build_fusiform(&entry.spec(spans.0, spans.1)).expect("solid");
        let options = FemOptions {
            volumetric: vol,
            quadrature,
            ..FemOptions::default()
        };
        let mat = MuscleMaterial {
            kappa_pa: 1.0e5,
            ..MuscleMaterial::default()
        };
        let model =
            FemModel::new(m.solid.clone(), FIBRE_DIRECTION, mat, options, &[]).expect("model");
        let n = model.n_dofs();
        // A smooth stretch-and-twist displacement of the control points.
        let mut u = vec![0.0; n];
        let mut v = vec![0.0; n];
        for a in 0..model.solid.n_points() {
            let p = model.solid.point(a);
            u[3 * a] = 0.05 * p[1] + 0.01 * (40.0 * p[2]).sin() * 0.01;
            u[3 * a + 1] = -0.04 * p[0];
            u[3 * a + 2] = -0.12 * p[2] + 0.2 * p[0] * p[1];
            v[3 * a] = (a as f64 * 0.37).sin() * 1e-3;
            v[3 * a + 1] = (a as f64 * 0.71).cos() * 1e-3;
            v[3 * a + 2] = (a as f64 * 1.3).sin() * 1e-3;
        }
        let zero = vec![0.0; n];
        let mut r = vec![0.0; n];
        let mut vals = vec![0.0; model.nnz()];
        assert!(assemble(
            &model,
            &u,
            0.6,
            0.0,
            &zero,
            &mut r,
            Some(&mut vals)
        ));
        let mut kv = vec![0.0; n];
        model.tangent_times(&vals, &v, &mut kv);
        let h = 1e-4;
        let (mut up, mut um) = (u.clone(), u.clone());
        for i in 0..n {
            up[i] += h * v[i];
            um[i] -= h * v[i];
        }
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        assert!(assemble(&model, &up, 0.6, 0.0, &zero, &mut rp, None));
        assert!(assemble(&model, &um, 0.6, 0.0, &zero, &mut rm, None));
        let scale = kv.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(scale > 0.0);
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            assert!(
                (fd - kv[i]).abs() < 1e-6 * scale,
                "{vol:?} dof {i}: K v = {}, FD {fd}",
                kv[i]
            );
        }
        // Symmetry of the assembled tangent: x^T K y = y^T K x.
        let mut kx = vec![0.0; n];
        model.tangent_times(&vals, &u, &mut kx);
        let a: f64 = v.iter().zip(&kx).map(|(x, y)| x * y).sum();
        let b: f64 = u.iter().zip(&kv).map(|(x, y)| x * y).sum();
        assert!((a - b).abs() < 1e-10 * (a.abs() + b.abs()));
    }
}

#[test]
fn fusiform_solid_has_the_specified_volume_and_fibres_along_the_axis() {
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let spec = entry.spec(2, 8);
    let m = build_fusiform(&spec).expect("solid");
    let model = FemModel::new(
        m.solid.clone(),
        FIBRE_DIRECTION,
        MuscleMaterial::default(),
        FemOptions::default(),
        &[],
    )
    .expect("model");
    // Volume of the solid of revolution r(w) = r_e + (r_b - r_e) sin(pi w) over the length:
    // pi L (r_e^2 + 4 r_e (r_b - r_e)/pi + (r_b - r_e)^2 / 2). The axial radius is a quadratic
    // B-spline through Greville samples, so it is approximate (about 1 %).
    let (re, rb, l) = (spec.end_radius_m, spec.belly_radius_m, m.rest_length_m);
    let d = rb - re;
    let exact =
        std::f64::consts::PI * l * (re * re + 4.0 * re * d / std::f64::consts::PI + d * d / 2.0);
    let v = model.disc.volume();
    assert!((v / exact - 1.0).abs() < 0.02, "volume {v} vs {exact}");
    // On the axis (u = v = 1/2) the fibre direction is the axis.
    let (_, jac) = m.solid.eval_with_jacobian([0.5, 0.5, 0.3]);
    let t = jac[2];
    let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    for c in 0..3 {
        assert!((t[c] / n - m.axis[c]).abs() < 1e-9);
    }
    // The cross-section is a circle: boundary points at mid-length lie at the radius.
    let r_mid = re + d;
    for k in 0..16 {
        let s = k as f64 / 16.0;
        let x = m.solid.eval([s, 0.0, 0.5]);
        let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
        assert!((r / r_mid - 1.0).abs() < 0.02, "r {r} vs {r_mid}");
    }
    assert!(MuscleEntry::by_name("no_such_muscle").is_err());
    let mut bad = spec;
    bad.end_radius_m = 2.0 * bad.belly_radius_m;
    assert!(build_fusiform(&bad).is_err());
    bad = spec;
    bad.insertion_m = bad.origin_m;
    assert!(build_fusiform(&bad).is_err());
}

#[test]
fn force_extension_curves_behave_like_the_papers_fig_18() {
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let m = build_fusiform(&entry.spec(1, 6)).expect("solid");
    let problem =
        MuscleProblem::new(m, MuscleMaterial::default(), FemOptions::default()).expect("problem");
    let stretches = [0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4];
    let pts = force_length_curves(&problem, &stretches, 1.0).expect("curves");
    for p in &pts {
        assert!(p.converged, "{p:?}");
        assert!(p.active_force_n > p.passive_force_n, "{p:?}");
    }
    // Passive force rises with stretch beyond the rest length.
    for w in pts.windows(2) {
        if w[0].stretch >= 1.0 {
            assert!(w[1].passive_force_n > w[0].passive_force_n);
        }
    }
    // The active contribution (active minus passive, the third curve of Fig. 18) has an
    // interior maximum near the rest length.
    let diff: Vec<f64> = pts
        .iter()
        .map(|p| p.active_force_n - p.passive_force_n)
        .collect();
    let k_best = (0..diff.len())
        .max_by(|&a, &b| diff[a].total_cmp(&diff[b]))
        .expect("points");
    assert!(k_best > 0 && k_best < diff.len() - 1, "{pts:?}");
    assert!((pts[k_best].stretch - 1.0).abs() <= 0.2, "{pts:?}");
    // The isometric active force at rest is of the order of sigma_max times the end area.
    let rest = pts.iter().find(|p| p.stretch == 1.0).expect("rest");
    let r_end = problem.muscle.spec.end_radius_m;
    let cap = 3.0e5 * std::f64::consts::PI * r_end * r_end;
    assert!(
        rest.active_force_n > 0.3 * cap && rest.active_force_n < 3.0 * cap,
        "{rest:?} vs {cap}"
    );
}

#[test]
fn activated_biceps_converges_with_both_rules_and_they_agree() {
    // The activation step that did not converge on fine solids: stretched to 110 % and
    // activated to 50 % from rest in one solve, on a solid with two spans across.
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let mut tensions = Vec::new();
    for quadrature in [Quadrature::Full, Quadrature::Reduced] {
        let m = build_fusiform(&entry.spec(2, 12)).expect("solid");
        let options = FemOptions {
            quadrature,
            ..FemOptions::default()
        };
        let p = MuscleProblem::new(m, MuscleMaterial::default(), options).expect("model");
        let mut ws = FemWorkspace::new(&p.model);
        let report = solve(&p.model, &mut ws, &p.load_case(1.1, 0.5));
        assert_eq!(
            report.status,
            SolveStatus::Converged,
            "{quadrature:?}: {report:?}"
        );
        let t = p.tension_n(&ws);
        // Half of sigma_max over the belly's area is the order of the tension.
        let half_sigma_area = 0.5 * 3.0e5 * entry.pcsa_m2();
        assert!(
            t > 0.3 * half_sigma_area && t < 3.0 * half_sigma_area,
            "{quadrature:?}: tension {t} N against {half_sigma_area} N"
        );
        tensions.push(t);
    }
    assert!(
        (tensions[0] - tensions[1]).abs() < 0.01 * tensions[0],
        "full and reduced rules: {tensions:?} N"
    );
}

#[test]
fn chord_iterations_reach_the_plain_newton_solution() {
    // Chord iterations (steps from the last factorisation) change the path, not the
    // solution: the activated biceps solved with and without them agrees to the solver's
    // tolerance, and the chord solve spends fewer factorisations.
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let mut runs = Vec::new();
    for chord_ratio in [0.0, FemOptions::default().chord_ratio] {
        let m = build_fusiform(&entry.spec(2, 12)).expect("solid");
        let options = FemOptions {
            quadrature: Quadrature::Reduced,
            chord_ratio,
            ..FemOptions::default()
        };
        let p = MuscleProblem::new(m, MuscleMaterial::default(), options).expect("model");
        let mut ws = FemWorkspace::new(&p.model);
        let report = solve(&p.model, &mut ws, &p.load_case(1.1, 0.5));
        assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
        runs.push((p.tension_n(&ws), report));
    }
    let (t_newton, plain) = &runs[0];
    let (t_chord, chord) = &runs[1];
    assert_eq!(plain.chord_iterations(), 0, "{plain:?}");
    assert!(chord.chord_iterations() > 0, "{chord:?}");
    assert!(
        chord.newton_iterations() < plain.newton_iterations(),
        "factorisations: {chord:?} against {plain:?}"
    );
    assert!(
        (t_newton - t_chord).abs() < 1e-6 * t_newton,
        "tensions {t_newton} and {t_chord} N"
    );
}

#[test]
fn broyden_updates_reach_the_chord_solution_with_fewer_factorisations() {
    // Broyden's updates of the chord steps change the path, not the solution: the
    // activated biceps with the pointwise penalty, solved from the fibre-bundle prediction
    // with plain chord steps and with Broyden's, agrees to the solver's tolerance, and the
    // updated steps save factorisations.
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let mut runs = Vec::new();
    for broyden_ratio in [0.0, FemOptions::default().broyden_ratio] {
        let m = build_fusiform(&entry.spec(2, 24)).expect("solid");
        let options = FemOptions {
            volumetric: Volumetric::Pointwise,
            broyden_ratio,
            ..FemOptions::default()
        };
        let p = MuscleProblem::new(m, MuscleMaterial::default(), options).expect("model");
        let mut ws = FemWorkspace::new(&p.model);
        let report = p.solve_state(&mut ws, 1.1, 0.5);
        assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
        runs.push((p.tension_n(&ws), report, ws.u.clone()));
    }
    let (t_plain, plain, u_plain) = &runs[0];
    let (t_broyden, broyden, u_broyden) = &runs[1];
    assert!(
        broyden.newton_iterations() < plain.newton_iterations(),
        "factorisations: {broyden:?} against {plain:?}"
    );
    assert!(
        (t_plain - t_broyden).abs() < 1e-6 * t_plain,
        "tensions {t_plain} and {t_broyden} N"
    );
    let scale = u_plain.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = u_plain
        .iter()
        .zip(u_broyden)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        diff < 1e-6 * scale,
        "displacements differ by {diff} m of {scale}"
    );
}

#[test]
fn the_reduced_rule_is_refused_with_one_span_across() {
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let m = build_fusiform(&entry.spec(1, 8)).expect("solid");
    let options = FemOptions {
        quadrature: Quadrature::Reduced,
        ..FemOptions::default()
    };
    let err = MuscleProblem::new(m, MuscleMaterial::default(), options).expect_err("refused");
    assert!(err.to_string().contains("two knot spans"), "{err}");
}

#[test]
fn the_split_factorisation_takes_the_whole_ones_newton_path() {
    // The tangent's L D L^T in two domains side by side (one-way dissection) solves the
    // same linear systems as the whole factorisation and counts the same negative pivots:
    // the activated biceps goes through the same iterations to the same state.
    let entry = MuscleEntry::by_name("biceps_long").expect("known");
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let mut runs = Vec::new();
    for split_factorisation in [false, true] {
        // 4 x 4 x 32 control points, 1,536 DOFs: large enough to be split.
        let m = build_fusiform(&entry.spec(2, 30)).expect("solid");
        let options = FemOptions {
            quadrature: Quadrature::Reduced,
            split_factorisation,
            ..FemOptions::default()
        };
        let p = MuscleProblem::new(m, MuscleMaterial::default(), options).expect("model");
        let mut ws = FemWorkspace::new(&p.model);
        assert_eq!(
            ws.splits_factorisation(),
            split_factorisation && threads >= 2
        );
        let report = solve(&p.model, &mut ws, &p.load_case(1.1, 0.5));
        assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
        runs.push((p.tension_n(&ws), report, ws.u.clone()));
    }
    let (t_whole, whole, u_whole) = &runs[0];
    let (t_split, split, u_split) = &runs[1];
    assert!(whole.indefinite_factorisations > 0, "{whole:?}");
    assert_eq!(whole.iterations_per_step, split.iterations_per_step);
    assert_eq!(
        whole.chord_iterations_per_step,
        split.chord_iterations_per_step
    );
    assert_eq!(
        whole.indefinite_factorisations,
        split.indefinite_factorisations
    );
    assert!(
        (t_whole - t_split).abs() < 1e-9 * t_whole,
        "tensions {t_whole} and {t_split} N"
    );
    let scale = u_whole.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = u_whole
        .iter()
        .zip(u_split)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff < 1e-9 * scale, "displacements differ by {diff} m");
}
