//! An OpenSim model as a skeleton [`Model`]: one DOF per moving transform axis, bodies on the
//! joint frames that carry them, the ground turned so that gravity points down the world's `-z`;
//! and the map from the free coordinates `q` (what motion files and callers use) to the axes.
//!
//! Conventions. OpenSim's ground frame `G` is mapped to the world by one rotation
//! `world_from_ground` chosen so that the document's gravity points along `-z` (OpenSim's
//! usual `-y` gravity gives a rotation of +90 degrees about x). A joint places its frame `F`
//! on the parent body and `M` on the child; `X_GC = X_GP * X_PF * X_FM(q) * X_CM^-1`, where
//! `X_FM` is a translation along the F-axes of `translation1..3`, followed by the rotations
//! `rotation1..3`, each about its axis in the frame turned by the rotations before it.
//! Orientations are body-fixed X-Y-Z angles.
//!
//! Coordinates and axes. Every transform axis reading a coordinate whose function is not
//! constant becomes a revolute (rotation) or prismatic (translation) DOF of the skeleton
//! ([`OsimModel::drives`]): its value is `q_a = h(q_c) = f(g(q_c))` of one free coordinate
//! `q_c`, with `f` the axis's function (any of [`Function`]) and `g` the function of the
//! `CoordinateCouplerConstraint` setting the coordinate the axis reads (the identity when that
//! coordinate is free). A `LinearFunction` of slope +1 or -1 is `q_a = q` with the sign and
//! intercept in the DOF's frame, so a model with no coupling has one DOF per free coordinate,
//! in the same order and equal to it ([`OsimModel::direct`]). A coordinate may drive several
//! axes. Locked coordinates (and dependents of locked ones) and `Constant` axes are fixed.
//! With `J = dq_a/dq` (one nonzero per row, `h'`): speeds `qd_a = J qd`, accelerations
//! `qdd_a = J qdd + h'' qd^2`, generalized forces `tau = J^T tau_a` (virtual work; the
//! coupler's constraint force does no work along `q`) and moment arms `r = -dL/dq = J^T r_a`.
//! A coordinate set by an enforced coupler is not free (not in [`OsimModel::coordinates`]);
//! motion-file columns for it are not read. Refused, named: two independent coordinates,
//! a coupler's dependent coordinate locked or set twice, a coupler reading another's dependent
//! (chains and cycles), a `scale_factor` other than 1, an axis reading two coordinates.
use std::collections::{HashMap, HashSet};

use glam::{DAffine3, DMat3, DQuat, DVec3};
use skeleton::{Data, Joint, JointKind, Model, ModelBuilder};

use crate::document::{CoordinateDoc, CouplerDoc, Document, Offset, TRANSFORM_AXES};
use crate::error::{OsimError, Result};
use crate::function::Function;

/// Where a body sits: on a DOF's frame, or fixed in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFrame {
    /// The joint (DOF) frame carrying the body, `None` for bodies fixed to the ground.
    pub joint: Option<usize>,
    /// Transform from the body frame to that joint frame (or to the world).
    pub carrier_from_body: DAffine3,
}

/// What one of the skeleton's DOFs (a moving transform axis) is, as a function of the free
/// coordinates: `q_axis = function(coupler(q[coordinate]))`, the coupler being a
/// `CoordinateCouplerConstraint`'s function when the axis reads a dependent coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisDrive {
    /// Index of the free coordinate the axis moves with (into [`OsimModel::coordinates`]).
    pub coordinate: usize,
    /// The coupler's function from the free coordinate to the dependent one the axis reads,
    /// `None` when the axis reads the free coordinate itself.
    pub coupler: Option<Function>,
    /// The axis's value (rad or m) as a function of the coordinate it reads; `x` itself for
    /// a `LinearFunction` of slope +1 or -1 (the sign and intercept are in the DOF's frame).
    pub function: Function,
}

