//! What passes between the supervisor thread and the two real-time arm threads.
//!
//! No locks: commands and records travel through crossbeam's bounded lock-free `ArrayQueue`s
//! (push and pop never allocate), and the few values the supervisor reads every cycle (mode,
//! progress, the commanded state, the arm's newest state) are atomics, the commanded state
//! behind a sequence counter so a reader never sees half of one tick and half of the next.
//! Plan buffers are allocated once, before the loops start, and move back and forth: the real-time
//! thread never frees one (it hands it back).

use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};

use bilbo_control_core::{CommandedState, LoopStatsSnapshot, StopCause, StreamerError};
use bilbo_shm_types::{ArmState, JOINTS, Joints, LoopMode};
use bilbo_trajectory::Violation;
use crossbeam::queue::ArrayQueue;

/// One arm's trajectory, owned storage with a capacity fixed at start.
#[derive(Debug)]
pub struct PlanBuffer {
    samples: Box<[Joints]>,
    len: usize,
}

impl PlanBuffer {
    /// A buffer for up to `capacity` samples (allocated and touched now).
    pub fn with_capacity(capacity: usize) -> PlanBuffer {
        PlanBuffer {
            samples: vec![[0.0; JOINTS]; capacity].into_boxed_slice(),
            len: 0,
        }
    }

    /// Replaces the content; Err if `samples` exceed the capacity.
    pub fn fill(&mut self, samples: impl ExactSizeIterator<Item = Joints>) -> Result<(), usize> {
        let n = samples.len();
        if n > self.samples.len() {
            return Err(n);
        }
        for (dst, src) in self.samples.iter_mut().zip(samples) {
            *dst = src;
        }
        self.len = n;
        Ok(())
    }

    /// The samples.
    pub fn as_slice(&self) -> &[Joints] {
        &self.samples[..self.len]
    }

    /// The capacity.
    pub fn capacity(&self) -> usize {
        self.samples.len()
    }
}

/// From the supervisor to one arm thread.
#[derive(Debug)]
pub enum RtCommand {
    /// Stream `plan` from the shared tick `start_tick`.
    Begin {
        /// The plan's id (for the setpoints and the records).
        plan_id: u64,
        /// This arm's half.
        plan: PlanBuffer,
        /// The tick of its first sample (the same for both arms).
        start_tick: u64,
    },
}

/// From one arm thread to the supervisor.
#[derive(Debug, Clone)]
pub enum RtEvent {
    /// A plan started streaming.
    Began {
        /// Its id.
        plan_id: u64,
    },
    /// A plan was refused at its start (the arm was not where or how the plan starts).
    BeginRefused {
        /// Its id.
        plan_id: u64,
        /// Why.
        error: StreamerError,
    },
    /// A plan's last sample was emitted.
    Finished {
        /// Its id.
        plan_id: u64,
    },
    /// A stop began.
    StopStarted {
        /// Why.
        cause: StopCause,
    },
    /// A setpoint was held back because it would have violated a limit.
    Prevented {
        /// What it would have violated.
        violation: Violation,
    },
    /// The stop ended at rest.
    AtRest,
    /// The arm is idle at a commanded position of its own: the hold was taken anew there
    /// (see [`crate::rehold`]).
    Reheld {
        /// The hold before.
        from: Joints,
        /// The arm's commanded position, the hold now.
        to: Joints,
    },
    /// The arm is idle at a commanded position the streamer cannot hold (outside the limits):
    /// the old hold stays, and the arm takes no motion.
    ReholdRefused {
        /// The arm's commanded position.
        at: Joints,
        /// Why.
        error: StreamerError,
    },
}

/// One tick of one arm, for the recording and the status. The setpoint is kept as recorded,
/// without the wire's repeated history: the queue holds seconds of these per arm, and with
/// locked memory every slot is resident.
#[derive(Debug, Clone)]
pub struct TickRecord {
    /// The shared tick.
    pub tick: u64,
    /// Its deadline (CLOCK_MONOTONIC ns).
    pub deadline_ns: u64,
    /// When the thread woke.
    pub woke_ns: u64,
    /// The setpoint written this tick (`None`: nothing was safe to send).
    pub setpoint: Option<bilbo_recording::SetpointRecord>,
    /// The newest arm state read this tick (validated), if any had arrived.
    pub arm_state: Option<ArmState>,
}

/// The commanded state behind a sequence counter (odd while being written).
#[derive(Debug, Default)]
pub struct CommandedCell {
    seq: AtomicU64,
    q: [AtomicU64; JOINTS],
    dq: [AtomicU64; JOINTS],
    ddq: [AtomicU64; JOINTS],
}

