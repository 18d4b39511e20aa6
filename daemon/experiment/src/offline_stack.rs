//! The simulated stack without processes or clocks: two ideal simulated arms, the surrogate
//! bag's mocap source and perception, advanced one millisecond at a time in simulated time.
//!
//! It is the same chain the processes run, minus iceoryx2 and real time: every tick both arms
//! "measure" the joint positions they were commanded (the simulated arm follows its setpoints
//! exactly), [`SimMocap::arm_states`] takes both states and drives the bag, a frame is captured
//! at the mocap rate on a fixed grid ([`FrameClock`]) and handed to [`Perception::process`], and
//! settled metrics come from [`Perception::settled`]. Because nothing here waits on a clock, an
//! episode of a minute of simulated time runs in well under a second in a release build, and
//! the result depends only on the seed.

use bilbo_config::{BilboConfig, JOINTS};
use bilbo_metrics::BagProfile;
use bilbo_perception::Perception;
use bilbo_planner_service::codes::model_code;
use bilbo_shm_types::{
    Arm, ArmBackend, ArmMode, ArmState, SettledReply, SettledRequest, WIRE_VERSION,
};
use bilbo_sim_mocap::{BagSetup, FrameClock, FrameOutcome, InitialState, SimMocap};
use bilbo_surrogate::BagState;
use bilbo_trajectory::Joints;

use crate::error::ExperimentError;

/// One tick of the arms' loop (ns): the FCI's 1 kHz.
pub const TICK_NS: u64 = 1_000_000;
/// The mocap rate (Hz): `bilbo-sim-mocap`'s default, the paper's OptiTrack rate.
pub const MOCAP_RATE_HZ: f64 = 120.0;
/// Simulated CLOCK_MONOTONIC at the start of every episode (any value works; not 0, so nothing
/// relies on it).
const T0_NS: u64 = 1_000_000_000;
/// The reader samples both arms' blackboards this long after the tick, as the process does.
const READ_LAG_NS: u64 = 100_000;

/// Frames that went through perception, and what became of them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameCounts {
    /// Frames the source built and perception accepted.
    pub accepted: u64,
    /// Frames perception rejected (any reason).
    pub rejected: u64,
    /// Capture times at which the source had no markers, or built an invalid frame.
    pub not_sent: u64,
}

/// The arms, the bag, the mocap source and perception, in simulated time.
#[derive(Debug)]
pub struct OfflineStack {
    sim: SimMocap,
    perception: Perception,
    clock: FrameClock,
    now_ns: u64,
    seq: u64,
    q: [Joints; 2],
    robots: [u8; 2],
    request_seq: u64,
    counts: FrameCounts,
}

impl OfflineStack {
    /// Both arms at rest at `start`, holding a fresh `bag` in `state` seeded `seed`.
    ///
    /// # Errors
    /// No surrogate for the bag, or a configuration perception or the source refuses.
    pub fn new(
        config: &BilboConfig,
        profile: BagProfile,
        state: InitialState,
        seed: u64,
        start: [Joints; 2],
    ) -> Result<Self, ExperimentError> {
        let setup = BagSetup::new(&profile.name, state, seed)
            .map_err(|e| ExperimentError::Setup(format!("bag {}: {e}", profile.name)))?;
        let frames = config
            .demonstration
            .frames
            .resolve()
            .map_err(|e| ExperimentError::Setup(format!("demonstration.frames: {e}")))?;
        let sim = SimMocap::new(setup, frames, T0_NS)
            .map_err(|e| ExperimentError::Setup(format!("simulated mocap: {e}")))?;
        let perception = Perception::new(profile, config.perception.metrics.clone())
            .map_err(|e| ExperimentError::Setup(format!("perception: {e}")))?;
        let clock = FrameClock::new(MOCAP_RATE_HZ, T0_NS)
            .map_err(|e| ExperimentError::Setup(format!("mocap clock: {e}")))?;
        Ok(OfflineStack {
            sim,
            perception,
            clock,
            now_ns: T0_NS,
            seq: 0,
            q: start,
            robots: [
                model_code(config.arms.left.robot).code(),
                model_code(config.arms.right.robot).code(),
            ],
            request_seq: 0,
            counts: FrameCounts::default(),
        })
    }

    /// Simulated time now (ns).
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Seconds simulated since the start.
    pub fn elapsed_s(&self) -> f64 {
        (self.now_ns - T0_NS) as f64 * 1e-9
    }

    /// Where both arms are (left, right).
    pub fn q(&self) -> [Joints; 2] {
        self.q
    }

    /// The surrogate's state (simulated: not a measurement).
    pub fn bag_state(&self) -> BagState {
        self.sim.bag_state()
    }

    /// Frames so far.
    pub fn frame_counts(&self) -> FrameCounts {
        self.counts
    }

    fn state(&self, arm: Arm, q: Joints, previous: Joints) -> ArmState {
        let mut dq = [0.0; JOINTS];
        for j in 0..JOINTS {
            dq[j] = (q[j] - previous[j]) / (TICK_NS as f64 * 1e-9);
        }
        let moving = dq.iter().any(|v| *v != 0.0);
        ArmState {
            version: WIRE_VERSION,
            arm: arm.code(),
            mode: if moving {
                ArmMode::Moving
            } else {
                ArmMode::Idle
            }
            .code(),
            robot_model: self.robots[arm.index()],
            backend: ArmBackend::Sim.code(),
            seq: self.seq,
            t_ns: self.now_ns,
            last_setpoint_seq: self.seq,
            error_flags: 0,
            q,
            dq,
            q_commanded: q,
        }
    }

    /// One millisecond: both arms reach `q` (left, right), the source reads them, and a frame
    /// goes to perception if one is due.
    pub fn tick(&mut self, q: [Joints; 2]) {
        self.now_ns += TICK_NS;
        self.seq += 1;
        let left = self.state(Arm::Left, q[0], self.q[0]);
        let right = self.state(Arm::Right, q[1], self.q[1]);
        self.q = q;
        let read_at = self.now_ns + READ_LAG_NS;
        self.sim.arm_states(&left, &right, read_at);
        if let Some(capture) = self.clock.due(read_at) {
            match self.sim.frame(capture) {
                FrameOutcome::Frame(frame) => {
                    let frame = *frame;
                    match self.perception.process(&frame) {
                        Ok(_) => self.counts.accepted += 1,
                        Err(_) => self.counts.rejected += 1,
                    }
                }
                FrameOutcome::Empty | FrameOutcome::Rejected(_) => self.counts.not_sent += 1,
            }
        }
    }

    /// Both arms hold still for `seconds`.
    pub fn hold(&mut self, seconds: f64) {
        let ticks = (seconds * 1e9 / TICK_NS as f64).round() as u64;
        let q = self.q;
        for _ in 0..ticks {
            self.tick(q);
        }
    }

    /// Perception's answer to a settled request for `frames` frames captured at or after
    /// `since_ns`, as the daemon asks it.
    pub fn settled(&mut self, frames: u32, since_ns: u64) -> SettledReply {
        self.request_seq += 1;
        let request = SettledRequest::new(self.request_seq, frames, since_ns);
        self.perception.settled(&request).reply
    }

    /// Both arms hold still until simulated time reaches `t_ns` (at least one tick, so a
    /// caller waiting on a time already passed still moves on).
    pub fn hold_until(&mut self, t_ns: u64) {
        let q = self.q;
        self.tick(q);
        while self.now_ns < t_ns {
            self.tick(q);
        }
    }
}
