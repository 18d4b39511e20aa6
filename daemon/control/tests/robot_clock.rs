//! The robot's clock is the master: the daemon's real arm loop ([`ArmLoop`], on a simulated
//! clock) against the arm process's real intake, jitter buffer and simulated Franka
//! ([`SetpointIntake`], [`JitterBuffer`], [`SimDriver`]) running on a robot clock of its own —
//! off the daemon's grid by up to ±5 %, drifting, delivering its cycles in bursts, with daemon
//! stalls and an arm that reconnects. The arm must be commanded every verified setpoint
//! exactly once, in order, one per robot cycle: none dropped, repeated or skipped, no cycle
//! without a command (once streaming), and the simulated controller's FCI checks never trip.
#![allow(clippy::unwrap_used)]

mod common;

use std::cell::RefCell;
use std::rc::Rc;

use bilbo_arm::{
    ArmDriver, IntakeSettings, JitterBuffer, SetpointIntake, SimConfig, SimDriver, wire,
};
use bilbo_control::arm_loop::{ArmLoop, SetpointSink, StateSource};
use bilbo_control::handoff::{PlanBuffer, RtCommand, Shared};
use bilbo_control_core::{
    ArmStreamer, Clock, LoopStats, Schedule, SimClock, StopDynamics, StopSettings,
};
use bilbo_shm_types::{Arm, ArmBackend, JointSetpoint, Joints, RobotModelCode};

const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
const PERIOD_NS: u64 = 1_000_000;

/// The two blackboards between the daemon and the arm.
#[derive(Default)]
struct Boards {
    setpoint: JointSetpoint,
    state: bilbo_shm_types::ArmState,
    /// Every setpoint the daemon wrote, by seq (index seq − 1): its plan and sample.
    written: Vec<(u64, u32)>,
}

struct Sink(Rc<RefCell<Boards>>);

impl SetpointSink for Sink {
    fn write(&mut self, sp: &JointSetpoint) {
        let mut b = self.0.borrow_mut();
        b.setpoint = *sp;
        assert_eq!(
            b.written.len() as u64 + 1,
            sp.seq,
            "the daemon numbers 1, 2, 3, ..."
        );
        b.written.push((sp.plan_id, sp.sample));
    }
}

struct Source(Rc<RefCell<Boards>>);

impl StateSource for Source {
    fn read(&mut self) -> bilbo_shm_types::ArmState {
        self.0.borrow().state
    }
}

/// The robot's side: its clock, and the arm process's loop body (intake, state, command).
struct Robot<'a> {
    boards: Rc<RefCell<Boards>>,
    intake: SetpointIntake,
    jitter: JitterBuffer,
    driver: SimDriver<'a>,
    /// The robot's cycle count.
    tick: u64,
    /// When its next cycle is (ns on the daemon's clock).
    next_ns: f64,
    /// Its clock rate (cycles per nominal ms) at a time.
    rate: Box<dyn Fn(f64) -> f64>,
    /// Cycles delivered together (1: evenly).
    burst: u64,
    state_seq: u64,
    /// (stream seq, robot tick) of every command.
    commanded: Vec<(u64, u64)>,
    /// Robot cycles without a command while a stream ran.
    uncommanded: u64,
    errors: u64,
}

impl<'a> Robot<'a> {
    fn new(
        boards: Rc<RefCell<Boards>>,
        limits: &'a bilbo_config::JointLimits,
        rate: Box<dyn Fn(f64) -> f64>,
        burst: u64,
    ) -> Robot<'a> {
        let mut r = Robot {
            boards,
            intake: SetpointIntake::new(IntakeSettings::default()),
            jitter: JitterBuffer::new(256, 2).unwrap(),
            driver: SimDriver::new(limits, START, SimConfig::default()).unwrap(),
            tick: 0,
            next_ns: 0.0,
            rate,
            burst,
            state_seq: 0,
            commanded: Vec::new(),
            uncommanded: 0,
            errors: 0,
        };
        r.intake.connected(0);
        r.publish();
        r
    }

    /// When cycle `tick` is delivered: its own time, or that of the last cycle of its burst.
    fn delivery_ns(&self) -> f64 {
        let left_in_burst = (self.burst - 1 - self.tick % self.burst) as f64;
        let period = PERIOD_NS as f64 / (self.rate)(self.next_ns);
        self.next_ns + left_in_burst * period
    }

    /// Runs every robot cycle delivered before `now_ns`.
    fn run_until(&mut self, now_ns: u64) {
        while self.delivery_ns() < now_ns as f64 {
            self.cycle();
            self.next_ns += PERIOD_NS as f64 / (self.rate)(self.next_ns);
        }
    }

    fn publish(&mut self) {
        let state = self.driver.read_state().unwrap();
        if state.errors.any() {
            self.errors += 1;
        }
        self.state_seq += 1;
        let mut out = wire::arm_state(
            &state,
            Arm::Left,
            RobotModelCode::Fer,
            ArmBackend::Sim,
            self.state_seq,
            self.next_ns as u64,
        );
        out.last_setpoint_seq = self.intake.stream_seq(out.last_setpoint_seq);
        self.boards.borrow_mut().state = out;
    }

    fn cycle(&mut self) {
        let sp = self.boards.borrow().setpoint;
        let waiting = self.jitter.fill();
        let jitter = &mut self.jitter;
        let _ = self.intake.read(self.tick, &sp, waiting, |h| {
            if h.starts_stream {
                jitter.reset();
            }
            jitter.push(h.for_driver);
        });
        if self.tick > 0 {
            // The arm process's order: the state (opening the cycle), then its command.
            self.publish();
        }
        let due = self.jitter.pop_for_tick(self.tick);
        match &due {
            Some(sp) => self
                .commanded
                .push((self.intake.stream_seq(sp.seq), self.tick)),
            None if self.intake.is_streaming() && !self.commanded.is_empty() => {
                self.uncommanded += 1;
            }
            None => {}
        }
        self.driver.command(due.as_ref()).unwrap();
        self.tick += 1;
    }

    /// The arm process reconnects to the setpoint stream (drops what it had buffered).
    fn reconnect(&mut self) {
        self.jitter.reset();
        self.intake.connected(self.tick);
    }
}

