//! Ellipsoid wrapping over the plane section of least length, with the exact gradient of the
//! wrapped length: the ellipsoid of our own muscle sets ([`super::WrapShape::EllipsoidSection`]).
//!
//! OpenSim's "hybrid" plane ([`super::ellipsoid`]) is set by a heuristic of the end points, so
//! the length of its path is not stationary in the plane, and holding the tangent points on the
//! surface (the envelope theorem) misses the plane's turn: the moment arm is then not
//! `-dL/dq`. Here the plane is the one, among the planes holding `p1` and `p2`, whose section
//! path is shortest: with `phi` the plane's angle about the chord, the wrapped length is
//! `L(p1, p2) = min_phi l(p1, p2, phi)` and `dL/dp = dl/dp` at the minimising `phi` (where
//! `dl/dphi = 0`). `l` is explicit (the section is an ellipse, mapped to a circle by the
//! ellipsoid's axes, which keep tangency; the arc length is Gauss-Legendre quadrature, 2 panels
//! of 10 points), and `dl/dp` and `dl/dphi` are its exact derivatives, carried by dual numbers.
//!
//! The minimum is found by sampling 8 planes (the length by one panel), the parabola through
//! the best and its neighbours, and secant steps on `dl/dphi = 0` (of the length by two
//! panels) to the last digits. Only a segment that pierces the ellipsoid
//! wraps; with a quadrant the planes whose arc midpoint leaves its half-space are skipped (the
//! gradient is then exact only where the minimum is not at that boundary).

use glam::DVec3;

use super::{Quadrant, Wrap, circle_wraps};

/// The arithmetic the construction needs: `f64`, and dual numbers that carry derivatives.
trait Num:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    fn c(v: f64) -> Self;
    fn v(self) -> f64;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn sin_cos(self) -> (Self, Self);
    fn atan2(self, x: Self) -> Self;
    fn acos(self) -> Self;
}

impl Num for f64 {
    fn c(v: f64) -> f64 {
        v
    }
    fn v(self) -> f64 {
        self
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    fn acos(self) -> f64 {
        self.clamp(-1.0, 1.0).acos()
    }
}

/// A number with its first derivatives with respect to `N` inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct D<const N: usize> {
    v: f64,
    d: [f64; N],
}

impl<const N: usize> D<N> {
    fn var(v: f64, k: usize) -> Self {
        let mut d = [0.0; N];
        if k < N {
            d[k] = 1.0;
        }
        D { v, d }
    }
    fn chain(self, v: f64, dv: f64) -> Self {
        let mut d = self.d;
        for x in &mut d {
            *x *= dv;
        }
        D { v, d }
    }
}

impl<const N: usize> Num for D<N> {
    fn c(v: f64) -> Self {
        D { v, d: [0.0; N] }
    }
    fn v(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, if s > 0.0 { 0.5 / s } else { 0.0 })
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    fn atan2(self, x: Self) -> Self {
        let r2 = self.v * self.v + x.v * x.v;
        let mut d = [0.0; N];
        if r2 > 0.0 {
            for (k, dk) in d.iter_mut().enumerate() {
                *dk = (x.v * self.d[k] - self.v * x.d[k]) / r2;
            }
        }
        D {
            v: self.v.atan2(x.v),
            d,
        }
    }
    fn acos(self) -> Self {
        let v = self.v.clamp(-1.0, 1.0);
        let s = (1.0 - v * v).sqrt();
        self.chain(v.acos(), if s > 0.0 { -1.0 / s } else { 0.0 })
    }
}

