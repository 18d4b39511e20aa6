//! A simulated Franka arm: it consumes one command per 1 ms tick and checks the command stream
//! exactly as the Franka controller does, with the same error names (`docs/fci.md`: the check, its error names, timing).
//!
//! - Every command goes through [`FciChecker`]: position limits, and velocity (with the FR3's
//!   position-dependent curves when the profile has them), acceleration and jerk from backward
//!   differences at 1 ms.
//! - A motion starts with the first setpoint that arrives while idle; it must equal the
//!   commanded position the arm holds (`joint_position_motion_generator_start_pose_invalid`).
//! - A tick of a running motion without a new setpoint is a lost packet: like FCI, the arm
//!   "performs a linear extrapolation (keep acceleration constant and integrate)" and checks the
//!   result. The 20th lost packet in a row raises `communication_constraints_violation`.
//! - Any violation stops the motion: the arm enters [`ArmMode::Error`], holds the last command
//!   that passed, ignores setpoints, and waits for [`SimulatedArm::recover`] (FCI's
//!   `automaticErrorRecovery`).
//! - The measured joints follow the command through [`Tracker`] (critically damped, velocity
//!   feed-forward).
//!
//! Time is the `tick` parameter: the arm has no clock. A tick that skips ahead counts the
//! skipped ticks as lost packets, as the real robot would see a stalled sender.

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::{DT, FciChecker, Joints, Quantity, RestTolerance, Violation};

use crate::error::ArmError;
use crate::setpoint::{DriverSetpoint, SeqGate};
use crate::state::{ArmMode, ArmState, COMMUNICATION_CONSTRAINTS_VIOLATION, ErrorFlags, Fault};
use crate::tracking::Tracker;

/// Tunables of the simulated arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Natural frequency of the tracking model (Hz); 30 Hz settles a step within 1 % in 35 ms.
    pub tracking_natural_frequency_hz: f64,
    /// How far the first command of a motion may be from the held command (rad). FCI wants
    /// them equal; the control daemon starts from the reported `q_d`, so exact equality holds.
    /// 1e-9 matches the trajectory verifier's start check.
    pub start_pose_tolerance: f64,
    /// Consecutive lost packets that abort a motion (FCI: 20).
    pub lost_packet_limit: u32,
    /// When a finished motion counts as at rest (FCI wants `dq_c = ddq_c = 0` at the end); the
    /// verifier's tolerance, so that what it accepts the arm accepts.
    pub rest: RestTolerance,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            tracking_natural_frequency_hz: 30.0,
            start_pose_tolerance: 1e-9,
            lost_packet_limit: 20,
            rest: RestTolerance::default(),
        }
    }
}

impl SimConfig {
    fn check(&self) -> Result<(), ArmError> {
        let f = self.tracking_natural_frequency_hz;
        if !(f.is_finite() && f > 0.0) {
            return Err(ArmError::InvalidConfig {
                what: "tracking_natural_frequency_hz",
                value: f,
                why: "must be a positive number",
            });
        }
        let t = self.start_pose_tolerance;
        if !(t.is_finite() && t >= 0.0) {
            return Err(ArmError::InvalidConfig {
                what: "start_pose_tolerance",
                value: t,
                why: "must be a non-negative number",
            });
        }
        if self.lost_packet_limit == 0 {
            return Err(ArmError::InvalidConfig {
                what: "lost_packet_limit",
                value: 0.0,
                why: "must be at least 1",
            });
        }
        for (what, v) in [
            ("rest.velocity", self.rest.velocity),
            ("rest.acceleration", self.rest.acceleration),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ArmError::InvalidConfig {
                    what,
                    value: v,
                    why: "must be a non-negative number",
                });
            }
        }
        Ok(())
    }
}

/// Counters of the simulated arm.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimStats {
    /// Ticks simulated (including skipped ones).
    pub ticks: u64,
    /// Motion ticks without a new setpoint (extrapolated or fatal).
    pub lost_packets: u64,
    /// Setpoints handed in with a `seq` already consumed (counted as lost too while moving).
    pub repeated_setpoints: u64,
    /// Setpoints handed in while the arm was in error.
    pub ignored_in_error: u64,
    /// Calls with a tick that did not advance (ignored).
    pub stale_ticks: u64,
}

/// The simulated arm (see the module docs). It borrows its limit profile, which outlives it in
/// the arm process.
#[derive(Debug, Clone)]
pub struct SimulatedArm<'a> {
    limits: &'a JointLimits,
    config: SimConfig,
    mode: ArmMode,
    checker: FciChecker<'a>,
    tracker: Tracker,
    gate: SeqGate,
    lost_in_row: u32,
    /// Bit i: whether the i-th most recent motion tick had a new setpoint.
    history: u128,
    history_len: u32,
    errors: ErrorFlags,
    fault: Option<Fault>,
    last_tick: Option<u64>,
    stats: SimStats,
}

const HISTORY: u32 = 100;

