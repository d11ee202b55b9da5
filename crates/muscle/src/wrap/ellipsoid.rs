//! Wrapping over an ellipsoid as OpenSim's `WrapEllipsoid` (method "hybrid") places the path,
//! so that imported OpenSim models produce OpenSim's lengths and moment arms.
//!
//! The construction, in coordinates scaled by `3 / (a_x + a_y + a_z)`:
//! 1. No wrap when an end point is inside (`sum (p_i / a_i)^2 - 1 < -1e-4`), when the end
//!    points are seen in nearly the same direction from the centre, or when the straight
//!    segment does not pierce the ellipsoid (the quadrant does not force a wrap); `r1`, `r2`
//!    are the piercing points.
//! 2. A point `c1` on the ellipsoid sets the wrapping plane. With `mu_i = |d_i|` the direction
//!    cosines of the segment, the "axial" candidate is the point of the chord `r1 r2` where
//!    the coordinate of the most parallel axis is zero, projected to the closest ellipsoid
//!    point within that coordinate plane; its weight fades to `mu = 0.7073` when that chord
//!    parameter is within 0.3 of either end. The "fan" candidate averages the unit directions
//!    from 298 chord points to their closest ellipsoid points, and projects the chord's
//!    midpoint moved by that average. `mu >= 0.9` takes the axial candidate, `mu <= 0.7073`
//!    the fan's, and in between the closest point to their linear blend.
//! 3. A quadrant (`+/-` axis) reflects `c1` to its side when it lies on the other, and moves
//!    its coordinate toward zero by the fan's weight (then projects it again).
//! 4. The plane through `p1`, `p2` and `c1` cuts the ellipsoid in an ellipse; the tangent
//!    points are those of the tangent lines from `p1` and `p2` to that ellipse on `c1`'s side
//!    (found exactly: the affine map to the unit sphere takes the section to a circle and
//!    keeps tangency), and the surface path is the ellipse's arc through `c1`'s side.
//!
//! The closest point of an ellipsoid to a point is the Lagrange condition
//! `x_i = a_i^2 u_i / (t + a_i^2)`, whose multiplier `t` is found by Newton's method on the
//! polynomial form from `t = 0` (inside) or `t = max(a) |u|` (outside), with the point-to-
//! ellipse problem of a coordinate plane for points on (within 2e-13 of) one. The fan's 298
//! interior points take the same multiplier as the one root of a monotone function, warm
//! from their neighbours ([`interior_multiplier`]): the same points, five times sooner. On
//! x86_64 the fan's points go through SSE2 two at a time (one of each chain of warm starts),
//! with the scalar operations in the same order: the same sum to the last bit, 1.3 to 1.4 times
//! sooner.

use glam::{DVec2, DVec3};

use super::{Quadrant, Wrap, circle_wraps, positive_angle};

const ROUNDOFF: f64 = 2e-13;
const MU_BLEND_MIN: f64 = 0.7073;
const MU_BLEND_MAX: f64 = 0.9;
const FAN_SAMPLES: usize = 300;
/// Interleaved chains of warm starts along the fan.
const FAN_CHAINS: usize = 2;
const SV_BOUNDARY_BLEND: f64 = 0.3;
/// The tolerance on the polynomial form `|f| < 1e-9` of the closest-point iteration.
const POLYNOMIAL_TOLERANCE: f64 = 1e-9;
/// A fan point takes the root of [`interior_multiplier`] only where the polynomial form's
/// tolerance would move its direction by less than this.
const DIRECTION_TOLERANCE: f64 = 1e-5;

