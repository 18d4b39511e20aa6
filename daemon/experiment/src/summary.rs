//! The results of a protocol run, condensed per condition the way the paper reports them:
//! how often and after how many actions the bag opened, and how round its opening ended.

use serde::Serialize;

use crate::episode_run::EpisodeResult;
use crate::protocol::{Cell, Experiment, state_name};

/// Mean, standard deviation (population) and range of some values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// How many values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Their population standard deviation.
    pub sd: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
}

impl Spread {
    /// None for no values.
    pub fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        Some(Spread {
            n,
            mean,
            sd: var.sqrt(),
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// One condition over its repeats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellSummary {
    /// The condition.
    pub cell: Cell,
    /// Episodes run.
    pub runs: usize,
    /// Episodes in which the bag was observed open at some decision.
    pub opened: usize,
    /// Episodes that reached the mode's goal.
    pub succeeded: usize,
    /// Episodes aborted by a component failure.
    pub aborted: usize,
    /// Actions to open, over the episodes that opened.
    pub actions_to_open: Option<Spread>,
    /// |1 − E| at the end, over the episodes with a defined final E.
    pub final_delta_elongation: Option<Spread>,
    /// Area ratio at the end.
    pub final_area_ratio: Option<Spread>,
    /// Volume ratio at the end.
    pub final_volume_ratio: Option<Spread>,
    /// Actions executed.
    pub actions: Option<Spread>,
    /// How the episodes ended: (outcome, count), most frequent first.
    pub outcomes: Vec<(String, usize)>,
}

/// Each condition of `results` (in first-seen order) over its repeats.
pub fn summarize(results: &[EpisodeResult]) -> Vec<CellSummary> {
    let mut cells: Vec<&Cell> = Vec::new();
    for r in results {
        if !cells.contains(&&r.cell) {
            cells.push(&r.cell);
        }
    }
    cells
        .into_iter()
        .map(|cell| {
            let runs: Vec<&EpisodeResult> = results.iter().filter(|r| &r.cell == cell).collect();
            let collect = |f: &dyn Fn(&EpisodeResult) -> Option<f64>| -> Option<Spread> {
                Spread::of(&runs.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            let last = |r: &EpisodeResult| r.observations.last().copied();
            let mut outcomes: Vec<(String, usize)> = Vec::new();
            for r in &runs {
                match outcomes.iter_mut().find(|(o, _)| *o == r.outcome) {
                    Some((_, n)) => *n += 1,
                    None => outcomes.push((r.outcome.clone(), 1)),
                }
            }
            outcomes.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
            CellSummary {
                cell: cell.clone(),
                runs: runs.len(),
                opened: runs
                    .iter()
                    .filter(|r| r.opened_after_actions.is_some())
                    .count(),
                succeeded: runs.iter().filter(|r| r.succeeded).count(),
                aborted: runs.iter().filter(|r| r.error.is_some()).count(),
                actions_to_open: collect(&|r| r.opened_after_actions.map(f64::from)),
                final_delta_elongation: collect(&|r| r.final_delta_elongation),
                final_area_ratio: collect(&|r| last(r).and_then(|o| o.area_ratio)),
                final_volume_ratio: collect(&|r| last(r).and_then(|o| o.volume_ratio)),
                actions: collect(&|r| Some(f64::from(r.actions))),
                outcomes,
            }
        })
        .collect()
}

fn mean_sd(s: Option<Spread>, digits: usize) -> String {
    match s {
        Some(s) => format!("{:.digits$} ± {:.digits$}", s.mean, s.sd),
        None => "—".to_owned(),
    }
}

fn actions_cell(s: Option<Spread>) -> String {
    match s {
        Some(s) => format!("{:.1} ± {:.1} ({:.0}–{:.0})", s.mean, s.sd, s.min, s.max),
        None => "—".to_owned(),
    }
}

fn outcomes_cell(c: &CellSummary) -> String {
    c.outcomes
        .iter()
        .map(|(o, n)| format!("{o} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The markdown tables, one per experiment, with the caveat that the bag is a surrogate.
pub fn markdown(summaries: &[CellSummary], repeats: u32, seed: u64) -> String {
    let mut out = String::new();
    out.push_str("# BILBO experiment protocol on the surrogate bag\n\n");
    out.push_str(
        "**Simulated.** Every bag here is `bilbo-surrogate`'s seeded state model, not a physics \
         simulation and not a real bag: its response to a fling was calibrated so that a fast, \
         hard fling opens it more than a slow one. These tables show that the whole pipeline \
         (planner, perception, episode logic) runs the paper's protocol end to end and how the \
         methods compare *on the surrogate*; they are not evidence about real bags.\n\n",
    );
    out.push_str(&format!(
        "{repeats} repeat(s) per condition, seed {seed}. \"Opened\": area ≥ target and volume ≥ \
         target at a settled observation; actions to open counted over the runs that opened \
         (mean ± sd, range); |1 − E| at the episode's last observation.\n\n"
    ));
    for experiment in Experiment::ALL {
        let rows: Vec<&CellSummary> = summaries
            .iter()
            .filter(|s| s.cell.experiment == experiment)
            .collect();
        if rows.is_empty() {
            continue;
        }
        out.push_str(&format!("## {}\n\n", experiment.title()));
        out.push_str(
            "| method | bag | state | opened | actions to open | final area | final volume | \
             final \\|1 − E\\| | actions | outcomes |\n",
        );
        out.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
        for s in rows {
            out.push_str(&format!(
                "| {} | {} | {} | {}/{} | {} | {} | {} | {} | {} | {} |\n",
                s.cell.method.name(),
                s.cell.bag,
                state_name(s.cell.state),
                s.opened,
                s.runs,
                actions_cell(s.actions_to_open),
                mean_sd(s.final_area_ratio, 2),
                mean_sd(s.final_volume_ratio, 2),
                mean_sd(s.final_delta_elongation, 3),
                mean_sd(s.actions, 1),
                outcomes_cell(s),
            ));
        }
        out.push('\n');
    }
    out
}

/// One CSV row per episode (for a spreadsheet or a notebook).
pub fn episodes_csv(results: &[EpisodeResult]) -> String {
    let mut out = String::from(
        "experiment,method,bag,state,repeat,seed,outcome,succeeded,actions,flings,\
         opened_after_actions,final_area_ratio,final_volume_ratio,final_elongation,\
         final_delta_elongation,simulated_s,error\n",
    );
    let opt = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:.6}"));
    for r in results {
        let last = r.observations.last();
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},\"{}\"\n",
            r.cell.experiment.name(),
            r.cell.method.name(),
            r.cell.bag,
            state_name(r.cell.state),
            r.repeat,
            r.seed,
            r.outcome,
            r.succeeded,
            r.actions,
            r.flings,
            r.opened_after_actions
                .map_or_else(String::new, |n| n.to_string()),
            opt(last.and_then(|o| o.area_ratio)),
            opt(last.and_then(|o| o.volume_ratio)),
            opt(last.and_then(|o| o.elongation)),
            opt(r.final_delta_elongation),
            r.simulated_s,
            r.error.as_deref().unwrap_or("").replace('"', "'"),
        ));
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn spread_of_known_values() {
        let s = Spread::of(&[1.0, 2.0, 3.0, 6.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max), (4, 3.0, 1.0, 6.0));
        assert!((s.sd - 3.5f64.sqrt()).abs() < 1e-12);
        assert!(Spread::of(&[]).is_none());
    }
}
