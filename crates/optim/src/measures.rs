//! Human performance measures of posture prediction, each a value and its analytic gradient
//! with respect to the posture `q`.
//!
//! All functions write the gradient into `grad` (length `nv`), **adding** to what is there
//! (`grad[i] += w * df/dq_i`) so several weighted measures can be accumulated into one buffer;
//! they return the unweighted value. None allocates.

use glam::DVec3;
use skeleton::com::potential_energy_gradient;
use skeleton::jacobian::{frame_angular_jacobian, point_jacobian};
use skeleton::{Data, Model};

/// Weighted joint displacement from the neutral posture, range-normalized:
/// `f = sum_i w_i ((q_i - qN_i) / (qU_i - qL_i))^2`.
///
/// `weights` has length `nv`; DOF with zero range or zero weight contribute nothing.
/// Adds `scale * df/dq` to `grad`.
pub fn joint_displacement(
    model: &Model,
    q: &[f64],
    weights: &[f64],
    scale: f64,
    grad: &mut [f64],
) -> f64 {
    let mut f = 0.0;
    for i in 0..model.nv().min(q.len()).min(weights.len()).min(grad.len()) {
        let range = model.upper[i] - model.lower[i];
        if range <= 0.0 || weights[i] == 0.0 {
            continue;
        }
        let d = (q[i] - model.neutral[i]) / range;
        f += weights[i] * d * d;
        grad[i] += scale * 2.0 * weights[i] * d / range;
    }
    f
}

/// Penalty constant `G` of the discomfort function (Marler et al. 2005).
pub const DISCOMFORT_G: f64 = 1.0e6;

/// Marler's limit penalty `Q(x) = (0.5 sin(5 x + 1.571) + 0.5)^100` for the normalized distance
/// `x` in [0, 1] of a joint from one of its limits; `Q(0) ~ 1`, `Q(0.1) ~ 2e-3`, and it is
/// negligible beyond. Returns `(Q, dQ/dx)`.
///
/// For `x` in [`PENALTY_NEGLIGIBLE`] `Q < 1e-30` and `|dQ/dx| < 1e-27`, and both are returned
/// as zero without evaluating the sine: most joints of a posture sit there.
#[inline]
pub fn limit_penalty(x: f64) -> (f64, f64) {
    if x >= PENALTY_NEGLIGIBLE.0 && x <= PENALTY_NEGLIGIBLE.1 {
        return (0.0, 0.0);
    }
    let a = 5.0 * x + 1.571;
    let (s, c) = skeleton::fastmath::sin_cos(a);
    let base = 0.5 * s + 0.5;
    let p99 = base.powi(99);
    (p99 * base, 100.0 * p99 * 0.5 * c * 5.0)
}

/// [`limit_penalty`] with its second derivative: `(Q, dQ/dx, d²Q/dx²)`, zero on
/// [`PENALTY_NEGLIGIBLE`] (where `|d²Q/dx²| < 1e-24`).
#[inline]
pub fn limit_penalty_d2(x: f64) -> (f64, f64, f64) {
    if x >= PENALTY_NEGLIGIBLE.0 && x <= PENALTY_NEGLIGIBLE.1 {
        return (0.0, 0.0, 0.0);
    }
    let a = 5.0 * x + 1.571;
    let (s, c) = skeleton::fastmath::sin_cos(a);
    // Q = b^100 with b = (sin a + 1) / 2, b' = 2.5 cos a, b'' = -12.5 sin a.
    let base = 0.5 * s + 0.5;
    let (d1, d2) = (2.5 * c, -12.5 * s);
    let p98 = base.powi(98);
    let p99 = p98 * base;
    (
        p99 * base,
        100.0 * p99 * d1,
        100.0 * (99.0 * p98 * d1 * d1 + p99 * d2),
    )
}

