//! Scene extraction: the posed [`Session`] turned into plain lists of triangles, lines, colours
//! and handles that the renderer draws (MuJoCo's split of `mjv` scene from `mjr` rendering).
//! Pure: no GPU, no window; unit-tested on its own.

use bytemuck::{Pod, Zeroable};
use glam::{Mat3, Vec3};
use optim::geometry::Obstacle;

use stage::session::{Session, bounding_sphere};

/// A lit triangle vertex: position (world, m), unit normal, sRGB colour with alpha.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MeshVertex {
    /// Position (world, m).
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// sRGB colour and alpha.
    pub color: [u8; 4],
}

/// A line vertex: position (world, m) and sRGB colour with alpha.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// Position (world, m).
    pub position: [f32; 3],
    /// sRGB colour and alpha.
    pub color: [u8; 4],
}

/// An indexed triangle list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriangleBatch {
    /// Vertices.
    pub vertices: Vec<MeshVertex>,
    /// Three indices per triangle, counter-clockwise seen from the front.
    pub indices: Vec<u32>,
}

impl TriangleBatch {
    /// Removes everything, keeping the allocations.
    pub fn clear(&mut self) {
        self.vertices.clear();
        self.indices.clear();
    }

    fn base(&self) -> u32 {
        self.vertices.len() as u32
    }

    fn push_vertex(&mut self, p: Vec3, n: Vec3, color: [u8; 4]) {
        self.vertices.push(MeshVertex {
            position: p.to_array(),
            normal: n.to_array(),
            color,
        });
    }

    /// Appends an axis-aligned box (centre, full size), flat-shaded.
    pub fn push_box(&mut self, center: Vec3, size: Vec3, color: [u8; 4]) {
        let h = size * 0.5;
        // For each face: normal, and two in-face axes u, v with u x v = normal.
        let faces = [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (-Vec3::X, Vec3::Z, Vec3::Y),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (-Vec3::Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (-Vec3::Z, Vec3::Y, Vec3::X),
        ];
        for (n, u, v) in faces {
            let b = self.base();
            let c = center + n * h;
            let (du, dv) = (u * h, v * h);
            for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                self.push_vertex(c + du * su + dv * sv, n, color);
            }
            self.indices
                .extend_from_slice(&[b, b + 1, b + 2, b, b + 2, b + 3]);
        }
    }

    /// Appends an oriented box: centre, half extents along its axes, and the rotation whose
    /// columns are those axes in the world.
    pub fn push_oriented_box(&mut self, center: Vec3, half: Vec3, rotation: Mat3, color: [u8; 4]) {
        let first = self.vertices.len();
        self.push_box(Vec3::ZERO, 2.0 * half, color);
        for v in &mut self.vertices[first..] {
            v.position = (center + rotation * Vec3::from(v.position)).to_array();
            v.normal = (rotation * Vec3::from(v.normal))
                .normalize_or_zero()
                .to_array();
        }
    }

    /// Appends a capsule: the points within `radius` of the segment `a`-`b`.
    pub fn push_capsule(&mut self, a: Vec3, b: Vec3, radius: f32, color: [u8; 4]) {
        self.push_sphere(a, radius, color, 8);
        self.push_sphere(b, radius, color, 8);
        self.push_tube(a, b, radius, color, 24);
    }

    /// Appends an open tube of `slices` sides from `a` to `b` (no end caps): a thin line
    /// drawn as a solid, cheap enough for hundreds of muscle segments.
    pub fn push_tube(&mut self, a: Vec3, b: Vec3, radius: f32, color: [u8; 4], slices: u32) {
        let Some(dir) = (b - a).try_normalize() else {
            return;
        };
        let u = dir.any_orthonormal_vector();
        let v = dir.cross(u);
        let slices = slices.max(3);
        let base = self.base();
        for k in 0..=slices {
            let t = std::f32::consts::TAU * k as f32 / slices as f32;
            let n = u * t.cos() + v * t.sin();
            self.push_vertex(a + n * radius, n, color);
            self.push_vertex(b + n * radius, n, color);
        }
        for k in 0..slices {
            let i = base + 2 * k;
            self.indices
                .extend_from_slice(&[i, i + 2, i + 3, i, i + 3, i + 1]);
        }
    }

    /// Appends a solid cylinder with flat ends: the side between the end centres `a` and `b`
    /// (smooth normals), and a flat disc at each end.
    pub fn push_cylinder(&mut self, a: Vec3, b: Vec3, radius: f32, color: [u8; 4]) {
        let Some(dir) = (b - a).try_normalize() else {
            return;
        };
        let u = dir.any_orthonormal_vector();
        let v = dir.cross(u);
        let slices = 24u32;
        let radial = |k: u32| {
            let t = std::f32::consts::TAU * k as f32 / slices as f32;
            u * t.cos() + v * t.sin()
        };
        let base = self.base();
        for k in 0..=slices {
            let n = radial(k);
            self.push_vertex(a + n * radius, n, color);
            self.push_vertex(b + n * radius, n, color);
        }
        for k in 0..slices {
            let i = base + 2 * k;
            self.indices
                .extend_from_slice(&[i, i + 2, i + 3, i, i + 3, i + 1]);
        }
        // The end discs: a fan from each centre, counter-clockwise seen from outside.
        for (end, n, top) in [(a, -dir, false), (b, dir, true)] {
            let c = self.base();
            self.push_vertex(end, n, color);
            for k in 0..slices {
                self.push_vertex(end + radial(k) * radius, n, color);
            }
            let rim = |k: u32| c + 1 + k % slices;
            for k in 0..slices {
                if top {
                    self.indices.extend_from_slice(&[c, rim(k), rim(k + 1)]);
                } else {
                    self.indices.extend_from_slice(&[c, rim(k + 1), rim(k)]);
                }
            }
        }
    }

