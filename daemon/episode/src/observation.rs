//! What the episode decides on: the settled bag metrics and the gripper distance, and how they
//! compare with the targets.
//!
//! **Undefined metrics.** Perception leaves a metric undefined when it cannot be computed: the
//! rim is degenerate (fewer than three hull vertices: the rim is pressed shut or hidden) or
//! collinear (no elongation), or the frames carried too few points. The decision rules treat an
//! undefined area or volume as **not at its target** — the bag cannot be shown to be open — so
//! the dynamic stage flings again, and a refinement step after which the bag cannot be shown to
//! be open is reversed (the primary objectives are not traded for roundness). An undefined
//! elongation gives a refinement no direction: the episode ends with
//! [`crate::Outcome::ElongationUndefined`] instead of guessing one. Each case is visible in the
//! [`Verdicts`] of the decision record.

use serde::{Deserialize, Serialize};

use crate::error::ObservationError;
use crate::settings::EpisodeSettings;

/// The settled state of the bag after an action (or before the first).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Rim alpha-shape area / the demonstration's (None: undefined).
    pub area_ratio: Option<f64>,
    /// Convex-hull volume / the demonstration's (None: undefined).
    pub volume_ratio: Option<f64>,
    /// The paper's directed elongation E (< 1: elongated along the robot x axis; None: undefined).
    pub elongation: Option<f64>,
    /// Distance between the two TCPs along the world x axis (m), from FK of the arms' commanded
    /// joints.
    pub gripper_distance_m: f64,
}

impl Observation {
    /// Checks the numbers are usable: finite, and the metrics non-negative.
    pub fn validate(&self) -> Result<(), ObservationError> {
        for (field, value) in [
            ("area_ratio", self.area_ratio),
            ("volume_ratio", self.volume_ratio),
            ("elongation", self.elongation),
        ] {
            if let Some(value) = value {
                if !value.is_finite() {
                    return Err(ObservationError::NotFinite { field, value });
                }
                if value < 0.0 {
                    return Err(ObservationError::Negative { field, value });
                }
            }
        }
        if !self.gripper_distance_m.is_finite() {
            return Err(ObservationError::NotFinite {
                field: "gripper_distance_m",
                value: self.gripper_distance_m,
            });
        }
        Ok(())
    }
}

/// One metric against its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetCheck {
    /// At or above the target.
    Met,
    /// Below the target.
    Below,
    /// Perception could not compute it: counts as not met (module docs).
    Undefined,
}

impl TargetCheck {
    fn of(value: Option<f64>, target: f64) -> TargetCheck {
        match value {
            None => TargetCheck::Undefined,
            Some(v) if v >= target => TargetCheck::Met,
            Some(_) => TargetCheck::Below,
        }
    }
}

/// The elongation against the tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ElongationCheck {
    /// |1 − E| ≤ tolerance.
    Round,
    /// E < 1 − tolerance: the opening is stretched along the robot x axis (the grippers' axis):
    /// bring the grippers closer.
    AlongX,
    /// E > 1 + tolerance: stretched along y: move the grippers apart.
    AlongY,
    /// Perception could not compute E.
    Undefined,
}

/// How an observation compares with the targets: what every decision is based on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Verdicts {
    /// Area ratio against `open_area_ratio`.
    pub area: TargetCheck,
    /// Volume ratio against `open_volume_ratio`.
    pub volume: TargetCheck,
    /// Both met.
    pub open: bool,
    /// Elongation against `elongation_tolerance`.
    pub elongation: ElongationCheck,
}

impl Verdicts {
    /// Compares `obs` with the targets of `settings` (`obs` is expected to be validated).
    pub fn of(obs: &Observation, settings: &EpisodeSettings) -> Verdicts {
        let area = TargetCheck::of(obs.area_ratio, settings.open_area_ratio);
        let volume = TargetCheck::of(obs.volume_ratio, settings.open_volume_ratio);
        let tol = settings.elongation_tolerance;
        let elongation = match obs.elongation {
            None => ElongationCheck::Undefined,
            Some(e) if (1.0 - e).abs() <= tol => ElongationCheck::Round,
            Some(e) if e < 1.0 => ElongationCheck::AlongX,
            Some(_) => ElongationCheck::AlongY,
        };
        Verdicts {
            area,
            volume,
            open: area == TargetCheck::Met && volume == TargetCheck::Met,
            elongation,
        }
    }
}
