//! When a live NatNet source connects, keeps its connection alive and gives up on it: the
//! connection's timing policy, pure (the time is a parameter), so that it is tested on a
//! simulated clock and the process binary only carries out what it is told.
//!
//! The rules, each a reaction of the NatNet server (Motive) the policy has to live with:
//!
//! - **Retry, do not exit.** Motive is often started after the stack, or restarted while it
//!   runs. A failed connection attempt is retried after [`SessionTiming::retry_ns`]; the
//!   process keeps running (and its heartbeat says it is degraded).
//! - **Keep a unicast subscription alive.** A unicast server streams only to clients that
//!   send a keep-alive now and then (the NatNet SDK's sample client sends one every 250 ms);
//!   the first is sent at once after the handshake. Multicast needs none.
//! - **Silence means the server is gone.** No datagram from the server for
//!   [`SessionTiming::reconnect_after_ns`] (Motive stopped streaming or restarted, and a
//!   restarted Motive forgets its unicast clients) → disconnect and connect again at once.
//! - **A socket error ends the connection**, not the process: reconnect at once.

/// The policy's periods (ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SessionTiming {
    /// Pause after a failed connection attempt.
    pub retry_ns: u64,
    /// Unicast keep-alive period.
    pub keepalive_ns: u64,
    /// No datagram from the server for this long → reconnect.
    pub reconnect_after_ns: u64,
}

impl Default for SessionTiming {
    /// 1 s retry, 250 ms keep-alive (the NatNet SDK sample client's), 2 s of silence.
    fn default() -> Self {
        SessionTiming {
            retry_ns: 1_000_000_000,
            keepalive_ns: 250_000_000,
            reconnect_after_ns: 2_000_000_000,
        }
    }
}

/// What the source does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionAction {
    /// Not connected and the retry pause runs: wait (until `until_ns` at most).
    Wait {
        /// When the next attempt is due.
        until_ns: u64,
    },
    /// Attempt a connection (NAT_CONNECT → SERVERINFO, then the announced data link); answer
    /// with [`NatNetSession::connected`] or [`NatNetSession::connect_failed`].
    Connect,
    /// Send a keep-alive on the unicast command socket; answer with
    /// [`NatNetSession::keepalive_sent`] or [`NatNetSession::link_failed`].
    SendKeepalive,
    /// The server has been silent too long: disconnect (NAT_DISCONNECT on unicast). The
    /// session is already disconnected; the next action is [`SessionAction::Connect`].
    GiveUpSilent,
    /// Receive (one datagram, with a short timeout); answer with
    /// [`NatNetSession::heard_from_server`] for a datagram from the server, or
    /// [`NatNetSession::link_failed`] on a socket error.
    Receive,
}

/// How the connection has gone, for the summary a source logs when it ends.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SessionCounts {
    /// Connections made.
    pub connects: u64,
    /// Connection attempts that failed.
    pub connect_failures: u64,
    /// Connections given up because the server fell silent.
    pub silent_disconnects: u64,
    /// Connections ended by a socket error.
    pub link_failures: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Disconnected {
        next_attempt_ns: u64,
    },
    Connected {
        unicast: bool,
        last_keepalive_ns: Option<u64>,
        last_from_server_ns: u64,
    },
}

/// One live source's connection to its NatNet server.
#[derive(Debug, Clone)]
pub struct NatNetSession {
    timing: SessionTiming,
    state: State,
    counts: SessionCounts,
}

impl NatNetSession {
    /// Not connected; the first attempt is due at once.
    pub fn new(timing: SessionTiming) -> NatNetSession {
        NatNetSession {
            timing,
            state: State::Disconnected { next_attempt_ns: 0 },
            counts: SessionCounts::default(),
        }
    }

    /// Whether a connection stands.
    pub fn is_connected(&self) -> bool {
        matches!(self.state, State::Connected { .. })
    }

    /// The counts so far.
    pub fn counts(&self) -> &SessionCounts {
        &self.counts
    }

    /// What to do at `now_ns`.
    pub fn next(&mut self, now_ns: u64) -> SessionAction {
        match self.state {
            State::Disconnected { next_attempt_ns } if now_ns < next_attempt_ns => {
                SessionAction::Wait {
                    until_ns: next_attempt_ns,
                }
            }
            State::Disconnected { .. } => SessionAction::Connect,
            State::Connected {
                last_from_server_ns,
                ..
            } if now_ns.saturating_sub(last_from_server_ns) > self.timing.reconnect_after_ns => {
                self.counts.silent_disconnects += 1;
                self.state = State::Disconnected {
                    next_attempt_ns: now_ns,
                };
                SessionAction::GiveUpSilent
            }
            State::Connected {
                unicast: true,
                last_keepalive_ns,
                ..
            } if last_keepalive_ns
                .is_none_or(|t| now_ns.saturating_sub(t) >= self.timing.keepalive_ns) =>
            {
                SessionAction::SendKeepalive
            }
            State::Connected { .. } => SessionAction::Receive,
        }
    }

