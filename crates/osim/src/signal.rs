//! The coordinate processing of OpenSim's analysis tools, so that an analysis here runs on
//! the same samples as OpenSim's: padding, resampling, the low-pass filter and the splines
//! whose derivatives give speeds and accelerations.
//!
//! - [`pad`]: `n` samples prepended and appended, each the point reflection of the signal
//!   about its end sample (`2 x_0 - x_k`), applied to the times as well.
//! - [`QuinticSpline`]: the natural quintic interpolating spline (C4, with zero third and
//!   fourth derivatives at both ends), the limit of OpenSim's quintic GCV spline with zero
//!   error variance. Its first derivative at the knots gives speeds from coordinates and
//!   accelerations from speeds.
//! - [`lowpass_butterworth`]: a third-order Butterworth low-pass filter by the bilinear
//!   transform with pre-warping, run forward and then backward (zero phase), the first three
//!   outputs of each pass equal to its inputs.
//! - [`uniform_grid`]: the resampling times, `t_0, t_0 + dt, ...` accumulated in floating
//!   point up to the last time, with `dt` the smallest step.

use crate::error::{OsimError, Result};

/// Pads `x` with `n` point-reflected samples at each end (`n` at most `x.len() - 1`).
pub fn pad(x: &[f64], n: usize) -> Vec<f64> {
    let len = x.len();
    if len < 2 {
        return x.to_vec();
    }
    let n = n.min(len - 1);
    let mut out = Vec::with_capacity(len + 2 * n);
    for i in 0..n {
        out.push(2.0 * x[0] - x[n - i]);
    }
    out.extend_from_slice(x);
    for k in 0..n {
        out.push(2.0 * x[len - 1] - x[len - 2 - k]);
    }
    out
}

/// Times from `t[0]` in steps of the smallest step of `t`, accumulated, while within
/// `t[last]`; `None` when the samples are already uniform (the mean step exceeds the smallest
/// by no more than machine epsilon) or fewer than two.
pub fn uniform_grid(t: &[f64]) -> Option<(Vec<f64>, f64)> {
    let n = t.len();
    if n < 2 {
        return None;
    }
    let dtmin = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let avg = (t[n - 1] - t[0]) / (n - 1) as f64;
    if !(dtmin > 0.0) || avg - dtmin <= f64::EPSILON {
        return None;
    }
    let mut out = Vec::new();
    let mut x = t[0];
    while x <= t[n - 1] && out.len() <= 4 * n {
        out.push(x);
        x += dtmin;
    }
    Some((out, dtmin))
}

/// Third-order Butterworth low-pass, forward then backward, sample time `dt`, cut-off `fc`
/// (Hz; clamped to 0.49 of the sampling frequency).
pub fn lowpass_butterworth(x: &[f64], dt: f64, fc: f64) -> Vec<f64> {
    let fs = 1.0 / dt;
    let fc = if fc >= 0.5 * fs { 0.49 * fs } else { fc };
    let w = (std::f64::consts::PI * fc * dt).tan();
    let d = (w + 1.0) * (w * w + w + 1.0);
    let a = [
        w * w * w / d,
        3.0 * w * w * w / d,
        3.0 * w * w * w / d,
        w * w * w / d,
    ];
    let b = [
        (3.0 * w * w * w + 2.0 * w * w - 2.0 * w - 3.0) / d,
        (3.0 * w * w * w - 2.0 * w * w - 2.0 * w + 3.0) / d,
        (w - 1.0) * (w * w - w + 1.0) / d,
    ];
    let pass = |s: &[f64]| -> Vec<f64> {
        let n = s.len();
        let mut y = s.to_vec();
        for i in 3..n {
            y[i] = a[0] * s[i] + a[1] * s[i - 1] + a[2] * s[i - 2] + a[3] * s[i - 3]
                - b[0] * y[i - 1]
                - b[1] * y[i - 2]
                - b[2] * y[i - 3];
        }
        y
    };
    let forward = pass(x);
    let reversed: Vec<f64> = forward.iter().rev().copied().collect();
    let mut back = pass(&reversed);
    back.reverse();
    back
}

