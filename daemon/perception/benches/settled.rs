//! What a settled request costs perception (it answers between two marker frames):
//! BILBO-compatible (newest frame, a copy) and robust (temporal aggregation + metrics of the
//! median cloud) for N frames of a bag with 40 or 100 markers.
//!
//! Run: `cargo bench -p bilbo-perception --bench settled`

use bilbo_metrics::{BagProfile, MetricsConfig, MetricsMode};
use bilbo_perception::Perception;
use bilbo_shm_types::{MarkerFrame, MarkerSource, SettledRequest};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

/// A rim ring with inside-rim and bottom markers, `n` markers in all, with a per-frame
/// sub-millimetre jitter.
fn cloud(n: usize, k: u64) -> Vec<[f64; 3]> {
    let rim = n * 2 / 3;
    (0..n)
        .map(|i| {
            let j = 0.0004 * ((((i as u64) * 7 + k * 13) % 11) as f64 / 5.0 - 1.0);
            if i < rim {
                let t = i as f64 * std::f64::consts::TAU / rim as f64;
                let r = if i % 2 == 0 { 0.1 } else { 0.09 };
                let y = if i % 2 == 0 { 1.0 } else { 0.985 };
                [r * t.sin() + j, y - j, r * t.cos()]
            } else {
                let t = (i - rim) as f64 * std::f64::consts::TAU / (n - rim) as f64;
                [0.04 * t.sin() + j, 0.75, 0.04 * t.cos()]
            }
        })
        .collect()
}

fn fed(mode: MetricsMode, markers: usize, frames: u64) -> Perception {
    let cfg = MetricsConfig {
        mode,
        ..MetricsConfig::default()
    };
    let mut p = Perception::new(BagProfile::builtin("B").expect("bag B").clone(), cfg)
        .expect("valid config");
    for k in 1..=frames {
        let f = MarkerFrame::from_points(k, k * 8_333_333, MarkerSource::Sim, &cloud(markers, k))
            .expect("fits");
        p.process(&f).expect("a good frame");
    }
    p
}

fn settled(c: &mut Criterion) {
    let mut g = c.benchmark_group("settled_request");
    for markers in [40, 100] {
        let p = fed(MetricsMode::BilboCompatible, markers, 240);
        g.bench_with_input(
            BenchmarkId::new("bilbo_compatible_n30", markers),
            &p,
            |b, p| b.iter(|| p.settled(&SettledRequest::new(1, 30, 0))),
        );
        let p = fed(MetricsMode::Robust, markers, 240);
        for n in [15u32, 60] {
            let answer = p.settled(&SettledRequest::new(1, n, 0));
            assert!(answer.reply.validate().is_ok() && answer.reply.frames_used == n);
            g.bench_with_input(
                BenchmarkId::new(format!("robust_n{n}"), markers),
                &p,
                |b, p| b.iter(|| p.settled(&SettledRequest::new(1, n, 0))),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, settled);
criterion_main!(benches);
