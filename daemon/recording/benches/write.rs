//! How fast the recorder writes, and how big the file gets.
//!
//! One simulated second of an episode per iteration, flushed every 100 ms as in production:
//! `arms` = both arms' setpoints and states at 1 kHz (4 000 messages), `full` = that plus
//! 60-marker frames and bag metrics at 120 Hz (4 240 messages). Before measuring, each case
//! prints its bytes per message (file size / messages, after `finish`).
//!
//! Run: `CARGO_TARGET_DIR=/work/target-recording cargo bench -p bilbo-recording --bench write`

#![allow(clippy::unwrap_used)]

use std::path::Path;

use bilbo_config::RobotModel;
use bilbo_recording::{Compression, EpisodeInfo, Recorder, RecorderOptions, Targets};
use bilbo_shm_types::setpoint::SETPOINT_HISTORY;
use bilbo_shm_types::{
    Arm, ArmMode, ArmState, BagMetricsMsg, EpisodeMode, InitialState, JointSetpoint, MarkerFrame,
    MarkerSource, MethodCode, WIRE_VERSION,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

const T0: u64 = 1_000_000_000;
const MS: u64 = 1_000_000;

fn q_at(arm: Arm, k: u64) -> [f64; 7] {
    let l = match arm {
        Arm::Left => RobotModel::Fer.limits(),
        Arm::Right => RobotModel::Fr3.limits(),
    };
    let t = k as f64 * 1e-3;
    std::array::from_fn(|j| 0.5 * (l.q_min[j] + l.q_max[j]) + 0.3 * (t * (1.0 + j as f64)).sin())
}

fn setpoint(arm: Arm, k: u64) -> JointSetpoint {
    let q = q_at(arm, k);
    let p = q_at(arm, k.saturating_sub(1));
    JointSetpoint {
        version: WIRE_VERSION,
        sample: k as u32,
        seq: k + 1,
        t_ns: T0 + k * MS,
        plan_id: 3,
        q,
        dq: std::array::from_fn(|j| (q[j] - p[j]) * 1e3),
        ddq: std::array::from_fn(|j| q[j] * 0.1),
        q_history: std::array::from_fn(|i| q_at(arm, k.saturating_sub(i as u64 + 1))),
        plan_history: [3; SETPOINT_HISTORY],
        sample_history: std::array::from_fn(|i| k.saturating_sub(i as u64 + 1) as u32),
    }
}

fn state(arm: Arm, k: u64) -> ArmState {
    ArmState {
        version: WIRE_VERSION,
        arm: arm.code(),
        mode: ArmMode::Moving.code(),
        robot_model: 1,
        backend: 1,
        seq: k + 1,
        t_ns: T0 + k * MS + 300_000,
        last_setpoint_seq: k,
        error_flags: 0,
        q: q_at(arm, k.saturating_sub(1)),
        dq: std::array::from_fn(|j| 0.01 * j as f64 + k as f64 * 1e-6),
        q_commanded: q_at(arm, k),
    }
}

fn one_second(path: &Path, compression: Compression, full: bool) -> (u64, u64) {
    let info = EpisodeInfo::new(
        1,
        EpisodeMode::Bilbo,
        "C",
        InitialState::Hard,
        MethodCode::Opt,
        20,
        Targets {
            open_area_ratio: 0.6,
            open_volume_ratio: 0.7,
            elongation_tolerance: 0.2,
        },
        T0,
    );
    let config = bilbo_config::defaults().unwrap();
    let options = RecorderOptions {
        compression,
        ..RecorderOptions::default()
    };
    let mut r = Recorder::create(path, &info, &config, options, T0).unwrap();
    for k in 0..1000u64 {
        for arm in Arm::BOTH {
            r.setpoint(arm, &setpoint(arm, k)).unwrap();
            r.arm_state(arm, &state(arm, k)).unwrap();
        }
        if full && k % 25 == 0 {
            for f in 0..3 {
                let n = k / 25 * 3 + f;
                let pts: Vec<[f64; 3]> = (0..60)
                    .map(|i| {
                        [
                            0.3 * (i as f64 * 0.1).cos(),
                            0.3 * (i as f64 * 0.1).sin(),
                            1.0 + n as f64 * 1e-4,
                        ]
                    })
                    .collect();
                let frame =
                    MarkerFrame::from_points(n, T0 + n * 8_333_333, MarkerSource::Sim, &pts)
                        .unwrap();
                r.markers(&frame).unwrap();
                let m = BagMetricsMsg {
                    frame_number: n,
                    t_ns: frame.t_ns,
                    validity: 0b1111_1111,
                    mode: 1,
                    volume_l: 4.0 + n as f64 * 1e-3,
                    area_ch_cm2: 300.0,
                    alpha: 12.0,
                    area_alpha_cm2: 280.0,
                    elongation: 1.2,
                    delta_elongation: 0.2,
                    area_ratio: 0.7,
                    volume_ratio: 0.8,
                    ..BagMetricsMsg::default()
                };
                r.bag_metrics(&m).unwrap();
            }
        }
        r.flush_if_due(T0 + (k + 1) * MS).unwrap();
    }
    let stats = r.finish().unwrap();
    (stats.total(), std::fs::metadata(path).unwrap().len())
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.mcap");
    let mut g = c.benchmark_group("record_one_second");
    g.sample_size(20);
    for (name, compression, full) in [
        ("arms/zstd1", Compression::Zstd { level: 1 }, false),
        ("arms/none", Compression::None, false),
        ("arms/zstd3", Compression::Zstd { level: 3 }, false),
        ("full/zstd1", Compression::Zstd { level: 1 }, true),
    ] {
        let (messages, bytes) = one_second(&path, compression, full);
        eprintln!(
            "{name}: {messages} messages, {bytes} bytes, {:.1} bytes/message, {:.2} MB per minute",
            bytes as f64 / messages as f64,
            bytes as f64 * 60.0 / 1e6
        );
        g.throughput(Throughput::Elements(messages));
        g.bench_function(name, |b| b.iter(|| one_second(&path, compression, full)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
