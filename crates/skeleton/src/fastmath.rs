//! A fast, accurate `sin_cos` for joint angles.
//!
//! Forward kinematics needs one sine and cosine per revolute joint; the platform's `sin_cos`
//! is a large share of its time. Angles are reduced to `r` in [-pi/4, pi/4] by multiples of
//! pi/2 (Cody-Waite reduction with a three-part pi/2), then sin and cos are their Taylor
//! series, whose truncation error on that interval is below 1e-16 (the next terms are
//! `r^17 / 17! < 5e-17` and `r^18 / 18! < 3e-18`). Arguments beyond 1e5 rad or not finite use
//! the standard library. The quadrant's swap and signs are bit masks, not branches, so that
//! [`sin_cos_slice`] vectorises: four angles at a time where the processor has AVX (chosen at
//! run time, the same values bit for bit), two with the SSE2 every x86_64 has.

/// `(sin x, cos x)`, within a few units in the last place of the standard library's result for
/// `|x| <= 1e5`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > 1.0e5 {
        return x.sin_cos();
    }
    kernel(x)
}

/// `sin` and `cos` of every element of `x` into `s` and `c` (same lengths), with the reduction
/// and the polynomials branch-free so the compiler can evaluate several angles per
/// instruction. Same results as [`sin_cos`].
pub fn sin_cos_slice(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    let n = x.len().min(s.len()).min(c.len());
    let (x, s, c) = (&x[..n], &mut s[..n], &mut c[..n]);
    #[cfg(target_arch = "x86_64")]
    let done = wide::kernel_slice(x, s, c);
    #[cfg(not(target_arch = "x86_64"))]
    let done = false;
    if !done {
        for i in 0..n {
            (s[i], c[i]) = kernel(x[i]);
        }
    }
    // One branch-free pass (it vectorises) finds whether any angle needs the standard library.
    if x.iter()
        .fold(false, |any, xi| any | xi.is_nan() | (xi.abs() > 1.0e5))
    {
        for ((xi, si), ci) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
            if xi.is_nan() || xi.abs() > 1.0e5 {
                (*si, *ci) = xi.sin_cos();
            }
        }
    }
}

/// The branch-free reduction and polynomials, valid for `|x| <= 1e5`.
#[inline(always)]
fn kernel(x: f64) -> (f64, f64) {
    const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
    // pi/2 split into three parts: the first two have 30 significant bits, so k * part is
    // exact for |k| < 2^23; their sum equals pi/2 to about 4e-35.
    const P1: f64 = 1.570_796_325_802_803;
    const P2: f64 = 9.920_935_791_635_221e-10;
    const P3: f64 = 5.170_182_981_794_105e-19;
    // Round to the nearest integer by adding and subtracting 1.5 * 2^52 (exact for |x| < 2^51;
    // avoids a library call where the target has no rounding instruction).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let k = (x * TWO_OVER_PI + ROUND) - ROUND;
    let r = ((x - k * P1) - k * P2) - k * P3;
    let r2 = r * r;
    // Taylor coefficients (-1)^n / (2n+1)! and (-1)^n / (2n)!.
    let s = r + r
        * r2
        * (-1.0 / 6.0
            + r2 * (1.0 / 120.0
                + r2 * (-1.0 / 5040.0
                    + r2 * (1.0 / 362_880.0
                        + r2 * (-1.0 / 39_916_800.0
                            + r2 * (1.0 / 6_227_020_800.0 + r2 * (-1.0 / 1_307_674_368_000.0)))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0
                                + r2 * (-1.0 / 87_178_291_200.0
                                    + r2 * (1.0 / 20_922_789_888_000.0))))))));
    // Quadrant k mod 4, kept in floating point so the selects vectorize:
    // m = k - 4 round(k / 4) is in {-2, -1, 0, 1, 2}, and m = +-2 is quadrant 2.
    // Odd quadrants swap sine and cosine; the sine is negative in quadrants 2, 3 (m = +-2, -1)
    // and the cosine in quadrants 1, 2 (m = 1, +-2).
    // Selections by bit masks rather than branches, so that a slice of angles vectorises.
    let m = k - 4.0 * ((k * 0.25 + ROUND) - ROUND);
    let all = |yes: bool| 0u64.wrapping_sub(yes as u64);
    let odd = all(m.abs() == 1.0);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let a = (sb & !odd) | (cb & odd);
    let b = (cb & !odd) | (sb & odd);
    let half = m.abs() == 2.0;
    const SIGN: u64 = 1 << 63;
    let sa = a ^ (all(half || m == -1.0) & SIGN);
    let cb = b ^ (all(half || m == 1.0) & SIGN);
    (f64::from_bits(sa), f64::from_bits(cb))
}

