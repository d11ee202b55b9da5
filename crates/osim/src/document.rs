//! The OpenSim model document (`.osim`, XML) read into plain data, before any kinematics.
//!
//! Two layouts are read: the one of document versions 20000-39999 (each body holds the joint
//! to its parent: `parent_body`, `location_in_parent`, `orientation_in_parent`, `location`,
//! `orientation`; path points name their `body`) and the one of version 40000 and later (a
//! `JointSet` whose joints connect offset frames, `socket_parent_frame` /
//! `socket_child_frame`; a `Ground`; path points name a `socket_parent_frame`). Every element
//! that would change the mechanics and is not handled is an [`OsimError::Unsupported`] naming
//! it; elements with no effect on kinematics, dynamics or muscles (display, controllers,
//! probes, contact geometry) are listed in [`Document::warnings`]. Of the constraints, the
//! enforced `CoordinateCouplerConstraint`s are read ([`CouplerDoc`]); disabled or not enforced
//! ones are warnings, other enforced constraints unsupported.

use glam::DVec3;
use roxmltree::Node;

use crate::error::{OsimError, Result};
use crate::function::Function;

/// The names of a `CustomJoint`'s six transform axes, in the order of
/// [`JointDoc::axes`]: three rotations, then three translations.
pub(crate) const TRANSFORM_AXES: [&str; 6] = [
    "rotation1",
    "rotation2",
    "rotation3",
    "translation1",
    "translation2",
    "translation3",
];

/// Largest document accepted (bytes).
pub const MAX_DOCUMENT_BYTES: usize = 64 << 20;
/// Largest number of XML nodes accepted.
const MAX_NODES: u32 = 1_000_000;
/// Largest number of bodies, joints, muscles, markers or wrap objects.
pub const MAX_ITEMS: usize = 10_000;
/// Largest number of path points of one muscle.
pub const MAX_PATH_POINTS: usize = 200;

/// A frame fixed on a body: the body and the pose of the frame in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Offset {
    /// Body index into [`Document::bodies`] (0 is the ground).
    pub body: usize,
    /// Frame origin in the body frame (m).
    pub translation: DVec3,
    /// Frame orientation: body-fixed X-Y-Z rotation angles (rad).
    pub orientation: DVec3,
}

/// A rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyDoc {
    /// Name (`ground` for the ground).
    pub name: String,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub mass_center: DVec3,
    /// Inertia about the centre of mass in the body frame: xx, yy, zz, xy, xz, yz (kg m^2).
    pub inertia: [f64; 6],
}

/// A generalized coordinate of a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateDoc {
    /// Name (the column name in motion files).
    pub name: String,
    /// Rotational (rad) or translational (m).
    pub rotational: bool,
    /// Default value.
    pub default_value: f64,
    /// Range `[lower, upper]`.
    pub range: (f64, f64),
    /// Locked at its default value.
    pub locked: bool,
}

/// One of the six axes of a `CustomJoint`'s spatial transform.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformAxisDoc {
    /// Coordinates the function reads (none or one are handled).
    pub coordinates: Vec<String>,
    /// The axis (unit vector after reading).
    pub axis: DVec3,
    /// Angle (rad) or displacement (m) as a function of the coordinate.
    pub function: Function,
}

/// A joint: parent frame, child frame and the motion between them.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDoc {
    /// Name.
    pub name: String,
    /// Class name (`CustomJoint`, `PinJoint`, `WeldJoint`, ...).
    pub class: String,
    /// Frame F on the parent body.
    pub parent: Offset,
    /// Frame M on the child body.
    pub child: Offset,
    /// Coordinates the joint owns.
    pub coordinates: Vec<CoordinateDoc>,
    /// `rotation1..3`, then `translation1..3`: rotations about axes fixed in the frame
    /// turned by the rotations before them; translations along axes of F.
    pub axes: Vec<TransformAxisDoc>,
}

/// Shape of a wrap object: the muscle crate's (an ellipsoid's `radii` are OpenSim's
/// `dimensions`).
pub use muscle::wrap::WrapShape;

/// A wrap object fixed on a body.
#[derive(Debug, Clone, PartialEq)]
pub struct WrapDoc {
    /// Name.
    pub name: String,
    /// Pose on its body.
    pub frame: Offset,
    /// Shape.
    pub shape: WrapShape,
    /// `all`, `x`, `-x`, `y`, `-y`, `z` or `-z`.
    pub quadrant: String,
    /// Whether paths wrap on it.
    pub active: bool,
}

/// How a path point moves.
#[derive(Debug, Clone, PartialEq)]
pub enum PathPointKind {
    /// Fixed on its body.
    Fixed,
    /// Part of the path only while `coordinate` lies in `range`.
    Conditional {
        /// The coordinate's name.
        coordinate: String,
        /// `[lower, upper]`.
        range: (f64, f64),
    },
    /// Its x, y and z in the body frame are functions of coordinates (a missing function
    /// keeps the `location` value).
    Moving {
        /// `(coordinate, function)` per axis.
        functions: Box<[Option<(String, Function)>; 3]>,
    },
}

/// A point of a muscle path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPointDoc {
    /// Name.
    pub name: String,
    /// Body index.
    pub body: usize,
    /// Location in the body frame (m).
    pub location: DVec3,
    /// Fixed, conditional or moving.
    pub kind: PathPointKind,
}

