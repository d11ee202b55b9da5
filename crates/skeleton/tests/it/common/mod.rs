//! Helpers shared by the dynamics tests.
#![allow(dead_code)]

use glam::DMat3;
use glam::DVec3;
use skeleton::sample_models::Lcg;
use skeleton::{Joint, JointKind, Model, ModelBuilder, PointLoad};

/// Asserts `|a_i - b_i| <= rel * max(1, max_j |b_j|)` for every `i`.
pub fn assert_close(a: &[f64], b: &[f64], rel: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(1.0_f64, |s, x| s.max(x.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= rel * scale,
            "{what}[{i}]: {x} vs {y} (diff {:e}, scale {scale})",
            (x - y).abs()
        );
    }
}

/// A vector of `n` values uniform in `[lo, hi)`.
pub fn random_vec(rng: &mut Lcg, n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n).map(|_| rng.range(lo, hi)).collect()
}

/// A random posture within the model's limits.
pub fn random_posture(rng: &mut Lcg, m: &Model) -> Vec<f64> {
    (0..m.nv())
        .map(|i| rng.range(m.lower[i], m.upper[i]))
        .collect()
}

/// A few random point loads on random bodies.
pub fn random_loads(rng: &mut Lcg, m: &Model, count: usize) -> Vec<PointLoad> {
    (0..count)
        .map(|_| PointLoad {
            joint: ((rng.next_f64() * m.nv() as f64) as usize).min(m.nv() - 1),
            point_in_joint: rng.unit() * rng.range(0.0, 0.3),
            force_in_world: DVec3::new(
                rng.range(-30.0, 30.0),
                rng.range(-30.0, 30.0),
                rng.range(-30.0, 30.0),
            ),
        })
        .collect()
}

/// Cholesky factorization of a row-major symmetric `n x n` matrix; `None` when it is not
/// positive definite.
pub fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = a[i * n + j] - (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>();
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    Some(l)
}

/// `M x` for a row-major `n x n` matrix.
pub fn mat_vec(m: &[f64], x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| (0..n).map(|j| m[i * n + j] * x[j]).sum())
        .collect()
}

/// A random tree of `n` joints like `random_tree`, but with prismatic joints anywhere (every
/// third joint, counting from 1), so that prismatic joints move on rotating parents.
pub fn mixed_tree(n: usize, seed: u64) -> Model {
    let mut rng = Lcg::new(seed);
    let mut b = ModelBuilder::new();
    let mut origins: Vec<DVec3> = Vec::new();
    for i in 0..n {
        let parent = if i == 0 {
            None
        } else {
            Some((rng.next_f64() * i as f64) as usize)
        };
        let origin = match parent {
            None => DVec3::ZERO,
            Some(p) => origins[p] + rng.unit() * rng.range(0.05, 0.4),
        };
        origins.push(origin);
        let kind = if i % 3 == 1 {
            JointKind::Prismatic
        } else {
            JointKind::Revolute
        };
        let j = b.add_joint(Joint {
            name: format!("q{i}"),
            kind,
            parent,
            origin_in_world: origin,
            axis_in_world: rng.unit(),
            lower: -1.0,
            upper: 1.0,
            neutral: 0.0,
            range_source: "test model".into(),
        });
        let a = rng.unit();
        let a2 = a.any_orthonormal_vector();
        let moments = DVec3::new(
            rng.range(0.01, 0.2),
            rng.range(0.01, 0.2),
            rng.range(0.01, 0.2),
        );
        b.add_body(
            j,
            rng.range(0.5, 5.0),
            origin + rng.unit() * rng.range(0.0, 0.2),
            moments,
            DMat3::from_cols(a, a2, a.cross(a2)),
        );
        b.add_segment(&format!("s{i}"), j);
    }
    b.build().expect("mixed tree is valid")
}
