//! What the source's 1 kHz loop pays per call, without IPC: one read of both arms (two new
//! states, the pairing, FK of both arms, one bag observation) and one marker frame (the bag's
//! markers, assembled in place and validated). `cargo bench -p bilbo-sim-mocap`.

use std::hint::black_box;

use bilbo_demonstration::FrameConfig;
use bilbo_shm_types::{Arm, ArmBackend, ArmMode, ArmState, RobotModelCode, WIRE_VERSION};
use bilbo_sim_mocap::{BagSetup, FrameOutcome, InitialState, SimMocap};
use criterion::{Criterion, criterion_group, criterion_main};

const MS: u64 = 1_000_000;
const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

fn state(arm: Arm, seq: u64, t_ns: u64, q: [f64; 7]) -> ArmState {
    ArmState {
        version: WIRE_VERSION,
        arm: arm.code(),
        mode: ArmMode::Moving.code(),
        robot_model: RobotModelCode::Fr3.code(),
        backend: ArmBackend::Sim.code(),
        seq,
        t_ns,
        last_setpoint_seq: seq,
        error_flags: 0,
        q,
        dq: [0.0; 7],
        q_commanded: q,
    }
}

fn benches(c: &mut Criterion) {
    let setup = BagSetup::new("A", InitialState::Hard, 1).expect("bag A");
    let frames = FrameConfig::default().resolve().expect("default frames");
    let mut sim = SimMocap::new(setup, frames, 0).expect("a source");
    let (mut seq, mut t) = (0u64, 10 * MS);
    // Both arms sway slowly (joint 1), the right arm 0.3 ms behind the left.
    let mut read = |sim: &mut SimMocap| {
        seq += 1;
        t += MS;
        let mut q = READY;
        q[0] = 0.2 * (t as f64 * 1e-9).sin();
        let l = state(Arm::Left, seq, t, q);
        let r = state(Arm::Right, seq, t + 300_000, q);
        sim.arm_states(black_box(&l), black_box(&r), t + 400_000)
    };
    for _ in 0..100 {
        read(&mut sim);
    }
    c.bench_function(
        "arm_states (one 1 kHz read: 2 new states, pairing, FK, bag)",
        |b| b.iter(|| black_box(read(&mut sim))),
    );
    let mut capture = t;
    c.bench_function("frame (bag markers, assembled and validated)", |b| {
        b.iter(|| {
            capture += 8_333_333;
            match sim.frame(black_box(capture)) {
                FrameOutcome::Frame(f) => black_box(f.count),
                _ => 0,
            }
        })
    });
}

criterion_group!(sim_mocap, benches);
criterion_main!(sim_mocap);
