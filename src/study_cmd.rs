//! `mannequin study SPEC.json`: a population study on this machine's cores. Every case of the
//! spec (`stage::study`, `docs/study.md`) is solved by the engine, its row written to a CSV;
//! the accommodation of each design point is printed (or written as JSON) and plotted against
//! the first design variable. Python's `mannequin.study` runs the same cases, locally or on a
//! Dask cluster, and gets the same rows.

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, anyhow};
use stage::study::{CaseRow, DesignSummary, Study, StudySpec, csv_header, csv_row, summarise};

use crate::io::write_atomic;
use crate::progress::Progress;

/// Every case of `study` on `threads` threads, in case order.
pub fn run_all(study: &Study, threads: usize, progress: &Progress) -> Vec<CaseRow> {
    let n = study.cases();
    let rows: Mutex<Vec<Option<CaseRow>>> = Mutex::new(vec![None; n]);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, n.max(1)) {
            scope.spawn(|| {
                loop {
                    let c = next.fetch_add(1, Ordering::Relaxed);
                    if c >= n {
                        break;
                    }
                    let r = study.run_case(c);
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    // A log (not a terminal) gets a line every 5 % of the cases.
                    if progress.is_bar() || k.is_multiple_of((n / 20).max(1)) || k == n {
                        progress.step(&format!(
                            "case {k}/{n}: design point {} body {}: {}",
                            r.design_point, r.body, r.status
                        ));
                    }
                    if let Ok(mut v) = rows.lock() {
                        v[c] = Some(r);
                    }
                }
            });
        }
    });
    rows.into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

/// The CSV of a study's rows.
pub fn to_csv(study: &Study, rows: &[CaseRow]) -> String {
    let mut s = csv_header(study);
    s.push('\n');
    for r in rows {
        s.push_str(&csv_row(r));
        s.push('\n');
    }
    s
}

/// Width and height of the accommodation plot (pixels).
const PLOT_SIZE: (u32, u32) = (1000, 640);

/// The accommodation (% of the population) against the first design variable, one line per
/// combination of the others (plotters' bitmap backend, the embedded Hack font).
pub fn accommodation_png(study: &Study, summary: &[DesignSummary]) -> Result<Vec<u8>> {
    use plotters::prelude::*;
    use plotters::style::{FontStyle, register_font};

    register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::HACK_REGULAR,
    )
    .map_err(|_| anyhow!("the embedded plot font is invalid"))?;
    let names = study.variable_names();
    let x_name = names.first().map_or("design point", String::as_str);
    let x_of = |s: &DesignSummary| s.design.first().copied().unwrap_or(s.design_point as f64);
    // Lines: the design points grouped by the values of the other variables.
    // Per line: the other variables' values and the (first variable, accommodated %) points.
    type Line = (Vec<f64>, Vec<(f64, f64)>);
    let mut lines: Vec<Line> = Vec::new();
    for s in summary {
        let key: Vec<f64> = s.design.iter().skip(1).copied().collect();
        let p = (x_of(s), 100.0 * s.fraction);
        match lines.iter_mut().find(|(k, _)| *k == key) {
            Some((_, pts)) => pts.push(p),
            None => lines.push((key, vec![p])),
        }
    }
    let (lo, hi) = summary
        .iter()
        .map(x_of)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        let pad = (hi - lo) * 0.04;
        (lo - pad, hi + pad)
    } else {
        let x = if lo.is_finite() { lo } else { 0.0 };
        (x - 1.0, x + 1.0)
    };
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
        let bodies = study.spec().population.bodies;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Accommodation of {bodies} ANSUR II bodies"),
                ("sans-serif", 24),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(lo..hi, 0.0..102.0)
            .map_err(|e| anyhow!("plot: {e}"))?;
        chart
            .configure_mesh()
            .x_desc(x_name)
            .y_desc("accommodated (%)")
            .label_style(("sans-serif", 16))
            .light_line_style(RGBColor(236, 236, 236))
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        for (c, (key, pts)) in lines.iter().enumerate() {
            let color = Palette99::pick(c).to_rgba();
            let label = if key.is_empty() {
                "all bodies".to_owned()
            } else {
                names
                    .iter()
                    .skip(1)
                    .zip(key)
                    .map(|(n, v)| format!("{n} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(3)))
                .map_err(|e| anyhow!("plot: {e}"))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(3))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| anyhow!("plot: {e}"))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .margin(6)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| anyhow!("plot: {e}"))?;
        root.present().map_err(|e| anyhow!("plot: {e}"))?;
    }
    crate::io::encode_rgb_png(&buf, w, h)
}

/// Runs `mannequin study`.
pub fn run(
    spec_path: &Path,
    csv: &Path,
    plot: Option<&Path>,
    threads: Option<usize>,
    json: bool,
    quiet: bool,
) -> Result<()> {
    crate::io::check_outputs(&[Some(csv), plot])?;
    let spec = StudySpec::load(spec_path)?;
    let study = Study::new(spec)?;
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, 1024);
    let n = study.cases();
    if !quiet {
        eprintln!(
            "study: {} design points x {} bodies = {n} cases on {threads} threads",
            study.design_points(),
            study.spec().population.bodies
        );
    }
    let progress = Progress::new(n as u64, "study", quiet);
    let t0 = std::time::Instant::now();
    let rows = run_all(&study, threads, &progress);
    progress.finish();
    let wall = t0.elapsed().as_secs_f64();
    write_atomic(csv, to_csv(&study, &rows).as_bytes())
        .with_context(|| format!("saving the study's rows to {}", csv.display()))?;
    let summary = summarise(&study, &rows);
    if let Some(p) = plot {
        write_atomic(p, &accommodation_png(&study, &summary)?)
            .with_context(|| format!("saving the plot to {}", p.display()))?;
    }
    if !quiet {
        eprintln!(
            "wrote {} ({} rows, {wall:.2} s, {:.1} cases/s)",
            csv.display(),
            rows.len(),
            rows.len() as f64 / wall.max(1e-9)
        );
    }
    if json {
        let v = serde_json::json!({
            "variables": study.variable_names(),
            "bodies": study.spec().population.bodies,
            "cases": rows.len(),
            "csv": csv.display().to_string(),
            "points": summary,
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let names = study.variable_names();
        let mut head = String::new();
        for n in names {
            head.push_str(&format!("{n:>18} "));
        }
        outln!(
            "{head}{:>8} {:>10} {:>13} {:>9}",
            "cases",
            "converged",
            "accommodated",
            "%"
        );
        for s in &summary {
            let mut line = String::new();
            for v in &s.design {
                line.push_str(&format!("{v:>18.4} "));
            }
            outln!(
                "{line}{:>8} {:>10} {:>13} {:>8.1}%",
                s.cases,
                s.converged,
                s.accommodated,
                100.0 * s.fraction
            );
        }
    }
    Ok(())
}
