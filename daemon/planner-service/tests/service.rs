//! The planner library without the process: every method's fling from the synthetic
//! demonstration, the cache, a method that cannot plan, and the real BILBO recording.
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use bilbo_config::{BilboConfig, Method};
use bilbo_planner_service::{
    CheckedRequest, DemoSource, MIDPOINT_SPEED_BOUND_M_S, PlannerService, ServeError, Settings,
    Task, load_demonstration, midpoint_speeds,
};
use bilbo_shm_types::{PlanStatus, validate_trajectory};
use bilbo_trajectory::verify;

fn request(id: u64, task: Task, config: &BilboConfig) -> CheckedRequest {
    CheckedRequest {
        request_id: id,
        task,
        start: [config.arms.left.start_q, config.arms.right.start_q],
        bag: "A".into(),
    }
}

fn service(config: &BilboConfig, source: &DemoSource) -> PlannerService {
    let demos = load_demonstration(source, config, Instant::now()).unwrap();
    PlannerService::new(config.clone(), demos, Settings::default()).unwrap()
}

/// Checks a served dynamic primitive from the request's start: verified for both arms, the
/// approach slow, joined at rest on the fling's first sample, the fling unchanged after it.
fn check_dynamic_primitive(service: &mut PlannerService, method: Method, id: u64) {
    let config = service.config().clone();
    let r = request(id, Task::DynamicPrimitive(method), &config);
    let t = Instant::now();
    let served = service
        .plan(&r)
        .unwrap_or_else(|e| panic!("{method:?}: {e}"));
    let elapsed = t.elapsed();
    let m = served.motion();
    let fling = service.fling(method).unwrap().clone();
    let n = m.approach_samples;
    assert!(
        n > 1,
        "the start pose is not the fling's start: an approach"
    );
    assert_eq!(m.samples(), n - 1 + fling.left.len());
    assert_eq!(m.left[n - 1..], fling.left[..]);
    assert_eq!(m.right[n - 1..], fling.right[..]);
    let frames = service.frames();
    let approach = midpoint_speeds(frames, &m.left[..n], &m.right[..n])
        .into_iter()
        .fold(0.0, f64::max);
    assert!(approach < MIDPOINT_SPEED_BOUND_M_S, "{approach}");
    assert_eq!(Some(approach), m.approach_peak_midpoint_speed_m_s);
    let (l, rr) = config.arm_limits();
    let rest = bilbo_motion_planning::rest_tolerance(&config);
    assert!(verify(&m.left, &l, rest, Some(&r.start[0])).passed());
    assert!(verify(&m.right, &rr, rest, Some(&r.start[1])).passed());
    let header = served.header(id, service.robots());
    validate_trajectory(&header, &served.wire_samples()).unwrap();
    eprintln!(
        "{}: fling {:.3} s planned in {:.0} ms; served {} samples (approach {n}, peak {approach:.3} m/s) in {:.0} ms",
        method.name(),
        fling.duration_s,
        fling.planning_ms,
        m.samples(),
        elapsed.as_secs_f64() * 1e3
    );
}

#[test]
fn every_constrained_method_is_served_from_the_synthetic_fling_and_kept() {
    let config = bilbo_config::defaults().unwrap();
    let mut s = service(&config, &DemoSource::Synthetic);
    for (i, method) in [Method::Opt, Method::Tau, Method::Tc]
        .into_iter()
        .enumerate()
    {
        assert!(!s.has_fling(method));
        check_dynamic_primitive(&mut s, method, i as u64 + 1);
        assert!(s.has_fling(method));
    }
    // The kept fling is the one served again (same samples, no second planning).
    let first = s.fling(Method::Tau).unwrap().clone();
    let again = s
        .plan(&request(9, Task::DynamicPrimitive(Method::Tau), &config))
        .unwrap();
    let n = again.motion().approach_samples;
    assert_eq!(again.motion().left[n - 1..], first.left[..]);
    assert_eq!(s.fling(Method::Tau).unwrap(), &first);
}

#[test]
fn a_method_that_cannot_plan_fails_with_its_reason_every_time() {
    let mut config = bilbo_config::defaults().unwrap();
    // No slow-down allowed: the human fling is far too fast for the arms.
    config.planner.tau.max_factor = 1.0;
    let mut s = service(&config, &DemoSource::Synthetic);
    let r = request(1, Task::DynamicPrimitive(Method::Tau), &config);
    let e = s.plan(&r).unwrap_err();
    assert!(matches!(e, ServeError::Fling { method: "tau", .. }), "{e}");
    assert_eq!(e.status(), PlanStatus::PlanningFailed, "{e}");
    eprintln!("{e}");
    assert!(s.has_fling(Method::Tau));
    let again = s.plan(&r).unwrap_err();
    assert_eq!(again.to_string(), e.to_string());
    // A refinement out of reach of the IK's box fails as planning, not as a bad request.
    let far = request(2, Task::Refinement { step_m: 0.1 }, &config);
    match s.plan(&far) {
        Ok(m) => {
            // Reachable after all: then it must be verified and end 0.1 m wider.
            let m = m.motion();
            let d0 = s.frames().distance_m(&m.left[0], &m.right[0]);
            let d1 = s
                .frames()
                .distance_m(m.left.last().unwrap(), m.right.last().unwrap());
            assert!((d1 - d0 - 0.1).abs() < 2e-4);
        }
        Err(e) => assert_ne!(e.status(), PlanStatus::InvalidRequest, "{e}"),
    }
}

#[test]
fn the_real_bilbo_recording_is_served_too() {
    let Some(path) =
        bilbo_testdata::data_file("planner_service_real", "bilbo-demo/10l_bag_flip.csv")
    else {
        return;
    };
    let config = bilbo_config::defaults().unwrap();
    let mut s = service(&config, &DemoSource::Motive(path));
    assert_eq!(s.demos().left.positions.len(), 601);
    check_dynamic_primitive(&mut s, Method::Opt, 1);
}
