//! The fault matrix's vocabulary (issue 7): the moments of an episode a fault is injected at,
//! and the checks every case ends with — the safety invariant on everything both arms received
//! and the daemon recorded sending, the daemon still reporting, and the recordings readable with
//! the episode's outcome and the fault in them.

use bilbo_config::JointLimits;
use bilbo_recording::{OutcomeResult, Recording};
use bilbo_shm_types::{ControlStatus, EpisodeMode, EpisodeStage, EventKind, Joints, LoopMode};

use crate::events;
use crate::full::{ARM_STATE_BOUND_MS, Ended, FullStack, PEER_BOUND_MS, Peer};
use crate::safety::{StreamSummary, check_received, check_sent};

/// When, in an episode, a fault is injected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Point {
    /// No episode runs; both arms hold.
    Idle,
    /// Both arms are past 40 % of the fling's motion (past its slow approach).
    MidFling,
    /// A refinement step of a refinement-only episode was accepted and streams (it lasts
    /// 0.56 s: the fault is injected as soon as the acceptance is seen, not after a status
    /// report confirms the motion, which a loaded host can deliver too late).
    MidRefinement,
    /// The episode was aborted mid-fling and both arms are in their synchronised stop.
    MidStop,
}

impl Point {
    /// Every point, in the order the matrix runs them.
    pub const ALL: [Point; 4] = [
        Point::Idle,
        Point::MidRefinement,
        Point::MidFling,
        Point::MidStop,
    ];

    /// The name in messages and the docs.
    pub fn name(self) -> &'static str {
        match self {
            Point::Idle => "idle",
            Point::MidFling => "mid-fling",
            Point::MidRefinement => "mid-refinement",
            Point::MidStop => "mid-stop",
        }
    }

    /// Whether an episode runs (and its motion) at this point; at mid-stop the operator's
    /// abort has already ended the episode.
    pub fn episode_running(self) -> bool {
        matches!(self, Point::MidFling | Point::MidRefinement)
    }
}

/// A point, reached.
#[derive(Debug, Clone)]
pub struct Reached {
    /// Which.
    pub point: Point,
    /// The episode started for it (None at idle).
    pub episode: Option<u64>,
    /// The status that showed the point was reached.
    pub status: ControlStatus,
}

/// Drives the stack to `point`: waits for both arms to hold with no fault, starts the episode
/// it needs and waits for the moment (from the episode's events and the control's status).
pub fn reach(f: &mut FullStack, point: Point) -> Reached {
    let status = f.wait_clear();
    let (episode, status) = match point {
        Point::Idle => (None, status),
        Point::MidFling => {
            let id = f.start_accepted(EpisodeMode::Bilbo);
            (Some(id), f.wait_moving(id, EpisodeStage::Dynamic, 1, 0.4))
        }
        Point::MidRefinement => {
            let id = f.start_accepted(EpisodeMode::RefinementOnly);
            (Some(id), f.wait_step_started(id, EpisodeStage::Refinement))
        }
        Point::MidStop => {
            let id = f.start_accepted(EpisodeMode::Bilbo);
            f.wait_moving(id, EpisodeStage::Dynamic, 1, 0.4);
            (Some(id), f.abort_and_wait_stopping())
        }
    };
    Reached {
        point,
        episode,
        status,
    }
}

/// A staleness stop's measured age and bound, from the daemon's fault text
/// (`... (Old { age_ns: A }, bound B ns)`).
pub fn staleness(text: &str) -> Option<(u64, u64)> {
    let number_after = |key: &str| -> Option<u64> {
        let at = text.find(key)? + key.len();
        let digits: String = text[at..]
            .chars()
            .skip_while(|c| c.is_whitespace())
            .take_while(char::is_ascii_digit)
            .collect();
        digits.parse().ok()
    };
    Some((number_after("age_ns:")?, number_after("bound")?))
}

