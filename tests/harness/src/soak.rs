//! The soak (issue 7): repeated simulated episodes through the real processes for a configured
//! time, with what a long unattended run must not do measured on the way — an episode that
//! never ends, a process that dies, a setpoint outside the limits, deadline misses, resident
//! memory that keeps growing.
//!
//! One stack (both simulated arms, bilbo-control, bilbo-planner, bilbo-perception,
//! bilbo-sim-mocap, in a private iceoryx2 domain: [`stack`]) runs the whole soak, because a soak
//! exists to find what accumulates in long-lived processes, the daemon's latency histograms
//! are cumulative over its life (one daemon gives exact percentiles for the whole run), and
//! memory growth is only meaningful on the same processes. It is restarted only when it cannot
//! run another episode: when the control refuses starts for [`START_RETRY`] because a fault
//! stays latched — in practice a simulated arm that stopped with a controller error, which
//! bilbo-arm never clears. Each stack life is reported on its own ([`StackLife`]); a restart is
//! reported, a death of a process ends the soak.
//!
//! Episodes follow a schedule of kinds (scheme × method, [`schedule`]) in rotation, each
//! started when the previous one has ended and its recording has been checked ([`recording`]).
//! Memory ([`memory`]) is sampled when a stack is ready, after every episode, once the warm-up
//! is over (after [`SoakOptions::steady_after`] episodes of that stack: every planner cache,
//! recorder buffer and iceoryx2 chunk the kinds use has been touched once), and at the end of
//! the stack's life; the verdict compares the end with the warm-up's highest sample
//! ([`MemoryAllowance`]).
//!
//! [`run`] returns a [`SoakReport`]; [`SoakReport::problems`] is the verdict the CI test
//! asserts on and the bench command exits on. Nothing in it is a wall-clock bound: the episode
//! timeout only tells a hung episode from a slow one, and it is minutes.

pub mod memory;
pub mod recording;
pub mod report;
pub mod schedule;
pub mod stack;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bilbo_config::JointLimits;
use bilbo_shm_types::{EpisodePhase, InitialState, Name};

pub use memory::{DomainShm, Rss};
pub use report::{EpisodeResult, MemoryAllowance, ProcessMemory, SoakReport, StackLife};
pub use schedule::{EpisodeKind, VARIED, parse_duration, parse_schedule};
use stack::{Ended, SoakStack};

/// What a soak runs.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// How long to keep starting episodes; the one running at the end is let finish (and see
    /// `min_episodes`).
    pub duration: Duration,
    /// The kinds, in rotation.
    pub schedule: Vec<EpisodeKind>,
    /// The stack's bag (A–E).
    pub bag: String,
    /// The simulated bag's initial state.
    pub state: InitialState,
    /// The simulated bag's seed (each episode's bag is seeded from it and the episode id).
    pub seed: u64,
    /// An episode still running after this long has hung (the control's own timeouts end any
    /// episode whose planner, perception or motion stalls within about a minute per action).
    pub episode_timeout: Duration,
    /// The steady-state memory sample of a stack is taken after this many of its episodes.
    pub steady_after: usize,
    /// Episodes each stack life runs even if `duration` has passed (at least `steady_after` +
    /// 1, so that the memory check always spans an episode however slow the machine is).
    pub min_episodes: usize,
    /// Check each episode's recording (setpoints against the limits), then delete it.
    pub check_recordings: bool,
    /// Where to keep what explains a bad episode once the stack's scratch directory is gone:
    /// the recordings of aborted episodes and of those whose check failed
    /// (`stack-<n>/episode-...mcap`) and, at the end of each stack life, every process's log
    /// (`stack-<n>/logs/`). None: nothing is kept.
    pub keep_dir: Option<PathBuf>,
    /// The memory growth the verdict allows.
    pub allowance: MemoryAllowance,
}

