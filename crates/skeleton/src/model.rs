//! The immutable model: joints in topological order, ranges, inertia, body points, spheres.
//!
//! A model is compiled once, by [`ModelBuilder`] or [`crate::body::build_body`], and never
//! changes afterwards; per-evaluation buffers live in [`crate::Data`].

use glam::{DAffine3, DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::anthropometry::Anthropometry;
use crate::error::SkeletonError;

/// Marker for "no parent" in [`Model::parents`].
pub const NO_PARENT: usize = usize::MAX;

/// How a joint moves along its local z axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum JointKind {
    /// Rotation `Rz(q)` about the local z axis (q in radians).
    Revolute,
    /// Translation `Tz(q)` along the local z axis (q in metres).
    Prismatic,
}

/// One DOF as the builder receives it, described in the world frame of the zero posture.
#[derive(Debug, Clone)]
pub struct Joint {
    /// Unique DOF name, e.g. `r_elbow_flexion`.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Parent joint index (must be smaller than this joint's index), or `None` for a root.
    pub parent: Option<usize>,
    /// Joint centre in the world frame at `q = 0` (m).
    pub origin_in_world: DVec3,
    /// Unit joint axis in the world frame at `q = 0`; positive `q` turns right-handedly about it.
    pub axis_in_world: DVec3,
    /// Lower limit (rad or m).
    pub lower: f64,
    /// Upper limit (rad or m).
    pub upper: f64,
    /// Neutral (rest) value, within the limits.
    pub neutral: f64,
    /// Where the range comes from (source and row).
    pub range_source: String,
}

/// A named point rigidly attached to a joint frame: a hot point, a marker, a contact point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyPoint {
    /// Unique point name, e.g. `r_index_tip`.
    pub name: String,
    /// Joint (frame) index the point is attached to.
    pub joint: usize,
    /// Position in that joint's frame (m).
    pub point_in_joint: DVec3,
}

/// A collision sphere rigidly attached to a joint frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionSphere {
    /// Joint (frame) index the sphere moves with.
    pub joint: usize,
    /// Centre in that joint's frame (m).
    pub center_in_joint: DVec3,
    /// Radius (m).
    pub radius_m: f64,
}

/// An anatomical segment: a named rigid body carried by one joint frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Segment name, e.g. `r_forearm`.
    pub name: String,
    /// The joint whose frame the segment is attached to.
    pub joint: usize,
}

/// The shape of a joint's constant transform, for composing it without a full product.
///
/// Most DH joints turn their frame by a multiple of 90 degrees: every column of the rotation
/// is a coordinate axis of the parent's frame, up to its sign, so `parent * fixed` permutes
/// and negates the parent's columns instead of multiplying (the same values: the products by
/// 0 and 1 that a full product would add change nothing but the sign of a zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FixedForm {
    /// Column `k` of the rotation is `sign[k]` times the parent's axis `axis[k]`; the
    /// translation is zero (`along == 3`), along the parent's axis `along` only (`0..3`), or
    /// any (`along == 4`).
    Axes {
        axis: [u8; 3],
        sign: [f64; 3],
        along: u8,
    },
    /// Any other rotation.
    General,
}

impl FixedForm {
    /// The form of `fixed`.
    pub(crate) fn of(fixed: &DAffine3) -> FixedForm {
        let cols = [
            fixed.matrix3.x_axis,
            fixed.matrix3.y_axis,
            fixed.matrix3.z_axis,
        ];
        let mut axis = [0u8; 3];
        let mut sign = [0.0; 3];
        for (k, c) in cols.iter().enumerate() {
            let v = c.to_array();
            let Some(j) = v.iter().position(|x| *x == 1.0 || *x == -1.0) else {
                return FixedForm::General;
            };
            if v.iter().enumerate().any(|(i, x)| i != j && *x != 0.0) {
                return FixedForm::General;
            }
            axis[k] = j as u8;
            sign[k] = v[j];
        }
        let t = fixed.translation.to_array();
        let along = match t.iter().filter(|x| **x != 0.0).count() {
            0 => 3,
            1 => t.iter().position(|x| *x != 0.0).unwrap_or(0) as u8,
            _ => 4,
        };
        FixedForm::Axes { axis, sign, along }
    }
}