/// Closest point of the ellipse `(x/a)^2 + (y/b)^2 = 1` to `(u, v)`.
fn closest_on_ellipse(a: f64, b: f64, u: f64, v: f64) -> (f64, f64) {
    let (a2, b2) = (a * a, b * b);
    let near_x = u.abs() <= ROUNDOFF;
    let near_y = v.abs() <= ROUNDOFF;
    if near_x && near_y {
        return if a < b {
            (if u < 0.0 { -a } else { a }, v)
        } else {
            (u, if v < 0.0 { -b } else { b })
        };
    }
    if near_x {
        if a >= b || v.abs() >= b - a2 / b {
            return (u, if v >= 0.0 { b } else { -b });
        }
        let y = b2 * v / (b2 - a2);
        let ydb = y / b;
        return (a * (1.0 - ydb * ydb).abs().sqrt(), y);
    }
    if near_y {
        if b >= a || u.abs() >= a - b2 / a {
            return (if u >= 0.0 { a } else { -a }, v);
        }
        let x = a2 * u / (a2 - b2);
        let xda = x / a;
        return (x, b * (1.0 - xda * xda).abs().sqrt());
    }
    let (a2u2, b2v2) = (a2 * u * u, b2 * v * v);
    let mut t = if (u / a).powi(2) + (v / b).powi(2) < 1.0 {
        0.0
    } else {
        a.max(b) * (u * u + v * v).sqrt()
    };
    let (mut p, mut q) = (t + a2, t + b2);
    for _ in 0..64 {
        p = t + a2;
        q = t + b2;
        let f = p * p * q * q - a2u2 * q * q - b2v2 * p * p;
        if f.abs() < POLYNOMIAL_TOLERANCE {
            break;
        }
        let fp = 2.0 * (p * q * (p + q) - a2u2 * q - b2v2 * p);
        t -= f / fp;
    }
    (a2 * u / p, b2 * v / q)
}

/// Closest point of the ellipsoid with semi-axes `a` to `u`; with `axis`, within the
/// coordinate plane of that axis (its coordinate kept).
fn closest_on_ellipsoid(a: DVec3, u: DVec3, axis: Option<usize>) -> DVec3 {
    let axis = axis.or_else(|| {
        let mut best: Option<(usize, f64)> = None;
        for i in 0..3 {
            if u[i].abs() <= ROUNDOFF {
                let sum = (0..3).filter(|&j| j != i).map(|j| a[j]).sum::<f64>();
                if best.is_none_or(|(_, s)| sum < s) {
                    best = Some((i, sum));
                }
            }
        }
        best.map(|(i, _)| i)
    });
    match axis {
        Some(0) => {
            let (y, z) = closest_on_ellipse(a.y, a.z, u.y, u.z);
            DVec3::new(u.x, y, z)
        }
        Some(1) => {
            let (z, x) = closest_on_ellipse(a.z, a.x, u.z, u.x);
            DVec3::new(x, u.y, z)
        }
        Some(_) => {
            let (x, y) = closest_on_ellipse(a.x, a.y, u.x, u.y);
            DVec3::new(x, y, u.z)
        }
        None => {
            let a2 = a * a;
            let (a2u2, b2v2, c2w2) = (a2.x * u.x * u.x, a2.y * u.y * u.y, a2.z * u.z * u.z);
            let mut t = if (u / a).length_squared() < 1.0 {
                0.0
            } else {
                a.max_element() * u.length()
            };
            for _ in 0..64 {
                let (p, q, r) = (t + a2.x, t + a2.y, t + a2.z);
                let (p2, q2, r2) = (p * p, q * q, r * r);
                let f = p2 * q2 * r2 - a2u2 * q2 * r2 - b2v2 * p2 * r2 - c2w2 * p2 * q2;
                if f.abs() < POLYNOMIAL_TOLERANCE {
                    break;
                }
                let (pq, pr, qr) = (p * q, p * r, q * r);
                let fp = 2.0
                    * (p * q * r * (qr + pr + pq)
                        - a2u2 * qr * (q + r)
                        - b2v2 * pr * (p + r)
                        - c2w2 * pq * (p + q));
                t -= f / fp;
            }
            // The point of the last multiplier (OpenSim takes that of the one that met the
            // tolerance; after 64 iterations without, the last).
            DVec3::new(
                a2.x * u.x / (t + a2.x),
                a2.y * u.y / (t + a2.y),
                a2.z * u.z / (t + a2.z),
            )
        }
    }
}

