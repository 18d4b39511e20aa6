//! The absolute-deadline 1 kHz schedule, with ros2_control's overrun policy (`docs/realtime.md`).
//!
//! Deadline `k` is `start + k·period`, never "last wake-up + period", so jitter does not
//! accumulate and the phase is kept for hours. When the loop is late past one or more whole
//! periods, those periods are skipped and counted (one overrun event, `n` skipped periods), not
//! run as a burst of catch-up cycles: the streamer advances one sample per emitted setpoint
//! anyway, and a burst would only pile setpoints into the same millisecond.

use serde::Serialize;

use crate::clock::Clock;

/// A bad schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, thiserror::Error)]
pub enum ScheduleError {
    /// The period must be positive.
    #[error("the loop period must be positive, got {period_ns} ns")]
    ZeroPeriod {
        /// The period given.
        period_ns: u64,
    },
}

/// One wake-up of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Wake {
    /// The tick number (deadline index from the start).
    pub tick: u64,
    /// Its deadline (ns).
    pub deadline_ns: u64,
    /// When the loop actually woke (ns).
    pub woke_ns: u64,
    /// Whole periods skipped before this tick because the loop was late.
    pub skipped: u64,
}

impl Wake {
    /// How late the wake-up was (ns; 0 when on time).
    pub fn lateness_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.deadline_ns)
    }
}

/// Absolute deadlines `start + k·period`, with skipped periods counted.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Schedule {
    start_ns: u64,
    period_ns: u64,
    next_tick: u64,
    overruns: u64,
    skipped_periods: u64,
}

impl Schedule {
    /// Tick 0 is due at `start_ns`.
    pub fn new(start_ns: u64, period_ns: u64) -> Result<Self, ScheduleError> {
        if period_ns == 0 {
            return Err(ScheduleError::ZeroPeriod { period_ns });
        }
        Ok(Schedule {
            start_ns,
            period_ns,
            next_tick: 0,
            overruns: 0,
            skipped_periods: 0,
        })
    }

    /// Joins the grid of tick 0 at `epoch_ns` at its first tick not in the past at `now_ns`,
    /// without counting the ticks before it as overruns: a thread that starts later than its
    /// sibling (both arms share one grid, so a tick number means the same instant to both)
    /// begins on the shared numbering.
    pub fn joining(epoch_ns: u64, period_ns: u64, now_ns: u64) -> Result<Self, ScheduleError> {
        let mut s = Schedule::new(epoch_ns, period_ns)?;
        s.next_tick = now_ns.saturating_sub(epoch_ns).div_ceil(period_ns);
        Ok(s)
    }

    /// The tick that will run next.
    pub fn next_tick_number(&self) -> u64 {
        self.next_tick
    }

    /// The loop period (ns).
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The deadline of tick `k`.
    pub fn deadline_ns(&self, tick: u64) -> u64 {
        self.start_ns
            .saturating_add(tick.saturating_mul(self.period_ns))
    }

    /// Overrun events: times the loop found its next deadline already passed.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Whole periods skipped over all overruns.
    pub fn skipped_periods(&self) -> u64 {
        self.skipped_periods
    }

    /// Decides the next tick given the time `now_ns` (read just before sleeping): the next tick
    /// in order if its deadline has not passed, otherwise the first tick whose deadline is not in
    /// the past, skipping (and counting) the ones in between. Returns `(tick, deadline, skipped)`.
    pub fn next_tick(&mut self, now_ns: u64) -> (u64, u64, u64) {
        let mut tick = self.next_tick;
        let mut skipped = 0;
        if now_ns > self.deadline_ns(tick) {
            // The first k with start + k·period >= now.
            let since = now_ns - self.start_ns;
            let first_due = since.div_ceil(self.period_ns);
            skipped = first_due - tick;
            tick = first_due;
            self.overruns += 1;
            self.skipped_periods += skipped;
        }
        self.next_tick = tick + 1;
        (tick, self.deadline_ns(tick), skipped)
    }
}

