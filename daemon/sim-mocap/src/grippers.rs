//! Both grippers at one instant, from the two arms' states: what the bag is driven by.
//!
//! The two arms run separate 1 kHz loops, out of phase, and this source reads them at a third
//! phase. Pairing "the newest state of each" would mix positions up to a millisecond apart, and
//! since which of them is newest changes from read to read, that error would come and go — at
//! 2 m/s a millimetre of midpoint per millisecond, i.e. tens of percent of the speed the bag
//! derives its fling intensity from. So the pair is taken at one instant, and always on the same
//! grid: the left arm's measurement stamps. The observation is at the newest left stamp the
//! right arm has reached, the right arm interpolated to it ([`crate::ArmTrack::q_at`]). Both
//! arms tick every millisecond, so the right arm's interpolation error is the same from one
//! observation to the next and does not turn into speed or acceleration noise; a read that
//! catches the right arm a tick behind only makes the next observation two milliseconds later.
//! An arm more than [`MAX_ARM_SKEW_NS`] behind the other has stopped reporting: the pair then
//! follows the arm that still reports, and the silent one is taken to stand where it last was
//! (a stopped arm shows in the bag as one).

use bilbo_demonstration::Frames;
use bilbo_surrogate::tcp_positions_world;

use crate::arm_track::ArmTrack;

/// An arm this far (ns) behind the other is taken as not reporting (20 ms: twenty arm ticks,
/// far beyond two loops' phase difference, far below the 100 ms that make it stale).
pub const MAX_ARM_SKEW_NS: u64 = 20_000_000;

/// Both TCPs at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperObservation {
    /// The instant (CLOCK_MONOTONIC, ns): a measurement stamp of one of the arms.
    pub t_ns: u64,
    /// The left TCP (world frame, m).
    pub left: [f64; 3],
    /// The right TCP (world frame, m).
    pub right: [f64; 3],
}

/// Makes one observation per new common instant of the two arms.
#[derive(Debug, Clone, Default)]
pub struct GripperPairing {
    last_t_ns: Option<u64>,
}

impl GripperPairing {
    /// No observation yet.
    pub fn new() -> Self {
        GripperPairing::default()
    }

    /// The instant of the last observation.
    pub fn last_t_ns(&self) -> Option<u64> {
        self.last_t_ns
    }

