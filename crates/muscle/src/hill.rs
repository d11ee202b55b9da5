//! Hill-type muscle-tendon units: the curves of Thelen (2003) in the form of OpenSim's
//! `Thelen2003Muscle_Deprecated`, the compliant-tendon isometric equilibrium, the Millard
//! (2012) equilibrium muscle's default curves ([`Millard2012`]), and the force a muscle can
//! exert at full activation that static optimization with muscle physiology scales by the
//! activation.
//!
//! Normalized quantities: fiber length `l~ = l_M / l_o`, tendon strain
//! `e = (l_T - l_s) / l_s`, forces in units of the maximum isometric force `F_max`.
//! - active force-length: `f_L = exp(-(l~ - 1)^2 / K_active)`;
//! - passive force-length: `f_P = exp(K_passive (l~ - 1) / e_0) / exp(K_passive)` up to
//!   `l~ = 1 + e_0`, continued linearly with slope `K_passive / e_0` beyond;
//! - tendon: `f_T = F_toe (exp(k_toe e / e_toe) - 1) / (exp(k_toe) - 1)` on the toe region
//!   `0 < e <= e_toe`, `k_lin (e - e_toe) + F_toe` beyond, 0 when slack, plus `0.001 (1 + e)`;
//!   `e_toe = 0.609 e_max`, `F_toe = 0.333333`, `k_toe = 3`, `k_lin = 1.712 / e_max` (Thelen
//!   2003, with `e_max` the tendon strain at `F_max`);
//! - pennation at constant thickness: `sin a = l_o sin a_o / l_M`;
//! - the isometric equilibrium at activation `a`: the fiber length at which
//!   `F_max f_T = F_max (a f_L + f_P) cos a` along the musculotendon length;
//! - force-velocity of the static-optimization capacity: the sigmoid
//!   `f_V(v) = 1.8 - 1.8 / (1 + exp((0.04 - v) / 0.18))` of the normalized shortening speed
//!   `v = -cos(a_o) dL/dt / (v_max l_o)` (`Thelen2003Muscle_Deprecated`), or Thelen's own
//!   law ([`ThelenForceVelocity`]) on a rigid tendon's fiber ([`thelen_rigid_tendon_capacity`],
//!   `Thelen2003Muscle`).
//!
//! Reference: D. G. Thelen, "Adjustment of muscle mechanics model parameters to simulate
//! dynamic contractions in older adults", J. Biomech. Eng. 125 (2003) 70-77; the curve forms
//! and the capacity's velocity factor as OpenSim 4.6 evaluates them for
//! `Thelen2003Muscle_Deprecated` (its static-optimization reference results are matched by
//! the osim crate's tests).

// Comparisons are written negated where NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// Parameters of a Thelen (2003) muscle-tendon unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thelen2003 {
    /// Maximum isometric force `F_max` (N).
    pub max_isometric_force: f64,
    /// Optimal fiber length `l_o` (m).
    pub optimal_fiber_length: f64,
    /// Tendon slack length `l_s` (m).
    pub tendon_slack_length: f64,
    /// Pennation angle at `l_o` (rad).
    pub pennation_angle_at_optimal: f64,
    /// Maximum contraction velocity (optimal fiber lengths per second).
    pub max_contraction_velocity: f64,
    /// Tendon strain at `F_max`.
    pub fmax_tendon_strain: f64,
    /// Passive fiber strain at `F_max`.
    pub fmax_muscle_strain: f64,
    /// Width parameter of the active force-length Gaussian.
    pub kshape_active: f64,
    /// Exponential shape factor of the passive force-length curve.
    pub kshape_passive: f64,
}

/// The equilibrium of fiber and tendon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// Tendon force (N).
    pub tendon_force: f64,
    /// Fiber length (m).
    pub fiber_length: f64,
    /// Pennation angle (rad).
    pub pennation: f64,
}

impl Thelen2003 {
    /// `f_L(l~)`.
    pub fn active_force_length(&self, l: f64) -> f64 {
        (-(l - 1.0) * (l - 1.0) / self.kshape_active).exp()
    }

    /// `f_P(l~)`.
    pub fn passive_force_length(&self, l: f64) -> f64 {
        let (k, e0) = (self.kshape_passive, self.fmax_muscle_strain);
        if l <= 1.0 + e0 {
            (k * (l - 1.0) / e0).exp() / k.exp()
        } else {
            1.0 + k / e0 * (l - 1.0 - e0)
        }
    }