/// The compiled, immutable human (or sample) model.
///
/// Per-joint arrays all have length [`Model::nv`] and are indexed by joint (= DOF) index.
#[derive(Debug, Clone)]
pub struct Model {
    /// DOF names, unique.
    pub dof_names: Vec<String>,
    /// Joint kinds.
    pub kinds: Vec<JointKind>,
    /// Parent joint index, [`NO_PARENT`] for a root; `parents[i] < i`.
    pub parents: Vec<usize>,
    /// Constant part of each DH joint: the transform from the parent joint's frame (or the
    /// world, for a root) to this joint's frame at `q_i = 0`. The joint's motion `Rz(q)` or
    /// `Tz(q)` is applied after it: `parent_from_joint(q) = parent_from_joint_zero * Rz(q)`.
    pub parent_from_joint_zero: Vec<DAffine3>,
    /// World transform of every joint frame in the zero posture (`q = 0`).
    pub world_from_joint_zero: Vec<DAffine3>,
    /// How each `parent_from_joint_zero` composes in forward kinematics (derived from it
    /// when the model is built; the model is immutable).
    pub(crate) fixed_forms: Vec<FixedForm>,
    /// Lower limits (rad or m).
    pub lower: Vec<f64>,
    /// Upper limits (rad or m).
    pub upper: Vec<f64>,
    /// Neutral posture `q_N` (rad or m).
    pub neutral: Vec<f64>,
    /// Source of each range (publication and table row).
    pub range_sources: Vec<String>,
    /// Mass carried by each joint frame (kg); zero for the intermediate frames of multi-DOF
    /// joints.
    pub mass_kg: Vec<f64>,
    /// Centre of mass of the carried body in the joint frame (m).
    pub com_in_joint: Vec<DVec3>,
    /// Rotational inertia of the carried body about its centre of mass, in the joint frame
    /// (kg·m²).
    pub inertia_com_in_joint: Vec<DMat3>,
    /// Passive joint stiffness `K` of the paper's term `K (q - q_N)` (N·m/rad or N/m).
    pub stiffness: Vec<f64>,
    /// Children lists (joint indices), derived from `parents`.
    pub children: Vec<Vec<usize>>,
    /// For each joint, the anatomical segment index whose frame it is or leads to (the
    /// segment that owns joint frame `i`).
    pub segment_of_joint: Vec<usize>,
    /// Anatomical segments.
    pub segments: Vec<Segment>,
    /// Named body points.
    pub points: Vec<BodyPoint>,
    /// Collision spheres.
    pub spheres: Vec<CollisionSphere>,
    /// Sphere index pairs checked for self-collision: all pairs except those on the same or
    /// on adjacent segments (segment-tree distance at most 2 through the shoulder girdle and
    /// spine, see [`ModelBuilder::build`]).
    pub collision_pairs: Vec<(u16, u16)>,
    /// The anthropometric spec the model was built from, if any.
    pub anthropometry: Option<Anthropometry>,
    /// Standing height of the zero posture (m): highest body point minus lowest.
    pub stature_m: f64,
    /// Number of leading DOF that form a floating base (6 for the body's free pelvis, 0 for a
    /// fixed-base model). They are not anatomical joints: comfort measures leave them out.
    pub floating_base_dofs: usize,
}

impl Model {
    /// Number of DOF (= length of `q` and of `qd`).
    pub fn nv(&self) -> usize {
        self.dof_names.len()
    }

