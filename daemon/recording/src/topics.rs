//! The channels of a recording: topic, schema name, and the JSON schema derived from the record
//! struct that is serialised on it (so the schema Foxglove reads cannot drift from the data).

use crate::records::{
    ArmStateRecord, BagMetricsRecord, EpisodeEventRecord, Fault, MarkerFrameRecord, PlanRecord,
    SetpointRecord,
};

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// One channel of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// `/arm/left/setpoint`, 1 kHz.
    SetpointLeft,
    /// `/arm/right/setpoint`, 1 kHz.
    SetpointRight,
    /// `/arm/left/state`, 1 kHz.
    StateLeft,
    /// `/arm/right/state`, 1 kHz.
    StateRight,
    /// `/markers`, the mocap rate.
    Markers,
    /// `/bag_metrics`, the mocap rate.
    BagMetrics,
    /// `/episode/events`: actions, metrics, decisions, the outcome.
    EpisodeEvents,
    /// `/faults`.
    Faults,
    /// `/trajectory`: one per accepted plan.
    Trajectory,
}

impl Topic {
    /// Every channel, in the order they are registered.
    pub const ALL: [Topic; 9] = [
        Topic::SetpointLeft,
        Topic::SetpointRight,
        Topic::StateLeft,
        Topic::StateRight,
        Topic::Markers,
        Topic::BagMetrics,
        Topic::EpisodeEvents,
        Topic::Faults,
        Topic::Trajectory,
    ];

    /// Position in [`Topic::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The MCAP topic.
    pub const fn name(self) -> &'static str {
        match self {
            Topic::SetpointLeft => "/arm/left/setpoint",
            Topic::SetpointRight => "/arm/right/setpoint",
            Topic::StateLeft => "/arm/left/state",
            Topic::StateRight => "/arm/right/state",
            Topic::Markers => "/markers",
            Topic::BagMetrics => "/bag_metrics",
            Topic::EpisodeEvents => "/episode/events",
            Topic::Faults => "/faults",
            Topic::Trajectory => "/trajectory",
        }
    }

    /// The topic with this name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The schema name (versioned: a change of a record's meaning gets a new one).
    pub const fn schema_name(self) -> &'static str {
        match self {
            Topic::SetpointLeft | Topic::SetpointRight => "bilbo.recording.v1.JointSetpoint",
            Topic::StateLeft | Topic::StateRight => "bilbo.recording.v1.ArmState",
            Topic::Markers => "bilbo.recording.v1.MarkerFrame",
            Topic::BagMetrics => "bilbo.recording.v1.BagMetrics",
            Topic::EpisodeEvents => "bilbo.recording.v1.EpisodeEvent",
            Topic::Faults => "bilbo.recording.v1.Fault",
            Topic::Trajectory => "bilbo.recording.v1.Plan",
        }
    }

    /// The JSON schema (draft 2020-12, `"type": "object"`, internal `$ref`s only: what
    /// Foxglove accepts for `jsonschema`).
    pub fn schema_json(self) -> String {
        let schema = match self {
            Topic::SetpointLeft | Topic::SetpointRight => schemars::schema_for!(SetpointRecord),
            Topic::StateLeft | Topic::StateRight => schemars::schema_for!(ArmStateRecord),
            Topic::Markers => schemars::schema_for!(MarkerFrameRecord),
            Topic::BagMetrics => schemars::schema_for!(BagMetricsRecord),
            Topic::EpisodeEvents => schemars::schema_for!(EpisodeEventRecord),
            Topic::Faults => schemars::schema_for!(Fault),
            Topic::Trajectory => schemars::schema_for!(PlanRecord),
        };
        schema.as_value().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_schemas_are_objects() {
        for t in Topic::ALL {
            assert_eq!(Topic::from_name(t.name()), Some(t));
            assert_eq!(Topic::ALL[t.index()], t);
            let v: serde_json::Value = serde_json::from_str(&t.schema_json()).unwrap();
            assert_eq!(v["type"], "object", "{}", t.name());
            assert!(v["properties"]["t_ns"].is_object(), "{}", t.name());
        }
    }

    #[test]
    fn nullable_joint_arrays_say_so_in_the_schema() {
        let v: serde_json::Value =
            serde_json::from_str(&Topic::SetpointLeft.schema_json()).unwrap();
        let q = &v["properties"]["q"];
        assert_eq!(q["type"], "array", "{q}");
        assert_eq!(q["minItems"], 7);
        assert!(q["items"]["type"].to_string().contains("null"), "{q}");
    }
}
