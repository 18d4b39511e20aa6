//! Every bilbo service name, built in one place from a configurable prefix.
//!
//! Two independent isolation mechanisms exist, for two different needs:
//!
//! - **The service-name prefix** (this module, e.g. `bilbo` → `bilbo/v1/trajectory`) separates
//!   two stacks that share one iceoryx2 domain on one host (e.g. two robot cells, or a
//!   simulation next to the real stack): each sees only its own services, and tools such as
//!   `iox2 service list` show both.
//! - **The iceoryx2 domain** ([`crate::domain`]: `global.prefix`, optionally `root-path`)
//!   separates everything, including node listing and dead-node cleanup. Tests use a unique
//!   domain each so they can run in parallel (`docs/shared-memory.md`).
//!
//! The `v1` segment is [`crate::WIRE_VERSION`]: a build that speaks another wire version does
//! not even find the services, instead of failing on `IncompatibleTypes`. A companion event
//! service (wake-up) uses the *same* name as its data service: iceoryx2 identifies a service by
//! name and messaging pattern together (`docs/shared-memory.md`).

use iceoryx2::prelude::ServiceName;
use iceoryx2::service::service_name::ServiceNameError;

use crate::heartbeat::ProcessKind;
use crate::robot::Arm;

/// Longest accepted prefix, in bytes (iceoryx2 names may be 255 bytes long; the longest suffix
/// here is 30).
pub const MAX_PREFIX_LEN: usize = 64;

/// Why a prefix cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PrefixError {
    /// Empty.
    #[error("the service prefix must not be empty")]
    Empty,
    /// Too long.
    #[error(
        "the service prefix {prefix:?} is {len} bytes long; at most {MAX_PREFIX_LEN} are allowed"
    )]
    TooLong {
        /// The prefix.
        prefix: String,
        /// Its length.
        len: usize,
    },
    /// A character outside `[A-Za-z0-9_.-]` and `/`.
    #[error(
        "the service prefix {prefix:?} contains {found:?}; allowed are A-Z a-z 0-9 _ . - and / between segments"
    )]
    BadCharacter {
        /// The prefix.
        prefix: String,
        /// The first bad character.
        found: char,
    },
    /// An empty segment (leading, trailing or doubled `/`).
    #[error(
        "the service prefix {prefix:?} has an empty segment (leading, trailing or doubled '/')"
    )]
    EmptySegment {
        /// The prefix.
        prefix: String,
    },
    /// iceoryx2 rejected the resulting name (should not happen for a valid prefix).
    #[error("iceoryx2 rejects the service name {name:?}: {source}")]
    Rejected {
        /// The full name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: ServiceNameError,
    },
}