macro_rules! binary {
    ($tr:ident, $f:ident, $op:tt, $d:expr) => {
        impl<const N: usize> std::ops::$tr for D<N> {
            type Output = Self;
            fn $f(self, o: Self) -> Self {
                let mut d = [0.0; N];
                for (k, dk) in d.iter_mut().enumerate() {
                    *dk = $d(self.v, self.d[k], o.v, o.d[k]);
                }
                D { v: self.v $op o.v, d }
            }
        }
    };
}
/// The derivatives of a sum, a difference, a product and a quotient from the operands'
/// values and derivatives.
fn d_add(_: f64, da: f64, _: f64, db: f64) -> f64 {
    da + db
}
fn d_sub(_: f64, da: f64, _: f64, db: f64) -> f64 {
    da - db
}
fn d_mul(a: f64, da: f64, b: f64, db: f64) -> f64 {
    da * b + a * db
}
fn d_div(a: f64, da: f64, b: f64, db: f64) -> f64 {
    (da * b - a * db) / (b * b)
}
binary!(Add, add, +, d_add);
binary!(Sub, sub, -, d_sub);
binary!(Mul, mul, *, d_mul);
binary!(Div, div, /, d_div);

impl<const N: usize> std::ops::Neg for D<N> {
    type Output = Self;
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}

/// A 3-vector of numbers.
type V<T> = [T; 3];

