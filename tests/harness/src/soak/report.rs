//! What a soak found: the episodes and their outcomes, each stack life's control-loop figures
//! (deadline misses and latency percentiles, from the daemon's status) and every process's
//! resident memory at start, steady state and end, and the verdict ([`SoakReport::problems`]).

use std::fmt;
use std::time::Duration;

use bilbo_shm_types::{ControlStatus, EpisodePhase, InitialState, LatencySummary};

use super::SoakOptions;
use super::memory::{DomainShm, Rss};
use super::recording::RecordingCheck;
use super::schedule::EpisodeKind;
use super::stack::{ARM_FLAGS, MemorySample, WIDENED_BOUNDS};

/// How much a process's private memory may grow after the warm-up before the verdict calls it
/// a leak: the end sample against the highest sample of the warm-up episodes (the steady sample
/// after the last of them included). The highest rather than the last, because between two
/// leak-free episodes the allocator alone moves `RssAnon` by megabytes (glibc trims freed
/// memory back to the system or keeps it, as fragmentation has it), so a steady sample that
/// happens to land low would make the next high one look like growth; a leak instead rises
/// above every earlier sample and keeps rising.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryAllowance {
    /// Growth of a process's private memory (`RssAnon`: heap, stacks), KiB.
    pub anon_kib: u64,
}

impl Default for MemoryAllowance {
    /// 4 MiB per process. What legitimately moves `RssAnon` after the warm-up is the
    /// allocator, not the program: the control's recorder buffers, freed and then trimmed or
    /// kept by glibc, move it by a few MiB from episode to episode with no trend, and the other
    /// processes stay within a fraction of a MiB of their warm-up figures. Leaks a soak exists to catch are far above 4 MiB: one 448-byte event kept per
    /// 1 kHz tick is 26 MiB a minute (the 60 s CI run catches it); one kept fling plan (5 000
    /// samples × 2 arms × 3 × 7 values, 1.6 MiB) per episode passes it after three episodes
    /// (the 30-minute bench catches it, the CI run's one steady episode does not).
    fn default() -> Self {
        MemoryAllowance { anon_kib: 4096 }
    }
}

/// One episode of the soak.
#[derive(Debug, Clone)]
pub struct EpisodeResult {
    /// The stack life it ran in (1, 2, ...).
    pub life: usize,
    /// The control's episode id (from 1 in each stack life).
    pub id: u64,
    /// What was started.
    pub kind: EpisodeKind,
    /// How it ended (None: it did not — hung, or a process died).
    pub phase: Option<EpisodePhase>,
    /// Actions done.
    pub actions: u32,
    /// From the start command to the end.
    pub elapsed: Duration,
    /// The control's status text at the end.
    pub text: String,
    /// Deadline misses during the episode, per arm (left, right).
    pub missed_deadlines: [u64; 2],
    /// Each process's `RssAnon` (KiB) right after the episode, in the stack's start order
    /// (arm left, arm right, control, planner, perception, mocap); empty if not sampled.
    pub anon_kib: Vec<u64>,
    /// The check of its recording (None: not checked or not readable).
    pub recording: Option<RecordingCheck>,
    /// Why the recording could not be read.
    pub recording_error: Option<String>,
}

fn mib(kib: u64) -> f64 {
    kib as f64 / 1024.0
}

fn signed_mib(from: u64, to: u64) -> String {
    format!("{:+.2}", (to as f64 - from as f64) / 1024.0)
}

impl EpisodeResult {
    /// Ended by the episode logic (succeeded or failed), not aborted, not hung.
    pub fn completed(&self) -> bool {
        matches!(
            self.phase,
            Some(EpisodePhase::Succeeded | EpisodePhase::Failed)
        )
    }

