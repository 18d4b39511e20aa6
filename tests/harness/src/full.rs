//! A whole simulated stack in a private domain — both simulated arms, bilbo-control,
//! bilbo-planner, bilbo-perception and the surrogate bag (bilbo-sim-mocap) — with handles to
//! kill, freeze, thaw and restart each process, to run episodes and to find the moments a
//! fault is injected at (idle, mid-fling, mid-refinement, mid-stop) from the episode's events
//! and the control's status, never from sleeps.
//!
//! The bounds are the shared-VM ones of [`Stack::spawn_control`] (arm-state age 1 s) and
//! [`Stack::spawn_arm`] (50-tick jitter buffer, 500 lost packets), and the planner and
//! perception heartbeat bounds are [`PEER_BOUND_MS`] (`control.max_planner_age_ms`,
//! `control.max_perception_age_ms`; embedded default 1000 ms) for the same reason: on this
//! 2-core VM, shared with other builds (load averages of 10 are common), a planner busy
//! planning was seen to go a whole second without its heartbeat reaching the daemon.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bilbo_recording::Recording;
use bilbo_shm_types::open;
use bilbo_shm_types::{
    ArmLoopStatus, CommandCode, ControlStatus, EpisodeCommand, EpisodeEvent, EpisodeMode,
    EpisodeReply, EpisodeStage, EventKind, InitialState, LoopMode, MethodCode, Name, ProcessKind,
    ReplyStatus,
};

use crate::Stack;
use crate::events::{self, EventLog};
use crate::stack::{CommandedSetpoint, RecordedSetpoint, read_arm_record, read_commanded_record};

/// The planner's and perception's heartbeat bound while an episode runs (ms).
pub const PEER_BOUND_MS: u64 = 3000;
/// The arm-state bound ([`Stack::spawn_control`]'s, ms).
pub const ARM_STATE_BOUND_MS: u64 = 1000;

/// How long any one step may take before a test gives up (generous: a debug build on a shared
/// 2-core VM, where a planner loading its demonstration and planning the first motion under
/// other builds' load was seen to take 50 s).
pub const STEP: Duration = Duration::from_secs(120);

/// The processes of a stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Peer {
    /// bilbo-arm --arm left.
    ArmLeft,
    /// bilbo-arm --arm right.
    ArmRight,
    /// bilbo-control.
    Control,
    /// bilbo-planner.
    Planner,
    /// bilbo-perception.
    Perception,
    /// bilbo-sim-mocap.
    Mocap,
}

impl Peer {
    /// Every process, in the order a stack is stopped: the control first, so both arms come
    /// to rest, the arms last, so they write what they received.
    pub const STOP_ORDER: [Peer; 6] = [
        Peer::Control,
        Peer::Planner,
        Peer::Mocap,
        Peer::Perception,
        Peer::ArmLeft,
        Peer::ArmRight,
    ];

    /// Every process, in start order.
    pub const ALL: [Peer; 6] = [
        Peer::ArmLeft,
        Peer::ArmRight,
        Peer::Control,
        Peer::Planner,
        Peer::Perception,
        Peer::Mocap,
    ];

    /// The binary's name.
    pub fn binary(self) -> &'static str {
        match self {
            Peer::ArmLeft | Peer::ArmRight => "bilbo-arm",
            Peer::Control => "bilbo-control",
            Peer::Planner => "bilbo-planner",
            Peer::Perception => "bilbo-perception",
            Peer::Mocap => "bilbo-sim-mocap",
        }
    }

    /// A short name for messages.
    pub fn name(self) -> &'static str {
        match self {
            Peer::ArmLeft => "left arm",
            Peer::ArmRight => "right arm",
            Peer::Control => "control",
            Peer::Planner => "planner",
            Peer::Perception => "perception",
            Peer::Mocap => "sim-mocap",
        }
    }
}

/// The bag and state every episode of these stacks uses (the surrogate bag A, hard state).
pub const BAG: &str = "A";

