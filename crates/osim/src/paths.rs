//! Muscle paths of an imported model: path points (fixed, conditional, moving) and wrap
//! surfaces, their length and the length's derivative with respect to every DOF.
//!
//! The path at a posture is built as OpenSim builds it: the active points in order (a
//! conditional point within its coordinate range widened by 1e-5; a moving point's functions
//! read their coordinates clamped to their ranges), then each
//! wrap of the muscle in turn, over the segments within its point range (including tangent
//! points of wraps placed before it), takes the segment whose wrapping adds the least length
//! and inserts its two tangent points; with several wraps the whole set is repeated until the
//! length changes by less than 0.5 mm (at most 8 passes), as OpenSim does.
//! The derivative `dL/dq` (over the free coordinates: the skeleton's axes' derivatives taken
//! through `J^T`, a moving or conditional point reading a dependent coordinate through its
//! coupler) holds each tangent point fixed on its wrap surface's body (the
//! envelope theorem for a shortest path; it is also the generalized force per newton of
//! tension that the path applies to the bodies). A moment arm is `-dL/dq`.
//! [`PathEvaluator::evaluate`] allocates nothing once its buffers have grown to the path.

use glam::{DAffine3, DVec3};
use muscle::wrap::{Quadrant, WrapSurface};
use skeleton::{Data, JointKind};

use crate::document::PathPointKind;
use crate::error::{OsimError, Result};
use crate::model::{CoordinateSource, OsimModel, body_fixed_xyz};

/// A wrap surface placed on a body.
#[derive(Debug, Clone)]
pub struct PlacedWrap {
    /// Name.
    pub name: String,
    /// Body index.
    pub body: usize,
    /// Transform from the surface frame to the body frame.
    pub body_from_surface: DAffine3,
    /// Shape and quadrant.
    pub surface: WrapSurface,
}

/// What a path's coordinate-dependent point reads: a free coordinate, a locked value or a
/// dependent coordinate (see [`CoordinateSource`]).
type CoordRef = CoordinateSource;

#[derive(Debug, Clone)]
enum PointKind {
    Fixed,
    Conditional(CoordRef, f64, f64),
    Moving(Box<[Option<(CoordRef, crate::function::Function)>; 3]>),
}

#[derive(Debug, Clone)]
struct Point {
    body: usize,
    location: DVec3,
    kind: PointKind,
}

/// One muscle's path, resolved against the model.
#[derive(Debug, Clone)]
pub struct MusclePath {
    points: Vec<Point>,
    /// `(wrap index into PathSet::wraps, first, last)` with 0-based original point indices.
    wraps: Vec<(usize, usize, usize)>,
}

/// Every muscle path of a model and the wrap surfaces they use.
#[derive(Debug, Clone)]
pub struct PathSet {
    /// Wrap surfaces, in document order.
    pub wraps: Vec<PlacedWrap>,
    /// Paths, in muscle order.
    pub paths: Vec<MusclePath>,
}

fn coord_ref(model: &OsimModel, name: &str) -> Result<CoordRef> {
    model.coordinate_source(name).cloned().ok_or_else(|| {
        OsimError::Invalid(format!(
            "a path point reads the coordinate {name:?}, which no joint has"
        ))
    })
}

