//! What a robot was commanded (`bilbo-arm --record-commanded`) against the verified setpoints
//! its arm received (`--record`): every verified sample exactly once, in order, bit for bit,
//! one per robot cycle.

use std::collections::HashMap;
use std::path::Path;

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
    let lengths = each_plan_complete(received, &plans, &HashMap::new(), arm);
    let summary = CommandedSummary {
        commanded: commanded.len(),
        cycles: commanded[commanded.len() - 1].tick - commanded[0].tick + 1,
        cycles_without,
        plans: lengths,
    };
    eprintln!("{arm}: {summary:?}");
    summary
}

/// Panics unless every plan in `plans` (its samples at the robot, commanded or extrapolated
/// over) is its samples `0..=last` once each, in order; returns each plan's number of samples commanded
/// (less those in `passed`).
fn each_plan_complete(
    received: &[RecordedSetpoint],
    plans: &HashMap<u64, Vec<u32>>,
    passed: &HashMap<u64, usize>,
    arm: &str,
) -> HashMap<u64, usize> {
    assert!(!plans.is_empty(), "{arm}: no plan was streamed");
    let mut lengths = HashMap::new();
    for (plan, got) in plans.iter() {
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
        lengths.insert(*plan, got.len() - passed.get(plan).copied().unwrap_or(0));
    }
    lengths
}

/// One rejoin as `bilbo-arm` recorded it (next to `--record-commanded`, extension
/// `rejoins.csv`): after `missed` robot cycles without a command, the verified samples from
/// `seq` on were sent with a correction over `window` samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RejoinRecord {
    /// The first sample of the join (the daemon's numbering).
    pub seq: u64,
    /// The arm's cycle.
    pub tick: u64,
    /// Robot cycles without a command before it.
    pub missed: u64,
    /// Samples sent corrected.
    pub window: u64,
    /// 0 verified, 1 no history, 2 not verified.
    pub outcome: u8,
}

/// Reads the rejoins recorded next to the `--record-commanded` file `commanded` (none when the
/// file does not exist: the sim backend writes none).
pub fn read_rejoins(commanded: &Path) -> Vec<RejoinRecord> {
    let path = commanded.with_extension("rejoins.csv");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .map(|line| {
            let f: Vec<u64> = line
                .split(',')
                .map(|v| {
                    v.parse()
                        .unwrap_or_else(|e| panic!("{}: {line:?}: {e}", path.display()))
                })
                .collect();
            assert_eq!(f.len(), 5, "{}: {line:?}", path.display());
            RejoinRecord {
                seq: f[0],
                tick: f[1],
                missed: f[2],
                window: f[3],
                outcome: u8::try_from(f[4]).unwrap_or(u8::MAX),
            }
        })
        .collect()
}

/// What [`check_commanded_rejoined`] found besides [`CommandedSummary`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RejoinSummary {
    /// The checks of [`check_commanded`], where they apply.
    pub commanded: CommandedSummary,
    /// Runs of robot cycles without a command (each followed by a rejoin).
    pub runs: usize,
    /// Verified samples the robot extrapolated over (one per cycle without a command).
    pub passed_over: u64,
    /// Rejoins that sent the next samples as they are.
    pub as_is: usize,
    /// Verified samples sent corrected.
    pub corrected: u64,
}

