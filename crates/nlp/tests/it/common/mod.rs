//! Shared helpers of the nlp integration tests (and of optim's `no_alloc` test, which includes
//! this file): a deterministic LCG and random QPs.
#![allow(dead_code)]

/// Tiny deterministic linear congruential generator (Knuth's MMIX constants).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn new(seed: u64) -> Self {
        Self(
            seed.wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407),
        )
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// A random QP owned by the test.
pub struct RandomQp {
    pub n: usize,
    pub me: usize,
    pub mi: usize,
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    pub a_eq: Vec<f64>,
    pub b_eq: Vec<f64>,
    pub a_in: Vec<f64>,
    pub b_in: Vec<f64>,
    pub lb: Vec<f64>,
    pub ub: Vec<f64>,
}

/// Random SPD `H = C C^T / n + diag`, constraints feasible at a random interior point of the
/// box, and a large linear term so that many constraints are active at the optimum.
pub fn random_qp(rng: &mut Lcg, n: usize, me: usize, mi: usize) -> RandomQp {
    let mut c = vec![0.0; n * n];
    for v in c.iter_mut() {
        *v = rng.range(-1.0, 1.0);
    }
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            for k in 0..n {
                s += c[i * n + k] * c[j * n + k];
            }
            s /= n as f64;
            h[i * n + j] = s;
            h[j * n + i] = s;
        }
        h[i * n + i] += rng.range(0.1, 1.0);
    }
    let xf: Vec<f64> = (0..n).map(|_| rng.range(-0.5, 0.5)).collect();
    let mut lb = vec![0.0; n];
    let mut ub = vec![0.0; n];
    for i in 0..n {
        lb[i] = xf[i] - rng.range(0.1, 1.0);
        ub[i] = xf[i] + rng.range(0.1, 1.0);
        if rng.uniform() < 0.1 {
            lb[i] = f64::NEG_INFINITY;
        }
        if rng.uniform() < 0.1 {
            ub[i] = f64::INFINITY;
        }
    }
    let mut a_eq = vec![0.0; me * n];
    let mut b_eq = vec![0.0; me];
    for i in 0..me {
        let row = &mut a_eq[i * n..(i + 1) * n];
        for v in row.iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
        b_eq[i] = row.iter().zip(&xf).map(|(a, x)| a * x).sum();
    }
    let mut a_in = vec![0.0; mi * n];
    let mut b_in = vec![0.0; mi];
    for i in 0..mi {
        let row = &mut a_in[i * n..(i + 1) * n];
        for v in row.iter_mut() {
            *v = rng.range(-1.0, 1.0);
        }
        b_in[i] = row.iter().zip(&xf).map(|(a, x)| a * x).sum::<f64>() - rng.range(0.0, 1.0);
    }
    let g: Vec<f64> = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
    RandomQp {
        n,
        me,
        mi,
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

impl RandomQp {
    pub fn problem(&self) -> nlp::qp::QpProblem<'_> {
        nlp::qp::QpProblem {
            hessian: nlp::qp::QpHessian::Dense(&self.h),
            g: &self.g,
            a_eq: &self.a_eq,
            b_eq: &self.b_eq,
            a_ineq: &self.a_in,
            b_ineq: &self.b_in,
            lb: &self.lb,
            ub: &self.ub,
        }
    }
}

/// Max KKT error (stationarity, primal feasibility, dual feasibility, complementarity) of a QP
/// solution, each term scaled by `1 + |data|`.
pub fn qp_kkt_error(
    qp: &RandomQp,
    x: &[f64],
    lam_eq: &[f64],
    lam_in: &[f64],
    lam_lb: &[f64],
    lam_ub: &[f64],
) -> (f64, f64, f64, f64) {
    let n = qp.n;
    // Stationarity: H x + g - A_E^T le - A_I^T li - ll + lu = 0.
    let mut stat: f64 = 0.0;
    for i in 0..n {
        let mut r = qp.g[i];
        for j in 0..n {
            r += qp.h[i * n + j] * x[j];
        }
        for k in 0..qp.me {
            r -= qp.a_eq[k * n + i] * lam_eq[k];
        }
        for k in 0..qp.mi {
            r -= qp.a_in[k * n + i] * lam_in[k];
        }
        r -= lam_lb[i] - lam_ub[i];
        stat = stat.max(r.abs());
    }
    let mut feas: f64 = 0.0;
    let mut comp: f64 = 0.0;
    let mut dual: f64 = 0.0;
    for k in 0..qp.me {
        let r: f64 = (0..n).map(|j| qp.a_eq[k * n + j] * x[j]).sum::<f64>() - qp.b_eq[k];
        feas = feas.max(r.abs());
    }
    for k in 0..qp.mi {
        let s: f64 = (0..n).map(|j| qp.a_in[k * n + j] * x[j]).sum::<f64>() - qp.b_in[k];
        feas = feas.max(-s);
        dual = dual.max(-lam_in[k]);
        comp = comp.max((lam_in[k] * s).abs());
    }
    for i in 0..n {
        feas = feas.max(qp.lb[i] - x[i]).max(x[i] - qp.ub[i]);
        dual = dual.max(-lam_lb[i]).max(-lam_ub[i]);
        if lam_lb[i] != 0.0 {
            comp = comp.max((lam_lb[i] * (x[i] - qp.lb[i])).abs());
        }
        if lam_ub[i] != 0.0 {
            comp = comp.max((lam_ub[i] * (qp.ub[i] - x[i])).abs());
        }
    }
    (stat, feas, dual, comp)
}
