//! The service table in the crate's documentation (`src/lib.rs`) gives every payload's size in
//! bytes; readers of other languages (the Python client) size their buffers from it. This test
//! reads that table and holds each figure against `size_of`, so the table cannot drift.

use std::mem::size_of;

use bilbo_shm_types::{
    ArmState, BagMetricsMsg, BimanualSample, ControlStatus, EpisodeCommand, EpisodeEvent,
    EpisodeReply, Heartbeat, JointSetpoint, MarkerFrame, PlanReply, PlanRequest, SettledReply,
    SettledRequest, TrajectoryHeader,
};

/// The table's rows: service name → the "bytes" column as written.
fn table() -> Vec<(String, String)> {
    include_str!("../src/lib.rs")
        .lines()
        .filter_map(|l| l.strip_prefix("//! | `"))
        .filter_map(|row| {
            let cells: Vec<&str> = row.split(" | ").collect();
            let service = cells.first()?.split('`').next()?;
            Some((service.to_owned(), cells.get(3)?.trim().to_owned()))
        })
        .collect()
}

/// "2 376" → 2376.
fn number(text: &str) -> usize {
    text.replace(' ', "")
        .parse()
        .unwrap_or_else(|_| panic!("not a byte count: {text:?}"))
}

#[test]
fn the_documented_payload_sizes_are_the_real_ones() {
    let expected: Vec<(&str, String)> = vec![
        (
            "trajectory",
            format!(
                "{} / sample + {}",
                size_of::<BimanualSample>(),
                size_of::<TrajectoryHeader>()
            ),
        ),
        ("arm/<arm>/setpoint", size_of::<JointSetpoint>().to_string()),
        ("arm/<arm>/state", size_of::<ArmState>().to_string()),
        (
            "plan",
            format!("{} → {}", size_of::<PlanRequest>(), size_of::<PlanReply>()),
        ),
        (
            "episode",
            format!(
                "{} → {}",
                size_of::<EpisodeCommand>(),
                size_of::<EpisodeReply>()
            ),
        ),
        ("bag_metrics", size_of::<BagMetricsMsg>().to_string()),
        ("markers", size_of::<MarkerFrame>().to_string()),
        ("events", size_of::<EpisodeEvent>().to_string()),
        ("heartbeat/<process>", size_of::<Heartbeat>().to_string()),
        (
            "settled",
            format!(
                "{} → {}",
                size_of::<SettledRequest>(),
                size_of::<SettledReply>()
            ),
        ),
        ("status", size_of::<ControlStatus>().to_string()),
    ];
    let table = table();
    assert_eq!(table.len(), expected.len(), "rows in the table: {table:?}");
    for (service, real) in expected {
        let Some((_, written)) = table.iter().find(|(s, _)| s == service) else {
            panic!("the table has no row for `{service}`: {table:?}");
        };
        // Compare numbers, not spacing: "2 376" and "2376" are the same figure.
        let normalise = |t: &str| {
            t.split(|c: char| !c.is_ascii_digit() && c != ' ')
                .map(str::trim)
                .filter(|p| !p.is_empty())
                .map(number)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            normalise(written),
            normalise(&real),
            "`{service}`: the table says {written:?}, the types are {real:?}"
        );
    }
}
