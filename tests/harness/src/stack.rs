//! A private stack: its domain, its processes, and the test's own ports into it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use bilbo_shm_types::domain::unique_test_prefix;
use bilbo_shm_types::open::{self, EpisodeService, TrajectoryService};
use bilbo_shm_types::setpoint::BLACKBOARD_KEY;
use bilbo_shm_types::{
    BimanualSample, ControlStatus, EpisodeCommand, EpisodeReply, JOINTS, Joints, LoopMode,
    ServiceNames, TrajectoryHeader,
};
use iceoryx2::node::Node;
use iceoryx2::port::client::Client;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::ipc;

/// A binary of the workspace's release build (`<target>/release/<name>`, beside the running
/// test's own profile directory), or `None` after saying why `test` is skipped: a failure
/// under `CI=true`, where `.ci/run` builds them (`cargo build --release --workspace --bins`)
/// before the tests. For a test whose outcome depends on the stack's CPU use beside other
/// processes that need the cores (two franka-sims on a 2-core machine): a debug build's
/// processes take several times a release build's. Cargo does not rebuild it for the test, so
/// it is as fresh as the last release build; the path is printed.
pub fn release_bin_path(test: &str, name: &str) -> Option<PathBuf> {
    let profile = profile_dir();
    let path = profile
        .parent()
        .expect("target/<profile> has a parent")
        .join("release")
        .join(name);
    if path.exists() {
        eprintln!("{test}: running the release build's {}", path.display());
        return Some(path);
    }
    let why = format!(
        "{} is not built: run `cargo build --release --workspace --bins` first (`.ci/run` does)",
        path.display()
    );
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{test}: {why}; under CI=true this test must run"
    );
    eprintln!("SKIPPED {test}: {why}");
    None
}

/// A binary of the workspace, next to the running test executable.
pub fn bin_path(name: &str) -> PathBuf {
    let path = profile_dir().join(name);
    assert!(
        path.exists(),
        "{} not built: run `cargo build --workspace --bins` (or `cargo test --workspace`, which \
         builds every process binary) first",
        path.display()
    );
    path
}

/// The running test executable's profile directory: target/<profile>/deps/<test> →
/// target/<profile>.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(Path::parent)
        .expect("test executable in target/<profile>/deps")
        .to_owned()
}

/// One child process of the stack.
#[derive(Debug)]
pub struct Proc {
    /// Its binary's name.
    pub name: String,
    child: Option<Child>,
    log: PathBuf,
}

impl Proc {
    /// The pid.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Still running?
    pub fn running(&mut self) -> bool {
        match &mut self.child {
            Some(c) => matches!(c.try_wait(), Ok(None)),
            None => false,
        }
    }

    /// Sends `signal`.
    pub fn signal(&self, signal: i32) {
        if let Some(c) = &self.child {
            // SAFETY-free: kill(2) through libc is `unsafe` only because it is FFI; the pid is
            // our own live child (not yet reaped, so not reused).
            #[allow(unsafe_code)]
            unsafe {
                libc::kill(c.id() as i32, signal);
            }
        }
    }

    /// Waits for the exit (killing after `timeout`), reaps, returns the status.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let child = self.child.as_mut().expect("not yet reaped");
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = child.try_wait().expect("try_wait") {
                self.child = None;
                return status;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let status = child.wait().expect("wait after kill");
                self.child = None;
                panic!(
                    "{} did not exit within {timeout:?} (killed: {status}); its log:\n{}",
                    self.name,
                    self.log_text()
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Its stderr so far.
    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// One arm's setpoints as bilbo-arm recorded them (`--record`).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedSetpoint {
    /// seq.
    pub seq: u64,
    /// plan id (0: hold or stop).
    pub plan_id: u64,
    /// sample index.
    pub sample: u32,
    /// positions.
    pub q: Joints,
}

/// The rows of a bilbo-arm record CSV (header skipped): `ints` integer columns, then the 7
/// joint positions.
fn record_rows(path: &Path, ints: usize) -> Vec<(Vec<u64>, Joints)> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("arm record {}: {e}", path.display()));
    text.lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), ints + JOINTS, "record line {line:?}");
            let mut q = [0.0; JOINTS];
            for j in 0..JOINTS {
                q[j] = f[ints + j].parse().unwrap();
            }
            (f[..ints].iter().map(|v| v.parse().unwrap()).collect(), q)
        })
        .collect()
}

/// Reads a `bilbo-arm --record` file.
pub fn read_arm_record(path: &Path) -> Vec<RecordedSetpoint> {
    record_rows(path, 4)
        .into_iter()
        .map(|(f, q)| RecordedSetpoint {
            seq: f[0],
            plan_id: f[2],
            sample: u32::try_from(f[3]).unwrap(),
            q,
        })
        .collect()
}