    /// `f_T(e)`, tendon force over `F_max` at strain `e`.
    pub fn tendon_force_strain(&self, e: f64) -> f64 {
        let e_max = self.fmax_tendon_strain;
        let (e_toe, f_toe, k_toe): (f64, f64, f64) = (0.609 * e_max, 0.333333, 3.0);
        let k_lin = 1.712 / e_max;
        let f = if e > e_toe {
            k_lin * (e - e_toe) + f_toe
        } else if e > 0.0 {
            f_toe / (k_toe.exp() - 1.0) * ((k_toe * e / e_toe).exp() - 1.0)
        } else {
            0.0
        };
        f + 0.001 * (1.0 + e)
    }

    /// Pennation angle at fiber length `l_m` (m).
    pub fn pennation(&self, l_m: f64) -> f64 {
        let w = self.optimal_fiber_length * self.pennation_angle_at_optimal.sin();
        let r = w / l_m;
        if !(l_m > 0.0) || !(r > 0.0) {
            0.0
        } else if r >= 1.0 {
            std::f64::consts::FRAC_PI_2
        } else {
            r.asin()
        }
    }

    /// Fiber minus tendon force along the tendon (N) at fiber length `l_m`, activation `a`,
    /// musculotendon length `l_mt`.
    fn imbalance(&self, l_m: f64, a: f64, l_mt: f64) -> f64 {
        let (lo, ls, fmax) = (
            self.optimal_fiber_length,
            self.tendon_slack_length,
            self.max_isometric_force,
        );
        let cos_a = self.pennation(l_m).cos();
        let l_t = l_mt - l_m * cos_a;
        let n = l_m / lo;
        let fiber =
            (a * self.active_force_length(n)).max(0.0) + self.passive_force_length(n).max(0.0);
        let tendon = self.tendon_force_strain((l_t - ls) / ls);
        fmax * (fiber * cos_a - tendon)
    }

    /// The compliant-tendon isometric equilibrium at activation `a` and musculotendon length
    /// `l_mt` (m): the fiber length where fiber and tendon forces balance, found by regula
    /// falsi (Illinois) on the fiber lengths that keep the tendon at or above its slack
    /// length. A unit shorter than its slack tendon exerts no force.
    pub fn isometric_equilibrium(&self, a: f64, l_mt: f64) -> Equilibrium {
        let (lo, ls) = (self.optimal_fiber_length, self.tendon_slack_length);
        let w = lo * self.pennation_angle_at_optimal.sin();
        if !(l_mt > ls) || !l_mt.is_finite() {
            return Equilibrium {
                tendon_force: 0.0,
                fiber_length: w.max(0.0),
                pennation: 0.0,
            };
        }
        // Longest fiber: the tendon at its slack length, l_M cos a = l_mt - l_s.
        let along = l_mt - ls;
        let l_max = (along * along + w * w).sqrt();
        let mut lo_m = w.max(1e-9 * lo);
        let mut hi_m = l_max;
        // imbalance < 0 at short fibers (the tendon pulls harder), > 0 or ~0 at l_max.
        if self.imbalance(hi_m, a, l_mt) <= 0.0 {
            let cos_a = self.pennation(hi_m).cos();
            let n = hi_m / lo;
            let f = self.max_isometric_force
                * ((a * self.active_force_length(n)).max(0.0)
                    + self.passive_force_length(n).max(0.0))
                * cos_a;
            return Equilibrium {
                tendon_force: f,
                fiber_length: hi_m,
                pennation: self.pennation(hi_m),
            };
        }
        // Regula falsi with the Illinois modification on the bracket [lo_m, hi_m], where the
        // imbalance goes from negative to positive.
        let mut f_lo = self.imbalance(lo_m, a, l_mt);
        let mut f_hi = self.imbalance(hi_m, a, l_mt);
        let tol = 1e-10 * self.max_isometric_force;
        let mut side = 0i8;
        for _ in 0..100 {
            let x = if f_hi > f_lo {
                (lo_m * f_hi - hi_m * f_lo) / (f_hi - f_lo)
            } else {
                0.5 * (lo_m + hi_m)
            };
            let x = if x > lo_m && x < hi_m {
                x
            } else {
                0.5 * (lo_m + hi_m)
            };
            let fx = self.imbalance(x, a, l_mt);
            if fx.abs() <= tol {
                lo_m = x;
                hi_m = x;
                break;
            }
            if fx > 0.0 {
                hi_m = x;
                f_hi = fx;
                if side == 1 {
                    f_lo *= 0.5;
                }
                side = 1;
            } else {
                lo_m = x;
                f_lo = fx;
                if side == -1 {
                    f_hi *= 0.5;
                }
                side = -1;
            }
            if hi_m - lo_m <= 1e-15 * lo {
                break;
            }
        }
        let l_m = 0.5 * (lo_m + hi_m);
        let pen = self.pennation(l_m);
        let l_t = l_mt - l_m * pen.cos();
        Equilibrium {
            tendon_force: self.max_isometric_force * self.tendon_force_strain((l_t - ls) / ls),
            fiber_length: l_m,
            pennation: pen,
        }
    }

