//! How the simulated arm's measured joints follow its commanded joints.
//!
//! Each joint is a critically damped second-order system around the command, with velocity
//! feed-forward, which is the shape of the robot's own joint-impedance law
//! `tau = K (q_d - q) + D (dq_d - dq)`:
//!
//! `q'' = w^2 (r - q) + 2 w (r' - q')`, with the reference `r(t) = q_c + dq_c t` over a tick.
//!
//! It is integrated exactly (the closed-form solution of the error `e = q - r`), so it is stable
//! for any step and can jump over several ticks at once. At constant commanded velocity the
//! measured position settles on the command with no lag; after a step it converges without
//! overshoot, within 1 % in about `6.6 / w` (35 ms at 30 Hz). This is a model for realistic
//! state, not for the robot's dynamics: it ignores torque limits, gravity and contact.

use bilbo_config::JOINTS;
use bilbo_trajectory::Joints;

/// A critically damped tracker per joint (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracker {
    omega: f64,
    q: Joints,
    dq: Joints,
}

impl Tracker {
    /// At rest at `q`, with natural frequency `omega` (rad/s, > 0).
    pub fn at_rest(q: Joints, omega: f64) -> Tracker {
        Tracker {
            omega,
            q,
            dq: [0.0; JOINTS],
        }
    }

    /// Measured positions.
    pub fn q(&self) -> &Joints {
        &self.q
    }

    /// Measured velocities.
    pub fn dq(&self) -> &Joints {
        &self.dq
    }

    /// Advances by `h` seconds following the reference that starts at `q_ref` and moves at
    /// `dq_ref`.
    pub fn advance(&mut self, q_ref: &Joints, dq_ref: &Joints, h: f64) {
        let w = self.omega;
        let decay = (-w * h).exp();
        for j in 0..JOINTS {
            let e0 = self.q[j] - q_ref[j];
            let de0 = self.dq[j] - dq_ref[j];
            let c = de0 + w * e0;
            let e = (e0 + c * h) * decay;
            let de = (de0 - w * c * h) * decay;
            self.q[j] = q_ref[j] + dq_ref[j] * h + e;
            self.dq[j] = dq_ref[j] + de;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: f64 = 2.0 * std::f64::consts::PI * 30.0;

    #[test]
    fn step_response_matches_the_closed_form_and_does_not_overshoot() {
        let mut t = Tracker::at_rest([0.0; JOINTS], W);
        let target = [0.1; JOINTS];
        let zero = [0.0; JOINTS];
        let mut max = 0.0f64;
        for k in 1..=200 {
            t.advance(&target, &zero, 1e-3);
            let time = k as f64 * 1e-3;
            // q(t) = 0.1 (1 - (1 + w t) e^{-w t}) for a unit-step of a critically damped system.
            let exact = 0.1 * (1.0 - (1.0 + W * time) * (-W * time).exp());
            assert!((t.q()[0] - exact).abs() < 1e-12, "k {k}");
            max = max.max(t.q()[0]);
        }
        assert!(max <= 0.1, "no overshoot: {max}");
        assert!((t.q()[3] - 0.1).abs() < 1e-9);
    }

    #[test]
    fn one_long_step_equals_many_short_ones() {
        let mut a = Tracker::at_rest([0.0; JOINTS], W);
        let mut b = a;
        let r = [0.3; JOINTS];
        let v = [0.0; JOINTS];
        a.advance(&r, &v, 0.02);
        for _ in 0..20 {
            b.advance(&r, &v, 1e-3);
        }
        for j in 0..JOINTS {
            assert!((a.q()[j] - b.q()[j]).abs() < 1e-13);
            assert!((a.dq()[j] - b.dq()[j]).abs() < 1e-11);
        }
    }

    #[test]
    fn a_ramp_is_tracked_without_lag() {
        let mut t = Tracker::at_rest([0.0; JOINTS], W);
        let v = [1.0; JOINTS];
        for k in 0..300 {
            let r = [k as f64 * 1e-3; JOINTS];
            t.advance(&r, &v, 1e-3);
        }
        // Reference at the end of the last tick: 0.300.
        assert!((t.q()[0] - 0.3).abs() < 1e-6, "{}", t.q()[0]);
        assert!((t.dq()[0] - 1.0).abs() < 1e-6);
    }
}
