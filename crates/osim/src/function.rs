//! OpenSim's scalar functions of one coordinate, with their first and second derivatives.
//!
//! `Constant`, `LinearFunction` (`coefficients a b`: `a x + b`), `PolynomialFunction`
//! (`coefficients` highest power first), `PiecewiseLinearFunction`, `SimmSpline` and
//! `NaturalCubicSpline` (cubic splines with the end conditions of Forsythe, Malcolm and Moler's
//! `spline`: the third derivative at each end equals that of the cubic through the four end
//! points; linear for two points, the quadratic's end conditions for three) and
//! `MultiplierFunction` (`scale x f`). Spline abscissae must be strictly increasing; outside
//! them a spline continues its end cubic, as OpenSim's do.

use crate::error::{OsimError, Result};

/// Largest number of knots a function may carry (bounds what a hostile document costs).
pub const MAX_KNOTS: usize = 10_000;

/// A function of one coordinate.
#[derive(Debug, Clone, PartialEq)]
pub enum Function {
    /// `c`.
    Constant(f64),
    /// `slope x + intercept`.
    Linear {
        /// Slope.
        slope: f64,
        /// Intercept.
        intercept: f64,
    },
    /// `sum c_k x^(n-1-k)` (coefficients from the highest power down).
    Polynomial(Vec<f64>),
    /// Straight lines between knots, constant slope beyond the ends.
    PiecewiseLinear {
        /// Knot abscissae, strictly increasing.
        x: Vec<f64>,
        /// Knot values.
        y: Vec<f64>,
    },
    /// Cubic spline through the knots: `y_i + b_i d + c_i d^2 + e_i d^3` on `[x_i, x_i+1)`.
    Cubic {
        /// Knot abscissae, strictly increasing.
        x: Vec<f64>,
        /// Knot values.
        y: Vec<f64>,
        /// First-order coefficients per knot.
        b: Vec<f64>,
        /// Second-order coefficients per knot.
        c: Vec<f64>,
        /// Third-order coefficients per knot.
        d: Vec<f64>,
    },
    /// `scale * f(x)`.
    Multiplier {
        /// The scaled function.
        function: Box<Function>,
        /// The factor.
        scale: f64,
    },
}

impl Function {
    /// Value at `x`.
    pub fn value(&self, x: f64) -> f64 {
        self.value_and_slope(x).0
    }

    /// `(f(x), f'(x))`.
    pub fn value_and_slope(&self, x: f64) -> (f64, f64) {
        match self {
            Function::Constant(c) => (*c, 0.0),
            Function::Linear { slope, intercept } => (slope * x + intercept, *slope),
            Function::Polynomial(c) => {
                let (mut v, mut dv) = (0.0, 0.0);
                for &ck in c {
                    dv = dv * x + v;
                    v = v * x + ck;
                }
                (v, dv)
            }
            Function::PiecewiseLinear { x: xs, y } => {
                let n = xs.len();
                if n == 1 {
                    return (y[0], 0.0);
                }
                let i = segment(xs, x).min(n - 2);
                let slope = (y[i + 1] - y[i]) / (xs[i + 1] - xs[i]);
                (y[i] + slope * (x - xs[i]), slope)
            }
            Function::Cubic { x: xs, y, b, c, d } => {
                let i = segment(xs, x);
                let t = x - xs[i];
                (
                    y[i] + t * (b[i] + t * (c[i] + t * d[i])),
                    b[i] + t * (2.0 * c[i] + 3.0 * t * d[i]),
                )
            }
            Function::Multiplier { function, scale } => {
                let (v, dv) = function.value_and_slope(x);
                (scale * v, scale * dv)
            }
        }
    }

    /// `(f(x), f'(x), f''(x))`.
    pub fn value_slope_curvature(&self, x: f64) -> (f64, f64, f64) {
        match self {
            Function::Constant(c) => (*c, 0.0, 0.0),
            Function::Linear { slope, intercept } => (slope * x + intercept, *slope, 0.0),
            Function::Polynomial(c) => {
                let (mut v, mut dv, mut ddv) = (0.0, 0.0, 0.0);
                for &ck in c {
                    ddv = ddv * x + 2.0 * dv;
                    dv = dv * x + v;
                    v = v * x + ck;
                }
                (v, dv, ddv)
            }
            Function::PiecewiseLinear { .. } => {
                let (v, dv) = self.value_and_slope(x);
                (v, dv, 0.0)
            }
            Function::Cubic { x: xs, y, b, c, d } => {
                let i = segment(xs, x);
                let t = x - xs[i];
                (
                    y[i] + t * (b[i] + t * (c[i] + t * d[i])),
                    b[i] + t * (2.0 * c[i] + 3.0 * t * d[i]),
                    2.0 * c[i] + 6.0 * t * d[i],
                )
            }
            Function::Multiplier { function, scale } => {
                let (v, dv, ddv) = function.value_slope_curvature(x);
                (scale * v, scale * dv, scale * ddv)
            }
        }
    }

