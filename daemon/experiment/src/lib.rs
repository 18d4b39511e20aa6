//! The paper's experiment protocol, run offline on the surrogate bag: `bilboctl experiment`.
//!
//! **Simulated.** The bag is `bilbo-surrogate`'s seeded state model — not a physics simulation,
//! not a real bag — so what this produces shows that the whole decision pipeline runs the
//! protocol end to end and how the methods compare *on the surrogate*, whose response was
//! calibrated to favour fast, hard flings. It is not evidence about real bags; every output
//! says so.
//!
//! What is real: the planner ([`bilbo_planner_service::PlannerService`], the library behind
//! `bilbo-planner`: the constrained DMP flings, the approach, the refinement moves, each motion
//! verified against both arms' limits), the simulated-bag mocap source
//! ([`bilbo_sim_mocap::SimMocap`]), perception ([`bilbo_perception::Perception`]: the BILBO
//! metrics of every frame and the settled answer) and the episode logic
//! ([`bilbo_episode::Episode`]). What is left out: the processes, iceoryx2 and real time — the
//! arms are ideal (they reach each setpoint exactly, as the simulated arm does), and time is a
//! counter ([`offline_stack`]). That makes a run deterministic for a seed and fast: the whole
//! protocol is minutes of CPU, not hours of wall time.
//!
//! The protocol ([`protocol::paper_protocol`]): experiment 1, the fling alone with each of
//! Opt-, tau- and TC-DMP on bags A, B, C in the easy and hard states; experiment 2, refinement
//! alone on bag A hard; experiment 3, BILBO with Opt-DMP on bags A–E hard. Each condition runs
//! `repeats` times, repeat `r` of condition `c` (its [`Cell::index`] in the whole protocol) on a
//! bag seeded `seed + 1000·c + r`.

pub mod episode_run;
pub mod error;
pub mod figures;
pub mod offline_stack;
pub mod protocol;
pub mod summary;

use std::path::Path;
use std::sync::Mutex;

use bilbo_config::{BilboConfig, Method};
use bilbo_planner_service::PlannerService;
use rayon::prelude::*;

pub use episode_run::{EpisodeResult, ObservationPoint, run_episode};
pub use error::ExperimentError;
pub use protocol::{Cell, Experiment, paper_protocol};
pub use summary::{CellSummary, Spread, summarize};

/// The most repeats per condition (the seeds of two conditions must not overlap).
pub const MAX_REPEATS: u32 = 1000;

/// The bag seed of repeat `repeat` of the condition at `cell_index` of [`paper_protocol`].
pub fn episode_seed(seed: u64, cell_index: usize, repeat: u32) -> u64 {
    seed.wrapping_add(1000 * cell_index as u64)
        .wrapping_add(u64::from(repeat))
}

/// A fling planned before the episodes start (or why it could not be).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FlingPlan {
    /// The method.
    pub method: String,
    /// Its duration (s), if planned.
    pub duration_s: Option<f64>,
    /// The planner's time (ms).
    pub planning_ms: Option<f64>,
    /// Why it failed.
    pub error: Option<String>,
}

/// Plans the fling of every method `cells` use, once, so the episodes (which run in parallel)
/// find them ready; a method that cannot be planned aborts its episodes with the reason.
pub fn plan_flings(planner: &mut PlannerService, cells: &[Cell]) -> Vec<FlingPlan> {
    let mut methods: Vec<Method> = Vec::new();
    for c in cells {
        if !methods.contains(&c.method) {
            methods.push(c.method);
        }
    }
    methods
        .into_iter()
        .map(|m| match planner.fling(m) {
            Ok(f) => FlingPlan {
                method: m.name().to_owned(),
                duration_s: Some(f.duration_s),
                planning_ms: Some(f.planning_ms),
                error: None,
            },
            Err(e) => FlingPlan {
                method: m.name().to_owned(),
                duration_s: None,
                planning_ms: None,
                error: Some(e.to_string()),
            },
        })
        .collect()
}

