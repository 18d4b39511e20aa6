//! Time as a parameter: the loop's clock and sleeper behind a trait (`docs/realtime.md`).
//!
//! The real implementation (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`) lives in the
//! daemon process (`bilbo_process::rt`); this core only ever sees a [`Clock`], and every test
//! drives a [`SimClock`], so overruns, stale inputs and stop timing are tested exactly and without
//! sleeping.

use std::cell::Cell;

/// A monotonic clock with absolute-deadline sleeps, in nanoseconds.
pub trait Clock {
    /// The current time (ns on the clock's monotonic base).
    fn now_ns(&self) -> u64;
    /// Returns at or after `deadline_ns`; at once if it has passed (absolute, so a preemption
    /// between reading the clock and sleeping cannot shift the wake-up).
    fn sleep_until_ns(&self, deadline_ns: u64);
}

/// A simulated clock. It advances only when told: by [`SimClock::advance_ns`] /
/// [`SimClock::set_ns`], or by a sleep, which moves it to the deadline (plus any lateness injected
/// with [`SimClock::delay_next_wakeup_ns`], to simulate a late wake-up). Single-threaded (a
/// `Cell`), as the loops it simulates.
#[derive(Debug, Default)]
pub struct SimClock {
    now: Cell<u64>,
    lateness: Cell<u64>,
}

impl SimClock {
    /// A clock reading `start_ns`.
    pub fn new(start_ns: u64) -> Self {
        SimClock {
            now: Cell::new(start_ns),
            lateness: Cell::new(0),
        }
    }

    /// Lets `ns` pass (e.g. the time a tick's work took).
    pub fn advance_ns(&self, ns: u64) {
        self.now.set(self.now.get().saturating_add(ns));
    }

    /// Moves the clock to `ns`; a monotonic clock never goes back, so an earlier time is refused
    /// and the clock keeps its reading (returns false).
    pub fn set_ns(&self, ns: u64) -> bool {
        if ns < self.now.get() {
            return false;
        }
        self.now.set(ns);
        true
    }

    /// The next sleep returns `ns` after its deadline instead of on it.
    pub fn delay_next_wakeup_ns(&self, ns: u64) {
        self.lateness.set(ns);
    }
}

impl Clock for SimClock {
    fn now_ns(&self) -> u64 {
        self.now.get()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) {
        let woke = self.now.get().max(deadline_ns);
        self.now.set(woke.saturating_add(self.lateness.replace(0)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advances_only_when_told() {
        let c = SimClock::new(1_000);
        assert_eq!(c.now_ns(), 1_000);
        assert_eq!(c.now_ns(), 1_000);
        c.advance_ns(250);
        assert_eq!(c.now_ns(), 1_250);
        assert!(!c.set_ns(1_000), "a monotonic clock does not go back");
        assert_eq!(c.now_ns(), 1_250);
        assert!(c.set_ns(2_000));
        assert_eq!(c.now_ns(), 2_000);
    }

    #[test]
    fn sleeps_to_the_deadline_or_returns_at_once_and_can_wake_late() {
        let c = SimClock::new(0);
        c.sleep_until_ns(1_000_000);
        assert_eq!(c.now_ns(), 1_000_000);
        // A passed deadline returns at once.
        c.sleep_until_ns(500_000);
        assert_eq!(c.now_ns(), 1_000_000);
        // One late wake-up, then on time again.
        c.delay_next_wakeup_ns(70_000);
        c.sleep_until_ns(2_000_000);
        assert_eq!(c.now_ns(), 2_070_000);
        c.sleep_until_ns(3_000_000);
        assert_eq!(c.now_ns(), 3_000_000);
    }
}
