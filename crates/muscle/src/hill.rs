//! Hill-type muscle-tendon units: the curves of Thelen (2003) in the form of OpenSim's
//! `Thelen2003Muscle_Deprecated`, the compliant-tendon isometric equilibrium, and the force
//! a muscle can exert at full activation that static optimization with muscle physiology
//! scales by the activation.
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
//!   `v = -cos(a_o) dL/dt / (v_max l_o)`.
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

/// `1.8 - 1.8 / (1 + exp((0.04 - v) / 0.18))` of the normalized shortening speed `v`.
pub fn force_velocity_sigmoid(v: f64) -> f64 {
    1.8 - 1.8 / (1.0 + ((0.04 - v) / 0.18).exp())
}
