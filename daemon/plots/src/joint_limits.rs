//! Each joint's position, velocity, acceleration (and jerk) against its limits, for one or more
//! trajectories (the paper's Fig. of the unconstrained vs the constrained DMP, and a recorded
//! episode's setpoints in a report). Velocity, acceleration and jerk are the backward
//! differences the robot's controller sees. For an FR3, the velocity panels also show the
//! position-dependent limits along the first trajectory (dashed), which are tighter than the box.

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

/// A column of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Position (rad) against [q_min, q_max].
    Position,
    /// Backward-difference velocity (rad/s) against ±dq_max (and the FR3 curve).
    Velocity,
    /// Backward-difference acceleration (rad/s²) against ±ddq_max.
    Acceleration,
    /// Backward-difference jerk (rad/s³) against ±dddq_max.
    Jerk,
}

impl Quantity {
    /// Position, velocity, acceleration: [`joint_limits_svg`]'s columns.
    pub const PVA: [Quantity; 3] = [
        Quantity::Position,
        Quantity::Velocity,
        Quantity::Acceleration,
    ];
    /// All four.
    pub const ALL: [Quantity; 4] = [
        Quantity::Position,
        Quantity::Velocity,
        Quantity::Acceleration,
        Quantity::Jerk,
    ];

    /// Panel name.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Position => "position",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::Jerk => "jerk",
        }
    }

    /// Unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Position => "rad",
            Quantity::Velocity => "rad/s",
            Quantity::Acceleration => "rad/s²",
            Quantity::Jerk => "rad/s³",
        }
    }

    fn bounds(self, limits: &JointLimits, j: usize) -> (f64, f64) {
        match self {
            Quantity::Position => (limits.q_min[j], limits.q_max[j]),
            Quantity::Velocity => (-limits.dq_max[j], limits.dq_max[j]),
            Quantity::Acceleration => (-limits.ddq_max[j], limits.ddq_max[j]),
            Quantity::Jerk => (-limits.dddq_max[j], limits.dddq_max[j]),
        }
    }
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(120, 120, 120),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
const LIMIT: RGBColor = RGBColor(214, 39, 40);

