//! Obstacle distances: known values, gradients against differences, mesh against box.

use glam::{DMat3, DVec3};
use optim::geometry::{Obstacle, TriMesh, bound_distance, closest_on_triangle, signed_distance};
use skeleton::sample_models::Lcg;

fn box_mesh(c: DVec3, h: DVec3) -> TriMesh {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            c + DVec3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    // Outward counter-clockwise faces.
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tris = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    TriMesh::new(v, tris).expect("valid mesh")
}

#[test]
fn known_distances() {
    let s = Obstacle::Sphere {
        center: DVec3::ZERO,
        radius: 0.5,
    };
    assert!((signed_distance(&s, DVec3::new(2.0, 0.0, 0.0)).0 - 1.5).abs() < 1e-12);
    let b = Obstacle::Box {
        center: DVec3::ZERO,
        half_extents: DVec3::new(1.0, 2.0, 3.0),
        rotation: DMat3::IDENTITY,
    };
    assert!((signed_distance(&b, DVec3::new(4.0, 0.0, 0.0)).0 - 3.0).abs() < 1e-12);
    assert!((signed_distance(&b, DVec3::new(0.5, 0.0, 0.0)).0 + 0.5).abs() < 1e-12);
    assert!((signed_distance(&b, DVec3::new(2.0, 3.0, 0.0)).0 - 2f64.sqrt()).abs() < 1e-12);
    let c = Obstacle::Capsule {
        a: DVec3::ZERO,
        b: DVec3::Z,
        radius: 0.1,
    };
    assert!((signed_distance(&c, DVec3::new(1.0, 0.0, 0.5)).0 - 0.9).abs() < 1e-12);
    assert!((signed_distance(&c, DVec3::new(0.0, 0.0, 2.0)).0 - 0.9).abs() < 1e-12);
    let t = closest_on_triangle(DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(0.2, 0.2, 1.0));
    assert!(t.distance(DVec3::new(0.2, 0.2, 0.0)) < 1e-12);
}

#[test]
fn gradients_and_mesh_agree_with_box() {
    let mut rng = Lcg::new(5);
    let rot = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    let center = DVec3::new(0.3, -0.2, 0.5);
    let half = DVec3::new(0.4, 0.3, 0.2);
    let shapes = vec![
        Obstacle::Sphere {
            center,
            radius: 0.3,
        },
        Obstacle::Box {
            center,
            half_extents: half,
            rotation: rot,
        },
        Obstacle::Capsule {
            a: center,
            b: center + DVec3::new(0.5, 0.1, 0.0),
            radius: 0.15,
        },
        Obstacle::Mesh(box_mesh(center, half)),
    ];
    let aligned = Obstacle::Box {
        center,
        half_extents: half,
        rotation: DMat3::IDENTITY,
    };
    for _ in 0..200 {
        let p = center
            + DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
        for s in &shapes {
            let (d, n) = signed_distance(s, p);
            let h = 1e-6;
            let fd = DVec3::new(
                signed_distance(s, p + DVec3::X * h).0 - signed_distance(s, p - DVec3::X * h).0,
                signed_distance(s, p + DVec3::Y * h).0 - signed_distance(s, p - DVec3::Y * h).0,
                signed_distance(s, p + DVec3::Z * h).0 - signed_distance(s, p - DVec3::Z * h).0,
            ) / (2.0 * h);
            // Away from the medial axis / edges the distance is smooth.
            if d.abs() > 1e-3 && (fd.length() - 1.0).abs() < 1e-4 {
                assert!(
                    (fd - n).length() < 1e-4,
                    "{s:?} at {p}: {fd} vs {n} (d = {d})"
                );
            }
        }
        let (dm, _) = signed_distance(&shapes[3], p);
        let (db, _) = signed_distance(&aligned, p);
        assert!((dm - db).abs() < 1e-12, "mesh {dm} vs box {db} at {p}");
    }
}

