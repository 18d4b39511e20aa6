//! The dependency rule of `docs/architecture.md`: the pure core crates know nothing about IPC,
//! the operating system's process machinery or real time, so each is tested in isolation with
//! time as a parameter. Checked from the manifests and sources, so it needs no build of them:
//!
//! - no core crate depends, directly or through another workspace crate, on a crate of the
//!   process layer (iceoryx2, the wire contract, signals, sd-notify, libc, ...);
//! - no core crate's `src/` spawns a thread or reads the wall clock; `std::time::Instant`
//!   appears only where a planner reports how long it took (`bilbo-dmp`, `bilbo-motion-planning`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The pure core: (crate name, folder).
const CORE: &[(&str, &str)] = &[
    ("bilbo-config", "config"),
    ("bilbo-trajectory", "daemon/trajectory"),
    ("bilbo-kinematics", "daemon/kinematics"),
    ("bilbo-dmp", "daemon/dmp"),
    ("bilbo-motion-planning", "daemon/planner"),
    ("bilbo-metrics", "daemon/metrics"),
    ("bilbo-mocap", "daemon/mocap"),
    ("bilbo-demonstration", "daemon/demonstration"),
    ("bilbo-plots", "daemon/plots"),
    ("bilbo-control-core", "daemon/control-core"),
    ("bilbo-episode", "daemon/episode"),
    ("bilbo-surrogate", "daemon/surrogate"),
];

/// Crates of the process layer: shared memory, signals, systemd, OS calls, sockets, threads.
const PROCESS_LAYER: &[&str] = &[
    "iceoryx2",
    "bilbo-shm-types",
    "bilbo-process",
    "bilbo-arm",
    "bilbo-control",
    "bilbo-perception",
    "bilbo-planner-service",
    "bilbo-sim-mocap",
    "libc",
    "rustix",
    "signal-hook",
    "sd-notify",
    "crossbeam",
    "tokio",
    "franka-rs",
    "foxglove",
    "tungstenite",
];

/// Where `std::time::Instant` may appear in a core crate's sources: timing reports only.
const INSTANT_ALLOWED: &[&str] = &["daemon/dmp", "daemon/planner"];

/// The names under `[dependencies]` of a manifest (not dev- or build-dependencies).
fn dependencies(manifest: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut inside = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            inside = line == "[dependencies]";
            continue;
        }
        if !inside || line.is_empty() || line.starts_with('#') {
            continue;
        }
        if let Some((key, _)) = line.split_once('=') {
            let name = key.trim().split('.').next().unwrap_or("").trim();
            if !name.is_empty() {
                out.insert(name.to_owned());
            }
        }
    }
    out
}

/// Every workspace member's name and `[dependencies]`, from the root manifest's `members`.
fn workspace() -> BTreeMap<String, BTreeSet<String>> {
    let root = bilbo_testdata::workspace_root();
    let text = std::fs::read_to_string(root.join("Cargo.toml")).expect("the workspace manifest");
    let members = text
        .split_once("members = [")
        .and_then(|(_, rest)| rest.split_once(']'))
        .map(|(list, _)| list)
        .expect("a members list");
    let mut out = BTreeMap::new();
    for member in members.split(',') {
        let dir = member.trim().trim_matches('"');
        if dir.is_empty() {
            continue;
        }
        let manifest = std::fs::read_to_string(root.join(dir).join("Cargo.toml"))
            .unwrap_or_else(|e| panic!("{dir}/Cargo.toml: {e}"));
        let name = manifest
            .lines()
            .find_map(|l| l.trim().strip_prefix("name = "))
            .map(|n| n.trim_matches('"').to_owned())
            .unwrap_or_else(|| panic!("{dir}/Cargo.toml has no package name"));
        out.insert(name, dependencies(&manifest));
    }
    out
}

#[test]
fn core_crates_depend_on_nothing_of_the_process_layer() {
    let ws = workspace();
    for (name, _) in CORE {
        assert!(ws.contains_key(*name), "{name} is not a workspace member");
        // Walk the workspace crates it depends on; record the path to each for the message.
        let mut paths: BTreeMap<String, String> = BTreeMap::new();
        let mut todo = vec![(name.to_string(), name.to_string())];
        while let Some((krate, path)) = todo.pop() {
            for dep in ws.get(&krate).into_iter().flatten() {
                let via = format!("{path} -> {dep}");
                assert!(
                    !PROCESS_LAYER.contains(&dep.as_str()),
                    "the core crate {name} depends on the process-layer crate {dep}: {via}"
                );
                if ws.contains_key(dep) && !paths.contains_key(dep) {
                    paths.insert(dep.clone(), via.clone());
                    todo.push((dep.clone(), via));
                }
            }
        }
    }
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn core_crates_spawn_no_thread_and_read_no_wall_clock() {
    let root = bilbo_testdata::workspace_root();
    for (name, dir) in CORE {
        let mut files = Vec::new();
        rust_files(&root.join(dir).join("src"), &mut files);
        for file in files {
            let text = std::fs::read_to_string(&file).expect("a source file");
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                let at = || format!("{name}: {}:{}", file.display(), i + 1);
                assert!(
                    !code.contains("std::thread") && !code.contains("thread::spawn"),
                    "{} uses threads directly",
                    at()
                );
                assert!(
                    !code.contains("SystemTime"),
                    "{} reads the wall clock",
                    at()
                );
                assert!(
                    !code.contains("Instant") || INSTANT_ALLOWED.contains(dir),
                    "{} reads a clock",
                    at()
                );
            }
        }
    }
}
