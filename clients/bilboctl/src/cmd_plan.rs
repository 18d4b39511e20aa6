//! `bilboctl plan`: from a joint-space demonstration (`--joint-demo FILE --rate HZ`, one arm) or
//! from a two-hand motion-capture recording (`--demo FILE`, both arms) to verified trajectories.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use bilbo_config::{BilboConfig, JointLimits, Method};
use bilbo_motion_planning::ArmPlan;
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
#[command(group(clap::ArgGroup::new("input").required(true).args(["joint_demo", "demo"])))]
pub struct PlanArgs {
    /// Joint-space demonstration of one arm: one row per sample, 7 joint positions (rad), no
    /// header. Needs --rate. Writes trajectory.csv.
    #[arg(long, value_name = "FILE.csv", requires = "rate")]
    joint_demo: Option<PathBuf>,
    /// Two-hand motion-capture recording (OptiTrack Motive CSV, rigid bodies named in
    /// demonstration.left_body / right_body). Writes left.csv and right.csv.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "rate")]
    demo: Option<PathBuf>,
    /// Sampling rate of the --joint-demo file (Hz).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Trajectory generation method (default: planner.method of the configuration).
    #[arg(long, value_enum)]
    method: Option<MethodArg>,
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    config: ConfigArgs,
}

fn write_text(path: &Path, text: &str) -> Result<(), Failure> {
    std::fs::write(path, text).map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
}

fn write_svg(
    path: &Path,
    title: &str,
    plan: &ArmPlan,
    limits: &JointLimits,
) -> Result<(), Failure> {
    let svg = bilbo_plots::joint_limits_svg(
        title,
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
        limits,
    )
    .map_err(|e| Failure::Input(format!("cannot draw {}: {e}", path.display())))?;
    write_text(path, &svg)
}

fn summary_line(arm: &str, plan: &ArmPlan) {
    let r = &plan.report;
    let max = |v: &[f64; 7]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "{arm}{}: {:.3} s ({:+.1} % vs the demonstration), peaks vs {}: v {:.3}, a {:.3}, jerk {:.3}; \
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
        eprintln!("warning: {arm}{w}");
    }
}

/// Runs it.
pub fn run(args: PlanArgs) -> Result<ExitCode, Failure> {
    let loaded = bilbo_config::load(args.config.config.as_deref(), &args.config.set)?;
    let config = loaded.config;
    let method: Method = args.method.map(Into::into).unwrap_or(config.planner.method);
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::Input(format!("{}: cannot create it: {e}", args.out.display())))?;
    match (&args.joint_demo, &args.demo, args.rate) {
        (Some(file), None, Some(rate)) => plan_one_arm(file, rate, method, &config, &args.out),
        (None, Some(file), None) => plan_both_arms(file, method, &config, &args.out),
        _ => Err(Failure::Input(
            "give either --joint-demo FILE --rate HZ or --demo FILE".into(),
        )),
    }
}

fn plan_one_arm(
    file: &Path,
    rate: f64,
    method: Method,
    config: &BilboConfig,
    out: &Path,
) -> Result<ExitCode, Failure> {
    let demo = JointDemo::read(file, rate)?;
    let plan = bilbo_motion_planning::plan_joint_demo(&demo, method, config)
        .map_err(|e| Failure::Negative(format!("{}: {e}", file.display())))?;
    let csv = out.join("trajectory.csv");
    bilbo_trajectory::csv::write(&csv, &plan.trajectory)?;
    let json_path = out.join("plan.json");
    let json = serde_json::to_string_pretty(&plan.report)
        .map_err(|e| Failure::Input(format!("cannot render plan.json: {e}")))?;
    write_text(&json_path, &(json + "\n"))?;
    let svg_path = out.join("plan.svg");
    write_svg(
        &svg_path,
        &format!("{} — {}", file.display(), plan.report.method),
        &plan,
        &config.planner_envelopes().0,
    )?;
    summary_line("", &plan);
    println!(
        "wrote {}, {} and {}",
        csv.display(),
        json_path.display(),
        svg_path.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn plan_both_arms(
    file: &Path,
    method: Method,
    config: &BilboConfig,
    out: &Path,
) -> Result<ExitCode, Failure> {
    let started = Instant::now();
    let demos =
        bilbo_motion_planning::joint_demos_from_motive(file, config).map_err(|e| match e {
            bilbo_motion_planning::PlanError::Mocap(_) => Failure::Input(e.to_string()),
            other => Failure::Negative(format!("{}: {other}", file.display())),
        })?;
    let (left, right) =
        bilbo_motion_planning::plan_bimanual(&demos.left, &demos.right, method, config)
            .map_err(|e| Failure::Negative(format!("{}: {e}", file.display())))?;
    let (left_env, right_env) = config.planner_envelopes();
    let mut written = Vec::new();
    for (name, plan, env) in [("left", &left, &left_env), ("right", &right, &right_env)] {
        let csv = out.join(format!("{name}.csv"));
        bilbo_trajectory::csv::write(&csv, &plan.trajectory)?;
        let svg = out.join(if name == "left" {
            "plan.svg".to_string()
        } else {
            "plan_right.svg".to_string()
        });
        write_svg(
            &svg,
            &format!("{} — {name} arm — {}", file.display(), plan.report.method),
            plan,
            env,
        )?;
        written.push(csv);
        written.push(svg);
    }
    let json_path = out.join("plan.json");
    let json = serde_json::json!({
        "method": method.name(),
        "duration_s": left.report.duration_s,
        "demonstration": demos.summary,
        "left": left.report,
        "right": right.report,
        "total_ms": started.elapsed().as_secs_f64() * 1e3,
    });
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Failure::Input(format!("cannot render plan.json: {e}")))?;
    write_text(&json_path, &(text + "\n"))?;
    written.push(json_path);
    summary_line("left arm: ", &left);
    summary_line("right arm: ", &right);
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    println!("wrote {}", names.join(", "));
    Ok(ExitCode::SUCCESS)
}