/// The multiplier `t` of the closest ellipsoid point `x_i = a_i^2 u_i / (t + a_i^2)` to an
/// interior point `u` with no coordinate within [`ROUNDOFF`] of zero, and `1 / (t + a_i^2)`:
/// the root of `G(t) = sum_i (a_i u_i / (t + a_i^2))^2 - 1`, which is decreasing and convex
/// on `t > -min a_i^2` and has there its one root, in `(-min a_i^2, 0)` (`G(0) < 0` inside).
/// Newton's method from `start`, kept inside the bracket by bisection; it stops once the
/// step's quadratic error estimate
/// `G'' / (2 G') step^2` is below `1e-13` (the polynomial form's own tolerance leaves `t` off
/// by about `1e-9 / |f'|`), and updates `1 / (t + a_i^2)` by the step to second order.
fn interior_multiplier(a2: DVec3, au2: DVec3, start: f64) -> (f64, DVec3) {
    let k = if a2.x <= a2.y && a2.x <= a2.z {
        0
    } else if a2.y <= a2.z {
        1
    } else {
        2
    };
    // The domain's end; the bisection below narrows it.
    let mut lo = -a2[k];
    let mut hi = 0.0;
    let mut t = if start > lo && start < hi {
        start
    } else {
        0.5 * (lo + hi)
    };
    let mut inv = DVec3::ONE / (a2 + DVec3::splat(t));
    for _ in 0..200 {
        let w = au2 * inv * inv;
        let g = w.x + w.y + w.z - 1.0;
        let wi = w * inv;
        let g1 = -2.0 * (wi.x + wi.y + wi.z);
        if g > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        if g == 0.0 || !(g1 < 0.0) {
            return (t, inv);
        }
        let step = -g / g1;
        let next = t + step;
        if next > lo && next < hi {
            let wii = wi * inv;
            let g2 = 6.0 * (wii.x + wii.y + wii.z);
            if g2.abs() * step * step < 2e-13 * g1.abs() {
                // 1 / (d + step) = inv / (1 + s), s = step inv, |s| below 1e-5 here.
                let s = inv * step;
                return (next, inv * (DVec3::ONE - s + s * s));
            }
            t = next;
        } else {
            t = 0.5 * (lo + hi);
        }
        if hi - lo <= 1e-16 * (1.0 + lo.abs()) {
            break;
        }
        inv = DVec3::ONE / (a2 + DVec3::splat(t));
    }
    (t, DVec3::ONE / (a2 + DVec3::splat(t)))
}

/// The fan: the sum over the chord points `r1 + chord * i / 300`, `i = 1..=298`, of the unit
/// directions to their closest ellipsoid points ([`fan_point`]). Each interior point's
/// multiplier starts from the cubic extrapolation of those of the points 2, 4, 6 and 8
/// before it (the chord is smooth, so one Newton step mostly suffices); the two interleaved
/// chains keep the points' solves independent of their next neighbours'. On x86_64 the two
/// chains' points go through SSE2 in pairs ([`pair`]), with the same operations in the same
/// order as [`fan_point`], so the sum is the same to the last bit.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
fn fan_sum(a: DVec3, r1: DVec3, chord: DVec3) -> DVec3 {
    pair::fan_sum(a, r1, chord)
}

/// See the x86_64 [`fan_sum`].
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
fn fan_sum(a: DVec3, r1: DVec3, chord: DVec3) -> DVec3 {
    fan_sum_scalar(a, r1, chord)
}

/// The chord point `i` of the fan.
fn fan_chord_point(r1: DVec3, chord: DVec3, i: usize) -> DVec3 {
    r1 + chord * (i as f64 / FAN_SAMPLES as f64)
}

/// The warm start of a chain from its last four multipliers, newest last (NaN: none).
fn fan_start(h: &[f64; 4]) -> f64 {
    if h[0].is_finite() {
        4.0 * h[3] - 6.0 * h[2] + 4.0 * h[1] - h[0]
    } else if h[1].is_finite() {
        3.0 * h[3] - 3.0 * h[2] + h[1]
    } else if h[3].is_finite() {
        h[3]
    } else {
        0.0
    }
}

/// A chain's history after a point with multiplier `t` (None: it restarts).
fn fan_push(h: &mut [f64; 4], t: Option<f64>) {
    *h = match t {
        Some(t) => [h[1], h[2], h[3], t],
        None => [f64::NAN; 4],
    };
}

