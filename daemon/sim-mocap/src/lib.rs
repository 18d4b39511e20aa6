//! The simulated-bag mocap source: a surrogate bag held by the two simulated (or real) arms,
//! published as marker frames on `<prefix>/v1/markers` exactly as a NatNet source publishes
//! them, so bilbo-perception cannot tell the difference.
//!
//! **The bag is a surrogate, not a physics simulation** (`bilbo-surrogate`, `docs/surrogate.md`):
//! a seeded state model whose responses have the right direction — a faster, harder fling opens
//! it more, a soft rim collapses after it, the gripper distance sets the opening's elongation —
//! and nothing it shows is evidence about real bags.
//!
//! # What drives the bag
//!
//! The arms' *published* states, not the commands: every millisecond the process reads both
//! arms' state blackboards; each new, valid state is kept with its measurement stamp
//! ([`ArmTrack`]); the two arms are paired at one instant ([`GripperPairing`]: the newer arm is
//! interpolated to the older arm's stamp, so two loops out of phase do not put their phase
//! difference into the speeds), their measured `q` goes through forward kinematics into the
//! world frame (`bilbo_surrogate::tcp_positions_world` with the configuration's frames) and
//! into `SurrogateBag::observe_grippers`, timed by the stamp (CLOCK_MONOTONIC). A stopped,
//! slowed or silent arm shows in the bag.
//!
//! # What comes out
//!
//! At the mocap rate, on a fixed capture grid ([`FrameClock`]), one [`MarkerFrame`] of the
//! bag's markers (mocap frame, Y up), numbered +1 per frame, stamped with its capture time,
//! source [`MarkerSource::Sim`], checked with [`MarkerFrame::validate`] before it is sent
//! ([`FrameAssembler`]; a failing frame is counted, not sent).
//!
//! # Episodes
//!
//! Each episode starts from a fresh bag of the configured kind and state, seeded `seed +
//! episode_id` ([`EpisodeWatch`], [`BagSetup::bag_for_episode`]): the episode events do not say
//! which bag an episode uses, so the source keeps the one it was started with.
//!
//! # Health
//!
//! Starting until the first frame, Ready while publishing with both arms fresh, Degraded while
//! either arm's newest state is older than [`STALE_ARM_STATE_NS`] ([`mod@health`]).
//!
//! This library is pure (no IPC, no threads, no clocks; time is a parameter): [`SimMocap`] is
//! the whole source without its ports, and `src/bin/bilbo-sim-mocap.rs` is the thin process
//! around it (README.md of this crate).
//!
//! [`MarkerFrame`]: bilbo_shm_types::MarkerFrame
//! [`MarkerFrame::validate`]: bilbo_shm_types::MarkerFrame::validate
//! [`MarkerSource::Sim`]: bilbo_shm_types::MarkerSource::Sim

mod arm_track;
pub mod episode;
mod error;
mod frame;
mod frame_clock;
mod grippers;
pub mod health;
mod setup;
mod source;

pub use arm_track::{
    ArmCounts, ArmTrack, FUTURE_TOLERANCE_NS, Offer, QUADRATIC_SPAN_NS, RECENT_STATES,
    STALE_ARM_STATE_NS, TimedJoints,
};
pub use episode::{EpisodeStart, EpisodeWatch, EventDecision};
pub use error::SimMocapError;
pub use frame::{FrameAssembler, FrameRejection};
pub use frame_clock::{FrameClock, MAX_RATE_HZ, MIN_RATE_HZ};
pub use grippers::{GripperObservation, GripperPairing, MAX_ARM_SKEW_NS};
pub use health::health;
pub use setup::BagSetup;
pub use source::{ArmIntake, EventOutcome, FrameOutcome, SimMocap, SourceCounts};

/// Re-exported: the initial states of a bag.
pub use bilbo_surrogate::InitialState;
