//! The classical DMP's Gaussian kernels in the exponential phase s (Dahlin's layout): centres
//! evenly spaced in *time*, c_i = exp(−α_s t_i / τ0), widths equal to the gap to the next centre
//! (the last gap used twice), ψ_i(s) = exp(−(s − c_i)² / (2 σ_i²)).

/// Kernel centres and widths.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernels {
    /// Centres in phase units.
    pub centres: Vec<f64>,
    /// Widths σ_i in phase units.
    pub widths: Vec<f64>,
}

impl Kernels {
    /// `count` kernels (≥ 2) for phase decay `alpha_s` over the demonstration duration `tau0`.
    pub fn new(count: usize, alpha_s: f64) -> Self {
        // c_i = exp(−α_s t_i/τ0) with t_i = linspace(0, τ0, H): τ0 cancels.
        let centres: Vec<f64> = (0..count)
            .map(|i| (-alpha_s * i as f64 / (count - 1) as f64).exp())
            .collect();
        let mut widths: Vec<f64> = centres.windows(2).map(|w| w[0] - w[1]).collect();
        let last = widths.last().copied().unwrap_or(1.0);
        widths.push(last);
        Kernels { centres, widths }
    }

    /// Number of kernels.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// No kernels.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// ψ_i(s) written into `out` (len = kernels).
    pub fn activations(&self, s: f64, out: &mut [f64]) {
        for ((o, c), w) in out.iter_mut().zip(&self.centres).zip(&self.widths) {
            let d = s - c;
            *o = (-d * d / (2.0 * w * w)).exp();
        }
    }

    /// The kernels whose activation at `s` exceeds e^−40 ≈ 4e−18 (everything else is below the
    /// rounding of the weighted sum), as an index range. Rollouts only evaluate these, which
    /// makes a step cost ~20 exponentials instead of H.
    pub fn window(&self, s: f64) -> std::ops::Range<usize> {
        const CUTOFF: f64 = 40.0;
        let n = self.centres.len();
        // Centres decrease with the index: find the first centre below s.
        let split = self.centres.partition_point(|c| *c > s);
        let live = |i: usize| {
            let d = s - self.centres[i];
            d * d / (2.0 * self.widths[i] * self.widths[i]) < CUTOFF
        };
        let mut lo = split;
        while lo > 0 && live(lo - 1) {
            lo -= 1;
        }
        let mut hi = split;
        while hi < n && live(hi) {
            hi += 1;
        }
        lo..hi
    }
}