/// The curvature of the separable part of the posture objectives, `scale_jd` times the joint
/// displacement plus `scale_dc` times the discomfort ([`joint_displacement`] with
/// `jd_weights`, [`discomfort`] with `gamma`): adds the convex part of its diagonal Hessian,
/// `max(0, d²f/dq_i²)`, to `diag`. The quasi-Newton solvers take this curvature as known and
/// learn only the rest: the walls of the discomfort change their curvature by orders of
/// magnitude within a tenth of a joint's range, faster than an update can follow.
pub fn separable_curvature(
    model: &Model,
    q: &[f64],
    jd_weights: &[f64],
    scale_jd: f64,
    gamma: &[f64],
    scale_dc: f64,
    diag: &mut [f64],
) {
    let n = model.nv().min(q.len()).min(diag.len());
    for i in 0..n {
        let wj = jd_weights.get(i).copied().unwrap_or(0.0);
        let g = gamma.get(i).copied().unwrap_or(0.0);
        diag[i] += separable_curvature_of(model, i, q[i], wj * scale_jd, g, scale_dc);
    }
}

/// The term of DOF `i` (at `q_i`) in [`separable_curvature`], with its joint displacement
/// weight `wj` (already scaled) and discomfort weight `gamma` scaled by `scale_dc`.
#[inline]
pub fn separable_curvature_of(
    model: &Model,
    i: usize,
    q_i: f64,
    wj: f64,
    gamma: f64,
    scale_dc: f64,
) -> f64 {
    let (Some(&upper), Some(&lower)) = (model.upper.get(i), model.lower.get(i)) else {
        return 0.0;
    };
    let range = upper - lower;
    if range <= 0.0 {
        return 0.0;
    }
    let rr = range * range;
    let mut h = 0.0;
    if wj != 0.0 {
        h += 2.0 * wj / rr;
    }
    if gamma != 0.0 {
        let (_, _, ddu) = limit_penalty_d2((upper - q_i) / range);
        let (_, _, ddl) = limit_penalty_d2((q_i - lower) / range);
        let c = 2.0 * gamma / (rr * DISCOMFORT_G) + (ddu + ddl) / rr;
        h += scale_dc * c.max(0.0);
    }
    h
}

/// The interval of `x` where [`limit_penalty`] is below `1e-30` (with slope below `1e-27`) and
/// is taken as zero: `sin(5 x + 1.571) < 2.3e-3` from `x = 0.3137` to `0.9429`, with a margin.
pub const PENALTY_NEGLIGIBLE: (f64, f64) = (0.315, 0.94);

/// Discomfort in the form of Marler, Yang, Arora & Abdel-Malek (2005), "Study of a new
/// discomfort function for optimization-based posture prediction" (SAE 2005-01-2680):
/// `f = (1/G) sum_i [gamma_i (dq_i)^2 + G QU_i + G QL_i]`, with the range-normalized displacement
/// `dq_i = (q_i - qN_i) / (qU_i - qL_i)`, and penalties `QU_i = Q((qU_i - q_i)/(qU_i - qL_i))`,
/// `QL_i = Q((q_i - qL_i)/(qU_i - qL_i))` ([`limit_penalty`]) that rise steeply within about a
/// tenth of the range from either limit. `gamma` (length `nv`) weights each DOF; DOF with
/// `gamma_i = 0` or zero range are left out entirely (root DOF, for instance).
/// Adds `scale * df/dq` to `grad`.
pub fn discomfort(model: &Model, q: &[f64], gamma: &[f64], scale: f64, grad: &mut [f64]) -> f64 {
    let mut f = 0.0;
    for i in 0..model.nv().min(q.len()).min(gamma.len()).min(grad.len()) {
        let range = model.upper[i] - model.lower[i];
        if range <= 0.0 || gamma[i] == 0.0 {
            continue;
        }
        let d = (q[i] - model.neutral[i]) / range;
        let (qu, dqu) = limit_penalty((model.upper[i] - q[i]) / range);
        let (ql, dql) = limit_penalty((q[i] - model.lower[i]) / range);
        f += gamma[i] * d * d / DISCOMFORT_G + qu + ql;
        grad[i] +=
            scale * (2.0 * gamma[i] * d / (range * DISCOMFORT_G) - dqu / range + dql / range);
    }
    f
}

