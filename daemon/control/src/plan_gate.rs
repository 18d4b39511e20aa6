//! The plan gate: trajectories off the trajectory service into the daemon's own buffers, the
//! acceptance of the newest one (robot models, then the FCI-exact verification of both halves
//! against each arm's own limits from the arms' commanded state at rest), and its start on both
//! arms at one shared tick.
//!
//! Buffers are allocated once, two per arm (one streaming, one receiving the next plan), and
//! travel to the arm threads and back: nothing is allocated per plan.

use std::sync::atomic::Ordering;

use bilbo_config::JointLimits;
use bilbo_control_core::{CommandedState, StopReason, accept_trajectory};
use bilbo_shm_types::{
    Arm, BimanualSample, LoopMode, RobotModelCode, TrajectoryHeader, validate_trajectory,
};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

use crate::error::ExecuteRefusal;
use crate::handoff::{PlanBuffer, RtCommand, Shared};
use crate::rehold::NotFollowing;

/// The trajectory service's subscriber.
pub type TrajectorySubscriber = Subscriber<ipc::Service, [BimanualSample], TrajectoryHeader>;

/// A trajectory received and copied into the daemon's own buffers.
#[derive(Debug)]
struct Received {
    header: TrajectoryHeader,
    left: PlanBuffer,
    right: PlanBuffer,
}

/// One arm's configuration as the gate checks it.
#[derive(Debug, Clone)]
pub struct ArmSetup {
    /// Its limits.
    pub limits: JointLimits,
    /// Its robot model.
    pub model: RobotModelCode,
}

/// A plan started on both arms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Started {
    /// Its header.
    pub header: TrajectoryHeader,
    /// Samples per arm.
    pub samples: usize,
}

/// What the gate was asked and what it did, for the status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GateCounts {
    /// Plans started.
    pub accepted: u64,
    /// Trajectories and plans refused.
    pub rejected: u64,
}

/// The gate (see the module docs).
#[derive(Debug)]
pub struct PlanGate {
    arms: [ArmSetup; 2],
    rest: bilbo_trajectory::RestTolerance,
    pool: [Vec<PlanBuffer>; 2],
    newest: Option<Received>,
    counts: GateCounts,
}

impl PlanGate {
    /// A gate for `arms` with `buffers_per_arm` buffers of `capacity` samples each.
    pub fn new(
        arms: [ArmSetup; 2],
        rest: bilbo_trajectory::RestTolerance,
        buffers_per_arm: usize,
        capacity: usize,
    ) -> PlanGate {
        let buffers = || {
            (0..buffers_per_arm)
                .map(|_| PlanBuffer::with_capacity(capacity))
                .collect()
        };
        PlanGate {
            arms,
            rest,
            pool: [buffers(), buffers()],
            newest: None,
            counts: GateCounts::default(),
        }
    }

    /// The arms' setup.
    pub fn arm(&self, arm: Arm) -> &ArmSetup {
        &self.arms[arm.index()]
    }

    /// Plans accepted and refused so far.
    pub fn counts(&self) -> GateCounts {
        self.counts
    }

    /// Counts a refusal made outside the gate (an episode's motion the planner announced but
    /// did not publish).
    pub fn count_rejected(&mut self) {
        self.counts.rejected += 1;
    }

    /// A buffer the arm thread of `arm` handed back.
    pub fn give_back(&mut self, arm: Arm, buffer: PlanBuffer) {
        self.pool[arm.index()].push(buffer);
    }

    /// The newest received trajectory's header.
    pub fn newest(&self) -> Option<&TrajectoryHeader> {
        self.newest.as_ref().map(|r| &r.header)
    }