impl PathSet {
    /// Resolves the paths of every muscle of `model`.
    pub fn new(model: &OsimModel) -> Result<PathSet> {
        let doc = &model.document;
        let wraps = doc
            .wrap_objects
            .iter()
            .map(|w| {
                let shape = w.shape;
                let quadrant = Quadrant::parse(&w.quadrant).ok_or_else(|| {
                    OsimError::Invalid(format!("wrap {:?} has quadrant {:?}", w.name, w.quadrant))
                })?;
                Ok(PlacedWrap {
                    name: w.name.clone(),
                    body: w.frame.body,
                    body_from_surface: DAffine3::from_mat3_translation(
                        body_fixed_xyz(w.frame.orientation),
                        w.frame.translation,
                    ),
                    surface: WrapSurface { shape, quadrant },
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut paths = Vec::with_capacity(doc.muscles.len());
        for m in &doc.muscles {
            let mut points = Vec::with_capacity(m.points.len());
            for p in &m.points {
                let kind = match &p.kind {
                    PathPointKind::Fixed => PointKind::Fixed,
                    PathPointKind::Conditional { coordinate, range } => {
                        PointKind::Conditional(coord_ref(model, coordinate)?, range.0, range.1)
                    }
                    PathPointKind::Moving { functions } => {
                        let mut f: [Option<(CoordRef, crate::function::Function)>; 3] =
                            [None, None, None];
                        for k in 0..3 {
                            if let Some((c, func)) = &functions[k] {
                                f[k] = Some((coord_ref(model, c)?, func.clone()));
                            }
                        }
                        PointKind::Moving(Box::new(f))
                    }
                };
                points.push(Point {
                    body: p.body,
                    location: p.location,
                    kind,
                });
            }
            let n = points.len();
            let mut ws = Vec::with_capacity(m.wraps.len());
            for w in &m.wraps {
                let first = if w.range.0 < 1 {
                    0
                } else {
                    (w.range.0 as usize - 1).min(n - 1)
                };
                let last = if w.range.1 < 1 {
                    n - 1
                } else {
                    (w.range.1 as usize - 1).min(n - 1)
                };
                if first >= last {
                    return Err(OsimError::Invalid(format!(
                        "muscle {:?} wraps {:?} over the point range {:?}, which holds no segment",
                        m.name, doc.wrap_objects[w.object].name, w.range
                    )));
                }
                ws.push((w.object, first, last));
            }
            paths.push(MusclePath { points, wraps: ws });
        }
        Ok(PathSet { wraps, paths })
    }
}

/// A point of the current path.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    /// Body the point moves with.
    body: usize,
    /// World position.
    p: DVec3,
    /// Original point index, or `usize::MAX` for a tangent point.
    orig: usize,
    /// Wrap index (for tangent points), `usize::MAX` otherwise.
    wrap: usize,
    /// Which tangent point (1 or 2), 0 for path points.
    side: u8,
    /// Surface length to the next anchor when this is tangent point 1.
    surface: f64,
    /// For moving points, `dp/dq_dof` in the world and the DOF (up to three).
    moving: [(usize, DVec3); 3],
}

/// Buffers for evaluating paths; one per thread.
#[derive(Debug, Clone, Default)]
pub struct PathEvaluator {
    anchors: Vec<Anchor>,
    force: Vec<DVec3>,
    /// `dL/dq_axes` over the skeleton's DOFs (coupled models).
    dl_axes: Vec<f64>,
}

fn segment_length(anchors: &[Anchor], k: usize) -> f64 {
    let (a, b) = (&anchors[k], &anchors[k + 1]);
    if a.side == 1 && b.side == 2 && a.wrap == b.wrap {
        a.surface
    } else {
        (b.p - a.p).length()
    }
}

fn total_length(anchors: &[Anchor]) -> f64 {
    (0..anchors.len().saturating_sub(1))
        .map(|k| segment_length(anchors, k))
        .sum()
}

impl PathEvaluator {
    /// Length of muscle `m`'s path at the coordinates `q` (length [`OsimModel::nq`]) whose
    /// forward kinematics `data` holds ([`OsimModel::forward_kinematics`]), and `dl_dq`
    /// (length `nq`) its derivative with respect to the coordinates: `J^T dL/dq_axes` for the
    /// bodies' motion plus the moving points' own terms. Returns the length (m).
    pub fn evaluate(
        &mut self,
        model: &OsimModel,
        set: &PathSet,
        m: usize,
        data: &Data,
        q: &[f64],
        dl_dq: &mut [f64],
    ) -> f64 {
        let path = &set.paths[m];
        let value = |c: &CoordRef| model.coordinate_value(c, q).0;
        self.anchors.clear();
        for (k, pt) in path.points.iter().enumerate() {
            let w = model.world_from_body(data, pt.body);
            let mut loc = pt.location;
            let mut moving = [(usize::MAX, DVec3::ZERO); 3];
            match &pt.kind {
                PointKind::Fixed => {}
                PointKind::Conditional(c, lo, hi) => {
                    // Active within its range widened by 1e-5 at both ends, as OpenSim's.
                    let v = value(c);
                    if !(v >= *lo - 1e-5 && v <= *hi + 1e-5) {
                        continue;
                    }
                }
                PointKind::Moving(f) => {
                    for (axis, entry) in f.iter().enumerate() {
                        if let Some((c, func)) = entry {
                            // The coordinate clamped to its range, as OpenSim's; no slope
                            // outside it.
                            let (x, d) = model.coordinate_value(c, q);
                            let (lo, hi) = match c {
                                CoordRef::Free(i) => model.coordinate_ranges[*i],
                                CoordRef::Dependent(k) => model.dependents[*k].range,
                                CoordRef::Fixed(_) => (x, x),
                            };
                            let inside = x >= lo && x <= hi;
                            let (v, dv) = func.value_and_slope(x.clamp(lo, hi));
                            loc[axis] = v;
                            if let (Some((i, dx)), true) = (d, inside) {
                                moving[axis] = (i, w.matrix3 * (DVec3::AXES[axis] * (dv * dx)));
                            }
                        }
                    }
                }
            }
            self.anchors.push(Anchor {
                body: pt.body,
                p: w.transform_point3(loc),
                orig: k,
                wrap: usize::MAX,
                side: 0,
                surface: 0.0,
                moving,
            });
        }
        if !path.wraps.is_empty() {
            let mut last = f64::INFINITY;
            // As OpenSim: one pass for one wrap; with several, passes until the length
            // changes by less than 0.5 mm, at most 8.
            for _round in 0..8 {
                for &(wi, first, lastp) in &path.wraps {
                    self.anchors.retain(|a| a.wrap != wi);
                    let placed = &set.wraps[wi];
                    let world_from_surface =
                        model.world_from_body(data, placed.body) * placed.body_from_surface;
                    let surface_from_world = world_from_surface.inverse();
                    // Current-path indices of the range.
                    let s = self
                        .anchors
                        .iter()
                        .position(|a| a.orig != usize::MAX && a.orig >= first);
                    let e = self
                        .anchors
                        .iter()
                        .rposition(|a| a.orig != usize::MAX && a.orig <= lastp);
                    let (Some(s), Some(e)) = (s, e) else { continue };
                    let mut best: Option<(usize, f64, muscle::wrap::Wrap)> = None;
                    for k in s..e {
                        let (a, b) = (self.anchors[k], self.anchors[k + 1]);
                        if a.side == 1 && b.side == 2 && a.wrap == b.wrap {
                            continue;
                        }
                        let p1 = surface_from_world.transform_point3(a.p);
                        let p2 = surface_from_world.transform_point3(b.p);
                        if let Some(w) = placed.surface.wrap(p1, p2) {
                            let change = w.total_length(p1, p2) - (p2 - p1).length();
                            if best.as_ref().is_none_or(|b| change < b.1) {
                                best = Some((k, change, w));
                            }
                        }
                    }
                    if let Some((k, _, w)) = best {
                        let t = |p: DVec3, side: u8, surface: f64| Anchor {
                            body: placed.body,
                            p: world_from_surface.transform_point3(p),
                            orig: usize::MAX,
                            wrap: wi,
                            side,
                            surface,
                            moving: [(usize::MAX, DVec3::ZERO); 3],
                        };
                        self.anchors.insert(k + 1, t(w.t2, 2, 0.0));
                        self.anchors.insert(k + 1, t(w.t1, 1, w.surface_length));
                    }
                }
                let l = total_length(&self.anchors);
                if path.wraps.len() == 1 || (l - last).abs() < 5e-4 {
                    break;
                }
                last = l;
            }
        }
        // Unit "force" on each anchor: u_in - u_out, with u the unit vector along a segment;
        // surface segments carry none.
        let n = self.anchors.len();
        self.force.clear();
        self.force.resize(n, DVec3::ZERO);
        let mut length = 0.0;
        for k in 0..n.saturating_sub(1) {
            let (a, b) = (&self.anchors[k], &self.anchors[k + 1]);
            if a.side == 1 && b.side == 2 && a.wrap == b.wrap {
                length += a.surface;
                continue;
            }
            let d = b.p - a.p;
            let l = d.length();
            length += l;
            if l > 0.0 {
                let u = d / l;
                self.force[k] -= u;
                self.force[k + 1] += u;
            }
        }
        // dL/dq_i = sum over anchors moved by DOF i of force . dp/dq_i; with coupled axes,
        // over the axes first, then taken to the coordinates (J^T).
        let mdl = &model.model;
        let mut axes = std::mem::take(&mut self.dl_axes);
        let dl_axes: &mut [f64] = if model.direct {
            dl_dq
        } else {
            axes.clear();
            axes.resize(mdl.nv(), 0.0);
            &mut axes
        };
        dl_axes.fill(0.0);
        for (a, g) in self.anchors.iter().zip(&self.force) {
            let Some(mut j) = model.bodies[a.body].joint else {
                continue;
            };
            loop {
                let f = &data.world_from_joint[j];
                let axis = f.matrix3.z_axis;
                dl_axes[j] += match mdl.kinds[j] {
                    JointKind::Revolute => axis.dot((a.p - f.translation).cross(*g)),
                    JointKind::Prismatic => axis.dot(*g),
                };
                let p = mdl.parents[j];
                if p == skeleton::model::NO_PARENT {
                    break;
                }
                j = p;
            }
        }
        if !model.direct {
            model.to_coordinates(q, &axes, dl_dq);
        }
        self.dl_axes = axes;
        // The moving points' own terms, in the coordinates.
        for (a, g) in self.anchors.iter().zip(&self.force) {
            for &(i, dp) in &a.moving {
                if i != usize::MAX {
                    dl_dq[i] += g.dot(dp);
                }
            }
        }
        length
    }

    /// World positions of the current path's points after the last [`Self::evaluate`]
    /// (path points and tangent points, in order).
    pub fn points(&self) -> impl Iterator<Item = DVec3> + '_ {
        self.anchors.iter().map(|a| a.p)
    }
}
