//! A muscle's path at a posture: its points (fixed or moving with a joint angle) and its
//! obstacle set, the wrap surfaces in order, as OpenSim builds a path (`GeometryPath` with a
//! `PathWrapSet`).
//!
//! The path starts as the muscle's points in order; a moving point sits at
//! `base + sum_k f_k(s theta) e_k` in its joint frame, the `f_k` cubic splines of the source
//! coordinate `s theta` (`theta` the angle of the driving revolute DOF, `s` the source's sign
//! convention), clamped to the splines' knot range. Then each wrap surface in turn, over the
//! segments between the points of its range (tangent points of wraps placed before it
//! included), takes the segment whose wrapping adds the least length and inserts its two
//! tangent points ([`crate::wrap`]); with several wraps the pass is repeated until the length
//! no longer changes (at most [`MAX_PASSES`] passes). The buffers are fixed arrays
//! ([`MAX_PATH_POINTS`], [`MAX_WRAPS`]): building a path allocates nothing.
//!
//! The length's derivative holds every tangent point fixed on its surface's frame (the
//! envelope theorem for the shortest path over each surface), so with `g_a = u_in - u_out` the
//! unit "force" on anchor `a` (the unit vectors of the straight pieces before and after it;
//! surface arcs carry none), `dL/dq_j = sum_a g_a . dp_a/dq_j`: the joint motion of each
//! anchor's frame plus, for a moving point, `R (df/dtheta)` through its driving DOF.

use glam::DVec3;
use skeleton::Data;

use crate::geometry::MuscleSet;

/// Most path points of one muscle.
pub const MAX_PATH_POINTS: usize = 16;
/// Most wrap surfaces of one muscle.
pub const MAX_WRAPS: usize = 4;
/// Most passes over the obstacle set of a muscle with several wraps.
pub const MAX_PASSES: usize = 8;
/// Path points and tangent points a path can hold.
pub(crate) const MAX_ANCHORS: usize = MAX_PATH_POINTS + 2 * MAX_WRAPS;
/// Marks an anchor that is not a path point (`orig`) or not a tangent point (`wrap`).
const NONE: u32 = u32::MAX;

/// A cubic spline of one variable: `y_i + b_i d + c_i d^2 + d_i d^3` with `d = x - x_i` on
/// `[x_i, x_i+1)`, constant beyond the first and last knots.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    /// Knot abscissae, strictly increasing (at least two).
    pub x: Vec<f64>,
    /// Values at the knots.
    pub y: Vec<f64>,
    /// First-order coefficients per knot.
    pub b: Vec<f64>,
    /// Second-order coefficients per knot.
    pub c: Vec<f64>,
    /// Third-order coefficients per knot.
    pub d: Vec<f64>,
}

impl CubicSpline {
    /// Whether the spline is well formed: equal lengths (two knots or more), finite
    /// numbers, strictly increasing knots.
    pub fn is_valid(&self) -> bool {
        let n = self.x.len();
        n >= 2
            && [self.y.len(), self.b.len(), self.c.len(), self.d.len()] == [n; 4]
            && [&self.x, &self.y, &self.b, &self.c, &self.d]
                .iter()
                .all(|v| v.iter().all(|a| a.is_finite()))
            && self.x.windows(2).all(|w| w[0] < w[1])
    }

    /// Value and slope at `x` (clamped to the knots: slope 0 beyond them).
    pub fn value_and_slope(&self, x: f64) -> (f64, f64) {
        let n = self.x.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        let (lo, hi) = (self.x[0], self.x[n - 1]);
        let inside = x > lo && x < hi;
        let x = x.clamp(lo, hi);
        // The piece of the last knot at or below x (the last piece for x = hi).
        let k = self
            .x
            .partition_point(|&k| k <= x)
            .saturating_sub(1)
            .min(n - 2);
        let t = x - self.x[k];
        let v = self.y[k] + t * (self.b[k] + t * (self.c[k] + t * self.d[k]));
        let s = self.b[k] + t * (2.0 * self.c[k] + 3.0 * t * self.d[k]);
        (v, if inside { s } else { 0.0 })
    }
}

/// A path point whose position in its joint frame is a function of a revolute DOF's angle
/// (OpenSim's `MovingPathPoint`): `base + sum_k f_k(s theta) e_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingPoint {
    /// The point (index into [`MuscleSet::points`]); its `point_in_joint` holds the position
    /// at `theta = 0`.
    pub point: usize,
    /// The revolute DOF whose angle `theta` drives it.
    pub dof: usize,
    /// The source coordinate per radian of `theta` (`-1` where the source's positive angle is
    /// our negative one).
    pub source_per_rad: f64,
    /// Position in the joint frame where every `f_k` is zero (m).
    pub base_in_joint: DVec3,
    /// The joint-frame vector each function multiplies (m per unit of `f_k`).
    pub axes_in_joint: [DVec3; 3],
    /// The three functions (None: zero).
    pub functions: [Option<CubicSpline>; 3],
}