/// The daemon is alive and still reports: the process runs and a status newer than `since`
/// arrives.
pub fn assert_daemon_reports(f: &mut FullStack, since: &ControlStatus) -> ControlStatus {
    assert!(
        f.running(Peer::Control),
        "bilbo-control died\n{}",
        f.stack.logs()
    );
    f.fresh_status(since)
}

/// What a recording must show.
#[derive(Debug, Clone, Copy)]
pub struct Expect<'a> {
    /// The outcome (None: the writer was killed before it could write one).
    pub outcome: Option<OutcomeResult>,
    /// Finished (false: the writer was killed, with or without the outcome written: the
    /// control keeps an ended episode's file open until both arms hold).
    pub complete: bool,
    /// Text the outcome's reason contains.
    pub reason: &'a str,
    /// Text one recorded fault contains (None: no fault is expected).
    pub fault: Option<&'a str>,
}

/// Checks one episode's recording: readable (the reader already succeeded), complete when the
/// daemon finished it, the outcome and the fault in it, and every setpoint it holds within each
/// arm's limits.
pub fn check_recording(rec: &Recording, expect: Expect<'_>) {
    let file = rec.path.display();
    assert_eq!(
        rec.complete, expect.complete,
        "{file}: complete {} (warnings {:?})",
        rec.complete, rec.warnings
    );
    match expect.outcome {
        Some(result) => {
            let outcome = rec
                .outcome()
                .unwrap_or_else(|| panic!("{file} has no outcome"));
            assert_eq!(outcome.result, result, "{file}: outcome {outcome:?}");
            assert!(
                outcome.reason.contains(expect.reason),
                "{file}: the outcome's reason {:?} does not say {:?}",
                outcome.reason,
                expect.reason
            );
        }
        None => {
            assert!(rec.outcome().is_none(), "{file}: no outcome was written");
            assert!(
                rec.info.is_some() && rec.setpoints.iter().all(|s| !s.is_empty()),
                "{file}: what was written before the kill is readable: {:?}",
                rec.warnings
            );
        }
    }
    if let Some(fault) = expect.fault {
        assert!(
            rec.faults.iter().any(|f| f.message.contains(fault)),
            "{file}: no fault saying {fault:?} among {:?}",
            rec.faults.iter().map(|f| &f.message).collect::<Vec<_>>()
        );
    }
    let (left, right) = bilbo_config::defaults().unwrap().arm_limits();
    for (arm, limits) in [(0, &left), (1, &right)] {
        let sent: Vec<(u64, Joints)> = rec.setpoints[arm].iter().map(|s| (s.seq, s.q)).collect();
        check_sent(&sent, limits, &format!("{file} arm {arm}")).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The safety invariant over the whole run: every setpoint each arm process received (its
/// `--record`) passes the FCI check of its arm's limits, and so does everything the daemon
/// recorded sending to each arm (which covers an arm process that was killed and so could not
/// write its record). Returns what was checked per arm process.
pub fn check_everything_received(ended: &Ended) -> Vec<StreamSummary> {
    check_everything_received_against(ended, &bilbo_config::defaults().unwrap().arm_limits())
}

/// [`check_everything_received`] against the limits of a stack not run on the embedded
/// defaults (e.g. `arms.left.robot = "fr3"`): (left, right).
pub fn check_everything_received_against(
    ended: &Ended,
    (left, right): &(JointLimits, JointLimits),
) -> Vec<StreamSummary> {
    let (left, right) = (left.clone(), right.clone());
    let mut out = Vec::new();
    for (arm, limits, name) in [(0, &left, "left"), (1, &right, "right")] {
        let sent: Vec<Vec<(u64, Joints)>> = ended
            .recordings
            .iter()
            .map(|r| r.setpoints[arm].iter().map(|s| (s.seq, s.q)).collect())
            .collect();
        for record in &ended.records[arm] {
            out.push(check_received(record, &sent, limits, name).unwrap_or_else(|e| panic!("{e}")));
        }
        for r in &ended.recordings {
            let sent: Vec<(u64, Joints)> = r.setpoints[arm].iter().map(|s| (s.seq, s.q)).collect();
            check_sent(&sent, limits, &format!("{} ({name})", r.path.display()))
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    out
}

/// The heartbeat bound of the planner and perception while an episode runs.
pub const HEARTBEAT_BOUND_NS: u64 = PEER_BOUND_MS * 1_000_000;
/// The arm-state bound the harness runs the daemon with.
pub const ARM_STATE_BOUND_NS: u64 = ARM_STATE_BOUND_MS * 1_000_000;
/// How much later than its bound a staleness stop may come, in the daemon's own times. The
/// supervisor looks every 2 ms; the rest is the shared 2-core VM descheduling the supervisor
/// thread: stalls of tens of ms are common there, and with four stacks and other builds
/// running (load 13) a stop can come a second after the bound. Generous on purpose:
/// the test is about the stop happening after the bound and not seconds later, not about
/// latency; on the robot PC's real-time kernel it is a few ms.
pub const DETECTION_MARGIN_NS: u64 = 2_000_000_000;

/// The episode that `end` ended: aborted, with a reason containing `why`.
pub fn assert_aborted(f: &mut FullStack, id: u64, why: &str) -> bilbo_shm_types::EpisodeEvent {
    let end = f.wait_end(id);
    assert_eq!(
        events::kind(&end),
        EventKind::EpisodeAborted,
        "episode {id}: {}\n{}",
        events::text(&end),
        f.events.describe()
    );
    assert!(
        events::text(&end).contains(why),
        "episode {id} ended with {:?}, expected it to say {why:?}",
        events::text(&end)
    );
    end
}

/// The staleness stop came after its bound and within the margin: the age the daemon measured
/// (in its fault text), and the time from the injection to the fault event (both CLOCK_MONOTONIC).
/// `period_ns` is how often the peer reports (heartbeat or state period).
pub fn assert_detected_in_bound(
    fault_text: &str,
    fault_t_ns: u64,
    injected_ns: u64,
    bound_ns: u64,
    period_ns: u64,
) {
    let (age, bound) =
        staleness(fault_text).unwrap_or_else(|| panic!("no age/bound in {fault_text:?}"));
    assert_eq!(bound, bound_ns, "the configured bound: {fault_text}");
    assert!(
        age > bound && age <= bound + DETECTION_MARGIN_NS,
        "stale after {age} ns against a bound of {bound} ns: {fault_text}"
    );
    let after = fault_t_ns.saturating_sub(injected_ns);
    assert!(
        after + period_ns > bound_ns && after <= bound_ns + period_ns + DETECTION_MARGIN_NS,
        "the stop came {after} ns after the fault was injected (bound {bound_ns} ns, \
         heartbeat/state period {period_ns} ns): {fault_text}"
    );
    eprintln!(
        "  detected: age {:.3} s at the stop (bound {:.3} s), {:.3} s after the injection",
        age as f64 / 1e9,
        bound as f64 / 1e9,
        after as f64 / 1e9
    );
}

/// The fault event (the daemon's) saying `what`, published after `after_ns`.
pub fn fault_event(f: &mut FullStack, what: &str, after_ns: u64) -> bilbo_shm_types::EpisodeEvent {
    f.wait_event("the fault event", 0, |e| {
        events::kind(e) == EventKind::Fault && e.t_ns >= after_ns && events::text(e).contains(what)
    })
}

/// Both arms hold after the stop, each having stopped at least once more than before.
pub fn assert_both_stopped(f: &mut FullStack, before: &ControlStatus) {
    let stops = [before.arms[0].stops, before.arms[1].stops];
    f.wait_status("both arms stopped together and holding", |st| {
        st.arms
            .iter()
            .zip(stops)
            .all(|(a, s)| a.stops > s && a.mode == LoopMode::Holding.code())
    });
}

/// Waits until both arms hold.
pub fn wait_holding(f: &mut FullStack) {
    f.wait_status("both arms holding", |st| {
        st.arms.iter().all(|a| a.mode == LoopMode::Holding.code())
    });
}
