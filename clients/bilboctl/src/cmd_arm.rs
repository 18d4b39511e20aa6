//! `bilboctl arm check|recover`: what an operator does with a real arm before the stack drives
//! it. Each connects to the arm's control box directly over FCI (franka-rs, through
//! bilbo-arm's driver library), so it is run with the stack down: FCI serves one client at a
//! time, and while `bilbo-arm` holds the connection these commands cannot have it.
//!
//! - `check`: the connection, the FCI version the robot speaks against the one the configured
//!   model needs, the robot's mode, its error flags by Franka's names, and its joint positions
//!   against the configured limits.
//! - `recover`: Franka's `automatic_error_recovery` after a reflex, then the state again.

use std::process::ExitCode;

use bilbo_arm::{ArmState, FrankaConfig, FrankaRobot};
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
