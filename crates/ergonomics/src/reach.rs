//! Reach envelopes: the set of points a chosen hand can reach with the rest of the body seated
//! or standing, found with the posture solver ([`optim::ik::solve_posture`]).
//!
//! # Method
//! From the hand's shoulder joint centre `c` (in the starting posture), rays are cast along a
//! latitude-longitude grid of directions (both poles plus `rings x segments` directions). On
//! each ray the farthest reachable distance is found by bisection: a distance `r` is
//! reachable when a posture solve with the palm point as a target at `c + r d` converges with
//! the palm within [`ReachOptions::tolerance_m`] of it. The surface joins the farthest points
//! of neighbouring rays into triangles (a star-shaped surface about `c`).
//!
//! - **Seated**: the pelvis is fixed (root DOF frozen) on a seat with hips and knees at 90
//!   degrees (legs frozen too), so the ischia stay on the seat plane; the spine, neck and arms
//!   move.
//! - **Standing**: both feet pinned flat (heels and balls of the feet as hard targets), every
//!   other DOF free. The posture solver's static balance ([`optim::posture::Balance`]) is
//!   turned off here: with it, reachability along a ray stops being an interval (a point
//!   reached from one start is missed from another), so the bisection below under-estimates
//!   the envelope. The standing envelope is therefore that of a body held by its pinned feet,
//!   wider forward than a balanced one.
//!
//! In both the fingers are frozen, joint ranges hold and self-collision is on (the posture
//! problem's defaults). Reachability along a ray is assumed to be an interval `[0, r]` (points
//! near the shoulder inside the body count as reachable); the surface between the grid
//! directions is linear, so a target between rays can lie up to the chord sag outside it: the
//! containment test takes a tolerance.
//!
//! # Obstacles and the floor
//! [`ReachOptions::obstacles`] (a seat, a table: the scene's obstacles) enter the posture
//! problem, so every body sphere stays out of them (the posture solver's hard obstacle
//! constraints), and a target inside one, or below [`ReachOptions::floor_z_m`], is never
//! counted reachable (no solve is tried). A ray that crosses an obstacle or the floor is cut
//! into its free intervals (sampled every centimetre); the farthest interval with a reached
//! point is searched (samples from its far end inwards, then bisection), so a point beyond an
//! obstacle (under a table) still counts. Every vertex is a reached point (or the centre),
//! hence outside every obstacle and above the floor; the surface is the outer boundary of
//! the reached points, so an obstacle between the shoulder and the boundary is not carved
//! out of the volume it encloses. The triangles between vertices are chords: above the floor
//! by convexity, but near an obstacle's edge a coarse grid's chord can cut its corner (5 mm
//! into a desk with 4 x 8 rays; none with the default 7 x 16 in the viewer's seated-desk test).

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::DVec3;
use optim::geometry::{Obstacle, TriMesh, signed_distance};
use optim::ik::solve_posture;
use optim::posture::{PointRef, PostureConstraint, PostureProblem};
use optim::scene::{PointSpec, Scene, TargetSpec};
use optim::sqp::{SqpOptions, SqpStatus};
use serde::{Deserialize, Serialize};
use skeleton::Model;
use skeleton::kinematics::{body_point_in_world, forward_kinematics};

use crate::{ErgoError, Side};

/// The body's support while reaching.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stance {
    /// Pelvis fixed on a seat, hips and knees at 90 degrees.
    #[default]
    Seated,
    /// Feet pinned flat on the floor.
    Standing,
}

/// Options of the envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachOptions {
    /// Which hand reaches.
    pub hand: Side,
    /// Seated or standing.
    pub stance: Stance,
    /// Latitude rings between the poles.
    pub rings: usize,
    /// Directions per ring.
    pub segments: usize,
    /// Largest distance tried along a ray (m).
    pub max_distance_m: f64,
    /// Bisection steps per ray (the radius is known to `max_distance_m / 2^steps`).
    pub bisection_steps: usize,
    /// A target counts as reached within this distance (m).
    pub tolerance_m: f64,
    /// Environment obstacles (a seat, a table): the body stays out of them and no target
    /// inside one is reachable.
    pub obstacles: Vec<Obstacle>,
    /// Height of the floor plane (m, world); no target below it is reachable. `None`: no
    /// floor.
    pub floor_z_m: Option<f64>,
}

