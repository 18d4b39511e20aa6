//! `bilbo-live`'s command line: the stack flags every bilbo process takes, plus where to serve
//! and how often to show the arm states.

use std::net::{IpAddr, SocketAddr};
use std::time::Duration;

use bilbo_process::StackArgs;
use clap::Parser;

/// The default address: loopback only (the server has no authentication).
pub const DEFAULT_BIND: &str = "127.0.0.1:8765";
/// The default rate of arm states and marker clouds (Hz).
pub const DEFAULT_RATE_HZ: f64 = 50.0;
/// The arms tick at 1 kHz; more would only repeat states.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// A Foxglove WebSocket live view of a running bilbo stack (read-only).
#[derive(Debug, Clone, Parser)]
#[command(name = "bilbo-live", version, about)]
pub struct LiveArgs {
    /// The stack: --domain, --prefix, --config (for the episode's targets), --set.
    #[command(flatten)]
    pub stack: StackArgs,
    /// Address the WebSocket server listens on (port 0: any free port, printed at start).
    #[arg(long, default_value = DEFAULT_BIND, value_name = "ADDR:PORT")]
    pub bind: SocketAddr,
    /// Arm states and marker clouds per second (the arms tick at 1 kHz); metrics and events
    /// are never dropped.
    #[arg(long, default_value_t = DEFAULT_RATE_HZ, value_name = "HZ")]
    pub rate: f64,
}

/// Why a `--rate` cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--rate {0}: expected a number of Hz in (0, {MAX_RATE_HZ}]")]
pub struct RateError(pub f64);

/// The period of `rate_hz`, checked.
pub fn period(rate_hz: f64) -> Result<Duration, RateError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= MAX_RATE_HZ) {
        return Err(RateError(rate_hz));
    }
    Ok(Duration::from_secs_f64(1.0 / rate_hz))
}

/// The host part of `addr` as the Foxglove server wants it (`host:port` is formed by
/// appending, so an IPv6 address needs its brackets).
pub fn host(addr: &SocketAddr) -> String {
    match addr.ip() {
        IpAddr::V4(ip) => ip.to_string(),
        IpAddr::V6(ip) => format!("[{ip}]"),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn defaults_are_loopback_and_50_hz() {
        let a = LiveArgs::try_parse_from(["bilbo-live"]).unwrap();
        assert_eq!(a.bind, DEFAULT_BIND.parse::<SocketAddr>().unwrap());
        assert_eq!(a.rate, 50.0);
        assert_eq!(a.stack.prefix, "bilbo");
        assert_eq!(a.stack.domain, None);
        assert_eq!(period(a.rate).unwrap(), Duration::from_millis(20));
    }

    #[test]
    fn the_stack_flags_are_the_processes_own() {
        let a = LiveArgs::try_parse_from([
            "bilbo-live",
            "--domain",
            "bilbo_demo42_",
            "--prefix",
            "cell2",
            "--bind",
            "127.0.0.1:0",
            "--rate",
            "10",
            "--set",
            "episode.open_area_ratio=0.5",
        ])
        .unwrap();
        assert_eq!(a.stack.domain.as_deref(), Some("bilbo_demo42_"));
        assert_eq!(a.stack.prefix, "cell2");
        assert_eq!(a.bind.port(), 0);
        assert_eq!(a.stack.overrides, ["episode.open_area_ratio=0.5"]);
        assert_eq!(period(a.rate).unwrap(), Duration::from_millis(100));
    }

    #[test]
    fn bad_values_are_refused_with_the_flag() {
        assert!(LiveArgs::try_parse_from(["bilbo-live", "--bind", "localhost"]).is_err());
        assert!(LiveArgs::try_parse_from(["bilbo-live", "--rate", "fast"]).is_err());
        for bad in [0.0, -5.0, 1000.5, f64::NAN, f64::INFINITY] {
            let e = period(bad).unwrap_err();
            assert!(e.to_string().starts_with("--rate"), "{e}");
        }
        assert_eq!(period(MAX_RATE_HZ).unwrap(), Duration::from_millis(1));
    }

    #[test]
    fn ipv6_hosts_keep_their_brackets() {
        assert_eq!(host(&"127.0.0.1:8765".parse().unwrap()), "127.0.0.1");
        assert_eq!(host(&"[::1]:8765".parse().unwrap()), "[::1]");
    }
}