/// [`check_commanded`] for a robot that may lose cycles (an arm loop that ran late on a machine
/// without PREEMPT_RT): panics unless every command is the verified setpoint received, bit for
/// bit, in order and without a repeat, except
/// - a run of robot cycles without a command passes over exactly the samples due in those
///   cycles (the robot extrapolated them), and
/// - the command after such a run starts a rejoin that `bilbo-arm` verified from the robot's
///   extrapolation (outcome 0), whose `window` samples are sent corrected.
///
/// A gap anywhere else, a rejoin that did not verify, a corrected sample outside a window, or
/// a rejoin without a gap before it, fails.
pub fn check_commanded_rejoined(
    received: &[RecordedSetpoint],
    commanded: &[CommandedSetpoint],
    rejoins: &[RejoinRecord],
    arm: &str,
) -> RejoinSummary {
    let by_seq: HashMap<u64, &RecordedSetpoint> = received.iter().map(|r| (r.seq, r)).collect();
    let joins: HashMap<u64, &RejoinRecord> = rejoins.iter().map(|r| (r.seq, r)).collect();
    assert!(
        !commanded.is_empty(),
        "{arm}: the robot was commanded nothing"
    );
    for r in rejoins {
        assert_eq!(
            r.outcome, 0,
            "{arm}: a rejoin at seq {} (after {} cycles without a command) did not verify",
            r.seq, r.missed
        );
    }
    let (mut cycles_without, mut runs, mut passed_over) = (0, 0, 0);
    let as_is = rejoins.iter().filter(|j| j.window == 0).count();
    let corrected = rejoins.iter().map(|j| j.window).sum();
    for w in commanded.windows(2) {
        let (seq_gap, tick_gap) = (w[1].seq - w[0].seq, w[1].tick - w[0].tick);
        assert!(
            w[1].seq > w[0].seq,
            "{arm}: setpoint {} followed by {} at the robot (repeated or out of order)",
            w[0].seq,
            w[1].seq
        );
        if seq_gap == 1 {
            assert!(
                !joins.contains_key(&w[1].seq),
                "{arm}: a rejoin at seq {} without cycles missed before it",
                w[1].seq
            );
        } else {
            assert_eq!(
                seq_gap, tick_gap,
                "{arm}: setpoint {} at cycle {} followed by {} at cycle {}: samples passed over \
                 that were not the robot's cycles without a command",
                w[0].seq, w[0].tick, w[1].seq, w[1].tick
            );
            let join = joins.get(&w[1].seq).unwrap_or_else(|| {
                panic!(
                    "{arm}: {} robot cycles without a command before seq {}, and no rejoin",
                    tick_gap - 1,
                    w[1].seq
                )
            });
            assert_eq!(join.missed, tick_gap - 1, "{arm}: {join:?}");
            runs += 1;
            passed_over += seq_gap - 1;
        }
        cycles_without += tick_gap - 1;
    }
    let mut plans: HashMap<u64, Vec<u32>> = HashMap::new();
    let mut passed: HashMap<u64, usize> = HashMap::new();
    for c in commanded {
        let r = by_seq
            .get(&c.seq)
            .unwrap_or_else(|| panic!("{arm}: commanded seq {} was never received", c.seq));
        let in_window = rejoins
            .iter()
            .any(|j| c.seq >= j.seq && c.seq < j.seq + j.window);
        if !in_window {
            assert_eq!(r.q, c.q, "{arm}: seq {} sent as received", c.seq);
        }
        if r.plan_id != 0 {
            plans.entry(r.plan_id).or_default().push(r.sample);
        }
    }
    // Which verified samples of each plan the robot extrapolated over.
    for w in commanded.windows(2) {
        for seq in w[0].seq + 1..w[1].seq {
            if let Some(r) = by_seq.get(&seq)
                && r.plan_id != 0
            {
                *passed.entry(r.plan_id).or_default() += 1;
                plans.entry(r.plan_id).or_default().push(r.sample);
            }
        }
    }
    // In seq order, the commanded and the passed-over samples interleave.
    for got in plans.values_mut() {
        got.sort_unstable();
    }
    let lengths = each_plan_complete(received, &plans, &passed, arm);
    let summary = RejoinSummary {
        commanded: CommandedSummary {
            commanded: commanded.len(),
            cycles: commanded[commanded.len() - 1].tick - commanded[0].tick + 1,
            cycles_without,
            plans: lengths,
        },
        runs,
        passed_over,
        as_is,
        corrected,
    };
    eprintln!("{arm}: {summary:?}");
    summary
}