    /// Takes every trajectory waiting on `subscriber`; the newest valid one is kept. Each one
    /// refused on arrival is returned as a fault message.
    pub fn receive(&mut self, subscriber: &TrajectorySubscriber) -> Vec<String> {
        let mut faults = Vec::new();
        loop {
            let sample = match subscriber.receive() {
                Ok(Some(s)) => s,
                Ok(None) => return faults,
                Err(e) => {
                    tracing::warn!("trajectory receive: {e}");
                    return faults;
                }
            };
            let header = *sample.user_header();
            let samples = sample.payload();
            if let Err(e) = validate_trajectory(&header, samples) {
                self.counts.rejected += 1;
                faults.push(format!("trajectory rejected on arrival: {e}"));
                self.forget_newest();
                continue;
            }
            let Some((mut left, mut right)) = self.free_buffers() else {
                self.counts.rejected += 1;
                faults.push("trajectory dropped: both plan buffers are in use".into());
                continue;
            };
            let n = samples.len();
            let filled = left
                .fill(samples.iter().map(|s| s.q_left))
                .and_then(|()| right.fill(samples.iter().map(|s| s.q_right)));
            if filled.is_err() || n == 0 {
                self.pool[0].push(left);
                self.pool[1].push(right);
                self.counts.rejected += 1;
                faults.push(format!(
                    "trajectory of {n} samples does not fit the buffers"
                ));
                self.forget_newest();
                continue;
            }
            if let Some(old) = self.newest.replace(Received {
                header,
                left,
                right,
            }) {
                self.pool[0].push(old.left);
                self.pool[1].push(old.right);
            }
        }
    }

    /// A pair of plan buffers for an arriving trajectory: a free one, or else the buffers of
    /// the newest received trajectory that was never executed — the arriving one supersedes
    /// it. (One pair stays with the arm threads, holding the last plan they streamed; without
    /// this, a planner's late answer to an episode that had ended would take the other pair,
    /// and the next episode's plan would be dropped.)
    fn free_buffers(&mut self) -> Option<(PlanBuffer, PlanBuffer)> {
        match (self.pool[0].pop(), self.pool[1].pop()) {
            (Some(l), Some(r)) => Some((l, r)),
            (l, r) => {
                if let Some(l) = l {
                    self.pool[0].push(l);
                }
                if let Some(r) = r {
                    self.pool[1].push(r);
                }
                self.newest.take().map(|old| (old.left, old.right))
            }
        }
    }

    fn forget_newest(&mut self) {
        if let Some(rx) = self.newest.take() {
            self.pool[0].push(rx.left);
            self.pool[1].push(rx.right);
        }
    }

    /// Accepts the newest received trajectory and starts it on both arms at `start_tick`.
    ///
    /// # Errors
    /// Why not. Refused for the state of the stack (a latched fault, a stop, an arm not holding
    /// or not following), the newest trajectory stays, to be checked afresh against the arms'
    /// hold when asked again; refused on its own account (models, limits), it is forgotten (its
    /// buffers return to the pool). If the arms' command queues were full, a stop of both has
    /// been requested.
    pub fn execute(
        &mut self,
        shared: &Shared,
        latched: Option<StopReason>,
        start_tick: u64,
    ) -> Result<Started, ExecuteRefusal> {
        if let Some(reason) = latched {
            return Err(ExecuteRefusal::Latched(reason));
        }
        if shared.stop_requested.load(Ordering::Relaxed) {
            return Err(ExecuteRefusal::StopInProgress);
        }
        for arm in Arm::BOTH {
            let mode = shared.arms[arm.index()].mode();
            if mode != LoopMode::Holding {
                return Err(ExecuteRefusal::NotHolding {
                    arm: arm.name(),
                    mode: mode.name(),
                });
            }
        }
        for arm in Arm::BOTH {
            let code = shared.arms[arm.index()]
                .not_following
                .load(Ordering::Relaxed);
            if let Some(why) = NotFollowing::from_code(code) {
                return Err(ExecuteRefusal::NotFollowing {
                    arm: arm.name(),
                    why: why.text(),
                });
            }
        }
        let Some(rx) = self.newest.take() else {
            return Err(ExecuteRefusal::NoTrajectory);
        };
        let samples = match self.check(&rx, shared) {
            Ok(samples) => samples,
            Err(refusal) => {
                self.pool[0].push(rx.left);
                self.pool[1].push(rx.right);
                return Err(refusal);
            }
        };
        // The buffers now belong to the arm threads (they hand them back).
        let Received {
            header,
            left,
            right,
        } = rx;
        let plan_id = header.plan_id;
        let pushed = [(Arm::Left, left), (Arm::Right, right)].map(|(arm, plan)| {
            shared.arms[arm.index()].commands.push(RtCommand::Begin {
                plan_id,
                plan,
                start_tick,
            })
        });
        let mut lost = false;
        for (i, result) in pushed.into_iter().enumerate() {
            if let Err(RtCommand::Begin { plan, .. }) = result {
                self.pool[i].push(plan);
                lost = true;
            }
        }
        if lost {
            // One arm might start alone: stop both (never happens with queues drained every
            // tick, but the invariant does not rest on timing).
            shared.stop_requested.store(true, Ordering::Relaxed);
            return Err(ExecuteRefusal::QueueFull);
        }
        self.counts.accepted += 1;
        Ok(Started { header, samples })
    }