    /// Appends an obstacle of the posture problem; returns its bounds (min, max).
    pub fn push_obstacle(&mut self, obstacle: &Obstacle, color: [u8; 4]) -> (Vec3, Vec3) {
        match obstacle {
            Obstacle::Sphere { center, radius } => {
                let (c, r) = (center.as_vec3(), *radius as f32);
                self.push_sphere(c, r, color, 12);
                (c - Vec3::splat(r), c + Vec3::splat(r))
            }
            Obstacle::Box {
                center,
                half_extents,
                rotation,
            } => {
                let (c, h, r) = (center.as_vec3(), half_extents.as_vec3(), rotation.as_mat3());
                self.push_oriented_box(c, h, r, color);
                let ext = r.abs() * h;
                (c - ext, c + ext)
            }
            Obstacle::Capsule { a, b, radius } => {
                let (a, b, r) = (a.as_vec3(), b.as_vec3(), *radius as f32);
                self.push_capsule(a, b, r, color);
                (a.min(b) - Vec3::splat(r), a.max(b) + Vec3::splat(r))
            }
            Obstacle::Cylinder {
                center,
                axis,
                radius,
                height,
            } => {
                let dir = axis.try_normalize().unwrap_or(glam::DVec3::Z);
                let half = dir * (0.5 * height);
                let (a, b, r) = (
                    (*center - half).as_vec3(),
                    (*center + half).as_vec3(),
                    *radius as f32,
                );
                self.push_cylinder(a, b, r, color);
                // Each end disc reaches r * sqrt(1 - d_i^2) along world axis i.
                let d = dir.as_vec3();
                let disc = (Vec3::ONE - d * d).max(Vec3::ZERO).powf(0.5) * r;
                (a.min(b) - disc, a.max(b) + disc)
            }
            Obstacle::Mesh(mesh) => {
                for t in &mesh.triangles {
                    let [a, b, c] = t.map(|i| mesh.vertices[i as usize].as_vec3());
                    let n = (b - a).cross(c - a).normalize_or_zero();
                    let base = self.base();
                    for p in [a, b, c] {
                        self.push_vertex(p, n, color);
                    }
                    self.indices.extend_from_slice(&[base, base + 1, base + 2]);
                }
                (mesh.bounds.0.as_vec3(), mesh.bounds.1.as_vec3())
            }
        }
    }

    /// Appends a UV sphere.
    pub fn push_sphere(&mut self, center: Vec3, radius: f32, color: [u8; 4], detail: u32) {
        let stacks = detail.max(3);
        let slices = 2 * stacks;
        let b = self.base();
        for i in 0..=stacks {
            let phi = std::f32::consts::PI * i as f32 / stacks as f32;
            for j in 0..=slices {
                let theta = std::f32::consts::TAU * j as f32 / slices as f32;
                let n = if i == 0 {
                    -Vec3::Z
                } else if i == stacks {
                    Vec3::Z
                } else {
                    Vec3::new(phi.sin() * theta.cos(), phi.sin() * theta.sin(), -phi.cos())
                };
                self.push_vertex(center + n * radius, n, color);
            }
        }
        let row = slices + 1;
        for i in 0..stacks {
            for j in 0..slices {
                let a = b + i * row + j;
                let c = a + row;
                self.indices
                    .extend_from_slice(&[a, a + 1, c + 1, a, c + 1, c]);
            }
        }
    }
}

pub use stage::scene::DisplayOptions;

/// How a handle is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandleState {
    /// Free: the solver may move it.
    Free,
    /// Pinned at its target.
    Pinned,
    /// Under the mouse.
    Hovered,
    /// Being dragged.
    Dragged,
}

/// What a handle moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandleId {
    /// The target of hot point `i` ([`Session::hot_points`]).
    HotPoint(usize),
    /// The look-at target of the vision objective.
    LookAt,
    /// Target `i` of the motion shown ([`Overlays::motion_targets`]): a via point or an end's
    /// hand target.
    MotionTarget(usize),
}

/// What a motion target is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionTargetKind {
    /// A via point.
    Via,
    /// The start posture's hand target.
    Initial,
    /// The end posture's hand target.
    Final,
}

/// A target of the motion shown, drawn as a handle that a drag moves.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionTargetView {
    /// Where it is (world, m).
    pub position: Vec3,
    /// What it is.
    pub kind: MotionTargetKind,
    /// Its label.
    pub label: String,
}

/// Colour of a motion's via-point handles (sRGB).
pub const MOTION_VIA_COLOR: [u8; 4] = [255, 170, 40, 255];
/// Colour of a motion's start-target handle (sRGB).
pub const MOTION_START_COLOR: [u8; 4] = [90, 210, 120, 255];
/// Colour of a motion's end-target handle (sRGB).
pub const MOTION_END_COLOR: [u8; 4] = [235, 90, 90, 255];
/// Colour of the path of a motion's edited point (sRGB).
pub const MOTION_PATH_COLOR: [u8; 4] = [255, 220, 120, 230];

/// A handle as drawn this frame.
#[derive(Debug, Clone, PartialEq)]
pub struct HandleView {
    /// What it moves.
    pub id: HandleId,
    /// Handle centre: the body point, or the look-at target (world, m).
    pub position: Vec3,
    /// Handle radius (m).
    pub radius: f32,
    /// Its state.
    pub state: HandleState,
    /// The target, when pinned.
    pub target: Option<Vec3>,
}

/// Handle radius (m).
pub const HANDLE_RADIUS_M: f32 = 0.024;

/// The directional light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Unit vector from the scene towards the light.
    pub direction_to_light: Vec3,
    /// Whether shadows are cast.
    pub shadows: bool,
}

/// Background colour (sRGB): a dark blue-grey, like Blender's viewport.
pub const BACKGROUND: [u8; 4] = [40, 44, 52, 255];
/// Ground colour (sRGB).
pub const GROUND: [u8; 4] = [98, 102, 110, 255];

/// Everything the renderer draws for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameScene {
    /// Opaque, lit triangles: first the shadow casters (avatar, props), then the ground.
    pub opaque: TriangleBatch,
    /// How many of `opaque.indices` (from the start) cast shadows.
    pub shadow_caster_indices: u32,
    /// Triangles drawn over everything (handles, collision spheres): faint where hidden.
    pub xray: TriangleBatch,
    /// Depth-tested lines (the grid).
    pub lines: Vec<LineVertex>,
    /// Lines drawn over everything (skeleton, handle-to-target links).
    pub xray_lines: Vec<LineVertex>,
    /// The handles, for picking and labels.
    pub handles: Vec<HandleView>,
    /// Bounding sphere of the avatar (centre, radius), for framing.
    pub avatar_bounds: (Vec3, f32),
    /// Bounding sphere of the shadow casters, to fit the shadow map.
    pub caster_bounds: (Vec3, f32),
    /// The light.
    pub light: Light,
    /// Clear colour (sRGB).
    pub background: [u8; 4],
}

impl Default for FrameScene {
    fn default() -> Self {
        FrameScene {
            opaque: TriangleBatch::default(),
            shadow_caster_indices: 0,
            xray: TriangleBatch::default(),
            lines: Vec::new(),
            xray_lines: Vec::new(),
            handles: Vec::new(),
            avatar_bounds: (Vec3::new(0.0, 0.0, 0.9), 1.0),
            caster_bounds: (Vec3::new(0.0, 0.0, 0.9), 1.0),
            light: default_light(true),
            background: BACKGROUND,
        }
    }
}

