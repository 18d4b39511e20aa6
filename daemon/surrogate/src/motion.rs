//! Motions in the grippers' executed positions: when one starts and ends, and its peaks.
//!
//! The bag is carried by its rim, and the rim by the two grippers, so the quantity that drives
//! it is the rim's centre: the midpoint of the two TCPs. Its speed and acceleration come from
//! finite differences of the observed positions at whatever rate they arrive (up to the arms'
//! 1 kHz). A motion starts when the speed reaches `start_speed`, and ends when the speed has
//! stayed below `stop_speed` for `settle_s` (or when no sample has arrived for that long: an arm
//! that stopped reporting has stopped). One arm held still halves the midpoint's speed, so a
//! stopped or slowed arm shows in the fling's intensity.

use crate::params::MotionDetection;

/// A motion that has ended, with its peaks over its whole duration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Motion {
    /// When the speed first reached the start threshold (s).
    pub start_s: f64,
    /// When the motion was found to have ended (s): the end of the settle time.
    pub end_s: f64,
    /// Peak speed of the rim centre (m/s).
    pub peak_speed_m_s: f64,
    /// Peak acceleration of the rim centre (m/s²).
    pub peak_acceleration_m_s2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    t: f64,
    p: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Moving {
    start_s: f64,
    peak_speed: f64,
    peak_acceleration: f64,
    /// Since when the speed has been below the stop threshold.
    quiet_since: Option<f64>,
}

