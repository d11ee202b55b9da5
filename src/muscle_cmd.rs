//! `mannequin muscle`: muscle activations by static optimization, for the founding paper's
//! worked example, for the solved posture of a scene (its static torques: gravity, loads and
//! stiffness) and for every frame of a predicted motion (its inverse-dynamics torques).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result, bail};
use muscle::static_opt::{PAPER_EXAMPLE_TORQUES_NM, paper_example};
use muscle::{ActivationStatus, PostureActivations};
use serde::Serialize;
use skeleton::Model;

use crate::io::write_atomic;

/// One muscle in the `--json` report.
#[derive(Debug, Serialize)]
pub struct MuscleOutput {
    /// Name, side prefixed (`r_BRA`).
    pub name: String,
    /// The anatomical muscle it belongs to.
    pub group: String,
    /// Activation in [0, 1].
    pub activation: f64,
    /// Force `a F_max` (N).
    pub force_n: f64,
    /// Maximum isometric force `600 kPa x PCSA` (N).
    pub fmax_n: f64,
    /// Force per unit activation (N): `fmax_n`, or with `--physiology` the muscle's
    /// force-length-velocity capacity at the posture.
    pub capacity_n: f64,
}

/// One joint axis in the `--json` report.
#[derive(Debug, Serialize)]
pub struct AxisOutput {
    /// DOF name.
    pub dof: String,
    /// Torque the joint must supply (N m).
    pub required_nm: f64,
    /// Torque the muscles produce (N m).
    pub produced_nm: f64,
    /// Required minus produced (N m).
    pub residual_nm: f64,
    /// Whether the muscles cannot produce the required torque.
    pub over_capacity: bool,
}

/// The report of `mannequin muscle SCENE --json`.
#[derive(Debug, Serialize)]
pub struct SceneMuscleOutput {
    /// Status of the posture prediction.
    pub posture_status: String,
    /// Solved, OverCapacity or InvalidInput.
    pub status: ActivationStatus,
    /// The objective `sum a_i^2`.
    pub sum_squared_activation: f64,
    /// Joints whose torque the muscles cannot produce.
    pub over_capacity: Vec<String>,
    /// Every joint axis the muscles span.
    pub axes: Vec<AxisOutput>,
    /// Every muscle (line element).
    pub muscles: Vec<MuscleOutput>,
    /// Static torques of DOF that no muscle of the set spans (T12/L1 and the thoracic spine,
    /// the neck, which has no muscle data, the fingers; N m, largest first, those above
    /// 0.01 N m), for information; `muscle::geometry::standard_without_muscles_reason` gives
    /// each one's reason.
    pub torques_without_muscles_nm: Vec<(String, f64)>,
    /// Why each DOF of `torques_without_muscles_nm` has no muscles (e.g. the neck: "no muscle
    /// data"), from the muscle set.
    pub without_muscles_reasons: BTreeMap<String, String>,
}

/// Runs `mannequin muscle`.
pub fn run(
    paper: bool,
    scene: Option<&Path>,
    motion: bool,
    csv: Option<&Path>,
    json: bool,
    physiology: bool,
) -> Result<()> {
    crate::io::check_outputs(&[csv])?;
    match (paper, scene) {
        (true, Some(_)) => bail!("give either --paper-example or a scene, not both"),
        (true, None) if physiology => bail!(
            "--physiology needs a scene or --osim: the paper's example gives no muscle lengths"
        ),
        (true, None) => paper_run(json),
        (false, Some(path)) if motion => motion_run(path, csv, json, physiology),
        (false, Some(path)) => {
            if csv.is_some() {
                bail!("--csv writes the activations per frame of a motion: add --motion");
            }
            scene_run(path, json, physiology)
        }
        (false, None) => bail!("nothing to solve: pass a scene file or --paper-example"),
    }
}

