//! Semantic checks the types alone cannot express (ranges, orderings).

use crate::schema::BilboConfig;

/// Slowest simulated robot clock, relative to nominal.
pub const MIN_SIM_CLOCK_RATE: f64 = 0.5;
/// Fastest simulated robot clock, relative to nominal.
pub const MAX_SIM_CLOCK_RATE: f64 = 2.0;
/// Longest lead of the setpoint stream over a robot's consumption: the daemon writes at most
/// `2 × lead + 8` ahead, which the arm's jitter buffer (256 setpoints) must hold.
pub const MAX_SETPOINT_LEAD: u64 = 100;

/// A rejected key.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// Dotted key path.
    pub key: String,
    /// What would be accepted.
    pub expected: String,
}

fn check(ok: bool, key: &str, expected: &str) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid {
            key: key.to_string(),
            expected: expected.to_string(),
        })
    }
}

fn positive(v: f64, key: &str) -> Result<(), Invalid> {
    check(v.is_finite() && v > 0.0, key, "a finite number > 0")
}

/// Checks every numeric setting.
pub fn validate(c: &BilboConfig) -> Result<(), Invalid> {
    let l = &c.limits;
    check(
        l.margin.is_finite() && l.margin > 0.0 && l.margin <= 1.0,
        "limits.margin",
        "a fraction in (0, 1]",
    )?;
    check(
        l.curve_tracking_rad.is_finite() && (0.0..=0.2).contains(&l.curve_tracking_rad),
        "limits.curve_tracking_rad",
        "a distance in [0, 0.2] rad",
    )?;
    positive(l.rest_velocity, "limits.rest_velocity")?;
    positive(l.rest_acceleration, "limits.rest_acceleration")?;

    if let Err(e) = c.episode.validate() {
        return Err(Invalid {
            key: "episode".into(),
            expected: e.to_string(),
        });
    }

    let k = &c.control;
    check(
        (0..=99).contains(&k.rt_priority),
        "control.rt_priority",
        "0 (SCHED_OTHER) or a SCHED_FIFO priority 1-99",
    )?;
    check(
        k.cpu.iter().all(|&c| c >= -1),
        "control.cpu",
        "a CPU number >= 0 or -1 (not pinned) per arm",
    )?;
    check(
        k.deadline_budget_us > 0,
        "control.deadline_budget_us",
        "> 0",
    )?;
    check(
        (2..=10_000).contains(&k.max_arm_state_age_ms),
        "control.max_arm_state_age_ms",
        "2..=10000 ms",
    )?;
    check(
        (2..=MAX_SETPOINT_LEAD).contains(&k.setpoint_lead),
        "control.setpoint_lead",
        "2..=100 setpoints (ms at the robot's rate)",
    )?;
    check(
        k.max_planner_age_ms > 0,
        "control.max_planner_age_ms",
        "> 0",
    )?;
    check(
        k.max_perception_age_ms > 0,
        "control.max_perception_age_ms",
        "> 0",
    )?;
    check(
        (1..=10_000).contains(&k.start_delay_ms),
        "control.start_delay_ms",
        "1..=10000 ms",
    )?;
    for (v, key) in [
        (
            k.stop_acceleration_fraction,
            "control.stop_acceleration_fraction",
        ),
        (k.stop_jerk_fraction, "control.stop_jerk_fraction"),
    ] {
        check(
            v.is_finite() && v > 0.0 && v <= 1.0,
            key,
            "a fraction in (0, 1]",
        )?;
    }
    for (arm, a) in [("left", &c.arms.left), ("right", &c.arms.right)] {
        check(
            a.start_q.iter().all(|q| q.is_finite()),
            &format!("arms.{arm}.start_q"),
            "7 finite joint angles (rad)",
        )?;
        check(
            a.backend != crate::schema::ArmBackendKind::Franka || !a.address.trim().is_empty(),
            &format!("arms.{arm}.address"),
            "the control box's IP address (the franka backend needs one)",
        )?;
        check(
            a.sim_clock_rate.is_finite()
                && (MIN_SIM_CLOCK_RATE..=MAX_SIM_CLOCK_RATE).contains(&a.sim_clock_rate),
            &format!("arms.{arm}.sim_clock_rate"),
            "a rate relative to 1 kHz in [0.5, 2] (1 = nominal)",
        )?;
    }

    if let Err(e) = c.perception.metrics.validate() {
        return Err(Invalid {
            key: "perception.metrics".into(),
            expected: e.to_string(),
        });
    }
    for (i, bag) in c.bags.iter().enumerate() {
        if let Err(e) = bag.validate() {
            return Err(Invalid {
                key: format!("bags[{i}]"),
                expected: e.to_string(),
            });
        }
        if bilbo_metrics::BagProfile::builtin(&bag.name).is_some()
            || c.bags[..i]
                .iter()
                .any(|b| b.name.eq_ignore_ascii_case(&bag.name))
        {
            return Err(Invalid {
                key: format!("bags[{i}].name"),
                expected: format!("a bag name not already taken (`{}` is)", bag.name),
            });
        }
    }
    positive(c.ik.max_joint_velocity, "ik.max_joint_velocity")?;
    check(
        c.ik.singularity_weight.is_finite() && c.ik.singularity_weight >= 0.0,
        "ik.singularity_weight",
        "a finite number >= 0",
    )?;
    check(
        (8..=2000).contains(&c.ik.q7_grid),
        "ik.q7_grid",
        "a whole number from 8 to 2000",
    )?;
    positive(c.ik.knot_rate_hz, "ik.knot_rate_hz")?;
    positive(c.ik.local_max_joint_velocity, "ik.local_max_joint_velocity")?;
    for (key, seed) in [
        ("ik.seed_left", &c.ik.seed_left),
        ("ik.seed_right", &c.ik.seed_right),
    ] {
        check(
            seed.iter().all(|v| v.is_finite()),
            key,
            "7 finite joint angles (rad)",
        )?;
    }
    if let Err(e) = bilbo_demonstration::Pipeline::new(c.demonstration.clone()) {
        return Err(Invalid {
            key: "demonstration".into(),
            expected: e.to_string(),
        });
    }
    let k = &c.planner.classical;
    check(
        (2..=5000).contains(&k.kernels),
        "planner.classical.kernels",
        "an integer in 2..=5000",
    )?;
    positive(k.stiffness, "planner.classical.stiffness")?;
    positive(k.damping, "planner.classical.damping")?;
    positive(k.alpha_s, "planner.classical.alpha_s")?;
    positive(k.min_goal_offset, "planner.classical.min_goal_offset")?;
    positive(k.settle_position, "planner.classical.settle_position")?;
    positive(k.settle_velocity, "planner.classical.settle_velocity")?;
    check(
        k.max_duration.is_finite() && k.max_duration > 0.0 && k.max_duration <= 3600.0,
        "planner.classical.max_duration",
        "seconds in (0, 3600]",
    )?;

    let t = &c.planner.tau;
    check(
        t.step.is_finite() && t.step > 0.0 && t.step <= 1.0,
        "planner.tau.step",
        "a relative step in (0, 1]",
    )?;
    check(
        t.max_factor.is_finite() && t.max_factor >= 1.0,
        "planner.tau.max_factor",
        "a factor >= 1",
    )?;

    let tc = &c.planner.tc;
    check(
        tc.gamma_nominal.is_finite() && tc.gamma_nominal >= 0.0,
        "planner.tc.gamma_nominal",
        "a finite number >= 0",
    )?;
    check(
        tc.gamma_a.is_finite() && tc.gamma_a >= 0.0,
        "planner.tc.gamma_a",
        "a finite number >= 0",
    )?;
    positive(tc.eps, "planner.tc.eps")?;
    positive(tc.gamma_a_step, "planner.tc.gamma_a_step")?;
    check(
        tc.gamma_a_max.is_finite() && tc.gamma_a_max >= tc.gamma_a,
        "planner.tc.gamma_a_max",
        "a number >= planner.tc.gamma_a",
    )?;

    let o = &c.planner.opt;
    check(
        (4..=1000).contains(&o.kernels),
        "planner.opt.kernels",
        "an integer in 4..=1000",
    )?;
    positive(o.width, "planner.opt.width")?;
    check(
        o.objective_points >= o.kernels && o.objective_points <= 100_000,
        "planner.opt.objective_points",
        "an integer >= planner.opt.kernels (the objective must pin every weight) and <= 100000",
    )?;
    check(
        (0.0..=1.0).contains(&o.blend),
        "planner.opt.blend",
        "a weight in [0, 1]",
    )?;
    check(
        (2..=100_000).contains(&o.constraint_points),
        "planner.opt.constraint_points",
        "an integer in 2..=100000",
    )?;
    check(
        (1..=10_000).contains(&o.max_rounds),
        "planner.opt.max_rounds",
        "an integer in 1..=10000",
    )?;
    check(
        o.tau_growth.is_finite() && o.tau_growth > 1.0,
        "planner.opt.tau_growth",
        "a factor > 1",
    )?;
    check(
        o.max_tau_factor.is_finite() && o.max_tau_factor >= 1.0,
        "planner.opt.max_tau_factor",
        "a factor >= 1",
    )?;
    check(o.max_iter >= 10, "planner.opt.max_iter", "an integer >= 10")?;
    Ok(())
}