    /// The acceptance: robot models, then both halves against each arm's own limits.
    fn check(&self, rx: &Received, shared: &Shared) -> Result<usize, ExecuteRefusal> {
        let h = &rx.header;
        for (arm, code) in [(Arm::Left, h.robot_left), (Arm::Right, h.robot_right)] {
            let want = self.arms[arm.index()].model;
            if code != want.code() {
                return Err(ExecuteRefusal::WrongModel {
                    plan_id: h.plan_id,
                    arm: arm.name(),
                    found: RobotModelCode::from_code(code).map_or("unknown", |m| m.name()),
                    want: want.name(),
                });
            }
        }
        let now = |arm: Arm| -> Result<CommandedState, ExecuteRefusal> {
            shared.arms[arm.index()]
                .commanded
                .load()
                .ok_or(ExecuteRefusal::NoCommandedState { arm: arm.name() })
        };
        let plan = accept_trajectory(
            rx.left.as_slice(),
            rx.right.as_slice(),
            &self.arms[0].limits,
            &self.arms[1].limits,
            &now(Arm::Left)?,
            &now(Arm::Right)?,
            self.rest,
        )
        .map_err(|rejection| ExecuteRefusal::Rejected {
            plan_id: h.plan_id,
            rejection,
        })?;
        Ok(plan.samples())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gate() -> PlanGate {
        let (left, right) = bilbo_config::load(None, &[])
            .expect("the embedded defaults")
            .config
            .arm_limits();
        let setup = |limits| ArmSetup {
            limits,
            model: RobotModelCode::Fr3,
        };
        PlanGate::new(
            [setup(left), setup(right)],
            bilbo_trajectory::RestTolerance::default(),
            2,
            16,
        )
    }

    fn holding() -> Shared {
        let shared = Shared::default();
        for a in &shared.arms {
            a.mode.store(LoopMode::Holding.code(), Ordering::Relaxed);
        }
        shared
    }

    #[test]
    fn a_plan_is_refused_while_an_arm_does_not_follow_the_hold() {
        let mut gate = gate();
        let shared = holding();
        shared.arms[Arm::Right.index()]
            .not_following
            .store(NotFollowing::IdleElsewhere.code(), Ordering::Relaxed);
        let refusal = gate.execute(&shared, None, 10).unwrap_err();
        assert!(
            matches!(refusal, ExecuteRefusal::NotFollowing { arm: "right", .. }),
            "{refusal:?}"
        );
        assert!(
            refusal
                .to_string()
                .contains("right arm does not follow the daemon's hold: it is idle"),
            "{refusal}"
        );
        // Once it follows again, the gate goes on to its other checks.
        shared.arms[Arm::Right.index()]
            .not_following
            .store(0, Ordering::Relaxed);
        let refusal = gate.execute(&shared, None, 10).unwrap_err();
        assert!(
            matches!(refusal, ExecuteRefusal::NoTrajectory),
            "{refusal:?}"
        );
    }
}