/// Change of gravitational potential energy from the neutral posture (J):
/// `f = V(q) - v_neutral_j`, with `V = M g z_com`. Pass `V(q_N)` as `v_neutral_j`.
/// Adds `scale * dV/dq` to `grad`. Uses `data.jacobian_scratch` and `tmp` (length `nv`).
/// Precondition: forward kinematics has been called for `q`.
pub fn delta_potential_energy(
    model: &Model,
    data: &mut Data,
    v_neutral_j: f64,
    scale: f64,
    tmp: &mut [f64],
    grad: &mut [f64],
) -> f64 {
    let v = potential_energy_gradient(model, data, tmp);
    for (g, t) in grad.iter_mut().zip(tmp.iter()) {
        *g += scale * t;
    }
    v - v_neutral_j
}

/// How far the eyes turn in the head before the head itself must turn (rad): yaw to either
/// side, pitch down and up from the head's line of sight.
///
/// Sources: yaw, the maximum horizontal viewing angle without head movement, 35 degrees either
/// side (MIL-STD-1472G, as NUREG-0700 Rev. 3 section 11.3.1.2-2 gives it; 15 degrees is the
/// preferred range); pitch down, 41 degrees: the preferred declination of the line of sight
/// with head and trunk upright, 29 degrees below horizontal, plus one standard deviation,
/// 11.6 degrees (Kroemer & Hill 1986, Ergonomics 29(9)), so that the eyes alone take the
/// gaze down to where 84 % of their subjects chose to look; pitch up, 15 degrees (the
/// standard's preferred range; we found no published maximum for upward gaze that names its
/// conditions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeRange {
    /// Yaw either side (rad).
    pub yaw_rad: f64,
    /// Pitch below the head's line of sight (rad).
    pub down_rad: f64,
    /// Pitch above it (rad).
    pub up_rad: f64,
}

impl EyeRange {
    /// The published range above.
    pub const PUBLISHED: EyeRange = EyeRange {
        yaw_rad: 35.0 * std::f64::consts::PI / 180.0,
        down_rad: 40.6 * std::f64::consts::PI / 180.0,
        up_rad: 15.0 * std::f64::consts::PI / 180.0,
    };

    /// Eyes that do not turn: the line of sight is the head's (the founding paper's measure).
    pub const FIXED: EyeRange = EyeRange {
        yaw_rad: 0.0,
        down_rad: 0.0,
        up_rad: 0.0,
    };
}

/// What the vision measure needs: the eyes and the head's line of sight, fixed in the head
/// frame, and how far the eyes turn from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaze {
    /// Joint frame of the head.
    pub head_joint: usize,
    /// Point between the eyes, in the head frame (m).
    pub eye_in_head: DVec3,
    /// Unit line-of-sight direction of the head (eyes straight ahead), in the head frame.
    pub sight_in_head: DVec3,
    /// Unit axis of the head frame that is horizontal (left-right) when the head is upright.
    pub lateral_in_head: DVec3,
    /// The eyes' range in the head.
    pub eyes: EyeRange,
}

impl Gaze {
    /// The gaze of the mannequin body: eyes at the `eyes` point, looking along the head frame's
    /// image of the world +X axis of the zero posture, lateral axis the image of +Y, the eyes
    /// turning within [`EyeRange::PUBLISHED`].
    pub fn of_body(model: &Model) -> Option<Gaze> {
        let p = &model.points[model.point_index("eyes").ok()?];
        let r = model.world_from_joint_zero[p.joint].matrix3;
        Some(Gaze {
            head_joint: p.joint,
            eye_in_head: p.point_in_joint,
            sight_in_head: r.transpose() * DVec3::X,
            lateral_in_head: r.transpose() * DVec3::Y,
            eyes: EyeRange::PUBLISHED,
        })
    }

    /// The eyes' line of sight in the world for the eye angles of a [`VisionValue`], with the
    /// head frame `world_from_head`: the head's line of sight turned by `yaw` to the left and
    /// `pitch` up.
    pub fn eye_sight(&self, world_from_head: &glam::DAffine3, yaw: f64, pitch: f64) -> DVec3 {
        let s = world_from_head.matrix3 * self.sight_in_head;
        let lat = world_from_head.matrix3 * self.lateral_in_head;
        let up = s.cross(lat);
        let (sy, cy) = yaw.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        (s * cy + lat * sy) * cp + up * sp
    }
}

/// Weight of the fixation term of [`vision`]: `EYE_FIXATION_WEIGHT * 2 (1 - cos theta)`
/// (about `EYE_FIXATION_WEIGHT * theta^2`) for the angle the eyes leave uncovered.
pub const EYE_FIXATION_WEIGHT: f64 = 2.0;

