//! Asking the planner for a motion, and its answer.
//!
//! Request-response on `<prefix>/v1/plan`: bilbo-control (or bilboctl) sends a [`PlanRequest`];
//! bilbo-planner answers with one [`PlanReply`] and, if it planned, publishes the trajectory on
//! `<prefix>/v1/trajectory` with the same `request_id` and the reply's `plan_id` in its header.

use iceoryx2::prelude::ZeroCopySend;

use crate::bounds::{MAX_ABS_Q, MAX_ABS_REFINEMENT_STEP_M};
use crate::codes::wire_code;
use crate::error::{Field, WireError};
use crate::method::{MethodCode, PlanKind};
use crate::text::{Name, Text};
use crate::trajectory::{MAX_TRAJECTORY_SAMPLES, MIN_TRAJECTORY_SAMPLES};
use crate::{Joints, WIRE_VERSION, validate};

/// A request for one motion of both arms.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::PlanRequest")]
pub struct PlanRequest {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`PlanKind`] code.
    pub kind: u8,
    /// [`MethodCode`] code; `Linear` exactly for refinement steps.
    pub method: u8,
    /// Zero.
    pub reserved: [u8; 2],
    /// The client's id for this request (≥ 1), echoed in the reply and the trajectory header.
    pub request_id: u64,
    /// Refinement steps: the change of the gripper distance along robot x (m; negative brings
    /// the grippers closer, paper §IV-C). Dynamic primitives: 0.
    pub step_m: f64,
    /// Where the left arm will be when the motion starts (rad).
    pub start_left: Joints,
    /// Where the right arm will be when the motion starts (rad).
    pub start_right: Joints,
    /// The bag the motion is for (a bag profile name, e.g. "C").
    pub bag: Name,
    /// Zero.
    pub reserved2: [u8; 4],
}

const _: () = assert!(size_of::<PlanRequest>() == 4 + 4 + 8 + 8 + 2 * 56 + 36 + 4);

impl PlanRequest {
    /// A request with the fixed fields filled in.
    pub fn new(
        request_id: u64,
        kind: PlanKind,
        method: MethodCode,
        step_m: f64,
        start: [Joints; 2],
        bag: Name,
    ) -> Self {
        PlanRequest {
            version: WIRE_VERSION,
            kind: kind.code(),
            method: method.code(),
            reserved: [0; 2],
            request_id,
            step_m,
            start_left: start[0],
            start_right: start[1],
            bag,
            reserved2: [0; 4],
        }
    }

    /// Checks version, codes, their pairing, the step, the start poses and the bag name.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "PlanRequest";
        validate::version(TY, self.version)?;
        let kind = PlanKind::decode(self.kind, Field::new(TY, "kind"))?;
        let method = MethodCode::decode(self.method, Field::new(TY, "method"))?;
        validate::reserved(Field::new(TY, "reserved"), &self.reserved)?;
        validate::reserved(Field::new(TY, "reserved2"), &self.reserved2)?;
        if !kind.accepts(method) {
            return Err(WireError::Inconsistent {
                at: Field::new(TY, "method"),
                reason: "a dynamic primitive needs a DMP method, a refinement step the linear one",
            });
        }
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        let step = Field::new(TY, "step_m");
        match kind {
            PlanKind::DynamicPrimitive => validate::number(step, self.step_m, 0.0, 0.0)?,
            PlanKind::RefinementStep => {
                validate::number(
                    step,
                    self.step_m,
                    -MAX_ABS_REFINEMENT_STEP_M,
                    MAX_ABS_REFINEMENT_STEP_M,
                )?;
                if self.step_m == 0.0 {
                    return Err(WireError::Inconsistent {
                        at: step,
                        reason: "a refinement step must move (step_m ≠ 0)",
                    });
                }
            }
        }
        validate::joints(Field::new(TY, "start_left"), &self.start_left, MAX_ABS_Q)?;
        validate::joints(Field::new(TY, "start_right"), &self.start_right, MAX_ABS_Q)?;
        self.bag.validate_name(Field::new(TY, "bag"))?;
        Ok(())
    }
}

wire_code! {
    /// How a plan request ended.
    pub enum PlanStatus: "plan status" {
        /// Planned; the trajectory is (being) published with `plan_id`.
        Planned = 1, "planned";
        /// The request itself was invalid (failed validation, unknown bag).
        InvalidRequest = 2, "invalid_request";
        /// The method could not produce a motion (e.g. the QP is infeasible).
        PlanningFailed = 3, "planning_failed";
        /// A motion was produced but failed the planner's FCI-exact verification.
        VerificationFailed = 4, "verification_failed";
        /// The planner is busy with another request.
        Busy = 5, "busy";
    }
}

/// The planner's answer to one [`PlanRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::PlanReply")]
pub struct PlanReply {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// [`PlanStatus`] code.
    pub status: u8,
    /// Zero.
    pub reserved: [u8; 3],
    /// The request answered.
    pub request_id: u64,
    /// The published plan's id (≥ 1) when planned, else 0.
    pub plan_id: u64,
    /// The plan's sample count when planned, else 0.
    pub samples: u32,
    /// Why it failed (empty when planned).
    pub error: Text,
}

const _: () = assert!(size_of::<PlanReply>() == 4 + 4 + 8 + 8 + 4 + 260);

impl PlanReply {
    /// A successful reply.
    pub fn planned(request_id: u64, plan_id: u64, samples: u32) -> Self {
        PlanReply {
            version: WIRE_VERSION,
            status: PlanStatus::Planned.code(),
            reserved: [0; 3],
            request_id,
            plan_id,
            samples,
            error: Text::empty(),
        }
    }

    /// A failed reply; an over-long message is cut at a character boundary (a cut reason beats
    /// none).
    pub fn failed(request_id: u64, status: PlanStatus, error: &str) -> Self {
        PlanReply {
            version: WIRE_VERSION,
            status: status.code(),
            reserved: [0; 3],
            request_id,
            plan_id: 0,
            samples: 0,
            error: Text::new_truncated(error).0,
        }
    }

    /// The status, checked.
    pub fn status(&self) -> Result<PlanStatus, WireError> {
        PlanStatus::decode(self.status, Field::new("PlanReply", "status"))
    }

    /// Checks version, status and that the other fields agree with it.
    pub fn validate(&self) -> Result<(), WireError> {
        const TY: &str = "PlanReply";
        validate::version(TY, self.version)?;
        let status = self.status()?;
        validate::reserved(Field::new(TY, "reserved"), &self.reserved)?;
        validate::int(Field::new(TY, "request_id"), self.request_id, 1, u64::MAX)?;
        self.error.validate(Field::new(TY, "error"))?;
        if status == PlanStatus::Planned {
            validate::int(Field::new(TY, "plan_id"), self.plan_id, 1, u64::MAX)?;
            validate::int(
                Field::new(TY, "samples"),
                u64::from(self.samples),
                MIN_TRAJECTORY_SAMPLES as u64,
                MAX_TRAJECTORY_SAMPLES as u64,
            )?;
            if !self.error.is_empty() {
                return Err(WireError::Inconsistent {
                    at: Field::new(TY, "error"),
                    reason: "a planned reply carries no error text",
                });
            }
        } else {
            validate::int(Field::new(TY, "plan_id"), self.plan_id, 0, 0)?;
            validate::int(Field::new(TY, "samples"), u64::from(self.samples), 0, 0)?;
            if self.error.is_empty() {
                return Err(WireError::Inconsistent {
                    at: Field::new(TY, "error"),
                    reason: "a failed reply must say why",
                });
            }
        }
        Ok(())
    }
}
