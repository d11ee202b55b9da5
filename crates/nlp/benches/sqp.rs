//! SQP per-frame benchmark at the size of the posture problem: a planar chain of 110
//! revolute joints whose tip tracks a moving target (2 equalities), with 10 keep-out
//! inequalities (joints outside a disc) and joint limits. Each benchmark iteration moves the
//! target by one "frame" and re-solves warm-started (or cold from the previous posture).
//!
//! Run with `cargo bench -p nlp --bench sqp -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nlp::sqp::{NlpProblem, SqpOptions, SqpSolver, SqpStart, SqpStatus};

const N: usize = 110;
const KEEP_OUT: [usize; 10] = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100];

struct Chain {
    link: f64,
    target: [f64; 2],
    obstacle: [f64; 2],
    radius: f64,
    theta: Vec<f64>,
    pos: Vec<[f64; 2]>,
    /// Suffix sums of `l (-sin θ_i, cos θ_i)`.
    suffix: Vec<[f64; 2]>,
}

impl Chain {
    fn new() -> Self {
        Self {
            link: 2.0 / N as f64,
            target: [1.2, 0.6],
            obstacle: [0.6, 0.42],
            radius: 0.15,
            theta: vec![0.0; N],
            pos: vec![[0.0; 2]; N + 1],
            suffix: vec![[0.0; 2]; N + 1],
        }
    }
}

impl NlpProblem for Chain {
    fn dims(&self) -> (usize, usize, usize) {
        (N, 2, KEEP_OUT.len())
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(-0.15);
        ub.fill(0.15);
    }
    fn eval(
        &mut self,
        q: &[f64],
        want_derivatives: bool,
        f: &mut f64,
        grad: &mut [f64],
        c_eq: &mut [f64],
        jac_eq: &mut [f64],
        c_ineq: &mut [f64],
        jac_ineq: &mut [f64],
    ) {
        let l = self.link;
        let mut t = 0.0;
        for i in 0..N {
            t += q[i];
            self.theta[i] = t;
            self.pos[i + 1] = [self.pos[i][0] + l * t.cos(), self.pos[i][1] + l * t.sin()];
        }
        *f = q.iter().map(|v| 0.5 * v * v).sum();
        let tip = self.pos[N];
        c_eq[0] = tip[0] - self.target[0];
        c_eq[1] = tip[1] - self.target[1];
        for (j, &k) in KEEP_OUT.iter().enumerate() {
            let d = [
                self.pos[k][0] - self.obstacle[0],
                self.pos[k][1] - self.obstacle[1],
            ];
            c_ineq[j] = d[0] * d[0] + d[1] * d[1] - self.radius * self.radius;
        }
        if !want_derivatives {
            return;
        }
        grad.copy_from_slice(q);
        for i in (0..N).rev() {
            let th = self.theta[i];
            self.suffix[i] = [
                self.suffix[i + 1][0] - l * th.sin(),
                self.suffix[i + 1][1] + l * th.cos(),
            ];
        }
        for k in 0..N {
            jac_eq[k] = self.suffix[k][0];
            jac_eq[N + k] = self.suffix[k][1];
        }
        for (j, &m) in KEEP_OUT.iter().enumerate() {
            let d = [
                self.pos[m][0] - self.obstacle[0],
                self.pos[m][1] - self.obstacle[1],
            ];
            // Point m (after joint m-1) depends on joints k < m.
            for k in 0..m {
                let dx = self.suffix[k][0] - self.suffix[m][0];
                let dy = self.suffix[k][1] - self.suffix[m][1];
                jac_ineq[j * N + k] = 2.0 * (d[0] * dx + d[1] * dy);
            }
        }
    }
}

fn bench(c: &mut Criterion) {
    let mut chain = Chain::new();
    let options = SqpOptions {
        opt_tol: 1e-6,
        feas_tol: 1e-8,
        ..SqpOptions::default()
    };
    let mut solver = SqpSolver::for_problem(&chain, options);
    let mut q = vec![0.01; N];
    let first = solver.solve(&mut chain, &mut q, SqpStart::Cold);
    eprintln!("sqp chain n={N}: first cold solve {first:?}");
    assert_eq!(first.status, SqpStatus::Converged);
    let active = solver.working_set().len();
    eprintln!("sqp chain: working set size {active}");

    // One frame: the target moves 2 mm along a circle.
    let step = |chain: &mut Chain, frame: &mut u64| {
        *frame += 1;
        let a = *frame as f64 * 0.002 / 0.3;
        chain.target = [0.9 + 0.3 * a.cos(), 0.6 + 0.3 * a.sin()];
    };
    let mut frame = 0u64;
    // Report iteration statistics over a few frames.
    {
        let (mut its, mut worst) = (0, 0);
        let mut s2 = solver.clone();
        let mut q2 = q.clone();
        let mut ch = Chain::new();
        let mut fr = 0u64;
        for _ in 0..200 {
            step(&mut ch, &mut fr);
            let r = s2.solve(&mut ch, &mut q2, SqpStart::WarmWithHessian);
            assert!(matches!(r.status, SqpStatus::Converged), "{r:?}");
            its += r.iterations;
            worst = worst.max(r.iterations);
        }
        eprintln!(
            "sqp chain: warm frames: mean {:.2} iterations, max {worst}",
            its as f64 / 200.0
        );
    }

    let mut group = c.benchmark_group("sqp_chain_n110");
    group.bench_function("frame_warm_with_hessian", |b| {
        b.iter(|| {
            step(&mut chain, &mut frame);
            black_box(solver.solve(&mut chain, &mut q, SqpStart::WarmWithHessian))
        })
    });
    group.bench_function("frame_warm", |b| {
        b.iter(|| {
            step(&mut chain, &mut frame);
            black_box(solver.solve(&mut chain, &mut q, SqpStart::Warm))
        })
    });
    group.bench_function("frame_cold_from_previous_posture", |b| {
        b.iter(|| {
            step(&mut chain, &mut frame);
            black_box(solver.solve(&mut chain, &mut q, SqpStart::Cold))
        })
    });
    // Unreachable target (2.4 m away, chain length 2 m): elastic mode every frame.
    let mut far = Chain::new();
    let mut q_far = q.clone();
    let mut s_far = SqpSolver::for_problem(&far, options);
    far.target = [2.2, 0.96];
    let r = s_far.solve(&mut far, &mut q_far, SqpStart::Cold);
    eprintln!("sqp chain: unreachable target, cold: {r:?}");
    assert_eq!(r.status, SqpStatus::Unreachable);
    {
        let (mut its, mut worst) = (0, 0);
        let (mut s2, mut q2) = (s_far.clone(), q_far.clone());
        for f in 1..=100u64 {
            let a = 0.4 + 0.002 * f as f64;
            far.target = [2.4 * a.cos(), 2.4 * a.sin()];
            let r = s2.solve(&mut far, &mut q2, SqpStart::WarmWithHessian);
            assert_eq!(r.status, SqpStatus::Unreachable, "{r:?}");
            its += r.iterations;
            worst = worst.max(r.iterations);
        }
        eprintln!(
            "sqp chain: unreachable warm frames: mean {:.2} iterations, max {worst}",
            its as f64 / 100.0
        );
    }
    let mut frame_far = 0u64;
    group.bench_function("frame_unreachable_warm_with_hessian", |b| {
        b.iter(|| {
            frame_far += 1;
            let a = 0.4 + 0.002 * (frame_far % 200) as f64;
            far.target = [2.4 * a.cos(), 2.4 * a.sin()];
            black_box(s_far.solve(&mut far, &mut q_far, SqpStart::WarmWithHessian))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