/// Runs every condition of `cells` `repeats` times, in parallel over the episodes; the results
/// are in protocol order (condition, then repeat) and depend only on `seed`, the
/// configuration and the demonstration.
///
/// # Errors
/// `repeats` out of 1..=[`MAX_REPEATS`], or an episode's set-up failed.
pub fn run_protocol(
    planner: PlannerService,
    config: &BilboConfig,
    cells: &[Cell],
    repeats: u32,
    seed: u64,
    progress: &(dyn Fn(&EpisodeResult) + Sync),
) -> Result<Vec<EpisodeResult>, ExperimentError> {
    if repeats == 0 || repeats > MAX_REPEATS {
        return Err(ExperimentError::Repeats(repeats));
    }
    let planner = Mutex::new(planner);
    let jobs: Vec<(usize, u32)> = (0..cells.len())
        .flat_map(|c| (0..repeats).map(move |r| (c, r)))
        .collect();
    jobs.par_iter()
        .map(|&(c, r)| {
            let cell = &cells[c];
            let result = run_episode(&planner, config, cell, r, episode_seed(seed, cell.index, r))?;
            progress(&result);
            Ok(result)
        })
        .collect()
}

/// Writes `results.json` (every episode with every decision), `episodes.csv`, `summary.md`,
/// `summary.json` and the figures (`figures/*.svg`) into `dir`; returns the files written.
///
/// # Errors
/// A file cannot be written, or a figure cannot be drawn.
pub fn write_outputs(
    dir: &Path,
    results: &[EpisodeResult],
    flings: &[FlingPlan],
    config: &BilboConfig,
    repeats: u32,
    seed: u64,
) -> Result<Vec<std::path::PathBuf>, ExperimentError> {
    let fail = |path: &Path, reason: String| ExperimentError::Output {
        path: path.display().to_string(),
        reason,
    };
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir).map_err(|e| fail(&figures_dir, e.to_string()))?;
    let summaries = summarize(results);
    let mut written = Vec::new();
    let mut write = |name: &str, text: String| -> Result<(), ExperimentError> {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| fail(&path, e.to_string()))?;
        written.push(path);
        Ok(())
    };
    let json = |v: &serde_json::Value| serde_json::to_string_pretty(v).map_err(|e| e.to_string());
    write(
        "results.json",
        json(&serde_json::json!({
            "simulated": "surrogate bag (bilbo-surrogate): not a physics simulation, not evidence about real bags",
            "repeats": repeats,
            "seed": seed,
            "flings": flings,
            "episodes": results,
        }))
        .map_err(|e| fail(&dir.join("results.json"), e))?,
    )?;
    write(
        "summary.json",
        json(&serde_json::json!({ "repeats": repeats, "seed": seed, "conditions": summaries }))
            .map_err(|e| fail(&dir.join("summary.json"), e))?,
    )?;
    write("episodes.csv", summary::episodes_csv(results))?;
    let mut md = summary::markdown(&summaries, repeats, seed);
    md.push_str(
        "## Flings\n\n| method | duration (s) | planned in (ms) | error |\n|---|---|---|---|\n",
    );
    for f in flings {
        md.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            f.method,
            f.duration_s.map_or("—".into(), |d| format!("{d:.3}")),
            f.planning_ms.map_or("—".into(), |d| format!("{d:.0}")),
            f.error.as_deref().unwrap_or("")
        ));
    }
    md.push_str("\n## Figures\n\n");
    let figures = figures::figures(results, config).map_err(|e| fail(&figures_dir, e))?;
    for f in &figures {
        md.push_str(&format!("![{0}](figures/{0})\n", f.file_name));
    }
    write("summary.md", md)?;
    for f in figures {
        let path = figures_dir.join(&f.file_name);
        std::fs::write(&path, f.svg).map_err(|e| fail(&path, e.to_string()))?;
        written.push(path);
    }
    Ok(written)
}