/// [`fan_sum`] one point at a time.
#[cfg_attr(
    all(target_arch = "x86_64", target_feature = "sse2", not(test)),
    allow(dead_code)
)]
fn fan_sum_scalar(a: DVec3, r1: DVec3, chord: DVec3) -> DVec3 {
    let a2 = a * a;
    let inv_a = DVec3::ONE / a;
    let mut sum = DVec3::ZERO;
    let mut last = [[f64::NAN; 4]; FAN_CHAINS];
    for i in 1..FAN_SAMPLES - 1 {
        let sv = fan_chord_point(r1, chord, i);
        let h = &mut last[i % FAN_CHAINS];
        let (closest, t) = fan_point(a, a2, inv_a, sv, fan_start(h));
        fan_push(h, t);
        sum += (closest - sv).normalize_or_zero();
    }
    sum
}

/// The fan two points at a time with SSE2 (part of every x86_64 processor): the points
/// `i` and `i + 1`, one of each chain, share the lanes. A pair takes the common case of
/// [`fan_point`] (interior, off the coordinate planes, a warm start inside the bracket, one
/// Newton step that stays inside it and meets the stop, the direction test passed); a point
/// of a pair outside it takes [`fan_point`] itself. Every lane operation is the scalar one,
/// in the same order, so each point's direction and multiplier are those of [`fan_point`].
// The SSE2 intrinsics are unsafe to call outside functions that enable the feature, even
// where the target has it; each call is sound where SSE2 is enabled, as the cfg requires.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[allow(unsafe_code)]
mod pair {
    use std::arch::x86_64::{
        __m128d, _mm_add_pd, _mm_and_pd, _mm_andnot_pd, _mm_cmpgt_pd, _mm_cmplt_pd, _mm_cmpneq_pd,
        _mm_cvtsd_f64, _mm_div_pd, _mm_movemask_pd, _mm_mul_pd, _mm_or_pd, _mm_set_pd, _mm_set1_pd,
        _mm_sqrt_pd, _mm_sub_pd, _mm_unpackhi_pd, _mm_xor_pd,
    };
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use glam::DVec3;

    use super::{
        DIRECTION_TOLERANCE, FAN_CHAINS, FAN_SAMPLES, POLYNOMIAL_TOLERANCE, ROUNDOFF, fan_point,
        fan_push, fan_start,
    };

    /// Two lanes of `f64`.
    #[derive(Clone, Copy)]
    struct F2(__m128d);

    /// Two lanes of a comparison (all bits set: true).
    #[derive(Clone, Copy)]
    struct M2(__m128d);

