//! What a plan request must pass before anything is planned.
//!
//! A request comes from another process through shared memory, so it is untrusted: it is
//! validated field by field ([`PlanRequest::validate`]: version, codes and their pairing, the
//! step, finite start poses, the bag name's text), then against this stack's configuration: the
//! bag must be one it knows, and each start pose must lie inside its arm's own position limits
//! (a pose the arm cannot be in is a wrong request, not a planning failure). These checks are
//! cheap, so the process answers an invalid request at once, even while it is planning another.

use bilbo_config::{BilboConfig, JOINTS, Method};
use bilbo_shm_types::{Joints, MethodCode, PlanKind, PlanRequest};

use crate::codes::dmp_method;
use crate::error::ServeError;

/// What a request asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Task {
    /// The fling planned with this DMP method, preceded by a slow approach from the start.
    DynamicPrimitive(Method),
    /// A quasi-static refinement move changing the gripper distance by `step_m` (m).
    Refinement {
        /// The signed change of the gripper distance along world x (m).
        step_m: f64,
    },
}

/// A request that passed every check that needs no planning.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedRequest {
    /// The client's id, echoed in the reply and the trajectory header.
    pub request_id: u64,
    /// What to plan.
    pub task: Task,
    /// Where the arms are (left, right): their commanded positions, at rest (rad).
    pub start: [Joints; 2],
    /// The bag the motion is for (a name the configuration knows).
    pub bag: String,
}

impl CheckedRequest {
    /// The wire kind of the task.
    pub fn kind(&self) -> PlanKind {
        match self.task {
            Task::DynamicPrimitive(_) => PlanKind::DynamicPrimitive,
            Task::Refinement { .. } => PlanKind::RefinementStep,
        }
    }

    /// The wire method of the task.
    pub fn method(&self) -> MethodCode {
        match self.task {
            Task::DynamicPrimitive(m) => crate::codes::method_code(m),
            Task::Refinement { .. } => MethodCode::Linear,
        }
    }
}

/// Checks `request` against the wire contract and `config`.
///
/// # Errors
/// [`ServeError::Invalid`] (the wire validation's error, naming the field),
/// [`ServeError::UnknownBag`], [`ServeError::StartOutsideLimits`].
pub fn check_request(
    request: &PlanRequest,
    config: &BilboConfig,
) -> Result<CheckedRequest, ServeError> {
    request.validate()?;
    // Validation decoded these already; decoding again cannot fail, but stays checked.
    let kind = PlanKind::decode(
        request.kind,
        bilbo_shm_types::Field::new("PlanRequest", "kind"),
    )?;
    let method = MethodCode::decode(
        request.method,
        bilbo_shm_types::Field::new("PlanRequest", "method"),
    )?;
    let bag = request.bag.as_str().unwrap_or_default();
    let profile = config.bag(bag).ok_or_else(|| ServeError::UnknownBag {
        name: bag.to_owned(),
        known: config.bag_names().join(", "),
    })?;
    let (left, right) = config.arm_limits();
    for (arm, field, q, limits) in [
        ("left", "start_left", &request.start_left, &left),
        ("right", "start_right", &request.start_right, &right),
    ] {
        for j in 0..JOINTS {
            if q[j] < limits.q_min[j] || q[j] > limits.q_max[j] {
                return Err(ServeError::StartOutsideLimits {
                    field,
                    arm,
                    joint: j + 1,
                    value: q[j],
                    min: limits.q_min[j],
                    max: limits.q_max[j],
                    robot: limits.name.clone(),
                });
            }
        }
    }
    let task = match (kind, dmp_method(method)) {
        (PlanKind::DynamicPrimitive, Some(m)) => Task::DynamicPrimitive(m),
        (PlanKind::RefinementStep, None) => Task::Refinement {
            step_m: request.step_m,
        },
        // `validate` refuses every other pairing (PlanKind::accepts).
        _ => {
            return Err(ServeError::Invalid(
                bilbo_shm_types::WireError::Inconsistent {
                    at: bilbo_shm_types::Field::new("PlanRequest", "method"),
                    reason: "a dynamic primitive needs a DMP method, a refinement step the linear one",
                },
            ));
        }
    };
    Ok(CheckedRequest {
        request_id: request.request_id,
        task,
        start: [request.start_left, request.start_right],
        bag: profile.name.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{Name, PlanStatus};

    fn config() -> BilboConfig {
        bilbo_config::defaults().unwrap()
    }

    fn request(kind: PlanKind, method: MethodCode, step_m: f64, bag: &str) -> PlanRequest {
        let c = config();
        PlanRequest::new(
            3,
            kind,
            method,
            step_m,
            [c.arms.left.start_q, c.arms.right.start_q],
            Name::new_name(bag).unwrap(),
        )
    }

    #[test]
    fn a_good_request_becomes_its_task() {
        let r = request(PlanKind::DynamicPrimitive, MethodCode::Tau, 0.0, "c");
        let c = check_request(&r, &config()).unwrap();
        assert_eq!(c.task, Task::DynamicPrimitive(Method::Tau));
        assert_eq!((c.request_id, c.bag.as_str()), (3, "C"));
        assert_eq!(
            (c.kind(), c.method()),
            (PlanKind::DynamicPrimitive, MethodCode::Tau)
        );
        let r = request(PlanKind::RefinementStep, MethodCode::Linear, -0.01, "A");
        let c = check_request(&r, &config()).unwrap();
        assert_eq!(c.task, Task::Refinement { step_m: -0.01 });
        assert_eq!(
            (c.kind(), c.method()),
            (PlanKind::RefinementStep, MethodCode::Linear)
        );
    }

    #[test]
    fn bad_requests_are_invalid_and_say_why() {
        let cfg = config();
        let mut nan = request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, "A");
        nan.start_right[2] = f64::NAN;
        let e = check_request(&nan, &cfg).unwrap_err();
        assert_eq!(e.status(), PlanStatus::InvalidRequest);
        assert!(e.to_string().contains("start_right"), "{e}");

        let unknown = request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, "Z");
        let e = check_request(&unknown, &cfg).unwrap_err();
        assert_eq!(e.status(), PlanStatus::InvalidRequest);
        assert!(e.to_string().contains("unknown bag \"Z\""), "{e}");
        assert!(e.to_string().contains("A, B, C, D, E"), "{e}");

        // Joint 4 of a FER cannot be straight (its range ends at −0.0698 rad).
        let mut outside = request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, "A");
        outside.start_left[3] = -0.01;
        let e = check_request(&outside, &cfg).unwrap_err();
        assert_eq!(e.status(), PlanStatus::InvalidRequest);
        let text = e.to_string();
        assert!(text.contains("start_left joint 4 = -0.01"), "{text}");
        assert!(text.contains("`fer`"), "{text}");

        let pairing = request(PlanKind::RefinementStep, MethodCode::Opt, 0.01, "A");
        assert_eq!(
            check_request(&pairing, &cfg).unwrap_err().status(),
            PlanStatus::InvalidRequest
        );
        let still = request(PlanKind::RefinementStep, MethodCode::Linear, 0.0, "A");
        assert!(
            check_request(&still, &cfg)
                .unwrap_err()
                .to_string()
                .contains("step_m")
        );
        let mut zero_id = request(PlanKind::DynamicPrimitive, MethodCode::Opt, 0.0, "A");
        zero_id.request_id = 0;
        assert!(
            check_request(&zero_id, &cfg)
                .unwrap_err()
                .to_string()
                .contains("request_id")
        );
    }
}