impl<'a> SimulatedArm<'a> {
    /// An arm standing still at `q0`, checked against `limits`.
    pub fn new(
        limits: &'a JointLimits,
        q0: Joints,
        config: SimConfig,
    ) -> Result<SimulatedArm<'a>, ArmError> {
        config.check()?;
        limits.check().map_err(|reason| ArmError::InvalidLimits {
            name: limits.name.clone(),
            reason,
        })?;
        for j in 0..JOINTS {
            let v = q0[j];
            if !(v.is_finite() && v >= limits.q_min[j] && v <= limits.q_max[j]) {
                return Err(ArmError::InvalidInitialPose {
                    joint: j + 1,
                    value: v,
                    min: limits.q_min[j],
                    max: limits.q_max[j],
                    limits: limits.name.clone(),
                });
            }
        }
        let omega = 2.0 * std::f64::consts::PI * config.tracking_natural_frequency_hz;
        Ok(SimulatedArm {
            limits,
            config,
            mode: ArmMode::Idle,
            checker: FciChecker::at_rest(limits, &q0),
            tracker: Tracker::at_rest(q0, omega),
            gate: SeqGate::new(),
            lost_in_row: 0,
            history: 0,
            history_len: 0,
            errors: ErrorFlags::NONE,
            fault: None,
            last_tick: None,
            stats: SimStats::default(),
        })
    }

    /// The limit profile.
    pub fn limits(&self) -> &'a JointLimits {
        self.limits
    }

    /// The counters.
    pub fn stats(&self) -> SimStats {
        self.stats
    }

    /// What the arm is doing.
    pub fn mode(&self) -> ArmMode {
        self.mode
    }

    /// Simulates the arm's `tick` with the setpoint that arrived for it (`None`: none did) and
    /// returns the state at the end of it.
    pub fn step(&mut self, tick: u64, setpoint: Option<&DriverSetpoint>) -> ArmState {
        let mut skipped = match self.last_tick {
            None => 0,
            Some(last) if tick > last => tick - last - 1,
            Some(_) => {
                self.stats.stale_ticks += 1;
                return self.state(self.last_tick.unwrap_or(tick));
            }
        };
        self.last_tick = Some(tick);
        // Ticks nobody called still happened on the robot: lost packets while moving.
        while skipped > 0 && self.mode == ArmMode::Moving {
            self.cycle(tick - skipped, None);
            skipped -= 1;
        }
        if skipped > 0 {
            // Holding still: one closed-form step over the rest of the gap.
            let hold = *self.checker.last_position();
            self.tracker
                .advance(&hold, &[0.0; JOINTS], skipped as f64 * DT);
            self.stats.ticks += skipped;
        }
        self.cycle(tick, setpoint);
        self.state(tick)
    }

    /// Ends the running motion (FCI `motion_finished`): the last command must be at rest, or
    /// the arm faults as FCI does. Does nothing when no motion runs.
    pub fn finish_motion(&mut self) {
        if self.mode != ArmMode::Moving {
            return;
        }
        let tick = self.last_tick.unwrap_or(0);
        let hold = *self.checker.last_position();
        let (v, a) = self.checker.last_derivatives();
        let rest = self.config.rest;
        let mut first = None;
        let mut flags = ErrorFlags::NONE;
        for j in 0..JOINTS {
            for (quantity, value, tol) in [
                (Quantity::EndVelocity, v[j], rest.velocity),
                (Quantity::EndAcceleration, a[j], rest.acceleration),
            ] {
                if value.abs() > tol {
                    flags.set(quantity.franka_error());
                    first.get_or_insert(Violation {
                        joint: j + 1,
                        sample: tick as usize,
                        quantity,
                        value,
                        limit: tol.copysign(value),
                    });
                }
            }
        }
        match first {
            Some(v) => self.fault(tick, v.quantity.franka_error(), Some(v), flags, hold),
            None => {
                self.mode = ArmMode::Idle;
                self.checker = FciChecker::at_rest(self.limits, &hold);
            }
        }
    }

    /// Stops the running motion where it is commanded now (FCI `stop`): the arm holds its last
    /// command and is idle, with no error.
    pub fn stop(&mut self) {
        if self.mode == ArmMode::Moving {
            let hold = *self.checker.last_position();
            self.checker = FciChecker::at_rest(self.limits, &hold);
            self.mode = ArmMode::Idle;
        }
    }

    /// Clears an error (FCI `automaticErrorRecovery`): the arm is idle at the position it held,
    /// ready for a motion that starts there. Does nothing unless in error.
    pub fn recover(&mut self) {
        if self.mode == ArmMode::Error {
            self.mode = ArmMode::Idle;
            self.errors = ErrorFlags::NONE;
            self.fault = None;
            self.lost_in_row = 0;
        }
    }

    /// One tick: the plant follows the previous command, then the new command is taken.
    fn cycle(&mut self, tick: u64, setpoint: Option<&DriverSetpoint>) {
        self.stats.ticks += 1;
        let (v, _) = self.checker.last_derivatives();
        let (q_ref, v_ref) = (*self.checker.last_position(), *v);
        self.tracker.advance(&q_ref, &v_ref, DT);

        match self.mode {
            ArmMode::Error | ArmMode::Unavailable => {
                if setpoint.is_some() {
                    self.stats.ignored_in_error += 1;
                }
            }
            ArmMode::Idle => {
                let Some(sp) = self.admit(setpoint) else {
                    return;
                };
                if let Some(v) = self.start_pose_violation(tick, &sp.q) {
                    let hold = *self.checker.last_position();
                    let mut flags = ErrorFlags::NONE;
                    flags.set(v.quantity.franka_error());
                    self.fault(tick, v.quantity.franka_error(), Some(v), flags, hold);
                    return;
                }
                self.mode = ArmMode::Moving;
                self.history = 0;
                self.history_len = 0;
                self.lost_in_row = 0;
                self.record_history(true);
                self.command(tick, &sp.q);
            }
            ArmMode::Moving => match self.admit(setpoint) {
                Some(sp) => {
                    self.lost_in_row = 0;
                    self.record_history(true);
                    self.command(tick, &sp.q);
                }
                None => {
                    self.lost_in_row += 1;
                    self.stats.lost_packets += 1;
                    self.record_history(false);
                    if self.lost_in_row >= self.config.lost_packet_limit {
                        let hold = *self.checker.last_position();
                        let mut flags = ErrorFlags::NONE;
                        flags.set(COMMUNICATION_CONSTRAINTS_VIOLATION);
                        self.fault(tick, COMMUNICATION_CONSTRAINTS_VIOLATION, None, flags, hold);
                    } else {
                        let q = self.extrapolated();
                        self.command(tick, &q);
                    }
                }
            },
        }
    }

    /// A new setpoint, or `None` for none or a repeated `seq`.
    fn admit(&mut self, setpoint: Option<&DriverSetpoint>) -> Option<DriverSetpoint> {
        let fresh = self.gate.admit(setpoint).copied();
        if setpoint.is_some() && fresh.is_none() {
            self.stats.repeated_setpoints += 1;
        }
        fresh
    }

    /// FCI's stand-in for a lost packet: keep the acceleration, integrate it once into the
    /// velocity and once into the position.
    fn extrapolated(&self) -> Joints {
        let q = self.checker.last_position();
        let (v, a) = self.checker.last_derivatives();
        let mut out = *q;
        for j in 0..JOINTS {
            let v_next = v[j] + a[j] * DT;
            out[j] = q[j] + v_next * DT;
        }
        out
    }

    fn start_pose_violation(&self, tick: u64, q: &Joints) -> Option<Violation> {
        let held = self.checker.last_position();
        (0..JOINTS).find_map(|j| {
            let gap = (q[j] - held[j]).abs();
            // A NaN command is rejected too.
            let off = gap.is_nan() || gap > self.config.start_pose_tolerance;
            off.then(|| Violation {
                joint: j + 1,
                sample: tick as usize,
                quantity: Quantity::StartPose,
                value: q[j],
                limit: held[j],
            })
        })
    }

    /// Runs the controller's checks on the command `q`; on a violation the arm faults and
    /// holds the command before it.
    fn command(&mut self, tick: u64, q: &Joints) {
        let hold = *self.checker.last_position();
        let mut first: Option<Violation> = None;
        let mut flags = ErrorFlags::NONE;
        self.checker
            .step(q, tick as usize, true, &mut |v: Violation| {
                flags.set(v.quantity.franka_error());
                if first.is_none() {
                    first = Some(v);
                }
            });
        if let Some(v) = first {
            self.fault(tick, v.quantity.franka_error(), Some(v), flags, hold);
        }
    }

    fn fault(
        &mut self,
        tick: u64,
        error: &'static str,
        violation: Option<Violation>,
        flags: ErrorFlags,
        hold: Joints,
    ) {
        self.mode = ArmMode::Error;
        self.errors = ErrorFlags::from_bits(self.errors.bits() | flags.bits());
        self.fault = Some(Fault {
            error,
            tick,
            violation,
        });
        self.checker = FciChecker::at_rest(self.limits, &hold);
    }

    fn record_history(&mut self, fresh: bool) {
        self.history = (self.history << 1) | u128::from(fresh);
        self.history_len = (self.history_len + 1).min(HISTORY);
    }

    fn success_rate(&self) -> f64 {
        if self.history_len == 0 {
            return 1.0;
        }
        let mask = (1u128 << self.history_len) - 1;
        f64::from((self.history & mask).count_ones()) / f64::from(self.history_len)
    }

    /// The state as of `tick`.
    fn state(&self, tick: u64) -> ArmState {
        let (dq_d, ddq_d) = self.checker.last_derivatives();
        ArmState {
            tick,
            mode: self.mode,
            q: *self.tracker.q(),
            dq: *self.tracker.dq(),
            q_d: *self.checker.last_position(),
            dq_d: *dq_d,
            ddq_d: *ddq_d,
            last_seq: self.gate.last(),
            lost_in_row: self.lost_in_row,
            command_success_rate: self.success_rate(),
            errors: self.errors,
            fault: self.fault.clone(),
        }
    }

    /// The state after the last tick (at rest at the initial pose before any).
    pub fn current_state(&self) -> ArmState {
        self.state(self.last_tick.unwrap_or(0))
    }
}
