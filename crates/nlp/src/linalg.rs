//! Small dense linear-algebra kernels used by the QP and SQP solvers.
//!
//! Everything works on caller-provided slices and never allocates. Matrices are dense and
//! **row-major** unless a function says otherwise: element `(i, j)` of an `r x c` matrix
//! stored in `a` is `a[i * c + j]`.
//!
//! These kernels are written for the sizes of the posture problem (n ~ 100-250): the inner
//! loops run over contiguous slices with independent partial sums so that the compiler
//! vectorises them, and nothing is blocked for cache (an `n x n` matrix of that size lives in
//! L2).
//!
//! # Why not faer
//! Measured at n = 110 on the development machine: faer 0.24 `llt` takes about 30 µs against
//! 80 µs here, and `llt` + inverse about 90-140 µs against 225 µs. faer therefore wins the
//! [`crate::qp::QpHessian::Dense`] path by about 2x, but the per-frame path never takes it:
//! the SQP keeps `B^{-1}` and the QP only does `O(n)`-`O(nq)` work per active-set change
//! (Schur-complement appends, Givens deletions, short triangular solves, mat-vecs), where a
//! general library's dispatch does not pay off. Revisit if a caller needs a dense `H`
//! factorised every frame.

/// Dot product `a . b` of two equally long slices (the shorter length is used).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    // Eight independent partial sums: enough to hide the latency of the vector adds.
    let mut acc = [0.0f64; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let ra = ca.remainder();
    let rb = cb.remainder();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// `y += alpha * x` over the common length of `x` and `y`.
#[inline]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Infinity norm `max |v_i|` (0 for an empty slice; NaN entries propagate as NaN).
#[inline]
pub fn norm_inf(v: &[f64]) -> f64 {
    let mut m = 0.0f64;
    for &x in v {
        let a = x.abs();
        if a > m || a.is_nan() {
            m = a;
        }
    }
    m
}

/// `y = A x` for a row-major `rows x cols` matrix `a` (`x.len() >= cols`, `y.len() >= rows`).
pub fn matvec(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    for (i, yi) in y.iter_mut().enumerate().take(rows) {
        *yi = dot(&a[i * cols..(i + 1) * cols], &x[..cols]);
    }
}

/// `y = A^T x` for a row-major `rows x cols` matrix `a` (`x.len() >= rows`, `y.len() >= cols`).
pub fn matvec_t(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    y[..cols].fill(0.0);
    for i in 0..rows {
        if x[i] != 0.0 {
            axpy(x[i], &a[i * cols..(i + 1) * cols], &mut y[..cols]);
        }
    }
}

/// In-place Cholesky factorisation `H = L L^T` of the symmetric positive definite `n x n`
/// row-major matrix `a` (only its lower triangle is read). On success the lower triangle of
/// `a` holds `L` and the strict upper triangle is zeroed.
///
/// Returns `false` (leaving `a` partially overwritten) when a pivot is not positive and
/// finite, i.e. when `H` is not numerically positive definite or contains NaN.
/// Cost `n^3 / 6` multiply-adds (row-oriented Cholesky-Crout, Golub & Van Loan 4.2).
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for i in 0..n {
        for j in 0..=i {
            let (head, row_i) = a.split_at_mut(i * n);
            let row_i = &mut row_i[..n];
            let s = if j < i {
                let row_j = &head[j * n..j * n + n];
                dot(&row_i[..j], &row_j[..j])
            } else {
                dot(&row_i[..j], &row_i[..j])
            };
            if j < i {
                let ljj = head[j * n + j];
                row_i[j] = (row_i[j] - s) / ljj;
            } else {
                let d = row_i[i] - s;
                if !(d > 0.0 && d.is_finite()) {
                    return false;
                }
                row_i[i] = d.sqrt();
            }
        }
        a[i * n + i + 1..i * n + n].fill(0.0);
    }
    true
}

