//! The real-arm path against an independent FCI simulator: `bilbo-arm` with the `franka`
//! backend (franka-rs) driving franka-sim, a MuJoCo FR3 that runs its own 1 kHz clock and
//! applies the controller's motion-limit checks and its 20-lost-cycles rule
//! (`bilbo_harness::franka_sim`). Skipped with `SKIPPED ...` when franka-sim is not installed,
//! a failure under `CI=true`.
//!
//! What is checked is what the robot was sent (`bilbo-arm --record-commanded`) against the
//! verified setpoints the arm received (`--record`): every verified sample exactly once, in
//! order, one per robot cycle, and no reflex on the simulator. The tracking error (commanded
//! vs measured position, per joint) over the fling is measured from the episode's recording
//! and printed, not asserted: it is the simulator's controller's, not ours.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use bilbo_harness::commanded::RejoinRecord;
use bilbo_harness::commanded::{check_commanded, check_commanded_rejoined, read_rejoins};
use bilbo_harness::events;
use bilbo_harness::faults::check_everything_received_against;
use bilbo_harness::franka_sim::{self, FrankaSim};
use bilbo_harness::full::{ArmStateWatch, Ended, FullStack, Peer, moving_past};
use bilbo_harness::safety::check_sent;
use bilbo_harness::stack::{
    CommandedSetpoint, RecordedSetpoint, read_arm_record, read_commanded_record,
};
use bilbo_harness::{Stack, quintic_move, to_samples};
use bilbo_shm_types::trajectory::trajectory_header;
use bilbo_shm_types::{
    Arm, ArmErrorFlags, CommandCode, EpisodeCommand, EpisodeMode, EventKind, JOINTS, Joints,
    LoopMode, MethodCode, PlanKind, ReplyStatus, RobotModelCode,
};