/// What a run showed.
#[derive(Debug)]
struct Outcome {
    /// The robot's commands, as (plan id, sample), in order.
    commands: Vec<(u64, u32)>,
    /// Stream seqs commanded, in order.
    seqs: Vec<u64>,
    uncommanded: u64,
    errors: u64,
    plan_len: usize,
    robot_cycles: u64,
    daemon_ticks: u64,
}

/// Holds `hold_ms`, streams a plan, holds `after_ms`; `stalls` are (daemon tick, ms late),
/// `reconnects` arm cycles at which the arm reconnects.
fn run(
    rate: Box<dyn Fn(f64) -> f64>,
    burst: u64,
    hold_ms: u64,
    stalls: &[(u64, u64)],
    reconnects: &[u64],
) -> Outcome {
    let limits = bilbo_config::defaults().unwrap().arm_limits().0;
    let stop = StopSettings::worst_case(&[&limits], StopDynamics::default());
    let streamer = ArmStreamer::new(&limits, START, stop).unwrap();
    let shared = Shared::default();
    let clock = SimClock::new(0);
    let boards = Rc::new(RefCell::new(Boards {
        setpoint: JointSetpoint::UNSET,
        ..Boards::default()
    }));
    let mut robot = Robot::new(Rc::clone(&boards), &limits, rate, burst);
    let mut arm_loop = ArmLoop::new(
        Arm::Left,
        &clock,
        Schedule::new(0, PERIOD_NS).unwrap(),
        LoopStats::new(PERIOD_NS, PERIOD_NS).unwrap(),
        streamer,
        Sink(Rc::clone(&boards)),
        Source(Rc::clone(&boards)),
        &shared,
    );
    let samples = common::quintic_plan(START, 1500, 0.4);
    let plan_len = samples.len();
    let mut buffer = PlanBuffer::with_capacity(plan_len);
    buffer.fill(samples.iter().copied()).unwrap();
    let mut buffer = Some(buffer);
    let mut reconnects = reconnects.iter().copied().peekable();
    let end = hold_ms + plan_len as u64 + 1000;
    let mut next_deadline = 0u64;
    let mut ticks = 0;
    while next_deadline < end * PERIOD_NS {
        let tick = next_deadline / PERIOD_NS;
        let late = stalls
            .iter()
            .find(|s| s.0 == tick)
            .map_or(0, |s| s.1 * PERIOD_NS);
        clock.set_ns(next_deadline + late);
        robot.run_until(clock.now_ns());
        if reconnects.peek().is_some_and(|&c| robot.tick >= c) {
            reconnects.next();
            robot.reconnect();
        }
        if tick == hold_ms
            && let Some(plan) = buffer.take()
        {
            shared.arms[0]
                .commands
                .push(RtCommand::Begin {
                    plan_id: 7,
                    plan,
                    start_tick: tick + 20,
                })
                .unwrap();
        }
        arm_loop.tick();
        ticks += 1;
        while shared.arms[0].records.pop().is_some() {}
        while shared.arms[0].events.pop().is_some() {}
        next_deadline = (clock.now_ns() / PERIOD_NS + 1) * PERIOD_NS;
    }
    let b = boards.borrow();
    Outcome {
        commands: robot
            .commanded
            .iter()
            .map(|&(seq, _)| b.written[seq as usize - 1])
            .collect(),
        seqs: robot.commanded.iter().map(|c| c.0).collect(),
        uncommanded: robot.uncommanded,
        errors: robot.errors,
        plan_len,
        robot_cycles: robot.tick,
        daemon_ticks: ticks,
    }
}

/// The plan's samples the robot was commanded, in order.
fn plan_samples(o: &Outcome) -> Vec<u32> {
    o.commands
        .iter()
        .filter(|c| c.0 == 7)
        .map(|c| c.1)
        .collect()
}

