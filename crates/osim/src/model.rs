//! An OpenSim model as a skeleton [`Model`]: one DOF per free coordinate, bodies on the joint
//! frames that carry them, the ground turned so that gravity points down the world's `-z`.
//!
//! Conventions. OpenSim's ground frame `G` is mapped to the world by one rotation
//! `world_from_ground` chosen so that the document's gravity points along `-z` (OpenSim's
//! usual `-y` gravity gives a rotation of +90 degrees about x). A joint places its frame `F`
//! on the parent body and `M` on the child; `X_GC = X_GP * X_PF * X_FM(q) * X_CM^-1`, where
//! `X_FM` is a translation along the F-axes of `translation1..3`, followed by the rotations
//! `rotation1..3`, each about its axis in the frame turned by the rotations before it.
//! Orientations are body-fixed X-Y-Z angles. Each free coordinate drives exactly one
//! transform axis through `LinearFunction` of slope +1 or -1 (any intercept): it becomes a
//! revolute or prismatic DOF whose `q` equals the coordinate (rad or m), so motion files map
//! column for column. Locked coordinates and `Constant` axes are fixed at their values.
//! Coordinate-coupled axes (splines of a coordinate, one coordinate on two axes) are
//! refused as unsupported.

use glam::{DAffine3, DMat3, DQuat, DVec3};
use skeleton::{Data, Joint, JointKind, Model, ModelBuilder};

use crate::document::{Document, Offset};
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

/// The imported model: a skeleton [`Model`] and where every OpenSim body sits on it.
#[derive(Debug, Clone)]
pub struct OsimModel {
    /// The document it was built from.
    pub document: Document,
    /// The kinematic and inertial model (one DOF per free coordinate).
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
    /// Names of the free coordinates, in DOF order (equal to `model.dof_names`).
    pub coordinates: Vec<String>,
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

impl OsimModel {
    /// Builds the model from a parsed document.
    ///
    /// Errors: a joint tree that is not a tree rooted at the ground, a coupled transform axis,
    /// a coordinate driving no axis or two, or a model the skeleton builder refuses.
    pub fn from_document(document: Document) -> Result<OsimModel> {
        let nb = document.bodies.len();
        let wfg = world_from_ground(document.gravity);
        let mut world_from_body: Vec<Option<DAffine3>> = vec![None; nb];
        let mut carrier: Vec<Option<Option<usize>>> = vec![None; nb];
        world_from_body[0] = Some(wfg);
        carrier[0] = Some(None);
        let mut builder = ModelBuilder::new();
        let mut coordinates = Vec::new();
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
                // Every coordinate must drive exactly one axis.
                for c in &j.coordinates {
                    let uses = j
                        .axes
                        .iter()
                        .filter(|a| a.coordinates.contains(&c.name))
                        .count();
                    if uses > 1 {
                        return Err(OsimError::Unsupported(format!(
                            "coordinate {:?} of joint {:?} drives {uses} transform axes (coupled joint motion)",
                            c.name, j.name
                        )));
                    }
                }
                let order = [3usize, 4, 5, 0, 1, 2];
                for &ai in &order {
                    let axis = &j.axes[ai];
                    let rotational = ai < 3;
                    let axis_world = frame.matrix3 * axis.axis;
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
                    if coord.rotational != rotational {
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
                    if coord.locked {
                        frame = constant(axis.function.value(coord.default_value), frame);
                        continue;
                    }
                    let (slope, intercept) = match axis.function {
                        Function::Linear { slope, intercept } if slope == 1.0 || slope == -1.0 => {
                            (slope, intercept)
                        }
                        _ => {
                            return Err(OsimError::Unsupported(format!(
                                "coordinate {cname:?} of joint {:?} moves its axis through a function other than a linear one of slope 1 or -1 (coordinate-coupled joint motion)",
                                j.name
                            )));
                        }
                    };
                    frame = constant(intercept, frame);
                    let (lower, upper) = coord.range;
                    let neutral = coord.default_value.clamp(lower, upper);
                    let idx = builder.add_joint(Joint {
                        name: coord.name.clone(),
                        kind: if rotational {
                            JointKind::Revolute
                        } else {
                            JointKind::Prismatic
                        },
                        parent: last,
                        origin_in_world: frame.translation,
                        axis_in_world: (axis_world * slope).normalize(),
                        lower,
                        upper,
                        neutral,
                        range_source: format!(
                            "OpenSim model {:?}, coordinate {}",
                            document.name, coord.name
                        ),
                    });
                    coordinates.push(coord.name.clone());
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
        if coordinates.is_empty() {
            return Err(OsimError::Invalid(
                "the model has no free coordinate".into(),
            ));
        }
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
        let mut named = vec![false; coordinates.len()];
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
            coordinates,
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

    /// Inverse dynamics `tau = M(q) qdd + C(q, qd) qd + g(q)` with the document's gravity
    /// (N·m or N per DOF). `data` must hold forward kinematics for `q`; `scratch` has length
    /// `nv`. Allocates nothing.
    pub fn inverse_dynamics(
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
