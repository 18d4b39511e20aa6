//! The SVG figures of a report.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use bilbo_config::BilboConfig;
use bilbo_plots::{
    ActionSeries, MetricPanel, Quantity, Series, TargetSide, action_metrics_svg,
    joint_quantities_svg,
};
use bilbo_trajectory::JointTrajectory;

use super::aggregate::{MeanSpread, mean_spread};
use super::episode::EpisodeSummary;
use super::{ReportError, write_file};
use crate::reader::Recording;

/// One line of the figure: its label and, per panel, values and an optional band.
type Line = (String, [PanelData; 3]);
type PanelData = (Vec<Option<f64>>, Option<Vec<Option<(f64, f64)>>>);

/// `metrics.svg`: area ratio, volume ratio, |1 − E| per action against the targets.
pub(crate) fn metrics_figure(
    title: &str,
    episodes: &[EpisodeSummary],
    out_dir: &Path,
    files: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let targets = episodes.iter().find_map(|e| e.targets);
    // (label, [area, volume, |1-E|]) with values and optional bands.
    let mut lines: Vec<Line> = Vec::new();
    if let [one] = episodes {
        let p = &one.per_action;
        lines.push((
            one.group(),
            [
                (p.area_ratio.clone(), None),
                (p.volume_ratio.clone(), None),
                (p.delta_elongation.clone(), None),
            ],
        ));
    } else {
        let mut groups: BTreeMap<String, Vec<&EpisodeSummary>> = BTreeMap::new();
        for e in episodes {
            groups.entry(e.group()).or_default().push(e);
        }
        for (label, members) in groups {
            let stat = |f: fn(&EpisodeSummary) -> &[Option<f64>]| -> MeanSpread {
                let runs: Vec<&[Option<f64>]> = members.iter().map(|e| f(e)).collect();
                mean_spread(&runs)
            };
            let a = stat(|e| &e.per_action.area_ratio);
            let v = stat(|e| &e.per_action.volume_ratio);
            let d = stat(|e| &e.per_action.delta_elongation);
            lines.push((
                format!("{label} (n = {})", members.len()),
                [
                    (a.mean.clone(), Some(a.band())),
                    (v.mean.clone(), Some(v.band())),
                    (d.mean.clone(), Some(d.band())),
                ],
            ));
        }
    }
    let names = ["area ratio", "volume ratio", "|1 − E| (ΔElongation)"];
    let target_of = |i: usize| {
        targets.map(|t| match i {
            0 => (t.open_area_ratio, TargetSide::AtLeast),
            1 => (t.open_volume_ratio, TargetSide::AtLeast),
            _ => (t.elongation_tolerance, TargetSide::AtMost),
        })
    };
    let per_panel: Vec<Vec<ActionSeries<'_>>> = (0..3)
        .map(|i| {
            lines
                .iter()
                .map(|(label, m)| ActionSeries {
                    label,
                    values: &m[i].0,
                    band: m[i].1.as_deref(),
                })
                .collect()
        })
        .collect();
    let panels: Vec<MetricPanel<'_>> = (0..3)
        .map(|i| MetricPanel {
            name: names[i],
            target: target_of(i),
            series: &per_panel[i],
        })
        .collect();
    let heading = if episodes.len() > 1 {
        format!("{title}: mean ± std per action (short runs padded with their final value)")
    } else {
        format!("{title}: bag metrics per action")
    };
    let svg = action_metrics_svg(&heading, &panels).map_err(|reason| ReportError::Plot {
        figure: "metrics.svg".into(),
        reason,
    })?;
    write_file(&out_dir.join("metrics.svg"), &svg, files)
}

/// `joints_left.svg`, `joints_right.svg`: each arm's commanded setpoints against its limits.
pub(crate) fn joint_figures(
    rec: &Recording,
    config: &BilboConfig,
    dir: &Path,
    files: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let (left, right) = config.arm_limits();
    for (arm, (name, limits)) in [("left", left), ("right", right)].into_iter().enumerate() {
        let sp = &rec.setpoints[arm];
        if sp.is_empty() {
            continue;
        }
        let traj = JointTrajectory::from_positions(sp.iter().map(|s| s.q).collect());
        let file = format!("joints_{name}.svg");
        let title = format!(
            "{}: {name} arm, {} commanded setpoints (t = sample · 1 ms)",
            rec.path
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            sp.len()
        );
        let svg = joint_quantities_svg(
            &title,
            &[Series {
                label: "setpoints",
                trajectory: &traj,
            }],
            &limits,
            &Quantity::ALL,
        )
        .map_err(|reason| ReportError::Plot {
            figure: file.clone(),
            reason,
        })?;
        write_file(&dir.join(&file), &svg, files)?;
    }
    Ok(())
}