/// The fling's constrained DMP: tau-DMP, which a debug build plans in about 1.5 s (Opt-DMP
/// takes about 30 s there). What the stack does on a fault does not depend on the method; the
/// motion is long (a 5 s approach, then a 14.6 s fling), so "mid-fling" is easy to hit.
pub const FLING_METHOD: MethodCode = MethodCode::Tau;

/// A running stack.
pub struct FullStack {
    /// The processes and the test's ports.
    pub stack: Stack,
    /// The episode events seen so far.
    pub events: EventLog,
    /// Where the control writes its recordings.
    pub recordings: PathBuf,
    index: Vec<(Peer, usize)>,
    /// Record files of arm processes that were killed (never written).
    killed: Vec<PathBuf>,
    /// Every pid started, for the leftover check.
    pids: Vec<u32>,
    /// Every arm process started: which arm, its stack index, its record file.
    arm_records: Vec<(Peer, usize, PathBuf)>,
    extra_control: Vec<String>,
    extra_arm: [Vec<String>; 2],
    common: Vec<String>,
}

impl std::fmt::Debug for FullStack {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FullStack")
            .field("domain", &self.stack.domain)
            .finish()
    }
}

/// What the arms received and the recordings written, after the stack was stopped.
#[derive(Debug)]
pub struct Ended {
    /// Each arm process's `--record`, per arm (left, right), in start order; an arm process
    /// that was killed could not write one and is missing.
    pub records: [Vec<Vec<RecordedSetpoint>>; 2],
    /// Each arm process's `--record-commanded` (what its robot was commanded, cycle by
    /// cycle), per arm, in the same order as `records`.
    pub commanded: [Vec<Vec<CommandedSetpoint>>; 2],
    /// Each arm process's rejoins after robot cycles without a command (franka backend;
    /// `bilbo-arm --record-commanded`'s `.rejoins.csv`, empty where there is none), in the same
    /// order as `commanded`.
    pub rejoins: [Vec<Vec<crate::commanded::RejoinRecord>>; 2],
    /// Arm processes that were killed (no record).
    pub killed_arms: [usize; 2],
    /// Every recording in the recordings directory, read back, oldest episode first.
    pub recordings: Vec<Recording>,
}

impl FullStack {
    /// Starts every process (with `control_args` added to the control's command line) and
    /// waits until both arms hold.
    pub fn start(control_args: &[&str]) -> FullStack {
        FullStack::start_with_arms(control_args, [&[], &[]])
    }

    /// [`FullStack::start`] with `arm_args` (left, right) added to each arm's command line.
    pub fn start_with_arms(control_args: &[&str], arm_args: [&[&str]; 2]) -> FullStack {
        FullStack::start_configured(&[], control_args, arm_args)
    }

    /// [`FullStack::start_with_arms`] with `common` (e.g. `--set arms.left.robot=fr3`) added
    /// to the command line of every process that reads the configuration (all but
    /// bilbo-perception), before its own arguments.
    pub fn start_configured(
        common: &[&str],
        control_args: &[&str],
        arm_args: [&[&str]; 2],
    ) -> FullStack {
        let stack = Stack::new();
        let recordings = stack.path("recordings");
        let events = EventLog::new(&stack);
        let mut me = FullStack {
            stack,
            events,
            recordings,
            index: Vec::new(),
            killed: Vec::new(),
            pids: Vec::new(),
            arm_records: Vec::new(),
            extra_control: control_args.iter().map(|s| (*s).to_owned()).collect(),
            extra_arm: arm_args.map(|a| a.iter().map(|s| (*s).to_owned()).collect()),
            common: common.iter().map(|s| (*s).to_owned()).collect(),
        };
        for p in Peer::ALL {
            me.spawn(p);
        }
        me.stack.wait_holding(STEP);
        // Every peer is up (a fault injected before the daemon has heard a peer at all would
        // find it "never seen" rather than lost).
        for p in [Peer::Planner, Peer::Perception, Peer::Mocap] {
            me.wait_heartbeat(p);
        }
        me
    }