    /// The static-optimization capacity: the force at full activation at musculotendon
    /// length `l_mt` (m) and lengthening speed `v_mt` (m/s), the isometric equilibrium force
    /// (passive fiber force included) times the force-velocity sigmoid.
    pub fn capacity(&self, l_mt: f64, v_mt: f64) -> f64 {
        let iso = self.isometric_equilibrium(1.0, l_mt).tendon_force;
        let v = -self.pennation_angle_at_optimal.cos() * v_mt
            / (self.max_contraction_velocity * self.optimal_fiber_length);
        iso * force_velocity_sigmoid(v)
    }
}

/// The force-velocity law of Thelen (2003), eqs. (6) and (7), in the form of OpenSim's
/// `Thelen2003Muscle`: the normalized lengthening speed `v = c (x - 1) / b` of the fiber force
/// `x = f_V` (in units of `a f_L`), `c = 0.25 + 0.75 a`, with `b = 1 + x / A_f` when
/// shortening (`x <= 1`) and `b = (2 + 2 / A_f) (F_len - x) / (F_len - 1)` when lengthening;
/// it is continued linearly beyond `x = threshold F_len` (OpenSim's
/// `fv_linear_extrap_threshold`, 0.95 by default), and the force is 0 at or below `v = -c`.
/// [`ThelenForceVelocity::multiplier`] is its exact inverse `f_V(v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThelenForceVelocity {
    /// Force-velocity shape factor `A_f`.
    pub af: f64,
    /// Normalized maximum eccentric force `F_len` (above 1).
    pub flen: f64,
    /// Fraction of `F_len` beyond which the lengthening branch is continued linearly.
    pub extrapolation_threshold: f64,
}

impl ThelenForceVelocity {
    /// `f_V` at activation `a` (clamped to `[0, 1]`) and normalized fiber lengthening speed
    /// `v` (fiber velocity over `v_max l_o`, positive when lengthening).
    pub fn multiplier(&self, a: f64, v: f64) -> f64 {
        let (af, flen) = (self.af, self.flen);
        let c = 0.25 + 0.75 * a.clamp(0.0, 1.0);
        let u = v / c;
        if !u.is_finite() || !(af > 0.0) || !(flen > 1.0) {
            return if u.is_nan() { f64::NAN } else { 0.0 };
        }
        if u <= 0.0 {
            // Shortening: u = (x - 1) / (1 + x / A_f), zero force at u = -1 and below.
            if u <= -1.0 {
                return 0.0;
            }
            return (1.0 + u) / (1.0 - u / af);
        }
        // Lengthening: u = k (x - 1) / (F_len - x), k = (F_len - 1) / (2 + 2 / A_f).
        let k = (flen - 1.0) / (2.0 + 2.0 / af);
        let x0 = self.extrapolation_threshold * flen;
        if x0 > 1.0 && x0 < flen {
            let u0 = k * (x0 - 1.0) / (flen - x0);
            if u > u0 {
                let slope = k * (flen - 1.0) / ((flen - x0) * (flen - x0));
                return x0 + (u - u0) / slope;
            }
        }
        (u * flen + k) / (u + k)
    }
}