/// Every verified setpoint once, in order, each robot cycle one, and the plan complete.
fn assert_every_setpoint_once_in_order(o: &Outcome, what: &str) {
    assert_eq!(
        o.errors, 0,
        "{what}: the simulated controller stopped the arm"
    );
    assert_eq!(o.uncommanded, 0, "{what}: robot cycles without a command");
    let gaps: Vec<_> = o.seqs.windows(2).filter(|w| w[1] != w[0] + 1).collect();
    assert!(
        gaps.is_empty(),
        "{what}: dropped, repeated or skipped: {gaps:?}"
    );
    let samples = plan_samples(o);
    let expected: Vec<u32> = (0..o.plan_len as u32).collect();
    assert_eq!(samples, expected, "{what}: the plan's samples at the robot");
}

#[test]
fn a_robot_clock_five_percent_off_either_way_gets_every_setpoint_once_in_order() {
    for rate in [0.95, 0.97, 1.0, 1.03, 1.05] {
        let o = run(Box::new(move |_| rate), 1, 2000, &[], &[]);
        assert_every_setpoint_once_in_order(&o, &format!("rate {rate}"));
        // One command per robot cycle, at the robot's rate, not the daemon's.
        let ratio = o.robot_cycles as f64 / o.daemon_ticks as f64;
        assert!((ratio - rate).abs() < 1e-3, "rate {rate}: {ratio}");
        assert!(o.seqs.len() as u64 + 10 >= o.robot_cycles, "rate {rate}");
    }
}

#[test]
fn a_robot_clock_that_drifts_from_minus_to_plus_five_percent_loses_nothing() {
    // From 0.95 to 1.05 over a minute of holding, then the motion at 1.05.
    let o = run(
        Box::new(|t_ns| 0.95 + 0.1 * (t_ns / 60e9).min(1.0)),
        1,
        60_000,
        &[],
        &[],
    );
    assert_every_setpoint_once_in_order(&o, "drift");
}

#[test]
fn states_in_bursts_and_daemon_stalls_within_the_lead_lose_nothing() {
    // The lead (4) must cover what the robot consumes between two writes of the daemon: a
    // burst of its cycles, a late wake-up, or both. The state reports consumption one cycle
    // late, so 3 robot cycles without a write are covered: a wake-up 2 ms late (a 3 ms gap)
    // on a robot clock up to nominal, 1 ms late on one 4 % fast, a burst of 2 with a wake-up
    // 1 ms late on one 4 % slow (more than 3 cycles are not covered: see the starving test
    // below).
    /// Cycles per burst, daemon wake-ups late (tick, ms), robot clock rates.
    type Case<'a> = (u64, &'a [(u64, u64)], &'a [f64]);
    let cases: [Case<'_>; 4] = [
        (3, &[], &[0.96, 1.04]),
        (
            1,
            &[(1_000, 2), (2_300, 2), (2_900, 1), (3_100, 2)],
            &[0.96, 1.0],
        ),
        (
            1,
            &[(1_000, 1), (2_300, 1), (2_900, 1), (3_100, 1)],
            &[1.04],
        ),
        (2, &[(1_000, 1), (2_300, 1), (3_100, 1)], &[0.96]),
    ];
    for (burst, stalls, rates) in cases {
        for &rate in rates {
            let o = run(Box::new(move |_| rate), burst, 2000, stalls, &[]);
            assert_every_setpoint_once_in_order(
                &o,
                &format!("bursts of {burst}, stalls {stalls:?}, rate {rate}"),
            );
        }
    }
}

#[test]
fn an_arm_that_reconnects_while_holding_gets_the_plan_complete() {
    let o = run(Box::new(|_| 1.04), 1, 3000, &[], &[1_000, 2_000]);
    assert_eq!(o.errors, 0);
    // The reconnects cost a few hold cycles (extrapolated by the controller, far below its
    // 20-packet rule), never a plan sample.
    let samples = plan_samples(&o);
    assert_eq!(samples, (0..o.plan_len as u32).collect::<Vec<_>>());
}

#[test]
fn a_daemon_stall_beyond_the_lead_starves_the_robot_and_its_controller_stops_it() {
    // 12 ms late mid-motion: the robot runs out of setpoints and extrapolates those cycles, as
    // FCI does; the jitter buffer passes over the setpoints that arrive after their cycle, and
    // the next one it sends is a step from the extrapolation that the simulated controller's
    // checks refuse — a reflex, which the daemon's supervisor turns into a stop of both arms.
    // Not avoidable once the robot has extrapolated; the check is that it is neither hidden nor
    // made worse: nothing is sent twice or out of order.
    let o = run(Box::new(|_| 1.0), 1, 2000, &[(2_500, 12)], &[]);
    assert!(o.uncommanded > 0, "the stall starved the robot");
    assert!(o.errors > 0, "the simulated controller stopped the arm");
    assert!(
        o.seqs.windows(2).all(|w| w[1] > w[0]),
        "in order, none repeated"
    );
}
