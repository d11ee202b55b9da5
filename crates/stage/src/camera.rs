//! The orbit camera (Blender-like): it looks at a target point from a distance, turned by a
//! yaw about the world's +Z (up) axis and a pitch above the horizon.
//!
//! World conventions are the skeleton's: +Z up, +X forward (the avatar's front), +Y to the
//! avatar's left. Projection is right-handed with depth in [0, 1] (wgpu's convention).

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

/// A ray in the world frame: `origin + t * direction`, `direction` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start of the ray (the camera's eye), m.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

impl Ray {
    /// The point at parameter `t` (m along the ray).
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.direction * t
    }

    /// Nearest intersection parameter with a sphere, if the ray hits it in front of its origin.
    pub fn hit_sphere(&self, center: Vec3, radius: f32) -> Option<f32> {
        let oc = self.origin - center;
        let b = oc.dot(self.direction);
        let c = oc.length_squared() - radius * radius;
        let disc = b * b - c;
        if disc < 0.0 {
            return None;
        }
        let s = disc.sqrt();
        let t0 = -b - s;
        let t1 = -b + s;
        if t0 >= 0.0 {
            Some(t0)
        } else if t1 >= 0.0 {
            Some(t1)
        } else {
            None
        }
    }

    /// Intersection parameter with the plane through `point` with normal `normal`, if the ray is
    /// not parallel to it and meets it in front of its origin.
    pub fn hit_plane(&self, point: Vec3, normal: Vec3) -> Option<f32> {
        let denom = self.direction.dot(normal);
        if denom.abs() < 1e-6 {
            return None;
        }
        let t = (point - self.origin).dot(normal) / denom;
        (t >= 0.0).then_some(t)
    }
}

/// An orbit camera. Angles in radians, distances in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitCamera {
    /// The point looked at (world, m).
    pub target: [f32; 3],
    /// Distance from the eye to the target (m), > 0.
    pub distance_m: f32,
    /// Direction of the eye seen from the target, turned about +Z from +X (degrees):
    /// 0 looks at the avatar's front, 90 at its left side.
    pub yaw_deg: f32,
    /// Elevation of the eye above the target's horizontal plane (degrees), -89..89.
    pub pitch_deg: f32,
    /// Vertical field of view (degrees), 5..120.
    #[serde(default = "default_fov_deg")]
    pub fov_deg: f32,
}

fn default_fov_deg() -> f32 {
    35.0
}

/// Near clipping plane (m).
const NEAR_M: f32 = 0.02;
/// Far clipping plane (m).
const FAR_M: f32 = 100.0;
/// Pitch limit (degrees): the camera never looks straight down or up, so "up" stays defined.
const PITCH_LIMIT_DEG: f32 = 89.0;

impl Default for OrbitCamera {
    /// A view of a standing adult from the front right, slightly from above.
    fn default() -> Self {
        OrbitCamera {
            target: [0.15, 0.0, 0.9],
            distance_m: 4.2,
            yaw_deg: -72.0,
            pitch_deg: 14.0,
            fov_deg: default_fov_deg(),
        }
    }
}

impl OrbitCamera {
    /// The target as a vector.
    pub fn target(&self) -> Vec3 {
        Vec3::from(self.target)
    }

    /// Checks every field is finite and within range; returns a description of the first
    /// problem.
    pub fn validate(&self) -> Result<(), String> {
        if !self.target.iter().all(|v| v.is_finite()) {
            return Err("camera target must be finite".into());
        }
        if !(self.distance_m.is_finite() && self.distance_m > 0.0) {
            return Err(format!(
                "camera distance_m must be positive, got {}",
                self.distance_m
            ));
        }
        if !self.yaw_deg.is_finite() {
            return Err("camera yaw_deg must be finite".into());
        }
        if !(self.pitch_deg.is_finite() && self.pitch_deg.abs() <= PITCH_LIMIT_DEG) {
            return Err(format!(
                "camera pitch_deg must be within -89..89, got {}",
                self.pitch_deg
            ));
        }
        if !(self.fov_deg.is_finite() && (5.0..=120.0).contains(&self.fov_deg)) {
            return Err(format!(
                "camera fov_deg must be within 5..120, got {}",
                self.fov_deg
            ));
        }
        Ok(())
    }

    /// Unit vector from the target to the eye.
    pub fn back(&self) -> Vec3 {
        let (sy, cy) = self.yaw_deg.to_radians().sin_cos();
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        Vec3::new(cp * cy, cp * sy, sp)
    }

    /// The eye position (world, m).
    pub fn eye(&self) -> Vec3 {
        self.target() + self.back() * self.distance_m
    }

    /// Unit viewing direction (from the eye towards the target).
    pub fn forward(&self) -> Vec3 {
        -self.back()
    }

    /// Unit vector to the right on screen.
    pub fn right(&self) -> Vec3 {
        self.forward().cross(Vec3::Z).normalize_or(Vec3::Y)
    }

    /// Unit vector up on screen.
    pub fn up(&self) -> Vec3 {
        self.right().cross(self.forward())
    }

