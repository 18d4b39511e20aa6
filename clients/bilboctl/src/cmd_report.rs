//! `bilboctl report FILE.mcap [FILE.mcap ...] --out DIR`: figures like the paper's (area, volume
//! and elongation per action against their targets — mean and spread over several recordings —
//! and each arm's joints against its limits) and `summary.md`, from episode recordings.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::failure::Failure;

/// `bilboctl report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// One or more episode recordings.
    #[arg(required = true, value_name = "FILE.mcap")]
    recordings: Vec<PathBuf>,
    /// Where the figures and summary.md go.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Skip the per-arm joint figures (large for many recordings).
    #[arg(long)]
    no_joint_plots: bool,
}

/// Runs `bilboctl report`.
pub fn run(a: ReportArgs) -> Result<ExitCode, Failure> {
    let options = bilbo_recording::report::ReportOptions {
        joint_plots: !a.no_joint_plots,
        ..bilbo_recording::report::ReportOptions::default()
    };
    let summary = bilbo_recording::report::render(&a.recordings, &a.out, &options)
        .map_err(|e| Failure::Input(e.to_string()))?;
    for w in &summary.warnings {
        eprintln!("bilboctl report: {w}");
    }
    println!(
        "report of {} recording(s) in {} ({} files)",
        a.recordings.len(),
        a.out.display(),
        summary.files.len()
    );
    Ok(ExitCode::SUCCESS)
}
