//! Export of postures and motions to the formats other tools read, and import of an exported
//! posture.
//!
//! - [`gltf`]: glTF 2.0 (`.glb`, or `.gltf` + `.bin`): the skinned avatar, the skeleton as
//!   named nodes (one per joint frame of the model), inverse bind matrices, the posture as node
//!   rotations (and the root's translation), the scene's obstacles as separate meshes, the
//!   joint angles and the measures in `extras`, and a motion as an animation.
//! - [`bvh`]: Biovision Hierarchy (`.bvh`) of a posture or a motion, for animation tools.
//! - [`import`]: reads the posture back from an exported `.glb` / `.gltf`.
//!
//! # Axes
//! The model's world is +Z up, +X forward, +Y to the avatar's left. glTF (and the BVH files
//! written here) are +Y up with the front of the asset facing +Z, so both files carry the
//! rotation [`yup_from_zup`]: model `(x, y, z)` becomes `(y, z, x)` (a proper rotation: left
//! becomes +X, up +Y, forward +Z). In the glTF the rotation is the root node `mannequin`,
//! and every joint node below it keeps the model's own frames; in the BVH it is folded into
//! the root joint's channels.
//!
//! # Writes
//! Every file is written atomically ([`crate::io::write_atomic`]; a `.gltf` and its buffer as
//! one, by naming the buffer after its content, [`gltf::write_gltf`]): a failed or killed
//! export leaves an earlier file of the same name intact, and a failure reports the path and
//! the reason.

pub mod bvh;
pub mod gltf;
pub mod import;
mod props;

use std::path::{Path, PathBuf};

use glam::{DMat3, DQuat};
use optim::geometry::Obstacle;
use skeleton::Model;

pub use import::{ImportedPosture, import_posture, import_posture_bytes};

/// Errors of exporting or importing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// The input is inconsistent (posture length, motion frames, non-finite values).
    #[error("cannot export: {0}")]
    Invalid(String),
    /// Writing a file failed (the earlier file, if any, is intact), or the avatar or the
    /// model could not be built.
    #[error(transparent)]
    Stage(#[from] crate::error::StageError),
    /// The model rejected a posture.
    #[error("model: {0}")]
    Model(#[from] skeleton::SkeletonError),
    /// Reading a file failed.
    #[error("cannot read {path}: {error}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The reason (in the message, printed once).
        error: std::io::Error,
    },
    /// The file is not a glTF this program can read, or not one it wrote.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The glTF container could not be encoded.
    #[error("glTF encoding: {0}")]
    Encode(String),
}

/// A motion to export: postures of the full model at increasing times.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionClip {
    /// Frame times (s), strictly increasing, starting at 0.
    pub times_s: Vec<f64>,
    /// One posture per frame (each of length [`Model::nv`] of the exported model).
    pub frames: Vec<Vec<f64>>,
}

impl MotionClip {
    /// A clip of the full `model` from frames over a subset of its DOF (the motion problem's
    /// reduced model, e.g. the 21-DOF upper body): `values` holds one row of
    /// `dof_names.len()` values per time, and every other DOF keeps its value in `base`.
    ///
    /// Errors: a DOF the model does not have, rows of the wrong length, times that do not
    /// increase, non-finite values.
    pub fn from_named(
        model: &Model,
        base: &[f64],
        dof_names: &[String],
        times_s: &[f64],
        values: &[f64],
    ) -> Result<MotionClip, ExportError> {
        if base.len() != model.nv() {
            return Err(ExportError::Invalid(format!(
                "base posture has {} values, the model {} DOF",
                base.len(),
                model.nv()
            )));
        }
        if values.len() != times_s.len() * dof_names.len() {
            return Err(ExportError::Invalid(format!(
                "{} values for {} frames of {} DOF",
                values.len(),
                times_s.len(),
                dof_names.len()
            )));
        }
        let index: Vec<usize> = dof_names
            .iter()
            .map(|n| {
                model
                    .dof_index(n)
                    .map_err(|_| ExportError::Invalid(format!("the model has no DOF {n}")))
            })
            .collect::<Result<_, _>>()?;
        let frames = (0..times_s.len())
            .map(|k| {
                let mut q = base.to_vec();
                for (c, &i) in index.iter().enumerate() {
                    q[i] = values[k * dof_names.len() + c];
                }
                q
            })
            .collect();
        let clip = MotionClip {
            times_s: times_s.to_vec(),
            frames,
        };
        clip.check(model)?;
        Ok(clip)
    }

