//! When to read, and when a blackboard's writer is gone.
//!
//! The arms write their state at 1 kHz; a person watching a plot needs far less, and every
//! message costs the WebSocket client bandwidth. Reading the latest value of each blackboard
//! once per [`Pace`] tick *is* the downsampling: nothing is queued, nothing is averaged, the
//! view shows the state as it was at the tick.
//!
//! A blackboard lives as long as any port holds it, and a restarted `bilbo-arm` can only take
//! its entry once every reader has let go (bilbo-arm waits 5 s for that). [`Freshness`] tells
//! the live view when the writer stopped ticking, so it lets go well within that. It outlives
//! the port: a blackboard reopened while its writer is still gone shows the same `seq` again,
//! is stale at once, and is let go after that one read instead of after another timeout.

use std::time::{Duration, Instant};

/// How long a blackboard's `seq` may stay the same before its writer counts as gone.
pub const STALE_AFTER: Duration = Duration::from_millis(500);

/// A fixed-period tick that never bursts to catch up: after a stall it resumes one period
/// after the late tick rather than firing the missed ones back to back.
#[derive(Debug, Clone)]
pub struct Pace {
    period: Duration,
    next: Instant,
}

impl Pace {
    /// A tick every `period`, the first one due at `start`.
    pub fn new(period: Duration, start: Instant) -> Self {
        Pace {
            period,
            next: start,
        }
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// When the next tick is due.
    pub fn next(&self) -> Instant {
        self.next
    }

    /// True (once) when a tick is due at `now`.
    pub fn due(&mut self, now: Instant) -> bool {
        if now < self.next {
            return false;
        }
        self.next += self.period;
        if self.next <= now {
            self.next = now + self.period;
        }
        true
    }
}

/// What a new reading of a blackboard's counter says about its writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reading {
    /// A value not seen before: show it.
    New,
    /// The value seen last time: nothing to show.
    Same,
    /// The same value for longer than the timeout: the writer is gone, let go.
    Stale,
}

/// Tracks one blackboard's `seq` over time.
#[derive(Debug, Clone)]
pub struct Freshness {
    timeout: Duration,
    last: Option<(u64, Instant)>,
}

impl Freshness {
    /// A tracker that calls a writer gone after `timeout` without a new `seq`.
    pub fn new(timeout: Duration) -> Self {
        Freshness {
            timeout,
            last: None,
        }
    }

    /// Looks at `seq` read at `now`.
    pub fn observe(&mut self, seq: u64, now: Instant) -> Reading {
        match self.last {
            Some((last, since)) if last == seq => {
                if now.saturating_duration_since(since) > self.timeout {
                    Reading::Stale
                } else {
                    Reading::Same
                }
            }
            _ => {
                self.last = Some((seq, now));
                Reading::New
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pace_ticks_once_per_period_and_never_bursts() {
        let t0 = Instant::now();
        let p = Duration::from_millis(20);
        let mut pace = Pace::new(p, t0);
        assert!(pace.due(t0));
        assert!(!pace.due(t0));
        assert!(!pace.due(t0 + Duration::from_millis(19)));
        assert!(pace.due(t0 + p));
        assert_eq!(pace.next(), t0 + 2 * p);
        // A 1 s stall: one tick, then the next a full period later, not 49 at once.
        let late = t0 + Duration::from_secs(1);
        assert!(pace.due(late));
        assert!(!pace.due(late + Duration::from_millis(1)));
        assert_eq!(pace.next(), late + p);
    }

    #[test]
    fn ticks_over_a_second_match_the_rate() {
        let t0 = Instant::now();
        let mut pace = Pace::new(Duration::from_millis(20), t0);
        let ticks = (0..1000)
            .filter(|ms| pace.due(t0 + Duration::from_millis(*ms)))
            .count();
        assert_eq!(ticks, 50);
    }

    #[test]
    fn freshness_tells_new_same_and_stale() {
        let t0 = Instant::now();
        let mut f = Freshness::new(STALE_AFTER);
        assert_eq!(f.observe(0, t0), Reading::New);
        assert_eq!(f.observe(0, t0 + STALE_AFTER), Reading::Same);
        assert_eq!(
            f.observe(0, t0 + STALE_AFTER + Duration::from_millis(1)),
            Reading::Stale
        );
        assert_eq!(f.observe(5, t0 + Duration::from_secs(2)), Reading::New);
        assert_eq!(f.observe(5, t0 + Duration::from_secs(2)), Reading::Same);
        // Reopened later, the same seq: stale at the first look.
        assert_eq!(f.observe(5, t0 + Duration::from_secs(9)), Reading::Stale);
        // A restarted writer counts again from its own start.
        assert_eq!(f.observe(1, t0 + Duration::from_secs(9)), Reading::New);
    }
}
