//! The grasp study of a scene (its `"grasp"` section, `optim::grasp::GraspStudy`): each
//! listed body's hand grasps the object, and the report gives per body the status, each
//! digit's contact residual and closure, the hand's joint angles by DOF name and the
//! discomfort. `mannequin grasp` prints it, Python returns it.

use std::path::Path;
use std::sync::Arc;

use glam::DVec3;
use optim::geometry::TriMesh;
use optim::grasp::{GraspReport, GraspStudy, StudyObject, open_hand, solve_grasp};
use serde::Serialize;
use skeleton::Preset;
use skeleton::body::build_body;

use crate::error::StageError;
use crate::finite_or_zero as finite;

/// One body's grasp, as printed with `--json`.
#[derive(Debug, Serialize)]
pub struct BodyGrasp {
    /// Preset name (P5F, ..., P95M).
    pub body: String,
    /// Hand length (m).
    pub hand_length_m: f64,
    /// Hand breadth (m).
    pub hand_breadth_m: f64,
    /// The grasp (its `q`, the whole body's posture, left out of the JSON).
    #[serde(flatten)]
    pub report: ReportOut,
}

/// [`GraspReport`] without the full-body posture.
#[derive(Debug, Serialize)]
pub struct ReportOut {
    /// Grasped, Unreachable or NotConverged.
    pub status: String,
    /// The SQP's status.
    pub solver_status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Solve time (s).
    pub solve_secs: f64,
    /// Per digit: contact residual (gap, m), wrap angle, closure residual, reached.
    pub digits: Vec<optim::grasp::DigitReport>,
    /// Signed distance of the palm point to the object (m).
    pub palm_gap_m: f64,
    /// Smallest clearance of a finger sphere from the object (m).
    pub min_clearance_m: f64,
    /// Joint displacement of the hand.
    pub joint_displacement: f64,
    /// Discomfort of the hand.
    pub discomfort: f64,
    /// Hand joint angles by DOF name (degrees).
    pub angles_deg: std::collections::BTreeMap<String, f64>,
}

impl From<GraspReport> for ReportOut {
    fn from(r: GraspReport) -> Self {
        ReportOut {
            status: format!("{:?}", r.status),
            solver_status: r.solver_status,
            iterations: r.iterations,
            solve_secs: r.solve_secs,
            // No number of the report leaves as JSON's null: a figure that is not finite (a
            // failed solve's) is 0, and the status says the solve failed.
            digits: r
                .digits
                .into_iter()
                .map(|d| optim::grasp::DigitReport {
                    gap_m: finite(d.gap_m),
                    wrap_deg: finite(d.wrap_deg),
                    closure_residual: finite(d.closure_residual),
                    ..d
                })
                .collect(),
            palm_gap_m: finite(r.palm_gap_m),
            min_clearance_m: finite(r.min_clearance_m),
            joint_displacement: finite(r.joint_displacement),
            discomfort: finite(r.discomfort),
            angles_deg: r
                .angles_deg
                .into_iter()
                .map(|(k, v)| (k, finite(v)))
                .collect(),
        }
    }
}

/// Reads the triangles of a Wavefront OBJ file (all its objects, welded; file units), with
/// the engine's one OBJ reader.
pub fn load_obj(path: &Path) -> Result<TriMesh, StageError> {
    let objects = crate::obj::load_obj_objects(path)?;
    let merged = crate::obj::merge_objects(&objects);
    let vertices: Vec<DVec3> = merged.positions.iter().map(|p| p.as_dvec3()).collect();
    let obj_error = |reason: String| StageError::Obj {
        path: path.to_path_buf(),
        reason,
    };
    if merged.triangles.is_empty() {
        return Err(obj_error("it has no triangles".into()));
    }
    TriMesh::new(vertices, merged.triangles)
        .ok_or_else(|| obj_error("it has invalid indices or vertices".into()))
}

/// Runs the grasp study of the scene at `path` (its `"grasp"` section): each listed body's
/// hand grasps the object from the scene's initial posture with the hand open.
/// `diameter_mm` overrides a handle's diameter (finite, 5 to 500 mm).
pub fn study(
    path: &Path,
    diameter_mm: Option<f64>,
) -> Result<(GraspStudy, Vec<BodyGrasp>), StageError> {
    let scene = crate::Scene::load(path)?;
    let invalid =
        |m: String| StageError::InvalidScene(format!("{m} (in scene {})", path.display()));
    let Some(mut study) = scene.problem.grasp.clone() else {
        return Err(invalid("the scene has no \"grasp\" section".into()));
    };
    if let Some(d) = diameter_mm {
        if !(d.is_finite() && (5.0..=500.0).contains(&d)) {
            return Err(invalid(format!(
                "a handle diameter of {d} mm is not within 5 to 500 mm"
            )));
        }
        match &mut study.object {
            StudyObject::Handle { diameter_m, .. } => *diameter_m = d / 1000.0,
            _ => return Err(invalid("a diameter applies to a handle object".into())),
        }
    }
    let mesh = match &study.object {
        StudyObject::Obj { path: obj, .. } => {
            let p = path.parent().unwrap_or(Path::new(".")).join(obj);
            Some(load_obj(&p)?)
        }
        _ => None,
    };
    let spec = study.spec(mesh).map_err(|e| invalid(e.to_string()))?;
    if study.bodies.is_empty() {
        return Err(invalid(
            "the grasp study names no bodies (\"bodies\": [\"P5F\", ...])".into(),
        ));
    }
    let mut out = Vec::new();
    for name in &study.bodies {
        let preset = Preset::from_name(name).map_err(|e| invalid(e.to_string()))?;
        let a = preset.anthropometry();
        let model = Arc::new(build_body(&a)?);
        // The scene's initial posture (neutral where it names none) with the hand open.
        let q = scene
            .problem
            .compile(model.clone())
            .map_err(|e| invalid(e.to_string()))?
            .q0;
        let q0 = open_hand(&model, spec.side, &q).map_err(|e| invalid(e.to_string()))?;
        let report = solve_grasp(&model, &spec, &q0)
            .map_err(|e| invalid(format!("grasp of {name}: {e}")))?;
        out.push(BodyGrasp {
            body: preset.name().to_owned(),
            hand_length_m: a.hand_length_m,
            hand_breadth_m: a.hand_breadth_m,
            report: report.into(),
        });
    }
    Ok((study, out))
}
