//! What a fling does to the bag: the surrogate's state update (`docs/surrogate.md`, "A fling").
//!
//! Not physics. The update has the structure the paper describes and nothing more: a faster,
//! harder fling has more intensity (air drag grows with the square of speed); the crumpled
//! bottom must come out before the rim can open; every state saturates under repeated flings;
//! and a soft rim partly collapses once the motion has settled.

use serde::{Deserialize, Serialize};

use crate::params::{IntensityParams, SurrogateParams};

/// The bag's state variables, each in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    /// `c`: 1 = bottom crumpled and folded in (the hard state), 0 = hanging extended.
    pub crumple: f64,
    /// `o`: 0 = rim pressed shut, 1 = fully open.
    pub openness: f64,
    /// `e`: how far the body hangs out below the rim.
    pub extension: f64,
}

/// The intensity of a motion with rim peak speed `peak_speed` (m/s) and peak acceleration
/// `peak_acceleration` (m/s²), before the seeded log-normal factor:
/// `(v_pk / v_ref)² · min(1, a_pk / a_ref)`.
pub fn raw_intensity(p: &IntensityParams, peak_speed: f64, peak_acceleration: f64) -> f64 {
    let v = peak_speed / p.reference_speed_m_s;
    v * v * (peak_acceleration / p.reference_acceleration_m_s2).min(1.0)
}

/// The state after a fling of intensity `s` (the log-normal factor already applied), including
/// the collapse after it settles. Each step is monotone in `s` (for `s ≥ 0`): more intensity
/// never leaves the bag more crumpled, less open or less extended.
pub fn after_fling(params: &SurrogateParams, before: Shape, s: f64) -> Shape {
    let st = &params.stiffness;
    let s = s.max(0.0);
    let crumple = before.crumple * (-s / st.crumple).exp();
    // Uses the new crumple: the bottom comes out first, then the rim can open.
    let mut openness =
        before.openness + (1.0 - before.openness) * (1.0 - (-s * (1.0 - crumple) / st.open).exp());
    let extension = before.extension + (1.0 - before.extension) * (1.0 - (-s / st.extend).exp());
    openness *= 1.0 - params.collapse * (1.0 - params.rim_rigidity);
    Shape {
        crumple: crumple.clamp(0.0, 1.0),
        openness: openness.clamp(0.0, 1.0),
        extension: extension.clamp(0.0, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::default_params;

    #[test]
    fn more_intensity_is_never_worse_and_flings_saturate() {
        let p = default_params("A").unwrap();
        let hard = Shape {
            crumple: 0.9,
            openness: 0.0,
            extension: 0.3,
        };
        let mut last = after_fling(&p, hard, 0.0);
        // Zero intensity: only the collapse (of a shut rim: nothing).
        assert_eq!(last.crumple, hard.crumple);
        assert_eq!(last.openness, 0.0);
        for i in 1..=40 {
            let s = 0.1 * i as f64;
            let next = after_fling(&p, hard, s);
            assert!(next.crumple <= last.crumple);
            assert!(next.openness >= last.openness);
            assert!(next.extension >= last.extension);
            last = next;
        }
        // Repeated flings approach the collapse-limited openness, never 1 for a soft rim.
        let mut shape = hard;
        for _ in 0..50 {
            shape = after_fling(&p, shape, 1.0);
        }
        let ceiling = 1.0 - p.collapse * (1.0 - p.rim_rigidity);
        assert!(shape.openness < ceiling && shape.openness > 0.5 * ceiling);
        assert!(shape.crumple < 1e-6 && shape.extension > 1.0 - 1e-6);
    }

    #[test]
    fn a_crumpled_bag_opens_less() {
        let p = default_params("A").unwrap();
        let shape = |c| Shape {
            crumple: c,
            openness: 0.0,
            extension: 0.5,
        };
        let crumpled = after_fling(&p, shape(0.9), 0.5);
        let hanging = after_fling(&p, shape(0.1), 0.5);
        assert!(crumpled.openness < hanging.openness);
    }

    #[test]
    fn intensity_grows_with_the_square_of_speed_and_saturates_in_acceleration() {
        let p = default_params("A").unwrap().intensity;
        let v = p.reference_speed_m_s;
        let a = p.reference_acceleration_m_s2;
        assert!((raw_intensity(&p, v, a) - 1.0).abs() < 1e-12);
        assert!((raw_intensity(&p, 2.0 * v, 3.0 * a) - 4.0).abs() < 1e-12);
        assert!((raw_intensity(&p, v, 0.5 * a) - 0.5).abs() < 1e-12);
    }
}
