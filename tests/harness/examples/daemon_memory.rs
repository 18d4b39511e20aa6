//! The control daemon's memory while it holds both arms: VmRSS, RssAnon, RssShmem, VmLck (from
//! `/proc/<pid>/status`) and the resident memory outside shared memory (VmRSS − RssShmem),
//! with `control.lock_memory = true` (mlockall: every mapped page resident).
//!
//! Each `--control PATH` binary (default: this build's `bilbo-control`) runs in its own private
//! stack with two simulated arms of this build, one after the other in the same run, so the
//! figures of two builds (e.g. before and after a change) are measured side by side:
//!
//! `cargo run --release -p bilbo-harness --example daemon_memory -- --control OLD --control NEW`
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use bilbo_harness::stack::bin_path;
use bilbo_shm_types::domain::unique_test_prefix;

/// The fields read, in kB.
const FIELDS: [&str; 5] = ["VmRSS", "RssAnon", "RssFile", "RssShmem", "VmLck"];

fn status_kb(pid: u32) -> Vec<(String, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    FIELDS
        .iter()
        .map(|f| {
            let kb = text
                .lines()
                .find_map(|l| l.strip_prefix(&format!("{f}:")))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
                .unwrap_or(0);
            ((*f).to_owned(), kb)
        })
        .collect()
}

fn spawn(path: &PathBuf, domain: &str, args: &[&str], log: &std::path::Path) -> Child {
    let file = std::fs::File::create(log).unwrap();
    Command::new(path)
        .args(["--domain", domain, "--prefix", "bilbo"])
        .args(args)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(file.try_clone().unwrap())
        .stderr(file)
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn measure(control: &PathBuf) -> Vec<(String, u64)> {
    let domain = unique_test_prefix();
    let dir = tempfile::tempdir().unwrap();
    let arm = bin_path("bilbo-arm");
    let mut children = vec![
        spawn(
            &arm,
            &domain,
            &["--arm", "left"],
            &dir.path().join("left.log"),
        ),
        spawn(
            &arm,
            &domain,
            &["--arm", "right"],
            &dir.path().join("right.log"),
        ),
    ];
    let recordings = format!("control.recording_dir={}", dir.path().display());
    let daemon = spawn(
        control,
        &domain,
        &["--set", "control.lock_memory=true", "--set", &recordings],
        &dir.path().join("control.log"),
    );
    let pid = daemon.id();
    children.push(daemon);
    // Holding both arms, the loops running: the largest of a few readings.
    std::thread::sleep(Duration::from_secs(4));
    let mut worst = status_kb(pid);
    for _ in 0..5 {
        std::thread::sleep(Duration::from_millis(400));
        for (w, now) in worst.iter_mut().zip(status_kb(pid)) {
            w.1 = w.1.max(now.1);
        }
    }
    for c in &mut children {
        // SIGTERM: the daemon stops the arms and exits.
        let _ = Command::new("kill").arg(c.id().to_string()).status();
    }
    for c in &mut children {
        let _ = c.wait();
    }
    let log = std::fs::read_to_string(dir.path().join("control.log")).unwrap_or_default();
    if log.contains("mlockall refused") {
        eprintln!(
            "{}: mlockall was refused, the figures are unlocked",
            control.display()
        );
    }
    worst
}

fn main() {
    let mut controls: Vec<PathBuf> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--control" {
            controls.push(args.next().expect("--control PATH").into());
        }
    }
    if controls.is_empty() {
        controls.push(bin_path("bilbo-control"));
    }
    println!(
        "{:<60} {:>9} {:>9} {:>9} {:>9} {:>9} {:>12}",
        "bilbo-control (kB)", "VmRSS", "RssAnon", "RssFile", "RssShmem", "VmLck", "RSS-shm MiB"
    );
    for c in &controls {
        let m = measure(c);
        let get = |f: &str| m.iter().find(|(n, _)| n == f).map_or(0, |(_, v)| *v);
        let outside = get("VmRSS").saturating_sub(get("RssShmem"));
        let name = c.display().to_string();
        println!(
            "{:<60} {:>9} {:>9} {:>9} {:>9} {:>9} {:>12.1}",
            &name[name.len().saturating_sub(60)..],
            get("VmRSS"),
            get("RssAnon"),
            get("RssFile"),
            get("RssShmem"),
            get("VmLck"),
            outside as f64 / 1024.0
        );
    }
}
