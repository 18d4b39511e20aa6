//! The 1 kHz loop against cyclictest, in the same minute, with the same policy and priority.
//!
//! Runs bilbo-control with two simulated arms in a private domain for `--seconds`, reads the
//! daemon's own wake-up latency histogram (wake-up minus deadline, per arm thread) from its
//! status, then runs `cyclictest -m -p <prio> -i 1000 -t 2 -D <seconds>` (Debian `rt-tests`) and
//! prints both, with the ratio of the p99s. Needs the workspace's binaries built in the same
//! profile (`cargo build --release --workspace --bins`) and, for SCHED_FIFO, the rights
//! (root, or CAP_SYS_NICE).
//!
//! `cargo run --release -p bilbo-harness --example loop_vs_cyclictest -- --seconds 30`
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::Duration;

use bilbo_harness::Stack;

fn arg(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// p50, p99, p99.9, max (µs) from cyclictest's histogram (`-h`: one line per µs bucket).
fn cyclictest(seconds: u64, prio: u64) -> Option<[[f64; 4]; 2]> {
    let out = Command::new("cyclictest")
        .args([
            "-q",
            "-m",
            "-p",
            &prio.to_string(),
            "-i",
            "1000",
            "-t",
            "2",
            "-h",
            "20000",
        ])
        .args(["-D", &format!("{seconds}s")])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut hist: [Vec<(f64, u64)>; 2] = [Vec::new(), Vec::new()];
    let mut overflow = [0u64; 2];
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            for (i, v) in rest.split_whitespace().take(2).enumerate() {
                overflow[i] = v.parse().unwrap_or(0);
            }
            continue;
        }
        if line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() >= 3 {
            let us: f64 = f[0].parse().ok()?;
            for i in 0..2 {
                let n: u64 = f[1 + i].parse().ok()?;
                if n > 0 {
                    hist[i].push((us, n));
                }
            }
        }
    }
    let mut res = [[0.0; 4]; 2];
    for i in 0..2 {
        let total: u64 = hist[i].iter().map(|x| x.1).sum::<u64>() + overflow[i];
        let q = |p: f64| {
            let target = (p * total as f64).ceil() as u64;
            let mut acc = 0;
            for &(us, n) in &hist[i] {
                acc += n;
                if acc >= target {
                    return us;
                }
            }
            20_000.0
        };
        let max = hist[i].last().map_or(0.0, |x| x.0);
        res[i] = [
            q(0.5),
            q(0.99),
            q(0.999),
            if overflow[i] > 0 { 20_000.0 } else { max },
        ];
    }
    Some(res)
}

fn main() {
    let seconds = arg("--seconds", 30);
    let prio = arg("--priority", 80);
    let mut s = Stack::new();
    s.spawn("bilbo-arm", &["--arm", "left"]);
    s.spawn("bilbo-arm", &["--arm", "right"]);
    let prio_s = format!("control.rt_priority={prio}");
    // cyclictest holds /dev/cpu_dma_latency at 0 while it runs (the CPU never idles deeply);
    // the daemon does the same here, so both are measured under one condition
    // (on a virtual machine this setting decides the comparison, docs/realtime.md).
    s.spawn(
        "bilbo-control",
        &["--set", &prio_s, "--set", "control.cpu_dma_latency=true"],
    );
    s.wait_holding(Duration::from_secs(30));
    std::thread::sleep(Duration::from_secs(seconds));
    let st = s.status().unwrap();
    drop(s);
    println!(
        "bilbo-control, two simulated arms, {seconds} s, SCHED_FIFO {prio} (wake-up − deadline, µs):"
    );
    let mut p99_loop = 0.0f64;
    for (name, a) in [("left", &st.arms[0]), ("right", &st.arms[1])] {
        let l = &a.wakeup_latency;
        let us = |ns: u64| ns as f64 / 1e3;
        println!(
            "  {name:<6} fifo={} cycles {} p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} missed {} overruns {}",
            a.realtime,
            a.cycles,
            us(l.p50_ns),
            us(l.p99_ns),
            us(l.p99_9_ns),
            us(l.max_ns),
            a.missed_deadlines,
            a.overruns
        );
        p99_loop = p99_loop.max(us(l.p99_ns));
    }
    match cyclictest(seconds, prio) {
        Some(c) => {
            println!("cyclictest -m -p {prio} -i 1000 -t 2 -D {seconds}s (µs):");
            for (i, r) in c.iter().enumerate() {
                println!(
                    "  thread {i} p50 {:.0} p99 {:.0} p99.9 {:.0} max {:.0}",
                    r[0], r[1], r[2], r[3]
                );
            }
            let p99_ct = c[0][1].max(c[1][1]);
            println!(
                "p99 ratio bilbo/cyclictest: {:.2} (target ≤ 1.5)",
                p99_loop / p99_ct.max(1.0)
            );
        }
        None => println!("cyclictest not found: apt install rt-tests"),
    }
}
