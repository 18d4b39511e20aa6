//! The soak bench (issue 7): repeated simulated episodes through the real processes for a
//! configured time, then the figures — episodes and their outcomes, deadline misses and
//! wake-up latency percentiles per arm (the daemon's own status), every process's resident
//! memory at start and end with the growth — and the verdict (`bilbo_harness::soak`).
//!
//! ```sh
//! cargo build --release --workspace --bins
//! cargo run --release -p bilbo-harness --example soak -- --duration 30m
//! ```
//!
//! Options: `--duration D` (default 30m; `60s`, `1h30m`, ...), `--schedule K,K,...` (episode
//! kinds in rotation: `bilbo/opt`, `dynamic-only/tau`, `refine-only`, ...; default `varied`,
//! every scheme with every method), `--bag A`, `--state hard|easy`, `--seed 1`,
//! `--episode-timeout 10m`, `--steady-after N` (episodes before the steady-state memory sample;
//! default: one round of the schedule; at least one more episode runs after it, however long
//! that takes), `--out DIR` (where every process's log and the recordings of aborted or
//! failing episodes are kept; default `bilbo-runs/soak-<unix time>`). Exit 0 when the verdict passes, 1 when it does not, 2
//! on bad arguments or a stack that does not start. Needs the workspace's binaries built in the
//! same profile.

use std::process::ExitCode;

use bilbo_harness::soak::{self, SoakOptions};
use bilbo_shm_types::InitialState;

const USAGE: &str = "usage: soak [--duration 30m] [--schedule varied|K,K,...] [--bag A] \
                     [--state hard|easy] [--seed 1] [--episode-timeout 10m] [--steady-after N] \
                     [--out DIR]";

fn options(args: &[String]) -> Result<SoakOptions, String> {
    let mut o = SoakOptions::new(std::time::Duration::from_secs(30 * 60));
    let mut steady_after = None;
    let mut out = None;
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        if flag == "--help" || flag == "-h" {
            return Err(USAGE.to_owned());
        }
        let value = it
            .next()
            .ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let bad = |why: String| format!("{flag} {value:?}: {why}");
        match flag.as_str() {
            "--duration" => o.duration = soak::parse_duration(value).map_err(bad)?,
            "--schedule" => o.schedule = soak::parse_schedule(value).map_err(bad)?,
            "--bag" => o.bag.clone_from(value),
            "--state" => {
                o.state = InitialState::from_name(value)
                    .ok_or_else(|| bad("expected hard or easy".to_owned()))?;
            }
            "--seed" => {
                o.seed = value
                    .parse()
                    .map_err(|_| bad("expected a whole number".to_owned()))?;
            }
            "--episode-timeout" => {
                o.episode_timeout = soak::parse_duration(value).map_err(bad)?;
            }
            "--steady-after" => {
                let n: usize = value
                    .parse()
                    .map_err(|_| bad("expected a number of episodes ≥ 1".to_owned()))?;
                if n == 0 {
                    return Err(bad("expected a number of episodes ≥ 1".to_owned()));
                }
                steady_after = Some(n);
            }
            "--out" => out = Some(std::path::PathBuf::from(value)),
            other => return Err(format!("unknown option {other:?}\n{USAGE}")),
        }
    }
    o.steady_after = steady_after.unwrap_or(o.schedule.len());
    o.min_episodes = o.steady_after + 1;
    o.keep_dir = Some(out.unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        std::path::Path::new("bilbo-runs").join(format!("soak-{secs}"))
    }));
    Ok(o)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let o = match options(&args) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("soak: {e}");
            return ExitCode::from(2);
        }
    };
    println!(
        "soak: starting a simulated stack (two simulated Franka arms, bilbo-control, planner, \
         perception, the surrogate bag) for {:.0} s",
        o.duration.as_secs_f64()
    );
    let report = match soak::run(&o, |e| println!("{}", e.line())) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("soak: {e}");
            return ExitCode::from(2);
        }
    };
    print!("{report}");
    if let Some(dir) = &o.keep_dir {
        println!(
            "logs of every process (and the recordings of aborted or failing episodes) in {}",
            dir.display()
        );
    }
    if report.problems().is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
