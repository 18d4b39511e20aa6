//! `bilboctl experiment`: the paper's experiment protocol on the surrogate bag, offline and
//! deterministic for a seed (bilbo-experiment), with the figures and summary tables.
//!
//! No stack is started: the planner, perception and episode libraries run in this process in
//! simulated time. The bag is a surrogate — the outputs say so — and nothing it shows is
//! evidence about real bags.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use bilbo_experiment::{Experiment, paper_protocol, run_protocol, write_outputs};
use bilbo_planner_service::service::Settings;
use bilbo_planner_service::{DemoSource, PlannerService, load_demonstration};
use clap::{Args, ValueEnum};

use crate::ConfigArgs;
use crate::failure::Failure;

/// Which of the paper's experiments to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExperimentArg {
    /// Experiment 1: the fling alone with Opt-, tau- and TC-DMP, bags A–C, easy and hard.
    FlingOnly,
    /// Experiment 2: refinement alone, bag A hard.
    RefineOnly,
    /// Experiment 3: BILBO with Opt-DMP, bags A–E hard.
    Bilbo,
}

impl ExperimentArg {
    fn experiment(self) -> Experiment {
        match self {
            ExperimentArg::FlingOnly => Experiment::FlingOnly,
            ExperimentArg::RefineOnly => Experiment::RefineOnly,
            ExperimentArg::Bilbo => Experiment::Bilbo,
        }
    }
}

/// `bilboctl experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Episodes per condition (1–1000), each on a differently seeded bag.
    #[arg(long, default_value_t = 10)]
    repeats: u32,
    /// Seed of the protocol: repeat r of condition c runs on a bag seeded seed + 1000·c + r.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory (default `./bilbo-runs/experiment-<UTC timestamp>/`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Run only these experiments (repeatable; default all three).
    #[arg(long = "only", value_enum, value_name = "EXPERIMENT")]
    only: Vec<ExperimentArg>,
    /// A Motive recording (CSV) for the planner instead of the embedded synthetic fling.
    #[arg(long, value_name = "FILE.csv")]
    demo: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
}

/// The planner service on `--demo` (or the synthetic fling).
fn planner_for(
    args: &ExperimentArgs,
    config: &bilbo_config::BilboConfig,
    started: Instant,
) -> Result<PlannerService, Failure> {
    let source = match &args.demo {
        Some(path) => DemoSource::Motive(path.clone()),
        None => DemoSource::Synthetic,
    };
    let demos = load_demonstration(&source, config, started)
        .map_err(|e| Failure::Input(format!("{source}: {e}")))?;
    PlannerService::new(config.clone(), demos, Settings::default())
        .map_err(|e| Failure::Input(format!("planner: {e}")))
}

/// Each method's fling: its duration and planning time, or why it cannot be planned.
fn report_flings(flings: &[bilbo_experiment::FlingPlan]) {
    for f in flings {
        match (&f.error, f.duration_s, f.planning_ms) {
            (None, Some(d), Some(ms)) => {
                eprintln!("  {} fling: {d:.3} s, planned in {ms:.0} ms", f.method)
            }
            (Some(e), _, _) => eprintln!("  {} fling cannot be planned: {e}", f.method),
            _ => {}
        }
    }
}

pub fn run(args: ExperimentArgs) -> Result<ExitCode, Failure> {
    let loaded = bilbo_config::load(args.config.config.as_deref(), &args.config.set)?;
    let config = loaded.config;
    if args.repeats == 0 || args.repeats > bilbo_experiment::MAX_REPEATS {
        return Err(Failure::Input(format!(
            "--repeats {}: expected 1..={}",
            args.repeats,
            bilbo_experiment::MAX_REPEATS
        )));
    }
    let mut cells = paper_protocol();
    if !args.only.is_empty() {
        let keep: Vec<Experiment> = args.only.iter().map(|e| e.experiment()).collect();
        cells.retain(|c| keep.contains(&c.experiment));
    }
    let out = args.out.clone().unwrap_or_else(|| {
        Path::new("bilbo-runs").join(format!("experiment-{}", crate::cmd_demo::timestamp()))
    });
    let started = Instant::now();
    let mut planner = planner_for(&args, &config, started)?;
    eprintln!(
        "bilboctl experiment: {} conditions × {} repeats on the surrogate bag (simulated, not a \
         physics simulation), seed {}",
        cells.len(),
        args.repeats,
        args.seed
    );
    let flings = bilbo_experiment::plan_flings(&mut planner, &cells);
    report_flings(&flings);
    let total = cells.len() * args.repeats as usize;
    let done = AtomicUsize::new(0);
    let progress = |r: &bilbo_experiment::EpisodeResult| {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        let opened = r
            .opened_after_actions
            .map_or_else(|| "never open".to_owned(), |k| format!("open after {k}"));
        eprintln!(
            "  [{n}/{total}] {} #{}: {} after {} actions ({opened}){}",
            r.cell.label(),
            r.repeat,
            r.outcome,
            r.actions,
            r.error
                .as_deref()
                .map(|e| format!(": {e}"))
                .unwrap_or_default()
        );
    };
    let results = run_protocol(planner, &config, &cells, args.repeats, args.seed, &progress)
        .map_err(|e| Failure::Input(e.to_string()))?;
    let written = write_outputs(&out, &results, &flings, &config, args.repeats, args.seed)
        .map_err(|e| Failure::Input(e.to_string()))?;
    let summary = out.join("summary.md");
    if let Ok(text) = std::fs::read_to_string(&summary) {
        // The tables, up to the figure list.
        let tables = text.split("## Flings").next().unwrap_or(&text);
        println!("{tables}");
    }
    println!(
        "{} episodes in {:.1} s; {} files in {}",
        results.len(),
        started.elapsed().as_secs_f64(),
        written.len(),
        out.display()
    );
    let aborted = results.iter().filter(|r| r.error.is_some()).count();
    if aborted > 0 {
        return Err(Failure::Negative(format!(
            "{aborted} of {} episodes were aborted by a component failure (see results.json)",
            results.len()
        )));
    }
    Ok(ExitCode::SUCCESS)
}