/// The slice's kernel compiled for AVX where the processor has it (found at run time): four
/// angles at a time instead of two. The same operations in the same order without fused
/// multiply-adds, so the values are those of [`kernel`], bit for bit.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod wide {
    /// Fills `s` and `c` (of `x`'s length) and returns true where AVX is present; false,
    /// touching nothing, elsewhere.
    pub(super) fn kernel_slice(x: &[f64], s: &mut [f64], c: &mut [f64]) -> bool {
        if !std::arch::is_x86_feature_detected!("avx") {
            return false;
        }
        // SAFETY: the processor supports AVX (checked above), the one requirement of
        // `avx_slice`'s target feature.
        unsafe { avx_slice(x, s, c) };
        true
    }

    #[target_feature(enable = "avx")]
    fn avx_slice(x: &[f64], s: &mut [f64], c: &mut [f64]) {
        let n = x.len().min(s.len()).min(c.len());
        let (x, s, c) = (&x[..n], &mut s[..n], &mut c[..n]);
        for i in 0..n {
            (s[i], c[i]) = super::kernel(x[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::sin_cos;

    #[test]
    fn matches_the_standard_library() {
        let mut worst: f64 = 0.0;
        let mut x = -40.0;
        while x < 40.0 {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            x += 0.000_37;
        }
        assert!(worst < 4e-16, "worst abs error {worst}");
        let xs: Vec<f64> = (0..5000).map(|i| -40.0 + i as f64 * 0.0161).collect();
        let (mut s, mut c) = (vec![0.0; xs.len()], vec![0.0; xs.len()]);
        super::sin_cos_slice(&xs, &mut s, &mut c);
        for (i, x) in xs.iter().enumerate() {
            assert!(
                (s[i] - x.sin()).abs() < 4e-16 && (c[i] - x.cos()).abs() < 4e-16,
                "{x}"
            );
            assert_eq!((s[i], c[i]), sin_cos(*x));
        }
        // Angles the standard library takes, among ordinary ones, through the slice too.
        let odd = [0.5, f64::NAN, 1e6, -2e5, 0.25, f64::NEG_INFINITY, -1.0];
        let (mut s, mut c) = ([0.0; 7], [0.0; 7]);
        super::sin_cos_slice(&odd, &mut s, &mut c);
        for (i, x) in odd.iter().enumerate() {
            let (s0, c0) = sin_cos(*x);
            assert!(
                s[i].to_bits() == s0.to_bits() || (s[i].is_nan() && s0.is_nan()),
                "{x}"
            );
            assert!(
                c[i].to_bits() == c0.to_bits() || (c[i].is_nan() && c0.is_nan()),
                "{x}"
            );
        }
        for x in [0.0, -0.0, 1e-300, 3e4, -7e4, f64::NAN, f64::INFINITY, 1e6] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() < 1e-11 || (s.is_nan() && s0.is_nan()), "{x}");
            assert!((c - c0).abs() < 1e-11 || (c.is_nan() && c0.is_nan()), "{x}");
        }
    }
}
