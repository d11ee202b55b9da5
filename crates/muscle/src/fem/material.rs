//! The muscle material: a hyperelastic, transversely isotropic, quasi-incompressible law with
//! an active fibre term, after Blemker, Pinsky & Delp (2005), "A 3D model of muscle reveals
//! the causes of nonuniform strains in the biceps brachii", J Biomech 38:657-665, in the form
//! coded by FEBio's `FEMuscleMaterial` and with the default parameters of ArtiSynth's
//! `BlemkerMuscle` (both as recorded in the project's reference file
//! `data/muscle_fe_blemker2005.toml`; the constants are copied here so that the
//! application does not need that file at run time).
//!
//! Strain energy per unit reference volume, with `C~ = J^(-2/3) C` and the reference fibre
//! direction `a0` (unit):
//!
//! `W = mu/2 (I1~ - 3) + G1 B1^2 + W_f(lambda_f) + U(J)`
//!
//! - `mu/2 (I1~ - 3)`: the neo-Hookean ground substance of the founding paper ("isotropic
//!   neo-Hookean material"); it also supplies the cross-fibre shear stiffness, so Blemker's
//!   cross-fibre term `G2 B2^2` (whose `acosh` makes the tangent singular in the undeformed
//!   state) is represented by it with `mu = G2 = 500 Pa`.
//! - `G1 B1^2` with `B1^2 = I5~ / I4~^2 - 1 = I5 / I4^2 - 1`: Blemker's along-fibre shear.
//! - `W_f`: the fibre term, `dW_f/dlambda_f = sigma_max / lambda_ofl (f_p + alpha f_a)` with
//!   the passive exponential-linear `f_p` and the active parabolic force-length `f_a` of the
//!   reference file, `alpha` the activation.
//! - `lambda_f`: by default the fibre's own stretch `sqrt(I4)` ([`FibreStretch::Full`]).
//!   Blemker and FEBio read the stretch of the isochoric part, `lambda~ = J^(-1/3) sqrt(I4)`
//!   ([`FibreStretch::Isochoric`], kept as an option). That split of an anisotropic term
//!   makes the fibre stress partly hydrostatic (`-h lambda~ / 3J` on every axis), which the
//!   volumetric term must then cancel with a pressure of a third of the fibre stress, and
//!   makes `W_f` non-convex in `J` (the Hessian of `lambda~(J, lambda)` is indefinite);
//!   Nolan, Gower, Destrade, Ogden & McGarry (2014), "A robust anisotropic hyperelastic
//!   formulation for the modelling of soft tissue", J Mech Behav Biomed Mater 39:48-60,
//!   show that the split also gives unphysical responses and recommend the unsplit fibre
//!   invariant. For the nearly incompressible muscle the two give the same stresses to
//!   `O(J - 1)`; with the split the activated 2,000-control-point biceps did not converge,
//!   without it it does (see `super::solver`).
//! - `U(J) = kappa/2 (ln J)^2`: the volumetric penalty (FEBio's default form). The solver
//!   applies it either pointwise or to the element's mean dilatation, see
//!   [`super::Volumetric`].

/// Material constants (SI: Pa, dimensionless stretches).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MuscleMaterial {
    /// Shear modulus of the neo-Hookean ground substance (Pa). Default 500 Pa, the shear
    /// modulus attributed to Blemker et al. 2005 (reference file, G1/G2 comment).
    pub mu_pa: f64,
    /// Along-fibre shear modulus G1 (Pa), default 500 Pa (same source).
    pub g1_pa: f64,
    /// Maximum isometric fibre stress sigma_max (Pa), default 3.0e5 (ArtiSynth defaults
    /// "from Blemker et al., 2005").
    pub sigma_max_pa: f64,
    /// Stretch at which the passive fibre stress becomes linear, lambda* = 1.4.
    pub lambda_star: f64,
    /// Fibre stretch at optimal fibre length, lambda_ofl = 1.0.
    pub lambda_ofl: f64,
    /// Exponential passive-fibre coefficient P1 = 0.05.
    pub p1: f64,
    /// Fibre uncrimping factor P2 = 6.6.
    pub p2: f64,
    /// Bulk modulus kappa of the volumetric penalty (Pa). No muscle value was found in a
    /// readable source (the reference file notes the gap); the default 1.0e7 Pa keeps
    /// `|J - 1|` near 1 % at sigma_max while `kappa / mu = 2e4`.
    pub kappa_pa: f64,
    /// Which fibre stretch the fibre term `W_f` reads (default [`FibreStretch::Full`]).
    #[serde(default)]
    pub fibre_stretch: FibreStretch,
}

