//! OpenSim models in mannequin: the `.osim` model document read into a skeleton model with
//! muscles ([`document`], [`model`], [`paths`]), OpenSim's storage files ([`storage`]), the
//! coordinate processing of OpenSim's analysis tools ([`signal`]) and static optimization over
//! a motion as OpenSim's `StaticOptimization` analysis runs it ([`analysis`]).
//!
//! Conventions: SI units (m, kg, s, N, N·m), angles in radians inside the crate (motion
//! files in degrees are converted on reading); the world is OpenSim's ground turned so that
//! gravity points along `-z` (see [`model`]); a moment arm is `r = -dL/dq`, and a muscle of
//! tension `F` adds `r F` to the generalized force of its coordinate.

// Comparisons are written negated where NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod document;
pub mod error;
pub mod function;
pub mod model;
pub mod paths;
pub mod signal;
pub mod storage;

pub use error::{OsimError, Result};
pub use model::OsimModel;
pub use storage::Storage;

use std::path::Path;

/// Reads a UTF-8 text file of at most `max` bytes.
pub(crate) fn read_text(path: &Path, max: usize) -> Result<String> {
    let io = |e: std::io::Error| OsimError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.len() > max as u64 {
        return Err(OsimError::Io {
            path: path.display().to_string(),
            message: format!("{} bytes, more than the {max} accepted", meta.len()),
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    String::from_utf8(bytes).map_err(|_| OsimError::Io {
        path: path.display().to_string(),
        message: "not UTF-8 text".into(),
    })
}
