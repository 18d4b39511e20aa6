//! tau-DMP: slow the whole classical DMP down uniformly (τ = k·τ0) until the executed trajectory
//! respects every limit. With constant τ the path is fixed and ẏ ∝ 1/k, ÿ ∝ 1/k², jerk ∝ 1/k³,
//! so the k = 1 rollout gives a closed-form starting factor (`docs/dmps.md`, "tau-DMP"); Euler
//! discretisation and the FR3's position-dependent curves make it approximate, so each candidate
//! is verified and k raised until it passes. Position limits cannot be fixed by slowing down.

use bilbo_config::TauConfig;
use bilbo_trajectory::{JointTrajectory, Joints, Quantity, RestTolerance, Verification};

use crate::arms::{ArmSlot, verify_arms};

use crate::classical::{ClassicalDmp, StopRule, rollout_constant_tau};
use crate::error::DmpError;

/// tau-DMP for a DMP of any number of DoFs driving one or more arms (`arms`: each arm's envelope
/// and the DoFs that are its joints): one shared τ, so both arms of a bimanual primitive stay
/// synchronised; every arm's trajectory must pass its own envelope.
pub fn plan_tau_arms<const N: usize>(
    dmp: &ClassicalDmp<N>,
    arms: &[ArmSlot<'_>],
    rest: RestTolerance,
    cfg: &TauConfig,
    settle: StopRule,
    max_duration: f64,
) -> Result<TauPlanArms, DmpError> {
    let check = |rollout: &crate::classical::Rollout<N>| verify_arms(arms, rollout, rest);
    let nominal = rollout_constant_tau(dmp, dmp.tau0, settle, max_duration)?;
    let first = check(&nominal);
    if let Some(v) = first
        .iter()
        .filter_map(|(_, v)| v.first_violation.as_ref())
        .find(|v| v.quantity == Quantity::Position)
    {
        return Err(DmpError::Unreachable {
            method: "tau-DMP",
            reason: "the DMP's path leaves the position limits; slowing down cannot fix that"
                .into(),
            violation: v.clone(),
        });
    }
    let peak = |f: fn(&bilbo_trajectory::Peaks) -> &Joints| {
        first
            .iter()
            .flat_map(|(_, v)| f(&v.peaks).iter().copied())
            .fold(0.0, f64::max)
    };
    let initial_factor = 1f64
        .max(peak(|p| &p.velocity))
        .max(peak(|p| &p.acceleration).sqrt())
        .max(peak(|p| &p.jerk).cbrt());
    let mut factor = initial_factor;
    let mut attempts = 0;
    let mut last = first.iter().find_map(|(_, v)| v.first_violation.clone());
    while factor <= cfg.max_factor {
        attempts += 1;
        let rollout = rollout_constant_tau(dmp, factor * dmp.tau0, settle, max_duration * factor)?;
        let results = check(&rollout);
        match results.iter().find_map(|(_, v)| v.first_violation.clone()) {
            None => {
                let (trajectories, verifications) = results.into_iter().unzip();
                return Ok(TauPlanArms {
                    trajectories,
                    verifications,
                    phases: rollout.samples.iter().map(|s| s.s).collect(),
                    factor,
                    initial_factor,
                    attempts,
                });
            }
            Some(v) => last = Some(v),
        }
        factor *= 1.0 + cfg.step;
    }
    Err(DmpError::Unreachable {
        method: "tau-DMP",
        reason: format!(
            "no slow-down factor up to {} gives an executable trajectory",
            cfg.max_factor
        ),
        violation: last.unwrap_or_else(crate::arms::no_violation),
    })
}

/// A verified tau-DMP plan for several arms.
#[derive(Debug, Clone)]
pub struct TauPlanArms {
    /// One trajectory per arm, in the order of the slots.
    pub trajectories: Vec<JointTrajectory>,
    /// Their verifications against each arm's envelope.
    pub verifications: Vec<Verification>,
    /// The DMP phase at each sample.
    pub phases: Vec<f64>,
    /// The slow-down factor that passed.
    pub factor: f64,
    /// The closed-form starting factor.
    pub initial_factor: f64,
    /// Verified candidates.
    pub attempts: usize,
}