impl Default for ReachOptions {
    fn default() -> Self {
        Self {
            hand: Side::Right,
            stance: Stance::Seated,
            rings: 7,
            segments: 16,
            max_distance_m: 1.6,
            bisection_steps: 7,
            tolerance_m: 0.005,
            obstacles: Vec::new(),
            floor_z_m: None,
        }
    }
}

/// A reach envelope: a triangulated star-shaped surface about the shoulder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReachEnvelope {
    /// The hand.
    pub hand: Side,
    /// The stance.
    pub stance: Stance,
    /// Centre of the rays: the shoulder joint centre in the starting posture (m, world).
    pub center_m: [f64; 3],
    /// The stance's support in the starting posture (m, world; see [`stance_anchor`]): the
    /// point an avatar's obstacles and the drawn envelope are placed by.
    pub anchor_m: [f64; 3],
    /// Unit ray directions, one per vertex.
    pub directions: Vec<[f64; 3]>,
    /// Farthest reachable distance along each ray (m).
    pub radii_m: Vec<f64>,
    /// Surface vertices (m, world): `center + radius * direction`.
    pub vertices_m: Vec<[f64; 3]>,
    /// Triangles (vertex indices, counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
    /// Posture solves performed.
    pub solves: usize,
    /// Obstacles honoured.
    pub obstacles: usize,
    /// Floor honoured (m), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor_z_m: Option<f64>,
    /// Method and solver, for the record.
    pub source: &'static str,
}

/// Source string of the method.
pub const SOURCE: &str = "farthest reachable point per ray from the shoulder, bisection on \
optim::ik::solve_posture (SQP posture prediction, joint ranges and self-collision on)";

/// The posture problem of a reach: the stance's pins and frozen DOF, the hand's palm point.
pub struct ReachProblem {
    problem: Option<PostureProblem>,
    q0: Vec<f64>,
    palm: PointRef,
    /// Index of the palm target among the problem's constraints.
    target: usize,
    /// The shoulder joint centre in the starting posture (m).
    pub center: DVec3,
    /// The stance's support in the starting posture (m; [`stance_anchor`]).
    pub anchor: DVec3,
    /// Options.
    pub options: ReachOptions,
    /// Solves performed so far.
    pub solves: usize,
    /// The posture of the last point reached (the second start of [`ReachProblem::reaches`]).
    last_reached: Option<Vec<f64>>,
}

/// Most latitude rings of a reach envelope (one every 2 degrees).
pub const MAX_RINGS: usize = 90;

/// Most directions per ring of a reach envelope (one a degree).
pub const MAX_SEGMENTS: usize = 360;

