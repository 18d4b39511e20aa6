//! `bilboctl arm check|recover`: what an operator does with a real arm before the stack drives
//! it. Each connects to the arm's control box directly over FCI (franka-rs, through
//! bilbo-arm's driver library), so it is run with the stack down: FCI serves one client at a
//! time, and while `bilbo-arm` holds the connection these commands cannot have it.
//!
//! - `check`: the connection, the FCI version the robot speaks against the one the configured
//!   model needs, the robot's mode, its error flags by Franka's names, and its joint positions
//!   against the configured limits.
//! - `recover`: Franka's `automatic_error_recovery` after a reflex, then the state again.
//! - `move-to-start`: a slow joint move from where the robot is commanded to the episode's
//!   start pose (`arms.<arm>.start_q`), verified against the arm's limits before its first
//!   sample and streamed one sample per robot cycle through bilbo-arm's driver; without
//!   `--yes` it only says what it would do.

use std::process::ExitCode;

use bilbo_arm::{ArmDriver, ArmMode, ArmState, DriverSetpoint, FrankaConfig, FrankaRobot};
use bilbo_config::{ArmBackendKind, ArmConfig, BilboConfig, JointLimits, RealtimePolicy};
use clap::{Args, Subcommand, ValueEnum};

use crate::ConfigArgs;
use crate::failure::Failure;

/// `bilboctl arm ...`.
#[derive(Debug, Args)]
pub struct ArmArgs {
    #[command(subcommand)]
    command: ArmCommand,
}

#[derive(Debug, Subcommand)]
enum ArmCommand {
    /// Connect to each `franka` arm and report its FCI version, mode, errors and pose.
    Check(ArmSelect),
    /// Run Franka's automatic error recovery on each `franka` arm in error.
    Recover(ArmSelect),
    /// Move each `franka` arm slowly to the episode's start pose (`arms.<arm>.start_q`): a
    /// joint move verified against the arm's limits before it starts. Without `--yes` it
    /// prints the move and does not move.
    MoveToStart(MoveArgs),
}

/// `bilboctl arm move-to-start`.
#[derive(Debug, Args)]
struct MoveArgs {
    #[command(flatten)]
    select: ArmSelect,
    /// The share of the arm's velocity, acceleration and jerk limits the move may use at its
    /// peak (0 < f <= 0.5).
    #[arg(long, default_value_t = 0.1)]
    speed_fraction: f64,
    /// The shortest the move may take (s).
    #[arg(long, default_value_t = 3.0)]
    min_duration: f64,
    /// Really move the robot (keep the user stop at hand).
    #[arg(long)]
    yes: bool,
}

