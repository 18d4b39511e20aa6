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

/// CPU time of this thread (ns) from the scheduler, if the kernel exposes it. On a shared,
/// loaded machine wall time includes the time other processes hold the CPU; this does not.
fn thread_cpu_ns() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Per-frame times: median wall µs, median CPU µs (if available), frames computed.
struct Timing {
    wall_us: f64,
    cpu_us: Option<f64>,
    frames: usize,
}

/// Medians over batches of whole passes over the frames, for at least `budget`. A batch lasts
/// about 50 ms, because the scheduler's CPU-time counter only advances at context switches and
/// ticks (1–4 ms).
fn time_rust(frames: &[Vec<[f64; 3]>], bag: &BagProfile, budget: Duration) -> Timing {
    let cfg = MetricsConfig::default();
    let pass = || {
        for f in frames {
            black_box(compute_metrics(black_box(f), bag, &cfg).unwrap());
        }
    };
    let t0 = Instant::now();
    pass();
    let passes = (0.05 / t0.elapsed().as_secs_f64()).ceil().max(1.0) as usize;
    let per_batch = (passes * frames.len()) as f64;
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    let start = Instant::now();
    while start.elapsed() < budget || wall.len() < 5 {
        let (t0, c0) = (Instant::now(), thread_cpu_ns());
        for _ in 0..passes {
            pass();
        }
        wall.push(t0.elapsed().as_secs_f64() * 1e6 / per_batch);
        if let (Some(c0), Some(c1)) = (c0, thread_cpu_ns()) {
            cpu.push((c1 - c0) / 1e3 / per_batch);
        }
    }
    Timing {
        frames: wall.len() * passes * frames.len(),
        wall_us: median(wall),
        cpu_us: (!cpu.is_empty()).then(|| median(cpu)),
    }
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

    println!("per-frame medians, µs: wall (thread CPU) [frames timed]");
    println!(
        "{:>7} | {:>28} | {:>28} | python/rust wall (cpu)",
        "markers", "rust", "python"
    );
    let fmt_cpu = |c: Option<f64>| c.map_or("n/a".to_string(), |c| format!("{c:.1}"));
    for ((n, _), r) in SETS.iter().zip(&rust) {
        let rust_col = format!("{:.1} ({}) [{}]", r.wall_us, fmt_cpu(r.cpu_us), r.frames);
        let p = py.as_ref().map(|v| &v[n.to_string()]);
        let wall = p.and_then(|p| p["per_frame_us_median"].as_f64());
        let cpu = p.and_then(|p| p["per_frame_cpu_us_median"].as_f64());
        let repeats = p.and_then(|p| p["repeats"].as_u64());
        match (wall, repeats) {
            (Some(w), Some(k)) => {
                let cpu_ratio = match (cpu, r.cpu_us) {
                    (Some(pc), Some(rc)) => format!("{:.1}x", pc / rc),
                    _ => "n/a".into(),
                };
                let py_col = format!("{w:.1} ({}) [{k}]", fmt_cpu(cpu));
                println!(
                    "{n:>7} | {rust_col:>28} | {py_col:>28} | {:.1}x ({cpu_ratio})",
                    w / r.wall_us
                );
            }
            _ => println!("{n:>7} | {rust_col:>28} | {:>28} | n/a", "n/a"),
        }
    }
}