/// A wrap object a path may wrap over, between two of its points.
#[derive(Debug, Clone, PartialEq)]
pub struct PathWrapDoc {
    /// Wrap object index into [`Document::wrap_objects`].
    pub object: usize,
    /// 1-based first and last path point the wrap applies between (`-1 -1`: all).
    pub range: (i32, i32),
}

/// The Hill-type muscle models handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MuscleClass {
    /// `Thelen2003Muscle`.
    Thelen2003,
    /// `Thelen2003Muscle_Deprecated`.
    Thelen2003Deprecated,
    /// `Millard2012EquilibriumMuscle`.
    Millard2012Equilibrium,
}

/// A muscle: parameters and path.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleDoc {
    /// Name.
    pub name: String,
    /// Model class.
    pub class: MuscleClass,
    /// Maximum isometric force (N).
    pub max_isometric_force: f64,
    /// Optimal fiber length (m).
    pub optimal_fiber_length: f64,
    /// Tendon slack length (m).
    pub tendon_slack_length: f64,
    /// Pennation angle at the optimal fiber length (rad).
    pub pennation_angle_at_optimal: f64,
    /// Maximum contraction velocity (optimal fiber lengths per second).
    pub max_contraction_velocity: f64,
    /// Thelen: tendon strain at the maximum isometric force.
    pub fmax_tendon_strain: f64,
    /// Thelen: passive fiber strain at the maximum isometric force.
    pub fmax_muscle_strain: f64,
    /// Thelen: shape factor of the active force-length Gaussian.
    pub kshape_active: f64,
    /// Thelen: shape factor of the passive force-length exponential.
    pub kshape_passive: f64,
    /// Thelen: force-velocity shape factor.
    pub af: f64,
    /// Thelen: normalized maximum eccentric force.
    pub flen: f64,
    /// Thelen: fraction of `flen` beyond which the force-velocity curve is continued linearly
    /// (`fv_linear_extrap_threshold`).
    pub fv_extrapolation_threshold: f64,
    /// Largest pennation angle (rad; `maximum_pennation_angle`, default `acos(0.1)`): it sets
    /// the shortest fiber length.
    pub maximum_pennation_angle: f64,
    /// Millard: fiber damping.
    pub fiber_damping: f64,
    /// Lowest excitation (activation bound of static optimization).
    pub min_control: f64,
    /// Highest excitation.
    pub max_control: f64,
    /// Path points, in order.
    pub points: Vec<PathPointDoc>,
    /// Wraps, in order.
    pub wraps: Vec<PathWrapDoc>,
}

/// A marker fixed on a body.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerDoc {
    /// Name.
    pub name: String,
    /// Body index.
    pub body: usize,
    /// Location in the body frame (m).
    pub location: DVec3,
}

/// A `CoordinateCouplerConstraint`: the dependent coordinate equals `function` of the one
/// independent coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct CouplerDoc {
    /// The constraint's name.
    pub name: String,
    /// The coordinate the constraint sets.
    pub dependent: String,
    /// The coordinate it reads.
    pub independent: String,
    /// `dependent = function(independent)`.
    pub function: Function,
}

/// An OpenSim model document read into plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    /// Model name.
    pub name: String,
    /// The document's `Version` attribute.
    pub version: u32,
    /// Gravity in the ground frame (m/s^2).
    pub gravity: DVec3,
    /// Bodies; index 0 is the ground.
    pub bodies: Vec<BodyDoc>,
    /// Joints.
    pub joints: Vec<JointDoc>,
    /// Wrap objects.
    pub wrap_objects: Vec<WrapDoc>,
    /// Muscles (disabled ones are left out and listed in the warnings).
    pub muscles: Vec<MuscleDoc>,
    /// Markers.
    pub markers: Vec<MarkerDoc>,
    /// Enforced coordinate couplers (disabled or not enforced ones are left out and listed
    /// in the warnings).
    pub couplers: Vec<CouplerDoc>,
    /// Elements read past because they change nothing this importer computes.
    pub warnings: Vec<String>,
}

fn invalid(msg: impl Into<String>) -> OsimError {
    OsimError::Invalid(msg.into())
}

fn elements<'a, 'i>(node: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children().filter(|c| c.is_element())
}

fn child<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    elements(node).find(|c| c.tag_name().name() == tag)
}

/// The `objects` children of a set element (`<XSet><objects>...</objects></XSet>`).
fn set_objects<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Vec<Node<'a, 'i>> {
    child(node, tag)
        .and_then(|s| child(s, "objects"))
        .map(|o| elements(o).collect())
        .unwrap_or_default()
}

fn text<'a>(node: Node<'a, '_>) -> &'a str {
    node.text().unwrap_or("").trim()
}

fn name_of(node: Node) -> String {
    node.attribute("name").unwrap_or("").to_owned()
}

fn what(node: Node) -> String {
    format!(
        "{} {:?}",
        node.tag_name().name(),
        node.attribute("name").unwrap_or("")
    )
}

fn numbers(node: Node, tag: &str) -> Result<Vec<f64>> {
    let Some(c) = child(node, tag) else {
        return Ok(Vec::new());
    };
    let t = text(c);
    if t.len() > 1 << 22 {
        return Err(invalid(format!("{} of {} is too long", tag, what(node))));
    }
    t.split_whitespace()
        .map(|s| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| invalid(format!("{tag} of {} has the value {s:?}", what(node))))
        })
        .collect()
}

