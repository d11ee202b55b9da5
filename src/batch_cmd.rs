//! `mannequin batch`: the design-study workflow. Every scene is solved for every
//! anthropometry preset (e.g. a reach to a dashboard control for P5F .. P95M), in parallel on
//! all cores, and each case is one CSV row: scene, preset, status, iterations, solve time,
//! objective, largest violation, each constraint's residual, the measures.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use optim::posture::MeasureValues;
use optim::scene::BodySpec;
use serde::Serialize;
use skeleton::Preset;
use stage::Scene;
use stage::session::TorqueForm;

use crate::io::write_atomic;
use crate::progress::Progress;
use crate::solve_cmd::{ResidualOutput, read_scene, solve_scene};

/// One case: a scene solved for a preset.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// The scene file.
    pub scene: String,
    /// The preset.
    pub preset: String,
    /// Converged, Unreachable, MaxIterations, ... or `Error` (see `error`).
    pub status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Solve time (s).
    pub solve_secs: f64,
    /// Objective.
    pub objective: f64,
    /// Largest constraint violation.
    pub max_violation: f64,
    /// Residual of every constraint (targets, the standing feet's floor rows, planes,
    /// orientations, the balance's upper-back rows), as `solve` reports them.
    pub residuals: Vec<ResidualOutput>,
    /// The measures at the solution.
    pub measures: MeasureValues,
    /// Why the case could not be solved (the scene does not fit this body).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

fn solve_case(scene: &Scene, scene_name: &str, preset: Preset) -> CaseResult {
    let mut case = CaseResult {
        scene: scene_name.to_owned(),
        preset: preset.name().to_owned(),
        status: "Error".into(),
        iterations: 0,
        solve_secs: 0.0,
        objective: 0.0,
        max_violation: 0.0,
        residuals: Vec::new(),
        measures: MeasureValues::default(),
        error: None,
    };
    let mut s = scene.clone();
    s.problem.anthropometry = BodySpec::Preset {
        preset: preset.name().to_owned(),
    };
    match solve_scene(&s, std::path::Path::new(scene_name), TorqueForm::Supported) {
        Ok((r, _)) => {
            case.status = r.status;
            case.iterations = r.iterations;
            case.solve_secs = r.solve_secs;
            case.objective = r.objective;
            case.max_violation = r.max_violation;
            case.residuals = r.residuals;
            case.measures = r.measures;
        }
        Err(e) => case.error = Some(format!("{e:#}")),
    }
    case
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// The CSV of the cases: one row each; `constraint_k` / `residual_k` for the k-th user
/// constraint of the row's scene (as many pairs as the scene with the most).
pub fn to_csv(cases: &[CaseResult]) -> String {
    let k_max = cases.iter().map(|c| c.residuals.len()).max().unwrap_or(0);
    let mut s = String::from("scene,preset,status,iterations,solve_secs,objective,max_violation");
    for k in 1..=k_max {
        s.push_str(&format!(",constraint_{k},residual_{k}"));
    }
    s.push_str(
        ",joint_displacement,discomfort,delta_potential_energy_j,visual_acuity,gaze_angle_rad,head_tilt,error\n",
    );
    for c in cases {
        s.push_str(&format!(
            "{},{},{},{},{:.6},{:.9},{:.3e}",
            field(&c.scene),
            field(&c.preset),
            field(&c.status),
            c.iterations,
            c.solve_secs,
            c.objective,
            c.max_violation
        ));
        for k in 0..k_max {
            match c.residuals.get(k) {
                Some(r) => s.push_str(&format!(
                    ",{},{:.6e}",
                    field(&format!("{} {}", r.kind, r.constraint)),
                    r.residual
                )),
                None => s.push_str(",,"),
            }
        }
        let m = &c.measures;
        s.push_str(&format!(
            ",{:.9},{:.9},{:.6},{:.9},{:.9},{:.9},{}\n",
            m.joint_displacement,
            m.discomfort,
            m.delta_potential_energy_j,
            m.visual_acuity,
            m.gaze_angle_rad,
            m.head_tilt,
            field(c.error.as_deref().unwrap_or(""))
        ));
    }
    s
}

/// Solves every scene x preset on `threads` threads; results in scene-major order.
pub fn solve_all(
    scenes: &[(String, Scene)],
    presets: &[Preset],
    threads: usize,
    progress: &Progress,
) -> Vec<CaseResult> {
    let cases: Vec<(usize, Preset)> = (0..scenes.len())
        .flat_map(|s| presets.iter().map(move |p| (s, *p)))
        .collect();
    let results: Mutex<Vec<Option<CaseResult>>> = Mutex::new(vec![None; cases.len()]);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let n = cases.len();
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, n.max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(s, preset)) = cases.get(i) else {
                        break;
                    };
                    let (name, scene) = &scenes[s];
                    let r = solve_case(scene, name, preset);
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress.step(&format!(
                        "case {k}/{n}: {name} {}: {} ({} iterations, {:.1} ms)",
                        r.preset,
                        r.status,
                        r.iterations,
                        r.solve_secs * 1e3
                    ));
                    if let Ok(mut v) = results.lock() {
                        v[i] = Some(r);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

/// Runs `mannequin batch`.
pub fn run(
    scene_paths: &[PathBuf],
    presets: &[String],
    csv: &Path,
    json: bool,
    quiet: bool,
) -> Result<()> {
    crate::io::check_outputs(&[Some(csv)])?;
    if scene_paths.is_empty() {
        bail!("give at least one scene (--scenes A.json B.json ...)");
    }
    let presets: Vec<Preset> = presets
        .iter()
        .flat_map(|p| p.split(','))
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| Preset::from_name(p).with_context(|| format!("preset {p}")))
        .collect::<Result<_>>()?;
    if presets.is_empty() {
        bail!("give at least one preset (--presets P5F,P50M,P95M)");
    }
    let scenes: Vec<(String, Scene)> = scene_paths
        .iter()
        .map(|p| Ok((p.display().to_string(), read_scene(p)?)))
        .collect::<Result<_>>()?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let n = scenes.len() * presets.len();
    if !quiet {
        eprintln!("solving {n} cases on {threads} threads");
    }
    let progress = Progress::new(n as u64, "batch", quiet);
    let t0 = std::time::Instant::now();
    let cases = solve_all(&scenes, &presets, threads, &progress);
    progress.finish();
    let wall = t0.elapsed().as_secs_f64();
    write_atomic(csv, to_csv(&cases).as_bytes())
        .with_context(|| format!("saving the batch results to {}", csv.display()))?;
    eprintln!(
        "wrote {} ({} rows, {wall:.2} s)",
        csv.display(),
        cases.len()
    );
    if json {
        outln!("{}", serde_json::to_string_pretty(&cases)?);
    } else {
        outln!(
            "{:40} {:6} {:16} {:>6} {:>10} {:>12}",
            "scene",
            "preset",
            "status",
            "iter",
            "time (ms)",
            "max resid."
        );
        for c in &cases {
            let worst = c.residuals.iter().map(|r| r.residual).fold(0.0, f64::max);
            outln!(
                "{:40} {:6} {:16} {:6} {:10.2} {:12.3e}",
                c.scene,
                c.preset,
                c.status,
                c.iterations,
                c.solve_secs * 1e3,
                worst
            );
        }
    }
    let failed: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            c.error
                .as_ref()
                .map(|e| format!("{} {}: {e}", c.scene, c.preset))
        })
        .collect();
    if !failed.is_empty() {
        bail!(
            "{} case(s) could not be solved:\n  {}",
            failed.len(),
            failed.join("\n  ")
        );
    }
    Ok(())
}
