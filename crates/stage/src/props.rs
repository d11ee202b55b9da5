//! OBJ props: meshes that are drawn and that the posture solver avoids, and the props the
//! project ships in `assets/props/` (made here from boxes, cylinders and tori).
//!
//! # In a scene file
//!
//! An obstacle of shape `obj` names an OBJ file, placed by a position (m), a rotation
//! (degrees about X, then Y, then Z of the world: `R = Rz Ry Rx`) and a uniform scale
//! (file units to metres; the shipped props are in metres):
//!
//! ```json
//! "obstacles": [ { "shape": "obj", "path": "../props/car_seat.obj",
//!                  "position": [-0.25, 0, 0], "rotation_deg": [0, 0, 0], "scale": 1 } ]
//! ```
//!
//! A relative path is taken relative to the scene file's folder. On reading, every object
//! (`o`/`g`) of the file becomes one triangle-mesh obstacle
//! ([`optim::geometry::Obstacle::Mesh`]; the signed distance of a mesh is right for a closed
//! mesh, so each object should be closed), which every face avoids and the app draws; the
//! scene writes the object back as its path ([`crate::scene::SceneObject`]).
//! A missing or unreadable file is an error naming the file.

use std::fmt::Write as _;
use std::path::Path;

use glam::{DMat3, DVec3, Vec3};
use optim::geometry::{Obstacle, TriMesh};
use serde::{Deserialize, Serialize};

use crate::error::StageError;
use crate::obj::{load_obj_objects, resolve_path};

/// An OBJ prop placed in the world (the `"shape": "obj"` obstacle of a scene).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjProp {
    /// The OBJ file.
    pub path: String,
    /// Where the file's origin goes (world, m).
    #[serde(default)]
    pub position: [f64; 3],
    /// Rotation about the world's X, then Y, then Z (degrees).
    #[serde(default)]
    pub rotation_deg: [f64; 3],
    /// File units to metres.
    #[serde(default = "one")]
    pub scale: f64,
}

fn one() -> f64 {
    1.0
}

impl ObjProp {
    /// A prop at `position`, turned by `yaw_deg` about the vertical, in metres.
    pub fn at(path: &str, position: [f64; 3], yaw_deg: f64) -> ObjProp {
        ObjProp {
            path: path.to_owned(),
            position,
            rotation_deg: [0.0, 0.0, yaw_deg],
            scale: 1.0,
        }
    }

    /// The rotation from the file's axes to the world.
    pub fn rotation(&self) -> DMat3 {
        let [x, y, z] = self.rotation_deg.map(f64::to_radians);
        DMat3::from_rotation_z(z) * DMat3::from_rotation_y(y) * DMat3::from_rotation_x(x)
    }

    /// Reads the file (relative paths also against `base`, the scene file's folder) and
    /// returns one mesh obstacle per object, placed in the world.
    ///
    /// Errors: [`StageError::Obj`] for a file that cannot be read, and
    /// [`StageError::InvalidScene`] for a non-finite placement or a scale that is not
    /// positive.
    pub fn load(&self, base: Option<&Path>) -> Result<Vec<Obstacle>, StageError> {
        let finite = self
            .position
            .iter()
            .chain(&self.rotation_deg)
            .all(|v| v.is_finite());
        if !(finite && self.scale.is_finite() && self.scale > 0.0) {
            return Err(StageError::InvalidScene(format!(
                "obj prop {}: position and rotation must be finite and the scale positive",
                self.path
            )));
        }
        let path = resolve_path(Path::new(&self.path), base);
        let r = self.rotation();
        let t = DVec3::from(self.position);
        let mut out = Vec::new();
        for o in load_obj_objects(&path)? {
            let vertices = o
                .positions
                .iter()
                .map(|p| r * (p.as_dvec3() * self.scale) + t)
                .collect();
            let mesh = TriMesh::new(vertices, o.triangles).ok_or_else(|| StageError::Obj {
                path: path.clone(),
                reason: format!("object {:?} is not a valid mesh", o.name),
            })?;
            out.push(Obstacle::Mesh(mesh));
        }
        Ok(out)
    }
}

/// A closed triangle mesh being built from primitives (metres, counter-clockwise outward).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PrimitiveMesh {
    /// Vertices.
    pub vertices: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
}

