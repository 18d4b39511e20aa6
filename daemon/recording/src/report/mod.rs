//! Reports from recordings: the paper's figures and a markdown summary.
//!
//! `bilboctl report FILE.mcap --out DIR` is one call:
//!
//! ```no_run
//! # use std::path::PathBuf;
//! let summary = bilbo_recording::report::render(
//!     &[PathBuf::from("episode-3.mcap")],
//!     std::path::Path::new("report"),
//!     &bilbo_recording::report::ReportOptions::default(),
//! )?;
//! for f in &summary.files {
//!     eprintln!("wrote {}", f.display());
//! }
//! # Ok::<(), bilbo_recording::report::ReportError>(())
//! ```
//!
//! What [`render`] writes into `out_dir` (created if missing):
//!
//! - `summary.md`: per episode mode, bag, state, method, actions, outcome, final |1 − E|,
//!   faults, the setpoint check against the limits; with several recordings also a table per
//!   mode / method / bag / state (runs, succeeded, actions to open, final metrics, mean ± std).
//! - `metrics.svg`: area ratio, volume ratio and |1 − E| per action against their targets (one
//!   recording: its values; several: mean ± std per group, short runs padded with their final
//!   value as in the paper).
//! - per recording (in `out_dir` for one recording, in `out_dir/episodes/<file stem>/` for
//!   several): `joints_left.svg`, `joints_right.svg` (each joint's commanded position,
//!   velocity, acceleration and jerk against the arm's limits — those of the configuration
//!   stored in the recording, loaded with bilbo-config) and that `config.toml`.
//!
//! A truncated recording is reported (with where it was cut), not refused. PNGs are not made:
//! `rsvg-convert metrics.svg -o metrics.png` does that for viewing.

mod aggregate;
mod episode;
mod figures;
mod markdown;

use std::path::{Path, PathBuf};

pub use aggregate::{MeanSpread, mean_spread, mean_std, pad_with_final};
pub use episode::{
    EpisodeSummary, PerAction, SetpointCheck, check_setpoints, per_action, summarise,
};

use crate::error::ReadError;
use crate::reader::read_recording;

/// What to render.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportOptions {
    /// Title of the figures and the summary (default: the file name, or "N recordings").
    pub title: Option<String>,
    /// Write the per-arm joint figures of every recording (default true; they are ~0.5 MB
    /// each, so an experiment of hundreds of runs may want them off).
    pub joint_plots: bool,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            title: None,
            joint_plots: true,
        }
    }
}

/// What was rendered.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// One per recording, in the order given.
    pub episodes: Vec<EpisodeSummary>,
    /// Every file written.
    pub files: Vec<PathBuf>,
    /// Things the reader of the report should know (truncation, missing config…).
    pub warnings: Vec<String>,
}

/// Why a report could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// No recording was given.
    #[error("no recording to report on")]
    NoRecordings,
    /// A recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The configuration stored in a recording is not a valid bilbo configuration.
    #[error(
        "recording {recording}: its stored configuration (written to {config}) does not load: {source}"
    )]
    Config {
        /// The recording.
        recording: PathBuf,
        /// Where its config was written.
        config: PathBuf,
        /// The loader's error (file, key, value, expectation).
        source: Box<bilbo_config::ConfigError>,
    },
    /// An output file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error("cannot draw {figure}: {reason}")]
    Plot {
        /// The figure.
        figure: String,
        /// plotters' error.
        reason: String,
    },
}

pub(crate) fn write_file(
    path: &Path,
    contents: &str,
    files: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    std::fs::write(path, contents).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    files.push(path.to_path_buf());
    Ok(())
}

fn create_dir(path: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(path).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads `recordings` and writes the report into `out_dir`. See the module docs.
pub fn render(
    recordings: &[PathBuf],
    out_dir: &Path,
    options: &ReportOptions,
) -> Result<ReportSummary, ReportError> {
    if recordings.is_empty() {
        return Err(ReportError::NoRecordings);
    }
    create_dir(out_dir)?;
    let several = recordings.len() > 1;
    let mut files = Vec::new();
    let mut warnings = Vec::new();
    let mut episodes = Vec::new();
    for (i, path) in recordings.iter().enumerate() {
        let rec = read_recording(path)?;
        let dir = if several {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| format!("recording-{i}"));
            // Two recordings with the same stem in different folders get distinct folders.
            let d = out_dir.join("episodes").join(format!("{i:03}-{stem}"));
            create_dir(&d)?;
            d
        } else {
            out_dir.to_path_buf()
        };
        let config = match &rec.config_toml {
            Some(text) => {
                let config_path = dir.join("config.toml");
                write_file(&config_path, text, &mut files)?;
                let loaded = bilbo_config::load(Some(&config_path), &[]).map_err(|source| {
                    ReportError::Config {
                        recording: path.clone(),
                        config: config_path.clone(),
                        source: Box::new(source),
                    }
                })?;
                Some(loaded.config)
            }
            None => {
                warnings.push(format!(
                    "{}: no configuration stored: no limits to check the setpoints against, no joint figures",
                    path.display()
                ));
                None
            }
        };
        let summary = summarise(&rec, config.as_ref());
        for w in &summary.warnings {
            warnings.push(format!("{}: {w}", path.display()));
        }
        if options.joint_plots
            && let Some(c) = &config
        {
            figures::joint_figures(&rec, c, &dir, &mut files)?;
        }
        episodes.push(summary);
    }
    let title = options.title.clone().unwrap_or_else(|| {
        if several {
            format!("{} recordings", recordings.len())
        } else {
            recordings[0]
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "recording".into())
        }
    });
    figures::metrics_figure(&title, &episodes, out_dir, &mut files)?;
    let md = markdown::summary(&title, &episodes, &warnings, options.joint_plots);
    write_file(&out_dir.join("summary.md"), &md, &mut files)?;
    Ok(ReportSummary {
        episodes,
        files,
        warnings,
    })
}