/// The fiber of a rigid tendon at musculotendon length `l_mt` under the constant-thickness
/// pennation `h = l_o sin a_o`: `(l_M, cos a)` with `l_M = sqrt(h^2 + (l_mt - l_s)^2)`, or
/// `None` at or below the shortest fiber length `h / sin(a_max)` (`0.01 l_o` without
/// pennation).
pub fn rigid_tendon_fiber(
    optimal_fiber_length: f64,
    tendon_slack_length: f64,
    pennation_angle_at_optimal: f64,
    maximum_pennation: f64,
    l_mt: f64,
) -> Option<(f64, f64)> {
    let h = optimal_fiber_length * pennation_angle_at_optimal.sin();
    let shortest = if maximum_pennation > 0.0 && h > 0.0 {
        h / maximum_pennation.sin()
    } else {
        0.01 * optimal_fiber_length
    };
    let along = l_mt - tendon_slack_length;
    if !(along > 0.0) {
        return None;
    }
    let l_m = (h * h + along * along).sqrt();
    if !(l_m > shortest) || !l_m.is_finite() {
        return None;
    }
    Some((l_m, along / l_m))
}

/// `Thelen2003Muscle`'s static-optimization capacity (OpenSim's inextensible-tendon active
/// fiber force at full activation): `F_max f_L(l_M / l_o) f_V(v) cos a` on the fiber of a
/// rigid tendon ([`rigid_tendon_fiber`]), `v = v_mt cos a / (v_max l_o)`; no passive or
/// tendon force. Zero for a fiber at or below its shortest length.
pub fn thelen_rigid_tendon_capacity(
    unit: &Thelen2003,
    fv: &ThelenForceVelocity,
    maximum_pennation: f64,
    l_mt: f64,
    v_mt: f64,
) -> f64 {
    let lo = unit.optimal_fiber_length;
    let Some((l_m, cos_a)) = rigid_tendon_fiber(
        lo,
        unit.tendon_slack_length,
        unit.pennation_angle_at_optimal,
        maximum_pennation,
        l_mt,
    ) else {
        return 0.0;
    };
    let v = v_mt * cos_a / (unit.max_contraction_velocity * lo);
    unit.max_isometric_force * unit.active_force_length(l_m / lo) * fv.multiplier(1.0, v) * cos_a
}

/// `1.8 - 1.8 / (1 + exp((0.04 - v) / 0.18))` of the normalized shortening speed `v`.
pub fn force_velocity_sigmoid(v: f64) -> f64 {
    1.8 - 1.8 / (1.0 + ((0.04 - v) / 0.18).exp())
}

/// A quintic Bezier "corner" curve: segments from point to point with given slopes, each
/// `B(u) = sum_i C(5, i) (1 - u)^(5 - i) u^i P_i` with control points `P0, M0, M0, M1, M1, P1`,
/// `M0 = P0 + c (X - P0)`, `M1 = P1 + c (X - P1)`, `X` the intersection of the two end
/// tangents (the midpoint abscissa when they are parallel) and `c = 0.1 + 0.8 curviness`; the
/// curve of Millard et al. (2013) as OpenSim builds it. Beyond its ends it continues along the
/// end tangents.
#[derive(Debug, Clone, PartialEq)]
pub struct CornerCurve {
    /// Control points, six per segment: `(x, y)`.
    segments: Vec<[(f64, f64); 6]>,
    /// `(x, y, slope)` at the start and at the end.
    ends: [(f64, f64, f64); 2],
}

impl CornerCurve {
    /// The curve through `knots` (`(x, y, slope)`, strictly increasing `x`, at least two)
    /// with curviness `curviness` in `[0, 1]`; `ends` overrides the values and slopes the
    /// curve continues with outside (`None`: the end knots').
    pub fn new(
        knots: &[(f64, f64, f64)],
        curviness: f64,
        ends: Option<[(f64, f64, f64); 2]>,
    ) -> CornerCurve {
        let c = 0.1 + 0.8 * curviness;
        let segments = knots
            .windows(2)
            .map(|w| {
                let ((x0, y0, s0), (x1, y1, s1)) = (w[0], w[1]);
                let xc = if (s0 - s1).abs() > f64::EPSILON.sqrt() {
                    (y1 - y0 - x1 * s1 + x0 * s0) / (s0 - s1)
                } else {
                    0.5 * (x0 + x1)
                };
                let yc = (xc - x1) * s1 + y1;
                let m0 = (x0 + c * (xc - x0), y0 + c * (yc - y0));
                let m1 = (x1 + c * (xc - x1), y1 + c * (yc - y1));
                [(x0, y0), m0, m0, m1, m1, (x1, y1)]
            })
            .collect();
        let first = knots[0];
        let last = knots[knots.len() - 1];
        CornerCurve {
            segments,
            ends: ends.unwrap_or([first, last]),
        }
    }

