//! What a robot was commanded (`bilbo-arm --record-commanded`) against the verified setpoints
//! its arm received (`--record`): every verified sample exactly once, in order, bit for bit,
//! one per robot cycle.

use std::collections::HashMap;

use crate::stack::{CommandedSetpoint, RecordedSetpoint};

/// What [`check_commanded`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommandedSummary {
    /// Setpoints commanded.
    pub commanded: usize,
    /// Robot cycles from the first command to the last.
    pub cycles: u64,
    /// Robot cycles in that span without a command (the robot extrapolated them).
    pub cycles_without: u64,
    /// Each plan streamed, with the number of its samples commanded.
    pub plans: HashMap<u64, usize>,
}

/// Panics unless the robot was commanded, in order and without a gap in `seq`, exactly the
/// setpoints received, and every streamed plan's samples `0..=last` once each. Robot cycles
/// without a command are counted, not refused (see [`CommandedSummary::cycles_without`]).
pub fn check_commanded(
    received: &[RecordedSetpoint],
    commanded: &[CommandedSetpoint],
    arm: &str,
) -> CommandedSummary {
    let by_seq: HashMap<u64, &RecordedSetpoint> = received.iter().map(|r| (r.seq, r)).collect();
    assert!(
        !commanded.is_empty(),
        "{arm}: the robot was commanded nothing"
    );
    let mut cycles_without = 0;
    for w in commanded.windows(2) {
        assert!(
            w[1].seq == w[0].seq + 1,
            "{arm}: setpoint {} followed by {} at the robot (dropped, repeated or skipped)",
            w[0].seq,
            w[1].seq
        );
        cycles_without += w[1].tick - w[0].tick - 1;
    }
    let mut plans: HashMap<u64, Vec<u32>> = HashMap::new();
    for c in commanded {
        let r = by_seq
            .get(&c.seq)
            .unwrap_or_else(|| panic!("{arm}: commanded seq {} was never received", c.seq));
        assert_eq!(r.q, c.q, "{arm}: seq {} sent as received", c.seq);
        if r.plan_id != 0 {
            plans.entry(r.plan_id).or_default().push(r.sample);
        }
    }
    assert!(!plans.is_empty(), "{arm}: no plan was streamed");
    let mut lengths = HashMap::new();
    for (plan, got) in &plans {
        let last = received
            .iter()
            .filter(|r| r.plan_id == *plan)
            .map(|r| r.sample)
            .max()
            .unwrap_or(0);
        assert_eq!(
            got,
            &(0..=last).collect::<Vec<_>>(),
            "{arm}: plan {plan}'s verified samples at the robot"
        );
        lengths.insert(*plan, got.len());
    }
    let summary = CommandedSummary {
        commanded: commanded.len(),
        cycles: commanded[commanded.len() - 1].tick - commanded[0].tick + 1,
        cycles_without,
        plans: lengths,
    };
    eprintln!("{arm}: {summary:?}");
    summary
}
