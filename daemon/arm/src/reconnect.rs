//! When to try reaching a lost robot again: the reconnect policy of the franka backend.
//!
//! A robot connection is lost when the control box goes away under the arm process (the
//! controller restarted, a simulator killed, the cable pulled). The arm process then keeps
//! running, publishes no state (so the daemon's supervisor sees the arm's state go stale and
//! stops both arms, as for a killed arm process), and tries to connect again. This module says
//! *when*:
//!
//! - **Backoff.** The first attempt comes [`ReconnectPolicy::first_delay_ns`] after the loss, each
//!   failed one doubles the wait, up to [`ReconnectPolicy::max_delay_ns`]. A controller that is
//!   rebooting takes tens of seconds; trying every few milliseconds would only load the robot's
//!   network and our log, and a wait that grows without bound would leave an operator waiting
//!   long after the robot is back. The cap bounds that wait.
//! - **A connection that does not hold** (connects, then is lost again within
//!   [`ReconnectPolicy::stable_ns`]) does not reset the backoff: a robot that accepts a
//!   connection and drops it at once is treated like one that refuses it, so the arm process does
//!   not hammer it at the shortest delay.
//!
//! Pure: the time is a parameter (CLOCK_MONOTONIC ns in the process, a simulated clock in the
//! tests).

/// The reconnect policy's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReconnectPolicy {
    /// Wait between the loss and the first attempt (ns).
    pub first_delay_ns: u64,
    /// The longest wait between two attempts (ns).
    pub max_delay_ns: u64,
    /// How long a connection must have held for a later loss to start the backoff afresh (ns).
    pub stable_ns: u64,
}

impl Default for ReconnectPolicy {
    /// 100 ms, doubling up to 2 s; a connection counts as stable after 5 s. The cap is the
    /// franka backend's connect timeout (2 s), so a robot that is back is reached within about
    /// two attempt periods, and an absent one is tried at most once every 2 s plus the
    /// attempt's own timeout.
    fn default() -> Self {
        ReconnectPolicy {
            first_delay_ns: 100_000_000,
            max_delay_ns: 2_000_000_000,
            stable_ns: 5_000_000_000,
        }
    }
}

/// A policy that cannot work.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ReconnectPolicyError {
    /// A zero first delay would retry in a busy loop.
    #[error("reconnect policy: the first delay must be longer than zero")]
    ZeroFirstDelay,
    /// The cap below the first delay.
    #[error(
        "reconnect policy: the longest delay ({max_ns} ns) is shorter than the first ({first_ns} ns)"
    )]
    CapBelowFirst {
        /// The first delay.
        first_ns: u64,
        /// The cap.
        max_ns: u64,
    },
}

impl ReconnectPolicy {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), ReconnectPolicyError> {
        if self.first_delay_ns == 0 {
            return Err(ReconnectPolicyError::ZeroFirstDelay);
        }
        if self.max_delay_ns < self.first_delay_ns {
            return Err(ReconnectPolicyError::CapBelowFirst {
                first_ns: self.first_delay_ns,
                max_ns: self.max_delay_ns,
            });
        }
        Ok(())
    }

    /// The wait before attempt `attempt` (0: the first after a loss): the first delay doubled
    /// `attempt` times, capped.
    pub fn delay_ns(&self, attempt: u32) -> u64 {
        let doubled = self
            .first_delay_ns
            .checked_shl(attempt.min(63))
            .filter(|d| d >> attempt.min(63) == self.first_delay_ns)
            .unwrap_or(u64::MAX);
        doubled.min(self.max_delay_ns)
    }
}

/// Where the connection is, and when to try next (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reconnect {
    policy: ReconnectPolicy,
    /// Failed attempts (and unstable connections) since the backoff last started afresh.
    failures: u32,
    /// When the current connection was made (`None`: not connected).
    connected_at_ns: Option<u64>,
    /// When to try next, while not connected.
    next_attempt_ns: u64,
    /// Connections lost so far.
    losses: u64,
}

impl Reconnect {
    /// Connected at `now_ns` (the arm process starts only once it has reached its robot).
    pub fn connected_at(
        policy: ReconnectPolicy,
        now_ns: u64,
    ) -> Result<Reconnect, ReconnectPolicyError> {
        policy.validate()?;
        Ok(Reconnect {
            policy,
            failures: 0,
            connected_at_ns: Some(now_ns),
            next_attempt_ns: 0,
            losses: 0,
        })
    }

    /// The connection was lost at `now_ns`: the first attempt is scheduled. A connection that
    /// held less than [`ReconnectPolicy::stable_ns`] counts as one more failure.
    pub fn lost(&mut self, now_ns: u64) {
        let held = self
            .connected_at_ns
            .map_or(0, |at| now_ns.saturating_sub(at));
        self.failures = if held >= self.policy.stable_ns {
            0
        } else {
            self.failures.saturating_add(1)
        };
        self.connected_at_ns = None;
        self.losses += 1;
        self.next_attempt_ns = now_ns.saturating_add(self.policy.delay_ns(self.failures));
    }

    /// An attempt at `now_ns` failed: the next one waits longer.
    pub fn failed(&mut self, now_ns: u64) {
        self.failures = self.failures.saturating_add(1);
        self.next_attempt_ns = now_ns.saturating_add(self.policy.delay_ns(self.failures));
    }

    /// An attempt at `now_ns` succeeded.
    pub fn reconnected(&mut self, now_ns: u64) {
        self.connected_at_ns = Some(now_ns);
    }