/// Checks a prefix (service-name prefix or iceoryx2 domain prefix share these rules, except
/// that a domain prefix has no `/`).
pub(crate) fn check_prefix(prefix: &str, allow_slash: bool) -> Result<(), PrefixError> {
    if prefix.is_empty() {
        return Err(PrefixError::Empty);
    }
    if prefix.len() > MAX_PREFIX_LEN {
        return Err(PrefixError::TooLong {
            prefix: prefix.to_owned(),
            len: prefix.len(),
        });
    }
    if let Some(found) = prefix.chars().find(|&c| {
        !(c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-') || (allow_slash && c == '/'))
    }) {
        return Err(PrefixError::BadCharacter {
            prefix: prefix.to_owned(),
            found,
        });
    }
    if prefix
        .split('/')
        .any(|s| s.is_empty() || s == "." || s == "..")
    {
        return Err(PrefixError::EmptySegment {
            prefix: prefix.to_owned(),
        });
    }
    Ok(())
}

/// All service names of one bilbo stack.
#[derive(Debug, Clone)]
pub struct ServiceNames {
    prefix: String,
    trajectory: ServiceName,
    setpoint: [ServiceName; 2],
    arm_state: [ServiceName; 2],
    plan: ServiceName,
    episode: ServiceName,
    bag_metrics: ServiceName,
    markers: ServiceName,
    events: ServiceName,
    settled: ServiceName,
    status: ServiceName,
    heartbeat: Vec<ServiceName>,
}

/// The default prefix of a production stack.
pub const DEFAULT_PREFIX: &str = "bilbo";

impl ServiceNames {
    /// The names under `prefix` (e.g. `"bilbo"` → `"bilbo/v1/trajectory"`).
    pub fn new(prefix: &str) -> Result<Self, PrefixError> {
        check_prefix(prefix, true)?;
        let base = format!("{prefix}/v{}", crate::WIRE_VERSION);
        let name = |suffix: &str| {
            let full = format!("{base}/{suffix}");
            ServiceName::new(&full).map_err(|source| PrefixError::Rejected {
                name: full.clone(),
                source,
            })
        };
        let per_arm = |what: &str| -> Result<[ServiceName; 2], PrefixError> {
            Ok([
                name(&format!("arm/{}/{what}", Arm::Left.name()))?,
                name(&format!("arm/{}/{what}", Arm::Right.name()))?,
            ])
        };
        Ok(ServiceNames {
            prefix: prefix.to_owned(),
            trajectory: name("trajectory")?,
            setpoint: per_arm("setpoint")?,
            arm_state: per_arm("state")?,
            plan: name("plan")?,
            episode: name("episode")?,
            bag_metrics: name("bag_metrics")?,
            markers: name("markers")?,
            events: name("events")?,
            settled: name("settled")?,
            status: name("status")?,
            heartbeat: ProcessKind::ALL
                .iter()
                .map(|p| name(&format!("heartbeat/{}", p.name())))
                .collect::<Result<_, _>>()?,
        })
    }

    /// The prefix these names were built from.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Whole trajectories (pub/sub, `[BimanualSample]` + `TrajectoryHeader`).
    pub fn trajectory(&self) -> &ServiceName {
        &self.trajectory
    }

    /// One arm's per-tick setpoint (blackboard, `JointSetpoint`).
    pub fn setpoint(&self, arm: Arm) -> &ServiceName {
        &self.setpoint[arm.index()]
    }

    /// One arm's per-tick state (blackboard, `ArmState`).
    pub fn arm_state(&self, arm: Arm) -> &ServiceName {
        &self.arm_state[arm.index()]
    }

    /// Plan requests (request-response, `PlanRequest` → `PlanReply`).
    pub fn plan(&self) -> &ServiceName {
        &self.plan
    }

    /// Episode commands (request-response, `EpisodeCommand` → `EpisodeReply`).
    pub fn episode(&self) -> &ServiceName {
        &self.episode
    }

    /// Bag metrics (pub/sub, `BagMetricsMsg`).
    pub fn bag_metrics(&self) -> &ServiceName {
        &self.bag_metrics
    }

    /// Marker frames (pub/sub, `MarkerFrame`).
    pub fn markers(&self) -> &ServiceName {
        &self.markers
    }

    /// Episode events (pub/sub, `EpisodeEvent`).
    pub fn events(&self) -> &ServiceName {
        &self.events
    }

    /// Settled-metrics requests (request-response, `SettledRequest` → `SettledReply`).
    pub fn settled(&self) -> &ServiceName {
        &self.settled
    }

    /// The control's status report (blackboard, `ControlStatus`).
    pub fn status(&self) -> &ServiceName {
        &self.status
    }

    /// One process's heartbeat (pub/sub, `Heartbeat`).
    pub fn heartbeat(&self, process: ProcessKind) -> &ServiceName {
        // ProcessKind codes are 1..=ALL.len() in order (checked by a test).
        &self.heartbeat[process.code() as usize - 1]
    }

    /// Every name with the messaging pattern it is used with (for listings and checks).
    pub fn all(&self) -> Vec<(&'static str, &ServiceName)> {
        let mut v = vec![
            ("publish_subscribe", &self.trajectory),
            ("blackboard", &self.setpoint[0]),
            ("blackboard", &self.setpoint[1]),
            ("blackboard", &self.arm_state[0]),
            ("blackboard", &self.arm_state[1]),
            ("request_response", &self.plan),
            ("request_response", &self.episode),
            ("publish_subscribe", &self.bag_metrics),
            ("publish_subscribe", &self.markers),
            ("publish_subscribe", &self.events),
            ("request_response", &self.settled),
            ("blackboard", &self.status),
        ];
        v.extend(self.heartbeat.iter().map(|n| ("publish_subscribe", n)));
        v
    }
}