fn default_light(shadows: bool) -> Light {
    Light {
        direction_to_light: Vec3::new(0.45, -0.5, 1.0).normalize(),
        shadows,
    }
}

/// Which handle the mouse is over and which is being dragged.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Highlight {
    /// Handle under the mouse.
    pub hovered: Option<HandleId>,
    /// Handle being dragged.
    pub dragged: Option<HandleId>,
}

/// Colour of the scene's obstacles (sRGB).
pub const OBSTACLE_COLOR: [u8; 4] = [150, 165, 190, 255];
/// Colour of a grasped object (sRGB).
pub const GRASP_OBJECT_COLOR: [u8; 4] = [70, 74, 84, 255];
/// Colour of a carried load's box (sRGB): violet, unlike the skin, the props and the
/// handles.
pub const LOAD_COLOR: [u8; 4] = [176, 96, 214, 255];
/// Density a carried load's box is drawn at (kg/m^3): water's.
pub const LOAD_DENSITY_KG_M3: f64 = 1000.0;
/// Smallest and largest side of a carried load's box (m).
pub const LOAD_SIDE_RANGE_M: (f64, f64) = (0.04, 0.40);

/// The side (m) of the cube of `mass_kg` at the density of water, `(m / 1000 kg/m^3)^(1/3)`,
/// clamped to [`LOAD_SIDE_RANGE_M`] (a non-finite or negative mass gets the smallest).
pub fn load_box_side_m(mass_kg: f64) -> f32 {
    let (lo, hi) = LOAD_SIDE_RANGE_M;
    let side = (mass_kg.max(0.0) / LOAD_DENSITY_KG_M3).cbrt();
    (if side.is_finite() {
        side.clamp(lo, hi)
    } else {
        lo
    }) as f32
}

/// Colour of the look-at handle and the line of sight (sRGB).
pub const LOOK_AT_COLOR: [u8; 4] = [110, 230, 140, 255];

fn handle_color(state: HandleState, free: [u8; 4]) -> [u8; 4] {
    match state {
        HandleState::Free => free,
        HandleState::Pinned => [255, 120, 60, 255],
        HandleState::Hovered => [255, 230, 90, 255],
        HandleState::Dragged => [255, 255, 160, 255],
    }
}

fn rgba(c: [u8; 3], a: u8) -> [u8; 4] {
    [c[0], c[1], c[2], a]
}

/// Ground half-size (m) and grid spacing (m).
const GROUND_HALF_M: f32 = 6.0;
const GRID_HALF_M: f32 = 4.0;
const GRID_STEP_M: f32 = 0.25;

/// The torque colour of a skinned vertex: its influences' joint colours blended by weight
/// (a joint's colour runs over the segments it moves, blending across the joint).
fn torque_vertex_color(world: &Session, skin: stage::avatar::SkinWeights, top_nm: f64) -> [u8; 4] {
    let mut c = [0.0f32; 3];
    for (&j, &w) in skin.joints.iter().zip(&skin.weights) {
        if w <= 0.0 {
            continue;
        }
        let tau = world
            .analyses
            .joint_groups
            .group_of_dof
            .get(j as usize)
            .copied()
            .flatten()
            .and_then(|g| world.analyses.joint_torques.get(g).copied())
            .unwrap_or(0.0);
        let k = crate::overlay::torque_color(tau, top_nm);
        for (ci, ki) in c.iter_mut().zip(k) {
            *ci += w * ki as f32;
        }
    }
    [
        c[0].round().clamp(0.0, 255.0) as u8,
        c[1].round().clamp(0.0, 255.0) as u8,
        c[2].round().clamp(0.0, 255.0) as u8,
        255,
    ]
}

/// The scene's grasp study object (`"grasp"` block) in the world, where the study puts it: a
/// palm-frame object (the joystick's handle) in the palm of the posture shown. `None` without
/// a study, for an OBJ object (loaded only by `mannequin grasp`), or a degenerate palm.
pub fn grasp_study_object(world: &Session) -> Option<Obstacle> {
    let study = world.grasp_study()?;
    let spec = study.spec(None).ok()?;
    match spec.frame {
        optim::grasp::ObjectFrame::World => Some(spec.object),
        optim::grasp::ObjectFrame::Palm => {
            let palm =
                optim::grasp::PalmFrame::from_data(&world.model, &world.data, spec.side).ok()?;
            Some(spec.object.transformed(&palm.world_from_palm()))
        }
    }
}

/// Builds a new frame scene for `world`.
pub fn extract(world: &Session, display: &DisplayOptions, highlight: Highlight) -> FrameScene {
    let mut out = FrameScene::default();
    extract_into(&mut out, world, &Overlays::default(), display, highlight);
    out
}

/// What the app's panels draw besides the session: the stress overlay of a muscle solid, a
/// reach envelope and the object of the last grasp.
#[derive(Debug, Clone, Default)]
pub struct Overlays {
    /// The FEM stress of a muscle solid on the body (drawn while set).
    pub stress: Option<crate::app::stress::StressOverlay>,
    /// The stress overlay follows the posture: the session's muscle activations stay on
    /// while it does, whether or not they are drawn.
    pub stress_live: bool,
    /// A reach envelope to draw (translucent), if one was computed and is shown.
    pub reach: Option<crate::app::reach::DrawnEnvelope>,
    /// The object of the last grasp (drawn, not an obstacle of the posture solver). Until
    /// there is one, the scene's grasp study object is drawn where the study puts it.
    pub grasp_object: Option<Obstacle>,
    /// A mass carried by a motion played back (the motion scene's `load`): its body point
    /// and mass (kg), drawn as a box of water like a scene's load.
    pub carried: Option<(optim::posture::PointRef, f64)>,
    /// An imported OpenSim model, drawn beside the mannequin (the OpenSim tab).
    pub opensim: Option<OsimDrawing>,
    /// The draggable targets of the motion shown (via points, end hand targets).
    pub motion_targets: Vec<MotionTargetView>,
    /// The path of the motion's edited point over its frames (world, m).
    pub motion_path: Vec<Vec3>,
}

/// Colour of an imported OpenSim model's bones (sRGB).
pub const OSIM_BONE_COLOR: [u8; 4] = [226, 218, 196, 255];
/// Colour of its markers (sRGB).
pub const OSIM_MARKER_COLOR: [u8; 4] = [230, 70, 200, 255];
/// Colour of its wrap surfaces' outlines (sRGB).
pub const OSIM_WRAP_COLOR: [u8; 4] = [120, 190, 240, 200];
/// Radius of its bones (m).
const OSIM_BONE_RADIUS_M: f32 = 0.012;
/// Radius of its muscles' paths (m).
const OSIM_MUSCLE_RADIUS_M: f32 = 0.004;

