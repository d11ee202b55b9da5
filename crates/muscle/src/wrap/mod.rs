//! Muscle paths over wrap surfaces: cylinders, spheres and ellipsoids.
//!
//! A path segment between two points `p1`, `p2` (given in the surface's frame) wraps when
//! the straight segment would pass through the surface, or when it passes on the side a
//! quadrant forbids (then the path is held on the allowed side). The wrapped path is the
//! straight line from `p1` to a tangent point `t1`, a curve on the surface to `t2`, and the
//! straight line to `p2`:
//! - cylinder (axis `z`): the shortest path, a helix; in the plane across the axis the
//!   tangents and arc are those of the circle, and along the axis the height grows in
//!   proportion to the unrolled length;
//! - sphere: the shortest path, on the great circle in the plane of `p1`, `p2` and the
//!   centre;
//! - ellipsoid: the section of the ellipsoid by the plane OpenSim's `WrapEllipsoid` chooses
//!   (through `p1`, `p2` and a point of the surface set by its "hybrid" method, as the
//!   private `ellipsoid` module describes), with exact tangent points in that plane: a plane-section approximation
//!   of the geodesic, kept so that imported OpenSim models produce OpenSim's paths. Only a
//!   segment that pierces an ellipsoid wraps it;
//! - ellipsoid section ([`WrapShape::EllipsoidSection`]): the section by the plane through
//!   `p1`, `p2` whose path is shortest (the private `section` module), with the exact gradient
//!   of the wrapped length ([`Wrap::gradient`]); our own muscle sets use it, so that their
//!   moment arms are `-dL/dq` (OpenSim's hybrid plane turns with the end points in a way
//!   the tangent points do not carry).
//!
//! Quadrants: `All`, or a half-space `+x`, `-x`, `+y`, `-y`, `+z`, `-z` of the surface frame on
//! which the wrapped path must lie. With `All` a segment that misses the surface does not
//! wrap. The wrap directions are the two ways around the surface in the wrapping plane; `All`
//! takes the shorter, a quadrant the one whose arc midpoint lies in its half-space.
//!
//! The length's derivative with respect to the points follows from the envelope theorem: for
//! the shortest path, moving `p1` changes the length by `-u1 . dp1`, with `u1` the unit
//! vector from `p1` to `t1`, as if `t1` were fixed on the surface. Callers that need moment
//! arms move `t1`, `t2` with the surface's body. The ellipsoid's plane sections are not
//! shortest paths on the surface: [`WrapShape::EllipsoidSection`] gives the length's gradient
//! itself, and OpenSim's hybrid ellipsoid has none (its moment arms, OpenSim's too, hold the
//! tangent points and differ from `-dL/dq` by the plane's turn).

// Comparisons are written negated where NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod ellipsoid;
mod section;

use glam::{DVec2, DVec3};

/// The shape of a wrap surface, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WrapShape {
    /// Cylinder of this radius about the frame's z axis, `length` long, centred on the origin.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length along z (m); tangent points beyond its ends do not wrap.
        length: f64,
    },
    /// Sphere of this radius about the origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Ellipsoid with these semi-axes along x, y and z, wrapped in OpenSim's "hybrid" plane.
    Ellipsoid {
        /// Semi-axes (m).
        radii: DVec3,
    },
    /// Ellipsoid with these semi-axes along x, y and z, wrapped in the plane section of least
    /// length through the two points, with the length's exact gradient.
    EllipsoidSection {
        /// Semi-axes (m).
        radii: DVec3,
    },
}

/// The half-space a wrapped path must lie in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quadrant {
    /// Either side.
    All,
    /// `sign * coordinate[axis] >= 0` (axis 0, 1, 2 for x, y, z; sign +1 or -1).
    Half {
        /// Axis index.
        axis: usize,
        /// +1 or -1.
        sign: i8,
    },
}

impl Quadrant {
    /// Parses `all`, `x`, `+x`, `-x`, ... `-z`.
    pub fn parse(s: &str) -> Option<Quadrant> {
        let s = s.trim();
        if s.is_empty() || s == "all" {
            return Some(Quadrant::All);
        }
        let (sign, axis) = match s.strip_prefix('-') {
            Some(a) => (-1, a),
            None => (1, s.strip_prefix('+').unwrap_or(s)),
        };
        let axis = match axis {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return None,
        };
        Some(Quadrant::Half { axis, sign })
    }

    fn allows(self, p: DVec3) -> bool {
        match self {
            Quadrant::All => true,
            Quadrant::Half { axis, sign } => f64::from(sign) * p[axis] >= 0.0,
        }
    }
}

