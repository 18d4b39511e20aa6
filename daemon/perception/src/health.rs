//! The heartbeat of a perception or mocap process: when to send one, and what it says.
//!
//! Every process publishes a [`Heartbeat`] every [`qos::HEARTBEAT_PERIOD_NS`] so bilbo-control
//! can tell "alive and working" from "alive but starved" from "gone" (shm-types `heartbeat`).
//! For these processes the health is the freshness of their input: perception is
//! [`HealthStatus::Ready`] while marker frames arrive, [`HealthStatus::Degraded`] once none has
//! arrived for [`STALE_INPUT_NS`] (the mocap stopped, the bag left the capture volume, every
//! frame is rejected); a mocap source likewise for the frames it publishes. Before the first
//! input and within [`STALE_INPUT_NS`] of the start it is [`HealthStatus::Starting`]. On SIGTERM
//! the process sends a last [`HealthStatus::Stopping`].
//!
//! Pure: time is a parameter (CLOCK_MONOTONIC ns in the processes, any clock in tests).

use bilbo_shm_types::{HealthStatus, Heartbeat, ProcessKind, qos};

/// No input for longer than this (ns) makes a process degraded (1 s: about 120 missed mocap
/// frames, far beyond a flicker and well within an episode's settle time).
pub const STALE_INPUT_NS: u64 = 1_000_000_000;

/// The heartbeat schedule and health of one process.
#[derive(Debug, Clone)]
pub struct Health {
    process: ProcessKind,
    pid: u32,
    started_ns: u64,
    last_input_ns: Option<u64>,
    next_due_ns: u64,
    seq: u64,
}

impl Health {
    /// A process `process` with id `pid` that started at `now_ns`; its first heartbeat is due
    /// at once.
    pub fn new(process: ProcessKind, pid: u32, now_ns: u64) -> Self {
        Health {
            process,
            pid,
            started_ns: now_ns,
            last_input_ns: None,
            next_due_ns: now_ns,
            seq: 0,
        }
    }

    /// Records that input (an accepted frame, a published frame) arrived at `now_ns`.
    pub fn input(&mut self, now_ns: u64) {
        self.last_input_ns = Some(now_ns);
    }

    /// The status at `now_ns`.
    pub fn status(&self, now_ns: u64) -> HealthStatus {
        match self.last_input_ns {
            Some(t) if now_ns.saturating_sub(t) <= STALE_INPUT_NS => HealthStatus::Ready,
            Some(_) => HealthStatus::Degraded,
            None if now_ns.saturating_sub(self.started_ns) <= STALE_INPUT_NS => {
                HealthStatus::Starting
            }
            None => HealthStatus::Degraded,
        }
    }

    /// The heartbeat to send at `now_ns`, if one is due. Due times advance by whole periods
    /// from the start, so beats do not drift; after a stall the next beat is one period after
    /// this one (missed beats are not sent in a burst).
    pub fn poll(&mut self, now_ns: u64) -> Option<Heartbeat> {
        if now_ns < self.next_due_ns {
            return None;
        }
        self.next_due_ns += qos::HEARTBEAT_PERIOD_NS;
        if self.next_due_ns <= now_ns {
            self.next_due_ns = now_ns + qos::HEARTBEAT_PERIOD_NS;
        }
        Some(self.beat(self.status(now_ns), now_ns))
    }

    /// The last heartbeat, sent when the process shuts down in order.
    pub fn stopping(&mut self, now_ns: u64) -> Heartbeat {
        self.beat(HealthStatus::Stopping, now_ns)
    }

    /// Heartbeats built so far.
    pub fn sent(&self) -> u64 {
        self.seq
    }

    fn beat(&mut self, status: HealthStatus, now_ns: u64) -> Heartbeat {
        self.seq += 1;
        Heartbeat::new(self.process, status, self.pid, self.seq, now_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = qos::HEARTBEAT_PERIOD_NS;

    fn status_of(h: &Heartbeat) -> HealthStatus {
        HealthStatus::decode(h.status, bilbo_shm_types::Field::new("Heartbeat", "status")).unwrap()
    }

    #[test]
    fn starting_ready_degraded_follow_the_input() {
        let t0 = 5_000_000_000;
        let mut h = Health::new(ProcessKind::Perception, 42, t0);
        assert_eq!(h.status(t0), HealthStatus::Starting);
        assert_eq!(h.status(t0 + STALE_INPUT_NS), HealthStatus::Starting);
        assert_eq!(h.status(t0 + STALE_INPUT_NS + 1), HealthStatus::Degraded);
        h.input(t0 + 2 * STALE_INPUT_NS);
        assert_eq!(h.status(t0 + 2 * STALE_INPUT_NS), HealthStatus::Ready);
        assert_eq!(h.status(t0 + 3 * STALE_INPUT_NS), HealthStatus::Ready);
        assert_eq!(
            h.status(t0 + 3 * STALE_INPUT_NS + 1),
            HealthStatus::Degraded
        );
        h.input(t0 + 4 * STALE_INPUT_NS);
        assert_eq!(h.status(t0 + 4 * STALE_INPUT_NS + 1), HealthStatus::Ready);
    }

    #[test]
    fn one_valid_heartbeat_per_period_with_increasing_seq() {
        let t0 = 1_000;
        let mut h = Health::new(ProcessKind::Mocap, 7, t0);
        let first = h.poll(t0).unwrap();
        first.validate().unwrap();
        assert_eq!((first.seq, first.pid, first.t_ns), (1, 7, t0));
        assert_eq!(first.process, ProcessKind::Mocap.code());
        assert_eq!(status_of(&first), HealthStatus::Starting);
        assert!(h.poll(t0 + 1).is_none());
        assert!(h.poll(t0 + P - 1).is_none());
        h.input(t0 + P - 1);
        let second = h.poll(t0 + P + 3).unwrap();
        assert_eq!((second.seq, status_of(&second)), (2, HealthStatus::Ready));
        // Due times stay on the grid t0 + k·P: the next is at t0 + 2P, not t0 + 2P + 3.
        assert!(h.poll(t0 + 2 * P - 1).is_none());
        assert_eq!(h.poll(t0 + 2 * P).unwrap().seq, 3);
        // A stall of 10 periods yields one beat, then the next a period later.
        assert_eq!(h.poll(t0 + 12 * P + 5).unwrap().seq, 4);
        assert!(h.poll(t0 + 13 * P).is_none());
        assert_eq!(h.poll(t0 + 13 * P + 5).unwrap().seq, 5);
        let last = h.stopping(t0 + 14 * P);
        last.validate().unwrap();
        assert_eq!((last.seq, status_of(&last)), (6, HealthStatus::Stopping));
        assert_eq!(h.sent(), 6);
    }
}
