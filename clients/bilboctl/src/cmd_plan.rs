//! `bilboctl plan --joint-demo FILE.csv --rate HZ --method M --out DIR`.

use std::path::PathBuf;
use std::process::ExitCode;

use bilbo_config::Method;
use bilbo_plots::Series;
use bilbo_trajectory::JointDemo;
use clap::{Args, ValueEnum};

use crate::ConfigArgs;
use crate::failure::Failure;

/// The method, as on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MethodArg {
    /// Unconstrained reproduction (not executable in general; for comparison).
    None,
    /// Uniform slow-down (tau-DMP).
    Tau,
    /// Temporal coupling (TC-DMP).
    Tc,
    /// Optimisation (Opt-DMP).
    Opt,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::None => Method::None,
            MethodArg::Tau => Method::Tau,
            MethodArg::Tc => Method::Tc,
            MethodArg::Opt => Method::Opt,
        }
    }
}

/// Arguments of `plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Joint-space demonstration: one row per sample, 7 joint positions (rad), no header.
    #[arg(long, value_name = "FILE.csv")]
    joint_demo: PathBuf,
    /// Sampling rate of the demonstration (Hz).
    #[arg(long, value_name = "HZ")]
    rate: f64,
    /// Trajectory generation method (default: planner.method of the configuration).
    #[arg(long, value_enum)]
    method: Option<MethodArg>,
    /// Output folder (created): trajectory.csv, plan.json and plan.svg.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Runs it.
pub fn run(args: PlanArgs) -> Result<ExitCode, Failure> {
    let loaded = bilbo_config::load(args.config.config.as_deref(), &args.config.set)?;
    let config = loaded.config;
    let method: Method = args.method.map(Into::into).unwrap_or(config.planner.method);
    let demo = JointDemo::read(&args.joint_demo, args.rate)?;
    let plan = bilbo_planner::plan_joint_demo(&demo, method, &config)
        .map_err(|e| Failure::Negative(format!("{}: {e}", args.joint_demo.display())))?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::Input(format!("{}: cannot create it: {e}", args.out.display())))?;
    let csv = args.out.join("trajectory.csv");
    bilbo_trajectory::csv::write(&csv, &plan.trajectory)?;
    let json_path = args.out.join("plan.json");
    let json = serde_json::to_string_pretty(&plan.report)
        .map_err(|e| Failure::Input(format!("cannot render plan.json: {e}")))?;
    std::fs::write(&json_path, json + "\n")
        .map_err(|e| Failure::Input(format!("{}: {e}", json_path.display())))?;
    let svg_path = args.out.join("plan.svg");
    let envelope = config.planner_envelopes().0;
    let svg = bilbo_plots::joint_limits_svg(
        &format!("{} — {}", args.joint_demo.display(), plan.report.method),
        &[
            Series {
                label: "unconstrained",
                trajectory: &plan.unconstrained,
            },
            Series {
                label: plan.report.method.as_str(),
                trajectory: &plan.trajectory,
            },
        ],
        &envelope,
    )
    .map_err(|e| Failure::Input(format!("cannot draw plan.svg: {e}")))?;
    std::fs::write(&svg_path, svg)
        .map_err(|e| Failure::Input(format!("{}: {e}", svg_path.display())))?;
    let r = &plan.report;
    let max = |v: &[f64; 7]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "{}: {:.3} s ({:+.1} % vs the demonstration), peaks vs {}: v {:.3}, a {:.3}, jerk {:.3}; \
         planned in {:.0} ms",
        r.method,
        r.duration_s,
        r.slowdown_percent,
        r.envelope.limits,
        max(&r.envelope.velocity),
        max(&r.envelope.acceleration),
        max(&r.envelope.jerk),
        r.timings.total_ms
    );
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "wrote {}, {} and {}",
        csv.display(),
        json_path.display(),
        svg_path.display()
    );
    Ok(ExitCode::SUCCESS)
}