impl ReachProblem {
    /// Builds the problem for `model` (the 105-DOF body or one with its names).
    ///
    /// Errors: a missing name, non-finite options.
    pub fn new(model: Arc<Model>, options: ReachOptions) -> Result<Self, ErgoError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(options.max_distance_m)
            || !positive(options.tolerance_m)
            || options.max_distance_m > 10.0
            || !(1..=MAX_RINGS).contains(&options.rings)
            || !(3..=MAX_SEGMENTS).contains(&options.segments)
            || options.floor_z_m.is_some_and(|z| !z.is_finite())
        {
            return Err(ErgoError::Invalid(format!(
                "reach: needs 1..={MAX_RINGS} rings, 3..={MAX_SEGMENTS} segments, positive \
                 distances (at most 10 m) and a finite floor (got {} rings, {} segments)",
                options.rings, options.segments
            )));
        }
        let s = options.hand.prefix();
        let pin = |p: &str| TargetSpec {
            at: PointSpec {
                point: Some(p.to_owned()),
                ..Default::default()
            },
            target: None,
            pin: true,
        };
        let mut scene = Scene {
            frozen: vec!["hands".to_owned()],
            // No balance (see the module documentation): optim's compile adds none.
            obstacles: options.obstacles.clone(),
            ..Scene::default()
        };
        match options.stance {
            Stance::Seated => {
                let right = std::f64::consts::FRAC_PI_2;
                let mut init = BTreeMap::new();
                for side in ["l", "r"] {
                    init.insert(format!("{side}_hip_flexion"), right);
                    init.insert(format!("{side}_knee_flexion"), right);
                    for d in [
                        "hip_flexion",
                        "hip_abduction",
                        "hip_internal_rotation",
                        "knee_flexion",
                        "ankle_dorsiflexion",
                        "ankle_inversion",
                        "toe_flexion",
                    ] {
                        scene.frozen.push(format!("{side}_{d}"));
                    }
                }
                scene.initial_posture = init;
                scene.frozen.push("root".to_owned());
            }
            Stance::Standing => {
                scene.targets = ["l_heel", "r_heel", "l_ball", "r_ball"]
                    .into_iter()
                    .map(pin)
                    .collect();
            }
        }
        let compiled = scene
            .compile(model.clone())
            .map_err(|e| ErgoError::Invalid(format!("reach problem: {e}")))?;
        let mut problem = compiled.problem;
        let palm = PointRef::named(&model, &format!("{s}_palm"))?;
        let mut data = skeleton::Data::new(&model);
        forward_kinematics(&model, &mut data, &compiled.q0)?;
        let center =
            body_point_in_world(&model, &data, model.point_index(&format!("{s}_shoulder"))?);
        let anchor = stance_anchor(&model, &data, options.stance)?;
        let start = data.world_from_joint[palm.joint].transform_point3(palm.point_in_joint);
        problem
            .constraints
            .push(PostureConstraint::target(palm, start));
        let target = problem.constraints.len() - 1;
        Ok(Self {
            problem: Some(problem),
            q0: compiled.q0,
            palm,
            target,
            center,
            anchor,
            options,
            solves: 0,
            last_reached: None,
        })
    }

    /// Whether the palm reaches `point` (m, world): a posture solve from the starting posture
    /// converges with the palm within the tolerance.
    ///
    /// A local solver can fail from one start where another succeeds: when the solve from the
    /// starting posture fails, it is retried from the posture of the last point reached.
    pub fn reaches(&mut self, point: DVec3) -> bool {
        if self.blocked(point) {
            return false;
        }
        let q0 = self.q0.clone();
        if self.reaches_from(point, &q0) {
            return true;
        }
        match self.last_reached.take() {
            Some(q) => {
                let ok = self.reaches_from(point, &q);
                if !ok {
                    self.last_reached = Some(q);
                }
                ok
            }
            None => false,
        }
    }

    fn reaches_from(&mut self, point: DVec3, start: &[f64]) -> bool {
        let Some(mut problem) = self.problem.take() else {
            return false;
        };
        if let PostureConstraint::Target { target, .. } = &mut problem.constraints[self.target] {
            *target = point;
        }
        let (sol, problem) = solve_posture(problem, start, SqpOptions::default());
        self.solves += 1;
        let ok = sol.report.status == SqpStatus::Converged && {
            let mut data = skeleton::Data::new(&problem.model);
            forward_kinematics(&problem.model, &mut data, &sol.q).is_ok()
                && data.world_from_joint[self.palm.joint]
                    .transform_point3(self.palm.point_in_joint)
                    .distance(point)
                    <= self.options.tolerance_m
        };
        if ok {
            self.last_reached = Some(sol.q);
        }
        self.problem = Some(problem);
        ok
    }

    /// Whether `point` (m, world) lies below the floor or inside an obstacle: never reachable.
    pub fn blocked(&self, point: DVec3) -> bool {
        self.options.floor_z_m.is_some_and(|z| point.z < z)
            || self
                .options
                .obstacles
                .iter()
                .any(|o| signed_distance(o, point).0 < 0.0)
    }

    /// The free intervals `[a, b]` of the ray from the centre along `d` up to the largest
    /// distance: the runs of samples (1 cm apart, at least 64 per ray) outside every
    /// obstacle and above the floor, in increasing distance.
    pub fn free_intervals(&self, d: DVec3) -> Vec<(f64, f64)> {
        let max = self.options.max_distance_m;
        if self.options.obstacles.is_empty() && self.options.floor_z_m.is_none() {
            return vec![(0.0, max)];
        }
        let n = ((max / 0.01).ceil() as usize).max(64);
        let mut out: Vec<(f64, f64)> = Vec::new();
        let mut open: Option<f64> = None;
        let mut last_free = 0.0;
        for k in 0..=n {
            let s = max * k as f64 / n as f64;
            if self.blocked(self.center + d * s) {
                if let Some(a) = open.take() {
                    out.push((a, last_free));
                }
            } else {
                open.get_or_insert(s);
                last_free = s;
            }
        }
        if let Some(a) = open {
            out.push((a, last_free));
        }
        out
    }

    /// Bisection for the last reached distance in `[lo, hi]`, `lo` reached (or the centre)
    /// and `hi` not.
    fn bisect(&mut self, d: DVec3, mut lo: f64, mut hi: f64) -> f64 {
        for _ in 0..self.options.bisection_steps {
            let mid = 0.5 * (lo + hi);
            if self.reaches(self.center + d * mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The farthest reachable distance along unit direction `d` from the centre.
    ///
    /// Without obstacles and floor: the largest distance if reached, else bisection between
    /// the centre and it. With them, the ray's free intervals from the farthest inwards: the
    /// one holding the centre as above, any other sampled at five points from its far end
    /// inwards, the first reached one refined by bisection towards the next sample out.
    pub fn farthest(&mut self, d: DVec3) -> f64 {
        const SAMPLES: usize = 4;
        for (a, b) in self.free_intervals(d).into_iter().rev() {
            if a == 0.0 {
                if self.reaches(self.center + d * b) {
                    return b;
                }
                return self.bisect(d, 0.0, b);
            }
            let at = |j: usize| a + (b - a) * j as f64 / SAMPLES as f64;
            for j in (0..=SAMPLES).rev() {
                if self.reaches(self.center + d * at(j)) {
                    return if j == SAMPLES {
                        b
                    } else {
                        self.bisect(d, at(j), at(j + 1))
                    };
                }
            }
        }
        0.0
    }
}

impl ReachProblem {
    /// The deepest overlap of a body sphere with an obstacle in the starting posture: the
    /// segment, the obstacle's index and the depth (m). A seated body's pelvis and legs are
    /// frozen there, so such an overlap makes every solve fail.
    pub fn start_overlap(&self) -> Option<(String, usize, f64)> {
        let model = &self.problem.as_ref()?.model;
        let mut data = skeleton::Data::new(model);
        forward_kinematics(model, &mut data, &self.q0).ok()?;
        let mut worst: Option<(String, usize, f64)> = None;
        for s in &model.spheres {
            let c = data.world_from_joint[s.joint].transform_point3(s.center_in_joint);
            for (k, o) in self.options.obstacles.iter().enumerate() {
                let depth = s.radius_m - signed_distance(o, c).0;
                if depth > 1e-4 && worst.as_ref().is_none_or(|w| depth > w.2) {
                    let segment = model
                        .segments
                        .iter()
                        .find(|g| g.joint == s.joint)
                        .map_or_else(|| format!("joint {}", s.joint), |g| g.name.clone());
                    worst = Some((segment, k, depth));
                }
            }
        }
        worst
    }
}

/// Where a stance rests (m, world, for the posture in `data`): seated, the pelvis point
/// (hip joint centres' midpoint); standing, the midpoint of the heels. An avatar's obstacles
/// are moved into the envelope's frame by the offset of this point, and the envelope drawn
/// by it, so a seat stays under the pelvis and a floor under the feet whatever the trunk and
/// arms do.
///
/// Errors: a model without the `pelvis` or heel points.
pub fn stance_anchor(
    model: &Model,
    data: &skeleton::Data,
    stance: Stance,
) -> Result<DVec3, ErgoError> {
    let p = |name: &str| -> Result<DVec3, ErgoError> {
        Ok(body_point_in_world(model, data, model.point_index(name)?))
    };
    Ok(match stance {
        Stance::Seated => p("pelvis")?,
        Stance::Standing => 0.5 * (p("l_heel")? + p("r_heel")?),
    })
}

/// `o` moved by `by` (m): the scene's obstacles brought into the frame of the envelope's
/// starting posture when the body stands elsewhere in the scene.
pub fn translated(o: &Obstacle, by: DVec3) -> Obstacle {
    match o {
        Obstacle::Sphere { center, radius } => Obstacle::Sphere {
            center: *center + by,
            radius: *radius,
        },
        Obstacle::Box {
            center,
            half_extents,
            rotation,
        } => Obstacle::Box {
            center: *center + by,
            half_extents: *half_extents,
            rotation: *rotation,
        },
        Obstacle::Capsule { a, b, radius } => Obstacle::Capsule {
            a: *a + by,
            b: *b + by,
            radius: *radius,
        },
        Obstacle::Cylinder {
            center,
            axis,
            radius,
            height,
        } => Obstacle::Cylinder {
            center: *center + by,
            axis: *axis,
            radius: *radius,
            height: *height,
        },
        Obstacle::Mesh(m) => Obstacle::Mesh(TriMesh {
            vertices: m.vertices.iter().map(|v| *v + by).collect(),
            triangles: m.triangles.clone(),
            bounds: (m.bounds.0 + by, m.bounds.1 + by),
        }),
    }
}

/// The ray directions of the grid: north pole (+Z), `rings` latitude rings of `segments`
/// directions each (longitude 0 = +X), south pole.
pub fn directions(rings: usize, segments: usize) -> Vec<DVec3> {
    let mut v = vec![DVec3::Z];
    for i in 1..=rings {
        let polar = std::f64::consts::PI * i as f64 / (rings + 1) as f64;
        for j in 0..segments {
            let az = std::f64::consts::TAU * j as f64 / segments as f64;
            v.push(DVec3::new(
                polar.sin() * az.cos(),
                polar.sin() * az.sin(),
                polar.cos(),
            ));
        }
    }
    v.push(-DVec3::Z);
    v
}

/// Triangles of the grid of [`directions`], counter-clockwise seen from outside.
pub fn grid_triangles(rings: usize, segments: usize) -> Vec<[u32; 3]> {
    let idx = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let south = (1 + rings * segments) as u32;
    let mut t = Vec::new();
    for j in 0..segments {
        t.push([0, idx(1, j), idx(1, j + 1)]);
    }
    for i in 1..rings {
        for j in 0..segments {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            t.push([a, c, d]);
            t.push([a, d, b]);
        }
    }
    for j in 0..segments {
        t.push([south, idx(rings, j + 1), idx(rings, j)]);
    }
    t
}

/// Computes the envelope: one bisection per grid direction.
pub fn reach_envelope(
    model: Arc<Model>,
    options: ReachOptions,
) -> Result<ReachEnvelope, ErgoError> {
    let mut p = ReachProblem::new(model, options.clone())?;
    let dirs = directions(options.rings, options.segments);
    let radii: Vec<f64> = dirs.iter().map(|&d| p.farthest(d)).collect();
    if radii.iter().all(|&r| r <= 0.0) {
        let why = match p.start_overlap() {
            Some((segment, k, depth)) => format!(
                "in the stance's starting posture the {segment} lies {:.0} mm inside obstacle {k} \
                 (obstacles are placed in that posture's frame, its support at {:.3?} m)",
                depth * 1000.0,
                p.anchor.to_array()
            ),
            None => "every posture solve failed".to_owned(),
        };
        return Err(ErgoError::Invalid(format!(
            "reach: the hand reached no point on any of the {} rays: {why}",
            dirs.len()
        )));
    }
    Ok(ReachEnvelope::from_rays(
        &p,
        &dirs,
        radii,
        grid_triangles(options.rings, options.segments),
    ))
}

impl ReachEnvelope {
    fn from_rays(p: &ReachProblem, dirs: &[DVec3], radii: Vec<f64>, tris: Vec<[u32; 3]>) -> Self {
        let c = p.center;
        Self {
            hand: p.options.hand,
            stance: p.options.stance,
            center_m: c.to_array(),
            anchor_m: p.anchor.to_array(),
            directions: dirs.iter().map(|d| d.to_array()).collect(),
            vertices_m: dirs
                .iter()
                .zip(&radii)
                .map(|(d, r)| (c + *d * *r).to_array())
                .collect(),
            radii_m: radii,
            triangles: tris,
            solves: p.solves,
            obstacles: p.options.obstacles.len(),
            floor_z_m: p.options.floor_z_m,
            source: SOURCE,
        }
    }

    /// The surface's distance from the centre along unit direction `d` (the ray's hit with
    /// the triangle it crosses), or `None` if no triangle is hit (a degenerate surface).
    pub fn radius_along(&self, d: DVec3) -> Option<f64> {
        let c = DVec3::from_array(self.center_m);
        let v = |i: u32| DVec3::from_array(self.vertices_m[i as usize]);
        let mut best: Option<f64> = None;
        for t in &self.triangles {
            let (a, b, e) = (v(t[0]), v(t[1]), v(t[2]));
            // Moller-Trumbore ray-triangle intersection, ray c + s d, s > 0.
            let e1 = b - a;
            let e2 = e - a;
            let h = d.cross(e2);
            let det = e1.dot(h);
            if det.abs() < 1e-14 {
                continue;
            }
            let inv = 1.0 / det;
            let s0 = c - a;
            let u = inv * s0.dot(h);
            if !(-1e-9..=1.0 + 1e-9).contains(&u) {
                continue;
            }
            let qv = s0.cross(e1);
            let w = inv * d.dot(qv);
            if w < -1e-9 || u + w > 1.0 + 1e-9 {
                continue;
            }
            let s = inv * e2.dot(qv);
            if s > 0.0 {
                best = Some(best.map_or(s, |b: f64| b.max(s)));
            }
        }
        best
    }

    /// Whether `point` (m, world) lies inside the surface or within `tolerance_m` outside it.
    pub fn contains(&self, point: DVec3, tolerance_m: f64) -> bool {
        let c = DVec3::from_array(self.center_m);
        let r = point - c;
        let len = r.length();
        if len < 1e-12 {
            return true;
        }
        self.radius_along(r / len)
            .is_some_and(|s| len <= s + tolerance_m)
    }

    /// The envelope moved by `by` (m): its centre, support, vertices and floor (e.g. from the
    /// frame of its starting posture onto an avatar standing elsewhere in a scene).
    pub fn translated(mut self, by: DVec3) -> ReachEnvelope {
        let add = |p: &mut [f64; 3]| *p = (DVec3::from_array(*p) + by).to_array();
        add(&mut self.center_m);
        add(&mut self.anchor_m);
        self.vertices_m.iter_mut().for_each(add);
        self.floor_z_m = self.floor_z_m.map(|z| z + by.z);
        self
    }

    /// The surface as Wavefront OBJ text (vertices in m, world frame, +Z up).
    pub fn to_obj(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# mannequin reach envelope: {:?} hand, {:?}; {}",
            self.hand, self.stance, self.source
        );
        for v in &self.vertices_m {
            let _ = writeln!(s, "v {:.6} {:.6} {:.6}", v[0], v[1], v[2]);
        }
        for t in &self.triangles {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn translated_obstacles_keep_their_distances() {
        let by = DVec3::new(0.3, -0.2, 1.0);
        let p = DVec3::new(0.1, 0.4, -0.3);
        let mesh = TriMesh::new(
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
        .expect("tetrahedron");
        for o in [
            Obstacle::Sphere {
                center: DVec3::ONE,
                radius: 0.5,
            },
            Obstacle::Box {
                center: DVec3::ZERO,
                half_extents: DVec3::new(0.2, 0.3, 0.4),
                rotation: glam::DMat3::from_rotation_z(0.4),
            },
            Obstacle::Capsule {
                a: DVec3::ZERO,
                b: DVec3::X,
                radius: 0.1,
            },
            Obstacle::Mesh(mesh),
        ] {
            let d0 = signed_distance(&o, p).0;
            let d1 = signed_distance(&translated(&o, by), p + by).0;
            assert!((d0 - d1).abs() < 1e-12, "{o:?}: {d0} {d1}");
        }
    }

    #[test]
    fn grid_is_a_closed_surface() {
        let (r, s) = (3, 6);
        let d = directions(r, s);
        let t = grid_triangles(r, s);
        // Euler characteristic of a sphere: V - E + F = 2, and E = 3F/2 for a closed mesh.
        let v = d.len() as i64;
        let f = t.len() as i64;
        assert_eq!(v - 3 * f / 2 + f, 2);
        // A unit sphere's surface: every direction's radius is about 1.
        let env = ReachEnvelope {
            hand: Side::Right,
            stance: Stance::Seated,
            center_m: [0.0; 3],
            anchor_m: [0.0; 3],
            directions: d.iter().map(|x| x.to_array()).collect(),
            radii_m: vec![1.0; d.len()],
            vertices_m: d.iter().map(|x| x.to_array()).collect(),
            triangles: t,
            solves: 0,
            obstacles: 0,
            floor_z_m: None,
            source: SOURCE,
        };
        for k in 0..50 {
            let a = k as f64 * 0.7;
            let dir = DVec3::new(a.cos() * (0.3 * a).sin(), a.sin(), (0.5 * a).cos()).normalize();
            let r = env.radius_along(dir).expect("closed surface is hit");
            assert!((0.7..=1.0 + 1e-9).contains(&r), "{r}");
        }
        assert!(env.contains(DVec3::new(0.5, 0.0, 0.0), 0.0));
        assert!(!env.contains(DVec3::new(1.5, 0.0, 0.0), 0.0));
    }
}
