//! Signed distances from a point to the obstacle shapes of the environment, with the unit
//! direction in which the distance grows fastest (its gradient with respect to the point).
//! The same shapes are the objects a grasp closes around ([`crate::grasp`]).

use glam::{DAffine3, DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// An obstacle of the environment, in the world frame (or an object to grasp, in the frame its
/// [`crate::grasp::GraspSpec`] names). In JSON a misspelt field is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    /// A ball.
    Sphere {
        /// Centre (m).
        center: DVec3,
        /// Radius (m).
        radius: f64,
    },
    /// An oriented box.
    Box {
        /// Centre (m).
        center: DVec3,
        /// Half extents along the box's own axes (m).
        half_extents: DVec3,
        /// Rotation from the box frame to the world (columns: the box axes in the world).
        #[serde(default = "identity")]
        rotation: DMat3,
    },
    /// A capsule: the points within `radius` of the segment `a`-`b`.
    Capsule {
        /// One end of the axis (m).
        a: DVec3,
        /// The other end (m).
        b: DVec3,
        /// Radius (m).
        radius: f64,
    },
    /// A solid circular cylinder with flat ends (a joystick handle).
    Cylinder {
        /// Centre (m).
        center: DVec3,
        /// Axis direction (normalised on use).
        axis: DVec3,
        /// Radius (m).
        radius: f64,
        /// Length along the axis (m).
        height: f64,
    },
    /// A closed triangle mesh (outward-facing counter-clockwise triangles).
    Mesh(TriMesh),
}

fn identity() -> DMat3 {
    DMat3::IDENTITY
}

/// A triangle mesh with its bounding box. Read from JSON (`vertices`, `triangles` and,
/// optionally, `bounds`, which is recomputed) through [`TriMesh::new`]'s checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TriMeshJson")]
pub struct TriMesh {
    /// Vertices (m).
    pub vertices: Vec<DVec3>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Axis-aligned bounds (min, max).
    pub bounds: (DVec3, DVec3),
}

/// The JSON form of a [`TriMesh`], checked by [`TriMesh::new`] on reading.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TriMeshJson {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    #[serde(default)]
    #[allow(dead_code)]
    bounds: Option<(DVec3, DVec3)>,
}

impl TryFrom<TriMeshJson> for TriMesh {
    type Error = String;

    fn try_from(m: TriMeshJson) -> Result<TriMesh, String> {
        let (nv, nt) = (m.vertices.len(), m.triangles.len());
        TriMesh::new(m.vertices, m.triangles).ok_or_else(|| {
            format!(
                "a mesh needs at least one vertex, finite vertices and every index below the \
                 vertex count ({nv} vertices, {nt} triangles)"
            )
        })
    }
}

impl TriMesh {
    /// A mesh from vertices and triangles; `None` if an index is out of range or a vertex is
    /// not finite.
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Option<TriMesh> {
        if vertices.iter().any(|v| !v.is_finite())
            || triangles
                .iter()
                .flatten()
                .any(|&i| i as usize >= vertices.len())
            || vertices.is_empty()
        {
            return None;
        }
        let lo = vertices.iter().fold(DVec3::INFINITY, |a, v| a.min(*v));
        let hi = vertices.iter().fold(DVec3::NEG_INFINITY, |a, v| a.max(*v));
        Some(TriMesh {
            vertices,
            triangles,
            bounds: (lo, hi),
        })
    }
}

