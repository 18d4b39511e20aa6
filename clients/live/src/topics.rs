//! The live view's topics and the JSON Schemas of its JSON topics.
//!
//! Foxglove shows a JSON channel without a schema too, but with one its panels know the fields
//! before the first message (the Plot panel's path completion, the Raw Messages tree). The
//! schemas here are written against the views' `Serialize` output, and a test checks that every
//! field a view emits is declared, so the two cannot drift apart.

use bilbo_shm_types::Arm;
use serde_json::{Value, json};

/// Left arm joint states ([`crate::joints::JointStateView`]).
pub const ARM_LEFT: &str = "/bilbo/arm/left/state";
/// Right arm joint states.
pub const ARM_RIGHT: &str = "/bilbo/arm/right/state";
/// The marker cloud (Foxglove `PointCloud`, frame [`crate::markers::MOCAP_FRAME`]).
pub const MARKERS: &str = "/bilbo/markers";
/// The bag metrics and their targets ([`crate::metrics::MetricsView`]).
pub const METRICS: &str = "/bilbo/metrics";
/// Episode events ([`crate::events::EventView`]).
pub const EVENTS: &str = "/bilbo/events";
/// Episode events as log lines (Foxglove `Log`).
pub const LOG: &str = "/bilbo/log";
/// The control's status ([`crate::status::StatusView`]).
pub const STATUS: &str = "/bilbo/status";
/// The live view's own counts ([`crate::stats::StatsView`]).
pub const LIVE: &str = "/bilbo/live";
/// The world → mocap frame transform (Foxglove `FrameTransforms`).
pub const FRAMES: &str = "/bilbo/tf";

/// The joint-state topic of `arm`.
pub const fn arm_state(arm: Arm) -> &'static str {
    match arm {
        Arm::Left => ARM_LEFT,
        Arm::Right => ARM_RIGHT,
    }
}

/// A JSON topic: its name, its schema's name and the schema.
#[derive(Debug, Clone)]
pub struct JsonTopic {
    /// The topic.
    pub topic: &'static str,
    /// The schema name Foxglove shows.
    pub schema_name: &'static str,
    /// A JSON Schema (draft 2020-12) of the messages.
    pub schema: Value,
}

/// Every JSON topic of the live view.
pub fn json_topics() -> Vec<JsonTopic> {
    let topic = |topic, schema_name, schema| JsonTopic {
        topic,
        schema_name,
        schema,
    };
    vec![
        topic(ARM_LEFT, "bilbo.live.JointState", joint_state_schema()),
        topic(ARM_RIGHT, "bilbo.live.JointState", joint_state_schema()),
        topic(METRICS, "bilbo.live.Metrics", metrics_schema()),
        topic(EVENTS, "bilbo.live.Event", event_schema()),
        topic(STATUS, "bilbo.live.Status", status_schema()),
        topic(LIVE, "bilbo.live.Stats", stats_schema()),
    ]
}

fn number() -> Value {
    json!({"type": "number"})
}

fn integer() -> Value {
    json!({"type": "integer", "minimum": 0})
}

fn string() -> Value {
    json!({"type": "string"})
}

fn boolean() -> Value {
    json!({"type": "boolean"})
}

fn or_null(kind: &str) -> Value {
    json!({"type": [kind, "null"]})
}

fn joints() -> Value {
    json!({"type": "array", "items": number(), "minItems": 7, "maxItems": 7})
}

fn strings() -> Value {
    json!({"type": "array", "items": string()})
}

fn object(properties: Value) -> Value {
    let required: Vec<&String> = properties
        .as_object()
        .map(|p| p.keys().collect())
        .unwrap_or_default();
    json!({"type": "object", "properties": properties, "required": required})
}

fn joint_state_schema() -> Value {
    object(json!({
        "arm": string(), "seq": integer(), "t_ns": integer(), "mode": string(),
        "robot_model": string(), "backend": string(), "errors": strings(),
        "position": joints(), "velocity": joints(), "commanded": joints(),
    }))
}

fn metrics_schema() -> Value {
    let targets = object(json!({
        "area_ratio": number(), "volume_ratio": number(), "elongation_tolerance": number(),
        "elongation_min": number(), "elongation_max": number(),
    }));
    object(json!({
        "frame_number": integer(), "t_ns": integer(), "mode": string(), "status": strings(),
        "area_ratio": or_null("number"), "volume_ratio": or_null("number"),
        "elongation": or_null("number"), "delta_elongation": or_null("number"),
        "volume_l": or_null("number"), "area_alpha_cm2": or_null("number"),
        "area_ch_cm2": or_null("number"),
        "open": or_null("boolean"), "refine": or_null("boolean"),
        "area_met": or_null("boolean"), "volume_met": or_null("boolean"),
        "round": or_null("boolean"),
        "n_in": integer(), "n_filtered": integer(), "n_rim": integer(),
        "targets": targets,
    }))
}

fn event_schema() -> Value {
    object(json!({
        "seq": integer(), "t_ns": integer(), "episode_id": integer(), "kind": string(),
        "stage": string(), "actions_done": integer(),
        "area_ratio": or_null("number"), "volume_ratio": or_null("number"),
        "elongation": or_null("number"), "text": string(),
    }))
}

fn status_schema() -> Value {
    let arm = object(json!({
        "arm": string(), "mode": string(), "realtime": boolean(), "cycles": integer(),
        "missed_deadlines": integer(), "overruns": integer(), "plan_id": integer(),
        "sample": integer(), "samples": integer(), "progress": or_null("number"),
    }));
    object(json!({
        "seq": integer(), "pid": integer(), "uptime_s": number(), "accepted": integer(),
        "rejected": integer(),
        "arms": {"type": "array", "items": arm, "minItems": 2, "maxItems": 2},
        "last_fault": string(),
    }))
}