impl AxisDrive {
    /// `(h(x), h'(x), h''(x))` of `h = function o coupler` at the free coordinate `x`.
    pub fn evaluate(&self, x: f64) -> (f64, f64, f64) {
        let (u, du, ddu) = match &self.coupler {
            Some(g) => g.value_slope_curvature(x),
            None => (x, 1.0, 0.0),
        };
        if self.function.is_identity() {
            return (u, du, ddu);
        }
        let (v, dv, ddv) = self.function.value_slope_curvature(u);
        (v, dv * du, ddv * du * du + dv * ddu)
    }

    /// Whether the axis's value is the free coordinate itself.
    pub fn is_direct(&self) -> bool {
        self.coupler.is_none() && self.function.is_identity()
    }
}

/// A coordinate set by an enforced `CoordinateCouplerConstraint`: not free, its value is
/// `function(q[independent])`.
#[derive(Debug, Clone, PartialEq)]
pub struct DependentCoordinate {
    /// The dependent coordinate's name.
    pub name: String,
    /// Index of the free coordinate it follows.
    pub independent: usize,
    /// `dependent = function(independent)`.
    pub function: Function,
    /// The dependent coordinate's range (moving path points clamp it to this).
    pub range: (f64, f64),
}

/// Where a document coordinate's value comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinateSource {
    /// Free coordinate `i`: `q[i]`.
    Free(usize),
    /// Locked at its default value (or following a locked independent coordinate).
    Fixed(f64),
    /// Dependent coordinate `k` of [`OsimModel::dependents`].
    Dependent(usize),
}

/// The imported model: a skeleton [`Model`] and where every OpenSim body sits on it.
#[derive(Debug, Clone)]
pub struct OsimModel {
    /// The document it was built from.
    pub document: Document,
    /// The kinematic and inertial model: one DOF per moving transform axis (equal to one
    /// DOF per free coordinate, in the same order, when nothing is coupled).
    pub model: Model,
    /// Per document body: its carrier frame.
    pub bodies: Vec<BodyFrame>,
    /// Per document body: its world transform at `q = 0`.
    pub world_from_body_zero: Vec<DAffine3>,
    /// The rotation from OpenSim's ground frame to the world.
    pub world_from_ground: DAffine3,
    /// `|gravity| / skeleton::GRAVITY_MPS2`: the document's gravity relative to the one the
    /// skeleton's dynamics use (gravity torques scale with it).
    pub gravity_scale: f64,
    /// Names of the free coordinates (what motion files map to); equal to
    /// `model.dof_names` when nothing is coupled.
    pub coordinates: Vec<String>,
    /// Per free coordinate: rotational (rad) or translational (m).
    pub coordinate_rotational: Vec<bool>,
    /// Per free coordinate: its range `[lower, upper]`.
    pub coordinate_ranges: Vec<(f64, f64)>,
    /// Per skeleton DOF: the free coordinate and function moving it.
    pub drives: Vec<AxisDrive>,
    /// Coordinates set by coordinate couplers.
    pub dependents: Vec<DependentCoordinate>,
    /// Every document coordinate by name and where its value comes from.
    pub sources: Vec<(String, CoordinateSource)>,
    /// Whether DOF `i` is free coordinate `i` itself for every `i` (no coupling).
    pub direct: bool,
}

/// Body-fixed X-Y-Z rotation.
pub fn body_fixed_xyz(a: DVec3) -> DMat3 {
    DMat3::from_rotation_x(a.x) * DMat3::from_rotation_y(a.y) * DMat3::from_rotation_z(a.z)
}

fn offset_transform(o: &Offset) -> DAffine3 {
    DAffine3::from_mat3_translation(body_fixed_xyz(o.orientation), o.translation)
}

/// The rotation taking the unit gravity direction to `-z` (the world's down).
fn world_from_ground(gravity: DVec3) -> DAffine3 {
    let g = gravity.length();
    if !(g > 1e-9) {
        return DAffine3::from_rotation_x(std::f64::consts::FRAC_PI_2);
    }
    let from = gravity / g;
    if (from - DVec3::NEG_Y).length() < 1e-12 {
        return DAffine3::from_rotation_x(std::f64::consts::FRAC_PI_2);
    }
    DAffine3::from_quat(DQuat::from_rotation_arc(from, DVec3::NEG_Z))
}