impl CommandedCell {
    /// Writes (single writer: the arm's real-time thread).
    pub fn store(&self, c: &CommandedState) {
        self.seq.fetch_add(1, Ordering::AcqRel);
        for j in 0..JOINTS {
            self.q[j].store(c.q[j].to_bits(), Ordering::Relaxed);
            self.dq[j].store(c.dq[j].to_bits(), Ordering::Relaxed);
            self.ddq[j].store(c.ddq[j].to_bits(), Ordering::Relaxed);
        }
        self.seq.fetch_add(1, Ordering::AcqRel);
    }

    /// Reads a consistent copy (`None` before the first store).
    pub fn load(&self) -> Option<CommandedState> {
        loop {
            let before = self.seq.load(Ordering::Acquire);
            if before == 0 {
                return None;
            }
            if before % 2 == 1 {
                std::hint::spin_loop();
                continue;
            }
            let mut c = CommandedState {
                q: [0.0; JOINTS],
                dq: [0.0; JOINTS],
                ddq: [0.0; JOINTS],
            };
            for j in 0..JOINTS {
                c.q[j] = f64::from_bits(self.q[j].load(Ordering::Relaxed));
                c.dq[j] = f64::from_bits(self.dq[j].load(Ordering::Relaxed));
                c.ddq[j] = f64::from_bits(self.ddq[j].load(Ordering::Relaxed));
            }
            if self.seq.load(Ordering::Acquire) == before {
                return Some(c);
            }
        }
    }
}

/// What the supervisor reads of one arm thread every cycle.
#[derive(Debug)]
pub struct ArmShared {
    /// Ticks run.
    pub cycles: AtomicU64,
    /// [`LoopMode`] code.
    pub mode: AtomicU8,
    /// The plan being streamed (0: none).
    pub plan_id: AtomicU64,
    /// Index of the last emitted plan sample.
    pub sample: AtomicU64,
    /// The plan and its sample in one word ([`PlanProgress`]), for the supervisor's
    /// arms-in-step check: read as two atomics, a plan id and a sample index can belong to two
    /// different plans when the thread is preempted between its two stores at a plan's start.
    pub progress: AtomicU64,
    /// The last plan streamed to its end (0: none).
    pub finished_plan_id: AtomicU64,
    /// Samples of the plan.
    pub samples: AtomicU64,
    /// The last emitted command.
    pub commanded: CommandedCell,
    /// When a new arm state was last seen (CLOCK_MONOTONIC ns; 0: never).
    pub state_seen_ns: AtomicU64,
    /// The newest arm state's error flags.
    pub error_flags: AtomicU64,
    /// Arm states that failed validation.
    pub bad_states: AtomicU64,
    /// Setpoints held back by the FCI check.
    pub prevented: AtomicU64,
    /// Stops run.
    pub stops: AtomicU64,
    /// SCHED_FIFO was granted.
    pub realtime: AtomicBool,
    /// Tick records dropped because the supervisor did not drain them in time.
    pub records_dropped: AtomicU64,
    /// Why the arm's newest state has it not following the hold, as a
    /// [`crate::rehold::NotFollowing`] code (0: it follows): the plan gate refuses plans
    /// meanwhile.
    pub not_following: AtomicU8,
    /// Recoveries the operator asked of the arm so far: the thread passes the count on to the
    /// arm process (`bilbo_shm_types::ArmRequest`).
    pub recover_requests: AtomicU64,
    /// Commands to the thread.
    pub commands: ArrayQueue<RtCommand>,
    /// Buffers coming back from the thread.
    pub returned: ArrayQueue<PlanBuffer>,
    /// Events from the thread.
    pub events: ArrayQueue<RtEvent>,
    /// Per-tick records from the thread.
    pub records: ArrayQueue<TickRecord>,
    /// Loop statistics, a few times a second.
    pub stats: ArrayQueue<LoopStatsSnapshot>,
}

/// Per-tick records buffered for the supervisor (4 s at 1 kHz).
pub const RECORD_QUEUE: usize = 4096;

