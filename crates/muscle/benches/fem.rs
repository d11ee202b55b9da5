//! Muscle-stress benchmark on the biceps long head (arm26 belly length and PCSA, see
//! `muscle::fem::fusiform`), both end faces clamped, quadratic NURBS solid of
//! 5 x 5 x 80 = 2,000 control points (6,000 DOFs, 702 elements):
//! - one quasi-static solve of the state at 110 % stretch and 50 % activation with the
//!   pointwise volumetric penalty and the reduced quadrature (2 x 2 x 2 points per
//!   element), from the fibre-bundle prediction (`MuscleProblem::solve_state`; the
//!   prediction is made inside the timed solve), with the tangent's `L D L^T` in two
//!   domains on two threads (the default) and, beside it, whole on one thread;
//! - the same state with the mean dilatation, solved from the rest state (load stepping,
//!   Newton with line search), with the reduced quadrature and with the default full one
//!   (3 x 3 x 3);
//! - the same end state reached in two solves, passive stretch then activation;
//! - one assembly of the residual and tangent, and of the residual alone;
//! - one `L D L^T` factorisation and solve of the tangent is inside each Newton iteration.
//!
//! Newton iterations (tangent assembly and factorisation) and chord iterations (the last
//! factorisation reused) per load step are printed before the timings. Run with
//! `cargo bench -p muscle --bench fem`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use muscle::fem::force_length::MuscleProblem;
use muscle::fem::fusiform::{MuscleEntry, build_fusiform};
use muscle::fem::{
    FemOptions, FemWorkspace, MuscleMaterial, Quadrature, SolveStatus, Volumetric, assemble, solve,
};

fn problem(volumetric: Volumetric, quadrature: Quadrature) -> MuscleProblem {
    problem_with(FemOptions {
        volumetric,
        quadrature,
        ..FemOptions::default()
    })
}

fn problem_with(options: FemOptions) -> MuscleProblem {
    let entry = MuscleEntry::by_name("biceps_long").expect("in the catalogue");
    let muscle = build_fusiform(&entry.spec(3, 78)).expect("the solid builds");
    assert!(muscle.solid.n_points() >= 2000);
    MuscleProblem::new(muscle, MuscleMaterial::default(), options).expect("the model compiles")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("fem");
    group.sample_size(10);
    for (suffix, split_factorisation) in [("", true), ("_whole_factorisation", false)] {
        let p = problem_with(FemOptions {
            volumetric: Volumetric::Pointwise,
            quadrature: Quadrature::Reduced,
            split_factorisation,
            ..FemOptions::default()
        });
        let mut ws = FemWorkspace::new(&p.model);
        let prediction = p.predict(1.1, 0.5).expect("a prediction");
        let report = p.solve_state(&mut ws, 1.1, 0.5);
        assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
        eprintln!(
            "biceps {} control points, pointwise volumetric penalty, reduced quadrature, \
             L D L^T {}: 110 % stretch at 50 % activation from the fibre-bundle prediction \
             (tension {:.2} N) in {} load steps, Newton iterations per step {:?} (and chord \
             iterations {:?}), cuts {}, tension {:.2} N",
            p.model.solid.n_points(),
            if ws.splits_factorisation() {
                "in two domains on two threads"
            } else {
                "whole on one thread"
            },
            prediction.tension_n,
            report.load_steps,
            report.iterations_per_step,
            report.chord_iterations_per_step,
            report.cuts,
            p.tension_n(&ws)
        );
        group.bench_function(
            format!("biceps_2000cp_pointwise_reduced_solve_predicted_stretch110_act50{suffix}"),
            |b| {
                b.iter(|| {
                    let r = p.solve_state(&mut ws, 1.1, 0.5);
                    assert_eq!(r.status, SolveStatus::Converged);
                    black_box(r.newton_iterations())
                })
            },
        );
    }
    for (name, rule) in [("reduced", Quadrature::Reduced), ("full", Quadrature::Full)] {
        let p = problem(Volumetric::MeanDilatation, rule);
        let model = &p.model;
        let target = p.load_case(1.1, 0.5);
        let mut ws = FemWorkspace::new(model);
        let report = solve(model, &mut ws, &target);
        assert_eq!(report.status, SolveStatus::Converged, "{report:?}");
        eprintln!(
            "biceps {} control points, {} DOFs, {} elements, {name} quadrature ({} points \
             each): rest -> 110 % stretch at 50 % activation in {} load steps, Newton \
             iterations per step {:?} (and chord iterations {:?}), indefinite tangents {}, \
             tension {:.2} N",
            model.solid.n_points(),
            model.n_dofs(),
            model.disc.n_elements,
            model.disc.n_qp,
            report.load_steps,
            report.iterations_per_step,
            report.chord_iterations_per_step,
            report.indefinite_factorisations,
            p.tension_n(&ws)
        );
        group.bench_function(
            format!("biceps_2000cp_{name}_solve_rest_to_stretch110_act50"),
            |b| {
                b.iter(|| {
                    ws.reset();
                    let r = solve(model, &mut ws, &target);
                    assert_eq!(r.status, SolveStatus::Converged);
                    black_box(r.newton_iterations())
                })
            },
        );
        if rule == Quadrature::Full {
            continue;
        }
        let stretch = p.load_case(1.1, 0.0);
        ws.reset();
        let (r1, r2) = (
            solve(model, &mut ws, &stretch),
            solve(model, &mut ws, &target),
        );
        eprintln!(
            "  in two solves: stretch {:?} ({:?}), then activation {:?} ({:?}) Newton (chord) \
             iterations per step",
            r1.iterations_per_step,
            r1.chord_iterations_per_step,
            r2.iterations_per_step,
            r2.chord_iterations_per_step
        );
        group.bench_function(
            format!("biceps_2000cp_{name}_solve_stretch110_then_act50"),
            |b| {
                b.iter(|| {
                    ws.reset();
                    let r1 = solve(model, &mut ws, &stretch);
                    let r2 = solve(model, &mut ws, &target);
                    assert_eq!(r2.status, SolveStatus::Converged);
                    black_box(r1.newton_iterations() + r2.newton_iterations())
                })
            },
        );
        let u = ws.u.clone();
        let zero = vec![0.0; model.n_dofs()];
        let mut r = vec![0.0; model.n_dofs()];
        let mut vals = vec![0.0; model.nnz()];
        group.bench_function(
            format!("biceps_2000cp_{name}_assemble_residual_and_tangent"),
            |b| {
                b.iter(|| {
                    assert!(assemble(
                        model,
                        &u,
                        0.5,
                        0.0,
                        &zero,
                        &mut r,
                        Some(&mut vals)
                    ));
                    black_box(vals[0])
                })
            },
        );
        group.bench_function(format!("biceps_2000cp_{name}_assemble_residual"), |b| {
            b.iter(|| {
                assert!(assemble(model, &u, 0.5, 0.0, &zero, &mut r, None));
                black_box(r[0])
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