    /// One line: id, kind, outcome, actions, time, deadline misses, memory, recording.
    pub fn line(&self) -> String {
        let phase = self.phase.map_or("did not end", EpisodePhase::name);
        let mut s = format!(
            "[stack {}] episode {:>3} {:<17} {:<11} {:>2} actions {:>6.1} s  missed L {} R {}",
            self.life,
            self.id,
            self.kind.name(),
            phase,
            self.actions,
            self.elapsed.as_secs_f64(),
            self.missed_deadlines[0],
            self.missed_deadlines[1],
        );
        if !self.anon_kib.is_empty() {
            let parts: Vec<String> = self
                .anon_kib
                .iter()
                .map(|k| format!("{:.1}", mib(*k)))
                .collect();
            s.push_str(&format!("  anon MiB {}", parts.join("/")));
        }
        match (&self.recording, &self.recording_error) {
            (Some(r), _) if r.problems.is_empty() => {
                s.push_str(&format!(
                    "  recording ok ({:.1} MB, setpoints L {} R {} within the limits",
                    r.bytes as f64 / 1e6,
                    r.setpoints[0],
                    r.setpoints[1]
                ));
                if r.gaps != [0, 0] {
                    s.push_str(&format!(
                        "; NOT RECORDED: L {} in {} gap(s), R {} in {}",
                        r.missing[0], r.gaps[0], r.missing[1], r.gaps[1]
                    ));
                }
                s.push(')');
            }
            (Some(r), _) => s.push_str(&format!("  RECORDING: {}", r.problems.join("; "))),
            (None, Some(e)) => s.push_str(&format!("  RECORDING: {e}")),
            (None, None) => {}
        }
        if self.phase == Some(EpisodePhase::Aborted) {
            s.push_str(&format!("  ({})", self.reason()));
        }
        s
    }

    /// Why it ended, in words: the recorded outcome's reason, else the control's text.
    pub fn reason(&self) -> String {
        self.recording
            .as_ref()
            .and_then(|r| r.reason.clone())
            .unwrap_or_else(|| self.text.clone())
    }
}

/// One process's resident memory over a stack life.
#[derive(Debug, Clone)]
pub struct ProcessMemory {
    /// Its label (`bilbo-arm left`, `bilbo-control`, ...).
    pub name: &'static str,
    /// Its pid.
    pub pid: u32,
    /// When the stack was ready.
    pub start: Rss,
    /// After the warm-up episodes.
    pub steady: Option<Rss>,
    /// The highest `RssAnon` (KiB) sampled after any warm-up episode, the steady sample
    /// included: the baseline of the growth check (see [`MemoryAllowance`]).
    pub warmup_peak_anon_kib: Option<u64>,
    /// After the last episode.
    pub end: Option<Rss>,
}

impl ProcessMemory {
    /// What the end is compared with: the highest of the warm-up samples and the steady one.
    pub fn baseline_anon_kib(&self) -> Option<u64> {
        let steady = self.steady?.anon_kib;
        Some(self.warmup_peak_anon_kib.map_or(steady, |p| p.max(steady)))
    }
}

/// One stack life: from its start to its stop (the soak's end, or a restart).
#[derive(Debug, Clone)]
pub struct StackLife {
    /// 1, 2, ...
    pub index: usize,
    /// From launching the processes to every peer ready and both arms holding.
    pub startup: Duration,
    /// The control's status when the stack was ready.
    pub status_start: ControlStatus,
    /// Its status after the last episode.
    pub status_end: Option<ControlStatus>,
    /// The episode (id) after which the steady sample was taken (None: too few episodes).
    pub steady_after_episode: Option<u64>,
    /// Per process, in start order.
    pub memory: Vec<ProcessMemory>,
    /// The domain's shared memory when the stack was ready.
    pub shm_start: DomainShm,
    /// ... at the steady sample.
    pub shm_steady: Option<DomainShm>,
    /// ... at the end.
    pub shm_end: DomainShm,
    /// What the processes logged at ERROR, and their WARN counts.
    pub log_notes: Vec<String>,
    /// Each process's exit after SIGTERM at the end: (label, status, exit 0).
    pub shutdown: Vec<(String, String, bool)>,
    /// Why the soak restarted the stack after this life (None: it was the last).
    pub restarted_because: Option<String>,
}

impl StackLife {
    /// A life whose stack has just become ready.
    pub fn new(
        index: usize,
        startup: Duration,
        status_start: ControlStatus,
        shm_start: DomainShm,
        memory: MemorySample,
    ) -> Self {
        StackLife {
            index,
            startup,
            status_start,
            status_end: None,
            steady_after_episode: None,
            memory: memory
                .into_iter()
                .map(|(name, pid, start)| ProcessMemory {
                    name,
                    pid,
                    start,
                    steady: None,
                    warmup_peak_anon_kib: None,
                    end: None,
                })
                .collect(),
            shm_start,
            shm_steady: None,
            shm_end: DomainShm::default(),
            log_notes: Vec::new(),
            shutdown: Vec::new(),
            restarted_because: None,
        }
    }

