//! What the live view forwarded and what it rejected, per source (`/bilbo/live`).
//!
//! An invalid sample is never shown and never stops the live view; it is counted here with the
//! first reason, so an operator can tell "nothing arrives" from "garbage arrives", and the
//! process log gets one warning per source at most every [`WARN_EVERY`] instead of one per
//! sample (a corrupt 1 kHz source would flood it).

use std::time::{Duration, Instant};

use serde::Serialize;

/// The longest interval between two warnings about one source's invalid samples.
pub const WARN_EVERY: Duration = Duration::from_secs(10);

/// Where a message comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `arm/left/state`.
    ArmLeft,
    /// `arm/right/state`.
    ArmRight,
    /// `markers`.
    Markers,
    /// `bag_metrics`.
    Metrics,
    /// `events`.
    Events,
    /// `status`.
    Status,
}

impl Source {
    /// All sources, in the order of [`StatsView`].
    pub const ALL: [Source; 6] = [
        Source::ArmLeft,
        Source::ArmRight,
        Source::Markers,
        Source::Metrics,
        Source::Events,
        Source::Status,
    ];

    /// The service-name suffix (`<prefix>/v1/<this>`).
    pub const fn service(self) -> &'static str {
        match self {
            Source::ArmLeft => "arm/left/state",
            Source::ArmRight => "arm/right/state",
            Source::Markers => "markers",
            Source::Metrics => "bag_metrics",
            Source::Events => "events",
            Source::Status => "status",
        }
    }

    const fn index(self) -> usize {
        self as usize
    }
}

/// One source's counts.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SourceStats {
    /// The service name suffix.
    pub service: &'static str,
    /// The live view holds a port on it.
    pub connected: bool,
    /// Valid samples shown.
    pub forwarded: u64,
    /// Invalid samples skipped.
    pub invalid: u64,
    /// Why the last invalid one was rejected.
    pub last_error: Option<String>,
    #[serde(skip)]
    last_warned: Option<Instant>,
    #[serde(skip)]
    unwarned: u64,
}

/// The counts of every source.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatsView {
    /// One entry per [`Source::ALL`].
    pub sources: [SourceStats; 6],
}

impl Default for StatsView {
    fn default() -> Self {
        StatsView {
            sources: Source::ALL.map(|s| SourceStats {
                service: s.service(),
                ..SourceStats::default()
            }),
        }
    }
}

impl StatsView {
    /// One source's counts.
    pub fn get(&self, source: Source) -> &SourceStats {
        &self.sources[source.index()]
    }

    /// A valid sample of `source` was shown.
    pub fn forwarded(&mut self, source: Source) {
        self.sources[source.index()].forwarded += 1;
    }

    /// Whether the live view holds a port on `source`.
    pub fn set_connected(&mut self, source: Source, connected: bool) {
        self.sources[source.index()].connected = connected;
    }

    /// An invalid sample of `source` was skipped because of `why`. Returns the number of
    /// invalid samples to warn about now (this one and those not warned about yet), or `None`
    /// while the last warning about this source is younger than [`WARN_EVERY`].
    pub fn invalid(&mut self, source: Source, why: &impl ToString, now: Instant) -> Option<u64> {
        let s = &mut self.sources[source.index()];
        s.invalid += 1;
        s.unwarned += 1;
        s.last_error = Some(why.to_string());
        let due = s
            .last_warned
            .is_none_or(|t| now.saturating_duration_since(t) >= WARN_EVERY);
        if !due {
            return None;
        }
        s.last_warned = Some(now);
        Some(std::mem::take(&mut s.unwarned))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn counts_are_kept_per_source() {
        let mut st = StatsView::default();
        let now = Instant::now();
        st.forwarded(Source::Metrics);
        st.forwarded(Source::Metrics);
        st.invalid(Source::ArmLeft, &"ArmState.q[2] = NaN", now);
        st.set_connected(Source::Events, true);
        assert_eq!(st.get(Source::Metrics).forwarded, 2);
        assert_eq!(st.get(Source::Metrics).invalid, 0);
        assert_eq!(st.get(Source::ArmLeft).invalid, 1);
        assert_eq!(
            st.get(Source::ArmLeft).last_error.as_deref(),
            Some("ArmState.q[2] = NaN")
        );
        assert!(st.get(Source::Events).connected);
        assert!(!st.get(Source::Markers).connected);
        let json = serde_json::to_value(&st).unwrap();
        assert_eq!(json["sources"][0]["service"], "arm/left/state");
        assert_eq!(json["sources"][3]["forwarded"], 2);
        assert!(json["sources"][0].get("last_warned").is_none());
    }

    #[test]
    fn warnings_are_throttled_and_carry_what_was_not_warned_about() {
        let mut st = StatsView::default();
        let t0 = Instant::now();
        assert_eq!(st.invalid(Source::Markers, &"bad", t0), Some(1));
        for i in 1..=5 {
            let t = t0 + Duration::from_millis(100 * i);
            assert_eq!(st.invalid(Source::Markers, &"bad", t), None);
        }
        // Another source is not held back by this one's warning.
        assert_eq!(st.invalid(Source::Events, &"bad", t0), Some(1));
        assert_eq!(
            st.invalid(Source::Markers, &"worse", t0 + WARN_EVERY),
            Some(6)
        );
        assert_eq!(st.get(Source::Markers).invalid, 7);
        assert_eq!(st.get(Source::Markers).last_error.as_deref(), Some("worse"));
    }
}
