//! The checks every wire type's `validate` is built from. None of them allocates.

use crate::error::{Field, WireError};
use crate::{JOINTS, WIRE_VERSION};

/// The `version` field must be [`WIRE_VERSION`].
pub(crate) fn version(ty: &'static str, found: u32) -> Result<(), WireError> {
    if found == WIRE_VERSION {
        Ok(())
    } else {
        Err(WireError::Version {
            at: Field::new(ty, "version"),
            found,
            expected: WIRE_VERSION,
        })
    }
}

/// Finite and inside `[min, max]`.
pub(crate) fn number(at: Field, value: f64, min: f64, max: f64) -> Result<(), WireError> {
    if !value.is_finite() {
        return Err(WireError::NotFinite { at, value });
    }
    if value < min || value > max {
        return Err(WireError::OutOfRange {
            at,
            value,
            min,
            max,
        });
    }
    Ok(())
}

/// Every joint finite and inside `±bound`; the error names the joint.
pub(crate) fn joints(at: Field, values: &[f64; JOINTS], bound: f64) -> Result<(), WireError> {
    for (j, &v) in values.iter().enumerate() {
        number(at.at(j), v, -bound, bound)?;
    }
    Ok(())
}

/// An integer inside `[min, max]`.
pub(crate) fn int(at: Field, value: u64, min: u64, max: u64) -> Result<(), WireError> {
    if value < min || value > max {
        return Err(WireError::IntOutOfRange {
            at,
            value,
            min,
            max,
        });
    }
    Ok(())
}

/// A 0/1 byte standing for a boolean.
pub(crate) fn boolean(at: Field, value: u8) -> Result<bool, WireError> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(WireError::UnknownCode {
            at,
            code: u64::from(value),
            what: "boolean (0 or 1)",
        }),
    }
}

/// Reserved bytes must be zero, so a later version can give them a meaning.
pub(crate) fn reserved(at: Field, bytes: &[u8]) -> Result<(), WireError> {
    if bytes.iter().any(|&b| b != 0) {
        return Err(WireError::Inconsistent {
            at,
            reason: "reserved bytes must be zero",
        });
    }
    Ok(())
}
