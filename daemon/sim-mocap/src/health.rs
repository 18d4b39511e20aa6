//! What the source's heartbeat says.
//!
//! The source's job is to publish frames of a bag driven by the arms, so its health is whether
//! it does and whether what drives the bag is current:
//!
//! - [`HealthStatus::Starting`] until the first frame was built (waiting for the arms'
//!   blackboards and their first states: there is no bag to show before the grippers hold it);
//! - [`HealthStatus::Degraded`] while either arm's newest state is older than
//!   [`crate::STALE_ARM_STATE_NS`] (frames keep coming, of a bag held where the arms were last
//!   seen — a real bag stays visible too — but the bag no longer follows the arms);
//! - [`HealthStatus::Ready`] otherwise.

use bilbo_shm_types::HealthStatus;

/// The status from whether a frame was ever built and whether both arms are fresh.
pub fn health(frames_built: u64, left_fresh: bool, right_fresh: bool) -> HealthStatus {
    if frames_built == 0 {
        HealthStatus::Starting
    } else if left_fresh && right_fresh {
        HealthStatus::Ready
    } else {
        HealthStatus::Degraded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starting_until_a_frame_then_ready_unless_an_arm_is_stale() {
        assert_eq!(health(0, true, true), HealthStatus::Starting);
        assert_eq!(health(0, false, false), HealthStatus::Starting);
        assert_eq!(health(1, true, true), HealthStatus::Ready);
        assert_eq!(health(5, false, true), HealthStatus::Degraded);
        assert_eq!(health(5, true, false), HealthStatus::Degraded);
    }
}
