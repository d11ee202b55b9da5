//! `mannequin solve`: posture prediction for a scene file.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result};
use optim::ik::{ConstraintResidual, solve_posture};
use optim::posture::MeasureValues;
use optim::scene::Scene;
use optim::sqp::SqpOptions;
use serde::Serialize;
use skeleton::kinematics::forward_kinematics;
use skeleton::rnea::{PointLoad, static_torques};
use skeleton::{Data, Model};

use crate::io::write_atomic;

/// The solve report as printed with `--json`.
#[derive(Debug, Serialize)]
pub struct SolveOutput {
    /// Converged, Unreachable, MaxIterations, TimeLimit, NumericalFailure or InvalidInput.
    pub status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Objective value (weighted sum of the measures).
    pub objective: f64,
    /// Every performance measure at the solution.
    pub measures: MeasureValues,
    /// Largest constraint violation (m, or m^2 for sphere pairs).
    pub max_violation: f64,
    /// KKT residual.
    pub kkt_residual: f64,
    /// Solve time (s).
    pub solve_secs: f64,
    /// Residual of every user constraint.
    pub residuals: Vec<ConstraintResidual>,
    /// Joint angles by DOF name (rad; m for the root translations).
    pub posture: BTreeMap<String, f64>,
    /// Static joint torques of the posture (gravity, loads and stiffness), by DOF name (N m).
    pub static_torques_nm: BTreeMap<String, f64>,
    /// The balance constraint's state, when the scene has one (both heels pinned).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balance: Option<BalanceOutput>,
}

/// Where the solved posture's centre of pressure lies ([`optim::posture::Balance`]).
#[derive(Debug, Serialize)]
pub struct BalanceOutput {
    /// Centre of pressure of the body weight and the loads on the floor (m, world x and y);
    /// `None` when the loads leave no downward force.
    pub centre_of_pressure_m: Option<[f64; 2]>,
    /// Its distance inside the support polygon shrunk by the margin (m; negative outside).
    pub margin_m: Option<f64>,
    /// The margin the support polygon was shrunk by (m).
    pub shrunk_by_m: f64,
}

/// Reads and parses a scene file, with the file name in every error. The app's scene files
/// are the same format: their viewer-only keys (camera, props, display, app) are ignored.
pub fn read_scene(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scene {}", path.display()))?;
    match stage::Scene::from_json(&text, path) {
        Ok(s) => Ok(s.problem),
        Err(stage::StageError::SceneParse { source, .. }) => Err(anyhow::anyhow!(
            "malformed scene: {source} (in scene {})",
            path.display()
        )),
        Err(e) => Err(e).with_context(|| format!("in scene {}", path.display())),
    }
}

/// Static torques of posture `q` under the scene's loads.
pub fn torques(model: &Model, q: &[f64], loads: &[PointLoad]) -> Result<Vec<f64>> {
    let mut d = Data::new(model);
    forward_kinematics(model, &mut d, q)?;
    let mut tau = vec![0.0; model.nv()];
    static_torques(model, &mut d, q, loads, &mut tau)?;
    Ok(tau)
}

/// The model of `scene` (read from `path`, for the messages) and the scene compiled on it.
pub fn compile(scene: &Scene, path: &Path) -> Result<(Arc<Model>, optim::scene::CompiledScene)> {
    let model = Arc::new(
        scene
            .build_model()
            .with_context(|| format!("in scene {}", path.display()))?,
    );
    let compiled = scene
        .compile(model.clone())
        .with_context(|| format!("in scene {}", path.display()))?;
    Ok((model, compiled))
}

/// Solves a scene file.
pub fn solve(path: &Path) -> Result<(SolveOutput, Arc<Model>)> {
    let scene = read_scene(path)?;
    let (model, compiled) = compile(&scene, path)?;
    let loads = compiled.point_loads();
    let (sol, problem) = solve_posture(compiled.problem, &compiled.q0, SqpOptions::default());
    let tau = torques(&model, &sol.q, &loads)?;
    let balance = problem.balance.as_ref().map(|b| {
        let cop = b.centre_of_pressure(&model, &problem.data);
        BalanceOutput {
            centre_of_pressure_m: cop.map(|c| c.to_array()),
            margin_m: cop.map(|c| b.margin(&problem.data, c)),
            shrunk_by_m: optim::posture::BALANCE_MARGIN_M,
        }
    });
    let by_name = |v: &[f64]| {
        model
            .dof_names
            .iter()
            .cloned()
            .zip(v.iter().copied())
            .collect::<BTreeMap<_, _>>()
    };
    Ok((
        SolveOutput {
            status: format!("{:?}", sol.report.status),
            iterations: sol.report.iterations,
            objective: sol.report.objective,
            measures: sol.measures,
            max_violation: sol.report.max_violation,
            kkt_residual: sol.report.kkt_residual,
            solve_secs: sol.report.secs,
            residuals: sol.residuals,
            posture: by_name(&sol.q),
            static_torques_nm: by_name(&tau),
            balance,
        },
        model,
    ))
}

/// Runs `mannequin solve`.
pub fn run(path: &Path, json: bool, out: Option<&Path>) -> Result<()> {
    let (report, _) = solve(path)?;
    if let Some(out) = out {
        let text = serde_json::to_string_pretty(&report.posture)?;
        write_atomic(out, text.as_bytes())
            .with_context(|| format!("saving the posture to {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!("status:          {}", report.status);
        outln!("iterations:      {}", report.iterations);
        outln!("objective:       {:.6}", report.objective);
        outln!("max violation:   {:.3e}", report.max_violation);
        outln!("solve time:      {:.3} ms", report.solve_secs * 1e3);
        let m = &report.measures;
        outln!(
            "joint displacement {:.4}, discomfort {:.4}, delta PE {:.2} J, acuity {:.3}",
            m.joint_displacement,
            m.discomfort,
            m.delta_potential_energy_j,
            m.visual_acuity
        );
        if let Some(b) = &report.balance {
            match (b.centre_of_pressure_m, b.margin_m) {
                (Some(c), Some(m)) => outln!(
                    "balance: centre of pressure ({:.3}, {:.3}) m, {:.0} mm {} the feet (shrunk by {:.0} mm)",
                    c[0],
                    c[1],
                    m.abs() * 1e3,
                    if m >= 0.0 { "inside" } else { "outside" },
                    b.shrunk_by_m * 1e3
                ),
                _ => outln!("balance: the loads leave no downward force"),
            }
        }
        for r in &report.residuals {
            outln!(
                "constraint {} ({}): residual {:.3e}",
                r.constraint,
                r.kind,
                r.residual
            );
        }
        let mut top: Vec<(&String, &f64)> = report.static_torques_nm.iter().collect();
        top.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        outln!("largest static torques:");
        for (name, t) in top.iter().take(8) {
            outln!("  {name:32} {t:9.2} N m");
        }
    }
    Ok(())
}
