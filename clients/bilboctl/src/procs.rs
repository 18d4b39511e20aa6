//! The processes of one stack, started and stopped by bilboctl (`up`, `demo`).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use bilbo_shm_types::LoopMode;

use crate::failure::Failure;
use crate::stack::Stack;

/// What a stack is started with.
#[derive(Debug, Clone)]
pub struct StackSpec {
    /// iceoryx2 domain (None: the default).
    pub domain: Option<String>,
    /// Service prefix.
    pub prefix: String,
    /// Configuration file for every process.
    pub config: Option<PathBuf>,
    /// The configuration profile (`--profile`) of every process that reads the configuration.
    pub profile: Option<String>,
    /// `--set` overrides for every process that reads the configuration.
    pub overrides: Vec<String>,
    /// The bag the simulated mocap source and perception use.
    pub bag: String,
    /// Its initial state (simulated bag).
    pub state: String,
    /// Seed of the simulated bag.
    pub seed: u64,
    /// A Motive recording for the planner instead of the embedded synthetic fling.
    pub demo: Option<PathBuf>,
    /// Where the processes' logs go.
    pub log_dir: PathBuf,
    /// Extra flags for the simulated arms (e.g. a deeper jitter buffer on a noisy host).
    pub arm_flags: Vec<String>,
}

/// A started child.
#[derive(Debug)]
pub struct Proc {
    /// Its name (for messages).
    pub name: String,
    /// The child.
    pub child: Child,
}

/// The started stack.
#[derive(Debug)]
pub struct Procs {
    /// In start order.
    pub procs: Vec<Proc>,
}

/// A binary next to bilboctl's own executable.
pub fn sibling(name: &str) -> Result<PathBuf, Failure> {
    let exe = std::env::current_exe()
        .map_err(|e| Failure::Input(format!("cannot locate bilboctl's executable: {e}")))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let path = dir.join(name);
    if path.exists() {
        Ok(path)
    } else {
        Err(Failure::Input(format!(
            "{} not found next to bilboctl ({}); build the workspace's binaries \
             (`cargo build --release --workspace --bins`)",
            name,
            dir.display()
        )))
    }
}

impl StackSpec {
    fn common(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(d) = &self.domain {
            v.extend(["--domain".to_owned(), d.clone()]);
        }
        v.extend(["--prefix".to_owned(), self.prefix.clone()]);
        if let Some(c) = &self.config {
            v.extend(["--config".to_owned(), c.display().to_string()]);
        }
        v
    }

    fn with_overrides(&self) -> Vec<String> {
        let mut v = self.common();
        if let Some(p) = &self.profile {
            v.extend(["--profile".to_owned(), p.clone()]);
        }
        for o in &self.overrides {
            v.extend(["--set".to_owned(), o.clone()]);
        }
        v
    }

