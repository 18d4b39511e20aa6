//! The body of one arm's real-time thread: one call of [`ArmLoop::tick`] per 1 ms period.
//!
//! Per tick, and nothing else: sleep until the absolute deadline, read the arm's state from its
//! blackboard and validate it, take the hold anew from an arm idle elsewhere ([`crate::rehold`]),
//! take a command from the supervisor if one is queued, let the
//! [`Pacer`] say how many setpoints the robot needs (its own clock sets the pace: it reports
//! what it consumed), let the [`ArmStreamer`] make each (it passes the arm's FCI check before
//! it is emitted), write them to the setpoint blackboard, and hand records to the supervisor.
//! No allocation, no lock, no logging, no syscall but the sleep (blackboard reads and writes
//! make none: `docs/shared-memory.md`, "Opening services"); `tests/zero_alloc.rs` counts.
//!
//! The loop is generic over the [`Clock`] and over where setpoints go and states come from
//! ([`SetpointSink`], [`StateSource`]), so it runs on iceoryx2 blackboards in the daemon and on a
//! simulated clock in tests.

use std::sync::atomic::Ordering;

use bilbo_control_core::{
    ArmStreamer, Clock, CommandedState, LoopStats, Mode, Pacer, Pacing, Schedule, Wake,
    wait_for_next_tick,
};
use bilbo_shm_types::setpoint::SETPOINT_HISTORY;
use bilbo_shm_types::{
    Arm, ArmRequest, ArmState, JOINTS, JointSetpoint, Joints, LoopMode, WIRE_VERSION,
};

use bilbo_recording::SetpointRecord;

use crate::handoff::{ArmShared, PlanBuffer, PlanProgress, RtCommand, RtEvent, Shared, TickRecord};
use crate::rehold::Rehold;

/// Where setpoints go (the arm's setpoint blackboard).
pub trait SetpointSink {
    /// Publishes `sp` (latest value).
    fn write(&mut self, sp: &JointSetpoint);

    /// Publishes the daemon's requests to the arm (latest value; a sink without a request
    /// entry ignores them).
    fn request(&mut self, _request: &ArmRequest) {}
}

/// Where arm states come from (the arm's state blackboard).
pub trait StateSource {
    /// The newest state (possibly the same as last time, possibly invalid: it is validated).
    fn read(&mut self) -> ArmState;
}

/// Ticks between two statistics snapshots handed to the supervisor.
pub const STATS_EVERY: u64 = 250;

/// One arm's loop state.
pub struct ArmLoop<'a, C: Clock, O: SetpointSink, I: StateSource> {
    arm: Arm,
    clock: &'a C,
    schedule: Schedule,
    stats: LoopStats,
    streamer: ArmStreamer<'a>,
    plan: Option<PlanBuffer>,
    plan_id: u64,
    start_tick: u64,
    /// This arm's stream clock: +1 per setpoint made (the streamer's tick).
    stream_tick: u64,
    pacer: Pacer,
    emitted: u64,
    history: (
        [Joints; SETPOINT_HISTORY],
        [u64; SETPOINT_HISTORY],
        [u32; SETPOINT_HISTORY],
    ),
    last_state_seq: u64,
    /// When to take the hold anew from the arm.
    rehold: Rehold,
    /// The recoveries passed on to the arm so far.
    recover_requests: u64,
    out: O,
    input: I,
    shared: &'a Shared,
}

impl<C: Clock, O: SetpointSink, I: StateSource> std::fmt::Debug for ArmLoop<'_, C, O, I> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmLoop")
            .field("arm", &self.arm)
            .field("plan_id", &self.plan_id)
            .field("emitted", &self.emitted)
            .finish()
    }
}