impl PrimitiveMesh {
    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.triangles.push([a, b, c]);
        self.triangles.push([a, c, d]);
    }

    /// A box: centre, full size along its own axes, and its rotation (columns: its axes in
    /// the prop's frame).
    pub fn cuboid(center: Vec3, size: Vec3, rotation: glam::Mat3) -> PrimitiveMesh {
        let h = 0.5 * size;
        let mut m = PrimitiveMesh::default();
        for k in 0..8 {
            let s = Vec3::new(
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
            );
            m.vertices.push(center + rotation * (s * h));
        }
        // Faces seen from outside, counter-clockwise.
        m.quad(0, 2, 3, 1); // -z
        m.quad(4, 5, 7, 6); // +z
        m.quad(0, 1, 5, 4); // -y
        m.quad(2, 6, 7, 3); // +y
        m.quad(0, 4, 6, 2); // -x
        m.quad(1, 3, 7, 5); // +x
        m
    }

    /// A closed cylinder from `a` to `b` (caps included), `segments` around.
    pub fn cylinder(a: Vec3, b: Vec3, radius: f32, segments: u32) -> PrimitiveMesh {
        let n = segments.max(3);
        let axis = (b - a).normalize_or(Vec3::Z);
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let mut m = PrimitiveMesh::default();
        for end in [a, b] {
            for k in 0..n {
                let t = std::f32::consts::TAU * k as f32 / n as f32;
                m.vertices.push(end + radius * (t.cos() * u + t.sin() * v));
            }
        }
        m.vertices.push(a);
        m.vertices.push(b);
        let (ca, cb) = (2 * n, 2 * n + 1);
        for k in 0..n {
            let k1 = (k + 1) % n;
            m.quad(k, k1, n + k1, n + k);
            m.triangles.push([ca, k1, k]);
            m.triangles.push([cb, n + k, n + k1]);
        }
        m
    }

    /// A torus around `axis` through `center`: ring radius `major`, tube radius `minor`.
    pub fn torus(
        center: Vec3,
        axis: Vec3,
        major: f32,
        minor: f32,
        ring: u32,
        tube: u32,
    ) -> PrimitiveMesh {
        let (n, k) = (ring.max(3), tube.max(3));
        let axis = axis.normalize_or(Vec3::Z);
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let mut m = PrimitiveMesh::default();
        for i in 0..n {
            let a = std::f32::consts::TAU * i as f32 / n as f32;
            let radial = a.cos() * u + a.sin() * v;
            for j in 0..k {
                let b = std::f32::consts::TAU * j as f32 / k as f32;
                m.vertices
                    .push(center + radial * (major + minor * b.cos()) + axis * (minor * b.sin()));
            }
        }
        for i in 0..n {
            let i1 = (i + 1) % n;
            for j in 0..k {
                let j1 = (j + 1) % k;
                m.quad(i * k + j, i1 * k + j, i1 * k + j1, i * k + j1);
            }
        }
        m
    }
}

/// A prop: named closed parts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PropModel {
    /// (part name, closed mesh).
    pub parts: Vec<(String, PrimitiveMesh)>,
}

impl PropModel {
    fn add(&mut self, name: &str, mesh: PrimitiveMesh) {
        self.parts.push((name.to_owned(), mesh));
    }

    /// The prop as OBJ text: one `o` object per part, coordinates in metres (mm precision).
    pub fn to_obj(&self, title: &str) -> String {
        let mut s = format!(
            "# {title}\n# Made by mannequin's prop generator (cargo run -p stage --example make_props).\n# Units: metres. Axes: +Z up, +X forward.\n"
        );
        let mut base = 1u32;
        for (name, m) in &self.parts {
            let _ = writeln!(s, "o {name}");
            for p in &m.vertices {
                let _ = writeln!(s, "v {:.4} {:.4} {:.4}", p.x, p.y, p.z);
            }
            for t in &m.triangles {
                let _ = writeln!(s, "f {} {} {}", t[0] + base, t[1] + base, t[2] + base);
            }
            base += m.vertices.len() as u32;
        }
        s
    }
}

fn rot_y(deg: f32) -> glam::Mat3 {
    glam::Mat3::from_rotation_y(deg.to_radians())
}

/// A car seat facing +X, origin on the floor below the cushion's centre. Dimensions of a
/// typical passenger-car front seat (SAE J1100 package dimensions; seat cushion about
/// 0.50 m wide and 0.50 m long, cushion top about 0.30 m above the floor, a cushion angle of
/// about 12 degrees, a backrest about 0.60 m high reclined 25 degrees from vertical, and a
/// head restraint).
pub fn car_seat() -> PropModel {
    let mut p = PropModel::default();
    p.add(
        "seat_base",
        PrimitiveMesh::cuboid(
            Vec3::new(0.0, 0.0, 0.11),
            Vec3::new(0.44, 0.42, 0.22),
            glam::Mat3::IDENTITY,
        ),
    );
    p.add(
        "seat_cushion",
        PrimitiveMesh::cuboid(
            Vec3::new(0.0, 0.0, 0.27),
            Vec3::new(0.50, 0.50, 0.10),
            rot_y(-12.0),
        ),
    );
    let back = rot_y(-25.0);
    let bottom = Vec3::new(-0.24, 0.0, 0.25);
    p.add(
        "seat_backrest",
        PrimitiveMesh::cuboid(
            bottom + back * Vec3::new(-0.05, 0.0, 0.30),
            Vec3::new(0.10, 0.50, 0.60),
            back,
        ),
    );
    p.add(
        "seat_head_restraint",
        PrimitiveMesh::cuboid(
            bottom + back * Vec3::new(-0.04, 0.0, 0.71),
            Vec3::new(0.08, 0.26, 0.18),
            back,
        ),
    );
    p
}