/// Natural quintic interpolating spline through `(t_i, y_i)`.
#[derive(Debug, Clone)]
pub struct QuinticSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// First derivative at each knot.
    d1: Vec<f64>,
    /// Second derivative at each knot.
    d2: Vec<f64>,
}

/// Coefficients `c3, c4, c5` of the quintic on `[0, h]` with the given end values and first
/// and second derivatives (`c0 = y0, c1 = d0, c2 = e0 / 2`).
fn upper_coefficients(h: f64, y0: f64, d0: f64, e0: f64, y1: f64, d1: f64, e1: f64) -> [f64; 3] {
    let c2 = 0.5 * e0;
    let a = y1 - (y0 + d0 * h + c2 * h * h);
    let b = d1 - (d0 + 2.0 * c2 * h);
    let c = e1 - 2.0 * c2;
    [
        (20.0 * a - 8.0 * h * b + h * h * c) / (2.0 * h.powi(3)),
        (-30.0 * a + 14.0 * h * b - 2.0 * h * h * c) / (2.0 * h.powi(4)),
        (12.0 * a - 6.0 * h * b + h * h * c) / (2.0 * h.powi(5)),
    ]
}

/// `(s'''(0), s''''(0), s'''(h), s''''(h))` of that quintic.
fn end_derivatives(h: f64, v: [f64; 6]) -> [f64; 4] {
    let [c3, c4, c5] = upper_coefficients(h, v[0], v[1], v[2], v[3], v[4], v[5]);
    [
        6.0 * c3,
        24.0 * c4,
        6.0 * c3 + 24.0 * c4 * h + 60.0 * c5 * h * h,
        24.0 * c4 + 120.0 * c5 * h,
    ]
}