/// What an axis reading a coordinate reads: a constant, or a free coordinate through the
/// coupler that sets it.
enum Resolved<'d> {
    Fixed(f64),
    Free(&'d CoordinateDoc, Option<&'d Function>),
}

/// The document's coordinates and its enforced couplers, checked.
struct Couplings<'d> {
    all: Vec<&'d CoordinateDoc>,
    couplers: &'d [CouplerDoc],
    /// The first coordinate of each name.
    by_name: HashMap<&'d str, &'d CoordinateDoc>,
    /// The coupler setting each dependent coordinate.
    by_dependent: HashMap<&'d str, &'d CouplerDoc>,
}

impl<'d> Couplings<'d> {
    fn new(document: &'d Document) -> Result<Couplings<'d>> {
        let all: Vec<&CoordinateDoc> = document
            .joints
            .iter()
            .flat_map(|j| &j.coordinates)
            .collect();
        let mut by_name = HashMap::new();
        for c in &all {
            by_name.entry(c.name.as_str()).or_insert(*c);
        }
        let mut this = Couplings {
            all,
            couplers: &document.couplers,
            by_name,
            by_dependent: HashMap::new(),
        };
        let mut dependent: HashSet<&str> = HashSet::new();
        for c in this.couplers {
            let named = |n: &str| {
                this.find(n).ok_or_else(|| {
                    OsimError::Invalid(format!(
                        "coordinate coupler {:?} names the coordinate {n:?}, which no joint has",
                        c.name
                    ))
                })
            };
            let dep = named(&c.dependent)?;
            named(&c.independent)?;
            if c.dependent == c.independent {
                return Err(OsimError::Unsupported(format!(
                    "coordinate coupler {:?} couples {:?} to itself (a cycle)",
                    c.name, c.dependent
                )));
            }
            if dep.locked {
                return Err(OsimError::Unsupported(format!(
                    "coordinate coupler {:?} sets the locked coordinate {:?}",
                    c.name, c.dependent
                )));
            }
            if !dependent.insert(&c.dependent) {
                return Err(OsimError::Unsupported(format!(
                    "the coordinate {:?} is set by two coordinate couplers",
                    c.dependent
                )));
            }
        }
        this.by_dependent = this
            .couplers
            .iter()
            .map(|c| (c.dependent.as_str(), c))
            .collect();
        for c in this.couplers {
            if dependent.contains(c.independent.as_str()) {
                return Err(OsimError::Unsupported(format!(
                    "coordinate coupler {:?} reads {:?}, which another coupler sets (chained or cyclic couplers)",
                    c.name, c.independent
                )));
            }
        }
        Ok(this)
    }

    fn find(&self, name: &str) -> Option<&'d CoordinateDoc> {
        self.by_name.get(name).copied()
    }

