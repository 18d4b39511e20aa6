//! The three schemes of the paper's experiments, and the two stages an episode goes through.

use serde::{Deserialize, Serialize};

use crate::settings::EpisodeSettings;

/// Which of the paper's experiment schemes an episode runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// §V-B: repeat the dynamic primitive (the fling) until the bag is open, at most
    /// `max_actions_dynamic_only` flings.
    DynamicOnly,
    /// §V-C: refinement steps alone, at most `max_actions_refine_only`; a step that would leave
    /// the gripper-distance range is taken in the opposite direction instead (so the run keeps
    /// adjusting the bag rather than stopping), and the run ends when the bag is open.
    RefineOnly,
    /// §V-D, BILBO: fling until open, then refine until round, `max_actions_bilbo` actions in all.
    Bilbo,
}

impl Mode {
    /// All modes, for listings and messages.
    pub const ALL: [Mode; 3] = [Mode::DynamicOnly, Mode::RefineOnly, Mode::Bilbo];

    /// The configuration / serde name (`dynamic_only`, `refine_only`, `bilbo`).
    pub fn name(self) -> &'static str {
        match self {
            Mode::DynamicOnly => "dynamic_only",
            Mode::RefineOnly => "refine_only",
            Mode::Bilbo => "bilbo",
        }
    }

    /// Parses [`Mode::name`]; the CLI's dashed spelling (`dynamic-only`, `refine-only`) is
    /// accepted too.
    pub fn from_name(name: &str) -> Option<Mode> {
        let name = name.replace('-', "_");
        Mode::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The action budget of this mode.
    pub fn budget(self, settings: &EpisodeSettings) -> u32 {
        match self {
            Mode::DynamicOnly => settings.max_actions_dynamic_only,
            Mode::RefineOnly => settings.max_actions_refine_only,
            Mode::Bilbo => settings.max_actions_bilbo,
        }
    }

    /// The stage the episode starts in.
    pub fn first_stage(self) -> Stage {
        match self {
            Mode::DynamicOnly | Mode::Bilbo => Stage::Dynamic,
            Mode::RefineOnly => Stage::Refinement,
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which primitive the episode is using.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// The dynamic primitive (fling) until the bag is open.
    Dynamic,
    /// Quasi-static refinement of the gripper distance until the opening is round.
    Refinement,
}

impl Stage {
    /// `dynamic` / `refinement`.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Dynamic => "dynamic",
            Stage::Refinement => "refinement",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
