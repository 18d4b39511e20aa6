//! `bilboctl metrics --bag A FILE.csv [--json]`: the bag metrics of one marker frame.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use crate::ConfigArgs;
use crate::failure::Failure;

/// Arguments of `metrics`.
#[derive(Debug, Args)]
pub struct MetricsArgs {
    /// One frame of markers: rows `x,y,z` in metres, mocap frame (Y up), no header.
    file: PathBuf,
    /// The bag: A–E or a user-defined `[[bags]]` name from the configuration.
    #[arg(long)]
    bag: String,
    /// Print one JSON object instead of a table (undefined values are null).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Reads `x,y,z` rows; every malformed cell names its line and column.
pub fn read_xyz(path: &Path) -> Result<Vec<[f64; 3]>, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != 3 {
            return Err(Failure::Input(format!(
                "{}:{}:0: {} fields, expected x,y,z",
                path.display(),
                i + 1,
                cells.len()
            )));
        }
        let mut p = [0.0; 3];
        for (c, cell) in cells.iter().enumerate() {
            p[c] = cell.parse().map_err(|_| {
                Failure::Input(format!(
                    "{}:{}:{}: `{cell}` is not a number{}",
                    path.display(),
                    i + 1,
                    c + 1,
                    if i == 0 {
                        " (the file must have no header)"
                    } else {
                        ""
                    }
                ))
            })?;
        }
        out.push(p);
    }
    Ok(out)
}

/// Runs it.
pub fn run(args: MetricsArgs) -> Result<ExitCode, Failure> {
    let loaded = bilbo_config::load(args.config.config.as_deref(), &args.config.set)?;
    let config = loaded.config;
    let bag = config.bag(&args.bag).ok_or_else(|| {
        Failure::Input(format!(
            "--bag {}: unknown bag; expected one of {}",
            args.bag,
            config.bag_names().join(", ")
        ))
    })?;
    let points = read_xyz(&args.file)?;
    let m = bilbo_metrics::compute_metrics(&points, &bag, &config.perception.metrics)
        .map_err(|e| Failure::Input(e.to_string()))?;
    if args.json {
        let text = serde_json::to_string_pretty(&m)
            .map_err(|e| Failure::Input(format!("cannot render JSON: {e}")))?;
        println!("{text}");
        return Ok(ExitCode::SUCCESS);
    }
    let opt = |v: Option<f64>, digits: usize| match v {
        Some(x) => format!("{x:.digits$}"),
        None => "undefined".to_string(),
    };
    println!(
        "bag {} ({} markers in, {} filtered, {} rim)",
        bag.name, m.n_in, m.n_filtered, m.n_rim
    );
    println!(
        "  volume            {:>10} L   ({} of the demonstration's)",
        opt(m.volume_l, 3),
        opt(m.volume_ratio, 3)
    );
    println!(
        "  area (alpha)      {:>10} cm² ({} of the demonstration's)",
        opt(m.area_alpha_cm2, 1),
        opt(m.area_ratio, 3)
    );
    println!("  area (hull)       {:>10} cm²", opt(m.area_ch_cm2, 1));
    println!("  alpha             {:>10}", opt(m.alpha, 3));
    println!(
        "  elongation E      {:>10}     |1 - E| = {}",
        opt(m.elongation, 3),
        opt(m.delta_elongation, 3)
    );
    println!(
        "  open              {:>10}",
        m.open
            .map(|o| if o { "yes" } else { "no" })
            .unwrap_or("undefined")
    );
    let flags = m.status.names();
    println!(
        "  status            {}",
        if flags.is_empty() {
            "ok".to_string()
        } else {
            flags.join(", ")
        }
    );
    Ok(ExitCode::SUCCESS)
}
