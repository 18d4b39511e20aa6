//! The paper's result figures (Figs. fling_only, refine_only, full_AC) for a protocol run: area
//! ratio, volume ratio and ΔElongation = |1 − E| per action, the mean over the repeats of each
//! condition with a ± one standard deviation band, against the targets.
//!
//! As in the paper, a run that ended before the budget is padded with its final values, so
//! every line spans the whole budget and a run that succeeded early keeps counting at its final
//! state.

use bilbo_config::BilboConfig;
use bilbo_plots::{ActionSeries, MetricPanel, TargetSide, action_metrics_svg};

use crate::episode_run::{EpisodeResult, ObservationPoint};
use crate::protocol::{Cell, Experiment, state_name};

/// One figure: its file name and SVG.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name (`fling_only-A-hard.svg`).
    pub file_name: String,
    /// The SVG document.
    pub svg: String,
}

/// A metric of an observation.
type Pick = fn(&ObservationPoint) -> Option<f64>;

const METRICS: [(&str, Pick); 3] = [
    ("area ratio", |o| o.area_ratio),
    ("volume ratio", |o| o.volume_ratio),
    ("ΔElongation |1 − E|", |o| {
        o.elongation.map(|e| (1.0 - e).abs())
    }),
];

/// The value of `pick` after each of 0..=budget actions, the last observation repeated past the
/// end of the run.
fn padded(run: &EpisodeResult, pick: Pick, budget: u32) -> Vec<Option<f64>> {
    let mut values = Vec::with_capacity(budget as usize + 1);
    let mut last = None;
    let mut obs = run.observations.iter().peekable();
    for k in 0..=budget {
        while let Some(o) = obs.next_if(|o| o.actions_before <= k) {
            last = pick(o);
        }
        values.push(last);
    }
    values
}

/// A line per action index: the mean, and its ± sd band.
struct MeanBand {
    mean: Vec<Option<f64>>,
    band: Vec<Option<(f64, f64)>>,
}

/// Mean and ± sd band per action index over the runs with a value there.
fn mean_band(runs: &[&EpisodeResult], pick: Pick, budget: u32) -> MeanBand {
    let per_run: Vec<Vec<Option<f64>>> = runs.iter().map(|r| padded(r, pick, budget)).collect();
    let mut mean = Vec::new();
    let mut band = Vec::new();
    for k in 0..=budget as usize {
        let v: Vec<f64> = per_run.iter().filter_map(|r| r[k]).collect();
        match crate::summary::Spread::of(&v) {
            Some(s) => {
                mean.push(Some(s.mean));
                band.push(Some((s.mean - s.sd, s.mean + s.sd)));
            }
            None => {
                mean.push(None);
                band.push(None);
            }
        }
    }
    MeanBand { mean, band }
}

/// The conditions of one figure and its title.
struct Group<'a> {
    file_name: String,
    title: String,
    cells: Vec<&'a Cell>,
    /// How a condition is named in the legend.
    label: fn(&Cell) -> String,
}

fn groups(results: &[EpisodeResult]) -> Vec<Group<'_>> {
    let mut cells: Vec<&Cell> = Vec::new();
    for r in results {
        if !cells.contains(&&r.cell) {
            cells.push(&r.cell);
        }
    }
    let mut out: Vec<Group<'_>> = Vec::new();
    for cell in cells {
        let (file_name, title, label): (String, String, fn(&Cell) -> String) = match cell.experiment
        {
            // Experiment 1: one figure per bag and state, a line per method.
            Experiment::FlingOnly => (
                format!("fling_only-{}-{}.svg", cell.bag, state_name(cell.state)),
                format!(
                    "Fling only, bag {} {} (surrogate bag, simulated)",
                    cell.bag,
                    state_name(cell.state)
                ),
                |c| c.method.name().to_owned(),
            ),
            Experiment::RefineOnly => (
                "refine_only.svg".to_owned(),
                "Refinement only (surrogate bag, simulated)".to_owned(),
                |c| format!("bag {} {}", c.bag, state_name(c.state)),
            ),
            Experiment::Bilbo => (
                "bilbo.svg".to_owned(),
                "BILBO, Opt-DMP, hard state (surrogate bag, simulated)".to_owned(),
                |c| format!("bag {}", c.bag),
            ),
        };
        match out.iter_mut().find(|g| g.file_name == file_name) {
            Some(g) => g.cells.push(cell),
            None => out.push(Group {
                file_name,
                title,
                cells: vec![cell],
                label,
            }),
        }
    }
    out
}

