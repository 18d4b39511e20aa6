//! What the daemon asks of an arm process beyond its setpoints: today, Franka's error recovery.
//!
//! A second entry of the arm's setpoint blackboard (`<prefix>/v1/arm/<arm>/setpoint`, key
//! [`ARM_REQUEST_KEY`]), written by the same writer as the setpoints: the daemon's arm thread.
//! It is a counter, not a flag: each request adds one, so a request is never lost between two
//! reads of a latest-value blackboard, nor taken twice. An arm process takes the value it sees
//! when it connects as the baseline (that request was for a previous connection, perhaps a
//! previous daemon's) and acts on every increase after it.

use iceoryx2::prelude::ZeroCopySend;

use crate::WIRE_VERSION;
use crate::error::{Field, WireError};

/// The blackboard key of the request entry (the setpoint is key 0).
pub const ARM_REQUEST_KEY: u32 = 1;

/// The daemon's requests to one arm process.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("bilbo::v1::ArmRequest")]
pub struct ArmRequest {
    /// [`WIRE_VERSION`].
    pub version: u32,
    /// Zero.
    pub reserved: u32,
    /// Recoveries asked for so far (FCI `automaticErrorRecovery`; one more per request).
    pub recover: u64,
}

const _: () = assert!(size_of::<ArmRequest>() == 16);

impl ArmRequest {
    /// The value the entry is created with: nothing asked.
    pub const NONE: ArmRequest = ArmRequest {
        version: WIRE_VERSION,
        reserved: 0,
        recover: 0,
    };

    /// The request with `recover` recoveries asked for.
    pub const fn recoveries(recover: u64) -> ArmRequest {
        ArmRequest {
            recover,
            ..ArmRequest::NONE
        }
    }

    /// Checks the version and the reserved field.
    pub fn validate(&self) -> Result<(), WireError> {
        crate::validate::version("ArmRequest", self.version)?;
        if self.reserved != 0 {
            return Err(WireError::Inconsistent {
                at: Field::new("ArmRequest", "reserved"),
                reason: "reserved must be zero",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_validate_and_bad_ones_are_named() {
        assert!(ArmRequest::NONE.validate().is_ok());
        assert!(ArmRequest::recoveries(3).validate().is_ok());
        let bad = ArmRequest {
            reserved: 1,
            ..ArmRequest::NONE
        };
        assert!(bad.validate().unwrap_err().to_string().contains("reserved"));
        let old = ArmRequest {
            version: 0,
            ..ArmRequest::NONE
        };
        assert!(old.validate().is_err());
    }
}