/// Width over which [`beyond`] eases from the range into the outside (rad, 3 degrees).
const EYE_EASE_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// The part of `x` beyond `[-lo, hi]` (0 inside) and its slope, eased over
/// [`EYE_EASE_RAD`] past either end so that it is twice continuously differentiable: with
/// `s = t / e` (`t` the distance past the end, `e` the width) it is `e (s^3 - s^4 / 2)` up to
/// `s = 1`, then `t - e / 2`; its slope rises as `3 s^2 - 2 s^3`.
fn beyond(x: f64, lo: f64, hi: f64) -> (f64, f64) {
    let e = EYE_EASE_RAD;
    let ease = |t: f64| {
        if t >= e {
            (t - 0.5 * e, 1.0)
        } else {
            let s = t / e;
            (
                e * (s * s * s - 0.5 * s * s * s * s),
                s * s * (3.0 - 2.0 * s),
            )
        }
    };
    if x > hi {
        ease(x - hi)
    } else if x < -lo {
        let (r, d) = ease(-lo - x);
        (-r, d)
    } else {
        (0.0, 0.0)
    }
}

/// Value of the vision measure at a posture.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VisionValue {
    /// Visual acuity `exp(-7 (1 - cos theta)^2)` (founding paper, equation (2)), 1 when looking
    /// straight at the target.
    pub acuity: f64,
    /// Angle theta between the eyes' line of sight and the eye-to-target line (rad): what
    /// the eyes, turned as far as their range allows, leave the head to cover.
    pub angle_rad: f64,
    /// The eyes' yaw in the head (rad, + to the left), within their range.
    pub eye_yaw_rad: f64,
    /// The eyes' pitch in the head (rad, + up), within their range.
    pub eye_pitch_rad: f64,
    /// Head tilt: the vertical component of the head's lateral axis (sine of the roll angle).
    pub head_tilt: f64,
    /// The objective `(1 - acuity) + fixation + tilt_weight * head_tilt^2` ([`vision`]).
    pub objective: f64,
}

/// Scratch columns for [`vision`]: two Jacobians of length `nv`.
#[derive(Debug, Clone)]
pub struct VisionScratch {
    jac_point: Vec<DVec3>,
    jac_angular: Vec<DVec3>,
}

impl VisionScratch {
    /// Buffers for a model with `nv` DOF.
    pub fn new(nv: usize) -> Self {
        Self {
            jac_point: vec![DVec3::ZERO; nv],
            jac_angular: vec![DVec3::ZERO; nv],
        }
    }
}

