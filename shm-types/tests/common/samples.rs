//! One valid value of every wire type, with every field set to something non-trivial so a
//! round trip that dropped or reordered a field would show.

use bilbo_shm_types::trajectory::trajectory_header;
use bilbo_shm_types::*;

pub const Q_LEFT: Joints = [0.1, -0.5, 0.2, -2.0, 0.3, 1.6, 0.7];
pub const Q_RIGHT: Joints = [-0.1, -0.4, -0.2, -2.1, -0.3, 1.7, -0.7];

pub fn setpoint(seq: u64) -> JointSetpoint {
    JointSetpoint {
        version: WIRE_VERSION,
        sample: 17,
        seq,
        t_ns: 1_000_000 * seq + 123,
        plan_id: 4,
        q: Q_LEFT,
        dq: [0.01, -0.02, 0.03, -0.04, 0.05, -0.06, 0.07],
        ddq: [1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0],
        q_history: [[0.0; 7]; 32],
        plan_history: [0; 32],
        sample_history: [0; 32],
    }
}

pub fn arm_state(seq: u64) -> ArmState {
    ArmState {
        version: WIRE_VERSION,
        arm: Arm::Right.code(),
        mode: ArmMode::Moving.code(),
        robot_model: RobotModelCode::Fr3.code(),
        backend: ArmBackend::Sim.code(),
        seq,
        t_ns: 1_000_000 * seq + 500_000,
        last_setpoint_seq: seq.saturating_sub(1),
        error_flags: 0,
        q: Q_RIGHT,
        dq: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7],
        q_commanded: Q_RIGHT,
    }
}

pub fn arm_state_error() -> ArmState {
    ArmState {
        mode: ArmMode::Error.code(),
        error_flags: (ArmErrorFlags::JOINT_REFLEX
            | ArmErrorFlags::COMMUNICATION_CONSTRAINTS_VIOLATION)
            .bits(),
        ..arm_state(9)
    }
}

/// A smooth bimanual motion of `n` samples from Q_LEFT/Q_RIGHT (the values need only be
/// plausible and distinct per sample).
pub fn bimanual_sample(i: usize, n: usize) -> BimanualSample {
    let s = i as f64 / (n.max(2) - 1) as f64;
    let bump = |q0: f64, j: usize| {
        q0 + 0.3 * (1.0 - (std::f64::consts::PI * s).cos()) * (j as f64 + 1.0) / 7.0
    };
    let mut x = BimanualSample::default();
    for j in 0..JOINTS {
        x.q_left[j] = bump(Q_LEFT[j], j);
        x.q_right[j] = bump(Q_RIGHT[j], j);
        x.dq_left[j] = 0.001 * i as f64 / n as f64 * (j as f64 + 1.0);
        x.dq_right[j] = -x.dq_left[j];
    }
    x
}

pub fn trajectory(n: usize) -> (TrajectoryHeader, Vec<BimanualSample>) {
    let samples: Vec<_> = (0..n).map(|i| bimanual_sample(i, n)).collect();
    let mut h = trajectory_header(
        7,
        3,
        n as u32,
        PlanKind::DynamicPrimitive,
        MethodCode::Opt,
        [RobotModelCode::Fer, RobotModelCode::Fr3],
        samples[0].q_left,
        samples[0].q_right,
    );
    h.flags = TrajectoryFlags::VERIFIED.bits();
    (h, samples)
}

pub fn plan_request() -> PlanRequest {
    PlanRequest::new(
        11,
        PlanKind::RefinementStep,
        MethodCode::Linear,
        -0.02,
        [Q_LEFT, Q_RIGHT],
        Name::new_name("C").expect("name"),
    )
}

pub fn plan_reply() -> PlanReply {
    PlanReply::planned(11, 7, 20_000)
}

pub fn plan_reply_failed() -> PlanReply {
    PlanReply::failed(
        12,
        PlanStatus::VerificationFailed,
        "joint 4 sample 812: velocity 2.71 rad/s > 2.61",
    )
}

pub fn bag_metrics() -> BagMetricsMsg {
    let mut m = BagMetricsMsg {
        status: (MetricsStatus::DUPLICATES_DROPPED | MetricsStatus::BOX_OUTLIERS_DROPPED).bits(),
        frame_number: 120_345,
        t_ns: 98_765_432_100,
        mode: MetricsModeCode::BilboCompatible.code(),
        n_in: 64,
        n_valid: 63,
        n_box_outliers: 2,
        n_duplicates: 1,
        n_outliers: 0,
        n_filtered: 60,
        n_rim: 30,
        hull2d_nverts: 14,
        ..BagMetricsMsg::default()
    };
    m.set(Metric::VolumeL, Some(9.8));
    m.set(Metric::AreaChCm2, Some(310.0));
    m.set(Metric::Alpha, Some(11.9));
    m.set(Metric::AreaAlphaCm2, Some(290.5));
    m.set(Metric::Elongation, Some(0.93));
    m.set(Metric::DeltaElongation, Some(0.07));
    m.set(Metric::AreaRatio, Some(0.785));
    m.set(Metric::VolumeRatio, Some(0.784));
    m.set(Metric::AutobagAreaCm2, Some(310.0));
    // The AutoBag elongation stays undefined: NaN with a clear bit.
    m.set(Metric::AutobagElongation, None);
    m.set_open(Some(true));
    m.set_refine(Some(true));
    m
}

pub fn marker_frame() -> MarkerFrame {
    let points: Vec<[f64; 3]> = (0..48)
        .map(|i| {
            let a = i as f64 / 48.0 * std::f64::consts::TAU;
            [0.5 + 0.1 * a.cos(), 0.1 * a.sin(), 0.9 + 0.01 * i as f64]
        })
        .collect();
    MarkerFrame::from_points(120_345, 98_765_432_100, MarkerSource::NatNet, &points)
        .expect("48 markers fit")
}

pub fn episode_start() -> EpisodeCommand {
    EpisodeCommand::start(
        21,
        Name::new_name("B").expect("name"),
        InitialState::Hard,
        EpisodeMode::Bilbo,
        MethodCode::Opt,
    )
}

pub fn episode_reply() -> EpisodeReply {
    EpisodeReply {
        version: WIRE_VERSION,
        status: ReplyStatus::Accepted.code(),
        phase: EpisodePhase::Running.code(),
        stage: EpisodeStage::Dynamic.code(),
        reserved: 0,
        request_id: 21,
        episode_id: 3,
        actions_done: 0,
        text: Text::new("episode 3 started").expect("fits"),
    }
}

pub fn episode_event() -> EpisodeEvent {
    EpisodeEvent {
        version: WIRE_VERSION,
        kind: EventKind::MetricsMeasured.code(),
        stage: EpisodeStage::Dynamic.code(),
        has_metrics: 1,
        seq: 5,
        t_ns: 98_765_432_100,
        episode_id: 3,
        action_index: 2,
        metrics: bag_metrics(),
        text: Text::new("after action 2: area 0.785, volume 0.784").expect("fits"),
        ..EpisodeEvent::default()
    }
}

pub fn heartbeat() -> Heartbeat {
    Heartbeat::new(
        ProcessKind::Planner,
        HealthStatus::Ready,
        std::process::id(),
        42,
        5_000_000_000,
    )
}
