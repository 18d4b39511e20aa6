//! The re-hold path of the daemon's arm thread: an arm whose controller comes back idle at a
//! commanded position of its own (restarted, or reconnected to) gets the daemon's hold there,
//! and no setpoint ever leaves the limits — not on the way there, not when the arm comes back
//! outside them. The real `ArmLoop` on a simulated clock, the arm scripted.
#![allow(clippy::unwrap_used)]

#[path = "common/arm_loop.rs"]
mod arm_loop;
mod common;

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::atomic::Ordering;

use bilbo_config::JointLimits;
use bilbo_control::arm_loop::{SetpointSink, StateSource};
use bilbo_control::handoff::{PlanBuffer, RtCommand, RtEvent, Shared};
use bilbo_control::rehold::STILL_STATES;
use bilbo_shm_types::{
    Arm, ArmBackend, ArmMode, ArmState, JointSetpoint, Joints, RobotModelCode, WIRE_VERSION,
};
use bilbo_trajectory::FciChecker;

const START: Joints = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
/// Where a restarted controller is idle (franka-sim's initial pose is of this kind).
const BACK: Joints = [0.0, -0.3, 0.0, -2.0, 0.0, 1.9, 0.6];

/// What the arm reports: a state the test changes between phases; a new `seq` per read unless
/// `stale`; consuming everything written unless `deaf` (the pace of the daemon's writes).
#[derive(Default)]
struct Arm1 {
    mode: Option<ArmMode>,
    q_commanded: Joints,
    stale: bool,
    deaf: bool,
    seq: u64,
}

struct Source(Rc<RefCell<Arm1>>, Rc<RefCell<Vec<JointSetpoint>>>);

impl StateSource for Source {
    fn read(&mut self) -> ArmState {
        let mut a = self.0.borrow_mut();
        if !a.stale {
            a.seq += 1;
        }
        ArmState {
            version: WIRE_VERSION,
            arm: Arm::Left.code(),
            mode: a.mode.unwrap_or(ArmMode::Moving).code(),
            robot_model: RobotModelCode::Fr3.code(),
            backend: ArmBackend::Franka.code(),
            seq: a.seq,
            t_ns: a.seq * 1_000_000,
            last_setpoint_seq: if a.deaf {
                0
            } else {
                self.1.borrow().len() as u64
            },
            error_flags: 0,
            q: a.q_commanded,
            dq: [0.0; 7],
            q_commanded: a.q_commanded,
        }
    }
}

/// Every setpoint written, in order.
struct Sink(Rc<RefCell<Vec<JointSetpoint>>>);

impl SetpointSink for Sink {
    fn write(&mut self, sp: &JointSetpoint) {
        self.0.borrow_mut().push(*sp);
    }
}

fn fr3() -> JointLimits {
    bilbo_config::load(None, &["arms.left.robot=fr3".to_owned()])
        .unwrap()
        .config
        .arm_limits()
        .0
}

/// Every setpoint inside the position limits.
fn inside(limits: &JointLimits, sent: &[JointSetpoint]) {
    for sp in sent {
        for j in 0..7 {
            assert!(
                sp.q[j] >= limits.q_min[j] && sp.q[j] <= limits.q_max[j],
                "setpoint {} joint {} at {} rad is outside the limits",
                sp.seq,
                j + 1,
                sp.q[j]
            );
        }
    }
}

/// `sent` passes the FCI check of a robot that starts its motion at rest at `from`.
fn verified_from(limits: &JointLimits, from: &Joints, sent: &[JointSetpoint]) {
    let mut c = FciChecker::at_rest(limits, from);
    for sp in sent {
        c.step(&sp.q, sp.seq as usize, true, &mut |v| {
            panic!("setpoint {}: {v}", sp.seq)
        });
    }
}

struct Rig {
    arm: Rc<RefCell<Arm1>>,
    sent: Rc<RefCell<Vec<JointSetpoint>>>,
}

fn events(shared: &Shared) -> Vec<RtEvent> {
    std::iter::from_fn(|| shared.arms[0].events.pop()).collect()
}

/// Runs `f` with a loop holding at [`START`] on an FR3, the arm following the hold.
fn with_loop(f: impl FnOnce(&mut dyn FnMut(usize), &Rig, &Shared, &JointLimits)) {
    let limits = fr3();
    let rig = Rig {
        arm: Rc::new(RefCell::new(Arm1 {
            q_commanded: START,
            ..Arm1::default()
        })),
        sent: Rc::default(),
    };
    let sink = Sink(Rc::clone(&rig.sent));
    let source = Source(Rc::clone(&rig.arm), Rc::clone(&rig.sent));
    arm_loop::with_arm_loop(&limits, START, sink, source, |arm_loop, shared| {
        let mut run = |ticks: usize| {
            for _ in 0..ticks {
                arm_loop.tick();
            }
        };
        f(&mut run, &rig, shared, &limits);
    });
}