    /// World-to-view matrix.
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target(), Vec3::Z)
    }

    /// View-to-clip matrix for an image of the given width / height.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        glam::camera::rh::proj::directx::perspective(
            self.fov_deg.to_radians(),
            aspect,
            NEAR_M,
            FAR_M,
        )
    }

    /// World-to-clip matrix.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }

    /// The ray through a point of the image given in normalized device coordinates
    /// (`ndc_x`, `ndc_y` in -1..1, +Y up).
    pub fn ray(&self, ndc_x: f32, ndc_y: f32, aspect: f32) -> Ray {
        let inv = self.view_projection(aspect).inverse();
        let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        let eye = self.eye();
        let direction = (far - near).normalize_or(self.forward());
        Ray {
            origin: eye,
            direction,
        }
    }

    /// Projects a world point to normalized device coordinates (x, y in -1..1 inside the image,
    /// +Y up) and view depth; `None` behind the eye.
    pub fn project(&self, point: Vec3, aspect: f32) -> Option<(f32, f32)> {
        let clip = self.view_projection(aspect) * point.extend(1.0);
        if clip.w <= NEAR_M * 0.5 {
            return None;
        }
        Some((clip.x / clip.w, clip.y / clip.w))
    }

    /// Turns the camera about the target: `dyaw`, `dpitch` in degrees.
    pub fn orbit(&mut self, dyaw_deg: f32, dpitch_deg: f32) {
        self.yaw_deg = (self.yaw_deg + dyaw_deg).rem_euclid(360.0);
        self.pitch_deg = (self.pitch_deg + dpitch_deg).clamp(-PITCH_LIMIT_DEG, PITCH_LIMIT_DEG);
    }

    /// Moves the target (and the eye with it) in the image plane by fractions of the visible
    /// height: `dx` to the right, `dy` up.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let visible_h = 2.0 * self.distance_m * (self.fov_deg.to_radians() * 0.5).tan();
        let t = self.target() + (self.right() * dx + self.up() * dy) * visible_h;
        self.target = t.to_array();
    }

    /// Moves the eye towards the target (`factor` < 1) or away from it (> 1).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m * factor).clamp(0.1, 50.0);
        }
    }

    /// Aims at the centre of a bounding sphere and moves back until the sphere fills the view
    /// (keeps the viewing direction).
    pub fn frame(&mut self, center: Vec3, radius: f32, aspect: f32) {
        if !(center.is_finite() && radius.is_finite() && radius > 0.0) {
            return;
        }
        let half_v = (self.fov_deg.to_radians() * 0.5).max(1e-3);
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let half_h = (half_v.tan() * aspect).atan();
        let half = half_v.min(half_h);
        self.target = center.to_array();
        self.distance_m = (radius * 1.15 / half.sin()).clamp(0.1, 50.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eye_is_at_distance_and_looks_at_target() {
        let c = OrbitCamera::default();
        assert!((c.eye() - c.target()).length() - c.distance_m < 1e-5);
        let (x, y) = c.project(c.target(), 1.5).unwrap();
        assert!(x.abs() < 1e-5 && y.abs() < 1e-5);
    }

    #[test]
    fn ray_through_centre_hits_target() {
        let c = OrbitCamera::default();
        let r = c.ray(0.0, 0.0, 1.3);
        let t = (c.target() - r.origin).dot(r.direction);
        assert!((r.at(t) - c.target()).length() < 1e-4);
    }

    #[test]
    fn ray_and_projection_agree() {
        let c = OrbitCamera::default();
        let p = Vec3::new(0.3, -0.2, 1.4);
        let (x, y) = c.project(p, 1.6).unwrap();
        let r = c.ray(x, y, 1.6);
        let t = (p - r.origin).dot(r.direction);
        assert!((r.at(t) - p).length() < 1e-3);
    }

    #[test]
    fn screen_axes_are_orthonormal_and_up_points_up() {
        let c = OrbitCamera::default();
        assert!(c.right().dot(c.up()).abs() < 1e-5);
        assert!(c.right().dot(c.forward()).abs() < 1e-5);
        assert!(c.up().z > 0.0);
        // A point above the target projects above the centre.
        let (_, y) = c.project(c.target() + Vec3::Z * 0.2, 1.0).unwrap();
        assert!(y > 0.0);
    }

    #[test]
    fn sphere_and_plane_hits() {
        let r = Ray {
            origin: Vec3::ZERO,
            direction: Vec3::X,
        };
        assert_eq!(r.hit_sphere(Vec3::new(2.0, 0.0, 0.0), 0.5), Some(1.5));
        assert_eq!(r.hit_sphere(Vec3::new(2.0, 1.0, 0.0), 0.5), None);
        assert_eq!(r.hit_sphere(Vec3::new(-2.0, 0.0, 0.0), 0.5), None);
        assert_eq!(r.hit_plane(Vec3::new(3.0, 5.0, 1.0), Vec3::X), Some(3.0));
        assert_eq!(r.hit_plane(Vec3::new(3.0, 5.0, 1.0), Vec3::Y), None);
    }

    #[test]
    fn pitch_is_clamped_and_zoom_stays_positive() {
        let mut c = OrbitCamera::default();
        c.orbit(10.0, 500.0);
        assert!(c.pitch_deg <= 89.0);
        c.zoom(0.0);
        c.zoom(f32::NAN);
        assert!(c.distance_m > 0.0);
        c.zoom(1e-9);
        assert!(c.distance_m >= 0.1);
    }

    #[test]
    fn framing_fits_the_sphere() {
        let mut c = OrbitCamera::default();
        c.frame(Vec3::new(1.0, 2.0, 0.9), 1.0, 1.0);
        assert_eq!(c.target(), Vec3::new(1.0, 2.0, 0.9));
        // Points on the sphere's silhouette project inside the image.
        for p in [c.right(), -c.right(), c.up(), -c.up()] {
            let (x, y) = c.project(c.target() + p, 1.0).unwrap();
            assert!(x.abs() < 1.0 && y.abs() < 1.0, "{x} {y}");
        }
    }

    #[test]
    fn validation_rejects_bad_values() {
        let mut c = OrbitCamera::default();
        assert!(c.validate().is_ok());
        c.distance_m = -1.0;
        assert!(c.validate().is_err());
        c = OrbitCamera {
            pitch_deg: 95.0,
            ..OrbitCamera::default()
        };
        assert!(c.validate().is_err());
    }
}
