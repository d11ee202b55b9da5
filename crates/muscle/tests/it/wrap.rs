//! Wrap surfaces: the cylinder's helix is the unrolled straight line, the sphere's arc a great
//! circle, the envelope derivative equals the finite difference of the wrapped length, end
//! points inside or segments that miss do not wrap, and quadrants hold the path on their side.

use glam::DVec3;
use muscle::wrap::{Quadrant, WrapShape, WrapSurface};

fn cylinder(quadrant: Quadrant) -> WrapSurface {
    WrapSurface {
        shape: WrapShape::Cylinder {
            radius: 0.02,
            length: 1.0,
        },
        quadrant,
    }
}

fn length(s: &WrapSurface, p1: DVec3, p2: DVec3) -> f64 {
    s.wrap(p1, p2)
        .map_or((p2 - p1).length(), |w| w.total_length(p1, p2))
}

#[test]
fn the_cylinder_path_is_the_unrolled_straight_line() {
    let s = cylinder(Quadrant::All);
    let (p1, p2) = (
        DVec3::new(0.1, 0.01, -0.03),
        DVec3::new(-0.08, -0.012, 0.05),
    );
    let w = s.wrap(p1, p2).expect("wraps");
    let r: f64 = 0.02;
    let flat = |p: DVec3| (p.truncate().length_squared() - r * r).sqrt();
    let arc = (w.surface_length * w.surface_length - (w.t2.z - w.t1.z).powi(2)).sqrt();
    let unrolled = flat(p1) + arc + flat(p2);
    let expected = (unrolled * unrolled + (p2.z - p1.z).powi(2)).sqrt();
    assert!((w.total_length(p1, p2) - expected).abs() < 1e-12);
    for t in [w.t1, w.t2] {
        assert!(
            (t.truncate().length() - r).abs() < 1e-12,
            "tangent point on the surface"
        );
    }
    // Tangency: the straight pieces are perpendicular to the radius at the tangent points.
    assert!((w.t1 - p1).truncate().dot(w.t1.truncate()).abs() < 1e-12);
    assert!((p2 - w.t2).truncate().dot(w.t2.truncate()).abs() < 1e-12);
}

#[test]
fn the_sphere_path_is_a_great_circle() {
    let s = WrapSurface {
        shape: WrapShape::Sphere { radius: 0.03 },
        quadrant: Quadrant::All,
    };
    let (p1, p2) = (DVec3::new(0.1, 0.005, 0.0), DVec3::new(-0.1, 0.0, 0.004));
    let w = s.wrap(p1, p2).expect("wraps");
    let angle =
        w.t1.normalize()
            .dot(w.t2.normalize())
            .clamp(-1.0, 1.0)
            .acos();
    assert!(
        (w.surface_length - 0.03 * angle).abs() < 1e-9,
        "{} vs {}",
        w.surface_length,
        0.03 * angle
    );
}

#[test]
fn the_envelope_derivative_is_the_length_derivative() {
    for s in [
        cylinder(Quadrant::All),
        cylinder(Quadrant::Half { axis: 0, sign: 1 }),
        WrapSurface {
            shape: WrapShape::Sphere { radius: 0.03 },
            quadrant: Quadrant::All,
        },
    ] {
        let (p1, p2) = (
            DVec3::new(0.1, 0.01, -0.03),
            DVec3::new(-0.08, -0.012, 0.05),
        );
        let w = s.wrap(p1, p2).expect("wraps");
        let (u1, u2) = ((w.t1 - p1).normalize(), (p2 - w.t2).normalize());
        let h = 1e-7;
        for axis in 0..3 {
            let e = DVec3::AXES[axis] * h;
            let d1 = (length(&s, p1 + e, p2) - length(&s, p1 - e, p2)) / (2.0 * h);
            let d2 = (length(&s, p1, p2 + e) - length(&s, p1, p2 - e)) / (2.0 * h);
            assert!(
                (d1 + u1[axis]).abs() < 1e-6,
                "{s:?}: dL/dp1 {d1} vs {}",
                -u1[axis]
            );
            assert!(
                (d2 - u2[axis]).abs() < 1e-6,
                "{s:?}: dL/dp2 {d2} vs {}",
                u2[axis]
            );
        }
    }
}

#[test]
fn misses_and_inside_points_do_not_wrap_and_quadrants_hold_their_side() {
    let all = cylinder(Quadrant::All);
    assert!(
        all.wrap(DVec3::new(0.1, 0.05, 0.0), DVec3::new(-0.1, 0.05, 0.0))
            .is_none(),
        "misses"
    );
    assert!(
        all.wrap(DVec3::new(0.01, 0.0, 0.0), DVec3::new(-0.1, 0.0, 0.0))
            .is_none(),
        "inside"
    );
    assert!(all.wrap(DVec3::NAN, DVec3::new(-0.1, 0.0, 0.0)).is_none());
    // A segment passing on the -y side is held to +y by the quadrant +y.
    let plus_y = cylinder(Quadrant::Half { axis: 1, sign: 1 });
    let w = plus_y
        .wrap(DVec3::new(0.1, -0.05, 0.0), DVec3::new(-0.1, -0.05, 0.0))
        .expect("forced");
    assert!(w.t1.y > 0.0 && w.t2.y > 0.0, "{w:?}");
    // ... and one passing on the allowed side, missing the cylinder, does not wrap.
    assert!(
        plus_y
            .wrap(DVec3::new(0.1, 0.05, 0.0), DVec3::new(-0.1, 0.05, 0.0))
            .is_none()
    );
    // Tangent points beyond both ends of a short cylinder do not wrap.
    let short = WrapSurface {
        shape: WrapShape::Cylinder {
            radius: 0.02,
            length: 0.01,
        },
        quadrant: Quadrant::All,
    };
    assert!(
        short
            .wrap(DVec3::new(0.1, 0.0, 0.2), DVec3::new(-0.1, 0.001, 0.2))
            .is_none()
    );
    assert_eq!(
        Quadrant::parse("-y"),
        Some(Quadrant::Half { axis: 1, sign: -1 })
    );
    assert_eq!(Quadrant::parse("all"), Some(Quadrant::All));
    assert_eq!(Quadrant::parse("w"), None);
}

