//! OpenSim models as every face runs them: a `.osim` model and a coordinates file in,
//! inverse dynamics and static optimization over the motion out, written as OpenSim's
//! storage files (see the `osim` crate for the conventions and algorithms).

use std::path::{Path, PathBuf};

use osim::analysis::{
    CoordinateMotion, StaticOptimizationOptions, StaticOptimizationResult, static_optimization,
};
use osim::{OsimModel, Storage};

use crate::error::StageError;

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticOptimizationJob {
    /// The model (`.osim`).
    pub model: PathBuf,
    /// Coordinates over time (`.mot` or `.sto`; degrees when its header says so).
    pub coordinates: PathBuf,
    /// First time analysed (s).
    pub from: f64,
    /// Last time analysed (s).
    pub to: f64,
    /// Scale muscle forces by their force-length-velocity capacity.
    pub physiology: bool,
    /// Low-pass cut-off of the coordinates (Hz), `None` for none (OpenSim's default).
    pub lowpass_hz: Option<f64>,
    /// Read `Thelen2003Muscle` elements as `Thelen2003Muscle_Deprecated` (the class OpenSim
    /// 4.6 runs older models with, e.g. its arm26 reference results).
    pub thelen_as_deprecated: bool,
}

/// The model and the result.
#[derive(Debug, Clone)]
pub struct StaticOptimizationRun {
    /// The imported model.
    pub model: OsimModel,
    /// Activations, forces, torques and residuals per analysed row.
    pub result: StaticOptimizationResult,
}

/// Imports the model, processes the coordinates and runs static optimization.
pub fn run_static_optimization(
    job: &StaticOptimizationJob,
) -> Result<StaticOptimizationRun, StageError> {
    let text = std::fs::read_to_string(&job.model).map_err(|e| {
        StageError::Osim(osim::OsimError::Io {
            path: job.model.display().to_string(),
            message: e.to_string(),
        })
    })?;
    let text = if job.thelen_as_deprecated {
        text.replace("<Thelen2003Muscle ", "<Thelen2003Muscle_Deprecated ")
            .replace("<Thelen2003Muscle>", "<Thelen2003Muscle_Deprecated>")
            .replace("</Thelen2003Muscle>", "</Thelen2003Muscle_Deprecated>")
    } else {
        text
    };
    let model = OsimModel::from_xml(&text)?;
    let storage = Storage::load(&job.coordinates)?;
    let motion = CoordinateMotion::from_storage(&model, &storage, job.lowpass_hz)?;
    let result = static_optimization(
        &model,
        &motion,
        job.from,
        job.to,
        StaticOptimizationOptions {
            muscle_physiology: job.physiology,
        },
    )?;
    Ok(StaticOptimizationRun { model, result })
}

/// Writes `PREFIX_StaticOptimization_activation.sto`, `PREFIX_StaticOptimization_force.sto`
/// and `PREFIX_InverseDynamics.sto`, each atomically; returns their paths.
pub fn write_storages(
    run: &StaticOptimizationRun,
    prefix: &Path,
) -> Result<Vec<PathBuf>, StageError> {
    let base = prefix.display().to_string();
    let files = [
        (
            format!("{base}_StaticOptimization_activation.sto"),
            run.result.activation_storage(),
        ),
        (
            format!("{base}_StaticOptimization_force.sto"),
            run.result.force_storage(),
        ),
        (
            format!("{base}_InverseDynamics.sto"),
            run.result.torque_storage(&run.model),
        ),
    ];
    let mut out = Vec::new();
    for (path, storage) in files {
        let p = PathBuf::from(path);
        crate::io::write_atomic(&p, storage.to_text().as_bytes())?;
        out.push(p);
    }
    Ok(out)
}
