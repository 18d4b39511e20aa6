//! Episode recordings: every episode to one MCAP file that stays readable when the process is
//! killed (`docs/architecture.md`, "Invariants"), and the reports rendered from them.
//!
//! - [`Recorder`] writes a recording from the control's non-real-time recorder thread: the wire
//!   types of bilbo-shm-types (setpoints, arm states, marker frames, bag metrics, episode
//!   events) and this crate's own records ([`Decision`], [`Outcome`], [`Fault`],
//!   [`PlanRecord`]), as JSON messages with JSON-schema schemas (Foxglove shows them), log
//!   time = the message's CLOCK_MONOTONIC `t_ns`; the episode ([`EpisodeInfo`]) as metadata and
//!   the configuration as a TOML attachment. Flush policy and compression: [`options`].
//! - [`read_recording`] reads one back, also one without summary and footer (a killed writer):
//!   truncation is a [`ReadWarning`], not an error ([`reader`]).
//! - [`report::render`] turns recordings into the paper's figures and a markdown summary.
//!
//! | topic | record | rate |
//! |---|---|---|
//! | `/arm/left/setpoint`, `/arm/right/setpoint` | [`SetpointRecord`] | 1 kHz |
//! | `/arm/left/state`, `/arm/right/state` | [`ArmStateRecord`] | 1 kHz |
//! | `/markers` | [`MarkerFrameRecord`] | mocap rate |
//! | `/bag_metrics` | [`BagMetricsRecord`] | mocap rate |
//! | `/episode/events` | [`EpisodeEventRecord`] (wire events, decisions, outcome) | per event |
//! | `/faults` | [`Fault`] | per fault |
//! | `/trajectory` | [`PlanRecord`] | per accepted plan |
//!
//! Pure library: no threads, no clock (every time is a parameter), no IPC.
//!
//! # In the control daemon's recorder thread
//!
//! ```no_run
//! # use bilbo_recording::*;
//! # fn now_ns() -> u64 { 0 }
//! # let (info, config): (EpisodeInfo, bilbo_config::BilboConfig) = todo!();
//! # let drained: Vec<(bilbo_shm_types::Arm, bilbo_shm_types::JointSetpoint)> = vec![];
//! let path = std::path::Path::new("episode-3.mcap");
//! let mut rec = Recorder::create(path, &info, &config, RecorderOptions::default(), now_ns())?;
//! for (arm, setpoint) in &drained {
//!     // …everything the ring delivered: setpoints, states, frames, metrics, events…
//!     rec.setpoint(*arm, setpoint)?;
//! }
//! rec.flush_if_due(now_ns())?; // at least every flush_interval_ns
//! // …at the end of the episode:
//! // rec.outcome(&outcome)?;
//! rec.finish()?;
//! # Ok::<(), RecordError>(())
//! ```
//!
//! A recorder dropped without [`Recorder::finish`] (an unwinding panic) still writes the
//! summary and footer (the mcap writer finishes on drop); a killed process leaves a file that
//! [`read_recording`] reads up to the last flush.

pub(crate) mod codes;
pub mod error;
pub mod nullable;
pub mod options;
pub mod reader;
pub mod recorder;
pub mod records;
pub mod report;
pub mod topics;

pub use error::{ReadError, RecordError};
pub use options::{Compression, RecorderOptions};
pub use reader::{ReadWarning, Recording, read_recording};
pub use recorder::{CONFIG_ATTACHMENT, Recorder, RecorderStats};
pub use records::{
    ArmPeaks, ArmStateRecord, BagMetricsRecord, Decision, EpisodeEventRecord, EpisodeInfo, Fault,
    MarkerFrameRecord, Observation, Outcome, OutcomeResult, PeakRatios, PlanRecord, SetpointRecord,
    Targets,
};
pub use topics::Topic;