    impl F2 {
        fn splat(v: f64) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_set1_pd(v)) }
        }
        fn new(lo: f64, hi: f64) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_set_pd(hi, lo)) }
        }
        fn lane(self, k: usize) -> f64 {
            if k == 0 {
                // SAFETY: SSE2 is enabled (the module's cfg).
                unsafe { _mm_cvtsd_f64(self.0) }
            } else {
                // SAFETY: SSE2 is enabled (the module's cfg).
                unsafe { _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0)) }
            }
        }
        fn abs(self) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_andnot_pd(_mm_set1_pd(-0.0), self.0)) }
        }
        fn sqrt(self) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_sqrt_pd(self.0)) }
        }
        fn lt(self, o: F2) -> M2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { M2(_mm_cmplt_pd(self.0, o.0)) }
        }
        fn gt(self, o: F2) -> M2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { M2(_mm_cmpgt_pd(self.0, o.0)) }
        }
        fn ne(self, o: F2) -> M2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { M2(_mm_cmpneq_pd(self.0, o.0)) }
        }
        /// `if m { yes } else { no }` per lane.
        fn select(m: M2, yes: F2, no: F2) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_or_pd(_mm_and_pd(m.0, yes.0), _mm_andnot_pd(m.0, no.0))) }
        }
    }

    impl M2 {
        fn and(self, o: M2) -> M2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { M2(_mm_and_pd(self.0, o.0)) }
        }
        /// Bit `k` set: lane `k` true.
        fn bits(self) -> i32 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { _mm_movemask_pd(self.0) }
        }
    }

    impl Add for F2 {
        type Output = F2;
        fn add(self, o: F2) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_add_pd(self.0, o.0)) }
        }
    }
    impl Sub for F2 {
        type Output = F2;
        fn sub(self, o: F2) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_sub_pd(self.0, o.0)) }
        }
    }
    impl Mul for F2 {
        type Output = F2;
        fn mul(self, o: F2) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_mul_pd(self.0, o.0)) }
        }
    }
    impl Div for F2 {
        type Output = F2;
        fn div(self, o: F2) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_div_pd(self.0, o.0)) }
        }
    }
    impl Neg for F2 {
        type Output = F2;
        fn neg(self) -> F2 {
            // SAFETY: SSE2 is enabled (the module's cfg).
            unsafe { F2(_mm_xor_pd(self.0, _mm_set1_pd(-0.0))) }
        }
    }

    /// Three coordinates of two points.
    type V2 = [F2; 3];

    fn splat3(v: DVec3) -> V2 {
        [F2::splat(v.x), F2::splat(v.y), F2::splat(v.z)]
    }
    fn map2(u: V2, v: V2, f: impl Fn(F2, F2) -> F2) -> V2 {
        [f(u[0], v[0]), f(u[1], v[1]), f(u[2], v[2])]
    }
    fn mul3(u: V2, v: V2) -> V2 {
        map2(u, v, |x, y| x * y)
    }
    /// `x + y + z`, as glam adds them.
    fn sum3(u: V2) -> F2 {
        u[0] + u[1] + u[2]
    }
    /// As glam's `length_squared`.
    fn length_squared(u: V2) -> F2 {
        sum3(mul3(u, u))
    }
    fn lane3(u: V2, k: usize) -> DVec3 {
        DVec3::new(u[0].lane(k), u[1].lane(k), u[2].lane(k))
    }

    /// The directions of the chord points `i`, `i + 1` to their closest points and their
    /// multipliers, as [`fan_point`] and `normalize_or_zero` give them, for the lanes set in
    /// the returned mask (the others left to [`fan_point`]).
    struct Pair {
        direction: V2,
        t: F2,
        ok: i32,
    }

    /// The constants of one fan.
    struct Fan {
        a2: V2,
        inv_a: V2,
        /// The bracket's lower end, `-min a_i^2`.
        lo: F2,
    }

    fn pair(fan: &Fan, sv: V2, start: F2) -> Pair {
        let (zero, one) = (F2::splat(0.0), F2::splat(1.0));
        let a2 = fan.a2;
        let interior = length_squared(mul3(sv, fan.inv_a)).lt(one);
        let round = F2::splat(ROUNDOFF);
        let off_planes = sv[0]
            .abs()
            .gt(round)
            .and(sv[1].abs().gt(round))
            .and(sv[2].abs().gt(round));
        let mut ok = interior.and(off_planes);
        // interior_multiplier's first Newton step.
        let inside = start.gt(fan.lo).and(start.lt(zero));
        let t = F2::select(inside, start, F2::splat(0.5) * (fan.lo + zero));
        let mut inv = map2(a2, [t; 3], |a, t| one / (a + t));
        let au2 = mul3(mul3(a2, sv), sv);
        let w = mul3(mul3(au2, inv), inv);
        let g = sum3(w) - one;
        let wi = mul3(w, inv);
        let g1 = F2::splat(-2.0) * sum3(wi);
        let positive = g.gt(zero);
        let lo = F2::select(positive, t, fan.lo);
        let hi = F2::select(positive, zero, t);
        ok = ok.and(g.ne(zero)).and(g1.lt(zero));
        let step = -g / g1;
        let next = t + step;
        ok = ok.and(next.gt(lo)).and(next.lt(hi));
        let wii = mul3(wi, inv);
        let g2 = F2::splat(6.0) * sum3(wii);
        ok = ok.and((g2.abs() * step * step).lt(F2::splat(2e-13) * g1.abs()));
        let s = map2(inv, [step; 3], |i, st| i * st);
        inv = map2(inv, s, |i, s| i * (one - s + s * s));
        let t = next;
        // fan_point's direction test.
        let x = mul3(mul3(a2, sv), inv);
        let d = map2(a2, [t; 3], |a, t| a + t);
        let p = d[0] * d[1] * d[2];
        let wi = mul3(mul3(mul3(au2, inv), inv), inv);
        let slope = F2::splat(2.0) * sum3(wi) * p * p;
        let moved2 = length_squared(mul3(mul3(mul3(a2, sv), inv), inv))
            * F2::splat(POLYNOMIAL_TOLERANCE.powi(2));
        let v = map2(x, sv, |x, s| x - s);
        let lv = length_squared(v);
        let limit2 = F2::splat(DIRECTION_TOLERANCE.powi(2)) * lv * slope * slope;
        ok = ok.and(moved2.lt(limit2));
        // normalize_or_zero.
        let rcp = one / lv.sqrt();
        ok = ok.and(rcp.gt(zero)).and(rcp.lt(F2::splat(f64::INFINITY)));
        Pair {
            direction: map2(v, [rcp; 3], |v, r| v * r),
            t,
            ok: ok.bits(),
        }
    }

    pub(super) fn fan_sum(a: DVec3, r1: DVec3, chord: DVec3) -> DVec3 {
        let a2 = a * a;
        let inv_a = DVec3::ONE / a;
        let fan = Fan {
            a2: splat3(a2),
            inv_a: splat3(inv_a),
            lo: F2::splat(-a2.min_element()),
        };
        let (r1s, chords) = (splat3(r1), splat3(chord));
        let mut sum = DVec3::ZERO;
        let mut last = [[f64::NAN; 4]; FAN_CHAINS];
        // The pairs (1, 2), (3, 4), ... (297, 298).
        const _: () = assert!(FAN_SAMPLES.is_multiple_of(2) && FAN_CHAINS == 2);
        for i in (1..FAN_SAMPLES - 1).step_by(2) {
            let f = F2::new(i as f64, (i + 1) as f64) / F2::splat(FAN_SAMPLES as f64);
            let sv = map2(r1s, chords, |r, c| r + c * f);
            let starts = [fan_start(&last[i % 2]), fan_start(&last[(i + 1) % 2])];
            let pr = pair(&fan, sv, F2::new(starts[0], starts[1]));
            for (k, start) in starts.into_iter().enumerate() {
                let h = &mut last[(i + k) % 2];
                if pr.ok & (1 << k) != 0 {
                    fan_push(h, Some(pr.t.lane(k)));
                    sum += lane3(pr.direction, k);
                } else {
                    let sv = lane3(sv, k);
                    let (closest, t) = fan_point(a, a2, inv_a, sv, start);
                    fan_push(h, t);
                    sum += (closest - sv).normalize_or_zero();
                }
            }
        }
        sum
    }
}