    /// The memory problems of this life: private growth after the warm-up beyond `allowance`,
    /// and shared-memory segments that grew.
    fn memory_problems(&self, allowance: MemoryAllowance) -> Vec<String> {
        let mut p = Vec::new();
        if self.steady_after_episode.is_none() {
            return p;
        }
        for m in &self.memory {
            let (Some(steady), Some(end)) = (m.steady, m.end) else {
                p.push(format!(
                    "stack {}: {}: no steady or end memory sample",
                    self.index, m.name
                ));
                continue;
            };
            let base = m.baseline_anon_kib().unwrap_or(steady.anon_kib);
            let growth = end.anon_kib.saturating_sub(base);
            if growth > allowance.anon_kib {
                p.push(format!(
                    "stack {}: {} (pid {}): private memory (RssAnon) grew by {growth} KiB from \
                     the warm-up's highest {base} KiB to {} KiB at the end (allowed: {} KiB)",
                    self.index, m.name, m.pid, end.anon_kib, allowance.anon_kib
                ));
            }
        }
        if let Some(steady) = self.shm_steady
            && self.shm_end.apparent_kib > steady.apparent_kib
        {
            p.push(format!(
                "stack {}: the domain's shared memory grew from {} KiB in {} files to {} KiB \
                 in {} files after the warm-up (iceoryx2 segments are sized once)",
                self.index,
                steady.apparent_kib,
                steady.files,
                self.shm_end.apparent_kib,
                self.shm_end.files
            ));
        }
        p
    }
}

/// Everything a soak measured.
#[derive(Debug, Clone)]
pub struct SoakReport {
    /// Requested duration.
    pub duration: Duration,
    /// The schedule's kinds.
    pub schedule: Vec<EpisodeKind>,
    /// The stack's bag.
    pub bag: String,
    /// The simulated bag's initial state.
    pub state: InitialState,
    /// The simulated bag's seed.
    pub seed: u64,
    /// Episodes of a stack before its steady sample.
    pub steady_after: usize,
    /// The verdict's allowance.
    pub allowance: MemoryAllowance,
    /// From the first launch to the end of the last stack.
    pub wall: Duration,
    /// Every episode, in order.
    pub episodes: Vec<EpisodeResult>,
    /// Every refused start (the soak retried).
    pub refusals: Vec<String>,
    /// Why the soak ended before its time (a hung episode, a dead process, a stack that did
    /// not restart).
    pub stopped_early: Option<String>,
    /// The stack lives, in order.
    pub lives: Vec<StackLife>,
}

impl SoakReport {
    /// An empty report of a soak that is about to run.
    pub fn new(o: &SoakOptions) -> Self {
        SoakReport {
            duration: o.duration,
            schedule: o.schedule.clone(),
            bag: o.bag.clone(),
            state: o.state,
            seed: o.seed,
            steady_after: o.steady_after,
            allowance: o.allowance,
            wall: Duration::ZERO,
            episodes: Vec::new(),
            refusals: Vec::new(),
            stopped_early: None,
            lives: Vec::new(),
        }
    }

    /// Episodes that ended with `phase`.
    pub fn count(&self, phase: EpisodePhase) -> usize {
        self.episodes
            .iter()
            .filter(|e| e.phase == Some(phase))
            .count()
    }

    /// Setpoints checked against the limits, per arm.
    pub fn setpoints_checked(&self) -> [usize; 2] {
        let mut n = [0; 2];
        for r in self.episodes.iter().filter_map(|e| e.recording.as_ref()) {
            n[0] += r.setpoints[0];
            n[1] += r.setpoints[1];
        }
        n
    }

    /// Setpoints missing from the recordings (gaps in the tick sequence), per arm, and the
    /// episodes (stack, id) they are in.
    pub fn setpoints_missing(&self) -> ([u64; 2], Vec<(usize, u64)>) {
        let mut n = [0; 2];
        let mut episodes = Vec::new();
        for e in &self.episodes {
            if let Some(r) = &e.recording {
                n[0] += r.missing[0];
                n[1] += r.missing[1];
                if r.gaps != [0, 0] {
                    episodes.push((e.life, e.id));
                }
            }
        }
        (n, episodes)
    }

