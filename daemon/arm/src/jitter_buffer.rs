//! A small, fixed-capacity buffer between the setpoint stream and the arm's own 1 kHz tick.
//!
//! The control daemon and the arm run unsynchronised 1 kHz loops (the robot's clock is its
//! own, `docs/fci.md`, "Timing: the robot's clock"), so a setpoint arrives anywhere within the arm's tick and occasionally a
//! tick late. The buffer delays the stream by `depth` ticks: the first setpoint of a stream is
//! due `depth` ticks after the arm first saw it, and each following `seq` one tick later. A
//! setpoint that arrives up to `depth` ticks late is still on time; one that arrives after its
//! tick is dropped (the arm has already extrapolated over it, as FCI does). Nothing is
//! allocated after construction.
//!
//! Clock drift between the two loops (libfranka#184) slowly changes how full the buffer is;
//! over the seconds a BILBO motion lasts it is far below one tick. [`JitterBuffer::fill`]
//! shows it; [`JitterBuffer::reset`] re-anchors at a stream boundary.

use crate::error::ArmError;
use crate::setpoint::DriverSetpoint;

/// What [`JitterBuffer::push`] did with a setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PushOutcome {
    /// Stored; it will be handed out at its tick.
    Accepted,
    /// The same `seq` as the newest stored one: a re-read of the same sample, not a new one.
    Duplicate,
    /// Older than the newest stored `seq` (out of order), its tick not yet passed.
    OutOfOrder,
    /// Its tick has already passed (the arm extrapolated over it).
    Late,
    /// So far ahead of the consumer that it does not fit.
    Overflow,
}

/// Counters of what the buffer has seen, for the arm's status and the episode record.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JitterStats {
    /// Setpoints stored.
    pub accepted: u64,
    /// Dropped as repeats of the newest `seq`.
    pub duplicates: u64,
    /// Dropped as older than the newest `seq` (not yet due).
    pub out_of_order: u64,
    /// Dropped because their tick had passed.
    pub late: u64,
    /// Dropped because the buffer was full.
    pub overflow: u64,
    /// Handed out on their tick.
    pub consumed: u64,
    /// Ticks of a running stream whose setpoint was not there.
    pub missed: u64,
    /// Times a stream that fell behind by more than the depth was re-pinned.
    pub resyncs: u64,
}

/// Where the stream is pinned to the arm's ticks: `seq` is due at `tick`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Anchor {
    seq: u64,
    tick: u64,
}

/// The buffer (see the module docs).
#[derive(Debug, Clone)]
pub struct JitterBuffer {
    /// Slot `seq % capacity` holds setpoint `seq` while it waits.
    slots: Box<[Option<DriverSetpoint>]>,
    depth: u64,
    anchor: Option<Anchor>,
    /// The next `seq` to hand out (everything below it is consumed or skipped).
    next_due: Option<u64>,
    /// The newest stored `seq`.
    newest: Option<u64>,
    /// Stored and not yet consumed.
    len: usize,
    /// Late setpoints in a row.
    late_streak: u32,
    /// The last [`RECENT`] setpoints that fell due, consumed or passed over, oldest first: what
    /// a robot that extrapolated over the passed-over ones was meant to get
    /// ([`crate::rejoin`]).
    recent: [Option<DriverSetpoint>; RECENT],
    stats: JitterStats,
}

/// How many of the setpoints that fell due last [`JitterBuffer::recent_due`] keeps.
pub const RECENT: usize = 4;

/// Late setpoints in a row (with the buffer empty) after which the stream is re-pinned.
pub const RESYNC_AFTER: u32 = 3;

impl JitterBuffer {
    /// A buffer of `capacity` setpoints that delays the stream by `depth` ticks
    /// (`1 <= depth < capacity`).
    pub fn new(capacity: usize, depth: u64) -> Result<JitterBuffer, ArmError> {
        if depth == 0 || (capacity as u64) <= depth {
            return Err(ArmError::InvalidJitterBuffer { capacity, depth });
        }
        Ok(JitterBuffer {
            slots: vec![None; capacity].into_boxed_slice(),
            depth,
            anchor: None,
            next_due: None,
            newest: None,
            len: 0,
            late_streak: 0,
            recent: [None; RECENT],
            stats: JitterStats::default(),
        })
    }

    /// The delay in ticks.
    pub fn depth(&self) -> u64 {
        self.depth
    }

    /// How many setpoints wait.
    pub fn fill(&self) -> usize {
        self.len
    }

    /// The counters.
    pub fn stats(&self) -> JitterStats {
        self.stats
    }

