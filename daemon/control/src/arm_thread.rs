//! Starting one arm's real-time thread: its own iceoryx2 node and ports (ports are `!Send`, see
//! `docs/shared-memory.md`, "Threads and signals", so they are made on the thread that uses
//! them), the arm's first state,
//! the streamer holding where the arm is commanded, the real-time settings, then the loop.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;

use bilbo_config::JointLimits;
use bilbo_control_core::{ArmStreamer, LoopStats, Pacing, Schedule, StopSettings};
use bilbo_process::rt::{self, MonotonicClock, RtSettings};
use bilbo_process::{create_node, monotonic_ns};
use bilbo_shm_types::{Arm, RobotModelCode, ServiceNames};

use crate::arm_loop::{ArmLoop, StateSource};
use crate::error::ArmThreadError;
use crate::handoff::Shared;
use crate::rehold::STILL_STATES;
use crate::shm_io::{arm_state_source, setpoint_sink};

/// The 1 kHz period.
pub const PERIOD_NS: u64 = 1_000_000;

/// Everything one arm thread needs.
#[derive(Debug, Clone)]
pub struct ArmThreadConfig {
    /// Which arm.
    pub arm: Arm,
    /// iceoryx2 domain.
    pub domain: Option<String>,
    /// Service names.
    pub names: ServiceNames,
    /// The arm's own limits (every setpoint passes them).
    pub limits: JointLimits,
    /// The robot model the arm must report.
    pub model: RobotModelCode,
    /// The common stop.
    pub stop: StopSettings,
    /// Real-time settings.
    pub rt: RtSettings,
    /// Tick 0 of the shared grid (CLOCK_MONOTONIC ns).
    pub epoch_ns: u64,
    /// Missed-deadline budget (ns).
    pub deadline_budget_ns: u64,
    /// How long to wait for the arm's first state (ns).
    pub arm_wait_ns: u64,
    /// How many setpoints per tick (the robot's consumption sets the pace).
    pub pacing: Pacing,
}

/// Spawns the thread; it ends when [`Shared::exit`] is set, or with an error it could not
/// start with.
pub fn spawn(
    config: ArmThreadConfig,
    shared: Arc<Shared>,
    stack_bytes: usize,
) -> std::io::Result<JoinHandle<Result<(), ArmThreadError>>> {
    std::thread::Builder::new()
        .name(format!("rt-{}", config.arm.name()))
        .stack_size(stack_bytes)
        .spawn(move || run(&config, &shared))
}

fn run(c: &ArmThreadConfig, shared: &Shared) -> Result<(), ArmThreadError> {
    let arm = c.arm;
    let node = create_node(
        c.domain.as_deref(),
        &format!("bilbo-control-{}", arm.name()),
    )?;
    let started = monotonic_ns();
    let give_up = || {
        shared.exit.load(Ordering::Relaxed)
            || monotonic_ns().saturating_sub(started) > c.arm_wait_ns
    };
    let sink = setpoint_sink(&node, &c.names, arm, give_up)?;
    let mut source = arm_state_source(&node, &c.names, arm, give_up)?;
    // The arm's first state: where it is commanded now is where the streamer holds — once
    // that command stands still. An arm that lost a previous daemon's stream runs on, on its
    // controller's extrapolation, until the lost-packet rule stops it; a hold taken from a
    // moving command would be a step back when it arrives, which the arm refuses as a limit
    // violation it cannot recover from. So the same commanded position in
    // `STILL_STATES` successive states first (an arm at rest shows it at once).
    let mut still = 0u32;
    let mut last: Option<bilbo_shm_types::ArmState> = None;
    let first = loop {
        let s = source.read();
        if s.validate_for(arm).is_ok() && !s.is_unset() {
            match &last {
                Some(l) if l.seq == s.seq => {}
                Some(l) if l.q_commanded == s.q_commanded => still += 1,
                _ => still = 0,
            }
            if last.is_none_or(|l| l.seq != s.seq) {
                last = Some(s);
            }
            if still >= STILL_STATES {
                break s;
            }
        }
        if give_up() {
            let (arm, wait_ms) = (arm.name(), c.arm_wait_ns / 1_000_000);
            return Err(match last {
                None => ArmThreadError::NoState { arm, wait_ms },
                Some(_) => ArmThreadError::NotStill { arm, wait_ms },
            });
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    };
    if first.robot_model != c.model.code() {
        return Err(ArmThreadError::WrongModel {
            arm: arm.name(),
            reported: first.robot_model,
            configured: c.model.name(),
        });
    }
    let streamer = ArmStreamer::new(&c.limits, first.q_commanded, c.stop).map_err(|source| {
        ArmThreadError::Streamer {
            arm: arm.name(),
            source: Box::new(source),
        }
    })?;
    let stats = LoopStats::new(PERIOD_NS, c.deadline_budget_ns)?;

    let report = rt::apply_to_current_thread(&c.rt);
    for w in &report.warnings {
        tracing::warn!("{} arm thread: {w}", arm.name());
    }
    shared.arms[arm.index()]
        .realtime
        .store(report.fifo, Ordering::Relaxed);

    let clock = MonotonicClock;
    let schedule = Schedule::joining(c.epoch_ns, PERIOD_NS, monotonic_ns())?;
    let mut arm_loop = ArmLoop::new(arm, &clock, schedule, stats, streamer, sink, source, shared)
        .with_pacing(c.pacing);
    arm_loop.run();
    drop(arm_loop);
    drop(node);
    Ok(())
}