    /// Deadline misses per arm over the soak (every stack life, from ready to its end).
    pub fn missed_deadlines(&self) -> [u64; 2] {
        let mut n = [0; 2];
        for l in &self.lives {
            if let Some(end) = &l.status_end {
                for (arm, total) in n.iter_mut().enumerate() {
                    *total += end.arms[arm]
                        .missed_deadlines
                        .saturating_sub(l.status_start.arms[arm].missed_deadlines);
                }
            }
        }
        n
    }

    /// What the soak noticed that depends on how the machine scheduled the stack, so it is
    /// reported but does not fail the soak: episodes aborted by a fault (the supervision
    /// bounds are timing bounds), starts refused while such a fault was latched, stack restarts
    /// (a simulated arm that stopped itself: the setpoints it was sent are checked, so an arm
    /// error with every recorded setpoint inside the limits is one the arm's own timing
    /// caused), and setpoints the daemon did not record.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        for e in &self.episodes {
            if e.phase == Some(EpisodePhase::Aborted) {
                w.push(format!(
                    "stack {} episode {} ({}) was aborted: {}",
                    e.life,
                    e.id,
                    e.kind.name(),
                    e.reason()
                ));
            }
        }
        let refused = self.refusals.len();
        if refused > 0 {
            w.push(format!(
                "{refused} start(s) refused (retried every 0.5 s), the last: {}",
                self.refusals.last().map_or("", String::as_str)
            ));
        }
        for l in &self.lives {
            if let Some(why) = &l.restarted_because {
                w.push(format!("stack {} was restarted: {why}", l.index));
            }
        }
        let (missing, episodes) = self.setpoints_missing();
        if !episodes.is_empty() {
            w.push(format!(
                "the recordings of episode(s) {episodes:?} (stack, id) lack {} left and {} \
                 right setpoints (gaps in the tick sequence; not checked against the limits): \
                 bilbo-control drops an arm thread's tick records when its supervisor thread \
                 falls more than 4096 ticks behind (daemon/control/src/arm_loop.rs, \
                 `records_dropped`, which the daemon neither reports nor records)",
                missing[0], missing[1]
            ));
        }
        w
    }

    /// Everything that makes this soak fail (empty: it passed). Wall-clock figures (latency,
    /// deadline misses, episode durations) are reported, never judged: on a shared machine
    /// they measure the machine.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if let Some(why) = &self.stopped_early {
            p.push(format!("the soak stopped early: {why}"));
        }
        if !self.episodes.iter().any(EpisodeResult::completed) {
            p.push("no episode completed (succeeded or failed by the episode logic)".to_owned());
        }
        for e in &self.episodes {
            let at = format!("stack {} episode {}", e.life, e.id);
            if e.phase.is_none() {
                p.push(format!("{at} ({}) did not end", e.kind.name()));
            }
            if let Some(err) = &e.recording_error {
                p.push(format!("{at}: {err}"));
            }
            if let Some(r) = &e.recording {
                p.extend(r.problems.iter().map(|x| format!("{at}: {x}")));
            }
        }
        for l in &self.lives {
            for (name, status, ok) in &l.shutdown {
                if !ok {
                    p.push(format!(
                        "stack {}: {name} did not exit 0 on SIGTERM: {status}",
                        l.index
                    ));
                }
            }
            p.extend(l.memory_problems(self.allowance));
        }
        if !self.lives.iter().any(|l| l.steady_after_episode.is_some()) {
            p.push(format!(
                "no stack ran past its steady-state memory sample (due after {} episodes): \
                 memory growth was not checked",
                self.steady_after
            ));
        }
        p
    }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

fn latency(l: &LatencySummary) -> String {
    format!(
        "p50 {:>6.1}  p99 {:>7.1}  p99.9 {:>8.1}  max {:>9.1}",
        us(l.p50_ns),
        us(l.p99_ns),
        us(l.p99_9_ns),
        us(l.max_ns)
    )
}