    /// Total mass (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.mass_kg.iter().sum()
    }

    /// Index of a DOF by name.
    pub fn dof_index(&self, name: &str) -> Result<usize, SkeletonError> {
        self.dof_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| SkeletonError::UnknownName {
                kind: "DOF",
                name: name.to_owned(),
            })
    }

    /// Index of a named body point.
    pub fn point_index(&self, name: &str) -> Result<usize, SkeletonError> {
        self.points
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| SkeletonError::UnknownName {
                kind: "point",
                name: name.to_owned(),
            })
    }

    /// Index of a segment by name.
    pub fn segment_index(&self, name: &str) -> Result<usize, SkeletonError> {
        self.segments
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| SkeletonError::UnknownName {
                kind: "segment",
                name: name.to_owned(),
            })
    }

    /// The zero posture (all DOF at zero), a fresh vector.
    pub fn zero_posture(&self) -> Vec<f64> {
        vec![0.0; self.nv()]
    }

    /// Whether `ancestor` is `joint` or lies on the path from `joint` to the root.
    pub fn is_ancestor_or_self(&self, ancestor: usize, joint: usize) -> bool {
        let mut j = joint;
        while j != NO_PARENT {
            if j == ancestor {
                return true;
            }
            j = self.parents[j];
        }
        false
    }

    /// Number of DOF whose names mark them as hand DOF (`l_`/`r_` thumb or finger joints).
    pub fn hand_dof_count(&self) -> usize {
        const FINGERS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];
        self.dof_names
            .iter()
            .filter(|n| FINGERS.iter().any(|f| n.contains(f)))
            .count()
    }

    /// Returns a copy of this model with the given stiffness vector (a new model; the original
    /// is untouched).
    pub fn with_stiffness(&self, stiffness: &[f64]) -> Result<Model, SkeletonError> {
        if stiffness.len() != self.nv() {
            return Err(SkeletonError::DimensionMismatch {
                what: "stiffness",
                got: stiffness.len(),
                expected: self.nv(),
            });
        }
        if let Some(bad) = stiffness.iter().find(|k| !k.is_finite() || **k < 0.0) {
            return Err(SkeletonError::InvalidModel(format!(
                "stiffness must be finite and non-negative, got {bad}"
            )));
        }
        let mut m = self.clone();
        m.stiffness = stiffness.to_vec();
        Ok(m)
    }
}

/// A rigid body given in the world frame of the zero posture, for the builder.
#[derive(Debug, Clone)]
pub(crate) struct Body {
    pub mass_kg: f64,
    pub com_in_world: DVec3,
    pub inertia_com_in_world: DMat3,
}

/// Builds a [`Model`] from joints, bodies, points and spheres given in the world frame of the
/// zero posture. Joint frames are placed at the joint centres with z along the joint axis.
#[derive(Debug, Clone, Default)]
pub struct ModelBuilder {
    pub(crate) joints: Vec<Joint>,
    /// Optional explicit world frame for a joint (used when reducing a model); `None` lets
    /// the builder choose the x axis.
    pub(crate) frames: Vec<Option<DAffine3>>,
    pub(crate) stiffness: Vec<f64>,
    pub(crate) bodies: Vec<Vec<Body>>,
    pub(crate) segments: Vec<(String, usize)>,
    pub(crate) points: Vec<(String, usize, DVec3)>,
    pub(crate) spheres: Vec<(usize, DVec3, f64)>,
    pub(crate) floating_base_dofs: usize,
}