/// Given the Cholesky factor `L` of `H` (row-major `n x n`, lower triangle, as produced by
/// [`cholesky_in_place`]), writes `H^{-1} = L^{-T} L^{-1}` (full symmetric, row-major) into
/// `out`, using `scratch` (length `>= n * n`) for `L^{-1}`. Cost about `n^3 / 3`
/// multiply-adds.
pub fn inverse_from_cholesky(l: &[f64], n: usize, scratch: &mut [f64], out: &mut [f64]) {
    // scratch = L^{-1} (lower triangular, row-major), column by column via forward substitution.
    let linv = &mut scratch[..n * n];
    linv.fill(0.0);
    // To keep the inner products contiguous we build column j in a temporary stored in row j
    // of `out` (which is overwritten afterwards).
    for j in 0..n {
        let col = &mut out[j * n..j * n + n];
        col.fill(0.0);
        col[j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            let s = dot(&l[i * n + j..i * n + i], &col[j..i]);
            col[i] = -s / l[i * n + i];
        }
        for i in j..n {
            linv[i * n + j] = col[i];
        }
    }
    // out = L^{-T} L^{-1} = sum_k linv[k,:]^T linv[k,:] (row k of L^{-1} is nonzero in 0..=k).
    out[..n * n].fill(0.0);
    for k in 0..n {
        let row_k = &linv[k * n..k * n + k + 1];
        for i in 0..=k {
            let lki = row_k[i];
            if lki != 0.0 {
                axpy(lki, &row_k[..=i], &mut out[i * n..i * n + i + 1]);
            }
        }
    }
    // Mirror the lower triangle into the upper one.
    for i in 0..n {
        for j in 0..i {
            out[j * n + i] = out[i * n + j];
        }
    }
}

/// Solves `L y = b` in place (`b` becomes `y`) for the lower-triangular `q x q` matrix stored
/// row-major with row stride `stride` in `l`.
#[inline]
pub fn forward_subst(l: &[f64], stride: usize, q: usize, b: &mut [f64]) {
    for i in 0..q {
        let s = dot(&l[i * stride..i * stride + i], &b[..i]);
        b[i] = (b[i] - s) / l[i * stride + i];
    }
}

/// Solves `L^T y = b` in place for the lower-triangular `q x q` matrix stored row-major with
/// row stride `stride` in `l` (column-oriented back substitution, rows stay contiguous).
#[inline]
pub fn backward_subst_t(l: &[f64], stride: usize, q: usize, b: &mut [f64]) {
    for i in (0..q).rev() {
        b[i] /= l[i * stride + i];
        let bi = b[i];
        if bi != 0.0 {
            axpy(-bi, &l[i * stride..i * stride + i], &mut b[..i]);
        }
    }
}

/// Computes a Givens rotation `(c, s, r)` with `c a + s b = r`, `-s a + c b = 0`, `r >= 0`.
#[inline]
pub fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    if b == 0.0 {
        if a >= 0.0 {
            (1.0, 0.0, a)
        } else {
            (-1.0, 0.0, -a)
        }
    } else {
        let r = a.hypot(b);
        (a / r, b / r, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_inverse_roundtrip() {
        let n = 7;
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] =
                    1.0 / (1.0 + (i as f64 - j as f64).abs()) + if i == j { n as f64 } else { 0.0 };
            }
        }
        let mut l = h.clone();
        assert!(cholesky_in_place(&mut l, n));
        let mut scratch = vec![0.0; n * n];
        let mut inv = vec![0.0; n * n];
        inverse_from_cholesky(&l, n, &mut scratch, &mut inv);
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += h[i * n + k] * inv[k * n + j];
                }
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((s - e).abs() < 1e-12, "({i},{j}) {s}");
            }
        }
    }

    #[test]
    fn triangular_solves() {
        let q = 5;
        let stride = 8;
        let mut l = vec![0.0; stride * stride];
        for i in 0..q {
            for j in 0..=i {
                l[i * stride + j] = if i == j {
                    2.0 + i as f64
                } else {
                    0.3 * (i + j) as f64 - 1.0
                };
            }
        }
        let b: Vec<f64> = (0..q).map(|i| 1.0 + i as f64).collect();
        let mut y = b.clone();
        forward_subst(&l, stride, q, &mut y);
        for i in 0..q {
            let s: f64 = (0..=i).map(|j| l[i * stride + j] * y[j]).sum();
            assert!((s - b[i]).abs() < 1e-12);
        }
        let mut z = b.clone();
        backward_subst_t(&l, stride, q, &mut z);
        for i in 0..q {
            let s: f64 = (i..q).map(|j| l[j * stride + i] * z[j]).sum();
            assert!((s - b[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn not_positive_definite_is_reported() {
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut a, 2));
        let mut b = vec![f64::NAN, 0.0, 0.0, 1.0];
        assert!(!cholesky_in_place(&mut b, 2));
    }
}