/// One cycle's command as bilbo-arm recorded it (`--record-commanded`).
#[derive(Debug, Clone, PartialEq)]
pub struct CommandedSetpoint {
    /// The setpoint's seq (the daemon's numbering).
    pub seq: u64,
    /// The arm's cycle.
    pub tick: u64,
    /// positions.
    pub q: Joints,
}

/// Reads a `bilbo-arm --record-commanded` file.
pub fn read_commanded_record(path: &Path) -> Vec<CommandedSetpoint> {
    record_rows(path, 2)
        .into_iter()
        .map(|(f, q)| CommandedSetpoint {
            seq: f[0],
            tick: f[1],
            q,
        })
        .collect()
}

type TrajectoryEnds = (
    TrajectoryService<ipc::Service>,
    Publisher<ipc::Service, [BimanualSample], TrajectoryHeader>,
);
type EpisodeEnds = (
    EpisodeService<ipc::Service>,
    Client<ipc::Service, EpisodeCommand, (), EpisodeReply, ()>,
);

/// A private stack.
pub struct Stack {
    /// The iceoryx2 domain prefix.
    pub domain: String,
    /// Service names.
    pub names: ServiceNames,
    /// Scratch directory (logs, records, configs).
    pub dir: tempfile::TempDir,
    procs: Vec<Proc>,
    node: Option<Node<ipc::Service>>,
    trajectory: Option<TrajectoryEnds>,
    episode: Option<EpisodeEnds>,
    request_id: u64,
}

impl std::fmt::Debug for Stack {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stack")
            .field("domain", &self.domain)
            .finish()
    }
}

impl Default for Stack {
    fn default() -> Self {
        Stack::new()
    }
}

impl Stack {
    /// A new private domain with the test's node in it.
    pub fn new() -> Stack {
        let domain = unique_test_prefix();
        let node = bilbo_process::create_node(Some(&domain), "harness").expect("test node");
        Stack {
            names: ServiceNames::new("bilbo").unwrap(),
            dir: tempfile::tempdir().unwrap(),
            procs: Vec::new(),
            node: Some(node),
            trajectory: None,
            episode: None,
            request_id: 0,
            domain,
        }
    }

    /// The test's node.
    pub fn node(&self) -> &Node<ipc::Service> {
        self.node.as_ref().unwrap()
    }

    /// A path in the scratch directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Starts `bin` with `--domain <domain> --prefix bilbo` and `args`; returns its index.
    pub fn spawn(&mut self, bin: &str, args: &[&str]) -> usize {
        self.spawn_with_env(bin, args, &[])
    }

    /// [`Stack::spawn`] with extra environment variables (e.g. systemd's `NOTIFY_SOCKET`).
    pub fn spawn_with_env(&mut self, bin: &str, args: &[&str], env: &[(&str, &str)]) -> usize {
        let n = self.procs.len();
        let log = self.path(&format!("{bin}-{n}.log"));
        let file = std::fs::File::create(&log).unwrap();
        let child = Command::new(bin_path(bin))
            .args(["--domain", &self.domain, "--prefix", "bilbo"])
            .args(args)
            .env("RUST_LOG", "info")
            .envs(env.iter().copied())
            .stdin(Stdio::null())
            .stdout(file.try_clone().unwrap())
            .stderr(file)
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {bin}: {e}"));
        self.procs.push(Proc {
            name: bin.to_owned(),
            child: Some(child),
            log,
        });
        n
    }

    /// Starts bilbo-control with the `dev-host` configuration profile: this machine is a noisy
    /// shared VM, whose lost periods each delay an arm by one sample (the bounds' logic is
    /// tested with a simulated clock in bilbo-control-core), and the profile's lead of 50
    /// setpoints matches the 50 ms of stall the arms' 50-deep jitter buffer rides out. `extra`
    /// comes after the profile, so its `--set`s win over it. Episode recordings go to the
    /// scratch directory's `recordings/` (the embedded default, `bilbo-recordings`, is relative
    /// to the working directory: the crate's source tree under `cargo test`) unless `extra`
    /// sets `control.recording_dir` itself.
    pub fn spawn_control(&mut self, extra: &[&str]) -> usize {
        let recordings = format!(
            "control.recording_dir={}",
            self.path("recordings").display()
        );
        let mut args = vec!["--profile", bilbo_config::DEV_HOST];
        if !extra
            .iter()
            .any(|a| a.starts_with("control.recording_dir="))
        {
            args.extend(["--set", recordings.as_str()]);
        }
        args.extend_from_slice(extra);
        self.spawn("bilbo-control", &args)
    }

