//! Triangle meshes of the environment's obstacles (the model's world frame, metres), for
//! export: boxes with flat faces, spheres and capsules as latitude-longitude surfaces with
//! smooth normals, cylinders as a smooth side between two flat discs, triangle meshes
//! flat-shaded.

use glam::{DVec3, Vec3};
use optim::geometry::Obstacle;

/// A triangle list with a unit normal per vertex.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PropMesh {
    /// Vertex positions (world, m).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
}

/// Longitude segments of spheres, capsules and cylinders.
const SEGMENTS: usize = 32;
/// Latitude bands of a sphere (a capsule has this many, split between its two caps).
const BANDS: usize = 16;

/// The obstacle's surface; `None` when it has no area (zero radius or size, a mesh of
/// degenerate triangles) or a value is not finite.
pub fn obstacle_mesh(o: &Obstacle) -> Option<PropMesh> {
    let m = match o {
        Obstacle::Box {
            center,
            half_extents,
            rotation,
        } => box_mesh(*center, *half_extents, *rotation),
        Obstacle::Sphere { center, radius } => capsule_mesh(*center, *center, *radius),
        Obstacle::Capsule { a, b, radius } => capsule_mesh(*a, *b, *radius),
        Obstacle::Mesh(mesh) => tri_mesh(&mesh.vertices, &mesh.triangles),
        Obstacle::Cylinder {
            center,
            axis,
            radius,
            height,
        } => cylinder_mesh(*center, *axis, *radius, *height),
    };
    let ok = !m.indices.is_empty()
        && m.positions.iter().all(|p| p.is_finite())
        && m.normals
            .iter()
            .all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-4);
    ok.then_some(m)
}

fn box_mesh(c: DVec3, h: DVec3, r: glam::DMat3) -> PropMesh {
    let mut m = PropMesh::default();
    if h.min_element() <= 0.0 {
        return m;
    }
    // Each face: its outward axis (in the box frame) and two in-plane axes with
    // u x v = normal, so (0, 1, 2), (0, 2, 3) are counter-clockwise from outside.
    let faces = [
        (DVec3::X, DVec3::Y, DVec3::Z),
        (-DVec3::X, DVec3::Z, DVec3::Y),
        (DVec3::Y, DVec3::Z, DVec3::X),
        (-DVec3::Y, DVec3::X, DVec3::Z),
        (DVec3::Z, DVec3::X, DVec3::Y),
        (-DVec3::Z, DVec3::Y, DVec3::X),
    ];
    for (n, u, v) in faces {
        let base = m.positions.len() as u32;
        let normal = (r * n).normalize_or_zero().as_vec3();
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let local = (n + u * su + v * sv) * h;
            m.positions.push((c + r * local).as_vec3());
            m.normals.push(normal);
        }
        m.indices
            .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    m
}

