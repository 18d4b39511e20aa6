//! systemd's notify protocol (`Type=notify`, `docs/realtime.md`): `READY=1` once the loops run,
//! `WATCHDOG=1` while they are alive, `STATUS=` lines, `STOPPING=1`. Every call is a no-op
//! when `NOTIFY_SOCKET` is unset, so the same binary runs outside systemd. Each call formats a
//! string and opens a socket: never from a real-time thread.

use std::time::Duration;

use sd_notify::NotifyState;

/// Tells systemd the service is ready.
pub fn ready(status: &str) {
    report(&[NotifyState::Ready, NotifyState::Status(status)]);
}

/// A one-line status for `systemctl status`.
pub fn status(status: &str) {
    report(&[NotifyState::Status(status)]);
}

/// The watchdog ping.
pub fn watchdog() {
    report(&[NotifyState::Watchdog]);
}

/// The service is stopping.
pub fn stopping(status: &str) {
    report(&[NotifyState::Stopping, NotifyState::Status(status)]);
}

/// How often to ping the watchdog: half of `WatchdogSec=` (sd_watchdog_enabled(3)), if enabled.
pub fn watchdog_interval() -> Option<Duration> {
    sd_notify::watchdog_enabled().map(|d| d / 2)
}

fn report(states: &[NotifyState<'_>]) {
    if let Err(e) = sd_notify::notify(states) {
        tracing::warn!("systemd notify failed: {e}");
    }
}
