//! Synthetic wire samples and episodes for the tests: every field set, values a real episode
//! could have, so a round trip that drops or mangles a field is caught.

#![allow(dead_code)]

use std::path::Path;

use bilbo_config::{BilboConfig, RobotModel};
use bilbo_recording::{
    Decision, EpisodeInfo, Fault, Observation, Outcome, OutcomeResult, Recorder, RecorderOptions,
    Targets,
};
use bilbo_shm_types::setpoint::SETPOINT_HISTORY;
use bilbo_shm_types::{
    Arm, ArmMode, ArmState, BagMetricsMsg, EpisodeEvent, EpisodeMode, EpisodeStage, EventKind,
    InitialState, JointSetpoint, MarkerFrame, MarkerSource, MethodCode, Text, WIRE_VERSION,
};

pub const T0: u64 = 5_000_000_000;
pub const MS: u64 = 1_000_000;

pub fn config() -> BilboConfig {
    bilbo_config::defaults().expect("embedded defaults load")
}

pub fn targets() -> Targets {
    Targets {
        open_area_ratio: 0.6,
        open_volume_ratio: 0.7,
        elongation_tolerance: 0.2,
    }
}

pub fn info(
    id: u64,
    mode: EpisodeMode,
    bag: &str,
    state: InitialState,
    method: MethodCode,
) -> EpisodeInfo {
    let mut i = EpisodeInfo::new(id, mode, bag, state, method, 20, targets(), T0);
    i.start_utc = Some("2026-01-02T03:04:05Z".into());
    i.seed = Some(42);
    i
}

/// A smooth motion inside each arm's limits: q = centre + 0.1·(1 − cos(πt)), from rest.
pub fn q_at(arm: Arm, k: u64) -> [f64; 7] {
    let limits = match arm {
        Arm::Left => RobotModel::Fer.limits(),
        Arm::Right => RobotModel::Fr3.limits(),
    };
    let t = k as f64 * 1e-3;
    std::array::from_fn(|j| {
        0.5 * (limits.q_min[j] + limits.q_max[j]) + 0.1 * (1.0 - (std::f64::consts::PI * t).cos())
    })
}

pub fn setpoint(arm: Arm, k: u64) -> JointSetpoint {
    let q = q_at(arm, k);
    let qp = q_at(arm, k.saturating_sub(1));
    JointSetpoint {
        version: WIRE_VERSION,
        sample: k as u32,
        seq: k + 1,
        t_ns: T0 + k * MS,
        plan_id: 7,
        q,
        dq: std::array::from_fn(|j| (q[j] - qp[j]) * 1e3),
        ddq: std::array::from_fn(|j| 0.01 * j as f64 - 0.5),
        q_history: std::array::from_fn(|i| q_at(arm, k.saturating_sub(i as u64 + 1))),
        plan_history: [7; SETPOINT_HISTORY],
        sample_history: std::array::from_fn(|i| k.saturating_sub(i as u64 + 1) as u32),
    }
}

pub fn state(arm: Arm, k: u64) -> ArmState {
    ArmState {
        version: WIRE_VERSION,
        arm: arm.code(),
        mode: ArmMode::Moving.code(),
        robot_model: 1,
        backend: 1,
        seq: k + 11,
        t_ns: T0 + k * MS + 250_000,
        last_setpoint_seq: k,
        error_flags: 0,
        q: q_at(arm, k.saturating_sub(1)),
        dq: std::array::from_fn(|j| 1e-3 * j as f64),
        q_commanded: q_at(arm, k),
    }
}

pub fn metrics(k: u64) -> BagMetricsMsg {
    BagMetricsMsg {
        status: 0b1001,
        frame_number: 1000 + k,
        t_ns: T0 + k * 8 * MS,
        validity: 0b1110_1101_1111,
        mode: 1,
        open: 1,
        refine: 0,
        n_in: 60,
        n_valid: 59,
        n_box_outliers: 1,
        n_duplicates: 2,
        n_outliers: 0,
        n_filtered: 56,
        n_rim: 20,
        hull2d_nverts: 11,
        volume_l: 4.25 + k as f64 * 1e-3,
        area_ch_cm2: 310.5,
        alpha: 12.125,
        area_alpha_cm2: 290.0,
        elongation: 1.31,
        delta_elongation: f64::NAN,
        area_ratio: 0.66,
        volume_ratio: 0.81,
        autobag_area_cm2: f64::NAN,
        autobag_elongation: 1.7,
        ..BagMetricsMsg::default()
    }
}