/// The fibre stretch of the fibre term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum FibreStretch {
    /// `lambda = sqrt(I4)`, the stretch of the fibre itself.
    #[default]
    Full,
    /// `lambda~ = J^(-1/3) sqrt(I4)`, the stretch of the isochoric part of `F`.
    Isochoric,
}

impl Default for MuscleMaterial {
    fn default() -> Self {
        Self {
            mu_pa: 500.0,
            g1_pa: 500.0,
            sigma_max_pa: 3.0e5,
            lambda_star: 1.4,
            lambda_ofl: 1.0,
            p1: 0.05,
            p2: 6.6,
            kappa_pa: 1.0e7,
            fibre_stretch: FibreStretch::Full,
        }
    }
}

impl MuscleMaterial {
    /// A neo-Hookean material only (no fibre terms), for verification problems.
    pub fn neo_hookean(mu_pa: f64, kappa_pa: f64) -> Self {
        Self {
            mu_pa,
            g1_pa: 0.0,
            sigma_max_pa: 0.0,
            kappa_pa,
            ..Self::default()
        }
    }

    /// Passive fibre function `f_p(lambda)` and its derivative (dimensionless).
    pub fn passive_fibre(&self, lambda: f64) -> (f64, f64) {
        let x = lambda / self.lambda_ofl;
        let xs = self.lambda_star / self.lambda_ofl;
        if x <= 1.0 {
            (0.0, 0.0)
        } else if x < xs {
            let e = (self.p2 * (x - 1.0)).exp();
            (self.p1 * (e - 1.0), self.p1 * self.p2 * e / self.lambda_ofl)
        } else {
            let es = (self.p2 * (xs - 1.0)).exp();
            let p3 = self.p1 * self.p2 * es;
            let p4 = self.p1 * (es - 1.0) - p3 * xs;
            (p3 * x + p4, p3 / self.lambda_ofl)
        }
    }

    /// Active fibre force-length function `f_a(lambda)` and its derivative (dimensionless;
    /// 1 at the optimal fibre length).
    pub fn active_fibre(&self, lambda: f64) -> (f64, f64) {
        let x = lambda / self.lambda_ofl;
        let s = 1.0 / self.lambda_ofl;
        if x > 0.4 && x <= 0.6 {
            (9.0 * (x - 0.4).powi(2), 18.0 * (x - 0.4) * s)
        } else if x > 0.6 && x < 1.4 {
            (1.0 - 4.0 * (1.0 - x).powi(2), 8.0 * (1.0 - x) * s)
        } else if (1.4..1.6).contains(&x) {
            (9.0 * (x - 1.6).powi(2), 18.0 * (x - 1.6) * s)
        } else {
            (0.0, 0.0)
        }
    }

    /// `dW_f/dlambda~` (Pa) and its derivative, at activation `alpha`.
    pub fn fibre_dw(&self, lambda: f64, alpha: f64) -> (f64, f64) {
        let (fp, dfp) = self.passive_fibre(lambda);
        let (fa, dfa) = self.active_fibre(lambda);
        let k = self.sigma_max_pa / self.lambda_ofl;
        (k * (fp + alpha * fa), k * (dfp + alpha * dfa))
    }

    /// Volumetric energy derivatives `U'(J)`, `U''(J)` (Pa) for `U = kappa/2 (ln J)^2`.
    pub fn volumetric(&self, j: f64) -> (f64, f64) {
        let l = j.ln();
        (self.kappa_pa * l / j, self.kappa_pa * (1.0 - l) / (j * j))
    }
}

/// 3x3 matrix, row-major: `m[i][k]`.
pub type Mat3 = [[f64; 3]; 3];

