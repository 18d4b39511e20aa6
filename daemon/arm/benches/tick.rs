//! What one simulated 1 kHz tick costs: the jitter buffer's push and pop, the FCI checks and
//! the tracking model, over a streamed minimum-jerk move on an FER and on an FR3 (whose
//! velocity check evaluates the position-dependent curves).
//!
//! Run: `CARGO_TARGET_DIR=/work/target-bilbo-arm cargo bench -p bilbo-arm`

use bilbo_arm::{DriverSetpoint, JitterBuffer, SimConfig, SimulatedArm};
use bilbo_config::RobotModel;
use bilbo_trajectory::{DT, Joints};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

const HOME: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];

fn min_jerk(secs: f64) -> Vec<Joints> {
    let n = (secs / DT).round() as usize;
    (0..=n)
        .map(|k| {
            let u = k as f64 / n as f64;
            let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
            let mut q = HOME;
            for x in q.iter_mut() {
                *x += 0.3 * s;
            }
            q
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let traj = min_jerk(1.0);
    let mut group = c.benchmark_group("sim tick");
    group.throughput(Throughput::Elements(traj.len() as u64));
    for model in [RobotModel::Fer, RobotModel::Fr3] {
        let limits = model.limits();
        let arm = SimulatedArm::new(&limits, HOME, SimConfig::default()).expect("valid arm");
        let buf = JitterBuffer::new(16, 2).expect("valid buffer");
        // The measured path is the normal one: the move streams without a fault.
        {
            let (mut arm, mut buf) = (arm.clone(), buf.clone());
            for (k, q) in traj.iter().enumerate() {
                buf.push(DriverSetpoint::hold(k as u64, 0, *q));
                let s = arm.step(k as u64, buf.pop_for_tick(k as u64).as_ref());
                assert!(s.fault.is_none(), "{model}: {:?}", s.fault);
            }
        }
        group.bench_function(format!("{model}: push + pop + step, 1001 ticks"), |b| {
            b.iter_batched(
                || (arm.clone(), buf.clone()),
                |(mut arm, mut buf)| {
                    for (k, q) in traj.iter().enumerate() {
                        let t = k as u64;
                        buf.push(DriverSetpoint::hold(t, 0, *q));
                        let due = buf.pop_for_tick(t);
                        black_box(arm.step(t, due.as_ref()));
                    }
                    arm
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
