//! A whole bimanual trajectory, published once as one zero-copy slice sample.
//!
//! bilbo-planner publishes each plan on `<prefix>/v1/trajectory`, a slice service
//! `publish_subscribe::<[BimanualSample]>()` with [`TrajectoryHeader`] as the user header: one
//! loan (one allocation) per *plan*, none per tick (`docs/shared-memory.md`). The publisher
//! is created with `initial_max_slice_len(MAX_TRAJECTORY_SAMPLES)` and
//! `AllocationStrategy::Static`, so the data segment is sized once and never reallocated (a
//! reallocating strategy can lose the sample a subscriber has not mapped yet; iceoryx2 FAQ
//! "Losing Dynamic Data"). bilbo-control keeps the accepted sample borrowed for the whole
//! episode; it stays readable even if the planner dies.
//!
//! [`validate_trajectory`] checks the header against the slice actually received; the FCI-exact
//! limit check (`bilbo-trajectory`'s verifier) comes after it and is not this crate's job.
//!
//! Python readers: `Slice.len()` of iceoryx2 0.10.0 returns bytes, not elements (#1533); use
//! [`TrajectoryHeader::samples`] (or the sample header's `number_of_elements`).

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::{MAX_ABS_DQ, MAX_ABS_Q};
use crate::codes::wire_flags;
use crate::error::{Field, WireError};
use crate::method::{MethodCode, PlanKind};
use crate::robot::RobotModelCode;
use crate::{JOINTS, Joints, WIRE_VERSION, validate};

/// The longest trajectory: 30 s at 1 kHz. It sizes every trajectory publisher's shared memory
/// (`MAX_TRAJECTORY_SAMPLES × 224 B = 6.72 MB` per chunk).
pub const MAX_TRAJECTORY_SAMPLES: usize = 30_000;
/// The shortest trajectory: a motion has a start and an end.
pub const MIN_TRAJECTORY_SAMPLES: usize = 2;
/// The only sample period accepted: the Franka controller's 1 ms (`docs/fci.md`). A different
/// `dt_ns` would silently change the speed of every motion, so it is an error, not a parameter.
pub const TRAJECTORY_DT_NS: u64 = 1_000_000;

/// One 1 ms sample of both arms.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::BimanualSample")]
pub struct BimanualSample {
    /// Left arm positions (rad).
    pub q_left: Joints,
    /// Left arm velocities (rad/s).
    pub dq_left: Joints,
    /// Right arm positions (rad).
    pub q_right: Joints,
    /// Right arm velocities (rad/s).
    pub dq_right: Joints,
}

const _: () = assert!(size_of::<BimanualSample>() == 4 * 56);

impl BimanualSample {
    /// Finite, plausible values; errors name the sample `element`, the field and the joint.
    pub fn validate(&self, element: usize) -> Result<(), WireError> {
        const TY: &str = "BimanualSample";
        let f = |name| Field::new(TY, name).in_element(element);
        validate::joints(f("q_left"), &self.q_left, MAX_ABS_Q)?;
        validate::joints(f("dq_left"), &self.dq_left, MAX_ABS_DQ)?;
        validate::joints(f("q_right"), &self.q_right, MAX_ABS_Q)?;
        validate::joints(f("dq_right"), &self.dq_right, MAX_ABS_DQ)?;
        Ok(())
    }
}

wire_flags! {
    /// Properties of a trajectory the planner vouches for.
    pub struct TrajectoryFlags(u32) {
        /// The planner ran the FCI-exact verifier on the 1 kHz grid and it passed (the control
        /// verifies again before accepting; this flag only says the planner did too).
        VERIFIED = 0, "verified";
    }
}

/// The user header of a trajectory sample: what the slice is and where it starts.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::TrajectoryHeader")]
pub struct TrajectoryHeader {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Number of samples; must equal the slice length.
    pub samples: u32,
    /// The planner's id of this plan (≥ 1, unique per planner run).
    pub plan_id: u64,
    /// Sample period; must be [`TRAJECTORY_DT_NS`].
    pub dt_ns: u64,
    /// The [`crate::PlanRequest`] this plan answers (≥ 1).
    pub request_id: u64,
    /// Left arm start pose (rad); equal to the first sample's `q_left`.
    pub start_left: Joints,
    /// Right arm start pose (rad); equal to the first sample's `q_right`.
    pub start_right: Joints,
    /// [`TrajectoryFlags`] bits.
    pub flags: u32,
    /// [`PlanKind`] code.
    pub kind: u8,
    /// [`MethodCode`] code.
    pub method: u8,
    /// [`RobotModelCode`] the left half was verified for.
    pub robot_left: u8,
    /// [`RobotModelCode`] the right half was verified for.
    pub robot_right: u8,
}

