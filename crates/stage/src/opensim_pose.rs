//! An imported OpenSim model at one state, as the app shows it and poses it: the free
//! coordinates set by hand (clamped to their ranges) or read from a row of a coordinates file,
//! then forward kinematics, every muscle's path (path points and wrap tangent points), and
//! static optimization at that state through the same [`StaticOptimizer`] the command line's
//! `muscle --osim` runs over a motion: the generalized forces of inverse dynamics, each
//! muscle's activation and force. A pose held by hand is a static state (zero speeds and
//! accelerations: the torques are gravity's); a row of a motion carries the motion's speeds and
//! accelerations, processed as the command line processes them.
//!
//! [`OsimPose::update`] allocates nothing; the path points it gathers fill buffers sized when
//! the model is opened.

use std::path::Path;

use glam::{DAffine3, DVec3};
use muscle::wrap::WrapSurface;
use osim::analysis::{
    CoordinateMotion, StaticOptimizationOptions, StaticOptimizer, static_optimization,
};
use osim::paths::{PathEvaluator, PathSet};
use osim::{OsimModel, Storage};
use skeleton::Data;

use crate::error::StageError;
use crate::opensim::StaticOptimizationRun;

/// Static optimization over the loaded motion's span, owned, to run away from the pose (on a
/// worker thread): what `mannequin muscle --osim` runs over the same file.
#[derive(Debug, Clone)]
pub struct MotionAnalysis {
    model: OsimModel,
    motion: CoordinateMotion,
    span: (f64, f64),
    options: StaticOptimizationOptions,
}

impl MotionAnalysis {
    /// The span analysed (s).
    pub fn span(&self) -> (f64, f64) {
        self.span
    }

    /// Runs it: inverse dynamics and static optimization of every row of the span.
    pub fn run(self) -> Result<StaticOptimizationRun, StageError> {
        let result = static_optimization(
            &self.model,
            &self.motion,
            self.span.0,
            self.span.1,
            self.options,
        )?;
        Ok(StaticOptimizationRun {
            model: self.model,
            result,
        })
    }
}

/// Where the pose's speeds and accelerations come from.
#[derive(Debug, Clone)]
struct LoadedMotion {
    /// The file's name, for the panel.
    name: String,
    /// Coordinates, speeds and accelerations per row (the padding rows included).
    motion: CoordinateMotion,
    /// The file's own first and last times: the rows shown.
    span: (f64, f64),
    /// The row shown, while the pose follows the motion.
    row: Option<usize>,
}

/// An imported model at one state: coordinates, and what follows from them.
#[derive(Debug, Clone)]
pub struct OsimPose {
    model: OsimModel,
    name: String,
    paths: PathSet,
    eval: PathEvaluator,
    data: Data,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    defaults: Vec<f64>,
    q_axes: Vec<f64>,
    dl: Vec<f64>,
    /// Inverse dynamics' scratch, for a model without muscles.
    scratch: Vec<f64>,
    optimizer: Option<StaticOptimizer>,
    physiology: bool,
    activations: Vec<f64>,
    forces: Vec<f64>,
    torques: Vec<f64>,
    produced: Vec<f64>,
    feasible: bool,
    lengths: Vec<f64>,
    /// Path points of every muscle, muscle after muscle (world, m).
    points: Vec<DVec3>,
    /// Per muscle: its first point in `points` and how many.
    point_ranges: Vec<(usize, usize)>,
    motion: Option<LoadedMotion>,
}

/// Path points one muscle's path may have, wrap tangent points included (two per wrap).
fn path_capacity(model: &OsimModel, m: usize) -> usize {
    let doc = &model.document.muscles[m];
    doc.points.len() + 2 * doc.wraps.len()
}

impl OsimPose {
    /// Opens the `.osim` file at `path` at its coordinates' default values, with muscle
    /// physiology off (forces per unit activation `F_max`, OpenSim's default).
    ///
    /// Errors: the file cannot be read, is not a model the `osim` crate imports, or its paths
    /// cannot be evaluated.
    pub fn open(path: &Path) -> Result<OsimPose, StageError> {
        let model = OsimModel::load(path)?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        OsimPose::new(model, name)
    }