/// Percentile `p` (0–1) of `v` (sorted in place).
fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Tracking error per joint (|q_commanded − q| of the arm's states) while the last plan, the
/// fling, streamed, as (p50, max) in rad.
fn tracking_error(ended: &Ended, arm: usize, plan_id: u64) -> [(f64, f64); JOINTS] {
    let rec = ended.recordings.last().expect("a recording");
    let seqs: Vec<u64> = rec.setpoints[arm]
        .iter()
        .filter(|s| s.plan_id == plan_id)
        .map(|s| s.seq)
        .collect();
    let (first, last) = (seqs[0], *seqs.last().unwrap());
    let states: Vec<_> = rec.states[arm]
        .iter()
        .filter(|s| (first..=last).contains(&s.last_setpoint_seq))
        .collect();
    assert!(!states.is_empty(), "no arm state during plan {plan_id}");
    let mut out = [(0.0, 0.0); JOINTS];
    for (j, o) in out.iter_mut().enumerate() {
        let mut e: Vec<f64> = states
            .iter()
            .map(|s| (s.q_commanded[j] - s.q[j]).abs())
            .collect();
        *o = (percentile(&mut e, 0.5), percentile(&mut e, 1.0));
    }
    out
}

/// Per joint, the peak commanded speed (|dq| of the verified setpoints) and the peak measured
/// speed (|dq| of the arm's states) of `arm` on `plan`, in rad/s. On a real robot the measured
/// peak follows the commanded one; a simulator whose physics and state stream run on separate
/// clocks measures the joints faster when more commands than physics steps arrive.
fn peak_speeds(
    rec: &bilbo_recording::Recording,
    arm: usize,
    plan: u64,
) -> Option<[(f64, f64); JOINTS]> {
    let sps: Vec<_> = rec.setpoints[arm]
        .iter()
        .filter(|s| s.plan_id == plan)
        .collect();
    let (first, last) = (sps.first()?.seq, sps.last()?.seq);
    let mut out = [(0.0_f64, 0.0_f64); JOINTS];
    for sp in &sps {
        for (o, v) in out.iter_mut().zip(sp.dq) {
            o.0 = o.0.max(v.abs());
        }
    }
    for st in rec.states[arm]
        .iter()
        .filter(|s| (first..=last).contains(&s.last_setpoint_seq))
    {
        for (o, v) in out.iter_mut().zip(st.dq) {
            o.1 = o.1.max(v.abs());
        }
    }
    Some(out)
}

/// Prints [`peak_speeds`] for `arm` (named `name`) on `plan`.
fn print_peak_speeds(rec: &bilbo_recording::Recording, arm: usize, name: &str, plan: u64) {
    let Some(peaks) = peak_speeds(rec, arm, plan) else {
        eprintln!("{name}: no setpoint of plan {plan}");
        return;
    };
    let text: Vec<String> = peaks
        .iter()
        .enumerate()
        .map(|(j, (c, m))| format!("J{} {c:.2}/{m:.2} ({:.2}x)", j + 1, m / c.max(1e-9)))
        .collect();
    eprintln!(
        "{name}: peak speed on plan {plan}, commanded/measured rad/s: {}",
        text.join(", ")
    );
}

/// Lines of the simulator's log that report a violated limit, a lost cycle or a reflex.
fn simulator_complaints(log: &str) -> Vec<&str> {
    log.lines()
        .filter(|l| {
            let l = l.to_ascii_lowercase();
            l.contains("violat")
                || l.contains("reflex")
                || l.contains("lost") && l.contains("cycle")
        })
        .collect()
}

/// The surrogate bag's marker frames may pause this long before perception gives up on an
/// episode (default 0.5 s): what these tests check is the arm path, and on this shared 2-core
/// machine the mocap source, with the simulator and the stack beside it, was seen to pause
/// longer (an episode aborted for "no marker frame for 0.50 s").
const MARKER_AGE: &str = "episode.max_marker_age_s=5";

/// How far the simulated arm's measured position may lead the plan for the FR3's velocity curve
/// (default 0.01 rad): franka-sim judges a commanded velocity at the measured position, and its
/// servo on this loaded machine lags by up to 0.29 rad and catches up past the command; one
/// run refused a J2 velocity whose limit was the curve's at least 0.04 rad ahead of the plan.
const CURVE_TRACKING: &str = "limits.curve_tracking_rad=0.1";

/// The share of the limits the two-simulator episode plans with (default 0.98). franka-sim
/// judges the *measured* joint speed against the FR3's velocity curve (plus 0.1 rad/s), and its
/// simulated servo, even with its physics at real time, was measured at up to 1.45x the
/// commanded speed on J1 and J3 in the fling (`docs/real-arm.md`): at 0.98, a commanded J1 of
/// 2.51 rad/s was measured at 2.83 against 2.619. At 0.75 the highest measured in 24 runs was
/// J3 2.69 rad/s against 2.72; at 0.7 the episode itself failed 2 of 3 runs (the refinement
/// spent its budget). A real FR3's controller follows its command far closer: this is room for
/// the simulator's servo, not for our commands.
const TWO_SIM_MARGIN: &str = "limits.margin=0.75";

/// The divergence bound (samples) of the two-simulator episode (default 20, for two robots'
/// controllers whose clocks are crystals). Each franka-sim paces its robot's clock by its own
/// sleeps on this shared machine, and two of them were measured up to 1.5 % apart in rate: over
/// the 11 s fling that is about 170 samples. Measured over 24 passing runs: at most 127.
const TWO_SIM_DIVERGENCE: u64 = 250;

/// The daemon holds `/dev/cpu_dma_latency` at 0 while it runs (default off): the CPUs poll
/// instead of halting when idle. On this VM a halted virtual CPU is handed back to the host, and
/// waking it for a simulator's 1 ms sleeps took long enough that two franka-sims beside a
/// release-built stack ran at 0.71-0.76 of real time and 390-540 states/s (medians); held at 0,
/// 0.94 and 828-906 states/s.
const CPU_DMA_LATENCY: &str = "control.cpu_dma_latency=true";

/// How long a measurement waits for perception's settled metrics (default 10 s), for the same
/// reason: an episode here aborted before its first action with "perception gave no settled
/// metrics in time".
const SETTLED_TIMEOUT: &str = "episode.settled_timeout_s=60";

/// The planner's and perception's heartbeat bounds (the harness's 3 s), for the same reason:
/// with the simulator raised above them, perception was seen to go 3.2 s without a heartbeat.
const PEER_AGES: [&str; 4] = [
    "--set",
    "control.max_perception_age_ms=30000",
    "--set",
    "control.max_planner_age_ms=30000",
];

/// A franka-sim server for the left arm, logging into a fresh temporary directory (kept as
/// long as the returned guard), or `None` when `test` is skipped (see [`franka_sim::setup`]).
fn left_sim(test: &str) -> Option<(tempfile::TempDir, FrankaSim)> {
    let setup = franka_sim::setup(test)?;
    let dir = tempfile::tempdir().unwrap();
    let sim = FrankaSim::start(&setup, &dir.path().join("franka-sim-left.log"));
    Some((dir, sim))
}

/// Both arms' limits with the left one an FR3 (as [`left_on`] configures it).
fn fr3_limits() -> (bilbo_config::JointLimits, bilbo_config::JointLimits) {
    bilbo_config::load(None, &["arms.left.robot=fr3".to_owned()])
        .unwrap()
        .config
        .arm_limits()
}

/// Every process's configuration for the left arm on `sim` (an FR3, on a stock kernel).
fn left_on(sim: &FrankaSim) -> Vec<String> {
    left_as_on("fr3", sim)
}

/// [`left_on`] with the left arm configured as `robot` (whatever the simulator is).
fn left_as_on(robot: &str, sim: &FrankaSim) -> Vec<String> {
    [
        format!("arms.left.robot={robot}"),
        "arms.left.backend=franka".to_owned(),
        format!("arms.left.address={}", sim.address()),
        "arms.left.realtime=ignore".to_owned(),
        CURVE_TRACKING.to_owned(),
    ]
    .into_iter()
    .flat_map(|kv| ["--set".to_owned(), kv])
    .collect()
}

#[test]
fn one_arm_on_franka_sim_gets_the_approach_and_the_fling_sample_for_sample_without_a_reflex() {
    let Some((_dir, sim)) = left_sim("one_arm_on_franka_sim") else {
        return;
    };
    let t0 = Instant::now();
    let common = left_on(&sim);
    let common: Vec<&str> = common.iter().map(String::as_str).collect();
    let bound = format!("control.max_index_divergence={EPISODE_DIVERGENCE}");
    let mut f = FullStack::start_configured(
        &common,
        // franka-sim's clock is its own: on this loaded 2-core VM its physics runs at 0.6–0.9
        // of real time, so the two arms' plans drift apart by far more than the default 20
        // samples and the daemon would (rightly) stop both; the bound is widened here.
        &[
            "--set",
            "episode.max_actions_dynamic_only=1",
            "--set",
            &bound,
            "--set",
            MARKER_AGE,
            "--set",
            SETTLED_TIMEOUT,
            PEER_AGES[0],
            PEER_AGES[1],
            PEER_AGES[2],
            PEER_AGES[3],
        ],
        [&[], &[]],
    );
    let id = f.start_accepted(EpisodeMode::DynamicOnly);
    let end = franka_sim::wait_end(&mut f, id);
    // What the simulator said while the stack ran (stopping the daemon ends the stream, and
    // the simulator then rightly aborts the hold on its lost-cycles rule).
    let log = sim.log_text();
    eprintln!("franka-sim: {}", franka_sim::SimPace::of(&log));
    // What is checked here is the arm path: the motion to its end, on both robots. The
    // episode may still end aborted after it, when the surrogate bag's measurement is what
    // failed (on this shared machine the mocap source was seen to pause for 7.75 s after
    // the fling); anything else that aborts it fails the test.
    let st = f.status().expect("the control reports");
    let text = events::text(&end).to_owned();
    let measured_only = text.contains("perception cannot measure")
        && st.arms.iter().all(|a| a.finished_plan_id >= 1);
    assert!(
        events::kind(&end) != EventKind::EpisodeAborted || measured_only,
        "{text}\nfranka-sim:\n{log}\n{}",
        f.stack.logs()
    );
    if measured_only {
        eprintln!("episode {id} ended after the motion: {text}");
    }
    let (ended, leftovers) = f.finish();
    check_everything_received_against(&ended, &fr3_limits());
    leftovers.assert_none();
    // Where the robot's commands skip a seq, and at which robot cycles, before the check
    // below refuses it: what is known of a passed-over sample once the run is gone.
    for w in ended.commanded[0][0].windows(2) {
        if w[1].seq != w[0].seq + 1 {
            eprintln!(
                "left (franka-sim): seq {} at robot cycle {}, then seq {} at cycle {}",
                w[0].seq, w[0].tick, w[1].seq, w[1].tick
            );
        }
    }
    let left = check_commanded_rejoined(
        &ended.records[0][0],
        &ended.commanded[0][0],
        &ended.rejoins[0][0],
        "left (franka-sim)",
    );
    eprintln!(
        "left (franka-sim): {} robot cycles without a command in {} runs ({} verified samples \
         extrapolated over by the robot), {} rejoins as they were, {} samples sent corrected",
        left.commanded.cycles_without, left.runs, left.passed_over, left.as_is, left.corrected
    );
    let left = left.commanded;
    let right = check_commanded(&ended.records[1][0], &ended.commanded[1][0], "right (sim)");
    assert_eq!(
        right.cycles_without, 0,
        "robot cycles without a command on the sim"
    );
    let plans = left.plans;
    let complaints = simulator_complaints(&log);
    assert!(
        complaints.is_empty(),
        "franka-sim complained:\n{}",
        complaints.join("\n")
    );
    let fling = *plans.keys().max().unwrap();
    for (arm, name) in ["left (franka-sim)", "right (sim)"].iter().enumerate() {
        for (j, (p50, max)) in tracking_error(&ended, arm, fling).iter().enumerate() {
            eprintln!(
                "{name}: tracking error during the fling (plan {fling}), joint {}: p50 {:.2e} \
                 rad, max {:.2e} rad",
                j + 1,
                p50,
                max
            );
        }
    }
    // The divergence between the arms, from the recording, against the bound this episode ran
    // with: the daemon stops both arms past it, so a recording beyond it means the daemon's
    // check and the recording disagree.
    let rec = ended.recordings.last().expect("a recording");
    let divergences = divergence(&rec.setpoints);
    for d in &divergences {
        eprintln!("{d}");
    }
    print_peak_speeds(rec, 0, "left (franka-sim)", fling);
    print_peak_speeds(rec, 1, "right (sim)", fling);
    let on_fling = divergences
        .iter()
        .find(|d| d.plan == fling)
        .unwrap_or_else(|| panic!("no divergence measured on the fling (plan {fling})"));
    for d in &divergences {
        assert!(
            d.max <= EPISODE_DIVERGENCE,
            "{d}: beyond the episode's control.max_index_divergence of {EPISODE_DIVERGENCE}"
        );
    }
    let default = bilbo_config::load(None, &[])
        .unwrap()
        .config
        .control
        .max_index_divergence;
    eprintln!(
        "the fling's divergence against the default bound of {default} samples: max {} ({:.0}x)",
        on_fling.max,
        on_fling.max as f64 / default.max(1) as f64
    );
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}

/// The divergence bound (samples) the franka-sim episodes run with, widened from the default
/// (see the one-arm episode).
const EPISODE_DIVERGENCE: u64 = 100_000;

/// How far into the episode's first motion both arms are when the simulator is killed.
const MID: f64 = 0.4;

#[test]
fn franka_sim_killed_mid_fling_stops_the_other_arm_in_sync_inside_its_limits() {
    let Some((_dir, mut sim)) = left_sim("franka_sim_killed_mid_fling") else {
        return;
    };
    let t0 = Instant::now();
    let mut common = left_on(&sim);
    common.extend([
        "--set".to_owned(),
        "arms.right.sim_clock_rate=0.5".to_owned(),
    ]);
    let common: Vec<&str> = common.iter().map(String::as_str).collect();
    let mut f = FullStack::start_configured(
        &common,
        &[
            "--set",
            "control.max_index_divergence=100000",
            "--set",
            MARKER_AGE,
            "--set",
            SETTLED_TIMEOUT,
            PEER_AGES[0],
            PEER_AGES[1],
            PEER_AGES[2],
            PEER_AGES[3],
        ],
        [&[], &[]],
    );
    f.wait_clear();
    let id = f.start_accepted(EpisodeMode::Bilbo);
    // Mid-fling on both arms, each at its own robot's clock: both stream the episode's
    // first motion (the approach and the fling, one plan) and are past `MID` of it. The
    // right arm's simulated clock runs at half rate so that it is still under way when the
    // left arm, at franka-sim's pace, gets there.
    let before = franka_sim::wait_progressing(&mut f, "both arms mid-fling", |f, st| {
        if let Some(end) = f.events.end_of(id) {
            panic!(
                "episode {id} ended before the arms were mid-fling: {}\n{}",
                events::text(&end),
                f.stack.logs()
            );
        }
        st.filter(|st| {
            st.arms[0].plan_id == st.arms[1].plan_id && st.arms.iter().all(|a| moving_past(a, MID))
        })
        .copied()
    });
    eprintln!(
        "killing franka-sim mid-fling (samples {} and {} of {})",
        before.arms[0].sample, before.arms[1].sample, before.arms[0].samples
    );
    sim.kill();
    // The right arm stops (its stop verified like any motion) and holds; the left arm's
    // process has lost its robot, and its state goes stale.
    let st = f.wait_status("the right arm stopped on the left arm's loss", |st| {
        right_stopped_for(st, &before, "left arm")
    });
    eprintln!("daemon: {}", st.last_fault.as_str().unwrap_or(""));
    let end = franka_sim::wait_end(&mut f, id);
    assert_eq!(
        events::kind(&end),
        EventKind::EpisodeAborted,
        "{}",
        events::text(&end)
    );
    eprintln!("episode {id}: {}", events::text(&end));
    // The left arm process lost its robot: it has ended with the error, or is killed now.
    f.kill(Peer::ArmLeft);
    let (ended, leftovers) = f.finish();
    // What the right arm received, and everything the daemon sent either arm, passes the
    // limits: the stop of the arm whose robot died was the same verified stop.
    check_everything_received_against(&ended, &fr3_limits());
    leftovers.assert_none();
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}

/// Whether `st` shows the right arm stopped once more than in `before` and holding, with a
/// fault that names `cause`.
fn right_stopped_for(
    st: &bilbo_shm_types::ControlStatus,
    before: &bilbo_shm_types::ControlStatus,
    cause: &str,
) -> bool {
    st.arms[1].stops > before.arms[1].stops
        && st.arms[1].mode == LoopMode::Holding.code()
        && st.last_fault.as_str().is_some_and(|t| t.contains(cause))
}

/// `q` moved by `delta` on every joint (alternating signs).
fn moved(q: &Joints, delta: f64) -> Joints {
    let mut out = *q;
    for (j, v) in out.iter_mut().enumerate() {
        *v += delta * if j % 2 == 0 { 1.0 } else { -1.0 };
    }
    out
}

/// Both arm processes and the daemon, the left arm on franka-sim, each arm recording what its
/// robot was commanded.
struct Arms {
    s: Stack,
    arms: [usize; 2],
    control: usize,
    commanded: [String; 2],
}

impl Arms {
    /// Starts them with `common` given to every process and waits until both arms hold.
    fn start(common: &[String]) -> Arms {
        let mut s = Stack::new();
        let commanded =
            ["left", "right"].map(|a| s.path(&format!("commanded_{a}.csv")).display().to_string());
        let arms = [0, 1].map(|k| {
            let mut args: Vec<&str> = common.iter().map(String::as_str).collect();
            args.extend(["--record-commanded", &commanded[k]]);
            s.spawn_arm(["left", "right"][k], &args)
        });
        let mut control_args: Vec<&str> = common.iter().map(String::as_str).collect();
        control_args.extend(["--set", "control.max_index_divergence=100000"]);
        let control = s.spawn_control(&control_args);
        s.wait_holding(Duration::from_secs(120));
        Arms {
            s,
            arms,
            control,
            commanded,
        }
    }

    /// Waits (`what`) until the status shows the right arm stopped once more than in
    /// `before`, holding, for `cause` (see [`right_stopped_for`]), and returns it.
    fn wait_right_stopped(
        &mut self,
        what: &str,
        before: &bilbo_shm_types::ControlStatus,
        cause: &str,
    ) -> bilbo_shm_types::ControlStatus {
        let mut stopped = None;
        self.s.wait_for(what, Duration::from_secs(300), |s| {
            stopped = s.status().filter(|st| right_stopped_for(st, before, cause));
            stopped.is_some()
        });
        stopped.expect("waited for")
    }

    /// Where `arm` is commanded now.
    fn commanded_q(&self, arm: Arm) -> Joints {
        ArmStateWatch::open(&self.s, arm).get().unwrap().q_commanded
    }

    /// Publishes `left` and `right` as plan 7 for robots `models` and executes it.
    fn execute(&mut self, left: &[Joints], right: &[Joints], models: [RobotModelCode; 2]) {
        self.execute_plan(7, left, right, models);
    }

    /// [`Arms::execute`] as plan `plan_id`.
    fn execute_plan(
        &mut self,
        plan_id: u64,
        left: &[Joints],
        right: &[Joints],
        models: [RobotModelCode; 2],
    ) {
        let samples = to_samples(left, right);
        let header = trajectory_header(
            plan_id,
            plan_id,
            samples.len() as u32,
            PlanKind::DynamicPrimitive,
            MethodCode::Opt,
            models,
            left[0],
            right[0],
        );
        self.s.publish_trajectory(header, &samples);
        let reply = self
            .s
            .command(|id| EpisodeCommand::simple(id, CommandCode::Execute));
        assert_eq!(
            reply.status,
            ReplyStatus::Accepted.code(),
            "{:?}",
            reply.text.as_str()
        );
    }

    /// Stops the daemon, then the arms (SIGTERM; each must exit cleanly), and returns what
    /// each arm received, what its robot was commanded, and its rejoins.
    fn stop(
        mut self,
    ) -> [(
        Vec<RecordedSetpoint>,
        Vec<CommandedSetpoint>,
        Vec<RejoinRecord>,
    ); 2] {
        let s = &mut self.s;
        s.proc(self.control).signal(libc::SIGTERM);
        assert!(s.proc(self.control).wait(Duration::from_secs(60)).success());
        for (k, name) in ["left", "right"].into_iter().enumerate() {
            let i = self.arms[k];
            s.proc(i).signal(libc::SIGTERM);
            assert!(
                s.proc(i).wait(Duration::from_secs(60)).success(),
                "bilbo-arm {name}\n{}",
                s.logs()
            );
        }
        [0, 1].map(|k| {
            let arm = ["left", "right"][k];
            let commanded = std::path::Path::new(&self.commanded[k]);
            (
                read_arm_record(&s.path(&format!("record_{arm}.csv"))),
                read_commanded_record(commanded),
                read_rejoins(commanded),
            )
        })
    }
}

#[test]
fn a_verified_joint_move_reaches_franka_sim_sample_for_sample_without_a_reflex() {
    let Some((_dir, sim)) = left_sim("franka_sim_joint_move") else {
        return;
    };
    let t0 = Instant::now();
    let mut a = Arms::start(&left_on(&sim));
    // Where each arm is commanded now (the simulator's initial pose for the left one).
    let (ql, qr) = (a.commanded_q(Arm::Left), a.commanded_q(Arm::Right));
    let left = quintic_move(&ql, &moved(&ql, 0.2), 2.0);
    let right = quintic_move(&qr, &moved(&qr, -0.2), 2.0);
    a.execute(&left, &right, [RobotModelCode::Fr3, RobotModelCode::Fr3]);
    a.s.wait_for(
        "plan 7 to finish on both arms",
        Duration::from_secs(300),
        |s| {
            s.status().is_some_and(|st| {
                st.arms
                    .iter()
                    .all(|a| a.finished_plan_id == 7 && a.mode == LoopMode::Holding.code())
            })
        },
    );
    // The arms still hold their last commands: let them consume what is written, then end.
    std::thread::sleep(Duration::from_millis(500));
    // What the simulator said while the stack ran (stopping the daemon ends the stream, and
    // the simulator then rightly aborts the hold on its lost-cycles rule).
    let log = sim.log_text();
    let records = a.stop();
    for (k, (name, sent)) in [("left (franka-sim)", &left), ("right (sim)", &right)]
        .into_iter()
        .enumerate()
    {
        let (received, cmd, rejoins) = &records[k];
        let c = check_commanded_rejoined(received, cmd, rejoins, name);
        // The plan's samples at the robot are the verified trajectory, bit for bit (where the
        // robot lost no cycle: see the module docs).
        let by_seq: std::collections::HashMap<u64, _> =
            received.iter().map(|r| (r.seq, r)).collect();
        let on_plan: Vec<Joints> = cmd
            .iter()
            .filter(|x| by_seq[&x.seq].plan_id == 7)
            .map(|x| x.q)
            .collect();
        if c.runs == 0 {
            assert_eq!(
                &on_plan, sent,
                "{name}: the robot got the verified trajectory"
            );
        }
        eprintln!(
            "{name}: {} robot cycles without a command, {} samples sent corrected",
            c.commanded.cycles_without, c.corrected
        );
    }
    let complaints = simulator_complaints(&log);
    assert!(
        complaints.is_empty(),
        "franka-sim complained:\n{}",
        complaints.join("\n")
    );
    eprintln!("franka-sim: {}", franka_sim::SimPace::of(&log));
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}

/// Joint 1's target: inside the FR3 2025 table's range (±2.9007 rad) but beyond the FR3 table
/// franka-sim enforces (the position-based velocity limit reaches zero at 2.7501 rad).
const J1_BEYOND_FR3: f64 = 2.82;

/// The right arm's move while the left one is refused (s of samples).
const RIGHT_MOVE_S: f64 = 15.0;

/// The misconfiguration this provokes: the left arm is an FR3 of the older table (franka-sim),
/// configured as `fr3-2025`, so the daemon verifies its motion against limits the robot does
/// not have. A joint-1 move to [`J1_BEYOND_FR3`] passes our check and the robot refuses it:
/// its reflex reaches the daemon as Franka's error flag, and the daemon stops the right arm.
#[test]
fn a_reflex_the_robot_raises_reaches_the_daemon_by_name_and_stops_the_other_arm() {
    let Some((_dir, sim)) = left_sim("franka_sim_reflex") else {
        return;
    };
    let t0 = Instant::now();
    let mut common = left_as_on("fr3-2025", &sim);
    common.extend([
        "--set".to_owned(),
        "arms.right.sim_clock_rate=0.5".to_owned(),
    ]);
    let mut a = Arms::start(&common);
    let (ql, qr) = (a.commanded_q(Arm::Left), a.commanded_q(Arm::Right));
    let mut target = ql;
    target[0] = J1_BEYOND_FR3;
    // The left arm runs at franka-sim's pace (0.2–0.9 of real time here), the right one at
    // half of it (its simulated clock): the right arm's move is long enough (15 s of samples,
    // 30 s of wall time) to be still under way when the left arm, about 3.3 s of samples into
    // its 4 s move, is refused; the left holds its target after it.
    let right = quintic_move(&qr, &moved(&qr, -0.3), RIGHT_MOVE_S);
    let mut left = quintic_move(&ql, &target, 4.0);
    left.resize(right.len(), target);
    let before = a.s.status().unwrap();
    a.execute(
        &left,
        &right,
        [RobotModelCode::Fr3_2025, RobotModelCode::Fr3],
    );
    // The left arm's own stop is streamed to a robot that consumes nothing until it is
    // recovered, on the daemon's slow keep-alive: not waited for.
    let st = a.wait_right_stopped(
        "the daemon to stop both arms on the left arm's error",
        &before,
        "left arm reports errors",
    );
    // The right arm was stopped in its move, not at its end.
    assert_ne!(
        st.arms[1].finished_plan_id, 7,
        "the right arm finished its move before the stop"
    );
    let fault = st.last_fault.as_str().unwrap_or("").to_owned();
    let flags = ArmStateWatch::open(&a.s, Arm::Left)
        .get()
        .unwrap()
        .error_flags;
    let names: Vec<&str> = ArmErrorFlags::from_bits(flags)
        .expect("Franka's flags")
        .names()
        .collect();
    eprintln!("daemon: {fault}; the left arm's flags name: {names:?}");
    assert!(
        fault.contains(&format!("{flags:#x}")),
        "the daemon's fault carries the arm's flags: {fault}"
    );
    // ... and names them as Franka does: the names reach the daemon's fault text.
    assert!(
        !names.is_empty() && names.iter().all(|n| fault.contains(n)),
        "the daemon's fault names {names:?}: {fault}"
    );
    let log = sim.log_text();
    // The robot's own words for it, and the same name on our side.
    let refused = log
        .lines()
        .find(|l| l.contains("motion limit violated") || l.contains("aborting the motion"))
        .unwrap_or_else(|| panic!("franka-sim refused nothing:\n{log}"));
    eprintln!("franka-sim: {refused}");
    assert!(
        names.iter().any(|n| refused.contains(n)),
        "the arm reports {names:?}, franka-sim said: {refused}"
    );
    let records = a.stop();
    // The right arm received and was commanded its verified move and its stop, in order.
    let (received, cmd, _) = &records[1];
    check_commanded(received, cmd, "right (sim)");
    let stream: Vec<(u64, Joints)> = cmd.iter().map(|c| (c.seq, c.q)).collect();
    check_sent(&stream, &fr3_limits().1, "right (sim), as commanded").unwrap();
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}

/// Both arms on their own franka-sim, through `bilboctl demo` as an operator would run it: the
/// whole BILBO episode ends succeeded, and neither simulator refused a command or lost a
/// cycle's worth of patience (no reflex, no lost-cycles abort). The two robots' clocks are two
/// Python processes' paces on this shared machine, so the arms' plans drift apart by design
/// and the divergence bound is widened (see `docs/robot-clock.md`, "Two arms, two clocks").
///
/// Two simulators need most of this 2-core machine to keep their clocks, so the stack is the
/// release build (a debug build's processes took 0.7-0.9 of a core beside them, a release
/// build's about 0.3), the daemon holds `/dev/cpu_dma_latency` ([`CPU_DMA_LATENCY`]) and the
/// plans leave room for the simulated servo's overshoot ([`TWO_SIM_MARGIN`]). Without those,
/// 0 of 9 runs on 2026-12-23/24 passed (`docs/real-arm.md`).
#[test]
fn both_arms_on_their_own_franka_sim_run_a_bilboctl_demo_episode_to_success() {
    let test = "both_arms_on_franka_sim_demo";
    let Some(bilboctl) = bilbo_harness::release_bin_path(test, "bilboctl") else {
        return;
    };
    let Some(setup) = franka_sim::setup(test) else {
        return;
    };
    let t0 = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let sims = ["left", "right"]
        .map(|a| FrankaSim::start(&setup, &dir.path().join(format!("franka-sim-{a}.log"))));
    let mut sets: Vec<String> = Vec::new();
    for (arm, sim) in ["left", "right"].iter().zip(&sims) {
        sets.extend([
            format!("arms.{arm}.robot=fr3"),
            format!("arms.{arm}.backend=franka"),
            format!("arms.{arm}.address={}", sim.address()),
            format!("arms.{arm}.realtime=ignore"),
        ]);
    }
    sets.push(format!("control.max_index_divergence={TWO_SIM_DIVERGENCE}"));
    sets.push(CPU_DMA_LATENCY.to_owned());
    sets.push(TWO_SIM_MARGIN.to_owned());
    sets.extend(
        [
            MARKER_AGE,
            SETTLED_TIMEOUT,
            PEER_AGES[1],
            PEER_AGES[3],
            CURVE_TRACKING,
        ]
        .map(str::to_owned),
    );
    let out = dir.path().join("demo");
    let mut demo = std::process::Command::new(bilboctl);
    demo.arg("demo").arg("--out").arg(&out);
    for kv in &sets {
        demo.args(["--set", kv]);
    }
    let result = demo.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&result.stdout),
        String::from_utf8_lossy(&result.stderr)
    );
    let logs: Vec<String> = sims.iter().map(FrankaSim::log_text).collect();
    for (arm, log) in ["left", "right"].iter().zip(&logs) {
        eprintln!("franka-sim ({arm}): {}", franka_sim::SimPace::of(log));
    }
    // What the recording shows, before the verdict: an episode that fails still recorded
    // how far apart the arms were and how fast the joints were measured.
    let mut divergences = Vec::new();
    for path in std::fs::read_dir(&out)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
    {
        let rec = match bilbo_recording::read_recording(&path) {
            Ok(rec) => rec,
            Err(e) => {
                eprintln!("{}: {e}", path.display());
                continue;
            }
        };
        let d = divergence(&rec.setpoints);
        for d in &d {
            eprintln!("{d}");
            print_peak_speeds(&rec, 0, "left (franka-sim)", d.plan);
            print_peak_speeds(&rec, 1, "right (franka-sim)", d.plan);
        }
        divergences.extend(d);
    }
    // The run's files stay for a look until every check passed: the arms' logs and commanded
    // records, the recording, the simulators' logs.
    let kept = dir.keep();
    assert!(
        result.status.success(),
        "bilboctl demo did not succeed (its files are kept in {}):\n{text}\nfranka-sim \
         left:\n{}\nfranka-sim right:\n{}\nthe stack's warnings and errors:\n{}",
        kept.display(),
        logs[0],
        logs[1],
        stack_warnings(&out.join("logs"))
    );
    assert!(text.contains("succeeded"), "{text}");
    for (arm, log) in ["left", "right"].iter().zip(&logs) {
        let complaints = simulator_complaints(log);
        assert!(
            complaints.is_empty(),
            "franka-sim ({arm}) complained:\n{}",
            complaints.join("\n")
        );
    }
    assert!(
        !divergences.is_empty(),
        "no plan both arms streamed in the recording"
    );
    for d in &divergences {
        assert!(
            d.max <= TWO_SIM_DIVERGENCE,
            "{d}: beyond the episode's control.max_index_divergence of {TWO_SIM_DIVERGENCE}"
        );
    }
    eprintln!("{}", text.lines().last().unwrap_or(""));
    drop(sims);
    let _ = std::fs::remove_dir_all(&kept);
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}

