//! `mannequin bench`: standard workloads users can time on their machine. The export of
//! posture problems for the peer comparison in `bench/compare_nlp.py` is in
//! [`crate::nlp_export`].

use std::sync::Arc;

use anyhow::Result;
use optim::benchmarks::Drag;
use optim::sqp::SqpStatus;
use serde::Serialize;
use skeleton::sample_models::human_p50m;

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