    /// The model `model` (shown as `name`) at its coordinates' default values.
    pub fn new(model: OsimModel, name: String) -> Result<OsimPose, StageError> {
        let paths = PathSet::new(&model)?;
        let (nq, nm) = (model.nq(), model.document.muscles.len());
        let defaults: Vec<f64> = (0..nq)
            .map(|i| {
                let name = &model.coordinates[i];
                let (lo, hi) = model.coordinate_ranges[i];
                model
                    .document
                    .joints
                    .iter()
                    .flat_map(|j| &j.coordinates)
                    .find(|c| &c.name == name)
                    .map_or(0.0, |c| c.default_value)
                    .clamp(lo.min(hi), hi.max(lo))
            })
            .collect();
        let capacity: usize = (0..nm).map(|m| path_capacity(&model, m)).sum();
        let mut pose = OsimPose {
            data: Data::new(&model.model),
            q_axes: vec![0.0; model.model.nv()],
            dl: vec![0.0; nq],
            scratch: vec![0.0; model.scratch_len()],
            q: defaults.clone(),
            qd: vec![0.0; nq],
            qdd: vec![0.0; nq],
            defaults,
            optimizer: None,
            physiology: false,
            activations: vec![0.0; nm],
            forces: vec![0.0; nm],
            torques: vec![0.0; nq],
            produced: vec![0.0; nq],
            feasible: false,
            lengths: vec![0.0; nm],
            points: Vec::with_capacity(capacity),
            point_ranges: vec![(0, 0); nm],
            motion: None,
            eval: PathEvaluator::default(),
            paths,
            name,
            model,
        };
        pose.set_physiology(false)?;
        pose.update()?;
        Ok(pose)
    }

    /// The imported model.
    pub fn model(&self) -> &OsimModel {
        &self.model
    }

    /// The file's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The free coordinates (rad or m), in the model's coordinate order.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// The coordinates' default values (the document's, within their ranges).
    pub fn defaults(&self) -> &[f64] {
        &self.defaults
    }

    /// Sets free coordinate `i` to `value`, clamped to its range, as a static state: the pose
    /// leaves the motion's row (speeds and accelerations become zero). Returns whether
    /// anything changed; call [`OsimPose::update`] after. A value that is not finite, or an `i`
    /// out of range, changes nothing.
    pub fn set_coordinate(&mut self, i: usize, value: f64) -> bool {
        let Some(&(lo, hi)) = self.model.coordinate_ranges.get(i) else {
            return false;
        };
        if !value.is_finite() {
            return false;
        }
        let v = value.clamp(lo.min(hi), hi.max(lo));
        let static_now = self.motion.as_ref().is_none_or(|m| m.row.is_none());
        if v == self.q[i] && static_now {
            return false;
        }
        self.leave_motion();
        self.q[i] = v;
        true
    }

    /// Every coordinate back to its default value, as a static state.
    pub fn reset(&mut self) {
        self.leave_motion();
        self.q.copy_from_slice(&self.defaults);
    }

    fn leave_motion(&mut self) {
        if let Some(m) = &mut self.motion {
            m.row = None;
        }
        self.qd.fill(0.0);
        self.qdd.fill(0.0);
    }

    /// Whether static optimization scales forces by the muscle models' capacity.
    pub fn physiology(&self) -> bool {
        self.physiology
    }

    /// Turns muscle physiology on or off (a model without muscles has no static
    /// optimization). Call [`OsimPose::update`] after.
    pub fn set_physiology(&mut self, on: bool) -> Result<(), StageError> {
        self.physiology = on;
        self.optimizer = if self.model.document.muscles.is_empty() {
            None
        } else {
            Some(StaticOptimizer::new(
                &self.model,
                StaticOptimizationOptions {
                    muscle_physiology: on,
                },
            )?)
        };
        Ok(())
    }

    /// Reads a coordinates file (`.mot`/`.sto`) for this model, processed as `mannequin
    /// muscle --osim` processes it (`lowpass_hz`: the cut-off, `None` for none), and shows its
    /// first row. Returns the time span.
    ///
    /// Errors: the file cannot be read or parsed, or lacks a free coordinate's column.
    pub fn load_motion(
        &mut self,
        path: &Path,
        lowpass_hz: Option<f64>,
    ) -> Result<(f64, f64), StageError> {
        let storage = Storage::load(path)?;
        let motion = CoordinateMotion::from_storage(&self.model, &storage, lowpass_hz)?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        // The file's own rows: the processing pads the motion at both ends.
        let span = match (storage.times.first(), storage.times.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (motion.times[0], motion.times[motion.times.len() - 1]),
        };
        self.motion = Some(LoadedMotion {
            name,
            motion,
            span,
            row: None,
        });
        self.set_time(span.0);
        Ok(span)
    }

    /// The motion's file name and time span, when one is loaded.
    pub fn motion(&self) -> Option<(&str, f64, f64)> {
        self.motion
            .as_ref()
            .map(|m| (m.name.as_str(), m.span.0, m.span.1))
    }

    /// The time of the motion's row the pose shows, `None` for a pose set by hand.
    pub fn time(&self) -> Option<f64> {
        let m = self.motion.as_ref()?;
        m.row.map(|r| m.motion.times[r])
    }

    /// Shows the motion's row at `t`, clamped to the file's time span (the last row at or
    /// before it): its coordinates, speeds and accelerations. Returns whether a motion is
    /// loaded; call [`OsimPose::update`] after.
    pub fn set_time(&mut self, t: f64) -> bool {
        let Some(m) = &mut self.motion else {
            return false;
        };
        let t = if t.is_nan() {
            m.span.0
        } else {
            t.clamp(m.span.0, m.span.1)
        };
        let times = &m.motion.times;
        // A little past `t`, so that a row's own time (printed and read back) finds it.
        let r = times
            .partition_point(|&x| x <= t + 1e-9 * (1.0 + t.abs()))
            .saturating_sub(1);
        m.row = Some(r);
        let (q, qd, qdd) = m.motion.row(r);
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        self.qdd.copy_from_slice(qdd);
        true
    }

