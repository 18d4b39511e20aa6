//! A joint-space demonstration: one arm's joint positions sampled at a fixed rate.
//!
//! File form (the `bilboctl plan --joint-demo` contract): one row per sample, 7 comma-separated
//! joint positions in rad, no header. The rate is not in the file; it is given alongside.

use std::path::Path;

use bilbo_config::JOINTS;

use crate::error::TrajectoryError;
use crate::trajectory::Joints;

/// A demonstration sampled at `rate_hz`; sample `k` is at `k / rate_hz` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDemo {
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Joint positions (rad).
    pub positions: Vec<Joints>,
}

/// Fewest samples a demonstration may have: fitting and differentiation need a few.
pub const MIN_SAMPLES: usize = 4;

impl JointDemo {
    /// Validates and wraps samples (finite, enough of them, positive rate).
    pub fn new(rate_hz: f64, positions: Vec<Joints>) -> Result<Self, String> {
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 100_000.0) {
            return Err(format!("rate {rate_hz} Hz is not in (0, 100000]"));
        }
        if positions.len() < MIN_SAMPLES {
            return Err(format!(
                "{} samples; a demonstration needs at least {MIN_SAMPLES}",
                positions.len()
            ));
        }
        if let Some((k, j)) = positions
            .iter()
            .enumerate()
            .find_map(|(k, r)| r.iter().position(|v| !v.is_finite()).map(|j| (k, j)))
        {
            return Err(format!("sample {k}, joint {}: not finite", j + 1));
        }
        Ok(JointDemo { rate_hz, positions })
    }

    /// Duration from first to last sample (s).
    pub fn duration(&self) -> f64 {
        (self.positions.len() - 1) as f64 / self.rate_hz
    }

    /// Sample times (s).
    pub fn times(&self) -> Vec<f64> {
        (0..self.positions.len())
            .map(|k| k as f64 / self.rate_hz)
            .collect()
    }

    /// Reads the headerless 7-column CSV form.
    pub fn read(path: &Path, rate_hz: f64) -> Result<Self, TrajectoryError> {
        let text = std::fs::read_to_string(path).map_err(|source| TrajectoryError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path, rate_hz)
    }

    /// Parses the CSV form (`path` only for messages).
    pub fn parse(text: &str, path: &Path, rate_hz: f64) -> Result<Self, TrajectoryError> {
        let malformed = |line: usize, column: usize, reason: String| TrajectoryError::Malformed {
            path: path.to_path_buf(),
            line,
            column,
            reason,
        };
        let mut positions = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line_no = i + 1;
            if line.trim().is_empty() {
                continue;
            }
            let mut row = [0.0; JOINTS];
            let mut n = 0;
            for (c, cell) in line.split(',').enumerate() {
                if c >= JOINTS {
                    return Err(malformed(
                        line_no,
                        c + 1,
                        format!("more than {JOINTS} joint positions"),
                    ));
                }
                let cell = cell.trim();
                let v: f64 = cell.parse().map_err(|_| {
                    let hint = if line_no == 1 {
                        " (the file must have no header)"
                    } else {
                        ""
                    };
                    malformed(line_no, c + 1, format!("`{cell}` is not a number{hint}"))
                })?;
                if !v.is_finite() {
                    return Err(malformed(line_no, c + 1, format!("`{cell}` is not finite")));
                }
                if v.abs() > 2.0 * std::f64::consts::TAU {
                    return Err(malformed(
                        line_no,
                        c + 1,
                        format!("{v} is not a joint angle in rad (|q| > 4π; degrees?)"),
                    ));
                }
                row[c] = v;
                n += 1;
            }
            if n != JOINTS {
                return Err(malformed(
                    line_no,
                    0,
                    format!("{n} joint positions, expected {JOINTS}"),
                ));
            }
            positions.push(row);
        }
        JointDemo::new(rate_hz, positions).map_err(|reason| TrajectoryError::Unusable {
            path: path.to_path_buf(),
            reason,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rows_and_rejects_bad_cells() {
        let row = "0.1,0.2,0.3,-1.5,0.5,1.6,0.7\n";
        let d = JointDemo::parse(&row.repeat(5), Path::new("d.csv"), 120.0).unwrap();
        assert_eq!(d.positions.len(), 5);
        assert!((d.duration() - 4.0 / 120.0).abs() < 1e-15);

        let err = JointDemo::parse("q1,q2\n", Path::new("d.csv"), 120.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("d.csv:1:1") && err.contains("no header"),
            "{err}"
        );

        let text = format!("{row}{row}0.1,0.2,0.3\n");
        let err = JointDemo::parse(&text, Path::new("d.csv"), 120.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("d.csv:3:0") && err.contains("3 joint positions"),
            "{err}"
        );

        let text = format!("{row}0.1,0.2,0.3,-90,0.5,1.6,0.7\n");
        let err = JointDemo::parse(&text, Path::new("d.csv"), 120.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("d.csv:2:4") && err.contains("degrees"),
            "{err}"
        );

        let err = JointDemo::parse(&row.repeat(2), Path::new("d.csv"), 120.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("at least"), "{err}");

        let err = JointDemo::parse(&row.repeat(5), Path::new("d.csv"), 0.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("rate"), "{err}");
    }
}
