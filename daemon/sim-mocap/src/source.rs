//! The simulated-bag mocap source without its ports: arm states in, marker frames out.
//!
//! [`SimMocap`] is everything the `bilbo-sim-mocap` process does except talking to iceoryx2 and
//! keeping time: the process reads both arms' state blackboards every millisecond and hands
//! them to [`SimMocap::arm_states`], asks [`SimMocap::frame`] for a frame at each capture time
//! of the mocap rate and publishes what it gets, passes every episode event to
//! [`SimMocap::episode_event`], and sends [`SimMocap::health`] as its heartbeat. All times are
//! parameters (CLOCK_MONOTONIC ns in the process), so the whole chain is tested here without
//! processes or clocks.
//!
//! The bag is the surrogate of `bilbo-surrogate` — **not a physics simulation** — driven by the
//! grippers the arms actually executed: each new common instant of the two arms' measured
//! joint positions ([`crate::GripperPairing`]) goes through forward kinematics into
//! [`SurrogateBag::observe_grippers`], at the arms' measurement stamps.

use bilbo_demonstration::Frames;
use bilbo_shm_types::{Arm, ArmState, HealthStatus, MAX_MARKERS, MarkerFrame, WireError};
use bilbo_surrogate::{BagState, SurrogateBag};

use crate::arm_track::{ArmCounts, ArmTrack, Offer};
use crate::episode::{EpisodeWatch, EventDecision};
use crate::error::SimMocapError;
use crate::frame::{FrameAssembler, FrameRejection};
use crate::grippers::{GripperObservation, GripperPairing};
use crate::health::health;
use crate::setup::BagSetup;

/// What the source did so far (besides the per-arm [`ArmCounts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SourceCounts {
    /// Gripper observations fed to the bag.
    pub observations: u64,
    /// Frames built and valid (handed out to be sent).
    pub frames_built: u64,
    /// Frame times at which the bag had no markers yet (before the grippers were observed).
    pub frames_empty: u64,
    /// Frames that failed the wire checks (not sent).
    pub frames_rejected: u64,
    /// Episode events that failed validation.
    pub events_invalid: u64,
    /// Times the bag was replaced by a fresh one (episode starts).
    pub resets: u64,
    /// Resets that failed (the bag was kept).
    pub resets_failed: u64,
}

/// What one read of both arms' blackboards did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmIntake {
    /// The left arm's state.
    pub left: Offer,
    /// The right arm's state.
    pub right: Offer,
    /// The grippers at a new instant went to the bag.
    pub observed: Option<GripperObservation>,
}

/// A frame time's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrameOutcome<'a> {
    /// A valid frame to send.
    Frame(&'a MarkerFrame),
    /// No markers: the grippers were not observed yet, so the bag is nowhere.
    Empty,
    /// The frame failed the wire checks and must not be sent.
    Rejected(FrameRejection),
}

/// What an episode event did.
#[derive(Debug, Clone, PartialEq)]
pub enum EventOutcome {
    /// A fresh bag for the episode that started.
    Reset {
        /// The episode.
        episode_id: u64,
        /// Its bag's seed.
        seed: u64,
    },
    /// Nothing for the bag.
    Ignored,
    /// The event failed validation (skipped).
    Invalid(WireError),
    /// A fresh bag could not be made (the old one is kept).
    ResetFailed(SimMocapError),
}

/// The simulated-bag mocap source (pure: time is a parameter of every call).
#[derive(Debug)]
pub struct SimMocap {
    setup: BagSetup,
    frames: Frames,
    epoch_ns: u64,
    bag: SurrogateBag,
    bag_episode: u64,
    watch: EpisodeWatch,
    left: ArmTrack,
    right: ArmTrack,
    pairing: GripperPairing,
    last_observation: Option<GripperObservation>,
    points: Vec<[f64; 3]>,
    assembler: FrameAssembler,
    counts: SourceCounts,
}

/// The most markers one frame of the bag can carry: every marker plus one outlier.
fn max_markers(setup: &BagSetup) -> usize {
    let m = &setup.params().markers;
    m.rim + m.inside_rim + m.bottom + 1
}

impl SimMocap {
    /// A source of `setup`'s bag (episode 0's, seeded `setup.seed()`), the arms' bases placed
    /// by `frames` (`config.demonstration.frames.resolve()`), its bag time counted from
    /// `epoch_ns` (any CLOCK_MONOTONIC time near the start; it only keeps the seconds the bag
    /// sees small and precise).
    pub fn new(setup: BagSetup, frames: Frames, epoch_ns: u64) -> Result<Self, SimMocapError> {
        let markers = max_markers(&setup);
        if markers > MAX_MARKERS {
            return Err(SimMocapError::TooManyMarkers {
                bag: setup.bag_name().to_owned(),
                markers,
                capacity: MAX_MARKERS,
            });
        }
        let bag = setup.bag_for_episode(0)?;
        Ok(SimMocap {
            setup,
            frames,
            epoch_ns,
            bag,
            bag_episode: 0,
            watch: EpisodeWatch::new(),
            left: ArmTrack::new(Arm::Left),
            right: ArmTrack::new(Arm::Right),
            pairing: GripperPairing::new(),
            last_observation: None,
            points: Vec::with_capacity(markers),
            assembler: FrameAssembler::new(),
            counts: SourceCounts::default(),
        })
    }

