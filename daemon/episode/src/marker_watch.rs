//! Whether the mocap source still streams while an episode measures.
//!
//! Without this bound, a mocap source that dies or freezes shows only when perception cannot
//! answer the settled-metrics request, after `episode.settled_timeout_s`. The supervisor tells
//! the watch when each marker frame arrives and asks it, while measuring, whether the source
//! has sent no frame for longer than `episode.max_marker_age_s` (counted at most from the
//! measurement's start). Ages are measured from the supervisor's own receive time, not the
//! frame's `t_ns`: a replay may stamp frames with the time in its recording, and a replay that
//! stops is as quiet as a live stream that does. Pure: time is a parameter.

/// The newest marker frame the supervisor received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Newest {
    received_ns: u64,
    source: &'static str,
}

/// The bound on the newest marker frame's age.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MarkerWatch {
    max_age_ns: u64,
    newest: Option<Newest>,
}

/// The mocap source went quiet: the newest marker frame is older than the bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuietMocap {
    /// The source of the newest frame (`None`: no frame was ever received).
    pub source: Option<&'static str>,
    /// How long ago the newest frame arrived, or since measuring began if none ever did (ns).
    pub age_ns: u64,
    /// The bound (ns).
    pub max_age_ns: u64,
}

impl std::fmt::Display for QuietMocap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.source {
            Some(s) => write!(f, "the mocap source '{s}'")?,
            None => write!(f, "no mocap source")?,
        }
        write!(
            f,
            ": no marker frame for {:.2} s (episode.max_marker_age_s = {:.2} s)",
            self.age_ns as f64 / 1e9,
            self.max_age_ns as f64 / 1e9
        )
    }
}

impl std::error::Error for QuietMocap {}

impl MarkerWatch {
    /// A watch with the bound `max_age_ns` and no frame yet.
    pub fn new(max_age_ns: u64) -> Self {
        MarkerWatch {
            max_age_ns,
            newest: None,
        }
    }

    /// A marker frame from `source` arrived at `received_ns`.
    pub fn frame(&mut self, received_ns: u64, source: &'static str) {
        self.newest = Some(Newest {
            received_ns,
            source,
        });
    }

    /// Checks the bound at `now_ns` for a measurement that began at `since_ns`. The silence
    /// counts from the newest frame or from `since_ns`, whichever is later: a source that
    /// stopped before the measurement (or was restarted just before it and has not delivered
    /// yet) is given the bound to deliver, from the measurement's start, not failed at once.
    ///
    /// # Errors
    /// [`QuietMocap`] when no frame arrived for longer than the bound, counted so; its
    /// `age_ns` is the newest frame's true age (or the time since `since_ns` if none ever
    /// arrived).
    pub fn check(&self, now_ns: u64, since_ns: u64) -> Result<(), QuietMocap> {
        let (from, source) = match self.newest {
            Some(n) => (n.received_ns, Some(n.source)),
            None => (since_ns, None),
        };
        if now_ns.saturating_sub(from.max(since_ns)) > self.max_age_ns {
            return Err(QuietMocap {
                source,
                age_ns: now_ns.saturating_sub(from),
                max_age_ns: self.max_age_ns,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_streaming_source_passes_and_a_quiet_one_is_named_once_past_the_bound() {
        let mut w = MarkerWatch::new(500 * MS);
        // 120 Hz frames for a second of simulated time: never older than one period.
        for k in 0..120u64 {
            let t = 10_000 * MS + k * 8_333_333;
            w.frame(t, "replay");
            assert_eq!(w.check(t + 8 * MS, 10_000 * MS), Ok(()));
        }
        let last = 10_000 * MS + 119 * 8_333_333;
        assert_eq!(w.check(last + 500 * MS, last), Ok(()), "at the bound");
        let e = w.check(last + 500 * MS + 1, last).unwrap_err();
        assert_eq!(
            e,
            QuietMocap {
                source: Some("replay"),
                age_ns: 500 * MS + 1,
                max_age_ns: 500 * MS,
            }
        );
        assert_eq!(
            e.to_string(),
            "the mocap source 'replay': no marker frame for 0.50 s (episode.max_marker_age_s = \
             0.50 s)"
        );
        // It streams again: fine again.
        w.frame(last + 2_000 * MS, "natnet");
        assert_eq!(w.check(last + 2_100 * MS, last), Ok(()));
        let e = w.check(last + 3_000 * MS, last).unwrap_err();
        assert_eq!(e.source, Some("natnet"));
    }

    #[test]
    fn a_measurement_gives_a_source_that_went_quiet_before_it_the_bound_to_deliver() {
        let mut w = MarkerWatch::new(500 * MS);
        w.frame(1_000 * MS, "sim");
        // Measuring from 3 s: the newest frame is 2 s old, but the bound counts from 3 s.
        assert_eq!(w.check(3_000 * MS, 3_000 * MS), Ok(()));
        assert_eq!(w.check(3_500 * MS, 3_000 * MS), Ok(()));
        let e = w.check(3_501 * MS, 3_000 * MS).unwrap_err();
        // The reported age is the newest frame's own.
        assert_eq!((e.source, e.age_ns), (Some("sim"), 2_501 * MS));
        // A restarted source delivering within the bound keeps the measurement going.
        w.frame(3_300 * MS, "sim");
        assert_eq!(w.check(3_700 * MS, 3_000 * MS), Ok(()));
    }

    #[test]
    fn without_any_frame_the_age_counts_from_the_measurement() {
        let w = MarkerWatch::new(500 * MS);
        assert_eq!(w.check(7_400 * MS, 7_000 * MS), Ok(()));
        let e = w.check(7_600 * MS, 7_000 * MS).unwrap_err();
        assert_eq!((e.source, e.age_ns), (None, 600 * MS));
        assert!(
            e.to_string()
                .starts_with("no mocap source: no marker frame for 0.60 s")
        );
        // A clock read before the measurement began is not an age.
        assert_eq!(w.check(6_000 * MS, 7_000 * MS), Ok(()));
    }
}
