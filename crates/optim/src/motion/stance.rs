//! Double support: motions of the whole body with both feet pinned to the floor.
//!
//! # Conventions
//! - **The closed chain.** The pelvis (the six root DOF) and the upper body are B-spline
//!   profiles, as in the upper-body motion; the six DOF of each leg (hip flexion, abduction
//!   and rotation, knee, ankle dorsiflexion and inversion) are not: at every time they are
//!   the solution of the leg's inverse kinematics that puts its foot frame (the ankle
//!   inversion joint's frame) at its pinned pose, so the feet never slide or turn, at any
//!   time, not only on the grid. Six DOF for six constraints: Newton's method on the 6 x 6
//!   leg Jacobian, to 1e-12.
//! - **Velocities and accelerations of the legs** follow from the pin `J_root qd_root +
//!   J_leg qd_leg = 0` and its time derivative: `qd_leg = G qd_root` and `qdd_leg = G
//!   qdd_root + c`, with `G = -J_leg^-1 J_root` and `c = -J_leg^-1 (J' qd)` (`J' qd` from the
//!   recursion of the chain's axes); `J` is the foot frame's twist: angular
//!   velocity and the linear velocity of the frame's origin (the ankle), world axes.
//! - **Ground reaction.** RNEA of the whole tree gives the generalised forces of the six
//!   root DOF; no actuator supplies them: the ground does. They give the total wrench `W`
//!   (force `f`, moment `n` about the world origin) the feet must receive. It is shared by
//!   the two feet as the least-norm split `min sum_s |f_s|^2 + |m_s|^2 / l^2` (moments
//!   `m_s` about each ankle, `l` = [`MOMENT_SCALE_M`]) subject to `sum_s f_s = f` and
//!   `sum_s (m_s + c_s x f_s) = n`: a constant 12 x 6 matrix, since the feet do not move.
//!   The joint torques are RNEA's less the feet's wrenches through the leg Jacobians; those
//!   of the root DOF are then zero.
//! - **Balance** (the zero-moment point): the centre of pressure of `W` on the floor lies in
//!   the support polygon (the convex hull of both feet's heel, ball and toe points, inset by
//!   [`StanceSpec::cop_margin_m`]) at every grid time, and the floor pushes (`f_z` at least
//!   5 % of the weight). Each edge `e` (outward normal `u`, offset `b`) is one inequality
//!   `smin_k g_ek >= 0` with `g = ((b - margin) f_z - u . p f_z) / (m g)` (linear in `W`;
//!   the COP `p` times `f_z`), the smooth minimum `-(1/beta) ln sum exp(-beta g)` never above
//!   the true minimum.
//! - **Leg ranges** are inequalities (the legs are not variables): per leg DOF `1 - smax_k
//!   ((q - mid) / half)^2 >= 0`. The knee keeps at least [`StanceSpec::min_knee_flexion_rad`]:
//!   a straight knee is the singularity of the chain (the pelvis cannot rise further).
//!
//! # Derivatives
//! The torques depend on the root DOF through the legs. The chain rule uses `G` (exact);
//! the derivatives of `G qd`, `G qdd + c` and of the wrench maps with respect to the six
//! root coordinates are central differences (step [`FD_STEP`]) along the closure's tangent
//! `(e_j, G e_j)`: the legs are not re-solved, since the points the tangent reaches are off
//! the closed chain by O(h^2), an error of the central difference's own order. `dc / d
//! qd_root` is a central difference with a unit step, exact since `c` is quadratic in the
//! velocities. RNEA's own derivatives stay analytic.

use glam::{DAffine3, DVec3};
use serde::{Deserialize, Serialize};
use skeleton::kinematics::{chains_to, forward_kinematics, forward_kinematics_subset};
use skeleton::model::{JointKind, NO_PARENT};
use skeleton::{Data, Model, SkeletonError};

use super::{MotionError, invalid};

/// The six DOF of each leg, in chain order (prefixed by `l_` or `r_`).
pub const LEG_DOF_NAMES: [&str; 6] = [
    "hip_flexion",
    "hip_abduction",
    "hip_internal_rotation",
    "knee_flexion",
    "ankle_dorsiflexion",
    "ankle_inversion",
];

/// The points whose hull is the support polygon (prefixed by `l_` or `r_`).
pub const SOLE_POINTS: [&str; 4] = ["heel", "ball_medial", "ball_lateral", "toe_tip"];

/// Length that weighs a foot's moment against its force in the least-norm split (m).
pub const MOMENT_SCALE_M: f64 = 0.1;

/// Step of the central differences with respect to the root coordinates (m, rad).
pub const FD_STEP: f64 = 1e-5;

/// The leg's inverse kinematics keeps the knee at least this flexed (rad): the other
/// branch of the closure bends it backwards.
const KNEE_BRANCH_RAD: f64 = 1e-3;