/// The first elasticity tensor `A_iKjL = d P_iK / d F_jL`, stored at `[(3 i + K) * 9 + 3 j + L]`.
pub type Tangent = [f64; 81];

/// Determinant.
pub fn det3(f: &Mat3) -> f64 {
    f[0][0] * (f[1][1] * f[2][2] - f[1][2] * f[2][1])
        - f[0][1] * (f[1][0] * f[2][2] - f[1][2] * f[2][0])
        + f[0][2] * (f[1][0] * f[2][1] - f[1][1] * f[2][0])
}

/// Cofactor matrix `cof F = J F^-T` (`d J / d F`).
pub fn cofactor(f: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for k in 0..3 {
            let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
            let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
            c[i][k] = f[i1][k1] * f[i2][k2] - f[i1][k2] * f[i2][k1];
        }
    }
    c
}

/// Adds `s * d^2 J / dF dF` to `a`: `(G_iK G_jL - G_iL G_jK) / J`.
pub fn add_d2j(a: &mut Tangent, g: &Mat3, j: f64, s: f64) {
    let sj = s / j;
    for i in 0..3 {
        for k in 0..3 {
            for jj in 0..3 {
                for l in 0..3 {
                    a[(3 * i + k) * 9 + 3 * jj + l] +=
                        sj * (g[i][k] * g[jj][l] - g[i][l] * g[jj][k]);
                }
            }
        }
    }
}

