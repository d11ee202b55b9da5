//! `mannequin motion`: dynamic motion prediction for a motion-scene file, with the torque
//! profiles as CSV and as a plot like the founding paper's Fig. 9.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result, anyhow};
use optim::motion::scene::MotionScene;
use optim::motion::{EnergyBreakdown, MotionProgress, MotionSolution, Trajectory, solve_motion};
use serde::Serialize;

use crate::io::write_atomic;

/// The motion report as printed with `--json`.
#[derive(Debug, Serialize)]
pub struct MotionOutput {
    /// Converged, Unreachable, MaxIterations, TimeLimit, Cancelled, NumericalFailure or
    /// InvalidInput.
    pub status: String,
    /// SQP iterations.
    pub iterations: usize,
    /// Problem evaluations.
    pub evaluations: usize,
    /// Metabolic energy of the motion (J), exact absolute values.
    pub energy_j: f64,
    /// Its parts, and the smoothed objective.
    pub energy: EnergyBreakdown,
    /// Largest constraint violation (via points in m, torque limits in squared ratio).
    pub max_violation: f64,
    /// KKT residual of the (scaled) problem.
    pub kkt_residual: f64,
    /// Solve time (s).
    pub solve_secs: f64,
    /// Time of the posture predictions of the end postures and the set-up (s).
    pub setup_secs: f64,
    /// Design variables.
    pub variables: usize,
    /// Grid points.
    pub grid_points: usize,
    /// Largest `|tau| / limit` over the joints and the grid.
    pub max_torque_ratio: f64,
    /// The same on a grid four times finer.
    pub max_torque_ratio_fine: f64,
    /// Largest via-point error (m).
    pub via_error_m: f64,
    /// Self-collision pairs constrained (of the candidates apart at both ends).
    pub collision_pairs: usize,
    /// Smallest sphere clearance of the candidate pairs on a grid four times finer than the
    /// time grid (m; negative: interpenetration; null without self-collision).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_clearance_m: Option<f64>,
    /// On both feet (`full_body`): the smallest distance of the ground reaction's centre of
    /// pressure inside the support polygon on a grid four times finer (m; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cop_margin_m: Option<f64>,
    /// On both feet: the largest distance of a foot from its place on the finer grid (m; 0
    /// up to rounding where the legs reach the feet; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feet_off_m: Option<f64>,
    /// Torques at `t = 0` by DOF name (N m).
    pub initial_torques_nm: BTreeMap<String, f64>,
    /// Torques at `t = T` by DOF name (N m).
    pub final_torques_nm: BTreeMap<String, f64>,
    /// Largest `|tau|` over the motion by DOF name (N m).
    pub peak_torques_nm: BTreeMap<String, f64>,
    /// Initial posture by DOF name (rad).
    pub initial_posture: BTreeMap<String, f64>,
    /// Final posture by DOF name (rad).
    pub final_posture: BTreeMap<String, f64>,
    /// The torque limits by DOF name, each with its source (population strength, the scene,
    /// or nominal where no population data exist).
    pub torque_limits: BTreeMap<String, TorqueLimitOutput>,
    /// The heat-rate coefficient `h_m` of the metabolic objective (W per N m) and where it
    /// comes from (absent for the torque-squared objective).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heat_rate: Option<HeatRateOutput>,
}

/// The metabolic objective's heat-rate coefficient and its source.
#[derive(Debug, Serialize)]
pub struct HeatRateOutput {
    /// `h_m` of every joint (W per N m).
    pub w_per_nm: f64,
    /// Where the value comes from.
    pub source: &'static str,
}

/// What the motion report says of `h_m`: no published value is used.
pub const HEAT_RATE_SOURCE: &str = "no published value: the founding paper gives none and no \
published per-joint heat coefficient of a joint-torque metabolic model is used; the value is \
the scene's (default 0: the heat term off)";

/// One DOF's torque limits and where they come from.
#[derive(Debug, Serialize)]
pub struct TorqueLimitOutput {
    /// Most negative torque (N m).
    pub lower_nm: f64,
    /// Most positive torque (N m).
    pub upper_nm: f64,
    /// Source of the limits.
    pub source: String,
}

