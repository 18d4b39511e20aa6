//! What the episode is: stored as the MCAP metadata record `bilbo.episode` (key-value strings,
//! shown by Foxglove's metadata panel) at the start of the file.

use std::collections::BTreeMap;

use bilbo_shm_types::{EpisodeMode, InitialState, MethodCode};
use serde::{Deserialize, Serialize};

/// The name of the metadata record.
pub const METADATA_NAME: &str = "bilbo.episode";

/// The targets the episode works towards (paper §V-A defaults 0.6, 0.7, 0.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Targets {
    /// Open: area ratio at least this.
    pub open_area_ratio: f64,
    /// Open: volume ratio at least this.
    pub open_volume_ratio: f64,
    /// Round enough: |1 − E| at most this.
    pub elongation_tolerance: f64,
}

/// The episode a recording is of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeInfo {
    /// The control's episode id (≥ 1).
    pub episode_id: u64,
    /// `bilbo`, `dynamic_only`, `refinement_only` (EpisodeMode names).
    pub mode: String,
    /// The bag profile name.
    pub bag: String,
    /// `easy` or `hard`.
    pub initial_state: String,
    /// The dynamic primitive's method (`opt`, `tau`, `tc`, `none`; `linear` for refinement-only).
    pub method: String,
    /// The action budget.
    pub max_actions: u32,
    /// The targets.
    pub targets: Targets,
    /// When the episode started (CLOCK_MONOTONIC, ns).
    pub start_ns: u64,
    /// Wall-clock start (RFC 3339), if the caller knows it (the library has no clock).
    pub start_utc: Option<String>,
    /// The simulation seed, for simulated runs.
    pub seed: Option<u64>,
    /// The software that ran it (e.g. "bilbo 0.1.0 abc1234").
    pub software: String,
}

impl EpisodeInfo {
    /// An episode with the wire enums' names filled in.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        episode_id: u64,
        mode: EpisodeMode,
        bag: &str,
        initial_state: InitialState,
        method: MethodCode,
        max_actions: u32,
        targets: Targets,
        start_ns: u64,
    ) -> Self {
        EpisodeInfo {
            episode_id,
            mode: mode.name().to_string(),
            bag: bag.to_string(),
            initial_state: initial_state.name().to_string(),
            method: method.name().to_string(),
            max_actions,
            targets,
            start_ns,
            start_utc: None,
            seed: None,
            software: format!("bilbo-recording {}", env!("CARGO_PKG_VERSION")),
        }
    }

    /// The metadata key-values (optional fields only when set).
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: String| {
            m.insert(k.to_string(), v);
        };
        put("episode_id", self.episode_id.to_string());
        put("mode", self.mode.clone());
        put("bag", self.bag.clone());
        put("initial_state", self.initial_state.clone());
        put("method", self.method.clone());
        put("max_actions", self.max_actions.to_string());
        put(
            "targets.open_area_ratio",
            self.targets.open_area_ratio.to_string(),
        );
        put(
            "targets.open_volume_ratio",
            self.targets.open_volume_ratio.to_string(),
        );
        put(
            "targets.elongation_tolerance",
            self.targets.elongation_tolerance.to_string(),
        );
        put("start_ns", self.start_ns.to_string());
        if let Some(s) = &self.start_utc {
            put("start_utc", s.clone());
        }
        if let Some(s) = self.seed {
            put("seed", s.to_string());
        }
        put("software", self.software.clone());
        m
    }

    /// Parses [`EpisodeInfo::to_metadata`]'s output; the error names the key and why.
    pub fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, (String, String)> {
        fn get<'a>(m: &'a BTreeMap<String, String>, k: &str) -> Result<&'a str, (String, String)> {
            m.get(k)
                .map(String::as_str)
                .ok_or_else(|| (k.to_string(), "missing".to_string()))
        }
        fn num<T: std::str::FromStr>(
            m: &BTreeMap<String, String>,
            k: &str,
        ) -> Result<T, (String, String)>
        where
            T::Err: std::fmt::Display,
        {
            let v = get(m, k)?;
            v.parse::<T>()
                .map_err(|e| (k.to_string(), format!("`{v}` is not a number: {e}")))
        }
        Ok(EpisodeInfo {
            episode_id: num(m, "episode_id")?,
            mode: get(m, "mode")?.to_string(),
            bag: get(m, "bag")?.to_string(),
            initial_state: get(m, "initial_state")?.to_string(),
            method: get(m, "method")?.to_string(),
            max_actions: num(m, "max_actions")?,
            targets: Targets {
                open_area_ratio: num(m, "targets.open_area_ratio")?,
                open_volume_ratio: num(m, "targets.open_volume_ratio")?,
                elongation_tolerance: num(m, "targets.elongation_tolerance")?,
            },
            start_ns: num(m, "start_ns")?,
            start_utc: m.get("start_utc").cloned(),
            seed: match m.get("seed") {
                Some(_) => Some(num(m, "seed")?),
                None => None,
            },
            software: get(m, "software")?.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_round_trip_and_errors() {
        let mut i = EpisodeInfo::new(
            3,
            EpisodeMode::Bilbo,
            "C",
            InitialState::Hard,
            MethodCode::Opt,
            20,
            Targets {
                open_area_ratio: 0.6,
                open_volume_ratio: 0.7,
                elongation_tolerance: 0.2,
            },
            123,
        );
        i.seed = Some(7);
        let m = i.to_metadata();
        assert_eq!(m["mode"], "bilbo");
        assert_eq!(EpisodeInfo::from_metadata(&m).unwrap(), i);
        let mut bad = m.clone();
        bad.insert("max_actions".into(), "many".into());
        let (k, why) = EpisodeInfo::from_metadata(&bad).unwrap_err();
        assert_eq!(k, "max_actions");
        assert!(why.contains("many"));
        bad.remove("bag");
        assert_eq!(EpisodeInfo::from_metadata(&bad).unwrap_err().0, "bag");
    }
}