/// An imported OpenSim model as drawn: world points of its bones, joints, markers, muscle paths
/// (coloured by activation) and wrap surfaces' outlines, all moved by the placement offset.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OsimDrawing {
    /// Bones: from a body's origin to the frame of each joint it carries; a body that carries
    /// no joint to twice its centre of mass.
    pub bones: Vec<(Vec3, Vec3)>,
    /// Joint centres (their frames on the child bodies).
    pub joints: Vec<Vec3>,
    /// Markers.
    pub markers: Vec<Vec3>,
    /// Muscle paths, muscle after muscle (path and wrap tangent points).
    pub muscle_points: Vec<Vec3>,
    /// Per muscle: first point, point count, activation in [0, 1].
    pub muscles: Vec<(usize, usize, f32)>,
    /// Wrap surfaces' outlines: line segments.
    pub wrap_lines: Vec<(Vec3, Vec3)>,
}

/// Segments outlining a wrap surface whose frame is `world_from_surface` (three rings for a
/// sphere or an ellipsoid, the two end rings and four generators for a cylinder).
fn wrap_outline(
    world_from_surface: glam::DAffine3,
    shape: &muscle::wrap::WrapShape,
) -> Vec<(Vec3, Vec3)> {
    use muscle::wrap::WrapShape;
    const N: usize = 32;
    let mut out = Vec::new();
    let mut ring = |centre: glam::DVec3, a: glam::DVec3, b: glam::DVec3| {
        let at = |k: usize| {
            let t = std::f64::consts::TAU * k as f64 / N as f64;
            world_from_surface
                .transform_point3(centre + a * t.cos() + b * t.sin())
                .as_vec3()
        };
        for k in 0..N {
            out.push((at(k), at(k + 1)));
        }
    };
    use glam::DVec3 as V;
    match *shape {
        WrapShape::Sphere { radius } => {
            let r = radius;
            ring(V::ZERO, V::X * r, V::Y * r);
            ring(V::ZERO, V::Y * r, V::Z * r);
            ring(V::ZERO, V::Z * r, V::X * r);
        }
        WrapShape::Ellipsoid { radii } | WrapShape::EllipsoidSection { radii } => {
            ring(V::ZERO, V::X * radii.x, V::Y * radii.y);
            ring(V::ZERO, V::Y * radii.y, V::Z * radii.z);
            ring(V::ZERO, V::Z * radii.z, V::X * radii.x);
        }
        WrapShape::Cylinder { radius, length } => {
            let h = 0.5 * length;
            ring(V::Z * h, V::X * radius, V::Y * radius);
            ring(-V::Z * h, V::X * radius, V::Y * radius);
            for k in 0..4 {
                let t = std::f64::consts::FRAC_PI_2 * k as f64;
                let p = V::new(radius * t.cos(), radius * t.sin(), 0.0);
                out.push((
                    world_from_surface.transform_point3(p + V::Z * h).as_vec3(),
                    world_from_surface.transform_point3(p - V::Z * h).as_vec3(),
                ));
            }
        }
    }
    out
}

impl OsimDrawing {
    /// The drawing of `pose` at its current state, moved by `offset` (m, world).
    pub fn of(pose: &stage::opensim_pose::OsimPose, offset: Vec3) -> OsimDrawing {
        let model = pose.model();
        let doc = &model.document;
        let place = |p: glam::DVec3| p.as_vec3() + offset;
        let mut d = OsimDrawing::default();
        let origin = |b: usize| place(pose.world_from_body(b).translation);
        // A body is ground when no joint has it as its child.
        let is_ground = |b: usize| !doc.joints.iter().any(|j| j.child.body == b);
        let mut carries = vec![false; doc.bodies.len()];
        for (j, (on_parent, on_child)) in doc.joints.iter().zip(pose.joint_positions()) {
            carries[j.parent.body] = true;
            d.joints.push(place(on_child));
            if !is_ground(j.parent.body) {
                d.bones.push((origin(j.parent.body), place(on_parent)));
            }
        }
        for (b, body) in doc.bodies.iter().enumerate() {
            if !carries[b] && !is_ground(b) && body.mass > 0.0 {
                let w = pose.world_from_body(b);
                d.bones
                    .push((origin(b), place(w.transform_point3(2.0 * body.mass_center))));
            }
        }
        d.bones.retain(|(a, b)| a.is_finite() && b.is_finite());
        d.markers = pose.markers().map(|(_, p)| place(p)).collect();
        let a = pose.activations();
        for m in 0..doc.muscles.len() {
            let first = d.muscle_points.len();
            d.muscle_points
                .extend(pose.muscle_path(m).iter().map(|&p| place(p)));
            let t = a.get(m).copied().unwrap_or(0.0);
            let t = if t.is_finite() {
                t.clamp(0.0, 1.0)
            } else {
                0.0
            };
            d.muscles
                .push((first, d.muscle_points.len() - first, t as f32));
        }
        for (_, frame, surface) in pose.wraps() {
            let moved = glam::DAffine3::from_translation(offset.as_dvec3()) * frame;
            d.wrap_lines.extend(wrap_outline(moved, &surface.shape));
        }
        d
    }

    /// The lowest height (world z) of the model's joints, bones, markers and muscle paths.
    pub fn lowest(&self) -> Option<f32> {
        self.joints
            .iter()
            .chain(&self.markers)
            .chain(&self.muscle_points)
            .copied()
            .chain(self.bones.iter().flat_map(|&(a, b)| [a, b]))
            .map(|p| p.z)
            .filter(|z| z.is_finite())
            .reduce(f32::min)
    }

    /// Centre and radius of a sphere holding the model's joints and bones.
    pub fn bounds(&self) -> Option<(Vec3, f32)> {
        let points: Vec<Vec3> = self
            .joints
            .iter()
            .copied()
            .chain(self.bones.iter().flat_map(|&(a, b)| [a, b]))
            .filter(|p| p.is_finite())
            .collect();
        if points.is_empty() {
            return None;
        }
        let b = bounding_sphere(&points);
        Some((b.0, b.1.max(0.1)))
    }
}