#[test]
fn an_arm_back_idle_elsewhere_is_held_there_and_every_setpoint_stays_inside_the_limits() {
    with_loop(|run, rig, shared, limits| {
        run(200);
        // The controller goes away (its state stale), then comes back idle at its own pose,
        // consuming nothing of the stream.
        rig.arm.borrow_mut().stale = true;
        run(100);
        {
            let mut a = rig.arm.borrow_mut();
            a.stale = false;
            a.mode = Some(ArmMode::Idle);
            a.q_commanded = BACK;
            a.deaf = true;
        }
        let before = rig.sent.borrow().len();
        run(STILL_STATES as usize);
        assert!(
            rig.sent.borrow()[before..].iter().all(|sp| sp.q == START),
            "the hold moves only once the arm stood still for {STILL_STATES} states"
        );
        assert!(
            shared.arms[0].not_following.load(Ordering::Relaxed) != 0,
            "until then the arm does not follow the hold: the plan gate refuses plans"
        );
        run(200);
        assert!(
            shared.arms[0].not_following.load(Ordering::Relaxed) == 0,
            "held where it is idle, it follows the hold again"
        );
        let ev = events(shared);
        let reheld: Vec<_> = ev
            .iter()
            .filter_map(|e| match e {
                RtEvent::Reheld { from, to } => Some((*from, *to)),
                _ => None,
            })
            .collect();
        assert_eq!(reheld, vec![(START, BACK)], "{ev:?}");
        let sent = rig.sent.borrow();
        inside(limits, &sent);
        // Before the re-hold, the old hold; from it on, exactly the arm's own commanded
        // position: a motion the restarted robot takes from its q_d at rest.
        let k = sent.iter().position(|sp| sp.q == BACK).unwrap();
        assert!(sent[..k].iter().all(|sp| sp.q == START));
        verified_from(limits, &START, &sent[..k]);
        verified_from(limits, &BACK, &sent[k..]);
        assert!(
            sent.len() - k > 20,
            "the new hold is streamed ({})",
            sent.len() - k
        );
        // Once the arm follows the new hold (moving at it), nothing changes.
        drop(sent);
        rig.arm.borrow_mut().mode = Some(ArmMode::Moving);
        run(100);
        assert!(events(shared).is_empty());
        assert_eq!(rig.sent.borrow().last().unwrap().q, BACK);
    });
}

#[test]
fn an_arm_back_outside_the_limits_is_not_held_there_and_nothing_outside_is_sent() {
    with_loop(|run, rig, shared, limits| {
        run(100);
        let mut outside = BACK;
        outside[0] = limits.q_max[0] + 0.01;
        {
            let mut a = rig.arm.borrow_mut();
            a.mode = Some(ArmMode::Idle);
            a.q_commanded = outside;
        }
        run(500);
        let ev = events(shared);
        let refused = ev
            .iter()
            .filter(|e| matches!(e, RtEvent::ReholdRefused { at, .. } if *at == outside))
            .count();
        assert_eq!(refused, 1, "refused, and reported once: {ev:?}");
        assert!(!ev.iter().any(|e| matches!(e, RtEvent::Reheld { .. })));
        let sent = rig.sent.borrow();
        inside(limits, &sent);
        assert!(sent.iter().all(|sp| sp.q == START), "the old hold stays");
        drop(sent);
        assert!(
            shared.arms[0].not_following.load(Ordering::Relaxed) != 0,
            "an arm the daemon cannot hold does not follow it: the plan gate refuses plans"
        );
        // Moved inside by hand, to the hold, and following it again: plans are taken again.
        {
            let mut a = rig.arm.borrow_mut();
            a.q_commanded = START;
            a.mode = Some(ArmMode::Moving);
        }
        run(10);
        assert_eq!(shared.arms[0].not_following.load(Ordering::Relaxed), 0);
    });
}

#[test]
fn an_idle_arm_elsewhere_does_not_move_the_hold_while_a_plan_streams_only_after_it() {
    with_loop(|run, rig, shared, limits| {
        run(100);
        let plan = common::quintic_plan(START, 1000, 0.2);
        let mut buffer = PlanBuffer::with_capacity(plan.len());
        buffer.fill(plan.iter().copied()).unwrap();
        shared.arms[0]
            .commands
            .push(RtCommand::Begin {
                plan_id: 1,
                plan: buffer,
                start_tick: 110,
            })
            .unwrap();
        run(300);
        {
            let mut a = rig.arm.borrow_mut();
            a.mode = Some(ArmMode::Idle);
            a.q_commanded = BACK;
        }
        run(900);
        let ev = events(shared);
        let finished = ev
            .iter()
            .position(|e| matches!(e, RtEvent::Finished { plan_id: 1 }))
            .unwrap_or_else(|| panic!("the plan ran to its end: {ev:?}"));
        let reheld = ev
            .iter()
            .position(|e| matches!(e, RtEvent::Reheld { .. }))
            .unwrap_or_else(|| panic!("held anew after the plan: {ev:?}"));
        assert!(reheld > finished, "{ev:?}");
        let sent = rig.sent.borrow();
        inside(limits, &sent);
        // The plan's samples went out as verified, every one.
        let on_plan: Vec<Joints> = sent
            .iter()
            .filter(|s| s.plan_id == 1)
            .map(|s| s.q)
            .collect();
        assert_eq!(on_plan, plan);
    });
}
