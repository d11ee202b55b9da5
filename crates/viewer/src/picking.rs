//! Ray picking on the skinned avatar surface, with a BVH (obvhs), and hot points added
//! where the body is clicked.
//!
//! [`SurfacePicker`] holds a BVH over the skinned triangles of one posture. It is rebuilt
//! lazily: [`SurfacePicker::pick`] rebuilds it only when the posture or the surface changed
//! since the last build (after a drag, not every frame). A hit carries the triangle and
//! its barycentric coordinates; [`dominant_joint`] blends the three corners' skin weights
//! there and takes the joint with the largest weight. [`add_surface_hot_point`]
//! attaches a new hot point to that joint's segment, with the hit's offset in the segment's
//! frame (a scene's `{"segment": ..., "offset": [...]}` point, which the posture problem
//! targets like any body point).

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::ray::{Ray as BvhRay, RayHit};
use obvhs::triangle::Triangle;

use stage::avatar::{AvatarMesh, MAX_INFLUENCES};
use stage::camera::Ray;
use stage::session::Session;

/// A ray's hit on the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Triangle index (into the mesh's triangle list).
    pub triangle: usize,
    /// Distance along the ray (m).
    pub t: f32,
    /// Barycentric coordinates of the hit (weights of the triangle's three corners).
    pub barycentric: [f32; 3],
    /// The hit point (world, m).
    pub position: Vec3,
}

/// A BVH over a triangle mesh's current positions.
#[derive(Default)]
pub struct SurfacePicker {
    tris: Vec<Triangle>,
    bvh: Option<Bvh2>,
    /// The posture, vertex count and sum of the positions the BVH was built for.
    built_for: Option<(Vec<f64>, usize, [f64; 3])>,
    /// How many times the BVH was built.
    builds: usize,
}

impl std::fmt::Debug for SurfacePicker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SurfacePicker")
            .field("triangles", &self.tris.len())
            .field("builds", &self.builds)
            .finish()
    }
}

impl SurfacePicker {
    /// Builds the BVH over `positions` and `indices` (three per triangle).
    pub fn build(&mut self, positions: &[Vec3], indices: &[u32]) {
        self.tris.clear();
        let at = |i: u32| {
            positions
                .get(i as usize)
                .copied()
                .map(Vec3A::from)
                .unwrap_or(Vec3A::ZERO)
        };
        self.tris.extend(indices.chunks_exact(3).map(|t| Triangle {
            v0: at(t[0]),
            v1: at(t[1]),
            v2: at(t[2]),
        }));
        self.bvh = if self.tris.is_empty() {
            None
        } else {
            Some(build_bvh2_from_tris(
                &self.tris,
                BvhBuildParams::fast_build(),
                &mut Duration::default(),
            ))
        };
        self.builds += 1;
    }

    /// How many times the BVH was built.
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// The nearest hit of a ray on the mesh the BVH was built for.
    pub fn cast(&self, ray: &Ray) -> Option<SurfaceHit> {
        let bvh = self.bvh.as_ref()?;
        if !(ray.origin.is_finite() && ray.direction.is_finite()) {
            return None;
        }
        let r = BvhRay::new_inf(ray.origin.into(), ray.direction.normalize_or_zero().into());
        let mut hit = RayHit::none();
        if !bvh.ray_traverse(r, &mut hit, |ray, id| {
            self.tris[bvh.primitive_indices[id] as usize].intersect(ray)
        }) {
            return None;
        }
        let triangle = *bvh.primitive_indices.get(hit.primitive_id as usize)? as usize;
        let tri = self.tris.get(triangle)?;
        let p = ray.at(hit.t);
        Some(SurfaceHit {
            triangle,
            t: hit.t,
            barycentric: barycentric(tri, Vec3A::from(p)),
            position: p,
        })
    }

    /// Casts a ray on the world's skinned avatar, first rebuilding the BVH when the posture
    /// or the avatar changed since it was built.
    pub fn pick(&mut self, world: &Session, ray: &Ray) -> Option<SurfaceHit> {
        // The sum of the skinned positions catches a new body at the same posture.
        let sum = world
            .skinned_positions
            .iter()
            .fold(glam::DVec3::ZERO, |a, p| a + p.as_dvec3());
        let key = (
            world.q.clone(),
            world.avatar.positions.len(),
            sum.to_array(),
        );
        if self.built_for.as_ref() != Some(&key) {
            self.build(&world.skinned_positions, &world.avatar.indices);
            self.built_for = Some(key);
        }
        self.cast(ray)
    }
}

/// Barycentric coordinates of `p` (on the triangle's plane) in the triangle.
fn barycentric(t: &Triangle, p: Vec3A) -> [f32; 3] {
    let (e0, e1, e2) = (t.v1 - t.v0, t.v2 - t.v0, p - t.v0);
    let (d00, d01, d11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
    let (d20, d21) = (e2.dot(e0), e2.dot(e1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-20 {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// The joint with the largest skin weight at a hit: the three corners' weights blended by
/// the barycentric coordinates.
pub fn dominant_joint(mesh: &AvatarMesh, hit: &SurfaceHit) -> Option<usize> {
    let tri = mesh.indices.get(3 * hit.triangle..3 * hit.triangle + 3)?;
    let mut acc: [(u16, f32); 3 * MAX_INFLUENCES] = [(0, 0.0); 3 * MAX_INFLUENCES];
    let mut used = 0;
    for (c, &v) in tri.iter().enumerate() {
        let s = mesh.skin.get(v as usize)?;
        let b = hit.barycentric[c].max(0.0);
        for k in 0..MAX_INFLUENCES {
            let (j, w) = (s.joints[k], s.weights[k] * b);
            if w <= 0.0 {
                continue;
            }
            match acc[..used].iter_mut().find(|e| e.0 == j) {
                Some(e) => e.1 += w,
                None => {
                    acc[used] = (j, w);
                    used += 1;
                }
            }
        }
    }
    acc[..used]
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|e| e.0 as usize)
}

/// Adds a free hot point at a surface hit of the session's avatar: attached to the segment of
/// the joint with the largest skin weight there, at the hit's offset in that segment's frame
/// ([`Session::add_hot_point_on_joint`]). Returns its index, or `None` when the hit's
/// triangle or joint is not on the avatar.
pub fn add_surface_hot_point(session: &mut Session, hit: &SurfaceHit) -> Option<usize> {
    let joint = dominant_joint(&session.avatar, hit)?;
    session.add_hot_point_on_joint(joint, hit.position.as_dvec3())
}