/// The vision performance measure of the founding paper, with eyes: maximize visual acuity
/// `f_acuity = exp(-7 (1 - cos theta)^2)` (its equation (2)), theta the angle between the
/// eyes' line of sight and the line from the eyes to the target, while the head stays untilted
/// about the axis out of the face: minimize `(1 - f_acuity) + tilt_weight * tilt^2`. (The
/// paper's third part, keeping the neck away from its limits, is [`discomfort`] applied to the
/// neck DOF.)
///
/// The eyes turn first: the target's direction in the head, yaw `psi = atan2(l, f)` and pitch
/// `phi = atan2(v, sqrt(f^2 + l^2))` (`f`, `l`, `v` its components along the head's line of
/// sight, lateral and up axes), is followed by the eyes within [`Gaze::eyes`]; only the rest,
/// `psi_r` and `phi_r` beyond the range, is an angle off the eyes' line of sight:
/// `cos theta = cos psi_r cos phi_r`. Within the range acuity is 1 and the measure leaves the
/// neck and trunk where the other measures put them.
///
/// A person fixates what they look at: beyond the range the head turns until the eyes reach
/// the target. The acuity alone is too flat to say so (`1 - f_acuity ~ 1.75 theta^4`: 11
/// degrees cost 0.003, and a target on a table stayed 20 degrees off the line of sight), so
/// the objective adds a fixation term, [`EYE_FIXATION_WEIGHT`] `* 2 (1 - cos theta)`, about
/// `theta^2`: `(1 - f_acuity) + fixation + tilt_weight * tilt^2`. With [`EyeRange::FIXED`] and
/// no fixation this would be the paper's measure on the head's line of sight; the range's edge
/// is eased over 3 degrees (see `beyond`) so the objective is twice continuously
/// differentiable.
/// Adds `scale * d objective / dq` to `grad`. Precondition: forward kinematics has been called.
#[allow(clippy::too_many_arguments)]
pub fn vision(
    model: &Model,
    data: &Data,
    gaze: &Gaze,
    target_in_world: DVec3,
    tilt_weight: f64,
    scale: f64,
    scratch: &mut VisionScratch,
    grad: &mut [f64],
) -> VisionValue {
    let w = data.world_from_joint[gaze.head_joint];
    let eye = point_jacobian(
        model,
        data,
        gaze.head_joint,
        gaze.eye_in_head,
        &mut scratch.jac_point,
    );
    frame_angular_jacobian(model, data, gaze.head_joint, &mut scratch.jac_angular);
    let s = w.matrix3 * gaze.sight_in_head;
    let lat = w.matrix3 * gaze.lateral_in_head;
    let up = s.cross(lat);
    let d = target_in_world - eye;
    let dist = d.length();
    if dist <= 1e-9 || !dist.is_finite() {
        return VisionValue {
            acuity: 1.0,
            angle_rad: 0.0,
            eye_yaw_rad: 0.0,
            eye_pitch_rad: 0.0,
            head_tilt: lat.z,
            objective: tilt_weight * lat.z * lat.z,
        };
    }
    let u = d / dist;
    let (f, l, v) = (u.dot(s), u.dot(lat), u.dot(up));
    let h2 = f * f + l * l;
    let h = h2.sqrt();
    let r = gaze.eyes;
    // The target's yaw and pitch in the head, and the part the eyes cannot follow.
    let (psi, phi) = (l.atan2(f), v.atan2(h));
    let (psi_r, dpsi_r) = beyond(psi, r.yaw_rad, r.yaw_rad);
    let (phi_r, dphi_r) = beyond(phi, r.down_rad, r.up_rad);
    let (spr, cpr) = psi_r.sin_cos();
    let (sfr, cfr) = phi_r.sin_cos();
    let cos = (cpr * cfr).clamp(-1.0, 1.0);
    let one_minus = 1.0 - cos;
    let acuity = (-7.0 * one_minus * one_minus).exp();
    // d(1 - acuity + fixation)/dcos = -acuity * 14 (1 - cos) - 2 w_fix.
    let dobj_dcos = -acuity * 14.0 * one_minus - 2.0 * EYE_FIXATION_WEIGHT;
    let tilt = lat.z;
    // Straight up or down the yaw is undefined: the eyes' pitch limit alone counts there.
    let yaw_defined = h > 1e-9;
    let nu = u.dot(up);
    debug_assert!(nu.is_finite());
    for j in 0..model.nv().min(grad.len()) {
        let omega = scratch.jac_angular[j];
        let ds = omega.cross(s);
        let dlat = omega.cross(lat);
        let dup = omega.cross(up);
        // d u = (I - u u^T) dd / |d|, dd = -J_eye.
        let dd = -scratch.jac_point[j];
        let du = (dd - u * u.dot(dd)) / dist;
        let df = du.dot(s) + u.dot(ds);
        let dl = du.dot(lat) + u.dot(dlat);
        let dv = du.dot(up) + u.dot(dup);
        let (dpsi, dphi) = if yaw_defined {
            let dh = (f * df + l * dl) / h;
            ((f * dl - l * df) / h2, (h * dv - v * dh) / (h2 + v * v))
        } else {
            (0.0, 0.0)
        };
        let dcos = -spr * cfr * dpsi_r * dpsi - cpr * sfr * dphi_r * dphi;
        let dtilt = dlat.z;
        grad[j] += scale * (dobj_dcos * dcos + tilt_weight * 2.0 * tilt * dtilt);
    }
    VisionValue {
        acuity,
        angle_rad: cos.acos(),
        eye_yaw_rad: psi - psi_r,
        eye_pitch_rad: phi - phi_r,
        head_tilt: tilt,
        objective: (1.0 - acuity)
            + 2.0 * EYE_FIXATION_WEIGHT * one_minus
            + tilt_weight * tilt * tilt,
    }
}
