//! Bag metrics per action against their targets, the way the paper shows its results (Figs.
//! fling_only, refine_only, full_AC): one panel per metric (area ratio, volume ratio,
//! ΔElongation), the action index on x, one line per run or per group of runs with its spread
//! as a band, and the target as a dashed line.

use plotters::prelude::*;

/// One line of a panel: a value per action index (`None`: no value at that index), and
/// optionally a (low, high) band around it (e.g. mean ± one standard deviation).
#[derive(Debug, Clone, Copy)]
pub struct ActionSeries<'a> {
    /// Legend label.
    pub label: &'a str,
    /// The value after each action (index 0: before the first action).
    pub values: &'a [Option<f64>],
    /// The band, same length as `values`.
    pub band: Option<&'a [Option<(f64, f64)>]>,
}

/// Which side of the target is good.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetSide {
    /// Good at or above the target (area, volume).
    AtLeast,
    /// Good at or below the target (ΔElongation).
    AtMost,
}

/// One metric's panel.
#[derive(Debug, Clone, Copy)]
pub struct MetricPanel<'a> {
    /// Panel title, e.g. "area ratio".
    pub name: &'a str,
    /// The target and which side of it is good.
    pub target: Option<(f64, TargetSide)>,
    /// The lines.
    pub series: &'a [ActionSeries<'a>],
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];
const TARGET: RGBColor = RGBColor(214, 39, 40);

