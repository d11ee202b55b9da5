//! `mannequin solve`: posture prediction for a scene file, through the engine's session (the
//! same compiler and solve as `render`, the app and Python).

use std::path::Path;

use anyhow::{Context, Result};
pub use stage::report::{ResidualOutput, SolveOutput, solve_report as report};
use stage::session::TorqueForm;
use stage::{Scene, Session};

use crate::io::write_atomic;

/// Reads and parses a scene file, with the file name in every error.
pub fn read_scene(path: &Path) -> Result<Scene> {
    Scene::load(path).map_err(|e| match e {
        // These name the file already.
        stage::StageError::SceneParse { .. } | stage::StageError::SceneRead { .. } => {
            anyhow::Error::from(e)
        }
        e => anyhow::Error::from(e).context(format!("in scene {}", path.display())),
    })
}

/// The headless session of a scene (read from `path`, for the messages).
pub fn session(scene: &Scene, path: &Path) -> Result<Session> {
    Session::headless(scene).with_context(|| format!("in scene {}", path.display()))
}

/// Solves a scene: its session's cold solve and the report.
pub fn solve_scene(scene: &Scene, path: &Path, form: TorqueForm) -> Result<(SolveOutput, Session)> {
    let mut s = session(scene, path)?;
    s.analyses.torque_form = form;
    let solved = s
        .solve_cold()
        .with_context(|| format!("solving scene {}", path.display()))?;
    Ok((report(&s, &solved), s))
}

/// Solves a scene file.
pub fn solve(path: &Path, form: TorqueForm) -> Result<(SolveOutput, Session)> {
    solve_scene(&read_scene(path)?, path, form)
}

/// Runs `mannequin solve`.
pub fn run(path: &Path, json: bool, out: Option<&Path>, hanging: bool) -> Result<()> {
    let form = if hanging {
        TorqueForm::Hanging
    } else {
        TorqueForm::Supported
    };
    crate::io::check_outputs(&[out])?;
    let (report, _) = solve(path, form)?;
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
        for v in &report.violated {
            outln!("violated: {} by {:.3e}", v.row, v.violation);
        }
        for r in &report.residuals {
            outln!(
                "constraint {} ({}, {}): residual {:.3e}",
                r.constraint,
                r.kind,
                r.label,
                r.residual
            );
        }
        if report.supports.is_empty() {
            outln!("the body hangs from its pelvis (no standing foot, or --hanging)");
        } else {
            let t = report.support_total_n;
            outln!(
                "the floor carries {:.1} N at {} contacts (body and loads weigh {:.1} N)",
                t[2],
                report.supports.len(),
                -report.weight_and_loads_n[2]
            );
            for s in &report.supports {
                outln!(
                    "  {:24} {:8.1} {:8.1} {:8.1} N",
                    s.point,
                    s.force_n[0],
                    s.force_n[1],
                    s.force_n[2]
                );
            }
        }
        let mut top: Vec<(&String, &f64)> = report.static_torques_nm.iter().collect();
        top.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        outln!("largest static torques:");
        for (name, t) in top.iter().take(8) {
            outln!("  {name:32} {t:9.2} N m");
        }
        for (name, f) in &report.static_forces_n {
            outln!("  {name:32} {f:9.2} N");
        }
    }
    Ok(())
}