pub fn markers(k: u64) -> MarkerFrame {
    let pts: Vec<[f64; 3]> = (0..40)
        .map(|i| {
            [
                0.01 * i as f64,
                -0.2 + k as f64 * 1e-4,
                1.1 + 1e-3 * i as f64,
            ]
        })
        .collect();
    MarkerFrame::from_points(900 + k, T0 + k * 8 * MS, MarkerSource::Sim, &pts).expect("fits")
}

pub fn event(seq: u64, kind: EventKind, with_metrics: bool) -> EpisodeEvent {
    EpisodeEvent {
        version: WIRE_VERSION,
        kind: kind.code(),
        stage: EpisodeStage::Dynamic.code(),
        has_metrics: u8::from(with_metrics),
        seq,
        t_ns: T0 + seq * 100 * MS,
        episode_id: 3,
        action_index: seq as u32 / 2,
        metrics: if with_metrics {
            metrics(seq)
        } else {
            BagMetricsMsg::default()
        },
        text: Text::new(&format!("event {seq}: ünïcode ok")).expect("fits"),
        ..EpisodeEvent::default()
    }
}

pub fn observation(area: f64, volume: f64, e: f64) -> Observation {
    Observation {
        area_ratio: Some(area),
        volume_ratio: Some(volume),
        elongation: Some(e),
        gripper_distance_m: Some(0.5),
    }
}

pub fn decision(actions_done: u32, stage: &str, action: &str, o: Observation) -> Decision {
    Decision {
        t_ns: T0 + u64::from(actions_done) * 3_000 * MS,
        episode_id: 3,
        actions_done,
        stage: stage.into(),
        action: action.into(),
        delta_m: (action == "refine").then_some(-0.01),
        reason: format!("after {actions_done} actions"),
        observation: o,
    }
}

/// A short complete episode: `ticks` ms of both arms' setpoints and states, markers and metrics
/// every 8 ms, decisions on the given observations (one per action), a fault, the outcome.
pub fn write_episode(
    path: &Path,
    info: &EpisodeInfo,
    ticks: u64,
    observations: &[Observation],
    result: OutcomeResult,
) {
    let mut r =
        Recorder::create(path, info, &config(), RecorderOptions::default(), T0).expect("create");
    for k in 0..ticks {
        for arm in Arm::BOTH {
            r.setpoint(arm, &setpoint(arm, k)).expect("setpoint");
            r.arm_state(arm, &state(arm, k)).expect("state");
        }
        if k % 8 == 0 {
            r.markers(&markers(k / 8)).expect("markers");
            r.bag_metrics(&metrics(k / 8)).expect("metrics");
        }
        r.flush_if_due(T0 + k * MS).expect("flush");
    }
    for (i, o) in observations.iter().enumerate() {
        let action = if i + 1 == observations.len() {
            "stop"
        } else {
            "fling"
        };
        r.decision(&decision(i as u32, "dynamic", action, *o))
            .expect("decision");
    }
    r.fault(&Fault {
        t_ns: T0 + 10 * MS,
        episode_id: Some(info.episode_id),
        source: "perception".into(),
        code: "STALE".into(),
        message: "no frame for 120 ms".into(),
        action: "wait".into(),
    })
    .expect("fault");
    r.outcome(&Outcome {
        t_ns: T0 + ticks * MS,
        episode_id: info.episode_id,
        result,
        reason: "test".into(),
        actions: observations.len().saturating_sub(1) as u32,
        final_observation: observations.last().copied(),
    })
    .expect("outcome");
    r.finish().expect("finish");
}
