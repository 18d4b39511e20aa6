//! `/trajectory`: one message per plan the control accepted.

use bilbo_shm_types::{MethodCode, PlanKind, RobotModelCode, TrajectoryFlags, TrajectoryHeader};
use bilbo_trajectory::verify::Peaks;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::codes::name_of;

/// Peak |value| / limit per joint of one arm (1 = at the limit), as the verifier reports them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct PeakRatios {
    /// Position (fraction of the half-range from the centre).
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub position: [f64; 7],
    /// Velocity.
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub velocity: [f64; 7],
    /// Acceleration.
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub acceleration: [f64; 7],
    /// Jerk.
    #[serde(with = "crate::nullable::array")]
    #[schemars(with = "[Option<f64>; 7]")]
    pub jerk: [f64; 7],
}

impl From<&Peaks> for PeakRatios {
    fn from(p: &Peaks) -> Self {
        PeakRatios {
            position: p.position,
            velocity: p.velocity,
            acceleration: p.acceleration,
            jerk: p.jerk,
        }
    }
}

impl PeakRatios {
    /// The largest ratio over joints and quantities.
    pub fn max(&self) -> f64 {
        [self.position, self.velocity, self.acceleration, self.jerk]
            .iter()
            .flatten()
            .copied()
            .fold(0.0, f64::max)
    }
}

/// Both arms' peaks.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ArmPeaks {
    /// Left arm.
    pub left: PeakRatios,
    /// Right arm.
    pub right: PeakRatios,
}

/// An accepted plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlanRecord {
    /// When the control accepted it (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The planner's id.
    pub plan_id: u64,
    /// The request it answers.
    pub request_id: u64,
    /// `dynamic_primitive` or `refinement_step`.
    pub kind: String,
    /// `none`, `tau`, `tc`, `opt`, `linear`.
    pub method: String,
    /// Samples at 1 kHz.
    pub samples: u32,
    /// Duration (s): (samples − 1) · 1 ms.
    pub duration_s: f64,
    /// The robot model the left half was verified for.
    pub robot_left: String,
    /// The robot model the right half was verified for.
    pub robot_right: String,
    /// The planner ran the verifier too (the control always does before accepting).
    pub planner_verified: bool,
    /// The control's verification peaks, per arm.
    pub peaks: Option<ArmPeaks>,
}

impl PlanRecord {
    /// The record of an accepted plan: its header, and the peaks of the control's own
    /// verification of each arm (`None` if not computed).
    pub fn new(t_ns: u64, header: &TrajectoryHeader, peaks: Option<[&Peaks; 2]>) -> Self {
        PlanRecord {
            t_ns,
            plan_id: header.plan_id,
            request_id: header.request_id,
            kind: name_of::<PlanKind>(header.kind),
            method: name_of::<MethodCode>(header.method),
            samples: header.samples,
            duration_s: header.duration_ns() as f64 * 1e-9,
            robot_left: name_of::<RobotModelCode>(header.robot_left),
            robot_right: name_of::<RobotModelCode>(header.robot_right),
            planner_verified: header.flags & TrajectoryFlags::VERIFIED.bits() != 0,
            peaks: peaks.map(|[l, r]| ArmPeaks {
                left: l.into(),
                right: r.into(),
            }),
        }
    }
}
