//! Where the translated messages go: the Foxglove server (`server`, feature `foxglove`), or a
//! test's recorder.
//!
//! The loop ([`crate::run`]) calls these from its own thread, with views that were validated
//! already; a sink must not block it for long (the Foxglove server queues per client and drops
//! a slow client's oldest messages).

use crate::events::{EventView, LogLine};
use crate::joints::JointStateView;
use crate::markers::MarkerCloud;
use crate::metrics::MetricsView;
use crate::stats::StatsView;
use crate::status::StatusView;

/// A consumer of the live view's messages.
pub trait Sink {
    /// A new joint state of one arm (at most once per tick per arm).
    fn joint_state(&mut self, view: &JointStateView);
    /// The newest marker frame (at most once per tick).
    fn markers(&mut self, cloud: &MarkerCloud);
    /// Every metrics sample.
    fn metrics(&mut self, view: &MetricsView);
    /// Every episode event, as JSON and as a log line.
    fn event(&mut self, view: &EventView, line: &LogLine);
    /// The control's status (a few times a second, while it runs).
    fn status(&mut self, view: &StatusView);
    /// The live view's own counts (once a second), and the moment to repeat anything a client
    /// that connected late needs (the frame transform).
    fn stats(&mut self, view: &StatsView);
}