    /// Seconds of bag time at `t_ns`.
    fn seconds(&self, t_ns: u64) -> f64 {
        (i128::from(t_ns) - i128::from(self.epoch_ns)) as f64 * 1e-9
    }

    /// One read of both arms' blackboards at `now_ns`: new valid states are taken, and the
    /// grippers at the newest instant both arms cover go to the bag.
    pub fn arm_states(&mut self, left: &ArmState, right: &ArmState, now_ns: u64) -> ArmIntake {
        let l = self.left.offer(left, now_ns);
        let r = self.right.offer(right, now_ns);
        let observed = self.pairing.next(&self.left, &self.right, &self.frames);
        if let Some(o) = observed {
            self.bag
                .observe_grippers(self.seconds(o.t_ns), o.left, o.right);
            self.last_observation = Some(o);
            self.counts.observations += 1;
        }
        ArmIntake {
            left: l,
            right: r,
            observed,
        }
    }

    /// The frame captured at `t_ns`: the bag's markers then (mocap frame, Y up), numbered,
    /// stamped `t_ns`, marked as simulated, and checked.
    pub fn frame(&mut self, t_ns: u64) -> FrameOutcome<'_> {
        let t_s = self.seconds(t_ns);
        if self.bag.markers(t_s, &mut self.points) == 0 {
            self.counts.frames_empty += 1;
            return FrameOutcome::Empty;
        }
        match self.assembler.assemble(t_ns, &self.points) {
            Ok(frame) => {
                self.counts.frames_built += 1;
                FrameOutcome::Frame(frame)
            }
            Err(e) => {
                self.counts.frames_rejected += 1;
                FrameOutcome::Rejected(e)
            }
        }
    }

    /// One event from the episode events service: an episode start replaces the bag with a
    /// fresh one of the same kind, seeded for that episode, held by the grippers where they
    /// were last observed ([`crate::episode`]).
    pub fn episode_event(&mut self, event: &bilbo_shm_types::EpisodeEvent) -> EventOutcome {
        let start = match self.watch.decide(event) {
            EventDecision::Reset(start) => start,
            EventDecision::Ignore => return EventOutcome::Ignored,
            EventDecision::Invalid(e) => {
                self.counts.events_invalid += 1;
                return EventOutcome::Invalid(e);
            }
        };
        let mut bag = match self.setup.bag_for_episode(start.episode_id) {
            Ok(bag) => bag,
            Err(e) => {
                self.counts.resets_failed += 1;
                return EventOutcome::ResetFailed(e);
            }
        };
        if let Some(o) = self.last_observation {
            bag.observe_grippers(self.seconds(o.t_ns), o.left, o.right);
        }
        self.bag = bag;
        self.bag_episode = start.episode_id;
        self.counts.resets += 1;
        EventOutcome::Reset {
            episode_id: start.episode_id,
            seed: self.setup.seed_for_episode(start.episode_id),
        }
    }

    /// The heartbeat's status at `now_ns` ([`mod@crate::health`]).
    pub fn health(&self, now_ns: u64) -> HealthStatus {
        health(
            self.counts.frames_built,
            self.left.is_fresh(now_ns),
            self.right.is_fresh(now_ns),
        )
    }

    /// The bag's state now (a surrogate's state, not a measurement).
    pub fn bag_state(&self) -> BagState {
        self.bag.state()
    }

    /// The episode the current bag belongs to (0: before any episode).
    pub fn episode_id(&self) -> u64 {
        self.bag_episode
    }

    /// The bag's setup.
    pub fn setup(&self) -> &BagSetup {
        &self.setup
    }

    /// One arm's track.
    pub fn arm(&self, arm: Arm) -> &ArmTrack {
        match arm {
            Arm::Left => &self.left,
            Arm::Right => &self.right,
        }
    }

    /// One arm's read counts.
    pub fn arm_counts(&self, arm: Arm) -> ArmCounts {
        self.arm(arm).counts()
    }

    /// The grippers last fed to the bag.
    pub fn last_observation(&self) -> Option<GripperObservation> {
        self.last_observation
    }

    /// What the source did so far.
    pub fn counts(&self) -> SourceCounts {
        self.counts
    }
}