/// Detects motions of a point from its timed positions.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionDetector {
    cfg: MotionDetection,
    /// The sample the next difference is taken from.
    reference: Option<Sample>,
    /// The last velocity estimate and the time it belongs to (the middle of its interval).
    velocity: Option<([f64; 3], f64)>,
    moving: Option<Moving>,
    last_sample_s: Option<f64>,
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl MotionDetector {
    /// A detector at rest with no samples yet.
    pub fn new(cfg: MotionDetection) -> Self {
        MotionDetector {
            cfg,
            reference: None,
            velocity: None,
            moving: None,
            last_sample_s: None,
        }
    }

    /// Whether a motion is under way.
    pub fn is_moving(&self) -> bool {
        self.moving.is_some()
    }

    /// One timed position; returns the motion that this sample showed to have ended, if any.
    /// A time that does not advance past the sampling gap keeps the earlier reference; one that
    /// goes backwards or leaps restarts the differences (no speed is made up from it).
    pub fn observe(&mut self, t: f64, p: [f64; 3]) -> Option<Motion> {
        let ended = self.poll(t);
        self.last_sample_s = Some(t);
        let Some(reference) = self.reference else {
            self.reference = Some(Sample { t, p });
            return ended;
        };
        let dt = t - reference.t;
        if dt < self.cfg.min_sample_gap_s && dt >= 0.0 {
            return ended;
        }
        if dt > self.cfg.max_sample_gap_s || dt < 0.0 {
            self.reference = Some(Sample { t, p });
            self.velocity = None;
            return ended;
        }
        let v = [
            (p[0] - reference.p[0]) / dt,
            (p[1] - reference.p[1]) / dt,
            (p[2] - reference.p[2]) / dt,
        ];
        let tv = 0.5 * (t + reference.t);
        let acceleration = self.velocity.map(|(v0, t0)| {
            let span = tv - t0;
            norm([
                (v[0] - v0[0]) / span,
                (v[1] - v0[1]) / span,
                (v[2] - v0[2]) / span,
            ])
        });
        self.reference = Some(Sample { t, p });
        self.velocity = Some((v, tv));
        let speed = norm(v);
        ended.or_else(|| self.update(t, speed, acceleration.unwrap_or(0.0)))
    }

    /// Time passes without a sample: ends a motion whose arms have stopped reporting for the
    /// settle time. Returns the motion that ended, if any.
    pub fn poll(&mut self, t: f64) -> Option<Motion> {
        let (Some(moving), Some(last)) = (self.moving, self.last_sample_s) else {
            return None;
        };
        let quiet_since = moving.quiet_since.unwrap_or(last).min(last);
        (t - quiet_since >= self.cfg.settle_s).then(|| self.finish(t))
    }

    fn update(&mut self, t: f64, speed: f64, acceleration: f64) -> Option<Motion> {
        match &mut self.moving {
            None => {
                if speed >= self.cfg.start_speed_m_s {
                    self.moving = Some(Moving {
                        start_s: t,
                        peak_speed: speed,
                        peak_acceleration: acceleration,
                        quiet_since: None,
                    });
                }
                None
            }
            Some(m) => {
                m.peak_speed = m.peak_speed.max(speed);
                m.peak_acceleration = m.peak_acceleration.max(acceleration);
                if speed >= self.cfg.stop_speed_m_s {
                    m.quiet_since = None;
                    return None;
                }
                let since = *m.quiet_since.get_or_insert(t);
                (t - since >= self.cfg.settle_s).then(|| self.finish(t))
            }
        }
    }

    fn finish(&mut self, t: f64) -> Motion {
        let m = self.moving.take();
        let m = m.unwrap_or(Moving {
            start_s: t,
            peak_speed: 0.0,
            peak_acceleration: 0.0,
            quiet_since: None,
        });
        Motion {
            start_s: m.start_s,
            end_s: t,
            peak_speed_m_s: m.peak_speed,
            peak_acceleration_m_s2: m.peak_acceleration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::default_params;

    fn detector() -> MotionDetector {
        MotionDetector::new(default_params("A").unwrap().motion)
    }

    /// A rest-to-rest minimum-jerk move of `length` m along x over `duration` s, sampled at 1 kHz
    /// from t0, then `rest` s still. Returns the motions that ended.
    fn run(d: &mut MotionDetector, t0: f64, length: f64, duration: f64, rest: f64) -> Vec<Motion> {
        let mut out = Vec::new();
        let n = ((duration + rest) * 1000.0).round() as usize;
        for i in 0..=n {
            let t = i as f64 * 1e-3;
            let s = (t / duration).min(1.0);
            let x = length * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
            out.extend(d.observe(t0 + t, [x, 0.0, 0.0]));
        }
        out
    }

    #[test]
    fn a_minimum_jerk_move_has_its_analytic_peaks() {
        let mut d = detector();
        let motions = run(&mut d, 0.0, 0.5, 1.0, 1.0);
        assert_eq!(motions.len(), 1, "{motions:?}");
        let m = motions[0];
        // Peak speed 1.875 L/T, peak acceleration 10/√3 L/T² ≈ 5.774 L/T².
        assert!((m.peak_speed_m_s - 1.875 * 0.5).abs() < 1e-3, "{m:?}");
        assert!(
            (m.peak_acceleration_m_s2 - 10.0 / 3f64.sqrt() * 0.5).abs() < 1e-2,
            "{m:?}"
        );
        assert!(m.start_s < 0.2 && m.end_s > 1.0 && m.end_s < 1.5, "{m:?}");
        assert!(!d.is_moving());
    }

    #[test]
    fn the_rate_does_not_matter_and_repeated_times_are_harmless() {
        let mut fast = detector();
        let a = run(&mut fast, 0.0, 0.5, 1.0, 1.0)[0];
        let mut slow = detector();
        let mut motions = Vec::new();
        for i in 0..=200 {
            let t = i as f64 * 0.01;
            let s = (t / 1.0f64).min(1.0);
            let x = 0.5 * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
            // Every sample twice: the second is within the gap and ignored.
            motions.extend(slow.observe(t, [x, 0.0, 0.0]));
            motions.extend(slow.observe(t, [x, 0.0, 0.0]));
        }
        let b = motions[0];
        assert!(
            (a.peak_speed_m_s - b.peak_speed_m_s).abs() < 5e-3,
            "{a:?} {b:?}"
        );
        assert!((a.peak_acceleration_m_s2 - b.peak_acceleration_m_s2).abs() < 0.05);
    }

    #[test]
    fn an_arm_that_stops_reporting_ends_the_motion_after_the_settle_time() {
        let mut d = detector();
        for i in 0..100 {
            assert!(
                d.observe(i as f64 * 1e-3, [i as f64 * 1e-3, 0.0, 0.0])
                    .is_none()
            );
        }
        assert!(d.is_moving());
        assert!(d.poll(0.2).is_none());
        let m = d.poll(0.099 + 0.3).unwrap();
        assert!((m.peak_speed_m_s - 1.0).abs() < 1e-9);
        assert!(!d.is_moving());
    }

    #[test]
    fn a_time_jump_is_not_a_speed() {
        let mut d = detector();
        d.observe(0.0, [0.0; 3]);
        d.observe(0.001, [0.0; 3]);
        // 1 s later, 1 m away: a gap, not a 1 m/s motion.
        assert!(d.observe(1.001, [1.0, 0.0, 0.0]).is_none());
        assert!(!d.is_moving());
        // Backwards in time: the same.
        assert!(d.observe(0.5, [2.0, 0.0, 0.0]).is_none());
        assert!(!d.is_moving());
    }
}
