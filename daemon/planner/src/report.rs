//! `plan.json`: what a plan is, how it was made and how close it comes to the limits.

use bilbo_trajectory::{Joints, Verification};
use serde::Serialize;

/// Peak |value| / limit per joint, as the robot's controller would see them.
#[derive(Debug, Clone, Serialize)]
pub struct PeakRatios {
    /// Limits the ratios are against.
    pub limits: String,
    /// Velocity (backward differences; FR3 curve where it applies).
    pub velocity: Joints,
    /// Acceleration.
    pub acceleration: Joints,
    /// Jerk.
    pub jerk: Joints,
    /// Position, as the fraction of the half-range away from the centre.
    pub position: Joints,
    /// Whether the trajectory passes against these limits.
    pub passed: bool,
    /// The first violation, as a sentence.
    pub first_violation: Option<String>,
}

impl From<&Verification> for PeakRatios {
    fn from(v: &Verification) -> Self {
        PeakRatios {
            limits: v.limits.clone(),
            velocity: v.peaks.velocity,
            acceleration: v.peaks.acceleration,
            jerk: v.peaks.jerk,
            position: v.peaks.position,
            passed: v.passed(),
            first_violation: v.first_violation.as_ref().map(|f| f.to_string()),
        }
    }
}

/// Wall-clock timings of the planning steps (ms).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timings {
    /// Fitting the primitive.
    pub fit_ms: f64,
    /// Generating the constrained trajectory (solves, rollouts, searches).
    pub solve_ms: f64,
    /// Final verification.
    pub verify_ms: f64,
    /// Everything.
    pub total_ms: f64,
}

/// The machine-readable summary of one arm's plan.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    /// Method name (`none`, `tau`, `tc`, `opt`).
    pub method: String,
    /// Duration of the trajectory (s).
    pub duration_s: f64,
    /// Duration of the demonstration (s).
    pub demo_duration_s: f64,
    /// (duration − demo duration) / demo duration · 100.
    pub slowdown_percent: f64,
    /// 1 kHz samples.
    pub samples: usize,
    /// Solver status (Opt-DMP: the worst joint's; others: `n/a`).
    pub solver_status: String,
    /// Against the planner envelope.
    pub envelope: PeakRatios,
    /// Against each arm's own limits.
    pub robots: Vec<PeakRatios>,
    /// Max |y − y_unconstrained| per joint at equal phase (rad).
    pub max_deviation_from_unconstrained: Joints,
    /// RMSE of the method's *unconstrained* reproduction against the demonstration (rad), so the
    /// three methods' starting points can be compared.
    pub unconstrained_rmse_vs_demo: Joints,
    /// Method-specific details (τ factor, γ_a, solver rounds ...).
    pub details: serde_json::Value,
    /// Non-fatal warnings.
    pub warnings: Vec<String>,
    /// Timings.
    pub timings: Timings,
}
