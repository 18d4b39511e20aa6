//! A repeating complaint logged once, then at most once per interval with a count.
//!
//! A peer that writes garbage at 1 kHz must not flood the log (nor slow the loop with it):
//! the first occurrence is logged at once, later ones are counted and summarised when the
//! interval has passed.

/// Whether to log an occurrence now, and how many were kept quiet before it.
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
