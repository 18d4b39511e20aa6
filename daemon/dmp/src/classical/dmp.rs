//! The classical discrete DMP (Ijspeert et al. 2013) in Dahlin's K/D form, one shared phase:
//!
//! τż = K(g − y) − D z + f(s),  τẏ = z,  τṡ = −α_s s,
//! f(s) = (Σψ_i w_i / Σψ_i) · s · A,
//!
//! where A is the forcing scale of the joint: g − y0 (Ijspeert), the demonstration's range
//! (amplitude scaling), or 1. Fitted by per-kernel locally weighted regression; integrated with
//! explicit Euler at the control period, exactly as the reference implementations do, so that
//! its output can be compared with Dahlin's to 1e-10.

use bilbo_config::{ClassicalConfig, ForcingScaling};

use super::kernels::Kernels;
use crate::error::DmpError;

/// Floor of Σψ in the forcing term (as the reference).
const ACTIVATION_FLOOR: f64 = 1e-8;
/// A weight whose regression denominator is below this is 0 (as the reference's Python).
const WEIGHT_DENOMINATOR_FLOOR: f64 = 1e-6;

/// A fitted DMP with `N` degrees of freedom sharing one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassicalDmp<const N: usize> {
    /// Spring constant K.
    pub stiffness: f64,
    /// Damping D.
    pub damping: f64,
    /// Phase decay α_s.
    pub alpha_s: f64,
    /// The demonstration's duration (s), the nominal τ0.
    pub tau0: f64,
    /// Start.
    pub y0: [f64; N],
    /// Goal.
    pub goal: [f64; N],
    /// Forcing scale per joint (A above).
    pub scale: [f64; N],
    /// Kernels.
    pub kernels: Kernels,
    /// Weights, `weights[j][i]` for joint j, kernel i.
    pub weights: Vec<Vec<f64>>,
}

/// The integrated state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmpState<const N: usize> {
    /// Scaled velocity z = τẏ.
    pub z: [f64; N],
    /// Position.
    pub y: [f64; N],
    /// Phase.
    pub s: f64,
}

