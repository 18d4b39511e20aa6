//! The planning pipeline: joint-space demonstration(s) → fitted primitive → constrained
//! trajectory → verification against each arm's envelope and own limits. One arm, or both arms
//! of the bimanual primitive planned together so they share one timeline.

use std::time::Instant;

use bilbo_config::{BilboConfig, JOINTS, JointLimits, Method};
use bilbo_dmp::classical::{ClassicalDmp, StopRule, rollout_constant_tau};
use bilbo_dmp::{ArmSlot, OptDmp, plan_tau_arms, plan_tc_arms, plan_together};
use bilbo_trajectory::{JointDemo, JointTrajectory, Joints, RestTolerance, verify};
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
    /// What `plan.json` holds for this arm.
    pub report: PlanReport,
}

/// One arm to plan.
#[derive(Debug, Clone)]
pub struct ArmInput<'a> {
    /// "left" / "right" (for messages).
    pub name: &'static str,
    /// Its joint-space demonstration.
    pub demo: &'a JointDemo,
    /// The planner envelope it is planned against.
    pub envelope: JointLimits,
    /// The arm's own limits: the plan must pass them.
    pub robot: JointLimits,
    /// Further limits to report peaks against (e.g. the other arm's).
    pub also_report: Vec<JointLimits>,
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
    let (left, right) = config.arm_limits();
    let arm = ArmInput {
        name: "left",
        demo,
        envelope: config.planner_envelopes().0,
        robot: left,
        also_report: vec![right],
    };
    let mut plans = plan_arms(&[arm], method, config)?;
    Ok(plans.remove(0))
}

/// Plans both arms of the bimanual primitive (left, right), each against its own envelope and
/// limits, on one shared timeline: the classical methods run one 14-DoF DMP (one phase, one τ);
/// Opt-DMP solves each arm and re-solves the shorter one at the longer τ.
pub fn plan_bimanual(
    left: &JointDemo,
    right: &JointDemo,
    method: Method,
    config: &BilboConfig,
) -> Result<(ArmPlan, ArmPlan), PlanError> {
    let (left_limits, right_limits) = config.arm_limits();
    let (left_env, right_env) = config.planner_envelopes();
    let arms = [
        ArmInput {
            name: "left",
            demo: left,
            envelope: left_env,
            robot: left_limits,
            also_report: vec![],
        },
        ArmInput {
            name: "right",
            demo: right,
            envelope: right_env,
            robot: right_limits,
            also_report: vec![],
        },
    ];
    let mut plans = plan_arms(&arms, method, config)?;
    let r = plans.remove(1);
    let l = plans.remove(0);
    Ok((l, r))
}

/// What a method produced for one arm, before verification.
struct Generated {
    trajectory: JointTrajectory,
    unconstrained: JointTrajectory,
    deviation: Joints,
    rmse: Joints,
    status: String,
    details: serde_json::Value,
    warnings: Vec<String>,
}

