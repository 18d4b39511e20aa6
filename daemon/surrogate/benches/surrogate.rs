//! What the simulated mocap source pays per call: one gripper observation (called at the arms'
//! 1 kHz), one marker frame (at the mocap rate), and the TCPs from both arms' joints (FK).
//! `cargo bench -p bilbo-surrogate`.

use std::hint::black_box;

use bilbo_demonstration::FrameConfig;
use bilbo_surrogate::{InitialState, SurrogateBag, default_params, tcp_positions_world};
use criterion::{Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    let params = default_params("A").expect("bag A");
    let mut bag = SurrogateBag::new(&params, InitialState::Hard, 1).expect("valid params");
    let mut t = 0.0f64;
    c.bench_function("observe_grippers (one 1 kHz sample, moving)", |b| {
        b.iter(|| {
            t += 1e-3;
            let z = 0.4 + 0.3 * (3.0 * t).sin();
            bag.observe_grippers(black_box(t), [-0.15, 0.05, z], [0.15, 0.05, z]);
        })
    });
    let mut out = Vec::with_capacity(64);
    c.bench_function("markers (one frame, 30 markers)", |b| {
        b.iter(|| {
            t += 1.0 / 120.0;
            black_box(bag.markers(black_box(t), &mut out));
        })
    });
    let frames = FrameConfig::default().resolve().expect("default frames");
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    c.bench_function("tcp_positions_world (FK of both arms)", |b| {
        b.iter(|| tcp_positions_world(black_box(&ready), black_box(&ready), &frames))
    });
}

criterion_group!(surrogate, benches);
criterion_main!(surrogate);
