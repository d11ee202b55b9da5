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
//! ellipse problem of a coordinate plane for points on (within 2e-13 of) one.

use glam::{DVec2, DVec3};

use super::{Quadrant, Wrap, circle_wraps, positive_angle};

const ROUNDOFF: f64 = 2e-13;
const MU_BLEND_MIN: f64 = 0.7073;
const MU_BLEND_MAX: f64 = 0.9;
const FAN_SAMPLES: usize = 300;
const SV_BOUNDARY_BLEND: f64 = 0.3;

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
        if f.abs() < 1e-9 {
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
                if f.abs() < 1e-9 {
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

/// The fan: the sum over the chord points `r1 + chord * i / 300`, `i = 1..=298`, of the unit
/// directions to their closest ellipsoid points, each found from `t = 0` as OpenSim's is
/// (Newton's iteration on the polynomial form can end on a stationary point other than the
/// closest one; a start from a neighbour's multiplier would sometimes reach a different root,
/// and so a different fan).
fn fan_sum(a: DVec3, r1: DVec3, chord: DVec3) -> DVec3 {
    let mut sum = DVec3::ZERO;
    for i in 1..FAN_SAMPLES - 1 {
        let sv = r1 + chord * (i as f64 / FAN_SAMPLES as f64);
        sum += (closest_on_ellipsoid(a, sv, None) - sv).normalize_or_zero();
    }
    sum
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
    })
}
