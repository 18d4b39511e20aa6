//! What a report says about one recording: the episode, its per-action metrics, the checks of
//! its setpoints against the limits.

use std::path::PathBuf;

use bilbo_config::{BilboConfig, JointLimits};
use bilbo_trajectory::verify::{Quantity as VerifyQuantity, RestTolerance, verify};

use crate::reader::{ReadWarning, Recording};
use crate::records::{Observation, Targets};

/// The bag metrics after each action: index 0 is the initial state, index k the state after
/// k actions. `None` where there was no (defined) measurement.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PerAction {
    /// Area ratio.
    pub area_ratio: Vec<Option<f64>>,
    /// Volume ratio.
    pub volume_ratio: Vec<Option<f64>>,
    /// |1 − E|.
    pub delta_elongation: Vec<Option<f64>>,
    /// What was decided at each index (empty when unknown).
    pub decisions: Vec<String>,
}

impl PerAction {
    /// Number of indices (actions + 1 when the initial state was measured).
    pub fn len(&self) -> usize {
        self.area_ratio.len()
    }

    /// No measurement at all.
    pub fn is_empty(&self) -> bool {
        self.area_ratio.is_empty()
    }

    fn set(&mut self, k: usize, o: &Observation, decision: &str) {
        if self.len() <= k {
            self.area_ratio.resize(k + 1, None);
            self.volume_ratio.resize(k + 1, None);
            self.delta_elongation.resize(k + 1, None);
            self.decisions.resize(k + 1, String::new());
        }
        self.area_ratio[k] = o.area_ratio.filter(|v| v.is_finite());
        self.volume_ratio[k] = o.volume_ratio.filter(|v| v.is_finite());
        self.delta_elongation[k] = o.delta_elongation().filter(|v| v.is_finite());
        if !decision.is_empty() {
            if !self.decisions[k].is_empty() {
                self.decisions[k].push_str(", ");
            }
            self.decisions[k].push_str(decision);
        }
    }
}

/// One arm's setpoints checked against its limits, as FCI would check them.
#[derive(Debug, Clone, PartialEq)]
pub struct SetpointCheck {
    /// Setpoints recorded.
    pub samples: usize,
    /// Ticks missing between consecutive setpoints (jumps of `seq`).
    pub missed_ticks: u64,
    /// The limits checked against.
    pub limits: String,
    /// The first violation of a position, velocity, acceleration or jerk limit, in words.
    pub first_violation: Option<String>,
    /// Largest |value| / limit over the recorded samples, joints and quantities (NaN if a
    /// setpoint was not finite).
    pub peak_ratio: f64,
}

/// One episode in a report.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSummary {
    /// The recording.
    pub path: PathBuf,
    /// The episode id, if the recording says.
    pub episode_id: Option<u64>,
    /// Mode, bag, initial state and method (`?` where the recording does not say).
    pub mode: String,
    /// Bag.
    pub bag: String,
    /// Initial state.
    pub state: String,
    /// Method.
    pub method: String,
    /// The targets used (episode metadata, else the configuration's perception thresholds).
    pub targets: Option<Targets>,
    /// Actions done (the outcome's count, else the last decision's).
    pub actions: u32,
    /// `succeeded`, `failed`, `aborted`, or `unfinished` (no outcome recorded).
    pub outcome: String,
    /// The outcome's reason.
    pub reason: String,
    /// The first index at which area and volume were both at their targets.
    pub actions_to_open: Option<u32>,
    /// Metrics per action.
    pub per_action: PerAction,
    /// Faults recorded (`source: code` each).
    pub faults: Vec<String>,
    /// The file ended with its footer.
    pub complete: bool,
    /// Reading warnings.
    pub warnings: Vec<String>,
    /// Setpoint checks (left, right), when the configuration is known.
    pub setpoints: [Option<SetpointCheck>; 2],
}

impl EpisodeSummary {
    /// Final area ratio (last defined).
    pub fn final_area_ratio(&self) -> Option<f64> {
        last(&self.per_action.area_ratio)
    }

    /// Final volume ratio (last defined).
    pub fn final_volume_ratio(&self) -> Option<f64> {
        last(&self.per_action.volume_ratio)
    }

    /// Final |1 − E| (last defined).
    pub fn final_delta_elongation(&self) -> Option<f64> {
        last(&self.per_action.delta_elongation)
    }

    /// "method / bag / state" (and the mode when it is not bilbo), the grouping key.
    pub fn group(&self) -> String {
        format!(
            "{} / {} / {} / {}",
            self.mode, self.method, self.bag, self.state
        )
    }
}

fn last(v: &[Option<f64>]) -> Option<f64> {
    v.iter().rev().find_map(|x| *x)
}

/// The metrics per action: from the decisions (each made on the observation after
/// `actions_done` actions); a recording without decisions falls back to the metrics snapshots
/// of its events, taken in order as indices 0, 1, 2…
pub fn per_action(rec: &Recording) -> PerAction {
    let mut out = PerAction::default();
    let mut any = false;
    for d in rec.decisions() {
        any = true;
        out.set(d.actions_done as usize, &d.observation, &d.action);
    }
    if !any {
        let snapshots = rec.events.iter().filter_map(|e| e.metrics.as_ref());
        for (k, m) in snapshots.enumerate() {
            let o = Observation {
                area_ratio: m.area_ratio,
                volume_ratio: m.volume_ratio,
                elongation: m.elongation,
                gripper_distance_m: None,
            };
            out.set(k, &o, "");
        }
    }
    out
}