fn by_name(names: &[String], v: &[f64]) -> BTreeMap<String, f64> {
    names.iter().cloned().zip(v.iter().copied()).collect()
}

/// Reads a motion scene file: at most 64 MiB, no key twice, then the format of
/// `optim::motion::scene`; the file's name in every error.
pub fn read_motion_scene(path: &Path) -> Result<MotionScene> {
    let len = std::fs::metadata(path)
        .with_context(|| format!("cannot read motion scene {}", path.display()))?
        .len();
    if len > stage::scene::MAX_SCENE_BYTES {
        anyhow::bail!(
            "motion scene {}: {len} bytes, at most {} are read",
            path.display(),
            stage::scene::MAX_SCENE_BYTES
        );
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read motion scene {}", path.display()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    stage::json::check(text)
        .map_err(|e| anyhow::anyhow!("malformed motion scene: {e} (in {})", path.display()))?;
    MotionScene::from_json(text).with_context(|| format!("in motion scene {}", path.display()))
}

/// Solves a motion scene file; `progress` sees every report of the solver.
pub fn solve(
    path: &Path,
    progress: &mut dyn FnMut(&MotionProgress),
) -> Result<(MotionOutput, MotionSolution)> {
    let scene = read_motion_scene(path)?;
    let t0 = std::time::Instant::now();
    let mut compiled = scene
        .compile()
        .with_context(|| format!("in motion scene {}", path.display()))?;
    let setup_secs = t0.elapsed().as_secs_f64();
    let problem = &mut compiled.problem;
    let sol = solve_motion(problem, compiled.options, progress).context("evaluating the motion")?;
    let collision_pairs = problem.collision_pairs().len();
    let spec = problem.spec();
    let heat_rate = match spec.objective {
        optim::motion::MotionObjective::MetabolicEnergy(p) => Some(HeatRateOutput {
            w_per_nm: p.heat_rate,
            source: HEAT_RATE_SOURCE,
        }),
        optim::motion::MotionObjective::TorqueSquared => None,
    };
    let torque_limits = spec
        .model
        .dof_names
        .iter()
        .zip(&spec.torque_limits)
        .enumerate()
        .map(|(i, (name, l))| {
            let source = spec
                .torque_limit_sources
                .get(i)
                .cloned()
                .unwrap_or_else(|| optim::motion::NOMINAL_TORQUE_LIMIT.to_string());
            (
                name.clone(),
                TorqueLimitOutput {
                    lower_nm: l.lower_nm,
                    upper_nm: l.upper_nm,
                    source,
                },
            )
        })
        .collect();
    let tr = &sol.trajectory;
    let names = &tr.dof_names;
    let last = tr.times_s.len() - 1;
    let n = tr.nv();
    let peaks: Vec<f64> = (0..n)
        .map(|i| {
            (0..=last)
                .map(|k| tr.row(&tr.torques_nm, k)[i].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let out = MotionOutput {
        status: format!("{:?}", sol.report.status),
        iterations: sol.report.iterations,
        evaluations: sol.report.evaluations,
        energy_j: tr.energy.total_j,
        energy: tr.energy,
        max_violation: sol.report.max_violation,
        kkt_residual: sol.report.kkt_residual,
        solve_secs: sol.report.secs,
        setup_secs,
        variables: sol.x.len(),
        grid_points: tr.times_s.len(),
        max_torque_ratio: sol.max_torque_ratio(),
        max_torque_ratio_fine: tr.max_torque_ratio_fine.iter().fold(0.0, |a, b| a.max(*b)),
        via_error_m: tr.via_error_m,
        collision_pairs,
        min_clearance_m: tr.min_clearance_fine_m,
        cop_margin_m: tr.cop_margin_fine_m,
        feet_off_m: tr.feet_off_fine_m,
        initial_torques_nm: by_name(names, tr.row(&tr.torques_nm, 0)),
        final_torques_nm: by_name(names, tr.row(&tr.torques_nm, last)),
        peak_torques_nm: by_name(names, &peaks),
        initial_posture: by_name(names, tr.row(&tr.q, 0)),
        final_posture: by_name(names, tr.row(&tr.q, last)),
        torque_limits,
        heat_rate,
    };
    Ok((out, sol))
}

/// The torque profiles as CSV: `time_s` and one column per joint (N m).
pub fn torques_csv(tr: &Trajectory) -> String {
    let mut s = String::from("time_s");
    for name in &tr.dof_names {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    for (k, t) in tr.times_s.iter().enumerate() {
        s.push_str(&format!("{t:.4}"));
        for v in tr.row(&tr.torques_nm, k) {
            s.push_str(&format!(",{v:.6}"));
        }
        s.push('\n');
    }
    s
}

/// Width and height of the plot (pixels).
const PLOT_SIZE: (u32, u32) = (1000, 1350);

/// The torque profiles as a PNG like the paper's Fig. 9: three panels (joints 1-7, 8-14,
/// 15-21, in the model's DOF order), torque (N m) against time (s). Drawn by plotters'
/// bitmap backend into memory (text through ab_glyph with the embedded Hack font, so no
/// system font library is needed) and encoded by `png`.
pub fn torque_plot_png(tr: &Trajectory) -> Result<Vec<u8>> {
    use plotters::prelude::*;
    use plotters::style::{FontStyle, register_font};

    register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::HACK_REGULAR,
    )
    .map_err(|_| anyhow!("the embedded plot font is invalid"))?;
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let n = tr.nv();
        let per_panel = n.div_ceil(3).max(1);
        let panels = root.split_evenly((3, 1));
        let t_end = tr.times_s.last().copied().unwrap_or(1.0).max(1e-9);
        for (p, area) in panels.iter().enumerate() {
            let joints: Vec<usize> = (p * per_panel..((p + 1) * per_panel).min(n)).collect();
            if joints.is_empty() {
                continue;
            }
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &i in &joints {
                for k in 0..tr.times_s.len() {
                    let v = tr.row(&tr.torques_nm, k)[i];
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            let pad = ((hi - lo) * 0.08).max(1.0);
            let title = format!(
                "Joint Torques (joints {} - {})",
                joints[0] + 1,
                joints[joints.len() - 1] + 1
            );
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 22))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
                .map_err(|e| anyhow!("plot: {e}"))?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc("torque (N m)")
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
            for (c, &i) in joints.iter().enumerate() {
                let color = Palette99::pick(c).to_rgba();
                let points = tr
                    .times_s
                    .iter()
                    .enumerate()
                    .map(|(k, t)| (*t, tr.row(&tr.torques_nm, k)[i]));
                chart
                    .draw_series(LineSeries::new(points, color.stroke_width(2)))
                    .map_err(|e| anyhow!("plot: {e}"))?
                    .label(format!("joint{} {}", i + 1, tr.dof_names[i]))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .margin(4)
                .label_font(("sans-serif", 12))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow!("plot: {e}"))?;
        }
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    crate::io::encode_rgb_png(&buf, w, h)
}

/// A progress line of the motion solve.
fn progress_line(p: &MotionProgress) -> String {
    format!(
        "iter {:4}/{}  objective {:10.2} J  violation {:8.1e}  step {:8.1e}  {:6.2} s",
        p.iteration, p.max_iterations, p.objective, p.max_violation, p.step, p.elapsed_s
    )
}

/// Runs `mannequin motion`.
pub fn run(
    path: &Path,
    csv: Option<&Path>,
    png_path: Option<&Path>,
    json: bool,
    quiet: bool,
    (glb, bvh, rig): (Option<&Path>, Option<&Path>, stage::export::Rig),
) -> Result<()> {
    crate::io::check_outputs(&[csv, png_path, glb, bvh])?;
    // A bar on a terminal; otherwise a line every tenth iteration and the last one.
    let bar = crate::progress::Progress::new(
        optim::motion::default_sqp_options().max_iterations as u64,
        "motion",
        quiet,
    );
    let mut last: Option<MotionProgress> = None;
    let mut printed = None;
    let mut progress = |p: &MotionProgress| {
        last = Some(*p);
        if bar.is_bar() || p.iteration.is_multiple_of(10) {
            bar.set_len(p.max_iterations as u64);
            bar.update(p.iteration as u64, &progress_line(p));
            printed = Some(p.iteration);
        }
    };
    let solved = solve(path, &mut progress);
    if let Some(p) = last
        && printed != Some(p.iteration)
    {
        bar.update(p.iteration as u64, &progress_line(&p));
    }
    bar.finish();
    let (report, sol) = solved?;
    let tr = &sol.trajectory;
    for f in crate::export_cmd::export_motion(path, &sol, &report, glb, bvh, rig)? {
        eprintln!("wrote {}", f.display());
    }
    if let Some(csv) = csv {
        write_atomic(csv, torques_csv(tr).as_bytes())
            .with_context(|| format!("saving the torques to {}", csv.display()))?;
        eprintln!("wrote {}", csv.display());
    }
    if let Some(png_path) = png_path {
        let bytes = torque_plot_png(tr)?;
        write_atomic(png_path, &bytes)
            .with_context(|| format!("saving the plot to {}", png_path.display()))?;
        eprintln!("wrote {}", png_path.display());
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!("status:          {}", report.status);
    outln!("iterations:      {}", report.iterations);
    outln!(
        "energy:          {:.2} J (mechanical {:.2}, heat {:.2}, basal {:.2}; smoothed objective {:.2})",
        report.energy_j,
        report.energy.mechanical_j,
        report.energy.heat_j,
        report.energy.basal_j,
        report.energy.objective_j
    );
    if let Some(h) = &report.heat_rate {
        outln!("heat rate h_m:   {} W per N m ({})", h.w_per_nm, h.source);
    }
    outln!("max violation:   {:.3e}", report.max_violation);
    if let Some(c) = report.min_clearance_m {
        outln!(
            "self-collision:  {} pairs constrained, smallest clearance {:.1} mm",
            report.collision_pairs,
            1e3 * c
        );
    }
    if let Some(c) = report.cop_margin_m {
        outln!(
            "balance:         centre of pressure at least {:.1} mm inside the feet's support \
             polygon",
            1e3 * c
        );
    }
    if let Some(off) = report.feet_off_m
        && off > 1e-6
    {
        outln!(
            "feet:            the legs do not reach the feet between grid points (up to {:.1} \
             mm off)",
            1e3 * off
        );
    }
    outln!("solve time:      {:.3} s", report.solve_secs);
    outln!(
        "torque limits:   {:.1} % of the limit at most (grid), {:.1} % (4x finer grid)",
        100.0 * report.max_torque_ratio,
        100.0 * report.max_torque_ratio_fine
    );
    let nominal: Vec<&str> = report
        .torque_limits
        .iter()
        .filter(|(_, l)| l.source == optim::motion::NOMINAL_TORQUE_LIMIT)
        .map(|(n, _)| n.as_str())
        .collect();
    for (name, l) in &report.torque_limits {
        if l.source != optim::motion::NOMINAL_TORQUE_LIMIT {
            outln!(
                "  limit {name}: {:.1} .. {:.1} N m ({})",
                l.lower_nm,
                l.upper_nm,
                l.source
            );
        }
    }
    if !nominal.is_empty() {
        outln!(
            "  nominal limits (no population strength data): {}",
            nominal.join(", ")
        );
    }
    outln!(
        "{:32} {:>10} {:>10} {:>10}",
        "torque (N m)",
        "t = 0",
        "t = T",
        "peak |.|"
    );
    for name in &tr.dof_names {
        outln!(
            "  {name:30} {:10.2} {:10.2} {:10.2}",
            report.initial_torques_nm[name],
            report.final_torques_nm[name],
            report.peak_torques_nm[name]
        );
    }
    Ok(())
}