/// Every warning and error line of the stack's logs in `dir` (`bilboctl demo`'s `logs/`), each
/// prefixed with its file's name: what the arm processes and the daemon saw of a failure.
fn stack_warnings(dir: &std::path::Path) -> String {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    let mut out = String::new();
    for path in files {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        for line in text
            .lines()
            .filter(|l| l.contains("WARN") || l.contains("ERROR"))
        {
            out.push_str(&format!("{}: {line}\n", name.as_deref().unwrap_or("?")));
        }
    }
    out
}

/// The divergence between the arms on one plan both streamed, in samples (ms of trajectory).
#[derive(Debug)]
struct Divergence {
    plan: u64,
    /// Median over the left arm's setpoints of the plan.
    p50: u64,
    /// The largest, and the left arm's sample where it was.
    max: u64,
    at: u32,
    /// Wall time (s) from each arm's first setpoint of the plan to its last.
    span_s: [f64; 2],
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "divergence between the arms on plan {}: p50 {} samples, max {} samples (left at \
             sample {}); streamed in {:.2} s (left) and {:.2} s (right)",
            self.plan, self.p50, self.max, self.at, self.span_s[0], self.span_s[1]
        )
    }
}

/// Per plan both arms streamed: the difference between the arms' samples at the moments the
/// left arm's setpoints were written (against the right arm's latest sample of the plan by
/// then), as the daemon's `control.max_index_divergence` counts it (`ARMS_OUT_OF_STEP`).
fn divergence(setpoints: &[Vec<bilbo_recording::SetpointRecord>; 2]) -> Vec<Divergence> {
    let mut plans: Vec<u64> = setpoints[0]
        .iter()
        .map(|s| s.plan_id)
        .filter(|&p| p != 0)
        .collect();
    plans.dedup();
    plans
        .into_iter()
        .filter_map(|plan| {
            let of = |arm: usize| -> Vec<&bilbo_recording::SetpointRecord> {
                setpoints[arm]
                    .iter()
                    .filter(|s| s.plan_id == plan)
                    .collect()
            };
            let (left, right) = (of(0), of(1));
            let span = |v: &[&bilbo_recording::SetpointRecord]| match (v.first(), v.last()) {
                (Some(a), Some(b)) => b.t_ns.saturating_sub(a.t_ns) as f64 * 1e-9,
                _ => 0.0,
            };
            let mut diffs: Vec<(u64, u32)> = Vec::new();
            for l in &left {
                let k = right.partition_point(|r| r.t_ns <= l.t_ns);
                let Some(r) = k.checked_sub(1).map(|k| right[k]) else {
                    continue;
                };
                diffs.push((u64::from(l.sample.abs_diff(r.sample)), l.sample));
            }
            let &(max, at) = diffs.iter().max_by_key(|(d, _)| *d)?;
            let mut d: Vec<f64> = diffs.iter().map(|(d, _)| *d as f64).collect();
            Some(Divergence {
                plan,
                p50: percentile(&mut d, 0.5) as u64,
                max,
                at,
                span_s: [span(&left), span(&right)],
            })
        })
        .collect()
}