/// Fills `out` for `world` and the panels' `overlays`, reusing its allocations.
pub fn extract_into(
    out: &mut FrameScene,
    world: &Session,
    overlays: &Overlays,
    display: &DisplayOptions,
    highlight: Highlight,
) {
    out.opaque.clear();
    out.xray.clear();
    out.lines.clear();
    out.xray_lines.clear();
    out.handles.clear();
    out.background = BACKGROUND;
    out.light = default_light(display.shadows);

    // Avatar surface.
    let torque_top = crate::overlay::legend_top(
        &world.analyses.joint_torques,
        (display.torque_scale_nm > 0).then_some(display.torque_scale_nm as f64),
    );
    if display.surface {
        let mesh = &world.avatar;
        for i in 0..world.skinned_positions.len() {
            let color = if display.torques {
                torque_vertex_color(world, mesh.skin[i], torque_top)
            } else {
                mesh.colors[i]
            };
            out.opaque.vertices.push(MeshVertex {
                position: world.skinned_positions[i].to_array(),
                normal: world.skinned_normals[i].to_array(),
                color,
            });
        }
        out.opaque.indices.extend_from_slice(&mesh.indices);
    }
    // The scene's objects.
    let mut caster_points: Vec<Vec3> =
        Vec::with_capacity(4 + 2 * (world.objects.len() + world.loads.len()));
    for object in &world.objects {
        let color = object.color.map_or(OBSTACLE_COLOR, |c| rgba(c, 255));
        for o in &object.shapes {
            let (lo, hi) = out.opaque.push_obstacle(o, color);
            caster_points.push(lo);
            caster_points.push(hi);
        }
    }
    let study_object = match &overlays.grasp_object {
        Some(_) => None,
        None => grasp_study_object(world),
    };
    if let Some(o) = overlays.grasp_object.as_ref().or(study_object.as_ref()) {
        let (lo, hi) = out.opaque.push_obstacle(o, GRASP_OBJECT_COLOR);
        caster_points.push(lo);
        caster_points.push(hi);
    }
    // Each load given as a mass, and a motion's carried mass: a box of that mass of water,
    // centred at its point.
    let carried = overlays
        .carried
        .iter()
        .map(|(p, m)| (p.joint, p.point_in_joint, *m));
    let loads = world
        .load_specs()
        .iter()
        .zip(&world.loads)
        .filter_map(|(spec, load)| spec.mass_kg.map(|m| (load.joint, load.point_in_joint, m)));
    for (joint, point, mass) in loads.chain(carried) {
        let Some(frame) = world.data.world_from_joint.get(joint) else {
            continue;
        };
        let at = frame.transform_point3(point).as_vec3();
        if !at.is_finite() {
            continue;
        }
        let half = Vec3::splat(0.5 * load_box_side_m(mass));
        out.opaque.push_box(at, 2.0 * half, LOAD_COLOR);
        caster_points.push(at - half);
        caster_points.push(at + half);
    }
    if let Some(o) = &overlays.opensim {
        for &(a, b) in &o.bones {
            out.opaque
                .push_capsule(a, b, OSIM_BONE_RADIUS_M, OSIM_BONE_COLOR);
            caster_points.push(a);
            caster_points.push(b);
        }
        for &(first, n, t) in &o.muscles {
            let color = crate::overlay::heat_color(t);
            let path = &o.muscle_points[first..first + n];
            for w in path.windows(2) {
                out.opaque
                    .push_tube(w[0], w[1], OSIM_MUSCLE_RADIUS_M, color, 6);
            }
        }
    }
    out.shadow_caster_indices = out.opaque.indices.len() as u32;
    let avatar = world.avatar_bounds();
    out.avatar_bounds = avatar;
    caster_points.push(avatar.0 - Vec3::splat(avatar.1));
    caster_points.push(avatar.0 + Vec3::splat(avatar.1));
    out.caster_bounds = bounding_sphere(&caster_points);

    // Ground: one upward quad.
    {
        let b = out.opaque.base();
        let g = GROUND_HALF_M;
        for (x, y) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
            out.opaque
                .push_vertex(Vec3::new(x, y, 0.0), Vec3::Z, GROUND);
        }
        out.opaque
            .indices
            .extend_from_slice(&[b, b + 1, b + 2, b, b + 2, b + 3]);
    }

    if display.grid {
        let n = (GRID_HALF_M / GRID_STEP_M).round() as i32;
        let z = 0.0015;
        for i in -n..=n {
            let v = i as f32 * GRID_STEP_M;
            let major = i % 4 == 0;
            let (cx, cy) = if i == 0 {
                ([190, 80, 80, 255], [110, 170, 90, 255])
            } else if major {
                ([140, 144, 152, 255], [140, 144, 152, 255])
            } else {
                ([116, 120, 128, 255], [116, 120, 128, 255])
            };
            // Line along X at y = v (the X axis itself when v = 0), and along Y at x = v.
            out.lines.push(LineVertex {
                position: [-GRID_HALF_M, v, z],
                color: cx,
            });
            out.lines.push(LineVertex {
                position: [GRID_HALF_M, v, z],
                color: cx,
            });
            out.lines.push(LineVertex {
                position: [v, -GRID_HALF_M, z],
                color: cy,
            });
            out.lines.push(LineVertex {
                position: [v, GRID_HALF_M, z],
                color: cy,
            });
        }
    }

    if display.skeleton {
        let color = [250, 220, 90, 255];
        for (i, &p) in world.model.parents.iter().enumerate() {
            // The root's translations sit at the world origin: no bone from the floor.
            if p == skeleton::model::NO_PARENT
                || world.model.kinds[p] == skeleton::JointKind::Prismatic
            {
                continue;
            }
            let a = world.data.world_from_joint[p].translation.as_vec3();
            let b = world.data.world_from_joint[i].translation.as_vec3();
            if (a - b).length_squared() > 1e-8 {
                out.xray_lines.push(LineVertex {
                    position: a.to_array(),
                    color,
                });
                out.xray_lines.push(LineVertex {
                    position: b.to_array(),
                    color,
                });
            }
        }
    }

    if let Some(o) = &overlays.opensim {
        for &j in &o.joints {
            out.xray
                .push_sphere(j, 0.6 * HANDLE_RADIUS_M, [250, 220, 90, 255], 6);
        }
        for &m in &o.markers {
            out.xray
                .push_sphere(m, 0.5 * HANDLE_RADIUS_M, OSIM_MARKER_COLOR, 6);
        }
        for &(a, b) in &o.wrap_lines {
            out.xray_lines.push(LineVertex {
                position: a.to_array(),
                color: OSIM_WRAP_COLOR,
            });
            out.xray_lines.push(LineVertex {
                position: b.to_array(),
                color: OSIM_WRAP_COLOR,
            });
        }
    }

    if let Some(env) = &overlays.reach {
        // The reach envelope: a translucent surface drawn over everything.
        let color = [120, 200, 255, 60];
        let base = out.xray.vertices.len() as u32;
        let c = env.vertices.iter().copied().sum::<Vec3>() / env.vertices.len().max(1) as f32;
        for v in &env.vertices {
            out.xray
                .push_vertex(*v, (*v - c).normalize_or_zero(), color);
        }
        for t in &env.envelope.triangles {
            if t.iter().all(|&i| (i as usize) < env.vertices.len()) {
                out.xray
                    .indices
                    .extend_from_slice(&[base + t[0], base + t[1], base + t[2]]);
            }
        }
    }

    if let (true, Some(m)) = (display.muscles, &world.analyses.muscles) {
        for i in 0..m.len() {
            let color = crate::overlay::heat_color(m.activation(i) as f32);
            let mut prev: Option<Vec3> = None;
            for p in m.path_in_world(&world.data, i) {
                if let Some(a) = prev {
                    out.xray_lines.push(LineVertex {
                        position: a.to_array(),
                        color,
                    });
                    out.xray_lines.push(LineVertex {
                        position: p.to_array(),
                        color,
                    });
                }
                prev = Some(p);
            }
        }
    }

    if let Some(o) = &overlays.stress {
        // The muscle solid's surface samples, coloured by von Mises stress.
        let top = o.p95_von_mises_pa.max(1.0);
        for s in &o.samples {
            let c = crate::overlay::heat_color((s.von_mises_pa / top) as f32);
            out.xray.push_sphere(s.position, 0.005, c, 4);
        }
    }

    if display.torques {
        // A marker at each joint centre: colour and size grow with the joint's torque.
        for (g, dofs) in world.analyses.joint_groups.dofs.iter().enumerate() {
            let (Some(&first), Some(&tau)) = (dofs.first(), world.analyses.joint_torques.get(g))
            else {
                continue;
            };
            let t = (tau / torque_top) as f32;
            if t.is_nan() || t <= 0.02 {
                continue;
            }
            let c = world.data.world_from_joint[first].translation.as_vec3();
            let r = 0.008 + 0.03 * t.clamp(0.0, 1.0).sqrt();
            out.xray.push_sphere(c, r, crate::overlay::heat_color(t), 8);
        }
    }

    if display.spheres {
        let color = [90, 200, 230, 110];
        for s in &world.model.spheres {
            let c = world.data.world_from_joint[s.joint]
                .transform_point3(s.center_in_joint)
                .as_vec3();
            out.xray.push_sphere(c, s.radius_m as f32, color, 6);
        }
    }

    // The path of the motion's edited point, seen through the body.
    for w in overlays.motion_path.windows(2) {
        for p in w {
            out.xray_lines.push(LineVertex {
                position: p.to_array(),
                color: MOTION_PATH_COLOR,
            });
        }
    }

    if display.handles {
        let state_of = |id: HandleId, pinned: bool| {
            if highlight.dragged == Some(id) {
                HandleState::Dragged
            } else if highlight.hovered == Some(id) {
                HandleState::Hovered
            } else if pinned {
                HandleState::Pinned
            } else {
                HandleState::Free
            }
        };
        for (i, h) in world.hot_points.iter().enumerate() {
            let position = world.hot_point_position(i).as_vec3();
            let id = HandleId::HotPoint(i);
            let state = state_of(id, h.pinned);
            let color = handle_color(state, [70, 150, 255, 255]);
            out.xray.push_sphere(position, HANDLE_RADIUS_M, color, 8);
            let target = h.pinned.then(|| h.target.as_vec3());
            if let Some(t) = target
                && (t - position).length() > 0.003
            {
                out.xray
                    .push_sphere(t, 0.5 * HANDLE_RADIUS_M, [240, 240, 240, 255], 6);
                let link = [240, 240, 240, 255];
                out.xray_lines.push(LineVertex {
                    position: position.to_array(),
                    color: link,
                });
                out.xray_lines.push(LineVertex {
                    position: t.to_array(),
                    color: link,
                });
            }
            out.handles.push(HandleView {
                id,
                position,
                radius: HANDLE_RADIUS_M,
                state,
                target,
            });
        }
        for (i, t) in overlays.motion_targets.iter().enumerate() {
            let id = HandleId::MotionTarget(i);
            let base = match t.kind {
                MotionTargetKind::Via => MOTION_VIA_COLOR,
                MotionTargetKind::Initial => MOTION_START_COLOR,
                MotionTargetKind::Final => MOTION_END_COLOR,
            };
            let state = state_of(id, false);
            let color = handle_color(state, base);
            out.xray
                .push_sphere(t.position, 1.25 * HANDLE_RADIUS_M, color, 8);
            out.handles.push(HandleView {
                id,
                position: t.position,
                radius: 1.25 * HANDLE_RADIUS_M,
                state,
                target: None,
            });
        }
        if world.settings.vision {
            let position = world.settings.look_at.as_vec3();
            let state = state_of(HandleId::LookAt, false);
            let color = handle_color(state, LOOK_AT_COLOR);
            out.xray
                .push_sphere(position, 1.25 * HANDLE_RADIUS_M, color, 8);
            if let Some(eyes) = world.eyes_position() {
                let sight = [LOOK_AT_COLOR[0], LOOK_AT_COLOR[1], LOOK_AT_COLOR[2], 200];
                out.xray_lines.push(LineVertex {
                    position: eyes.as_vec3().to_array(),
                    color: sight,
                });
                out.xray_lines.push(LineVertex {
                    position: position.to_array(),
                    color: sight,
                });
            }
            out.handles.push(HandleView {
                id: HandleId::LookAt,
                position,
                radius: 1.25 * HANDLE_RADIUS_M,
                state,
                target: None,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stage::scene::Scene;

    fn world() -> Session {
        Session::from_scene(&Scene::default_scene()).unwrap()
    }

    #[test]
    fn default_scene_has_avatar_props_ground_grid_and_handles() {
        let w = world();
        let s = extract(&w, &DisplayOptions::default(), Highlight::default());
        let avatar_tris = w.avatar.indices.len();
        // Avatar + 5 boxes of 12 triangles + 2 ground triangles.
        assert_eq!(s.opaque.indices.len(), avatar_tris + 5 * 36 + 6);
        assert_eq!(s.shadow_caster_indices as usize, avatar_tris + 5 * 36);
        assert!(
            s.opaque
                .indices
                .iter()
                .all(|&i| (i as usize) < s.opaque.vertices.len())
        );
        assert!(
            s.xray
                .indices
                .iter()
                .all(|&i| (i as usize) < s.xray.vertices.len())
        );
        assert_eq!(s.handles.len(), w.hot_points.len());
        assert!(!s.lines.is_empty() && s.lines.len().is_multiple_of(2));
        assert!(s.xray_lines.is_empty(), "no skeleton by default");
        let pinned = s
            .handles
            .iter()
            .filter(|h| h.state == HandleState::Pinned)
            .count();
        assert_eq!(pinned, 2);
    }

    #[test]
    fn layers_follow_the_display_options() {
        let w = world();
        let all = DisplayOptions {
            skeleton: true,
            spheres: true,
            ..DisplayOptions::default()
        };
        let s = extract(&w, &all, Highlight::default());
        assert!(s.xray_lines.len() > 2 * 40);
        // Bones join joint centres of the body: none runs from the floor (the root's
        // translation frames at the world origin) to the pelvis.
        let low: Vec<_> = s
            .xray_lines
            .iter()
            .filter(|v| v.position[2] <= 0.01)
            .map(|v| v.position)
            .collect();
        assert!(low.is_empty(), "{low:?}");
        let sphere_tris = s.xray.indices.len();
        let none = DisplayOptions {
            surface: false,
            skeleton: false,
            spheres: false,
            handles: false,
            grid: false,
            shadows: false,
            torques: false,
            torque_scale_nm: 0,
            muscles: false,
        };
        let s2 = extract(&w, &none, Highlight::default());
        assert!(s2.xray.indices.is_empty() && s2.lines.is_empty() && s2.handles.is_empty());
        assert_eq!(s2.opaque.indices.len(), 5 * 36 + 6);
        assert!(sphere_tris > 0);
        assert!(!s2.light.shadows);
    }

    #[test]
    fn torque_overlay_colours_the_loaded_arm_hotter() {
        // 9 kg in the right hand, both arms held forward: the right shoulder holds the load
        // and its arm, the left one only its arm.
        let scene = Scene::from_json(
            r#"{"anthropometry": {"preset": "P50M"},
                "loads": [{"point": "r_palm", "mass_kg": 9.0}]}"#,
            None,
        )
        .expect("scene");
        let mut w = Session::from_scene(&scene).expect("world");
        for side in ["r", "l"] {
            let i = w
                .model
                .dof_index(&format!("{side}_shoulder_flexion"))
                .expect("dof");
            w.set_dof(i, 1.5).expect("posture");
        }
        let g = |name: &str| {
            w.analyses
                .joint_groups
                .names
                .iter()
                .position(|n| n == name)
                .expect(name)
        };
        let (rs, ls) = (g("r_shoulder"), g("l_shoulder"));
        assert!(w.analyses.joint_torques[rs] > w.analyses.joint_torques[ls] + 5.0);
        let on = DisplayOptions {
            torques: true,
            ..DisplayOptions::default()
        };
        let plain = extract(&w, &DisplayOptions::default(), Highlight::default());
        let hot = extract(&w, &on, Highlight::default());
        // Same geometry, other colours; more markers (one per loaded joint) over everything.
        assert_eq!(plain.opaque.indices, hot.opaque.indices);
        assert!(hot.xray.indices.len() > plain.xray.indices.len());
        // Mean redness of the vertices bound to each shoulder's segment.
        let redness = |dofs: &[usize]| {
            let (mut sum, mut k) = (0.0, 0);
            for (v, skin) in hot.opaque.vertices.iter().zip(&w.avatar.skin) {
                if skin.weights[0] > 0.9 && dofs.contains(&(skin.joints[0] as usize)) {
                    sum += v.color[0] as f64 - v.color[2] as f64;
                    k += 1;
                }
            }
            assert!(k > 10, "vertices bound to {dofs:?}");
            sum / k as f64
        };
        assert!(
            redness(&w.analyses.joint_groups.dofs[rs])
                > redness(&w.analyses.joint_groups.dofs[ls]) + 20.0,
            "right upper arm {} vs left {}",
            redness(&w.analyses.joint_groups.dofs[rs]),
            redness(&w.analyses.joint_groups.dofs[ls])
        );
    }

    #[test]
    fn handles_sit_on_their_body_points_and_show_highlight() {
        let w = world();
        let h = Highlight {
            hovered: Some(HandleId::HotPoint(0)),
            dragged: Some(HandleId::HotPoint(1)),
        };
        let s = extract(&w, &DisplayOptions::default(), h);
        assert_eq!(s.handles[0].state, HandleState::Hovered);
        assert_eq!(s.handles[1].state, HandleState::Dragged);
        for hv in &s.handles {
            let HandleId::HotPoint(i) = hv.id else {
                panic!("no look-at handle with vision off");
            };
            let p = w.hot_point_position(i).as_vec3();
            assert!((hv.position - p).length() < 1e-6);
        }
    }

    #[test]
    fn vision_shows_the_look_at_handle_and_the_line_of_sight() {
        let mut w = world();
        let d = DisplayOptions::default();
        let off = extract(&w, &d, Highlight::default());
        assert!(off.handles.iter().all(|h| h.id != HandleId::LookAt));
        w.settings.vision = true;
        let on = extract(
            &w,
            &d,
            Highlight {
                hovered: Some(HandleId::LookAt),
                dragged: None,
            },
        );
        let look = on
            .handles
            .iter()
            .find(|h| h.id == HandleId::LookAt)
            .expect("look-at handle");
        assert_eq!(look.position, w.settings.look_at.as_vec3());
        assert_eq!(look.state, HandleState::Hovered);
        assert_eq!(
            on.xray_lines.len(),
            off.xray_lines.len() + 2,
            "line of sight"
        );
        assert!(on.xray.indices.len() > off.xray.indices.len());
    }

    #[test]
    fn scene_obstacles_are_drawn_and_cast_shadows() {
        let mut s = Scene::default_scene();
        s.objects.clear();
        let bare = extract(
            &Session::from_scene(&s).unwrap(),
            &DisplayOptions::default(),
            Highlight::default(),
        );
        let shapes = [
            Obstacle::Sphere {
                center: glam::DVec3::new(2.0, 0.0, 1.0),
                radius: 0.1,
            },
            Obstacle::Box {
                center: glam::DVec3::new(0.6, 0.3, 0.5),
                half_extents: glam::DVec3::new(0.1, 0.2, 0.3),
                rotation: glam::DMat3::from_rotation_z(0.5),
            },
            Obstacle::Capsule {
                a: glam::DVec3::new(0.5, -0.4, 0.2),
                b: glam::DVec3::new(0.5, -0.4, 1.2),
                radius: 0.05,
            },
            Obstacle::Cylinder {
                center: glam::DVec3::new(-0.5, 0.4, 0.8),
                axis: glam::DVec3::new(1.0, 0.0, 1.0),
                radius: 0.04,
                height: 0.3,
            },
        ];
        s.objects = shapes
            .iter()
            .cloned()
            .map(stage::scene::SceneObject::shape)
            .collect();
        let w = Session::from_scene(&s).unwrap();
        let f = extract(&w, &DisplayOptions::default(), Highlight::default());
        assert!(f.shadow_caster_indices > bare.shadow_caster_indices + 3 * 36);
        assert!(f.caster_bounds.1 > bare.caster_bounds.1);
        // The rotated box keeps its size: its vertices lie within the half-diagonal.
        let mut t = TriangleBatch::default();
        let (lo, hi) = t.push_obstacle(&shapes[1], OBSTACLE_COLOR);
        let c = Vec3::new(0.6, 0.3, 0.5);
        let diag = Vec3::new(0.1, 0.2, 0.3).length();
        for v in &t.vertices {
            let p = Vec3::from(v.position);
            assert!(((p - c).length() - diag).abs() < 1e-5);
            assert!(p.cmpge(lo - 1e-5).all() && p.cmple(hi + 1e-5).all());
        }
        // The cylinder has flat ends: every vertex lies on its surface, none beyond its
        // length, and its bounds are tight.
        let mut t = TriangleBatch::default();
        let (lo, hi) = t.push_obstacle(&shapes[3], OBSTACLE_COLOR);
        let (lo_v, hi_v) = t.vertices.iter().fold((Vec3::MAX, Vec3::MIN), |(l, h), v| {
            (l.min(Vec3::from(v.position)), h.max(Vec3::from(v.position)))
        });
        assert!((lo_v - lo).abs().max_element() < 2e-3, "{lo_v} {lo}");
        assert!((hi_v - hi).abs().max_element() < 2e-3, "{hi_v} {hi}");
        for v in &t.vertices {
            let p = Vec3::from(v.position).as_dvec3();
            let (d, _) = optim::geometry::signed_distance(&shapes[3], p);
            assert!(d.abs() < 1e-5, "{p}: {d}");
        }
    }

    #[test]
    fn a_carried_mass_is_a_box_of_water_at_its_point() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/scenes/hold-9kg.json");
        let w = Session::from_scene(&Scene::load(&path).expect("hold-9kg")).expect("world");
        let load = &w.loads[0];
        let at = w.data.world_from_joint[load.joint]
            .transform_point3(load.point_in_joint)
            .as_vec3();
        let palm = w.model.point_index("r_palm").expect("palm");
        let p = &w.model.points[palm];
        let palm_at = w.data.world_from_joint[p.joint]
            .transform_point3(p.point_in_joint)
            .as_vec3();
        assert!((at - palm_at).length() < 1e-6, "the load is in the hand");
        // 9 kg of water: a cube of (0.009 m^3)^(1/3) = 20.8 cm.
        let side = 0.009f32.cbrt();
        assert!((load_box_side_m(9.0) - side).abs() < 1e-6);
        let s = extract(&w, &DisplayOptions::default(), Highlight::default());
        let coloured: Vec<Vec3> = s
            .opaque
            .vertices
            .iter()
            .filter(|v| v.color == LOAD_COLOR)
            .map(|v| Vec3::from(v.position))
            .collect();
        assert_eq!(coloured.len(), 24, "one box: six faces of four vertices");
        let (lo, hi) = coloured.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
        assert!(
            ((lo + hi) * 0.5 - at).length() < 1e-5,
            "centred at the load's point"
        );
        assert!(((hi - lo) - Vec3::splat(side)).abs().max_element() < 1e-5);
        // A shadow caster, drawn before the ground.
        let first = s
            .opaque
            .vertices
            .iter()
            .position(|v| v.color == LOAD_COLOR)
            .expect("box") as u32;
        let caster = &s.opaque.indices[..s.shadow_caster_indices as usize];
        assert!(caster.contains(&first));
        // A force is no mass: no box; the side is clamped to 4..40 cm.
        let scene = Scene::from_json(
            r#"{"anthropometry": {"preset": "P50M"},
                "loads": [{"point": "r_palm", "force": [0.0, 0.0, -50.0]}]}"#,
            None,
        )
        .expect("scene");
        let pushed = extract(
            &Session::from_scene(&scene).expect("world"),
            &DisplayOptions::default(),
            Highlight::default(),
        );
        assert!(pushed.opaque.vertices.iter().all(|v| v.color != LOAD_COLOR));
        assert_eq!(load_box_side_m(0.001), 0.04);
        assert_eq!(load_box_side_m(500.0), 0.40);
        assert_eq!(load_box_side_m(f64::NAN), 0.04);
    }

    #[test]
    fn extract_into_reuses_and_matches() {
        let w = world();
        let d = DisplayOptions::default();
        let a = extract(&w, &d, Highlight::default());
        let mut b = a.clone();
        extract_into(&mut b, &w, &Overlays::default(), &d, Highlight::default());
        assert_eq!(a, b);
    }

    #[test]
    fn boxes_and_spheres_face_outwards() {
        let mut t = TriangleBatch::default();
        t.push_box(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 1.0, 2.0), [0; 4]);
        t.push_sphere(Vec3::ZERO, 1.0, [0; 4], 6);
        let v = |i: u32| Vec3::from(t.vertices[i as usize].position);
        let mut vol = 0.0;
        for tri in t.indices.chunks_exact(3) {
            let (a, b, c) = (v(tri[0]), v(tri[1]), v(tri[2]));
            let n = (b - a).cross(c - a);
            if n.length() > 1e-6 {
                // The face normal agrees with the stored vertex normal.
                let stored = Vec3::from(t.vertices[tri[0] as usize].normal);
                assert!(n.dot(stored) > 0.0);
            }
            vol += a.dot(b.cross(c)) / 6.0;
        }
        let expected = 0.5 * 1.0 * 2.0 + 4.0 / 3.0 * std::f32::consts::PI;
        assert!(
            vol > 0.8 * expected && vol < 1.001 * expected,
            "{vol} vs {expected}"
        );
    }

    #[test]
    fn a_cylinder_faces_outwards_and_has_its_volume() {
        let mut t = TriangleBatch::default();
        let (a, b, r) = (Vec3::new(0.2, -0.1, 0.3), Vec3::new(0.5, 0.3, 0.9), 0.1);
        t.push_cylinder(a, b, r, [0; 4]);
        let v = |i: u32| Vec3::from(t.vertices[i as usize].position);
        let mut vol = 0.0;
        for tri in t.indices.chunks_exact(3) {
            let (p, q, s) = (v(tri[0]), v(tri[1]), v(tri[2]));
            let n = (q - p).cross(s - p);
            if n.length() > 1e-9 {
                let stored = Vec3::from(t.vertices[tri[0] as usize].normal);
                assert!(n.dot(stored) > 0.0);
            }
            vol += p.dot(q.cross(s)) / 6.0;
        }
        let expected = std::f32::consts::PI * r * r * (b - a).length();
        assert!(
            vol > 0.97 * expected && vol < 1.001 * expected,
            "{vol} vs {expected}"
        );
    }
}
