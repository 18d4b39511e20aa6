//! Access control (issue 7): a stack belongs to the Unix user that started it. Tested through
//! real processes, with a second, unprivileged user (`nobody`, uid 65534) on the same machine:
//! it can neither open the stack's shared memory nor command it, and is told why; the domain's
//! management segment, which iceoryx2 creates world-writable, is the owner's alone; and
//! `access.user` pins the stack to one user.
//!
//! Running commands as another user needs root (setpriv): without it the second-user test says
//! it is skipped — CI runs as root, so it runs there. The `access.user` test runs as anyone.
#![allow(clippy::unwrap_used)]

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::process::{Command, Output};
use std::time::Duration;

use bilbo_harness::Stack;
use bilbo_harness::stack::bin_path;

const T: Duration = Duration::from_secs(20);
const NOBODY: u32 = 65534;

fn euid() -> u32 {
    std::fs::metadata("/proc/self").unwrap().uid()
}

/// `program args` as uid/gid 65534 with no supplementary groups (a real second user has none
/// of ours), with a clean environment.
fn as_nobody(program: &str, args: &[&str]) -> Output {
    Command::new("setpriv")
        .args([
            "--reuid",
            &NOBODY.to_string(),
            "--regid",
            &NOBODY.to_string(),
            "--clear-groups",
            "--",
            program,
        ])
        .args(args)
        .env_clear()
        .env("PATH", "/usr/bin:/bin")
        .env("HOME", "/tmp")
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn domain_files(domain: &str) -> Vec<std::path::PathBuf> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(domain))
        .map(|e| e.path())
        .collect()
}

#[test]
fn a_second_user_can_neither_open_nor_command_the_stack() {
    if euid() != 0 {
        eprintln!(
            "SKIPPED: running commands as a second user (uid {NOBODY}) needs root (setpriv); \
             this test runs under CI, which runs as root"
        );
        return;
    }
    let mut s = Stack::new();
    s.spawn_arm("left", &[]);
    s.spawn_arm("right", &[]);
    let control = s.spawn_control(&[]);
    s.wait_holding(T);
    let domain = s.domain.clone();

    // Every shared-memory file of the domain is the owner's alone — the management segment
    // included, which iceoryx2 creates 0666.
    let files = domain_files(&domain);
    assert!(
        files
            .iter()
            .any(|p| p.to_string_lossy().ends_with(".global_mgmt"))
    );
    for p in &files {
        let mode = std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode & 0o077, 0, "{}: mode {mode:o}", p.display());
    }
    let root_dir = std::fs::metadata("/tmp/iceoryx2").unwrap();
    assert_eq!(root_dir.permissions().mode() & 0o007, 0, "/tmp/iceoryx2");

    let bilboctl = bin_path("bilboctl");
    let bilboctl = bilboctl.to_str().unwrap();
    // The CLI refuses with who owns the stack and what to do (exit 4).
    let status = as_nobody(bilboctl, &["status", "--domain", &domain]);
    let t = text(&status);
    assert_eq!(status.status.code(), Some(4), "{t}");
    assert!(
        t.contains("belongs to uid 0 (root)") && t.contains("sudo -u root"),
        "{t}"
    );
    let start = as_nobody(
        bilboctl,
        &[
            "episode", "--domain", &domain, "start", "--bag", "A", "--state", "hard", "--mode",
            "bilbo", "--method", "opt",
        ],
    );
    assert_eq!(start.status.code(), Some(4), "{}", text(&start));

    // A rogue process of the second user cannot touch the segments either: not the
    // management segment (world-writable as iceoryx2 creates it), not the data.
    let mgmt = files
        .iter()
        .find(|p| p.to_string_lossy().ends_with(".global_mgmt"))
        .unwrap();
    let before = std::fs::read(mgmt).unwrap();
    let write = as_nobody(
        "/bin/sh",
        &["-c", &format!("printf XXXXXXXX > '{}'", mgmt.display())],
    );
    assert!(!write.status.success(), "{}", text(&write));
    assert_eq!(std::fs::read(mgmt).unwrap(), before);
    let data = files
        .iter()
        .find(|p| p.to_string_lossy().ends_with(".data"))
        .unwrap();
    let read = as_nobody("/bin/cat", &[data.to_str().unwrap()]);
    assert!(!read.status.success(), "{}", text(&read));
    // A second user's arm process is refused at start, with the reason.
    let arm = as_nobody(
        bin_path("bilbo-arm").to_str().unwrap(),
        &["--domain", &domain, "--arm", "left"],
    );
    let t = text(&arm);
    assert_eq!(arm.status.code(), Some(1), "{t}");
    assert!(t.contains("belongs to uid 0"), "{t}");

    // The stack did not notice any of it, and its owner still commands it.
    assert!(s.proc(control).running(), "{}", s.logs());
    let own = Command::new(bilboctl)
        .args(["status", "--domain", &domain])
        .output()
        .unwrap();
    assert!(own.status.success(), "{}", text(&own));
}

#[test]
fn access_user_pins_the_stack_to_one_user() {
    let uid = euid();
    let other = if uid == NOBODY { 0 } else { NOBODY };
    let setting = format!("access.user=\"{other}\"");
    let s = Stack::new();
    // bilboctl refuses before joining (exit 4) ...
    let out = Command::new(bin_path("bilboctl"))
        .args(["status", "--domain", &s.domain, "--set", &setting])
        .output()
        .unwrap();
    let t = text(&out);
    assert_eq!(out.status.code(), Some(4), "{t}");
    assert!(
        t.contains(&format!("access.user = \"{other}\"")) && t.contains(&format!("uid {uid}")),
        "{t}"
    );
    // ... and a process refuses to start (exit 1).
    let out = Command::new(bin_path("bilbo-control"))
        .args(["--domain", &s.domain, "--set", &setting])
        .output()
        .unwrap();
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains("access.user"), "{t}");
    // Its own user is accepted.
    let out = Command::new(bin_path("bilboctl"))
        .args([
            "config",
            "check",
            "--set",
            &format!("access.user=\"{uid}\""),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
}