    /// Checks lengths, finiteness and increasing times.
    pub fn check(&self, model: &Model) -> Result<(), ExportError> {
        if self.times_s.is_empty() || self.times_s.len() != self.frames.len() {
            return Err(ExportError::Invalid(format!(
                "a motion needs one posture per time ({} times, {} postures)",
                self.times_s.len(),
                self.frames.len()
            )));
        }
        if self.times_s.iter().any(|t| !t.is_finite())
            || self.times_s.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(ExportError::Invalid(
                "motion times must be finite and strictly increasing".into(),
            ));
        }
        for q in &self.frames {
            check_posture(model, q)?;
        }
        Ok(())
    }

    /// The time step between the first two frames (s); `1/30` s for a single frame.
    pub fn frame_time_s(&self) -> f64 {
        match self.times_s.as_slice() {
            [a, b, ..] => b - a,
            _ => 1.0 / 30.0,
        }
    }
}

/// What to export: a model in a posture, its environment, and optionally a motion.
#[derive(Debug, Clone, Copy)]
pub struct ExportInput<'a> {
    /// The model (its DOF names name the nodes).
    pub model: &'a Model,
    /// The posture (length `nv`; with a motion, the node rest values: usually its first frame).
    pub q: &'a [f64],
    /// Environment obstacles, exported as separate meshes.
    pub obstacles: &'a [Obstacle],
    /// Extra facts stored in the glTF scene's `extras` beside the posture (e.g. `measures`,
    /// `solve`); must be a JSON object or null.
    pub extras: &'a serde_json::Value,
    /// A motion, exported as an animation.
    pub motion: Option<&'a MotionClip>,
    /// Name of the scene (and of the animation).
    pub name: &'a str,
}

/// Checks a posture's length and finiteness against a model.
pub fn check_posture(model: &Model, q: &[f64]) -> Result<(), ExportError> {
    if q.len() != model.nv() {
        return Err(ExportError::Invalid(format!(
            "posture has {} values, the model {} DOF",
            q.len(),
            model.nv()
        )));
    }
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(ExportError::Invalid(format!(
            "{} is not finite",
            model.dof_names[i]
        )));
    }
    Ok(())
}

/// The rotation from the model's +Z-up world to glTF's +Y-up frame: model `(x, y, z)` goes
/// to `(y, z, x)`.
pub fn yup_from_zup() -> DMat3 {
    DMat3::from_cols(glam::DVec3::Z, glam::DVec3::X, glam::DVec3::Y)
}

/// [`yup_from_zup`] as a quaternion.
pub fn yup_from_zup_quat() -> DQuat {
    DQuat::from_mat3(&yup_from_zup())
}

/// Which file a path asks for, from its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Binary glTF.
    Glb,
    /// JSON glTF with a `.bin` beside it.
    Gltf,
    /// Biovision Hierarchy.
    Bvh,
}

impl Format {
    /// The format of a path's extension (`.glb`, `.gltf`, `.bvh`, any case).
    pub fn of_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "glb" => Some(Format::Glb),
            "gltf" => Some(Format::Gltf),
            "bvh" => Some(Format::Bvh),
            _ => None,
        }
    }
}