    fn coupler(&self, dependent: &str) -> Option<&'d CouplerDoc> {
        self.by_dependent.get(dependent).copied()
    }

    fn is_free(&self, c: &CoordinateDoc) -> bool {
        !c.locked && self.coupler(&c.name).is_none()
    }

    fn resolve(&self, name: &str) -> Resolved<'d> {
        if let Some(k) = self.coupler(name)
            && let Some(ind) = self.find(&k.independent)
        {
            return if ind.locked {
                Resolved::Fixed(k.function.value(ind.default_value))
            } else {
                Resolved::Free(ind, Some(&k.function))
            };
        }
        match self.find(name) {
            Some(c) if !c.locked => Resolved::Free(c, None),
            Some(c) => Resolved::Fixed(c.default_value),
            None => Resolved::Fixed(0.0),
        }
    }

    /// The dependent coordinates and where every coordinate's value comes from.
    fn sources(
        &self,
        coordinates: &[String],
    ) -> (Vec<DependentCoordinate>, Vec<(String, CoordinateSource)>) {
        let mut dependents = Vec::new();
        let mut sources: Vec<(String, CoordinateSource)> = Vec::new();
        let index: HashMap<&str, usize> = coordinates
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i))
            .collect();
        let mut seen: HashSet<&str> = HashSet::new();
        for c in &self.all {
            if !seen.insert(c.name.as_str()) {
                continue;
            }
            let source = match self.resolve(&c.name) {
                Resolved::Fixed(v) => CoordinateSource::Fixed(v),
                Resolved::Free(free, None) => match index.get(free.name.as_str()).copied() {
                    Some(i) => CoordinateSource::Free(i),
                    None => CoordinateSource::Fixed(free.default_value),
                },
                Resolved::Free(free, Some(g)) => match index.get(free.name.as_str()).copied() {
                    Some(i) => {
                        dependents.push(DependentCoordinate {
                            name: c.name.clone(),
                            independent: i,
                            function: g.clone(),
                            range: c.range,
                        });
                        CoordinateSource::Dependent(dependents.len() - 1)
                    }
                    None => CoordinateSource::Fixed(g.value(free.default_value)),
                },
            };
            sources.push((c.name.clone(), source));
        }
        (dependents, sources)
    }
}

/// Limits and neutral value of a coupled axis: the least and greatest of its values at 65
/// points over the free coordinate's range and at the neutral value (they bound nothing in
/// this crate; the skeleton needs finite ordered limits). `None` when a value is not finite.
fn axis_limits(drive: &AxisDrive, lower: f64, upper: f64, neutral: f64) -> Option<(f64, f64, f64)> {
    let n = drive.evaluate(neutral).0;
    let (mut lo, mut hi) = (n, n);
    for k in 0..=64 {
        let x = lower + (upper - lower) * (k as f64 / 64.0);
        let v = drive.evaluate(x).0;
        if !v.is_finite() {
            return None;
        }
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo.is_finite() && hi.is_finite() && n.is_finite()).then_some((lo, hi, n))
}

