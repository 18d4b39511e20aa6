//! Rollouts of the classical DMP at the 1 ms control period, with the two stop rules in use:
//! Dahlin's (‖y − g‖ < tol, for comparison with the reference) and the executable one (every
//! joint within `settle_position` of the goal and slower than `settle_velocity`, so the
//! trajectory ends at rest as the robot requires).

use bilbo_config::JOINTS;
use bilbo_trajectory::{DT, JointTrajectory};

use super::dmp::{ClassicalDmp, DmpState};
use crate::error::DmpError;

/// When a rollout ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopRule {
    /// Dahlin's MATLAB simulation: at the first sample with ‖y − g‖₂ < `tolerance`.
    GoalDistance {
        /// Tolerance (rad).
        tolerance: f64,
    },
    /// At a fixed time (BILBO's tau-DMP truncates at k·τ_demo); not at rest in general.
    AtTime {
        /// Duration (s).
        seconds: f64,
    },
    /// At rest near the goal, after the phase has passed the demonstration's end:
    /// max |y − g| < `position` and max |ẏ| < `velocity`.
    Settled {
        /// Position tolerance (rad).
        position: f64,
        /// Velocity tolerance (rad/s).
        velocity: f64,
    },
}

/// One logged sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSample<const N: usize> {
    /// Phase.
    pub s: f64,
    /// τ in effect at this sample.
    pub tau: f64,
    /// τ̇ applied from this sample to the next (0 for constant τ).
    pub tau_dot: f64,
    /// Position.
    pub y: [f64; N],
    /// Velocity z/τ.
    pub yd: [f64; N],
    /// Model acceleration (h − τ̇ z)/τ².
    pub ydd: [f64; N],
}

/// A rollout: one sample per millisecond from t = 0.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rollout<const N: usize> {
    /// The samples.
    pub samples: Vec<RolloutSample<N>>,
}

impl<const N: usize> Rollout<N> {
    /// Duration of the rollout (s).
    pub fn duration(&self) -> f64 {
        self.samples.len().saturating_sub(1) as f64 * DT
    }
}

impl Rollout<JOINTS> {
    /// The executable trajectory (positions, with the model's velocities and accelerations).
    pub fn trajectory(&self) -> JointTrajectory {
        JointTrajectory {
            positions: self.samples.iter().map(|s| s.y).collect(),
            velocities: self.samples.iter().map(|s| s.yd).collect(),
            accelerations: self.samples.iter().map(|s| s.ydd).collect(),
        }
    }
}

/// Whether `state` meets `rule`.
pub(crate) fn stopped<const N: usize>(
    dmp: &ClassicalDmp<N>,
    state: &DmpState<N>,
    tau: f64,
    rule: StopRule,
    step: usize,
) -> bool {
    match rule {
        StopRule::AtTime { seconds } => step as f64 * DT >= seconds - 0.5 * DT,
        StopRule::GoalDistance { tolerance } => dmp.goal_error(&state.y).0 < tolerance,
        // Only once the phase has passed the demonstration's end: a motion that returns to its
        // start (g ≈ y0) is "settled" at t = 0 too.
        StopRule::Settled { position, velocity } => {
            state.s <= (-dmp.alpha_s).exp()
                && dmp.goal_error(&state.y).1 < position
                && state.z.iter().all(|z| (z / tau).abs() < velocity)
        }
    }
}

/// Rolls out with constant τ until `rule` holds or `max_duration` passes.
pub fn rollout_constant_tau<const N: usize>(
    dmp: &ClassicalDmp<N>,
    tau: f64,
    rule: StopRule,
    max_duration: f64,
) -> Result<Rollout<N>, DmpError> {
    let mut psi = vec![0.0; dmp.kernels.len()];
    let mut state = dmp.initial_state();
    let max_steps = (max_duration / DT).ceil() as usize;
    let mut out = Rollout {
        samples: Vec::with_capacity((tau / DT) as usize + 1),
    };
    for step in 0..=max_steps {
        let h = dmp.h(&state, &mut psi);
        let mut yd = [0.0; N];
        let mut ydd = [0.0; N];
        for j in 0..N {
            yd[j] = state.z[j] / tau;
            ydd[j] = h[j] / (tau * tau);
        }
        out.samples.push(RolloutSample {
            s: state.s,
            tau,
            tau_dot: 0.0,
            y: state.y,
            yd,
            ydd,
        });
        if stopped(dmp, &state, tau, rule, step) {
            return Ok(out);
        }
        state = dmp.step(&state, &h, tau, DT);
    }
    Err(DmpError::NotSettled {
        max_duration,
        error: dmp.goal_error(&state.y).0,
    })
}