/// Checks one arm's recorded setpoints against `limits` (positions differentiated at 1 ms, as
/// FCI does; an end "not at rest" is reported as such: the recording may stop mid-motion).
pub fn check_setpoints(rec: &Recording, arm: usize, limits: &JointLimits) -> SetpointCheck {
    let sp = &rec.setpoints[arm];
    let positions: Vec<[f64; 7]> = sp.iter().map(|s| s.q).collect();
    let missed_ticks = sp
        .windows(2)
        .map(|w| w[1].seq.saturating_sub(w[0].seq).saturating_sub(1))
        .sum();
    let v = verify(&positions, limits, RestTolerance::default(), None);
    // The verifier's peaks include the hold it appends after the last sample, which for a
    // recording that stops mid-motion is a jump; the peaks reported are the recorded samples'.
    let peak_ratio = recorded_peak_ratio(&positions, limits);
    let first_violation = v.first_violation.map(|x| match x.quantity {
        VerifyQuantity::EndVelocity | VerifyQuantity::EndAcceleration => {
            format!("not at rest at the last setpoint ({x})")
        }
        _ => x.to_string(),
    });
    SetpointCheck {
        samples: sp.len(),
        missed_ticks,
        limits: limits.name.clone(),
        first_violation,
        peak_ratio,
    }
}

/// Largest |value| / limit of the recorded samples themselves: position as the fraction of the
/// half-range from the centre (1 = on a limit), velocity against the box and the FR3 curve,
/// acceleration and jerk against their boxes (backward differences at 1 ms, from rest).
fn recorded_peak_ratio(positions: &[[f64; 7]], limits: &JointLimits) -> f64 {
    let [v, a, jerk] = bilbo_plots::joint_limits::derivatives(positions);
    let mut peak = 0.0f64;
    for k in 0..positions.len() {
        for j in 0..7 {
            let q = positions[k][j];
            let half = 0.5 * (limits.q_max[j] - limits.q_min[j]);
            let centre = 0.5 * (limits.q_max[j] + limits.q_min[j]);
            let vel_limit = if v[k][j] >= 0.0 {
                limits.velocity_upper(j, q)
            } else {
                -limits.velocity_lower(j, q)
            };
            for r in [
                (q - centre).abs() / half,
                v[k][j].abs() / vel_limit,
                a[k][j].abs() / limits.ddq_max[j],
                jerk[k][j].abs() / limits.dddq_max[j],
            ] {
                if r.is_nan() {
                    return f64::NAN;
                }
                peak = peak.max(r);
            }
        }
    }
    peak
}

/// Summarises one recording; `config` is the configuration stored in it, if it had one.
pub fn summarise(rec: &Recording, config: Option<&BilboConfig>) -> EpisodeSummary {
    let per_action = per_action(rec);
    let info = rec.info.as_ref();
    let targets = info.map(|i| i.targets).or_else(|| {
        config.map(|c| Targets {
            open_area_ratio: c.perception.metrics.open_area_ratio,
            open_volume_ratio: c.perception.metrics.open_volume_ratio,
            elongation_tolerance: c.perception.metrics.elongation_tolerance,
        })
    });
    let actions_to_open = targets.and_then(|t| {
        (0..per_action.len()).find_map(|k| {
            let open = per_action.area_ratio[k].is_some_and(|a| a >= t.open_area_ratio)
                && per_action.volume_ratio[k].is_some_and(|v| v >= t.open_volume_ratio);
            open.then_some(k as u32)
        })
    });
    let outcome = rec.outcome();
    let actions = outcome
        .map(|o| o.actions)
        .unwrap_or_else(|| rec.decisions().map(|d| d.actions_done).max().unwrap_or(0));
    let q = |s: Option<&str>| s.unwrap_or("?").to_string();
    let setpoints = match config {
        Some(c) => {
            let (l, r) = c.arm_limits();
            [
                (!rec.setpoints[0].is_empty()).then(|| check_setpoints(rec, 0, &l)),
                (!rec.setpoints[1].is_empty()).then(|| check_setpoints(rec, 1, &r)),
            ]
        }
        None => [None, None],
    };
    EpisodeSummary {
        path: rec.path.clone(),
        episode_id: info.map(|i| i.episode_id),
        mode: q(info.map(|i| i.mode.as_str())),
        bag: q(info.map(|i| i.bag.as_str())),
        state: q(info.map(|i| i.initial_state.as_str())),
        method: q(info.map(|i| i.method.as_str())),
        targets,
        actions,
        outcome: outcome
            .map(|o| o.result.name().to_string())
            .unwrap_or_else(|| "unfinished".into()),
        reason: outcome.map(|o| o.reason.clone()).unwrap_or_default(),
        actions_to_open,
        per_action,
        faults: rec
            .faults
            .iter()
            .map(|f| format!("{}: {}", f.source, f.code))
            .collect(),
        complete: rec.complete,
        warnings: rec.warnings.iter().map(ReadWarning::to_string).collect(),
        setpoints,
    }
}