impl<const N: usize> ClassicalDmp<N> {
    /// Fits the DMP to `positions` sampled at `rate_hz` (forward-difference derivatives with a
    /// zero appended, as BILBO's `generateDemo` and Dahlin's code).
    pub fn fit(
        rate_hz: f64,
        positions: &[[f64; N]],
        cfg: &ClassicalConfig,
    ) -> Result<Self, DmpError> {
        let n = positions.len();
        if n < 3 {
            return Err(DmpError::Demo(format!(
                "{n} samples; at least 3 are needed"
            )));
        }
        if cfg.kernels < 2 {
            return Err(DmpError::Demo("at least 2 kernels are needed".into()));
        }
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(DmpError::Demo(format!("rate {rate_hz} Hz is not positive")));
        }
        let dt = 1.0 / rate_hz;
        let tau0 = (n - 1) as f64 * dt;
        let y0 = positions[0];
        let goal = positions[n - 1];
        let mut scale = [1.0; N];
        for j in 0..N {
            scale[j] = match cfg.scaling {
                ForcingScaling::GoalOffset => {
                    let offset = goal[j] - y0[j];
                    if offset.abs() < cfg.min_goal_offset {
                        return Err(DmpError::GoalTooClose {
                            joint: j + 1,
                            offset: offset.abs(),
                            min: cfg.min_goal_offset,
                        });
                    }
                    offset
                }
                ForcingScaling::Amplitude => {
                    let (lo, hi) = positions
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                            (lo.min(r[j]), hi.max(r[j]))
                        });
                    // A joint that does not move at all keeps a unit scale (its forcing term
                    // then only has to hold it still, which the spring already does).
                    if hi - lo > 1e-12 { hi - lo } else { 1.0 }
                }
                ForcingScaling::Unscaled => 1.0,
            };
        }
        let kernels = Kernels::new(cfg.kernels, cfg.alpha_s);
        let (k, d) = (cfg.stiffness, cfg.damping);

        // Forward differences with a zero appended.
        let mut vel = vec![[0.0; N]; n];
        let mut acc = vec![[0.0; N]; n];
        for i in 0..n - 1 {
            for j in 0..N {
                vel[i][j] = (positions[i + 1][j] - positions[i][j]) / dt;
            }
        }
        for i in 0..n - 1 {
            for j in 0..N {
                acc[i][j] = (vel[i + 1][j] - vel[i][j]) / dt;
            }
        }

        let h = kernels.len();
        let mut num = vec![vec![0.0; h]; N];
        let mut den = vec![vec![0.0; h]; N];
        let mut psi = vec![0.0; h];
        for i in 0..n {
            let t = i as f64 * dt;
            let s = (-cfg.alpha_s * t / tau0).exp();
            kernels.activations(s, &mut psi);
            for j in 0..N {
                let y = positions[i][j];
                let target = tau0 * tau0 * acc[i][j] - k * (goal[j] - y) + d * tau0 * vel[i][j];
                let xi = s * scale[j];
                for (b, p) in psi.iter().enumerate() {
                    num[j][b] += p * xi * target;
                    den[j][b] += p * xi * xi;
                }
            }
        }
        let weights = (0..N)
            .map(|j| {
                (0..h)
                    .map(|b| {
                        if den[j][b] < WEIGHT_DENOMINATOR_FLOOR {
                            0.0
                        } else {
                            num[j][b] / den[j][b]
                        }
                    })
                    .collect()
            })
            .collect();
        Ok(ClassicalDmp {
            stiffness: k,
            damping: d,
            alpha_s: cfg.alpha_s,
            tau0,
            y0,
            goal,
            scale,
            kernels,
            weights,
        })
    }

    /// The state at the start: at rest at y0, phase 1.
    pub fn initial_state(&self) -> DmpState<N> {
        DmpState {
            z: [0.0; N],
            y: self.y0,
            s: 1.0,
        }
    }

    /// h(X) = K(g − y) − D z + f(s) per joint; `psi` is scratch of `kernels.len()`.
    pub fn h(&self, state: &DmpState<N>, psi: &mut [f64]) -> [f64; N] {
        let window = self.kernels.window(state.s);
        let psi = &mut psi[window.clone()];
        for (p, i) in psi.iter_mut().zip(window.clone()) {
            let d = state.s - self.kernels.centres[i];
            let w = self.kernels.widths[i];
            *p = (-d * d / (2.0 * w * w)).exp();
        }
        let sum: f64 = psi.iter().sum::<f64>().max(ACTIVATION_FLOOR);
        let mut out = [0.0; N];
        for (j, o) in out.iter_mut().enumerate() {
            let weights = &self.weights[j][window.clone()];
            let weighted: f64 = psi.iter().zip(weights).map(|(p, w)| p * w).sum();
            let f = weighted / sum * state.s * self.scale[j];
            *o = self.stiffness * (self.goal[j] - state.y[j]) - self.damping * state.z[j] + f;
        }
        out
    }

    /// One explicit Euler step of length `dt` at time constant `tau`, given h of `state`.
    pub fn step(&self, state: &DmpState<N>, h: &[f64; N], tau: f64, dt: f64) -> DmpState<N> {
        let mut next = *state;
        for j in 0..N {
            next.z[j] += h[j] / tau * dt;
            next.y[j] += state.z[j] / tau * dt;
        }
        next.s += -self.alpha_s * state.s / tau * dt;
        next
    }

    /// Distance to the goal (Euclidean over joints, Dahlin's stop rule) and the largest joint
    /// error.
    pub fn goal_error(&self, y: &[f64; N]) -> (f64, f64) {
        let mut sq = 0.0;
        let mut max: f64 = 0.0;
        for j in 0..N {
            let e = y[j] - self.goal[j];
            sq += e * e;
            max = max.max(e.abs());
        }
        (sq.sqrt(), max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classical::{StopRule, rollout_constant_tau};

    fn config(scaling: ForcingScaling) -> ClassicalConfig {
        let mut c = bilbo_config::defaults().unwrap().planner.classical;
        c.scaling = scaling;
        c
    }

    /// A joint that swings 0.8 rad out and comes back (g = y0), like BILBO's joints 2 and 6.
    fn out_and_back() -> Vec<[f64; 1]> {
        (0..=240)
            .map(|k| {
                let u = k as f64 / 240.0;
                [0.3 + 0.8 * (std::f64::consts::PI * u).sin().powi(4)]
            })
            .collect()
    }

    #[test]
    fn goal_offset_scaling_rejects_g_equal_y0_instead_of_zeroing_the_joint() {
        let err =
            ClassicalDmp::<1>::fit(120.0, &out_and_back(), &config(ForcingScaling::GoalOffset))
                .unwrap_err();
        assert!(
            matches!(err, DmpError::GoalTooClose { joint: 1, .. }),
            "{err}"
        );
    }

    #[test]
    fn amplitude_scaling_keeps_the_shape_of_an_out_and_back_joint() {
        let demo = out_and_back();
        let dmp = ClassicalDmp::<1>::fit(120.0, &demo, &config(ForcingScaling::Amplitude)).unwrap();
        let r =
            rollout_constant_tau(&dmp, dmp.tau0, StopRule::AtTime { seconds: 2.0 }, 10.0).unwrap();
        let peak = r.samples.iter().map(|s| s.y[0]).fold(f64::MIN, f64::max);
        // The demonstration peaks at 1.1 rad; a zeroed forcing term would stay at 0.3.
        assert!((peak - 1.1).abs() < 0.05, "peak {peak}");
    }
}