    /// Whether a stream is pinned to the arm's ticks.
    pub fn is_streaming(&self) -> bool {
        self.anchor.is_some()
    }

    /// Offers a setpoint.
    pub fn push(&mut self, sp: DriverSetpoint) -> PushOutcome {
        let outcome = self.classify(sp.seq);
        match outcome {
            PushOutcome::Accepted => {
                let cap = self.slots.len() as u64;
                let slot = &mut self.slots[(sp.seq % cap) as usize];
                // A leftover in the slot is a setpoint that was skipped (its tick passed).
                if slot.is_some() {
                    self.len -= 1;
                }
                *slot = Some(sp);
                self.len += 1;
                self.newest = Some(sp.seq);
                self.stats.accepted += 1;
                self.late_streak = 0;
            }
            PushOutcome::Duplicate => self.stats.duplicates += 1,
            PushOutcome::OutOfOrder => self.stats.out_of_order += 1,
            PushOutcome::Late => {
                self.stats.late += 1;
                self.late_streak += 1;
            }
            PushOutcome::Overflow => self.stats.overflow += 1,
        }
        outcome
    }

    fn classify(&mut self, seq: u64) -> PushOutcome {
        if self.newest == Some(seq) {
            return PushOutcome::Duplicate;
        }
        let cap = self.slots.len() as u64;
        // The stream fell behind the arm's ticks by more than the depth (the writer lost whole
        // periods; it sends every sample, only later) and the buffer ran dry: the next setpoint
        // in sequence re-pins the stream `depth` ticks ahead instead of being dropped, so the
        // sequence stays complete and in order. The ticks it ran dry were extrapolated, as FCI
        // does (and counted as missed).
        // One late setpoint is jitter (dropped, the next one is on time); `RESYNC_AFTER` late
        // ones in a row with nothing stored is a stream that fell behind for good.
        if self.len == 0
            && self.late_streak >= RESYNC_AFTER
            && self.next_due.is_some_and(|due| seq < due)
        {
            self.late_streak = 0;
            self.anchor = None;
            self.next_due = None;
            self.stats.resyncs += 1;
        }
        match self.next_due {
            Some(due) if seq < due => return PushOutcome::Late,
            Some(due) if seq - due >= cap => return PushOutcome::Overflow,
            _ => {}
        }
        if self.newest.is_some_and(|n| seq < n) {
            return PushOutcome::OutOfOrder;
        }
        if self.next_due.is_none() {
            // Not anchored yet: the oldest stored seq will be the first due.
            if let Some(first) = self.oldest()
                && seq - first >= cap
            {
                return PushOutcome::Overflow;
            }
        }
        PushOutcome::Accepted
    }

    /// The oldest waiting `seq`. Only used before a stream is anchored, when everything stored
    /// is contiguous from the first setpoint, so a scan of at most `capacity` slots suffices.
    fn oldest(&self) -> Option<u64> {
        self.slots.iter().flatten().map(|s| s.seq).min()
    }

    /// The setpoint due at the arm's `tick`, if it arrived. Ticks must not go backwards; a
    /// repeated tick gets nothing. Before a stream starts, nothing is due; the first call that
    /// finds a setpoint waiting pins it to `tick + depth`.
    pub fn pop_for_tick(&mut self, tick: u64) -> Option<DriverSetpoint> {
        let anchor = match self.anchor {
            Some(a) => a,
            None => {
                let first = self.oldest()?;
                let a = Anchor {
                    seq: first,
                    tick: tick + self.depth,
                };
                self.anchor = Some(a);
                self.next_due = Some(first);
                a
            }
        };
        if tick < anchor.tick {
            return None;
        }
        let due = anchor.seq + (tick - anchor.tick);
        let next = self.next_due.unwrap_or(anchor.seq);
        if due < next {
            // A repeated tick: its setpoint was already handed out.
            return None;
        }
        // Ticks the caller skipped count as missed, and their setpoints are passed over.
        self.stats.missed += due - next;
        let cap = self.slots.len() as u64;
        let skipped_from = next.max(due.saturating_sub(cap));
        for s in skipped_from..due {
            let slot = &mut self.slots[(s % cap) as usize];
            let passed = slot.filter(|sp| sp.seq == s);
            if passed.is_some() {
                *slot = None;
                self.len -= 1;
            }
            if due - s <= RECENT as u64 {
                self.remember(passed);
            }
        }
        self.next_due = Some(due + 1);
        let slot = &mut self.slots[(due % cap) as usize];
        let out = match slot {
            Some(sp) if sp.seq == due => {
                let sp = *sp;
                *slot = None;
                self.len -= 1;
                self.stats.consumed += 1;
                Some(sp)
            }
            _ => {
                self.stats.missed += 1;
                None
            }
        };
        self.remember(out);
        out
    }

