//! Errors of the OpenSim import.

use thiserror::Error;

/// What went wrong reading an OpenSim model or storage file, or running an analysis on it.
#[derive(Debug, Error)]
pub enum OsimError {
    /// The file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The document is not well-formed XML or not an OpenSim model document.
    #[error("not an OpenSim model: {0}")]
    Document(String),
    /// An element this importer does not handle (named, never skipped silently).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A value is missing, malformed, non-finite or out of bounds.
    #[error("invalid: {0}")]
    Invalid(String),
    /// A storage (.sto/.mot) file is malformed.
    #[error("storage: {0}")]
    Storage(String),
    /// The skeleton model built from the document was refused.
    #[error("model: {0}")]
    Model(#[from] skeleton::SkeletonError),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, OsimError>;
