//! The paper's experiment protocol (section VI): which episodes make up an experiment run.

use bilbo_config::Method;
use bilbo_episode::Mode;
use bilbo_surrogate::InitialState;
use serde::Serialize;

/// The paper's three experiments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Experiment {
    /// §VI-A: the dynamic primitive alone, learned with each constrained DMP, on bags A–C in
    /// both initial states (at most 10 flings).
    FlingOnly,
    /// §VI-B: the refinement motion alone on bag A in the hard state (at most 20 steps, stepping
    /// back from the distance limits).
    RefineOnly,
    /// §VI-C: BILBO (fling until open, then refinement; 20 actions in all) with Opt-DMP on bags
    /// A–E in the hard state.
    Bilbo,
}

impl Experiment {
    /// All three, in the paper's order.
    pub const ALL: [Experiment; 3] = [
        Experiment::FlingOnly,
        Experiment::RefineOnly,
        Experiment::Bilbo,
    ];

    /// `fling_only`, `refine_only`, `bilbo`.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::FlingOnly => "fling_only",
            Experiment::RefineOnly => "refine_only",
            Experiment::Bilbo => "bilbo",
        }
    }

    /// The episode mode it runs.
    pub fn mode(self) -> Mode {
        match self {
            Experiment::FlingOnly => Mode::DynamicOnly,
            Experiment::RefineOnly => Mode::RefineOnly,
            Experiment::Bilbo => Mode::Bilbo,
        }
    }

    /// A caption for tables and figures.
    pub fn title(self) -> &'static str {
        match self {
            Experiment::FlingOnly => {
                "Experiment 1: the dynamic primitive alone, per constrained DMP"
            }
            Experiment::RefineOnly => "Experiment 2: the refinement motion alone (bag A, hard)",
            Experiment::Bilbo => "Experiment 3: BILBO with Opt-DMP (hard state)",
        }
    }
}

/// One condition of an experiment: every repeat of it runs the same episode on a fresh,
/// differently seeded bag.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Cell {
    /// Its place in [`paper_protocol`]: it seeds the condition's bags, so a condition run alone
    /// (`--only`) sees the same bags as in the whole protocol.
    pub index: usize,
    /// The experiment it belongs to.
    pub experiment: Experiment,
    /// The constrained DMP the fling is learned with (refine-only runs never fling; they carry
    /// Opt-DMP, the daemon's default, for completeness).
    #[serde(serialize_with = "method_name")]
    pub method: Method,
    /// The bag's name.
    pub bag: String,
    /// Its initial state.
    pub state: InitialState,
}

fn method_name<S: serde::Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(m.name())
}

impl Cell {
    /// `fling_only/tau/A/hard`: a stable label, also used in file names.
    pub fn label(&self) -> String {
        format!(
            "{}/{}/{}/{}",
            self.experiment.name(),
            self.method.name(),
            self.bag,
            state_name(self.state)
        )
    }
}

/// `easy` / `hard`.
pub fn state_name(s: InitialState) -> &'static str {
    match s {
        InitialState::Easy => "easy",
        InitialState::Hard => "hard",
    }
}

/// The paper's protocol, in its order: experiment 1 (Opt-, tau- and TC-DMP × bags A, B, C ×
/// easy, hard), experiment 2 (bag A hard), experiment 3 (bags A–E hard).
pub fn paper_protocol() -> Vec<Cell> {
    let cell = |experiment, method, bag: &str, state| Cell {
        index: 0,
        experiment,
        method,
        bag: bag.to_owned(),
        state,
    };
    let mut cells = Vec::new();
    for method in [Method::Opt, Method::Tau, Method::Tc] {
        for bag in ["A", "B", "C"] {
            for state in [InitialState::Easy, InitialState::Hard] {
                cells.push(cell(Experiment::FlingOnly, method, bag, state));
            }
        }
    }
    cells.push(cell(
        Experiment::RefineOnly,
        Method::Opt,
        "A",
        InitialState::Hard,
    ));
    for bag in ["A", "B", "C", "D", "E"] {
        cells.push(cell(
            Experiment::Bilbo,
            Method::Opt,
            bag,
            InitialState::Hard,
        ));
    }
    for (k, c) in cells.iter_mut().enumerate() {
        c.index = k;
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_protocol_has_the_papers_conditions() {
        let cells = paper_protocol();
        let of = |e| cells.iter().filter(|c| c.experiment == e).count();
        assert_eq!(of(Experiment::FlingOnly), 18);
        assert_eq!(of(Experiment::RefineOnly), 1);
        assert_eq!(of(Experiment::Bilbo), 5);
        let labels: std::collections::HashSet<String> = cells.iter().map(Cell::label).collect();
        assert_eq!(labels.len(), cells.len(), "labels are unique");
        assert!(labels.contains("fling_only/tc/C/easy"));
        assert!(labels.contains("bilbo/opt/E/hard"));
        assert!(cells.iter().enumerate().all(|(k, c)| c.index == k));
    }
}