/// Plans one or two arms together.
pub fn plan_arms(
    arms: &[ArmInput<'_>],
    method: Method,
    config: &BilboConfig,
) -> Result<Vec<ArmPlan>, PlanError> {
    let started = Instant::now();
    let rest = rest_tolerance(config);
    let mut timings = Timings::default();
    let generated = match method {
        Method::None | Method::Opt => generate_opt(arms, method, config, rest, &mut timings)?,
        Method::Tau | Method::Tc => match arms.len() {
            1 => generate_classical::<JOINTS>(arms, method, config, rest, &mut timings)?,
            2 => generate_classical::<{ 2 * JOINTS }>(arms, method, config, rest, &mut timings)?,
            n => {
                return Err(PlanError::Dmp(bilbo_dmp::DmpError::Demo(format!(
                    "{n} arms; the planner drives one or two"
                ))));
            }
        },
    };

    let t = Instant::now();
    let mut out = Vec::with_capacity(arms.len());
    for (arm, g) in arms.iter().zip(generated) {
        let env_v = verify(&g.trajectory.positions, &arm.envelope, rest, None);
        let own = verify(&g.trajectory.positions, &arm.robot, rest, None);
        let mut warnings = g.warnings;
        if method != Method::None
            && let Some(v) = &own.first_violation
        {
            return Err(PlanError::NotExecutable {
                method: method_name(method),
                arm: arm.name,
                robot: arm.robot.name.clone(),
                violation: v.clone(),
            });
        }
        if method == Method::None && !own.passed() {
            warnings.push(
                "the unconstrained reproduction is not executable (as expected): see `robots`"
                    .into(),
            );
        }
        let mut robots = vec![PeakRatios::from(&own)];
        for l in &arm.also_report {
            robots.push(PeakRatios::from(&verify(
                &g.trajectory.positions,
                l,
                rest,
                None,
            )));
        }
        let duration = g.trajectory.duration();
        let demo_duration = arm.demo.duration();
        out.push(ArmPlan {
            report: PlanReport {
                method: method.name().to_string(),
                duration_s: duration,
                demo_duration_s: demo_duration,
                slowdown_percent: (duration - demo_duration) / demo_duration * 100.0,
                samples: g.trajectory.len(),
                solver_status: g.status,
                envelope: PeakRatios::from(&env_v),
                robots,
                max_deviation_from_unconstrained: g.deviation,
                unconstrained_rmse_vs_demo: g.rmse,
                details: g.details,
                warnings,
                timings: Timings::default(),
            },
            trajectory: g.trajectory,
            unconstrained: g.unconstrained,
        });
    }
    timings.verify_ms = ms(t);
    timings.total_ms = ms(started);
    for p in &mut out {
        p.report.timings = timings.clone();
    }
    Ok(out)
}

fn generate_opt(
    arms: &[ArmInput<'_>],
    method: Method,
    config: &BilboConfig,
    rest: RestTolerance,
    timings: &mut Timings,
) -> Result<Vec<Generated>, PlanError> {
    let cfg = &config.planner.opt;
    let t = Instant::now();
    let mut notes: Vec<Vec<String>> = vec![Vec::new(); arms.len()];
    let dense: Vec<Option<JointDemo>> = arms
        .iter()
        .zip(&mut notes)
        .map(|(a, note)| densified_for_fit(a.demo, cfg.kernels, note))
        .collect::<Result<_, _>>()?;
    let dmps = arms
        .iter()
        .zip(&dense)
        .map(|(a, d)| OptDmp::fit(d.as_ref().unwrap_or(a.demo), cfg))
        .collect::<Result<Vec<_>, _>>()?;
    timings.fit_ms = ms(t);
    let unconstrained: Vec<JointTrajectory> = dmps
        .iter()
        .map(|d| d.unconstrained(d.demo_duration, None))
        .collect();
    let rmse: Vec<Joints> = unconstrained
        .iter()
        .zip(arms)
        .map(|(u, a)| rmse_vs_demo(&u.positions, a.demo))
        .collect();
    if method == Method::None {
        return Ok(unconstrained
            .into_iter()
            .zip(rmse)
            .map(|(u, r)| Generated {
                trajectory: u.clone(),
                unconstrained: u,
                deviation: [0.0; JOINTS],
                rmse: r,
                status: "n/a".into(),
                details: json!({}),
                warnings: vec![],
            })
            .collect());
    }
    let t = Instant::now();
    // One timeline: every joint of both arms solved together at one τ.
    let together: Vec<(&OptDmp, &JointLimits)> = dmps
        .iter()
        .zip(arms)
        .map(|(d, a)| (d, &a.envelope))
        .collect();
    let mut plans = plan_together(&together, rest, cfg, None, None)?;
    for (p, note) in plans.iter_mut().zip(&notes) {
        p.warnings.splice(0..0, note.iter().cloned());
    }
    timings.solve_ms = ms(t);
    Ok(plans
        .into_iter()
        .zip(unconstrained)
        .zip(rmse)
        .map(|((p, u), r)| {
            let status = if p.joints.iter().all(|j| j.status == "Solved") {
                "Solved"
            } else {
                "AlmostSolved"
            };
            Generated {
                details: json!({
                    "tau_s": p.tau,
                    "kernels": cfg.kernels,
                    "constraint_grid": cfg.constraint_grid,
                    "strategy": cfg.strategy,
                    "jerk": cfg.jerk,
                    "joints": p.joints,
                }),
                trajectory: p.trajectory,
                unconstrained: u,
                deviation: p.max_deviation,
                rmse: r,
                status: status.into(),
                warnings: p.warnings,
            }
        })
        .collect())
}

/// A demonstration with too few samples for the basis (a short move recorded at 60 Hz has
/// fewer samples than Opt-DMP has weights) is interpolated by a natural cubic spline at an
/// integer multiple of its rate, so the last sample stays the goal; `None` when it has enough.
fn densified_for_fit(
    demo: &JointDemo,
    kernels: usize,
    notes: &mut Vec<String>,
) -> Result<Option<JointDemo>, PlanError> {
    let n = demo.positions.len();
    let wanted = 4 * kernels;
    if n >= wanted {
        return Ok(None);
    }
    let factor = wanted.div_ceil(n.saturating_sub(1).max(1));
    let rate = demo.rate_hz * factor as f64;
    let columns = (0..JOINTS)
        .map(|j| {
            let values: Vec<f64> = demo.positions.iter().map(|q| q[j]).collect();
            bilbo_demonstration::resample_scalar(&values, demo.rate_hz, rate)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let len = columns[0].len();
    let rows: Vec<Joints> = (0..len)
        .map(|k| std::array::from_fn(|j| columns[j][k]))
        .collect();
    notes.push(format!(
        "the demonstration has {n} samples for {kernels} Opt-DMP weights: fitted to a cubic-spline interpolation of it at {rate} Hz ({len} samples)"
    ));
    JointDemo::new(rate, rows)
        .map(Some)
        .map_err(|reason| PlanError::Dmp(bilbo_dmp::DmpError::Demo(reason)))
}

fn generate_classical<const N: usize>(
    arms: &[ArmInput<'_>],
    method: Method,
    config: &BilboConfig,
    rest: RestTolerance,
    timings: &mut Timings,
) -> Result<Vec<Generated>, PlanError> {
    let classical = &config.planner.classical;
    let settle = StopRule::Settled {
        position: classical.settle_position,
        velocity: classical.settle_velocity,
    };
    let first = arms[0].demo;
    if arms
        .iter()
        .any(|a| a.demo.positions.len() != first.positions.len() || a.demo.rate_hz != first.rate_hz)
    {
        return Err(PlanError::Dmp(bilbo_dmp::DmpError::Demo(
            "the arms' demonstrations differ in length or rate; one DMP cannot drive them".into(),
        )));
    }
    let rows: Vec<[f64; N]> = (0..first.positions.len())
        .map(|k| std::array::from_fn(|d| arms[d / JOINTS].demo.positions[k][d % JOINTS]))
        .collect();
    let t = Instant::now();
    let dmp = ClassicalDmp::<N>::fit(first.rate_hz, &rows, classical)?;
    let nominal = rollout_constant_tau(&dmp, dmp.tau0, settle, classical.max_duration)?;
    timings.fit_ms = ms(t);
    let slots: Vec<ArmSlot<'_>> = arms
        .iter()
        .enumerate()
        .map(|(i, a)| ArmSlot {
            envelope: &a.envelope,
            dofs: i * JOINTS..(i + 1) * JOINTS,
        })
        .collect();
    let t = Instant::now();
    let mut warnings = Vec::new();
    let (trajectories, phases, details) = if method == Method::Tau {
        let p = plan_tau_arms(
            &dmp,
            &slots,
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
        (p.trajectories, p.phases, d)
    } else {
        let p = plan_tc_arms(
            &dmp,
            &slots,
            rest,
            &config.planner.tc,
            settle,
            classical.max_duration,
        )?;
        let d = json!({
            "gamma_a": p.gamma_a,
            "tau_start_s": p.tau_start,
            "attempts": p.attempts,
            "max_tau_s": p.max_tau,
            "tau0_factor": p.tau0_factor,
            "kernels": classical.kernels,
        });
        if p.tau0_factor > 1.0 {
            warnings.push(format!(
                "TC-DMP: no gamma_a kept the acceleration within the limits at the \
                 demonstration's time scale; its nominal duration was made {:.3}x longer",
                p.tau0_factor
            ));
        }
        (p.trajectories, p.phases, d)
    };
    timings.solve_ms = ms(t);
    let nominal_phases: Vec<f64> = nominal.samples.iter().map(|s| s.s).collect();
    Ok(slots
        .iter()
        .zip(trajectories)
        .zip(arms)
        .map(|((slot, traj), arm)| {
            let unconstrained = slot.trajectory(&nominal);
            let deviation = deviation_at_equal_phase(
                &traj.positions,
                &phases,
                &unconstrained.positions,
                &nominal_phases,
            );
            Generated {
                rmse: rmse_vs_demo(&unconstrained.positions, arm.demo),
                trajectory: traj,
                unconstrained,
                deviation,
                status: "n/a".into(),
                details: details.clone(),
                warnings: warnings.clone(),
            }
        })
        .collect())
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::None => "unconstrained",
        Method::Tau => "tau-DMP",
        Method::Tc => "TC-DMP",
        Method::Opt => "Opt-DMP",
    }
}
