//! Natural cubic spline through uniformly spaced samples: C² (continuous acceleration), passes
//! through every sample, zero second derivative at both ends. Used to resample positions and
//! quaternion components; a tridiagonal solve (Thomas algorithm), O(n).

/// The spline of `values` at knots 0, h, 2h, ...
#[derive(Debug, Clone)]
pub struct NaturalCubicSpline {
    h: f64,
    values: Vec<f64>,
    /// Second derivatives at the knots.
    second: Vec<f64>,
}

impl NaturalCubicSpline {
    /// `values.len() >= 2` and `h > 0` are the caller's to check.
    pub fn new(values: &[f64], h: f64) -> Self {
        let n = values.len();
        let mut second = vec![0.0; n];
        if n >= 3 {
            // Interior equations: m[i-1] + 4 m[i] + m[i+1] = 6 (y[i-1] - 2y[i] + y[i+1]) / h².
            let m = n - 2;
            let mut diag = vec![4.0; m];
            let mut rhs: Vec<f64> = (1..n - 1)
                .map(|i| 6.0 * (values[i - 1] - 2.0 * values[i] + values[i + 1]) / (h * h))
                .collect();
            for i in 1..m {
                let w = 1.0 / diag[i - 1];
                diag[i] -= w;
                rhs[i] -= w * rhs[i - 1];
            }
            second[m] = rhs[m - 1] / diag[m - 1];
            for i in (0..m - 1).rev() {
                second[i + 1] = (rhs[i] - second[i + 2]) / diag[i];
            }
        }
        NaturalCubicSpline {
            h,
            values: values.to_vec(),
            second,
        }
    }

    /// The value at `t` (clamped to the knot range).
    pub fn eval(&self, t: f64) -> f64 {
        let n = self.values.len();
        let last = (n - 1) as f64 * self.h;
        let t = t.clamp(0.0, last);
        let i = ((t / self.h).floor() as usize).min(n - 2);
        let a = (i + 1) as f64 * self.h - t;
        let b = t - i as f64 * self.h;
        let h = self.h;
        let (y0, y1, m0, m1) = (
            self.values[i],
            self.values[i + 1],
            self.second[i],
            self.second[i + 1],
        );
        (m0 * a * a * a + m1 * b * b * b) / (6.0 * h)
            + (y0 / h - m0 * h / 6.0) * a
            + (y1 / h - m1 * h / 6.0) * b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_the_samples_and_reproduces_a_line() {
        let line: Vec<f64> = (0..10).map(|i| 0.5 + 2.0 * i as f64 * 0.1).collect();
        let s = NaturalCubicSpline::new(&line, 0.1);
        for k in 0..=90 {
            let t = k as f64 * 0.01;
            assert!((s.eval(t) - (0.5 + 2.0 * t)).abs() < 1e-12);
        }
        let wavy: Vec<f64> = (0..20).map(|i| (i as f64 * 0.7).sin()).collect();
        let s = NaturalCubicSpline::new(&wavy, 0.25);
        for (i, v) in wavy.iter().enumerate() {
            assert!((s.eval(i as f64 * 0.25) - v).abs() < 1e-12);
        }
    }

    #[test]
    fn interpolates_a_smooth_function_closely() {
        let h = 1.0 / 120.0;
        let f = |t: f64| (2.0 * t).sin();
        let samples: Vec<f64> = (0..=120).map(|i| f(i as f64 * h)).collect();
        let s = NaturalCubicSpline::new(&samples, h);
        // Away from the natural ends, the error is O(h⁴).
        for k in 100..900 {
            let t = k as f64 * 1e-3;
            assert!((s.eval(t) - f(t)).abs() < 1e-8, "{t}");
        }
    }
}