/// The move after the restart and the recovery: plan 8, after the interrupted plan 1.
const AFTER_RESTART: u64 = 8;

/// How long the left arm process is stopped (SIGSTOP) to make the robot raise a reflex of its
/// own: far beyond Franka's 20 lost cycles.
const PAUSE: Duration = Duration::from_millis(500);

/// Waits until the left arm follows the daemon's hold again (moving, no error flag) with no
/// fault latched, and returns its state.
fn left_following(a: &mut Arms, what: &str) -> bilbo_shm_types::ArmState {
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let state = ArmStateWatch::open(&a.s, Arm::Left).get();
        let st = a.s.status();
        let clear = st
            .as_ref()
            .and_then(|st| st.last_fault.as_str().map(|f| !f.starts_with("latched")))
            .unwrap_or(false);
        if let Some(x) = state.filter(|x| {
            clear && x.mode == bilbo_shm_types::ArmMode::Moving.code() && x.error_flags == 0
        }) {
            return x;
        }
        assert!(
            Instant::now() < deadline,
            "timed out waiting for {what}: the left arm's state {state:?}, the daemon's status \
             {st:?}\n{}",
            a.s.logs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends `recover` and returns the daemon's reply text (it must be accepted).
fn recover(a: &mut Arms) -> String {
    let reply =
        a.s.command(|id| EpisodeCommand::simple(id, CommandCode::Recover));
    let text = reply.text.as_str().unwrap_or("").to_owned();
    assert_eq!(reply.status, ReplyStatus::Accepted.code(), "{text}");
    eprintln!("recover: {text}");
    text
}

/// franka-sim is killed while both arms move; the daemon stops the right arm and keeps
/// running, `bilbo-arm` keeps running and connects again once the simulator is back on the
/// same port (a fresh controller, idle at its initial pose), and the daemon takes its hold
/// anew there. Then the robot is made to raise a reflex of its own (the arm process paused
/// beyond the 20-lost-cycles rule), and the operator's `recover` runs Franka's
/// `automatic_error_recovery` through the daemon. A verified move then reaches the robot
/// sample for sample, without a reflex, and nothing was restarted but the simulator.
#[test]
fn franka_sim_restarted_the_arm_reconnects_recovers_on_request_and_moves_without_restarting_the_daemon()
 {
    let Some((_dir, mut sim)) = left_sim("franka_sim_restarted") else {
        return;
    };
    let t0 = Instant::now();
    let mut a = Arms::start(&left_on(&sim));
    let (ql, qr) = (a.commanded_q(Arm::Left), a.commanded_q(Arm::Right));
    // A slow move on both arms (6 s of samples), killed part-way.
    let left = quintic_move(&ql, &moved(&ql, 0.2), 6.0);
    let right = quintic_move(&qr, &moved(&qr, -0.2), 6.0);
    let before = a.s.status().unwrap();
    a.execute_plan(1, &left, &right, [RobotModelCode::Fr3, RobotModelCode::Fr3]);
    a.s.wait_for("both arms moving", Duration::from_secs(300), |s| {
        s.status()
            .is_some_and(|st| st.arms.iter().all(|x| x.plan_id == 1 && x.sample > 1000))
    });
    sim.kill();
    let st = a.wait_right_stopped(
        "the right arm stopped on the left arm's loss",
        &before,
        "left arm state is stale",
    );
    assert_ne!(st.arms[1].finished_plan_id, 1, "stopped in its move");
    eprintln!("daemon: {}", st.last_fault.as_str().unwrap_or(""));
    // Nothing ended: the daemon and both arm processes run on.
    let (control, left_arm) = (a.control, a.arms[0]);
    assert!(a.s.proc(control).running(), "the daemon runs on");
    assert!(
        a.s.proc(left_arm).running(),
        "bilbo-arm left runs on\n{}",
        a.s.logs()
    );
    let old_hold = a.commanded_q(Arm::Left);
    sim.restart();
    // Back: the arm process connects again, the daemon holds at the robot's own pose, the
    // robot takes that hold (moving, at rest there), and the latched fault clears.
    let back = left_following(&mut a, "the left arm back, following the daemon's new hold");
    assert_ne!(
        back.q_commanded, old_hold,
        "the restarted robot is at its own pose"
    );
    // Nothing to recover yet: the daemon asks, the arm has no error.
    let text = recover(&mut a);
    assert!(text.contains("the left arm reports no error"), "{text}");
    // A reflex of the robot's own: the arm process paused, the robot counts its lost cycles.
    a.s.proc(left_arm).signal(libc::SIGSTOP);
    std::thread::sleep(PAUSE);
    a.s.proc(left_arm).signal(libc::SIGCONT);
    let mut flags = 0;
    a.s.wait_for(
        "the left robot in a reflex after the pause",
        Duration::from_secs(300),
        |s| {
            flags = ArmStateWatch::open(s, Arm::Left)
                .get()
                .map_or(0, |x| x.error_flags);
            flags != 0
        },
    );
    let names: Vec<&str> = ArmErrorFlags::from_bits(flags)
        .expect("Franka's flags")
        .names()
        .collect();
    eprintln!("left arm after the pause: {names:?}");
    let log_before_recovery = sim.log_text().len();
    let text = recover(&mut a);
    assert!(
        names.iter().all(|n| text.contains(n)),
        "the reply names {names:?}: {text}"
    );
    let recovered = left_following(&mut a, "the left arm recovered, following the hold");
    let ql = recovered.q_commanded;
    let qr = a.commanded_q(Arm::Right);
    let left = quintic_move(&ql, &moved(&ql, 0.2), 2.0);
    let right = quintic_move(&qr, &moved(&qr, -0.2), 2.0);
    a.execute_plan(
        AFTER_RESTART,
        &left,
        &right,
        [RobotModelCode::Fr3, RobotModelCode::Fr3],
    );
    a.s.wait_for(
        "the move after the recovery to finish on both arms",
        Duration::from_secs(300),
        |s| {
            s.status().is_some_and(|st| {
                st.arms.iter().all(|x| {
                    x.finished_plan_id == AFTER_RESTART && x.mode == LoopMode::Holding.code()
                })
            })
        },
    );
    std::thread::sleep(Duration::from_millis(500));
    let log = sim.log_text();
    let arm_log = a.s.proc(left_arm).log_text();
    let records = a.stop();
    let limits = fr3_limits();
    // The left robot: everything it was given inside the limits, each run of consecutive seqs
    // a motion the FCI check passes (a gap, where setpoints were passed over while the robot
    // was away, in error or not yet held, starts a new one); the first command after the
    // restart was the new hold at the robot's own pose, with the old hold passed over.
    let (received, cmd, rejoins) = &records[0];
    let stream: Vec<(u64, Joints)> = cmd.iter().map(|x| (x.seq, x.q)).collect();
    check_sent(&stream, &limits.0, "left (franka-sim), as commanded").unwrap();
    let k = cmd
        .iter()
        .position(|x| x.q == back.q_commanded)
        .expect("the restarted robot was commanded its new hold");
    assert!(
        k > 0 && cmd[k].seq > cmd[k - 1].seq + 1,
        "setpoints of the old hold were passed over, not sent to the restarted robot"
    );
    // Plan 8 at the robot: the verified trajectory, sample for sample.
    let by_seq: std::collections::HashMap<u64, _> = received.iter().map(|r| (r.seq, r)).collect();
    let p = cmd
        .iter()
        .position(|x| by_seq[&x.seq].plan_id == AFTER_RESTART)
        .expect("plan 8 reached the left robot");
    let tail = &cmd[p..];
    let tail_rejoins: Vec<RejoinRecord> = rejoins
        .iter()
        .filter(|r| r.seq >= tail[0].seq)
        .copied()
        .collect();
    let c = check_commanded_rejoined(received, tail, &tail_rejoins, "left (franka-sim)");
    if c.runs == 0 {
        let on_plan: Vec<Joints> = tail
            .iter()
            .filter(|x| by_seq[&x.seq].plan_id == AFTER_RESTART)
            .map(|x| x.q)
            .collect();
        assert_eq!(on_plan, left, "left: the robot got the verified trajectory");
    }
    // The right arm: its move, its stop, its hold, the move after, all verified, in order.
    let (received, cmd, _) = &records[1];
    let r = check_commanded(received, cmd, "right (sim)");
    assert_eq!(r.plans.get(&AFTER_RESTART), Some(&right.len()));
    let stream: Vec<(u64, Joints)> = cmd.iter().map(|x| (x.seq, x.q)).collect();
    check_sent(&stream, &limits.1, "right (sim), as commanded").unwrap();
    // The simulator refused nothing after the recovery (before it, it rightly aborted the
    // paused arm's hold on its lost-cycles rule).
    let complaints = simulator_complaints(&log[log_before_recovery..]);
    assert!(
        complaints.is_empty(),
        "franka-sim complained after the recovery:\n{}",
        complaints.join("\n")
    );
    for line in [
        "lost the robot",
        "connected to the robot at",
        "on the daemon's request",
    ] {
        assert!(
            arm_log.contains(line),
            "bilbo-arm logged {line:?}:\n{arm_log}"
        );
    }
    eprintln!(
        "left (franka-sim): {} robot cycles without a command in plan 8 and after, {} samples \
         sent corrected",
        c.commanded.cycles_without, c.corrected
    );
    eprintln!("franka-sim: {}", franka_sim::SimPace::of(&log));
    eprintln!("done in {:.1} s", t0.elapsed().as_secs_f64());
}
