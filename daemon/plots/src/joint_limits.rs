//! Each joint's position, velocity and acceleration against its limits, for one or more
//! trajectories (the paper's Fig. of the unconstrained vs the constrained DMP). Velocity and
//! acceleration are the backward differences the robot's controller sees.

use bilbo_config::{JOINTS, JointLimits};
use bilbo_trajectory::trajectory::backward_differences;
use bilbo_trajectory::{DT, JointTrajectory};
use plotters::prelude::*;

use crate::decimate::min_max;

/// One trajectory to draw.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// The trajectory.
    pub trajectory: &'a JointTrajectory,
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(120, 120, 120),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
const LIMIT: RGBColor = RGBColor(214, 39, 40);

/// Renders the 7 × 3 grid as an SVG document. Errors are plotters' drawing errors, as text.
pub fn joint_limits_svg(
    title: &str,
    series: &[Series<'_>],
    limits: &JointLimits,
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 1700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (header, body) = root.split_vertically(50);
        let legend: Vec<String> = series
            .iter()
            .enumerate()
            .map(|(i, s)| format!("{} = {}", colour_name(i), s.label))
            .collect();
        header
            .draw_text(
                &format!(
                    "{title}   ({}; red: limits of {})",
                    legend.join(", "),
                    limits.name
                ),
                &("sans-serif", 16).into_font().color(&BLACK),
                (10, 15),
            )
            .map_err(|e| e.to_string())?;
        let cells = body.split_evenly((JOINTS, 3));
        let derived: Vec<_> = series
            .iter()
            .map(|s| {
                let (v, a) = backward_differences(&s.trajectory.positions);
                (s.trajectory.positions.clone(), v, a)
            })
            .collect();
        let t_max = series
            .iter()
            .map(|s| s.trajectory.duration())
            .fold(0.0, f64::max)
            .max(DT);
        for j in 0..JOINTS {
            for (col, (name, unit)) in [
                ("position", "rad"),
                ("velocity", "rad/s"),
                ("acceleration", "rad/s²"),
            ]
            .into_iter()
            .enumerate()
            {
                let area = &cells[j * 3 + col];
                let (lo_lim, hi_lim) = match col {
                    0 => (limits.q_min[j], limits.q_max[j]),
                    1 => (-limits.dq_max[j], limits.dq_max[j]),
                    _ => (-limits.ddq_max[j], limits.ddq_max[j]),
                };
                let curves: Vec<Vec<(f64, f64)>> = derived
                    .iter()
                    .map(|(q, v, a)| {
                        let rows = [q, v, a][col];
                        let pts: Vec<(f64, f64)> = rows
                            .iter()
                            .enumerate()
                            .map(|(k, r)| (k as f64 * DT, r[j]))
                            .collect();
                        min_max(&pts, 400)
                    })
                    .collect();
                let (mut lo, mut hi) = (lo_lim, hi_lim);
                for c in &curves {
                    for p in c {
                        lo = lo.min(p.1);
                        hi = hi.max(p.1);
                    }
                }
                let pad = 0.05 * (hi - lo).max(1e-9);
                let mut chart = ChartBuilder::on(area)
                    .caption(
                        format!("joint {} {name} [{unit}]", j + 1),
                        ("sans-serif", 12),
                    )
                    .margin(4)
                    .x_label_area_size(18)
                    .y_label_area_size(40)
                    .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
                    .map_err(|e| e.to_string())?;
                chart
                    .configure_mesh()
                    .x_labels(5)
                    .y_labels(4)
                    .light_line_style(WHITE)
                    .draw()
                    .map_err(|e| e.to_string())?;
                for bound in [lo_lim, hi_lim] {
                    chart
                        .draw_series(LineSeries::new(
                            [(0.0, bound), (t_max, bound)],
                            LIMIT.stroke_width(1),
                        ))
                        .map_err(|e| e.to_string())?;
                }
                for (i, c) in curves.into_iter().enumerate() {
                    chart
                        .draw_series(LineSeries::new(
                            c,
                            COLOURS[i % COLOURS.len()].stroke_width(1),
                        ))
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn colour_name(i: usize) -> &'static str {
    ["grey", "blue", "green", "purple"][i % 4]
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_config::RobotModel;

    #[test]
    fn renders_every_joint_and_quantity() {
        let q: Vec<[f64; 7]> = (0..2000)
            .map(|k| {
                let t = k as f64 * DT;
                std::array::from_fn(|j| {
                    0.1 * j as f64 + 0.3 * (t * 2.0).sin() - if j == 3 { 2.0 } else { 0.0 }
                })
            })
            .collect();
        let t = JointTrajectory::from_positions(q);
        let svg = joint_limits_svg(
            "test",
            &[Series {
                label: "a",
                trajectory: &t,
            }],
            &RobotModel::Fer.limits(),
        )
        .unwrap();
        assert!(svg.starts_with("<svg"));
        for j in 1..=7 {
            assert!(
                svg.contains(&format!("joint {j} acceleration")),
                "joint {j}"
            );
        }
        assert!(svg.contains("grey = a"));
    }
}
