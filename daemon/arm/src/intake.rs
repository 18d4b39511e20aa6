//! The arm's setpoint intake: from what the setpoint blackboard holds, read once per arm tick, to
//! the ordered, complete stream of setpoints the jitter buffer gets.
//!
//! A blackboard is latest-value: a read sees the newest setpoint, perhaps the same as last
//! time, perhaps several updates later. The intake turns those reads back into the writer's
//! sequence:
//!
//! - **Stream start.** Right after (re)connecting, the blackboard holds whatever its writer
//!   wrote last, possibly long ago (a frozen daemon's blackboard lives on). Only a *change*
//!   after connecting proves a live writer, so the value seen at connect time is never taken.
//! - **Rebuilding.** A read that jumps `k` updates ahead rebuilds the `k − 1` it missed from the
//!   setpoint's own history (the last [`SETPOINT_HISTORY`] positions it repeats), oldest first,
//!   so the jitter buffer sees every setpoint in order. Beyond the history they are lost.
//! - **Rebasing.** A restarted daemon numbers from 1 again; the driver takes only a `seq` newer
//!   than every one it consumed. Every `seq` handed on therefore gets a base added (the last
//!   one handed on when the new stream began), so the driver's sequence keeps increasing.
//! - **Silence.** No new `seq` for [`IntakeSettings::silence_ticks`] arm ticks while nothing
//!   waits to be consumed: the writer is gone or frozen; the caller lets go of the service (so
//!   a restarted daemon can create a fresh one) and reconnects. A writer that paces its writes
//!   by the robot's consumption pauses, rightly, while the arm still holds more than it needs;
//!   that is not silence.
//! - **Bad input.** A setpoint that fails validation is counted and ignored, never executed.
//!
//! Pure: no IPC, no clock. Time is the arm's tick count, passed in; nothing allocates.

use bilbo_shm_types::JointSetpoint;
use bilbo_shm_types::setpoint::SETPOINT_HISTORY;

use crate::setpoint::DriverSetpoint;
use crate::wire;

/// How the intake judges its stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IntakeSettings {
    /// Arm ticks without a new `seq` after which the writer counts as gone.
    pub silence_ticks: u64,
}

impl Default for IntakeSettings {
    /// 100 ticks (100 ms at 1 kHz): five times Franka's 20-packet rule, so a writer is declared
    /// gone only well after the robot has stopped on its own rule.
    fn default() -> Self {
        IntakeSettings { silence_ticks: 100 }
    }
}

/// What one read did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntakeStep {
    /// Nothing new (the same `seq`, the placeholder, or the value seen at connect time).
    Nothing,
    /// A live writer's stream began (its first setpoints were handed on).
    Connected,
    /// The writer numbers from the start again: a new writer; its first setpoints were handed
    /// on.
    NewWriter,
    /// `n` setpoints were handed on (1, or more when the read skipped updates).
    Taken(u64),
    /// The setpoint failed validation and was ignored.
    Invalid,
    /// The writer has been silent too long: let go of the service and reconnect.
    LetGo {
        /// Whether a stream had been running (false: connected but never saw a live writer).
        was_streaming: bool,
    },
}

/// One setpoint the intake hands on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandedOn<'a> {
    /// As received (or rebuilt), in the writer's numbering: for a record.
    pub received: &'a JointSetpoint,
    /// For the driver, with the rebased `seq`.
    pub for_driver: DriverSetpoint,
    /// The first of a new stream: whatever the jitter buffer holds of the old one is void.
    pub starts_stream: bool,
}

/// Counters for the arm's status and exit report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IntakeCounters {
    /// Setpoints rebuilt from a later one's history.
    pub rebuilt: u64,
    /// Missed updates that were beyond the history (lost).
    pub beyond_history: u64,
    /// Setpoints that failed validation.
    pub invalid: u64,
    /// Streams begun (connections and writer restarts).
    pub streams: u64,
}

/// The intake (see the module docs).
#[derive(Debug, Clone)]
pub struct SetpointIntake {
    settings: IntakeSettings,
    /// The last `seq` taken from the current stream (0: none yet).
    last_in_seq: u64,
    /// The tick of the last new `seq` (or of the connection).
    last_new_tick: u64,
    /// The position of the last setpoint taken (for the velocity of a rebuilt one).
    prev_q: Option<bilbo_shm_types::Joints>,
    /// The `seq` the blackboard held at connect time (None: not read since).
    at_connect: Option<u64>,
    /// Whether a reader is connected at all.
    connected: bool,
    /// Added to every `seq` handed on.
    seq_base: u64,
    /// The last `seq` handed on (with its base).
    handed_on: u64,
    counters: IntakeCounters,
}