const _: () = assert!(size_of::<TrajectoryHeader>() == 4 + 4 + 3 * 8 + 2 * 56 + 4 + 4);

impl TrajectoryHeader {
    /// The motion's duration (ns): `(samples − 1) · dt_ns`.
    pub fn duration_ns(&self) -> u64 {
        u64::from(self.samples.saturating_sub(1)) * self.dt_ns
    }

    /// Checks the header on its own (use [`validate_trajectory`] for header + samples).
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "TrajectoryHeader";
        validate::version(TY, self.version)?;
        validate::int(
            Field::new(TY, "samples"),
            u64::from(self.samples),
            MIN_TRAJECTORY_SAMPLES as u64,
            MAX_TRAJECTORY_SAMPLES as u64,
        )?;
        validate::int(Field::new(TY, "plan_id"), self.plan_id, 1, u64::MAX)?;
        validate::int(
            Field::new(TY, "dt_ns"),
            self.dt_ns,
            TRAJECTORY_DT_NS,
            TRAJECTORY_DT_NS,
        )?;
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        validate::joints(Field::new(TY, "start_left"), &self.start_left, MAX_ABS_Q)?;
        validate::joints(Field::new(TY, "start_right"), &self.start_right, MAX_ABS_Q)?;
        TrajectoryFlags::decode(self.flags, Field::new(TY, "flags"))?;
        let kind = PlanKind::decode(self.kind, Field::new(TY, "kind"))?;
        let method = MethodCode::decode(self.method, Field::new(TY, "method"))?;
        if !kind.accepts(method) {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "method"),
                reason: "a dynamic primitive needs a DMP method, a refinement step the linear one",
            });
        }
        RobotModelCode::decode(self.robot_left, Field::new(TY, "robot_left"))?;
        RobotModelCode::decode(self.robot_right, Field::new(TY, "robot_right"))?;
        Ok(())
    }
}

/// Checks a received trajectory: the header, its sample count against the slice actually
/// received, every sample, and that the first sample is the declared start pose (exactly: the
/// planner writes both from the same numbers).
pub fn validate_trajectory(
    header: &TrajectoryHeader,
    samples: &[BimanualSample],
) -> Result<(), WireError> {
    header.validate()?;
    if samples.len() != header.samples as usize {
        return Err(WireError::LengthMismatch {
            at: Field::new("TrajectoryHeader", "samples"),
            declared: u64::from(header.samples),
            actual: samples.len() as u64,
        });
    }
    for (i, s) in samples.iter().enumerate() {
        s.validate(i)?;
    }
    if let Some(first) = samples.first() {
        for j in 0..JOINTS {
            for (name, q, start) in [
                ("q_left", first.q_left[j], header.start_left[j]),
                ("q_right", first.q_right[j], header.start_right[j]),
            ] {
                if q.to_bits() != start.to_bits() {
                    return Err(WireError::Inconsistent {
                        at: Field::new("BimanualSample", name).in_element(0).at(j),
                        reason: "the first sample differs from the header's start pose",
                    });
                }
            }
        }
    }
    Ok(())
}

/// A header with the given identity and start poses and the fixed fields filled in
/// (`version`, `dt_ns`); the caller sets `flags` if it verified the plan.
#[allow(clippy::too_many_arguments)]
pub fn trajectory_header(
    plan_id: u64,
    request_id: u64,
    samples: u32,
    kind: PlanKind,
    method: MethodCode,
    robots: [RobotModelCode; 2],
    start_left: Joints,
    start_right: Joints,
) -> TrajectoryHeader {
    TrajectoryHeader {
        version: WIRE_VERSION,
        samples,
        plan_id,
        dt_ns: TRAJECTORY_DT_NS,
        request_id,
        start_left,
        start_right,
        flags: 0,
        kind: kind.code(),
        method: method.code(),
        robot_left: robots[0].code(),
        robot_right: robots[1].code(),
    }
}