/// Every figure of `results`.
///
/// # Errors
/// The plotting library's drawing error, as text.
pub fn figures(results: &[EpisodeResult], config: &BilboConfig) -> Result<Vec<Figure>, String> {
    let s = &config.episode;
    let targets = [
        Some((s.open_area_ratio, TargetSide::AtLeast)),
        Some((s.open_volume_ratio, TargetSide::AtLeast)),
        Some((s.elongation_tolerance, TargetSide::AtMost)),
    ];
    let mut out = Vec::new();
    for group in groups(results) {
        let budget = group
            .cells
            .iter()
            .map(|c| c.experiment.mode().budget(s))
            .max()
            .unwrap_or(0);
        let labels: Vec<String> = group.cells.iter().map(|c| (group.label)(c)).collect();
        // [metric][cell] → (mean, band)
        let lines: Vec<Vec<MeanBand>> = METRICS
            .iter()
            .map(|(_, pick)| {
                group
                    .cells
                    .iter()
                    .map(|cell| {
                        let runs: Vec<&EpisodeResult> =
                            results.iter().filter(|r| &r.cell == *cell).collect();
                        mean_band(&runs, *pick, budget)
                    })
                    .collect()
            })
            .collect();
        let series: Vec<Vec<ActionSeries<'_>>> = lines
            .iter()
            .map(|per_cell| {
                per_cell
                    .iter()
                    .zip(&labels)
                    .map(|(line, label)| ActionSeries {
                        label,
                        values: &line.mean,
                        band: Some(&line.band),
                    })
                    .collect()
            })
            .collect();
        let panels: Vec<MetricPanel<'_>> = METRICS
            .iter()
            .zip(&series)
            .zip(targets)
            .map(|(((name, _), series), target)| MetricPanel {
                name,
                target,
                series,
            })
            .collect();
        let svg = action_metrics_svg(&group.title, &panels)?;
        out.push(Figure {
            file_name: group.file_name,
            svg,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(actions_before: u32, area: f64) -> ObservationPoint {
        ObservationPoint {
            actions_before,
            area_ratio: Some(area),
            volume_ratio: None,
            elongation: Some(0.5),
            gripper_distance_m: 0.3,
            surrogate_openness: 0.0,
            surrogate_crumple: 0.0,
            t_s: 0.0,
        }
    }

    #[test]
    fn a_short_run_is_padded_with_its_final_values() {
        let run = EpisodeResult {
            cell: crate::protocol::paper_protocol().remove(0),
            repeat: 0,
            seed: 0,
            outcome: "succeeded".into(),
            succeeded: true,
            error: None,
            actions: 2,
            flings: 2,
            opened_after_actions: Some(2),
            final_delta_elongation: Some(0.5),
            observations: vec![point(0, 0.1), point(1, 0.3), point(2, 0.7)],
            decisions: Vec::new(),
            simulated_s: 0.0,
            frames: Default::default(),
        };
        let area = padded(&run, METRICS[0].1, 4);
        assert_eq!(
            area,
            vec![Some(0.1), Some(0.3), Some(0.7), Some(0.7), Some(0.7)]
        );
        let volume = padded(&run, METRICS[1].1, 2);
        assert_eq!(volume, vec![None, None, None]);
        let line = mean_band(&[&run, &run], METRICS[2].1, 1);
        assert_eq!(line.mean, vec![Some(0.5), Some(0.5)]);
        assert_eq!(line.band, vec![Some((0.5, 0.5)), Some((0.5, 0.5))]);
    }
}