impl SetpointIntake {
    /// An intake with no connection yet.
    pub fn new(settings: IntakeSettings) -> SetpointIntake {
        SetpointIntake {
            settings,
            last_in_seq: 0,
            last_new_tick: 0,
            prev_q: None,
            at_connect: None,
            connected: false,
            seq_base: 0,
            handed_on: 0,
            counters: IntakeCounters::default(),
        }
    }

    /// The reader was (re)opened at `tick`: the next read is the value at connect time.
    pub fn connected(&mut self, tick: u64) {
        self.connected = true;
        self.last_new_tick = tick;
        self.at_connect = None;
        self.last_in_seq = 0;
        self.prev_q = None;
    }

    /// Whether a reader is connected (false after [`IntakeStep::LetGo`] until
    /// [`SetpointIntake::connected`]).
    pub fn is_connected(&self) -> bool {
        self.connected
    }

    /// Streams begun so far: a new one means a writer appeared (see [`crate::recovery`]).
    pub fn generation(&self) -> u64 {
        self.counters.streams
    }

    /// What is added to the current stream's `seq`s before the driver sees them.
    pub fn seq_base(&self) -> u64 {
        self.seq_base
    }

    /// A driver `seq` in the current stream's numbering (0: none of this stream yet).
    pub fn stream_seq(&self, driver_seq: u64) -> u64 {
        driver_seq.saturating_sub(self.seq_base)
    }

    /// The counters.
    pub fn counters(&self) -> IntakeCounters {
        self.counters
    }

    /// Whether a live writer's stream is running.
    pub fn is_streaming(&self) -> bool {
        self.connected && self.last_in_seq > 0
    }

    fn new_stream(&mut self) {
        self.counters.streams += 1;
        self.seq_base = self.handed_on;
        self.last_in_seq = 0;
        self.prev_q = None;
    }

    fn let_go(&mut self) -> IntakeStep {
        let was_streaming = self.last_in_seq > 0;
        self.connected = false;
        self.last_in_seq = 0;
        self.prev_q = None;
        self.at_connect = None;
        IntakeStep::LetGo { was_streaming }
    }