/// A capsule from `a` to `b` (a sphere when `a == b`): two hemispheres joined by a cylinder.
fn capsule_mesh(a: DVec3, b: DVec3, radius: f64) -> PropMesh {
    let mut m = PropMesh::default();
    if radius <= 0.0 || !radius.is_finite() {
        return m;
    }
    let axis = (b - a).try_normalize().unwrap_or(DVec3::Z);
    let u = axis.any_orthonormal_vector();
    let v = axis.cross(u);
    // Rings from the bottom pole to the top pole: (centre, latitude in -pi/2..pi/2).
    let half = BANDS / 2;
    let mut rings: Vec<(DVec3, f64)> = Vec::new();
    for k in 1..=half {
        let lat = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / BANDS as f64;
        rings.push((a, lat));
    }
    let cylinder = (b - a).length() > 1e-9;
    for k in 0..half {
        if k == 0 && !cylinder {
            continue;
        }
        let lat = std::f64::consts::PI * k as f64 / BANDS as f64;
        rings.push((b, lat));
    }
    let bottom = m.positions.len() as u32;
    m.positions.push((a - axis * radius).as_vec3());
    m.normals.push((-axis).as_vec3());
    for (center, lat) in &rings {
        for s in 0..SEGMENTS {
            let lon = std::f64::consts::TAU * s as f64 / SEGMENTS as f64;
            let dir = (u * lon.cos() + v * lon.sin()) * lat.cos() + axis * lat.sin();
            m.positions.push((*center + dir * radius).as_vec3());
            m.normals.push(dir.normalize().as_vec3());
        }
    }
    let top = m.positions.len() as u32;
    m.positions.push((b + axis * radius).as_vec3());
    m.normals.push(axis.as_vec3());
    let ring = |r: usize, s: usize| 1 + (r * SEGMENTS + s % SEGMENTS) as u32;
    for s in 0..SEGMENTS {
        // Bottom cap: seen from below (outside), counter-clockwise means decreasing longitude.
        m.indices.extend([bottom, ring(0, s + 1), ring(0, s)]);
    }
    for r in 0..rings.len() - 1 {
        for s in 0..SEGMENTS {
            let (p, q, pn, qn) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            m.indices.extend([p, q, qn, p, qn, pn]);
        }
    }
    let last = rings.len() - 1;
    for s in 0..SEGMENTS {
        m.indices.extend([top, ring(last, s), ring(last, s + 1)]);
    }
    m
}

/// A flat-ended cylinder of `radius` and length `height` along `axis` (normalised) about
/// `center`: its side with smooth (radial) normals, and a flat disc at each end.
fn cylinder_mesh(center: DVec3, axis: DVec3, radius: f64, height: f64) -> PropMesh {
    let mut m = PropMesh::default();
    let positive = |v: f64| v > 0.0 && v.is_finite();
    let Some(axis) = axis.try_normalize() else {
        return m;
    };
    if !positive(radius) || !positive(height) {
        return m;
    }
    let u = axis.any_orthonormal_vector();
    let v = axis.cross(u);
    let dir = |s: usize| {
        let lon = std::f64::consts::TAU * s as f64 / SEGMENTS as f64;
        u * lon.cos() + v * lon.sin()
    };
    let (a, b) = (
        center - axis * (0.5 * height),
        center + axis * (0.5 * height),
    );
    // The side: a ring at each end, the normals radial.
    for end in [a, b] {
        for s in 0..SEGMENTS {
            m.positions.push((end + dir(s) * radius).as_vec3());
            m.normals.push(dir(s).as_vec3());
        }
    }
    let ring = |r: usize, s: usize| (r * SEGMENTS + s % SEGMENTS) as u32;
    for s in 0..SEGMENTS {
        let (p, q, pn, qn) = (ring(0, s), ring(0, s + 1), ring(1, s), ring(1, s + 1));
        m.indices.extend([p, q, qn, p, qn, pn]);
    }
    // The ends: a fan from each disc's centre, the normal along the axis (outward).
    for (end, n, top) in [(a, -axis, false), (b, axis, true)] {
        let c = m.positions.len() as u32;
        m.positions.push(end.as_vec3());
        m.normals.push(n.as_vec3());
        for s in 0..SEGMENTS {
            m.positions.push((end + dir(s) * radius).as_vec3());
            m.normals.push(n.as_vec3());
        }
        let rim = |s: usize| c + 1 + (s % SEGMENTS) as u32;
        for s in 0..SEGMENTS {
            // Counter-clockwise seen from outside: decreasing longitude at the bottom end.
            if top {
                m.indices.extend([c, rim(s), rim(s + 1)]);
            } else {
                m.indices.extend([c, rim(s + 1), rim(s)]);
            }
        }
    }
    m
}