impl fmt::Display for StackLife {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let st = self.status_end.as_ref().unwrap_or(&self.status_start);
        writeln!(
            f,
            "stack {} (ready {:.1} s after launch): bilbo-control pid {}, its whole {:.1} s life \
             (missed = wake-up later than control.deadline_budget_us; latency = wake-up − \
             deadline, µs):",
            self.index,
            self.startup.as_secs_f64(),
            st.pid,
            st.uptime_ns as f64 / 1e9
        )?;
        for (i, name) in ["left", "right"].into_iter().enumerate() {
            let a = &st.arms[i];
            let b = &self.status_start.arms[i];
            writeln!(
                f,
                "  {name:<5} {} {:>9} cycles  missed {:>5} ({} after ready)  overruns {:>5} ({} \
                 after ready)  {}",
                if a.realtime == 1 {
                    "SCHED_FIFO"
                } else {
                    "SCHED_OTHER"
                },
                a.cycles,
                a.missed_deadlines,
                a.missed_deadlines.saturating_sub(b.missed_deadlines),
                a.overruns,
                a.overruns.saturating_sub(b.overruns),
                latency(&a.wakeup_latency)
            )?;
            writeln!(
                f,
                "        compute per tick {}  · stops {} · setpoints held back by the FCI check {}",
                latency(&a.compute_time),
                a.stops,
                a.prevented
            )?;
        }
        let fault = st.last_fault.as_str().unwrap_or("");
        writeln!(
            f,
            "  trajectories accepted {}, rejected {}; last fault: {}",
            st.accepted,
            st.rejected,
            if fault.is_empty() { "none" } else { fault }
        )?;
        match self.steady_after_episode {
            Some(id) => writeln!(
                f,
                "  resident memory, MiB (VmRSS = anon + file + shmem; warm-up = episodes up \
                 to {id} of this stack):"
            )?,
            None => writeln!(
                f,
                "  resident memory, MiB (VmRSS = anon + file + shmem; no steady sample: too \
                 few episodes):"
            )?,
        }
        writeln!(
            f,
            "    {:<17} {:>7}  {:>27}  {:>27}  {:>16}",
            "process",
            "pid",
            "VmRSS start → end (growth)",
            "anon w-up peak → end (growth)",
            "shmem start → end"
        )?;
        for m in &self.memory {
            let end = m.end.unwrap_or_default();
            let base = m.baseline_anon_kib().unwrap_or(m.start.anon_kib);
            writeln!(
                f,
                "    {:<17} {:>7}  {:>7.2} → {:>7.2} ({:>7})  {:>7.2} → {:>7.2} ({:>7})  {:>6.2} → {:>6.2}",
                m.name,
                m.pid,
                mib(m.start.total_kib),
                mib(end.total_kib),
                signed_mib(m.start.total_kib, end.total_kib),
                mib(base),
                mib(end.anon_kib),
                signed_mib(base, end.anon_kib),
                mib(m.start.shmem_kib),
                mib(end.shmem_kib),
            )?;
        }
        writeln!(
            f,
            "    domain shared memory: {} files, {:.2} MiB apparent, {:.2} → {:.2} MiB written",
            self.shm_end.files,
            mib(self.shm_end.apparent_kib),
            mib(self.shm_start.allocated_kib),
            mib(self.shm_end.allocated_kib)
        )?;
        let stops: Vec<String> = self
            .shutdown
            .iter()
            .map(|(n, s, _)| format!("{n} {s}"))
            .collect();
        writeln!(f, "  shutdown (SIGTERM): {}", stops.join(", "))?;
        for n in &self.log_notes {
            writeln!(f, "  log: {n}")?;
        }
        if let Some(why) = &self.restarted_because {
            writeln!(f, "  restarted because: {why}")?;
        }
        Ok(())
    }
}