    /// The handshake succeeded at `now_ns`; `unicast` when the frames come back on the command
    /// socket (and so need keep-alives).
    pub fn connected(&mut self, now_ns: u64, unicast: bool) {
        self.counts.connects += 1;
        self.state = State::Connected {
            unicast,
            last_keepalive_ns: None,
            last_from_server_ns: now_ns,
        };
    }

    /// The attempt failed at `now_ns`: the next one after the retry pause.
    pub fn connect_failed(&mut self, now_ns: u64) {
        self.counts.connect_failures += 1;
        self.state = State::Disconnected {
            next_attempt_ns: now_ns.saturating_add(self.timing.retry_ns),
        };
    }

    /// A keep-alive went out at `now_ns`.
    pub fn keepalive_sent(&mut self, now_ns: u64) {
        if let State::Connected {
            last_keepalive_ns, ..
        } = &mut self.state
        {
            *last_keepalive_ns = Some(now_ns);
        }
    }

    /// A datagram from the server arrived at `now_ns` (whether or not it was a usable frame:
    /// the server is alive either way).
    pub fn heard_from_server(&mut self, now_ns: u64) {
        if let State::Connected {
            last_from_server_ns,
            ..
        } = &mut self.state
        {
            *last_from_server_ns = now_ns;
        }
    }

    /// A socket error at `now_ns` ended the connection: connect again at once.
    pub fn link_failed(&mut self, now_ns: u64) {
        if self.is_connected() {
            self.counts.link_failures += 1;
        }
        self.state = State::Disconnected {
            next_attempt_ns: now_ns,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn session() -> NatNetSession {
        NatNetSession::new(SessionTiming::default())
    }

    #[test]
    fn the_first_attempt_is_at_once_and_a_failure_waits_a_second() {
        let mut s = session();
        assert_eq!(s.next(5 * MS), SessionAction::Connect);
        s.connect_failed(5 * MS);
        assert_eq!(
            s.next(6 * MS),
            SessionAction::Wait {
                until_ns: 1005 * MS
            }
        );
        assert_eq!(
            s.next(1004 * MS),
            SessionAction::Wait {
                until_ns: 1005 * MS
            }
        );
        assert_eq!(s.next(1005 * MS), SessionAction::Connect);
        assert_eq!(s.counts().connect_failures, 1);
        assert!(!s.is_connected());
    }

    #[test]
    fn unicast_sends_a_keepalive_at_once_and_every_250_ms() {
        let mut s = session();
        s.connected(0, true);
        let mut sent = Vec::new();
        for t in (0..=1000 * MS).step_by(MS as usize) {
            // The server streams: a datagram every millisecond.
            s.heard_from_server(t);
            if s.next(t) == SessionAction::SendKeepalive {
                s.keepalive_sent(t);
                sent.push(t / MS);
                assert_eq!(
                    s.next(t),
                    SessionAction::Receive,
                    "one keep-alive per period"
                );
            }
        }
        assert_eq!(sent, [0, 250, 500, 750, 1000]);
    }

    #[test]
    fn multicast_never_sends_a_keepalive() {
        let mut s = session();
        s.connected(0, false);
        for t in (0..=3000 * MS).step_by(MS as usize) {
            s.heard_from_server(t);
            assert_eq!(s.next(t), SessionAction::Receive);
        }
    }

    #[test]
    fn two_seconds_of_silence_reconnects_and_a_datagram_in_time_does_not() {
        let mut s = session();
        s.connected(0, false);
        assert_eq!(
            s.next(2000 * MS),
            SessionAction::Receive,
            "exactly 2 s is not yet silence"
        );
        s.heard_from_server(1999 * MS);
        assert_eq!(s.next(3999 * MS), SessionAction::Receive);
        assert_eq!(s.next(3999 * MS + 1), SessionAction::GiveUpSilent);
        assert!(!s.is_connected());
        assert_eq!(
            s.next(3999 * MS + 1),
            SessionAction::Connect,
            "at once, no retry pause"
        );
        assert_eq!(s.counts().silent_disconnects, 1);
    }

    #[test]
    fn a_socket_error_reconnects_at_once_and_is_counted_once() {
        let mut s = session();
        s.connected(0, true);
        s.keepalive_sent(0);
        s.link_failed(10 * MS);
        assert_eq!(s.next(10 * MS), SessionAction::Connect);
        // A second report of the same failure (e.g. the receive after the keep-alive) is not
        // another connection lost.
        s.link_failed(10 * MS);
        assert_eq!(s.counts().link_failures, 1);
        s.connected(11 * MS, true);
        assert_eq!(
            s.next(11 * MS),
            SessionAction::SendKeepalive,
            "a new subscription"
        );
        assert_eq!(s.counts().connects, 2);
    }

    #[test]
    fn answers_while_disconnected_change_nothing() {
        let mut s = session();
        s.connect_failed(0);
        s.heard_from_server(10 * MS);
        s.keepalive_sent(10 * MS);
        assert_eq!(
            s.next(10 * MS),
            SessionAction::Wait {
                until_ns: 1000 * MS
            }
        );
    }
}