    fn bezier(p: &[(f64, f64); 6], u: f64, coord: usize) -> f64 {
        let v = |i: usize| if coord == 0 { p[i].0 } else { p[i].1 };
        let w = 1.0 - u;
        let (u2, w2) = (u * u, w * w);
        w2 * w2 * w * v(0)
            + 5.0 * w2 * w2 * u * v(1)
            + 10.0 * w2 * w * u2 * v(2)
            + 10.0 * w2 * u2 * u * v(3)
            + 5.0 * w * u2 * u2 * v(4)
            + u2 * u2 * u * v(5)
    }

    fn bezier_slope(p: &[(f64, f64); 6], u: f64, coord: usize) -> f64 {
        let v = |i: usize| if coord == 0 { p[i].0 } else { p[i].1 };
        let d = |i: usize| v(i + 1) - v(i);
        let w = 1.0 - u;
        5.0 * (w * w * w * w * d(0)
            + 4.0 * w * w * w * u * d(1)
            + 6.0 * w * w * u * u * d(2)
            + 4.0 * w * u * u * u * d(3)
            + u * u * u * u * d(4))
    }

    /// The curve's value at `x`.
    pub fn value(&self, x: f64) -> f64 {
        let [(x0, y0, s0), (x1, y1, s1)] = self.ends;
        let first = self.segments[0][0].0;
        let last = self.segments[self.segments.len() - 1][5].0;
        if !(x >= first) {
            return if x.is_nan() {
                f64::NAN
            } else {
                y0 + s0 * (x - x0)
            };
        }
        if x >= last {
            return y1 + s1 * (x - x1);
        }
        let seg = self
            .segments
            .iter()
            .find(|p| x < p[5].0)
            .unwrap_or(&self.segments[self.segments.len() - 1]);
        // x(u) = x: Newton's method kept inside a bisection bracket (x(u) increases).
        let (mut lo, mut hi) = (0.0, 1.0);
        let (xa, xb) = (seg[0].0, seg[5].0);
        let mut u = ((x - xa) / (xb - xa)).clamp(0.0, 1.0);
        for _ in 0..100 {
            let f = Self::bezier(seg, u, 0) - x;
            if f.abs() <= 1e-15 * (1.0 + x.abs()) {
                break;
            }
            if f > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let d = Self::bezier_slope(seg, u, 0);
            let next = u - f / d;
            u = if d > 0.0 && next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo < 1e-16 {
                break;
            }
        }
        Self::bezier(seg, u, 1)
    }
}

/// Parameters of a Millard (2012) equilibrium muscle-tendon unit with the default curves of
/// OpenSim 4.6: active force-length through `(0.4441, 0.73, 1, 1.8123)` with plateau slope
/// 0.8616 (its minimum 0 for a damped fiber, `fiber_damping >= 0.001`, else 0.1), and the
/// force-velocity curve with slopes 0 / 0.25 / 5 / 0.15 / 0 at `v = -1, -0.9, 0, 0.9, 1`,
/// eccentric maximum 1.4, curviness 0.6 (concentric) and 0.9 (eccentric); `v` is the fiber's
/// lengthening speed over `v_max l_o`.
///
/// Reference: M. Millard, T. Uchida, A. Seth, S. L. Delp, "Flexing computational muscle:
/// modeling and simulation of musculotendon dynamics", J. Biomech. Eng. 135 (2013) 021005.
#[derive(Debug, Clone, PartialEq)]
pub struct Millard2012 {
    /// Maximum isometric force `F_max` (N).
    pub max_isometric_force: f64,
    /// Optimal fiber length `l_o` (m).
    pub optimal_fiber_length: f64,
    /// Tendon slack length `l_s` (m).
    pub tendon_slack_length: f64,
    /// Pennation angle at `l_o` (rad).
    pub pennation_angle_at_optimal: f64,
    /// Maximum contraction velocity (optimal fiber lengths per second).
    pub max_contraction_velocity: f64,
    active_force_length: CornerCurve,
    force_velocity: CornerCurve,
}