    /// Starts a simulated arm recording what it receives to `record_<arm>.csv`.
    pub fn spawn_arm(&mut self, arm: &str, extra: &[&str]) -> usize {
        let record = self.path(&format!("record_{arm}.csv"));
        let record = record.to_str().unwrap().to_owned();
        // This machine is a shared VM whose scheduling stalls exceed Franka's 20 ms
        // lost-packet budget now and then; the rule itself is tested in bilbo-arm's own tests.
        // For the same reason the jitter buffer is 50 ticks deep (production: 2).
        let mut args = vec![
            "--arm",
            arm,
            "--record",
            &record,
            "--lost-packet-limit",
            "500",
            "--jitter-depth",
            "50",
        ];
        args.extend_from_slice(extra);
        self.spawn("bilbo-arm", &args)
    }

    /// The process at `index`.
    pub fn proc(&mut self, index: usize) -> &mut Proc {
        &mut self.procs[index]
    }

    /// Every process's log (for failure messages).
    pub fn logs(&self) -> String {
        self.procs
            .iter()
            .map(|p| format!("----- {} -----\n{}", p.name, p.log_text()))
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Polls `cond` every 2 ms until it holds; panics after `timeout` with every log.
    pub fn wait_for(
        &mut self,
        what: &str,
        timeout: Duration,
        mut cond: impl FnMut(&mut Stack) -> bool,
    ) {
        let deadline = Instant::now() + timeout;
        while !cond(self) {
            assert!(
                Instant::now() < deadline,
                "timed out after {timeout:?} waiting for {what}\n{}",
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The control's newest status (None until the status blackboard exists and has a report).
    /// Opens, reads and lets go each time, as bilboctl does, so that the harness never keeps a
    /// dead daemon's status service alive.
    pub fn status(&mut self) -> Option<ControlStatus> {
        let board = open::open_status_blackboard(self.node(), &self.names).ok()?;
        let reader = board.reader_builder().create().ok()?;
        let entry = reader.entry::<ControlStatus>(&BLACKBOARD_KEY).ok()?;
        let s = *entry.get();
        s.validate().expect("a valid status report");
        (s.seq > 0).then_some(s)
    }

    /// Waits until the control reports both arms holding.
    pub fn wait_holding(&mut self, timeout: Duration) {
        self.wait_for("both arms holding", timeout, |s| {
            s.status()
                .is_some_and(|st| st.arms.iter().all(|a| a.mode == LoopMode::Holding.code()))
        });
    }

    /// Publishes a trajectory on the trajectory service (the test acts as the planner).
    pub fn publish_trajectory(&mut self, header: TrajectoryHeader, samples: &[BimanualSample]) {
        if self.trajectory.is_none() {
            let service = open::trajectory(self.node(), &self.names).unwrap();
            let publisher = open::trajectory_publisher(&service).unwrap();
            self.trajectory = Some((service, publisher));
        }
        let (_, publisher) = self.trajectory.as_ref().unwrap();
        let mut loan = publisher.loan_slice_uninit(samples.len()).unwrap();
        *loan.user_header_mut() = header;
        let loan = loan.write_from_fn(|i| samples[i]);
        loan.send().unwrap();
    }

    /// Sends an episode command and waits (≤ 10 s) for the reply.
    pub fn command(&mut self, make: impl FnOnce(u64) -> EpisodeCommand) -> EpisodeReply {
        self.try_command(make, Duration::from_secs(10))
            .unwrap_or_else(|e| panic!("{e}\n{}", self.logs()))
    }

    /// Sends an episode command and waits up to `timeout` for the reply; Err says what failed
    /// (for callers that report instead of panicking, such as the soak).
    pub fn try_command(
        &mut self,
        make: impl FnOnce(u64) -> EpisodeCommand,
        timeout: Duration,
    ) -> Result<EpisodeReply, String> {
        if self.episode.is_none() {
            let service = open::episode(self.node(), &self.names)
                .map_err(|e| format!("the episode service: {e}"))?;
            let client = service
                .client_builder()
                .create()
                .map_err(|e| format!("episode client: {e:?}"))?;
            self.episode = Some((service, client));
        }
        self.request_id += 1;
        let cmd = make(self.request_id);
        let (_, client) = self.episode.as_ref().unwrap();
        let pending = client
            .send_copy(cmd)
            .map_err(|e| format!("{cmd:?} not sent: {e:?}"))?;
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(r) = pending
                .receive()
                .map_err(|e| format!("reply to {cmd:?}: {e:?}"))?
            {
                let reply = *r.payload();
                reply
                    .validate()
                    .map_err(|e| format!("invalid reply to {cmd:?}: {e}"))?;
                return Ok(reply);
            }
            if Instant::now() > deadline {
                return Err(format!("no reply to {cmd:?} within {timeout:?}"));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        for p in &mut self.procs {
            if let Some(c) = &mut p.child {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
        self.trajectory = None;
        self.episode = None;
        self.node = None;
        // Nothing uses the private domain any more: remove what killed processes left.
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.domain) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}