impl<'a, C: Clock, O: SetpointSink, I: StateSource> ArmLoop<'a, C, O, I> {
    /// A loop for `arm` on `schedule` (shared start with the other arm).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        arm: Arm,
        clock: &'a C,
        schedule: Schedule,
        stats: LoopStats,
        streamer: ArmStreamer<'a>,
        out: O,
        input: I,
        shared: &'a Shared,
    ) -> Self {
        let me = ArmLoop {
            arm,
            clock,
            schedule,
            stats,
            streamer,
            plan: None,
            plan_id: 0,
            start_tick: 0,
            stream_tick: 0,
            pacer: Pacer::new(Pacing::new(4, SETPOINT_HISTORY as u64)),
            emitted: 0,
            history: (
                [[0.0; JOINTS]; SETPOINT_HISTORY],
                [0; SETPOINT_HISTORY],
                [0; SETPOINT_HISTORY],
            ),
            last_state_seq: 0,
            rehold: Rehold::new(),
            recover_requests: 0,
            out,
            input,
            shared,
        };
        me.publish_commanded();
        me
    }

    /// Paces the writes by `pacing` instead of the default lead of 4.
    pub fn with_pacing(mut self, pacing: Pacing) -> Self {
        self.pacer = Pacer::new(pacing);
        self
    }

    fn mine(&self) -> &'a ArmShared {
        &self.shared.arms[self.arm.index()]
    }

    /// The loop until the supervisor says exit (it does so only once the arm is at rest).
    pub fn run(&mut self) {
        while !self.shared.exit.load(Ordering::Relaxed) {
            self.tick();
        }
        self.mine()
            .mode
            .store(LoopMode::Ended.code(), Ordering::Relaxed);
    }

    /// One period: sleep to the next deadline, then do the tick's work.
    pub fn tick(&mut self) {
        let wake = wait_for_next_tick(self.clock, &mut self.schedule);
        self.stats.record_wake(&wake);
        self.work(&wake);
        let done = self.clock.now_ns();
        self.stats.record_compute(done.saturating_sub(wake.woke_ns));
        let cycles = self.mine().cycles.fetch_add(1, Ordering::Relaxed) + 1;
        if cycles.is_multiple_of(STATS_EVERY) {
            self.mine().stats.force_push(self.stats.snapshot());
        }
    }

    fn work(&mut self, wake: &Wake) {
        let fresh_state = self.read_state(wake);
        if let Some(state) = &fresh_state {
            self.rehold_if_idle_elsewhere(state);
            let hold = self.streamer.commanded().q;
            let why = crate::rehold::not_following(state, &hold);
            self.mine()
                .not_following
                .store(why.map_or(0, |w| w.code()), Ordering::Relaxed);
        }
        self.take_command(wake);
        self.stream_due(wake, fresh_state);
        self.publish_commanded();
        self.pass_on_requests();
    }

    /// 5. The operator's recovery requests, to the arm process (only when there is a new one).
    fn pass_on_requests(&mut self) {
        let asked = self.mine().recover_requests.load(Ordering::Relaxed);
        if asked != self.recover_requests {
            self.recover_requests = asked;
            self.out.request(&ArmRequest::recoveries(asked));
        }
    }

    /// 1. The arm's state: the newest, if it is new and valid.
    fn read_state(&mut self, wake: &Wake) -> Option<ArmState> {
        let mine = self.mine();
        let state = self.input.read();
        let mut fresh_state = None;
        if state.validate_for(self.arm).is_ok() {
            if !state.is_unset() && state.seq != self.last_state_seq {
                self.last_state_seq = state.seq;
                mine.state_seen_ns.store(wake.woke_ns, Ordering::Relaxed);
                mine.error_flags.store(state.error_flags, Ordering::Relaxed);
                fresh_state = Some(state);
            }
        } else {
            mine.bad_states.fetch_add(1, Ordering::Relaxed);
        }
        fresh_state
    }

    /// 1b. An arm idle at a commanded position of its own gets its hold there (see
    /// [`crate::rehold`]); the streamer refuses a position outside the limits.
    fn rehold_if_idle_elsewhere(&mut self, state: &ArmState) {
        let holding = self.streamer.mode() == Mode::Holding;
        let hold = self.streamer.commanded().q;
        let Some(q) = self.rehold.observe(state, &hold, holding) else {
            return;
        };
        let mine = self.mine();
        match self.streamer.rehold(q) {
            Ok(()) => {
                let _ = mine.events.push(RtEvent::Reheld { from: hold, to: q });
            }
            Err(error) => {
                self.rehold.refused(q);
                let _ = mine.events.push(RtEvent::ReholdRefused { at: q, error });
            }
        }
    }

    /// 2. A command from the supervisor.
    fn take_command(&mut self, wake: &Wake) {
        let mine = self.mine();
        if let Some(RtCommand::Begin {
            plan_id,
            plan,
            start_tick,
        }) = mine.commands.pop()
        {
            // The shared start tick is on the daemon's grid; this thread's stream advances one
            // tick per setpoint, at its robot's pace: the plan starts as many setpoints from
            // now as the grid has ticks to go, so both arms start within a tick or two of
            // each other whatever their clocks.
            let start_tick = self.stream_tick + start_tick.saturating_sub(wake.tick).max(1);
            match self.streamer.begin(plan.as_slice(), start_tick) {
                Ok(()) => {
                    if let Some(old) = self.plan.replace(plan) {
                        let _ = mine.returned.push(old);
                    }
                    self.plan_id = plan_id;
                    self.start_tick = start_tick;
                    mine.plan_id.store(plan_id, Ordering::Relaxed);
                    // The new plan's progress, not the last plan's index until its first sample.
                    mine.sample.store(0, Ordering::Relaxed);
                    mine.progress
                        .store(PlanProgress::new(plan_id, 0).word(), Ordering::Relaxed);
                    mine.samples.store(
                        self.plan.as_ref().map_or(0, |p| p.as_slice().len()) as u64,
                        Ordering::Relaxed,
                    );
                    let _ = mine.events.push(RtEvent::Began { plan_id });
                }
                Err(error) => {
                    let _ = mine.returned.push(plan);
                    let _ = mine.events.push(RtEvent::BeginRefused { plan_id, error });
                }
            }
        }
    }

    /// 3. The setpoints due, and a record of each.
    fn stream_due(&mut self, wake: &Wake, fresh_state: Option<ArmState>) {
        let mine = self.mine();
        // 3. The setpoints due: as many as the robot consumed since, so that its clock sets
        //    the pace ([`Pacer`]); on the grid while it reports no consumption, with the
        //    periods this thread lost made up. Each is made in order through the same FCI
        //    check and written with the history of the ones before it: the arm rebuilds every
        //    one it did not read, so it sees exactly the verified sequence.
        let stop = self.shared.stop_requested.load(Ordering::Relaxed);
        let consumed = fresh_state.map(|s| s.last_setpoint_seq);
        let due = self
            .pacer
            .due(wake.tick, wake.skipped, self.emitted, consumed);
        let lead = self.emitted.saturating_sub(self.pacer.consumed());
        let mut made = 0;
        while made < due.count {
            self.stream_tick += 1;
            // When it is due at the robot: after the ones written and not consumed yet.
            let t_ns = wake.deadline_ns + (lead + made) * self.schedule.period_ns();
            let written = self.produce(self.stream_tick, t_ns, stop);
            made += 1;
            let last = made == due.count || written.is_none();
            // A record per setpoint, so the recording holds every one the arm got.
            if last || written.is_some() {
                let record = TickRecord {
                    tick: wake.tick,
                    deadline_ns: t_ns,
                    woke_ns: wake.woke_ns,
                    setpoint: written.as_ref().map(SetpointRecord::from),
                    arm_state: if last { fresh_state } else { None },
                };
                if mine.records.push(record).is_err() {
                    mine.records_dropped.fetch_add(1, Ordering::Relaxed);
                }
            }
            if written.is_none() {
                // Nothing safe to send: the rest of this tick's would be the same.
                break;
            }
        }
        if due.count == 0 {
            // The robot has all it needs: only the state is recorded.
            if let Some(state) = fresh_state {
                let record = TickRecord {
                    tick: wake.tick,
                    deadline_ns: wake.deadline_ns,
                    woke_ns: wake.woke_ns,
                    setpoint: None,
                    arm_state: Some(state),
                };
                if mine.records.push(record).is_err() {
                    mine.records_dropped.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }

    /// One tick of the streamer at `tick`: the setpoint (written to the arm), events, progress.
    fn produce(&mut self, tick: u64, t_ns: u64, stop: bool) -> Option<JointSetpoint> {
        let mine = self.mine();
        let streaming = matches!(self.streamer.mode(), Mode::Streaming { .. });
        let plan = if streaming {
            self.plan.as_ref().map(|p| p.as_slice())
        } else {
            None
        };
        let before = self.streamer.mode();
        let out = self.streamer.tick(tick, plan, stop);
        let mut written = None;
        if let Some(sp) = out.setpoint {
            // A plan sample: streaming from the start tick on, or the plan's last sample.
            let on_plan = self.plan_id != 0
                && ((matches!(out.mode, Mode::Streaming { .. }) && tick >= self.start_tick)
                    || out.done);
            written = Some(self.emit(&sp, on_plan, out.index, t_ns));
            if on_plan {
                mine.sample.store(out.index as u64, Ordering::Relaxed);
                let progress = PlanProgress::new(self.plan_id, out.index as u64);
                mine.progress.store(progress.word(), Ordering::Relaxed);
            }
        }
        if out.prevented.is_some() {
            mine.prevented.fetch_add(1, Ordering::Relaxed);
            if let Some(violation) = out.prevented {
                let _ = mine.events.push(RtEvent::Prevented { violation });
            }
        }
        if out.done && self.plan_id != 0 {
            mine.finished_plan_id.store(self.plan_id, Ordering::Relaxed);
            let _ = mine.events.push(RtEvent::Finished {
                plan_id: self.plan_id,
            });
        }
        match (before, out.mode) {
            (Mode::Stopping { .. }, Mode::Stopping { .. }) => {}
            (_, Mode::Stopping { cause }) => {
                mine.stops.fetch_add(1, Ordering::Relaxed);
                let _ = mine.events.push(RtEvent::StopStarted { cause });
            }
            (Mode::Stopping { .. }, Mode::Holding) => {
                let _ = mine.events.push(RtEvent::AtRest);
            }
            _ => {}
        }
        if !matches!(out.mode, Mode::Streaming { .. }) && self.plan_id != 0 {
            self.plan_id = 0;
            mine.plan_id.store(0, Ordering::Relaxed);
            mine.progress
                .store(PlanProgress::NONE.word(), Ordering::Relaxed);
        }
        mine.mode
            .store(loop_mode(out.mode).code(), Ordering::Relaxed);
        written
    }

    /// Writes one setpoint (with the history of the ones before it) to the arm.
    fn emit(
        &mut self,
        sp: &bilbo_control_core::CheckedSetpoint,
        on_plan: bool,
        index: usize,
        t_ns: u64,
    ) -> JointSetpoint {
        self.emitted += 1;
        let msg = JointSetpoint {
            version: WIRE_VERSION,
            sample: if on_plan { index as u32 } else { 0 },
            seq: self.emitted,
            t_ns,
            plan_id: if on_plan { self.plan_id } else { 0 },
            q: sp.q,
            dq: sp.dq,
            ddq: sp.ddq,
            q_history: self.history.0,
            plan_history: self.history.1,
            sample_history: self.history.2,
        };
        self.out.write(&msg);
        self.history.0.rotate_right(1);
        self.history.1.rotate_right(1);
        self.history.2.rotate_right(1);
        self.history.0[0] = msg.q;
        self.history.1[0] = msg.plan_id;
        self.history.2[0] = msg.sample;
        msg
    }

    fn publish_commanded(&self) {
        let c = self.streamer.commanded();
        self.mine().commanded.store(&CommandedState {
            q: c.q,
            dq: c.dq,
            ddq: c.ddq,
        });
    }

    /// The streamer (for tests).
    pub fn streamer(&self) -> &ArmStreamer<'a> {
        &self.streamer
    }

    /// The setpoint sink (for tests).
    pub fn sink(&self) -> &O {
        &self.out
    }
}

/// The wire code of a streamer mode.
pub fn loop_mode(mode: Mode) -> LoopMode {
    match mode {
        Mode::Holding => LoopMode::Holding,
        Mode::Streaming { .. } => LoopMode::Streaming,
        Mode::Stopping { .. } => LoopMode::Stopping,
        Mode::Faulted => LoopMode::Faulted,
    }
}