fn sub<T: Num>(a: V<T>, b: V<T>) -> V<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add<T: Num>(a: V<T>, b: V<T>) -> V<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale<T: Num>(a: V<T>, s: T) -> V<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot<T: Num>(a: V<T>, b: V<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross<T: Num>(a: V<T>, b: V<T>) -> V<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm<T: Num>(a: V<T>) -> T {
    dot(a, a).sqrt()
}
fn unit<T: Num>(a: V<T>) -> V<T> {
    let l = norm(a);
    [a[0] / l, a[1] / l, a[2] / l]
}
fn by_axes<T: Num>(a: V<T>, r: DVec3) -> V<T> {
    [a[0] * T::c(r.x), a[1] * T::c(r.y), a[2] * T::c(r.z)]
}
fn value<T: Num>(a: V<T>) -> DVec3 {
    DVec3::new(a[0].v(), a[1].v(), a[2].v())
}
/// `p` as numbers whose partials `first..first + 3` are its coordinates' (none beyond `N`).
fn lift<const N: usize>(p: DVec3, first: usize) -> V<D<N>> {
    [
        D::var(p.x, first),
        D::var(p.y, first + 1),
        D::var(p.z, first + 2),
    ]
}
fn plain(p: DVec3) -> V<f64> {
    [p.x, p.y, p.z]
}

/// Gauss-Legendre nodes and weights on `[-1, 1]`, 10 points (positive half; symmetric).
const GL_X: [f64; 5] = [
    0.148_874_338_981_631_2,
    0.433_395_394_129_247_2,
    0.679_409_568_299_024_4,
    0.865_063_366_688_984_5,
    0.973_906_528_517_171_7,
];
const GL_W: [f64; 5] = [
    0.295_524_224_714_752_9,
    0.269_266_719_309_996_4,
    0.219_086_362_515_982,
    0.149_451_349_150_580_6,
    0.066_671_344_308_688_1,
];
/// Quadrature panels of the length whose minimum and gradient are taken.
const PANELS: usize = 2;
/// Quadrature panels of the search for the minimum (the secant steps refine it on the
/// length of [`PANELS`]).
const SEARCH_PANELS: usize = 1;

/// The wrapped path in the plane at angle `phi` about the chord: total length, tangent points,
/// arc length (all carrying their derivatives), or `None` where that plane's path leaves the
/// quadrant's half-space.
fn in_plane<T: Num>(
    p1: V<T>,
    p2: V<T>,
    phi: T,
    radii: DVec3,
    quadrant: Quadrant,
    panels: usize,
) -> Option<(T, V<T>, V<T>, T)> {
    let inv = DVec3::ONE / radii;
    let chord = sub(p2, p1);
    let d = unit(chord);
    // A reference direction across the chord: the coordinate axis least parallel to it.
    let dv = value(d).abs();
    let k = if dv.x <= dv.y && dv.x <= dv.z {
        DVec3::X
    } else if dv.y <= dv.z {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let ea = unit(cross(d, [T::c(k.x), T::c(k.y), T::c(k.z)]));
    let eb = cross(d, ea);
    let e = add(scale(ea, phi.cos()), scale(eb, phi.sin()));
    let n = cross(d, e);
    // The plane n.x = n.p1 in the unit-sphere coordinates y = x / a: n'.y + dd = 0.
    let mapped = by_axes(n, radii);
    let len = norm(mapped);
    let n1 = scale(mapped, T::c(1.0) / len);
    let dd = -dot(n, p1) / len;
    let rho2 = T::c(1.0) - dd * dd;
    if !(rho2.v() > 0.0) {
        return None;
    }
    let rho = rho2.sqrt();
    let centre = scale(n1, -dd);
    let e1 = unit(by_axes(e, inv));
    let e2 = cross(n1, e1);
    let to2 = |p: V<T>| {
        let v = sub(by_axes(p, inv), centre);
        (dot(v, e1) / rho, dot(v, e2) / rho)
    };
    let (q1, q2) = (to2(p1), to2(p2));
    let outside = |q: (T, T)| q.0.v() * q.0.v() + q.1.v() * q.1.v() > 1.0;
    if !(outside(q1) && outside(q2)) {
        return None;
    }
    // The way round on the side of e (circle x axis) from the chord q1 q2.
    let ways = circle_wraps(
        glam::DVec2::new(q1.0.v(), q1.1.v()),
        glam::DVec2::new(q2.0.v(), q2.1.v()),
        1.0,
    );
    let (cx, cy) = (q2.0.v() - q1.0.v(), q2.1.v() - q1.1.v());
    let side = |x: f64, y: f64| cx * (y - q1.1.v()) - cy * (x - q1.0.v());
    let want = -cy; // side(q1 + (1, 0))
    let mid = |(s, w): (f64, f64)| (s + 0.5 * w).sin_cos();
    let pick = ways.iter().position(|&w| {
        let (sn, cs) = mid(w);
        side(cs, sn) * want > 0.0
    })?;
    // The angles as functions of the inputs: the tangent angles of circle_wraps.
    let r1 = (q1.0 * q1.0 + q1.1 * q1.1).sqrt();
    let r2 = (q2.0 * q2.0 + q2.1 * q2.1).sqrt();
    let (th1, th2) = (q1.1.atan2(q1.0), q2.1.atan2(q2.0));
    let (al1, al2) = ((T::c(1.0) / r1).acos(), (T::c(1.0) / r2).acos());
    let (start0, sweep0) = ways[pick];
    let (start, end) = if pick == 0 {
        (th1 + al1, th2 - al2)
    } else {
        (th1 - al1, th2 + al2)
    };
    // The same angles as circle_wraps, shifted by whole turns to its start and sweep.
    let start = start + T::c(start0 - start.v());
    let end = end + T::c(start0 + sweep0 - end.v());
    let point = |t: T| {
        let y = add(
            centre,
            scale(add(scale(e1, t.cos()), scale(e2, t.sin())), rho),
        );
        by_axes(y, radii)
    };
    let (t1, t2) = (point(start), point(end));
    if let Quadrant::Half { axis, sign } = quadrant {
        let m = value(point((start + end) * T::c(0.5)));
        if !(f64::from(sign) * m[axis] >= 0.0) {
            return None;
        }
    }
    // Arc length: |d point / dt| = rho |A (-e1 sin t + e2 cos t)|.
    let u1 = by_axes(scale(e1, rho), radii);
    let u2 = by_axes(scale(e2, rho), radii);
    let (ca, cb, cc) = (dot(u1, u1), dot(u1, u2), dot(u2, u2));
    let h = (end - start) / T::c(panels as f64);
    let mut arc = T::c(0.0);
    for panel in 0..panels {
        let centre_t = start + h * T::c(panel as f64 + 0.5);
        for (x, w) in GL_X.iter().zip(GL_W) {
            for s in [-1.0, 1.0] {
                let t = centre_t + h * T::c(0.5 * s * x);
                let (sn, cs) = t.sin_cos();
                let speed = (ca * sn * sn - T::c(2.0) * cb * sn * cs + cc * cs * cs).sqrt();
                arc = arc + speed * T::c(0.5 * w);
            }
        }
    }
    arc = arc * h;
    if arc.v() < 0.0 {
        arc = -arc;
    }
    let total = norm(sub(t1, p1)) + arc + norm(sub(p2, t2));
    Some((total, t1, t2, arc))
}

/// Wraps `p1`-`p2` (surface frame) over the ellipsoid of semi-axes `radii` in the plane
/// section of least length; the [`Wrap::gradient`] is the exact gradient of the wrapped
/// length.
pub(super) fn wrap(p1: DVec3, p2: DVec3, radii: DVec3, quadrant: Quadrant) -> Option<Wrap> {
    let level = |p: DVec3| (p / radii).length_squared() - 1.0;
    if !(level(p1) > 0.0 && level(p2) > 0.0) {
        return None;
    }
    // Only a segment that pierces the ellipsoid wraps (with `All`; a quadrant may force it).
    let (a, b) = (p1 / radii, p2 / radii);
    let c = super::closest_to_origin(a, b);
    let inside = c.length() < 1.0;
    if !inside && (quadrant == Quadrant::All || quadrant.allows(c * radii)) {
        return None;
    }
    if !((p2 - p1).length() > 0.0) {
        return None;
    }
    let f = |phi: f64| {
        in_plane(plain(p1), plain(p2), phi, radii, quadrant, SEARCH_PANELS)
            .map_or(f64::INFINITY, |r| r.0)
    };
    const SAMPLES: usize = 8;
    let step = std::f64::consts::TAU / SAMPLES as f64;
    let mut samples = [f64::INFINITY; SAMPLES];
    let mut best = 0;
    for k in 0..SAMPLES {
        samples[k] = f(k as f64 * step);
        if samples[k] < samples[best] {
            best = k;
        }
    }
    if !samples[best].is_finite() {
        return None;
    }
    // The parabola through the best sample and its neighbours starts the secant steps.
    let (lm, l0, lp) = (
        samples[(best + SAMPLES - 1) % SAMPLES],
        samples[best],
        samples[(best + 1) % SAMPLES],
    );
    let centre = best as f64 * step;
    let (lo, hi) = (centre - step, centre + step);
    let curvature = lm - 2.0 * l0 + lp;
    let mut phi = if curvature > 0.0 && curvature.is_finite() {
        centre + 0.5 * step * (lm - lp) / curvature
    } else {
        centre
    };
    // Secant steps on dl/dphi = 0 (the length of PANELS), kept within the bracket.
    let slope = |phi: f64| {
        in_plane(
            lift::<1>(p1, 1),
            lift::<1>(p2, 1),
            D::var(phi, 0),
            radii,
            quadrant,
            PANELS,
        )
        .map(|r| r.0.d[0])
    };
    let mut a0 = phi + 1e-3 * step;
    let (mut s0, mut s1) = (slope(a0), slope(phi));
    for _ in 0..8 {
        let (Some(sa), Some(sb)) = (s0, s1) else {
            break;
        };
        if sb == sa {
            break;
        }
        let next = phi - sb * (phi - a0) / (sb - sa);
        if !(next > lo && next < hi) {
            break;
        }
        let done = (next - phi).abs() < 1e-10;
        (a0, s0) = (phi, s1);
        phi = next;
        if done {
            break;
        }
        s1 = slope(phi);
    }
    let (total, t1, t2, arc) = in_plane(
        lift::<6>(p1, 0),
        lift::<6>(p2, 3),
        D::c(phi),
        radii,
        quadrant,
        PANELS,
    )?;
    let grad = |first: usize| DVec3::new(total.d[first], total.d[first + 1], total.d[first + 2]);
    Some(Wrap {
        t1: value(t1),
        t2: value(t2),
        surface_length: arc.v,
        gradient: Some([grad(0), grad(3)]),
    })
}
