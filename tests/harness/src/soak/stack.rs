//! One life of a soak's stack: the six processes in a private domain, started, watched, asked
//! for episodes and memory samples, and stopped in order.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bilbo_shm_types::{
    CommandCode, ControlStatus, EpisodeCommand, EpisodePhase, EpisodeReply, HealthStatus,
    InitialState, LoopMode, Name, ProcessKind, ReplyStatus, open,
};

use super::SoakOptions;
use super::memory::{DomainShm, Rss};
use super::schedule::EpisodeKind;
use crate::Stack;

/// The processes of a soak's stack, in start order: (label, binary).
pub const PROCESSES: [(&str, &str); 6] = [
    ("bilbo-arm left", "bilbo-arm"),
    ("bilbo-arm right", "bilbo-arm"),
    ("bilbo-control", "bilbo-control"),
    ("bilbo-planner", "bilbo-planner"),
    ("bilbo-perception", "bilbo-perception"),
    ("bilbo-sim-mocap", "bilbo-sim-mocap"),
];

/// The supervision bounds of the soak's control, widened for a shared VM like the harness's
/// (arm-state age 1 s, arm divergence 1000 samples: [`Stack::spawn_control`]) and, beyond it,
/// the planner's and perception's heartbeat ages (1 s by default): on a loaded 2-core machine
/// a heartbeat thread has been seen to go unscheduled for just over 1 s, and an episode
/// aborted for that measures the machine, not the stack. The bounds themselves are tested with
/// a simulated clock in bilbo-control-core.
pub const WIDENED_BOUNDS: [&str; 2] = [
    "control.max_planner_age_ms=5000",
    "control.max_perception_age_ms=5000",
];

/// The simulated arms' jitter buffer (ticks) and lost-packet limit. Production is 2 and 20; the
/// harness uses 50 and 500 for a shared VM. A soak is long enough to meet the machine's rare
/// stalls of the control's real-time threads (tens of ms on a shared virtual machine), and a
/// stall mid-motion longer than the buffer makes the simulated arm execute a held
/// position, which its controller check then stops with a velocity or acceleration
/// discontinuity — an error bilbo-arm never clears. 200 ticks ride out such stalls; every
/// setpoint is still checked against the limits on both sides.
pub const ARM_FLAGS: [&str; 4] = ["--lost-packet-limit", "500", "--jitter-depth", "200"];

/// The peers whose `ready` heartbeat the soak waits for before its first episode: the control
/// aborts an episode whose planner or perception it has never heard from, and the planner is
/// `starting` until its demonstration is processed.
const PEERS: [ProcessKind; 3] = [
    ProcessKind::Planner,
    ProcessKind::Perception,
    ProcessKind::Mocap,
];

/// How long the control may take to answer a command before the soak calls it unresponsive
/// (bilboctl waits 10 s; a debug build on a loaded 2-core machine has been seen to need more).
const REPLY_TIMEOUT: Duration = Duration::from_secs(60);
/// Between two status polls while an episode runs.
const POLL: Duration = Duration::from_millis(100);

