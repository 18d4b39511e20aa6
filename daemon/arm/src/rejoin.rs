//! Joining the verified trajectory again after robot cycles that went without a command.
//!
//! A Franka controller that gets no command for a cycle extrapolates it ("keep acceleration
//! constant and integrate", `docs/fci.md`, "Timing") and differentiates the next command against
//! that extrapolation. When the arm process misses robot cycles (its loop ran late, so
//! franka-rs handed it the newest state and the cycles in between passed without a command, or
//! its buffer ran dry), the next verified sample is therefore judged from where the robot's
//! *extrapolation* got to, not from the samples the arm could not send. One missed cycle in a
//! stretch of high jerk `j` puts that sample's acceleration `2·j·dt` off (up to 10 rad/s² on an
//! FR3, its whole limit), which is the reflex `docs/real-arm.md` records.
//!
//! [`Rejoin`] plans the way back: a short correction `e` added to the next `W` verified samples,
//! `command_k = s_k + e_k`, that starts from the robot's own commanded history (its `q_d`,
//! `dq_d`, `ddq_d`, which FCI reports so that a client can do exactly this) and is zero, with
//! zero differences, from sample `W` on. Per joint, `e` is the polynomial of degree 5 through
//! the robot's errors at the three cycles before the miss ended (`r − s` at −3, −2, −1) and
//! zero at `W`, `W+1`, `W+2`: matching three values at each end makes the commanded
//! position, its backward-difference velocity and acceleration continuous at both joins.
//!
//! **Only a verified rejoin is used.** Each candidate `W` (shortest first, `0` being the next
//! sample as it is) is run through [`FciChecker`] from the robot's history against the arm's
//! limits (scaled by [`REJOIN_MARGIN`]), over every command of the window and the three after
//! it (beyond them the commands are the verified samples' own). The window needs the samples it
//! corrects, so `W + 3` must not exceed what waits in the jitter buffer: with the daemon's lead
//! of 4 (production) only `W = 0` fits, with the lead of 50 the shared VM uses, up to 46. When
//! no candidate verifies, nothing is changed (the next sample goes as it is, as before) and the
//! failure is counted: the robot then judges it, and stops the motion if it must.
//!
//! What this costs is stated, not hidden: the samples of the missed cycles never reach the
//! robot (it extrapolated over them), and the `W` samples after them reach it corrected. Both
//! are counted ([`RejoinStats`]) and, with `bilbo-arm --record-commanded`, recorded. In normal
//! running, with no cycle missed, nothing here acts.
//!
//! Nothing allocates: the planner holds per-joint coefficients in fixed arrays.

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{DT, FciChecker, Joints};

/// Window lengths tried, shortest first (0: the next verified sample unchanged).
pub const WINDOWS: [u64; 9] = [0, 4, 8, 12, 16, 24, 32, 40, 46];

/// The share of the arm's limits a rejoin is verified against. The robot checks the velocity
/// limits of the FR3 at its *measured* position, a little behind the commanded one, so the
/// correction keeps a margin of its own.
pub const REJOIN_MARGIN: f64 = 0.99;

/// The robot's commanded history at the cycle before the one a rejoin starts on: what FCI
/// reports as `q_d`, `dq_d`, `ddq_d` (the last command, applied or extrapolated, and its
/// backward differences at 1 ms).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotHistory {
    /// `q_d`.
    pub q: Joints,
    /// `dq_d`.
    pub dq: Joints,
    /// `ddq_d`.
    pub ddq: Joints,
}

impl RobotHistory {
    /// The robot's commanded positions at cycles −3, −2, −1, rebuilt from the differences.
    fn positions(&self) -> [Joints; 3] {
        let mut p = [[0.0; JOINTS]; 3];
        for j in 0..JOINTS {
            let v_prev = self.dq[j] - self.ddq[j] * DT;
            p[2][j] = self.q[j];
            p[1][j] = self.q[j] - self.dq[j] * DT;
            p[0][j] = p[1][j] - v_prev * DT;
        }
        p
    }
}

