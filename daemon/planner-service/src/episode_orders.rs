//! The episode engine's orders and inputs on the wire: the one mapping both episode adapters
//! (the control daemon and the experiment runner) use, so the robot and the experiment table
//! cannot drift apart.

use bilbo_episode::{Action, PlanOrder, SettledMetrics};
use bilbo_shm_types::{BagMetricsMsg, Joints, MethodCode, Metric, Name, PlanKind, PlanRequest};

/// The plan request for an episode's action, from where the arms are (`start`: left, right):
/// a fling planned by `fling_method`, a refinement step as a linear move of the gripper
/// distance. The one mapping both episode adapters (the control daemon and the experiment
/// runner) use.
pub fn plan_request(
    order: &PlanOrder,
    fling_method: MethodCode,
    start: [Joints; 2],
    bag: Name,
) -> PlanRequest {
    let (kind, method, step_m) = match order.action {
        Action::Fling => (PlanKind::DynamicPrimitive, fling_method, 0.0),
        Action::Refine { delta_m } => (PlanKind::RefinementStep, MethodCode::Linear, delta_m),
    };
    PlanRequest::new(order.request_id, kind, method, step_m, start, bag)
}

/// Perception's settled metrics as the engine takes them, with the gripper distance of the
/// commanded joints (m).
pub fn settled_metrics(metrics: &BagMetricsMsg, gripper_distance_m: f64) -> SettledMetrics {
    SettledMetrics {
        area_ratio: metrics.get(Metric::AreaRatio),
        volume_ratio: metrics.get(Metric::VolumeRatio),
        elongation: metrics.get(Metric::Elongation),
        gripper_distance_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_episode::Reason;

    #[test]
    fn a_fling_is_the_methods_dmp_and_a_step_a_linear_move_of_its_delta() {
        let bag = Name::new("A").unwrap_or_default();
        let start = [[0.1; 7], [0.2; 7]];
        let fling = PlanOrder {
            request_id: 3,
            action: Action::Fling,
            reason: Reason::NotOpen,
        };
        let r = plan_request(&fling, MethodCode::Tc, start, bag);
        assert_eq!(r.kind, PlanKind::DynamicPrimitive.code());
        assert_eq!(r.method, MethodCode::Tc.code());
        assert_eq!((r.request_id, r.step_m), (3, 0.0));
        let step = PlanOrder {
            request_id: 4,
            action: Action::Refine { delta_m: -0.01 },
            reason: Reason::ElongatedAlongX,
        };
        let r = plan_request(&step, MethodCode::Tc, start, bag);
        assert_eq!(r.kind, PlanKind::RefinementStep.code());
        assert_eq!(r.method, MethodCode::Linear.code());
        assert_eq!(r.step_m, -0.01);
        assert_eq!((r.start_left, r.start_right), (start[0], start[1]));
    }
}