/// The 7 × 3 grid (position, velocity, acceleration) as an SVG document. Errors are plotters'
/// drawing errors, as text.
pub fn joint_limits_svg(
    title: &str,
    series: &[Series<'_>],
    limits: &JointLimits,
) -> Result<String, String> {
    joint_quantities_svg(title, series, limits, &Quantity::PVA)
}

/// Backward-difference velocity, acceleration and jerk of `positions` (from rest).
pub fn derivatives(positions: &[[f64; JOINTS]]) -> [Vec<[f64; JOINTS]>; 3] {
    let (v, a) = backward_differences(positions);
    let mut jerk = vec![[0.0; JOINTS]; positions.len()];
    for k in 1..positions.len() {
        for j in 0..JOINTS {
            jerk[k][j] = (a[k][j] - a[k - 1][j]) / DT;
        }
    }
    [v, a, jerk]
}

/// The 7 × `quantities.len()` grid as an SVG document.
pub fn joint_quantities_svg(
    title: &str,
    series: &[Series<'_>],
    limits: &JointLimits,
    quantities: &[Quantity],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let width = 400 * quantities.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (width, 1700)).into_drawing_area();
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
        let cells = body.split_evenly((JOINTS, quantities.len().max(1)));
        let derived: Vec<[Vec<[f64; JOINTS]>; 4]> = series
            .iter()
            .map(|s| {
                let [v, a, jerk] = derivatives(&s.trajectory.positions);
                [s.trajectory.positions.clone(), v, a, jerk]
            })
            .collect();
        let t_max = series
            .iter()
            .map(|s| s.trajectory.duration())
            .fold(0.0, f64::max)
            .max(DT);
        for j in 0..JOINTS {
            for (col, &quantity) in quantities.iter().enumerate() {
                let area = &cells[j * quantities.len() + col];
                let (lo_lim, hi_lim) = quantity.bounds(limits, j);
                let row = quantity as usize;
                let curves: Vec<Vec<(f64, f64)>> = derived
                    .iter()
                    .map(|d| {
                        let pts: Vec<(f64, f64)> = d[row]
                            .iter()
                            .enumerate()
                            .map(|(k, r)| (k as f64 * DT, r[j]))
                            .collect();
                        min_max(&pts, 400)
                    })
                    .collect();
                // The FR3's position-dependent velocity limits along the first trajectory.
                let curve_limits: Option<[Vec<(f64, f64)>; 2]> =
                    match (quantity, &limits.velocity_curve, derived.first()) {
                        (Quantity::Velocity, Some(_), Some(d)) => {
                            let at = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
                                let pts: Vec<(f64, f64)> = d[0]
                                    .iter()
                                    .enumerate()
                                    .map(|(k, q)| (k as f64 * DT, f(q[j])))
                                    .collect();
                                min_max(&pts, 400)
                            };
                            Some([
                                at(&|q| limits.velocity_upper(j, q)),
                                at(&|q| limits.velocity_lower(j, q)),
                            ])
                        }
                        _ => None,
                    };
                let (mut lo, mut hi) = (lo_lim, hi_lim);
                for c in &curves {
                    for p in c {
                        if p.1.is_finite() {
                            lo = lo.min(p.1);
                            hi = hi.max(p.1);
                        }
                    }
                }
                let pad = 0.05 * (hi - lo).max(1e-9);
                let mut chart = ChartBuilder::on(area)
                    .caption(
                        format!("joint {} {} [{}]", j + 1, quantity.name(), quantity.unit()),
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
                if let Some(bounds) = curve_limits {
                    for b in bounds {
                        chart
                            .draw_series(DashedLineSeries::new(b, 4, 3, LIMIT.stroke_width(1)))
                            .map_err(|e| e.to_string())?;
                    }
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

    fn wave() -> JointTrajectory {
        let q: Vec<[f64; 7]> = (0..2000)
            .map(|k| {
                let t = k as f64 * DT;
                std::array::from_fn(|j| {
                    0.1 * j as f64 + 0.3 * (t * 2.0).sin() - if j == 3 { 2.0 } else { 0.0 }
                })
            })
            .collect();
        JointTrajectory::from_positions(q)
    }

    #[test]
    fn renders_every_joint_and_quantity() {
        let t = wave();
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
        assert!(!svg.contains("jerk"));
        assert!(svg.contains("grey = a"));
    }

    #[test]
    fn jerk_column_and_fr3_velocity_curve() {
        let t = wave();
        let s = [Series {
            label: "a",
            trajectory: &t,
        }];
        let fer = joint_quantities_svg("t", &s, &RobotModel::Fer.limits(), &Quantity::ALL).unwrap();
        for j in 1..=7 {
            assert!(
                fer.contains(&format!("joint {j} jerk [rad/s³]")),
                "joint {j}"
            );
        }
        let fr3 = joint_quantities_svg("t", &s, &RobotModel::Fr3.limits(), &Quantity::ALL).unwrap();
        // The dashed curve limits add line segments the FER grid does not have.
        assert!(
            fr3.matches("<polyline").count() + fr3.matches("<line").count()
                > fer.matches("<polyline").count() + fer.matches("<line").count()
        );
    }

    #[test]
    fn jerk_is_the_third_backward_difference() {
        let q: Vec<[f64; 7]> = (0..6).map(|k| [(k * k * k) as f64 * 1e-9; 7]).collect();
        let [_, _, j] = derivatives(&q);
        // Third difference of k³ is 6 from k = 3 on; scaled by (1e-9 / DT³) = 1.
        assert!((j[4][0] - 6.0).abs() < 1e-6, "{}", j[4][0]);
    }
}
