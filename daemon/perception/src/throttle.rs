//! At most one log line per interval for a message that can repeat at the mocap rate.
//!
//! A source streaming in millimetres gets every frame rejected, 120 times a second; one line
//! a second with the number of repeats says the same without flooding the journal.
//! Pure: time is a parameter.

/// Lets one message through per interval and counts the ones it held back.
#[derive(Debug, Clone)]
pub struct LogThrottle {
    interval_ns: u64,
    last_ns: Option<u64>,
    suppressed: u64,
}

impl LogThrottle {
    /// One message per `interval_ns`.
    pub fn new(interval_ns: u64) -> Self {
        LogThrottle {
            interval_ns,
            last_ns: None,
            suppressed: 0,
        }
    }

    /// Whether a message occurring at `now_ns` should be logged; if so, how many were
    /// suppressed since the last one logged.
    pub fn allow(&mut self, now_ns: u64) -> Option<u64> {
        match self.last_ns {
            Some(t) if now_ns.saturating_sub(t) < self.interval_ns => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last_ns = Some(now_ns);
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
}
