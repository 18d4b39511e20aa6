//! The GMP basis of the reversible DMP (Sidiropoulos & Doulgeri 2021) that Opt-DMP optimises:
//! a linear phase x ∈ [0, 1], N Gaussians ψ_i(x) = exp(−h (x − c_i)²) with c_i evenly spaced and
//! h = 1/(s_σ Δc)², normalised to φ = ψ/Σψ. The trajectory is y(x) = φ(x)ᵀw itself, so position
//! and its derivatives are linear in the weights: what makes the constrained problem a QP.
//!
//! Derivatives are with respect to the phase; divide by τ^k for time derivatives.

use nalgebra::{DMatrix, DVector};

/// A normalised Gaussian basis on [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct GmpBasis {
    /// Centres c_i.
    pub centres: Vec<f64>,
    /// Inverse width h.
    pub h: f64,
}

/// φ and its first three phase derivatives at one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct BasisRow {
    /// φ(x).
    pub phi: Vec<f64>,
    /// φ'(x).
    pub d1: Vec<f64>,
    /// φ''(x).
    pub d2: Vec<f64>,
    /// φ'''(x).
    pub d3: Vec<f64>,
}

impl GmpBasis {
    /// `n` kernels (≥ 2) with width factor `width` (s_σ).
    pub fn new(n: usize, width: f64) -> Self {
        let dc = 1.0 / (n - 1) as f64;
        let centres = (0..n).map(|i| i as f64 * dc).collect();
        GmpBasis {
            centres,
            h: 1.0 / (width * dc).powi(2),
        }
    }

    /// Number of kernels.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// No kernels.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// φ(x) alone.
    pub fn phi(&self, x: f64) -> Vec<f64> {
        let psi: Vec<f64> = self
            .centres
            .iter()
            .map(|c| (-self.h * (x - c) * (x - c)).exp())
            .collect();
        let s: f64 = psi.iter().sum();
        psi.into_iter().map(|p| p / s).collect()
    }

    /// φ and its derivatives at x (Leibniz on ψ = φ S).
    pub fn row(&self, x: f64) -> BasisRow {
        let n = self.len();
        let h = self.h;
        let mut psi = vec![0.0; n];
        let mut p1 = vec![0.0; n];
        let mut p2 = vec![0.0; n];
        let mut p3 = vec![0.0; n];
        for i in 0..n {
            let a = x - self.centres[i];
            let e = (-h * a * a).exp();
            psi[i] = e;
            p1[i] = -2.0 * h * a * e;
            p2[i] = (4.0 * h * h * a * a - 2.0 * h) * e;
            p3[i] = (-8.0 * h * h * h * a * a * a + 12.0 * h * h * a) * e;
        }
        let s: f64 = psi.iter().sum();
        let s1: f64 = p1.iter().sum();
        let s2: f64 = p2.iter().sum();
        let s3: f64 = p3.iter().sum();
        let mut phi = vec![0.0; n];
        let mut d1 = vec![0.0; n];
        let mut d2 = vec![0.0; n];
        let mut d3 = vec![0.0; n];
        for i in 0..n {
            phi[i] = psi[i] / s;
            d1[i] = (p1[i] - phi[i] * s1) / s;
            d2[i] = (p2[i] - 2.0 * d1[i] * s1 - phi[i] * s2) / s;
            d3[i] = (p3[i] - 3.0 * d2[i] * s1 - 3.0 * d1[i] * s2 - phi[i] * s3) / s;
        }
        BasisRow { phi, d1, d2, d3 }
    }

    /// The matrix of φ(x_k)ᵀ rows.
    pub fn matrix(&self, xs: &[f64]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(xs.len(), self.len());
        for (k, &x) in xs.iter().enumerate() {
            for (i, v) in self.phi(x).into_iter().enumerate() {
                m[(k, i)] = v;
            }
        }
        m
    }

    /// Least-squares weights for samples `ys` at phases `xs`, by Householder QR with no rank
    /// truncation (`docs/dmps.md`: the 80-kernel basis has a condition number of about 1e16, and
    /// a truncating solve leaves mrad errors at the endpoints).
    pub fn fit(&self, xs: &[f64], ys: &[DVector<f64>]) -> Option<Vec<DVector<f64>>> {
        let a = self.matrix(xs);
        let qr = a.qr();
        let q = qr.q();
        let r = qr.r();
        ys.iter()
            .map(|y| {
                let qty = q.transpose() * y;
                r.solve_upper_triangular(&qty)
            })
            .collect()
    }
}

/// `m` evenly spaced phases on [0, 1].
pub fn linspace(m: usize) -> Vec<f64> {
    if m == 1 {
        return vec![0.0];
    }
    (0..m).map(|k| k as f64 / (m - 1) as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_a_partition_of_unity_and_derivatives_match_finite_differences() {
        let b = GmpBasis::new(30, 1.5);
        for &x in &[0.0, 0.013, 0.37, 0.5, 0.91, 1.0] {
            let r = b.row(x);
            let sum: f64 = r.phi.iter().sum();
            assert!((sum - 1.0).abs() < 1e-13);
            assert!(r.d1.iter().sum::<f64>().abs() < 1e-9);
            let eps = 1e-5;
            let lo = b.row(x - eps);
            let hi = b.row(x + eps);
            for i in 0..b.len() {
                let fd1 = (hi.phi[i] - lo.phi[i]) / (2.0 * eps);
                let fd2 = (hi.d1[i] - lo.d1[i]) / (2.0 * eps);
                let fd3 = (hi.d2[i] - lo.d2[i]) / (2.0 * eps);
                assert!(
                    (fd1 - r.d1[i]).abs() < 1e-5 * (1.0 + r.d1[i].abs()),
                    "d1 {i} at {x}"
                );
                assert!(
                    (fd2 - r.d2[i]).abs() < 1e-4 * (1.0 + r.d2[i].abs()),
                    "d2 {i} at {x}"
                );
                assert!(
                    (fd3 - r.d3[i]).abs() < 1e-3 * (1.0 + r.d3[i].abs()),
                    "d3 {i} at {x}"
                );
            }
        }
    }

    #[test]
    fn least_squares_reproduces_a_smooth_curve() {
        let b = GmpBasis::new(40, 2.0);
        let xs = linspace(500);
        let y = DVector::from_iterator(500, xs.iter().map(|x| (3.0 * x).sin() + x * x));
        let w = b.fit(&xs, std::slice::from_ref(&y)).unwrap().remove(0);
        let fit = b.matrix(&xs) * w;
        let err = (fit - y).amax();
        assert!(err < 2e-4, "{err}");
    }
}
