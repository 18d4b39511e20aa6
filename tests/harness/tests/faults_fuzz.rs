//! Issue 7's fault matrix, trajectory fuzzing: generated trajectories offered to the daemon over
//! the trajectory service and executed — random moves (proptest) and adversarial ones built to
//! sit exactly at, and just past, each limit of each arm (position, velocity, acceleration,
//! jerk, start pose). The daemon must accept a trajectory exactly when `bilbo_trajectory`'s
//! verifier passes both halves against each arm's own limits from where the arms are commanded
//! (at-limit ones either way, as the verifier says; past-limit ones never), name the
//! verifier's first violation when it refuses, and send the arms nothing of a refused one;
//! everything the arms received passes the FCI check. Table: docs/faults.md.
#![allow(clippy::unwrap_used)]

use std::cell::RefCell;

use bilbo_config::JointLimits;
use bilbo_harness::full::STEP;
use bilbo_harness::safety::check_received;
use bilbo_harness::{Stack, quintic_move, read_arm_record, to_samples};
use bilbo_shm_types::trajectory::trajectory_header;
use bilbo_shm_types::{
    CommandCode, EpisodeCommand, JOINTS, Joints, LoopMode, MethodCode, PlanKind, ReplyStatus,
    RobotModelCode,
};
use bilbo_trajectory::{RestTolerance, Verification, verify};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Where both simulated arms start (`arms.*.start_q`).
const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// The stack and what the test knows of it.
struct Fuzz {
    s: Stack,
    arms: [usize; 2],
    control: usize,
    limits: [JointLimits; 2],
    /// Where the daemon holds each arm now (the last accepted plan's end).
    at: [Joints; 2],
    next_plan: u64,
    accepted: Vec<u64>,
    refused: Vec<u64>,
}

/// The verifier's verdict on a half, from `start`.
fn verdict(q: &[Joints], limits: &JointLimits, start: &Joints) -> Verification {
    verify(q, limits, RestTolerance::default(), Some(start))
}

impl Fuzz {
    fn start() -> Fuzz {
        let mut s = Stack::new();
        let left = s.spawn_arm("left", &[]);
        let right = s.spawn_arm("right", &[]);
        let control = s.spawn_control(&[]);
        s.wait_holding(STEP);
        let (l, r) = bilbo_config::defaults().unwrap().arm_limits();
        Fuzz {
            s,
            arms: [left, right],
            control,
            limits: [l, r],
            at: [START, START],
            next_plan: 1,
            accepted: Vec::new(),
            refused: Vec::new(),
        }
    }

    /// Offers `[left, right]` and executes it; checks the daemon's answer against the
    /// verifier's and, if it ran, waits until both arms hold at its end. Returns whether it was
    /// accepted.
    fn offer(&mut self, halves: [Vec<Joints>; 2], what: &str) -> bool {
        let plan_id = self.next_plan;
        self.next_plan += 1;
        let v = [
            verdict(&halves[0], &self.limits[0], &self.at[0]),
            verdict(&halves[1], &self.limits[1], &self.at[1]),
        ];
        let expect = v[0].passed() && v[1].passed();
        let samples = to_samples(&halves[0], &halves[1]);
        let header = trajectory_header(
            plan_id,
            plan_id,
            samples.len() as u32,
            PlanKind::DynamicPrimitive,
            MethodCode::Opt,
            [RobotModelCode::Fer, RobotModelCode::Fr3],
            halves[0][0],
            halves[1][0],
        );
        self.s.publish_trajectory(header, &samples);
        let reply = self
            .s
            .command(|id| EpisodeCommand::simple(id, CommandCode::Execute));
        let text = reply.text.as_str().unwrap_or("").to_owned();
        let accepted = reply.status == ReplyStatus::Accepted.code();
        assert_eq!(
            accepted, expect,
            "{what}: the daemon said {text:?}; the verifier: left {:?}, right {:?}",
            v[0].first_violation, v[1].first_violation
        );
        if accepted {
            self.accepted.push(plan_id);
            self.s
                .wait_for(&format!("{what}: plan {plan_id} to finish"), STEP, |s| {
                    s.status().is_some_and(|st| {
                        st.arms.iter().all(|a| {
                            a.finished_plan_id == plan_id && a.mode == LoopMode::Holding.code()
                        })
                    })
                });
            self.at = [*halves[0].last().unwrap(), *halves[1].last().unwrap()];
        } else {
            self.refused.push(plan_id);
            // The refusal names the verifier's first violation (the left half is checked
            // first).
            let first = v[0]
                .first_violation
                .as_ref()
                .or(v[1].first_violation.as_ref())
                .unwrap();
            assert!(
                text.contains("rejected before any setpoint was sent")
                    && text.contains(&format!("joint {}", first.joint)),
                "{what}: the refusal {text:?} does not name {first}"
            );
        }
        accepted
    }

