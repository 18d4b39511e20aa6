//! A repeating complaint logged once, then at most once per interval with a count.
//!
//! A source that streams in the wrong unit gets every frame rejected, a peer that writes
//! garbage does so at its loop rate: one line per interval with the number of repeats says the
//! same without flooding the journal (nor slowing the loop with it). Pure: time is a parameter,
//! so the throttle is tested without a clock.

/// Lets the first occurrence through, then one per interval, and counts the ones it held back.
#[derive(Debug, Clone)]
pub struct LogThrottle {
    interval_ns: u64,
    last_logged_ns: Option<u64>,
    suppressed: u64,
}

impl LogThrottle {
    /// At most one line per `interval_ns`.
    pub fn new(interval_ns: u64) -> Self {
        LogThrottle {
            interval_ns,
            last_logged_ns: None,
            suppressed: 0,
        }
    }

    /// An occurrence at `now_ns`: `Some(n)` to log it now, `n` occurrences having been kept
    /// quiet since the last line; `None` to keep quiet (it is counted).
    pub fn allow(&mut self, now_ns: u64) -> Option<u64> {
        match self.last_logged_ns {
            Some(t) if now_ns.saturating_sub(t) < self.interval_ns => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last_logged_ns = Some(now_ns);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_per_interval_with_the_suppressed_count() {
        let mut t = LogThrottle::new(1_000);
        assert_eq!(t.allow(10), Some(0));
        assert_eq!(t.allow(11), None);
        assert_eq!(t.allow(1_009), None);
        assert_eq!(t.allow(1_010), Some(2));
        assert_eq!(t.allow(5_000), Some(0));
    }

    #[test]
    fn the_first_is_logged_then_one_per_interval_with_the_count() {
        let mut t = LogThrottle::new(1_000);
        assert_eq!(t.allow(0), Some(0));
        assert_eq!(t.allow(10), None);
        assert_eq!(t.allow(999), None);
        assert_eq!(t.allow(1_000), Some(2));
        assert_eq!(t.allow(1_500), None);
        assert_eq!(t.allow(5_000), Some(1));
    }
}