impl OsimModel {
    /// Builds the model from a parsed document.
    ///
    /// Errors: a joint tree that is not a tree rooted at the ground, a transform axis reading
    /// two coordinates, a coordinate driving no axis, a coupler whose dependent coordinate is
    /// locked, set by two couplers or read by another coupler (chains and cycles), or a model
    /// the skeleton builder refuses.
    pub fn from_document(document: Document) -> Result<OsimModel> {
        let nb = document.bodies.len();
        let wfg = world_from_ground(document.gravity);
        let mut world_from_body: Vec<Option<DAffine3>> = vec![None; nb];
        let mut carrier: Vec<Option<Option<usize>>> = vec![None; nb];
        world_from_body[0] = Some(wfg);
        carrier[0] = Some(None);
        let mut builder = ModelBuilder::new();
        let couplings = Couplings::new(&document)?;
        let mut coordinates: Vec<String> = Vec::new();
        let mut drives: Vec<AxisDrive> = Vec::new();
        let mut dof_names: HashSet<String> = HashSet::new();
        let mut coordinate_index: HashMap<String, usize> = HashMap::new();
        let mut done = vec![false; document.joints.len()];
        let mut child_seen = vec![false; nb];
        for j in &document.joints {
            if j.child.body == 0 || child_seen[j.child.body] {
                return Err(OsimError::Unsupported(format!(
                    "joint {:?}: a body with two parent joints, or the ground as a child (closed loops)",
                    j.name
                )));
            }
            child_seen[j.child.body] = true;
        }
        // Joints in topological order: repeatedly place joints whose parent is placed.
        loop {
            let mut progressed = false;
            for (k, j) in document.joints.iter().enumerate() {
                if done[k] {
                    continue;
                }
                let Some(wp) = world_from_body[j.parent.body] else {
                    continue;
                };
                let mut last = carrier[j.parent.body].flatten();
                let mut frame = wp * offset_transform(&j.parent);
                let order = [3usize, 4, 5, 0, 1, 2];
                for &ai in &order {
                    let axis = &j.axes[ai];
                    let rotational = ai < 3;
                    let constant = |v: f64, frame: DAffine3| -> DAffine3 {
                        if rotational {
                            frame * DAffine3::from_axis_angle(axis.axis, v)
                        } else {
                            frame * DAffine3::from_translation(axis.axis * v)
                        }
                    };
                    if axis.coordinates.len() > 1 {
                        return Err(OsimError::Unsupported(format!(
                            "transform axis {ai} of joint {:?} reads {} coordinates",
                            j.name,
                            axis.coordinates.len()
                        )));
                    }
                    let Some(cname) = axis.coordinates.first() else {
                        if !axis.function.is_constant() {
                            return Err(OsimError::Invalid(format!(
                                "a transform axis of joint {:?} has a non-constant function of no coordinate",
                                j.name
                            )));
                        }
                        frame = constant(axis.function.value(0.0), frame);
                        continue;
                    };
                    let coord =
                        j.coordinates
                            .iter()
                            .find(|c| &c.name == cname)
                            .ok_or_else(|| {
                                OsimError::Invalid(format!(
                                    "coordinate {cname:?} not in joint {:?}",
                                    j.name
                                ))
                            })?;
                    let unit = match axis.function {
                        Function::Linear { slope, intercept } if slope == 1.0 || slope == -1.0 => {
                            Some((slope, intercept))
                        }
                        _ => None,
                    };
                    // An axis that is the coordinate itself must have its kind.
                    if unit.is_some() && coord.rotational != rotational {
                        return Err(OsimError::Invalid(format!(
                            "coordinate {cname:?} drives a {} axis but is {}",
                            if rotational {
                                "rotation"
                            } else {
                                "translation"
                            },
                            if coord.rotational {
                                "rotational"
                            } else {
                                "translational"
                            }
                        )));
                    }
                    let (free, coupler) = match couplings.resolve(cname) {
                        Resolved::Fixed(v) => {
                            frame = constant(axis.function.value(v), frame);
                            continue;
                        }
                        Resolved::Free(free, coupler) => (free, coupler),
                    };
                    if axis.function.is_constant() {
                        frame = constant(axis.function.value(0.0), frame);
                        continue;
                    }
                    let (direction, function) = match unit {
                        Some((slope, intercept)) => {
                            frame = constant(intercept, frame);
                            (
                                axis.axis * slope,
                                Function::Linear {
                                    slope: 1.0,
                                    intercept: 0.0,
                                },
                            )
                        }
                        None => (axis.axis, axis.function.clone()),
                    };
                    let ci = *coordinate_index
                        .entry(free.name.clone())
                        .or_insert_with(|| {
                            coordinates.push(free.name.clone());
                            coordinates.len() - 1
                        });
                    let drive = AxisDrive {
                        coordinate: ci,
                        coupler: coupler.cloned(),
                        function,
                    };
                    let (lower, upper) = free.range;
                    let neutral = free.default_value.clamp(lower, upper);
                    let (lower, upper, neutral) = if drive.is_direct() {
                        (lower, upper, neutral)
                    } else {
                        axis_limits(&drive, lower, upper, neutral).ok_or_else(|| {
                            OsimError::Invalid(format!(
                                "transform axis {} of joint {:?} is not finite over the range of {:?}",
                                TRANSFORM_AXES[ai], j.name, free.name
                            ))
                        })?
                    };
                    let name = if drive.is_direct() && !dof_names.contains(&free.name) {
                        free.name.clone()
                    } else {
                        format!("{}/{}", j.name, TRANSFORM_AXES[ai])
                    };
                    if !dof_names.insert(name.clone()) {
                        return Err(OsimError::Invalid(format!(
                            "two transform axes are named {name:?}"
                        )));
                    }
                    let idx = builder.add_joint(Joint {
                        name,
                        kind: if rotational {
                            JointKind::Revolute
                        } else {
                            JointKind::Prismatic
                        },
                        parent: last,
                        origin_in_world: frame.translation,
                        axis_in_world: (frame.matrix3 * direction).normalize(),
                        lower,
                        upper,
                        neutral,
                        range_source: format!(
                            "OpenSim model {:?}, coordinate {}{}",
                            document.name,
                            coord.name,
                            if drive.is_direct() {
                                String::new()
                            } else {
                                format!(" through joint {} {}", j.name, TRANSFORM_AXES[ai])
                            }
                        ),
                    });
                    drives.push(drive);
                    last = Some(idx);
                }
                for c in &j.coordinates {
                    if !j.axes.iter().any(|a| a.coordinates.contains(&c.name)) {
                        return Err(OsimError::Unsupported(format!(
                            "coordinate {:?} of joint {:?} drives no transform axis",
                            c.name, j.name
                        )));
                    }
                }
                let wc = frame * offset_transform(&j.child).inverse();
                world_from_body[j.child.body] = Some(wc);
                carrier[j.child.body] = Some(last);
                done[k] = true;
                progressed = true;
            }
            if !progressed {
                break;
            }
        }
        if let Some(k) = done.iter().position(|d| !d) {
            return Err(OsimError::Invalid(format!(
                "joint {:?} is not connected to the ground",
                document.joints[k].name
            )));
        }
        let mut world_zero = Vec::with_capacity(nb);
        for (b, w) in world_from_body.iter().enumerate() {
            match w {
                Some(w) => world_zero.push(*w),
                None => {
                    return Err(OsimError::Invalid(format!(
                        "body {:?} has no joint to the ground",
                        document.bodies[b].name
                    )));
                }
            }
        }
        if drives.is_empty() {
            return Err(OsimError::Invalid(
                "the model has no free coordinate".into(),
            ));
        }
        // Free coordinates that move no axis still are coordinates (motion files list them).
        for c in couplings.all.iter().filter(|c| couplings.is_free(c)) {
            if !coordinate_index.contains_key(&c.name) {
                coordinate_index.insert(c.name.clone(), coordinates.len());
                coordinates.push(c.name.clone());
            }
        }
        let free_doc = |name: &str| couplings.find(name);
        let mut coordinate_rotational = Vec::with_capacity(coordinates.len());
        let mut coordinate_ranges = Vec::with_capacity(coordinates.len());
        for name in &coordinates {
            let c = free_doc(name)
                .ok_or_else(|| OsimError::Invalid(format!("coordinate {name:?} is in no joint")))?;
            coordinate_rotational.push(c.rotational);
            coordinate_ranges.push(c.range);
        }
        let (dependents, sources) = couplings.sources(&coordinates);
        for (b, body) in document.bodies.iter().enumerate() {
            let Some(Some(j)) = carrier[b] else { continue };
            if body.mass == 0.0 {
                continue;
            }
            let w = world_zero[b];
            let [xx, yy, zz, xy, xz, yz] = body.inertia;
            let i_body = DMat3::from_cols(
                DVec3::new(xx, xy, xz),
                DVec3::new(xy, yy, yz),
                DVec3::new(xz, yz, zz),
            );
            let r = w.matrix3;
            builder.add_body_inertia(
                j,
                body.mass,
                w.transform_point3(body.mass_center),
                r * i_body * r.transpose(),
            );
        }
        let mut named = vec![false; drives.len()];
        for (b, body) in document.bodies.iter().enumerate() {
            if let Some(Some(j)) = carrier[b]
                && !named[j]
            {
                builder.add_segment(&body.name, j);
                named[j] = true;
            }
        }
        for m in &document.markers {
            if let Some(Some(j)) = carrier[m.body] {
                builder.add_point(&m.name, j, world_zero[m.body].transform_point3(m.location));
            }
        }
        let model = builder.build()?;
        let bodies = (0..nb)
            .map(|b| {
                let joint = carrier[b].flatten();
                let carrier_from_body = match joint {
                    Some(j) => model.world_from_joint_zero[j].inverse() * world_zero[b],
                    None => world_zero[b],
                };
                BodyFrame {
                    joint,
                    carrier_from_body,
                }
            })
            .collect();
        Ok(OsimModel {
            gravity_scale: document.gravity.length() / skeleton::GRAVITY_MPS2,
            document,
            model,
            bodies,
            world_from_body_zero: world_zero,
            world_from_ground: wfg,
            direct: drives.len() == coordinates.len()
                && drives
                    .iter()
                    .enumerate()
                    .all(|(i, d)| d.coordinate == i && d.is_direct()),
            coordinates,
            coordinate_rotational,
            coordinate_ranges,
            drives,
            dependents,
            sources,
        })
    }