/// What [`Rejoin::plan`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RejoinOutcome {
    /// A verified window of this many corrected samples (0: the samples go as they are).
    Verified { window: u64 },
    /// The verified samples the missed cycles would have had were not there (they had not
    /// arrived), so no join can be computed: the next sample goes as it is.
    NoHistory,
    /// No candidate window verifies: the next sample goes as it is.
    Unverified,
}

/// Counters of what [`Rejoin`] did, for the arm's log.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejoinStats {
    /// Rejoins planned (each after a run of robot cycles without a command).
    pub planned: u64,
    /// Robot cycles without a command that ended those runs.
    pub cycles_missed: u64,
    /// Rejoins that verified with the next samples as they are (window 0).
    pub as_is: u64,
    /// Rejoins that verified with a correction.
    pub corrected: u64,
    /// Samples sent corrected.
    pub samples_corrected: u64,
    /// The longest window used.
    pub longest_window: u64,
    /// Rejoins without the history to compute one.
    pub no_history: u64,
    /// Rejoins no candidate of which verified.
    pub unverified: u64,
}

/// A correction in force: `e(k)` for the samples `first_seq + k`, `k < window`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Window {
    first_seq: u64,
    len: u64,
    /// Per joint, the correction at −3, −2, −1.
    past: [[f64; 3]; JOINTS],
}

impl Window {
    /// The correction at sample `k` of the window (the Lagrange form through −3, −2, −1 with
    /// `past`, and `len`, `len+1`, `len+2` with zero).
    fn at(&self, k: u64, out: &mut Joints) {
        self.at_x(k as f64, out);
    }

    fn at_x(&self, x: f64, out: &mut Joints) {
        let w = self.len as f64;
        let nodes = [-3.0, -2.0, -1.0, w, w + 1.0, w + 2.0];
        let mut basis = [0.0; 3];
        for (i, b) in basis.iter_mut().enumerate() {
            let mut num = 1.0;
            let mut den = 1.0;
            for (m, xm) in nodes.iter().enumerate() {
                if m != i {
                    num *= x - xm;
                    den *= nodes[i] - xm;
                }
            }
            *b = num / den;
        }
        for (j, o) in out.iter_mut().enumerate() {
            *o = (0..3).map(|i| self.past[j][i] * basis[i]).sum();
        }
    }
}

/// The rejoin planner and the correction it keeps in force (see the module docs).
#[derive(Debug, Clone)]
pub struct Rejoin {
    limits: JointLimits,
    window: Option<Window>,
    stats: RejoinStats,
}

impl Rejoin {
    /// A planner that verifies against `limits` scaled by [`REJOIN_MARGIN`].
    pub fn new(limits: &JointLimits) -> Rejoin {
        Rejoin {
            limits: bilbo_config::scaled(limits, REJOIN_MARGIN),
            window: None,
            stats: RejoinStats::default(),
        }
    }

    /// The counters.
    pub fn stats(&self) -> RejoinStats {
        self.stats
    }

    /// Whether a correction is in force for sample `seq`.
    pub fn corrects(&self, seq: u64) -> bool {
        self.window
            .is_some_and(|w| seq >= w.first_seq && seq < w.first_seq + w.len)
    }

    /// Forgets a correction in force (a new stream, a stop, an error).
    pub fn clear(&mut self) {
        self.window = None;
    }