fn number(node: Node, tag: &str, default: Option<f64>) -> Result<f64> {
    let v = numbers(node, tag)?;
    match (v.as_slice(), default) {
        ([x], _) => Ok(*x),
        ([], Some(d)) => Ok(d),
        _ => Err(invalid(format!("{} needs one number in {tag}", what(node)))),
    }
}

fn vec3(node: Node, tag: &str, default: Option<DVec3>) -> Result<DVec3> {
    let v = numbers(node, tag)?;
    match (v.as_slice(), default) {
        ([x, y, z], _) => Ok(DVec3::new(*x, *y, *z)),
        ([], Some(d)) => Ok(d),
        _ => Err(invalid(format!(
            "{} needs three numbers in {tag}",
            what(node)
        ))),
    }
}

fn boolean(node: Node, tag: &str, default: bool) -> Result<bool> {
    match child(node, tag).map(text) {
        None | Some("") => Ok(default),
        Some("true") => Ok(true),
        Some("false") => Ok(false),
        Some(o) => Err(invalid(format!(
            "{tag} of {} is {o:?}, not true or false",
            what(node)
        ))),
    }
}

fn bounded_push<T>(v: &mut Vec<T>, item: T, what: &str) -> Result<()> {
    if v.len() >= MAX_ITEMS {
        return Err(invalid(format!("more than {MAX_ITEMS} {what}")));
    }
    v.push(item);
    Ok(())
}

/// Reads a function element (the element itself, e.g. `<SimmSpline>`), or the first
/// function element inside a wrapper such as `<function>`.
fn function(node: Node, depth: usize) -> Result<Function> {
    if depth > 8 {
        return Err(invalid("functions nested deeper than 8"));
    }
    let tag = node.tag_name().name();
    match tag {
        "function"
        | "x_location"
        | "y_location"
        | "z_location"
        | "XFunction"
        | "YFunction"
        | "ZFunction"
        | "coupled_coordinates_function" => {
            let inner = elements(node)
                .next()
                .ok_or_else(|| invalid(format!("{tag} holds no function")))?;
            function(inner, depth + 1)
        }
        "Constant" => Ok(Function::Constant(number(node, "value", None)?)),
        "LinearFunction" => match numbers(node, "coefficients")?.as_slice() {
            [a, b] => Ok(Function::Linear {
                slope: *a,
                intercept: *b,
            }),
            _ => Err(invalid("a LinearFunction needs two coefficients")),
        },
        "PolynomialFunction" => {
            let c = numbers(node, "coefficients")?;
            if c.is_empty() || c.len() > 64 {
                return Err(invalid("a PolynomialFunction needs 1 to 64 coefficients"));
            }
            Ok(Function::Polynomial(c))
        }
        "SimmSpline" | "NaturalCubicSpline" => {
            Function::cubic_spline(numbers(node, "x")?, numbers(node, "y")?)
        }
        "PiecewiseLinearFunction" | "LinearFunctionSpline" => {
            Function::piecewise_linear(numbers(node, "x")?, numbers(node, "y")?)
        }
        "MultiplierFunction" => {
            let scale = number(node, "scale", Some(1.0))?;
            let inner = child(node, "function")
                .ok_or_else(|| invalid("a MultiplierFunction holds no function"))?;
            Ok(Function::Multiplier {
                function: Box::new(function(inner, depth + 1)?),
                scale,
            })
        }
        other => Err(OsimError::Unsupported(format!("function {other}"))),
    }
}

struct Reader<'a, 'i> {
    doc: Document,
    model: Node<'a, 'i>,
}

/// Parses an OpenSim model document.
///
/// Errors: not XML, no `Model`, a number that is not finite, a count over the bounds of this
/// module, a name that does not resolve, or an element named as unsupported.
pub fn parse(xml: &str) -> Result<Document> {
    if xml.len() > MAX_DOCUMENT_BYTES {
        return Err(OsimError::Document(format!(
            "{} bytes, more than the {MAX_DOCUMENT_BYTES} accepted",
            xml.len()
        )));
    }
    let options = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_NODES,
        ..roxmltree::ParsingOptions::default()
    };
    let tree = roxmltree::Document::parse_with_options(xml, options)
        .map_err(|e| OsimError::Document(e.to_string()))?;
    let root = tree.root_element();
    if root.tag_name().name() != "OpenSimDocument" {
        return Err(OsimError::Document(format!(
            "the root element is {}, not OpenSimDocument",
            root.tag_name().name()
        )));
    }
    let version: u32 = root
        .attribute("Version")
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| OsimError::Document("no numeric Version attribute".into()))?;
    let model = child(root, "Model").ok_or_else(|| OsimError::Document("no Model".into()))?;
    let mut r = Reader {
        doc: Document {
            name: name_of(model),
            version,
            gravity: vec3(model, "gravity", Some(DVec3::new(0.0, -9.80665, 0.0)))?,
            bodies: Vec::new(),
            joints: Vec::new(),
            wrap_objects: Vec::new(),
            muscles: Vec::new(),
            markers: Vec::new(),
            couplers: Vec::new(),
            warnings: Vec::new(),
        },
        model,
    };
    if version >= 40000 {
        r.read_v4()?;
    } else if version >= 20000 {
        r.read_v3()?;
    } else {
        return Err(OsimError::Unsupported(format!(
            "document version {version}"
        )));
    }
    r.read_constraints()?;
    r.read_forces()?;
    r.read_markers()?;
    for tag in [
        "ControllerSet",
        "ProbeSet",
        "ContactGeometrySet",
        "ComponentSet",
    ] {
        if !set_objects(model, tag).is_empty() {
            r.doc
                .warnings
                .push(format!("{tag} read past (no effect on what is computed)"));
        }
    }
    Ok(r.doc)
}

