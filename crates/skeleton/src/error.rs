//! Errors of the skeleton crate.

use thiserror::Error;

/// What can go wrong when building or querying a model.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SkeletonError {
    /// An anthropometric input is not a finite positive number, or lies outside the range the
    /// model is built for.
    #[error("invalid {field}: {value} ({reason})")]
    InvalidAnthropometry {
        /// Which field of the spec.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A sex that is not F or M.
    #[error("invalid sex '{0}' (expected F or M)")]
    InvalidSex(String),
    /// A preset name that is not one of P5F, P50F, P95F, P5M, P50M, P95M.
    #[error("unknown preset '{0}' (expected one of P5F, P50F, P95F, P5M, P50M, P95M)")]
    UnknownPreset(String),
    /// A DOF, segment or point name that the model does not have.
    #[error("unknown {kind} '{name}'")]
    UnknownName {
        /// "DOF", "segment" or "point".
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// A vector whose length does not match the model.
    #[error("{what} has length {got}, expected {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The model's length.
        expected: usize,
    },
    /// A model that cannot be built as specified (bad parent order, bad axis, ...).
    #[error("invalid model: {0}")]
    InvalidModel(String),
}