    /// A slow verified move of both arms back to [`START`].
    fn home(&mut self) {
        if self.at == [START, START] {
            return;
        }
        let halves = [
            quintic_move(&self.at[0], &START, 1.0),
            quintic_move(&self.at[1], &START, 1.0),
        ];
        assert!(
            self.offer(halves, "home"),
            "the way home is within the limits"
        );
    }

    /// Ends the stack; checks everything the arms received and that nothing of a refused plan
    /// reached them.
    fn finish(mut self) {
        // The status (every 100 ms) counts every offer so far.
        let offers = self.accepted.len() + self.refused.len();
        let mut st = self.s.status().unwrap();
        self.s
            .wait_for("the status to count every offer", STEP, |s| {
                st = s.status().unwrap();
                (st.accepted + st.rejected) as usize >= offers
            });
        assert_eq!(st.accepted, self.accepted.len() as u64);
        assert_eq!(st.rejected, self.refused.len() as u64);
        assert_eq!(
            st.arms.iter().map(|a| a.prevented).sum::<u64>(),
            0,
            "the streamer never had to hold back a setpoint of an accepted plan"
        );
        self.s.proc(self.control).signal(libc::SIGTERM);
        assert!(self.s.proc(self.control).wait(STEP).success());
        for (k, name) in ["left", "right"].into_iter().enumerate() {
            let i = self.arms[k];
            self.s.proc(i).signal(libc::SIGTERM);
            assert!(self.s.proc(i).wait(STEP).success());
            let got = read_arm_record(&self.s.path(&format!("record_{name}.csv")));
            assert!(
                got.iter().all(|r| !self.refused.contains(&r.plan_id)),
                "{name}: a setpoint of a refused plan arrived"
            );
            let summary =
                check_received(&got, &[], &self.limits[k], name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(summary.streams, 1);
            eprintln!("{name} arm: {summary:?}");
        }
    }
}

/// A rest-to-rest move of joint `j` of one arm by `amplitude` from `from` (the other joints
/// still): a quintic in `duration_s`, or, with `duration_s` 0, a single 1 ms step held after —
/// the shape whose backward-difference jerk binds before its acceleration (a step of A gives
/// |jerk| 2A/dt³ on the sample after it, |acceleration| A/dt²).
fn joint_move(from: &Joints, j: usize, amplitude: f64, duration_s: f64) -> Vec<Joints> {
    let mut to = *from;
    to[j] += amplitude;
    if duration_s == 0.0 {
        return vec![*from, to, to, to, to];
    }
    quintic_move(from, &to, duration_s)
}

/// The largest amplitude (of `sign`) in `[0, hi]` whose move the verifier passes, by bisection
/// (the peaks grow with the amplitude; for the FR3 the velocity bound depends on the position
/// too, so it is searched, not scaled).
fn largest_passing(
    limits: &JointLimits,
    from: &Joints,
    j: usize,
    sign: f64,
    hi: f64,
    duration_s: f64,
) -> f64 {
    let passes =
        |a: f64| verdict(&joint_move(from, j, sign * a, duration_s), limits, from).passed();
    assert!(
        passes(0.0) && !passes(hi),
        "joint {} bracket [0, {hi}]",
        j + 1
    );
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if passes(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Adversarial trajectories exactly at and just past each limit, for each arm: the velocity,
/// acceleration and jerk limits of joint 1 (quintic moves whose durations make that quantity
/// the binding one; a 1 ms step for jerk), the position limit of joint 4 (a slow move ending on it), and the start
/// pose (a hold 1e-9 rad — the tolerance — and 2e-9 rad off where the arm is commanded). The
/// at-limit one is found by bisection on the amplitude (the largest one the verifier passes);
/// "just past" is 1e-6 more (relative). At-limit ones must be accepted or refused as the
/// verifier says, past-limit ones refused.
#[test]
fn trajectories_at_each_limit_follow_the_verifier_and_past_it_are_refused() {
    let mut f = Fuzz::start();
    for arm in 0..2 {
        let name = ["left", "right"][arm];
        // (what, joint, sign, bracket upper bound, duration): each duration makes its quantity
        // the first to bind (peaks of a quintic: v 1.875 A/T, a 5.77 A/T^2, j 60 A/T^3; for
        // jerk a 1 ms step, see `joint_move`).
        let cases = [
            ("velocity", 0, 1.0, 2.5, 1.0),
            ("acceleration", 0, 1.0, 1.0, 0.3),
            ("jerk", 0, 1.0, 1e-3, 0.0),
            ("position", 3, -1.0, 3.0, 1.2),
        ];
        for (what, j, sign, hi, duration) in cases {
            f.home();
            let limits = f.limits[arm].clone();
            let a = largest_passing(&limits, &START, j, sign, hi, duration);
            let at = joint_move(&START, j, sign * a, duration);
            let past = joint_move(&START, j, sign * a * (1.0 + 1e-6), duration);
            let still = vec![START; at.len()];
            let pair = |q: Vec<Joints>| {
                if arm == 0 {
                    [q, still.clone()]
                } else {
                    [still.clone(), q]
                }
            };
            // The verifier's own first violation just past is the quantity aimed at — except
            // that an FR3 cannot reach a position limit at all: its velocity curve goes to 0
            // there, so a move ending on it breaks the curve first.
            let v = verdict(&past, &limits, &START);
            let first = v.first_violation.as_ref().unwrap_or_else(|| {
                panic!("{name} {what}: 1e-6 past the largest passing amplitude still passes")
            });
            let binding = if what == "position" && limits.velocity_curve.is_some() {
                "velocity"
            } else {
                what
            };
            assert_eq!(
                first.quantity.name(),
                binding,
                "{name} {what}: the binding quantity is {}",
                first.quantity.name()
            );
            eprintln!(
                "{name} arm, {what} (joint {}): at-limit amplitude {a:.9} rad over {duration} s",
                j + 1
            );
            let ran = f.offer(pair(at), &format!("{name} {what} at the limit"));
            eprintln!(
                "  at the limit: {}; 1e-6 past: refused",
                if ran { "accepted" } else { "refused" }
            );
            f.home();
            assert!(
                !f.offer(pair(past), &format!("{name} {what} just past the limit")),
                "{name} {what}: a trajectory past the limit ran"
            );
        }
        // The start pose: the first sample off the commanded position by the tolerance, then
        // by twice it.
        f.home();
        for (off, past) in [(1e-9, false), (2e-9, true)] {
            let mut q = START;
            q[2] += off;
            let held = vec![q; 20];
            let still = vec![START; 20];
            let pair = if arm == 0 {
                [held, still]
            } else {
                [still, held]
            };
            let ran = f.offer(pair, &format!("{name} start pose {off:e} rad off"));
            eprintln!(
                "{name} arm, start pose {off:e} rad off: {}",
                if ran { "accepted" } else { "refused" }
            );
            assert!(
                !(past && ran),
                "{name}: a trajectory 2e-9 rad off its start ran"
            );
            f.home();
        }
    }
    f.finish();
}

/// One random move: per arm, a target near [`START`] (±0.4 rad per joint) reached in 0.1 to
/// 1.2 s — many too fast for the limits, some not.
fn random_moves() -> impl Strategy<Value = ([[f64; JOINTS]; 2], f64)> {
    (
        [
            proptest::array::uniform7(-0.4f64..0.4),
            proptest::array::uniform7(-0.4f64..0.4),
        ],
        0.1f64..1.2,
    )
}

/// Random moves (proptest, a fixed seed so a failure reproduces), each from where the arms
/// were left: the daemon agrees with the verifier on every one.
#[test]
fn random_trajectories_are_accepted_exactly_when_the_verifier_passes_them() {
    let fuzz = RefCell::new(Fuzz::start());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 40,
            failure_persistence: None,
            max_shrink_iters: 32,
            ..Config::default()
        },
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    runner
        .run(&random_moves(), |(delta, duration)| {
            let mut f = fuzz.borrow_mut();
            let halves: [Vec<Joints>; 2] = std::array::from_fn(|k| {
                let mut to = START;
                for j in 0..JOINTS {
                    to[j] += delta[k][j];
                }
                quintic_move(&f.at[k], &to, duration)
            });
            f.offer(halves, &format!("a random move in {duration:.3} s"));
            Ok(())
        })
        .unwrap();
    let f = fuzz.into_inner();
    eprintln!(
        "{} random moves accepted, {} refused",
        f.accepted.len(),
        f.refused.len()
    );
    assert!(
        !f.accepted.is_empty() && !f.refused.is_empty(),
        "the cases cover both verdicts"
    );
    f.finish();
}