/// Deviatoric (and optionally pointwise volumetric) response at one point.
///
/// Inputs: deformation gradient `f` (`J > 0` required), unit reference fibre `a0`,
/// activation `alpha`, and `pointwise_volumetric` (add `U(J)` here). Output: the first
/// Piola-Kirchhoff stress `P` (Pa) and, if `tangent` is given, `A = dP/dF` (Pa).
/// Returns `false` if `J <= 0` or the result is not finite.
pub fn piola_and_tangent(
    mat: &MuscleMaterial,
    f: &Mat3,
    a0: &[f64; 3],
    alpha: f64,
    pointwise_volumetric: bool,
    p: &mut Mat3,
    tangent: Option<&mut Tangent>,
) -> bool {
    let j = det3(f);
    if !j.is_finite() || j <= 0.0 {
        return false;
    }
    let g = cofactor(f);
    let mut i1 = 0.0;
    for r in f {
        for v in r {
            i1 += v * v;
        }
    }
    let mut b = [0.0; 3]; // F a0
    for i in 0..3 {
        b[i] = f[i][0] * a0[0] + f[i][1] * a0[1] + f[i][2] * a0[2];
    }
    let i4 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    let mut c = [0.0; 3]; // F^T b = C a0
    for k in 0..3 {
        c[k] = f[0][k] * b[0] + f[1][k] * b[1] + f[2][k] * b[2];
    }
    let i5 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    let mut fc = [0.0; 3]; // F c
    for i in 0..3 {
        fc[i] = f[i][0] * c[0] + f[i][1] * c[1] + f[i][2] * c[2];
    }

    // Energy derivatives with respect to v = (I1, J, I4, I5).
    let mut w = [0.0; 4];
    let mut ww = [[0.0; 4]; 4];
    let mu = mat.mu_pa;
    let jm23 = j.powf(-2.0 / 3.0);
    w[0] += 0.5 * mu * jm23;
    w[1] += -mu / 3.0 * i1 * jm23 / j;
    ww[0][1] += -mu / 3.0 * jm23 / j;
    ww[1][1] += 5.0 * mu / 9.0 * i1 * jm23 / (j * j);
    if mat.g1_pa != 0.0 {
        let g1 = mat.g1_pa;
        w[3] += g1 / (i4 * i4);
        w[2] += -2.0 * g1 * i5 / (i4 * i4 * i4);
        ww[2][2] += 6.0 * g1 * i5 / (i4 * i4 * i4 * i4);
        ww[2][3] += -2.0 * g1 / (i4 * i4 * i4);
    }
    if mat.sigma_max_pa != 0.0 {
        let (lt, dl, d2l_jj, d2l_j4) = if mat.fibre_stretch == FibreStretch::Isochoric {
            let lt = j.powf(-1.0 / 3.0) * i4.sqrt();
            (
                lt,
                [0.0, -lt / (3.0 * j), lt / (2.0 * i4), 0.0],
                4.0 / 9.0 * lt / (j * j),
                -lt / (6.0 * j * i4),
            )
        } else {
            let lt = i4.sqrt();
            (lt, [0.0, 0.0, lt / (2.0 * i4), 0.0], 0.0, 0.0)
        };
        let (h, dh) = mat.fibre_dw(lt, alpha);
        let d2l_44 = -lt / (4.0 * i4 * i4);
        w[1] += h * dl[1];
        w[2] += h * dl[2];
        ww[1][1] += dh * dl[1] * dl[1] + h * d2l_jj;
        ww[1][2] += dh * dl[1] * dl[2] + h * d2l_j4;
        ww[2][2] += dh * dl[2] * dl[2] + h * d2l_44;
    }
    if pointwise_volumetric {
        let (du, ddu) = mat.volumetric(j);
        w[1] += du;
        ww[1][1] += ddu;
    }
    // Symmetrise the upper triangle.
    for k in 0..4 {
        for l in 0..k {
            ww[k][l] = ww[l][k];
        }
    }

    // dv_k / dF_iK.
    let mut dv = [[[0.0; 3]; 3]; 4];
    for i in 0..3 {
        for k in 0..3 {
            dv[0][i][k] = 2.0 * f[i][k];
            dv[1][i][k] = g[i][k];
            dv[2][i][k] = 2.0 * b[i] * a0[k];
            dv[3][i][k] = 2.0 * (c[k] * b[i] + fc[i] * a0[k]);
        }
    }
    for i in 0..3 {
        for k in 0..3 {
            p[i][k] =
                w[0] * dv[0][i][k] + w[1] * dv[1][i][k] + w[2] * dv[2][i][k] + w[3] * dv[3][i][k];
        }
    }
    let Some(a) = tangent else {
        return p.iter().flatten().all(|v| v.is_finite());
    };
    // Outer products of the invariant gradients.
    for ik in 0..9 {
        let (i, k) = (ik / 3, ik % 3);
        let mut t = [0.0; 4];
        for m in 0..4 {
            t[m] = ww[m][0] * dv[0][i][k]
                + ww[m][1] * dv[1][i][k]
                + ww[m][2] * dv[2][i][k]
                + ww[m][3] * dv[3][i][k];
        }
        for jl in 0..9 {
            let (jj, l) = (jl / 3, jl % 3);
            a[ik * 9 + jl] = t[0] * dv[0][jj][l]
                + t[1] * dv[1][jj][l]
                + t[2] * dv[2][jj][l]
                + t[3] * dv[3][jj][l];
        }
    }
    // Second derivatives of the invariants.
    let mut fft = [[0.0; 3]; 3];
    for i in 0..3 {
        for jj in 0..3 {
            fft[i][jj] = f[i][0] * f[jj][0] + f[i][1] * f[jj][1] + f[i][2] * f[jj][2];
        }
    }
    for i in 0..3 {
        for k in 0..3 {
            for jj in 0..3 {
                let dij = if i == jj { 1.0 } else { 0.0 };
                for l in 0..3 {
                    let dkl = if k == l { 1.0 } else { 0.0 };
                    let mut v = 2.0 * w[0] * dij * dkl + 2.0 * w[2] * dij * a0[k] * a0[l];
                    if w[3] != 0.0 {
                        v += 2.0
                            * w[3]
                            * (dkl * b[i] * b[jj]
                                + f[jj][k] * a0[l] * b[i]
                                + f[i][l] * a0[k] * b[jj]
                                + dij * (c[k] * a0[l] + c[l] * a0[k])
                                + fft[i][jj] * a0[k] * a0[l]);
                    }
                    a[(3 * i + k) * 9 + 3 * jj + l] += v;
                }
            }
        }
    }
    add_d2j(a, &g, j, w[1]);
    a.iter().all(|v| v.is_finite()) && p.iter().flatten().all(|v| v.is_finite())
}

