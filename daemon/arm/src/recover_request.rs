//! The daemon's recovery requests (`bilbo_shm_types::ArmRequest`, a counter next to the
//! setpoint): which read of it is a new request.
//!
//! The value seen when the arm process connects to a setpoint blackboard is the baseline, not
//! a request: it was made for an earlier connection (perhaps to an earlier daemon), and a
//! recovery nobody asked for now must not happen. After that, each increase is one request,
//! however many reads it spans. A count that goes down is a new daemon's (it numbers from
//! zero): a new baseline.
//!
//! Pure: the caller reads the blackboard and passes the count.

/// Which reads are new requests (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecoverRequests {
    seen: Option<u64>,
    taken: u64,
}

impl RecoverRequests {
    /// No blackboard read yet.
    pub fn new() -> RecoverRequests {
        RecoverRequests::default()
    }

    /// The setpoint blackboard was (re)opened: the next read is the baseline.
    pub fn connected(&mut self) {
        self.seen = None;
    }

    /// The count `recover` as read now: whether it is a new request.
    pub fn read(&mut self, recover: u64) -> bool {
        let new = self.seen.is_some_and(|seen| recover > seen);
        self.seen = Some(recover);
        self.taken += u64::from(new);
        new
    }

    /// Requests taken so far.
    pub fn taken(&self) -> u64 {
        self.taken
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_count_at_connect_time_is_no_request_each_increase_is_one() {
        let mut r = RecoverRequests::new();
        r.connected();
        assert!(!r.read(4), "the baseline");
        assert!(!r.read(4));
        assert!(r.read(5));
        assert!(!r.read(5), "taken once");
        // Two requests between reads are one recovery: the arm recovers once either way.
        assert!(r.read(7));
        assert_eq!(r.taken(), 2);
    }

    #[test]
    fn a_new_daemon_numbering_from_zero_sets_a_new_baseline() {
        let mut r = RecoverRequests::new();
        r.connected();
        r.read(9);
        assert!(!r.read(0), "a new daemon's count");
        assert!(r.read(1), "its first request");
        r.connected();
        assert!(!r.read(1), "reconnected: the baseline again");
    }
}
