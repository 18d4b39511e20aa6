//! The real-time side of a 1 kHz thread (`docs/realtime.md`): CLOCK_MONOTONIC, absolute-deadline
//! sleeps, SCHED_FIFO, `mlockall`, CPU affinity, stack prefaulting and `/dev/cpu_dma_latency`.
//!
//! Each request is tried and its outcome reported ([`RtReport`]): a lab PC without the
//! capabilities (CAP_SYS_NICE, CAP_IPC_LOCK or the matching rlimits) still runs, with a clear
//! warning, and `bilboctl status` shows whether the loop is real-time.
//!
//! These are four libc calls, wrapped here with their safety arguments. (`nix` covers
//! `clock_nanosleep`, `mlockall` and affinity but not `sched_setscheduler`; one small module of
//! libc calls is simpler than two crates.)
#![allow(unsafe_code)]

use std::fs::File;
use std::io::Write;

use bilbo_control_core::Clock;

/// The current CLOCK_MONOTONIC time (ns).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux, so
    // the call cannot fail (and if it did, `ts` stays zero, which is still a valid value).
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    (ts.tv_sec as u64) * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until `deadline_ns` on CLOCK_MONOTONIC (TIMER_ABSTIME, so a preemption between
/// computing the deadline and sleeping cannot shift the wake-up); returns at once if it passed.
/// Retries on EINTR. No allocation.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; with TIMER_ABSTIME the remainder pointer is unused
        // and may be null (clock_nanosleep(2)).
        let r = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if r != libc::EINTR {
            return;
        }
    }
}

/// The real clock of the control loops.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        monotonic_ns()
    }

    fn sleep_until_ns(&self, deadline_ns: u64) {
        sleep_until_ns(deadline_ns);
    }
}

/// What a real-time thread asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtSettings {
    /// SCHED_FIFO priority (1–99); `None`: stay SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// Pin the thread to this CPU.
    pub cpu: Option<usize>,
    /// Stack to touch before the loop (KiB), so the loop takes no page fault on it.
    pub prefault_stack_kib: usize,
}

/// What was granted. `warnings` says, for each refusal, what and why.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RtReport {
    /// SCHED_FIFO is in effect.
    pub fifo: bool,
    /// The affinity was set.
    pub pinned: bool,
    /// One line per refusal.
    pub warnings: Vec<String>,
}

fn os_error() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Locks all current and future pages of the process in memory (`mlockall(MCL_CURRENT |
/// MCL_FUTURE)`); Err says why not (needs CAP_IPC_LOCK or RLIMIT_MEMLOCK; under systemd
/// `LimitMEMLOCK=infinity`, since iceoryx2 maps shared memory after start).
pub fn lock_memory() -> Result<(), RtError> {
    // SAFETY: mlockall takes flags only and has no memory-safety preconditions.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Ok(())
    } else {
        Err(RtError::MemoryLock(std::io::Error::last_os_error()))
    }
}

/// A real-time setting the OS refused.
#[derive(Debug, thiserror::Error)]
pub enum RtError {
    /// `mlockall` was refused.
    #[error(
        "mlockall refused ({0}): pages may be swapped out or faulted in during the loop; grant \
         CAP_IPC_LOCK or LimitMEMLOCK=infinity"
    )]
    MemoryLock(#[source] std::io::Error),
    /// `/dev/cpu_dma_latency` could not be opened or written.
    #[error("/dev/cpu_dma_latency: {0} (deep CPU idle states stay allowed)")]
    DmaLatency(#[source] std::io::Error),
}

/// Applies `settings` to the calling thread.
pub fn apply_to_current_thread(settings: &RtSettings) -> RtReport {
    let mut report = RtReport::default();
    if let Some(priority) = settings.fifo_priority {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if r == 0 {
            report.fifo = true;
        } else {
            report.warnings.push(format!(
                "SCHED_FIFO priority {priority} refused ({}): the loop runs SCHED_OTHER and its \
                 wake-up latency will be worse; grant CAP_SYS_NICE or LimitRTPRIO",
                os_error()
            ));
        }
    }
    if let Some(cpu) = settings.cpu {
        // SAFETY: cpu_set_t is plain data, zeroed is the empty set; CPU_SET only writes inside
        // it (cpu is checked against CPU_SETSIZE first).
        let r = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            if cpu >= libc::CPU_SETSIZE as usize {
                -1
            } else {
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), &set)
            }
        };
        if r == 0 {
            report.pinned = true;
        } else {
            report.warnings.push(format!(
                "pinning to CPU {cpu} refused ({}): the thread may migrate",
                os_error()
            ));
        }
    }
    prefault_stack(settings.prefault_stack_kib);
    report
}

/// Touches `kib` KiB of stack so the loop does not fault on it later.
#[inline(never)]
fn prefault_stack(kib: usize) {
    const CHUNK: usize = 16 * 1024;
    fn touch(remaining: usize) -> u8 {
        let mut buf = [0u8; CHUNK];
        std::hint::black_box(&mut buf);
        if remaining > CHUNK {
            buf[0].wrapping_add(touch(remaining - CHUNK))
        } else {
            buf[0]
        }
    }
    std::hint::black_box(touch(kib * 1024));
}

/// Holds `/dev/cpu_dma_latency` at 0 while alive (the CPU does not enter deep idle states, as
/// cyclictest does by default; on a virtual machine it decides the comparison, `docs/realtime.md`).
#[derive(Debug)]
pub struct CpuDmaLatency {
    _file: File,
}

impl CpuDmaLatency {
    /// Opens and writes 0; Err says why not (usually: not root).
    pub fn hold_zero() -> Result<CpuDmaLatency, RtError> {
        let mut file = File::options()
            .write(true)
            .open("/dev/cpu_dma_latency")
            .map_err(RtError::DmaLatency)?;
        file.write_all(&0i32.to_ne_bytes())
            .map_err(RtError::DmaLatency)?;
        Ok(CpuDmaLatency { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_time_moves_forward_and_sleeps_reach_their_deadline() {
        let a = monotonic_ns();
        let deadline = a + 2_000_000;
        sleep_until_ns(deadline);
        let b = monotonic_ns();
        assert!(b >= deadline, "woke at {b}, deadline {deadline}");
        // A deadline in the past returns at once (no assertion on how fast: only that it returns).
        sleep_until_ns(a);
    }

    #[test]
    fn refused_settings_are_reported_not_fatal() {
        let r = apply_to_current_thread(&RtSettings {
            fifo_priority: None,
            cpu: Some(100_000),
            prefault_stack_kib: 64,
        });
        assert!(!r.pinned);
        assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
        assert!(r.warnings[0].contains("CPU 100000"));
    }
}
