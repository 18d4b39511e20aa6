//! The termination flag survives the signals that follow SIGTERM.
//!
//! systemd stops a unit with SIGTERM followed at once by SIGCONT. iceoryx2's own signal
//! handling keeps only the last signal caught, so a SIGCONT right after a SIGTERM erases the
//! request and a loop polling `Node::wait` never ends; the bilbo processes poll
//! [`Termination`] instead, which only SIGTERM and SIGINT set and nothing clears.
//!
//! One test binary of its own: it raises signals in its own process.
#![allow(clippy::unwrap_used, unsafe_code)]

use bilbo_control_core::TerminationSignal;
use bilbo_process::Termination;

fn raise(signal: i32) {
    // SAFETY: raise(3) is FFI only; with the handlers below registered, SIGTERM and SIGINT set
    // a flag instead of ending the process, and SIGCONT, SIGWINCH, SIGUSR1 are caught or
    // ignored.
    unsafe {
        libc::raise(signal);
    }
}

#[test]
fn sigterm_then_sigcont_and_other_signals_is_still_a_termination_request() {
    let stop = Termination::register().unwrap();
    // Caught by a flag of its own, so that raising it does not end the test process.
    let usr1 = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    signal_hook::flag::register(libc::SIGUSR1, usr1.clone()).unwrap();
    assert_eq!(stop.requested(), None, "no signal yet");
    raise(libc::SIGCONT);
    raise(libc::SIGWINCH);
    assert_eq!(
        stop.requested(),
        None,
        "SIGCONT and SIGWINCH are not termination requests"
    );
    raise(libc::SIGTERM);
    raise(libc::SIGCONT);
    raise(libc::SIGUSR1);
    assert_eq!(stop.requested(), Some(TerminationSignal::Sigterm));
    // Asking again does not clear it.
    assert_eq!(stop.requested(), Some(TerminationSignal::Sigterm));
}