    /// Takes what the blackboard holds at arm tick `tick`, with `waiting` setpoints of the
    /// stream still waiting to be consumed (in the jitter buffer). Every setpoint to hand on
    /// goes to `hand_on`, in order.
    pub fn read(
        &mut self,
        tick: u64,
        sp: &JointSetpoint,
        waiting: usize,
        mut hand_on: impl FnMut(HandedOn<'_>),
    ) -> IntakeStep {
        if !self.connected {
            return IntakeStep::Nothing;
        }
        if waiting > 0 && self.last_in_seq > 0 {
            // The stream is still being consumed: silence counts from when it runs dry.
            self.last_new_tick = tick;
        }
        let mut began = None;
        if self.last_in_seq == 0 {
            match self.at_connect {
                None => {
                    self.at_connect = Some(sp.seq);
                    return IntakeStep::Nothing;
                }
                Some(seq) if seq == sp.seq => {
                    if tick.saturating_sub(self.last_new_tick) > self.settings.silence_ticks {
                        return self.let_go();
                    }
                    return IntakeStep::Nothing;
                }
                Some(_) => {
                    self.new_stream();
                    began = Some(IntakeStep::Connected);
                }
            }
        } else if sp.seq < self.last_in_seq {
            // The writer numbers from the start again: a restarted daemon.
            self.new_stream();
            began = Some(IntakeStep::NewWriter);
        }
        if sp.seq != self.last_in_seq {
            self.last_new_tick = tick;
        } else if tick.saturating_sub(self.last_new_tick) > self.settings.silence_ticks {
            return self.let_go();
        }
        if sp.validate().is_err() {
            self.counters.invalid += 1;
            return IntakeStep::Invalid;
        }
        if sp.is_unset() || sp.seq <= self.last_in_seq {
            return began.unwrap_or(IntakeStep::Nothing);
        }
        let mut taken = 0;
        // Rebuild the updates this read missed, oldest first (not before the stream began).
        if self.last_in_seq > 0 {
            let missed = sp.seq - self.last_in_seq - 1;
            let rebuildable = missed.min(SETPOINT_HISTORY as u64);
            self.counters.beyond_history += missed - rebuildable;
            for back in (1..=rebuildable as usize).rev() {
                if let Some(earlier) = wire::earlier(sp, back, self.prev_q) {
                    self.hand(&earlier, false, &mut hand_on);
                    self.prev_q = Some(earlier.q);
                    self.counters.rebuilt += 1;
                    taken += 1;
                }
            }
        }
        self.last_in_seq = sp.seq;
        self.prev_q = Some(sp.q);
        self.hand(sp, began.is_some(), &mut hand_on);
        taken += 1;
        began.unwrap_or(IntakeStep::Taken(taken))
    }

    fn hand(
        &mut self,
        sp: &JointSetpoint,
        starts_stream: bool,
        hand_on: &mut impl FnMut(HandedOn<'_>),
    ) {
        let mut for_driver = wire::setpoint(sp);
        for_driver.seq += self.seq_base;
        self.handed_on = for_driver.seq;
        hand_on(HandedOn {
            received: sp,
            for_driver,
            starts_stream,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{JOINTS, WIRE_VERSION};

    /// The daemon's side: setpoints numbered from 1, each repeating the history of the ones
    /// before it, as bilbo-control writes them.
    struct Writer {
        seq: u64,
        history: [[f64; JOINTS]; SETPOINT_HISTORY],
    }

    impl Writer {
        fn new() -> Writer {
            Writer {
                seq: 0,
                history: [[0.0; JOINTS]; SETPOINT_HISTORY],
            }
        }

        fn q(seq: u64) -> [f64; JOINTS] {
            let mut q = [0.1; JOINTS];
            q[0] = seq as f64 * 1e-4;
            q
        }

        fn next(&mut self) -> JointSetpoint {
            self.seq += 1;
            let sp = JointSetpoint {
                version: WIRE_VERSION,
                seq: self.seq,
                t_ns: self.seq * 1_000_000,
                q: Self::q(self.seq),
                q_history: self.history,
                ..JointSetpoint::UNSET
            };
            self.history.rotate_right(1);
            self.history[0] = sp.q;
            sp
        }
    }

    fn read_all(
        intake: &mut SetpointIntake,
        tick: u64,
        sp: &JointSetpoint,
        got: &mut Vec<(u64, u64)>,
    ) -> IntakeStep {
        intake.read(tick, sp, 0, |h| {
            got.push((h.received.seq, h.for_driver.seq))
        })
    }

    /// An intake whose stream runs: connected, the stale value and one live setpoint read.
    fn streaming() -> (SetpointIntake, Writer, Vec<(u64, u64)>, JointSetpoint) {
        let mut intake = SetpointIntake::new(IntakeSettings::default());
        let mut w = Writer::new();
        let mut got = Vec::new();
        intake.connected(0);
        let s1 = w.next();
        read_all(&mut intake, 0, &s1, &mut got);
        let s2 = w.next();
        read_all(&mut intake, 1, &s2, &mut got);
        (intake, w, got, s2)
    }

    #[test]
    fn the_value_at_connect_time_is_not_taken_and_a_change_begins_the_stream() {
        let mut intake = SetpointIntake::new(IntakeSettings::default());
        let mut w = Writer::new();
        let stale = w.next();
        let mut got = Vec::new();
        intake.connected(0);
        assert_eq!(
            read_all(&mut intake, 0, &stale, &mut got),
            IntakeStep::Nothing
        );
        assert_eq!(
            read_all(&mut intake, 1, &stale, &mut got),
            IntakeStep::Nothing
        );
        let live = w.next();
        assert_eq!(
            read_all(&mut intake, 2, &live, &mut got),
            IntakeStep::Connected
        );
        assert_eq!(got, vec![(2, 2)], "only the live one, never the stale one");
        assert_eq!(intake.generation(), 1);
    }

    #[test]
    fn a_frozen_writer_is_let_go_after_the_silence_bound() {
        let settings = IntakeSettings { silence_ticks: 10 };
        let mut intake = SetpointIntake::new(settings);
        let mut w = Writer::new();
        let mut got = Vec::new();
        intake.connected(0);
        let first = w.next();
        read_all(&mut intake, 0, &first, &mut got);
        let second = w.next();
        read_all(&mut intake, 1, &second, &mut got);
        for t in 2..=11 {
            assert_eq!(
                read_all(&mut intake, t, &second, &mut got),
                IntakeStep::Nothing
            );
        }
        assert_eq!(
            read_all(&mut intake, 12, &second, &mut got),
            IntakeStep::LetGo {
                was_streaming: true
            }
        );
        assert!(!intake.is_connected());
        // A connection that never sees a live writer is let go as well.
        intake.connected(100);
        read_all(&mut intake, 100, &second, &mut got);
        assert_eq!(
            read_all(&mut intake, 111, &second, &mut got),
            IntakeStep::LetGo {
                was_streaming: false
            }
        );
    }

    #[test]
    fn a_writer_pausing_while_setpoints_still_wait_is_not_silent() {
        let (mut intake, _, mut got, s2) = streaming();
        let settings = IntakeSettings::default();
        // The writer waits for the robot to consume what it has (a paced writer with the
        // arm's buffer over its lead): twice the silence bound without a new seq.
        for t in 2..(2 + 2 * settings.silence_ticks) {
            let step = intake.read(t, &s2, 30, |h| got.push((h.received.seq, h.for_driver.seq)));
            assert_eq!(step, IntakeStep::Nothing, "tick {t}");
        }
        // Then the buffer runs dry and the writer stays silent: let go after the bound.
        let dry = 2 + 2 * settings.silence_ticks;
        for t in dry..(dry + settings.silence_ticks) {
            assert_eq!(
                intake.read(t, &s2, 0, |_| {}),
                IntakeStep::Nothing,
                "tick {t}"
            );
        }
        assert!(matches!(
            intake.read(dry + settings.silence_ticks, &s2, 0, |_| {}),
            IntakeStep::LetGo {
                was_streaming: true
            }
        ));
    }

    #[test]
    fn skipped_updates_are_rebuilt_in_order_from_the_history() {
        let (mut intake, mut w, _, s2) = streaming();
        // Five updates in one tick (a burst of the writer's catch-up, or a late read).
        let mut last = s2;
        for _ in 0..5 {
            last = w.next();
        }
        let mut rebuilt = Vec::new();
        let step = intake.read(2, &last, 0, |h| {
            rebuilt.push((h.received.seq, h.for_driver.seq, h.received.q));
        });
        assert_eq!(step, IntakeStep::Taken(5));
        let seqs: Vec<u64> = rebuilt.iter().map(|r| r.0).collect();
        assert_eq!(seqs, vec![3, 4, 5, 6, 7]);
        for (seq, _, q) in &rebuilt {
            assert_eq!(*q, Writer::q(*seq), "seq {seq} rebuilt exactly");
        }
        assert_eq!(intake.counters().rebuilt, 4);
    }

    #[test]
    fn a_gap_beyond_the_history_is_counted_as_lost() {
        let (mut intake, mut w, mut got, s2) = streaming();
        let mut last = s2;
        for _ in 0..(SETPOINT_HISTORY + 11) {
            last = w.next();
        }
        got.clear();
        read_all(&mut intake, 2, &last, &mut got);
        assert_eq!(got.len(), SETPOINT_HISTORY + 1);
        assert_eq!(intake.counters().beyond_history, 10);
        assert!(got.windows(2).all(|p| p[1].0 == p[0].0 + 1));
    }

    #[test]
    fn a_restarted_writer_is_rebased_so_the_driver_sequence_keeps_increasing() {
        let mut intake = SetpointIntake::new(IntakeSettings::default());
        let mut got = Vec::new();
        intake.connected(0);
        let mut w = Writer::new();
        let first = w.next();
        read_all(&mut intake, 0, &first, &mut got);
        for t in 1..50 {
            let sp = w.next();
            read_all(&mut intake, t, &sp, &mut got);
        }
        let before = got.last().map(|g| g.1).unwrap();
        // The daemon restarts: numbering from 1.
        let mut w2 = Writer::new();
        let sp = w2.next();
        assert_eq!(
            read_all(&mut intake, 50, &sp, &mut got),
            IntakeStep::NewWriter
        );
        for t in 51..60 {
            let sp = w2.next();
            read_all(&mut intake, t, &sp, &mut got);
        }
        let driver: Vec<u64> = got.iter().map(|g| g.1).collect();
        assert!(driver.windows(2).all(|p| p[1] > p[0]), "{driver:?}");
        assert_eq!(got[got.len() - 10], (1, before + 1));
        assert_eq!(intake.stream_seq(before + 5), 5);
        assert_eq!(intake.generation(), 2);
    }

    #[test]
    fn invalid_setpoints_are_counted_and_never_handed_on() {
        let mut intake = SetpointIntake::new(IntakeSettings::default());
        let mut w = Writer::new();
        let mut got = Vec::new();
        intake.connected(0);
        let s1 = w.next();
        read_all(&mut intake, 0, &s1, &mut got);
        let mut bad = w.next();
        bad.q[3] = f64::NAN;
        assert_eq!(
            read_all(&mut intake, 1, &bad, &mut got),
            IntakeStep::Invalid
        );
        assert!(got.is_empty());
        assert_eq!(intake.counters().invalid, 1);
    }
}