/// One fan point's closest ellipsoid point (`a2 = a * a`, `inv_a = 1 / a`), and the multiplier
/// [`interior_multiplier`] found for it (from `start`) when it is interior and off the
/// coordinate planes. Where the polynomial form's tolerance would move the direction to the
/// point by more than [`DIRECTION_TOLERANCE`] (near the surface, or near a coordinate
/// plane, where OpenSim's iteration from zero can stop short), and for the other points, the
/// point is that iteration's ([`closest_on_ellipsoid`]), as OpenSim's.
fn fan_point(a: DVec3, a2: DVec3, inv_a: DVec3, sv: DVec3, start: f64) -> (DVec3, Option<f64>) {
    let interior = (sv * inv_a).length_squared() < 1.0;
    let on_plane = sv.abs().min_element() <= ROUNDOFF;
    if !interior || on_plane {
        return (closest_on_ellipsoid(a, sv, None), None);
    }
    let au2 = a2 * sv * sv;
    let (t, inv) = interior_multiplier(a2, au2, start);
    let x = a2 * sv * inv;
    // The stop |f| < 1e-9 leaves t off by 1e-9 / |f'(t)|, f' = prod_i d_i^2 |G'(t)|
    // (d_i = t + a_i^2), which moves x by |dx/dt| = |a^2 u / d^2| times that.
    let d = a2 + DVec3::splat(t);
    let p = d.x * d.y * d.z;
    let wi = au2 * inv * inv * inv;
    let slope = 2.0 * (wi.x + wi.y + wi.z) * p * p;
    let moved2 = (a2 * sv * inv * inv).length_squared() * POLYNOMIAL_TOLERANCE.powi(2);
    let limit2 = DIRECTION_TOLERANCE.powi(2) * (x - sv).length_squared() * slope * slope;
    if moved2 < limit2 {
        (x, Some(t))
    } else {
        (closest_on_ellipsoid(a, sv, None), Some(t))
    }
}

