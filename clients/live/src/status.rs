//! The control daemon's status as the live view shows it (`/bilbo/status`): each arm loop's
//! mode and the progress of the motion it streams, the trajectory counts and the last fault —
//! what `bilboctl status` prints, a few times a second.

use bilbo_shm_types::{Arm, ControlStatus, LoopMode, WireError};
use serde::Serialize;

/// One arm loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmLoopView {
    /// `left` or `right`.
    pub arm: &'static str,
    /// `starting`, `holding`, `streaming`, `stopping`, `faulted`, `ended`.
    pub mode: &'static str,
    /// SCHED_FIFO was granted.
    pub realtime: bool,
    /// Wake-ups so far.
    pub cycles: u64,
    /// Wake-ups later than the deadline budget.
    pub missed_deadlines: u64,
    /// Whole periods lost.
    pub overruns: u64,
    /// The trajectory being streamed (0: none).
    pub plan_id: u64,
    /// The last emitted sample of it.
    pub sample: u32,
    /// Its length.
    pub samples: u32,
    /// `sample / samples` while streaming, else null.
    pub progress: Option<f64>,
}

/// The JSON message of one status report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusView {
    /// The daemon's report counter.
    pub seq: u64,
    /// Its process id.
    pub pid: u32,
    /// Since it started (s).
    pub uptime_s: f64,
    /// Trajectories accepted so far.
    pub accepted: u64,
    /// Trajectories rejected so far.
    pub rejected: u64,
    /// Left, right.
    pub arms: [ArmLoopView; 2],
    /// The latched stop reason or the last rejection; empty when none.
    pub last_fault: String,
}

/// The view of a status report: `Ok(None)` while the daemon has not reported yet, an error when
/// the report is invalid.
pub fn status(s: &ControlStatus) -> Result<Option<StatusView>, WireError> {
    s.validate()?;
    if s.seq == 0 {
        return Ok(None);
    }
    let arm = |arm: Arm| {
        let a = &s.arms[arm.index()];
        let mode = LoopMode::from_code(a.mode);
        ArmLoopView {
            arm: arm.name(),
            mode: mode.map_or("unknown", LoopMode::name),
            realtime: a.realtime == 1,
            cycles: a.cycles,
            missed_deadlines: a.missed_deadlines,
            overruns: a.overruns,
            plan_id: a.plan_id,
            sample: a.sample,
            samples: a.samples,
            progress: (mode == Some(LoopMode::Streaming) && a.samples > 0)
                .then(|| f64::from(a.sample) / f64::from(a.samples)),
        }
    };
    Ok(Some(StatusView {
        seq: s.seq,
        pid: s.pid,
        uptime_s: s.uptime_ns as f64 * 1e-9,
        accepted: s.accepted,
        rejected: s.rejected,
        arms: [arm(Arm::Left), arm(Arm::Right)],
        last_fault: s.last_fault.as_str().unwrap_or("").to_owned(),
    }))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use bilbo_shm_types::Text;

    use super::*;

    fn report() -> ControlStatus {
        let mut s = ControlStatus::unset();
        s.seq = 9;
        s.pid = 4321;
        s.uptime_ns = 2_500_000_000;
        s.accepted = 3;
        s.rejected = 1;
        s.arms[0].mode = LoopMode::Streaming.code();
        s.arms[0].plan_id = 5;
        s.arms[0].sample = 250;
        s.arms[0].samples = 1000;
        s.arms[0].realtime = 1;
        s.arms[1].mode = LoopMode::Holding.code();
        s.arms[1].sample = 0;
        s.arms[1].samples = 0;
        s.last_fault = Text::new("plan 4 rejected").unwrap();
        s
    }

    #[test]
    fn a_report_shows_each_loop_and_the_motion_progress() {
        let v = status(&report()).unwrap().unwrap();
        assert_eq!((v.seq, v.pid, v.accepted, v.rejected), (9, 4321, 3, 1));
        assert!((v.uptime_s - 2.5).abs() < 1e-12);
        assert_eq!((v.arms[0].arm, v.arms[0].mode), ("left", "streaming"));
        assert!(v.arms[0].realtime);
        assert_eq!(v.arms[0].progress, Some(0.25));
        assert_eq!((v.arms[1].arm, v.arms[1].mode), ("right", "holding"));
        assert_eq!(v.arms[1].progress, None);
        assert_eq!(v.last_fault, "plan 4 rejected");
    }

    #[test]
    fn no_report_yet_is_none_and_a_bad_one_an_error() {
        assert_eq!(status(&ControlStatus::unset()).unwrap(), None);
        let mut s = report();
        s.arms[1].mode = 77;
        let e = status(&s).unwrap_err();
        assert!(e.to_string().contains("arms.mode"), "{e}");
    }
}