    /// Whether the function is `x` itself (`LinearFunction` of slope 1 and intercept 0).
    pub fn is_identity(&self) -> bool {
        matches!(self, Function::Linear { slope, intercept } if *slope == 1.0 && *intercept == 0.0)
    }

    /// Whether the function is the same value everywhere.
    pub fn is_constant(&self) -> bool {
        match self {
            Function::Constant(_) => true,
            Function::Linear { slope, .. } => *slope == 0.0,
            Function::Multiplier { function, scale } => *scale == 0.0 || function.is_constant(),
            _ => false,
        }
    }

    /// A cubic spline through `(x, y)` with Forsythe-Malcolm-Moler end conditions.
    ///
    /// Errors: fewer than two knots, more than [`MAX_KNOTS`], unequal lengths, non-finite
    /// values or abscissae not strictly increasing.
    pub fn cubic_spline(x: Vec<f64>, y: Vec<f64>) -> Result<Function> {
        check_knots(&x, &y)?;
        let n = x.len();
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        if n == 2 {
            b[0] = (y[1] - y[0]) / (x[1] - x[0]);
            b[1] = b[0];
            return Ok(Function::Cubic { x, y, b, c, d });
        }
        // Tridiagonal system for the second-derivative-like unknowns (FMM's formulation):
        // d = sub/super diagonal, b = diagonal, c = right-hand side, in place.
        let nm1 = n - 1;
        d[0] = x[1] - x[0];
        c[1] = (y[1] - y[0]) / d[0];
        for i in 1..nm1 {
            d[i] = x[i + 1] - x[i];
            b[i] = 2.0 * (d[i - 1] + d[i]);
            c[i + 1] = (y[i + 1] - y[i]) / d[i];
            c[i] = c[i + 1] - c[i];
        }
        b[0] = -d[0];
        b[nm1] = -d[n - 2];
        c[0] = 0.0;
        c[nm1] = 0.0;
        if n > 3 {
            // Third derivatives at the ends from divided differences of the end four points.
            c[0] = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0]);
            c[nm1] = c[n - 2] / (x[nm1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4]);
            c[0] = c[0] * d[0] * d[0] / (x[3] - x[0]);
            c[nm1] = -c[nm1] * d[n - 2] * d[n - 2] / (x[nm1] - x[n - 4]);
        }
        // Forward elimination.
        for i in 1..n {
            let t = d[i - 1] / b[i - 1];
            b[i] -= t * d[i - 1];
            c[i] -= t * c[i - 1];
        }
        // Back substitution.
        c[nm1] /= b[nm1];
        for i in (0..nm1).rev() {
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
        }
        // Polynomial coefficients.
        b[nm1] = (y[nm1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[nm1]);
        for i in 0..nm1 {
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i]);
            d[i] = (c[i + 1] - c[i]) / d[i];
            c[i] *= 3.0;
        }
        c[nm1] *= 3.0;
        d[nm1] = d[n - 2];
        Ok(Function::Cubic { x, y, b, c, d })
    }

    /// Straight lines between knots.
    pub fn piecewise_linear(x: Vec<f64>, y: Vec<f64>) -> Result<Function> {
        if x.len() == 1 && y.len() == 1 && x[0].is_finite() && y[0].is_finite() {
            return Ok(Function::PiecewiseLinear { x, y });
        }
        check_knots(&x, &y)?;
        Ok(Function::PiecewiseLinear { x, y })
    }
}

/// Index `i` of the interval `[x_i, x_i+1)` holding `t` (0 before the first knot, the last
/// knot's index at or after it, as the end cubic continues).
fn segment(x: &[f64], t: f64) -> usize {
    let n = x.len();
    if !(t > x[0]) {
        return 0;
    }
    if t >= x[n - 1] {
        return n - 1;
    }
    // Largest i with x[i] <= t.
    x.partition_point(|&xi| xi <= t).saturating_sub(1)
}

fn check_knots(x: &[f64], y: &[f64]) -> Result<()> {
    if x.len() != y.len() {
        return Err(OsimError::Invalid(format!(
            "a function has {} abscissae and {} values",
            x.len(),
            y.len()
        )));
    }
    if x.len() < 2 || x.len() > MAX_KNOTS {
        return Err(OsimError::Invalid(format!(
            "a function has {} knots (2 to {MAX_KNOTS} accepted)",
            x.len()
        )));
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(OsimError::Invalid("a function knot is not finite".into()));
    }
    if x.windows(2).any(|w| !(w[1] > w[0])) {
        return Err(OsimError::Invalid(
            "a function's abscissae are not strictly increasing".into(),
        ));
    }
    Ok(())
}
