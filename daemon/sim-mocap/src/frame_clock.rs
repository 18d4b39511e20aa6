//! When the frames are due: a fixed grid at the mocap rate, like a camera's shutter.
//!
//! Frame `k` is captured at `start + round(k · 10⁹ / rate)` ns — absolute times, so the rate
//! does not drift whatever the loop's jitter. The loop that asks runs at 1 kHz, so a frame is
//! emitted at the first loop tick at or after its capture time, and carries the capture time as
//! its stamp (not the tick's). A loop that fell behind by whole frames skips them (counted), as
//! a mocap system that dropped them would, rather than sending a burst of stale frames.

use crate::error::SimMocapError;

/// The slowest rate accepted (Hz).
pub const MIN_RATE_HZ: f64 = 1.0;
/// The fastest rate accepted (Hz): the source's loop runs at 1 kHz.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// The capture grid of the frames.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameClock {
    start_ns: u64,
    rate_hz: f64,
    next_index: u64,
    skipped: u64,
}

impl FrameClock {
    /// Frames at `rate_hz` from `start_ns` (the first is due then).
    pub fn new(rate_hz: f64, start_ns: u64) -> Result<Self, SimMocapError> {
        if !(rate_hz.is_finite() && (MIN_RATE_HZ..=MAX_RATE_HZ).contains(&rate_hz)) {
            return Err(SimMocapError::FrameRate { rate_hz });
        }
        Ok(FrameClock {
            start_ns,
            rate_hz,
            next_index: 0,
            skipped: 0,
        })
    }

    /// The rate (Hz).
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The capture time of frame `k` (ns).
    pub fn capture_ns(&self, k: u64) -> u64 {
        self.start_ns + (k as f64 * 1e9 / self.rate_hz).round() as u64
    }

    /// Frames skipped because the caller was late by more than a frame.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// At `now_ns`: the capture time of the frame to emit now, if one is due. After a stall,
    /// the newest due frame (the ones before it are skipped).
    pub fn due(&mut self, now_ns: u64) -> Option<u64> {
        if now_ns < self.capture_ns(self.next_index) {
            return None;
        }
        // The last k with capture_ns(k) <= now, from an estimate corrected for rounding.
        let since = (now_ns - self.start_ns) as f64;
        let mut k = ((since * self.rate_hz / 1e9).floor() as u64).max(self.next_index);
        while k > self.next_index && self.capture_ns(k) > now_ns {
            k -= 1;
        }
        while self.capture_ns(k + 1) <= now_ns {
            k += 1;
        }
        self.skipped += k - self.next_index;
        self.next_index = k + 1;
        Some(self.capture_ns(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn rates_outside_1_to_1000_hz_are_rejected() {
        for bad in [0.0, 0.5, 1000.5, f64::NAN, f64::INFINITY, -120.0] {
            let e = FrameClock::new(bad, 0).unwrap_err();
            assert!(matches!(e, SimMocapError::FrameRate { .. }), "{bad}");
        }
        assert!(FrameClock::new(1.0, 0).is_ok() && FrameClock::new(1000.0, 0).is_ok());
    }

    #[test]
    fn a_1_khz_loop_emits_120_frames_a_second_on_the_capture_grid() {
        let start = 7 * MS;
        let mut c = FrameClock::new(120.0, start).unwrap();
        let stamps: Vec<u64> = (0..=1000).filter_map(|i| c.due(start + i * MS)).collect();
        assert_eq!(stamps.len(), 121);
        assert_eq!(stamps[0], start);
        assert_eq!(stamps[120], start + 1_000 * MS);
        // 8.333 ms apart, rounded to the nanosecond.
        assert!(
            stamps
                .windows(2)
                .all(|w| (w[1] - w[0]).abs_diff(8_333_333) <= 1)
        );
        assert_eq!(c.skipped(), 0);
    }

    #[test]
    fn a_stalled_loop_skips_to_the_newest_due_frame() {
        let mut c = FrameClock::new(100.0, 0).unwrap();
        assert_eq!(c.due(0), Some(0));
        assert_eq!(c.due(5 * MS), None);
        // 45 ms late: frames 1..4 are skipped, frame 4 (40 ms) is emitted.
        assert_eq!(c.due(45 * MS), Some(40 * MS));
        assert_eq!(c.skipped(), 3);
        assert_eq!(c.due(49 * MS), None);
        assert_eq!(c.due(50 * MS), Some(50 * MS));
    }

    proptest! {
        #[test]
        fn stamps_are_due_increasing_and_on_the_grid(
            rate in 1.0f64..1000.0,
            steps in proptest::collection::vec(0u64..30 * MS, 1..200),
        ) {
            let mut c = FrameClock::new(rate, 1_000).unwrap();
            let mut now = 1_000;
            let mut last = None;
            let mut emitted = 0u64;
            for s in steps {
                now += s;
                if let Some(t) = c.due(now) {
                    prop_assert!(t <= now);
                    // Nothing later than t was due: the next capture is in the future.
                    prop_assert!(c.capture_ns(c.next_index) > now);
                    if let Some(l) = last { prop_assert!(t > l); }
                    last = Some(t);
                    emitted += 1;
                }
            }
            prop_assert_eq!(emitted + c.skipped(), c.next_index);
        }
    }
}