    fn spawn(&mut self, p: Peer) {
        let s = &mut self.stack;
        let i = match p {
            Peer::ArmLeft | Peer::ArmRight => {
                // Stack::spawn_arm's flags, with a record file per arm process (a restarted
                // arm must not overwrite what its predecessor received).
                let arm = if p == Peer::ArmLeft { "left" } else { "right" };
                let n = self.arm_records.len();
                let record = s.path(&format!("record_{arm}_{n}.csv"));
                let commanded = s.path(&format!("commanded_{arm}_{n}.csv"));
                let mut args: Vec<&str> = self.common.iter().map(String::as_str).collect();
                args.extend([
                    "--arm",
                    arm,
                    "--record",
                    record.to_str().expect("a UTF-8 temp path"),
                    "--record-commanded",
                    commanded.to_str().expect("a UTF-8 temp path"),
                    "--lost-packet-limit",
                    "500",
                    "--jitter-depth",
                    "50",
                ]);
                let k = usize::from(p == Peer::ArmRight);
                args.extend(self.extra_arm[k].iter().map(String::as_str));
                let i = s.spawn("bilbo-arm", &args);
                self.arm_records.push((p, i, record));
                i
            }
            Peer::Control => {
                // A new daemon numbers its episodes from 1 again: forget the old one's events.
                self.events.poll();
                self.events.events.clear();
                let dir = format!("control.recording_dir={}", self.recordings.display());
                let planner = format!("control.max_planner_age_ms={PEER_BOUND_MS}");
                let perception = format!("control.max_perception_age_ms={PEER_BOUND_MS}");
                let mut args: Vec<&str> = self.common.iter().map(String::as_str).collect();
                args.extend(["--set", &dir, "--set", &planner, "--set", &perception]);
                args.extend(self.extra_control.iter().map(String::as_str));
                s.spawn_control(&args)
            }
            // bilbo-perception reads no configuration (it takes no --set).
            Peer::Perception => s.spawn("bilbo-perception", &["--bag", BAG]),
            Peer::Planner | Peer::Mocap => {
                let mut args: Vec<&str> = self.common.iter().map(String::as_str).collect();
                if p == Peer::Mocap {
                    args.extend(["--bag", BAG, "--state", "hard", "--seed", "1"]);
                }
                s.spawn(p.binary(), &args)
            }
        };
        self.pids.push(s.proc(i).pid());
        self.index.retain(|(q, _)| *q != p);
        self.index.push((p, i));
    }

    /// The stack's index of `p`'s current process.
    pub fn index(&self, p: Peer) -> usize {
        self.index
            .iter()
            .find(|(q, _)| *q == p)
            .map(|(_, i)| *i)
            .expect("every peer was started")
    }

    /// `p`'s current pid.
    pub fn pid(&mut self, p: Peer) -> u32 {
        let i = self.index(p);
        self.stack.proc(i).pid()
    }

    /// Whether `p`'s current process runs.
    pub fn running(&mut self, p: Peer) -> bool {
        let i = self.index(p);
        self.stack.proc(i).running()
    }

    /// `kill -9` of `p`, reaped at once (a zombie would keep its iceoryx2 ports in use).
    pub fn kill(&mut self, p: Peer) {
        let i = self.index(p);
        self.stack.proc(i).signal(libc::SIGKILL);
        let _ = self.stack.proc(i).wait(STEP);
        if let Some((_, _, path)) = self.arm_records.iter().find(|(_, k, _)| *k == i) {
            self.killed.push(path.clone());
        }
    }

    /// Stops `p` in order (SIGTERM) and insists it exits 0.
    pub fn stop(&mut self, p: Peer) {
        let i = self.index(p);
        self.stack.proc(i).signal(libc::SIGTERM);
        let status = self.stack.proc(i).wait(STEP);
        assert!(
            status.success(),
            "{} did not end cleanly on SIGTERM ({status})\n{}",
            p.name(),
            self.stack.logs()
        );
    }

    /// `SIGSTOP` of `p`.
    pub fn freeze(&mut self, p: Peer) {
        let i = self.index(p);
        self.stack.proc(i).signal(libc::SIGSTOP);
    }

    /// `SIGCONT` of `p`.
    pub fn thaw(&mut self, p: Peer) {
        let i = self.index(p);
        self.stack.proc(i).signal(libc::SIGCONT);
    }

