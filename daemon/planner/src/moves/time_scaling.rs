//! The time scaling both small moves share: one jerk-limited rest-to-rest profile (rsruckig,
//! 1 DoF) of a path parameter from 0 to 1, discretised to whole milliseconds so that the last
//! sample is the goal exactly (the next trajectory's start-pose check needs that).

use bilbo_trajectory::DT;
use rsruckig::prelude::{
    ControlInterface, DataArrayOrVec, DurationDiscretization, InputParameter, Ruckig,
    ThrowErrorHandler, Trajectory,
};

use super::{MAX_MOVE_DURATION_S, MoveError};

/// A jerk-limited rest-to-rest profile of a path parameter from 0 to 1 under `[velocity,
/// acceleration, jerk]` limits (per unit of the parameter), its duration a whole number of
/// milliseconds, sampled every millisecond as (s, ds/dt, d²s/dt²); the last sample is exactly 1.
pub(super) fn time_scaling(
    limits: [f64; 3],
    what: &'static str,
) -> Result<Vec<(f64, f64, f64)>, MoveError> {
    let mut input = InputParameter::<1>::new(None);
    input.control_interface = ControlInterface::Position;
    input.duration_discretization = DurationDiscretization::Discrete;
    input.current_position = DataArrayOrVec::Stack([0.0]);
    input.current_velocity = DataArrayOrVec::Stack([0.0]);
    input.current_acceleration = DataArrayOrVec::Stack([0.0]);
    input.target_position = DataArrayOrVec::Stack([1.0]);
    input.target_velocity = DataArrayOrVec::Stack([0.0]);
    input.target_acceleration = DataArrayOrVec::Stack([0.0]);
    input.max_velocity = DataArrayOrVec::Stack([limits[0]]);
    input.max_acceleration = DataArrayOrVec::Stack([limits[1]]);
    input.max_jerk = DataArrayOrVec::Stack([limits[2]]);
    let mut otg = Ruckig::<1, ThrowErrorHandler>::new(None, DT);
    let mut profile = Trajectory::<1>::new(None);
    otg.calculate(&input, &mut profile)
        .map_err(|e| MoveError::Profile {
            what,
            message: e.to_string(),
        })?;
    let duration_s = profile.get_duration();
    if !(duration_s.is_finite() && duration_s <= MAX_MOVE_DURATION_S) {
        return Err(MoveError::TooSlow { what, duration_s });
    }
    let ticks = (duration_s / DT).round() as usize;
    let mut p = DataArrayOrVec::Stack([0.0]);
    let mut v = DataArrayOrVec::Stack([0.0]);
    let mut a = DataArrayOrVec::Stack([0.0]);
    let mut out: Vec<(f64, f64, f64)> = (0..=ticks)
        .map(|k| {
            profile.at_time(
                k as f64 * DT,
                &mut Some(&mut p),
                &mut Some(&mut v),
                &mut Some(&mut a),
                &mut None,
                &mut None,
            );
            (p[0], v[0], a[0])
        })
        .collect();
    if let Some(end) = out.last_mut() {
        *end = (1.0, 0.0, 0.0);
    }
    Ok(out)
}