    fn remember(&mut self, sp: Option<DriverSetpoint>) {
        self.recent.rotate_left(1);
        self.recent[RECENT - 1] = sp;
    }

    /// Setpoint `seq` if it was one of the last [`RECENT`] to fall due (handed out or passed
    /// over because its tick was skipped) and had arrived by then.
    pub fn recent_due(&self, seq: u64) -> Option<&DriverSetpoint> {
        self.recent.iter().flatten().find(|sp| sp.seq == seq)
    }

    /// Setpoint `seq` if it waits in the buffer (not yet due).
    pub fn peek(&self, seq: u64) -> Option<&DriverSetpoint> {
        let cap = self.slots.len() as u64;
        self.slots[(seq % cap) as usize]
            .as_ref()
            .filter(|sp| sp.seq == seq && self.next_due.is_none_or(|d| seq >= d))
    }

    /// Forgets the stream (contents and anchor), keeping the counters: call it when a motion
    /// ends so the next stream is pinned afresh.
    pub fn reset(&mut self) {
        for s in self.slots.iter_mut() {
            *s = None;
        }
        self.anchor = None;
        self.next_due = None;
        self.newest = None;
        self.len = 0;
        self.recent = [None; RECENT];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sp(seq: u64) -> DriverSetpoint {
        let mut q = [0.0; 7];
        q[0] = seq as f64;
        DriverSetpoint::hold(seq, seq * 1_000_000, q)
    }

    #[test]
    fn rejects_a_depth_it_cannot_hold() {
        assert!(JitterBuffer::new(2, 2).is_err());
        assert!(JitterBuffer::new(8, 0).is_err());
        assert!(JitterBuffer::new(3, 2).is_ok());
    }

    #[test]
    fn setpoint_k_is_consumed_depth_ticks_after_it_arrived() {
        let mut b = JitterBuffer::new(8, 2).unwrap();
        // The arm's tick t; setpoint 100 + (t - 10) arrives during tick t.
        let mut got = Vec::new();
        for t in 10..20u64 {
            assert_eq!(b.push(sp(100 + t - 10)), PushOutcome::Accepted);
            got.push((t, b.pop_for_tick(t).map(|s| s.seq)));
        }
        // Seen first at tick 10, due at 12, then one per tick.
        assert_eq!(got[0], (10, None));
        assert_eq!(got[1], (11, None));
        assert_eq!(got[2], (12, Some(100)));
        assert_eq!(got[9], (19, Some(107)));
        assert_eq!(b.fill(), 2, "depth setpoints wait");
        assert_eq!(b.stats().missed, 0);
    }

    #[test]
    fn a_setpoint_up_to_depth_late_is_on_time_and_later_is_dropped() {
        let mut b = JitterBuffer::new(8, 2).unwrap();
        b.push(sp(0));
        assert!(b.pop_for_tick(0).is_none()); // anchored: seq 0 due at tick 2
        b.push(sp(1));
        assert!(b.pop_for_tick(1).is_none());
        assert_eq!(b.pop_for_tick(2).map(|s| s.seq), Some(0));
        // seq 2 (due at tick 4) arrives only during tick 4, 2 ticks late: still on time.
        assert!(b.pop_for_tick(3).map(|s| s.seq) == Some(1));
        b.push(sp(2));
        assert_eq!(b.pop_for_tick(4).map(|s| s.seq), Some(2));
        // seq 3 does not arrive by tick 5: missed; when it shows up it is late.
        assert!(b.pop_for_tick(5).is_none());
        assert_eq!(b.push(sp(3)), PushOutcome::Late);
        assert_eq!(b.push(sp(4)), PushOutcome::Accepted);
        assert_eq!(b.pop_for_tick(6).map(|s| s.seq), Some(4));
        let s = b.stats();
        assert_eq!((s.missed, s.late, s.consumed), (1, 1, 4));
    }

    #[test]
    fn a_stream_that_fell_behind_for_good_is_re_pinned_complete_and_in_order() {
        let mut b = JitterBuffer::new(8, 2).unwrap();
        b.push(sp(0));
        assert!(b.pop_for_tick(0).is_none());
        assert!(b.pop_for_tick(1).is_none());
        assert_eq!(b.pop_for_tick(2).map(|s| s.seq), Some(0));
        // The writer loses 6 periods: ticks 3..=8 find nothing.
        for t in 3..=8 {
            assert!(b.pop_for_tick(t).is_none());
        }
        // Then it sends every sample, one per tick, 6 ticks behind: three are late, the fourth
        // re-pins the stream `depth` ticks ahead.
        let mut got = Vec::new();
        for (k, t) in (9..30).enumerate() {
            b.push(sp(1 + k as u64));
            if let Some(s) = b.pop_for_tick(t) {
                got.push(s.seq);
            }
        }
        assert_eq!(b.stats().resyncs, 1);
        assert_eq!(b.stats().late, u64::from(RESYNC_AFTER));
        // After the re-pin everything arrives, in order, with no gap.
        assert!(got.windows(2).all(|w| w[1] == w[0] + 1), "{got:?}");
        assert_eq!(got.first(), Some(&(1 + u64::from(RESYNC_AFTER))));
    }

    #[test]
    fn duplicates_and_out_of_order_are_dropped_and_counted() {
        let mut b = JitterBuffer::new(8, 1).unwrap();
        assert_eq!(b.push(sp(5)), PushOutcome::Accepted);
        assert_eq!(b.push(sp(5)), PushOutcome::Duplicate);
        assert_eq!(b.push(sp(7)), PushOutcome::Accepted);
        assert_eq!(b.push(sp(6)), PushOutcome::OutOfOrder);
        let s = b.stats();
        assert_eq!((s.accepted, s.duplicates, s.out_of_order), (2, 1, 1));
        assert_eq!(b.pop_for_tick(0), None);
        assert_eq!(b.pop_for_tick(1).map(|s| s.seq), Some(5));
        assert_eq!(b.pop_for_tick(2), None, "6 never stored");
        assert_eq!(b.pop_for_tick(3).map(|s| s.seq), Some(7));
    }

    #[test]
    fn overflow_and_repeated_or_skipped_ticks() {
        let mut b = JitterBuffer::new(4, 1).unwrap();
        for s in 0..4 {
            assert_eq!(b.push(sp(s)), PushOutcome::Accepted);
        }
        assert_eq!(b.push(sp(4)), PushOutcome::Overflow);
        assert!(b.pop_for_tick(0).is_none());
        assert_eq!(b.pop_for_tick(1).map(|s| s.seq), Some(0));
        assert!(b.pop_for_tick(1).is_none(), "repeated tick");
        // Tick 2 skipped by the caller: seq 1 is passed over, seq 2 is due at tick 3.
        assert_eq!(b.pop_for_tick(3).map(|s| s.seq), Some(2));
        assert_eq!(b.stats().missed, 1);
        // The skipped seq 1 was dropped; its slot is free for seq 5.
        assert_eq!(b.fill(), 1, "only 3 waits");
        assert_eq!(b.push(sp(4)), PushOutcome::Accepted);
        assert_eq!(b.push(sp(5)), PushOutcome::Accepted);
        assert_eq!(b.fill(), 3, "3, 4, 5");
    }

    #[test]
    fn the_setpoints_passed_over_are_remembered_and_the_waiting_ones_can_be_seen() {
        let mut b = JitterBuffer::new(16, 1).unwrap();
        for s in 0..10 {
            b.push(sp(s));
        }
        assert!(b.pop_for_tick(0).is_none());
        assert_eq!(b.pop_for_tick(1).map(|s| s.seq), Some(0));
        // Ticks 2..=6 skipped: seqs 1..=5 passed over, 6 handed out.
        assert_eq!(b.pop_for_tick(7).map(|s| s.seq), Some(6));
        assert!(b.recent_due(2).is_none(), "only the last RECENT");
        for s in 3..=6 {
            assert_eq!(b.recent_due(s).map(|x| x.seq), Some(s));
        }
        assert_eq!(b.peek(7).map(|x| x.seq), Some(7));
        assert_eq!(b.peek(9).map(|x| x.seq), Some(9));
        assert!(b.peek(10).is_none(), "not arrived");
        assert!(b.peek(5).is_none(), "passed over");
        b.reset();
        assert!(b.recent_due(6).is_none());
    }

    #[test]
    fn reset_reanchors_a_new_stream() {
        let mut b = JitterBuffer::new(8, 2).unwrap();
        b.push(sp(0));
        b.pop_for_tick(0);
        b.pop_for_tick(1);
        assert!(b.pop_for_tick(2).is_some());
        b.reset();
        assert!(!b.is_streaming());
        // A new stream after a pause: seq jumps, the arm's tick too.
        b.push(sp(50));
        assert!(b.pop_for_tick(500).is_none());
        assert!(b.pop_for_tick(501).is_none());
        assert_eq!(b.pop_for_tick(502).map(|s| s.seq), Some(50));
    }
}