/// A wrap surface: shape and quadrant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrapSurface {
    /// Shape.
    pub shape: WrapShape,
    /// Allowed side.
    pub quadrant: Quadrant,
}

/// A wrapped segment, in the surface's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrap {
    /// Tangent point after `p1`.
    pub t1: DVec3,
    /// Tangent point before `p2`.
    pub t2: DVec3,
    /// Length of the curve on the surface from `t1` to `t2` (m).
    pub surface_length: f64,
    /// The gradient of the whole wrapped length `p1 - t1 ~ t2 - p2` with respect to `p1` and
    /// `p2` (surface frame), where it is not that of the tangent points held on the surface
    /// (`None`: it is, `-u1` and `u2`, the envelope theorem of a shortest path).
    pub gradient: Option<[DVec3; 2]>,
}

impl Wrap {
    /// Length of the whole wrapped segment `p1 - t1 ~ t2 - p2`.
    pub fn total_length(&self, p1: DVec3, p2: DVec3) -> f64 {
        (self.t1 - p1).length() + self.surface_length + (p2 - self.t2).length()
    }
}

/// Closest point of the segment `a`-`b` to the origin.
fn closest_to_origin<V>(a: V, b: V) -> V
where
    V: Copy
        + std::ops::Sub<Output = V>
        + std::ops::Add<Output = V>
        + std::ops::Mul<f64, Output = V>
        + Dot,
{
    let d = b - a;
    let dd = d.dot_(d);
    let t = if dd > 0.0 {
        (-a.dot_(d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + d * t
}

trait Dot {
    fn dot_(self, o: Self) -> f64;
}
impl Dot for DVec2 {
    fn dot_(self, o: Self) -> f64 {
        self.dot(o)
    }
}
impl Dot for DVec3 {
    fn dot_(self, o: Self) -> f64 {
        self.dot(o)
    }
}

/// Angle in `[0, 2 pi)`.
fn positive_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r >= t { 0.0 } else { r }
}

/// The two ways around a circle of radius `r` (centre at the origin) from `a` to `b`
/// (both outside it): `(start angle, signed sweep)` for counter-clockwise and clockwise.
fn circle_wraps(a: DVec2, b: DVec2, r: f64) -> [(f64, f64); 2] {
    let (ta, tb) = (a.y.atan2(a.x), b.y.atan2(b.x));
    let (aa, ab) = (
        (r / a.length()).clamp(-1.0, 1.0).acos(),
        (r / b.length()).clamp(-1.0, 1.0).acos(),
    );
    let ccw_start = ta + aa;
    let ccw = positive_angle(tb - ab - ccw_start);
    let cw_start = ta - aa;
    let cw = positive_angle(cw_start - (tb + ab));
    [(ccw_start, ccw), (cw_start, -cw)]
}

/// Picks a way around: `None` when the segment does not wrap.
///
/// `closest` is the segment's closest point to the centre (in the frame where the surface
/// is the unit circle or sphere: `inside` says whether it lies within), `midpoint(k)` the
/// midpoint of way `k` in the surface frame, `length(k)` its total length.
fn choose(
    quadrant: Quadrant,
    inside: bool,
    closest_allowed: bool,
    midpoint: impl Fn(usize) -> DVec3,
    length: impl Fn(usize) -> f64,
) -> Option<usize> {
    match quadrant {
        Quadrant::All => {
            if !inside {
                return None;
            }
            Some(if length(0) <= length(1) { 0 } else { 1 })
        }
        Quadrant::Half { .. } => {
            if !inside && closest_allowed {
                return None;
            }
            let ok = [quadrant.allows(midpoint(0)), quadrant.allows(midpoint(1))];
            match (ok[0], ok[1]) {
                (true, false) => Some(0),
                (false, true) => Some(1),
                (true, true) => Some(if length(0) <= length(1) { 0 } else { 1 }),
                (false, false) => None,
            }
        }
    }
}

impl WrapSurface {
    /// Wraps the segment `p1`-`p2` (surface frame), or `None` when it does not wrap: it
    /// misses the surface (or passes on the allowed side), an end point lies inside the
    /// surface, or (cylinder) the tangent points lie beyond both ends.
    pub fn wrap(&self, p1: DVec3, p2: DVec3) -> Option<Wrap> {
        if !(p1.is_finite() && p2.is_finite()) {
            return None;
        }
        match self.shape {
            WrapShape::Cylinder { radius, length } => self.wrap_cylinder(p1, p2, radius, length),
            WrapShape::Sphere { radius } => self.wrap_sphere(p1, p2, radius),
            WrapShape::Ellipsoid { radii } => self.wrap_ellipsoid(p1, p2, radii),
            WrapShape::EllipsoidSection { radii } => section::wrap(p1, p2, radii, self.quadrant),
        }
    }

    fn wrap_cylinder(&self, p1: DVec3, p2: DVec3, r: f64, length: f64) -> Option<Wrap> {
        let (a, b) = (p1.truncate(), p2.truncate());
        if a.length() <= r || b.length() <= r {
            return None;
        }
        let c = closest_to_origin(a, b);
        if !(c.length() < r)
            && (self.quadrant == Quadrant::All || self.quadrant.allows(c.extend(0.0)))
        {
            return None;
        }
        let ways = circle_wraps(a, b, r);
        let (la, lb) = (
            (a.length_squared() - r * r).sqrt(),
            (b.length_squared() - r * r).sqrt(),
        );
        let path = |k: usize| {
            let (start, sweep) = ways[k];
            let arc = r * sweep.abs();
            let unrolled = la + arc + lb;
            let dz = p2.z - p1.z;
            let z1 = p1.z + dz * la / unrolled;
            let z2 = p1.z + dz * (la + arc) / unrolled;
            let end = start + sweep;
            let t1 = DVec3::new(r * start.cos(), r * start.sin(), z1);
            let t2 = DVec3::new(r * end.cos(), r * end.sin(), z2);
            let mid = start + 0.5 * sweep;
            let m = DVec3::new(r * mid.cos(), r * mid.sin(), 0.5 * (z1 + z2));
            (
                Wrap {
                    t1,
                    t2,
                    surface_length: (arc * arc + (z2 - z1) * (z2 - z1)).sqrt(),
                    gradient: None,
                },
                m,
            )
        };
        let paths = [path(0), path(1)];
        let closest3 = c.extend(0.0);
        let k = choose(
            self.quadrant,
            c.length() < r,
            self.quadrant.allows(closest3),
            |k| paths[k].1,
            |k| paths[k].0.total_length(p1, p2),
        )?;
        let w = paths[k].0;
        let half = 0.5 * length;
        if w.t1.z.abs() > half && w.t2.z.abs() > half {
            return None;
        }
        Some(w)
    }

    fn wrap_sphere(&self, p1: DVec3, p2: DVec3, radius: f64) -> Option<Wrap> {
        let (a, b) = (p1 / radius, p2 / radius);
        if a.length() <= 1.0 || b.length() <= 1.0 {
            return None;
        }
        let c = closest_to_origin(a, b);
        let inside = c.length() < 1.0;
        if !inside && (self.quadrant == Quadrant::All || self.quadrant.allows(c)) {
            return None;
        }
        // The plane of a, b and the centre; when they are collinear, any plane holding the
        // line (the one closest to the quadrant's axis, or z).
        let mut n = a.cross(b);
        if !(n.length() > 1e-12 * a.length() * b.length()) {
            let d = (b - a).normalize_or_zero();
            let pick = match self.quadrant {
                Quadrant::Half { axis, .. } => DVec3::AXES[axis],
                Quadrant::All => DVec3::Z,
            };
            n = d.cross(pick);
            if !(n.length() > 1e-9) {
                n = d.any_orthonormal_vector();
            }
        }
        let e1 = a.normalize();
        let e2 = n.normalize().cross(e1);
        let to2 = |v: DVec3| DVec2::new(v.dot(e1), v.dot(e2));
        let ways = circle_wraps(to2(a), to2(b), 1.0);
        let path = |k: usize| {
            let (start, sweep) = ways[k];
            let point = |t: f64| (e1 * t.cos() + e2 * t.sin()) * radius;
            (
                Wrap {
                    t1: point(start),
                    t2: point(start + sweep),
                    surface_length: radius * sweep.abs(),
                    gradient: None,
                },
                point(start + 0.5 * sweep),
            )
        };
        let paths = [path(0), path(1)];
        let k = choose(
            self.quadrant,
            inside,
            self.quadrant.allows(c),
            |k| paths[k].1,
            |k| paths[k].0.total_length(p1, p2),
        )?;
        Some(paths[k].0)
    }

    fn wrap_ellipsoid(&self, p1: DVec3, p2: DVec3, radii: DVec3) -> Option<Wrap> {
        ellipsoid::wrap(p1, p2, radii, self.quadrant)
    }
}