fn stats_schema() -> Value {
    let source = object(json!({
        "service": string(), "connected": boolean(), "forwarded": integer(),
        "invalid": integer(), "last_error": or_null("string"),
    }));
    object(json!({"sources": {"type": "array", "items": source}}))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use bilbo_shm_types::{
        ArmBackend, ArmMode, ArmState, BagMetricsMsg, ControlStatus, EpisodeEvent, EpisodeStage,
        EventKind, LoopMode, Metric, MetricsModeCode, RobotModelCode, Text, WIRE_VERSION,
    };

    use super::*;
    use crate::metrics::Targets;
    use crate::stats::{Source, StatsView};

    /// Every key of `value` is declared in `schema`, recursively, and every required key is
    /// present; a declared type matches the value's.
    fn conforms(schema: &Value, value: &Value, path: &str) {
        let types: Vec<&str> = match &schema["type"] {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            other => panic!("{path}: schema without a type: {other}"),
        };
        let actual = match value {
            Value::Null => "null",
            Value::Bool(_) => "boolean",
            Value::Number(n) if n.is_u64() || n.is_i64() => "integer",
            Value::Number(_) => "number",
            Value::String(_) => "string",
            Value::Array(_) => "array",
            Value::Object(_) => "object",
        };
        let ok = types.contains(&actual) || (actual == "integer" && types.contains(&"number"));
        assert!(ok, "{path}: {actual} is not one of {types:?}");
        match value {
            Value::Object(map) => {
                let props = schema["properties"].as_object().unwrap();
                for (k, v) in map {
                    let s = props
                        .get(k)
                        .unwrap_or_else(|| panic!("{path}.{k} is not in the schema"));
                    conforms(s, v, &format!("{path}.{k}"));
                }
                for k in schema["required"].as_array().unwrap() {
                    assert!(map.contains_key(k.as_str().unwrap()), "{path}: {k} missing");
                }
            }
            Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    conforms(&schema["items"], v, &format!("{path}[{i}]"));
                }
            }
            _ => {}
        }
    }

    fn schema_of(topic: &str) -> Value {
        json_topics()
            .into_iter()
            .find(|t| t.topic == topic)
            .unwrap()
            .schema
    }

    #[test]
    fn topics_are_unique_and_json_topics_have_object_schemas() {
        let all = [
            ARM_LEFT, ARM_RIGHT, MARKERS, METRICS, EVENTS, LOG, STATUS, LIVE, FRAMES,
        ];
        let mut sorted = all.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), all.len());
        for t in json_topics() {
            assert_eq!(t.schema["type"], "object", "{}", t.topic);
            assert!(t.topic.starts_with("/bilbo/"));
        }
        assert_eq!(arm_state(Arm::Right), ARM_RIGHT);
    }

    #[test]
    fn every_view_conforms_to_its_schema() {
        let mut state = ArmState::unset(Arm::Left);
        state.seq = 1;
        state.mode = ArmMode::Idle.code();
        state.robot_model = RobotModelCode::Fr3.code();
        state.backend = ArmBackend::Sim.code();
        let v = crate::joints::joint_state(Arm::Left, &state)
            .unwrap()
            .unwrap();
        conforms(
            &schema_of(ARM_LEFT),
            &serde_json::to_value(&v).unwrap(),
            "joints",
        );

        let targets = Targets::new(0.6, 0.7, 0.2).unwrap();
        let mut m = BagMetricsMsg {
            mode: MetricsModeCode::Robust.code(),
            ..BagMetricsMsg::default()
        };
        m.set(Metric::AreaRatio, Some(0.5));
        m.set_open(Some(false));
        let v = crate::metrics::metrics(&m, &targets).unwrap();
        conforms(
            &schema_of(METRICS),
            &serde_json::to_value(&v).unwrap(),
            "metrics",
        );

        let e = EpisodeEvent {
            version: WIRE_VERSION,
            kind: EventKind::EpisodeStarted.code(),
            stage: EpisodeStage::Dynamic.code(),
            seq: 1,
            episode_id: 1,
            text: Text::new("bag A, hard").unwrap(),
            ..EpisodeEvent::default()
        };
        let (v, _) = crate::events::event(&e, &targets).unwrap();
        conforms(
            &schema_of(EVENTS),
            &serde_json::to_value(&v).unwrap(),
            "event",
        );

        let mut s = ControlStatus::unset();
        s.seq = 1;
        s.pid = 1;
        s.arms[0].mode = LoopMode::Holding.code();
        s.arms[1].mode = LoopMode::Streaming.code();
        s.arms[1].samples = 10;
        let v = crate::status::status(&s).unwrap().unwrap();
        conforms(
            &schema_of(STATUS),
            &serde_json::to_value(&v).unwrap(),
            "status",
        );

        let mut st = StatsView::default();
        st.invalid(Source::Markers, &"bad", std::time::Instant::now());
        conforms(
            &schema_of(LIVE),
            &serde_json::to_value(&st).unwrap(),
            "stats",
        );
    }

    #[test]
    fn the_schema_check_catches_an_undeclared_field() {
        let schema = object(json!({"a": number()}));
        let caught = std::panic::catch_unwind(|| {
            conforms(&schema, &json!({"a": 1.5, "b": 2}), "x");
        });
        assert!(caught.is_err());
    }
}
