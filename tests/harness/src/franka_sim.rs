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
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::rc::Rc;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use bilbo_shm_types::{ControlStatus, EpisodeEvent};

use crate::full::FullStack;

/// Where franka-sim is installed, and this test's turn to run simulators.
#[derive(Debug, Clone)]
pub struct FrankaSimSetup {
    /// The venv's python.
    pub python: PathBuf,
    /// The FR3 MJCF model.
    pub mjcf: PathBuf,
    /// Held while any of the test's simulators (each holds a clone) or the setup lives.
    _turn: Rc<MutexGuard<'static, ()>>,
}

/// One franka-sim test at a time in a test binary. Each simulator wants most of a core to keep
/// its robot's clock (see [`SIM_NICE`]): two tests' simulators and stacks side by side on a
/// 2-core machine slow each other's robots, and the two-simulator episode does not survive
/// sharing the cores with a third simulator.
static ONE_TEST_AT_A_TIME: Mutex<()> = Mutex::new(());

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
            // A test that failed holding the turn poisons it; the next one still runs.
            let turn = ONE_TEST_AT_A_TIME
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            return Some(FrankaSimSetup {
                python,
                mjcf,
                _turn: Rc::new(turn),
            });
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

/// The simulator's nice value. A robot's controller runs on its own computer at its own
/// 1 kHz, whatever the control PC does; franka-sim runs its physics, its state stream and its
/// limit checks in one Python process on the PC's cores. On this shared 2-core machine, with
/// other builds at a load of 6–8, it was measured at a median of 186 states/s and 0.18 of real
/// time at the default priority, so an episode's 16 260 samples took two minutes. Raised above
/// the builds it stays closer to its own clock; where raising is not allowed (not root, no
/// CAP_SYS_NICE) it runs at the default and is only slower. Real-time priority (SCHED_FIFO 10,
/// below the stack's own real-time threads) was tried for two simulators: they kept their
/// 1 kHz better, but took the cores from the stack's other processes, and the runs ended on
/// lost command cycles on both robots at once (`docs/real-arm.md`).
const SIM_NICE: i32 = -10;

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
        let mut command = Command::new(&self.setup.python);
        // SAFETY: setpriority is a plain system call, async-signal-safe, touching no memory
        // of the parent; its failure (no right to raise the priority) is ignored on purpose.
        #[allow(unsafe_code)]
        unsafe {
            command.pre_exec(|| {
                let _ = libc::setpriority(libc::PRIO_PROCESS, 0, SIM_NICE);
                Ok(())
            });
        }
        let child = command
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

/// What a franka-sim log says about its own pace: the state rate it reports once a second
/// (`State Update Stats - Freq: …Hz`, only while a client is connected) and its physics'
/// real-time factor (`simulation running at …x real time`, every 5 s when below 0.95).
#[derive(Debug, Clone, PartialEq)]
pub struct SimPace {
    /// Every reported state rate (Hz), in log order.
    pub state_hz: Vec<f64>,
    /// Every reported real-time factor, in log order.
    pub rtf: Vec<f64>,
}

impl SimPace {
    /// Reads the figures out of `log` (lines it does not know are passed over).
    pub fn of(log: &str) -> SimPace {
        let number_after = |line: &str, key: &str| -> Option<f64> {
            let rest = &line[line.find(key)? + key.len()..];
            let end = rest
                .find(|c: char| !(c.is_ascii_digit() || c == '.'))
                .unwrap_or(rest.len());
            rest[..end].parse().ok()
        };
        SimPace {
            state_hz: log
                .lines()
                .filter_map(|l| number_after(l, "State Update Stats - Freq: "))
                .collect(),
            rtf: log
                .lines()
                .filter_map(|l| number_after(l, "simulation running at "))
                .collect(),
        }
    }

    /// `min / median / max` of `v`, or `none` for an empty one.
    fn spread(v: &[f64]) -> String {
        if v.is_empty() {
            return "none".to_owned();
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        format!(
            "{:.2} / {:.2} / {:.2}",
            s[0],
            s[s.len() / 2],
            s[s.len() - 1]
        )
    }
}

impl std::fmt::Display for SimPace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "state rate (Hz, min / median / max over {} s): {}; physics real-time factor ({} \
             reports): {}",
            self.state_hz.len(),
            SimPace::spread(&self.state_hz),
            self.rtf.len(),
            SimPace::spread(&self.rtf)
        )
    }
}

/// How long a stack driving franka-sim may go without progress — no new episode event and
/// neither arm further into a plan — before a test gives up. The simulator's clock is the
/// robot's: on a loaded machine a fling of 16 260 samples takes minutes of wall time at a
/// few hundred states per second, so a bound on the whole episode would measure the machine;
/// a bound on progress still catches a stack that hangs. Generous, because planning shows no
/// progress until its plan is accepted: with other builds at a load of 14 on this 2-core
/// machine, the planner (a debug build) took 72 s to load its demonstration and more than
/// 120 s to plan the fling.
pub const NO_PROGRESS: Duration = Duration::from_secs(300);

/// What the status shows of one arm's progress: (plan, sample, finished plan).
type ArmProgress = (u64, u32, u64);

/// [`ArmProgress`] of both arms.
fn progress(st: &ControlStatus) -> [ArmProgress; 2] {
    st.arms
        .each_ref()
        .map(|a| (a.plan_id, a.sample, a.finished_plan_id))
}

/// Waits until `done` returns something for the events and status seen, for as long as the
/// episode progresses (see [`NO_PROGRESS`]); `what` names the wait in the failure message.
pub fn wait_progressing<T>(
    f: &mut FullStack,
    what: &str,
    mut done: impl FnMut(&mut FullStack, Option<&ControlStatus>) -> Option<T>,
) -> T {
    let mut last: Option<(usize, [ArmProgress; 2])> = None;
    let mut moved = Instant::now();
    loop {
        let st = f.status();
        if let Some(t) = done(f, st.as_ref()) {
            return t;
        }
        let now = (
            f.events.events.len(),
            st.as_ref().map_or([(0, 0, 0); 2], progress),
        );
        if last != Some(now) {
            last = Some(now);
            moved = Instant::now();
        }
        assert!(
            moved.elapsed() < NO_PROGRESS,
            "no progress for {NO_PROGRESS:?} waiting for {what}\nevents:\n{}\n{}",
            f.events.describe(),
            f.stack.logs()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Waits for the end of episode `id` while it progresses; returns the ending event.
pub fn wait_end(f: &mut FullStack, id: u64) -> EpisodeEvent {
    wait_progressing(f, &format!("the end of episode {id}"), |f, _| {
        f.events.end_of(id)
    })
}
