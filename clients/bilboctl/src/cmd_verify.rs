//! `bilboctl verify FILE.csv --robot {fer,fr3,fr3-2025,strictest}`.

use std::path::PathBuf;
use std::process::ExitCode;

use bilbo_config::RobotModel;
use clap::Args;

use crate::ConfigArgs;
use crate::failure::Failure;

/// Arguments of `verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// A trajectory CSV (header t,q1..q7,dq1..dq7,ddq1..ddq7, 1 kHz).
    file: PathBuf,
    /// Limits to check against: fer, fr3, fr3-2025, or strictest (the configured planner
    /// envelope: the strictest of both arms at limits.margin).
    #[arg(long, value_name = "ROBOT")]
    robot: String,
    /// Print the verdict as JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Runs it.
pub fn run(args: VerifyArgs) -> Result<ExitCode, Failure> {
    let loaded = bilbo_config::load(args.config.config.as_deref(), &args.config.set)?;
    let config = loaded.config;
    let limits = if args.robot == "strictest" {
        let (l, r) = config.arm_limits();
        bilbo_config::strictest(&[&l, &r], config.limits.margin)
    } else {
        RobotModel::from_name(&args.robot)
            .ok_or_else(|| {
                Failure::Input(format!(
                    "--robot {}: expected one of fer, fr3, fr3-2025, strictest",
                    args.robot
                ))
            })?
            .limits()
    };
    let traj = bilbo_trajectory::csv::read(&args.file)?;
    let rest = bilbo_motion_planning::rest_tolerance(&config);
    let v = bilbo_trajectory::verify(&traj.positions, &limits, rest, None);
    if args.json {
        let text = serde_json::to_string_pretty(&v)
            .map_err(|e| Failure::Input(format!("cannot render the verdict: {e}")))?;
        println!("{text}");
    } else {
        let peak = |r: &[f64; 7]| r.iter().copied().fold(0.0, f64::max);
        println!(
            "{}: {} samples ({:.3} s) against {}: peaks v {:.4}, a {:.4}, jerk {:.4}, position {:.4}",
            args.file.display(),
            v.samples,
            traj.duration(),
            v.limits,
            peak(&v.peaks.velocity),
            peak(&v.peaks.acceleration),
            peak(&v.peaks.jerk),
            peak(&v.peaks.position)
        );
    }
    match &v.first_violation {
        None => {
            if !args.json {
                println!("executable: no limit is violated");
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(f) => Err(Failure::Negative(format!(
            "{}: not executable: {f} ({} violations in all)",
            args.file.display(),
            v.violations
        ))),
    }
}
