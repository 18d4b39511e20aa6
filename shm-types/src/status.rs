//! What bilbo-control reports about itself: `<prefix>/v1/status`, a blackboard the supervisor
//! rewrites a few times a second and `bilboctl status` (or any observer) reads at any time.
//!
//! A blackboard rather than pub/sub because "status" is a latest value: a reader that comes
//! late, or reads rarely, wants the newest report and nothing older.

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::wire_code;
use crate::error::{Field, WireError};
use crate::text::Text;
use crate::{WIRE_VERSION, validate};

wire_code! {
    /// What one arm's real-time loop is doing.
    pub enum LoopMode: "loop mode" {
        /// Not started yet (waiting for the arm's first state).
        Starting = 1, "starting";
        /// Holding the last commanded position.
        Holding = 2, "holding";
        /// Streaming a trajectory.
        Streaming = 3, "streaming";
        /// Running the synchronised stop.
        Stopping = 4, "stopping";
        /// No verified stop existed; holding.
        Faulted = 5, "faulted";
        /// The thread has ended.
        Ended = 6, "ended";
    }
}

/// Percentiles of one latency histogram (ns).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::LatencySummary")]
pub struct LatencySummary {
    /// Values recorded.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p99_9_ns: u64,
    /// Largest.
    pub max_ns: u64,
}

const _: () = assert!(size_of::<LatencySummary>() == 5 * 8);

/// One arm loop's report.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::ArmLoopStatus")]
pub struct ArmLoopStatus {
    /// [`LoopMode`] code.
    pub mode: u8,
    /// Real-time scheduling was granted (SCHED_FIFO): 0/1.
    pub realtime: u8,
    /// Zero.
    pub reserved: [u8; 6],
    /// Wake-ups so far.
    pub cycles: u64,
    /// Wake-ups later than the deadline budget.
    pub missed_deadlines: u64,
    /// Overrun events (a whole period was lost).
    pub overruns: u64,
    /// Setpoints the FCI check held back (the streamer prevented a violation).
    pub prevented: u64,
    /// Stops run so far.
    pub stops: u64,
    /// The trajectory being streamed (0: none).
    pub plan_id: u64,
    /// The last trajectory streamed to its end (0: none yet).
    pub finished_plan_id: u64,
    /// Index of the last emitted sample of `plan_id`.
    pub sample: u32,
    /// Samples of `plan_id`.
    pub samples: u32,
    /// Wake-up latency (wake-up − deadline).
    pub wakeup_latency: LatencySummary,
    /// |interval between wake-ups − period|.
    pub period_error: LatencySummary,
    /// Compute time per tick.
    pub compute_time: LatencySummary,
}

const _: () = assert!(size_of::<ArmLoopStatus>() == 8 + 7 * 8 + 8 + 3 * 40);

/// bilbo-control's report.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::ControlStatus")]
pub struct ControlStatus {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// The daemon's process id (0 in the placeholder before the first report).
    pub pid: u32,
    /// +1 per report, from 1 (0: no report yet).
    pub seq: u64,
    /// When it was written (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// Since the daemon started (ns).
    pub uptime_ns: u64,
    /// Trajectories accepted so far.
    pub accepted: u64,
    /// Trajectories rejected so far.
    pub rejected: u64,
    /// Left, right.
    pub arms: [ArmLoopStatus; 2],
    /// The latched stop reason or the last rejection; empty when none.
    pub last_fault: Text,
}

impl ControlStatus {
    /// The placeholder a status blackboard is created with ("no report yet").
    pub fn unset() -> Self {
        ControlStatus {
            version: WIRE_VERSION,
            ..ControlStatus::default()
        }
    }

    /// Checks version, codes and text (a placeholder passes: `seq` 0 means "no report yet").
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "ControlStatus";
        validate::version(TY, self.version)?;
        if self.seq == 0 {
            return Ok(());
        }
        validate::int(
            Field::new(TY, "pid"),
            u64::from(self.pid),
            1,
            u64::from(u32::MAX),
        )?;
        for (i, arm) in self.arms.iter().enumerate() {
            LoopMode::decode(arm.mode, Field::new(TY, "arms.mode").at(i))?;
            validate::boolean(Field::new(TY, "arms.realtime").at(i), arm.realtime)?;
            validate::reserved(Field::new(TY, "arms.reserved").at(i), &arm.reserved)?;
            validate::int(
                Field::new(TY, "arms.sample").at(i),
                u64::from(arm.sample),
                0,
                u64::from(arm.samples.max(1)),
            )?;
        }
        self.last_fault.validate(Field::new(TY, "last_fault"))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholder_passes_and_a_bad_mode_is_named() {
        assert!(ControlStatus::unset().validate().is_ok());
        let mut s = ControlStatus::unset();
        s.seq = 1;
        s.pid = 42;
        s.arms[0].mode = LoopMode::Holding.code();
        s.arms[1].mode = 99;
        let e = s.validate().expect_err("mode 99 is unknown");
        assert!(e.to_string().contains("arms.mode"), "{e}");
    }
}