/// Signed distance from `p` to the obstacle (negative inside) and the unit direction of its
/// gradient with respect to `p`.
pub fn signed_distance(obstacle: &Obstacle, p: DVec3) -> (f64, DVec3) {
    match obstacle {
        Obstacle::Sphere { center, radius } => {
            let d = p - *center;
            let l = d.length();
            let n = if l > 1e-12 { d / l } else { DVec3::Z };
            (l - radius, n)
        }
        Obstacle::Box {
            center,
            half_extents,
            rotation,
        } => {
            let local = rotation.transpose() * (p - *center);
            let q = local.clamp(-*half_extents, *half_extents);
            let out = local - q;
            let l = out.length();
            if l > 0.0 {
                (l, *rotation * (out / l))
            } else {
                // Inside: distance to the nearest face.
                let gaps = *half_extents - local.abs();
                let (k, gap) = if gaps.x <= gaps.y && gaps.x <= gaps.z {
                    (0, gaps.x)
                } else if gaps.y <= gaps.z {
                    (1, gaps.y)
                } else {
                    (2, gaps.z)
                };
                let mut n = DVec3::ZERO;
                n[k] = if local[k] >= 0.0 { 1.0 } else { -1.0 };
                (-gap, *rotation * n)
            }
        }
        Obstacle::Capsule { a, b, radius } => {
            let c = closest_on_segment(*a, *b, p);
            let d = p - c;
            let l = d.length();
            let n = if l > 1e-12 {
                d / l
            } else {
                (*b - *a).any_orthonormal_vector()
            };
            (l - radius, n)
        }
        Obstacle::Cylinder {
            center,
            axis,
            radius,
            height,
        } => cylinder_signed_distance(*center, axis.normalize(), *radius, 0.5 * height, p),
        Obstacle::Mesh(mesh) => mesh_signed_distance(mesh, p),
    }
}

impl Obstacle {
    /// Signed distance from `p` (negative inside) and its gradient, the unit outward direction:
    /// [`signed_distance`].
    pub fn signed_distance(&self, p: DVec3) -> (f64, DVec3) {
        signed_distance(self, p)
    }

    /// The shape's centre: of the ball, box or cylinder, the middle of a capsule's axis, the
    /// centre of a mesh's bounds.
    pub fn center(&self) -> DVec3 {
        match self {
            Obstacle::Sphere { center, .. }
            | Obstacle::Box { center, .. }
            | Obstacle::Cylinder { center, .. } => *center,
            Obstacle::Capsule { a, b, .. } => 0.5 * (*a + *b),
            Obstacle::Mesh(m) => 0.5 * (m.bounds.0 + m.bounds.1),
        }
    }

    /// The unit axis of a cylinder or of a capsule with distinct ends (a grasp measures thumb
    /// opposition perpendicular to it); `None` for the other shapes.
    pub fn axis(&self) -> Option<DVec3> {
        match self {
            Obstacle::Cylinder { axis, .. } => Some(axis.normalize()),
            Obstacle::Capsule { a, b, .. } => (*b - *a).try_normalize(),
            _ => None,
        }
    }

    /// A length scale of the shape (m), at least 1 mm: the radius, or half the smallest box or
    /// bounds extent.
    pub fn size_m(&self) -> f64 {
        match self {
            Obstacle::Cylinder { radius, .. }
            | Obstacle::Sphere { radius, .. }
            | Obstacle::Capsule { radius, .. } => *radius,
            Obstacle::Box { half_extents, .. } => half_extents.min_element(),
            Obstacle::Mesh(m) => 0.5 * (m.bounds.1 - m.bounds.0).min_element(),
        }
        .max(1e-3)
    }

    /// The shape moved by the rigid transform `to` (rotation and translation; a mesh's
    /// vertices are transformed and its bounds recomputed).
    pub fn transformed(&self, to: &DAffine3) -> Obstacle {
        let r = to.matrix3;
        match self {
            Obstacle::Sphere { center, radius } => Obstacle::Sphere {
                center: to.transform_point3(*center),
                radius: *radius,
            },
            Obstacle::Box {
                center,
                half_extents,
                rotation,
            } => Obstacle::Box {
                center: to.transform_point3(*center),
                half_extents: *half_extents,
                rotation: r * *rotation,
            },
            Obstacle::Capsule { a, b, radius } => Obstacle::Capsule {
                a: to.transform_point3(*a),
                b: to.transform_point3(*b),
                radius: *radius,
            },
            Obstacle::Cylinder {
                center,
                axis,
                radius,
                height,
            } => Obstacle::Cylinder {
                center: to.transform_point3(*center),
                axis: r * *axis,
                radius: *radius,
                height: *height,
            },
            Obstacle::Mesh(m) => {
                let v = m.vertices.iter().map(|p| to.transform_point3(*p)).collect();
                match TriMesh::new(v, m.triangles.clone()) {
                    Some(t) => Obstacle::Mesh(t),
                    None => Obstacle::Mesh(m.clone()),
                }
            }
        }
    }
}