    /// The grippers at the newest instant of the left arm's stamps that both arms cover (or
    /// of the reporting arm's, when the other is silent), if it is later than the last
    /// observation's; `None` before both arms have a state, when nothing advanced, or when the
    /// instant precedes an arm's oldest kept state (at the very start).
    pub fn next(
        &mut self,
        left: &ArmTrack,
        right: &ArmTrack,
        frames: &Frames,
    ) -> Option<GripperObservation> {
        let (l, r) = (left.newest()?.t_ns, right.newest()?.t_ns);
        let t_ns = if l.abs_diff(r) <= MAX_ARM_SKEW_NS {
            // The newest instant of the left arm's grid that the right arm has reached.
            left.newest_until(r)?.t_ns
        } else {
            l.max(r)
        };
        if self.last_t_ns.is_some_and(|last| t_ns <= last) {
            return None;
        }
        let (q_left, q_right) = (left.q_at(t_ns)?, right.q_at(t_ns)?);
        let (left, right) = tcp_positions_world(&q_left, &q_right, frames);
        self.last_t_ns = Some(t_ns);
        Some(GripperObservation { t_ns, left, right })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_demonstration::FrameConfig;
    use bilbo_shm_types::{Arm, ArmBackend, ArmMode, ArmState, RobotModelCode, WIRE_VERSION};

    const MS: u64 = 1_000_000;
    const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

    fn state(arm: Arm, seq: u64, t_ns: u64, q: [f64; 7]) -> ArmState {
        ArmState {
            version: WIRE_VERSION,
            arm: arm.code(),
            mode: ArmMode::Moving.code(),
            robot_model: RobotModelCode::Fr3.code(),
            backend: ArmBackend::Sim.code(),
            seq,
            t_ns,
            last_setpoint_seq: seq,
            error_flags: 0,
            q,
            dq: [0.0; 7],
            q_commanded: q,
        }
    }

    /// Joint 1 of both arms at `rate` rad/s from the ready pose.
    fn q(t_ns: u64, rate: f64) -> [f64; 7] {
        let mut q = READY;
        q[0] = rate * t_ns as f64 * 1e-9;
        q
    }

    #[test]
    fn out_of_phase_arms_are_paired_at_one_instant() {
        let frames = FrameConfig::default().resolve().unwrap();
        let (mut left, mut right) = (ArmTrack::new(Arm::Left), ArmTrack::new(Arm::Right));
        let mut pairing = GripperPairing::new();
        // The right arm's loop runs 0.3 ms after the left's; the reader sees them at a jittery
        // phase, sometimes before the right arm's newest write.
        let mut observations = Vec::new();
        for k in 1..200u64 {
            let tl = 100 * MS + k * MS;
            let tr = tl + 3 * MS / 10;
            left.offer(&state(Arm::Left, k, tl, q(tl, 1.0)), tr);
            // Every third read comes before the right arm's write of this tick.
            let seen = if k % 3 == 0 { k - 1 } else { k };
            let tr_seen = 100 * MS + seen * MS + 3 * MS / 10;
            right.offer(&state(Arm::Right, seen, tr_seen, q(tr_seen, 1.0)), tr_seen);
            observations.extend(pairing.next(&left, &right, &frames));
        }
        // Each observation is exactly the FK of both arms at its instant.
        for o in &observations {
            let (l, r) = tcp_positions_world(&q(o.t_ns, 1.0), &q(o.t_ns, 1.0), &frames);
            for i in 0..3 {
                assert!((o.left[i] - l[i]).abs() < 1e-6, "{o:?} vs {l:?}");
                assert!((o.right[i] - r[i]).abs() < 1e-6, "{o:?} vs {r:?}");
            }
        }
        // Strictly increasing instants on the left arm's grid, 1 or 2 ms apart (2 after a read
        // that caught the right arm a tick behind).
        assert!(observations.iter().all(|o| o.t_ns % MS == 0));
        assert!(observations.windows(2).all(|w| {
            let gap = w[1].t_ns - w[0].t_ns;
            gap == MS || gap == 2 * MS
        }));
        assert!(observations.len() > 120, "{}", observations.len());
    }

    #[test]
    fn an_arm_that_stopped_reporting_is_held_where_it_was() {
        let frames = FrameConfig::default().resolve().unwrap();
        let (mut left, mut right) = (ArmTrack::new(Arm::Left), ArmTrack::new(Arm::Right));
        let mut pairing = GripperPairing::new();
        left.offer(&state(Arm::Left, 1, 10 * MS, q(10 * MS, 1.0)), 10 * MS);
        assert_eq!(
            pairing.next(&left, &right, &frames),
            None,
            "no right arm yet"
        );
        right.offer(&state(Arm::Right, 1, 10 * MS, READY), 10 * MS);
        let first = pairing.next(&left, &right, &frames).unwrap();
        assert_eq!(first.t_ns, 10 * MS);
        assert_eq!(pairing.next(&left, &right, &frames), None, "nothing new");
        // The right arm goes silent; within the skew the pair waits for it ...
        left.offer(&state(Arm::Left, 2, 25 * MS, q(25 * MS, 1.0)), 25 * MS);
        assert_eq!(pairing.next(&left, &right, &frames), None);
        // ... beyond it the pair follows the left arm with the right one held.
        left.offer(&state(Arm::Left, 3, 40 * MS, q(40 * MS, 1.0)), 40 * MS);
        let o = pairing.next(&left, &right, &frames).unwrap();
        assert_eq!(o.t_ns, 40 * MS);
        let (l, r) = tcp_positions_world(&q(40 * MS, 1.0), &READY, &frames);
        assert_eq!((o.left, o.right), (l, r));
    }
}