    /// Whether an attempt is due at `now_ns` (never while connected).
    pub fn due(&self, now_ns: u64) -> bool {
        self.connected_at_ns.is_none() && now_ns >= self.next_attempt_ns
    }

    /// How long from `now_ns` until the next attempt is due (0: now; `None`: connected).
    pub fn wait_ns(&self, now_ns: u64) -> Option<u64> {
        self.connected_at_ns
            .is_none()
            .then(|| self.next_attempt_ns.saturating_sub(now_ns))
    }

    /// Failed attempts since the backoff last started afresh.
    pub fn failures(&self) -> u32 {
        self.failures
    }

    /// Connections lost so far.
    pub fn losses(&self) -> u64 {
        self.losses
    }

    /// Whether the robot is connected.
    pub fn is_connected(&self) -> bool {
        self.connected_at_ns.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const S: u64 = 1_000 * MS;

    /// The attempt times from a loss at `lost` when every attempt fails, until `until`.
    fn attempts(r: &mut Reconnect, lost: u64, until: u64) -> Vec<u64> {
        r.lost(lost);
        let mut out = Vec::new();
        // A simulated clock, 1 ms a step.
        let mut now = lost;
        while now <= until {
            if r.due(now) {
                out.push(now - lost);
                r.failed(now);
            }
            now += MS;
        }
        out
    }

    #[test]
    fn attempts_back_off_from_100_ms_doubling_to_a_2_s_cap() {
        let mut r = Reconnect::connected_at(ReconnectPolicy::default(), 0).unwrap();
        let t = attempts(&mut r, 10 * S, 20 * S);
        // 100, +200, +400, +800, +1600, then every 2 s.
        assert_eq!(
            t,
            vec![
                100 * MS,
                300 * MS,
                700 * MS,
                1500 * MS,
                3100 * MS,
                5100 * MS,
                7100 * MS,
                9100 * MS
            ]
        );
    }

    #[test]
    fn no_attempt_while_connected_and_the_first_only_after_the_first_delay() {
        let mut r = Reconnect::connected_at(ReconnectPolicy::default(), 0).unwrap();
        assert!(!r.due(100 * S));
        assert_eq!(r.wait_ns(100 * S), None);
        r.lost(100 * S);
        assert!(!r.due(100 * S + 99 * MS));
        assert_eq!(r.wait_ns(100 * S + 40 * MS), Some(60 * MS));
        assert!(r.due(100 * S + 100 * MS));
        r.reconnected(100 * S + 100 * MS);
        assert!(r.is_connected());
        assert!(!r.due(200 * S));
        assert_eq!(r.losses(), 1);
    }

    #[test]
    fn a_stable_connection_starts_the_backoff_afresh_an_unstable_one_does_not() {
        let p = ReconnectPolicy::default();
        let mut r = Reconnect::connected_at(p, 0).unwrap();
        // Lost, four failures, then back.
        let t = attempts(&mut r, 10 * S, 12 * S);
        assert_eq!(t.len(), 4);
        r.reconnected(12 * S);
        // It held 1 s only: lost again, the wait goes on growing (3.2 s, capped at 2 s).
        r.lost(13 * S);
        assert_eq!(r.wait_ns(13 * S), Some(2_000 * MS));
        r.reconnected(15 * S);
        // This one held 10 s: the next loss is tried after 100 ms again.
        r.lost(25 * S);
        assert_eq!(r.wait_ns(25 * S), Some(100 * MS));
        assert_eq!(r.failures(), 0);
    }

    #[test]
    fn a_robot_that_drops_every_connection_at_once_is_not_hammered() {
        let mut r = Reconnect::connected_at(ReconnectPolicy::default(), 0).unwrap();
        let mut now = 60 * S;
        let mut waits = Vec::new();
        for _ in 0..8 {
            r.lost(now);
            let w = r.wait_ns(now).unwrap();
            waits.push(w / MS);
            now += w;
            r.reconnected(now);
            now += 10 * MS;
        }
        // The first loss of a stable connection: 100 ms; then each unstable one waits longer.
        assert_eq!(waits, vec![100, 200, 400, 800, 1600, 2000, 2000, 2000]);
    }

    #[test]
    fn policies_that_cannot_work_are_refused_and_delays_never_overflow() {
        let zero = ReconnectPolicy {
            first_delay_ns: 0,
            ..ReconnectPolicy::default()
        };
        assert_eq!(
            Reconnect::connected_at(zero, 0).unwrap_err(),
            ReconnectPolicyError::ZeroFirstDelay
        );
        let inverted = ReconnectPolicy {
            first_delay_ns: 3 * S,
            max_delay_ns: S,
            stable_ns: S,
        };
        assert!(matches!(
            inverted.validate(),
            Err(ReconnectPolicyError::CapBelowFirst { .. })
        ));
        let huge = ReconnectPolicy {
            first_delay_ns: u64::MAX / 3,
            max_delay_ns: u64::MAX,
            stable_ns: S,
        };
        assert_eq!(huge.delay_ns(0), u64::MAX / 3);
        assert_eq!(huge.delay_ns(5), u64::MAX);
        assert_eq!(huge.delay_ns(u32::MAX), u64::MAX);
        let mut r = Reconnect::connected_at(huge, 0).unwrap();
        r.lost(u64::MAX - 1);
        assert_eq!(r.wait_ns(u64::MAX - 1), Some(1));
    }
}
