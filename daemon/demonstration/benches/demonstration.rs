//! The whole recording → cleaned bimanual 1 kHz hand path, on the real demonstration
//! (`10l_bag_flip.csv`, 601 frames at 120 Hz → 5001 samples at 1 kHz), split into reading the
//! file and processing it; and the synthetic fling's processing for comparison.
//!
//! Run: `CARGO_TARGET_DIR=/work/target-bilbo-mocap cargo bench -p bilbo-demonstration`

use bilbo_demonstration::{Pipeline, PipelineConfig, SyntheticFling, synthetic_fling};
use bilbo_mocap::{RigidBodyOptions, read_motive_csv};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let pipeline = Pipeline::new(PipelineConfig::default()).expect("the default config is valid");
    let options = RigidBodyOptions::two_hands();
    if let Some(path) =
        bilbo_testdata::data_file("bench_demonstration", "bilbo-demo/10l_bag_flip.csv")
    {
        c.bench_function("real demo: read + process to 1 kHz", |b| {
            b.iter(|| {
                let recording =
                    read_motive_csv(black_box(&path), &options).expect("the demo parses");
                pipeline.run(&recording).expect("the demo processes")
            })
        });
        let recording = read_motive_csv(&path, &options).expect("the demo parses");
        c.bench_function("real demo: read only", |b| {
            b.iter(|| read_motive_csv(black_box(&path), &options).expect("the demo parses"))
        });
        c.bench_function("real demo: process only", |b| {
            b.iter(|| {
                pipeline
                    .run(black_box(&recording))
                    .expect("the demo processes")
            })
        });
    }
    let synthetic = synthetic_fling(&SyntheticFling::default()).expect("default fling");
    c.bench_function("synthetic fling: generate + process", |b| {
        b.iter(|| {
            let r = synthetic_fling(black_box(&SyntheticFling::default())).expect("default fling");
            pipeline.run(&r).expect("the fling processes")
        })
    });
    black_box(synthetic);
}

criterion_group!(benches, bench);
criterion_main!(benches);