    /// Starts `p` again (after a kill) and waits for the new process's first heartbeat (the
    /// daemon judges a peer by its heartbeat: an episode started before it would be stopped
    /// at once for a peer it still thinks lost).
    pub fn restart(&mut self, p: Peer) {
        assert!(
            !self.running(p),
            "{} still runs: kill it before restarting it",
            p.name()
        );
        self.spawn(p);
        self.wait_heartbeat(p);
    }

    /// Waits for a heartbeat of `p`'s current process.
    pub fn wait_heartbeat(&mut self, p: Peer) {
        let kind = match p {
            Peer::ArmLeft => ProcessKind::ArmLeft,
            Peer::ArmRight => ProcessKind::ArmRight,
            Peer::Control => ProcessKind::Control,
            Peer::Planner => ProcessKind::Planner,
            Peer::Perception => ProcessKind::Perception,
            Peer::Mocap => ProcessKind::Mocap,
        };
        let pid = self.pid(p);
        let service =
            open::heartbeat(self.stack.node(), &self.stack.names, kind).expect("heartbeat service");
        let sub = service
            .subscriber_builder()
            .create()
            .expect("heartbeat subscriber");
        self.stack.wait_for(
            &format!("a heartbeat of the new {}", p.name()),
            STEP,
            |_| {
                let mut seen = false;
                while let Ok(Some(b)) = sub.receive() {
                    seen |= b.payload().validate().is_ok() && b.payload().pid == pid;
                }
                seen
            },
        );
    }

    /// The control's newest status.
    pub fn status(&mut self) -> Option<ControlStatus> {
        self.stack.status()
    }

    /// Waits for a status report that satisfies `cond`, and returns it.
    pub fn wait_status(
        &mut self,
        what: &str,
        mut cond: impl FnMut(&ControlStatus) -> bool,
    ) -> ControlStatus {
        let mut found = None;
        self.stack.wait_for(what, STEP, |s| {
            found = s.status().filter(|st| cond(st));
            found.is_some()
        });
        found.expect("the condition held")
    }

    /// The control's status, from a daemon that reports after `since` (its own clock): a report
    /// strictly newer than one the test already holds.
    pub fn fresh_status(&mut self, since: &ControlStatus) -> ControlStatus {
        let (pid, seq) = (since.pid, since.seq);
        self.wait_status("a newer status report", |st| st.pid != pid || st.seq > seq)
    }

    /// Starts an episode of `mode` on bag A, hard state, with the [`FLING_METHOD`]
    /// (refine-only: the linear method); returns the reply and the episode id.
    pub fn start_episode(&mut self, mode: EpisodeMode) -> (EpisodeReply, u64) {
        let method = if mode == EpisodeMode::RefinementOnly {
            MethodCode::Linear
        } else {
            FLING_METHOD
        };
        let bag = Name::new_name(BAG).expect("a bag name");
        let reply = self
            .stack
            .command(|id| EpisodeCommand::start(id, bag, InitialState::Hard, mode, method));
        let id = reply.episode_id;
        (reply, id)
    }

    /// Starts an episode and insists it was accepted.
    pub fn start_accepted(&mut self, mode: EpisodeMode) -> u64 {
        let (reply, id) = self.start_episode(mode);
        assert_eq!(
            reply.status,
            ReplyStatus::Accepted.code(),
            "episode start refused: {:?}\n{}",
            reply.text.as_str(),
            self.stack.logs()
        );
        id
    }

    /// `episode abort`.
    pub fn abort(&mut self) -> EpisodeReply {
        self.stack
            .command(|id| EpisodeCommand::simple(id, CommandCode::Abort))
    }

