//! QP solver benchmark at the size of the posture problem: a random dense SPD QP with
//! n = 110 variables, 110 two-sided bounds, 12 equalities and 20 inequalities, in two
//! variants (moderately and tightly constrained), each solved
//! - with `H` given densely (Cholesky + inverse at every solve) or as `H^{-1}` (the SQP's
//!   case), and
//! - cold (from the unconstrained minimum) or warm (from the optimal working set of the
//!   unperturbed problem, after perturbing `g`).
//!
//! Run with `cargo bench -p nlp --bench qp -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nlp::qp::{QpHessian, QpProblem, QpSolver, QpStart, QpStatus};

const N: usize = 110;
const ME: usize = 12;
const MI: usize = 20;

struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

struct Qp {
    h: Vec<f64>,
    g: Vec<f64>,
    a_eq: Vec<f64>,
    b_eq: Vec<f64>,
    a_in: Vec<f64>,
    b_in: Vec<f64>,
    lb: Vec<f64>,
    ub: Vec<f64>,
}

fn random_qp(seed: u64, g_scale: f64) -> Qp {
    let mut rng = Lcg(seed);
    let n = N;
    let c: Vec<f64> = (0..n * n).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..n).map(|k| c[i * n + k] * c[j * n + k]).sum::<f64>() / n as f64;
            h[i * n + j] = s;
            h[j * n + i] = s;
        }
        h[i * n + i] += rng.range(0.1, 1.0);
    }
    let xf: Vec<f64> = (0..n).map(|_| rng.range(-0.5, 0.5)).collect();
    let lb: Vec<f64> = xf.iter().map(|x| x - rng.range(0.1, 1.0)).collect();
    let ub: Vec<f64> = xf.iter().map(|x| x + rng.range(0.1, 1.0)).collect();
    let row = |m: usize, slack: bool, rng: &mut Lcg| {
        let a: Vec<f64> = (0..m * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let b: Vec<f64> = (0..m)
            .map(|i| {
                let ax: f64 = (0..n).map(|j| a[i * n + j] * xf[j]).sum();
                if slack { ax - rng.range(0.0, 1.0) } else { ax }
            })
            .collect();
        (a, b)
    };
    let (a_eq, b_eq) = row(ME, false, &mut rng);
    let (a_in, b_in) = row(MI, true, &mut rng);
    let g: Vec<f64> = (0..n).map(|_| g_scale * rng.range(-1.0, 1.0)).collect();
    Qp {
        h,
        g,
        a_eq,
        b_eq,
        a_in,
        b_in,
        lb,
        ub,
    }
}

impl Qp {
    fn problem<'a>(&'a self, hessian: QpHessian<'a>, g: &'a [f64]) -> QpProblem<'a> {
        QpProblem {
            hessian,
            g,
            a_eq: &self.a_eq,
            b_eq: &self.b_eq,
            a_ineq: &self.a_in,
            b_ineq: &self.b_in,
            lb: &self.lb,
            ub: &self.ub,
        }
    }
}

fn bench_instance(c: &mut Criterion, name: &str, g_scale: f64) {
    let qp = random_qp(42, g_scale);
    let mut solver = QpSolver::new(N, ME, MI);
    let status = solver.solve(&qp.problem(QpHessian::Dense(&qp.h), &qp.g), QpStart::Cold);
    assert_eq!(status, QpStatus::Optimal);
    let hinv = solver
        .inverse_hessian()
        .map(<[f64]>::to_vec)
        .unwrap_or_default();
    let working_set = solver.active_set().to_vec();
    eprintln!(
        "{name}: n={N} m_eq={ME} m_ineq={MI}, |g| <= {g_scale}: cold iterations {}, active constraints {}",
        solver.iterations(),
        working_set.len()
    );
    // A perturbed linear term for the warm-start benchmarks (like the next SQP iterate).
    let g2: Vec<f64> =
        qp.g.iter()
            .enumerate()
            .map(|(i, v)| v + 0.01 * g_scale * ((i % 7) as f64 - 3.0))
            .collect();
    {
        let s = solver.solve(
            &qp.problem(QpHessian::Inverse(&hinv), &g2),
            QpStart::WorkingSet(&working_set),
        );
        assert_eq!(s, QpStatus::Optimal);
        let warm = solver.iterations();
        let s = solver.solve(&qp.problem(QpHessian::Inverse(&hinv), &g2), QpStart::Cold);
        assert_eq!(s, QpStatus::Optimal);
        eprintln!(
            "{name}: perturbed g: warm iterations {warm}, cold iterations {}",
            solver.iterations()
        );
    }

    let mut group = c.benchmark_group(name);
    group.bench_function("cold_dense_h", |b| {
        b.iter(|| {
            black_box(solver.solve(
                &qp.problem(QpHessian::Dense(black_box(&qp.h)), &g2),
                QpStart::Cold,
            ))
        })
    });
    group.bench_function("warm_dense_h", |b| {
        b.iter(|| {
            black_box(solver.solve(
                &qp.problem(QpHessian::Dense(black_box(&qp.h)), &g2),
                QpStart::WorkingSet(&working_set),
            ))
        })
    });
    group.bench_function("cold_inverse_h", |b| {
        b.iter(|| {
            black_box(solver.solve(
                &qp.problem(QpHessian::Inverse(black_box(&hinv)), &g2),
                QpStart::Cold,
            ))
        })
    });
    group.bench_function("warm_inverse_h", |b| {
        b.iter(|| {
            black_box(solver.solve(
                &qp.problem(QpHessian::Inverse(black_box(&hinv)), &g2),
                QpStart::WorkingSet(&working_set),
            ))
        })
    });
    group.finish();
}

/// `moderate`: |g| <= 1, a few tens of active constraints (posture-like).
/// `tight`: |g| <= 5, nearly every variable at a bound (close to a vertex; worst case).
fn bench(c: &mut Criterion) {
    bench_instance(c, "qp_n110_moderate", 1.0);
    bench_instance(c, "qp_n110_tight", 5.0);
}

criterion_group!(benches, bench);
criterion_main!(benches);
