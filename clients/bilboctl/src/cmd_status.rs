//! `bilboctl status`: the control's report — each arm loop's mode, progress and latency
//! percentiles, the accepted/rejected counts and the latched fault.

use std::process::ExitCode;

use bilbo_process::StackArgs;
use bilbo_shm_types::{ArmLoopStatus, ControlStatus, LatencySummary, LoopMode};
use clap::Args;
use serde_json::json;

use crate::failure::Failure;
use crate::stack::Stack;

/// `bilboctl status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    stack: StackArgs,
    /// One JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

fn latency_json(l: &LatencySummary) -> serde_json::Value {
    json!({"count": l.count, "p50_us": us(l.p50_ns), "p99_us": us(l.p99_ns),
           "p99_9_us": us(l.p99_9_ns), "max_us": us(l.max_ns)})
}

fn mode_name(code: u8) -> &'static str {
    LoopMode::from_code(code).map_or("unknown", LoopMode::name)
}

fn arm_json(a: &ArmLoopStatus) -> serde_json::Value {
    json!({
        "mode": mode_name(a.mode), "realtime": a.realtime == 1, "cycles": a.cycles,
        "missed_deadlines": a.missed_deadlines, "overruns": a.overruns, "prevented": a.prevented,
        "stops": a.stops, "plan_id": a.plan_id, "finished_plan_id": a.finished_plan_id,
        "sample": a.sample, "samples": a.samples,
        "wakeup_latency": latency_json(&a.wakeup_latency),
        "period_error": latency_json(&a.period_error),
        "compute_time": latency_json(&a.compute_time),
    })
}

/// The status as JSON (also used by `watch --json`).
pub fn status_json(s: &ControlStatus) -> serde_json::Value {
    json!({
        "pid": s.pid, "seq": s.seq, "uptime_s": s.uptime_ns as f64 / 1e9,
        "accepted": s.accepted, "rejected": s.rejected,
        "left": arm_json(&s.arms[0]), "right": arm_json(&s.arms[1]),
        "last_fault": s.last_fault.as_str().unwrap_or(""),
    })
}

/// The table.
pub fn print_status(s: &ControlStatus) {
    println!(
        "bilbo-control pid {} up {:.1} s · trajectories accepted {} rejected {}",
        s.pid,
        s.uptime_ns as f64 / 1e9,
        s.accepted,
        s.rejected
    );
    println!(
        "{:<6} {:<10} {:>4} {:>10} {:>7} {:>8} {:>9} {:>9} {:>9} {:>9}  plan",
        "arm",
        "mode",
        "rt",
        "cycles",
        "missed",
        "overruns",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "max µs"
    );
    for (name, a) in [("left", &s.arms[0]), ("right", &s.arms[1])] {
        let l = &a.wakeup_latency;
        let plan = if a.plan_id != 0 {
            format!("{} at {}/{}", a.plan_id, a.sample, a.samples)
        } else {
            "-".to_owned()
        };
        println!(
            "{:<6} {:<10} {:>4} {:>10} {:>7} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>9.1}  {plan}",
            name,
            mode_name(a.mode),
            if a.realtime == 1 { "fifo" } else { "no" },
            a.cycles,
            a.missed_deadlines,
            a.overruns,
            us(l.p50_ns),
            us(l.p99_ns),
            us(l.p99_9_ns),
            us(l.max_ns)
        );
    }
    let fault = s.last_fault.as_str().unwrap_or("");
    if !fault.is_empty() {
        println!("last fault: {fault}");
    }
}

/// Runs `bilboctl status`.
pub fn run(a: StatusArgs) -> Result<ExitCode, Failure> {
    let stack = Stack::join(&a.stack)?;
    let s = stack.status()?;
    if a.json {
        println!("{}", status_json(&s));
    } else {
        print_status(&s);
    }
    Ok(ExitCode::SUCCESS)
}