    /// Waits for an event of `episode_id` matching `pred`.
    pub fn wait_event(
        &mut self,
        what: &str,
        episode_id: u64,
        mut pred: impl FnMut(&EpisodeEvent) -> bool,
    ) -> EpisodeEvent {
        let deadline = Instant::now() + STEP;
        loop {
            if let Some(e) = self.events.find(episode_id, &mut pred) {
                return e;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what} (episode {episode_id})\nevents:\n{}\n{}",
                self.events.describe(),
                self.stack.logs()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Waits until `episode_id` has ended; returns the ending event.
    pub fn wait_end(&mut self, episode_id: u64) -> EpisodeEvent {
        self.wait_event("the episode's end", episode_id, |e| {
            matches!(
                events::kind(e),
                EventKind::EpisodeSucceeded | EventKind::EpisodeFailed | EventKind::EpisodeAborted
            )
        })
    }

    /// Runs an episode in `mode` to its end and insists it was not aborted (it may succeed or
    /// fail: the surrogate bag decides); returns the ending event.
    pub fn run_episode_unaborted(&mut self, mode: EpisodeMode) -> EpisodeEvent {
        let id = self.start_accepted(mode);
        let end = self.wait_end(id);
        assert_ne!(
            events::kind(&end),
            EventKind::EpisodeAborted,
            "{}",
            events::text(&end)
        );
        end
    }

    /// Waits until both arms stream an action that started in `stage` — the `nth` such action
    /// of the episode (from 1) or a later one, should the status have shown none of the `nth`
    /// one's motion in time (a refinement step lasts 0.56 s; the status comes every 100 ms
    /// from a thread a loaded host may delay) — and are past `fraction` of it; returns that
    /// status: the arms are moving.
    pub fn wait_moving(
        &mut self,
        episode_id: u64,
        stage: EpisodeStage,
        nth: usize,
        fraction: f64,
    ) -> ControlStatus {
        let deadline = Instant::now() + STEP;
        loop {
            // "plan N accepted: ..." names the plan the arms stream.
            let plans: Vec<u64> = {
                self.events.poll();
                self.events
                    .events
                    .iter()
                    .filter(|e| {
                        e.episode_id == episode_id
                            && events::kind(e) == EventKind::ActionStarted
                            && events::stage(e) == stage
                    })
                    .skip(nth - 1)
                    .filter_map(|e| {
                        events::text(e)
                            .strip_prefix("plan ")
                            .and_then(|t| t.split_whitespace().next())
                            .and_then(|n| n.parse().ok())
                    })
                    .collect()
            };
            if let Some(st) = self.status()
                && st.arms.iter().all(|a| {
                    plans.contains(&a.plan_id)
                        && a.plan_id == st.arms[0].plan_id
                        && moving_past(a, fraction)
                })
            {
                return st;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for both arms to be into a {} motion of episode {episode_id} \
                 (plans {plans:?})\nevents:\n{}\n{}",
                stage.name(),
                self.events.describe(),
                self.stack.logs()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Waits until an action of `stage` was accepted (its ActionStarted event) and returns the
    /// newest status: the arms begin the motion [`control.start_delay_ms`] (20 ms) after the
    /// acceptance, together. For motions too short to wait for a status report of (a 0.56 s
    /// refinement step); the status may still show the arms holding before the start.
    pub fn wait_step_started(&mut self, episode_id: u64, stage: EpisodeStage) -> ControlStatus {
        self.wait_event("an action's motion to start", episode_id, |e| {
            events::kind(e) == EventKind::ActionStarted && events::stage(e) == stage
        });
        self.status().expect("the control reports")
    }

    /// Aborts the episode while the arms move and waits until the status shows both arms in
    /// their synchronised stop; returns that status (mid-stop).
    pub fn abort_and_wait_stopping(&mut self) -> ControlStatus {
        let reply = self.abort();
        assert_eq!(
            reply.status,
            ReplyStatus::Accepted.code(),
            "abort refused: {:?}",
            reply.text.as_str()
        );
        self.wait_status("both arms in their synchronised stop", |st| {
            st.arms.iter().all(|a| a.mode == LoopMode::Stopping.code())
        })
    }

    /// Waits until the control reports both arms holding with no fault latched (a fault
    /// clears once its cause is gone and the arms have held for 1 s).
    pub fn wait_clear(&mut self) -> ControlStatus {
        // A report published from now on: an older one may predate a fault that just latched.
        let now = bilbo_process::monotonic_ns();
        self.wait_status("both arms holding with no fault latched", |st| {
            st.t_ns > now
                && st.arms.iter().all(|a| a.mode == LoopMode::Holding.code())
                && !st
                    .last_fault
                    .as_str()
                    .is_some_and(|f| f.starts_with("latched"))
        })
    }

    /// The recording files written so far, oldest episode first.
    pub fn recording_files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&self.recordings)
            .map(|rd| {
                rd.flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                    .collect()
            })
            .unwrap_or_default();
        files.sort_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok());
        files
    }

    /// The recording of the episode that the control numbered `episode_id` and that was written
    /// last (a restarted daemon numbers its episodes from 1 again), read back.
    pub fn recording(&self, episode_id: u64) -> Recording {
        let prefix = format!("episode-{episode_id}-");
        let path = self
            .recording_files()
            .into_iter()
            .rev()
            .find(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
            })
            .unwrap_or_else(|| {
                panic!(
                    "no recording of episode {episode_id} in {}",
                    self.recordings.display()
                )
            });
        bilbo_recording::read_recording(&path)
            .unwrap_or_else(|e| panic!("the recording {} is unreadable: {e}", path.display()))
    }

    /// [`FullStack::recording`] once the control has finished the file (it keeps an ended
    /// episode's recording open until both arms hold).
    pub fn finished_recording(&mut self, episode_id: u64) -> Recording {
        let path = self.recording(episode_id).path;
        self.finished_recording_at(&path)
    }

    /// The recording at `path`, once the control has finished it.
    pub fn finished_recording_at(&mut self, path: &std::path::Path) -> Recording {
        let deadline = Instant::now() + STEP;
        loop {
            let rec = bilbo_recording::read_recording(path)
                .unwrap_or_else(|e| panic!("the recording {} is unreadable: {e}", path.display()));
            if rec.complete {
                return rec;
            }
            assert!(
                Instant::now() < deadline,
                "the recording {} was not finished: {:?}\n{}",
                rec.path.display(),
                rec.warnings,
                self.stack.logs()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Stops every process that still runs in order (SIGTERM; the control first, so both arms
    /// come to rest, the arms last, so they write what they received), insisting each exits
    /// 0; frozen ones are thawed first. Returns the arms' records and every recording.
    pub fn finish(mut self) -> (Ended, Leftovers) {
        for p in Peer::STOP_ORDER {
            let i = self.index(p);
            if !self.stack.proc(i).running() {
                continue;
            }
            self.stack.proc(i).signal(libc::SIGCONT);
            self.stack.proc(i).signal(libc::SIGTERM);
            let status = self.stack.proc(i).wait(STEP);
            assert!(
                status.success(),
                "{} did not end cleanly on SIGTERM ({status})\n{}",
                p.name(),
                self.stack.logs()
            );
        }
        let mut records = [Vec::new(), Vec::new()];
        let mut commanded = [Vec::new(), Vec::new()];
        let mut rejoins = [Vec::new(), Vec::new()];
        let mut killed_arms = [0, 0];
        for (p, _, path) in &self.arm_records {
            let k = usize::from(*p == Peer::ArmRight);
            if self.killed.contains(path) {
                killed_arms[k] += 1;
            } else {
                records[k].push(read_arm_record(path));
                let name = path
                    .file_name()
                    .and_then(|n| n.to_str())
                    .expect("a record file name")
                    .replacen("record_", "commanded_", 1);
                let commanded_path = path.with_file_name(name);
                rejoins[k].push(crate::commanded::read_rejoins(&commanded_path));
                commanded[k].push(read_commanded_record(&commanded_path));
            }
        }
        let recordings = self
            .recording_files()
            .iter()
            .map(|p| {
                bilbo_recording::read_recording(p)
                    .unwrap_or_else(|e| panic!("the recording {} is unreadable: {e}", p.display()))
            })
            .collect();
        let leftovers = Leftovers {
            domain: self.stack.domain.clone(),
            pids: self.pids.clone(),
        };
        drop(self);
        (
            Ended {
                records,
                commanded,
                rejoins,
                killed_arms,
                recordings,
            },
            leftovers,
        )
    }
}

/// Whether an arm streams a plan and is past `fraction` of it (and not at its end).
pub fn moving_past(a: &ArmLoopStatus, fraction: f64) -> bool {
    a.mode == LoopMode::Streaming.code()
        && a.samples > 0
        && f64::from(a.sample) >= fraction * f64::from(a.samples)
        && a.sample + 1 < a.samples
}

/// What a stack must not leave behind once it is dropped.
#[derive(Debug, Clone)]
pub struct Leftovers {
    domain: String,
    pids: Vec<u32>,
}

impl Leftovers {
    /// No process of the stack is alive and no file of its domain is in /dev/shm.
    pub fn assert_none(&self) {
        for &pid in &self.pids {
            // kill(pid, 0): ESRCH once the process is gone and reaped.
            #[allow(unsafe_code)]
            // SAFETY: signal 0 only checks that the pid exists; it sends nothing.
            let alive = unsafe { libc::kill(pid as i32, 0) } == 0;
            assert!(!alive, "process {pid} of the stack is still alive");
        }
        let left: Vec<_> = std::fs::read_dir("/dev/shm")
            .map(|rd| {
                rd.flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with(&self.domain))
                    .map(|e| e.path())
                    .collect()
            })
            .unwrap_or_default();
        assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    }
}

/// One iceoryx2 node of a domain, as `Node::list` sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeSeen {
    /// Its process still runs.
    pub alive: bool,
    /// The owner process's pid (0 if iceoryx2 has no details of it).
    pub pid: i32,
    /// Its name.
    pub name: String,
}

/// Every node of `domain`: the test's view of what iceoryx2 still holds for which process (a
/// dead node's resources are reclaimed when a node is created or dropped in the domain).
pub fn nodes(domain: &str) -> Vec<NodeSeen> {
    use iceoryx2::node::{Node, NodeState, NodeView};
    use iceoryx2::prelude::{CallbackProgression, ipc};
    let config = bilbo_shm_types::domain::domain_config(domain).expect("the domain's config");
    let mut out = Vec::new();
    let seen = |alive: bool, details: &Option<iceoryx2::node::NodeDetails>| NodeSeen {
        alive,
        pid: details.as_ref().map_or(0, |d| d.process_id().value()),
        name: details
            .as_ref()
            .map_or_else(String::new, |d| d.name().as_str().to_owned()),
    };
    Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(v) => out.push(seen(true, v.details())),
            NodeState::Dead(v) => out.push(seen(false, v.details())),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => out.push(NodeSeen {
                alive: false,
                pid: 0,
                name: "(inaccessible or undefined)".into(),
            }),
        }
        CallbackProgression::Continue
    })
    .expect("Node::list");
    out
}