    /// Plans the join for the verified sample `first_seq`, due at the cycle after `history`
    /// after `missed` robot cycles without a command. `sample(seq)` gives the verified
    /// samples: those that fell due at the three cycles before (`first_seq − 3 ..`), and those
    /// that wait from `first_seq` on. Replaces any correction in force.
    pub fn plan(
        &mut self,
        history: &RobotHistory,
        missed: u64,
        first_seq: u64,
        sample: impl Fn(u64) -> Option<Joints>,
    ) -> RejoinOutcome {
        self.window = None;
        self.stats.planned += 1;
        self.stats.cycles_missed += missed;
        let robot = history.positions();
        let mut past = [[0.0; 3]; JOINTS];
        for (i, r) in robot.iter().enumerate() {
            let Some(s) = first_seq.checked_sub(3 - i as u64).and_then(&sample) else {
                self.stats.no_history += 1;
                return RejoinOutcome::NoHistory;
            };
            for j in 0..JOINTS {
                past[j][i] = r[j] - s[j];
            }
        }
        for len in WINDOWS {
            let w = Window {
                first_seq,
                len,
                past,
            };
            if self.verifies(&robot, &w, &sample) {
                if len == 0 {
                    self.stats.as_is += 1;
                } else {
                    self.stats.corrected += 1;
                    self.stats.samples_corrected += len;
                    self.stats.longest_window = self.stats.longest_window.max(len);
                    self.window = Some(w);
                }
                return RejoinOutcome::Verified { window: len };
            }
        }
        self.stats.unverified += 1;
        RejoinOutcome::Unverified
    }

    /// Whether the commands of window `w` and the three samples after it pass the controller's
    /// check from the robot's history (`false` too when a sample they need has not arrived).
    fn verifies(
        &self,
        robot: &[Joints; 3],
        w: &Window,
        sample: &impl Fn(u64) -> Option<Joints>,
    ) -> bool {
        let mut checker = FciChecker::at_rest(&self.limits, &robot[0]);
        let mut ignore = |_| {};
        checker.step(&robot[1], 0, false, &mut ignore);
        checker.step(&robot[2], 0, false, &mut ignore);
        let mut ok = true;
        let mut flag = |_| ok = false;
        let mut e = [0.0; JOINTS];
        for k in 0..w.len + 3 {
            let Some(mut c) = sample(w.first_seq + k) else {
                return false;
            };
            if k < w.len {
                w.at(k, &mut e);
                for j in 0..JOINTS {
                    c[j] += e[j];
                }
            }
            checker.step(&c, k as usize, true, &mut flag);
        }
        ok
    }