impl fmt::Display for SoakReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kinds: Vec<String> = self.schedule.iter().map(EpisodeKind::name).collect();
        writeln!(
            f,
            "soak: {:.0} s requested, {:.1} s run in {} stack life(s); bag {}, {} state, seed {}",
            self.duration.as_secs_f64(),
            self.wall.as_secs_f64(),
            self.lives.len(),
            self.bag,
            self.state.name(),
            self.seed
        )?;
        writeln!(f, "schedule (in rotation): {}", kinds.join(", "))?;
        writeln!(
            f,
            "shared-machine settings: control arm-state age 1000 ms, arm divergence 1000 \
             samples, {}; simulated arms {}",
            WIDENED_BOUNDS.join(", "),
            ARM_FLAGS.join(" ")
        )?;
        writeln!(
            f,
            "episodes: {} started, {} ended, {} completed: {} succeeded, {} failed (action \
             budget spent), {} aborted",
            self.episodes.len(),
            self.episodes.iter().filter(|e| e.phase.is_some()).count(),
            self.episodes.iter().filter(|e| e.completed()).count(),
            self.count(EpisodePhase::Succeeded),
            self.count(EpisodePhase::Failed),
            self.count(EpisodePhase::Aborted)
        )?;
        for k in &self.schedule {
            let of: Vec<&EpisodeResult> = self.episodes.iter().filter(|e| e.kind == *k).collect();
            if of.is_empty() {
                continue;
            }
            let n = |ph| of.iter().filter(|e| e.phase == Some(ph)).count();
            let actions: u32 = of.iter().map(|e| e.actions).sum();
            let secs: f64 = of.iter().map(|e| e.elapsed.as_secs_f64()).sum();
            writeln!(
                f,
                "  {:<17} {:>3}: {} succeeded, {} failed, {} aborted; mean {:.1} actions, {:.1} s",
                k.name(),
                of.len(),
                n(EpisodePhase::Succeeded),
                n(EpisodePhase::Failed),
                n(EpisodePhase::Aborted),
                f64::from(actions) / of.len() as f64,
                secs / of.len() as f64
            )?;
        }
        let checked = self.setpoints_checked();
        let (missing, _) = self.setpoints_missing();
        writeln!(
            f,
            "setpoints checked against each arm's limits (FCI check, the episodes' recordings): \
             left {}, right {} (not recorded: left {}, right {})",
            checked[0], checked[1], missing[0], missing[1]
        )?;
        let missed = self.missed_deadlines();
        writeln!(
            f,
            "deadline misses over the soak: left {}, right {}",
            missed[0], missed[1]
        )?;
        for l in &self.lives {
            write!(f, "{l}")?;
        }
        let warnings = self.warnings();
        if !warnings.is_empty() {
            writeln!(
                f,
                "noticed ({}; depends on the machine's scheduling, not a failure):",
                warnings.len()
            )?;
            for x in warnings {
                writeln!(f, "  - {x}")?;
            }
        }
        let problems = self.problems();
        if problems.is_empty() {
            writeln!(
                f,
                "verdict: passed (an episode completed, every episode ended, no process died, \
                 every process exited 0 on SIGTERM, every recorded setpoint within the limits, \
                 private memory growth after the warm-up ≤ {} KiB per process)",
                self.allowance.anon_kib
            )
        } else {
            writeln!(f, "verdict: {} problem(s):", problems.len())?;
            for x in problems {
                writeln!(f, "  - {x}")?;
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{EpisodeMode, MethodCode};

    fn rss(anon_kib: u64) -> Rss {
        Rss {
            total_kib: anon_kib + 10_000,
            anon_kib,
            file_kib: 10_000,
            shmem_kib: 0,
        }
    }

    fn episode(id: u64, phase: Option<EpisodePhase>) -> EpisodeResult {
        EpisodeResult {
            life: 1,
            id,
            kind: EpisodeKind::new(EpisodeMode::DynamicOnly, MethodCode::Opt),
            phase,
            actions: 2,
            elapsed: Duration::from_secs(30),
            text: "episode ended".into(),
            missed_deadlines: [0, 0],
            anon_kib: Vec::new(),
            recording: None,
            recording_error: None,
        }
    }

    /// A passing soak: two completed episodes, one process whose private memory went
    /// `steady` → `end` KiB after episode 1.
    fn report(steady: u64, end: u64) -> SoakReport {
        let o = SoakOptions::new(Duration::from_secs(60));
        let mut r = SoakReport::new(&o);
        r.episodes = vec![
            episode(1, Some(EpisodePhase::Succeeded)),
            episode(2, Some(EpisodePhase::Failed)),
        ];
        let mut life = StackLife::new(
            1,
            Duration::from_secs(2),
            ControlStatus::default(),
            DomainShm::default(),
            vec![("bilbo-control", 42, rss(steady))],
        );
        life.memory[0].steady = Some(rss(steady));
        life.memory[0].end = Some(rss(end));
        life.steady_after_episode = Some(1);
        life.shutdown = vec![("bilbo-control".into(), "exit status: 0".into(), true)];
        r.lives = vec![life];
        r
    }

    #[test]
    fn growth_within_the_allowance_passes_and_beyond_it_is_named() {
        let ok = report(40_000, 40_000 + 4096);
        assert!(ok.problems().is_empty(), "{:?}", ok.problems());
        assert!(ok.to_string().contains("verdict: passed"), "{ok}");
        let leak = report(40_000, 40_000 + 4097);
        let p = leak.problems();
        assert_eq!(p.len(), 1, "{p:?}");
        assert!(
            p[0].contains("bilbo-control (pid 42)") && p[0].contains("grew by 4097 KiB"),
            "{}",
            p[0]
        );
        // Shrinking is not growth.
        assert!(report(40_000, 30_000).problems().is_empty());
    }

    #[test]
    fn the_end_is_compared_with_the_warm_ups_highest_sample() {
        // The allocator left the steady sample 2 MiB below an earlier warm-up episode's.
        let mut r = report(40_000, 46_000);
        r.lives[0].memory[0].warmup_peak_anon_kib = Some(42_000);
        assert_eq!(r.lives[0].memory[0].baseline_anon_kib(), Some(42_000));
        assert!(r.problems().is_empty(), "{:?}", r.problems());
        r.lives[0].memory[0].end = Some(rss(42_000 + 4097));
        let p = r.problems();
        assert!(
            p.len() == 1 && p[0].contains("from the warm-up's highest 42000 KiB"),
            "{p:?}"
        );
    }

    #[test]
    fn a_run_without_a_steady_sample_has_not_checked_memory() {
        let mut r = report(1, 1);
        r.lives[0].steady_after_episode = None;
        assert!(
            r.problems()
                .iter()
                .any(|p| p.contains("memory growth was not checked")),
            "{:?}",
            r.problems()
        );
    }

    #[test]
    fn hung_episodes_deaths_bad_exits_and_no_completion_fail() {
        let mut r = report(1, 1);
        r.episodes.push(episode(3, None));
        r.stopped_early = Some("a process died: bilbo-planner".into());
        r.lives[0].shutdown[0] = ("bilbo-control".into(), "signal: 9".into(), false);
        let p = r.problems().join("\n");
        for want in [
            "stopped early: a process died",
            "episode 3 (dynamic-only/opt) did not end",
            "bilbo-control did not exit 0",
        ] {
            assert!(p.contains(want), "{want:?} in\n{p}");
        }
        let mut r = report(1, 1);
        for e in &mut r.episodes {
            e.phase = Some(EpisodePhase::Aborted);
        }
        assert!(
            r.problems()
                .iter()
                .any(|p| p.starts_with("no episode completed"))
        );
    }

    #[test]
    fn aborts_refusals_restarts_and_unrecorded_setpoints_are_noticed_not_failed() {
        let mut r = report(1, 1);
        r.episodes[1].phase = Some(EpisodePhase::Aborted);
        r.refusals
            .push("start of a dynamic-only/opt episode refused: refused: a fault".into());
        r.lives[0].restarted_because = Some("the left arm stays in error".into());
        r.episodes[0].recording = Some(RecordingCheck {
            path: "episode-1.mcap".into(),
            bytes: 1,
            setpoints: [10, 10],
            missing: [5, 0],
            gaps: [1, 0],
            reason: None,
            problems: Vec::new(),
        });
        assert!(r.problems().is_empty(), "{:?}", r.problems());
        let w = r.warnings().join("\n");
        for want in [
            "episode 2 (dynamic-only/opt) was aborted: episode ended",
            "1 start(s) refused",
            "stack 1 was restarted: the left arm stays in error",
            "lack 5 left and 0 right setpoints",
        ] {
            assert!(w.contains(want), "{want:?} in\n{w}");
        }
        assert_eq!(r.setpoints_checked(), [10, 10]);
    }
}
