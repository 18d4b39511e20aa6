//! The wire contract of bilbo.

pub mod arm_state;
pub mod bounds;
pub(crate) mod codes;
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
pub mod text;
pub mod trajectory;
pub(crate) mod validate;

pub use arm_state::{ArmErrorFlags, ArmMode, ArmState};
pub use codes::UnknownCodeError;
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
