//! Side-by-side timing: this crate vs the authors' Python pipeline, on the same frames, in the
//! same run.
//!
//! ```text
//! BILBO_METRICS_PYTHON=/work/venv-metrics/bin/python \
//!     cargo run --release -p bilbo-metrics --example bench_vs_python
//! ```
//!
//! Times `compute_metrics` (BILBO-compatible mode) on `fixtures/bench/frames_<n>.csv` for
//! n = 40, 100, 300, then runs `fixtures/bench_python.py` on the same files and prints both
//! medians and the ratio. The interpreter is `$BILBO_METRICS_PYTHON` (default `python3`; it needs
//! the packages listed in `fixtures/generate.py`). For the statistically careful Rust figures use
//! the criterion bench (`cargo bench -p bilbo-metrics`); this is the comparison.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};

/// Marker count and bag of each frame set (the same table is in bench_python.py).
const SETS: [(usize, &str); 3] = [(40, "A"), (100, "E"), (300, "E")];

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

fn load_frames(n: usize) -> Vec<Vec<[f64; 3]>> {
    let text = std::fs::read_to_string(fixtures().join(format!("bench/frames_{n:03}.csv")))
        .expect("bench frames (run fixtures/generate.py)");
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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median per-frame time (µs) over batches of all frames, for at least `budget`.
fn time_rust(frames: &[Vec<[f64; 3]>], bag: &BagProfile, budget: Duration) -> (f64, usize) {
    let cfg = MetricsConfig::default();
    for f in frames {
        black_box(compute_metrics(f, bag, &cfg).unwrap());
    }
    let mut samples = Vec::new();
    let start = Instant::now();
    while start.elapsed() < budget {
        // Batches of 10 passes keep the timer overhead out of a ~20 µs measurement.
        let t0 = Instant::now();
        for _ in 0..10 {
            for f in frames {
                black_box(compute_metrics(black_box(f), bag, &cfg).unwrap());
            }
        }
        samples.push(t0.elapsed().as_secs_f64() * 1e6 / (10 * frames.len()) as f64);
    }
    let n = samples.len() * 10 * frames.len();
    (median(samples), n)
}

fn main() {
    let budget = Duration::from_secs(2);
    let mut rust = Vec::new();
    for (n, bag) in SETS {
        let frames = load_frames(n);
        let bag = BagProfile::builtin(bag).unwrap();
        let m = compute_metrics(&frames[0], bag, &MetricsConfig::default()).unwrap();
        eprintln!(
            "{n:>3} markers, bag {}: frame 0 -> n_filtered {}, n_rim {}, A_alpha {:.1} cm², V {:.2} L, status {}",
            bag.name,
            m.n_filtered,
            m.n_rim,
            m.area_alpha_cm2.unwrap_or(f64::NAN),
            m.volume_l.unwrap_or(f64::NAN),
            m.status
        );
        rust.push(time_rust(&frames, bag, budget));
    }

    let python = std::env::var("BILBO_METRICS_PYTHON").unwrap_or_else(|_| "python3".into());
    let output = Command::new(&python)
        .arg(fixtures().join("bench_python.py"))
        .args(["--min-seconds", "2"])
        .output();
    let py: Option<serde_json::Value> = match output {
        Ok(o) if o.status.success() => serde_json::from_slice(&o.stdout).ok(),
        Ok(o) => {
            eprintln!(
                "python pipeline failed ({}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr)
            );
            None
        }
        Err(e) => {
            eprintln!("cannot run `{python}`: {e} (set BILBO_METRICS_PYTHON)");
            None
        }
    };

    println!(
        "markers | rust median µs/frame (frames) | python median µs/frame (frames) | python/rust"
    );
    for ((n, _), (r_us, r_n)) in SETS.iter().zip(&rust) {
        let p = py.as_ref().map(|v| &v[n.to_string()]);
        match p.and_then(|p| Some((p["per_frame_us_median"].as_f64()?, p["repeats"].as_u64()?))) {
            Some((p_us, p_n)) => println!(
                "{n:>7} | {r_us:>12.1} ({r_n:>8}) | {p_us:>14.1} ({p_n:>6}) | {:>8.1}x",
                p_us / r_us
            ),
            None => println!(
                "{n:>7} | {r_us:>12.1} ({r_n:>8}) | {:>14} | {:>9}",
                "n/a", "n/a"
            ),
        }
    }
}
