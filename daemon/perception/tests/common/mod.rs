//! What the tests share: synthetic marker clouds, child processes that are always reaped,
//! per-test iceoryx2 domains that are always cleaned up, and waits with deadlines.
#![allow(dead_code)]
#![allow(clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bilbo_shm_types::domain::remove_global_mgmt_files;
use bilbo_shm_types::{HealthStatus, Heartbeat, ProcessKind};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

/// Long enough for a loaded CI machine to start a process and open its services.
pub const TIMEOUT: Duration = Duration::from_secs(30);

/// A 10 cm rim ring of 16 markers (inside-rim markers 1.5 cm lower) above 6 bottom markers,
/// OptiTrack frame (Y up), as in the bilbo-metrics crate example; `scale` widens the ring so
/// that consecutive frames have different metrics.
pub fn round_rim(scale: f64) -> Vec<[f64; 3]> {
    let mut cloud = Vec::new();
    for i in 0..16 {
        let t = i as f64 * std::f64::consts::TAU / 16.0;
        cloud.push([0.1 * scale * t.sin(), 1.0, 0.1 * scale * t.cos()]);
        cloud.push([
            0.09 * scale * (t + 0.2).sin(),
            0.985,
            0.09 * scale * (t + 0.2).cos(),
        ]);
    }
    for i in 0..6 {
        let t = i as f64 * std::f64::consts::TAU / 6.0;
        cloud.push([0.04 * t.sin(), 0.75, 0.04 * t.cos()]);
    }
    cloud
}

/// A child process; dropping it (also when a test assertion fails) kills and reaps it. Its
/// stderr is collected (and echoed to the test's stderr) when spawned with [`ChildGuard::spawn`].
pub struct ChildGuard {
    child: Option<Child>,
    stderr: Arc<Mutex<String>>,
    reader: Option<JoinHandle<()>>,
    name: String,
}

impl ChildGuard {
    /// Spawns `program` with `args`, stdin closed, stderr collected.
    pub fn spawn(program: &str, args: &[&str]) -> ChildGuard {
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {program}: {e}"));
        let pipe = child.stderr.take().expect("piped stderr");
        let stderr = Arc::new(Mutex::new(String::new()));
        let sink = Arc::clone(&stderr);
        let name = std::path::Path::new(program)
            .file_name()
            .map_or(program.to_owned(), |n| n.to_string_lossy().into_owned());
        let tag = name.clone();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines() {
                let Ok(line) = line else { break };
                eprintln!("[{tag}] {line}");
                let mut s = sink.lock().expect("stderr buffer");
                s.push_str(&line);
                s.push('\n');
            }
        });
        ChildGuard {
            child: Some(child),
            stderr,
            reader: Some(reader),
            name,
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("child until terminate").id()
    }

    /// Whether it still runs.
    pub fn still_running(&mut self) -> bool {
        let child = self.child.as_mut().expect("child until terminate");
        child.try_wait().expect("query child").is_none()
    }

    /// Its stderr so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().expect("stderr buffer").clone()
    }

    /// Waits for it to exit by itself (killed after the deadline); its status and all stderr.
    // `try_wait` reaps the child when it has exited; the lint only knows `wait`.
    #[allow(clippy::zombie_processes)]
    pub fn wait_exit(mut self, timeout: Duration) -> (Option<ExitStatus>, String) {
        let mut child = self.child.take().expect("child until terminate");
        let deadline = Instant::now() + timeout;
        let mut status = None;
        while Instant::now() < deadline {
            if let Some(s) = child.try_wait().expect("query child") {
                status = Some(s);
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if status.is_none() {
            let _ = child.kill();
            let _ = child.wait();
        }
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
        (status, self.stderr())
    }

    /// SIGTERM, then reap with a deadline (SIGKILL after it); its status and all stderr.
    pub fn terminate(self) -> (Option<ExitStatus>, String) {
        let pid = self.pid();
        let sent = Command::new("kill")
            .args(["-TERM", &pid.to_string()])
            .status()
            .expect("run kill");
        assert!(sent.success(), "kill -TERM {pid} ({}) failed", self.name);
        self.wait_exit(TIMEOUT)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Removes the domain's global_mgmt file at the end, also when the test fails.
pub struct DomainCleanup(pub String);

impl Drop for DomainCleanup {
    fn drop(&mut self) {
        let _ = remove_global_mgmt_files(&self.0);
    }
}

/// Polls `cond` every millisecond until it holds; panics with `what` after [`TIMEOUT`].
pub fn wait_until(what: &str, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + TIMEOUT;
    while !cond() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The first sample `accept` takes, receiving until the deadline.
pub fn receive_until<T: std::fmt::Debug + Copy + iceoryx2::prelude::ZeroCopySend>(
    subscriber: &Subscriber<ipc::Service, T, ()>,
    what: &str,
    mut accept: impl FnMut(&T) -> bool,
) -> T {
    let mut found = None;
    wait_until(what, || {
        while let Some(sample) = subscriber.receive().expect("receive") {
            if accept(&sample) {
                found = Some(*sample);
                return true;
            }
        }
        false
    });
    found.expect("found")
}

/// The next heartbeat of `process` with `status` (earlier ones are checked and skipped).
pub fn heartbeat_with(
    subscriber: &Subscriber<ipc::Service, Heartbeat, ()>,
    process: ProcessKind,
    pid: u32,
    status: HealthStatus,
) -> Heartbeat {
    let field = bilbo_shm_types::Field::new("Heartbeat", "status");
    receive_until(
        subscriber,
        &format!("a {} heartbeat of {}", status.name(), process.name()),
        |h| {
            h.validate().unwrap();
            assert_eq!(h.process, process.code());
            assert_eq!(h.pid, pid);
            HealthStatus::decode(h.status, field).unwrap() == status
        },
    )
}