/// How far outside its range the leg's inverse kinematics may take a leg DOF (rad); the
/// leg-range rows bring it back in.
const RANGE_SLACK_RAD: f64 = 0.3;

/// Smallest vertical ground force, as a fraction of the weight.
const MIN_VERTICAL_FORCE: f64 = 0.05;

/// Gravity (m/s²), as the model's.
const G: f64 = 9.81;

/// Options of the double support.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StanceSpec {
    /// Least knee flexion along the motion (rad). Default 0.1 (6 degrees).
    pub min_knee_flexion_rad: f64,
    /// How far inside the support polygon the centre of pressure stays (m). Default 0.02.
    pub cop_margin_m: f64,
    /// Sharpness of the balance rows' smooth minimum (1/m). Default 2000: conservative by
    /// at most `ln(n_grid) / 2000` m, 2 mm on 51 grid points.
    pub balance_sharpness: f64,
    /// Sharpness of the leg-range rows' smooth maximum. Default 100.
    pub leg_range_sharpness: f64,
}

impl Default for StanceSpec {
    fn default() -> Self {
        Self {
            min_knee_flexion_rad: 0.1,
            cop_margin_m: 0.02,
            balance_sharpness: 2000.0,
            leg_range_sharpness: 100.0,
        }
    }
}

/// One leg: its DOF (chain order) and its foot's pinned pose.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Leg {
    pub dofs: [usize; 6],
    /// `world_from_joint` of the last DOF (the foot) where it is pinned.
    pub target: DAffine3,
}

/// A balance row: `g = l . W + offset` (W = force then moment about the origin, divided by
/// the weight).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BalanceRow {
    pub l: [f64; 6],
    pub offset: f64,
}

/// A 6 x 6 LU factorisation with partial pivoting.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Lu6 {
    a: [[f64; 6]; 6],
    piv: [usize; 6],
}

impl Lu6 {
    /// Factors `a`; `None` when it is singular (a pivot below `1e-12` of the largest entry).
    pub fn new(mut a: [[f64; 6]; 6]) -> Option<Lu6> {
        let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        let mut piv = [0usize; 6];
        for k in 0..6 {
            let mut p = k;
            for r in k + 1..6 {
                if a[r][k].abs() > a[p][k].abs() {
                    p = r;
                }
            }
            if a[p][k].abs() <= 1e-12 * scale {
                return None;
            }
            a.swap(k, p);
            piv[k] = p;
            for r in k + 1..6 {
                let f = a[r][k] / a[k][k];
                a[r][k] = f;
                for c in k + 1..6 {
                    a[r][c] -= f * a[k][c];
                }
            }
        }
        Some(Lu6 { a, piv })
    }

    /// Solves `A x = b` in place.
    pub fn solve(&self, b: &mut [f64; 6]) {
        for k in 0..6 {
            b.swap(k, self.piv[k]);
        }
        for r in 1..6 {
            for c in 0..r {
                b[r] -= self.a[r][c] * b[c];
            }
        }
        for r in (0..6).rev() {
            for c in r + 1..6 {
                b[r] -= self.a[r][c] * b[c];
            }
            b[r] /= self.a[r][r];
        }
    }
}

/// The closure of both legs at one posture: `G` and `c` per leg, the leg Jacobians' columns,
/// and the factorised map from the root's generalised forces to the ground wrench.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Closure {
    /// `g[s][r][j] = d q_(leg s, DOF r) / d q_(root j)`.
    pub g: [[[f64; 6]; 6]; 2],
    /// `c[s]`: the legs' accelerations at zero root acceleration.
    pub c: [[f64; 6]; 2],
    /// Twist columns (angular, linear at the ankle) of each leg's chain: root then leg.
    cols: [[[f64; 6]; 12]; 2],
    /// `B` with `B W = tau_root`.
    root: Option<Lu6>,
    leg_lu: [Option<Lu6>; 2],
}

/// The derivatives of the closure with respect to the root coordinates (see the module
/// documentation): `k1 = d(G qd)/dq`, `k2 = d(G qdd + c)/dq`, `k3 = dc/dqd` (leg DOF x root
/// DOF, both legs stacked), `k5 = dW/dq` at fixed root forces, `k6 = d(J^T F)/dq` at fixed
/// wrench (leg DOF x root DOF).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ClosureDerivatives {
    pub k1: [[f64; 6]; 12],
    pub k2: [[f64; 6]; 12],
    pub k3: [[f64; 6]; 12],
    pub k5: [[f64; 6]; 6],
    pub k6: [[f64; 6]; 12],
    /// `hc[l] = d (J^T F)_l / d W` (leg DOF x wrench).
    pub hc: [[f64; 6]; 12],
}

