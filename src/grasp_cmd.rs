//! `mannequin grasp`: the grasp study of a scene file (its `"grasp"` section,
//! `optim::grasp::GraspStudy`): each listed body's hand grasps the object, and the report gives
//! per body the status, each fingertip's contact residual and closure, the joint angles of the
//! hand by DOF name, and the discomfort.

use std::path::Path;

use anyhow::Result;
use optim::grasp::GraspStudy;
use serde::Serialize;
use stage::grasp::{BodyGrasp, study};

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