/// The panels stacked vertically as an SVG document. Each point is drawn as a circle, so a
/// reader of the SVG can count them. Errors are plotters' drawing errors, as text.
pub fn action_metrics_svg(title: &str, panels: &[MetricPanel<'_>]) -> Result<String, String> {
    let mut svg = String::new();
    {
        let n = panels.len().max(1);
        let root =
            SVGBackend::with_string(&mut svg, (900, 60 + 320 * n as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (header, body) = root.split_vertically(60);
        header
            .draw_text(
                title,
                &("sans-serif", 18).into_font().color(&BLACK),
                (10, 10),
            )
            .map_err(|e| e.to_string())?;
        let legend: Vec<String> = panels
            .first()
            .map(|p| {
                p.series
                    .iter()
                    .enumerate()
                    .map(|(i, s)| format!("{} = {}", colour_name(i), s.label))
                    .collect()
            })
            .unwrap_or_default();
        header
            .draw_text(
                &legend.join(", "),
                &("sans-serif", 13).into_font().color(&BLACK),
                (10, 36),
            )
            .map_err(|e| e.to_string())?;
        let cells = body.split_evenly((n, 1));
        for (panel, area) in panels.iter().zip(cells.iter()) {
            let actions = panel
                .series
                .iter()
                .map(|s| s.values.len())
                .max()
                .unwrap_or(0)
                .max(2);
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            let mut see = |v: f64| {
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            };
            for s in panel.series {
                s.values.iter().flatten().for_each(|&v| see(v));
                if let Some(b) = s.band {
                    b.iter().flatten().for_each(|&(l, h)| {
                        see(l);
                        see(h);
                    });
                }
            }
            if let Some((t, _)) = panel.target {
                see(t);
            }
            if !lo.is_finite() {
                (lo, hi) = (0.0, 1.0);
            }
            let pad = 0.08 * (hi - lo).max(1e-3);
            let caption = match panel.target {
                Some((t, TargetSide::AtLeast)) => format!("{} (target ≥ {t})", panel.name),
                Some((t, TargetSide::AtMost)) => format!("{} (target ≤ {t})", panel.name),
                None => panel.name.to_string(),
            };
            let x_max = (actions - 1) as f64;
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(50)
                .build_cartesian_2d(-0.3..x_max + 0.3, (lo - pad)..(hi + pad))
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("actions")
                .x_labels(actions.min(21))
                .x_label_formatter(&action_label)
                .y_labels(5)
                .light_line_style(WHITE)
                .draw()
                .map_err(|e| e.to_string())?;
            for (i, s) in panel.series.iter().enumerate() {
                let colour = COLOURS[i % COLOURS.len()];
                if let Some(band) = s.band {
                    // One polygon per run of consecutive indices that have a band.
                    for run in runs(band) {
                        let mut poly: Vec<(f64, f64)> =
                            run.iter().map(|&(k, (_, h))| (k as f64, h)).collect();
                        poly.extend(run.iter().rev().map(|&(k, (l, _))| (k as f64, l)));
                        chart
                            .draw_series(std::iter::once(Polygon::new(poly, colour.mix(0.18))))
                            .map_err(|e| e.to_string())?;
                    }
                }
                for run in runs(s.values) {
                    chart
                        .draw_series(LineSeries::new(
                            run.iter().map(|&(k, v)| (k as f64, v)),
                            colour.stroke_width(2),
                        ))
                        .map_err(|e| e.to_string())?;
                }
                chart
                    .draw_series(
                        s.values
                            .iter()
                            .enumerate()
                            .filter_map(|(k, v)| v.filter(|v| v.is_finite()).map(|v| (k, v)))
                            .map(|(k, v)| Circle::new((k as f64, v), 3, colour.filled())),
                    )
                    .map_err(|e| e.to_string())?;
            }
            if let Some((t, _)) = panel.target {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(-0.3, t), (x_max + 0.3, t)],
                        6,
                        4,
                        TARGET.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Maximal runs of consecutive indices with a finite value.
fn runs<T: Copy + Finite>(values: &[Option<T>]) -> Vec<Vec<(usize, T)>> {
    let mut out: Vec<Vec<(usize, T)>> = Vec::new();
    let mut cur = Vec::new();
    for (k, v) in values.iter().enumerate() {
        match v {
            Some(v) if v.finite() => cur.push((k, *v)),
            _ => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

trait Finite {
    fn finite(&self) -> bool;
}

impl Finite for f64 {
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

impl Finite for (f64, f64) {
    fn finite(&self) -> bool {
        self.0.is_finite() && self.1.is_finite()
    }
}

fn colour_name(i: usize) -> &'static str {
    ["blue", "orange", "green", "purple", "brown", "cyan"][i % 6]
}

/// An x-axis label: actions are counted in whole numbers, so a tick between two (the axis
/// chose a finer step) is left unlabelled.
fn action_label(x: &f64) -> String {
    let n = x.round();
    if (x - n).abs() < 1e-9 && n >= 0.0 {
        format!("{n:.0}")
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_action_axis_is_labelled_in_whole_actions_only() {
        assert_eq!(super::action_label(&3.0), "3");
        assert_eq!(super::action_label(&0.0), "0");
        assert_eq!(super::action_label(&2.5), "");
        assert_eq!(super::action_label(&-0.3), "");
    }

    use super::*;

    #[test]
    fn one_circle_per_defined_value_and_a_target_caption() {
        let values = [Some(0.2), Some(0.5), None, Some(0.7)];
        let band = [Some((0.1, 0.3)), Some((0.4, 0.6)), None, Some((0.6, 0.8))];
        let series = [ActionSeries {
            label: "opt / C / hard",
            values: &values,
            band: Some(&band),
        }];
        let svg = action_metrics_svg(
            "episode 1",
            &[MetricPanel {
                name: "area ratio",
                target: Some((0.6, TargetSide::AtLeast)),
                series: &series,
            }],
        )
        .unwrap();
        assert!(svg.starts_with("<svg"));
        assert_eq!(svg.matches("<circle").count(), 3);
        assert!(svg.contains("area ratio (target ≥ 0.6)"));
        assert!(svg.contains("blue = opt / C / hard"));
        // Two band runs: indices 0–1 and 3.
        assert_eq!(svg.matches("<polygon").count(), 2);
    }

    #[test]
    fn runs_split_at_gaps() {
        let r = runs(&[
            Some(1.0),
            None,
            Some(2.0),
            Some(f64::NAN),
            Some(3.0),
            Some(4.0),
        ]);
        assert_eq!(
            r,
            vec![vec![(0, 1.0)], vec![(2, 2.0)], vec![(4, 3.0), (5, 4.0)]]
        );
    }
}