/// Cauchy stress `sigma = P F^T / J` (Pa).
pub fn cauchy(p: &Mat3, f: &Mat3) -> Mat3 {
    let j = det3(f);
    let mut s = [[0.0; 3]; 3];
    for i in 0..3 {
        for jj in 0..3 {
            s[i][jj] = (p[i][0] * f[jj][0] + p[i][1] * f[jj][1] + p[i][2] * f[jj][2]) / j;
        }
    }
    s
}

/// Von Mises equivalent stress of a Cauchy stress (Pa).
pub fn von_mises(s: &Mat3) -> f64 {
    let d1 = s[0][0] - s[1][1];
    let d2 = s[1][1] - s[2][2];
    let d3 = s[2][2] - s[0][0];
    (0.5 * (d1 * d1 + d2 * d2 + d3 * d3)
        + 3.0 * (s[0][1] * s[0][1] + s[1][2] * s[1][2] + s[0][2] * s[0][2]))
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_f() -> Mat3 {
        [[1.12, 0.05, -0.03], [0.02, 0.93, 0.04], [-0.06, 0.01, 0.97]]
    }

    #[test]
    fn piola_is_the_derivative_of_its_tangent_and_the_tangent_is_symmetric() {
        for fibre_stretch in [FibreStretch::Full, FibreStretch::Isochoric] {
            tangent_check(MuscleMaterial {
                fibre_stretch,
                ..MuscleMaterial::default()
            });
        }
    }

    fn tangent_check(mat: MuscleMaterial) {
        let a0 = {
            let v = [0.3f64, 0.2, 0.93];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / n, v[1] / n, v[2] / n]
        };
        for &(alpha, pw) in &[(0.0, false), (0.5, true), (1.0, true)] {
            let f = sample_f();
            let mut p = [[0.0; 3]; 3];
            let mut a = [0.0; 81];
            assert!(piola_and_tangent(
                &mat,
                &f,
                &a0,
                alpha,
                pw,
                &mut p,
                Some(&mut a)
            ));
            for x in 0..81 {
                let (r, c) = (x / 9, x % 9);
                let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!((a[r * 9 + c] - a[c * 9 + r]).abs() < 1e-9 * scale);
            }
            let h = 1e-6;
            for jl in 0..9 {
                let mut fp = f;
                let mut fm = f;
                fp[jl / 3][jl % 3] += h;
                fm[jl / 3][jl % 3] -= h;
                let (mut pp, mut pm) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
                assert!(piola_and_tangent(&mat, &fp, &a0, alpha, pw, &mut pp, None));
                assert!(piola_and_tangent(&mat, &fm, &a0, alpha, pw, &mut pm, None));
                for ik in 0..9 {
                    let fd = (pp[ik / 3][ik % 3] - pm[ik / 3][ik % 3]) / (2.0 * h);
                    let an = a[ik * 9 + jl];
                    assert!(
                        (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                        "alpha {alpha} A[{ik}][{jl}] = {an}, FD {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn undeformed_state_is_stress_free_when_passive() {
        let mat = MuscleMaterial::default();
        let f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut p = [[0.0; 3]; 3];
        assert!(piola_and_tangent(
            &mat,
            &f,
            &[0.0, 0.0, 1.0],
            0.0,
            true,
            &mut p,
            None
        ));
        assert!(p.iter().flatten().all(|v| v.abs() < 1e-9));
    }

    #[test]
    fn fibre_functions_are_continuous_with_their_published_values() {
        let mat = MuscleMaterial::default();
        // f_a = 1 at the optimal length, 0.84 at x = 0.8 and 1.2, 0 beyond 1.6.
        assert!((mat.active_fibre(1.0).0 - 1.0).abs() < 1e-15);
        assert!((mat.active_fibre(1.2).0 - 0.84).abs() < 1e-12);
        assert_eq!(mat.active_fibre(1.7).0, 0.0);
        for &x in &[0.6, 1.4, mat.lambda_star] {
            let (a, b) = (mat.active_fibre(x - 1e-9), mat.active_fibre(x + 1e-9));
            assert!((a.0 - b.0).abs() < 1e-7);
            let (a, b) = (mat.passive_fibre(x - 1e-9), mat.passive_fibre(x + 1e-9));
            assert!((a.0 - b.0).abs() < 1e-7 && (a.1 - b.1).abs() < 1e-6);
        }
    }
}
