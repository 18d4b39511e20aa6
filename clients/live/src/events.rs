//! Episode events as the live view shows them: one JSON message per event on `/bilbo/events`
//! (for Raw Messages, State Transitions and Plot) and one human line per event on `/bilbo/log`
//! (a Foxglove `Log`, for the Log panel, with faults and failures marked as such).

use bilbo_shm_types::{EpisodeEvent, EpisodeStage, EventKind, Metric, WireError};
use serde::Serialize;

use crate::metrics::Targets;

/// The JSON message of one event (the fields of `bilboctl watch --json`, plus `seq`/`t_ns`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventView {
    /// The control's event counter.
    pub seq: u64,
    /// When it happened (CLOCK_MONOTONIC, ns).
    pub t_ns: u64,
    /// The episode (0 for a fault outside any episode).
    pub episode_id: u64,
    /// `episode_started`, `decision`, `fault`, ...
    pub kind: &'static str,
    /// `not_running`, `dynamic`, `refinement`.
    pub stage: &'static str,
    /// Actions done so far.
    pub actions_done: u32,
    /// The metrics the event carries, if any.
    pub area_ratio: Option<f64>,
    /// 〃
    pub volume_ratio: Option<f64>,
    /// 〃
    pub elongation: Option<f64>,
    /// What happened, in words.
    pub text: String,
}

/// How loud a log line is (Foxglove's `Log.level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// The episode's normal steps.
    Info,
    /// An episode that failed or was aborted, or a reversed action.
    Warning,
    /// A fault: the arms were stopped.
    Error,
}

/// One line for the Log panel.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    /// How loud.
    pub level: LogLevel,
    /// The line.
    pub message: String,
    /// Who said it (Foxglove's `Log.name`).
    pub name: &'static str,
}

/// The level of an event kind.
pub fn level(kind: EventKind) -> LogLevel {
    match kind {
        EventKind::Fault => LogLevel::Error,
        EventKind::EpisodeFailed | EventKind::EpisodeAborted | EventKind::ActionReversed => {
            LogLevel::Warning
        }
        _ => LogLevel::Info,
    }
}

/// The JSON view and the log line of an event, or why it is invalid.
pub fn event(e: &EpisodeEvent, targets: &Targets) -> Result<(EventView, LogLine), WireError> {
    e.validate()?;
    let kind = e.kind()?;
    let stage = EpisodeStage::from_code(e.stage).map_or("unknown", EpisodeStage::name);
    let metric = |m| e.metrics().and_then(|s| s.get(m));
    let text = e.text.as_str().unwrap_or("").to_owned();
    let view = EventView {
        seq: e.seq,
        t_ns: e.t_ns,
        episode_id: e.episode_id,
        kind: kind.name(),
        stage,
        actions_done: e.action_index,
        area_ratio: metric(Metric::AreaRatio),
        volume_ratio: metric(Metric::VolumeRatio),
        elongation: metric(Metric::Elongation),
        text,
    };
    let mut message = format!("{} {}", e.context_label(), kind.name());
    if e.metrics().is_some() {
        let shown = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}"));
        message.push_str(&format!(
            " · area {} (≥{}) volume {} (≥{}) E {} (|1−E|≤{})",
            shown(view.area_ratio),
            targets.area_ratio,
            shown(view.volume_ratio),
            targets.volume_ratio,
            shown(view.elongation),
            targets.elongation_tolerance,
        ));
    }
    if !view.text.is_empty() {
        message.push_str(": ");
        message.push_str(&view.text);
    }
    let line = LogLine {
        level: level(kind),
        message,
        name: "bilbo-control",
    };
    Ok((view, line))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use bilbo_shm_types::{BagMetricsMsg, MetricsModeCode, Text, WIRE_VERSION};

    use super::*;

    fn targets() -> Targets {
        Targets::new(0.6, 0.7, 0.2).unwrap()
    }

    fn decision(seq: u64) -> EpisodeEvent {
        let mut m = BagMetricsMsg {
            frame_number: 5,
            t_ns: 6,
            mode: MetricsModeCode::BilboCompatible.code(),
            ..BagMetricsMsg::default()
        };
        m.set(Metric::AreaRatio, Some(0.42));
        m.set(Metric::VolumeRatio, Some(0.8));
        EpisodeEvent {
            version: WIRE_VERSION,
            kind: EventKind::Decision.code(),
            stage: EpisodeStage::Dynamic.code(),
            has_metrics: 1,
            seq,
            t_ns: 77,
            episode_id: 3,
            action_index: 2,
            metrics: m,
            text: Text::new("not open yet: fling again").unwrap(),
            ..EpisodeEvent::default()
        }
    }

    #[test]
    fn a_decision_keeps_its_metrics_and_text() {
        let (v, line) = event(&decision(11), &targets()).unwrap();
        assert_eq!(
            (v.seq, v.t_ns, v.episode_id, v.actions_done),
            (11, 77, 3, 2)
        );
        assert_eq!((v.kind, v.stage), ("decision", "dynamic"));
        assert_eq!(v.area_ratio, Some(0.42));
        assert_eq!(v.volume_ratio, Some(0.8));
        assert_eq!(v.elongation, None);
        assert_eq!(v.text, "not open yet: fling again");
        assert_eq!(line.level, LogLevel::Info);
        assert!(
            line.message
                .starts_with("[ep 3 · dynamic · 2 actions] decision"),
            "{}",
            line.message
        );
        assert!(
            line.message.contains("area 0.42 (≥0.6)"),
            "{}",
            line.message
        );
        assert!(line.message.contains("E - (|1−E|≤0.2)"), "{}", line.message);
        assert!(
            line.message.ends_with(": not open yet: fling again"),
            "{}",
            line.message
        );
        let json = serde_json::to_value(&v).unwrap();
        assert!(json["elongation"].is_null());
        assert_eq!(json["kind"], "decision");
    }

    #[test]
    fn faults_and_failures_are_louder() {
        assert_eq!(level(EventKind::Fault), LogLevel::Error);
        assert_eq!(level(EventKind::EpisodeAborted), LogLevel::Warning);
        assert_eq!(level(EventKind::EpisodeFailed), LogLevel::Warning);
        assert_eq!(level(EventKind::EpisodeSucceeded), LogLevel::Info);
        let fault = EpisodeEvent {
            version: WIRE_VERSION,
            kind: EventKind::Fault.code(),
            stage: EpisodeStage::NotRunning.code(),
            seq: 1,
            text: Text::new("left arm state is stale").unwrap(),
            ..EpisodeEvent::default()
        };
        let (v, line) = event(&fault, &targets()).unwrap();
        assert_eq!((v.kind, v.episode_id), ("fault", 0));
        assert_eq!(line.level, LogLevel::Error);
        assert!(
            !line.message.contains("area"),
            "no metrics, no numbers: {}",
            line.message
        );
    }

    #[test]
    fn invalid_events_are_rejected() {
        let mut e = decision(0);
        assert!(event(&e, &targets()).is_err(), "seq 0 is never sent");
        e.seq = 1;
        e.kind = 200;
        assert!(event(&e, &targets()).is_err());
        let mut e = decision(1);
        e.has_metrics = 0;
        let err = event(&e, &targets()).unwrap_err();
        assert!(err.to_string().contains("metrics"), "{err}");
    }
}
