//! What validation and the blackboard round trip cost on the tick path, and what validating a
//! whole trajectory costs once per plan.
//! Run: `cargo bench -p bilbo-shm-types --bench validate`.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use bilbo_shm_types::domain::{domain_config, remove_global_mgmt_files, unique_test_prefix};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::trajectory::trajectory_header;
use bilbo_shm_types::*;
use criterion::{Criterion, criterion_group, criterion_main};
use iceoryx2::prelude::*;

fn setpoint(seq: u64) -> JointSetpoint {
    JointSetpoint {
        version: WIRE_VERSION,
        sample: 17,
        seq,
        t_ns: seq * 1_000_000,
        plan_id: 4,
        q: [0.1, -0.5, 0.2, -2.0, 0.3, 1.6, 0.7],
        dq: [0.01; 7],
        ddq: [0.1; 7],
        q_history: [[0.0; 7]; 32],
        plan_history: [0; 32],
        sample_history: [0; 32],
    }
}

fn arm_state(seq: u64) -> ArmState {
    ArmState {
        version: WIRE_VERSION,
        arm: Arm::Left.code(),
        mode: ArmMode::Moving.code(),
        robot_model: RobotModelCode::Fr3.code(),
        backend: ArmBackend::Sim.code(),
        seq,
        t_ns: seq * 1_000_000,
        last_setpoint_seq: seq,
        error_flags: 0,
        q: [0.1, -0.5, 0.2, -2.0, 0.3, 1.6, 0.7],
        dq: [0.0; 7],
        q_commanded: [0.1, -0.5, 0.2, -2.0, 0.3, 1.6, 0.7],
    }
}

fn bench(c: &mut Criterion) {
    c.bench_function("JointSetpoint::validate", |b| {
        let sp = setpoint(5);
        b.iter(|| black_box(&sp).validate())
    });
    c.bench_function("ArmState::validate_for", |b| {
        let st = arm_state(5);
        b.iter(|| black_box(&st).validate_for(Arm::Left))
    });

    let n = MAX_TRAJECTORY_SAMPLES;
    let samples: Vec<BimanualSample> = (0..n)
        .map(|i| {
            let s = i as f64 / n as f64;
            BimanualSample {
                q_left: [s; 7],
                dq_left: [0.1; 7],
                q_right: [-s; 7],
                dq_right: [-0.1; 7],
            }
        })
        .collect();
    let header = trajectory_header(
        1,
        1,
        n as u32,
        PlanKind::DynamicPrimitive,
        MethodCode::Opt,
        [RobotModelCode::Fer, RobotModelCode::Fr3],
        samples[0].q_left,
        samples[0].q_right,
    );
    c.bench_function("validate_trajectory 30000 samples", |b| {
        b.iter(|| validate_trajectory(black_box(&header), black_box(&samples)))
    });

    let mut frame =
        MarkerFrame::from_points(1, 1, MarkerSource::Sim, &[[0.1, 0.2, 0.3]; 100]).unwrap();
    frame.count = 100;
    c.bench_function("MarkerFrame::validate 100 markers", |b| {
        b.iter(|| black_box(&frame).validate())
    });

    let prefix = unique_test_prefix();
    {
        let config = domain_config(&prefix).unwrap();
        let node = NodeBuilder::new()
            .config(&config)
            .create::<ipc::Service>()
            .unwrap();
        let names = ServiceNames::new("bench").unwrap();
        let board = open::create_setpoint_blackboard(&node, &names, Arm::Left).unwrap();
        let writer = board.writer_builder().create().unwrap();
        let out = writer.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
        let reader = board.reader_builder().create().unwrap();
        let input = reader.entry::<JointSetpoint>(&BLACKBOARD_KEY).unwrap();
        let mut seq = 0;
        c.bench_function("setpoint blackboard update + get + validate", |b| {
            b.iter(|| {
                seq += 1;
                out.update_with_copy(setpoint(seq));
                let sp = *input.get();
                sp.validate().unwrap();
                black_box(sp)
            })
        });
    }
    remove_global_mgmt_files(&prefix).unwrap();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
