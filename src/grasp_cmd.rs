//! `mannequin grasp`: the grasp study of a scene file (its `"grasp"` section,
//! `optim::grasp::GraspStudy`): each listed body's hand grasps the object, and the report gives
//! per body the status, each fingertip's contact residual and closure, the joint angles of the
//! hand by DOF name, and the discomfort.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use glam::DVec3;
use optim::geometry::TriMesh;
use optim::grasp::{GraspReport, GraspStudy, StudyObject, open_hand, solve_grasp};
use serde::Serialize;
use skeleton::Preset;
use skeleton::body::build_body;
use stage::finite_or_zero as finite;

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
pub fn load_obj(path: &Path) -> Result<TriMesh> {
    let objects = stage::obj::load_obj_objects(path)?;
    let merged = stage::obj::merge_objects(&objects);
    let vertices: Vec<DVec3> = merged.positions.iter().map(|p| p.as_dvec3()).collect();
    if merged.triangles.is_empty() {
        bail!("OBJ {} has no triangles", path.display());
    }
    TriMesh::new(vertices, merged.triangles)
        .with_context(|| format!("OBJ {} has invalid indices or vertices", path.display()))
}

/// Runs the study of the scene at `path`; `diameter_mm` overrides a handle's diameter.
pub fn study(path: &Path, diameter_mm: Option<f64>) -> Result<(GraspStudy, Vec<BodyGrasp>)> {
    let scene = crate::solve_cmd::read_scene(path)?;
    let Some(mut study) = scene.problem.grasp.clone() else {
        bail!("scene {} has no \"grasp\" section", path.display());
    };
    if let Some(d) = diameter_mm {
        match &mut study.object {
            StudyObject::Handle { diameter_m, .. } => *diameter_m = d / 1000.0,
            _ => bail!("--diameter-mm applies to a handle object"),
        }
    }
    let mesh = match &study.object {
        StudyObject::Obj { path: obj, .. } => {
            let p = path.parent().unwrap_or(Path::new(".")).join(obj);
            Some(load_obj(&p)?)
        }
        _ => None,
    };
    let spec = study
        .spec(mesh)
        .with_context(|| format!("in scene {}", path.display()))?;
    if study.bodies.is_empty() {
        bail!(
            "scene {}: the grasp study names no bodies (\"bodies\": [\"P5F\", ...])",
            path.display()
        );
    }
    let mut out = Vec::new();
    for name in &study.bodies {
        let preset =
            Preset::from_name(name).with_context(|| format!("in scene {}", path.display()))?;
        let a = preset.anthropometry();
        let model = Arc::new(build_body(&a)?);
        // The scene's initial posture (neutral where it names none) with the hand open.
        let q = scene
            .problem
            .compile(model.clone())
            .with_context(|| format!("in scene {}", path.display()))?
            .q0;
        let q0 = open_hand(&model, spec.side, &q)?;
        let report = solve_grasp(&model, &spec, &q0)
            .with_context(|| format!("grasp of {} in scene {}", name, path.display()))?;
        out.push(BodyGrasp {
            body: preset.name().to_owned(),
            hand_length_m: a.hand_length_m,
            hand_breadth_m: a.hand_breadth_m,
            report: report.into(),
        });
    }
    Ok((study, out))
}

/// `mannequin grasp SCENE [--json] [--diameter-mm D]`.
pub fn run(path: &Path, json: bool, diameter_mm: Option<f64>) -> Result<()> {
    let (study, bodies) = study(path, diameter_mm)?;
    if json {
        #[derive(Serialize)]
        struct Out<'a> {
            scene: String,
            study: &'a GraspStudy,
            hands: &'a [BodyGrasp],
        }
        outln!(
            "{}",
            serde_json::to_string_pretty(&Out {
                scene: path.display().to_string(),
                study: &study,
                hands: &bodies,
            })?
        );
        return Ok(());
    }
    outln!(
        "grasp study {} ({:?} grasp, {:?} hand)",
        path.display(),
        study.kind,
        study.side
    );
    for b in &bodies {
        let r = &b.report;
        outln!(
            "\n{} (hand {:.0} x {:.0} mm): {} (solver {}, {} iterations, {:.2} ms)",
            b.body,
            b.hand_length_m * 1e3,
            b.hand_breadth_m * 1e3,
            r.status,
            r.solver_status,
            r.iterations,
            r.solve_secs * 1e3
        );
        outln!(
            "  discomfort {:.4}, joint displacement {:.4}, palm gap {:.2} mm, min finger clearance {:.2} mm",
            r.discomfort,
            r.joint_displacement,
            r.palm_gap_m * 1e3,
            r.min_clearance_m * 1e3
        );
        outln!("  digit    contact  gap (mm)  wrap (deg)  closure residual  reached");
        for d in &r.digits {
            outln!(
                "  {:7}  {:7}  {:8.3}  {:10.1}  {:16.3}  {}",
                d.digit,
                d.contact,
                d.gap_m * 1e3,
                d.wrap_deg,
                d.closure_residual,
                if d.reached { "yes" } else { "no" }
            );
        }
        outln!("  angles (deg):");
        for (n, a) in &r.angles_deg {
            outln!("    {n:28} {a:7.1}");
        }
    }
    Ok(())
}
