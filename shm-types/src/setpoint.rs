//! The per-tick joint setpoint one arm is to follow.
//!
//! bilbo-control writes one [`JointSetpoint`] per arm per 1 ms tick into that arm's setpoint
//! blackboard (`<prefix>/v1/arm/<arm>/setpoint`, see [`crate::services`]), with
//! `update_with_copy`: unlike a pub/sub loan, a blackboard update makes no heap allocation and no
//! syscall (`docs/shared-memory.md`), and it is torn-write safe with one writer.
//! It is latest-value semantics, which is what position streaming wants.
//!
//! How a reader uses `seq` (`docs/shared-memory.md`, "Setpoints"): a `seq` equal to the last one
//! read means "no new
//! setpoint", never a new command — do not re-send the same `q` as fresh (the robot would
//! differentiate it into a velocity step); extrapolate `q + dq·(t_now − t_ns)` or resample the
//! held trajectory at `plan_id`/`sample`. A jump in `seq` means ticks were skipped. Put the
//! watchdog on the setpoint's age (`t_now − t_ns`), not on the duplicate count.

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::{MAX_ABS_DDQ, MAX_ABS_DQ, MAX_ABS_Q};
use crate::error::{Field, WireError};
use crate::trajectory::MAX_TRAJECTORY_SAMPLES;
use crate::{Joints, WIRE_VERSION, validate};

/// The blackboard key of the single entry of a setpoint (and arm state) blackboard.
pub const BLACKBOARD_KEY: u32 = 0;

/// One commanded joint state of one arm at one tick, as it travels to the arm process: the
/// control core's checked setpoint (`bilbo_control_core::CheckedSetpoint`) plus its sequence,
/// due time, plan sample and history.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::JointSetpoint")]
pub struct JointSetpoint {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Index of this setpoint in the trajectory `plan_id` (0 when `plan_id` is 0).
    pub sample: u32,
    /// Tick counter of the writer, +1 per tick; 0 only in the [`JointSetpoint::UNSET`]
    /// placeholder the blackboard holds before the first tick.
    pub seq: u64,
    /// When this setpoint is due (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The trajectory this setpoint is a sample of; 0 while holding or stopping (not on a plan).
    pub plan_id: u64,
    /// Commanded positions (rad).
    pub q: Joints,
    /// Commanded velocities (rad/s), the backward difference the controller will see.
    pub dq: Joints,
    /// Commanded accelerations (rad/s²).
    pub ddq: Joints,
    /// The positions of the [`SETPOINT_HISTORY`] setpoints before this one (`seq − 1` first;
    /// before the first setpoint, the first one's). A blackboard holds only the newest value, so
    /// a reader that missed up to [`SETPOINT_HISTORY`] updates (`docs/shared-memory.md`: a few per
    /// thousand on a shared VM, streaks of tens) rebuilds them exactly instead of losing them.
    pub q_history: [Joints; SETPOINT_HISTORY],
    /// Their `plan_id`s.
    pub plan_history: [u64; SETPOINT_HISTORY],
    /// Their `sample`s.
    pub sample_history: [u32; SETPOINT_HISTORY],
}

/// How many earlier setpoints each [`JointSetpoint`] repeats.
pub const SETPOINT_HISTORY: usize = 32;

const _: () = assert!(
    size_of::<JointSetpoint>() == 4 + 4 + 8 + 8 + 8 + 3 * 56 + SETPOINT_HISTORY * (56 + 8 + 4)
);

impl JointSetpoint {
    /// The setpoint `back` updates before this one (1 ..= [`SETPOINT_HISTORY`]) as this
    /// message remembers it: its seq, plan, sample and position (its `dq`/`ddq` are not
    /// repeated; a reader recomputes them by backward difference). `None` beyond the history
    /// or before seq 1.
    pub fn earlier(&self, back: usize) -> Option<(u64, u64, u32, Joints)> {
        if back == 0 || back > SETPOINT_HISTORY || self.seq <= back as u64 {
            return None;
        }
        let i = back - 1;
        Some((
            self.seq - back as u64,
            self.plan_history[i],
            self.sample_history[i],
            self.q_history[i],
        ))
    }

    /// The value a setpoint blackboard is created with: "no setpoint written yet".
    pub const UNSET: JointSetpoint = JointSetpoint {
        version: WIRE_VERSION,
        sample: 0,
        seq: 0,
        t_ns: 0,
        plan_id: 0,
        q: [0.0; 7],
        dq: [0.0; 7],
        ddq: [0.0; 7],
        q_history: [[0.0; 7]; SETPOINT_HISTORY],
        plan_history: [0; SETPOINT_HISTORY],
        sample_history: [0; SETPOINT_HISTORY],
    };

    /// True for the [`JointSetpoint::UNSET`] placeholder (check after [`JointSetpoint::validate`]).
    pub fn is_unset(&self) -> bool {
        self.seq == 0
    }

    /// Checks version, finiteness and plausible ranges, and the placeholder and plan rules.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "JointSetpoint";
        validate::version(TY, self.version)?;
        if self.seq == 0 {
            if *self != Self::UNSET {
                return Err(WireError::Inconsistent {
                    at: Field::new(TY, "seq"),
                    reason: "seq 0 marks the unset placeholder, whose other fields must all be zero",
                });
            }
            return Ok(());
        }
        validate::joints(Field::new(TY, "q"), &self.q, MAX_ABS_Q)?;
        validate::joints(Field::new(TY, "dq"), &self.dq, MAX_ABS_DQ)?;
        validate::joints(Field::new(TY, "ddq"), &self.ddq, MAX_ABS_DDQ)?;
        validate::int(
            Field::new(TY, "sample"),
            u64::from(self.sample),
            0,
            MAX_TRAJECTORY_SAMPLES as u64 - 1,
        )?;
        if self.plan_id == 0 && self.sample != 0 {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "sample"),
                reason: "a setpoint that is not on a plan (plan_id 0) must have sample 0",
            });
        }
        for i in 0..SETPOINT_HISTORY {
            validate::joints(
                Field::new(TY, "q_history").at(i),
                &self.q_history[i],
                MAX_ABS_Q,
            )?;
            validate::int(
                Field::new(TY, "sample_history").at(i),
                u64::from(self.sample_history[i]),
                0,
                MAX_TRAJECTORY_SAMPLES as u64 - 1,
            )?;
            if self.plan_history[i] == 0 && self.sample_history[i] != 0 {
                return Err(WireError::Inconsistent {
                    at: Field::new(TY, "sample_history").at(i),
                    reason: "a setpoint that is not on a plan (plan_id 0) must have sample 0",
                });
            }
        }
        Ok(())
    }
}