/// Signed distance to the solid cylinder of unit axis `a`, centre `c`, radius `radius` and
/// half length `half`, with its gradient: the distance to the side, to a flat end, or (past
/// the rim) to the rim circle.
pub fn cylinder_signed_distance(
    c: DVec3,
    a: DVec3,
    radius: f64,
    half: f64,
    p: DVec3,
) -> (f64, DVec3) {
    let v = p - c;
    let h = v.dot(a);
    let w = v - a * h;
    let rho = w.length();
    let n_r = if rho > 1e-12 {
        w / rho
    } else {
        a.any_orthonormal_vector()
    };
    let s_z = if h >= 0.0 { 1.0 } else { -1.0 };
    let dr = rho - radius;
    let dz = h.abs() - half;
    if dr > 0.0 && dz > 0.0 {
        let d = (dr * dr + dz * dz).sqrt();
        (d, (n_r * dr + a * (s_z * dz)) / d)
    } else if dr > dz {
        (dr, n_r)
    } else {
        (dz, a * s_z)
    }
}

/// Distance from `p` to the bounding box of an obstacle (0 inside): a cheap lower bound of the
/// distance, used to skip far obstacles.
pub fn bound_distance(obstacle: &Obstacle, p: DVec3) -> f64 {
    match obstacle {
        Obstacle::Mesh(m) => {
            let q = p.clamp(m.bounds.0, m.bounds.1);
            (p - q).length()
        }
        other => signed_distance(other, p).0.max(0.0),
    }
}

fn closest_on_segment(a: DVec3, b: DVec3, p: DVec3) -> DVec3 {
    let ab = b - a;
    let l2 = ab.length_squared();
    if l2 <= 0.0 {
        return a;
    }
    a + ab * ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
}

/// Closest point of triangle `abc` to `p`, by the Voronoi regions of its vertices, edges and
/// face (the classic barycentric case analysis).
pub fn closest_on_triangle(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Signed distance to a closed mesh: the distance to the closest triangle, negative when `p`
/// lies behind that triangle's face (inside).
pub fn mesh_signed_distance(mesh: &TriMesh, p: DVec3) -> (f64, DVec3) {
    let mut d2_min = f64::INFINITY;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        d2_min = d2_min.min((p - closest_on_triangle(a, b, c, p)).length_squared());
    }
    // Where the closest point is a vertex or an edge that several triangles share, their
    // normals disagree: the side is the one of the triangle whose normal points most towards
    // `p` (outside, some adjacent face faces `p`; inside, none does).
    let tie = d2_min * (1.0 + 1e-9) + 1e-24;
    let mut best = (f64::INFINITY, DVec3::Z, DVec3::Z);
    let mut best_dot = f64::NEG_INFINITY;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let q = closest_on_triangle(a, b, c, p);
        let d2 = (p - q).length_squared();
        if d2 <= tie {
            let normal = (b - a).cross(c - a).normalize_or_zero();
            let dot = (p - q).dot(normal);
            if dot > best_dot {
                best_dot = dot;
                best = (d2, q, normal);
            }
        }
    }
    let (d2, q, normal) = best;
    let d = d2.sqrt();
    if !d.is_finite() {
        return (f64::INFINITY, DVec3::Z);
    }
    let sign = if (p - q).dot(normal) < 0.0 { -1.0 } else { 1.0 };
    let n = if d > 1e-12 {
        (p - q) / d * sign
    } else {
        normal
    };
    (sign * d, n)
}