#[test]
fn a_mesh_knows_inside_from_outside_next_to_its_vertices_and_edges() {
    // The octahedron |x| + |y| + |z| <= 1: points far along a vertex's or an edge's direction
    // have their closest point on the vertex or edge that four or two faces share.
    let v = [
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    let t = [
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    let mesh = optim::geometry::TriMesh::new(v.to_vec(), t.to_vec()).expect("mesh");
    let mut seed = 7u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut points: Vec<DVec3> = (0..2000)
        .map(|_| DVec3::new(next(), next(), next()) * 2.5)
        .collect();
    // Along the vertex and edge directions, outside and inside.
    for d in [
        DVec3::X,
        DVec3::Z,
        -DVec3::Y,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
    ] {
        for s in [0.3, 0.9, 1.2, 3.0] {
            points.push(d * s);
        }
    }
    for p in points {
        let l1 = p.x.abs() + p.y.abs() + p.z.abs();
        if (l1 - 1.0).abs() < 1e-6 {
            continue;
        }
        let (d, _) = optim::geometry::mesh_signed_distance(&mesh, p);
        assert_eq!(d < 0.0, l1 < 1.0, "{p}: signed distance {d}, |p|_1 = {l1}");
    }
}

#[test]
fn cylinder_distances_gradients_and_bounds() {
    // Axis tilted, not unit length (normalised on use), radius 0.1, length 0.6.
    let center = DVec3::new(0.2, -0.1, 0.4);
    let axis = DVec3::new(0.3, 0.4, 1.2);
    let a = axis.normalize();
    let c = Obstacle::Cylinder {
        center,
        axis,
        radius: 0.1,
        height: 0.6,
    };
    let u = a.any_orthonormal_vector();
    // Side, flat end, rim (past both), inside nearer the side, inside nearer an end.
    let known = [
        (center + u * 0.35 + a * 0.1, 0.25),
        (center - a * 0.5 + u * 0.05, 0.2),
        (center + u * 0.13 + a * 0.34, 0.05),
        (center + u * 0.08, -0.02),
        (center + a * 0.29, -0.01),
    ];
    for (p, d) in known {
        assert!((signed_distance(&c, p).0 - d).abs() < 1e-12, "{p}: {d}");
        assert_eq!(c.signed_distance(p), signed_distance(&c, p));
        assert!((bound_distance(&c, p) - d.max(0.0)).abs() < 1e-12);
    }
    let mut rng = Lcg::new(9);
    let h = 1e-6;
    for _ in 0..400 {
        let p = center
            + DVec3::new(
                rng.range(-0.6, 0.6),
                rng.range(-0.6, 0.6),
                rng.range(-0.6, 0.6),
            );
        let (d, n) = signed_distance(&c, p);
        assert!((n.length() - 1.0).abs() < 1e-12, "{p}: {n}");
        let fd = DVec3::new(
            signed_distance(&c, p + DVec3::X * h).0 - signed_distance(&c, p - DVec3::X * h).0,
            signed_distance(&c, p + DVec3::Y * h).0 - signed_distance(&c, p - DVec3::Y * h).0,
            signed_distance(&c, p + DVec3::Z * h).0 - signed_distance(&c, p - DVec3::Z * h).0,
        ) / (2.0 * h);
        // Away from the medial surfaces (inside) and the rim the distance is smooth.
        if d.abs() > 1e-3 && (fd.length() - 1.0).abs() < 1e-4 {
            assert!((fd - n).length() < 1e-4, "{p}: {fd} vs {n} (d = {d})");
        }
        assert!(bound_distance(&c, p) <= d.max(0.0) + 1e-15);
    }
    // Moved rigidly, the distances move with it.
    let to = glam::DAffine3::from_rotation_translation(
        glam::DQuat::from_axis_angle(DVec3::new(1.0, -1.0, 0.5).normalize(), 0.8),
        DVec3::new(0.3, 0.1, -0.2),
    );
    let moved = c.transformed(&to);
    assert!(moved.center().distance(to.transform_point3(center)) < 1e-12);
    for (p, d) in known {
        assert!((moved.signed_distance(to.transform_point3(p)).0 - d).abs() < 1e-12);
    }
}