/// The test's reader of one arm's state blackboard (what the daemon reads each tick).
pub struct ArmStateWatch {
    _board: open::Blackboard<iceoryx2::prelude::ipc::Service>,
    _reader: iceoryx2::port::reader::Reader<iceoryx2::prelude::ipc::Service, u32>,
    entry: iceoryx2::port::reader::EntryHandle<
        iceoryx2::prelude::ipc::Service,
        u32,
        bilbo_shm_types::ArmState,
    >,
}

impl std::fmt::Debug for ArmStateWatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmStateWatch").finish()
    }
}

impl ArmStateWatch {
    /// Opens `arm`'s state blackboard in the stack's domain.
    pub fn open(stack: &Stack, arm: bilbo_shm_types::Arm) -> ArmStateWatch {
        let board = open::open_arm_state_blackboard(stack.node(), &stack.names, arm)
            .expect("the arm's state blackboard");
        let reader = board.reader_builder().create().expect("a state reader");
        let entry = reader
            .entry::<bilbo_shm_types::ArmState>(&bilbo_shm_types::setpoint::BLACKBOARD_KEY)
            .expect("the state entry");
        ArmStateWatch {
            _board: board,
            _reader: reader,
            entry,
        }
    }

    /// The newest state (validated; None if it does not validate).
    pub fn get(&self) -> Option<bilbo_shm_types::ArmState> {
        let s = *self.entry.get();
        s.validate().is_ok().then_some(s)
    }
}