impl<'a, 'i> Reader<'a, 'i> {
    fn body_index(&self, name: &str) -> Result<usize> {
        self.doc
            .bodies
            .iter()
            .position(|b| b.name == name)
            .ok_or_else(|| invalid(format!("no body named {name:?}")))
    }

    fn read_body(&mut self, node: Node) -> Result<()> {
        let inertia = if self.doc.version >= 40000 {
            match numbers(node, "inertia")?.as_slice() {
                [] => [0.0; 6],
                [a, b, c, d, e, f] => [*a, *b, *c, *d, *e, *f],
                _ => return Err(invalid(format!("{} needs six inertia numbers", what(node)))),
            }
        } else {
            let mut v = [0.0; 6];
            for (k, tag) in [
                "inertia_xx",
                "inertia_yy",
                "inertia_zz",
                "inertia_xy",
                "inertia_xz",
                "inertia_yz",
            ]
            .iter()
            .enumerate()
            {
                v[k] = number(node, tag, Some(0.0))?;
            }
            v
        };
        let body = BodyDoc {
            name: name_of(node),
            mass: number(node, "mass", Some(0.0))?,
            mass_center: vec3(node, "mass_center", Some(DVec3::ZERO))?,
            inertia,
        };
        if body.mass < 0.0 {
            return Err(invalid(format!("{} has a negative mass", what(node))));
        }
        if self.doc.bodies.iter().any(|b| b.name == body.name) {
            return Err(invalid(format!("two bodies are named {:?}", body.name)));
        }
        bounded_push(&mut self.doc.bodies, body, "bodies")
    }

    fn read_wraps(&mut self, body_node: Node, body: usize) -> Result<()> {
        for w in set_objects(body_node, "WrapObjectSet") {
            let frame = Offset {
                body,
                translation: vec3(w, "translation", Some(DVec3::ZERO))?,
                orientation: vec3(w, "xyz_body_rotation", Some(DVec3::ZERO))?,
            };
            let positive = |v: f64, tag: &str| {
                if v > 0.0 {
                    Ok(v)
                } else {
                    Err(invalid(format!("{} has {tag} {v}, not positive", what(w))))
                }
            };
            let shape = match w.tag_name().name() {
                "WrapCylinder" => WrapShape::Cylinder {
                    radius: positive(number(w, "radius", None)?, "radius")?,
                    length: positive(number(w, "length", Some(1.0))?, "length")?,
                },
                "WrapSphere" => WrapShape::Sphere {
                    radius: positive(number(w, "radius", None)?, "radius")?,
                },
                "WrapEllipsoid" => {
                    let d = vec3(w, "dimensions", None)?;
                    for v in [d.x, d.y, d.z] {
                        positive(v, "a dimension")?;
                    }
                    WrapShape::Ellipsoid { radii: d }
                }
                other => {
                    return Err(OsimError::Unsupported(format!(
                        "wrap object {other} {:?}",
                        name_of(w)
                    )));
                }
            };
            let quadrant = child(w, "quadrant").map(text).unwrap_or("all").to_owned();
            let quadrant = match quadrant.as_str() {
                "" | "all" => "all".to_owned(),
                "x" | "+x" | "-x" | "y" | "+y" | "-y" | "z" | "+z" | "-z" => {
                    quadrant.replace('+', "")
                }
                o => return Err(invalid(format!("{} has the quadrant {o:?}", what(w)))),
            };
            let wrap = WrapDoc {
                name: name_of(w),
                frame,
                shape,
                quadrant,
                active: boolean(w, "active", true)?,
            };
            bounded_push(&mut self.doc.wrap_objects, wrap, "wrap objects")?;
        }
        Ok(())
    }