impl MovingPoint {
    /// Position in the joint frame and its derivative with respect to `theta` (rad).
    pub fn at(&self, theta: f64) -> (DVec3, DVec3) {
        let s = self.source_per_rad * theta;
        let (mut p, mut dp) = (self.base_in_joint, DVec3::ZERO);
        for (f, e) in self.functions.iter().zip(self.axes_in_joint) {
            if let Some(f) = f {
                let (v, slope) = f.value_and_slope(s);
                p += e * v;
                dp += e * (slope * self.source_per_rad);
            }
        }
        (p, dp)
    }
}

/// A point of a muscle's path at a posture: a path point or a tangent point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    /// World position (m).
    pub p: DVec3,
    /// The joint frame it moves with.
    pub joint: usize,
    /// The path point's index within the muscle, or `u32::MAX` for a tangent point.
    pub orig: u32,
    /// The wrap (index into [`MuscleSet::wraps`]) of a tangent point, `u32::MAX` otherwise.
    pub wrap: u32,
    /// 1 for the first tangent point of a wrap, 2 for the second, 0 for path points.
    pub side: u8,
    /// On a first tangent point, the length over the surface to the next anchor (m).
    pub surface_m: f64,
    /// On a moving point, the DOF that drives it (`u32::MAX` otherwise) and `dp/dtheta` in
    /// the world (m/rad).
    pub driver: u32,
    /// See [`Anchor::driver`].
    pub dp_dtheta: DVec3,
    /// On a first tangent point of a surface that gives its wrapped length's gradient
    /// ([`crate::wrap::Wrap::gradient`]): that gradient with respect to the anchors before
    /// and after the wrap, in the world.
    pub gradient: Option<[DVec3; 2]>,
}

const EMPTY: Anchor = Anchor {
    p: DVec3::ZERO,
    joint: 0,
    orig: NONE,
    wrap: NONE,
    side: 0,
    surface_m: 0.0,
    driver: NONE,
    dp_dtheta: DVec3::ZERO,
    gradient: None,
};

/// A muscle's path at a posture: its anchors in order (a fixed buffer, no allocation).
#[derive(Debug, Clone, Copy)]
pub struct MusclePath {
    anchors: [Anchor; MAX_ANCHORS],
    len: usize,
}

impl Default for MusclePath {
    fn default() -> Self {
        MusclePath {
            anchors: [EMPTY; MAX_ANCHORS],
            len: 0,
        }
    }
}

impl MusclePath {
    /// The anchors in order.
    pub fn anchors(&self) -> &[Anchor] {
        &self.anchors[..self.len]
    }

    /// World positions of the path, path points and tangent points in order.
    pub fn points(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.anchors().iter().map(|a| a.p)
    }

    /// Whether the piece from anchor `k` to `k + 1` lies on a surface.
    fn on_surface(&self, k: usize) -> bool {
        let (a, b) = (&self.anchors[k], &self.anchors[k + 1]);
        a.side == 1 && b.side == 2 && a.wrap == b.wrap
    }

    /// Path length (m).
    pub fn length(&self) -> f64 {
        (0..self.len.saturating_sub(1))
            .map(|k| {
                if self.on_surface(k) {
                    self.anchors[k].surface_m
                } else {
                    (self.anchors[k + 1].p - self.anchors[k].p).length()
                }
            })
            .sum()
    }

    /// Whether wrap `wrap` (index into [`MuscleSet::wraps`]) holds the path.
    pub fn wraps_over(&self, wrap: usize) -> bool {
        self.anchors().iter().any(|a| a.wrap == wrap as u32)
    }

    /// The unit "force" `g_a` on each anchor, into `forces` (the first `anchors().len()`
    /// entries), such that `dL = sum_a g_a . dp_a` with every anchor moving with its frame:
    /// `u_in - u_out` (the unit vectors of the straight pieces before and after it; tangent
    /// points held on their surfaces). Over a surface that gives its length's gradient, the
    /// anchors before and after it take that gradient instead, and the surface's frame takes
    /// the opposite at their places: those terms go to `extra` as (world point, joint,
    /// force); returns how many.
    pub fn unit_forces(
        &self,
        forces: &mut [DVec3; MAX_ANCHORS],
        extra: &mut [(DVec3, usize, DVec3); 2 * MAX_WRAPS],
    ) -> usize {
        let n = self.len;
        forces[..n].fill(DVec3::ZERO);
        let graded = |k: usize| self.anchors[k].side == 1 && self.anchors[k].gradient.is_some();
        for k in 0..n.saturating_sub(1) {
            if self.on_surface(k)
                || graded(k + 1)
                || (k >= 1 && self.on_surface(k - 1) && graded(k - 1))
            {
                continue;
            }
            let d = self.anchors[k + 1].p - self.anchors[k].p;
            let l = d.length();
            if l > 0.0 {
                let u = d / l;
                forces[k] -= u;
                forces[k + 1] += u;
            }
        }
        let mut count = 0;
        for k in 1..n.saturating_sub(2) {
            let (Some([g1, g2]), true) = (self.anchors[k].gradient, self.on_surface(k)) else {
                continue;
            };
            if self.anchors[k].side != 1 || count + 2 > extra.len() {
                continue;
            }
            let joint = self.anchors[k].joint;
            forces[k - 1] += g1;
            forces[k + 2] += g2;
            extra[count] = (self.anchors[k - 1].p, joint, -g1);
            extra[count + 1] = (self.anchors[k + 2].p, joint, -g2);
            count += 2;
        }
        count
    }