    /// Parses and builds a model from the text of a `.osim` document.
    pub fn from_xml(xml: &str) -> Result<OsimModel> {
        OsimModel::from_document(crate::document::parse(xml)?)
    }

    /// Reads and builds a model from a `.osim` file.
    pub fn load(path: &std::path::Path) -> Result<OsimModel> {
        let text = crate::read_text(path, crate::document::MAX_DOCUMENT_BYTES)?;
        OsimModel::from_xml(&text)
    }

    /// World transform of body `b` after forward kinematics into `data`.
    pub fn world_from_body(&self, data: &Data, b: usize) -> DAffine3 {
        let f = &self.bodies[b];
        match f.joint {
            Some(j) => data.world_from_joint[j] * f.carrier_from_body,
            None => f.carrier_from_body,
        }
    }

    /// Index of the body with this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.document.bodies.iter().position(|b| b.name == name)
    }

    /// Number of free coordinates.
    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }

    /// The skeleton's DOF values (the moving transform axes) at the coordinates `q`:
    /// `q_axes[k] = h_k(q[c_k])` (see [`AxisDrive`]). `q` has length [`Self::nq`], `q_axes`
    /// `model.nv()`.
    pub fn axis_positions(&self, q: &[f64], q_axes: &mut [f64]) {
        for (qa, d) in q_axes.iter_mut().zip(&self.drives) {
            *qa = d.evaluate(q[d.coordinate]).0;
        }
    }

    /// The skeleton's DOF positions, speeds and accelerations at coordinates `q`, speeds `qd`
    /// and accelerations `qdd`: `h(q)`, `h'(q) qd` and `h'(q) qdd + h''(q) qd^2` per axis.
    /// The three outputs (`axes`) have length `3 * model.nv()`, positions first.
    pub fn axis_state(&self, q: &[f64], qd: &[f64], qdd: &[f64], axes: &mut [f64]) {
        let nv = self.drives.len();
        let (pos, rest) = axes.split_at_mut(nv);
        let (vel, acc) = rest.split_at_mut(nv);
        for (k, d) in self.drives.iter().enumerate() {
            let c = d.coordinate;
            let (h, dh, ddh) = d.evaluate(q[c]);
            pos[k] = h;
            vel[k] = dh * qd[c];
            acc[k] = dh * qdd[c] + ddh * qd[c] * qd[c];
        }
    }

    /// `out = J^T v`, with `J = d q_axes / d q` at `q`: a generalized force (or a length
    /// derivative) over the skeleton's DOFs taken to the coordinates by virtual work.
    /// `v` has length `model.nv()`, `out` [`Self::nq`].
    pub fn to_coordinates(&self, q: &[f64], v: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (d, vk) in self.drives.iter().zip(v) {
            let c = d.coordinate;
            let dh = if d.is_direct() {
                1.0
            } else {
                d.evaluate(q[c]).1
            };
            out[c] += dh * vk;
        }
    }

    /// Forward kinematics at the coordinates `q` into `data`; `q_axes` (length
    /// `model.nv()`) receives the DOF values.
    pub fn forward_kinematics(&self, data: &mut Data, q: &[f64], q_axes: &mut [f64]) -> Result<()> {
        self.check_coordinates("q", q)?;
        self.axis_positions(q, q_axes);
        skeleton::kinematics::forward_kinematics(&self.model, data, q_axes)?;
        Ok(())
    }

    /// The value of a document coordinate (free, locked or dependent) at the coordinates
    /// `q`, and its derivative with respect to the free coordinate it moves with.
    pub fn coordinate_value(
        &self,
        source: &CoordinateSource,
        q: &[f64],
    ) -> (f64, Option<(usize, f64)>) {
        match *source {
            CoordinateSource::Free(i) => (q[i], Some((i, 1.0))),
            CoordinateSource::Fixed(v) => (v, None),
            CoordinateSource::Dependent(k) => {
                let d = &self.dependents[k];
                let (v, dv) = d.function.value_and_slope(q[d.independent]);
                (v, Some((d.independent, dv)))
            }
        }
    }

    /// Where the coordinate `name`'s value comes from, `None` when no joint has it.
    pub fn coordinate_source(&self, name: &str) -> Option<&CoordinateSource> {
        self.sources.iter().find(|(n, _)| n == name).map(|(_, s)| s)
    }

    /// Length of the scratch [`Self::inverse_dynamics`] needs: `nv` with no coupling,
    /// `5 nv` otherwise (`nv = model.nv()`).
    pub fn scratch_len(&self) -> usize {
        if self.direct {
            self.model.nv()
        } else {
            5 * self.model.nv()
        }
    }

    fn check_coordinates(&self, what: &str, v: &[f64]) -> Result<()> {
        if v.len() != self.nq() {
            return Err(OsimError::Invalid(format!(
                "{what} has {} values for {} coordinates",
                v.len(),
                self.nq()
            )));
        }
        Ok(())
    }

    /// Inverse dynamics at the coordinates: `tau = J^T tau_axes`, where `tau_axes = M qdd_a +
    /// C qd_a + g` is the skeleton's at the axes' state ([`Self::axis_state`]) with the
    /// document's gravity (N·m or N per free coordinate; the coupler's constraint force does
    /// no work along the coordinates and is not in `tau`). `data` must hold forward
    /// kinematics for `q` ([`Self::forward_kinematics`]); `scratch` has length
    /// [`Self::scratch_len`], `q`, `qd`, `qdd` and `tau` length [`Self::nq`]. Allocates
    /// nothing.
    pub fn inverse_dynamics(
        &self,
        data: &mut Data,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        scratch: &mut [f64],
        tau: &mut [f64],
    ) -> Result<()> {
        for (what, v) in [("q", q), ("qd", qd), ("qdd", qdd), ("tau", &*tau)] {
            self.check_coordinates(what, v)?;
        }
        if scratch.len() != self.scratch_len() {
            return Err(OsimError::Invalid(format!(
                "the scratch has length {}, not {}",
                scratch.len(),
                self.scratch_len()
            )));
        }
        if self.direct {
            return self.axis_inverse_dynamics(data, q, qd, qdd, scratch, tau);
        }
        let nv = self.model.nv();
        let (state, rest) = scratch.split_at_mut(3 * nv);
        let (tau_axes, g) = rest.split_at_mut(nv);
        self.axis_state(q, qd, qdd, state);
        let (pos, rest) = state.split_at(nv);
        let (vel, acc) = rest.split_at(nv);
        self.axis_inverse_dynamics(data, pos, vel, acc, g, tau_axes)?;
        self.to_coordinates(q, tau_axes, tau);
        Ok(())
    }

    /// The skeleton's inverse dynamics over its DOFs (the axes) with the document's gravity.
    fn axis_inverse_dynamics(
        &self,
        data: &mut Data,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        scratch: &mut [f64],
        tau: &mut [f64],
    ) -> Result<()> {
        skeleton::rnea::rnea(&self.model, data, q, qd, qdd, &[], tau)?;
        if self.gravity_scale != 1.0 {
            skeleton::rnea::gravity_torques(&self.model, data, q, scratch)?;
            for (t, g) in tau.iter_mut().zip(scratch.iter()) {
                *t += (self.gravity_scale - 1.0) * g;
            }
        }
        Ok(())
    }
}
