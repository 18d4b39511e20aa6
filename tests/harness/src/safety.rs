//! The safety invariant, checked on what the arms received (bilbo-arm `--record`) and on what
//! the daemon recorded sending (the episode's MCAP file): every setpoint passes the Franka
//! controller's check of the arm's own limits ([`FciChecker`]: positions, and velocity,
//! acceleration and jerk from backward differences at 1 ms).
//!
//! An arm's record is one file for the arm process's whole life, so it can hold several
//! daemons' streams: a restarted daemon numbers its setpoints from 1 again. Each stream is
//! checked on its own, from rest at its first setpoint — a new daemon starts by holding where
//! the arm is commanded, and the arm itself refuses a stream that does not start there (its
//! start-pose check), so the jump between two streams is never executed. Within a stream the
//! `seq` must increase; a gap (the arm process lost more updates than the setpoint history
//! rebuilds) is filled from the daemon's own recording when that has the missing setpoints;
//! otherwise the check restarts after the gap (three setpoints prime the backward differences,
//! then every one is checked again; positions always are).

use std::collections::HashMap;

use bilbo_config::JointLimits;
use bilbo_shm_types::Joints;
use bilbo_trajectory::{FciChecker, Quantity, Violation};

use crate::stack::RecordedSetpoint;

/// What [`check_received`] found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StreamSummary {
    /// Setpoints received.
    pub received: usize,
    /// Daemon streams (1 + restarts of the daemon seen by this arm).
    pub streams: usize,
    /// Setpoints of plans (`plan_id` ≠ 0).
    pub on_plan: usize,
    /// Missing `seq`s filled from the daemon's recording.
    pub filled: usize,
    /// Missing `seq`s that no recording had (checked across).
    pub unfilled: usize,
}

/// The first violation in `qs`, where `restart[k]` marks a setpoint that follows a gap (the
/// setpoints between were not seen). Its backward differences would mix in the unseen ones, so
/// the check restarts there: the setpoint and the two after it only prime the checker (their
/// velocity, acceleration and jerk need the three before), and from the third on every
/// setpoint is checked again — positions always are.
fn first_violation(
    limits: &JointLimits,
    qs: &[Joints],
    restart: &[bool],
) -> Option<(usize, Violation)> {
    let mut checker: Option<FciChecker<'_>> = None;
    let mut priming = 0usize;
    let mut found = None;
    for (k, q) in qs.iter().enumerate() {
        if restart.get(k).copied().unwrap_or(false) {
            checker = Some(FciChecker::at_rest(limits, q));
            priming = 3;
        }
        let c = checker.get_or_insert_with(|| FciChecker::at_rest(limits, q));
        let primed = priming == 0;
        priming = priming.saturating_sub(1);
        c.step(q, k, true, &mut |v| {
            let derivative = !matches!(v.quantity, Quantity::Position | Quantity::NotFinite);
            if found.is_none() && (primed || !derivative) {
                found = Some((k, v));
            }
        });
        if found.is_some() {
            break;
        }
    }
    found
}

/// Checks everything one arm process received; `sent` are the setpoint sequences the daemon
/// recorded sending to that arm (one per MCAP file of the run; used only to fill gaps, and only
/// a file that agrees with what arrived at every `seq` both have). Err names the stream, the
/// setpoint and the violation.
pub fn check_received(
    record: &[RecordedSetpoint],
    sent: &[Vec<(u64, Joints)>],
    limits: &JointLimits,
    arm: &str,
) -> Result<StreamSummary, String> {
    if record.is_empty() {
        return Err(format!("the {arm} arm received nothing"));
    }
    let mut summary = StreamSummary {
        received: record.len(),
        on_plan: record.iter().filter(|r| r.plan_id != 0).count(),
        ..StreamSummary::default()
    };
    // Split into daemon streams at every seq that goes back.
    let mut streams: Vec<&[RecordedSetpoint]> = Vec::new();
    let mut start = 0;
    for k in 1..record.len() {
        if record[k].seq <= record[k - 1].seq {
            streams.push(&record[start..k]);
            start = k;
        }
    }
    streams.push(&record[start..]);
    summary.streams = streams.len();
    for (n, stream) in streams.iter().enumerate() {
        let lo = stream[0].seq;
        let hi = stream[stream.len() - 1].seq;
        let received: HashMap<u64, &Joints> = stream.iter().map(|r| (r.seq, &r.q)).collect();
        // The recordings of this stream's daemon: they agree with what arrived wherever both
        // have a seq (another daemon's recording has other positions at the same seqs).
        let mut fill: HashMap<u64, Joints> = HashMap::new();
        for file in sent {
            let mut agree = 0usize;
            let mut disagree = 0usize;
            for (seq, q) in file.iter().filter(|(s, _)| (lo..=hi).contains(s)) {
                match received.get(seq) {
                    Some(r) if *r == q => agree += 1,
                    Some(_) => disagree += 1,
                    None => {}
                }
            }
            if agree > 0 && disagree == 0 {
                fill.extend(
                    file.iter()
                        .filter(|(s, _)| (lo..=hi).contains(s) && !received.contains_key(s))
                        .copied(),
                );
            }
        }
        let mut qs: Vec<Joints> = Vec::with_capacity(stream.len());
        let mut restart: Vec<bool> = Vec::with_capacity(stream.len());
        let mut gap = false;
        for w in stream.windows(2) {
            qs.push(w[0].q);
            restart.push(std::mem::take(&mut gap));
            for missing in w[0].seq + 1..w[1].seq {
                match fill.get(&missing) {
                    Some(q) => {
                        qs.push(*q);
                        restart.push(std::mem::take(&mut gap));
                        summary.filled += 1;
                    }
                    None => {
                        summary.unfilled += 1;
                        gap = true;
                    }
                }
            }
        }
        qs.push(stream[stream.len() - 1].q);
        restart.push(gap);
        if let Some((k, v)) = first_violation(limits, &qs, &restart) {
            return Err(format!(
                "the {arm} arm received a setpoint outside its limits: daemon stream {} (seq {}..={}), \
                 setpoint {k} of the stream: {v}",
                n + 1,
                lo,
                hi
            ));
        }
    }
    Ok(summary)
}

/// Checks a sequence the daemon recorded sending to one arm (one episode's MCAP setpoints, in
/// seq order): from rest at its first setpoint, as the episode starts with both arms holding.
/// Across a gap in `seq` (the recorder's ring overflowed) the check restarts (see
/// [`first_violation`]).
pub fn check_sent(sent: &[(u64, Joints)], limits: &JointLimits, what: &str) -> Result<(), String> {
    for w in sent.windows(2) {
        if w[1].0 <= w[0].0 {
            return Err(format!(
                "{what}: setpoint seq {} follows seq {} (out of order)",
                w[1].0, w[0].0
            ));
        }
    }
    let qs: Vec<Joints> = sent.iter().map(|(_, q)| *q).collect();
    let mut restart = vec![false; sent.len()];
    let mut gaps = 0;
    for k in 1..sent.len() {
        if sent[k].0 != sent[k - 1].0 + 1 {
            restart[k] = true;
            gaps += 1;
        }
    }
    match first_violation(limits, &qs, &restart) {
        Some((k, v)) => Err(format!(
            "{what}: setpoint {k} (seq {}) is outside the limits: {v} ({gaps} gap(s) in the \
             recorded seqs, the nearest before it at seq {:?})",
            sent[k].0,
            (1..=k)
                .rev()
                .find(|&i| restart[i])
                .map(|i| (sent[i - 1].0, sent[i].0))
        )),
        None => Ok(()),
    }
}