impl Millard2012 {
    /// A unit with these parameters and OpenSim's default curves.
    pub fn new(
        max_isometric_force: f64,
        optimal_fiber_length: f64,
        tendon_slack_length: f64,
        pennation_angle_at_optimal: f64,
        max_contraction_velocity: f64,
        fiber_damping: f64,
    ) -> Millard2012 {
        let (x0, x1, x2, x3, slope) = (0.4441, 0.73, 1.0, 1.8123, 0.8616);
        let ylow = if fiber_damping >= 0.001 { 0.0 } else { 0.1 };
        let delta = 0.05 * x2;
        let xs = x2 - delta;
        let y1 = 1.0 - slope * (xs - x1);
        let s01 = 1.25 * y1 / (x1 - x0);
        let (x01, y01) = (x0 + 0.5 * (x1 - x0), 0.5 * y1);
        let (x1s, y1s) = (x1 + 0.5 * (xs - x1), y1 + 0.5 * (1.0 - y1));
        let x23 = (x2 + delta) + 0.5 * (x3 - (x2 + delta));
        let s23 = -1.0 / ((x3 - delta) - (x2 + delta));
        let active_force_length = CornerCurve::new(
            &[
                (x0, ylow, 0.0),
                (x01, y01, s01),
                (x1s, y1s, slope),
                (x2, 1.0, 0.0),
                (x23, 0.5, s23),
                (x3, ylow, 0.0),
            ],
            1.0,
            None,
        );
        // Force-velocity: the concentric half with curviness 0.6, the eccentric with 0.9.
        let (fmax_e, s_c, s_near_c, s_iso, s_e, s_near_e) = (1.4, 0.0, 0.25, 5.0, 0.0, 0.15);
        let y_near_c = 0.5 * s_near_c * 0.1 + 0.5 * s_c * 0.1;
        let y_near_e = fmax_e - 0.5 * s_near_e * 0.1 - 0.5 * s_e * 0.1;
        let conc = CornerCurve::new(
            &[
                (-1.0, 0.0, s_c),
                (-0.9, y_near_c, s_near_c),
                (0.0, 1.0, s_iso),
            ],
            0.6,
            None,
        );
        let ecc = CornerCurve::new(
            &[
                (0.0, 1.0, s_iso),
                (0.9, y_near_e, s_near_e),
                (1.0, fmax_e, s_e),
            ],
            0.9,
            None,
        );
        let force_velocity = CornerCurve {
            segments: conc.segments.into_iter().chain(ecc.segments).collect(),
            ends: [(-1.0, 0.0, s_c), (1.0, fmax_e, s_e)],
        };
        Millard2012 {
            max_isometric_force,
            optimal_fiber_length,
            tendon_slack_length,
            pennation_angle_at_optimal,
            max_contraction_velocity,
            active_force_length,
            force_velocity,
        }
    }

    /// Active force-length multiplier at normalized fiber length `l~`.
    pub fn active_force_length(&self, l: f64) -> f64 {
        self.active_force_length.value(l)
    }

    /// Force-velocity multiplier at normalized lengthening speed `v`.
    pub fn force_velocity(&self, v: f64) -> f64 {
        self.force_velocity.value(v)
    }

    /// The static-optimization capacity with an inextensible tendon at musculotendon length
    /// `l_mt` (m) and lengthening speed `v_mt` (m/s): `F_max f_L f_V cos(a)` with the fiber
    /// length of the constant-thickness pennation, `l_M = sqrt(h^2 + (l_mt - l_s)^2)` (`h =
    /// l_o sin a_o`, the maximum pennation `acos 0.1`), the fiber speed `v_mt cos a`, and no
    /// passive or damping force; zero at or below the shortest fiber length.
    pub fn capacity(&self, l_mt: f64, v_mt: f64) -> f64 {
        let (lo, ls) = (self.optimal_fiber_length, self.tendon_slack_length);
        let h = lo * self.pennation_angle_at_optimal.sin();
        let max_pennation = 0.1f64.acos();
        let pennated_min = if max_pennation > 0.0 && h > 0.0 {
            h / max_pennation.sin()
        } else {
            0.01 * lo
        };
        let shortest = (0.4441 * lo).max(pennated_min);
        let along = l_mt - ls;
        let l_m = if along >= pennated_min * max_pennation.cos() {
            (h * h + along * along).sqrt()
        } else {
            pennated_min
        };
        if !(l_m > shortest) {
            return 0.0;
        }
        let pennation = (h / l_m).clamp(0.0, max_pennation.sin()).asin();
        let v = v_mt * pennation.cos() / (lo * self.max_contraction_velocity);
        self.max_isometric_force
            * self.active_force_length(l_m / lo)
            * self.force_velocity(v)
            * pennation.cos()
    }
}