/// An ellipsoid with equal semi-axes wraps as the sphere does (OpenSim's wrapping plane then
/// holds the centre), and only a segment that pierces an ellipsoid wraps it, whatever its
/// quadrant.
#[test]
fn a_round_ellipsoid_wraps_as_the_sphere() {
    let sphere = WrapSurface {
        shape: WrapShape::Sphere { radius: 0.03 },
        quadrant: Quadrant::All,
    };
    let round = WrapSurface {
        shape: WrapShape::Ellipsoid {
            radii: DVec3::splat(0.03),
        },
        quadrant: Quadrant::All,
    };
    for (p1, p2) in [
        (DVec3::new(0.1, 0.005, 0.0), DVec3::new(-0.1, 0.0, 0.004)),
        (
            DVec3::new(0.06, -0.02, 0.05),
            DVec3::new(-0.07, 0.01, -0.02),
        ),
    ] {
        let (a, b) = (
            sphere.wrap(p1, p2).expect("wraps"),
            round.wrap(p1, p2).expect("wraps"),
        );
        assert!(
            (a.t1 - b.t1).length() < 1e-9 && (a.t2 - b.t2).length() < 1e-9,
            "{a:?} vs {b:?}"
        );
        assert!((a.surface_length - b.surface_length).abs() < 1e-9);
    }
    let held = WrapSurface {
        shape: WrapShape::Ellipsoid {
            radii: DVec3::new(0.03, 0.02, 0.025),
        },
        quadrant: Quadrant::Half { axis: 1, sign: 1 },
    };
    assert!(
        held.wrap(DVec3::new(0.1, -0.05, 0.0), DVec3::new(-0.1, -0.05, 0.0))
            .is_none()
    );
    let w = held
        .wrap(DVec3::new(0.1, -0.005, 0.0), DVec3::new(-0.1, -0.005, 0.0))
        .expect("pierces");
    assert!(w.t1.y > 0.0 && w.t2.y > 0.0, "held on +y: {w:?}");
}

/// The ellipsoid of our own sets (`EllipsoidSection`): over a round ellipsoid its least-length
/// plane is the great circle's, so it wraps as the sphere does; over any ellipsoid no plane
/// through the end points gives a shorter path than its (it is no longer than OpenSim's hybrid
/// plane's), and its gradient is the derivative of the wrapped length (central differences).
#[test]
fn the_least_length_section_is_the_sphere_on_a_ball_and_its_gradient_is_exact() {
    let sphere = WrapSurface {
        shape: WrapShape::Sphere { radius: 0.03 },
        quadrant: Quadrant::All,
    };
    let section = |radii: DVec3| WrapSurface {
        shape: WrapShape::EllipsoidSection { radii },
        quadrant: Quadrant::All,
    };
    let hybrid = |radii: DVec3| WrapSurface {
        shape: WrapShape::Ellipsoid { radii },
        quadrant: Quadrant::All,
    };
    let ends = [
        (DVec3::new(0.1, 0.005, 0.0), DVec3::new(-0.1, 0.0, 0.004)),
        (
            DVec3::new(0.06, -0.02, 0.05),
            DVec3::new(-0.07, 0.01, -0.02),
        ),
        (
            DVec3::new(0.02, 0.08, -0.03),
            DVec3::new(-0.01, -0.09, 0.02),
        ),
    ];
    for &(p1, p2) in &ends {
        let a = sphere.wrap(p1, p2).expect("wraps");
        let b = section(DVec3::splat(0.03)).wrap(p1, p2).expect("wraps");
        assert!(
            (a.t1 - b.t1).length() < 1e-8 && (a.t2 - b.t2).length() < 1e-8,
            "{a:?} vs {b:?}"
        );
        assert!((a.surface_length - b.surface_length).abs() < 1e-9);
    }
    let radii = DVec3::new(0.03, 0.045, 0.02);
    let total = |p1: DVec3, p2: DVec3| length(&section(radii), p1, p2);
    let h = 1e-6;
    for &(p1, p2) in &ends {
        let w = section(radii).wrap(p1, p2).expect("wraps");
        let l = w.total_length(p1, p2);
        if let Some(o) = hybrid(radii).wrap(p1, p2) {
            assert!(
                l <= o.total_length(p1, p2) + 1e-12,
                "longer than the hybrid plane's"
            );
        }
        let [g1, g2] = w.gradient.expect("a gradient");
        for k in 0..3 {
            let e = DVec3::AXES[k] * h;
            let d1 = (total(p1 + e, p2) - total(p1 - e, p2)) / (2.0 * h);
            let d2 = (total(p1, p2 + e) - total(p1, p2 - e)) / (2.0 * h);
            assert!((g1[k] - d1).abs() < 1e-7, "dL/dp1[{k}]: {} vs {d1}", g1[k]);
            assert!((g2[k] - d2).abs() < 1e-7, "dL/dp2[{k}]: {} vs {d2}", g2[k]);
        }
    }
}