/// The wrapped segment `p1`-`p2` over the ellipsoid with semi-axes `radii` (see the module
/// documentation), or `None`.
pub(super) fn wrap(p1: DVec3, p2: DVec3, radii: DVec3, quadrant: Quadrant) -> Option<Wrap> {
    let f = 3.0 / (radii.x + radii.y + radii.z);
    let (p1, p2, a) = (p1 * f, p2 * f, radii * f);
    let level = |p: DVec3| (p / a).length_squared() - 1.0;
    if level(p1) < -1e-4 || level(p2) < -1e-4 {
        return None;
    }
    if (p1.normalize_or_zero().dot(p2.normalize_or_zero()) - 1.0).abs() < 1e-4 {
        return None;
    }
    let p1p2 = p1 - p2;
    let (f1, f2) = (p1p2 / a, p2 / a);
    let (qa, qb, qc) = (f1.dot(f1), 2.0 * f1.dot(f2), f2.dot(f2) - 1.0);
    let disc = qb * qb - 4.0 * qa * qc;
    if !(disc >= 0.0) {
        return None;
    }
    let (l1, l2) = (
        (-qb + disc.sqrt()) / (2.0 * qa),
        (-qb - disc.sqrt()) / (2.0 * qa),
    );
    if !(0.0 < l1 && l1 < 1.0 && 0.0 < l2 && l2 < 1.0) {
        return None;
    }
    let r1 = p2 + p1p2 * l1;
    let r2 = p2 + p1p2 * l2;
    let chord = r2 - r1;
    // The axial candidate of each axis, and the most parallel axis.
    let mu = p1p2.normalize_or_zero().abs();
    let mut best = 0;
    for i in 1..3 {
        if mu[i] > mu[best] {
            best = i;
        }
    }
    let t_best = -r1[best] / chord[best];
    let sv_best = r1 + chord * t_best;
    let mut mu_best = mu[best];
    let mut c1 = DVec3::ZERO;
    if mu_best > MU_BLEND_MIN {
        let s = if !(0.0..=1.0).contains(&t_best) {
            0.0
        } else if t_best < SV_BOUNDARY_BLEND {
            t_best / SV_BOUNDARY_BLEND
        } else if t_best > 1.0 - SV_BOUNDARY_BLEND {
            (1.0 - t_best) / SV_BOUNDARY_BLEND
        } else {
            1.0
        };
        if s < 1.0 {
            mu_best = MU_BLEND_MIN + s * (mu_best - MU_BLEND_MIN);
        }
        if mu_best > MU_BLEND_MIN && sv_best.is_finite() {
            c1 = closest_on_ellipsoid(a, sv_best, Some(best));
        }
    }
    let mut fan_weight = f64::NEG_INFINITY;
    if mu_best < MU_BLEND_MAX {
        let mid = r1 + chord * 0.5;
        let sum = fan_sum(a, r1, chord);
        let guess = mid + sum.normalize_or_zero();
        let fan = closest_on_ellipsoid(a, guess, None);
        if mu_best <= MU_BLEND_MIN {
            c1 = fan;
            fan_weight = 1.0;
        } else {
            let w = (mu_best - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
            c1 = closest_on_ellipsoid(a, c1 * w + fan * (1.0 - w), None);
            fan_weight = 1.0 - w;
        }
    }
    if let Quadrant::Half { axis, sign } = quadrant {
        let side = if c1[axis] >= 0.0 { 1 } else { -1 };
        if side != sign {
            let original = c1[axis];
            c1[axis] = -c1[axis];
            if fan_weight == f64::NEG_INFINITY {
                fan_weight = 1.0 - (mu_best - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN);
            }
            fan_weight = fan_weight.min(1.0);
            if fan_weight > 0.0 {
                let bisection = 0.5 * (original + c1[axis]);
                c1[axis] += fan_weight * (bisection - c1[axis]);
                c1 = closest_on_ellipsoid(a, c1, None);
            }
        }
    }
    // The plane through p1, p2 and c1, mapped to the unit sphere: n'.x' + d = 0.
    let normal = p1p2.cross(p1 - c1).normalize_or_zero();
    let offset = -normal.dot(c1);
    let mapped = normal * a;
    let len = mapped.length();
    if !(len > 0.0) || !c1.is_finite() {
        return None;
    }
    let n = mapped / len;
    let d = offset / len;
    let rho2 = 1.0 - d * d;
    if !(rho2 > 0.0) {
        return None;
    }
    let rho = rho2.sqrt();
    let centre = -n * d;
    let e1 = (c1 / a - centre).normalize_or_zero();
    let e2 = n.cross(e1);
    let to2 = |p: DVec3| {
        let v = p / a - centre;
        DVec2::new(v.dot(e1), v.dot(e2)) / rho
    };
    let (q1, q2) = (to2(p1), to2(p2));
    if !(q1.length() > 1.0 && q2.length() > 1.0) {
        return None;
    }
    // The way round whose arc holds c1 (angle 0), else the one whose arc comes nearest.
    let ways = circle_wraps(q1, q2, 1.0);
    let distance_to_c1 = |(start, sweep): (f64, f64)| -> f64 {
        let from_start = if sweep >= 0.0 {
            positive_angle(-start)
        } else {
            positive_angle(start)
        };
        if from_start <= sweep.abs() {
            0.0
        } else {
            (from_start - sweep.abs()).min(std::f64::consts::TAU - from_start)
        }
    };
    let (start, sweep) = if distance_to_c1(ways[0]) <= distance_to_c1(ways[1]) {
        ways[0]
    } else {
        ways[1]
    };
    let base = centre * a;
    let (u1, u2) = (e1 * rho * a, e2 * rho * a);
    let point = |t: f64| base + u1 * t.cos() + u2 * t.sin();
    let (ca, cb, cc) = (u1.length_squared(), u1.dot(u2), u2.length_squared());
    let steps = 32;
    let h = sweep / steps as f64;
    let (sh, ch) = h.sin_cos();
    let (mut si, mut co) = start.sin_cos();
    let mut s = 0.0;
    for i in 0..=steps {
        let speed = (ca * si * si - 2.0 * cb * si * co + cc * co * co)
            .max(0.0)
            .sqrt();
        let w = if i == 0 || i == steps {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += w * speed;
        (si, co) = (si * ch + co * sh, co * ch - si * sh);
    }
    Some(Wrap {
        t1: point(start) / f,
        t2: point(start + sweep) / f,
        surface_length: (s * h / 3.0).abs() / f,
        gradient: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fan point by point from `t = 0` on the polynomial form, as OpenSim computes it.
    fn fan_sum_from_zero(a: DVec3, r1: DVec3, chord: DVec3) -> DVec3 {
        let mut sum = DVec3::ZERO;
        for i in 1..FAN_SAMPLES - 1 {
            let sv = r1 + chord * (i as f64 / FAN_SAMPLES as f64);
            sum += (closest_on_ellipsoid(a, sv, None) - sv).normalize_or_zero();
        }
        sum
    }

    /// The warm, bracketed multipliers give the fan of the per-point solves from zero, on
    /// chords through many ellipsoids (long, flat, near-spherical) in every direction; the
    /// SSE2 fan is the scalar one to the last bit.
    #[test]
    fn the_warm_fan_is_the_fan_of_the_solves_from_zero() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst: f64 = 0.0;
        for _ in 0..3000 {
            let raw = DVec3::new(
                0.05 + 2.0 * uniform(),
                0.05 + 2.0 * uniform(),
                0.05 + 2.0 * uniform(),
            );
            let a = raw * (3.0 / (raw.x + raw.y + raw.z));
            // Two surface points (by direction), so the chord lies inside.
            let mut on_surface = || {
                let d = DVec3::new(
                    2.0 * uniform() - 1.0,
                    2.0 * uniform() - 1.0,
                    2.0 * uniform() - 1.0,
                )
                .normalize_or_zero();
                let k = 1.0 / (d / a).length();
                d * k
            };
            let (r1, r2) = (on_surface(), on_surface());
            let chord = r2 - r1;
            if chord.length() < 1e-3 {
                continue;
            }
            let ours = fan_sum(a, r1, chord);
            // The SSE2 pairs are the scalar points, bit for bit.
            let scalar = fan_sum_scalar(a, r1, chord);
            assert_eq!(
                [ours.x.to_bits(), ours.y.to_bits(), ours.z.to_bits()],
                [scalar.x.to_bits(), scalar.y.to_bits(), scalar.z.to_bits()]
            );
            let theirs = fan_sum_from_zero(a, r1, chord);
            let d = (ours - theirs).length() / theirs.length().max(1.0);
            worst = worst.max(d);
        }
        assert!(
            worst < 1e-6,
            "largest relative difference of the fan {worst:.2e}"
        );
    }
}