    /// Static optimization over the loaded motion's span with the pose's physiology setting,
    /// to run with [`MotionAnalysis::run`]; `None` without a motion or without muscles.
    pub fn motion_analysis(&self) -> Option<MotionAnalysis> {
        let m = self.motion.as_ref()?;
        self.optimizer.as_ref()?;
        Some(MotionAnalysis {
            model: self.model.clone(),
            motion: m.motion.clone(),
            span: m.span,
            options: StaticOptimizationOptions {
                muscle_physiology: self.physiology,
            },
        })
    }

    /// Drops the motion; the pose stays, as a static state.
    pub fn clear_motion(&mut self) {
        self.motion = None;
        self.leave_motion();
    }

    /// Forward kinematics, the paths and static optimization at the current state.
    /// Allocates nothing.
    ///
    /// Errors: the state is not finite (it is, unless the model's functions give non-finite
    /// values).
    pub fn update(&mut self) -> Result<(), StageError> {
        self.model
            .forward_kinematics(&mut self.data, &self.q, &mut self.q_axes)?;
        self.points.clear();
        for m in 0..self.model.document.muscles.len() {
            let l = self.eval.evaluate(
                &self.model,
                &self.paths,
                m,
                &self.data,
                &self.q,
                &mut self.dl,
            );
            self.lengths[m] = l;
            let first = self.points.len();
            let room = self.points.capacity() - first;
            self.points.extend(self.eval.points().take(room));
            self.point_ranges[m] = (first, self.points.len() - first);
        }
        match &mut self.optimizer {
            Some(so) => {
                let status = so.solve_frame(
                    &self.model,
                    &self.q,
                    &self.qd,
                    &self.qdd,
                    &mut self.activations,
                )?;
                self.feasible = status == optim::QpStatus::Optimal;
                for ((f, a), c) in self
                    .forces
                    .iter_mut()
                    .zip(&self.activations)
                    .zip(&so.capacity)
                {
                    *f = a * c;
                }
                self.torques.copy_from_slice(&so.torques);
                so.produced(&self.activations, &mut self.produced);
            }
            None => {
                self.model.inverse_dynamics(
                    &mut self.data,
                    &self.q,
                    &self.qd,
                    &self.qdd,
                    &mut self.scratch,
                    &mut self.torques,
                )?;
                self.feasible = false;
                self.produced.fill(0.0);
            }
        }
        Ok(())
    }

    /// World transform of body `b` (document order) at the current state.
    pub fn world_from_body(&self, b: usize) -> DAffine3 {
        self.model.world_from_body(&self.data, b)
    }

    /// For each joint: the world positions of its frame on the parent body and on the child
    /// body (equal unless the joint translates).
    pub fn joint_positions(&self) -> impl Iterator<Item = (DVec3, DVec3)> + '_ {
        self.model.document.joints.iter().map(|j| {
            let on = |o: &osim::document::Offset| {
                self.world_from_body(o.body).transform_point3(o.translation)
            };
            (on(&j.parent), on(&j.child))
        })
    }

    /// World positions of the markers, in document order.
    pub fn markers(&self) -> impl Iterator<Item = (&str, DVec3)> + '_ {
        self.model.document.markers.iter().map(|m| {
            (
                m.name.as_str(),
                self.world_from_body(m.body).transform_point3(m.location),
            )
        })
    }

    /// The wrap surfaces: world transform of each surface frame and its shape.
    pub fn wraps(&self) -> impl Iterator<Item = (&str, DAffine3, &WrapSurface)> + '_ {
        self.paths.wraps.iter().map(|w| {
            (
                w.name.as_str(),
                self.world_from_body(w.body) * w.body_from_surface,
                &w.surface,
            )
        })
    }

    /// Muscle `m`'s path at the current state (path points and wrap tangent points, world).
    pub fn muscle_path(&self, m: usize) -> &[DVec3] {
        let (first, n) = self.point_ranges[m];
        &self.points[first..first + n]
    }

    /// Muscle-tendon lengths (m), in document order.
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }

    /// Activations of static optimization at the current state (zero without muscles).
    pub fn activations(&self) -> &[f64] {
        &self.activations
    }

    /// Muscle forces `a F0` (N).
    pub fn forces(&self) -> &[f64] {
        &self.forces
    }

    /// Generalized forces of inverse dynamics at the current state, per free coordinate
    /// (N m or N): gravity's alone for a static state.
    pub fn torques(&self) -> &[f64] {
        &self.torques
    }

    /// Generalized forces the muscles produce at the current activations.
    pub fn produced(&self) -> &[f64] {
        &self.produced
    }

    /// Whether the muscles carry the torques within their activation bounds.
    pub fn feasible(&self) -> bool {
        self.feasible
    }
}