/// Solves `A x = b` for a banded `A` (row `i` holds columns `i - kl ..= i + ku`, stored at
/// `band[i * (kl + ku + 1) + (j + kl - i)]`) by Gaussian elimination with partial pivoting;
/// the solution replaces `b`.
fn solve_banded(n: usize, kl: usize, ku: usize, band: &[f64], b: &mut [f64]) -> Result<()> {
    // Row i keeps the window of columns i - kl ..= i + kl + ku (pivoting fills up to kl
    // more above the diagonal): column j at m[i * w + (j + kl - i)].
    let w = 2 * kl + ku + 1;
    let bw = kl + ku + 1;
    let mut m = vec![0.0; n * w];
    for i in 0..n {
        for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
            m[i * w + (j + kl - i)] = band[i * bw + (j + kl - i)];
        }
    }
    let idx = |i: usize, j: usize| i * w + (j + kl - i);
    for k in 0..n {
        let last = (k + kl).min(n - 1);
        let hi = (k + kl + ku).min(n - 1);
        let mut p = k;
        let mut best = m[idx(k, k)].abs();
        for i in k + 1..=last {
            let v = m[idx(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > 1e-300) || !best.is_finite() {
            return Err(OsimError::Invalid("a spline system is singular".into()));
        }
        if p != k {
            for j in k..=hi {
                m.swap(idx(k, j), idx(p, j));
            }
            b.swap(k, p);
        }
        let pivot = m[idx(k, k)];
        for i in k + 1..=last {
            let f = m[idx(i, k)] / pivot;
            if f == 0.0 {
                continue;
            }
            for j in k..=hi {
                m[idx(i, j)] -= f * m[idx(k, j)];
            }
            b[i] -= f * b[k];
        }
    }
    for k in (0..n).rev() {
        let hi = (k + kl + ku).min(n - 1);
        let mut s = b[k];
        for j in k + 1..=hi {
            s -= m[idx(k, j)] * b[j];
        }
        b[k] = s / m[idx(k, k)];
    }
    Ok(())
}

impl QuinticSpline {
    /// The natural quintic spline through the samples (at least two, strictly increasing
    /// finite times, finite values).
    pub fn new(t: &[f64], y: &[f64]) -> Result<QuinticSpline> {
        let n = t.len();
        if n != y.len() || n < 2 {
            return Err(OsimError::Invalid(
                "a spline needs two or more samples".into(),
            ));
        }
        if t.iter().chain(y).any(|v| !v.is_finite()) || t.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(OsimError::Invalid(
                "spline samples must be finite with increasing times".into(),
            ));
        }
        // Unknowns x = (d1_0, d2_0, d1_1, d2_1, ...); equations: at knot 0, s''' = s'''' = 0;
        // at interior knots the jumps of s''' and s'''' vanish; at the last knot, zeros.
        let nu = 2 * n;
        let (kl, ku) = (5usize, 5usize);
        let bw = kl + ku + 1;
        let mut band = vec![0.0; nu * bw];
        let mut rhs = vec![0.0; nu];
        // Linear map of an interval's end derivatives in (y0, d0, e0, y1, d1, e1).
        let map = |h: f64| -> [[f64; 6]; 4] {
            let mut m = [[0.0; 6]; 4];
            for k in 0..6 {
                let mut v = [0.0; 6];
                v[k] = 1.0;
                let e = end_derivatives(h, v);
                for r in 0..4 {
                    m[r][k] = e[r];
                }
            }
            m
        };
        let put = |row: usize, col: usize, v: f64, band: &mut [f64]| {
            band[row * bw + (col + kl - row)] += v;
        };
        for i in 0..n - 1 {
            let h = t[i + 1] - t[i];
            let m = map(h);
            // Unknown columns of this interval: d0 -> 2i, e0 -> 2i+1, d1 -> 2i+2, e1 -> 2i+3.
            let cols = [
                None,
                Some(2 * i),
                Some(2 * i + 1),
                None,
                Some(2 * i + 2),
                Some(2 * i + 3),
            ];
            let ys = [y[i], 0.0, 0.0, y[i + 1], 0.0, 0.0];
            // Left-end derivatives enter the equations of knot i with sign -1 (as the right
            // side of a jump), or as the end condition at knot 0; right-end ones enter knot
            // i + 1's equations with sign +1.
            for (r, (row, sign)) in [
                (0usize, (2 * i, -1.0)),
                (1, (2 * i + 1, -1.0)),
                (2, (2 * i + 2, 1.0)),
                (3, (2 * i + 3, 1.0)),
            ] {
                for k in 0..6 {
                    match cols[k] {
                        Some(c) => put(row, c, sign * m[r][k], &mut band),
                        None => rhs[row] -= sign * m[r][k] * ys[k],
                    }
                }
            }
        }
        solve_banded(nu, kl, ku, &band, &mut rhs)?;
        let d1 = (0..n).map(|i| rhs[2 * i]).collect();
        let d2 = (0..n).map(|i| rhs[2 * i + 1]).collect();
        Ok(QuinticSpline {
            t: t.to_vec(),
            y: y.to_vec(),
            d1,
            d2,
        })
    }

    /// First derivative at each knot.
    pub fn knot_slopes(&self) -> &[f64] {
        &self.d1
    }

    /// Value at `x` (the end quintics continue beyond the knots).
    pub fn value(&self, x: f64) -> f64 {
        let n = self.t.len();
        let i = if x <= self.t[0] {
            0
        } else {
            (self.t.partition_point(|&ti| ti <= x).saturating_sub(1)).min(n - 2)
        };
        let h = self.t[i + 1] - self.t[i];
        let [c3, c4, c5] = upper_coefficients(
            h,
            self.y[i],
            self.d1[i],
            self.d2[i],
            self.y[i + 1],
            self.d1[i + 1],
            self.d2[i + 1],
        );
        let s = x - self.t[i];
        self.y[i] + s * (self.d1[i] + s * (0.5 * self.d2[i] + s * (c3 + s * (c4 + s * c5))))
    }
}
