//! The engine's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the headless engine: reading or writing a scene, building a
/// body, compiling a scene onto it, reading an OBJ file, exporting or importing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StageError {
    /// A scene file could not be read.
    #[error("cannot read scene file {path}: {error}")]
    SceneRead {
        /// The file.
        path: PathBuf,
        /// The IO error (in the message, not a separate cause: printed once).
        error: std::io::Error,
    },
    /// A scene file is not valid scene JSON.
    #[error("malformed scene: {error} (in scene {path})")]
    SceneParse {
        /// The file.
        path: PathBuf,
        /// The JSON error (with line and column; in the message, printed once).
        error: serde_json::Error,
    },
    /// A scene is well-formed JSON but says something impossible (unknown DOF, bad value).
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    /// An IK target the solver cannot use (unknown point, non-finite position).
    #[error("invalid IK target: {0}")]
    InvalidTarget(String),
    /// The human model could not be built or queried.
    #[error("human model: {0}")]
    Model(#[from] skeleton::SkeletonError),
    /// The model lacks a segment, joint or point the avatar mesh needs.
    #[error("the model has no {kind} named {name}, which the avatar mesh needs")]
    MissingPart {
        /// "segment", "DOF" or "point".
        kind: &'static str,
        /// The missing name.
        name: String,
    },
    /// A file could not be written.
    #[error("{what} {path}: {error}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed ("cannot create", ...).
        what: &'static str,
        /// The IO error (in the message, printed once).
        error: std::io::Error,
    },
    /// An OBJ file (human mesh or prop) could not be read or used.
    #[error("OBJ file {path}: {reason}")]
    Obj {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// An OpenSim model or storage file could not be imported or analysed.
    #[error("OpenSim")]
    Osim(#[from] osim::OsimError),
    /// A muscle solid could not be built or compiled for the finite elements.
    #[error("muscle solid")]
    Fem(#[from] muscle::fem::FemError),
}