    /// The joint's coordinate elements.
    fn coordinate_nodes<'n>(&self, joint: Node<'n, 'n>) -> Vec<Node<'n, 'n>> {
        if self.doc.version >= 40000 {
            child(joint, "coordinates")
                .map(|c| elements(c).collect())
                .unwrap_or_default()
        } else {
            set_objects(joint, "CoordinateSet")
        }
    }

    fn read_coordinates(&self, joint: Node) -> Result<Vec<CoordinateDoc>> {
        let nodes = self.coordinate_nodes(joint);
        let mut out = Vec::new();
        for c in nodes {
            if c.tag_name().name() != "Coordinate" {
                return Err(OsimError::Unsupported(format!(
                    "coordinate element {}",
                    what(c)
                )));
            }
            // Without a motion_type (OpenSim 4 dropped it: the joint decides), rotational
            // until the joint's axes say otherwise (see `read_joint`).
            let rotational = match child(c, "motion_type").map(text).unwrap_or("rotational") {
                "rotational" => true,
                "translational" => false,
                o => {
                    return Err(OsimError::Unsupported(format!(
                        "motion_type {o} of {}",
                        what(c)
                    )));
                }
            };
            let range = match numbers(c, "range")?.as_slice() {
                [] => (-1e3, 1e3),
                [a, b] if a <= b => (*a, *b),
                _ => return Err(invalid(format!("{} needs a range lower <= upper", what(c)))),
            };
            if boolean(c, "prescribed", false)? {
                return Err(OsimError::Unsupported(format!(
                    "prescribed coordinate {}",
                    what(c)
                )));
            }
            out.push(CoordinateDoc {
                name: name_of(c),
                rotational,
                default_value: number(c, "default_value", Some(0.0))?,
                range,
                locked: boolean(c, "locked", false)?,
            });
        }
        Ok(out)
    }

    fn read_joint(&self, j: Node, parent: Offset, child_offset: Offset) -> Result<JointDoc> {
        let class = j.tag_name().name().to_owned();
        let mut coordinates = self.read_coordinates(j)?;
        // Coordinates whose kind the joint gives (no motion_type element).
        let untyped: Vec<bool> = self
            .coordinate_nodes(j)
            .iter()
            .map(|c| child(*c, "motion_type").is_none())
            .collect();
        let name = name_of(j);
        if boolean(j, "reverse", false)? {
            return Err(OsimError::Unsupported(format!("reversed joint {name:?}")));
        }
        let coord = |k: usize| -> Result<String> {
            coordinates
                .get(k)
                .map(|c| c.name.clone())
                .ok_or_else(|| invalid(format!("{class} {name:?} needs {} coordinates", k + 1)))
        };
        let linear = Function::Linear {
            slope: 1.0,
            intercept: 0.0,
        };
        let fixed = |axis: DVec3| TransformAxisDoc {
            coordinates: Vec::new(),
            axis,
            function: Function::Constant(0.0),
        };
        let moving = |c: String, axis: DVec3| TransformAxisDoc {
            coordinates: vec![c],
            axis,
            function: linear.clone(),
        };
        let mut axes: Vec<TransformAxisDoc> =
            [DVec3::X, DVec3::Y, DVec3::Z, DVec3::X, DVec3::Y, DVec3::Z]
                .into_iter()
                .map(fixed)
                .collect();
        let expect = |n: usize| -> Result<()> {
            if coordinates.len() == n {
                Ok(())
            } else {
                Err(invalid(format!(
                    "{class} {name:?} has {} coordinates, not {n}",
                    coordinates.len()
                )))
            }
        };
        match class.as_str() {
            "WeldJoint" => expect(0)?,
            "PinJoint" => {
                expect(1)?;
                axes[2] = moving(coord(0)?, DVec3::Z);
            }
            "SliderJoint" => {
                expect(1)?;
                axes[3] = moving(coord(0)?, DVec3::X);
            }
            "UniversalJoint" => {
                expect(2)?;
                axes[0] = moving(coord(0)?, DVec3::X);
                axes[1] = moving(coord(1)?, DVec3::Y);
            }
            "CustomJoint" => {
                let st = child(j, "SpatialTransform").ok_or_else(|| {
                    invalid(format!("CustomJoint {name:?} has no SpatialTransform"))
                })?;
                let names = TRANSFORM_AXES;
                for ta in elements(st) {
                    if ta.tag_name().name() != "TransformAxis" {
                        return Err(OsimError::Unsupported(format!(
                            "{} in a SpatialTransform",
                            what(ta)
                        )));
                    }
                    let k = names
                        .iter()
                        .position(|n| *n == name_of(ta))
                        .ok_or_else(|| {
                            invalid(format!("TransformAxis {:?} of {name:?}", name_of(ta)))
                        })?;
                    let axis = vec3(ta, "axis", None)?;
                    if !(axis.length() > 1e-12) {
                        return Err(invalid(format!(
                            "TransformAxis {} of {name:?} has a zero axis",
                            names[k]
                        )));
                    }
                    let coords: Vec<String> = child(ta, "coordinates")
                        .map(text)
                        .unwrap_or("")
                        .split_whitespace()
                        .map(str::to_owned)
                        .collect();
                    let f = match child(ta, "function") {
                        Some(f) => function(f, 0)?,
                        None => match elements(ta)
                            .find(|e| !matches!(e.tag_name().name(), "coordinates" | "axis"))
                        {
                            Some(f) => function(f, 0)?,
                            None if coords.is_empty() => Function::Constant(0.0),
                            None => linear.clone(),
                        },
                    };
                    for c in &coords {
                        if !coordinates.iter().any(|k| &k.name == c) {
                            return Err(invalid(format!(
                                "TransformAxis {} of {name:?} reads {c:?}, not one of the joint's coordinates",
                                names[k]
                            )));
                        }
                    }
                    axes[k] = TransformAxisDoc {
                        coordinates: coords,
                        axis: axis.normalize(),
                        function: f,
                    };
                }
            }
            other => {
                return Err(OsimError::Unsupported(format!(
                    "joint type {other} ({name:?})"
                )));
            }
        }
        // As OpenSim 4 types a coordinate by its joint: one that moves translation axes
        // only is translational (a SliderJoint's, a CustomJoint's pelvis_tx).
        for (c, untyped) in coordinates.iter_mut().zip(untyped) {
            let moves = |k: usize| axes[k].coordinates.iter().any(|n| n == &c.name);
            if untyped && !(0..3).any(moves) && (3..6).any(moves) {
                c.rotational = false;
            }
        }
        Ok(JointDoc {
            name,
            class,
            parent,
            child: child_offset,
            coordinates,
            axes,
        })
    }

    fn read_v3(&mut self) -> Result<()> {
        let engine = child(self.model, "SimbodyEngine").unwrap_or(self.model);
        let bodies = set_objects(engine, "BodySet");
        if bodies.is_empty() {
            return Err(OsimError::Document("no bodies".into()));
        }
        for b in &bodies {
            if b.tag_name().name() != "Body" {
                return Err(OsimError::Unsupported(format!("body element {}", what(*b))));
            }
            self.read_body(*b)?;
        }
        if self.doc.bodies[0].name != "ground" {
            // The ground is the body without a joint; move it to the front.
            let g = self
                .doc
                .bodies
                .iter()
                .position(|b| b.name == "ground")
                .ok_or_else(|| OsimError::Document("no body named ground".into()))?;
            let ground = self.doc.bodies.remove(g);
            self.doc.bodies.insert(0, ground);
        }
        for b in &bodies {
            let body = self.body_index(&name_of(*b))?;
            self.read_wraps(*b, body)?;
            let Some(jw) = child(*b, "Joint") else {
                continue;
            };
            let Some(j) = elements(jw).next() else {
                continue;
            };
            let parent_name = child(j, "parent_body").map(text).unwrap_or("");
            let parent = Offset {
                body: self.body_index(parent_name)?,
                translation: vec3(j, "location_in_parent", Some(DVec3::ZERO))?,
                orientation: vec3(j, "orientation_in_parent", Some(DVec3::ZERO))?,
            };
            let child_offset = Offset {
                body,
                translation: vec3(j, "location", Some(DVec3::ZERO))?,
                orientation: vec3(j, "orientation", Some(DVec3::ZERO))?,
            };
            let joint = self.read_joint(j, parent, child_offset)?;
            bounded_push(&mut self.doc.joints, joint, "joints")?;
        }
        Ok(())
    }

    /// A frame named by a version-4 socket: `/ground`, `/bodyset/NAME`, a bare body name or
    /// one of the joint's own offset frames.
    fn socket_frame(&self, path: &str, frames: &[Node]) -> Result<Offset> {
        let trimmed = path.trim();
        let last = trimmed.rsplit('/').next().unwrap_or(trimmed);
        if let Some(f) = frames.iter().find(|f| name_of(**f) == last) {
            if f.tag_name().name() != "PhysicalOffsetFrame" {
                return Err(OsimError::Unsupported(format!("frame {}", what(*f))));
            }
            let parent = child(*f, "socket_parent").map(text).unwrap_or("");
            let base = self.socket_frame(parent, &[])?;
            if base.translation != DVec3::ZERO || base.orientation != DVec3::ZERO {
                return Err(OsimError::Unsupported(format!(
                    "offset frame {last:?} on an offset frame"
                )));
            }
            return Ok(Offset {
                body: base.body,
                translation: vec3(*f, "translation", Some(DVec3::ZERO))?,
                orientation: vec3(*f, "orientation", Some(DVec3::ZERO))?,
            });
        }
        let body_name = if trimmed == "/ground" || trimmed == "ground" {
            "ground"
        } else if let Some(b) = trimmed.strip_prefix("/bodyset/") {
            b
        } else if !trimmed.contains('/') {
            trimmed
        } else {
            return Err(OsimError::Unsupported(format!("frame path {trimmed:?}")));
        };
        Ok(Offset {
            body: self.body_index(body_name)?,
            translation: DVec3::ZERO,
            orientation: DVec3::ZERO,
        })
    }

    fn read_v4(&mut self) -> Result<()> {
        let ground = child(self.model, "Ground");
        self.doc.bodies.push(BodyDoc {
            name: "ground".into(),
            mass: 0.0,
            mass_center: DVec3::ZERO,
            inertia: [0.0; 6],
        });
        let bodies = set_objects(self.model, "BodySet");
        for b in &bodies {
            if b.tag_name().name() != "Body" {
                return Err(OsimError::Unsupported(format!("body element {}", what(*b))));
            }
            self.read_body(*b)?;
        }
        if let Some(g) = ground {
            self.read_wraps(g, 0)?;
        }
        for b in &bodies {
            let body = self.body_index(&name_of(*b))?;
            self.read_wraps(*b, body)?;
        }
        for j in set_objects(self.model, "JointSet") {
            let frames: Vec<Node> = child(j, "frames")
                .map(|f| elements(f).collect())
                .unwrap_or_default();
            let p = child(j, "socket_parent_frame").map(text).unwrap_or("");
            let c = child(j, "socket_child_frame").map(text).unwrap_or("");
            let parent = self.socket_frame(p, &frames)?;
            let child_offset = self.socket_frame(c, &frames)?;
            let joint = self.read_joint(j, parent, child_offset)?;
            bounded_push(&mut self.doc.joints, joint, "joints")?;
        }
        Ok(())
    }

    fn read_constraints(&mut self) -> Result<()> {
        let engine = child(self.model, "SimbodyEngine").unwrap_or(self.model);
        for c in set_objects(engine, "ConstraintSet") {
            if boolean(c, "isDisabled", false)? || !boolean(c, "isEnforced", true)? {
                self.doc
                    .warnings
                    .push(format!("disabled constraint {} read past", what(c)));
                continue;
            }
            if c.tag_name().name() != "CoordinateCouplerConstraint" {
                return Err(OsimError::Unsupported(format!(
                    "constraint {} (of the constraints, only CoordinateCouplerConstraint is imported)",
                    what(c)
                )));
            }
            // Coordinate names, or paths to coordinates (the last element names it).
            let names = |tag: &str| -> Vec<String> {
                child(c, tag)
                    .map(text)
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|n| n.rsplit('/').next().unwrap_or(n).to_owned())
                    .collect()
            };
            let dependent = match names("dependent_coordinate_name").as_slice() {
                [d] => d.clone(),
                _ => {
                    return Err(invalid(format!(
                        "{} needs one dependent_coordinate_name",
                        what(c)
                    )));
                }
            };
            let independent = match names("independent_coordinate_names").as_slice() {
                [i] => i.clone(),
                [] => {
                    return Err(invalid(format!(
                        "{} names no independent coordinate",
                        what(c)
                    )));
                }
                more => {
                    return Err(OsimError::Unsupported(format!(
                        "{} couples {dependent:?} to {} independent coordinates {more:?} (one is handled)",
                        what(c),
                        more.len()
                    )));
                }
            };
            let scale = number(c, "scale_factor", Some(1.0))?;
            if scale != 1.0 {
                return Err(OsimError::Unsupported(format!(
                    "{} has the scale_factor {scale} (1 is handled)",
                    what(c)
                )));
            }
            let f = child(c, "coupled_coordinates_function").ok_or_else(|| {
                invalid(format!("{} has no coupled_coordinates_function", what(c)))
            })?;
            let coupler = CouplerDoc {
                name: name_of(c),
                dependent,
                independent,
                function: function(f, 0)?,
            };
            bounded_push(&mut self.doc.couplers, coupler, "constraints")?;
        }
        Ok(())
    }

    fn path_body(&self, p: Node) -> Result<usize> {
        if let Some(b) = child(p, "body") {
            return self.body_index(text(b));
        }
        let s = child(p, "socket_parent_frame").map(text).unwrap_or("");
        let o = self.socket_frame(s, &[])?;
        Ok(o.body)
    }

    fn read_path(&self, muscle: Node) -> Result<(Vec<PathPointDoc>, Vec<PathWrapDoc>)> {
        let gp = child(muscle, "GeometryPath")
            .ok_or_else(|| invalid(format!("{} has no GeometryPath", what(muscle))))?;
        let mut points = Vec::new();
        for p in set_objects(gp, "PathPointSet") {
            if points.len() >= MAX_PATH_POINTS {
                return Err(invalid(format!(
                    "{} has more than {MAX_PATH_POINTS} path points",
                    what(muscle)
                )));
            }
            let coordinate_of = |p: Node| -> String {
                child(p, "coordinate")
                    .or_else(|| child(p, "socket_coordinate"))
                    .map(text)
                    .unwrap_or("")
                    .rsplit('/')
                    .next()
                    .unwrap_or("")
                    .to_owned()
            };
            let kind = match p.tag_name().name() {
                "PathPoint" => PathPointKind::Fixed,
                "ConditionalPathPoint" => {
                    let range = match numbers(p, "range")?.as_slice() {
                        [a, b] if a <= b => (*a, *b),
                        _ => {
                            return Err(invalid(format!(
                                "{} needs a range lower <= upper",
                                what(p)
                            )));
                        }
                    };
                    PathPointKind::Conditional {
                        coordinate: coordinate_of(p),
                        range,
                    }
                }
                "MovingPathPoint" => {
                    let mut functions: [Option<(String, Function)>; 3] = [None, None, None];
                    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                        let f = child(p, &format!("{axis}_location"))
                            .or_else(|| child(p, &format!("{}Function", axis.to_uppercase())));
                        let c = child(p, &format!("{axis}_coordinate"))
                            .or_else(|| child(p, &format!("socket_{axis}_coordinate")))
                            .map(text)
                            .unwrap_or("")
                            .rsplit('/')
                            .next()
                            .unwrap_or("")
                            .to_owned();
                        if let Some(f) = f {
                            functions[k] = Some((c, function(f, 0)?));
                        }
                    }
                    PathPointKind::Moving {
                        functions: Box::new(functions),
                    }
                }
                other => {
                    return Err(OsimError::Unsupported(format!(
                        "path point {other} {:?}",
                        name_of(p)
                    )));
                }
            };
            points.push(PathPointDoc {
                name: name_of(p),
                body: self.path_body(p)?,
                location: vec3(p, "location", Some(DVec3::ZERO))?,
                kind,
            });
        }
        if points.len() < 2 {
            return Err(invalid(format!(
                "{} has fewer than two path points",
                what(muscle)
            )));
        }
        let mut wraps = Vec::new();
        for w in set_objects(gp, "PathWrapSet") {
            let object = child(w, "wrap_object").map(text).unwrap_or("");
            let object = self
                .doc
                .wrap_objects
                .iter()
                .position(|o| o.name == object)
                .ok_or_else(|| {
                    invalid(format!(
                        "{} wraps on {object:?}, which no body holds",
                        what(muscle)
                    ))
                })?;
            let range = match numbers(w, "range")?.as_slice() {
                [] => (-1, -1),
                [a, b]
                    if a.fract() == 0.0 && b.fract() == 0.0 && a.abs() < 1e6 && b.abs() < 1e6 =>
                {
                    (*a as i32, *b as i32)
                }
                _ => {
                    return Err(invalid(format!(
                        "the wrap range of {} is not two integers",
                        what(muscle)
                    )));
                }
            };
            if !self.doc.wrap_objects[object].active {
                continue;
            }
            wraps.push(PathWrapDoc { object, range });
        }
        Ok((points, wraps))
    }

    fn read_forces(&mut self) -> Result<()> {
        for f in set_objects(self.model, "ForceSet") {
            let class = match f.tag_name().name() {
                "Thelen2003Muscle" => MuscleClass::Thelen2003,
                "Thelen2003Muscle_Deprecated" => MuscleClass::Thelen2003Deprecated,
                "Millard2012EquilibriumMuscle" => MuscleClass::Millard2012Equilibrium,
                other => {
                    if boolean(f, "isDisabled", false)? || !boolean(f, "appliesForce", true)? {
                        self.doc
                            .warnings
                            .push(format!("disabled force {} read past", what(f)));
                        continue;
                    }
                    return Err(OsimError::Unsupported(format!(
                        "force {other} {:?}",
                        name_of(f)
                    )));
                }
            };
            if boolean(f, "isDisabled", false)? || !boolean(f, "appliesForce", true)? {
                self.doc
                    .warnings
                    .push(format!("disabled muscle {} read past", what(f)));
                continue;
            }
            if class == MuscleClass::Millard2012Equilibrium {
                for curve in [
                    "ActiveForceLengthCurve",
                    "ForceVelocityCurve",
                    "FiberForceLengthCurve",
                    "TendonForceLengthCurve",
                ] {
                    if child(f, curve).is_some() {
                        return Err(OsimError::Unsupported(format!(
                            "{curve} of {} (the default curves are used)",
                            what(f)
                        )));
                    }
                }
            }
            let (points, wraps) = self.read_path(f)?;
            let pos = |v: f64, tag: &str| -> Result<f64> {
                if v > 0.0 {
                    Ok(v)
                } else {
                    Err(invalid(format!("{} has {tag} {v}, not positive", what(f))))
                }
            };
            let m = MuscleDoc {
                name: name_of(f),
                class,
                max_isometric_force: pos(
                    number(f, "max_isometric_force", None)?,
                    "max_isometric_force",
                )?,
                optimal_fiber_length: pos(
                    number(f, "optimal_fiber_length", None)?,
                    "optimal_fiber_length",
                )?,
                tendon_slack_length: pos(
                    number(f, "tendon_slack_length", None)?,
                    "tendon_slack_length",
                )?,
                pennation_angle_at_optimal: number(f, "pennation_angle_at_optimal", Some(0.0))?,
                max_contraction_velocity: pos(
                    number(f, "max_contraction_velocity", Some(10.0))?,
                    "max_contraction_velocity",
                )?,
                fmax_tendon_strain: pos(
                    number(f, "FmaxTendonStrain", Some(0.04))?,
                    "FmaxTendonStrain",
                )?,
                fmax_muscle_strain: pos(
                    number(f, "FmaxMuscleStrain", Some(0.6))?,
                    "FmaxMuscleStrain",
                )?,
                kshape_active: pos(number(f, "KshapeActive", Some(0.45))?, "KshapeActive")?,
                kshape_passive: pos(number(f, "KshapePassive", Some(5.0))?, "KshapePassive")?,
                af: pos(number(f, "Af", Some(0.25))?, "Af")?,
                flen: pos(number(f, "Flen", Some(1.4))?, "Flen")?,
                fv_extrapolation_threshold: pos(
                    number(f, "fv_linear_extrap_threshold", Some(0.95))?,
                    "fv_linear_extrap_threshold",
                )?,
                maximum_pennation_angle: pos(
                    number(f, "maximum_pennation_angle", Some(0.1f64.acos()))?,
                    "maximum_pennation_angle",
                )?,
                fiber_damping: number(f, "fiber_damping", Some(0.1))?,
                min_control: number(f, "min_control", Some(0.0))?,
                max_control: number(f, "max_control", Some(1.0))?,
                points,
                wraps,
            };
            if !(0.0..1.5).contains(&m.pennation_angle_at_optimal) {
                return Err(invalid(format!(
                    "{} has a pennation angle outside [0, 1.5) rad",
                    what(f)
                )));
            }
            if m.class == MuscleClass::Thelen2003 && !(m.flen > 1.0) {
                return Err(invalid(format!(
                    "{} has Flen {}, not above 1",
                    what(f),
                    m.flen
                )));
            }
            if !(m.maximum_pennation_angle <= std::f64::consts::FRAC_PI_2) {
                return Err(invalid(format!(
                    "{} has a maximum pennation angle above 90 degrees",
                    what(f)
                )));
            }
            if !(m.min_control <= m.max_control) {
                return Err(invalid(format!(
                    "{} has min_control above max_control",
                    what(f)
                )));
            }
            bounded_push(&mut self.doc.muscles, m, "muscles")?;
        }
        Ok(())
    }

    fn read_markers(&mut self) -> Result<()> {
        for m in set_objects(self.model, "MarkerSet") {
            let body = self.path_body(m)?;
            let marker = MarkerDoc {
                name: name_of(m),
                body,
                location: vec3(m, "location", Some(DVec3::ZERO))?,
            };
            bounded_push(&mut self.doc.markers, marker, "markers")?;
        }
        Ok(())
    }
}
