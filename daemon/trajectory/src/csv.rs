//! The trajectory CSV contract (`bilboctl plan` writes it, `bilboctl verify` reads it; others
//! script against it): header `t,q1..q7,dq1..dq7,ddq1..ddq7`, one row per millisecond.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use bilbo_config::JOINTS;

use crate::error::TrajectoryError;
use crate::trajectory::{DT, JointTrajectory, Joints};

/// The header line.
pub fn header() -> String {
    let mut h = String::from("t");
    for prefix in ["q", "dq", "ddq"] {
        for j in 1..=JOINTS {
            let _ = write!(h, ",{prefix}{j}");
        }
    }
    h
}

/// Renders the trajectory (17 significant digits, so positions round-trip exactly).
pub fn to_string(traj: &JointTrajectory) -> String {
    let mut out = header();
    out.push('\n');
    for k in 0..traj.len() {
        let _ = write!(out, "{:.3}", k as f64 * DT);
        for rows in [&traj.positions, &traj.velocities, &traj.accelerations] {
            for v in rows[k] {
                let _ = write!(out, ",{v:e}");
            }
        }
        out.push('\n');
    }
    out
}

/// Writes the trajectory to `path`.
pub fn write(path: &Path, traj: &JointTrajectory) -> Result<(), TrajectoryError> {
    let io = |source| TrajectoryError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::create(path).map_err(io)?;
    f.write_all(to_string(traj).as_bytes()).map_err(io)?;
    f.sync_all().map_err(io)
}

/// Reads a trajectory file; every row must be on the 1 ms grid.
pub fn read(path: &Path) -> Result<JointTrajectory, TrajectoryError> {
    let text = std::fs::read_to_string(path).map_err(|source| TrajectoryError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses trajectory CSV text (`path` is only used in messages).
pub fn parse(text: &str, path: &Path) -> Result<JointTrajectory, TrajectoryError> {
    let malformed = |line: usize, column: usize, reason: String| TrajectoryError::Malformed {
        path: path.to_path_buf(),
        line,
        column,
        reason,
    };
    let mut lines = text.lines().enumerate();
    let expected = header();
    match lines.next() {
        Some((_, h)) if h.trim() == expected => {}
        Some((_, h)) => {
            return Err(malformed(
                1,
                0,
                format!("expected the header `{expected}`, found `{}`", h.trim()),
            ));
        }
        None => return Err(malformed(1, 0, "the file is empty".into())),
    }
    let mut traj = JointTrajectory::default();
    for (i, line) in lines {
        let line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let mut row = [0.0; 1 + 3 * JOINTS];
        let mut n = 0;
        for (c, cell) in line.split(',').enumerate() {
            if c >= row.len() {
                return Err(malformed(
                    line_no,
                    c + 1,
                    format!("more than {} fields", row.len()),
                ));
            }
            let v: f64 = cell.trim().parse().map_err(|_| {
                malformed(line_no, c + 1, format!("`{}` is not a number", cell.trim()))
            })?;
            if !v.is_finite() {
                return Err(malformed(
                    line_no,
                    c + 1,
                    format!("`{}` is not finite", cell.trim()),
                ));
            }
            row[c] = v;
            n += 1;
        }
        if n != row.len() {
            return Err(malformed(
                line_no,
                0,
                format!("{n} fields, expected {}", row.len()),
            ));
        }
        let k = traj.len();
        let t_expected = k as f64 * DT;
        if (row[0] - t_expected).abs() > 0.25 * DT {
            return Err(malformed(
                line_no,
                1,
                format!(
                    "t = {} but sample {k} of a 1 kHz trajectory is at t = {t_expected:.3}",
                    row[0]
                ),
            ));
        }
        let pick = |offset: usize| -> Joints {
            let mut out = [0.0; JOINTS];
            out.copy_from_slice(&row[offset..offset + JOINTS]);
            out
        };
        traj.positions.push(pick(1));
        traj.velocities.push(pick(1 + JOINTS));
        traj.accelerations.push(pick(1 + 2 * JOINTS));
    }
    if traj.is_empty() {
        return Err(TrajectoryError::Unusable {
            path: path.to_path_buf(),
            reason: "no samples after the header".into(),
        });
    }
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> JointTrajectory {
        let positions: Vec<Joints> = (0..50)
            .map(|k| {
                let t = k as f64 * DT;
                std::array::from_fn(|j| 0.1 * j as f64 + (t * 3.0).sin() * 1e-3 + 1.0 / 3.0)
            })
            .collect();
        JointTrajectory::from_positions(positions)
    }

    #[test]
    fn round_trip_is_exact() {
        let t = sample();
        let back = parse(&to_string(&t), Path::new("x.csv")).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn errors_name_line_and_column() {
        let mut text = to_string(&sample());
        text = text.replacen("\n0.001,", "\n0.001,abc,", 1);
        let err = parse(&text, Path::new("x.csv")).unwrap_err().to_string();
        assert!(err.starts_with("x.csv:3:"), "{err}");

        let bad_header = "t,q1\n0,1\n";
        let err = parse(bad_header, Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("expected the header"), "{err}");

        let mut text = to_string(&sample());
        text = text.replacen("\n0.002,", "\n0.005,", 1);
        let err = parse(&text, Path::new("x.csv")).unwrap_err().to_string();
        assert!(err.contains("x.csv:4:1"), "{err}");

        let err = parse(&format!("{}\n0,1,2\n", header()), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("3 fields"), "{err}");

        let err = parse(&format!("{}\n", header()), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("no samples"), "{err}");
    }
}