/// Which arms, and the configuration that says where they are.
#[derive(Debug, Args)]
struct ArmSelect {
    /// Only this arm (default: both).
    #[arg(long, value_enum)]
    arm: Option<Which>,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Which {
    Left,
    Right,
}

/// Runs `bilboctl arm ...`: exit 0 when every selected `franka` arm answered and is ready
/// (no error flag, inside its limits), 1 when one is not, 3 when one cannot be reached.
pub fn run(args: ArmArgs) -> Result<ExitCode, Failure> {
    let (select, recover) = match &args.command {
        ArmCommand::Check(s) => (s, false),
        ArmCommand::Recover(s) => (s, true),
        ArmCommand::MoveToStart(m) => return move_to_start(m),
    };
    let config: BilboConfig =
        bilbo_config::load(select.config.config.as_deref(), &select.config.set)?.config;
    let (left_limits, right_limits) = config.arm_limits();
    let arms = [
        (Which::Left, &config.arms.left, left_limits),
        (Which::Right, &config.arms.right, right_limits),
    ];
    let mut ready = true;
    for (which, arm, limits) in arms {
        if select.arm.is_some_and(|a| a != which) {
            continue;
        }
        let name = match which {
            Which::Left => "left",
            Which::Right => "right",
        };
        if arm.backend != ArmBackendKind::Franka {
            println!("{name}: `sim` backend (arms.{name}.backend): no robot to connect to");
            continue;
        }
        ready &= one_arm(name, arm, &limits, recover)?;
    }
    Ok(if ready {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Checks (and with `recover`, recovers) one arm; whether it is ready for the stack.
fn one_arm(
    name: &str,
    arm: &ArmConfig,
    limits: &JointLimits,
    recover: bool,
) -> Result<bool, Failure> {
    let mut fc = FrankaConfig::new(arm.address.clone(), arm.robot);
    fc.realtime = match arm.realtime {
        RealtimePolicy::Enforce => franka::RealtimeConfig::Enforce,
        RealtimePolicy::Ignore => franka::RealtimeConfig::Ignore,
    };
    let robot = FrankaRobot::connect(&fc).map_err(|e| {
        Failure::Unavailable(format!(
            "{name} arm ({} at {}): {e}",
            arm.robot, arm.address
        ))
    })?;
    println!(
        "{name}: connected to {} — FCI server version {} (arms.{name}.robot = {} needs it)",
        robot.address(),
        robot.robot().server_version(),
        arm.robot
    );
    if let Some(v) = robot.reported_velocity_limits() {
        println!("{name}: {v}");
    }
    let mut state = read(name, &robot)?;
    report(name, &state, limits);
    if recover && state.errors.any() {
        robot.robot().automatic_error_recovery().map_err(|e| {
            Failure::Negative(format!(
                "{name} arm: automatic_error_recovery failed: {e} (is the user stop released? \
                 Franka's Desk shows why the robot refuses)"
            ))
        })?;
        println!("{name}: automatic_error_recovery done");
        state = read(name, &robot)?;
        report(name, &state, limits);
    }
    let inside = outside_limits(&state, limits).is_none();
    Ok(!state.errors.any() && inside)
}

/// The robot's state once.
fn read(name: &str, robot: &FrankaRobot) -> Result<ArmState, Failure> {
    let rs = robot
        .robot()
        .read_once()
        .map_err(|e| Failure::Unavailable(format!("{name} arm: reading its state: {e}")))?;
    Ok(bilbo_arm::franka_convert::arm_state(&rs))
}

/// The first joint outside `limits`' position range: (joint from 1, value).
fn outside_limits(state: &ArmState, limits: &JointLimits) -> Option<(usize, f64)> {
    (0..state.q.len())
        .find(|&j| !(limits.q_min[j]..=limits.q_max[j]).contains(&state.q[j]))
        .map(|j| (j + 1, state.q[j]))
}

fn report(name: &str, state: &ArmState, limits: &JointLimits) {
    let errors: Vec<&str> = state.errors.names().collect();
    println!(
        "{name}: mode {}, errors: {}",
        state.mode.name(),
        if errors.is_empty() {
            "none".to_owned()
        } else {
            format!(
                "{} (recover with `bilboctl arm recover --arm {name}`)",
                errors.join(", ")
            )
        }
    );
    let q: Vec<String> = state.q.iter().map(|v| format!("{v:.4}")).collect();
    println!("{name}: q = [{}] rad", q.join(", "));
    if let Some((j, v)) = outside_limits(state, limits) {
        println!(
            "{name}: joint {j} at {v:.4} rad is outside the {} limits [{:.4}, {:.4}]: the stack \
             will not take this arm; move it inside by hand (guiding mode) first",
            limits.name,
            limits.q_min[j - 1],
            limits.q_max[j - 1]
        );
    }
}

/// Runs `bilboctl arm move-to-start`: exit 0 when every selected `franka` arm is at its start
/// pose (or, without `--yes`, would be moved there by a verified move), 1 when a robot refused
/// or a move does not verify, 3 when one cannot be reached.
fn move_to_start(args: &MoveArgs) -> Result<ExitCode, Failure> {
    if !(args.speed_fraction > 0.0 && args.speed_fraction <= 0.5) {
        return Err(Failure::Input(format!(
            "--speed-fraction {} must be in (0, 0.5]",
            args.speed_fraction
        )));
    }
    if !(args.min_duration.is_finite() && args.min_duration >= 0.5) {
        return Err(Failure::Input(format!(
            "--min-duration {} must be at least 0.5 s",
            args.min_duration
        )));
    }
    let select = &args.select;
    let config: BilboConfig =
        bilbo_config::load(select.config.config.as_deref(), &select.config.set)?.config;
    let (left_limits, right_limits) = config.arm_limits();
    let arms = [
        ("left", Which::Left, &config.arms.left, left_limits),
        ("right", Which::Right, &config.arms.right, right_limits),
    ];
    for (name, which, arm, limits) in &arms {
        let (name, arm, limits) = (*name, *arm, limits);
        if select.arm.is_some_and(|a| a != *which) {
            continue;
        }
        if arm.backend != ArmBackendKind::Franka {
            println!("{name}: `sim` backend (arms.{name}.backend): no robot to move");
            continue;
        }
        let robot = connect(name, arm)?;
        let state = read(name, &robot)?;
        report(name, &state, limits);
        if state.errors.any() {
            return Err(Failure::Negative(format!(
                "{name} arm is in error: recover it first (`bilboctl arm recover --arm {name}`)"
            )));
        }
        if let Some((j, v)) = outside_limits(&state, limits) {
            return Err(Failure::Negative(format!(
                "{name}: joint {j} at {v:.4} rad is outside the limits: move it inside by hand \
                 (guiding mode) first"
            )));
        }
        let motion = slow_move(&state.q_d, &arm.start_q, limits, args);
        let duration = motion.len().saturating_sub(1) as f64 * bilbo_trajectory::DT;
        let check = bilbo_trajectory::verify(
            &motion,
            limits,
            bilbo_trajectory::RestTolerance::default(),
            Some(&state.q_d),
        );
        if let Some(v) = &check.first_violation {
            return Err(Failure::Negative(format!(
                "{name}: the move to the start pose does not verify against the {} limits: {v}",
                limits.name
            )));
        }
        let peaks = &check.peaks;
        println!(
            "{name}: a {duration:.1} s joint move to the start pose {}, verified against the {} \
             limits (peak share of the limits: velocity {:.3}, acceleration {:.3}, jerk {:.3})",
            fmt_q(&arm.start_q),
            limits.name,
            peaks.velocity.iter().copied().fold(0.0, f64::max),
            peaks.acceleration.iter().copied().fold(0.0, f64::max),
            peaks.jerk.iter().copied().fold(0.0, f64::max)
        );
        if !args.yes {
            println!("{name}: not moved (add --yes to move it)");
            continue;
        }
        stream(name, &robot, &motion)?;
        let after = read(name, &robot)?;
        report(name, &after, limits);
        let off = (0..after.q.len())
            .map(|j| (after.q[j] - arm.start_q[j]).abs())
            .fold(0.0, f64::max);
        println!("{name}: at the start pose (measured position off by at most {off:.1e} rad)");
    }
    Ok(ExitCode::SUCCESS)
}

/// Connects to one arm's robot.
fn connect(name: &str, arm: &ArmConfig) -> Result<FrankaRobot, Failure> {
    let mut fc = FrankaConfig::new(arm.address.clone(), arm.robot);
    fc.realtime = match arm.realtime {
        RealtimePolicy::Enforce => franka::RealtimeConfig::Enforce,
        RealtimePolicy::Ignore => franka::RealtimeConfig::Ignore,
    };
    FrankaRobot::connect(&fc).map_err(|e| {
        Failure::Unavailable(format!(
            "{name} arm ({} at {}): {e}",
            arm.robot, arm.address
        ))
    })
}

/// A quintic (rest to rest) from `from` to `to`, slow enough that every joint's peak
/// velocity, acceleration and jerk stay within `speed_fraction` of `limits`' and no shorter
/// than `min_duration`; sampled at 1 ms.
fn slow_move(
    from: &bilbo_trajectory::Joints,
    to: &bilbo_trajectory::Joints,
    limits: &JointLimits,
    args: &MoveArgs,
) -> Vec<bilbo_trajectory::Joints> {
    let f = args.speed_fraction;
    // A quintic over distance d in time T peaks at 1.875 d/T, 5.774 d/T² and 60 d/T³.
    let mut duration = args.min_duration;
    for j in 0..from.len() {
        let d = (to[j] - from[j]).abs();
        duration = duration
            .max(1.875 * d / (f * limits.dq_max[j]))
            .max((5.774 * d / (f * limits.ddq_max[j])).sqrt())
            .max((60.0 * d / (f * limits.dddq_max[j])).cbrt());
    }
    let n = (duration / bilbo_trajectory::DT).ceil() as usize;
    (0..=n)
        .map(|k| {
            let s = k as f64 / n as f64;
            let b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            let mut q = *from;
            for j in 0..q.len() {
                q[j] = from[j] + (to[j] - from[j]) * b;
            }
            q
        })
        .collect()
}

/// Streams `motion` to the robot one sample per robot cycle, then ends the motion.
fn stream(
    name: &str,
    robot: &FrankaRobot,
    motion: &[bilbo_trajectory::Joints],
) -> Result<(), Failure> {
    let mut driver = robot.driver();
    let io = |e: bilbo_arm::ArmError| Failure::Unavailable(format!("{name} arm: {e}"));
    let mut last_tick = None;
    let mut lost = 0u64;
    for (k, q) in motion.iter().enumerate() {
        let state = driver.read_state().map_err(io)?;
        if state.mode == ArmMode::Error || state.errors.any() {
            let errors: Vec<&str> = state.errors.names().collect();
            return Err(Failure::Negative(format!(
                "{name} arm stopped the move at sample {k} of {}: {} (recover with `bilboctl \
                 arm recover --arm {name}`)",
                motion.len(),
                errors.join(", ")
            )));
        }
        if let Some(t) = last_tick
            && state.tick > t + 1
        {
            lost += state.tick - t - 1;
        }
        if state.mode == ArmMode::Moving {
            last_tick = Some(state.tick);
        }
        driver
            .command(Some(&DriverSetpoint::hold(k as u64 + 1, 0, *q)))
            .map_err(io)?;
    }
    driver.finish_motion().map_err(io)?;
    let state = driver.read_state().map_err(io)?;
    if state.errors.any() {
        let errors: Vec<&str> = state.errors.names().collect();
        return Err(Failure::Negative(format!(
            "{name} arm: the move ended in error: {}",
            errors.join(", ")
        )));
    }
    if lost > 0 {
        println!(
            "{name}: {lost} robot cycle(s) passed without a command (the robot extrapolated \
             them; on a slow move that is harmless, on a PREEMPT_RT PC it should not happen)"
        );
    }
    Ok(())
}

fn fmt_q(q: &bilbo_trajectory::Joints) -> String {
    let q: Vec<String> = q.iter().map(|v| format!("{v:.4}")).collect();
    format!("[{}] rad", q.join(", "))
}
