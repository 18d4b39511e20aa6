//! "I am alive, and this is how I am": one per process, a few times a second.
//!
//! Each process publishes a [`Heartbeat`] every [`crate::qos::HEARTBEAT_PERIOD_NS`] on its own
//! service `<prefix>/v1/heartbeat/<process>` (not from a real-time loop: a pub/sub send
//! allocates once per loan). bilbo-control watches the planner's, perception's and the arms'
//! heartbeats and treats a stale or `fault` one as a fault of that peer. A crashed peer is also
//! seen through iceoryx2's dead-node detection; the heartbeat adds "alive but stuck" and a
//! reason.

use iceoryx2::prelude::ZeroCopySend;

use crate::codes::wire_code;
use crate::error::{Field, WireError};
use crate::{WIRE_VERSION, validate};

wire_code! {
    /// The processes of a bilbo stack.
    pub enum ProcessKind: "process kind" {
        /// bilbo-control, the daemon.
        Control = 1, "control";
        /// bilbo-planner.
        Planner = 2, "planner";
        /// bilbo-perception.
        Perception = 3, "perception";
        /// bilbo-arm for the left arm.
        ArmLeft = 4, "arm_left";
        /// bilbo-arm for the right arm.
        ArmRight = 5, "arm_right";
        /// The mocap source (NatNet, replay or sim).
        Mocap = 6, "mocap";
        /// bilboctl, the operator's CLI (while it watches or drives an episode).
        Cli = 7, "bilboctl";
    }
}

wire_code! {
    /// How a process is doing.
    pub enum HealthStatus: "health status" {
        /// Starting up (ports being created, waiting for peers).
        Starting = 1, "starting";
        /// Working normally.
        Ready = 2, "ready";
        /// Working with reduced quality (e.g. perception without a bag in view).
        Degraded = 3, "degraded";
        /// Failed; it will not do its job until restarted or recovered.
        Fault = 4, "fault";
        /// Shutting down in order.
        Stopping = 5, "stopping";
    }
}

/// One heartbeat.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::Heartbeat")]
pub struct Heartbeat {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`ProcessKind`] code of the sender.
    pub process: u8,
    /// [`HealthStatus`] code.
    pub status: u8,
    /// Zero.
    pub reserved: [u8; 2],
    /// The sender's process id (≥ 1).
    pub pid: u32,
    /// Zero.
    pub reserved2: [u8; 4],
    /// +1 per heartbeat, from 1.
    pub seq: u64,
    /// When it was sent (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
}

const _: () = assert!(size_of::<Heartbeat>() == 4 + 4 + 4 + 4 + 8 + 8);

impl Heartbeat {
    /// A heartbeat with the fixed fields filled in.
    pub fn new(process: ProcessKind, status: HealthStatus, pid: u32, seq: u64, t_ns: u64) -> Self {
        Heartbeat {
            version: WIRE_VERSION,
            process: process.code(),
            status: status.code(),
            reserved: [0; 2],
            pid,
            reserved2: [0; 4],
            seq,
            t_ns,
        }
    }

    /// Checks version, codes, pid and seq.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "Heartbeat";
        validate::version(TY, self.version)?;
        ProcessKind::decode(self.process, Field::new(TY, "process"))?;
        HealthStatus::decode(self.status, Field::new(TY, "status"))?;
        validate::reserved(Field::new(TY, "reserved"), &self.reserved)?;
        validate::reserved(Field::new(TY, "reserved2"), &self.reserved2)?;
        validate::int(
            Field::new(TY, "pid"),
            u64::from(self.pid),
            1,
            u64::from(u32::MAX),
        )?;
        validate::int(Field::new(TY, "seq"), self.seq, 1, u64::MAX)?;
        Ok(())
    }
}
