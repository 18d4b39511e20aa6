//! The status the daemon reports: the blackboard it writes (bilboctl `status`, the live view
//! and the Python client read it), the one-line status, and when each is due.

use std::time::Duration;

use bilbo_process::monotonic_ns;
use bilbo_shm_types::open;
use bilbo_shm_types::{ControlStatus, ServiceNames};
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;

use bilbo_control_core::{LoopStatsSnapshot, StopReason};
use bilbo_shm_types::Arm;

use crate::error::{BoardError, ControlError};
use crate::handoff::Shared;
use crate::messages;
use crate::plan_gate::GateCounts;
use crate::shm_io::BoardWriter;

/// The blackboard, its writer and the status entry (kept together: the entry lives only as
/// long as both).
pub struct StatusBoard(BoardWriter<ControlStatus>);

impl std::fmt::Debug for StatusBoard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StatusBoard").finish_non_exhaustive()
    }
}

impl StatusBoard {
    /// The status blackboard, created fresh: after a restart the previous daemon's one is
    /// removed once its last reader lets go (bilboctl reads and closes), so creating is retried
    /// for `wait_ms`.
    ///
    /// # Errors
    /// [`ControlError::StatusBoard`] with the last attempt's error.
    pub fn create(
        node: &Node<ipc::Service>,
        names: &ServiceNames,
        wait_ms: u64,
    ) -> Result<StatusBoard, ControlError> {
        let deadline = monotonic_ns() + wait_ms * 1_000_000;
        loop {
            match Self::try_create(node, names) {
                Ok(board) => return Ok(board),
                Err(e) if monotonic_ns() > deadline => {
                    return Err(ControlError::StatusBoard(e));
                }
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }

    fn try_create(
        node: &Node<ipc::Service>,
        names: &ServiceNames,
    ) -> Result<StatusBoard, BoardError> {
        let board = open::create_status_blackboard(node, names)?;
        Ok(StatusBoard(BoardWriter::attach(
            board,
            "status blackboard",
        )?))
    }

    /// Writes `status`.
    pub fn write(&mut self, status: ControlStatus) {
        self.0.write(status);
    }
}

/// Status and STATUS= lines.
const STATUS_EVERY_NS: u64 = 100_000_000;
const STATUS_LINE_EVERY_NS: u64 = 1_000_000_000;

/// What the status says beyond the arms' hand-off, and when it is due: the loops' newest
/// statistics, the last fault, the counters, the watchdog's view of the loops' progress.
#[derive(Debug)]
pub struct StatusReporter {
    started_ns: u64,
    seq: u64,
    stats: [Option<LoopStatsSnapshot>; 2],
    last_fault: String,
    last_board_ns: u64,
    last_line_ns: u64,
    last_cycles: [u64; 2],
}

impl StatusReporter {
    /// Nothing reported yet; the daemon started at `started_ns`.
    pub fn new(started_ns: u64) -> StatusReporter {
        StatusReporter {
            started_ns,
            seq: 0,
            stats: [None, None],
            last_fault: String::new(),
            last_board_ns: 0,
            last_line_ns: 0,
            last_cycles: [0, 0],
        }
    }

    /// An arm loop's newest statistics.
    pub fn stats(&mut self, arm: Arm, snapshot: LoopStatsSnapshot) {
        self.stats[arm.index()] = Some(snapshot);
    }

    /// The newest fault.
    pub fn fault(&mut self, msg: &str) {
        msg.clone_into(&mut self.last_fault);
    }

    /// Whether the blackboard is due at `now` (and counts it written).
    pub fn board_due(&mut self, now: u64) -> bool {
        let due = now.saturating_sub(self.last_board_ns) >= STATUS_EVERY_NS;
        if due {
            self.last_board_ns = now;
        }
        due
    }

    /// Whether a STATUS= line is due at `now` (and counts it written).
    pub fn line_due(&mut self, now: u64) -> bool {
        let due = now.saturating_sub(self.last_line_ns) >= STATUS_LINE_EVERY_NS;
        if due {
            self.last_line_ns = now;
        }
        due
    }

    /// Whether both loops advanced since the last call (systemd's watchdog is fed only then).
    pub fn loops_advanced(&mut self, cycles: [u64; 2]) -> bool {
        let advanced = cycles[0] > self.last_cycles[0] && cycles[1] > self.last_cycles[1];
        self.last_cycles = cycles;
        advanced
    }

    /// The status report at `now`.
    pub fn control_status(
        &mut self,
        now: u64,
        shared: &Shared,
        counts: GateCounts,
        latched: Option<StopReason>,
    ) -> ControlStatus {
        self.seq += 1;
        let arms = [
            messages::arm_status(&shared.arms[0], self.stats[0].as_ref()),
            messages::arm_status(&shared.arms[1], self.stats[1].as_ref()),
        ];
        let fault = match latched {
            Some(r) => format!("latched: {}", crate::events::reason_text(&r)),
            None => self.last_fault.clone(),
        };
        messages::control_status(
            self.seq,
            now,
            now.saturating_sub(self.started_ns),
            counts.accepted,
            counts.rejected,
            arms,
            &fault,
        )
    }

    /// The one-line status (`status` replies, systemd's STATUS=).
    pub fn line(
        &self,
        episode: &str,
        shared: &Shared,
        counts: GateCounts,
        latched: Option<StopReason>,
    ) -> String {
        let a = &shared.arms;
        let p99 = |i: usize| {
            self.stats[i]
                .as_ref()
                .map_or(0, |s| s.wakeup_latency.p99_ns / 1000)
        };
        format!(
            "{episode} | left {} right {} | p99 {}/{} us | accepted {} rejected {}{}",
            a[0].mode().name(),
            a[1].mode().name(),
            p99(0),
            p99(1),
            counts.accepted,
            counts.rejected,
            match latched {
                Some(r) => format!(" | fault: {}", r.code()),
                None => String::new(),
            }
        )
    }
}