/// A sample of every process: (label, pid, memory).
pub type MemorySample = Vec<(&'static str, u32, Rss)>;

/// A running stack.
#[derive(Debug)]
pub struct SoakStack {
    stack: Stack,
    /// (label, index in the stack).
    procs: Vec<(&'static str, usize)>,
    /// Where the control writes its recordings.
    pub recordings: PathBuf,
}

/// How the wait for an episode ended.
#[derive(Debug)]
pub enum Ended {
    /// With this final reply (boxed: it is 288 bytes).
    Phase(Box<EpisodeReply>),
    /// It did not: the text says why (still running at the timeout and aborted, a process
    /// died, the control stopped answering).
    Not(String),
}

impl SoakStack {
    /// Starts every process.
    pub fn start(o: &SoakOptions) -> SoakStack {
        let mut stack = Stack::new();
        let recordings = stack.path("recordings");
        let state = o.state.name();
        let seed = o.seed.to_string();
        let mut procs = Vec::new();
        for (label, bin) in PROCESSES {
            let index = match label {
                // No `--record`: the arm keeps it in memory (see `super::recording`).
                "bilbo-arm left" | "bilbo-arm right" => {
                    let arm = label.trim_start_matches("bilbo-arm ");
                    let mut args = vec!["--arm", arm];
                    args.extend(ARM_FLAGS);
                    stack.spawn(bin, &args)
                }
                "bilbo-control" => {
                    let dir = format!("control.recording_dir={}", recordings.display());
                    let mut args = vec!["--bag", &o.bag, "--sim-state", state, "--set", &dir];
                    for b in WIDENED_BOUNDS {
                        args.extend(["--set", b]);
                    }
                    stack.spawn_control(&args)
                }
                "bilbo-perception" => stack.spawn(bin, &["--bag", &o.bag]),
                "bilbo-sim-mocap" => {
                    stack.spawn(bin, &["--bag", &o.bag, "--state", state, "--seed", &seed])
                }
                _ => stack.spawn(bin, &[]),
            };
            procs.push((label, index));
        }
        SoakStack {
            stack,
            procs,
            recordings,
        }
    }

    /// Waits until the planner, perception and the mocap source report `ready` and the control
    /// reports both arms holding, or a process dies.
    pub fn wait_ready(&mut self, timeout: Duration) -> Result<ControlStatus, String> {
        let deadline = Instant::now() + timeout;
        let mut beats = Vec::new();
        for kind in PEERS {
            let service = open::heartbeat(self.stack.node(), &self.stack.names, kind)
                .map_err(|e| format!("{} heartbeat service: {e}", kind.name()))?;
            let sub = service
                .subscriber_builder()
                .create()
                .map_err(|e| format!("{} heartbeat subscriber: {e:?}", kind.name()))?;
            beats.push((kind, service, sub, None::<HealthStatus>));
        }
        loop {
            if let Some(dead) = self.dead() {
                return Err(format!("the stack did not start: {dead}"));
            }
            for (_, _, sub, last) in &mut beats {
                while let Ok(Some(sample)) = sub.receive() {
                    let hb = *sample.payload();
                    if hb.validate().is_ok() {
                        *last = HealthStatus::from_code(hb.status);
                    }
                }
            }
            let peers_ready = beats
                .iter()
                .all(|(_, _, _, last)| *last == Some(HealthStatus::Ready));
            if peers_ready
                && let Some(st) = self.stack.status()
                && st.arms.iter().all(|a| a.mode == LoopMode::Holding.code())
            {
                return Ok(st);
            }
            if Instant::now() > deadline {
                let peers: Vec<String> = beats
                    .iter()
                    .map(|(k, _, _, last)| {
                        format!("{} {}", k.name(), last.map_or("silent", HealthStatus::name))
                    })
                    .collect();
                return Err(format!(
                    "the stack was not ready {timeout:?} after the start ({}; arm loop modes \
                     {:?})\n{}",
                    peers.join(", "),
                    self.stack.status().map(|st| st.arms.map(|a| a.mode)),
                    self.stack.logs()
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The control's newest status.
    pub fn status(&mut self) -> Option<ControlStatus> {
        self.stack.status()
    }

    /// The first process found not running: its label, exit status and last log lines.
    pub fn dead(&mut self) -> Option<String> {
        for &(label, i) in &self.procs {
            let p = self.stack.proc(i);
            if !p.running() {
                let status = p.wait(Duration::from_secs(1));
                let log = p.log_text();
                let mut tail: Vec<&str> = log.lines().rev().take(15).collect();
                tail.reverse();
                return Some(format!(
                    "{label} (pid {}) exited ({status}); its last log lines:\n    {}",
                    p.pid(),
                    tail.join("\n    ")
                ));
            }
        }
        None
    }

    /// Every process's resident memory.
    pub fn memory(&mut self) -> Result<MemorySample, String> {
        let mut out = Vec::new();
        for &(label, i) in &self.procs {
            let pid = self.stack.proc(i).pid();
            out.push((
                label,
                pid,
                Rss::of_pid(pid).map_err(|e| format!("{label}: {e}"))?,
            ));
        }
        Ok(out)
    }

    /// The domain's shared memory.
    pub fn shm(&self) -> DomainShm {
        DomainShm::measure(Path::new("/dev/shm"), &self.stack.domain).unwrap_or_default()
    }

    fn episode_command(&mut self, cmd: CommandCode) -> Result<EpisodeReply, String> {
        self.stack
            .try_command(|id| EpisodeCommand::simple(id, cmd), REPLY_TIMEOUT)
    }

    /// Starts one episode, retrying every 0.5 s for up to `retry` while the control refuses;
    /// every refusal is appended to `refusals`. Ok(episode id), or Err(the last refusal).
    pub fn start_episode(
        &mut self,
        kind: EpisodeKind,
        bag: Name,
        state: InitialState,
        retry: Duration,
        refusals: &mut Vec<String>,
    ) -> Result<u64, String> {
        let since = Instant::now();
        loop {
            let r = self
                .stack
                .try_command(|id| kind.command(id, bag, state), REPLY_TIMEOUT)?;
            if r.status == ReplyStatus::Accepted.code() {
                return Ok(r.episode_id);
            }
            let why = format!(
                "start of a {} episode refused: {}",
                kind.name(),
                r.text.as_str().unwrap_or("")
            );
            refusals.push(why.clone());
            if since.elapsed() > retry {
                return Err(why);
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    /// Polls until episode `id` ends, a process dies, the control stops answering, or
    /// `timeout` passes (then the episode is aborted).
    pub fn wait_episode(&mut self, id: u64, kind: EpisodeKind, timeout: Duration) -> Ended {
        let since = Instant::now();
        loop {
            if let Some(dead) = self.dead() {
                return Ended::Not(format!("a process died: {dead}"));
            }
            let r = match self.episode_command(CommandCode::Status) {
                Ok(r) => r,
                Err(e) => return Ended::Not(format!("the control stopped answering: {e}")),
            };
            let phase = EpisodePhase::from_code(r.phase);
            if r.episode_id == id && phase != Some(EpisodePhase::Running) {
                return Ended::Phase(Box::new(r));
            }
            if since.elapsed() > timeout {
                let _ = self.episode_command(CommandCode::Abort);
                return Ended::Not(format!(
                    "episode {id} ({}) was still running after {timeout:?}; aborted",
                    kind.name()
                ));
            }
            std::thread::sleep(POLL);
        }
    }

    /// What each process logged at `ERROR` (all of it, up to 10 lines) and `WARN` (the count
    /// and the last 3 lines), without the terminal colours.
    pub fn log_notes(&mut self) -> Vec<String> {
        let mut notes = Vec::new();
        for &(label, i) in &self.procs {
            let text = strip_ansi(&self.stack.proc(i).log_text());
            let errors: Vec<&str> = text.lines().filter(|l| l.contains(" ERROR ")).collect();
            let warns: Vec<&str> = text.lines().filter(|l| l.contains(" WARN ")).collect();
            for e in errors.iter().take(10) {
                notes.push(format!("{label} ERROR: {}", e.trim()));
            }
            if errors.len() > 10 {
                notes.push(format!("{label}: {} more ERROR lines", errors.len() - 10));
            }
            if !warns.is_empty() {
                let last: Vec<&str> = warns.iter().rev().take(3).rev().map(|l| l.trim()).collect();
                notes.push(format!(
                    "{label}: {} WARN line(s), the last: {}",
                    warns.len(),
                    last.join(" | ")
                ));
            }
        }
        notes
    }

    /// Writes every process's log to `dir/<label>.log` (created if needed).
    pub fn keep_logs(&mut self, dir: &Path) -> Result<(), String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for &(label, i) in &self.procs {
            let path = dir.join(format!("{}.log", label.replace(' ', "-")));
            std::fs::write(&path, self.stack.proc(i).log_text())
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(())
    }

    /// Stops the stack in `bilboctl down`'s order (the control first, so both arms come to
    /// rest, then the rest) with SIGTERM; returns each process's exit: (label, status, exit 0).
    pub fn stop(&mut self) -> Vec<(String, String, bool)> {
        let order = [
            "bilbo-control",
            "bilbo-planner",
            "bilbo-sim-mocap",
            "bilbo-perception",
            "bilbo-arm left",
            "bilbo-arm right",
        ];
        let mut out = Vec::new();
        for name in order {
            let Some(&(label, i)) = self.procs.iter().find(|(l, _)| *l == name) else {
                continue;
            };
            let p = self.stack.proc(i);
            if !p.running() {
                let status = p.wait(Duration::from_secs(1));
                out.push((label.to_owned(), format!("had exited ({status})"), false));
                continue;
            }
            p.signal(libc::SIGTERM);
            let deadline = Instant::now() + Duration::from_secs(30);
            while p.running() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if p.running() {
                // Dropping the stack kills it.
                out.push((
                    label.to_owned(),
                    "still running 30 s after SIGTERM (killed)".to_owned(),
                    false,
                ));
                continue;
            }
            let status = p.wait(Duration::from_secs(1));
            out.push((label.to_owned(), status.to_string(), status.success()));
        }
        out
    }
}

/// `text` without ANSI escape sequences (`ESC [ ... letter`).
fn strip_ansi(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_stripped_from_log_lines() {
        let line = "\u{1b}[2m2026-12-18T23:46:02Z\u{1b}[0m \u{1b}[33m WARN\u{1b}[0m right arm";
        assert_eq!(strip_ansi(line), "2026-12-18T23:46:02Z  WARN right arm");
    }
}