/// A steering wheel, origin at the hub centre, the wheel facing the driver at -X and its
/// top tilted 25 degrees towards the driver. Rim diameter 0.38 m (passenger cars use about
/// 0.36 to 0.39 m) and grip diameter 32 mm, three spokes, a hub and a column.
pub fn steering_wheel() -> PropModel {
    let tilt = rot_y(-25.0);
    let axis = tilt * Vec3::X;
    let (rim, grip) = (0.19f32, 0.016f32);
    let mut p = PropModel::default();
    p.add(
        "wheel_rim",
        PrimitiveMesh::torus(Vec3::ZERO, axis, rim, grip, 48, 12),
    );
    p.add(
        "wheel_hub",
        PrimitiveMesh::cylinder(-axis * 0.03, axis * 0.03, 0.06, 24),
    );
    for (name, dir) in [
        ("wheel_spoke_left", Vec3::Y),
        ("wheel_spoke_right", -Vec3::Y),
        ("wheel_spoke_bottom", -Vec3::Z),
    ] {
        let d = tilt * dir;
        p.add(
            name,
            PrimitiveMesh::cylinder(d * 0.05, d * (rim - 0.005), 0.012, 12),
        );
    }
    p.add(
        "wheel_column",
        PrimitiveMesh::cylinder(axis * 0.03, axis * 0.35, 0.03, 16),
    );
    p
}

/// A desktop joystick, origin at the bottom centre of its base: a 0.16 m square base, a
/// 25 mm stick and a grip of 36 mm diameter (power grips are comfortable at 30 to 40 mm),
/// top of the grip 0.26 m above the base's bottom.
pub fn joystick() -> PropModel {
    let mut p = PropModel::default();
    p.add(
        "joystick_base",
        PrimitiveMesh::cuboid(
            Vec3::new(0.0, 0.0, 0.03),
            Vec3::new(0.16, 0.16, 0.06),
            glam::Mat3::IDENTITY,
        ),
    );
    p.add(
        "joystick_boot",
        PrimitiveMesh::cylinder(
            Vec3::new(0.0, 0.0, 0.055),
            Vec3::new(0.0, 0.0, 0.09),
            0.04,
            24,
        ),
    );
    p.add(
        "joystick_stick",
        PrimitiveMesh::cylinder(
            Vec3::new(0.0, 0.0, 0.085),
            Vec3::new(0.0, 0.0, 0.13),
            0.0125,
            16,
        ),
    );
    p.add(
        "joystick_grip",
        PrimitiveMesh::cylinder(
            Vec3::new(0.0, 0.0, 0.125),
            Vec3::new(0.0, 0.0, 0.245),
            0.018,
            20,
        ),
    );
    p.add(
        "joystick_cap",
        PrimitiveMesh::cylinder(
            Vec3::new(0.0, 0.0, 0.24),
            Vec3::new(0.0, 0.0, 0.26),
            0.021,
            20,
        ),
    );
    p
}

/// A bookcase shelf, origin on the floor at its centre, open side to +X: 0.80 m wide,
/// 0.28 m deep, 2.02 m high (the size of a common flat-pack bookcase), 18 mm boards (the
/// usual particle-board thickness), five shelf boards and a thin back panel.
pub fn shelf() -> PropModel {
    let (w, d, h, t) = (0.80f32, 0.28f32, 2.02f32, 0.018f32);
    let id = glam::Mat3::IDENTITY;
    let mut p = PropModel::default();
    for (name, y) in [
        ("shelf_side_left", 0.5 * (w - t)),
        ("shelf_side_right", -0.5 * (w - t)),
    ] {
        p.add(
            name,
            PrimitiveMesh::cuboid(Vec3::new(0.0, y, 0.5 * h), Vec3::new(d, t, h), id),
        );
    }
    for (k, z) in [0.06f32, 0.42, 0.78, 1.14, 1.50, h - 0.5 * t]
        .into_iter()
        .enumerate()
    {
        p.add(
            &format!("shelf_board_{}", k + 1),
            PrimitiveMesh::cuboid(Vec3::new(0.0, 0.0, z), Vec3::new(d, w - 2.0 * t, t), id),
        );
    }
    p.add(
        "shelf_back",
        PrimitiveMesh::cuboid(
            Vec3::new(-0.5 * d + 0.0025, 0.0, 0.5 * h),
            Vec3::new(0.005, w - 2.0 * t, h),
            id,
        ),
    );
    p
}