impl SoakOptions {
    /// A soak of `duration` on bag A in the hard state with the [`VARIED`] schedule, the
    /// steady sample after one round of it.
    pub fn new(duration: Duration) -> Self {
        SoakOptions {
            duration,
            schedule: VARIED.to_vec(),
            bag: "A".to_owned(),
            state: InitialState::Hard,
            seed: 1,
            episode_timeout: Duration::from_secs(600),
            steady_after: VARIED.len(),
            min_episodes: VARIED.len() + 1,
            check_recordings: true,
            keep_dir: None,
            allowance: MemoryAllowance::default(),
        }
    }
}

/// How long a start is retried while the control refuses it; a fault it latched clears once
/// its cause is gone and both arms have held for 1 s, so a refusal this long means the stack
/// cannot go on.
pub const START_RETRY: Duration = Duration::from_secs(30);

/// How one stack's life ended.
enum LifeEnd {
    /// The soak's time (and minimum episodes) are done.
    Done,
    /// The stack cannot run another episode: restart it.
    Restart(String),
    /// The soak cannot go on (a process died, an episode hung, the control stopped answering).
    Stop(String),
}

/// Runs a soak; `progress` sees each episode as it ends. Errors are for a soak that could not
/// start (bad options, the first stack not coming up); everything that goes wrong once it
/// runs is in the report.
pub fn run(
    o: &SoakOptions,
    mut progress: impl FnMut(&EpisodeResult),
) -> Result<SoakReport, String> {
    if o.schedule.is_empty() {
        return Err("the schedule is empty".to_owned());
    }
    let bag = Name::new_name(&o.bag).map_err(|e| format!("bag {:?}: {e}", o.bag))?;
    let config = bilbo_config::defaults().map_err(|e| format!("embedded defaults: {e}"))?;
    let (left, right) = config.arm_limits();
    let mut report = SoakReport::new(o);
    let started = Instant::now();
    loop {
        let launched = Instant::now();
        let mut s = SoakStack::start(o);
        let status_start = match s.wait_ready(Duration::from_secs(120)) {
            Ok(st) => st,
            Err(e) if report.lives.is_empty() => return Err(e),
            Err(e) => {
                report.stopped_early = Some(format!("a restarted stack did not start: {e}"));
                break;
            }
        };
        let sample = match s.memory() {
            Ok(m) => m,
            Err(e) if report.lives.is_empty() => return Err(e),
            Err(e) => {
                report.stopped_early = Some(format!("a restarted stack: {e}"));
                break;
            }
        };
        let mut life = StackLife::new(
            report.lives.len() + 1,
            launched.elapsed(),
            status_start,
            s.shm(),
            sample,
        );
        let end = run_life(
            o,
            &mut s,
            &mut life,
            &mut report,
            bag,
            started,
            [&left, &right],
            &mut progress,
        );
        if let Ok(sample) = s.memory() {
            for (m, (_, _, rss)) in life.memory.iter_mut().zip(sample) {
                m.end = Some(rss);
            }
        }
        life.shm_end = s.shm();
        life.status_end = s.status();
        // The notes before the stop (a stopping control logs its SIGTERM as an error), the
        // logs kept after it (with the shutdown).
        life.log_notes = s.log_notes();
        life.shutdown = s.stop();
        if let Some(dir) = &o.keep_dir
            && let Err(e) = s.keep_logs(&dir.join(format!("stack-{}", life.index)).join("logs"))
        {
            life.log_notes.push(format!("logs not kept: {e}"));
        }
        match end {
            LifeEnd::Done => {
                report.lives.push(life);
                break;
            }
            LifeEnd::Restart(why) => {
                life.restarted_because = Some(why);
                report.lives.push(life);
            }
            LifeEnd::Stop(why) => {
                report.stopped_early = Some(why);
                report.lives.push(life);
                break;
            }
        }
    }
    report.wall = started.elapsed();
    Ok(report)
}

