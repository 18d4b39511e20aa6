//! The two real-time arm threads as the supervisor sees them: spawned on one shared tick grid,
//! watched through their hand-off ([`Shared`]), joined at exit.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;

use bilbo_config::BilboConfig;
use bilbo_control_core::{StopDynamics, StopSettings};
use bilbo_process::monotonic_ns;
use bilbo_process::rt::RtSettings;
use bilbo_shm_types::{Arm, LoopMode, ServiceNames};

use crate::arm_thread::{self, ArmThreadConfig, PERIOD_NS};
use crate::error::{ArmThreadError, ControlError, ThreadEndCause};
use crate::handoff::Shared;
use crate::plan_gate::ArmSetup;

/// Stack each arm thread runs on (bytes). The tick's call depth is small and fixed; locked
/// memory (`mlockall`) makes every byte of a stack resident, so it is sized, not defaulted.
pub const ARM_THREAD_STACK_BYTES: usize = 1024 * 1024;
/// Of which this much is touched at start so the tick never faults a stack page in.
const PREFAULT_STACK_KIB: usize = 256;

/// An arm thread that ended while the daemon ran.
#[derive(Debug)]
pub struct ThreadEnd {
    /// Which.
    pub arm: Arm,
    /// How it ended.
    pub end: ThreadEndCause,
}

/// Both arm threads (see the module docs).
#[derive(Debug)]
pub struct ArmThreads {
    /// What the threads and the supervisor share.
    pub shared: Arc<Shared>,
    threads: Vec<(Arm, JoinHandle<Result<(), ArmThreadError>>)>,
    epoch_ns: u64,
}

impl ArmThreads {
    /// Spawns both threads, each for the arm `setup` describes.
    ///
    /// # Errors
    /// A stop configuration the limits cannot take, or a thread the OS does not spawn.
    pub fn spawn(
        domain: Option<&str>,
        names: &ServiceNames,
        config: &BilboConfig,
        setup: &[ArmSetup; 2],
    ) -> Result<ArmThreads, ControlError> {
        let k = &config.control;
        let dynamics = StopDynamics {
            acceleration_fraction: k.stop_acceleration_fraction,
            jerk_fraction: k.stop_jerk_fraction,
        };
        dynamics.check().map_err(|e| ControlError::Config {
            key: "control.stop_*",
            reason: e.to_string(),
        })?;
        let stop = StopSettings::worst_case(&[&setup[0].limits, &setup[1].limits], dynamics);
        let shared = Arc::new(Shared::default());
        let epoch_ns = monotonic_ns();
        let mut threads = Vec::new();
        for arm in Arm::BOTH {
            let cfg = ArmThreadConfig {
                arm,
                domain: domain.map(str::to_owned),
                names: names.clone(),
                limits: setup[arm.index()].limits.clone(),
                model: setup[arm.index()].model,
                stop,
                rt: RtSettings {
                    fifo_priority: (k.rt_priority > 0).then_some(k.rt_priority),
                    cpu: usize::try_from(k.cpu[arm.index()]).ok(),
                    prefault_stack_kib: PREFAULT_STACK_KIB,
                },
                epoch_ns,
                deadline_budget_ns: k.deadline_budget_us * 1_000,
                arm_wait_ns: k.arm_wait_ms * 1_000_000,
                pacing: bilbo_control_core::Pacing::new(
                    k.setpoint_lead,
                    bilbo_shm_types::setpoint::SETPOINT_HISTORY as u64,
                ),
            };
            let handle = arm_thread::spawn(cfg, Arc::clone(&shared), ARM_THREAD_STACK_BYTES)
                .map_err(|source| ControlError::Spawn {
                    arm: arm.name(),
                    source,
                })?;
            threads.push((arm, handle));
        }
        Ok(ArmThreads {
            shared,
            threads,
            epoch_ns,
        })
    }

    /// The first thread found ended, taken out (None: both run).
    pub fn ended(&mut self) -> Option<ThreadEnd> {
        let idx = self.threads.iter().position(|(_, h)| h.is_finished())?;
        let (arm, handle) = self.threads.remove(idx);
        let end = match handle.join() {
            Ok(Ok(())) => ThreadEndCause::Ended,
            Ok(Err(e)) => ThreadEndCause::Failed(e),
            Err(_) => ThreadEndCause::Panicked,
        };
        Some(ThreadEnd { arm, end })
    }

    /// Both loops have left their start.
    pub fn all_started(&self) -> bool {
        self.shared
            .arms
            .iter()
            .all(|a| a.mode() != LoopMode::Starting)
    }

    /// Both arms hold.
    pub fn all_holding(&self) -> bool {
        self.shared
            .arms
            .iter()
            .all(|a| a.mode() == LoopMode::Holding)
    }

    /// Neither arm moves (holding, faulted, not started or ended).
    pub fn quiet(&self) -> bool {
        self.shared.arms.iter().all(|a| {
            matches!(
                a.mode(),
                LoopMode::Holding | LoopMode::Faulted | LoopMode::Starting | LoopMode::Ended
            )
        })
    }

    /// Both loops' cycle counters.
    pub fn cycles(&self) -> [u64; 2] {
        [
            self.shared.arms[0].cycles.load(Ordering::Relaxed),
            self.shared.arms[1].cycles.load(Ordering::Relaxed),
        ]
    }

    /// The shared tick both arms start an accepted plan on: `now` in ticks of the grid that
    /// started at the threads' epoch, plus `delay` ticks. Both threads hold until then.
    pub fn start_tick(&self, now: u64, delay: u64) -> u64 {
        (now.saturating_sub(self.epoch_ns) / PERIOD_NS) + delay
    }

    /// Waits for both threads to end (after [`Shared::exit`]), logging how each ended.
    pub fn join(&mut self) {
        for (arm, handle) in self.threads.drain(..) {
            match handle.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => tracing::error!("{} arm thread: {e}", arm.name()),
                Err(_) => tracing::error!("{} arm thread panicked", arm.name()),
            }
        }
    }
}