    /// Starts every process: both arms, the control, the planner, perception and the
    /// simulated mocap source.
    pub fn start(&self) -> Result<Procs, Failure> {
        std::fs::create_dir_all(&self.log_dir).map_err(|e| {
            Failure::Input(format!("log directory {}: {e}", self.log_dir.display()))
        })?;
        let mut procs = Procs { procs: Vec::new() };
        let spawn = |procs: &mut Procs, bin: &str, label: &str, args: Vec<String>| {
            let path = sibling(bin)?;
            let log = self.log_dir.join(format!("{label}.log"));
            let file = std::fs::File::create(&log)
                .map_err(|e| Failure::Input(format!("{}: {e}", log.display())))?;
            let err = file
                .try_clone()
                .map_err(|e| Failure::Input(format!("{}: {e}", log.display())))?;
            let child = Command::new(&path)
                .args(&args)
                .stdin(Stdio::null())
                .stdout(file)
                .stderr(err)
                .spawn()
                .map_err(|e| Failure::Input(format!("cannot start {}: {e}", path.display())))?;
            procs.procs.push(Proc {
                name: label.to_owned(),
                child,
            });
            Ok::<(), Failure>(())
        };
        for arm in ["left", "right"] {
            let mut args = self.with_overrides();
            args.extend(["--arm".to_owned(), arm.to_owned()]);
            args.extend(self.arm_flags.iter().cloned());
            spawn(&mut procs, "bilbo-arm", &format!("arm-{arm}"), args)?;
        }
        // The control refuses episodes for another bag or state than the ones perception and
        // the simulated bag were started with.
        let mut control = self.with_overrides();
        control.extend([
            "--bag".to_owned(),
            self.bag.clone(),
            "--sim-state".to_owned(),
            self.state.clone(),
        ]);
        spawn(&mut procs, "bilbo-control", "control", control)?;
        let mut planner = self.with_overrides();
        if let Some(d) = &self.demo {
            planner.extend(["--demo".to_owned(), d.display().to_string()]);
        }
        spawn(&mut procs, "bilbo-planner", "planner", planner)?;
        let mut perception = self.common();
        perception.extend(["--bag".to_owned(), self.bag.clone()]);
        spawn(&mut procs, "bilbo-perception", "perception", perception)?;
        let mut mocap = self.with_overrides();
        mocap.extend([
            "--bag".to_owned(),
            self.bag.clone(),
            "--state".to_owned(),
            self.state.clone(),
            "--seed".to_owned(),
            self.seed.to_string(),
        ]);
        spawn(&mut procs, "bilbo-sim-mocap", "sim-mocap", mocap)?;
        Ok(procs)
    }
}

/// Sends `sig` to `pid`.
pub fn signal(pid: u32, sig: i32) {
    #[allow(unsafe_code)]
    // SAFETY: kill(2) has no memory-safety preconditions; the pid is a child we have not reaped
    // (so it cannot have been reused) or one read from our own pid file.
    unsafe {
        libc::kill(pid as i32, sig);
    }
}

impl Procs {
    /// Waits until the control reports both arms holding; fails early if a child exits.
    pub fn wait_ready(&mut self, stack: &Stack, timeout: Duration) -> Result<(), Failure> {
        let deadline = Instant::now() + timeout;
        loop {
            for p in &mut self.procs {
                if let Ok(Some(status)) = p.child.try_wait() {
                    return Err(Failure::Unavailable(format!(
                        "{} exited during start-up ({status}); see its log",
                        p.name
                    )));
                }
            }
            if let Ok(s) = stack.status()
                && s.arms.iter().all(|a| a.mode == LoopMode::Holding.code())
            {
                return Ok(());
            }
            if Instant::now() > deadline {
                return Err(Failure::Unavailable(format!(
                    "the stack was not ready within {timeout:?}"
                )));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// A child that exited on its own, if any.
    pub fn exited(&mut self) -> Option<String> {
        for p in &mut self.procs {
            if let Ok(Some(status)) = p.child.try_wait() {
                return Some(format!("{} exited ({status})", p.name));
            }
        }
        None
    }

    /// Stops the stack: the control first (it stops both arms and holds them), then the rest;
    /// SIGTERM, then SIGKILL after `grace`. Returns the processes that needed SIGKILL.
    pub fn stop(&mut self, grace: Duration) -> Vec<String> {
        let order = [
            "control",
            "planner",
            "sim-mocap",
            "perception",
            "arm-left",
            "arm-right",
        ];
        let mut killed = Vec::new();
        for name in order {
            if let Some(p) = self.procs.iter_mut().find(|p| p.name == name) {
                if matches!(p.child.try_wait(), Ok(Some(_))) {
                    continue;
                }
                signal(p.child.id(), libc::SIGTERM);
                let deadline = Instant::now() + grace;
                loop {
                    if let Ok(Some(_)) = p.child.try_wait() {
                        break;
                    }
                    if Instant::now() > deadline {
                        let _ = p.child.kill();
                        let _ = p.child.wait();
                        killed.push(p.name.clone());
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
        }
        killed
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        for p in &mut self.procs {
            if matches!(p.child.try_wait(), Ok(None)) {
                let _ = p.child.kill();
                let _ = p.child.wait();
            }
        }
    }
}