/// One step of the loop: decide the next deadline, sleep until it on `clock`, and say when the
/// loop woke.
pub fn wait_for_next_tick<C: Clock + ?Sized>(clock: &C, schedule: &mut Schedule) -> Wake {
    let (tick, deadline_ns, skipped) = schedule.next_tick(clock.now_ns());
    clock.sleep_until_ns(deadline_ns);
    Wake {
        tick,
        deadline_ns,
        woke_ns: clock.now_ns(),
        skipped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::SimClock;

    const MS: u64 = 1_000_000;

    #[test]
    fn on_time_ticks_follow_the_absolute_grid() {
        let clock = SimClock::new(5 * MS + 123);
        let mut s = Schedule::new(10 * MS, MS).unwrap();
        for k in 0..100 {
            let w = wait_for_next_tick(&clock, &mut s);
            assert_eq!((w.tick, w.deadline_ns, w.skipped), (k, 10 * MS + k * MS, 0));
            assert_eq!(w.lateness_ns(), 0);
            // Each tick's work takes 300 µs: the next deadline is still on the grid.
            clock.advance_ns(300_000);
        }
        assert_eq!((s.overruns(), s.skipped_periods()), (0, 0));
    }

    #[test]
    fn a_5_ms_jump_skips_4_periods_counts_one_overrun_and_keeps_the_phase() {
        let clock = SimClock::new(0);
        let mut s = Schedule::new(0, MS).unwrap();
        for _ in 0..10 {
            wait_for_next_tick(&clock, &mut s);
        }
        assert_eq!(clock.now_ns(), 9 * MS);
        // Tick 9's work takes 5 ms.
        clock.advance_ns(5 * MS);
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!(w.skipped, 4);
        assert_eq!(w.tick, 14);
        assert_eq!(w.deadline_ns, 14 * MS, "phase kept");
        assert_eq!((s.overruns(), s.skipped_periods()), (1, 4));
        // Back on the grid afterwards.
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!((w.tick, w.deadline_ns, w.skipped), (15, 15 * MS, 0));
        assert_eq!(s.overruns(), 1);
    }

    #[test]
    fn being_just_past_a_deadline_skips_it_exactly_on_it_does_not() {
        let clock = SimClock::new(0);
        let mut s = Schedule::new(0, MS).unwrap();
        wait_for_next_tick(&clock, &mut s); // tick 0
        clock.advance_ns(MS); // exactly at tick 1's deadline: still due
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!((w.tick, w.skipped), (1, 0));
        clock.advance_ns(MS + 1); // 1 ns past tick 2's deadline
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!((w.tick, w.skipped, w.deadline_ns), (3, 1, 3 * MS));
        assert_eq!(s.overruns(), 1);
    }

    #[test]
    fn a_late_wakeup_is_lateness_then_the_next_tick_skips() {
        let clock = SimClock::new(0);
        let mut s = Schedule::new(0, MS).unwrap();
        wait_for_next_tick(&clock, &mut s);
        // The sleep for tick 1 returns 2.5 ms late (a stall while asleep).
        clock.delay_next_wakeup_ns(2_500_000);
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!((w.tick, w.lateness_ns(), w.skipped), (1, 2_500_000, 0));
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!((w.tick, w.skipped, w.lateness_ns()), (4, 2, 0));
    }

    #[test]
    fn joining_late_starts_on_the_shared_numbering_without_overruns() {
        let clock = SimClock::new(7 * MS + 10);
        let mut s = Schedule::joining(0, MS, clock.now_ns()).unwrap();
        let w = wait_for_next_tick(&clock, &mut s);
        assert_eq!((w.tick, w.deadline_ns, w.skipped), (8, 8 * MS, 0));
        assert_eq!(s.overruns(), 0);
        let exact = Schedule::joining(0, MS, 3 * MS).unwrap();
        assert_eq!(exact.next_tick_number(), 3);
    }

    #[test]
    fn zero_period_is_an_error() {
        assert_eq!(
            Schedule::new(0, 0).unwrap_err(),
            ScheduleError::ZeroPeriod { period_ns: 0 }
        );
    }
}