/// Writes `input` to `path` in the format of its extension (`.glb`, `.gltf` with a `.bin`
/// beside it, or `.bvh`); returns the files written.
pub fn export_to_path(input: &ExportInput<'_>, path: &Path) -> Result<Vec<PathBuf>, ExportError> {
    match Format::of_path(path) {
        Some(Format::Glb) => {
            gltf::write_glb(input, path)?;
            Ok(vec![path.to_path_buf()])
        }
        Some(Format::Gltf) => gltf::write_gltf(input, path),
        Some(Format::Bvh) => {
            bvh::write_bvh(input, path)?;
            Ok(vec![path.to_path_buf()])
        }
        None => Err(ExportError::Invalid(format!(
            "{}: unknown extension (use .glb, .gltf or .bvh)",
            path.display()
        ))),
    }
}

/// What a posture export stores in the scene's `extras` besides the anthropometry and the
/// angles: the measures, the static torques by DOF name (N m; N for the root's
/// translations) with the support forces of the standing feet, the ergonomic assessment (RULA,
/// L4/L5, strength, balance, the scene's NIOSH lift) and, when given, the solve's report.
pub fn posture_extras(
    session: &crate::Session,
    solve: Option<serde_json::Value>,
) -> serde_json::Value {
    let m = &*session.model;
    let a = &session.analyses;
    let torques: serde_json::Map<String, serde_json::Value> = m
        .dof_names
        .iter()
        .zip(&a.torques)
        .map(|(n, t)| (n.clone(), serde_json::json!(crate::finite_or_zero(*t))))
        .collect();
    let supports: Vec<serde_json::Value> = a
        .supports
        .iter()
        .zip(&a.support_forces)
        .map(|((_, name), f)| serde_json::json!({ "point": name, "force_n": f.to_array() }))
        .collect();
    // RULA, L4/L5, strength and balance, and the scene's NIOSH lift, each with its source,
    // as `mannequin ergo --json` prints them.
    let mut ergonomics = serde_json::to_value(&a.assessment).unwrap_or(serde_json::Value::Null);
    if let (Some(Ok(lift)), Some(map)) = (&a.lift, ergonomics.as_object_mut()) {
        map.insert(
            "lift".into(),
            serde_json::to_value(lift).unwrap_or(serde_json::Value::Null),
        );
    }
    let mut extras = serde_json::json!({
        "measures": a.measures,
        "static_torques_nm": torques,
        "supports": supports,
        "ergonomics": ergonomics,
    });
    if let (Some(solve), Some(map)) = (solve, extras.as_object_mut()) {
        map.insert("solve".into(), solve);
    }
    extras
}

/// Exports the session's model, posture, objects (each shape drawn, whether it collides or
/// not) and [`posture_extras`] to `path` (`.glb`, `.gltf` or `.bvh`, by its extension).
pub fn export_session(
    session: &crate::Session,
    path: &Path,
    solve: Option<serde_json::Value>,
) -> Result<Vec<PathBuf>, ExportError> {
    let obstacles: Vec<Obstacle> = session
        .objects
        .iter()
        .flat_map(|o| o.shapes.iter().cloned())
        .collect();
    let extras = posture_extras(session, solve);
    let input = ExportInput {
        model: &session.model,
        q: &session.q,
        obstacles: &obstacles,
        extras: &extras,
        motion: None,
        name: "mannequin posture",
    };
    export_to_path(&input, path)
}

/// The app's import: reads a posture exported by this program and applies it to the session
/// (every DOF the file names, clamped to its range; the targets follow the new posture).
/// Returns the imported posture; the world is unchanged on error.
pub fn import_into_session(
    world: &mut crate::Session,
    path: &Path,
) -> Result<ImportedPosture, ExportError> {
    let imported = import_posture(path)?;
    let mut q = world.q.clone();
    for (name, v) in &imported.posture {
        let i = world
            .model
            .dof_index(name)
            .map_err(|_| ExportError::Format {
                path: path.to_path_buf(),
                reason: format!("the current model has no DOF {name}"),
            })?;
        q[i] = v.clamp(world.model.lower[i], world.model.upper[i]);
    }
    world.q = q;
    world.frozen_values.clone_from(&world.q);
    world.update_kinematics()?;
    world.pin_targets_here();
    Ok(imported)
}
