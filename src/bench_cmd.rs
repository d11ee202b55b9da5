//! `mannequin bench`: standard workloads users can time on their machine, and the export of
//! the posture benchmark problem for the peer comparison in `bench/compare_nlp.py`.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, Result};
use optim::benchmarks::Drag;
use optim::ik::solve_posture;
use optim::posture::{PostureConstraint, PostureProblem};
use optim::sqp::{SqpOptions, SqpStatus};
use serde::Serialize;
use skeleton::JointKind;
use skeleton::sample_models::human_p50m;

use crate::io::write_atomic;

/// Per-frame statistics of the standard drag.
#[derive(Debug, Serialize)]
pub struct IkBench {
    /// What was solved.
    pub workload: String,
    /// Frames solved.
    pub frames: usize,
    /// Median per-frame solve time (us).
    pub median_us: f64,
    /// 99th percentile per-frame solve time (us).
    pub p99_us: f64,
    /// Largest per-frame solve time (us).
    pub max_us: f64,
    /// Mean SQP iterations per frame.
    pub mean_iterations: f64,
    /// Frames whose solve converged.
    pub converged_frames: usize,
    /// Largest distance of the dragged hand from its target over the drag (m).
    pub max_hand_residual_m: f64,
    /// Per-frame time budget (us).
    pub budget_us: u64,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// The standard drag ([`optim::benchmarks::Drag`]): the right-hand target moves 1 m in 1 cm
/// steps (forward and up) while the left hand and the left foot stay pinned, the eyes look at a
/// fixed point, and vision and self-collision are on.
pub fn ik_drag(budget_us: u64) -> Result<IkBench> {
    let model = Arc::new(human_p50m());
    let mut drag = Drag::new(&model, budget_us)?;
    let frames = Drag::FRAMES;
    let mut times = Vec::with_capacity(frames);
    let (mut iters, mut converged, mut worst) = (0usize, 0usize, 0.0f64);
    for k in 1..=frames {
        let target = drag.target(k);
        let s = &mut drag.session;
        s.set_target(drag.hand, target);
        let r = s.solve_frame();
        times.push(r.secs * 1e6);
        iters += r.iterations;
        if r.status == SqpStatus::Converged {
            converged += 1;
        }
        worst = worst.max(s.residuals()[drag.hand].residual);
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    Ok(IkBench {
        workload: "P50M full body (55 solved DOF, hands frozen), right hand dragged 1 m in 1 cm steps, left hand and left heel pinned, look-at target, vision and self-collision on".into(),
        frames,
        median_us: percentile(&sorted, 0.5),
        p99_us: percentile(&sorted, 0.99),
        max_us: sorted.last().copied().unwrap_or(f64::NAN),
        mean_iterations: iters as f64 / frames as f64,
        converged_frames: converged,
        max_hand_residual_m: worst,
        budget_us,
    })
}

/// Runs `mannequin bench ik`.
pub fn run_ik(json: bool, budget_us: u64) -> Result<()> {
    let b = ik_drag(budget_us)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        outln!("{}", b.workload);
        outln!(
            "frames {}, converged {}, mean iterations {:.2}",
            b.frames,
            b.converged_frames,
            b.mean_iterations
        );
        outln!(
            "per-frame solve: median {:.1} us, p99 {:.1} us, max {:.1} us (budget {} us)",
            b.median_us,
            b.p99_us,
            b.max_us,
            b.budget_us
        );
        outln!(
            "largest hand residual during the drag: {:.3} mm",
            b.max_hand_residual_m * 1e3
        );
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct ExportTarget {
    joint: usize,
    point_in_joint: [f64; 3],
    target: [f64; 3],
}

#[derive(Debug, Serialize)]
struct Ours {
    q: Vec<f64>,
    objective: f64,
    solve_secs_median: f64,
    iterations: usize,
    status: String,
    max_violation: f64,
}

#[derive(Debug, Serialize)]
struct NlpExport {
    n: usize,
    parents: Vec<i64>,
    kinds: Vec<&'static str>,
    parent_from_joint_zero: Vec<[f64; 16]>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    neutral: Vec<f64>,
    dof_weights: Vec<f64>,
    weights: serde_json::Value,
    discomfort_g: f64,
    targets: Vec<ExportTarget>,
    q0: Vec<f64>,
    ours: Ours,
}

/// The cold-solve benchmark problem ([`optim::benchmarks::cold_problem`]) and its start, the
/// neutral posture.
pub fn cold_problem(seed: u64, spread: f64) -> Result<(PostureProblem, Vec<f64>)> {
    let model = Arc::new(human_p50m());
    let p = optim::benchmarks::cold_problem(&model, seed, spread)?;
    Ok((p, model.neutral.clone()))
}

/// Runs `mannequin bench export-nlp`: solves the cold benchmark problem `runs` times and
/// writes it, with our solution and median time, for `bench/compare_nlp.py`.
pub fn run_export(out: &Path, runs: usize, seed: u64, spread: f64) -> Result<()> {
    crate::io::check_outputs(&[Some(out)])?;
    let (p, q0) = cold_problem(seed, spread)?;
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let (sol, _) = solve_posture(p.clone(), &q0, SqpOptions::default());
        times.push(sol.report.secs);
        last = Some(sol);
    }
    let sol = last.context("no solve ran")?;
    times.sort_by(f64::total_cmp);
    let m = &*p.model;
    let targets = p
        .constraints
        .iter()
        .filter_map(|c| match c {
            PostureConstraint::Target { point, target, .. } => Some(ExportTarget {
                joint: point.joint,
                point_in_joint: point.point_in_joint.to_array(),
                target: target.to_array(),
            }),
            _ => None,
        })
        .collect();
    let export = NlpExport {
        n: m.nv(),
        parents: m
            .parents
            .iter()
            .map(|&pi| {
                if pi == skeleton::model::NO_PARENT {
                    -1
                } else {
                    pi as i64
                }
            })
            .collect(),
        kinds: m
            .kinds
            .iter()
            .map(|k| {
                if *k == JointKind::Revolute {
                    "revolute"
                } else {
                    "prismatic"
                }
            })
            .collect(),
        parent_from_joint_zero: m
            .parent_from_joint_zero
            .iter()
            .map(|t| {
                let r = t.matrix3;
                let tr = t.translation;
                [
                    r.x_axis.x, r.y_axis.x, r.z_axis.x, tr.x, r.x_axis.y, r.y_axis.y, r.z_axis.y,
                    tr.y, r.x_axis.z, r.y_axis.z, r.z_axis.z, tr.z, 0.0, 0.0, 0.0, 1.0,
                ]
            })
            .collect(),
        lower: m.lower.clone(),
        upper: m.upper.clone(),
        neutral: m.neutral.clone(),
        dof_weights: p.dof_weights.clone(),
        weights: serde_json::json!({"joint_displacement": p.weights.joint_displacement, "discomfort": p.weights.discomfort}),
        discomfort_g: optim::measures::DISCOMFORT_G,
        targets,
        q0,
        ours: Ours {
            q: sol.q.clone(),
            objective: sol.report.objective,
            solve_secs_median: times[times.len() / 2],
            iterations: sol.report.iterations,
            status: format!("{:?}", sol.report.status),
            max_violation: sol.report.max_violation,
        },
    };
    write_atomic(out, serde_json::to_string(&export)?.as_bytes())?;
    eprintln!(
        "wrote {} (ours: {:?}, {} iterations, objective {:.6}, median {:.3} ms over {} runs)",
        out.display(),
        sol.report.status,
        sol.report.iterations,
        sol.report.objective,
        times[times.len() / 2] * 1e3,
        times.len()
    );
    Ok(())
}
