//! The wire contract of bilbo: every type that crosses a process boundary over iceoryx2 shared
//! memory, the service names, the shared QoS, and the validation of everything read back.
//!
//! Every bilbo process (control, planner, perception, the arms, the mocap source, bilboctl)
//! depends on this one crate, so a type, its layout and its iceoryx2 type name cannot drift
//! apart between two binaries (iceoryx2 refuses a mismatch with `IncompatibleTypes`).
//!
//! # Rules every wire type follows
//!
//! - `#[repr(C)]`, `#[derive(ZeroCopySend)]` with an explicit `#[type_name("bilbo::v1::<Name>")]`
//!   (the default name would carry this crate's path; a Python or C++ peer declares the same
//!   name), plain data only: integers, `f64`, fixed arrays, [`FixedText`].
//! - A leading `version: u32` = [`WIRE_VERSION`]; the service names carry it too (`…/v1/…`).
//! - No Rust `enum` or `bool` fields: reading an invalid byte pattern into one is undefined
//!   behaviour, and a peer can write any byte. Enums travel as `u8` codes, booleans as 0/1
//!   bytes, flag sets as `u32`/`u64`; each has a checked decoder ([`codes`]). Code 0 is never
//!   assigned, so a zeroed field is always rejected.
//! - No implicit padding: reserved bytes are explicit fields that must be zero, and every
//!   struct's size is asserted at compile time, so a ctypes or C mirror has exactly the same
//!   layout.
//! - A `validate(&self) -> Result<(), WireError>` that checks version, finiteness, plausible
//!   ranges ([`bounds`]), codes, flag bits, counts against capacities, text (UTF-8, length,
//!   zero padding) and cross-field consistency, and names type, field, element and index in the
//!   error. **Validate everything read from shared memory before using it.** Validation never
//!   allocates (proved by `tests/no_alloc.rs`), so the 1 kHz loops can use it.
//! - `Default` is a blank to fill in, not a valid message: all zeros (so `version` is 0 too), except
//!   [`MarkerFrame`] and [`BagMetricsMsg`], whose defaults carry [`WIRE_VERSION`] (and NaN
//!   metrics: the empty snapshot).
//!
//! # The services (names in [`services`], QoS in [`qos`], opening in [`open`])
//!
//! | service under `<prefix>/v1/` | pattern | payload | bytes | writer → readers |
//! |---|---|---|---|---|
//! | `trajectory` | pub/sub slice | [`BimanualSample`]`[]` + [`TrajectoryHeader`] | 224 / sample + 152 | planner → control |
//! | `arm/<arm>/setpoint` | blackboard | [`JointSetpoint`] | 2 376 | control → arm |
//! | `arm/<arm>/state` | blackboard | [`ArmState`] | 208 | arm → control |
//! | `plan` | request-response | [`PlanRequest`] → [`PlanReply`] | 176 → 288 | control, bilboctl → planner |
//! | `episode` | request-response | [`EpisodeCommand`] → [`EpisodeReply`] | 56 → 288 | bilboctl → control |
//! | `bag_metrics` | pub/sub | [`BagMetricsMsg`] | 144 | perception → control |
//! | `markers` | pub/sub | [`MarkerFrame`] | 12 320 | mocap → perception |
//! | `events` | pub/sub | [`EpisodeEvent`] | 448 | control → bilboctl |
//! | `heartbeat/<process>` | pub/sub | [`Heartbeat`] | 32 | each process → control |
//! | `settled` | request-response | [`SettledRequest`] → [`SettledReply`] | 24 → 168 | control, bilboctl → perception |
//! | `status` | blackboard | [`ControlStatus`] | 696 | control → bilboctl |
//!
//! Per-tick data (setpoints, arm states) goes through blackboards because a blackboard update
//! makes no heap allocation and no syscall, while every pub/sub loan allocates once in iceoryx2
//! 0.10 (`docs/shared-memory.md`). Each arm has its own setpoint and state
//! blackboard: a blackboard has exactly one writer port, and each arm is driven by its own
//! real-time thread (and ipc ports are `!Send`), so one service per arm keeps one writer per
//! thread.
//!
//! # How much shared memory
//!
//! The trajectory segment dominates: [`qos::TRAJECTORY`] preallocates 8 chunks of
//! [`MAX_TRAJECTORY_SAMPLES`] samples, about 54 MB apparent (pages are touched lazily, so
//! resident memory is what was written). `/dev/shm` must hold at least ~60 MB per stack
//! (Docker's 64 MB default is too tight). `docs/shared-memory.md` has the measured sizes;
//! `cargo test -p bilbo-shm-types --test trajectory_slice --test shm_budget -- --nocapture`
//! prints them.
//!
//! # Python and other languages
//!
//! A `ctypes.Structure` with the same fields in the same order and a static
//! `type_name()` returning `"bilbo::v1::<Name>"` reads these types (`clients/python`). For
//! the trajectory slice, iceoryx2 0.10.0's Python `Slice.len()` returns bytes, not elements
//! (#1533): take the count from [`TrajectoryHeader::samples`] and build the array over the
//! payload pointer.
//!
//! # Isolation
//!
//! Service names live under a prefix ([`ServiceNames::new`]), so two stacks on one host never
//! see each other's services; iceoryx2 domains ([`domain`]: `global.prefix`, `root-path`)
//! isolate everything, which is what tests use (one domain per test, cleaned up after).

pub mod arm_request;
pub mod arm_state;
pub mod bounds;
pub mod codes;
pub mod domain;
pub mod episode;
pub mod error;
pub mod heartbeat;
pub mod markers;
pub mod method;
pub mod metrics;
pub mod open;
pub mod plan;
pub mod qos;
pub mod robot;
pub mod services;
pub mod setpoint;
pub mod settled;
pub mod status;
pub mod text;
pub mod trajectory;
pub(crate) mod validate;

pub use arm_request::ArmRequest;
pub use arm_state::{ArmErrorFlags, ArmMode, ArmState};
pub use codes::{UnknownCodeError, WireCode};
pub use episode::{
    CommandCode, EpisodeCommand, EpisodeEvent, EpisodeMode, EpisodePhase, EpisodeReply,
    EpisodeStage, EventKind, InitialState, ReplyStatus,
};
pub use error::{Field, WireError};
pub use heartbeat::{HealthStatus, Heartbeat, ProcessKind};
pub use markers::{MAX_MARKERS, MarkerFrame, MarkerSource};
pub use method::{MethodCode, PlanKind};
pub use metrics::{BagMetricsMsg, Metric, MetricValidity, MetricsModeCode, MetricsStatus};
pub use plan::{PlanReply, PlanRequest, PlanStatus};
pub use robot::{Arm, ArmBackend, RobotModelCode};
pub use services::ServiceNames;
pub use setpoint::JointSetpoint;
pub use settled::{MAX_SETTLED_FRAMES, SettledReply, SettledRequest, SettledStatus};
pub use status::{ArmLoopStatus, ControlStatus, LatencySummary, LoopMode};
pub use text::{FixedText, Name, Text};
pub use trajectory::{
    BimanualSample, MAX_TRAJECTORY_SAMPLES, TrajectoryFlags, TrajectoryHeader, validate_trajectory,
};

/// Joints per arm.
pub const JOINTS: usize = 7;
/// One value per joint, joint 1 first.
pub type Joints = [f64; JOINTS];
/// The wire version every message carries in its leading `version` field and every service
/// name carries as `v1`. Bump it on any layout or meaning change.
pub const WIRE_VERSION: u32 = 1;
