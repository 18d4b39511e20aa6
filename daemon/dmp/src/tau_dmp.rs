//! tau-DMP: slow the whole classical DMP down uniformly (τ = k·τ0) until the executed trajectory
//! respects every limit. With constant τ the path is fixed and ẏ ∝ 1/k, ÿ ∝ 1/k², jerk ∝ 1/k³,
//! so the k = 1 rollout gives a closed-form starting factor (dmp.md §2); Euler discretisation and
//! the FR3's position-dependent curves make it approximate, so each candidate is verified and k
//! raised until it passes. Position limits cannot be fixed by slowing down.

use bilbo_config::{JOINTS, JointLimits, TauConfig};
use bilbo_trajectory::{JointTrajectory, Quantity, RestTolerance, Verification, verify};

use crate::classical::{ClassicalDmp, StopRule, rollout_constant_tau};
use crate::error::DmpError;

/// A verified tau-DMP trajectory.
#[derive(Debug, Clone)]
pub struct TauPlan {
    /// The executable trajectory.
    pub trajectory: JointTrajectory,
    /// The DMP phase at each sample (to compare paths at equal phase).
    pub phases: Vec<f64>,
    /// The slow-down factor k = τ/τ0 that passed.
    pub factor: f64,
    /// The closed-form starting factor.
    pub initial_factor: f64,
    /// Verified candidates.
    pub attempts: usize,
    /// Verification against the envelope.
    pub verification: Verification,
}

/// Plans tau-DMP against `envelope`.
pub fn plan_tau(
    dmp: &ClassicalDmp<JOINTS>,
    envelope: &JointLimits,
    rest: RestTolerance,
    cfg: &TauConfig,
    settle: StopRule,
    max_duration: f64,
) -> Result<TauPlan, DmpError> {
    let nominal = rollout_constant_tau(dmp, dmp.tau0, settle, max_duration)?.trajectory();
    let v1 = verify(&nominal.positions, envelope, rest, None);
    if let Some(v) = v1
        .first_violation
        .as_ref()
        .filter(|v| v.quantity == Quantity::Position)
    {
        return Err(DmpError::Unreachable {
            method: "tau-DMP",
            reason: "the DMP's path leaves the position limits; slowing down cannot fix that"
                .into(),
            violation: v.clone(),
        });
    }
    let mut max_v: f64 = 0.0;
    let mut max_a: f64 = 0.0;
    let mut max_j: f64 = 0.0;
    for j in 0..JOINTS {
        max_v = max_v.max(v1.peaks.velocity[j]);
        max_a = max_a.max(v1.peaks.acceleration[j]);
        max_j = max_j.max(v1.peaks.jerk[j]);
    }
    let initial_factor = 1f64.max(max_v).max(max_a.sqrt()).max(max_j.cbrt());
    let mut factor = initial_factor;
    let mut attempts = 0;
    let mut last = v1.first_violation.clone();
    while factor <= cfg.max_factor {
        attempts += 1;
        let rollout = rollout_constant_tau(dmp, factor * dmp.tau0, settle, max_duration * factor)?;
        let trajectory = rollout.trajectory();
        let verification = verify(&trajectory.positions, envelope, rest, None);
        match &verification.first_violation {
            None => {
                return Ok(TauPlan {
                    trajectory,
                    phases: rollout.samples.iter().map(|s| s.s).collect(),
                    factor,
                    initial_factor,
                    attempts,
                    verification,
                });
            }
            Some(v) => last = Some(v.clone()),
        }
        factor *= 1.0 + cfg.step;
    }
    Err(DmpError::Unreachable {
        method: "tau-DMP",
        reason: format!(
            "no slow-down factor up to {} gives an executable trajectory",
            cfg.max_factor
        ),
        violation: last.unwrap_or(bilbo_trajectory::Violation {
            joint: 0,
            sample: 0,
            quantity: Quantity::NotFinite,
            value: f64::NAN,
            limit: f64::NAN,
        }),
    })
}
