//! The planning pipeline for one arm: joint-space demonstration → fitted primitive →
//! constrained trajectory → verification against the envelope and each arm's own limits.

use std::time::Instant;

use bilbo_config::{BilboConfig, JOINTS, JointLimits, Method};
use bilbo_dmp::classical::{ClassicalDmp, StopRule, rollout_constant_tau};
use bilbo_dmp::{OptDmp, plan_tau, plan_tc};
use bilbo_trajectory::{JointDemo, JointTrajectory, RestTolerance, Verification, verify};
use serde_json::json;

use crate::compare::{deviation_at_equal_phase, rmse_vs_demo};
use crate::error::PlanError;
use crate::report::{PeakRatios, PlanReport, Timings};

/// A planned trajectory and its report.
#[derive(Debug, Clone)]
pub struct ArmPlan {
    /// The trajectory (1 kHz).
    pub trajectory: JointTrajectory,
    /// The method's unconstrained reproduction of the demonstration (for comparison figures).
    pub unconstrained: JointTrajectory,
    /// What `plan.json` holds.
    pub report: PlanReport,
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// The verifier's rest band from the configuration.
pub fn rest_tolerance(config: &BilboConfig) -> RestTolerance {
    RestTolerance {
        velocity: config.limits.rest_velocity,
        acceleration: config.limits.rest_acceleration,
    }
}

/// Plans `demo` with `method` for the left arm of `config` (its planner envelope), and verifies
/// the result against the envelope and both arms' own limits. Every method but `none` must pass
/// the left arm's own limits, or the plan is an error.
pub fn plan_joint_demo(
    demo: &JointDemo,
    method: Method,
    config: &BilboConfig,
) -> Result<ArmPlan, PlanError> {
    let started = Instant::now();
    let envelope = config.planner_envelopes().0;
    let rest = rest_tolerance(config);
    let classical = &config.planner.classical;
    let settle = StopRule::Settled {
        position: classical.settle_position,
        velocity: classical.settle_velocity,
    };
    let mut timings = Timings::default();
    let mut warnings = Vec::new();

    let (trajectory, unconstrained, deviation, rmse, status, details) = match method {
        Method::None | Method::Opt => {
            let t = Instant::now();
            let dmp = OptDmp::fit(demo, &config.planner.opt)?;
            timings.fit_ms = ms(t);
            let unconstrained = dmp.unconstrained(dmp.demo_duration, None);
            let rmse = rmse_vs_demo(&unconstrained.positions, demo);
            if method == Method::None {
                (
                    unconstrained.clone(),
                    unconstrained,
                    [0.0; JOINTS],
                    rmse,
                    "n/a".to_string(),
                    json!({}),
                )
            } else {
                let t = Instant::now();
                let plan = dmp.plan(&envelope, &config.planner.opt, None, None)?;
                timings.solve_ms = ms(t);
                warnings.extend(plan.warnings.iter().cloned());
                let status = if plan.joints.iter().all(|j| j.status == "Solved") {
                    "Solved".to_string()
                } else {
                    "AlmostSolved".to_string()
                };
                let details = json!({
                    "tau_s": plan.tau,
                    "kernels": config.planner.opt.kernels,
                    "constraint_grid": config.planner.opt.constraint_grid,
                    "strategy": config.planner.opt.strategy,
                    "jerk": config.planner.opt.jerk,
                    "joints": plan.joints,
                });
                (
                    plan.trajectory,
                    unconstrained,
                    plan.max_deviation,
                    rmse,
                    status,
                    details,
                )
            }
        }
        Method::Tau | Method::Tc => {
            let t = Instant::now();
            let dmp = ClassicalDmp::<JOINTS>::fit(demo.rate_hz, &demo.positions, classical)?;
            let nominal = rollout_constant_tau(&dmp, dmp.tau0, settle, classical.max_duration)?;
            timings.fit_ms = ms(t);
            let nominal_traj = nominal.trajectory();
            let nominal_phases: Vec<f64> = nominal.samples.iter().map(|s| s.s).collect();
            let rmse = rmse_vs_demo(&nominal_traj.positions, demo);
            let t = Instant::now();
            let (traj, phases, details) = if method == Method::Tau {
                let p = plan_tau(
                    &dmp,
                    &envelope,
                    rest,
                    &config.planner.tau,
                    settle,
                    classical.max_duration,
                )?;
                let d = json!({
                    "tau_factor": p.factor,
                    "initial_factor": p.initial_factor,
                    "attempts": p.attempts,
                    "kernels": classical.kernels,
                });
                (p.trajectory, p.phases, d)
            } else {
                let p = plan_tc(
                    &dmp,
                    &envelope,
                    rest,
                    &config.planner.tc,
                    settle,
                    classical.max_duration,
                )?;
                let d = json!({
                    "gamma_a": p.gamma_a,
                    "attempts": p.attempts,
                    "max_tau_s": p.max_tau,
                    "kernels": classical.kernels,
                });
                (p.trajectory, p.phases, d)
            };
            timings.solve_ms = ms(t);
            let deviation = deviation_at_equal_phase(
                &traj.positions,
                &phases,
                &nominal_traj.positions,
                &nominal_phases,
            );
            (
                traj,
                nominal_traj,
                deviation,
                rmse,
                "n/a".to_string(),
                details,
            )
        }
    };

    let t = Instant::now();
    let (left, right) = config.arm_limits();
    let env_v = verify(&trajectory.positions, &envelope, rest, None);
    let robot_v: Vec<(JointLimits, Verification)> = [left, right]
        .into_iter()
        .map(|l| {
            let v = verify(&trajectory.positions, &l, rest, None);
            (l, v)
        })
        .collect();
    timings.verify_ms = ms(t);

    if method != Method::None
        && let Some(v) = &robot_v[0].1.first_violation
    {
        return Err(PlanError::NotExecutable {
            method: method_name(method),
            arm: "left",
            robot: robot_v[0].0.name.clone(),
            violation: v.clone(),
        });
    }
    if method == Method::None && !robot_v[0].1.passed() {
        warnings.push(
            "the unconstrained reproduction is not executable (as expected): see `robots`".into(),
        );
    }
    timings.total_ms = ms(started);
    let duration = trajectory.duration();
    let report = PlanReport {
        method: method.name().to_string(),
        duration_s: duration,
        demo_duration_s: demo.duration(),
        slowdown_percent: (duration - demo.duration()) / demo.duration() * 100.0,
        samples: trajectory.len(),
        solver_status: status,
        envelope: PeakRatios::from(&env_v),
        robots: robot_v.iter().map(|(_, v)| PeakRatios::from(v)).collect(),
        max_deviation_from_unconstrained: deviation,
        unconstrained_rmse_vs_demo: rmse,
        details,
        warnings,
        timings,
    };
    Ok(ArmPlan {
        trajectory,
        unconstrained,
        report,
    })
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::None => "unconstrained",
        Method::Tau => "tau-DMP",
        Method::Tc => "TC-DMP",
        Method::Opt => "Opt-DMP",
    }
}
