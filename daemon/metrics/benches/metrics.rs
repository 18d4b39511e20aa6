//! Metrics per frame for about 40, 100 and 300 markers (target: under 100 µs for 100 markers).
//!
//! The frames are `fixtures/bench/frames_<n>.csv` (8 synthetic bag frames per size, written by
//! `fixtures/generate.py`); each iteration computes one frame, cycling through the 8. For the
//! side-by-side comparison with the Python pipeline on the same frames run
//! `cargo run --release -p bilbo-metrics --example bench_vs_python`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::Path;

use bilbo_metrics::{BagProfile, MetricsConfig, MetricsMode, compute_metrics};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

/// Marker count and bag of each benchmark frame set (the same table is in bench_python.py).
const SETS: [(usize, &str); 3] = [(40, "A"), (100, "E"), (300, "E")];

fn load_frames(n: usize) -> Vec<Vec<[f64; 3]>> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("fixtures/bench/frames_{n:03}.csv"));
    let text = std::fs::read_to_string(&path).expect("bench frames (run fixtures/generate.py)");
    let mut frames: Vec<Vec<[f64; 3]>> = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        let k = v[0] as usize;
        if frames.len() <= k {
            frames.resize(k + 1, Vec::new());
        }
        frames[k].push([v[1], v[2], v[3]]);
    }
    frames
}

fn bench_metrics(c: &mut Criterion) {
    let mut group = c.benchmark_group("compute_metrics");
    for mode in [MetricsMode::BilboCompatible, MetricsMode::Robust] {
        let cfg = MetricsConfig {
            mode,
            ..MetricsConfig::default()
        };
        for (n, bag) in SETS {
            let frames = load_frames(n);
            let bag = BagProfile::builtin(bag).unwrap();
            let label = match mode {
                MetricsMode::BilboCompatible => "bilbo",
                MetricsMode::Robust => "robust",
            };
            group.bench_with_input(BenchmarkId::new(label, n), &frames, |b, frames| {
                let mut k = 0;
                b.iter(|| {
                    k = (k + 1) % frames.len();
                    compute_metrics(black_box(&frames[k]), bag, &cfg).unwrap()
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_metrics);
criterion_main!(benches);