/// The double support of a motion problem, compiled.
#[derive(Debug, Clone)]
pub(crate) struct Stance {
    pub spec: StanceSpec,
    pub root: [usize; 6],
    pub legs: [Leg; 2],
    /// Whether each DOF is a leg DOF (not a variable).
    pub dependent: Vec<bool>,
    /// The root and leg joints in topological order (the chain's forward kinematics).
    pub chain: Vec<usize>,
    /// `F = D W`: the feet's wrenches (force, moment about the ankle; left then right) from
    /// the ground wrench.
    pub distribution: [[f64; 6]; 12],
    pub rows: Vec<BalanceRow>,
    /// The support polygon (counter-clockwise, x y) and the floor height.
    pub polygon: Vec<[f64; 2]>,
    pub floor_z: f64,
    /// Range of each leg DOF along the motion (the knee's lower end raised).
    pub leg_lower: [f64; 12],
    pub leg_upper: [f64; 12],
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn v3(v: DVec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl Stance {
    /// Compiles the double support of `model` (the loaded model of the motion), the feet
    /// pinned where `q_initial` puts them; `q_final` must put them there too.
    pub fn new(
        model: &Model,
        spec: StanceSpec,
        q_initial: &[f64],
        q_final: &[f64],
    ) -> Result<Stance, MotionError> {
        for (what, v) in [
            ("min_knee_flexion_rad", spec.min_knee_flexion_rad),
            ("cop_margin_m", spec.cop_margin_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return invalid(format!("{what} must be finite and non-negative"));
            }
        }
        for (what, v) in [
            ("balance_sharpness", spec.balance_sharpness),
            ("leg_range_sharpness", spec.leg_range_sharpness),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return invalid(format!("{what} must be positive"));
            }
        }
        let mut data = Data::new(model);
        let (root, legs, dependent) = chain(model, &mut data, q_initial)?;
        // The final posture must stand on the same feet.
        let mut fdata = Data::new(model);
        forward_kinematics(model, &mut fdata, q_final)?;
        for leg in &legs {
            let a = leg.target;
            let b = fdata.world_from_joint[leg.dofs[5]];
            let moved = (a.translation - b.translation).length();
            let turned = (a.matrix3 - b.matrix3)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            if moved > 1e-6 || turned > 1e-6 {
                return invalid(format!(
                    "the final posture moves a foot ({:.1} mm) from where the initial posture \
                     puts it: both end postures must stand on the same feet",
                    moved * 1e3
                ));
            }
        }
        let mut leg_lower = [0.0; 12];
        let mut leg_upper = [0.0; 12];
        for s in 0..2 {
            for r in 0..6 {
                let i = legs[s].dofs[r];
                leg_lower[6 * s + r] = model.lower[i];
                leg_upper[6 * s + r] = model.upper[i];
            }
            leg_lower[6 * s + 3] = leg_lower[6 * s + 3].max(spec.min_knee_flexion_rad);
            if leg_lower[6 * s + 3] >= leg_upper[6 * s + 3] {
                return invalid("min_knee_flexion_rad is above the knee's range");
            }
        }
        for q in [q_initial, q_final] {
            for s in 0..2 {
                for r in 0..6 {
                    let v = q[legs[s].dofs[r]];
                    if v < leg_lower[6 * s + r] - 1e-9 || v > leg_upper[6 * s + r] + 1e-9 {
                        return invalid(format!(
                            "an end posture has {} = {v:.4}, outside its range along the motion \
                             [{:.4}, {:.4}] (the knee keeps min_knee_flexion_rad)",
                            model.dof_names[legs[s].dofs[r]],
                            leg_lower[6 * s + r],
                            leg_upper[6 * s + r]
                        ));
                    }
                }
            }
        }
        // The support polygon: the hull of the soles' points at the initial posture.
        let mut pts = Vec::new();
        let mut zs = 0.0;
        for side in ["l", "r"] {
            for p in SOLE_POINTS {
                let name = format!("{side}_{p}");
                let bp = model
                    .points
                    .iter()
                    .find(|b| b.name == name)
                    .ok_or_else(|| MotionError::Invalid(format!("double support needs {name}")))?;
                let w = data.world_from_joint[bp.joint].transform_point3(bp.point_in_joint);
                pts.push([w.x, w.y]);
                zs += w.z;
            }
        }
        let floor_z = zs / pts.len() as f64;
        let polygon = convex_hull(&pts);
        if polygon.len() < 3 {
            return invalid("the soles span no support polygon");
        }
        let weight_n = model.total_mass_kg() * G;
        let mut rows = Vec::new();
        let np = polygon.len();
        for e in 0..np {
            let (a, b) = (polygon[e], polygon[(e + 1) % np]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = (dx * dx + dy * dy).sqrt();
            // Counter-clockwise: the outward normal is the edge turned clockwise.
            let (ux, uy) = (dy / len, -dx / len);
            let off = ux * a[0] + uy * a[1] - spec.cop_margin_m;
            // g f_z = off f_z - ux (z0 fx - ny) - uy (nx + z0 fy).
            let z0 = floor_z;
            rows.push(BalanceRow {
                l: [-ux * z0, -uy * z0, off, -uy, ux, 0.0].map(|v| v / weight_n),
                offset: 0.0,
            });
        }
        rows.push(BalanceRow {
            l: [0.0, 0.0, 1.0 / weight_n, 0.0, 0.0, 0.0],
            offset: -MIN_VERTICAL_FORCE,
        });
        let distribution = least_norm_split([
            v3(legs[0].target.translation),
            v3(legs[1].target.translation),
        ])?;
        let chain = chains_to(model, legs.iter().map(|l| l.dofs[5]))?;
        let stance = Stance {
            spec,
            root,
            legs,
            dependent,
            chain,
            distribution,
            rows,
            polygon,
            floor_z,
            leg_lower,
            leg_upper,
        };
        // Each end must be a solution of the legs' closure.
        for q in [q_initial, q_final] {
            let mut qq = q.to_vec();
            stance.solve_legs(model, &mut data, &mut qq)?;
            if qq.iter().zip(q).any(|(a, b)| (a - b).abs() > 1e-6) {
                return invalid("an end posture's legs do not close on the pinned feet");
            }
        }
        Ok(stance)
    }

    /// Number of inequality rows: 12 leg ranges, then the balance rows.
    pub fn n_rows(&self) -> usize {
        12 + self.rows.len()
    }

    /// The twist columns of leg `s`'s chain (root then leg DOF) at the last forward
    /// kinematics: angular velocity and linear velocity of the ankle.
    fn columns(&self, model: &Model, data: &Data, s: usize) -> [[f64; 6]; 12] {
        chain_columns(model, data, &self.root, &self.legs[s])
    }

    /// Solves both legs' inverse kinematics in `q` (in place, starting from its leg values)
    /// and leaves the forward kinematics of the solution in `data`.
    pub fn solve_legs(
        &self,
        model: &Model,
        data: &mut Data,
        q: &mut [f64],
    ) -> Result<(), SkeletonError> {
        solve_chain(model, data, &self.root, &self.legs, &self.chain, q)?;
        forward_kinematics(model, data, q)
    }

    /// The closure at the posture of the last forward kinematics in `data`.
    pub fn closure(&self, model: &Model, data: &Data) -> Result<Closure, SkeletonError> {
        let mut out = self.closure_legs(model, data)?;
        let mut b = [[0.0; 6]; 6];
        for (k, &j) in self.root.iter().enumerate() {
            let f = &data.world_from_joint[j];
            let a = f.matrix3.z_axis;
            b[k] = match model.kinds[j] {
                JointKind::Prismatic => [a.x, a.y, a.z, 0.0, 0.0, 0.0],
                JointKind::Revolute => {
                    let m = a.cross(f.translation);
                    [-m.x, -m.y, -m.z, a.x, a.y, a.z]
                }
            };
        }
        out.root = Some(Lu6::new(b).ok_or_else(|| {
            SkeletonError::InvalidModel("the pelvis rotation is at gimbal lock".into())
        })?);
        Ok(out)
    }

    /// The legs' part of the closure (`G`, the columns; no root map, no `c`).
    pub fn closure_legs(&self, model: &Model, data: &Data) -> Result<Closure, SkeletonError> {
        let mut out = Closure::default();
        for s in 0..2 {
            let cols = self.columns(model, data, s);
            let mut a = [[0.0; 6]; 6];
            for r in 0..6 {
                for k in 0..6 {
                    a[r][k] = cols[6 + k][r];
                }
            }
            let lu = Lu6::new(a).ok_or_else(|| {
                SkeletonError::InvalidModel("a leg of the double support is singular".into())
            })?;
            for j in 0..6 {
                let mut b = [0.0; 6];
                for r in 0..6 {
                    b[r] = -cols[j][r];
                }
                lu.solve(&mut b);
                for r in 0..6 {
                    out.g[s][r][j] = b[r];
                }
            }
            out.cols[s] = cols;
            out.leg_lu[s] = Some(lu);
        }
        Ok(out)
    }

    /// `c` of the closure for root velocities `qd_root` (the legs' at `G qd_root`).
    fn bias(&self, model: &Model, data: &Data, cl: &Closure, qd_root: &[f64; 6]) -> [[f64; 6]; 2] {
        let mut out = [[0.0; 6]; 2];
        for s in 0..2 {
            let mut qd = [0.0; 12];
            qd[..6].copy_from_slice(qd_root);
            for r in 0..6 {
                qd[6 + r] = (0..6).map(|j| cl.g[s][r][j] * qd_root[j]).sum();
            }
            let joints: [usize; 12] = std::array::from_fn(|k| {
                if k < 6 {
                    self.root[k]
                } else {
                    self.legs[s].dofs[k - 6]
                }
            });
            let c = data.world_from_joint[self.legs[s].dofs[5]].translation;
            // Velocity of the ankle and the angular velocity carried into each joint.
            let mut cdot = DVec3::ZERO;
            for (k, col) in cl.cols[s].iter().enumerate() {
                cdot += DVec3::new(col[3], col[4], col[5]) * qd[k];
            }
            // The moving body's angular velocity and the velocity of its point `po`.
            let mut w = DVec3::ZERO;
            let mut vo = DVec3::ZERO;
            let mut po = DVec3::ZERO;
            let mut acc_w = DVec3::ZERO;
            let mut acc_v = DVec3::ZERO;
            for (k, &j) in joints.iter().enumerate() {
                let f = &data.world_from_joint[j];
                let a = f.matrix3.z_axis;
                let o = f.translation;
                let adot = w.cross(a);
                match model.kinds[j] {
                    JointKind::Revolute => {
                        // Velocity of the joint's origin, fixed in the parent body.
                        let odot = vo + w.cross(o - po);
                        acc_w += adot * qd[k];
                        acc_v += (adot.cross(c - o) + a.cross(cdot - odot)) * qd[k];
                        w += a * qd[k];
                        (vo, po) = (odot, o);
                    }
                    JointKind::Prismatic => {
                        acc_v += adot * qd[k];
                        vo += a * qd[k];
                    }
                }
            }
            let mut b = [-acc_w.x, -acc_w.y, -acc_w.z, -acc_v.x, -acc_v.y, -acc_v.z];
            if let Some(lu) = &cl.leg_lu[s] {
                lu.solve(&mut b);
            }
            out[s] = b;
        }
        out
    }

    /// Fills the legs' velocities and accelerations of `qd`, `qdd` from the root's (the
    /// closure at the last forward kinematics); returns the closure.
    pub fn leg_rates(
        &self,
        model: &Model,
        data: &Data,
        qd: &mut [f64],
        qdd: &mut [f64],
    ) -> Result<Closure, SkeletonError> {
        let mut cl = self.closure(model, data)?;
        let qd_root: [f64; 6] = std::array::from_fn(|j| qd[self.root[j]]);
        let c = self.bias(model, data, &cl, &qd_root);
        cl.c = c;
        for s in 0..2 {
            for r in 0..6 {
                let i = self.legs[s].dofs[r];
                let mut v = 0.0;
                let mut a = c[s][r];
                for j in 0..6 {
                    v += cl.g[s][r][j] * qd[self.root[j]];
                    a += cl.g[s][r][j] * qdd[self.root[j]];
                }
                qd[i] = v;
                qdd[i] = a;
            }
        }
        Ok(cl)
    }

    /// The ground wrench `W` (force, moment about the origin) from RNEA's torques.
    pub fn wrench(&self, cl: &Closure, tau: &[f64]) -> [f64; 6] {
        let mut w: [f64; 6] = std::array::from_fn(|j| tau[self.root[j]]);
        if let Some(lu) = &cl.root {
            lu.solve(&mut w);
        }
        w
    }

    /// The feet's wrenches `D W` through the leg Jacobians: the leg DOF's share (leg order).
    pub fn contact_torques(&self, cl: &Closure, w: &[f64; 6]) -> [f64; 12] {
        leg_torques(cl, &self.split(w))
    }

    /// The feet's wrenches `F = D W` (force, moment about the ankle; left then right).
    fn split(&self, w: &[f64; 6]) -> [f64; 12] {
        std::array::from_fn(|r| (0..6).map(|k| self.distribution[r][k] * w[k]).sum())
    }

    /// Turns RNEA's torques into the joint torques of the double support (the feet's
    /// wrenches taken off the legs, the root's zero); returns the ground wrench.
    pub fn apply_contact(&self, cl: &Closure, tau: &mut [f64]) -> [f64; 6] {
        let w = self.wrench(cl, tau);
        let ct = self.contact_torques(cl, &w);
        for s in 0..2 {
            for r in 0..6 {
                tau[self.legs[s].dofs[r]] -= ct[6 * s + r];
            }
        }
        for &j in &self.root {
            tau[j] = 0.0;
        }
        w
    }

    /// The largest distance of a foot's frame (the ankle) from its pin at the last forward
    /// kinematics in `data` (m).
    pub fn feet_error(&self, data: &Data) -> f64 {
        self.legs
            .iter()
            .map(|l| (data.world_from_joint[l.dofs[5]].translation - l.target.translation).length())
            .fold(0.0, f64::max)
    }

    /// The centre of pressure on the floor of wrench `w` (x, y), and `f_z`.
    pub fn centre_of_pressure(&self, w: &[f64; 6]) -> ([f64; 2], f64) {
        let (fx, fy, fz, nx, ny) = (w[0], w[1], w[2], w[3], w[4]);
        let z0 = self.floor_z;
        ([(z0 * fx - ny) / fz, (nx + z0 * fy) / fz], fz)
    }

    /// Signed distance of `p` inside the support polygon (negative outside).
    pub fn inside_distance(&self, p: [f64; 2]) -> f64 {
        let np = self.polygon.len();
        let mut d = f64::INFINITY;
        for e in 0..np {
            let (a, b) = (self.polygon[e], self.polygon[(e + 1) % np]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = (dx * dx + dy * dy).sqrt();
            let (ux, uy) = (dy / len, -dx / len);
            d = d.min(ux * a[0] + uy * a[1] - (ux * p[0] + uy * p[1]));
        }
        d
    }

    /// The closure's derivatives with respect to the root coordinates at `q` (legs solved,
    /// `data` and `cl` at `q`), root velocities and accelerations of `qd`, `qdd`, RNEA's
    /// root forces `tau_root` and the ground wrench `w`. `scratch` is a copy buffer of `q`.
    #[allow(clippy::too_many_arguments)]
    pub fn derivatives(
        &self,
        model: &Model,
        data: &Data,
        work: &mut Data,
        cl: &Closure,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &[f64],
        w: &[f64; 6],
        scratch: &mut [f64],
    ) -> Result<ClosureDerivatives, SkeletonError> {
        let mut out = ClosureDerivatives::default();
        let qd_root: [f64; 6] = std::array::from_fn(|j| qd[self.root[j]]);
        let qdd_root: [f64; 6] = std::array::from_fn(|j| qdd[self.root[j]]);
        let f = self.split(w);
        // hc = d(J^T D W)/dW.
        for k in 0..6 {
            let mut e = [0.0; 6];
            e[k] = 1.0;
            let ct = self.contact_torques(cl, &e);
            for l in 0..12 {
                out.hc[l][k] = ct[l];
            }
        }
        for j in 0..6 {
            let mut plus = ([0.0; 12], [0.0; 12], [0.0; 6], [0.0; 12]);
            let mut minus = plus;
            for (sign, slot) in [(1.0, &mut plus), (-1.0, &mut minus)] {
                scratch.copy_from_slice(q);
                let h = sign * FD_STEP;
                scratch[self.root[j]] += h;
                for s in 0..2 {
                    for r in 0..6 {
                        scratch[self.legs[s].dofs[r]] += h * cl.g[s][r][j];
                    }
                }
                // Only the chain's frames enter the closure and the wrench maps. Along the
                // closure's tangent the legs are off their pins by O(h^2) only, which the
                // central difference cancels to the same order as re-solving them would.
                forward_kinematics_subset(model, work, scratch, &self.chain)?;
                let mut c2 = self.closure(model, work)?;
                c2.c = self.bias(model, work, &c2, &qd_root);
                for s in 0..2 {
                    for r in 0..6 {
                        let mut gv = 0.0;
                        let mut ga = c2.c[s][r];
                        for i in 0..6 {
                            gv += c2.g[s][r][i] * qd_root[i];
                            ga += c2.g[s][r][i] * qdd_root[i];
                        }
                        slot.0[6 * s + r] = gv;
                        slot.1[6 * s + r] = ga;
                    }
                }
                slot.2 = self.wrench(&c2, tau);
                // J^T F at fixed F.
                slot.3 = leg_torques(&c2, &f);
            }
            let inv = 1.0 / (2.0 * FD_STEP);
            for l in 0..12 {
                out.k1[l][j] = (plus.0[l] - minus.0[l]) * inv;
                out.k2[l][j] = (plus.1[l] - minus.1[l]) * inv;
                out.k6[l][j] = (plus.3[l] - minus.3[l]) * inv;
            }
            for r in 0..6 {
                out.k5[r][j] = (plus.2[r] - minus.2[r]) * inv;
            }
        }
        // c is quadratic in the root velocities: a unit central difference is exact.
        for j in 0..6 {
            let mut a = qd_root;
            a[j] += 1.0;
            let cp = self.bias(model, data, cl, &a);
            a[j] -= 2.0;
            let cm = self.bias(model, data, cl, &a);
            for s in 0..2 {
                for r in 0..6 {
                    out.k3[6 * s + r][j] = 0.5 * (cp[s][r] - cm[s][r]);
                }
            }
        }
        Ok(out)
    }

    /// Solves `B x = b` for the root map at the closure (the wrench from root forces).
    pub fn root_solve(&self, cl: &Closure, b: &mut [f64; 6]) {
        if let Some(lu) = &cl.root {
            lu.solve(b);
        }
    }
}

/// The generalised forces of the feet's wrenches `f` (force, moment about the ankle; left then
/// right) on the leg DOF (leg order), through the leg Jacobians' columns of `cl`.
fn leg_torques(cl: &Closure, f: &[f64; 12]) -> [f64; 12] {
    let mut out = [0.0; 12];
    for s in 0..2 {
        let fs = &f[6 * s..6 * s + 6];
        for r in 0..6 {
            let col = cl.cols[s][6 + r];
            // Column = (angular, linear); wrench = (force, moment).
            out[6 * s + r] = col[0] * fs[3]
                + col[1] * fs[4]
                + col[2] * fs[5]
                + col[3] * fs[0]
                + col[4] * fs[1]
                + col[5] * fs[2];
        }
    }
    out
}

/// The twist columns of `leg`'s chain (root then leg DOF) at the last forward kinematics:
/// angular velocity and linear velocity of the ankle.
fn chain_columns(model: &Model, data: &Data, root: &[usize; 6], leg: &Leg) -> [[f64; 6]; 12] {
    let c = data.world_from_joint[leg.dofs[5]].translation;
    let mut cols = [[0.0; 6]; 12];
    for (k, &j) in root.iter().chain(&leg.dofs).enumerate() {
        let f = &data.world_from_joint[j];
        let a = f.matrix3.z_axis;
        cols[k] = match model.kinds[j] {
            JointKind::Revolute => {
                let v = a.cross(c - f.translation);
                [a.x, a.y, a.z, v.x, v.y, v.z]
            }
            JointKind::Prismatic => [0.0, 0.0, 0.0, a.x, a.y, a.z],
        };
    }
    cols
}

/// Newton's method on both legs' inverse kinematics in `q` (from its leg values), to 1e-12
/// (m and rad); leaves the forward kinematics of `chain` (the root and leg joints) at the
/// solution in `data`.
fn solve_chain(
    model: &Model,
    data: &mut Data,
    root: &[usize; 6],
    legs: &[Leg; 2],
    chain: &[usize],
    q: &mut [f64],
) -> Result<(), SkeletonError> {
    for _ in 0..40 {
        forward_kinematics_subset(model, data, q, chain)?;
        let mut worst = 0.0f64;
        let mut steps = [[0.0f64; 6]; 2];
        for s in 0..2 {
            let leg = &legs[s];
            let f = data.world_from_joint[leg.dofs[5]];
            let t = leg.target;
            let ep = f.translation - t.translation;
            let er = 0.5
                * (f.matrix3.x_axis.cross(t.matrix3.x_axis)
                    + f.matrix3.y_axis.cross(t.matrix3.y_axis)
                    + f.matrix3.z_axis.cross(t.matrix3.z_axis));
            // er is minus the rotation from the target to the foot (small angles).
            let e = [-er.x, -er.y, -er.z, ep.x, ep.y, ep.z];
            worst = worst.max(e.iter().fold(0.0f64, |m, v| m.max(v.abs())));
            let cols = chain_columns(model, data, root, leg);
            let mut a = [[0.0; 6]; 6];
            for r in 0..6 {
                for k in 0..6 {
                    a[r][k] = cols[6 + k][r];
                }
            }
            let Some(lu) = Lu6::new(a) else {
                return Err(SkeletonError::InvalidModel(
                    "a leg of the double support is singular (straight knee)".into(),
                ));
            };
            let mut b = e.map(|v| -v);
            lu.solve(&mut b);
            steps[s] = b;
        }
        if worst < 1e-12 {
            return Ok(());
        }
        let big = steps.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if big > 0.3 { 0.3 / big } else { 1.0 };
        if !scale.is_finite() {
            break;
        }
        for s in 0..2 {
            for r in 0..6 {
                let i = legs[s].dofs[r];
                // Near its range: the closure has other solutions far outside the ranges (a
                // joint turned by a full turn, a knee bent backwards), which are out of
                // reach. The knee stays on its flexed branch.
                let lo = if r == 3 {
                    KNEE_BRANCH_RAD
                } else {
                    model.lower[i] - RANGE_SLACK_RAD
                };
                q[i] = (q[i] + scale * steps[s][r]).clamp(lo, model.upper[i] + RANGE_SLACK_RAD);
            }
        }
    }
    Err(SkeletonError::InvalidModel(
        "the legs cannot reach the pinned feet from this pelvis pose".into(),
    ))
}

/// The root DOF, the legs and which DOF the legs are.
type Chains = ([usize; 6], [Leg; 2], Vec<bool>);

/// The root and leg chains of `model`, the feet pinned where `q` puts them.
fn chain(model: &Model, data: &mut Data, q: &[f64]) -> Result<Chains, MotionError> {
    let mut root = [0usize; 6];
    for (r, name) in root.iter_mut().zip([
        "pelvis_tx",
        "pelvis_ty",
        "pelvis_tz",
        "pelvis_rz",
        "pelvis_ry",
        "pelvis_rx",
    ]) {
        *r = model
            .dof_index(name)
            .map_err(|_| MotionError::Invalid(format!("double support needs {name}")))?;
    }
    for w in root.windows(2) {
        if model.parents[w[1]] != w[0] {
            return invalid("the pelvis DOF must form one chain from the world");
        }
    }
    if model.parents[root[0]] != NO_PARENT {
        return invalid("pelvis_tx must be the root");
    }
    let mut dependent = vec![false; model.nv()];
    forward_kinematics(model, data, q)?;
    let mut legs = [Leg {
        dofs: [0; 6],
        target: DAffine3::IDENTITY,
    }; 2];
    for (s, side) in ["l", "r"].into_iter().enumerate() {
        let mut parent = root[5];
        for (r, name) in LEG_DOF_NAMES.iter().enumerate() {
            let name = format!("{side}_{name}");
            let i = model
                .dof_index(&name)
                .map_err(|_| MotionError::Invalid(format!("double support needs {name}")))?;
            if model.parents[i] != parent || model.kinds[i] != JointKind::Revolute {
                return invalid(format!(
                    "{name} must be a revolute joint on its leg's chain from the pelvis"
                ));
            }
            parent = i;
            legs[s].dofs[r] = i;
            dependent[i] = true;
        }
        legs[s].target = data.world_from_joint[legs[s].dofs[5]];
    }
    // Nothing else may hang below the feet's chain except the rigid foot.
    for i in 0..model.nv() {
        let p = model.parents[i];
        if p != NO_PARENT && dependent[p] && !dependent[i] {
            return invalid(format!(
                "{} moves a foot or a leg: lock it for double support",
                model.dof_names[i]
            ));
        }
    }
    Ok((root, legs, dependent))
}

/// Puts the legs of posture `q` of `model` (in place, from its leg angles) on the feet where
/// posture `feet` stands them: each leg's inverse kinematics, as the double support solves it.
///
/// Errors: a model without the pelvis and leg chains, a pelvis pose the legs cannot reach.
pub fn close_legs(model: &Model, feet: &[f64], q: &mut [f64]) -> Result<(), MotionError> {
    if feet.len() != model.nv() || q.len() != model.nv() {
        return invalid("a posture does not fit the model");
    }
    let mut data = Data::new(model);
    let (root, legs, _) = chain(model, &mut data, feet)?;
    let joints = chains_to(model, legs.iter().map(|l| l.dofs[5]))?;
    solve_chain(model, &mut data, &root, &legs, &joints, q)?;
    Ok(())
}

/// The least-norm split `F = D W` of the ground wrench between feet at ankles `c`.
fn least_norm_split(c: [[f64; 3]; 2]) -> Result<[[f64; 6]; 12], MotionError> {
    // A F = W: rows force (3), moment about the origin (3); F = (f_l, m_l, f_r, m_r).
    let mut a = [[0.0; 12]; 6];
    for s in 0..2 {
        for r in 0..3 {
            a[r][6 * s + r] = 1.0;
            a[3 + r][6 * s + 3 + r] = 1.0;
        }
        // (c x f)_r = sum_k [c]x[r][k] f_k.
        for k in 0..3 {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let cx = cross(c[s], e);
            for r in 0..3 {
                a[3 + r][6 * s + k] = cx[r];
            }
        }
    }
    let w: [f64; 12] = std::array::from_fn(|i| {
        if i % 6 < 3 {
            1.0
        } else {
            MOMENT_SCALE_M * MOMENT_SCALE_M
        }
    });
    let mut m = [[0.0; 6]; 6];
    for r in 0..6 {
        for k in 0..6 {
            m[r][k] = (0..12).map(|i| a[r][i] * w[i] * a[k][i]).sum();
        }
    }
    let lu = Lu6::new(m).ok_or_else(|| MotionError::Invalid("the feet coincide".into()))?;
    let mut d = [[0.0; 6]; 12];
    for k in 0..6 {
        let mut e = [0.0; 6];
        e[k] = 1.0;
        lu.solve(&mut e);
        for i in 0..12 {
            d[i][k] = w[i] * (0..6).map(|r| a[r][i] * e[r]).sum::<f64>();
        }
    }
    Ok(d)
}

/// The convex hull of `pts`, counter-clockwise (Andrew's monotone chain).
fn convex_hull(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = pts.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && turn(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square_counter_clockwise() {
        let h = convex_hull(&[[0.0, 0.0], [1.0, 0.0], [0.5, 0.5], [1.0, 1.0], [0.0, 1.0]]);
        assert_eq!(h, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    }

    #[test]
    fn the_least_norm_split_carries_the_wrench() {
        let c = [[0.0, 0.1, 0.05], [0.02, -0.1, 0.05]];
        let d = least_norm_split(c).unwrap();
        let w = [3.0, -2.0, 700.0, 10.0, -20.0, 5.0];
        let f: Vec<f64> = (0..12)
            .map(|i| (0..6).map(|k| d[i][k] * w[k]).sum())
            .collect();
        let mut tot = [0.0; 6];
        for s in 0..2 {
            let fs = DVec3::new(f[6 * s], f[6 * s + 1], f[6 * s + 2]);
            let ms = DVec3::new(f[6 * s + 3], f[6 * s + 4], f[6 * s + 5]);
            let n = ms + DVec3::from_array(c[s]).cross(fs);
            for r in 0..3 {
                tot[r] += fs[r];
                tot[3 + r] += n[r];
            }
        }
        for r in 0..6 {
            assert!((tot[r] - w[r]).abs() < 1e-9, "{tot:?} {w:?}");
        }
    }
}
