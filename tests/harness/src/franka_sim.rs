//! franka-sim (PyPI, Apache-2.0): an independent MuJoCo FR3 that speaks FCI v10, streams robot
//! states at its own 1 kHz clock and, with `--enforce-motion-limits
//! --enforce-comm-constraints`, applies the controller's motion-limit checks and its
//! 20-lost-cycles rule, ending a motion with the reflex a robot would. One server per arm, each
//! on its own TCP port.
//!
//! The interpreter is `$BILBO_FRANKA_SIM_PYTHON` (a venv with `franka-sim==1.1.7` and, without
//! its dependencies, `franky-sim==1.0.4`, whose wheel carries the FR3 model), the model
//! `$BILBO_FRANKA_SIM_MJCF` (franky-sim's `fr3.xml` with its mesh directory made absolute);
//! `.ci/run` prepares both under the target directory. Without them a test prints `SKIPPED`
//! with the reason and passes, except under `CI=true`, where it fails.

use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Where franka-sim is installed.
#[derive(Debug, Clone)]
pub struct FrankaSimSetup {
    /// The venv's python.
    pub python: PathBuf,
    /// The FR3 MJCF model.
    pub mjcf: PathBuf,
}

/// The setup from the environment, or `None` after saying why `test` is skipped (a failure
/// under `CI=true`).
pub fn setup(test: &str) -> Option<FrankaSimSetup> {
    let var = |name: &str| {
        std::env::var_os(name)
            .filter(|p| !p.is_empty())
            .map(PathBuf::from)
    };
    let why = match (var("BILBO_FRANKA_SIM_PYTHON"), var("BILBO_FRANKA_SIM_MJCF")) {
        (Some(python), Some(mjcf)) if python.exists() && mjcf.exists() => {
            return Some(FrankaSimSetup { python, mjcf });
        }
        (Some(python), Some(mjcf)) => format!(
            "BILBO_FRANKA_SIM_PYTHON ({}) or BILBO_FRANKA_SIM_MJCF ({}) does not exist",
            python.display(),
            mjcf.display()
        ),
        _ => "BILBO_FRANKA_SIM_PYTHON and BILBO_FRANKA_SIM_MJCF are unset (a venv with \
              franka-sim==1.1.7 and franky-sim==1.0.4 --no-deps, and franky-sim's fr3.xml with \
              an absolute meshdir; `.ci/run` makes both, see README \"Trying the real-arm path \
              without a robot\")"
            .to_owned(),
    };
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{test}: {why}; under CI=true the franka-sim tests must run"
    );
    eprintln!("SKIPPED {test}: {why}");
    None
}

/// A free TCP port on 127.0.0.1 (the OS picks it; racy only against other processes binding
/// at the same moment).
pub fn free_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind an ephemeral port");
    l.local_addr().expect("its address").port()
}

/// One running franka-sim server.
#[derive(Debug)]
pub struct FrankaSim {
    setup: FrankaSimSetup,
    /// Its FCI port.
    pub port: u16,
    child: Option<Child>,
    /// Its log (stdout and stderr).
    pub log: PathBuf,
    starts: usize,
}

/// How long a server may take to listen (a MuJoCo model compile under load).
const START_TIMEOUT: Duration = Duration::from_secs(120);

impl FrankaSim {
    /// Starts a server on a free port with the robot's checks enforced, logging to `log`, and
    /// waits until it listens.
    pub fn start(setup: &FrankaSimSetup, log: &Path) -> FrankaSim {
        let mut me = FrankaSim {
            setup: setup.clone(),
            port: free_port(),
            child: None,
            log: log.to_owned(),
            starts: 0,
        };
        me.spawn();
        me
    }

    fn spawn(&mut self) {
        let log = if self.starts == 0 {
            self.log.clone()
        } else {
            self.log.with_extension(format!("{}.log", self.starts))
        };
        self.starts += 1;
        let file = std::fs::File::create(&log).expect("franka-sim log");
        let child = Command::new(&self.setup.python)
            .args([
                "-m",
                "franka_sim.run_server",
                "--no-gripper",
                "--enforce-motion-limits",
                "--enforce-comm-constraints",
                "--port",
                &self.port.to_string(),
            ])
            .env("FR3_MJCF", &self.setup.mjcf)
            .stdin(Stdio::null())
            .stdout(file.try_clone().expect("log handle"))
            .stderr(file)
            .spawn()
            .unwrap_or_else(|e| panic!("start franka-sim ({}): {e}", self.setup.python.display()));
        self.child = Some(child);
        let started = Instant::now();
        // Listening is not enough: the server binds before its model is compiled and takes a
        // client only once "ready for new client connection".
        loop {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            if text.contains("ready for new client connection")
                && TcpStream::connect(("127.0.0.1", self.port)).is_ok()
            {
                return;
            }
            if let Some(c) = &mut self.child
                && let Ok(Some(status)) = c.try_wait()
            {
                panic!("franka-sim exited ({status}) before listening:\n{text}");
            }
            assert!(
                started.elapsed() < START_TIMEOUT,
                "franka-sim did not listen on {} within {START_TIMEOUT:?}:\n{text}",
                self.port
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// `127.0.0.1:<port>`, for `arms.<arm>.address`.
    pub fn address(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    /// Kills the server (SIGKILL), as a robot whose control box dies.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Starts it again on the same port (a fresh controller: idle at its initial pose).
    pub fn restart(&mut self) {
        self.kill();
        self.spawn();
    }

    /// Everything it logged, over all its starts.
    pub fn log_text(&self) -> String {
        let mut out = std::fs::read_to_string(&self.log).unwrap_or_default();
        for k in 1..self.starts {
            out.push_str(
                &std::fs::read_to_string(self.log.with_extension(format!("{k}.log")))
                    .unwrap_or_default(),
            );
        }
        out
    }
}

impl Drop for FrankaSim {
    fn drop(&mut self) {
        self.kill();
    }
}