/// Runs episodes on one stack until the soak is done or the stack cannot go on.
#[allow(clippy::too_many_arguments)]
fn run_life(
    o: &SoakOptions,
    s: &mut SoakStack,
    life: &mut StackLife,
    report: &mut SoakReport,
    bag: Name,
    started: Instant,
    limits: [&JointLimits; 2],
    progress: &mut impl FnMut(&EpisodeResult),
) -> LifeEnd {
    let min_episodes = o.min_episodes.max(o.steady_after + 1);
    let mut in_life = 0usize;
    let mut warmup_peak = vec![0u64; life.memory.len()];
    while started.elapsed() < o.duration || in_life < min_episodes {
        let kind = o.schedule[report.episodes.len() % o.schedule.len()];
        let before = s.status();
        let id = match s.start_episode(kind, bag, o.state, START_RETRY, &mut report.refusals) {
            Ok(id) => id,
            // A fresh stack that cannot run even one episode will not do better restarted.
            Err(why) if in_life == 0 => {
                return LifeEnd::Stop(format!("a fresh stack refused its first episode: {why}"));
            }
            Err(why) => return LifeEnd::Restart(why),
        };
        let since = Instant::now();
        let ended = s.wait_episode(id, kind, o.episode_timeout);
        let elapsed = since.elapsed();
        let after = s.status();
        let missed = |arm: usize| match (&before, &after) {
            (Some(b), Some(a)) => a.arms[arm]
                .missed_deadlines
                .saturating_sub(b.arms[arm].missed_deadlines),
            _ => 0,
        };
        let mut result = EpisodeResult {
            life: life.index,
            id,
            kind,
            phase: None,
            actions: 0,
            elapsed,
            text: String::new(),
            missed_deadlines: [missed(0), missed(1)],
            anon_kib: s
                .memory()
                .map(|m| m.iter().map(|(_, _, r)| r.anon_kib).collect())
                .unwrap_or_default(),
            recording: None,
            recording_error: None,
        };
        let stop = match ended {
            Ended::Phase(r) => {
                result.phase = EpisodePhase::from_code(r.phase);
                result.actions = r.actions_done;
                result.text = r.text.as_str().unwrap_or("").to_owned();
                None
            }
            Ended::Not(why) => Some(why),
        };
        if o.check_recordings
            && let Some(phase) = result.phase
        {
            match recording::read_finished(&s.recordings, id, Duration::from_secs(30)) {
                Ok(rec) => {
                    let mut check = recording::check(&rec, phase, result.actions, limits);
                    drop(rec);
                    // What explains a bad episode is kept (if asked); the rest is deleted, or a
                    // 30-minute soak would fill the disk.
                    let bad = phase == EpisodePhase::Aborted || !check.problems.is_empty();
                    match (&o.keep_dir, bad) {
                        (Some(dir), true) => {
                            let dir = dir.join(format!("stack-{}", life.index));
                            match recording::keep(&check.path, &dir) {
                                Ok(to) => check.path = to,
                                Err(e) => check.problems.push(e),
                            }
                        }
                        _ => {
                            let _ = std::fs::remove_file(&check.path);
                        }
                    }
                    result.recording = Some(check);
                }
                Err(e) => result.recording_error = Some(e),
            }
        }
        progress(&result);
        report.episodes.push(result);
        in_life += 1;
        if let Some(why) = stop {
            return LifeEnd::Stop(why);
        }
        if in_life <= o.steady_after {
            let last = report.episodes.last().map(|e| e.anon_kib.as_slice());
            for (peak, kib) in warmup_peak.iter_mut().zip(last.unwrap_or_default()) {
                *peak = (*peak).max(*kib);
            }
        }
        if in_life == o.steady_after
            && let Ok(sample) = s.memory()
        {
            for ((m, (_, _, rss)), peak) in life.memory.iter_mut().zip(sample).zip(&warmup_peak) {
                m.steady = Some(rss);
                m.warmup_peak_anon_kib = Some(*peak);
            }
            life.steady_after_episode = Some(id);
            life.shm_steady = Some(s.shm());
        }
    }
    LifeEnd::Done
}