    /// The command for verified sample `seq` with the correction in force added (unchanged
    /// outside a window; a window ends after its last sample).
    pub fn apply(&mut self, seq: u64, q: &mut Joints) {
        let Some(w) = self.window else {
            return;
        };
        if seq < w.first_seq {
            return;
        }
        let k = seq - w.first_seq;
        if k >= w.len {
            self.window = None;
            return;
        }
        let mut e = [0.0; JOINTS];
        w.at(k, &mut e);
        for j in 0..JOINTS {
            q[j] += e[j];
        }
        if k + 1 == w.len {
            self.window = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setpoint::DriverSetpoint;
    use crate::sim::{SimConfig, SimulatedArm};
    use crate::state::ArmMode;

    fn fr3() -> JointLimits {
        bilbo_config::RobotModel::Fr3.limits()
    }

    /// A motion from `q0` whose joint 6 (and joint 1, at half) peaks at `acc` rad/s² and `jerk`
    /// rad/s³: a cosine at `jerk / acc` rad/s, faded in and out by quintic ramps over the first
    /// and last fifth so that it starts and ends at rest.
    fn motion(q0: &Joints, acc: f64, jerk: f64, samples: usize) -> Vec<Joints> {
        let w = jerk / acc;
        let amp = acc / (w * w);
        let n = samples as f64;
        let smooth = |x: f64| x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
        (0..samples)
            .map(|i| {
                let t = i as f64 * DT;
                let u = i as f64 / (n - 1.0);
                let ramp = if u < 0.2 {
                    smooth(u / 0.2)
                } else if u > 0.8 {
                    smooth((1.0 - u) / 0.2)
                } else {
                    1.0
                };
                let mut q = *q0;
                let d = ramp * amp * (1.0 - (w * t).cos());
                q[5] += d;
                q[0] += 0.5 * d;
                q
            })
            .collect()
    }

    fn start() -> Joints {
        [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
    }

    /// Runs `traj` through the simulated controller (FCI's checks and its extrapolation), with
    /// no command on the ticks in `missed`, rejoining after each run of them as bilbo-arm does.
    /// Returns the arm's mode at the end and the planner's counters.
    fn run(traj: &[Joints], missed: &[u64], rejoin_on: bool) -> (ArmMode, RejoinStats) {
        let limits = fr3();
        let mut arm = SimulatedArm::new(&limits, traj[0], SimConfig::default()).unwrap();
        let mut rejoin = Rejoin::new(&limits);
        let mut last_sent: Option<u64> = None;
        let mut history = None;
        let mut state = arm.current_state();
        for (tick, q) in traj.iter().enumerate() {
            let tick = tick as u64;
            if missed.contains(&tick) {
                state = arm.step(tick, None);
                continue;
            }
            let seq = tick + 1;
            if rejoin_on
                && let Some(last) = last_sent
                && tick > last + 1
            {
                let h = RobotHistory {
                    q: state.q_d,
                    dq: state.dq_d,
                    ddq: state.ddq_d,
                };
                history = Some(rejoin.plan(&h, tick - last - 1, seq, |s| {
                    traj.get(usize::try_from(s).ok()?.checked_sub(1)?).copied()
                }));
            }
            let mut c = *q;
            rejoin.apply(seq, &mut c);
            state = arm.step(tick, Some(&DriverSetpoint::hold(seq, 0, c)));
            last_sent = Some(tick);
            if state.mode == ArmMode::Error {
                return (state.mode, rejoin.stats());
            }
        }
        let _ = history;
        (state.mode, rejoin.stats())
    }

    fn peak_jerk_and_acc(traj: &[Joints]) -> (f64, f64) {
        let (mut j_max, mut a_max) = (0.0f64, 0.0f64);
        for w in traj.windows(4) {
            let v = |a: &Joints, b: &Joints| (b[5] - a[5]) / DT;
            let (v1, v2, v3) = (v(&w[0], &w[1]), v(&w[1], &w[2]), v(&w[2], &w[3]));
            let (a1, a2) = ((v2 - v1) / DT, (v3 - v2) / DT);
            a_max = a_max.max(a2.abs());
            j_max = j_max.max(((a2 - a1) / DT).abs());
        }
        (j_max, a_max)
    }

    #[test]
    fn the_test_motion_runs_near_the_limits_and_passes_without_a_miss() {
        let traj = high_jerk_motion();
        let (j, a) = peak_jerk_and_acc(&traj);
        assert!(a > 7.0 && a < 8.5, "acceleration peak {a}");
        assert!(j > 1400.0 && j < 2500.0, "jerk peak {j}");
        let (mode, stats) = run(&traj, &[], true);
        assert_eq!(mode, ArmMode::Moving);
        assert_eq!(stats, RejoinStats::default(), "nothing to rejoin");
    }

    /// Where a skipped sample alone makes the robot refuse the next one (the reflex of
    /// docs/real-arm.md), the rejoin it plans passes, with the same robot.
    #[test]
    fn a_missed_cycle_at_high_jerk_is_a_reflex_without_the_rejoin_and_passes_with_it() {
        let traj = high_jerk_motion();
        let miss = worst_tick(&traj);
        let (mode, _) = run(&traj, &[miss], false);
        assert_eq!(mode, ArmMode::Error, "the skip alone is refused");
        let (mode, stats) = run(&traj, &[miss], true);
        assert_eq!(mode, ArmMode::Moving, "{stats:?}");
        assert_eq!((stats.planned, stats.corrected), (1, 1), "{stats:?}");
        assert_eq!(stats.unverified, 0);
    }

    #[test]
    fn runs_of_missed_cycles_anywhere_in_the_motion_are_joined_again() {
        let traj = high_jerk_motion();
        for run_len in [1, 2, 3, 6] {
            for start_tick in (50..traj.len() as u64 - 100).step_by(97) {
                let missed: Vec<u64> = (start_tick..start_tick + run_len).collect();
                let (mode, stats) = run(&traj, &missed, true);
                assert_eq!(
                    mode,
                    ArmMode::Moving,
                    "{run_len} missed from tick {start_tick}: {stats:?}"
                );
                assert_eq!(stats.cycles_missed, run_len);
            }
        }
    }

    #[test]
    fn a_miss_while_holding_needs_no_correction() {
        let traj = vec![start(); 200];
        let (mode, stats) = run(&traj, &[100, 101, 102], true);
        assert_eq!(mode, ArmMode::Moving);
        assert_eq!((stats.planned, stats.as_is), (1, 1));
    }

    #[test]
    fn without_the_samples_of_the_missed_cycles_nothing_is_changed() {
        let limits = fr3();
        let mut r = Rejoin::new(&limits);
        let h = RobotHistory {
            q: start(),
            dq: [0.0; JOINTS],
            ddq: [0.0; JOINTS],
        };
        let out = r.plan(&h, 2, 10, |s| (s >= 10).then(start));
        assert_eq!(out, RejoinOutcome::NoHistory);
        let mut q = start();
        r.apply(10, &mut q);
        assert_eq!(q, start());
        assert_eq!(r.stats().no_history, 1);
    }

    #[test]
    fn a_join_that_cannot_verify_changes_nothing() {
        let limits = fr3();
        let mut r = Rejoin::new(&limits);
        // The robot is moving joint 1 at 2 rad/s; the verified samples stand still.
        let mut dq = [0.0; JOINTS];
        dq[0] = 2.0;
        let h = RobotHistory {
            q: start(),
            dq,
            ddq: [0.0; JOINTS],
        };
        let out = r.plan(&h, 1, 10, |_| Some(start()));
        assert_eq!(out, RejoinOutcome::Unverified);
        assert!(!r.corrects(10));
        assert_eq!(r.stats().unverified, 1);
    }

    #[test]
    fn the_correction_matches_the_robot_before_and_vanishes_after_the_window() {
        let w = Window {
            first_seq: 100,
            len: 20,
            past: [[0.3, 0.2, 0.1]; JOINTS],
        };
        let mut e = [0.0; JOINTS];
        for (x, want) in [
            (-3.0, 0.3),
            (-2.0, 0.2),
            (-1.0, 0.1),
            (20.0, 0.0),
            (21.0, 0.0),
            (22.0, 0.0),
        ] {
            w.at_x(x, &mut e);
            assert!(e.iter().all(|v| (v - want).abs() < 1e-12), "at {x}: {e:?}");
        }
        let mut q = [1.0; JOINTS];
        let mut r = Rejoin::new(&fr3());
        r.window = Some(w);
        assert!(r.corrects(100) && r.corrects(119) && !r.corrects(120));
        r.apply(99, &mut q);
        assert_eq!(q, [1.0; JOINTS], "before the window");
        for seq in 100..120 {
            r.apply(seq, &mut q);
        }
        assert!(r.window.is_none(), "ended after its last sample");
    }

    /// Joint 6 at 7.5 rad/s² and 1500 rad/s³: a single skipped cycle makes the next sample's
    /// jerk about four times the trajectory's, beyond the FR3's 5000 rad/s³.
    fn high_jerk_motion() -> Vec<Joints> {
        motion(&start(), 7.5, 1500.0, 3000)
    }

    /// The tick of the largest jerk on joint 6 (away from the ends).
    fn worst_tick(traj: &[Joints]) -> u64 {
        let mut best = (0.0, 0);
        for (i, w) in traj.windows(4).enumerate() {
            let v = |a: &Joints, b: &Joints| (b[5] - a[5]) / DT;
            let (v1, v2, v3) = (v(&w[0], &w[1]), v(&w[1], &w[2]), v(&w[2], &w[3]));
            let score = (((v3 - v2) - (v2 - v1)) / (DT * DT)).abs();
            if i > 50 && i < traj.len() - 100 && score > best.0 {
                best = (score, i as u64 + 3);
            }
        }
        best.1
    }
}
