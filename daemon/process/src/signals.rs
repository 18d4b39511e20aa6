//! SIGTERM and SIGINT as a flag the loops poll.
//!
//! The 1 kHz loops cannot block on a signal; signal-hook's `flag::register` sets an atomic from
//! the handler (async-signal-safe) and every loop reads it once per iteration.

use std::sync::Arc;
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};

use bilbo_control_core::TerminationSignal;

/// A termination signal's handler could not be registered.
#[derive(Debug, thiserror::Error)]
#[error("cannot register the handler of signal {signal}: {source}")]
pub struct SignalError {
    /// The signal number.
    pub signal: i32,
    /// The OS's error.
    #[source]
    pub source: std::io::Error,
}

/// Which termination signal arrived (0: none yet).
#[derive(Debug, Clone)]
pub struct Termination {
    signal: Arc<AtomicUsize>,
    raw: Arc<AtomicI32>,
}

impl Termination {
    /// Registers SIGTERM and SIGINT.
    pub fn register() -> Result<Termination, SignalError> {
        let signal = Arc::new(AtomicUsize::new(0));
        for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize).map_err(
                |source| SignalError {
                    signal: sig,
                    source,
                },
            )?;
        }
        Ok(Termination {
            signal,
            raw: Arc::new(AtomicI32::new(0)),
        })
    }

    /// A flag that is never set by a signal (for tests and tools), only by [`Self::request`].
    pub fn manual() -> Termination {
        Termination {
            signal: Arc::new(AtomicUsize::new(0)),
            raw: Arc::new(AtomicI32::new(0)),
        }
    }

    /// Asks for termination from inside the process (as if SIGTERM had arrived).
    pub fn request(&self) {
        self.raw
            .store(signal_hook::consts::SIGTERM, Ordering::Relaxed);
    }

    /// The signal that asked for termination, if any.
    pub fn requested(&self) -> Option<TerminationSignal> {
        let s = self.signal.load(Ordering::Relaxed) as i32;
        let s = if s == 0 {
            self.raw.load(Ordering::Relaxed)
        } else {
            s
        };
        match s {
            0 => None,
            signal_hook::consts::SIGINT => Some(TerminationSignal::Sigint),
            _ => Some(TerminationSignal::Sigterm),
        }
    }
}