    fn insert(&mut self, at: usize, a: Anchor) -> bool {
        if self.len >= MAX_ANCHORS || at > self.len {
            return false;
        }
        self.anchors.copy_within(at..self.len, at + 1);
        self.anchors[at] = a;
        self.len += 1;
        true
    }

    fn remove_wrap(&mut self, wrap: u32) {
        let mut n = 0;
        for k in 0..self.len {
            if self.anchors[k].wrap != wrap {
                self.anchors[n] = self.anchors[k];
                n += 1;
            }
        }
        self.len = n;
    }
}

/// A revolute DOF's angle from the sines and cosines of `data` (rad, in `(-pi, pi]`).
fn angle(data: &Data, dof: usize) -> f64 {
    data.joint_sin[dof].atan2(data.joint_cos[dof])
}

impl MuscleSet {
    /// The path of muscle `i` at the posture of `data`: moving points placed, the obstacle
    /// set applied (see the [module documentation](crate::path)).
    ///
    /// Precondition: `skeleton::kinematics::forward_kinematics` has been called on `data`.
    pub fn path_at(&self, data: &Data, i: usize) -> MusclePath {
        let mut out = MusclePath::default();
        let m = &self.muscles[i];
        let moving = self.moving_of(i);
        for (k, p) in self.path(i).iter().enumerate().take(MAX_PATH_POINTS) {
            let frame = &data.world_from_joint[p.joint];
            let global = m.first_point + k;
            let mut a = Anchor {
                p: frame.transform_point3(p.point_in_joint),
                joint: p.joint,
                orig: k as u32,
                ..EMPTY
            };
            if let Some(mp) = moving.iter().find(|mp| mp.point == global) {
                let (local, dlocal) = mp.at(angle(data, mp.dof));
                a.p = frame.transform_point3(local);
                a.driver = mp.dof as u32;
                a.dp_dtheta = frame.transform_vector3(dlocal);
            }
            out.anchors[out.len] = a;
            out.len += 1;
        }
        let wraps = self.wraps_range(i);
        if wraps.is_empty() {
            return out;
        }
        let mut last = f64::INFINITY;
        for _ in 0..MAX_PASSES {
            for wi in wraps.clone() {
                let w = &self.wraps[wi];
                out.remove_wrap(wi as u32);
                let world_from_surface = data.world_from_joint[w.joint] * w.joint_from_surface;
                let surface_from_world = world_from_surface.inverse();
                let (first, last_point) = (w.first_segment as u32, w.last_segment as u32 + 1);
                let anchors = out.anchors();
                let s = anchors
                    .iter()
                    .position(|a| a.orig != NONE && a.orig >= first);
                let e = anchors
                    .iter()
                    .rposition(|a| a.orig != NONE && a.orig <= last_point);
                let (Some(s), Some(e)) = (s, e) else { continue };
                let mut best: Option<(usize, f64, crate::wrap::Wrap)> = None;
                for k in s..e {
                    if out.on_surface(k) {
                        continue;
                    }
                    let p1 = surface_from_world.transform_point3(out.anchors[k].p);
                    let p2 = surface_from_world.transform_point3(out.anchors[k + 1].p);
                    if let Some(wr) = w.surface.wrap(p1, p2) {
                        let change = wr.total_length(p1, p2) - (p2 - p1).length();
                        if best.as_ref().is_none_or(|b| change < b.1) {
                            best = Some((k, change, wr));
                        }
                    }
                }
                if let Some((k, _, wr)) = best {
                    let t = |p: DVec3, side: u8, surface_m: f64| Anchor {
                        p: world_from_surface.transform_point3(p),
                        joint: w.joint,
                        wrap: wi as u32,
                        side,
                        surface_m,
                        ..EMPTY
                    };
                    if out.len + 2 <= MAX_ANCHORS {
                        let mut t1 = t(wr.t1, 1, wr.surface_length);
                        t1.gradient = wr
                            .gradient
                            .map(|g| g.map(|v| world_from_surface.transform_vector3(v)));
                        out.insert(k + 1, t(wr.t2, 2, 0.0));
                        out.insert(k + 1, t1);
                    }
                }
            }
            let l = out.length();
            if wraps.len() == 1 || l == last || !l.is_finite() {
                break;
            }
            last = l;
        }
        out
    }
}