impl ArmShared {
    /// A fresh, empty hand-off (allocates its queues now).
    pub fn new() -> ArmShared {
        ArmShared {
            cycles: AtomicU64::new(0),
            mode: AtomicU8::new(LoopMode::Starting.code()),
            plan_id: AtomicU64::new(0),
            sample: AtomicU64::new(0),
            progress: AtomicU64::new(PlanProgress::NONE.word()),
            finished_plan_id: AtomicU64::new(0),
            samples: AtomicU64::new(0),
            commanded: CommandedCell::default(),
            state_seen_ns: AtomicU64::new(0),
            error_flags: AtomicU64::new(0),
            bad_states: AtomicU64::new(0),
            prevented: AtomicU64::new(0),
            stops: AtomicU64::new(0),
            realtime: AtomicBool::new(false),
            records_dropped: AtomicU64::new(0),
            not_following: AtomicU8::new(0),
            recover_requests: AtomicU64::new(0),
            commands: ArrayQueue::new(4),
            returned: ArrayQueue::new(4),
            events: ArrayQueue::new(256),
            records: ArrayQueue::new(RECORD_QUEUE),
            stats: ArrayQueue::new(2),
        }
    }

    /// The loop mode.
    pub fn mode(&self) -> LoopMode {
        LoopMode::from_code(self.mode.load(Ordering::Relaxed)).unwrap_or(LoopMode::Starting)
    }
}

impl Default for ArmShared {
    fn default() -> Self {
        ArmShared::new()
    }
}

/// What both arm threads and the supervisor share.
#[derive(Debug, Default)]
pub struct Shared {
    /// The supervisor's verdict: stop both arms (read by both threads every tick).
    pub stop_requested: AtomicBool,
    /// End the threads (after the arms are at rest).
    pub exit: AtomicBool,
    /// Left, right.
    pub arms: [ArmShared; 2],
}

/// Which plan an arm thread streams and the index of its last emitted sample, packed into one
/// `u64` so the supervisor reads both in one load: the low 32 bits of the plan id (both arms get
/// the same id for a bimanual plan, and ids of plans in flight never differ by 2^32) and the
/// sample index (a plan has at most [`bilbo_shm_types::trajectory::MAX_TRAJECTORY_SAMPLES`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanProgress {
    /// Low 32 bits of the plan id; 0: no plan.
    pub plan: u32,
    /// Index of the last emitted sample of that plan.
    pub sample: u32,
}

impl PlanProgress {
    /// Not streaming a plan.
    pub const NONE: PlanProgress = PlanProgress { plan: 0, sample: 0 };

    /// `sample` of plan `plan_id` (the id's low 32 bits; a nonzero id whose low bits are 0 is
    /// kept distinct from "no plan").
    pub fn new(plan_id: u64, sample: u64) -> PlanProgress {
        let plan = match plan_id {
            0 => 0,
            id => (id as u32).max(1),
        };
        PlanProgress {
            plan,
            sample: u32::try_from(sample).unwrap_or(u32::MAX),
        }
    }

    /// The packed word.
    pub fn word(self) -> u64 {
        (u64::from(self.plan) << 32) | u64::from(self.sample)
    }

    /// The inverse of [`PlanProgress::word`].
    pub fn from_word(word: u64) -> PlanProgress {
        PlanProgress {
            plan: (word >> 32) as u32,
            sample: word as u32,
        }
    }

    /// Both arms' sample indices when both stream the same plan (the only time they can be
    /// compared), else `None`.
    pub fn in_step_pair(left: PlanProgress, right: PlanProgress) -> Option<[u64; 2]> {
        (left.plan != 0 && left.plan == right.plan)
            .then_some([u64::from(left.sample), u64::from(right.sample)])
    }
}

#[cfg(test)]
mod plan_progress_tests {
    use super::PlanProgress;

    #[test]
    fn a_word_holds_the_plan_and_the_sample() {
        let p = PlanProgress::new(42, 16_414);
        assert_eq!(PlanProgress::from_word(p.word()), p);
        assert_eq!(p.plan, 42);
        assert_eq!(p.sample, 16_414);
        assert_eq!(
            PlanProgress::from_word(PlanProgress::NONE.word()),
            PlanProgress::NONE
        );
    }

    #[test]
    fn only_the_same_plan_is_compared() {
        let left = PlanProgress::new(7, 16_414);
        // The other arm already on the next plan: not a divergence of one plan.
        assert_eq!(
            PlanProgress::in_step_pair(left, PlanProgress::new(8, 30)),
            None
        );
        assert_eq!(
            PlanProgress::in_step_pair(left, PlanProgress::new(7, 16_400)),
            Some([16_414, 16_400])
        );
        // No plan on either side is never "in step".
        assert_eq!(
            PlanProgress::in_step_pair(PlanProgress::NONE, PlanProgress::NONE),
            None
        );
    }

    #[test]
    fn a_plan_id_with_zero_low_bits_is_still_a_plan() {
        let p = PlanProgress::new(1 << 32, 3);
        assert_ne!(p.plan, 0);
        assert_eq!(PlanProgress::new(0, 0), PlanProgress::NONE);
    }
}