impl ModelBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a joint (one DOF) and returns its index.
    pub fn add_joint(&mut self, joint: Joint) -> usize {
        self.joints.push(joint);
        self.frames.push(None);
        self.stiffness.push(0.0);
        self.bodies.push(Vec::new());
        self.joints.len() - 1
    }

    /// Index of the most recently added joint with this name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().rposition(|j| j.name == name)
    }

    /// Attaches a rigid body to joint `joint`: mass (kg), centre of mass in the world frame of
    /// the zero posture, and the principal moments of inertia about the centre of mass
    /// (kg·m²) along the orthonormal columns of `axes_in_world`.
    pub fn add_body(
        &mut self,
        joint: usize,
        mass_kg: f64,
        com_in_world: DVec3,
        principal_moments: DVec3,
        axes_in_world: DMat3,
    ) {
        let inertia =
            axes_in_world * DMat3::from_diagonal(principal_moments) * axes_in_world.transpose();
        self.bodies[joint].push(Body {
            mass_kg,
            com_in_world,
            inertia_com_in_world: inertia,
        });
    }

    /// Attaches a rigid body to joint `joint` with its full inertia tensor about the centre of
    /// mass, in the world frame of the zero posture (kg·m²; symmetric).
    pub fn add_body_inertia(
        &mut self,
        joint: usize,
        mass_kg: f64,
        com_in_world: DVec3,
        inertia_com_in_world: DMat3,
    ) {
        self.bodies[joint].push(Body {
            mass_kg,
            com_in_world,
            inertia_com_in_world,
        });
    }

    /// Names the anatomical segment carried by `joint`'s frame.
    pub fn add_segment(&mut self, name: &str, joint: usize) {
        self.segments.push((name.to_owned(), joint));
    }

    /// Adds a named point, given in the world frame of the zero posture, attached to `joint`.
    pub fn add_point(&mut self, name: &str, joint: usize, point_in_world: DVec3) {
        self.points.push((name.to_owned(), joint, point_in_world));
    }

    /// Adds a collision sphere, centre given in the world frame of the zero posture.
    pub fn add_sphere(&mut self, joint: usize, center_in_world: DVec3, radius_m: f64) {
        self.spheres.push((joint, center_in_world, radius_m));
    }

    /// Declares the first `n` DOF a floating base (see [`Model::floating_base_dofs`]).
    pub fn set_floating_base(&mut self, n: usize) {
        self.floating_base_dofs = n;
    }

    /// Sets the passive stiffness of a joint (N·m/rad).
    pub fn set_stiffness(&mut self, joint: usize, k: f64) {
        self.stiffness[joint] = k;
    }

    /// Compiles the model.
    ///
    /// Checks: parents precede children, axes are unit-length, names are unique, limits are
    /// ordered and contain the neutral value, every number is finite. Collision pairs exclude
    /// spheres on the same segment and on segments at most two steps apart in the segment tree.
    pub fn build(self) -> Result<Model, SkeletonError> {
        let n = self.joints.len();
        let bad = |msg: String| Err(SkeletonError::InvalidModel(msg));
        let mut world = Vec::with_capacity(n);
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent
                && p >= i
            {
                return bad(format!("joint {} has parent {p} >= its index {i}", j.name));
            }
            if !(j.axis_in_world.is_finite() && (j.axis_in_world.length() - 1.0).abs() < 1e-9) {
                return bad(format!("joint {} axis is not a unit vector", j.name));
            }
            if !j.origin_in_world.is_finite() {
                return bad(format!("joint {} origin is not finite", j.name));
            }
            if !(j.lower.is_finite() && j.upper.is_finite() && j.neutral.is_finite())
                || j.lower > j.upper
                || j.neutral < j.lower
                || j.neutral > j.upper
            {
                return bad(format!(
                    "joint {} has bad limits [{}, {}] or neutral {}",
                    j.name, j.lower, j.upper, j.neutral
                ));
            }
            if self.joints[..i].iter().any(|o| o.name == j.name) {
                return bad(format!("duplicate DOF name {}", j.name));
            }
            let frame = match self.frames[i] {
                Some(f) => f,
                None => frame_with_z(j.origin_in_world, j.axis_in_world),
            };
            world.push(frame);
        }
        let parents: Vec<usize> = self
            .joints
            .iter()
            .map(|j| j.parent.unwrap_or(NO_PARENT))
            .collect();
        let parent_from_joint_zero: Vec<DAffine3> = (0..n)
            .map(|i| match parents[i] {
                NO_PARENT => world[i],
                p => world[p].inverse() * world[i],
            })
            .collect();
        let mut children = vec![Vec::new(); n];
        for i in 0..n {
            if parents[i] != NO_PARENT {
                children[parents[i]].push(i);
            }
        }
        // Merge the bodies of each joint into one rigid body, expressed in the joint frame.
        let mut mass_kg = vec![0.0; n];
        let mut com_in_joint = vec![DVec3::ZERO; n];
        let mut inertia_com_in_joint = vec![DMat3::ZERO; n];
        for i in 0..n {
            let bodies = &self.bodies[i];
            let m: f64 = bodies.iter().map(|b| b.mass_kg).sum();
            if !m.is_finite() || bodies.iter().any(|b| b.mass_kg < 0.0) {
                return bad(format!(
                    "joint {} has a negative or non-finite mass",
                    self.joints[i].name
                ));
            }
            if m == 0.0 {
                continue;
            }
            let c: DVec3 = bodies
                .iter()
                .map(|b| b.com_in_world * b.mass_kg)
                .sum::<DVec3>()
                / m;
            let mut inertia = DMat3::ZERO;
            for b in bodies {
                let d = b.com_in_world - c;
                // Parallel-axis theorem: I_c = I_b + m (|d|^2 1 - d d^T).
                let shift = DMat3::from_diagonal(DVec3::splat(d.length_squared())) - outer(d, d);
                inertia += b.inertia_com_in_world + shift * b.mass_kg;
            }
            let r = world[i].matrix3;
            mass_kg[i] = m;
            com_in_joint[i] = world[i].inverse().transform_point3(c);
            inertia_com_in_joint[i] = r.transpose() * inertia * r;
        }
        // Segments: every joint frame belongs to the segment of its nearest ancestor-or-self
        // that carries a named segment.
        let mut segment_at = vec![NO_PARENT; n];
        let mut segments = Vec::new();
        for (name, j) in &self.segments {
            if *j >= n {
                return bad(format!("segment {name} on joint {j} out of range"));
            }
            segment_at[*j] = segments.len();
            segments.push(Segment {
                name: name.clone(),
                joint: *j,
            });
        }
        let mut segment_of_joint = vec![NO_PARENT; n];
        for i in 0..n {
            segment_of_joint[i] = if segment_at[i] != NO_PARENT {
                segment_at[i]
            } else if parents[i] != NO_PARENT {
                segment_of_joint[parents[i]]
            } else {
                NO_PARENT
            };
        }
        let points: Vec<BodyPoint> = self
            .points
            .iter()
            .map(|(name, j, p)| BodyPoint {
                name: name.clone(),
                joint: *j,
                point_in_joint: world[*j].inverse().transform_point3(*p),
            })
            .collect();
        for (i, p) in points.iter().enumerate() {
            if points[..i].iter().any(|o| o.name == p.name) {
                return bad(format!("duplicate point name {}", p.name));
            }
        }
        let spheres: Vec<CollisionSphere> = self
            .spheres
            .iter()
            .map(|(j, c, r)| CollisionSphere {
                joint: *j,
                center_in_joint: world[*j].inverse().transform_point3(*c),
                radius_m: *r,
            })
            .collect();
        // Segment tree: parent segment of each segment.
        let seg_parent: Vec<usize> = segments
            .iter()
            .map(|s| {
                let p = parents[s.joint];
                if p == NO_PARENT {
                    NO_PARENT
                } else {
                    segment_of_joint[p]
                }
            })
            .collect();
        let seg_dist_le2 = |a: usize, b: usize| -> bool {
            if a == NO_PARENT || b == NO_PARENT {
                return a == b;
            }
            let up = |s: usize| {
                if s == NO_PARENT {
                    NO_PARENT
                } else {
                    seg_parent[s]
                }
            };
            a == b
                || up(a) == b
                || up(b) == a
                || (up(a) != NO_PARENT && up(a) == up(b))
                || up(up(a)) == b
                || up(up(b)) == a
        };
        let mut collision_pairs = Vec::new();
        for a in 0..spheres.len() {
            for b in (a + 1)..spheres.len() {
                let sa = segment_of_joint[spheres[a].joint];
                let sb = segment_of_joint[spheres[b].joint];
                if !seg_dist_le2(sa, sb) {
                    collision_pairs.push((a as u16, b as u16));
                }
            }
        }
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let z = world[p.joint].transform_point3(p.point_in_joint).z;
                (lo.min(z), hi.max(z))
            });
        let stature_m = if points.is_empty() { 0.0 } else { hi - lo };
        Ok(Model {
            dof_names: self.joints.iter().map(|j| j.name.clone()).collect(),
            kinds: self.joints.iter().map(|j| j.kind).collect(),
            parents,
            fixed_forms: parent_from_joint_zero.iter().map(FixedForm::of).collect(),
            parent_from_joint_zero,
            world_from_joint_zero: world,
            lower: self.joints.iter().map(|j| j.lower).collect(),
            upper: self.joints.iter().map(|j| j.upper).collect(),
            neutral: self.joints.iter().map(|j| j.neutral).collect(),
            range_sources: self.joints.iter().map(|j| j.range_source.clone()).collect(),
            mass_kg,
            com_in_joint,
            inertia_com_in_joint,
            stiffness: self.stiffness,
            children,
            segment_of_joint,
            segments,
            points,
            spheres,
            collision_pairs,
            anthropometry: None,
            stature_m,
            floating_base_dofs: self.floating_base_dofs.min(n),
        })
    }
}

/// Outer product `a b^T`.
pub(crate) fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// A frame at `origin` whose z axis is `z` and whose x axis is the world's forward axis (+X)
/// made perpendicular to z (or the world's up axis where z is along X).
fn frame_with_z(origin: DVec3, z: DVec3) -> DAffine3 {
    let reference = if z.x.abs() > 0.9 { DVec3::Z } else { DVec3::X };
    let x = (reference - z * reference.dot(z)).normalize();
    let y = z.cross(x);
    DAffine3 {
        matrix3: DMat3::from_cols(x, y, z),
        translation: origin,
    }
}
