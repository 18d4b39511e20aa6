//! `summary.md`.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

use super::aggregate::mean_std;
use super::episode::{EpisodeSummary, SetpointCheck};

fn num(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "–".into())
}

fn mean_pm(v: Option<(f64, f64, usize)>) -> String {
    match v {
        Some((m, s, n)) => format!("{m:.3} ± {s:.3} (n = {n})"),
        None => "–".into(),
    }
}

fn check(c: &Option<SetpointCheck>) -> String {
    match c {
        None => "no setpoints or no limits".into(),
        Some(c) => format!(
            "{} setpoints, {} missed ticks, limits {}: {} (peak {:.3} of the limit)",
            c.samples,
            c.missed_ticks,
            c.limits,
            c.first_violation.as_deref().unwrap_or("all within"),
            c.peak_ratio
        ),
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// The whole document.
pub(crate) fn summary(
    title: &str,
    episodes: &[EpisodeSummary],
    warnings: &[String],
    joint_plots: bool,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Report: {title}\n");
    if let [e] = episodes {
        one(&mut s, e);
    } else {
        several(&mut s, episodes);
    }
    let _ = writeln!(s, "\n## Figures\n");
    let _ = writeln!(
        s,
        "- `metrics.svg`: area ratio, volume ratio and |1 − E| per action against their targets"
    );
    if joint_plots && episodes.len() == 1 {
        let _ = writeln!(
            s,
            "- `joints_left.svg`, `joints_right.svg`: commanded position, velocity, acceleration, jerk per joint against the limits"
        );
    } else if joint_plots {
        let _ = writeln!(
            s,
            "- `episodes/*/joints_{{left,right}}.svg`: per recording, commanded joints against the limits"
        );
    }
    if !warnings.is_empty() {
        let _ = writeln!(s, "\n## Warnings\n");
        for w in warnings {
            let _ = writeln!(s, "- {w}");
        }
    }
    let _ = writeln!(
        s,
        "\n_Rendered by bilbo-recording {}._",
        env!("CARGO_PKG_VERSION")
    );
    s
}

fn one(s: &mut String, e: &EpisodeSummary) {
    let _ = writeln!(s, "| | |\n|---|---|");
    let row = |s: &mut String, k: &str, v: String| {
        let _ = writeln!(s, "| {k} | {} |", v.replace('|', "\\|"));
    };
    row(s, "recording", file_name(&e.path));
    row(
        s,
        "episode",
        e.episode_id
            .map(|i| i.to_string())
            .unwrap_or_else(|| "?".into()),
    );
    row(s, "mode", e.mode.clone());
    row(s, "bag", e.bag.clone());
    row(s, "initial state", e.state.clone());
    row(s, "method", e.method.clone());
    row(s, "actions", e.actions.to_string());
    row(
        s,
        "outcome",
        if e.reason.is_empty() {
            e.outcome.clone()
        } else {
            format!("{} ({})", e.outcome, e.reason)
        },
    );
    row(
        s,
        "actions to open",
        e.actions_to_open
            .map(|k| k.to_string())
            .unwrap_or_else(|| "not opened".into()),
    );
    row(s, "final area ratio", num(e.final_area_ratio()));
    row(s, "final volume ratio", num(e.final_volume_ratio()));
    row(s, "final 1 − E (abs)", num(e.final_delta_elongation()));
    if let Some(t) = e.targets {
        row(
            s,
            "targets",
            format!(
                "area ≥ {}, volume ≥ {}, |1 − E| ≤ {}",
                t.open_area_ratio, t.open_volume_ratio, t.elongation_tolerance
            ),
        );
    }
    row(
        s,
        "faults",
        if e.faults.is_empty() {
            "0".into()
        } else {
            format!("{}: {}", e.faults.len(), e.faults.join("; "))
        },
    );
    row(
        s,
        "recording state",
        if e.complete {
            "complete".into()
        } else {
            format!("incomplete: {}", e.warnings.join("; "))
        },
    );
    row(s, "left setpoints", check(&e.setpoints[0]));
    row(s, "right setpoints", check(&e.setpoints[1]));

    let p = &e.per_action;
    if !p.is_empty() {
        let _ = writeln!(s, "\n## Per action\n");
        let _ = writeln!(
            s,
            "| after action | area ratio | volume ratio | abs(1 − E) | decision |\n|---|---|---|---|---|"
        );
        for k in 0..p.len() {
            let _ = writeln!(
                s,
                "| {k} | {} | {} | {} | {} |",
                num(p.area_ratio[k]),
                num(p.volume_ratio[k]),
                num(p.delta_elongation[k]),
                p.decisions.get(k).map(String::as_str).unwrap_or("")
            );
        }
    }
}

fn several(s: &mut String, episodes: &[EpisodeSummary]) {
    let _ = writeln!(s, "## Episodes\n");
    let _ = writeln!(
        s,
        "| recording | mode | bag | state | method | actions | outcome | actions to open | final abs(1 − E) | faults | complete |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for e in episodes {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            file_name(&e.path),
            e.mode,
            e.bag,
            e.state,
            e.method,
            e.actions,
            e.outcome,
            e.actions_to_open
                .map(|k| k.to_string())
                .unwrap_or_else(|| "–".into()),
            num(e.final_delta_elongation()),
            e.faults.len(),
            if e.complete { "yes" } else { "no" }
        );
    }
    let mut groups: BTreeMap<String, Vec<&EpisodeSummary>> = BTreeMap::new();
    for e in episodes {
        groups.entry(e.group()).or_default().push(e);
    }
    let _ = writeln!(s, "\n## Per mode / method / bag / state\n");
    let _ = writeln!(
        s,
        "| mode / method / bag / state | runs | succeeded | opened | actions to open | final area ratio | final volume ratio | final abs(1 − E) | faults |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (g, m) in &groups {
        let succeeded = m.iter().filter(|e| e.outcome == "succeeded").count();
        let opened = m.iter().filter(|e| e.actions_to_open.is_some()).count();
        let _ = writeln!(
            s,
            "| {g} | {} | {succeeded} | {opened} | {} | {} | {} | {} | {} |",
            m.len(),
            mean_pm(mean_std(m.iter().map(|e| e.actions_to_open.map(f64::from)))),
            mean_pm(mean_std(m.iter().map(|e| e.final_area_ratio()))),
            mean_pm(mean_std(m.iter().map(|e| e.final_volume_ratio()))),
            mean_pm(mean_std(m.iter().map(|e| e.final_delta_elongation()))),
            m.iter().map(|e| e.faults.len()).sum::<usize>()
        );
    }
}