/// The shipped props: file name (in `assets/props/`), title and model.
pub fn shipped_props() -> Vec<(&'static str, &'static str, PropModel)> {
    vec![
        (
            "car_seat.obj",
            "Car seat (front passenger-car seat)",
            car_seat(),
        ),
        (
            "steering_wheel.obj",
            "Steering wheel with column",
            steering_wheel(),
        ),
        ("joystick.obj", "Desktop joystick", joystick()),
        ("shelf.obj", "Bookcase shelf", shelf()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::path::PathBuf;

    fn props_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/props")
    }

    #[test]
    fn shipped_files_are_what_the_generator_makes() {
        for (file, title, model) in shipped_props() {
            let text = std::fs::read_to_string(props_dir().join(file)).unwrap();
            assert_eq!(
                text,
                model.to_obj(title),
                "{file}: run the make_props example"
            );
        }
    }

    /// Each object is closed: every edge is shared by exactly two triangles, in opposite
    /// directions (consistent outward winding), and the enclosed volume is positive.
    #[test]
    fn every_shipped_prop_loads_as_closed_meshes_with_sane_bounds() {
        // (file, expected extent along X, Y, Z in metres, tolerance)
        let expected = [
            ("car_seat.obj", [0.95, 0.50, 1.05], 0.15),
            ("steering_wheel.obj", [0.50, 0.41, 0.39], 0.08),
            ("joystick.obj", [0.16, 0.16, 0.26], 0.02),
            ("shelf.obj", [0.28, 0.80, 2.02], 0.01),
        ];
        for (file, ext, tol) in expected {
            let path = props_dir().join(file);
            let objects = load_obj_objects(&path).unwrap();
            assert!(objects.len() >= 3, "{file}");
            let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
            for o in &objects {
                let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
                let mut volume = 0.0f64;
                for t in &o.triangles {
                    for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                        *edges.entry((a.min(b), a.max(b))).or_default() +=
                            if a < b { 1 } else { -1 };
                    }
                    let [a, b, c] = t.map(|i| o.positions[i as usize].as_dvec3());
                    volume += a.dot(b.cross(c)) / 6.0;
                }
                let mut uses: HashMap<(u32, u32), usize> = HashMap::new();
                for t in &o.triangles {
                    for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                        *uses.entry((a.min(b), a.max(b))).or_default() += 1;
                    }
                }
                assert!(
                    uses.values().all(|&n| n == 2),
                    "{file}/{}: open edge",
                    o.name
                );
                assert!(
                    edges.values().all(|&s| s == 0),
                    "{file}/{}: winding",
                    o.name
                );
                assert!(volume > 0.0, "{file}/{}: volume {volume}", o.name);
                for p in &o.positions {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
            }
            let size = hi - lo;
            for k in 0..3 {
                assert!(
                    (size[k] - ext[k]).abs() < tol,
                    "{file}: extent {k} is {} m, expected {} m",
                    size[k],
                    ext[k]
                );
            }
        }
    }

    #[test]
    fn obj_obstacles_expand_to_placed_meshes_and_bad_paths_are_errors() {
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/x.json");
        let read = |text: &str| crate::scene::Scene::from_json(text, Some(&scene));
        let s = read(
            r#"{"obstacles": [{"shape": "sphere", "center": [0, 0, 3], "radius": 0.1},
                {"shape": "obj", "path": "../props/joystick.obj", "position": [1, 2, 0.7],
                 "rotation_deg": [0, 0, 90]}]}"#,
        )
        .unwrap();
        let list = s.obstacles();
        assert_eq!(list.len(), 1 + 5);
        let Obstacle::Mesh(base) = &list[1] else {
            panic!("not a mesh")
        };
        assert!((base.bounds.0.z - 0.7).abs() < 1e-6 && (base.bounds.1.z - 0.76).abs() < 1e-4);
        assert!((base.bounds.0.x - 0.92).abs() < 1e-4 && (base.bounds.1.y - 2.08).abs() < 1e-4);
        let e = read(r#"{"obstacles": [{"shape": "obj", "path": "nowhere/none.obj"}]}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("none.obj"), "{e}");
        assert!(
            read(
                r#"{"obstacles": [{"shape": "obj", "path": "../props/joystick.obj", "scal": 2}]}"#
            )
            .is_err()
        );
        assert!(
            read(
                r#"{"obstacles": [{"shape": "obj", "path": "../props/joystick.obj", "scale": -1}]}"#
            )
            .is_err()
        );
    }
}