fn paper_run(json: bool) -> Result<()> {
    let p = paper_example();
    let r = p.solve(&PAPER_EXAMPLE_TORQUES_NM);
    if json {
        let activations: BTreeMap<&str, f64> = p
            .muscles
            .iter()
            .map(String::as_str)
            .zip(r.activations.iter().copied())
            .collect();
        let v = serde_json::json!({
            "status": r.status,
            "torques_nm": { "wrist": PAPER_EXAMPLE_TORQUES_NM[0], "elbow": PAPER_EXAMPLE_TORQUES_NM[1] },
            "activations": activations,
            "sum_squared_activation": r.sum_squared_activation,
            "residuals_nm": r.residuals_nm,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        outln!(
            "status: {:?} (sum of squared activations {:.4})",
            r.status,
            r.sum_squared_activation
        );
        for (m, a) in p.muscles.iter().zip(&r.activations) {
            outln!("  {m:18} {a:.3}");
        }
    }
    Ok(())
}

/// The shipped muscles on `model` ([`PostureActivations::standard_body`]: every DOF they span,
/// the clavicle and L4/L5 included), narrowed by `keep_dof`.
fn prepare(model: &Model, keep_dof: impl Fn(&str) -> bool) -> Result<PostureActivations> {
    let pa = PostureActivations::standard_body(model, keep_dof)
        .context("attaching the muscle sets (assets/muscles/muscles.json) to the model")?;
    if pa.dofs().is_empty() || pa.set.is_empty() {
        bail!("no muscle spans the model's DOF");
    }
    Ok(pa)
}

fn axes_report(model: &Model, pa: &PostureActivations) -> Vec<AxisOutput> {
    pa.dofs()
        .iter()
        .enumerate()
        .map(|(k, &j)| AxisOutput {
            dof: model.dof_names[j].clone(),
            required_nm: pa.required_torques_nm()[k],
            produced_nm: pa.solver.produced_torques_nm[k],
            residual_nm: pa.solver.residuals_nm[k],
            over_capacity: pa.solver.is_over_capacity(k),
        })
        .collect()
}

/// Activations for the solved posture of a scene file; with `physiology`, each muscle's
/// force per unit activation is its force-length capacity at the posture
/// ([`PostureActivations::set_physiology`]).
pub fn scene_activations(path: &Path, physiology: bool) -> Result<SceneMuscleOutput> {
    // The scene's solved posture and its static torques, the body standing on its pinned
    // feet (the session every face shares).
    let (report, session) = crate::solve_cmd::solve(path, stage::session::TorqueForm::Supported)?;
    let model = session.model.clone();
    let q = session.q.clone();
    let tau = session.analyses.torques.clone();
    let mut pa = prepare(&model, |_| true)?;
    pa.set_physiology(&model, physiology)?;
    let status = pa.solve(&model, &q, &tau)?;
    let axes = axes_report(&model, &pa);
    let muscles = pa
        .set
        .muscles
        .iter()
        .zip(&pa.solver.activations)
        .zip(pa.capacity_n())
        .map(|((m, a), c)| MuscleOutput {
            name: m.name.clone(),
            group: m.group.clone(),
            activation: *a,
            force_n: a * c,
            fmax_n: m.fmax_n,
            capacity_n: *c,
        })
        .collect();
    let mut without: Vec<(String, f64)> = (model.floating_base_dofs..model.nv())
        .filter(|j| !pa.dofs().contains(j) && tau[*j].abs() > 0.01)
        .map(|j| (model.dof_names[j].clone(), tau[j]))
        .collect();
    without.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let without_muscles_reasons = without
        .iter()
        .map(|(dof, _)| {
            let reason = muscle::geometry::standard_without_muscles_reason(dof)
                .unwrap_or("no muscle line of the set crosses it");
            (dof.clone(), reason.to_string())
        })
        .collect();
    Ok(SceneMuscleOutput {
        posture_status: report.status,
        status,
        sum_squared_activation: pa.solver.sum_squared_activation(),
        over_capacity: axes
            .iter()
            .filter(|a| a.over_capacity)
            .map(|a| a.dof.clone())
            .collect(),
        axes,
        muscles,
        torques_without_muscles_nm: without,
        without_muscles_reasons,
    })
}

fn scene_run(path: &Path, json: bool, physiology: bool) -> Result<()> {
    let out = scene_activations(path, physiology)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    outln!("posture:         {}", out.posture_status);
    outln!(
        "muscles:         {:?} ({} lines, sum of squared activations {:.4})",
        out.status,
        out.muscles.len(),
        out.sum_squared_activation
    );
    if out.over_capacity.is_empty() {
        outln!("over capacity:   none");
    } else {
        outln!("over capacity (the muscles cannot produce these torques):");
        for a in out.axes.iter().filter(|a| a.over_capacity) {
            outln!(
                "  {:30} required {:9.2} N m, produced {:9.2}, residual {:9.2}",
                a.dof,
                a.required_nm,
                a.produced_nm,
                a.residual_nm
            );
        }
    }
    if !out.torques_without_muscles_nm.is_empty() {
        outln!("torques without muscles (carried by no line of the set):");
        for (dof, tau) in &out.torques_without_muscles_nm {
            outln!(
                "  {:30} {:9.2} N m  ({})",
                dof,
                tau,
                out.without_muscles_reasons
                    .get(dof)
                    .map_or("", String::as_str)
            );
        }
    }
    let mut top: Vec<&MuscleOutput> = out.muscles.iter().filter(|m| m.activation > 1e-3).collect();
    top.sort_by(|a, b| b.activation.total_cmp(&a.activation));
    outln!("most active muscles ({} above 0.001):", top.len());
    for m in top.iter().take(20) {
        outln!(
            "  {:20} {:28} activation {:.3}  force {:7.1} N",
            m.name,
            m.group,
            m.activation,
            m.force_n
        );
    }
    Ok(())
}

/// Per-frame activations of a solved motion as CSV: `time_s`, `status` (0 solved,
/// 1 over capacity), one activation column per muscle, then one residual column per joint
/// (`residual_<dof>`, N m).
pub fn motion_csv(
    times_s: &[f64],
    statuses: &[ActivationStatus],
    pa: &PostureActivations,
    model: &Model,
    activations: &[f64],
    residuals: &[f64],
) -> String {
    let (n, m) = (pa.set.len(), pa.dofs().len());
    let mut s = String::from("time_s,status");
    for mu in &pa.set.muscles {
        let _ = write!(s, ",{}", mu.name);
    }
    for &j in pa.dofs() {
        let _ = write!(s, ",residual_{}", model.dof_names[j]);
    }
    s.push('\n');
    for (k, t) in times_s.iter().enumerate() {
        let code = match statuses[k] {
            ActivationStatus::Solved => 0,
            ActivationStatus::OverCapacity => 1,
            ActivationStatus::InvalidInput => 2,
        };
        let _ = write!(s, "{t:.4},{code}");
        for a in &activations[k * n..(k + 1) * n] {
            let _ = write!(s, ",{a:.6}");
        }
        for r in &residuals[k * m..(k + 1) * m] {
            let _ = write!(s, ",{r:.6}");
        }
        s.push('\n');
    }
    s
}

fn motion_run(path: &Path, csv: Option<&Path>, json: bool, physiology: bool) -> Result<()> {
    let scene = crate::motion_cmd::read_motion_scene(path)?;
    let (report, sol) = crate::motion_cmd::solve(path, &mut |_| {})?;
    let tr = &sol.trajectory;
    // The muscles live on the full body of the same anthropometry; the motion's DOF are a
    // subset of its DOF (the others locked at zero, as the motion model locks them).
    let a = scene
        .anthropometry
        .anthropometry()
        .with_context(|| format!("in motion scene {}", path.display()))?;
    let model = skeleton::body::build_body(&a)?;
    let cols: Vec<usize> = tr
        .dof_names
        .iter()
        .map(|n| model.dof_index(n))
        .collect::<Result<_, _>>()?;
    let mut pa = prepare(&model, |n| tr.dof_names.iter().any(|d| d == n))?;
    pa.set_physiology(&model, physiology)?;
    pa.solver.set_warm_start(true);
    let frames = tr.times_s.len();
    let (n, m) = (pa.set.len(), pa.dofs().len());
    let mut activations = vec![0.0; frames * n];
    let mut residuals = vec![0.0; frames * m];
    let mut statuses = Vec::with_capacity(frames);
    let mut q = model.zero_posture();
    let mut qd = vec![0.0; model.nv()];
    let mut tau = vec![0.0; model.nv()];
    for k in 0..frames {
        for (c, &j) in cols.iter().enumerate() {
            q[j] = tr.row(&tr.q, k)[c];
            qd[j] = tr.row(&tr.qd, k)[c];
            tau[j] = tr.row(&tr.torques_nm, k)[c];
        }
        // With physiology the muscles' lengthening speeds come from the trajectory's qd.
        statuses.push(pa.solve_moving(&model, &q, &qd, &tau)?);
        activations[k * n..(k + 1) * n].copy_from_slice(&pa.solver.activations);
        residuals[k * m..(k + 1) * m].copy_from_slice(&pa.solver.residuals_nm);
    }
    if let Some(csv) = csv {
        let text = motion_csv(
            &tr.times_s,
            &statuses,
            &pa,
            &model,
            &activations,
            &residuals,
        );
        write_atomic(csv, text.as_bytes())
            .with_context(|| format!("saving the activations to {}", csv.display()))?;
        eprintln!("wrote {}", csv.display());
    }
    let over_frames = statuses
        .iter()
        .filter(|s| **s == ActivationStatus::OverCapacity)
        .count();
    let peak: Vec<f64> = (0..n)
        .map(|i| {
            (0..frames)
                .map(|k| activations[k * n + i])
                .fold(0.0, f64::max)
        })
        .collect();
    let worst: Vec<f64> = (0..m)
        .map(|j| {
            (0..frames)
                .map(|k| residuals[k * m + j].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    if json {
        let v = serde_json::json!({
            "motion_status": report.status,
            "frames": frames,
            "frames_over_capacity": over_frames,
            "muscles": pa.set.muscles.iter().map(|m| &m.name).collect::<Vec<_>>(),
            "peak_activation": pa.set.muscles.iter().map(|m| m.name.clone()).zip(peak.iter().copied()).collect::<BTreeMap<_, _>>(),
            "largest_residual_nm": pa.dofs().iter().map(|&j| model.dof_names[j].clone()).zip(worst.iter().copied()).collect::<BTreeMap<_, _>>(),
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!("motion:          {}", report.status);
    outln!(
        "muscles:         {} lines about {} joints, {} frames, {} over capacity",
        n,
        m,
        frames,
        over_frames
    );
    for (k, &j) in pa.dofs().iter().enumerate() {
        if worst[k] > muscle::static_opt::OVER_CAPACITY_TOL_NM {
            outln!(
                "  {:30} largest residual {:9.2} N m",
                model.dof_names[j],
                worst[k]
            );
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|a, b| peak[*b].total_cmp(&peak[*a]));
    outln!("largest peak activations:");
    for &i in order.iter().take(15) {
        outln!("  {:20} {:.3}", pa.set.muscles[i].name, peak[i]);
    }
    Ok(())
}

/// The report of `mannequin muscle --osim MODEL --coordinates MOTION --json`.
#[derive(Debug, Serialize)]
pub struct OsimOutput {
    /// Muscle names.
    pub muscles: Vec<String>,
    /// Coordinate names.
    pub coordinates: Vec<String>,
    /// Analysed times (s).
    pub times: Vec<f64>,
    /// Activations per row, per muscle.
    pub activations: Vec<Vec<f64>>,
    /// Forces per row, per muscle (N).
    pub forces_n: Vec<Vec<f64>>,
    /// Inverse-dynamics generalized forces per row, per coordinate (N m or N).
    pub torques: Vec<Vec<f64>>,
    /// Largest |required - produced| generalized force over all rows.
    pub max_residual: f64,
    /// Times of rows the muscles could not produce within their bounds.
    pub infeasible_times: Vec<f64>,
    /// Storage files written.
    pub files: Vec<String>,
}

/// Runs `mannequin muscle --osim`.
pub fn osim_run(
    job: &stage::opensim::StaticOptimizationJob,
    sto: Option<&Path>,
    json: bool,
) -> Result<()> {
    if let Some(p) = sto {
        for suffix in [
            "_StaticOptimization_activation.sto",
            "_StaticOptimization_force.sto",
            "_InverseDynamics.sto",
        ] {
            crate::io::check_outputs(&[Some(Path::new(&format!("{}{suffix}", p.display())))])?;
        }
    }
    let run = stage::opensim::run_static_optimization(job)
        .with_context(|| format!("static optimization of {}", job.model.display()))?;
    let files = match sto {
        Some(p) => stage::opensim::write_storages(&run, p)?,
        None => Vec::new(),
    };
    let r = &run.result;
    let (nm, nv) = (r.muscles.len(), r.coordinates.len());
    let rows = r.times.len();
    let max_residual = r.residuals.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let infeasible_times: Vec<f64> = r.infeasible_rows.iter().map(|&k| r.times[k]).collect();
    if json {
        let split = |v: &[f64], n: usize| v.chunks(n).map(<[f64]>::to_vec).collect::<Vec<_>>();
        let out = OsimOutput {
            muscles: r.muscles.clone(),
            coordinates: r.coordinates.clone(),
            times: r.times.clone(),
            activations: split(&r.activations, nm),
            forces_n: split(&r.forces, nm),
            torques: split(&r.torques, nv),
            max_residual,
            infeasible_times,
            files: files.iter().map(|f| f.display().to_string()).collect(),
        };
        outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    for w in &run.model.document.warnings {
        eprintln!("warning: {w}");
    }
    let mut text = String::new();
    writeln!(
        text,
        "model {:?}: {} coordinates, {} muscles; {} rows from {:.4} to {:.4} s{}",
        run.model.document.name,
        nv,
        nm,
        rows,
        r.times.first().copied().unwrap_or(0.0),
        r.times.last().copied().unwrap_or(0.0),
        if job.physiology {
            ", with muscle physiology"
        } else {
            ""
        }
    )?;
    writeln!(
        text,
        "{:<16} {:>10} {:>10} {:>12}",
        "muscle", "mean a", "max a", "max force N"
    )?;
    for (i, m) in r.muscles.iter().enumerate() {
        let col: Vec<f64> = (0..rows).map(|k| r.activations[k * nm + i]).collect();
        let fmax = (0..rows)
            .map(|k| r.forces[k * nm + i])
            .fold(0.0_f64, f64::max);
        let mean = if rows > 0 {
            col.iter().sum::<f64>() / rows as f64
        } else {
            0.0
        };
        let max = col.iter().copied().fold(0.0_f64, f64::max);
        writeln!(text, "{m:<16} {mean:>10.5} {max:>10.5} {fmax:>12.2}")?;
    }
    writeln!(text, "largest torque residual {max_residual:.2e}")?;
    if !infeasible_times.is_empty() {
        writeln!(
            text,
            "the muscles cannot produce the torques at {} rows (first t = {:.4} s)",
            infeasible_times.len(),
            infeasible_times[0]
        )?;
    }
    for f in &files {
        writeln!(text, "wrote {}", f.display())?;
    }
    outln!("{}", text.trim_end());
    Ok(())
}