fn tri_mesh(vertices: &[DVec3], triangles: &[[u32; 3]]) -> PropMesh {
    let mut m = PropMesh::default();
    for t in triangles {
        let Some(p) = t
            .iter()
            .map(|&i| vertices.get(i as usize).copied())
            .collect::<Option<Vec<DVec3>>>()
        else {
            continue;
        };
        let Some(n) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else {
            continue;
        };
        let base = m.positions.len() as u32;
        for v in &p {
            m.positions.push(v.as_vec3());
            m.normals.push(n.as_vec3());
        }
        m.indices.extend([base, base + 1, base + 2]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use optim::geometry::{TriMesh, signed_distance};

    /// Every vertex lies on the obstacle's surface, and every triangle faces outward: its
    /// normal agrees with the gradient of the signed distance at its centroid.
    fn check_surface(o: &Obstacle) {
        let m = obstacle_mesh(o).expect("a mesh");
        for p in &m.positions {
            let (d, _) = signed_distance(o, p.as_dvec3());
            assert!(d.abs() < 1e-5, "{o:?}: vertex {p} at distance {d}");
        }
        for t in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|k| m.positions[t[k] as usize].as_dvec3());
            let n = (b - a).cross(c - a);
            if n.length() < 1e-12 {
                continue;
            }
            let (_, grad) = signed_distance(o, (a + b + c) / 3.0 + n.normalize() * 1e-3);
            assert!(n.normalize().dot(grad) > 0.5, "{o:?}: inward triangle");
        }
    }

    #[test]
    fn obstacle_surfaces_lie_on_the_obstacles_and_face_out() {
        let r = glam::DMat3::from_rotation_z(0.4) * glam::DMat3::from_rotation_x(0.3);
        check_surface(&Obstacle::Box {
            center: DVec3::new(0.5, 0.1, 0.7),
            half_extents: DVec3::new(0.3, 0.2, 0.02),
            rotation: r,
        });
        check_surface(&Obstacle::Sphere {
            center: DVec3::new(0.2, 0.0, 1.0),
            radius: 0.15,
        });
        check_surface(&Obstacle::Capsule {
            a: DVec3::new(0.4, -0.2, 0.9),
            b: DVec3::new(0.4, 0.3, 1.1),
            radius: 0.05,
        });
        check_surface(&Obstacle::Cylinder {
            center: DVec3::new(-0.3, 0.2, 0.8),
            axis: DVec3::new(0.2, -0.5, 1.0),
            radius: 0.04,
            height: 0.25,
        });
        let tet = TriMesh::new(
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
        .expect("mesh");
        check_surface(&Obstacle::Mesh(tet));
    }

    #[test]
    fn empty_obstacles_give_no_mesh() {
        assert!(
            obstacle_mesh(&Obstacle::Sphere {
                center: DVec3::ZERO,
                radius: 0.0
            })
            .is_none()
        );
        let flat = TriMesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0], vec![[0, 1, 2]])
            .expect("mesh");
        assert!(obstacle_mesh(&Obstacle::Mesh(flat)).is_none());
        assert!(
            obstacle_mesh(&Obstacle::Cylinder {
                center: DVec3::ZERO,
                axis: DVec3::Z,
                radius: 0.05,
                height: 0.0
            })
            .is_none()
        );
    }

    #[test]
    fn a_cylinder_has_flat_ends_of_its_length() {
        let (axis, height) = (DVec3::new(1.0, 1.0, 0.0).normalize(), 0.3);
        let m = obstacle_mesh(&Obstacle::Cylinder {
            center: DVec3::new(0.1, 0.2, 0.3),
            axis: axis * 2.0,
            radius: 0.05,
            height,
        })
        .expect("a mesh");
        let along: Vec<f64> = m
            .positions
            .iter()
            .map(|p| (p.as_dvec3() - DVec3::new(0.1, 0.2, 0.3)).dot(axis))
            .collect();
        // Every vertex lies on one of the two end planes (no rounded caps).
        assert!(along.iter().all(|h| (h.abs() - 0.5 * height).abs() < 1e-6));
        // The end discs' normals are the axis.
        let flat = m
            .normals
            .iter()
            .filter(|n| n.as_dvec3().dot(axis).abs() > 0.999)
            .count();
        assert_eq!(flat, 2 * (SEGMENTS + 1));
    }
}
